//! `mw_mvee`: the minimum-volume enclosing ellipsoid of a point buffer
//! (`grasp::ellipsoid`, Eq 5-11).

use super::args::{arg_out, arg_points};
use super::boundary::call;
use super::MwStatus;
use crate::grasp::ellipsoid::{mvee, Ellipsoid, MveeSettings};

/// An ellipsoid `{x : (x - center)^T matrix (x - center) <= 1}` (Eq 5) with
/// its axes and angles (Eq 7-11). Lengths in the input's units (mm).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MwEllipsoid {
    /// Centre (mm).
    pub center: [f64; 3],
    /// The symmetric positive definite matrix A, row-major (mm^-2).
    pub matrix: [f64; 9],
    /// Semi-axis lengths, descending (mm).
    pub semi_axes: [f64; 3],
    /// Rotation R, row-major; its columns are the unit directions of
    /// `semi_axes` in the same order; det R = +1.
    pub rotation: [f64; 9],
    /// [theta_x, theta_y, theta_z] (radians) with R = Rz Ry Rx (Eq 8-11);
    /// theta_y in [-pi/2, pi/2], theta_x and theta_z in [-pi/2, pi/2].
    pub angles: [f64; 3],
    /// Volume 4/3 pi abc (mm^3).
    pub volume: f64,
}

impl From<&Ellipsoid> for MwEllipsoid {
    fn from(e: &Ellipsoid) -> Self {
        let flat = |m: [[f64; 3]; 3]| {
            let mut o = [0.0; 9];
            for i in 0..3 {
                o[3 * i..3 * i + 3].copy_from_slice(&m[i]);
            }
            o
        };
        MwEllipsoid {
            center: e.center,
            matrix: flat(e.matrix),
            semi_axes: e.semi_axes(),
            rotation: flat(e.rotation()),
            angles: e.angles(),
            volume: e.volume(),
        }
    }
}

/// The minimum-volume enclosing ellipsoid of `n_points` points; `xyz` holds
/// 3 * `n_points` doubles (x, y, z per point). `tolerance` (> 0; 1e-7 is the
/// library default) bounds the volume: vol(E) <= (1 + tolerance) vol(MVEE),
/// the meaning of CGAL's eps. Every point satisfies (p - c)^T A (p - c) <= 1
/// to rounding. On success `*out` receives the ellipsoid; on failure it is
/// not written.
///
/// Errors: `MW_ERR_NULL_POINTER` (`xyz` with `n_points` > 0, or `out`),
/// `MW_ERR_INVALID_ARGUMENT` (fewer than 4 points, coplanar or collinear
/// points, a tolerance that is not positive and finite, `3 * n_points`
/// overflowing), `MW_ERR_NON_FINITE` (a NaN or infinite coordinate; the
/// message names the point).
///
/// # Safety
/// `xyz` must point to 3 * `n_points` readable doubles; `out` NULL or
/// writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_mvee(
    xyz: *const f64,
    n_points: usize,
    tolerance: f64,
    out: *mut MwEllipsoid,
) -> MwStatus {
    call("mw_mvee", || {
        // SAFETY: checked by the helper; contract above.
        let out = unsafe { arg_out(out, "out") }?;
        let points = unsafe { arg_points(xyz, n_points, "xyz") }?;
        let settings = MveeSettings {
            tolerance,
            ..MveeSettings::default()
        };
        let report = mvee(&points, &settings)?;
        out.put(MwEllipsoid::from(&report.ellipsoid));
        Ok(())
    })
}
