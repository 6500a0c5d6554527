//! Solid shells: which part of each layer's infill region a slicer fills
//! solid, and the toolpaths of every layer with them (the walls and sparse
//! infill of [`crate::slice::infill`], plus solid infill).
//!
//! With `R_k` the infill region of layer `k` (inside its innermost wall) and
//! `A_k` its whole region (the section), PrusaSlicer's rules:
//!
//! * **top shells**: `n_t = max(top_layers, ceil(top_min_thickness / d_k))`
//!   layers under every top surface are solid, so the solid top part of layer
//!   `k` is `R_k \ (A_{k+1} ∩ ... ∩ A_{k+n_t})` (a layer above the model is
//!   empty). Its part not covered by the very next layer, `R_k \ A_{k+1}`, is
//!   the top surface itself, which slicers print at their top-solid speed.
//! * **bottom shells**: the same downwards with `n_b`, `R_k \ (A_{k-1} ∩ ...
//!   ∩ A_{k-n_b})` (the first `n_b` layers are solid).
//! * **small regions**: an island of the sparse remainder with an area under
//!   `solid_below_area_mm2` is solid too (`solid_infill_below_area`).
//!
//! Solid regions are filled with parallel lines one line spacing apart
//! (density 1), at `solid_angle_deg` on even layers and 90 degrees more on
//! odd ones (slicers cross-hatch their solid layers); the sparse remainder
//! with the settings' pattern. Print order per layer: walls, top surface,
//! other solid, sparse infill, each ordered greedily as in
//! [`crate::slice::infill`]. Slicers' finer rules (bridges over air, the
//! vertical shell thickness, gap fill) are not modelled; `docs/energy.md`
//! lists them.
//!
//! The set operations are i_overlay's (non-zero fill), as the offsets are.

use crate::slice::connect::Anchors;
use crate::slice::infill::{self, InfillSettings, LayerPaths, Pattern};
use crate::slice::Slices;
use crate::{Error, Result};
use i_overlay::core::fill_rule::FillRule;
use i_overlay::core::overlay_rule::OverlayRule;
use i_overlay::float::single::SingleFloatOverlay;
use rayon::prelude::*;

/// Most solid layers a shell may ask for (top or bottom).
pub const MAX_SHELL_LAYERS: usize = 1000;

/// What a slicer fills solid (PrusaSlicer's names in brackets).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShellSettings {
    /// Solid layers under a top surface (`top_solid_layers`).
    pub top_layers: usize,
    /// Solid layers over a bottom surface (`bottom_solid_layers`).
    pub bottom_layers: usize,
    /// Least thickness of the top shell, mm: more layers when the count is
    /// thinner (`top_solid_min_thickness`).
    pub top_min_thickness_mm: f64,
    /// Least thickness of the bottom shell, mm (`bottom_solid_min_thickness`).
    pub bottom_min_thickness_mm: f64,
    /// Sparse islands smaller than this are solid, mm^2 (0: none;
    /// `solid_infill_below_area`).
    pub solid_below_area_mm2: f64,
    /// Direction of the solid lines on even layers, degrees from +x (odd
    /// layers add 90; `fill_angle`).
    pub solid_angle_deg: f64,
}

impl ShellSettings {
    /// PrusaSlicer 2.5's defaults: 3 top and 3 bottom layers, no minimum
    /// thickness, islands under 70 mm^2 solid, lines at 45 degrees.
    pub fn prusa() -> Self {
        ShellSettings {
            top_layers: 3,
            bottom_layers: 3,
            top_min_thickness_mm: 0.0,
            bottom_min_thickness_mm: 0.0,
            solid_below_area_mm2: 70.0,
            solid_angle_deg: 45.0,
        }
    }

    /// No solid infill at all: every layer's infill is the sparse pattern.
    pub fn none() -> Self {
        ShellSettings {
            top_layers: 0,
            bottom_layers: 0,
            top_min_thickness_mm: 0.0,
            bottom_min_thickness_mm: 0.0,
            solid_below_area_mm2: 0.0,
            solid_angle_deg: 45.0,
        }
    }

    /// Whether any layer can have solid infill.
    pub fn any(&self) -> bool {
        self.top_layers > 0
            || self.bottom_layers > 0
            || self.top_min_thickness_mm > 0.0
            || self.bottom_min_thickness_mm > 0.0
            || self.solid_below_area_mm2 > 0.0
    }

    /// Check the settings: layer counts at most [`MAX_SHELL_LAYERS`],
    /// thicknesses and the area finite and >= 0, a finite angle. The error
    /// is an [`Error::InvalidSetting`] naming the field.
    pub fn validate(&self) -> Result<()> {
        for (field, n) in [
            ("top_layers", self.top_layers),
            ("bottom_layers", self.bottom_layers),
        ] {
            if n > MAX_SHELL_LAYERS {
                return Err(Error::setting(
                    field,
                    format!("{n} solid layers is more than the limit {MAX_SHELL_LAYERS}"),
                ));
            }
        }
        for (field, what, v, unit) in [
            (
                "top_min_thickness_mm",
                "top shell thickness",
                self.top_min_thickness_mm,
                "mm",
            ),
            (
                "bottom_min_thickness_mm",
                "bottom shell thickness",
                self.bottom_min_thickness_mm,
                "mm",
            ),
            (
                "solid_below_area_mm2",
                "solid infill below area",
                self.solid_below_area_mm2,
                "mm^2",
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::setting(
                    field,
                    format!("{what} must be a finite number >= 0, got {v} {unit}"),
                ));
            }
        }
        if !self.solid_angle_deg.is_finite() {
            return Err(Error::setting(
                "solid_angle_deg",
                format!("solid infill angle {} must be finite", self.solid_angle_deg),
            ));
        }
        Ok(())
    }

    /// Layers in a shell of `count` layers and at least `min_mm` thick, at
    /// layer thickness `d` (mm), capped at [`MAX_SHELL_LAYERS`].
    fn layers(count: usize, min_mm: f64, d: f64) -> usize {
        let by_thickness = if min_mm > 0.0 && d > 0.0 {
            (min_mm / d - 1e-9).ceil().min(MAX_SHELL_LAYERS as f64) as usize
        } else {
            0
        };
        count.max(by_thickness)
    }
}

type Region = Vec<Vec<[f64; 2]>>;

/// `a ∘ b` under `rule`, as contours (outer counter-clockwise, holes
/// clockwise).
fn op(a: &Region, b: &Region, rule: OverlayRule) -> Region {
    if a.is_empty() {
        return match rule {
            OverlayRule::Union => b.clone(),
            _ => Vec::new(),
        };
    }
    if b.is_empty() {
        return match rule {
            OverlayRule::Intersect => Vec::new(),
            _ => a.clone(),
        };
    }
    a.overlay(b, rule, FillRule::NonZero)
        .into_iter()
        .flatten()
        .filter(|c| c.len() >= 3)
        .collect()
}

/// The islands of `region` (each an outer contour and its holes) with their
/// areas, mm^2.
fn islands(region: &Region) -> Vec<(Region, f64)> {
    if region.is_empty() {
        return Vec::new();
    }
    // A union with nothing groups the contours into shapes.
    region
        .overlay(
            &Vec::<Vec<[f64; 2]>>::new(),
            OverlayRule::Subject,
            FillRule::NonZero,
        )
        .into_iter()
        .map(|shape| {
            let area = shape.iter().map(|c| signed_area(c)).sum::<f64>().abs();
            (shape, area)
        })
        .collect()
}

fn signed_area(c: &[[f64; 2]]) -> f64 {
    let n = c.len();
    (0..n)
        .map(|i| {
            let (p, q) = (c[i], c[(i + 1) % n]);
            p[0] * q[1] - q[0] * p[1]
        })
        .sum::<f64>()
        / 2.0
}

/// Every layer's toolpaths with solid shells: walls, top surface, solid and
/// sparse infill (the module doc). `infill` gives the walls, line spacing
/// and sparse pattern; `shells` what is solid; `anchors` how the infill
/// lines are joined ([`crate::slice::connect`]). In parallel over layers.
///
/// # Errors
/// As [`infill::toolpaths`]; shell settings out of range
/// ([`Error::InvalidSetting`] naming the field).
pub fn toolpaths(
    slices: &Slices,
    infill: &InfillSettings,
    shells: &ShellSettings,
    anchors: &Anchors,
) -> Result<Vec<LayerPaths>> {
    infill.validate()?;
    shells.validate()?;
    anchors.validate()?;
    let walls: Vec<infill::Walls> = slices
        .layers
        .par_iter()
        .enumerate()
        .map(|(k, l)| {
            infill::walls(&l.loops, infill)
                .map_err(|e| e.prefixed(&format!("layer {k} (z {}): ", l.z)))
        })
        .collect::<Result<_>>()?;
    let n = walls.len();
    let empty: Region = Vec::new();
    let area = |j: isize| -> &Region {
        if j < 0 || j as usize >= n {
            &empty
        } else {
            &walls[j as usize].region
        }
    };
    let solid_settings = |k: usize| InfillSettings {
        pattern: Pattern::Lines,
        density: 1.0,
        angle_deg: shells.solid_angle_deg + if k % 2 == 1 { 90.0 } else { 0.0 },
        ..*infill
    };
    (0..n)
        .into_par_iter()
        .map(|k| {
            let w = &walls[k];
            let mut out = w.paths.clone();
            let mut pos = w.pos;
            let r = &w.infill_region;
            let (mut top, mut solid, mut sparse) = (Vec::new(), Vec::new(), r.clone());
            if !r.is_empty() && shells.any() {
                let d = slices.layers[k].thickness;
                let nt = ShellSettings::layers(shells.top_layers, shells.top_min_thickness_mm, d);
                let nb =
                    ShellSettings::layers(shells.bottom_layers, shells.bottom_min_thickness_mm, d);
                let covered = |dir: isize, count: usize| -> Region {
                    let mut c = area(k as isize + dir).clone();
                    for j in 2..=count as isize {
                        if c.is_empty() {
                            break;
                        }
                        c = op(&c, area(k as isize + dir * j), OverlayRule::Intersect);
                    }
                    c
                };
                if nt > 0 {
                    top = op(r, area(k as isize + 1), OverlayRule::Difference);
                    let below_top = op(r, &covered(1, nt), OverlayRule::Difference);
                    solid = op(&below_top, &top, OverlayRule::Difference);
                }
                if nb > 0 {
                    let bottom = op(r, &covered(-1, nb), OverlayRule::Difference);
                    let bottom = op(&bottom, &top, OverlayRule::Difference);
                    solid = op(&solid, &bottom, OverlayRule::Union);
                }
                let solid_all = op(&solid, &top, OverlayRule::Union);
                sparse = op(r, &solid_all, OverlayRule::Difference);
                if shells.solid_below_area_mm2 > 0.0 {
                    let mut keep = Vec::new();
                    let mut small = Vec::new();
                    for (island, a) in islands(&sparse) {
                        if a < shells.solid_below_area_mm2 {
                            small.extend(island);
                        } else {
                            keep.extend(island);
                        }
                    }
                    if !small.is_empty() {
                        solid = op(&solid, &small, OverlayRule::Union);
                    }
                    sparse = keep;
                }
            }
            let ss = solid_settings(k);
            let prefix = |e: Error| e.prefixed(&format!("layer {k} (z {}): ", slices.layers[k].z));
            let (t, lt) = infill::fill(&top, &ss, anchors, &mut pos, &mut out.travel_length)
                .map_err(prefix)?;
            let (s, ls) = infill::fill(&solid, &ss, anchors, &mut pos, &mut out.travel_length)
                .map_err(prefix)?;
            let (f, lf) = infill::fill(&sparse, infill, anchors, &mut pos, &mut out.travel_length)
                .map_err(prefix)?;
            out.top_solid = t;
            out.solid = s;
            out.infill = f;
            out.solid_length = lt + ls;
            out.infill_length = lf;
            out.extrusion_length += lt + ls + lf;
            out.turning_points = infill::turning_points(out.paths());
            Ok(out)
        })
        .collect()
}
