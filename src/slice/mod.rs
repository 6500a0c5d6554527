//! Slicing (paper section 4.1, Eq 30-31): a mesh cut into layers of closed,
//! oriented polygons, each layer with its normalised height `h_n` (Eq 30) and
//! signed section area (Eq 31).
//!
//! - [`section`]: the planar sections, linked by the mesh's edges.
//! - [`adaptive`]: layer thicknesses from the surface slope.
//! - [`deviation`]: per-layer geometric error between two meshes (Eq 4).
//! - [`features`]: multi-scale 3 x 3 convolution features of a mask (Fig 9).
//! - [`mask`]: Layer Customised Masks (binary or exact area coverage, PNG).
//! - [`support`]: vertical support columns under overhangs and their length figures (Fig 8b).
//! - [`infill`]: perimeters and infill toolpaths, path length and turning points.
//! - [`connect`]: infill lines joined along the region's boundary (anchors).
//! - [`shells`]: solid top and bottom shells and small regions, as slicers fill them.
//!
//! Uniform layers: layer `k` spans `[zmin + k d, zmin + (k + 1) d]` and is cut
//! at its mid-height `z_k = zmin + (k + 1/2) d` (as slicers do), for
//! `k = 0 .. ceil(H / d)` where `H = zmax - zmin`.
//!
//! Adaptive layers ([`Heights::Adaptive`]) follow the surface slope: a layer of
//! thickness `d` over a facet whose unit normal has vertical component `n_z`
//! leaves a stair-step (cusp) of height `d |n_z|` (Dolenc and Makela 1994), so
//! each layer takes the largest `d` in `[d_min, d_max]` with `d |n_z| <= c` for
//! every facet crossing its slab, for a cusp tolerance `c`. Flat regions get
//! thin layers and vertical walls thick ones. The last layer ends at `zmax`.
//!
//! Loops are oriented by
//! nesting: a loop inside an even number of other loops is an outer boundary,
//! counter-clockwise seen from +z (positive area); inside an odd number, a
//! hole, clockwise. The layer's area is the sum of its loops' signed areas
//! (Eq 31), so holes subtract. Lengths in the mesh's units (mm).

pub mod adaptive;
pub mod connect;
pub mod deviation;
pub mod features;
pub mod infill;
pub mod islands;
pub mod mask;
pub(crate) mod polygon;
mod scanline;
pub mod section;
pub mod shells;
pub(crate) mod simplify;
pub mod support;

/// The unit tests' random numbers: a seeded linear congruential generator
/// (Knuth's MMIX constants), uniform in [0, 1).
#[cfg(test)]
pub(crate) mod test_rng {
    pub(crate) struct Lcg(pub(crate) u64);
    impl Lcg {
        pub(crate) fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }
}

use crate::mesh::Mesh;
use crate::{Error, Result};

/// Most layers one slicing makes.
pub const MAX_LAYERS: usize = 1_000_000;

/// How layer heights are chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Heights {
    /// Every layer `d` thick (mm, > 0 and at most the model's height).
    Uniform(f64),
    /// Thickness from the surface slope (see the module documentation).
    Adaptive {
        /// Thinnest layer d_min (mm, > 0).
        min: f64,
        /// Thickest layer d_max (mm, >= d_min).
        max: f64,
        /// Cusp-height tolerance c (mm, > 0): the largest stair-step height
        /// allowed on any facet.
        cusp: f64,
    },
}

/// Settings of [`slice()`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SliceSettings {
    /// Layer heights.
    pub heights: Heights,
}

impl SliceSettings {
    /// Uniform layers `d` thick (mm).
    pub fn uniform(d: f64) -> Self {
        Self {
            heights: Heights::Uniform(d),
        }
    }

    /// Adaptive layers within `[min, max]` (mm) for a cusp tolerance `cusp` (mm).
    pub fn adaptive(min: f64, max: f64, cusp: f64) -> Self {
        Self {
            heights: Heights::Adaptive { min, max, cusp },
        }
    }

    /// Check the settings on their own (the model's height is checked by
    /// [`slice()`]): every height and the cusp tolerance positive and finite,
    /// the maximum not below the minimum (all mm). The error is an
    /// [`Error::InvalidSetting`] naming the field: `heights` for a uniform
    /// height, `heights.min`, `heights.max` or `heights.cusp` for adaptive
    /// ones. [`slice()`] calls it first.
    pub fn validate(&self) -> Result<()> {
        let positive = |field: &'static str, name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::setting(
                    field,
                    format!("{name} {v} must be positive and finite"),
                ))
            }
        };
        match self.heights {
            Heights::Uniform(d) => positive("heights", "layer height", d),
            Heights::Adaptive { min, max, cusp } => {
                positive("heights.min", "minimum layer height", min)?;
                positive("heights.max", "maximum layer height", max)?;
                positive("heights.cusp", "cusp tolerance", cusp)?;
                if max < min {
                    return Err(Error::setting(
                        "heights.max",
                        format!("maximum layer height {max} is below the minimum {min}"),
                    ));
                }
                Ok(())
            }
        }
    }
}

/// A closed, oriented polygon of a layer.
#[derive(Clone, Debug, PartialEq)]
pub struct Loop {
    /// Vertices (x, y), not repeating the first; counter-clockwise for an outer
    /// boundary, clockwise for a hole.
    pub points: Vec<[f64; 2]>,
    /// Signed area (shoelace): positive outer, negative hole.
    pub area: f64,
    /// Number of other loops of the layer that contain this one.
    pub depth: usize,
}

/// One layer.
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    /// Height of the cutting plane (mid-layer, mm).
    pub z: f64,
    /// Layer thickness (mm): the layer spans `z -+ thickness / 2`.
    pub thickness: f64,
    /// Normalised height `(z - zmin) / (zmax - zmin)` (Eq 30), in [0, 1].
    pub h_n: f64,
    /// Closed loops, oriented by nesting.
    pub loops: Vec<Loop>,
    /// Chains that could not close (open or non-manifold meshes), as polylines.
    pub open: Vec<Vec<[f64; 2]>>,
    /// Section area: the sum of the loops' signed areas (Eq 31).
    pub area: f64,
}

/// All layers of a mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct Slices {
    /// Layers, bottom to top.
    pub layers: Vec<Layer>,
    /// Lowest z of the mesh.
    pub zmin: f64,
    /// Highest z of the mesh.
    pub zmax: f64,
    /// The uniform layer height, or the thickest adaptive layer (mm); each
    /// layer's own is [`Layer::thickness`].
    pub layer_height: f64,
}

impl Slices {
    /// Number of open chains over all layers (0 for a closed manifold mesh).
    pub fn open_chains(&self) -> usize {
        self.layers.iter().map(|l| l.open.len()).sum()
    }
}

/// Signed area of a closed polygon (shoelace), about its first vertex for
/// accuracy far from the origin.
pub fn signed_area(pts: &[[f64; 2]]) -> f64 {
    if pts.len() < 3 {
        return 0.0;
    }
    let o = pts[0];
    let mut s = 0.0;
    for i in 1..pts.len() - 1 {
        let (a, b) = (pts[i], pts[i + 1]);
        s += (a[0] - o[0]) * (b[1] - o[1]) - (b[0] - o[0]) * (a[1] - o[1]);
    }
    0.5 * s
}

/// The box of `pts`: min x, min y, max x, max y (mm); infinities the wrong
/// way round when there are none.
pub(crate) fn bbox<'a>(pts: impl IntoIterator<Item = &'a [f64; 2]>) -> [f64; 4] {
    pts.into_iter().fold(
        [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ],
        |m, p| {
            [
                m[0].min(p[0]),
                m[1].min(p[1]),
                m[2].max(p[0]),
                m[3].max(p[1]),
            ]
        },
    )
}

/// Whether `q` lies inside the closed polygon `pts` (even-odd crossing rule).
pub fn contains(pts: &[[f64; 2]], q: [f64; 2]) -> bool {
    let mut inside = false;
    let n = pts.len();
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (pts[i], pts[j]);
        if (a[1] > q[1]) != (b[1] > q[1]) {
            let x = a[0] + (q[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if q[0] < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// A point strictly inside the polygon's area near its first edge: the
/// midpoint of the first edge pushed a tiny step to the interior side, so
/// nesting tests do not depend on a vertex shared with another loop.
fn probe(pts: &[[f64; 2]], area: f64) -> [f64; 2] {
    let (a, b) = (pts[0], pts[1 % pts.len()]);
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = (dx * dx + dy * dy).sqrt().max(f64::MIN_POSITIVE);
    // Left normal for a counter-clockwise polygon points inside.
    let s = if area >= 0.0 { 1.0 } else { -1.0 } * 1e-7 * len;
    [
        0.5 * (a[0] + b[0]) - s * dy / len,
        0.5 * (a[1] + b[1]) + s * dx / len,
    ]
}

/// Orient the closed chains of one layer by nesting.
fn orient(chains: Vec<Vec<[f64; 2]>>) -> Vec<Loop> {
    let areas: Vec<f64> = chains.iter().map(|c| signed_area(c)).collect();
    let probes: Vec<[f64; 2]> = chains
        .iter()
        .zip(&areas)
        .map(|(c, &a)| probe(c, a))
        .collect();
    (0..chains.len())
        .map(|i| {
            let depth = (0..chains.len())
                .filter(|&j| j != i && contains(&chains[j], probes[i]))
                .count();
            let mut pts = chains[i].clone();
            let mut area = areas[i];
            let want_positive = depth % 2 == 0;
            if (area > 0.0) != want_positive {
                pts.reverse();
                area = -area;
            }
            Loop {
                points: pts,
                area,
                depth,
            }
        })
        .collect()
}

/// Slice `mesh` into layers (see the module documentation).
///
/// # Errors
/// [`Error::InvalidSetting`] (naming the field, see
/// [`SliceSettings::validate`]) for a layer height (or d_min, d_max, cusp)
/// that is not positive and finite, d_max < d_min, a layer height (or d_min)
/// larger than the model, and for more than [`MAX_LAYERS`] layers;
/// [`Error::InvalidArgument`] for a flat model (zero height) or an empty mesh.
pub fn slice(mesh: &Mesh, settings: &SliceSettings) -> Result<Slices> {
    settings.validate()?;
    // The thinnest layer and the field that sets it, for the errors below.
    let (d, dmin, dmin_field) = match settings.heights {
        Heights::Uniform(d) => (d, d, "heights"),
        Heights::Adaptive { min, max, .. } => (max, min, "heights.min"),
    };
    let p = mesh.positions();
    if mesh.face_count() == 0 {
        return Err(Error::InvalidArgument(
            "the mesh has no faces to slice".into(),
        ));
    }
    let (zmin, zmax) = p
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), q| {
            (lo.min(q[2]), hi.max(q[2]))
        });
    let height = zmax - zmin;
    if height <= 0.0 {
        return Err(Error::InvalidArgument(format!(
            "the model is flat (all vertices at z = {zmin}): there is nothing to slice"
        )));
    }
    if dmin > height {
        // A model thinner than a layer is most often one in metres or inches
        // read as mm: say so.
        let hint = crate::mesh::measure::Aabb::of(p)
            .and_then(|b| crate::mesh::units::check_size(b.extent()))
            .map(|w| format!(" ({w})"))
            .unwrap_or_default();
        return Err(Error::setting(
            dmin_field,
            format!("layer height {dmin} is larger than the model's height {height}{hint}"),
        ));
    }
    let n = (height / dmin).ceil();
    if n > MAX_LAYERS as f64 {
        return Err(Error::setting(
            dmin_field,
            format!(
                "layer height {dmin} gives {n} layers for a model {height} high; the limit is {MAX_LAYERS}"
            ),
        ));
    }
    // (bottom, thickness) of every layer.
    let slabs: Vec<(f64, f64)> = match settings.heights {
        Heights::Uniform(d) => (0..n as usize).map(|k| (zmin + k as f64 * d, d)).collect(),
        Heights::Adaptive { min, max, cusp } => adaptive::slabs(mesh, zmin, zmax, min, max, cusp),
    };
    let heights: Vec<f64> = slabs.iter().map(|&(b, t)| b + 0.5 * t).collect();
    let chains = section::section_chains(mesh, &heights);
    let layers = slabs
        .iter()
        .zip(&heights)
        .zip(chains)
        .map(|((&(_, thickness), &z), cs)| {
            let (closed, open): (Vec<_>, Vec<_>) = cs.into_iter().partition(|c| c.closed);
            let loops = orient(closed.into_iter().map(|c| c.points).collect());
            let area = loops.iter().map(|l| l.area).sum();
            Layer {
                z,
                thickness,
                h_n: ((z - zmin) / height).clamp(0.0, 1.0),
                loops,
                open: open.into_iter().map(|c| c.points).collect(),
                area,
            }
        })
        .collect();
    Ok(Slices {
        layers,
        zmin,
        zmax,
        layer_height: d,
    })
}
