//! Perimeters and infill toolpaths of a layer (paper Fig 8 c-f: per layer the
//! total extruded path length L_T and the number of turning points n_point).
//!
//! # Region, perimeters, infill region
//! A layer's region is its oriented loops (outer boundaries counter-clockwise,
//! holes clockwise: see [`crate::slice`]) taken as one polygon set (non-zero
//! winding). Open chains of a layer are not part of it. With line width `w`:
//!
//! * perimeter shell `k` (0-based, `k < perimeters`) is the region offset
//!   inward by `(k + 1/2) w`: the centre line of a wall `w` wide whose outer
//!   edge touches the previous wall's inner edge (or the region's boundary).
//!   Shells stop early when the offset vanishes. Corners where the offset
//!   grows (reflex corners, e.g. around holes) get mitred joins, cut off below
//!   an interior angle of about 39 degrees (a miter limit of 3 offsets).
//! * The infill region is the region offset inward by `perimeters * w` (the
//!   innermost wall's inner edge), or the region itself with no perimeters.
//!
//! # Patterns
//! Straight lines in families of parallel lines, spaced `s` apart, with the
//! line distance defined as Cura does: `s = k w / rho` for density `rho` and
//! `k` line families, so each family extrudes a fraction `rho / k` of the area
//! and the whole pattern about `rho` (infill length about `rho A / w` over an
//! area `A`).
//!
//! | pattern | families (direction, from `angle_deg`) | `k` |
//! |---|---|---|
//! | [`Pattern::Lines`] | 0 | 1 |
//! | [`Pattern::Grid`] | 0, 90 | 2 |
//! | [`Pattern::Triangles`] | 0, 60, 120, through common points | 3 |
//! | [`Pattern::Trihexagon`] | 0, 60, 120, the first shifted by `s/2` (kagome) | 3 |
//!
//! Lines are fixed in model coordinates (a global grid, as slicers use, so
//! layers line up): a family with direction `d = (cos phi, sin phi)` and normal
//! `n = (-sin phi, cos phi)` has the lines `n . p = c + i s` for every integer
//! `i`, with phase `c = n . o` for the pattern's origin `o`
//! ([`InfillSettings::origin`]; `s/2` more for the trihexagon's first family). For
//! three families at 60 degrees with the same origin, every crossing of two lines lies
//! on a line of the third family (triangles); the trihexagon's shift puts
//! those crossings half-way between, giving hexagons and triangles. The lines
//! are clipped to the infill region by their crossings with its edges
//! (`slice::scanline`: lines on its boundary are dropped),
//! and pieces of one line that touch are merged.
//!
//! # Order and travel
//! Perimeters first, outermost shell first, each shell's contours in the
//! order the offset gives them (shape by shape, outer boundary then holes);
//! each closed contour starts at its vertex nearest to where the previous path
//! ended. Then the infill segments, greedily: the next segment is the one with
//! an endpoint nearest to the current position (either end, so segments may be
//! reversed), found with a 2-d tree over the endpoints with deletion, so
//! ordering costs about O(n log n) for n segments. Travel length is the sum of
//! the straight jumps between consecutive paths of the layer (perimeters, then
//! infill), not the move to the layer's first point.
//!
//! # Turning points
//! `n_point` ([`LayerPaths::turning_points`]) is counted on the layer's whole
//! toolpath as one polyline: the points of every path in order (a closed
//! perimeter passes through its first point again at its end), consecutive
//! paths joined by their travel moves, and consecutive points closer than
//! 1e-9 mm merged. Every interior vertex of that polyline where the heading
//! changes by more than 1e-6 rad counts once; the polyline's very first and
//! last points never count. So a perimeter's corners all count when the
//! toolpath goes on after it (its seam is turned at when leaving it), two
//! nested square perimeters alone give 3 + 1 + 1 + 3 = 8, and an infill
//! segment's two ends count where the travel move turns.
//!
//! # Precision and cost
//! Offsets are Clipper2's (mitred, miter limit 3) on a 1 um integer grid, so
//! the walls and the infill region are exact to 0.5 um; the pattern lines
//! are clipped in floating point, their crossings with the edges exact to
//! rounding. The offsets dominate the cost (about 80 us for a 78-vertex
//! layer of the WebXR hand); clipping and ordering are small beside them.

use crate::slice::connect::{self, Anchors};
use crate::slice::islands::Feature;
use crate::slice::polygon;
use crate::slice::scanline;
use crate::slice::{Loop, Slices};
use crate::{Error, Result};
use rayon::prelude::*;
use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

/// Most pattern lines (over all families) one layer may need before clipping.
pub const MAX_PATTERN_LINES: usize = 10_000_000;

/// Most perimeter shells accepted.
pub const MAX_PERIMETERS: usize = 10_000;

/// Heading change (rad) above which a vertex is a turning point.
const TURN_EPS: f64 = 1e-6;

/// Points closer than this (mm) are one point of the toolpath.
const MERGE_EPS: f64 = 1e-9;

/// An infill pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Pattern {
    /// One family of parallel lines.
    Lines,
    /// Two families, at 0 and 90 degrees.
    Grid,
    /// Three families at 0, 60 and 120 degrees through common points.
    Triangles,
    /// Three families at 0, 60 and 120 degrees forming hexagons and triangles.
    Trihexagon,
}

impl Pattern {
    /// Every pattern: lines, grid, triangles, trihexagon.
    pub fn all() -> [Pattern; 4] {
        [
            Pattern::Lines,
            Pattern::Grid,
            Pattern::Triangles,
            Pattern::Trihexagon,
        ]
    }

    /// The pattern's name: "lines", "grid", "triangles" or "trihexagon".
    pub fn name(self) -> &'static str {
        match self {
            Pattern::Lines => "lines",
            Pattern::Grid => "grid",
            Pattern::Triangles => "triangles",
            Pattern::Trihexagon => "trihexagon",
        }
    }

    /// The line families: (direction relative to the infill angle in degrees,
    /// phase as a fraction of the line spacing).
    fn families(self) -> &'static [(f64, f64)] {
        match self {
            Pattern::Lines => &[(0.0, 0.0)],
            Pattern::Grid => &[(0.0, 0.0), (90.0, 0.0)],
            Pattern::Triangles => &[(0.0, 0.0), (60.0, 0.0), (120.0, 0.0)],
            Pattern::Trihexagon => &[(0.0, 0.5), (60.0, 0.0), (120.0, 0.0)],
        }
    }
}

impl fmt::Display for Pattern {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Pattern {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        Pattern::all()
            .into_iter()
            .find(|p| p.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| {
                Error::InvalidArgument(format!(
                    "unknown infill pattern {s:?}: expected lines, grid, triangles or trihexagon"
                ))
            })
    }
}

/// Settings of [`layer_paths`] and [`toolpaths`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InfillSettings {
    /// Infill pattern.
    pub pattern: Pattern,
    /// Infill density rho in (0, 1] (a fraction, not percent).
    pub density: f64,
    /// Direction of the pattern's first line family, degrees from +x
    /// (counter-clockwise), finite.
    pub angle_deg: f64,
    /// Extrusion line width w (mm, > 0).
    pub line_width: f64,
    /// Number of perimeter shells (at most [`MAX_PERIMETERS`]).
    pub perimeters: usize,
    /// The point every family's first line passes through (mm, finite):
    /// the pattern's frame in model coordinates. PrusaSlicer puts it at the
    /// centre of the object's bounding box, so where a small section falls
    /// between the lines depends on it.
    pub origin: [f64; 2],
}

impl Default for InfillSettings {
    /// Triangles at 20 %, angle 0, 0.4 mm lines, 2 perimeters, lines
    /// through the origin.
    fn default() -> Self {
        Self {
            pattern: Pattern::Triangles,
            density: 0.2,
            angle_deg: 0.0,
            line_width: 0.4,
            perimeters: 2,
            origin: [0.0, 0.0],
        }
    }
}

impl InfillSettings {
    /// Line spacing s of each family (mm): `k w / rho` (see the module doc).
    pub fn spacing(&self) -> f64 {
        self.pattern.families().len() as f64 * self.line_width / self.density
    }

    /// Each line family's direction `d`, normal `n` and phase `c` (its lines
    /// are `n . p = c + i s`, through the origin; see the module doc).
    fn line_families(&self) -> Vec<([f64; 2], [f64; 2], f64)> {
        let spacing = self.spacing();
        self.pattern
            .families()
            .iter()
            .map(|&(a, phase)| {
                let (sn, cs) = ((self.angle_deg + a) * PI / 180.0).sin_cos();
                // n . (p - origin) = c + i s
                let c = phase * spacing + (-sn * self.origin[0] + cs * self.origin[1]);
                ([cs, sn], [-sn, cs], c)
            })
            .collect()
    }

    /// Check the settings: a density in (0, 1], a finite angle and origin,
    /// a positive finite line width, at most [`MAX_PERIMETERS`] perimeters.
    /// The error is an [`Error::InvalidSetting`] naming the field
    /// (`density`, `angle_deg`, `origin`, `line_width`, `perimeters`). [`toolpaths`] and
    /// [`layer_paths`] call it first.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &'static str, m: String| Err(Error::setting(field, m));
        if !(self.density.is_finite() && self.density > 0.0 && self.density <= 1.0) {
            return bad(
                "density",
                format!("infill density {} must be in (0, 1]", self.density),
            );
        }
        if !self.angle_deg.is_finite() {
            return bad(
                "angle_deg",
                format!("infill angle_deg {} must be finite", self.angle_deg),
            );
        }
        if !self.origin.iter().all(|c| c.is_finite()) {
            return bad(
                "origin",
                format!(
                    "infill origin ({}, {}) mm must be finite",
                    self.origin[0], self.origin[1]
                ),
            );
        }
        if !(self.line_width.is_finite() && self.line_width > 0.0) {
            return bad(
                "line_width",
                format!("line_width {} must be positive and finite", self.line_width),
            );
        }
        if self.perimeters > MAX_PERIMETERS {
            return bad(
                "perimeters",
                format!(
                    "perimeters {} is more than the limit {MAX_PERIMETERS}",
                    self.perimeters
                ),
            );
        }
        Ok(())
    }
}

/// The toolpaths of one layer and their measures.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LayerPaths {
    /// Perimeter contours in print order, each closed: its first point is
    /// repeated at its end.
    pub perimeters: Vec<Vec<[f64; 2]>>,
    /// How many of `perimeters`, from the first, are the outermost shell
    /// (the external perimeters, which slicers print at their own speed).
    pub external_perimeters: usize,
    /// Top-surface solid infill segments in print order (the layer's parts
    /// with nothing above them; [`crate::slice::shells`]); empty from
    /// [`toolpaths`] and [`layer_paths`].
    pub top_solid: Vec<Vec<[f64; 2]>>,
    /// Other solid infill segments in print order (top and bottom shells
    /// below or above the surface, small regions; [`crate::slice::shells`]);
    /// empty from [`toolpaths`] and [`layer_paths`].
    pub solid: Vec<Vec<[f64; 2]>>,
    /// Sparse infill segments in print order, each printed from its first
    /// point to its last (two points: every pattern is made of straight
    /// lines).
    pub infill: Vec<Vec<[f64; 2]>>,
    /// L_T: extruded length, perimeters, solid and sparse infill (mm).
    pub extrusion_length: f64,
    /// Extruded length of the sparse infill alone (mm).
    pub infill_length: f64,
    /// Extruded length of the solid infill, top surfaces included (mm).
    pub solid_length: f64,
    /// Sum of the jumps between consecutive paths of the layer (mm).
    pub travel_length: f64,
    /// n_point: turning points of the layer's whole toolpath (module doc).
    pub turning_points: usize,
    /// The print order when the layer has more than one island
    /// ([`crate::slice::islands`]): every path once, as its list and its
    /// index there. Empty: perimeters, top solid, solid, then sparse infill.
    pub order: Vec<(Feature, usize)>,
}

impl LayerPaths {
    /// Every path in print order: [`LayerPaths::order`], or when it is
    /// empty perimeters, top solid, solid, then sparse infill.
    pub fn paths(&self) -> Box<dyn Iterator<Item = &Vec<[f64; 2]>> + '_> {
        if self.order.is_empty() {
            Box::new(
                self.perimeters
                    .iter()
                    .chain(&self.top_solid)
                    .chain(&self.solid)
                    .chain(&self.infill),
            )
        } else {
            Box::new(self.order.iter().map(|&(f, i)| &self.list(f)[i]))
        }
    }

    /// The list of `feature`'s paths.
    pub fn list(&self, feature: Feature) -> &[Vec<[f64; 2]>] {
        match feature {
            Feature::Perimeter => &self.perimeters,
            Feature::TopSolid => &self.top_solid,
            Feature::Solid => &self.solid,
            Feature::Infill => &self.infill,
        }
    }
}

/// Toolpaths of one layer from its oriented loops.
///
/// # Errors
/// [`Error::InvalidSetting`] for settings out of range (naming the field) and
/// a layer whose pattern needs more than [`MAX_PATTERN_LINES`] lines (naming
/// `line_width`); [`Error::InvalidArgument`] for a loop with a non-finite
/// point.
pub fn layer_paths(loops: &[Loop], settings: &InfillSettings) -> Result<LayerPaths> {
    settings.validate()?;
    paths_of(loops, settings)
}

/// Toolpaths of every layer (in parallel over layers); each layer's open
/// chains are left out.
///
/// # Errors
/// As [`layer_paths`]; a layer's error names the layer and its height.
pub fn toolpaths(slices: &Slices, settings: &InfillSettings) -> Result<Vec<LayerPaths>> {
    settings.validate()?;
    slices
        .layers
        .par_iter()
        .enumerate()
        .map(|(k, l)| {
            paths_of(&l.loops, settings)
                .map_err(|e| e.prefixed(&format!("layer {k} (z {}): ", l.z)))
        })
        .collect()
}

/// The distance of two points (mm). `sqrt(dx^2 + dy^2)`, not `hypot`:
/// libm's hypot guards against overflow that coordinates in mm never reach,
/// and cost an eighth of an estimate (profiled).
pub(crate) fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
    (dx * dx + dy * dy).sqrt()
}

pub(crate) fn polyline_length(p: &[[f64; 2]]) -> f64 {
    p.windows(2).map(|w| dist(w[0], w[1])).sum()
}

/// A layer's walls: its perimeters (in `paths`), its region (the loops as
/// one polygon set) and its infill region (inside the innermost wall; empty
/// when the shells vanish), and where the head is after the walls.
pub(crate) struct Walls {
    pub paths: LayerPaths,
    pub region: Vec<Vec<[f64; 2]>>,
    pub infill_region: Vec<Vec<[f64; 2]>>,
    pub pos: Option<[f64; 2]>,
}

/// The perimeters and regions of a layer (the module doc's first part).
pub(crate) fn walls(loops: &[Loop], s: &InfillSettings) -> Result<Walls> {
    for (i, l) in loops.iter().enumerate() {
        if let Some(q) = l
            .points
            .iter()
            .find(|q| !(q[0].is_finite() && q[1].is_finite()))
        {
            return Err(Error::InvalidArgument(format!(
                "loop {i} has a non-finite point ({}, {})",
                q[0], q[1]
            )));
        }
    }
    let region: Vec<Vec<[f64; 2]>> = loops
        .iter()
        .filter(|l| l.points.len() >= 3)
        .map(|l| l.points.clone())
        .collect();
    let mut out = LayerPaths::default();
    let mut pos: Option<[f64; 2]> = None;
    if region.is_empty() {
        return Ok(Walls {
            paths: out,
            region,
            infill_region: Vec::new(),
            pos,
        });
    }
    let w = s.line_width;
    let mut vanished = false;
    for k in 0..s.perimeters {
        let shell = polygon::offset(&region, -(k as f64 + 0.5) * w);
        if shell.is_empty() {
            vanished = true;
            break;
        }
        for c in shell {
            let start = match pos {
                Some(p) => (0..c.len())
                    .min_by(|&i, &j| dist(c[i], p).total_cmp(&dist(c[j], p)))
                    .unwrap_or(0),
                None => 0,
            };
            let mut closed: Vec<[f64; 2]> = c[start..].iter().chain(&c[..start]).copied().collect();
            closed.push(closed[0]);
            if let Some(p) = pos {
                out.travel_length += dist(p, closed[0]);
            }
            pos = closed.last().copied();
            out.extrusion_length += polyline_length(&closed);
            out.perimeters.push(closed);
            if k == 0 {
                out.external_perimeters += 1;
            }
        }
    }
    let infill_region = if vanished {
        Vec::new()
    } else if s.perimeters == 0 {
        region.clone()
    } else {
        polygon::offset(&region, -(s.perimeters as f64) * w)
    };
    Ok(Walls {
        paths: out,
        region,
        infill_region,
        pos,
    })
}

/// A box: min x, min y, max x, max y (mm).
type Bbox = [f64; 4];

/// PrusaSlicer's `make_fill_lines` leaves out the lines of a family within
/// one spacing of the surface's extent across them ("lines which fully
/// overlap with the infill perimeter"), the extent taken per surface (an
/// outer contour with its holes). `region` is that surface shrunk by half
/// a spacing, so the lines within half a spacing of its outer contour's
/// extent go.
fn drop_edge_lines(region: &[Vec<[f64; 2]>], s: &InfillSettings, segs: &mut Vec<[[f64; 2]; 2]>) {
    let outers: Vec<&Vec<[f64; 2]>> = region
        .iter()
        .filter(|c| c.len() >= 3 && crate::slice::signed_area(c) > 0.0)
        .collect();
    if outers.is_empty() || segs.is_empty() {
        return;
    }
    let margin = 0.5 * s.line_width;
    let normals: Vec<[f64; 2]> = s.line_families().iter().map(|f| f.1).collect();
    let dot = |u: [f64; 2], v: &[f64; 2]| u[0] * v[0] + u[1] * v[1];
    // Per outer contour: its box, and its extent along each family's normal.
    let extents: Vec<(Bbox, Vec<(f64, f64)>)> = outers
        .iter()
        .map(|o| {
            let bb = crate::slice::bbox(o.iter());
            let ext = normals
                .iter()
                .map(|n| {
                    o.iter()
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                            let u = dot(*n, p);
                            (lo.min(u), hi.max(u))
                        })
                })
                .collect();
            (bb, ext)
        })
        .collect();
    segs.retain(|g| {
        let d = [g[1][0] - g[0][0], g[1][1] - g[0][1]];
        let mid = [0.5 * (g[0][0] + g[1][0]), 0.5 * (g[0][1] + g[1][1])];
        // The family: the normal most nearly across the segment.
        let Some(f) = (0..normals.len()).min_by(|&a, &b| {
            dot(d, &normals[a])
                .abs()
                .total_cmp(&dot(d, &normals[b]).abs())
        }) else {
            return true;
        };
        let inside = |i: usize| {
            let bb = extents[i].0;
            outers.len() == 1
                || (mid[0] >= bb[0]
                    && mid[0] <= bb[2]
                    && mid[1] >= bb[1]
                    && mid[1] <= bb[3]
                    && crate::slice::contains(outers[i], mid))
        };
        // The smallest outer contour around it (an island in a hole).
        let Some(o) = (0..outers.len()).filter(|&i| inside(i)).min_by(|&a, &b| {
            let area = |i: usize| {
                (extents[i].0[2] - extents[i].0[0]) * (extents[i].0[3] - extents[i].0[1])
            };
            area(a).total_cmp(&area(b))
        }) else {
            return true;
        };
        let (lo, hi) = extents[o].1[f];
        let u = dot(mid, &normals[f]);
        u >= lo + margin && u <= hi - margin
    });
}
/// `region` filled with the pattern of `s`, its lines joined along the
/// boundary by `anchors` ([`crate::slice::connect`]), ordered from `pos`
/// (which moves to the end of the last path), the travel between paths
/// added to `travel`: the paths and their extruded length (mm). `sparse`:
/// PrusaSlicer's rules for sparse infill, where `region` is the surface
/// already shrunk by half a spacing ([`drop_edge_lines`]; the lines cover
/// the wall beside them, [`connect::join`]).
pub(crate) fn fill(
    region: &[Vec<[f64; 2]>],
    s: &InfillSettings,
    anchors: &Anchors,
    sparse: bool,
    pos: &mut Option<[f64; 2]>,
    travel: &mut f64,
) -> Result<(Vec<Vec<[f64; 2]>>, f64)> {
    if region.is_empty() {
        return Ok((Vec::new(), 0.0));
    }
    let mut segs = clip_pattern(region, s)?;
    if sparse {
        drop_edge_lines(region, s, &mut segs);
    }
    let paths = connect::join(region, &segs, anchors, sparse.then_some(s.line_width));
    let length = paths.iter().map(|p| polyline_length(p)).sum();
    Ok((order_paths(paths, pos, travel), length))
}

fn paths_of(loops: &[Loop], s: &InfillSettings) -> Result<LayerPaths> {
    let Walls {
        paths: mut out,
        infill_region,
        mut pos,
        ..
    } = walls(loops, s)?;
    let (segs, length) = fill(
        &infill_region,
        s,
        &Anchors::none(),
        false,
        &mut pos,
        &mut out.travel_length,
    )?;
    out.infill = segs;
    out.infill_length = length;
    out.extrusion_length += length;
    out.turning_points = turning_points(out.paths());
    Ok(out)
}

/// The pattern's lines clipped to the region: straight segments, unordered.
fn clip_pattern(region: &[Vec<[f64; 2]>], s: &InfillSettings) -> Result<Vec<[[f64; 2]; 2]>> {
    let spacing = s.spacing();
    let fams = s.line_families();
    let proj = |v: [f64; 2], p: &[f64; 2]| v[0] * p[0] + v[1] * p[1];
    let range = |v: [f64; 2]| {
        region
            .iter()
            .flatten()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                let x = proj(v, p);
                (lo.min(x), hi.max(x))
            })
    };
    // Line index ranges per family, checked against the cap before allocating.
    let mut plan = Vec::with_capacity(fams.len());
    let mut total = 0.0;
    for &(d, n, c) in &fams {
        let (umin, umax) = range(n);
        let (i0, i1) = (
            ((umin - c) / spacing).ceil(),
            ((umax - c) / spacing).floor(),
        );
        total += (i1 - i0 + 1.0).max(0.0);
        plan.push((d, n, c, i0, i1, range(d)));
    }
    if total > MAX_PATTERN_LINES as f64 {
        // Named by the line width (the density, at most 1, cannot make
        // the spacing finer than the pattern's families times the width).
        return Err(Error::setting(
            "line_width",
            format!(
                "the {} infill needs {total} lines on this layer (line_width {}, density {}: spacing {spacing}); the limit is {MAX_PATTERN_LINES}",
                s.pattern, s.line_width, s.density
            ),
        ));
    }
    let extent = plan.iter().map(|p| p.5 .1 - p.5 .0).fold(1.0f64, f64::max);
    let eps = 1e-9 * extent;
    let mut segs = Vec::new();
    for (d, n, c, i0, i1, _) in plan {
        scanline::clip_family(
            region,
            (d, n),
            (c, spacing),
            (i0 as i64, i1 as i64),
            eps,
            &mut segs,
        );
    }
    Ok(segs)
}

/// Greedy nearest-neighbour order of the paths from `pos` (each may be
/// reversed), the travel between them added to `travel` (not the jump to
/// the first from no position).
fn order_paths(
    paths: Vec<Vec<[f64; 2]>>,
    pos: &mut Option<[f64; 2]>,
    travel: &mut f64,
) -> Vec<Vec<[f64; 2]>> {
    let mut out = Vec::with_capacity(paths.len());
    let paths: Vec<Vec<[f64; 2]>> = paths.into_iter().filter(|p| !p.is_empty()).collect();
    if paths.is_empty() {
        return out;
    }
    let ends: Vec<[f64; 2]> = paths.iter().flat_map(|g| [g[0], g[g.len() - 1]]).collect();
    let mut tree = KdTree::new(&ends);
    let mut here = pos.unwrap_or(paths[0][0]);
    let mut slots: Vec<Option<Vec<[f64; 2]>>> = paths.into_iter().map(Some).collect();
    for _ in 0..slots.len() {
        let Some(e) = tree.nearest(here) else { break };
        tree.remove(e);
        tree.remove(e ^ 1);
        let Some(mut g) = slots[e / 2].take() else {
            continue;
        };
        if e % 2 == 1 {
            g.reverse();
        }
        if pos.is_some() {
            *travel += dist(here, g[0]);
        }
        here = g[g.len() - 1];
        *pos = Some(here);
        out.push(g);
    }
    out
}

/// Turning points of the paths joined in order (see the module doc).
pub(crate) fn turning_points<'a>(paths: impl Iterator<Item = &'a Vec<[f64; 2]>>) -> usize {
    let mut pts: Vec<[f64; 2]> = Vec::new();
    for q in paths.flatten() {
        if pts.last().is_none_or(|&l| dist(l, *q) > MERGE_EPS) {
            pts.push(*q);
        }
    }
    pts.windows(3)
        .filter(|w| {
            let (u, v) = (
                [w[1][0] - w[0][0], w[1][1] - w[0][1]],
                [w[2][0] - w[1][0], w[2][1] - w[1][1]],
            );
            let cross = u[0] * v[1] - u[1] * v[0];
            let dot = u[0] * v[0] + u[1] * v[1];
            cross.abs().atan2(dot) > TURN_EPS
        })
        .count()
}

/// A 2-d tree over points with deletion: nearest live point queries.
///
/// Implicit and balanced: the subtree of the index range `[lo, hi)` has its
/// splitting point at `mid = (lo + hi) / 2`, split on x at even depths and y at
/// odd; `live[mid]` counts the subtree's live points, so emptied subtrees are
/// skipped.
struct KdTree {
    pts: Vec<[f64; 2]>,
    /// Original index of each tree slot.
    id: Vec<usize>,
    /// Tree slot of each original index.
    slot: Vec<usize>,
    dead: Vec<bool>,
    live: Vec<u32>,
}

impl KdTree {
    fn new(points: &[[f64; 2]]) -> Self {
        let n = points.len();
        let mut order: Vec<usize> = (0..n).collect();
        let mut live = vec![0u32; n];
        Self::build(points, &mut order, 0, n, 0, &mut live);
        let mut slot = vec![0; n];
        for (k, &i) in order.iter().enumerate() {
            slot[i] = k;
        }
        KdTree {
            pts: order.iter().map(|&i| points[i]).collect(),
            id: order,
            slot,
            dead: vec![false; n],
            live,
        }
    }

    fn build(
        p: &[[f64; 2]],
        order: &mut [usize],
        lo: usize,
        hi: usize,
        depth: usize,
        live: &mut [u32],
    ) {
        if lo >= hi {
            return;
        }
        let mid = (lo + hi) / 2;
        let axis = depth % 2;
        order[lo..hi].select_nth_unstable_by(mid - lo, |&a, &b| p[a][axis].total_cmp(&p[b][axis]));
        live[mid] = (hi - lo) as u32;
        Self::build(p, order, lo, mid, depth + 1, live);
        Self::build(p, order, mid + 1, hi, depth + 1, live);
    }

    fn remove(&mut self, i: usize) {
        let k = self.slot[i];
        if self.dead[k] {
            return;
        }
        self.dead[k] = true;
        let (mut lo, mut hi) = (0, self.pts.len());
        loop {
            let mid = (lo + hi) / 2;
            self.live[mid] -= 1;
            match k.cmp(&mid) {
                std::cmp::Ordering::Equal => break,
                std::cmp::Ordering::Less => hi = mid,
                std::cmp::Ordering::Greater => lo = mid + 1,
            }
        }
    }

    /// Original index of the live point nearest `q`.
    fn nearest(&self, q: [f64; 2]) -> Option<usize> {
        let mut best = (f64::INFINITY, usize::MAX);
        self.search(q, 0, self.pts.len(), 0, &mut best);
        (best.1 != usize::MAX).then(|| self.id[best.1])
    }

    fn search(&self, q: [f64; 2], lo: usize, hi: usize, depth: usize, best: &mut (f64, usize)) {
        if lo >= hi {
            return;
        }
        let mid = (lo + hi) / 2;
        if self.live[mid] == 0 {
            return;
        }
        let p = self.pts[mid];
        if !self.dead[mid] {
            let d2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
            if d2 < best.0 {
                *best = (d2, mid);
            }
        }
        let axis = depth % 2;
        let diff = q[axis] - p[axis];
        let (near, far) = if diff < 0.0 {
            ((lo, mid), (mid + 1, hi))
        } else {
            ((mid + 1, hi), (lo, mid))
        };
        self.search(q, near.0, near.1, depth + 1, best);
        if diff * diff < best.0 {
            self.search(q, far.0, far.1, depth + 1, best);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kd_tree_matches_brute_force_with_deletions() {
        // A deterministic scatter (LCG).
        let mut x = 12345u64;
        let mut rnd = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let pts: Vec<[f64; 2]> = (0..500).map(|_| [rnd() * 10.0, rnd() * 10.0]).collect();
        let mut tree = KdTree::new(&pts);
        let mut alive = vec![true; pts.len()];
        for step in 0..pts.len() {
            let q = [rnd() * 12.0 - 1.0, rnd() * 12.0 - 1.0];
            let got = tree.nearest(q).unwrap();
            let want = (0..pts.len())
                .filter(|&i| alive[i])
                .min_by(|&a, &b| dist(pts[a], q).total_cmp(&dist(pts[b], q)))
                .unwrap();
            assert_eq!(dist(pts[got], q), dist(pts[want], q), "step {step}");
            tree.remove(got);
            alive[got] = false;
        }
        assert_eq!(tree.nearest([0.0, 0.0]), None);
    }

    #[test]
    fn turning_points_of_a_square_and_a_straight_line() {
        let sq = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]];
        assert_eq!(turning_points([sq.clone()].iter()), 3);
        // Leaving the seam along the diagonal turns there too.
        let inner = vec![[0.5, 0.5], [0.6, 0.5], [0.6, 0.6], [0.5, 0.6], [0.5, 0.5]];
        assert_eq!(turning_points([sq, inner].iter()), 8);
        let a = vec![[0.0, 0.0], [1.0, 0.0]];
        let b = vec![[2.0, 0.0], [3.0, 0.0]];
        assert_eq!(turning_points([a, b].iter()), 0);
    }
}
