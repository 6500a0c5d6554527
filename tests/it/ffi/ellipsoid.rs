//! The C ABI of grasp::ellipsoid: `mw_mvee` against the known MVEE of points on
//! an ellipsoid, every returned point inside, and bad pointers, lengths and
//! values refused with the output untouched.

#![allow(clippy::needless_range_loop)] // matrix entries by index read clearest

use crate::common::rel;
use crate::core::ellipsoid::{max_level, on_ellipsoid};
use morphwatt::grasp::ellipsoid::{rotation_from_angles, Ellipsoid};
use std::f64::consts::PI;

#[test]
fn ffi_checks_pointers_lengths_and_values() {
    use morphwatt::ffi::{mw_last_error, mw_mvee, MwEllipsoid, MwStatus};
    let last = || {
        unsafe { std::ffi::CStr::from_ptr(mw_last_error()) }
            .to_string_lossy()
            .into_owned()
    };
    let pts = on_ellipsoid(
        [1.0, 2.0, 3.0],
        [3.0, 2.0, 1.0],
        &rotation_from_angles([0.4, -0.2, 0.9]),
        200,
        4,
    );
    let flat: Vec<f64> = pts.iter().flatten().copied().collect();
    let mut out = std::mem::MaybeUninit::<MwEllipsoid>::uninit();
    let st = unsafe { mw_mvee(flat.as_ptr(), pts.len(), 1e-9, out.as_mut_ptr()) };
    assert_eq!(st, MwStatus::MW_OK, "{}", last());
    let e = unsafe { out.assume_init() };
    assert!(rel(e.volume, 4.0 / 3.0 * PI * 6.0, 1e-8));
    assert!(rel(e.semi_axes[0], 3.0, 1e-4) && rel(e.semi_axes[2], 1.0, 1e-4));
    let want = rotation_from_angles([0.4, -0.2, 0.9]);
    for i in 0..3 {
        assert!((e.angles[i] - [0.4, -0.2, 0.9][i]).abs() < 1e-4);
        for j in 0..3 {
            assert!((e.rotation[3 * i + j] - want[i][j]).abs() < 1e-4);
        }
    }
    let ell = Ellipsoid {
        center: e.center,
        matrix: [
            [e.matrix[0], e.matrix[1], e.matrix[2]],
            [e.matrix[3], e.matrix[4], e.matrix[5]],
            [e.matrix[6], e.matrix[7], e.matrix[8]],
        ],
    };
    assert!(max_level(&ell, &pts) <= 1.0 + 1e-12);
    // Errors leave the output untouched.
    let sentinel = MwEllipsoid {
        center: [-7.0; 3],
        matrix: [0.0; 9],
        semi_axes: [0.0; 3],
        rotation: [0.0; 9],
        angles: [0.0; 3],
        volume: -1.0,
    };
    let mut o = sentinel;
    let st = unsafe { mw_mvee(std::ptr::null(), 10, 1e-7, &mut o) };
    assert_eq!(st, MwStatus::MW_ERR_NULL_POINTER);
    assert_eq!(o.volume, -1.0);
    let st = unsafe { mw_mvee(flat.as_ptr(), pts.len(), 1e-7, std::ptr::null_mut()) };
    assert_eq!(st, MwStatus::MW_ERR_NULL_POINTER);
    let st = unsafe { mw_mvee(flat.as_ptr(), 3, 1e-7, &mut o) };
    assert_eq!(st, MwStatus::MW_ERR_INVALID_ARGUMENT);
    assert!(last().contains("at least 4 points"), "{}", last());
    let st = unsafe { mw_mvee(flat.as_ptr(), usize::MAX / 2, 1e-7, &mut o) };
    assert_eq!(st, MwStatus::MW_ERR_INVALID_ARGUMENT, "{}", last());
    let st = unsafe { mw_mvee(flat.as_ptr(), pts.len(), f64::NAN, &mut o) };
    assert_eq!(st, MwStatus::MW_ERR_INVALID_ARGUMENT);
    let mut bad = flat.clone();
    bad[3 * 5 + 2] = f64::INFINITY;
    let st = unsafe { mw_mvee(bad.as_ptr(), pts.len(), 1e-7, &mut o) };
    assert_eq!(st, MwStatus::MW_ERR_NON_FINITE);
    assert!(last().contains("vertex 5"), "{}", last());
    assert_eq!(o.volume, -1.0);
    assert_eq!(o.center, [-7.0; 3]);
}
