//! Convex hulls of point sets in 3D: the one wrapper of parry3d's quickhull
//! that the oriented box ([`crate::mesh::obb`]), the enclosing ellipsoid
//! ([`crate::grasp::ellipsoid`], Eq 5-6: only hull vertices can touch it) and
//! the flexible grasping space ([`crate::grasp::space`], the hull of the
//! swept ellipsoids) share, and the Akl–Toussaint prefilter that drops
//! points which cannot be hull vertices before the hull is taken.
//!
//! The prefilter: the points extreme along a set of directions
//! ([`crate::mesh::directions`]) span a polytope inside the hull; a point
//! strictly inside it (by more than a relative 1e-9) is not a hull vertex.
//! It is exact (only interior points go) and costs one pass for the extremes
//! and one for the plane tests.

use super::directions::{extremes, sphere_directions};
use super::Mesh;
use crate::error::Result;
use nalgebra::Vector3;
use parry3d_f64::transformation::ConvexHullError;
use rayon::prelude::*;

type V3 = Vector3<f64>;

/// A convex hull as parry3d returns it: the hull vertices (input units) and
/// triangles indexing them.
#[derive(Debug, Clone)]
pub(crate) struct Hull {
    /// Hull vertices.
    pub vertices: Vec<[f64; 3]>,
    /// Triangles, three indices into `vertices` each.
    pub faces: Vec<[u32; 3]>,
}

/// Convex hull of `points` by parry3d's quickhull. Flat or degenerate inputs
/// may give fewer than 4 faces (or none); callers decide what that means.
pub(crate) fn convex_hull(points: &[[f64; 3]]) -> std::result::Result<Hull, ConvexHullError> {
    let ps: Vec<HullPoint> = points
        .iter()
        .map(|p| HullPoint::new(p[0], p[1], p[2]))
        .collect();
    convex_hull_of(&ps)
}

/// A point as parry3d's hull takes it.
pub(crate) type HullPoint = parry3d_f64::math::Vector3;

/// [`convex_hull`] of points already in parry3d's type: for a large set
/// built only to be hulled (the grasp space's), so it is not copied again.
pub(crate) fn convex_hull_of(points: &[HullPoint]) -> std::result::Result<Hull, ConvexHullError> {
    let (v, faces) = parry3d_f64::transformation::try_convex_hull(points)?;
    Ok(Hull {
        vertices: v.iter().map(|p| [p.x, p.y, p.z]).collect(),
        faces,
    })
}

impl Hull {
    /// The hull as a closed mesh with outward triangles (parry's winding
    /// flipped when the signed volume comes out negative).
    pub fn into_outward_mesh(self) -> Result<Mesh> {
        let Hull {
            vertices,
            mut faces,
        } = self;
        let m = Mesh::new(vertices.clone(), faces.clone())?;
        if m.measures().volume < 0.0 {
            for t in &mut faces {
                t.swap(1, 2);
            }
            return Mesh::new(vertices, faces);
        }
        Ok(m)
    }
}

/// Akl–Toussaint: indices of the points (in input order) not strictly inside
/// the polytope spanned by the points extreme along `dirs` (a relative margin
/// of 1e-9 keeps every point on its boundary). `None` when the polytope is
/// degenerate (its hull fails or has fewer than 4 face planes).
pub(crate) fn polytope_filter(points: &[[f64; 3]], dirs: &[V3]) -> Option<Vec<usize>> {
    let ext: Vec<[f64; 3]> = extremes(points, dirs).iter().map(|&i| points[i]).collect();
    let hull = convex_hull(&ext).ok()?;
    if hull.faces.len() < 4 {
        return None;
    }
    let scale = ext
        .iter()
        .map(|p| p[0].abs().max(p[1].abs()).max(p[2].abs()))
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    // Outward planes n . x <= c of the polytope, with a safety margin.
    let planes: Vec<(V3, f64)> = hull
        .faces
        .iter()
        .filter_map(|t| {
            let v = |k: usize| V3::from(hull.vertices[t[k] as usize]);
            let (a, b, c) = (v(0), v(1), v(2));
            let n = (b - a).cross(&(c - a));
            let l = n.norm();
            (l > 0.0).then(|| (n / l, (n / l).dot(&a) - 1e-9 * scale))
        })
        .collect();
    if planes.len() < 4 {
        return None;
    }
    // The largest ball about the origin inside all planes: a one-test reject.
    let r_in = planes.iter().map(|(_, c)| *c).fold(f64::INFINITY, f64::min);
    let r2 = if r_in > 0.0 { r_in * r_in } else { -1.0 };
    Some(
        points
            .par_iter()
            .enumerate()
            .filter(|(_, p)| {
                p[0] * p[0] + p[1] * p[1] + p[2] * p[2] >= r2
                    && planes
                        .iter()
                        .any(|(n, c)| n.x * p[0] + n.y * p[1] + n.z * p[2] > *c)
            })
            .map(|(i, _)| i)
            .collect(),
    )
}

/// [`polytope_filter`] as points: the survivors, or all of `points` when the
/// polytope is degenerate.
pub(crate) fn prefiltered(points: &[[f64; 3]], dirs: &[V3]) -> Vec<[f64; 3]> {
    match polytope_filter(points, dirs) {
        Some(keep) => keep.iter().map(|&i| points[i]).collect(),
        None => points.to_vec(),
    }
}

/// Most points one quickhull call sees in [`hull_of_many`]: parry's hull
/// costs grow much faster than linearly when most points are on the hull (a
/// dense sphere: 0.6 s for 80k points, 67 s for 720k).
pub(crate) const HULL_CHUNK: usize = 30_000;

/// The hull of a large point set for a search that the hull only steers (the
/// oriented box). Inputs over `2 * HULL_CHUNK` points are prefiltered (26
/// then 200 directions; exact); more than [`HULL_CHUNK`] survivors are hulled
/// in parallel blocks (exact: the hull of the blocks' hull vertices is the
/// hull of all), and only if still too many, evenly strided (then the result
/// is the hull of a subset). `None` when the hull fails or has no face.
pub(crate) fn hull_of_many(points: &[[f64; 3]]) -> Option<Hull> {
    let stride = |v: Vec<[f64; 3]>, cap: usize| -> Vec<[f64; 3]> {
        if v.len() <= cap {
            return v;
        }
        let step = v.len().div_ceil(cap);
        v.into_iter().step_by(step).collect()
    };
    let mut cand: Vec<[f64; 3]> = if points.len() > 2 * HULL_CHUNK {
        // A coarse polytope first (cheap per point), then a finer one on the
        // survivors.
        prefiltered(
            &prefiltered(points, &sphere_directions(26)),
            &sphere_directions(200),
        )
    } else {
        points.to_vec()
    };
    if cand.len() > HULL_CHUNK {
        cand = stride(cand, 8 * HULL_CHUNK)
            .par_chunks(HULL_CHUNK)
            .flat_map_iter(|c| match convex_hull(c) {
                Ok(h) => h.vertices,
                Err(_) => c.to_vec(),
            })
            .collect();
        cand = stride(cand, HULL_CHUNK);
    }
    let hull = convex_hull(&cand).ok()?;
    if hull.faces.is_empty() {
        return None;
    }
    Some(hull)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The corners of a cube and points strictly inside it.
    fn cube_with_inside(n: usize) -> Vec<[f64; 3]> {
        let mut p = Vec::new();
        for x in [-1.0, 1.0] {
            for y in [-1.0, 1.0] {
                for z in [-1.0, 1.0] {
                    p.push([x, y, z]);
                }
            }
        }
        for k in 0..n {
            let t = (k as f64 + 0.5) / n as f64;
            p.push([0.3 * (2.0 * t - 1.0), 0.2 * t, -0.1 * t]);
        }
        p
    }

    #[test]
    fn hull_of_a_cube_is_its_corners_and_encloses_volume_8() {
        let h = convex_hull(&cube_with_inside(100)).unwrap();
        assert_eq!(h.vertices.len(), 8);
        let m = h.into_outward_mesh().unwrap();
        assert!((m.measures().volume - 8.0).abs() < 1e-12);
    }

    #[test]
    fn the_prefilter_keeps_the_corners_and_drops_the_inside() {
        let p = cube_with_inside(1000);
        let keep = polytope_filter(&p, &sphere_directions(26)).unwrap();
        assert_eq!(keep, (0..8).collect::<Vec<_>>());
        // A flat set spans no polytope with an inside: every point stays.
        let flat: Vec<[f64; 3]> = (0..50).map(|k| [k as f64, (k * k) as f64, 0.0]).collect();
        assert_eq!(prefiltered(&flat, &sphere_directions(26)), flat);
    }

    #[test]
    fn a_large_input_is_hulled_to_its_corners() {
        let p = cube_with_inside(3 * HULL_CHUNK);
        let h = hull_of_many(&p).unwrap();
        let mut v = h.vertices.clone();
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let mut corners = p[..8].to_vec();
        corners.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert_eq!(v, corners);
    }
}
