//! Measures of a triangle mesh: surface area, signed volume (divergence theorem),
//! centroid, axis-aligned and oriented bounding boxes, and the two ratios the
//! paper reports in section 5.2.
//!
//! * area `A = sum |(b - a) x (c - a)| / 2`
//! * signed volume `V = sum (a - o) . ((b - o) x (c - o)) / 6`, with `o` the AABB
//!   centre (any `o` gives the same value for a closed mesh; the centre keeps the
//!   terms small, so rounding error does not grow with the distance to the origin)
//! * volume centroid `sum V_t (o + a + b + c) / 4 / V` for watertight, consistently
//!   oriented meshes; otherwise (or for a volume below 1e-12 of the AABB's) the
//!   area-weighted surface centroid
//! * `cog_ratio[i] = (centroid[i] - aabb.min[i]) / (aabb.max[i] - aabb.min[i])`: the
//!   paper's "ratio of the centre of gravity to the total length and height"
//!   (71.87%, 51.21%, 48.22% for its hand)
//! * `extent_ratio[i] = extent[i] / max(extent)`: the AABB side ratio the paper
//!   quotes as (0.5308 : 0.6643 : 1)
//!
//! Sums run over fixed blocks of faces in parallel and are added in block order,
//! so the results are the same on every run and thread count.

use super::{Mesh, Obb};
use crate::error::{Error, Result};
use rayon::prelude::*;
use serde::Serialize;

const BLOCK: usize = 1 << 14;

#[inline]
pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
#[inline]
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// Axis-aligned bounding box (file units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Aabb {
    /// Smallest x, y, z.
    pub min: [f64; 3],
    /// Largest x, y, z.
    pub max: [f64; 3],
}

impl Aabb {
    /// The box of `points`; `None` when there are none.
    pub fn of(points: &[[f64; 3]]) -> Option<Aabb> {
        let first = *points.first()?;
        let (min, max) = points
            .par_chunks(BLOCK)
            .map(|c| {
                c.iter().fold((first, first), |(mut lo, mut hi), p| {
                    for i in 0..3 {
                        lo[i] = lo[i].min(p[i]);
                        hi[i] = hi[i].max(p[i]);
                    }
                    (lo, hi)
                })
            })
            .reduce(
                || (first, first),
                |(a, b), (c, d)| {
                    (
                        [a[0].min(c[0]), a[1].min(c[1]), a[2].min(c[2])],
                        [b[0].max(d[0]), b[1].max(d[1]), b[2].max(d[2])],
                    )
                },
            );
        Some(Aabb { min, max })
    }
    /// Side lengths.
    pub fn extent(&self) -> [f64; 3] {
        sub(self.max, self.min)
    }
    /// Centre point.
    pub fn center(&self) -> [f64; 3] {
        [
            0.5 * (self.min[0] + self.max[0]),
            0.5 * (self.min[1] + self.max[1]),
            0.5 * (self.min[2] + self.max[2]),
        ]
    }
    /// Length of the diagonal.
    pub fn diagonal(&self) -> f64 {
        norm(self.extent())
    }
}

/// Everything [`Mesh::measures`] reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Measures {
    /// Surface area (units squared).
    pub area: f64,
    /// Signed volume (units cubed); meaningful for closed meshes.
    pub volume: f64,
    /// Volume centroid (closed meshes) or area-weighted surface centroid.
    pub centroid: [f64; 3],
    /// True when `centroid` is the volume centroid.
    pub centroid_is_volumetric: bool,
    /// Axis-aligned bounding box.
    pub aabb: Aabb,
    /// AABB diagonal length.
    pub diagonal: f64,
    /// Oriented (minimum-volume) bounding box.
    pub obb: Obb,
    /// Centroid position inside the AABB per axis, as a fraction (paper 5.2).
    pub cog_ratio: [f64; 3],
    /// AABB sides divided by the longest side (paper 5.2).
    pub extent_ratio: [f64; 3],
}

impl Measures {
    /// `self` when every value is finite; [`Error::InvalidMesh`] naming the
    /// first that overflowed (coordinates beyond about 1e77 overflow the area,
    /// whose cross products are squared, and the centroid's moments; beyond
    /// about 1e102 the volume).
    pub fn checked(self) -> Result<Measures> {
        let s = &self;
        let fields: [(&str, &[f64]); 11] = [
            ("area", &[s.area]),
            ("volume", &[s.volume]),
            ("centroid", &s.centroid),
            ("aabb", &[s.aabb.min, s.aabb.max].concat()),
            ("diagonal", &[s.diagonal]),
            ("obb center", &s.obb.center),
            ("obb axes", s.obb.axes.as_flattened()),
            ("obb extents", &s.obb.extents),
            ("obb volume", &[s.obb.volume]),
            ("cog ratio", &s.cog_ratio),
            ("extent ratio", &s.extent_ratio),
        ];
        for (what, v) in fields {
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return Err(Error::InvalidMesh(format!(
                    "the mesh's {what} overflows ({x}): its coordinates are too large to measure in f64"
                )));
            }
        }
        Ok(self)
    }
}

/// Unit normal of face `f` (right-hand rule on its corner order); zero for a
/// zero-area face.
pub fn face_normal(p: &[[f64; 3]], f: &[u32; 3]) -> [f64; 3] {
    let a = p[f[0] as usize];
    let n = cross(sub(p[f[1] as usize], a), sub(p[f[2] as usize], a));
    let l = norm(n);
    if l > 0.0 {
        [n[0] / l, n[1] / l, n[2] / l]
    } else {
        [0.0; 3]
    }
}

/// Unit normals of all faces, in face order.
pub fn face_normals(m: &Mesh) -> Vec<[f64; 3]> {
    let p = m.positions();
    m.faces().par_iter().map(|f| face_normal(p, f)).collect()
}

/// Deterministic parallel sum of a per-face quantity of `N` components.
fn sum_faces<const N: usize>(
    faces: &[[u32; 3]],
    g: impl Fn(&[u32; 3]) -> [f64; N] + Sync,
) -> [f64; N] {
    let parts: Vec<[f64; N]> = faces
        .par_chunks(BLOCK)
        .map(|c| {
            let mut s = [0.0; N];
            for f in c {
                let v = g(f);
                for k in 0..N {
                    s[k] += v[k];
                }
            }
            s
        })
        .collect();
    let mut s = [0.0; N];
    for v in parts {
        for k in 0..N {
            s[k] += v[k];
        }
    }
    s
}

/// Total surface area.
pub fn area(p: &[[f64; 3]], faces: &[[u32; 3]]) -> f64 {
    sum_faces(faces, |f| {
        let a = p[f[0] as usize];
        [0.5 * norm(cross(sub(p[f[1] as usize], a), sub(p[f[2] as usize], a)))]
    })[0]
}

fn reference(p: &[[f64; 3]]) -> [f64; 3] {
    Aabb::of(p).map(|b| b.center()).unwrap_or([0.0; 3])
}

/// Signed volume (divergence theorem, tetrahedra to the AABB centre).
pub fn signed_volume(p: &[[f64; 3]], faces: &[[u32; 3]]) -> f64 {
    let o = reference(p);
    sum_faces(faces, |f| {
        let a = sub(p[f[0] as usize], o);
        let b = sub(p[f[1] as usize], o);
        let c = sub(p[f[2] as usize], o);
        [dot(a, cross(b, c)) / 6.0]
    })[0]
}

/// All measures of a mesh. The OBB is computed from the convex hull (see
/// [`super::obb`]). An empty mesh gives zeros.
pub fn measures(m: &Mesh) -> Measures {
    let p = m.positions();
    let faces = m.faces();
    let aabb = Aabb::of(p).unwrap_or(Aabb {
        min: [0.0; 3],
        max: [0.0; 3],
    });
    let o = aabb.center();
    // [area, volume, volume moments (3), area moments (3)]
    let s = sum_faces(faces, |f| {
        let a = sub(p[f[0] as usize], o);
        let b = sub(p[f[1] as usize], o);
        let c = sub(p[f[2] as usize], o);
        let ar = 0.5 * norm(cross(sub(b, a), sub(c, a)));
        let v = dot(a, cross(b, c)) / 6.0;
        [
            ar,
            v,
            v * (a[0] + b[0] + c[0]) / 4.0,
            v * (a[1] + b[1] + c[1]) / 4.0,
            v * (a[2] + b[2] + c[2]) / 4.0,
            ar * (a[0] + b[0] + c[0]) / 3.0,
            ar * (a[1] + b[1] + c[1]) / 3.0,
            ar * (a[2] + b[2] + c[2]) / 3.0,
        ]
    });
    let (area, volume) = (s[0], s[1]);
    let ext = aabb.extent();
    let box_vol = ext[0] * ext[1] * ext[2];
    let v = m.validation();
    let closed = v.watertight && v.consistently_oriented;
    let volumetric = closed && volume.abs() > 1e-12 * box_vol.max(f64::MIN_POSITIVE);
    let centroid = if volumetric {
        [
            o[0] + s[2] / volume,
            o[1] + s[3] / volume,
            o[2] + s[4] / volume,
        ]
    } else if area > 0.0 {
        [o[0] + s[5] / area, o[1] + s[6] / area, o[2] + s[7] / area]
    } else {
        o
    };
    let longest = ext[0].max(ext[1]).max(ext[2]);
    let frac = |i: usize| {
        if ext[i] > 0.0 {
            (centroid[i] - aabb.min[i]) / ext[i]
        } else {
            0.5
        }
    };
    let extent_ratio = if longest > 0.0 {
        [ext[0] / longest, ext[1] / longest, ext[2] / longest]
    } else {
        [0.0; 3]
    };
    Measures {
        area,
        volume,
        centroid,
        centroid_is_volumetric: volumetric,
        aabb,
        diagonal: aabb.diagonal(),
        obb: super::obb::obb_with_aabb(p, &aabb),
        cog_ratio: [frac(0), frac(1), frac(2)],
        extent_ratio,
    }
}

#[cfg(test)]
mod tests {
    use crate::mesh::generate;

    #[test]
    fn box_measures_are_exact() {
        let m = generate::cuboid([2.0, 3.0, 5.0], [10.0, -4.0, 7.0]);
        let s = m.measures();
        assert!((s.volume - 30.0).abs() < 1e-12);
        assert!((s.area - 2.0 * (6.0 + 10.0 + 15.0)).abs() < 1e-12);
        for (c, e) in s.centroid.iter().zip([10.0, -4.0, 7.0]) {
            assert!((c - e).abs() < 1e-12);
        }
        assert!(s.centroid_is_volumetric);
        assert_eq!(s.cog_ratio, [0.5, 0.5, 0.5]);
        assert_eq!(s.extent_ratio, [0.4, 0.6, 1.0]);
        assert!((s.diagonal - (4.0f64 + 9.0 + 25.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn a_flipped_face_falls_back_to_the_surface_centroid() {
        let m = generate::cuboid([1.0, 1.0, 1.0], [0.0; 3]);
        let (p, mut f) = m.into_parts();
        f[0].swap(1, 2);
        let m = crate::Mesh::new(p, f).unwrap();
        let s = m.measures();
        assert!(!s.centroid_is_volumetric);
        // Every face of the cube, flipped or not, is symmetric about the centre.
        assert!(
            s.centroid.iter().all(|c| c.abs() < 1e-15),
            "{:?}",
            s.centroid
        );
    }

    #[test]
    fn volume_does_not_depend_on_where_the_mesh_is() {
        let a = generate::cuboid([1.0, 1.0, 1.0], [0.0, 0.0, 0.0])
            .measures()
            .volume;
        let b = generate::cuboid([1.0, 1.0, 1.0], [1e6, -2e6, 3e6])
            .measures()
            .volume;
        assert!((a - 1.0).abs() < 1e-12 && (b - 1.0).abs() < 1e-9);
    }
}
