//! Oriented bounding box: the paper's OBB, "the bounding box with the minimum
//! volume" (section 4.1).
//!
//! Method (a hull-based search, then a local refinement):
//! 1. the convex hull of the points (`mesh::hull`, parry3d; large inputs are split into blocks
//!    whose hulls are computed in parallel, then the hull of the hull vertices);
//! 2. candidate orientations: the three principal axes of the hull's surface
//!    (area-weighted covariance, so the sampling density of the mesh does not
//!    bias it), and the normals of the distinct hull face planes of largest
//!    area (coplanar facets merge; 128 of them). For a candidate normal the
//!    hull is projected on the orthogonal plane and the minimum-area enclosing
//!    rectangle is found exactly by rotating calipers over the 2D hull's edges
//!    (Freeman and Shapira 1975), giving a box with one face flush with that
//!    hull face;
//! 3. the smallest candidate box is refined by coordinate descent over small
//!    rotations about its own axes (steps from 2 degrees down to 1e-4 degrees).
//!
//! The result is exact when a minimal box has a face flush with a hull face
//! (always true in 2D, and for most shapes in 3D; O'Rourke's exact algorithm only
//! requires two adjacent faces flush with hull *edges*), and is never larger than
//! the PCA box. Degenerate inputs (all points on a plane, a line or a point) get a
//! box with zero extents along the missing directions.

use crate::mesh::hull::hull_of_many;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;
use serde::Serialize;

/// An oriented box.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Obb {
    /// Centre (file units).
    pub center: [f64; 3],
    /// Unit axes, one per row, right-handed, sorted by decreasing extent.
    pub axes: [[f64; 3]; 3],
    /// Full side lengths along `axes` (not half-lengths), decreasing.
    pub extents: [f64; 3],
    /// `extents[0] * extents[1] * extents[2]`.
    pub volume: f64,
}

type V3 = Vector3<f64>;

/// Convex hull of `points` ([`hull_of_many`]): vertices and triangles. Large
/// inputs are filtered and split into blocks whose hulls are taken in
/// parallel. `None` for degenerate (flat) inputs.
fn hull_points(points: &[[f64; 3]]) -> Option<(Vec<V3>, Vec<[usize; 3]>)> {
    let h = hull_of_many(points)?;
    Some((
        h.vertices
            .iter()
            .map(|p| V3::new(p[0], p[1], p[2]))
            .collect(),
        h.faces
            .iter()
            .map(|t| [t[0] as usize, t[1] as usize, t[2] as usize])
            .collect(),
    ))
}

/// Normals closer than this (unit vectors) count as one plane in [`corners`].
const CORNER_TOLERANCE: f64 = 1e-5;

/// Hull vertices that are corners: a vertex inside a flat region of the hull
/// (all its faces share one normal, to [`CORNER_TOLERANCE`]) cannot touch a box
/// without a corner touching too, so the search runs over corners only; the
/// final extents are measured over every input point, so the box still
/// encloses all points exactly.
fn corners(hull: &[V3], tris: &[[usize; 3]]) -> Vec<V3> {
    let mut first: Vec<Option<V3>> = vec![None; hull.len()];
    let mut corner = vec![false; hull.len()];
    for t in tris {
        let n = (hull[t[1]] - hull[t[0]]).cross(&(hull[t[2]] - hull[t[0]]));
        let l = n.norm();
        if l == 0.0 {
            continue;
        }
        let n = n / l;
        for &i in t {
            match first[i] {
                None => first[i] = Some(n),
                Some(m) => {
                    if (m - n).norm() > CORNER_TOLERANCE {
                        corner[i] = true
                    }
                }
            }
        }
    }
    hull.iter()
        .zip(&corner)
        .filter(|(_, &c)| c)
        .map(|(p, _)| *p)
        .collect()
}

/// Extents of `pts` along the rows of `r`: (min, max) per axis.
fn span(pts: &[V3], r: &Matrix3<f64>) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in pts {
        let q = r * p;
        for i in 0..3 {
            lo[i] = lo[i].min(q[i]);
            hi[i] = hi[i].max(q[i]);
        }
    }
    (lo, hi)
}

fn volume_of(pts: &[V3], r: &Matrix3<f64>) -> f64 {
    let (lo, hi) = span(pts, r);
    (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2])
}

/// An orthonormal basis with `n` as third row.
fn frame(n: V3) -> Matrix3<f64> {
    let n = n.normalize();
    let a = if n.x.abs() < 0.9 { V3::x() } else { V3::y() };
    let u = n.cross(&a).normalize();
    let w = n.cross(&u);
    Matrix3::from_rows(&[u.transpose(), w.transpose(), n.transpose()])
}

/// 2D convex hull (Andrew's monotone chain), counter-clockwise.
pub(crate) fn hull2(mut p: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cr = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut h: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    // Lower hull, then upper hull; `floor` keeps the upper pass off the lower one.
    for (pass, floor) in [(0, 2usize), (1, 0)] {
        let floor = if pass == 0 { floor } else { h.len() + 1 };
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev().skip(1))
        };
        for &q in iter {
            while h.len() >= floor && cr(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
                h.pop();
            }
            h.push(q);
        }
    }
    h.pop();
    h
}

/// Minimum-area rectangle around a convex polygon `h` (counter-clockwise, no
/// repeated points): the angle of its first side. Rotating calipers: for each
/// hull edge, the farthest point from it and the extreme points along it advance
/// monotonically around the polygon, so the whole search is O(h).
fn min_rect_angle(h: &[[f64; 2]]) -> f64 {
    let n = h.len();
    if n < 3 {
        return match h {
            [a, b] => (b[1] - a[1]).atan2(b[0] - a[0]),
            _ => 0.0,
        };
    }
    let dotp = |a: [f64; 2], u: [f64; 2]| a[0] * u[0] + a[1] * u[1];
    let mut best = (f64::INFINITY, 0.0);
    // Indices of the support points: max along u, max along the inward normal,
    // min along u.
    let (mut right, mut top, mut left) = (1usize, 1usize, 1usize);
    for i in 0..n {
        let a = h[i];
        let b = h[(i + 1) % n];
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let l = (dx * dx + dy * dy).sqrt();
        if l == 0.0 {
            continue;
        }
        let u = [dx / l, dy / l];
        let v = [-u[1], u[0]]; // inward (polygon is counter-clockwise)
        if i == 0 {
            right = i + 1;
        }
        while dotp(h[(right + 1) % n], u) > dotp(h[right % n], u) {
            right += 1;
        }
        if i == 0 {
            top = right;
        }
        while dotp(h[(top + 1) % n], v) > dotp(h[top % n], v) {
            top += 1;
        }
        if i == 0 {
            left = top;
        }
        while dotp(h[(left + 1) % n], u) < dotp(h[left % n], u) {
            left += 1;
        }
        let width = dotp(h[right % n], u) - dotp(h[left % n], u);
        let height = dotp(h[top % n], v) - dotp(a, v);
        let area = width * height;
        if area < best.0 {
            best = (area, u[1].atan2(u[0]));
        }
    }
    best.1
}

/// Reference O(h^2) search, for tests.
#[cfg(test)]
fn min_rect_area_brute(h: &[[f64; 2]]) -> f64 {
    let mut best = f64::INFINITY;
    for i in 0..h.len() {
        let (a, b) = (h[i], h[(i + 1) % h.len()]);
        let l = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let u = [(b[0] - a[0]) / l, (b[1] - a[1]) / l];
        let (mut lo, mut hi, mut top) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
        for q in h {
            let su = (q[0] - a[0]) * u[0] + (q[1] - a[1]) * u[1];
            let sv = -(q[0] - a[0]) * u[1] + (q[1] - a[1]) * u[0];
            lo = lo.min(su);
            hi = hi.max(su);
            top = top.max(sv);
        }
        best = best.min((hi - lo) * top);
    }
    best
}

/// The box for a candidate normal `n`: rotating calipers in the plane ⟂ n.
fn box_for_normal(pts: &[V3], n: V3) -> Matrix3<f64> {
    let f = frame(n);
    let p2: Vec<[f64; 2]> = pts
        .iter()
        .map(|p| {
            let q = f * p;
            [q.x, q.y]
        })
        .collect();
    let t = min_rect_angle(&hull2(p2));
    let (s, c) = t.sin_cos();
    let u = f.row(0).transpose() * c + f.row(1).transpose() * s;
    let w = f.row(2).transpose().cross(&u);
    Matrix3::from_rows(&[u.transpose(), w.transpose(), f.row(2).clone_owned()])
}

fn rot(axis: usize, a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    match axis {
        0 => Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c),
        1 => Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c),
        _ => Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0),
    }
}

/// The oriented bounding box of `points` (see the module docs).
///
/// Coordinates of any finite size are handled: when the points' spread is
/// outside 2^-500 .. 2^500 the search runs on a copy translated to the AABB
/// centre and scaled by a power of two (exact), so squares and cubes cannot
/// overflow; the volume itself may still be `inf` for boxes over ~1e308.
pub fn obb(points: &[[f64; 3]]) -> Obb {
    match super::Aabb::of(points) {
        Some(aabb) => obb_with_aabb(points, &aabb),
        None => obb_with_aabb(
            points,
            &super::Aabb {
                min: [0.0; 3],
                max: [0.0; 3],
            },
        ),
    }
}

/// [`obb`] for callers that already hold the points' AABB (saves a pass).
pub(crate) fn obb_with_aabb(points: &[[f64; 3]], aabb: &super::Aabb) -> Obb {
    if points.is_empty() {
        return Obb {
            center: [0.0; 3],
            axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            extents: [0.0; 3],
            volume: 0.0,
        };
    }
    // Half the largest side, computed without overflow.
    let c = [
        0.5 * aabb.min[0] + 0.5 * aabb.max[0],
        0.5 * aabb.min[1] + 0.5 * aabb.max[1],
        0.5 * aabb.min[2] + 0.5 * aabb.max[2],
    ];
    let m = (0..3)
        .map(|i| (aabb.max[i] - c[i]).max(c[i] - aabb.min[i]))
        .fold(0.0f64, f64::max);
    let (lo, hi) = (2f64.powi(-500), 2f64.powi(500));
    if m > 0.0 && !(lo..=hi).contains(&m) {
        let k = m.log2().ceil() as i32;
        // Two steps so that neither factor over- or underflows.
        let (s1, s2) = (2f64.powi(-k / 2), 2f64.powi(-(k - k / 2)));
        let scaled: Vec<[f64; 3]> = points
            .par_iter()
            .map(|p| {
                [
                    (p[0] - c[0]) * s1 * s2,
                    (p[1] - c[1]) * s1 * s2,
                    (p[2] - c[2]) * s1 * s2,
                ]
            })
            .collect();
        // The scaled copy is centred on the origin.
        let b = obb_unscaled(&scaled, [0.0; 3]);
        let unscale = |x: f64| x / s1 / s2;
        let center = [
            c[0] + unscale(b.center[0]),
            c[1] + unscale(b.center[1]),
            c[2] + unscale(b.center[2]),
        ];
        let extents = b.extents.map(unscale);
        return Obb {
            center,
            axes: b.axes,
            extents,
            volume: extents[0] * extents[1] * extents[2],
        };
    }
    // Points of moderate spread far from the origin (coordinates near f64's
    // limit): the search's sums (hull centroid, covariance) would overflow on
    // the raw coordinates, so it runs on the points relative to their centre,
    // which the spread keeps small.
    let far = aabb
        .min
        .iter()
        .chain(&aabb.max)
        .any(|v| v.abs() > 2f64.powi(900));
    if far {
        let rel: Vec<[f64; 3]> = points
            .par_iter()
            .map(|p| [p[0] - c[0], p[1] - c[1], p[2] - c[2]])
            .collect();
        let b = obb_unscaled(&rel, [0.0; 3]);
        return Obb {
            center: [c[0] + b.center[0], c[1] + b.center[1], c[2] + b.center[2]],
            ..b
        };
    }
    obb_unscaled(points, c)
}

/// The search on points of moderate spread; `o` is their AABB centre.
fn obb_unscaled(points: &[[f64; 3]], o: [f64; 3]) -> Obb {
    let (hull, tris) = match hull_points(points) {
        // parry3d can return a hull with fewer than 4 vertices for needle-like
        // or collinear input; then search over the points themselves.
        Some(ht) if ht.0.len() >= 4 => ht,
        _ => (
            points.iter().map(|p| V3::new(p[0], p[1], p[2])).collect(),
            Vec::new(),
        ),
    };
    // Extents are measured over the hull's corners only.
    let pts = match corners(&hull, &tris) {
        c if c.len() >= 4 => c,
        _ => hull.clone(),
    };
    // Area-weighted covariance of the hull surface (vertex covariance if no hull).
    let mut cov = Matrix3::zeros();
    let mut mean = V3::zeros();
    if !tris.is_empty() {
        let mut total = 0.0;
        for t in &tris {
            let (a, b, c) = (hull[t[0]], hull[t[1]], hull[t[2]]);
            let ar = 0.5 * (b - a).cross(&(c - a)).norm();
            total += ar;
            mean += ar * (a + b + c) / 3.0;
        }
        mean /= total.max(f64::MIN_POSITIVE);
        for t in &tris {
            let (a, b, c) = (hull[t[0]] - mean, hull[t[1]] - mean, hull[t[2]] - mean);
            let ar = 0.5 * (b - a).cross(&(c - a)).norm();
            // Exact second moment of a triangle: (sum of outer products + outer of sum) / 12.
            let s = a + b + c;
            cov += ar / 12.0
                * (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose());
        }
    } else {
        for p in &hull {
            mean += p;
        }
        mean /= hull.len() as f64;
        for p in &hull {
            let d = p - mean;
            cov += d * d.transpose();
        }
    }
    let eig = cov.symmetric_eigen();
    let mut best_r = eig.eigenvectors.transpose();
    let mut best_v = volume_of(&pts, &best_r);
    // Candidate normals: PCA axes, then distinct hull face normals by decreasing
    // total area (coplanar facets merge), at most MAX_CANDIDATES of them (on the
    // real meshes in the test data 64 already give the same box after refinement).
    const MAX_CANDIDATES: usize = 128;
    let mut normals: Vec<V3> = (0..3)
        .map(|i| eig.eigenvectors.column(i).clone_owned())
        .collect();
    let mut by_dir: hashbrown::HashMap<(i64, i64, i64), (f64, V3)> = hashbrown::HashMap::new();
    for t in &tris {
        let (a, b, c) = (hull[t[0]], hull[t[1]], hull[t[2]]);
        let n = (b - a).cross(&(c - a));
        let l = n.norm();
        if l == 0.0 {
            continue;
        }
        let mut n = n / l;
        // n and -n give the same box.
        if n.x < 0.0 || (n.x == 0.0 && (n.y < 0.0 || (n.y == 0.0 && n.z < 0.0))) {
            n = -n;
        }
        let key = (
            (n.x * 1e6).round() as i64,
            (n.y * 1e6).round() as i64,
            (n.z * 1e6).round() as i64,
        );
        by_dir.entry(key).or_insert((0.0, n)).0 += l;
    }
    let mut dirs: Vec<(f64, V3)> = by_dir.into_values().collect();
    dirs.sort_by(|a, b| {
        b.0.total_cmp(&a.0)
            .then(a.1.x.total_cmp(&b.1.x))
            .then(a.1.y.total_cmp(&b.1.y))
    });
    normals.extend(dirs.iter().take(MAX_CANDIDATES).map(|d| d.1));
    if let Some((v, r)) = normals
        .par_iter()
        .map(|&n| {
            let r = box_for_normal(&pts, n);
            (volume_of(&pts, &r), r)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
    {
        if v < best_v {
            best_v = v;
            best_r = r;
        }
    }
    // Local refinement by small rotations about the box's own axes, at most
    // MAX_ROUNDS rounds: a nearly flat set can keep shrinking by tiny
    // amounts at one step for ever (a fuzzed 15 KB STL ran for minutes).
    const MAX_ROUNDS: usize = 4096;
    let mut step = 2.0f64.to_radians();
    let mut rounds = 0;
    while step > 1e-6 && rounds < MAX_ROUNDS {
        rounds += 1;
        let mut improved = false;
        for axis in 0..3 {
            for sgn in [1.0, -1.0] {
                let r = rot(axis, sgn * step) * best_r;
                let v = volume_of(&pts, &r);
                if v < best_v * (1.0 - 1e-15) {
                    best_v = v;
                    best_r = r;
                    improved = true;
                }
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
    // The final extents are taken over every input point, not the hull: a hull
    // that lost a vertex to rounding (needle-like inputs) cannot make the box
    // miss a point.
    // Projections are taken relative to the AABB centre `o`, so a small mesh far
    // from the origin keeps its precision.
    let (lo, hi) = points
        .par_chunks(1 << 14)
        .map(|c| {
            let v: Vec<V3> = c
                .iter()
                .map(|p| V3::new(p[0] - o[0], p[1] - o[1], p[2] - o[2]))
                .collect();
            span(&v, &best_r)
        })
        .reduce(
            || ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
            |(a, b), (c, d)| {
                (
                    [a[0].min(c[0]), a[1].min(c[1]), a[2].min(c[2])],
                    [b[0].max(d[0]), b[1].max(d[1]), b[2].max(d[2])],
                )
            },
        );
    let mut order = [0usize, 1, 2];
    let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    order.sort_by(|&a, &b| ext[b].total_cmp(&ext[a]));
    let mid = V3::new(
        0.5 * (lo[0] + hi[0]),
        0.5 * (lo[1] + hi[1]),
        0.5 * (lo[2] + hi[2]),
    );
    let center = best_r.transpose() * mid + V3::from(o);
    let mut axes = [[0.0; 3]; 3];
    for (k, &i) in order.iter().enumerate() {
        let a = best_r.row(i);
        axes[k] = [a[0], a[1], a[2]];
    }
    // Right-handed: third axis = first x second.
    let a0 = V3::from(axes[0]);
    let a1 = V3::from(axes[1]);
    let a2 = a0.cross(&a1);
    axes[2] = [a2.x, a2.y, a2.z];
    let extents = [ext[order[0]], ext[order[1]], ext[order[2]]];
    Obb {
        center: [center.x, center.y, center.z],
        axes,
        extents,
        volume: extents[0] * extents[1] * extents[2],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rotated_box(dims: [f64; 3], r: Matrix3<f64>, t: V3) -> Vec<[f64; 3]> {
        let mut out = Vec::new();
        for i in 0..8 {
            let p = V3::new(
                if i & 1 == 0 { -0.5 } else { 0.5 } * dims[0],
                if i & 2 == 0 { -0.5 } else { 0.5 } * dims[1],
                if i & 4 == 0 { -0.5 } else { 0.5 } * dims[2],
            );
            let q = r * p + t;
            out.push([q.x, q.y, q.z]);
        }
        out
    }

    #[test]
    fn recovers_a_rotated_box() {
        let r = rot(2, 0.3) * rot(0, 0.7) * rot(1, -0.2);
        let pts = rotated_box([4.0, 2.0, 1.0], r, V3::new(3.0, -1.0, 2.0));
        let b = obb(&pts);
        assert!((b.volume - 8.0).abs() < 1e-9, "{b:?}");
        for (e, w) in b.extents.iter().zip([4.0, 2.0, 1.0]) {
            assert!((e - w).abs() < 1e-9);
        }
        for (c, w) in b.center.iter().zip([3.0, -1.0, 2.0]) {
            assert!((c - w).abs() < 1e-9);
        }
        let a = r.column(0);
        let dotp = a[0] * b.axes[0][0] + a[1] * b.axes[0][1] + a[2] * b.axes[0][2];
        assert!((dotp.abs() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn rotating_calipers_match_the_brute_force_search() {
        // Points on an irregular convex curve.
        let pts: Vec<[f64; 2]> = (0..97)
            .map(|i| {
                let t = i as f64 * 0.0647;
                [3.0 * t.cos() + 0.3 * (3.0 * t).sin(), 1.2 * t.sin()]
            })
            .collect();
        let h = hull2(pts);
        let t = min_rect_angle(&h);
        let u = [t.cos(), t.sin()];
        let (mut lo, mut hi, mut vlo, mut vhi) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for q in &h {
            let su = q[0] * u[0] + q[1] * u[1];
            let sv = -q[0] * u[1] + q[1] * u[0];
            lo = lo.min(su);
            hi = hi.max(su);
            vlo = vlo.min(sv);
            vhi = vhi.max(sv);
        }
        let area = (hi - lo) * (vhi - vlo);
        assert!((area - min_rect_area_brute(&h)).abs() < 1e-9 * area);
    }

    #[test]
    fn large_inputs_take_the_filtered_chunked_path_and_stay_exact() {
        // 300k points inside a rotated 4 x 2 x 1 box plus its corners: well past
        // the size where the Akl-Toussaint filter and block hulls kick in.
        let r = rot(2, -0.4) * rot(1, 0.9) * rot(0, 0.25);
        let t = V3::new(-5.0, 7.0, 1.0);
        let mut pts = rotated_box([4.0, 2.0, 1.0], r, t);
        let mut state = 0x2545F4914F6CDD1Du64;
        let mut unit = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for _ in 0..300_000 {
            let q = r * V3::new(4.0 * unit(), 2.0 * unit(), unit()) + t;
            pts.push([q.x, q.y, q.z]);
        }
        let b = obb(&pts);
        assert!((b.volume - 8.0).abs() < 1e-9, "{b:?}");
        for (e, w) in b.extents.iter().zip([4.0, 2.0, 1.0]) {
            assert!((e - w).abs() < 1e-9);
        }
    }

    #[test]
    fn huge_and_tiny_coordinates_give_finite_boxes() {
        for scale in [1e300, 1e-300] {
            let pts: Vec<[f64; 3]> =
                rotated_box([4.0, 2.0, 1.0], rot(2, 0.3), V3::new(1.0, 2.0, 3.0))
                    .iter()
                    .map(|p| [p[0] * scale, p[1] * scale, p[2] * scale])
                    .collect();
            let b = obb(&pts);
            for (e, w) in b.extents.iter().zip([4.0, 2.0, 1.0]) {
                assert!((e / scale - w).abs() < 1e-9, "{scale}: {b:?}");
            }
            assert!((b.center[2] / scale - 3.0).abs() < 1e-9);
        }
        // 1e308 on one axis: extents are finite, the volume may not be.
        let b = obb(&[[1e308, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]]);
        assert!(
            b.extents.iter().all(|e| e.is_finite() && *e >= 0.0),
            "{b:?}"
        );
    }

    #[test]
    fn a_small_mesh_far_from_the_origin_is_enclosed() {
        let m = crate::mesh::generate::uv_sphere(3e-3, 12, 24);
        let pts: Vec<[f64; 3]> = m
            .positions()
            .iter()
            .map(|p| [p[0] + 1e12, p[1] - 1e12, p[2] + 1e12])
            .collect();
        let b = obb(&pts);
        for p in &pts {
            for (k, a) in b.axes.iter().enumerate() {
                let d: f64 = (0..3).map(|i| (p[i] - b.center[i]) * a[i]).sum();
                // The centre itself is only representable to ~1e-4 at 1e12.
                assert!(
                    d.abs() <= 0.5 * b.extents[k] + 2e-4,
                    "{d} vs {}",
                    b.extents[k]
                );
            }
        }
    }

    #[test]
    fn a_dense_convex_mesh_is_fast_and_enclosed() {
        // 180k vertices, all on the hull: the hull input is capped.
        let m = crate::mesh::generate::uv_sphere(1.0, 300, 600);
        let b = obb(m.positions());
        assert!(b.extents.iter().all(|e| (e - 2.0).abs() < 1e-3), "{b:?}");
    }

    #[test]
    fn hull2_of_square_with_inner_point() {
        let h = hull2(vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.5, 0.5],
            [0.5, 0.0],
        ]);
        assert_eq!(h.len(), 4);
    }
}
