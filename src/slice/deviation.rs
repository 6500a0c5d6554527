//! Per-layer geometric error between two meshes (paper Eq 4):
//! `eps = max_i ||(eps_x, eps_y)||`, the largest in-plane (xy) distance between
//! the two meshes' contours at a layer, for a design against its morphed or
//! scanned version.
//!
//! Both meshes are cut by the same planes (the layers of the first mesh), and
//! at each plane the error is the symmetric Hausdorff distance between the two
//! sets of contour segments (closed loops and open chains alike):
//! `max(sup_{p in A} d(p, B), sup_{q in B} d(q, A))`. Each side's segments are
//! sampled at their end points and at steps of at most `step` along them, and
//! each sample's nearest segment of the other side is found in an R*-tree
//! (rstar). Distance to a set is 1-Lipschitz, so the reported error is below
//! the exact one by at most `step / 2`, and exact when the farthest point is a
//! contour vertex. Cost: O((samples + segments) log segments) per layer.

use super::{section, slice, SliceSettings};
use crate::mesh::Mesh;
use crate::{Error, Result};
use rayon::prelude::*;
use rstar::primitives::Line;
use rstar::{PointDistance, RTree};

/// Most samples taken along one layer's contours (each side).
pub const MAX_SAMPLES_PER_LAYER: usize = 10_000_000;

/// The error at one layer.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerDeviation {
    /// Height of the cutting plane (mm).
    pub z: f64,
    /// Eq 4 at this plane (mm); `None` when exactly one mesh has a contour
    /// there (the other does not reach the plane), 0 when neither has.
    pub error: Option<f64>,
    /// Where the error is attained (x, y), on the contour farther from the other.
    pub at: Option<[f64; 2]>,
    /// Contour chains of the first mesh at this plane.
    pub chains_a: usize,
    /// Contour chains of the second mesh at this plane.
    pub chains_b: usize,
}

type Chains = Vec<Vec<[f64; 2]>>;

/// The polylines (closed ones with their first point repeated) and segments of
/// some contour chains `(points, closed)`.
fn segments<'a>(
    chains: impl Iterator<Item = (&'a Vec<[f64; 2]>, bool)>,
) -> (Chains, Vec<Line<[f64; 2]>>) {
    let mut lines = Vec::new();
    let mut polys = Vec::new();
    for (p, closed) in chains {
        let n = p.len();
        let edges = if closed { n } else { n.saturating_sub(1) };
        for i in 0..edges {
            lines.push(Line::new(p[i], p[(i + 1) % n]));
        }
        if n == 1 {
            // A chain that shrank to a point is still part of the contour.
            lines.push(Line::new(p[0], p[0]));
        }
        let mut q = p.clone();
        if closed && n > 0 {
            q.push(p[0]);
        }
        polys.push(q);
    }
    (polys, lines)
}

/// Directed distance: the farthest sample of `from` from the segments `to`.
fn directed(from: &Chains, to: &RTree<Line<[f64; 2]>>, step: f64) -> Result<(f64, [f64; 2])> {
    let mut samples = 0usize;
    let mut best = (0.0f64, [f64::NAN; 2]);
    let mut visit = |q: [f64; 2]| {
        if let Some(s) = to.nearest_neighbor(q) {
            let d = s.distance_2(&q).sqrt();
            if d > best.0 || best.1[0].is_nan() {
                best = (d, q);
            }
        }
    };
    for c in from {
        if let Some(&first) = c.first() {
            visit(first);
        }
        for w in c.windows(2) {
            let (a, b) = (w[0], w[1]);
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let k = (len / step).ceil().max(1.0);
            if k > MAX_SAMPLES_PER_LAYER as f64 {
                return Err(Error::setting(
                    "step",
                    format!("sampling step {step} is too fine for a {len} long contour edge"),
                ));
            }
            let k = k as usize;
            samples += k;
            if samples > MAX_SAMPLES_PER_LAYER {
                return Err(Error::setting(
                    "step",
                    format!(
                        "sampling step {step} needs more than {MAX_SAMPLES_PER_LAYER} samples in one layer"
                    ),
                ));
            }
            for i in 1..=k {
                let t = i as f64 / k as f64;
                visit([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
    }
    Ok(best)
}

/// Eq 4 at every layer of `a` sliced at `settings`, against `b` cut by the
/// same planes; contours sampled every `step` mm (see the module doc; `None`
/// takes a thousandth of `a`'s bounding-box diagonal).
///
/// # Errors
/// Those of [`slice()`] for `a`; [`Error::InvalidSetting`] naming `step` for
/// a step that is not positive and finite or so fine that a layer needs more
/// than [`MAX_SAMPLES_PER_LAYER`] samples; [`Error::InvalidArgument`] for an
/// empty `b`.
pub fn layer_deviation(
    a: &Mesh,
    b: &Mesh,
    settings: &SliceSettings,
    step: Option<f64>,
) -> Result<Vec<LayerDeviation>> {
    if b.face_count() == 0 {
        return Err(Error::InvalidArgument(
            "the second mesh has no faces to slice".into(),
        ));
    }
    let sa = slice(a, settings)?;
    let step = match step {
        Some(s) if s.is_finite() && s > 0.0 => s,
        Some(s) => {
            return Err(Error::setting(
                "step",
                format!("sampling step {s} must be positive and finite"),
            ))
        }
        None => {
            let d = crate::mesh::measure::Aabb::of(a.positions()).map_or(0.0, |b| b.diagonal());
            if d > 0.0 {
                1e-3 * d
            } else {
                1e-3
            }
        }
    };
    let heights: Vec<f64> = sa.layers.iter().map(|l| l.z).collect();
    let cb = section::section_chains(b, &heights);
    sa.layers
        .par_iter()
        .zip(cb.par_iter())
        .map(|(layer, kb)| {
            let z = layer.z;
            let ka = layer.loops.iter().map(|l| (&l.points, true));
            let (pa, la) = segments(ka.chain(layer.open.iter().map(|o| (o, false))));
            let (pb, lb) = segments(kb.iter().map(|c| (&c.points, c.closed)));
            let (error, at) = match (la.is_empty(), lb.is_empty()) {
                (true, true) => (Some(0.0), None),
                (true, false) | (false, true) => (None, None),
                (false, false) => {
                    let ta = RTree::bulk_load(la);
                    let tb = RTree::bulk_load(lb);
                    let ab = directed(&pa, &tb, step)?;
                    let ba = directed(&pb, &ta, step)?;
                    let m = if ab.0 >= ba.0 { ab } else { ba };
                    (Some(m.0), Some(m.1))
                }
            };
            Ok(LayerDeviation {
                z,
                error,
                at,
                chains_a: layer.loops.len() + layer.open.len(),
                chains_b: kb.len(),
            })
        })
        .collect()
}
