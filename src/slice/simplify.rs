//! Douglas and Peucker's simplification of paths and contours: the fewest
//! of a path's points that keep every dropped point within a tolerance of
//! the simplified path.
//!
//! Used where a path's detail below a tolerance changes nothing but the
//! cost: the toolpaths as G-code writes them (PrusaSlicer's
//! `gcode_resolution`, [`crate::energy::moves`]) and the regions of the solid
//! shells before their offsets and booleans ([`crate::slice::shells`]),
//! whose cost grows with their vertices and with the sliver edges that
//! unions of nearly equal sections make.

use crate::slice::infill::dist;

/// `path` simplified to within `tol` mm (its first and last points kept),
/// into `out`. Worst case O(n^2), O(n log n) on typical paths.
pub(crate) fn path(path: &[[f64; 2]], tol: f64, out: &mut Vec<[f64; 2]>) {
    out.clear();
    let n = path.len();
    if n <= 2 {
        out.extend_from_slice(path);
        return;
    }
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    let mut stack = vec![(0usize, n - 1)];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (p, q) = (path[a], path[b]);
        let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
        let l2 = dx * dx + dy * dy;
        let (mut worst, mut at) = (-1.0, a);
        for (i, r) in path.iter().enumerate().take(b).skip(a + 1) {
            let d = if l2 > 0.0 {
                let t = (((r[0] - p[0]) * dx + (r[1] - p[1]) * dy) / l2).clamp(0.0, 1.0);
                dist(*r, [p[0] + t * dx, p[1] + t * dy])
            } else {
                dist(*r, p)
            };
            if d > worst {
                worst = d;
                at = i;
            }
        }
        if worst > tol {
            keep[at] = true;
            stack.push((a, at));
            stack.push((at, b));
        }
    }
    out.extend(path.iter().zip(&keep).filter(|(_, k)| **k).map(|(p, _)| *p));
}

/// A closed contour (the last point joins the first) simplified to within
/// `tol` mm: split at its first point and the point farthest from it, each
/// half simplified by [`path`]. `None` when fewer than 3 points remain (the
/// contour was thinner than `tol` everywhere).
pub(crate) fn contour(c: &[[f64; 2]], tol: f64) -> Option<Vec<[f64; 2]>> {
    if c.len() < 3 {
        return None;
    }
    let far = (1..c.len())
        .max_by(|&i, &j| dist(c[0], c[i]).total_cmp(&dist(c[0], c[j])))
        .unwrap_or(0);
    let mut out = Vec::with_capacity(c.len());
    let mut half = Vec::new();
    path(&c[..=far], tol, &mut half);
    out.extend_from_slice(&half[..half.len() - 1]);
    let mut back: Vec<[f64; 2]> = c[far..].to_vec();
    back.push(c[0]);
    path(&back, tol, &mut half);
    out.extend_from_slice(&half[..half.len() - 1]);
    (out.len() >= 3).then_some(out)
}
