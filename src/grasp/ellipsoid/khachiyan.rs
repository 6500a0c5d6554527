//! The core of the MVEE solver (Eq 5-6 in the lifted form of Khachiyan
//! and Todd–Yildirim): points `y` lifted to `q = (y, 1)`, weights `u` on the
//! sphere's simplex, `X(u) = sum u_i q_i q_i^T`, and `omega_i = q_i^T X^-1
//! q_i`; the ellipsoid of the weights is optimal when `max omega_i = d + 1 =
//! 4`. Khachiyan's (Frank–Wolfe) steps move weight toward the point of
//! largest `omega`, Todd–Yildirim's away and drop steps away from the
//! supported point of smallest `omega`, each with an exact line search and a
//! rank-one update of `X^-1`. Kumar–Yildirim's initial points start it.

use super::V3;
use crate::error::Error;
use crate::mesh::directions::extremes;
use crate::Result;
use nalgebra::{Matrix4, Vector4};

/// `q^T B q` for `q = (y, 1)` and symmetric `B`.
#[inline]
pub(super) fn omega(b: &Matrix4<f64>, y: &[f64; 3]) -> f64 {
    let (x, yy, z) = (y[0], y[1], y[2]);
    b[(0, 0)] * x * x
        + b[(1, 1)] * yy * yy
        + b[(2, 2)] * z * z
        + b[(3, 3)]
        + 2.0
            * (b[(0, 1)] * x * yy
                + b[(0, 2)] * x * z
                + b[(1, 2)] * yy * z
                + b[(0, 3)] * x
                + b[(1, 3)] * yy
                + b[(2, 3)] * z)
}

fn lift(y: &[f64; 3]) -> Vector4<f64> {
    Vector4::new(y[0], y[1], y[2], 1.0)
}

/// Khachiyan's algorithm with Todd–Yildirim away / drop steps on the working
/// set `w` with weights `u` (updated in place), until `max omega <= target` or
/// the iteration budget runs out. Returns `X(u)^-1` (fresh) and whether the
/// target was met.
pub(super) fn solve_core(
    w: &[[f64; 3]],
    u: &mut [f64],
    target: f64,
    budget: &mut usize,
    iterations: &mut usize,
) -> Result<(Matrix4<f64>, bool)> {
    const N: f64 = 4.0; // d + 1
    let fresh = |u: &[f64]| -> Result<Matrix4<f64>> {
        let mut x = Matrix4::zeros();
        for (y, &ui) in w.iter().zip(u) {
            if ui > 0.0 {
                let q = lift(y);
                x += q * q.transpose() * ui;
            }
        }
        x.cholesky().map(|c| c.inverse()).ok_or_else(|| {
            Error::Singular("MVEE: the weighted point scatter became singular".into())
        })
    };
    let mut xinv = fresh(u)?;
    let mut om: Vec<f64> = w.iter().map(|y| omega(&xinv, y)).collect();
    let mut since_refresh = 0usize;
    loop {
        let (mut j, mut wj) = (0usize, f64::NEG_INFINITY);
        let (mut k, mut wk) = (usize::MAX, f64::INFINITY);
        for (i, &o) in om.iter().enumerate() {
            if o > wj {
                wj = o;
                j = i;
            }
            if u[i] > 0.0 && o < wk {
                wk = o;
                k = i;
            }
        }
        if wj <= target {
            // Confirm on fresh values (the rank-one updates drift slowly).
            if since_refresh == 0 {
                return Ok((xinv, true));
            }
            xinv = fresh(u)?;
            om.iter_mut().zip(w).for_each(|(o, y)| *o = omega(&xinv, y));
            since_refresh = 0;
            continue;
        }
        if *budget == 0 {
            let xinv = fresh(u)?;
            return Ok((xinv, false));
        }
        *budget -= 1;
        *iterations += 1;
        // Forward (toward j) or away (from k), whichever gap is larger.
        let fw_gap = wj / N - 1.0;
        let away_gap = if k == usize::MAX { 0.0 } else { 1.0 - wk / N };
        let (mut i, mut tau, mut drop) = (j, (wj - N) / (N * (wj - 1.0)), false);
        if away_gap > fw_gap && k != j && u[k] < 1.0 {
            let lim = -u[k] / (1.0 - u[k]);
            let t = (wk - N) / (N * (wk - 1.0));
            let (t, d) = if t <= lim { (lim, true) } else { (t, false) };
            // A step that would make X singular is not taken.
            if 1.0 + t * (wk - 1.0) > 1e-10 {
                (i, tau, drop) = (k, t, d);
            }
        }
        let wi = om[i];
        let q = lift(&w[i]);
        let v = xinv * q;
        let c = tau / (1.0 - tau + tau * wi);
        xinv = (xinv - v * v.transpose() * c) / (1.0 - tau);
        let s = 1.0 / (1.0 - tau);
        for ((o, y), uu) in om.iter_mut().zip(w).zip(u.iter_mut()) {
            let g = v[0] * y[0] + v[1] * y[1] + v[2] * y[2] + v[3];
            *o = (*o - c * g * g) * s;
            *uu *= 1.0 - tau;
        }
        u[i] = if drop { 0.0 } else { (u[i] + tau).max(0.0) };
        since_refresh += 1;
        if since_refresh >= 64 {
            xinv = fresh(u)?;
            om.iter_mut().zip(w).for_each(|(o, y)| *o = omega(&xinv, y));
            since_refresh = 0;
        }
    }
}

/// Kumar–Yildirim initial points: extremes along three mutually orthogonal
/// directions, each orthogonal to the spans of the earlier extremes.
pub(super) fn kumar_yildirim(c: &[[f64; 3]]) -> Vec<usize> {
    let mut basis: Vec<V3> = Vec::new();
    let mut out = Vec::new();
    for _ in 0..3 {
        // The unit axis with the largest component orthogonal to `basis`.
        let b = (0..3)
            .map(|a| {
                let mut e = V3::zeros();
                e[a] = 1.0;
                for q in &basis {
                    e -= q * q.dot(&e);
                }
                e
            })
            .max_by(|x, y| x.norm().total_cmp(&y.norm()))
            .unwrap_or_else(V3::x)
            .normalize();
        let ext = extremes(c, &[b, -b]);
        let (hi, lo) = (ext[0], *ext.last().unwrap_or(&ext[0]));
        out.push(hi);
        out.push(lo);
        let mut diff = V3::from(c[hi]) - V3::from(c[lo]);
        for q in &basis {
            diff -= q * q.dot(&diff);
        }
        if diff.norm() > 0.0 {
            basis.push(diff.normalize());
        } else {
            basis.push(b);
        }
    }
    out
}
