//! Solid shells: which part of each layer's infill region a slicer fills
//! solid, and the toolpaths of every layer with them (the walls and sparse
//! infill of [`crate::slice::infill`], plus solid infill).
//!
//! What is solid is PrusaSlicer 2.5's rule, stated step by step in
//! [`regions`]: a layer's top surface (what the next layer does not cover)
//! and bottom surface (what the layer below does not carry), each grown 3 mm
//! into the infill beside it (`EXTERNAL_INFILL_MARGIN`), are solid; each is
//! spread as solid infill over the `n - 1` layers below (top) or above
//! (bottom) it, widened where it would be a narrow band; sparse islands under
//! `solid_below_area_mm2` are solid too. On a slope that makes a band of
//! solid infill along the edge of most layers, as PrusaSlicer prints.
//!
//! Solid regions are filled with parallel lines one line spacing apart
//! (density 1), clipped to the region shrunk by half a spacing (so the
//! bead's end meets its edge, as PrusaSlicer's fill clips), at
//! `solid_angle_deg` on even layers and 90 degrees more on
//! odd ones (slicers cross-hatch their solid layers); the sparse remainder
//! with the settings' pattern. Print order per layer: walls, top surface,
//! other solid, sparse infill, each ordered greedily as in
//! [`crate::slice::infill`]. Slicers' finer rules (bridges over air and
//! over sparse infill, `ensure_vertical_shell_thickness`, gap fill) are not
//! modelled; `docs/algorithms.md` lists them.
//!
//! The set operations and offsets are Clipper2's (non-zero fill, mitred
//! joins) on a 1 um integer grid (`slice::polygon`), and every result is
//! simplified to within 0.01 mm (`slice::simplify`): unions of the
//! nearly equal sections of a wall's layers otherwise pile up sliver edges
//! that make each later operation slower.

use crate::slice::connect::Anchors;
use crate::slice::infill::{self, InfillSettings, LayerPaths, Pattern};
use crate::slice::islands;
use crate::slice::polygon;
use crate::slice::simplify;
use crate::slice::Slices;
use crate::{Error, Result};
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

use crate::slice::polygon::Region;

/// `a ∩ b`, `a \ b` or `a ∪ b` as `op` is [`polygon::intersection`],
/// [`polygon::difference`] or [`polygon::union`], simplified ([`tidy`]); an
/// empty operand gives the known result without a boolean.
fn op(a: &Region, b: &Region, op: Op) -> Region {
    match (a.is_empty(), b.is_empty(), op) {
        (true, _, Op::Union) => return b.clone(),
        (true, _, _) | (_, true, Op::Intersection) => return Vec::new(),
        (false, true, _) => return a.clone(),
        _ => {}
    }
    tidy(match op {
        Op::Intersection => polygon::intersection(a, b),
        Op::Difference => polygon::difference(a, b),
        Op::Union => polygon::union(a, b),
    })
}

#[derive(Clone, Copy)]
enum Op {
    Intersection,
    Difference,
    Union,
}

/// Contours simplified to within [`REGION_TOLERANCE_MM`]
/// ([`simplify::contour`]), those that vanish dropped.
fn tidy(contours: impl IntoIterator<Item = Vec<[f64; 2]>>) -> Region {
    contours
        .into_iter()
        .filter_map(|c| simplify::contour(&c, REGION_TOLERANCE_MM))
        .collect()
}

/// How far a shell region's simplified contour may stray from the exact
/// one, mm: a fortieth of a 0.4 mm line; below PrusaSlicer's own
/// `gcode_resolution` (0.0125 mm).
const REGION_TOLERANCE_MM: f64 = 0.01;

/// PrusaSlicer's growth of top and bottom surfaces into the infill beside
/// them, mm (`EXTERNAL_INFILL_MARGIN`, libslic3r.h, applied in
/// `LayerRegion::process_external_surfaces`).
pub const EXTERNAL_INFILL_MARGIN_MM: f64 = 3.0;

/// Whether the bounding boxes of `a` and `b` overlap (touching counts).
fn boxes_meet(a: &Region, b: &Region) -> bool {
    let bbox = |r: &Region| crate::slice::bbox(r.iter().flatten());
    let (p, q) = (bbox(a), bbox(b));
    p[0] <= q[2] && q[0] <= p[2] && p[1] <= q[3] && q[1] <= p[3]
}

/// `a ∩ b`, `a \ b` or `a ∪ b`, skipping the boolean when the boxes are apart
/// (the result is then known: empty, `a`, or both).
fn meet(a: &Region, b: &Region) -> Region {
    if a.is_empty() || b.is_empty() || !boxes_meet(a, b) {
        return Vec::new();
    }
    op(a, b, Op::Intersection)
}

fn minus(a: &Region, b: &Region) -> Region {
    if a.is_empty() || b.is_empty() || !boxes_meet(a, b) {
        return a.clone();
    }
    op(a, b, Op::Difference)
}

fn plus(a: &Region, b: &Region) -> Region {
    op(a, b, Op::Union)
}

/// Morphological opening: `region` shrunk by `r` and grown back, which
/// drops every part narrower than `2 r` (Clipper's `opening`).
fn opening(region: &Region, r: f64) -> Region {
    if region.is_empty() {
        return Vec::new();
    }
    let shrunk = tidy(polygon::offset(region, -r));
    if shrunk.is_empty() {
        return shrunk;
    }
    tidy(polygon::offset(&shrunk, r))
}

/// One layer's surfaces as PrusaSlicer types them before the shells are
/// spread to other layers.
struct Surfaces {
    /// The top surface to print on this layer (grown by the margin).
    top: Region,
    /// The bottom surface (grown by the margin), printed solid.
    bottom: Region,
    /// The rest of the infill region: internal, sparse or solid.
    internal: Region,
    /// Part of `internal` already solid: islands under the small-area limit.
    small: Region,
    /// What the top surface spreads downwards: the section's top surface
    /// (walls included) with the grown top surface.
    top_shadow: Region,
    /// What the bottom surface spreads upwards.
    bottom_shadow: Region,
}

/// One layer's infill region split as a slicer fills it: contours (outer
/// counter-clockwise, holes clockwise), mm.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LayerRegions {
    /// The top surface, printed at the top-solid speed.
    pub top: Vec<Vec<[f64; 2]>>,
    /// Other solid infill: bottom surfaces, the shells, small regions.
    pub solid: Vec<Vec<[f64; 2]>>,
    /// Sparse infill.
    pub sparse: Vec<Vec<[f64; 2]>>,
}

/// Which part of every layer's infill region is top surface, solid and
/// sparse. `infill` gives the walls (and so the infill region: inside the
/// innermost wall, [`crate::slice::infill`]); `width_mm` is the bead's width
/// w (slicers' "extrusion width", of which `infill.line_width` is the
/// spacing); `shells` what is solid. In parallel over layers.
///
/// What is solid is PrusaSlicer 2.5's rule with its default
/// `ensure_vertical_shell_thickness = 0` (PrintObject.cpp
/// `detect_surfaces_type`, LayerRegion.cpp `prepare_fill_surfaces` and
/// `process_external_surfaces`, PrintObject.cpp `discover_horizontal_shells`).
/// With `A_k` the section of layer `k`, `R_k` its infill region and
/// `open(X, r)` the morphological opening (parts narrower than `2 r` go):
///
/// 1. *surfaces*: the section's top `S^t_k = open(A_k \ A_{k+1}, w/10)`
///    (all of `A_k` on the last layer) and bottom `S^b_k = open(A_k \
///    A_{k-1}, w/10)` (all of `A_0` on the first), the top less the bottom;
///    none of a kind whose layer count is 0.
/// 2. *small regions*: each island of `R_k \ (S^t_k ∪ S^b_k)` with an area
///    of at most `solid_below_area_mm2` is solid (`solid_infill_below_area`).
/// 3. *the margin*: the bottom surface `B_k = ((S^b_k ∩ R_k) ⊕ 3 mm) ∩ R_k`,
///    the top surface `T_k = ((S^t_k ∩ R_k) ⊕ 3 mm) ∩ R_k \ B_k`, so a top
///    or bottom surface reaching into the infill region at all takes 3 mm of
///    the infill beside it (on a slope, the band along the edge);
///    `J_k = R_k \ (T_k ∪ B_k)` is left.
/// 4. *shells*: the top of layer `i` (`S^t_i ∪ T_i`) makes solid its
///    overlap `X` with `J_k` on each of the `n_t - 1` layers `k` below it,
///    `n_t = max(top_layers, ceil(top_min_thickness / d))`; the bottom of
///    layer `i` likewise on the `n_b - 1` layers above. Where `X` is
///    narrower than `6 w` (`X \ open(X, 3 w)`), that part grown by `3 w`
///    and clipped to `J_k` is solid too.
/// 5. The rest of `J_k` is sparse. `T_k` is printed as the top surface,
///    `B_k` and the shells as solid infill.
///
/// Joins of the offsets are mitred (PrusaSlicer squares the 3 mm one off);
/// bottom surfaces over air are printed as solid infill, not bridges.
///
/// # Errors
/// As [`infill::toolpaths`]; shell settings out of range
/// ([`Error::InvalidSetting`] naming the field) or a width that is not
/// positive and finite (`line_width`).
pub fn regions(
    slices: &Slices,
    infill: &InfillSettings,
    width_mm: f64,
    shells: &ShellSettings,
) -> Result<Vec<LayerRegions>> {
    let walls = checked_walls(slices, infill, width_mm, shells)?;
    Ok(regions_of(slices, &walls, width_mm, shells))
}

fn checked_walls(
    slices: &Slices,
    infill: &InfillSettings,
    width_mm: f64,
    shells: &ShellSettings,
) -> Result<Vec<infill::Walls>> {
    infill.validate()?;
    shells.validate()?;
    if !(width_mm.is_finite() && width_mm > 0.0) {
        return Err(Error::setting(
            "line_width",
            format!("line width {width_mm} mm must be positive and finite"),
        ));
    }
    slices
        .layers
        .par_iter()
        .enumerate()
        .map(|(k, l)| {
            infill::walls(&l.loops, infill)
                .map_err(|e| e.prefixed(&format!("layer {k} (z {}): ", l.z)))
        })
        .collect()
}

/// The module's rule ([`regions`]) on walls already made.
fn regions_of(
    slices: &Slices,
    walls: &[infill::Walls],
    width_mm: f64,
    shells: &ShellSettings,
) -> Vec<LayerRegions> {
    let n = walls.len();
    let empty: Region = Vec::new();
    let area = |j: isize| -> &Region {
        if j < 0 || j as usize >= n {
            &empty
        } else {
            &walls[j as usize].region
        }
    };
    // Layers in a shell: PrusaSlicer spreads a shell only when its count is
    // not 0, then over at least the minimum thickness.
    let count = |k: usize, top: bool| -> usize {
        let d = slices.layers[k].thickness;
        match top {
            true if shells.top_layers > 0 => {
                ShellSettings::layers(shells.top_layers, shells.top_min_thickness_mm, d)
            }
            false if shells.bottom_layers > 0 => {
                ShellSettings::layers(shells.bottom_layers, shells.bottom_min_thickness_mm, d)
            }
            _ => 0,
        }
    };
    let sliver = width_mm / 10.0;
    let surfaces: Vec<Surfaces> = (0..n)
        .into_par_iter()
        .map(|k| {
            let a = &walls[k].region;
            let r = &walls[k].infill_region;
            let ki = k as isize;
            let mut st = if count(k, true) == 0 {
                Vec::new()
            } else if k + 1 < n {
                opening(&minus(a, area(ki + 1)), sliver)
            } else {
                a.clone()
            };
            let sb = if count(k, false) == 0 {
                Vec::new()
            } else if k > 0 {
                opening(&minus(a, area(ki - 1)), sliver)
            } else {
                a.clone()
            };
            st = minus(&st, &sb);
            // Only the surfaces' parts inside the infill region count for
            // it; on a wall they seldom reach it, and then the region is
            // left as it is without a boolean.
            let st_in = meet(&st, r);
            let sb_in = meet(&sb, r);
            let mut internal = minus(&minus(r, &st_in), &sb_in);
            let mut small = Vec::new();
            if shells.solid_below_area_mm2 > 0.0 {
                let mut keep = Vec::new();
                for (island, area) in polygon::islands(&internal) {
                    if area <= shells.solid_below_area_mm2 {
                        small.extend(island);
                    } else {
                        keep.extend(island);
                    }
                }
                internal = keep;
            }
            let grow = |touch: &Region| -> Region {
                if touch.is_empty() {
                    return Vec::new();
                }
                meet(&tidy(polygon::offset(touch, EXTERNAL_INFILL_MARGIN_MM)), r)
            };
            let bottom = grow(&sb_in);
            let top = minus(&grow(&st_in), &bottom);
            let external = plus(&top, &bottom);
            internal = minus(&internal, &external);
            small = minus(&small, &external);
            let top_shadow = if count(k, true) > 1 {
                plus(&st, &top)
            } else {
                Vec::new()
            };
            let bottom_shadow = if count(k, false) > 1 {
                plus(&sb, &bottom)
            } else {
                Vec::new()
            };
            Surfaces {
                top,
                bottom,
                internal,
                small,
                top_shadow,
                bottom_shadow,
            }
        })
        .collect();
    let margin = 3.0 * width_mm;
    (0..n)
        .into_par_iter()
        .map(|k| {
            let s = &surfaces[k];
            // Internal and small-region solid: what the shells may claim.
            let open_k = plus(&s.internal, &s.small);
            let mut solid = s.small.clone();
            let shadows = (k + 1..n)
                .take_while(|&i| i - k < count(i, true))
                .map(|i| &surfaces[i].top_shadow)
                .chain(
                    (0..k)
                        .rev()
                        .take_while(|&i| k - i < count(i, false))
                        .map(|i| &surfaces[i].bottom_shadow),
                );
            for shadow in shadows {
                let x = meet(shadow, &open_k);
                if x.is_empty() {
                    continue;
                }
                let narrow = minus(&x, &opening(&x, margin));
                let x = if narrow.is_empty() {
                    x
                } else {
                    plus(&x, &meet(&tidy(polygon::offset(&narrow, margin)), &open_k))
                };
                solid = plus(&solid, &x);
            }
            let sparse = minus(&s.internal, &solid);
            let solid = plus(&meet(&solid, &open_k), &s.bottom);
            LayerRegions {
                top: s.top.clone(),
                solid,
                sparse,
            }
        })
        .collect()
}

/// Every layer's toolpaths with solid shells: walls, top surface, solid and
/// sparse infill. `infill` gives the walls, line spacing and sparse pattern;
/// `width_mm` is the bead's width w; `shells` what is solid ([`regions`]:
/// PrusaSlicer 2.5's rule; solid and top lines clipped half a spacing inside
/// their region); `anchors` how the sparse infill lines are joined
/// ([`crate::slice::connect`]; solid lines are joined to the next when the
/// boundary between them is at most 3 line spacings, with no anchors, as
/// PrusaSlicer joins them). In parallel over layers.
///
/// # Errors
/// As [`regions`]; anchors out of range.
pub fn toolpaths(
    slices: &Slices,
    infill: &InfillSettings,
    width_mm: f64,
    shells: &ShellSettings,
    anchors: &Anchors,
) -> Result<Vec<LayerPaths>> {
    anchors.validate()?;
    let walls = checked_walls(slices, infill, width_mm, shells)?;
    let regions = regions_of(slices, &walls, width_mm, shells);
    let n = walls.len();
    let solid_settings = |k: usize| InfillSettings {
        pattern: Pattern::Lines,
        density: 1.0,
        angle_deg: shells.solid_angle_deg + if k % 2 == 1 { 90.0 } else { 0.0 },
        ..*infill
    };
    // Solid lines are linked to the next line along the boundary when that
    // is at most 3 line spacings, and their free ends get no anchor
    // (PrusaSlicer's Fill.cpp: `link_max_length = 3 * spacing` at a density
    // over 80 %, anchors only for sparse infill; FillRectilinear.cpp
    // `traverse_graph_generate_polylines`).
    let solid_anchors = Anchors {
        length_mm: 0.0,
        max_mm: 3.0 * infill.line_width,
    };
    (0..n)
        .into_par_iter()
        .map(|k| {
            let w = &walls[k];
            let mut out = w.paths.clone();
            let mut pos = w.pos;
            let LayerRegions { top, solid, sparse } = &regions[k];
            // Solid lines end half a spacing inside their region, so the
            // bead's end meets its edge (PrusaSlicer's FillRectilinear
            // clips to the surface shrunk by half a spacing).
            let half = infill.line_width / 2.0;
            let inset = |r: &Region| {
                if r.is_empty() {
                    Vec::new()
                } else {
                    tidy(polygon::offset(r, -half))
                }
            };
            let (top, solid) = (&inset(top), &inset(solid));
            // Sparse lines end on PrusaSlicer's fill surface shrunk by half
            // a spacing s: its surface lies w/2 + (n - 3/4) s inside the
            // section (the outer wall's centre w/2 in, the next walls s
            // apart, the surface half a spacing past the last wall less
            // `infill_overlap`, 25 % of a spacing), none with no walls;
            // this region lies n s in (the section itself with no walls).
            // A full density is solid infill to PrusaSlicer: clipped and
            // linked as the solid lines, none of the sparse rules.
            let full = infill.density >= 1.0;
            let n_walls = infill.perimeters as f64;
            let sparse_inset = if full || infill.perimeters == 0 {
                half
            } else {
                0.5 * width_mm + (n_walls - 0.75) * infill.line_width + half
                    - n_walls * infill.line_width
            };
            let sparse = &if sparse.is_empty() {
                Vec::new()
            } else {
                tidy(polygon::offset(sparse, -sparse_inset))
            };
            let ss = solid_settings(k);
            let prefix = |e: Error| e.prefixed(&format!("layer {k} (z {}): ", slices.layers[k].z));
            let mut travel = out.travel_length;
            let mut fill = |r: &Region, s: &InfillSettings, a: &Anchors, sparse: bool| {
                infill::fill(r, s, a, sparse, &mut pos, &mut travel).map_err(prefix)
            };
            let (t, lt) = fill(top, &ss, &solid_anchors, false)?;
            let (sd, ls) = fill(solid, &ss, &solid_anchors, false)?;
            let sparse_anchors = if full { &solid_anchors } else { anchors };
            let (f, lf) = fill(sparse, infill, sparse_anchors, !full)?;
            out.travel_length = travel;
            out.top_solid = t;
            out.solid = sd;
            out.infill = f;
            out.solid_length = lt + ls;
            out.infill_length = lf;
            out.extrusion_length += lt + ls + lf;
            islands::order(&mut out);
            out.turning_points = infill::turning_points(out.paths());
            Ok(out)
        })
        .collect()
}
