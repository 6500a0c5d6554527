//! The MVEE solver ([`mvee`], Eq 5-6): input checks, the conditioning frame
//! (principal axes mapped to `[-1, 1]^3`), the hull prefilter, the active
//! set around Khachiyan's iteration, and the certificate
//! `achieved_tolerance = L^(3/2) - 1` over every input point (see the module
//! docs of [`crate::grasp::ellipsoid`] for the tolerance and the method).

use super::khachiyan::{kumar_yildirim, omega, solve_core};
use super::{arr3, m3, Ellipsoid, V3};
use crate::error::Error;
use crate::mesh::directions::{extremes, sphere_directions};
use crate::mesh::hull::{convex_hull, polytope_filter};
use crate::Result;
use nalgebra::{Matrix3, SymmetricEigen};
use rayon::prelude::*;
use serde::Serialize;

/// Options of [`mvee`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MveeSettings {
    /// Certified relative volume excess: the result satisfies
    /// `vol(E) <= (1 + tolerance) vol(MVEE)` (see the module docs), the same
    /// meaning as CGAL's `eps`. Must be positive and finite; default `1e-7`.
    /// Below about `1e-13` double precision cannot certify it: the solver then
    /// stops at `max_iterations` and says so in `achieved_tolerance`.
    pub tolerance: f64,
    /// Most Khachiyan / away steps in total (over all active-set rounds);
    /// default 100 000. When reached, the result still encloses every point and
    /// [`MveeReport::achieved_tolerance`] states how close to optimal it is.
    pub max_iterations: usize,
    /// Drop points inside a polytope of extreme points, and (when few remain)
    /// all non-hull-vertices, before solving. Default true. The result is the
    /// same either way (up to the tolerance); only the time differs.
    pub hull_prefilter: bool,
}

impl Default for MveeSettings {
    fn default() -> Self {
        MveeSettings {
            tolerance: 1e-7,
            max_iterations: 100_000,
            hull_prefilter: true,
        }
    }
}

impl MveeSettings {
    /// Check the settings: a tolerance (a relative volume excess, no unit)
    /// positive and finite, at least 1 iteration. The error is an
    /// [`Error::InvalidSetting`] naming the field (`tolerance`,
    /// `max_iterations`). [`mvee`] calls it first.
    pub fn validate(&self) -> Result<()> {
        let t = self.tolerance;
        if !(t.is_finite() && t > 0.0) {
            return Err(Error::setting(
                "tolerance",
                format!("tolerance = {t} must be positive and finite"),
            ));
        }
        if self.max_iterations == 0 {
            return Err(Error::setting(
                "max_iterations",
                "max_iterations must be at least 1",
            ));
        }
        Ok(())
    }
}

/// The result of [`mvee`].
#[derive(Clone, Debug, Serialize)]
pub struct MveeReport {
    /// The enclosing ellipsoid (already rescaled to touch the farthest point).
    pub ellipsoid: Ellipsoid,
    /// Khachiyan (Frank–Wolfe), away and drop steps taken, over all rounds.
    pub iterations: usize,
    /// Active-set rounds (solve the working set, check every candidate).
    pub rounds: usize,
    /// Points left after the hull prefilter: the exact hull vertex count when
    /// the exact hull was taken, otherwise the points that survived the
    /// polytope filter (all points without the prefilter).
    pub hull_points: usize,
    /// Points in the final working set.
    pub working_set: usize,
    /// Points with positive weight at the end (the core set; the points the
    /// ellipsoid rests on, to the tolerance).
    pub support: usize,
    /// `max_i (p_i - c)^T A_0 (p_i - c)` over every input point before the
    /// final rescale (`L` in the module docs; 1 at the exact optimum).
    pub max_level: f64,
    /// `max_level^(3/2) - 1`: the certified bound on `vol(E) / vol(MVEE) - 1`.
    /// At most `tolerance` unless `max_iterations` ran out.
    pub achieved_tolerance: f64,
}

/// The conditioning map `x = origin + basis * y`, `y` in about `[-1, 1]^3`.
struct Frame {
    origin: V3,
    basis: Matrix3<f64>,
    inv: Matrix3<f64>,
}

impl Frame {
    fn to_local(&self, p: &[f64; 3]) -> [f64; 3] {
        let y = self.inv * (V3::from(*p) - self.origin);
        [y.x, y.y, y.z]
    }
}

fn check_input(points: &[[f64; 3]], settings: &MveeSettings) -> Result<()> {
    settings.validate()?;
    if points.len() < 4 {
        return Err(Error::InvalidArgument(format!(
            "an enclosing ellipsoid in 3D needs at least 4 points, got {}",
            points.len()
        )));
    }
    if let Some((i, v)) = points
        .par_iter()
        .enumerate()
        .find_first(|(_, p)| p.iter().any(|v| !v.is_finite()))
        .map(|(i, p)| (i, p.iter().copied().find(|v| !v.is_finite()).unwrap_or(0.0)))
    {
        return Err(Error::NonFinite {
            vertex: i,
            value: v,
        });
    }
    Ok(())
}

/// Principal axes and extents; the relative rank test.
fn frame_of(points: &[[f64; 3]]) -> Result<Frame> {
    let n = points.len() as f64;
    let sum = points
        .par_chunks(1 << 14)
        .map(|c| c.iter().fold(V3::zeros(), |s, p| s + V3::from(*p)))
        .reduce(V3::zeros, |a, b| a + b);
    let mean = sum / n;
    let cov = points
        .par_chunks(1 << 14)
        .map(|c| {
            c.iter().fold(Matrix3::zeros(), |s, p| {
                let d = V3::from(*p) - mean;
                s + d * d.transpose()
            })
        })
        .reduce(Matrix3::zeros, |a, b| a + b)
        / n;
    let v = SymmetricEigen::new(cov).eigenvectors;
    let (lo, hi) = points
        .par_chunks(1 << 14)
        .map(|c| {
            c.iter().fold(
                (V3::repeat(f64::INFINITY), V3::repeat(f64::NEG_INFINITY)),
                |(lo, hi), p| {
                    let y = v.transpose() * (V3::from(*p) - mean);
                    (lo.inf(&y), hi.sup(&y))
                },
            )
        })
        .reduce(
            || (V3::repeat(f64::INFINITY), V3::repeat(f64::NEG_INFINITY)),
            |a, b| (a.0.inf(&b.0), a.1.sup(&b.1)),
        );
    let ext = hi - lo;
    let widest = ext.max();
    let thin = ext
        .iter()
        .filter(|&&e| e <= 1e-10 * widest || e.is_nan())
        .count();
    if widest == 0.0 || thin > 0 {
        let what = match thin {
            _ if widest == 0.0 => "all points coincide".to_string(),
            1 => "the points are coplanar".to_string(),
            _ => "the points are collinear".to_string(),
        };
        return Err(Error::InvalidArgument(format!(
            "{what} (principal extents {:.3e}, {:.3e}, {:.3e}; the thinnest must be at least 1e-10 of the widest): an ellipsoid in 3D needs 4 affinely independent points",
            ext[0], ext[1], ext[2]
        )));
    }
    let half = ext * 0.5;
    let mid = (lo + hi) * 0.5;
    let origin = mean + v * mid;
    let basis = v * Matrix3::from_diagonal(&half);
    let inv = Matrix3::from_diagonal(&half.map(|h| 1.0 / h)) * v.transpose();
    Ok(Frame { origin, basis, inv })
}

/// The 13 direction pairs of a cube's faces, edges and corners (26 directions).
pub(super) fn dirs26() -> Vec<V3> {
    let mut d = Vec::new();
    for x in -1i32..=1 {
        for y in -1i32..=1 {
            for z in -1i32..=1 {
                if (x, y, z) != (0, 0, 0) {
                    d.push(V3::new(x as f64, y as f64, z as f64).normalize());
                }
            }
        }
    }
    d
}

/// Candidate points (local coordinates) after the prefilter.
fn prefilter(ys: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let n = ys.len();
    if n < 64 {
        return ys.to_vec();
    }
    let Some(s1) = polytope_filter(ys, &dirs26()) else {
        return ys.to_vec();
    };
    if s1.len() * 4 > n {
        // Points on a surface: nearly all are hull vertices.
        return s1.iter().map(|&i| ys[i]).collect();
    }
    let mut cand: Vec<[f64; 3]> = s1.iter().map(|&i| ys[i]).collect();
    if cand.len() > 2000 {
        if let Some(s2) = polytope_filter(&cand, &sphere_directions(200)) {
            cand = s2.iter().map(|&i| cand[i]).collect();
        }
    }
    if cand.len() <= 30_000 {
        if let Ok(h) = convex_hull(&cand) {
            if h.faces.len() >= 4 && h.vertices.len() >= 4 {
                return h.vertices;
            }
        }
    }
    cand
}

/// The minimum-volume enclosing ellipsoid of `points` (Eq 5-6), to the
/// certified tolerance defined in the module docs:
/// `vol(E) <= (1 + settings.tolerance) vol(MVEE)`, every point with
/// `level <= 1` (to rounding, about 1e-15).
///
/// # Errors
/// [`Error::InvalidSetting`] for settings out of range
/// ([`MveeSettings::validate`]); [`Error::InvalidArgument`] for fewer than 4
/// points or coplanar / collinear / coincident points;
/// [`Error::NonFinite`] naming the first point with a NaN or infinite
/// coordinate; [`Error::Singular`] if the solver's 4 x 4 scatter matrix
/// becomes singular (not expected for valid input).
pub fn mvee(points: &[[f64; 3]], settings: &MveeSettings) -> Result<MveeReport> {
    check_input(points, settings)?;
    let frame = frame_of(points)?;
    let ys: Vec<[f64; 3]> = points.par_iter().map(|p| frame.to_local(p)).collect();
    let mut cand = if settings.hull_prefilter {
        prefilter(&ys)
    } else {
        ys.clone()
    };
    let hull_points = cand.len();
    let filtered = cand.len() < ys.len();

    // Targets in lifted terms: level = (omega - 1) / 3.
    let eps = settings.tolerance;
    let level_out = (1.0 + eps).powf(2.0 / 3.0);
    let level_in = (1.0 + 0.5 * eps).powf(2.0 / 3.0);
    let omega_in = 1.0 + 3.0 * level_in;

    // Working set: Kumar–Yildirim points (weighted) and the 26 extremes.
    let ky = kumar_yildirim(&cand);
    let mut wi: Vec<usize> = ky.clone();
    wi.extend(extremes(&cand, &dirs26()));
    wi.sort_unstable();
    wi.dedup();
    let mut w: Vec<[f64; 3]> = wi.iter().map(|&i| cand[i]).collect();
    let mut in_w = vec![false; cand.len()];
    wi.iter().for_each(|&i| in_w[i] = true);
    let mut u = vec![0.0; w.len()];
    for &i in &ky {
        let pos = wi.binary_search(&i).unwrap_or(0);
        u[pos] += 1.0 / ky.len() as f64;
    }

    let mut budget = settings.max_iterations;
    let (mut iterations, mut rounds) = (0usize, 0usize);
    let mut add = 32usize;
    let mut verified_all = !filtered;
    loop {
        rounds += 1;
        let (xinv, met) = solve_core(&w, &mut u, omega_in, &mut budget, &mut iterations)?;
        if !met {
            break;
        }
        // Check the candidates; gather the violators not yet in the set.
        let thr = 1.0 + 3.0 * level_out;
        let mut viol: Vec<(f64, u32)> = cand
            .par_iter()
            .enumerate()
            .filter_map(|(i, y)| {
                let o = omega(&xinv, y);
                (o > thr && !in_w[i]).then_some((o, i as u32))
            })
            .collect();
        if viol.is_empty() {
            if verified_all {
                break;
            }
            // Guard the prefilter: every input point, once.
            verified_all = true;
            let extra: Vec<[f64; 3]> = ys
                .par_iter()
                .filter(|y| omega(&xinv, y) > thr)
                .copied()
                .collect();
            if extra.is_empty() {
                break;
            }
            let base = cand.len();
            cand.extend(extra);
            in_w.resize(cand.len(), false);
            viol = (base..cand.len())
                .map(|i| (omega(&xinv, &cand[i]), i as u32))
                .collect();
        }
        let take = add.min(viol.len());
        if take < viol.len() {
            viol.select_nth_unstable_by(take, |a, b| b.0.total_cmp(&a.0));
        }
        for &(_, i) in &viol[..take] {
            in_w[i as usize] = true;
            w.push(cand[i as usize]);
            wi.push(i as usize);
            u.push(0.0);
        }
        add = (add * 2).min(4096);
        // Forget zero-weight points deep inside (they can come back).
        if w.len() > 8192 {
            let mut keep = 0;
            for t in 0..w.len() {
                if u[t] > 0.0 || omega(&xinv, &w[t]) > 1.0 + 3.0 * 0.9 {
                    w.swap(keep, t);
                    u.swap(keep, t);
                    wi.swap(keep, t);
                    keep += 1;
                } else {
                    in_w[wi[t]] = false;
                }
            }
            w.truncate(keep);
            u.truncate(keep);
            wi.truncate(keep);
        }
    }

    // The ellipsoid of the weights, in local coordinates, mapped back.
    let mut cy = V3::zeros();
    for (y, &ui) in w.iter().zip(&u) {
        cy += V3::from(*y) * ui;
    }
    let mut my = Matrix3::zeros();
    for (y, &ui) in w.iter().zip(&u) {
        if ui > 0.0 {
            let d = V3::from(*y) - cy;
            my += d * d.transpose() * ui;
        }
    }
    let support = u.iter().filter(|&&x| x > 0.0).count();
    let c = frame.origin + frame.basis * cy;
    let mx = frame.basis * my * frame.basis.transpose();
    let mx = (mx + mx.transpose()) * 0.5;
    let a0 = mx
        .cholesky()
        .map(|ch| ch.inverse() / 3.0)
        .ok_or_else(|| Error::Singular("MVEE: the final scatter matrix is singular".into()))?;
    let e0 = Ellipsoid {
        center: [c.x, c.y, c.z],
        matrix: arr3(&((a0 + a0.transpose()) * 0.5)),
    };
    // The certificate is evaluated in the conditioned (local) coordinates, where
    // the scatter is well-conditioned: the level of p is (y - cy)^T (3 M_y)^-1
    // (y - cy) with y = B^-1 (p - origin), the same number as in world
    // coordinates by affine equivariance, without the world matrix's rounding.
    let (binv, ay) = match (
        frame.basis.try_inverse(),
        ((my + my.transpose()) * 1.5).cholesky(),
    ) {
        (Some(b), Some(ch)) => (b, ch.inverse()),
        _ => {
            return Err(Error::Singular(
                "MVEE: the final scatter matrix is singular".into(),
            ))
        }
    };
    let max_level = points
        .par_iter()
        .map(|p| {
            let d = binv * (V3::from(*p) - frame.origin) - cy;
            d.dot(&(ay * d))
        })
        .reduce(|| f64::NEG_INFINITY, f64::max);
    // In exact arithmetic max_level >= 1 (the weights sum to 1 and the mean
    // level is 1). Below that, or non-finite, the points are too close to
    // degenerate for double precision: refuse rather than return nonsense.
    if !(max_level.is_finite() && max_level >= 1.0 - 1e-9) {
        return Err(Error::Singular(format!(
            "MVEE: the points are too close to coplanar for a reliable ellipsoid in double precision (certificate {max_level:.3e} < 1)"
        )));
    }
    let mut a = m3(&e0.matrix) / max_level;
    // One more ulp-scale shrink if rounding left a point just outside.
    let mut ell = Ellipsoid {
        center: e0.center,
        matrix: arr3(&a),
    };
    let worst = points
        .par_iter()
        .map(|p| ell.level(*p))
        .reduce(|| f64::NEG_INFINITY, f64::max);
    if worst > 1.0 {
        a /= worst;
        ell.matrix = arr3(&a);
    }
    // Rounding bound of `level` in the returned (world) representation: about
    // 8 eps sum |d_i a_ij d_j|. A very thin, oblique ellipsoid has entries so
    // large that the level of a point is noise; refuse it rather than return an
    // ellipsoid whose enclosure cannot be checked (axis ratios beyond about 1e4
    // when the thin axis is oblique).
    let noise = points
        .par_iter()
        .map(|p| {
            let d = [
                p[0] - ell.center[0],
                p[1] - ell.center[1],
                p[2] - ell.center[2],
            ];
            let mut s = 0.0;
            for (i, row) in ell.matrix.iter().enumerate() {
                for (j, aij) in row.iter().enumerate() {
                    s += (d[i] * aij * d[j]).abs();
                }
            }
            8.0 * f64::EPSILON * s
        })
        .reduce(|| 0.0, f64::max);
    if noise.is_nan() || noise > 1e-6 {
        return Err(Error::Singular(format!(
            "MVEE: the points are too close to coplanar: the enclosing ellipsoid is so thin that a point's level cannot be evaluated to 1e-6 in double precision (rounding bound {noise:.1e})"
        )));
    }
    let axes = ell.semi_axes();
    if !(worst.is_finite() && axes.iter().all(|x| x.is_finite() && *x > 0.0)) {
        return Err(Error::Singular(format!(
            "MVEE: the ellipsoid is too elongated to represent in double precision (semi-axes {:.3e}, {:.3e}, {:.3e})",
            axes[0], axes[1], axes[2]
        )));
    }
    Ok(MveeReport {
        ellipsoid: ell,
        iterations,
        rounds,
        hull_points,
        working_set: w.len(),
        support,
        max_level,
        achieved_tolerance: max_level.powf(1.5) - 1.0,
    })
}
