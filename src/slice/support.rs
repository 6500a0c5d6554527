//! Vertical support columns under overhangs (paper Fig 8b and section 5.2).
//!
//! The paper reports, for a model with supports, the number of columns
//! ("size(mass_center,1)"), how many reach the bed ("bottom" supports) and how
//! many land on the model ("non-bottom"), and the max / min / mean / median /
//! sum of their lengths along z. This module computes exactly those.
//!
//! **Overhangs.** With a facet's outward unit normal `n`, its surface angle
//! from vertical `phi` is given by `sin phi = -n_z` (0 for a vertical wall, 90
//! degrees for a face looking straight down, negative for faces looking up).
//! A facet overhangs when `phi` exceeds the threshold `alpha`
//! ([`SupportSettings::threshold_deg`], default 45 degrees, Cura's "support
//! overhang angle" convention), that is when `-n_z > sin(alpha)`. Not
//! overhangs: zero-area facets (as [`Validation::degenerate_faces`] counts
//! them), facets lying on the bed (all three corners within the tolerance
//! below of the bed height), and facets whose centroid is not above the bed
//! (at or under it, nothing can hold them up).
//!
//! **Orientation.** Normals must point outward. A closed, consistently
//! oriented mesh whose signed volume is negative ([`Validation::inward`]) has
//! its normals flipped; a mesh with inconsistently oriented edges is refused.
//! An open but consistently oriented mesh is taken as it is given (outward).
//!
//! **Columns.** One per overhang facet, from its centroid straight down
//! (`-z`). The first facet of the model the vertical line meets below the
//! centroid ends it: a *non-bottom* column. If none is met above the bed
//! (hits within the tolerance of the bed count as the bed), the column is a
//! *bottom* column and ends on the bed. The facet itself is ignored, and so
//! are hits closer than the tolerance, except on an upward-facing facet: then
//! the overhang rests on the model (two touching bodies) and needs no column.
//! Length = centroid z - end z (mm).
//!
//! The line test is exact in the sense that matters for leaks: a point on an
//! edge shared by two facets whose projections lie on either side of it
//! belongs to exactly one of them (the edge function is evaluated with the
//! edge's endpoints in a canonical order, and ties go to the facet on the
//! edge's positive side), so columns do not slip through the seams of a mesh.
//! Facets whose projection onto the xy plane has zero area (vertical walls)
//! never end a column.
//!
//! Tolerance: `1e-6` times the diagonal of the model's bounding box (0.1
//! micrometre on a 100 mm part).
//!
//! Cost: a BVH of the facets (parry3d, binned SAH build, O(F log F)), then
//! one ray per overhang facet in parallel (about O(log F) each), and a sort of
//! the lengths for the median: no step is quadratic in the facet count.
//!
//! [`Validation::degenerate_faces`]: crate::mesh::Validation::degenerate_faces
//! [`Validation::inward`]: crate::mesh::Validation::inward

use parry3d_f64::bounding_volume::Aabb as PAabb;
use parry3d_f64::math::Vector as PV;
use parry3d_f64::partitioning::{Bvh, BvhBuildStrategy, BvhNode};
use parry3d_f64::query::Ray;
use rayon::prelude::*;
use serde::Serialize;

use super::Slices;
use crate::mesh::measure::{cross, norm, sub};
use crate::mesh::{validate::zero_area, Aabb, Mesh};
use crate::{Error, Result};

/// Tolerance relative to the model's bounding-box diagonal (see the module
/// documentation).
pub const TOLERANCE: f64 = 1e-6;

/// Settings of [`supports`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupportSettings {
    /// Overhang threshold `alpha` (degrees from vertical, strictly between 0
    /// and 90): facets with `-n_z > sin(alpha)` get a column. Default 45.
    pub threshold_deg: f64,
    /// Height of the bed (mm); `None` (the default) puts it at the model's
    /// lowest z.
    pub bed_z: Option<f64>,
}

impl Default for SupportSettings {
    fn default() -> Self {
        SupportSettings {
            threshold_deg: 45.0,
            bed_z: None,
        }
    }
}

impl SupportSettings {
    /// Check the settings: a threshold strictly between 0 and 90 degrees, a
    /// finite bed height (mm); the error is an [`Error::InvalidSetting`]
    /// naming the field (`threshold_deg`, `bed_z`). [`supports`] calls it
    /// first.
    pub fn validate(&self) -> Result<()> {
        let alpha = self.threshold_deg;
        if !(alpha > 0.0 && alpha < 90.0) {
            return Err(Error::setting(
                "threshold_deg",
                format!("support threshold_deg {alpha} must be strictly between 0 and 90 degrees"),
            ));
        }
        if let Some(b) = self.bed_z {
            if !b.is_finite() {
                return Err(Error::setting(
                    "bed_z",
                    format!("support bed_z {b} must be finite"),
                ));
            }
        }
        Ok(())
    }
}

/// One vertical support column.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Column {
    /// Upper end: the overhang facet's centroid (x, y, z in mm).
    pub top: [f64; 3],
    /// z of the lower end (mm): the bed, or the facet of the model it lands on.
    pub bottom_z: f64,
    /// Index of the overhang facet in the mesh's face list.
    pub face: u32,
    /// True for a bottom column (it reaches the bed), false for one that
    /// lands on the model.
    pub on_bed: bool,
}

impl Column {
    /// Length along z (mm): `top[2] - bottom_z`, positive.
    pub fn length(&self) -> f64 {
        self.top[2] - self.bottom_z
    }
}

/// Statistics of the column lengths (mm). All zero when there are no columns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct LengthStats {
    /// Shortest column.
    pub min: f64,
    /// Longest column.
    pub max: f64,
    /// Mean length.
    pub mean: f64,
    /// Median length; for an even count, the mean of the two middle values.
    pub median: f64,
    /// Total length of all columns.
    pub sum: f64,
}

impl LengthStats {
    /// The statistics of `lengths` (mm, any order); all zero for an empty
    /// slice. Sorts a copy: O(n log n).
    pub fn of(lengths: &[f64]) -> LengthStats {
        let n = lengths.len();
        if n == 0 {
            return LengthStats::default();
        }
        let mut v = lengths.to_vec();
        v.sort_unstable_by(f64::total_cmp);
        let sum: f64 = v.iter().sum();
        let median = if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        };
        LengthStats {
            min: v[0],
            max: v[n - 1],
            mean: sum / n as f64,
            median,
            sum,
        }
    }
}

/// The support columns of a mesh and their figures (paper Fig 8b).
#[derive(Clone, Debug, PartialEq)]
pub struct Supports {
    /// Columns in the order of their facets in the mesh.
    pub columns: Vec<Column>,
    /// Number of columns (`bottom + non_bottom`).
    pub count: usize,
    /// Columns that reach the bed.
    pub bottom: usize,
    /// Columns that land on the model.
    pub non_bottom: usize,
    /// Length statistics (mm).
    pub length: LengthStats,
    /// The bed height used (mm).
    pub bed_z: f64,
}

/// Support columns under the overhangs of `mesh` (see the module
/// documentation for the exact rules).
///
/// # Errors
/// [`Error::InvalidArgument`] for a threshold that is NaN or not strictly
/// between 0 and 90 degrees, a non-finite bed height, or a mesh without
/// faces; [`Error::InvalidMesh`] for a mesh with inconsistently oriented
/// edges (up and down cannot be told apart).
pub fn supports(mesh: &Mesh, settings: &SupportSettings) -> Result<Supports> {
    settings.validate()?;
    let alpha = settings.threshold_deg;
    if mesh.face_count() == 0 {
        return Err(Error::InvalidArgument(
            "the mesh has no faces to support".into(),
        ));
    }
    let val = mesh.validation();
    if !val.consistently_oriented {
        return Err(Error::InvalidMesh(format!(
            "{} edges with inconsistent orientation: supports need consistently oriented \
             faces to tell overhangs from upward faces",
            val.inconsistent_edges
        )));
    }
    // +1: normals as given (outward); -1: an inward mesh, flipped.
    let sign = if val.inward { -1.0 } else { 1.0 };
    let p = mesh.positions();
    let faces = mesh.faces();
    let bb = Aabb::of(p).expect("a mesh with faces has vertices");
    let tol = TOLERANCE * bb.diagonal();
    let bed = settings.bed_z.unwrap_or(bb.min[2]);
    let sin_alpha = alpha.to_radians().sin();

    // Overhang facets: (face, centroid).
    let overhangs: Vec<(u32, [f64; 3])> = faces
        .par_iter()
        .enumerate()
        .filter_map(|(i, f)| {
            if zero_area(p, f) {
                return None;
            }
            let [a, b, c] = f.map(|k| p[k as usize]);
            let n = cross(sub(b, a), sub(c, a));
            let nz = sign * n[2] / norm(n);
            if -nz <= sin_alpha {
                return None;
            }
            if [a, b, c].iter().all(|q| (q[2] - bed).abs() <= tol) {
                return None;
            }
            let g = [
                (a[0] + b[0] + c[0]) / 3.0,
                (a[1] + b[1] + c[1]) / 3.0,
                (a[2] + b[2] + c[2]) / 3.0,
            ];
            (g[2] > bed + tol).then_some((i as u32, g))
        })
        .collect();

    let columns: Vec<Column> = if overhangs.is_empty() {
        Vec::new()
    } else {
        let bvh = landing_bvh(p, faces);
        overhangs
            .par_iter()
            .filter_map(|&(face, top)| {
                drop_column(&bvh, p, faces, sign, face, top, bed, tol).map(|hit| match hit {
                    Some(z) => Column {
                        top,
                        bottom_z: z,
                        face,
                        on_bed: false,
                    },
                    None => Column {
                        top,
                        bottom_z: bed,
                        face,
                        on_bed: true,
                    },
                })
            })
            .collect()
    };
    let lengths: Vec<f64> = columns.iter().map(Column::length).collect();
    let bottom = columns.iter().filter(|c| c.on_bed).count();
    Ok(Supports {
        count: columns.len(),
        bottom,
        non_bottom: columns.len() - bottom,
        length: LengthStats::of(&lengths),
        columns,
        bed_z: bed,
    })
}

/// Number of columns crossing each layer's cutting plane: a column spans the
/// closed interval `[bottom_z, top z]` and crosses layer `k` when
/// `bottom_z <= layers[k].z <= top z`. One entry per layer of `slices`, in
/// its order. Cost O(C log C + L) for C columns and L layers (sorted ends,
/// one sweep; O(L log C) if the layers are not in increasing z).
pub fn per_layer(supports: &Supports, slices: &Slices) -> Vec<usize> {
    let mut lo: Vec<f64> = supports.columns.iter().map(|c| c.bottom_z).collect();
    let mut hi: Vec<f64> = supports.columns.iter().map(|c| c.top[2]).collect();
    lo.sort_unstable_by(f64::total_cmp);
    hi.sort_unstable_by(f64::total_cmp);
    let sorted = slices.layers.windows(2).all(|w| w[0].z <= w[1].z);
    if sorted {
        // Columns started (bottom <= z) minus columns ended (top < z).
        let (mut started, mut ended) = (0, 0);
        slices
            .layers
            .iter()
            .map(|l| {
                while started < lo.len() && lo[started] <= l.z {
                    started += 1;
                }
                while ended < hi.len() && hi[ended] < l.z {
                    ended += 1;
                }
                started - ended
            })
            .collect()
    } else {
        slices
            .layers
            .iter()
            .map(|l| lo.partition_point(|&b| b <= l.z) - hi.partition_point(|&t| t < l.z))
            .collect()
    }
}

/// Twice the signed area of the xy triangle (a, b, q).
#[inline]
fn orient(a: [f64; 3], b: [f64; 3], q: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0])
}

/// Edge endpoints in a canonical order (lexicographic in x, y), so that both
/// facets of a shared edge evaluate the same edge function bit for bit.
#[inline]
fn canonical(a: [f64; 3], b: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    if (a[0], a[1]) <= (b[0], b[1]) {
        (a, b)
    } else {
        (b, a)
    }
}

/// The z at which the vertical line through `q` meets triangle `t`, or
/// `None` when it misses (or the triangle's projection has zero area).
/// Points on an edge belong to the facet on the canonical edge's positive
/// side only (see the module documentation).
fn vertical_hit(t: [[f64; 3]; 3], q: [f64; 2]) -> Option<f64> {
    let mut lambda = [0.0; 3];
    for k in 0..3 {
        let (u, v) = canonical(t[(k + 1) % 3], t[(k + 2) % 3]);
        let s = orient(u, v, [t[k][0], t[k][1]]);
        if s == 0.0 {
            return None;
        }
        let e = orient(u, v, q);
        let inside = if e == 0.0 {
            s > 0.0
        } else {
            (e > 0.0) == (s > 0.0)
        };
        if !inside {
            return None;
        }
        lambda[k] = e / s;
    }
    let w = lambda[0] + lambda[1] + lambda[2];
    let z = (lambda[0] * t[0][2] + lambda[1] * t[1][2] + lambda[2] * t[2][2]) / w;
    // Clamp rounding to the triangle's own z range.
    let (lo, hi) = (
        t[0][2].min(t[1][2]).min(t[2][2]),
        t[0][2].max(t[1][2]).max(t[2][2]),
    );
    Some(z.clamp(lo, hi))
}

/// BVH over the facets a vertical column can land on: those whose xy
/// projection has non-zero area. Leaf ids are face indices.
fn landing_bvh(p: &[[f64; 3]], faces: &[[u32; 3]]) -> Bvh {
    let leaves: Vec<(usize, PAabb)> = faces
        .par_iter()
        .enumerate()
        .filter_map(|(i, f)| {
            let [a, b, c] = f.map(|k| p[k as usize]);
            if orient(a, b, [c[0], c[1]]) == 0.0 {
                return None;
            }
            let mins = PV::new(
                a[0].min(b[0]).min(c[0]),
                a[1].min(b[1]).min(c[1]),
                a[2].min(b[2]).min(c[2]),
            );
            let maxs = PV::new(
                a[0].max(b[0]).max(c[0]),
                a[1].max(b[1]).max(c[1]),
                a[2].max(b[2]).max(c[2]),
            );
            Some((i, PAabb::new(mins, maxs)))
        })
        .collect();
    Bvh::from_iter(BvhBuildStrategy::Binned, leaves)
}

/// Cast the column of facet `face` down from `top`. `None`: the facet rests
/// on an upward facet of the model (no column). `Some(None)`: it reaches the
/// bed. `Some(Some(z))`: it lands on the model at height `z`.
///
/// The ray starts `tol` above the centroid, so that a facet touching it from
/// just above (rounding) is still seen as a contact.
#[allow(clippy::too_many_arguments)]
fn drop_column(
    bvh: &Bvh,
    p: &[[f64; 3]],
    faces: &[[u32; 3]],
    sign: f64,
    face: u32,
    top: [f64; 3],
    bed: f64,
    tol: f64,
) -> Option<Option<f64>> {
    let z0 = top[2] + tol;
    // Hits within `tol` of the bed count as the bed.
    let reach = z0 - (bed + tol);
    let ray = Ray::new(PV::new(top[0], top[1], z0), PV::new(0.0, 0.0, -1.0));
    let q = [top[0], top[1]];
    let hit = bvh.find_best(
        reach,
        |node: &BvhNode, best| node.cast_ray(&ray, best),
        |leaf, _best| {
            if leaf == face {
                return None;
            }
            let t = faces[leaf as usize].map(|k| p[k as usize]);
            let z = vertical_hit(t, q)?;
            let dist = top[2] - z;
            if dist >= tol {
                return Some((z0 - z, Some(z)));
            }
            // Closer than the tolerance: contact with an upward facet, or noise.
            let n = cross(sub(t[1], t[0]), sub(t[2], t[0]));
            (sign * n[2] > 0.0 && dist > -tol).then_some((0.0, None))
        },
    );
    match hit {
        Some((_, (_, None))) => None,
        Some((_, (_, Some(z)))) => Some(Some(z)),
        None => Some(None),
    }
}
