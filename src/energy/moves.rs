//! The moves a slicer writes for the model's toolpaths, and their time
//! (Eq 28 from the toolpaths): every path at its feature's speed, the travel
//! between paths with retraction and z-hop, the layer change, the skirt, and
//! the cooling slowdown, all timed by the G-code estimator's motion planner
//! ([`crate::energy::gcode::planner`]) under the printer's firmware limits,
//! so the mesh model and the G-code estimate of the same moves take the same
//! time.
//!
//! Per layer, as PrusaSlicer writes it:
//!
//! 1. the layer change: Z up by the layer thickness at the travel speed;
//! 2. on the skirt's first layers ([`crate::energy::model::Skirt`]), its loops;
//! 3. island by island ([`crate::slice::islands`]), the walls (external
//!    perimeters at their speed, a loop shorter than [`SMALL_PERIMETER_MM`]
//!    at the small-perimeter speed), the top surface, the other solid
//!    infill and the sparse infill, each at its speed; on the first layer
//!    every print move at the first-layer speed;
//! 4. between paths a travel at the travel speed; one longer than
//!    [`Retraction::min_travel_mm`] is preceded by a retraction (the
//!    filament pulled back [`Retraction::length_mm`] at its speed, then the
//!    nozzle lifted by [`Retraction::lift_mm`]) and followed by the lift's
//!    return and the filament pushed back;
//! 5. the cooling slowdown (PrusaSlicer's cooling buffer): when the layer's
//!    time at the nominal feed rates (length over feed rate, as the slicer
//!    estimates it) is below [`Cooling::slowdown_below_s`], every print
//!    move's feed rate is scaled by one factor so that the layer takes that
//!    long, no move slower than [`Cooling::min_speed_mm_s`] (a move already
//!    slower keeps its speed); the layer may stay shorter when the minimum
//!    speed binds.
//!
//! Feed rates are then capped by the axes' maxima and each move is a planner
//! block (trapezoid speeds, per-axis classic jerk at the junctions, the
//! look-ahead), as in the G-code estimate.

use super::gcode::planner::{Junction, Limits, Planner, Sink};
use super::printer::Printer;
use crate::error::{Error, Result};
use crate::slice::infill::{polyline_length, LayerPaths};
use crate::slice::islands::Feature;
use crate::slice::simplify;

/// A closed wall shorter than this prints at the small-perimeter speed, mm
/// (PrusaSlicer's: a circle of 6.5 mm radius).
pub const SMALL_PERIMETER_MM: f64 = 2.0 * std::f64::consts::PI * 6.5;

/// Print speeds per feature, mm/s (PrusaSlicer's names in brackets).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Speeds {
    /// Inner walls (`perimeter_speed`).
    pub perimeter_mm_s: f64,
    /// The outermost wall (`external_perimeter_speed`).
    pub external_perimeter_mm_s: f64,
    /// Walls shorter than [`SMALL_PERIMETER_MM`] (`small_perimeter_speed`).
    pub small_perimeter_mm_s: f64,
    /// Sparse infill (`infill_speed`).
    pub infill_mm_s: f64,
    /// Solid infill (`solid_infill_speed`).
    pub solid_infill_mm_s: f64,
    /// Top surfaces (`top_solid_infill_speed`).
    pub top_solid_infill_mm_s: f64,
    /// Support columns (`support_material_speed`).
    pub support_mm_s: f64,
    /// Every print move of the first layer (`first_layer_speed`).
    pub first_layer_mm_s: f64,
    /// The skirt (PrusaSlicer prints it at the first-layer speed on the
    /// first layer, at the perimeter speed above).
    pub skirt_mm_s: f64,
}

impl Speeds {
    /// One speed `v` for every feature (the paper's single V_F).
    pub fn uniform(v: f64) -> Self {
        Speeds {
            perimeter_mm_s: v,
            external_perimeter_mm_s: v,
            small_perimeter_mm_s: v,
            infill_mm_s: v,
            solid_infill_mm_s: v,
            top_solid_infill_mm_s: v,
            support_mm_s: v,
            first_layer_mm_s: v,
            skirt_mm_s: v,
        }
    }

    /// PrusaSlicer 2.5's defaults: perimeters 60, external 30 (50 %), small
    /// 15, infill 80, solid 20, top 15, support 60, first layer 30 mm/s.
    pub fn prusa() -> Self {
        Speeds {
            perimeter_mm_s: 60.0,
            external_perimeter_mm_s: 30.0,
            small_perimeter_mm_s: 15.0,
            infill_mm_s: 80.0,
            solid_infill_mm_s: 20.0,
            top_solid_infill_mm_s: 15.0,
            support_mm_s: 60.0,
            first_layer_mm_s: 30.0,
            skirt_mm_s: 60.0,
        }
    }

    fn fields(&self) -> [(&'static str, &'static str, f64); 9] {
        [
            ("perimeter_mm_s", "perimeter speed", self.perimeter_mm_s),
            (
                "external_perimeter_mm_s",
                "external perimeter speed",
                self.external_perimeter_mm_s,
            ),
            (
                "small_perimeter_mm_s",
                "small perimeter speed",
                self.small_perimeter_mm_s,
            ),
            ("infill_mm_s", "infill speed", self.infill_mm_s),
            (
                "solid_infill_mm_s",
                "solid infill speed",
                self.solid_infill_mm_s,
            ),
            (
                "top_solid_infill_mm_s",
                "top solid infill speed",
                self.top_solid_infill_mm_s,
            ),
            ("support_mm_s", "support speed", self.support_mm_s),
            (
                "first_layer_mm_s",
                "first layer speed",
                self.first_layer_mm_s,
            ),
            ("skirt_mm_s", "skirt speed", self.skirt_mm_s),
        ]
    }

    /// Check every speed is positive and finite; the error names the field.
    pub fn validate(&self) -> Result<()> {
        for (field, what, v) in self.fields() {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::setting(
                    field,
                    format!("{what} must be a positive finite number, got {v} mm/s"),
                ));
            }
        }
        Ok(())
    }

    /// The slowest print speed, mm/s.
    pub fn slowest(&self) -> f64 {
        self.fields()
            .iter()
            .map(|f| f.2)
            .fold(f64::INFINITY, f64::min)
    }
}

/// Retraction on travel (PrusaSlicer's names in brackets).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Retraction {
    /// Filament pulled back, mm (0: none; `retract_length`).
    pub length_mm: f64,
    /// Retract and deretract speed of the filament, mm/s (`retract_speed`).
    pub speed_mm_s: f64,
    /// Travels shorter than this do not retract, mm
    /// (`retract_before_travel`).
    pub min_travel_mm: f64,
    /// Z-hop while retracted, mm (0: none; `retract_lift`).
    pub lift_mm: f64,
}

impl Retraction {
    /// PrusaSlicer 2.5's defaults: 2 mm at 40 mm/s for travels of 2 mm or
    /// more, no lift.
    pub fn prusa() -> Self {
        Retraction {
            length_mm: 2.0,
            speed_mm_s: 40.0,
            min_travel_mm: 2.0,
            lift_mm: 0.0,
        }
    }

    /// No retraction.
    pub fn none() -> Self {
        Retraction {
            length_mm: 0.0,
            speed_mm_s: 40.0,
            min_travel_mm: 0.0,
            lift_mm: 0.0,
        }
    }

    /// Check the lengths are finite and >= 0 and the speed positive.
    pub fn validate(&self) -> Result<()> {
        for (field, what, v) in [
            ("retract_length_mm", "retraction length", self.length_mm),
            (
                "retract_min_travel_mm",
                "retraction's shortest travel",
                self.min_travel_mm,
            ),
            ("retract_lift_mm", "retraction lift", self.lift_mm),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::setting(
                    field,
                    format!("{what} must be a finite number >= 0, got {v} mm"),
                ));
            }
        }
        if !(self.speed_mm_s.is_finite() && self.speed_mm_s > 0.0) {
            return Err(Error::setting(
                "retract_speed_mm_s",
                format!(
                    "retraction speed must be a positive finite number, got {} mm/s",
                    self.speed_mm_s
                ),
            ));
        }
        Ok(())
    }
}

/// The cooling slowdown (PrusaSlicer's names in brackets).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cooling {
    /// Layers estimated faster than this are slowed down, s (0: off;
    /// `slowdown_below_layer_time`).
    pub slowdown_below_s: f64,
    /// No print move is slowed below this, mm/s (`min_print_speed`).
    pub min_speed_mm_s: f64,
}

impl Cooling {
    /// PrusaSlicer 2.5's defaults: below 5 s, not slower than 10 mm/s.
    pub fn prusa() -> Self {
        Cooling {
            slowdown_below_s: 5.0,
            min_speed_mm_s: 10.0,
        }
    }

    /// Check the time and speed are finite and >= 0.
    pub fn validate(&self) -> Result<()> {
        if !(self.slowdown_below_s.is_finite() && self.slowdown_below_s >= 0.0) {
            return Err(Error::setting(
                "min_layer_time_s",
                format!(
                    "shortest layer time must be >= 0, got {} s",
                    self.slowdown_below_s
                ),
            ));
        }
        if !(self.min_speed_mm_s.is_finite() && self.min_speed_mm_s >= 0.0) {
            return Err(Error::setting(
                "min_print_speed_mm_s",
                format!(
                    "minimum print speed must be >= 0, got {} mm/s",
                    self.min_speed_mm_s
                ),
            ));
        }
        Ok(())
    }
}

/// One move of a layer before planning: X, Y, Z, E deltas (mm), its feed
/// rate (mm/s), and whether the cooling slowdown may slow it.
#[derive(Debug, Clone, Copy)]
struct Move {
    delta: [f64; 4],
    feed: f64,
    print: bool,
}

/// What the model prints on one layer.
pub(crate) struct LayerMoves<'a> {
    /// Its toolpaths.
    pub paths: &'a LayerPaths,
    /// Skirt loops printed first (closed), empty above the skirt's layers.
    pub skirt: &'a [Vec<[f64; 2]>],
    /// Layer thickness, mm.
    pub thickness: f64,
    /// The bead's cross-section at this layer, mm^2.
    pub bead_mm2: f64,
}

/// Everything [`layer_times`] needs besides the layers.
pub(crate) struct MoveSettings<'a> {
    pub printer: &'a Printer,
    pub speeds: Speeds,
    pub travel_mm_s: f64,
    pub retraction: Retraction,
    pub cooling: Cooling,
    /// Filament cross-section, mm^2.
    pub filament_mm2: f64,
}

/// Adds each finished block's time to its layer.
struct PerLayer(Vec<f64>);

impl Sink<usize> for PerLayer {
    fn block(&mut self, time_s: f64, layer: usize) {
        self.0[layer] += time_s;
    }
}

/// The time of every layer, s (the module doc), bottom to top.
pub(crate) fn layer_times(layers: &[LayerMoves], s: &MoveSettings) -> Vec<f64> {
    let lim = Limits::of(&s.printer.limits);
    let mut planner: Planner<usize> = Planner::new(Junction::PerAxis);
    let mut sink = PerLayer(vec![0.0; layers.len()]);
    let mut pos: Option<[f64; 2]> = None;
    let mut moves: Vec<Move> = Vec::new();
    let mut simple: Vec<[f64; 2]> = Vec::new();
    for (k, l) in layers.iter().enumerate() {
        moves.clear();
        // The layer change.
        moves.push(Move {
            delta: [0.0, 0.0, l.thickness, 0.0],
            feed: s.travel_mm_s,
            print: false,
        });
        let e_per_mm = l.bead_mm2 / s.filament_mm2;
        let sp = &s.speeds;
        let first = k == 0;
        let speed = |v: f64| if first { sp.first_layer_mm_s } else { v };
        let p = l.paths;
        let ext = p.external_perimeters.min(p.perimeters.len());
        // (path, speed, a wall) in print order: the skirt, then the
        // layer's paths in its order (island by island).
        let of = |f: Feature, i: usize| -> (f64, bool) {
            match f {
                Feature::Perimeter if i < ext => (speed(sp.external_perimeter_mm_s), true),
                Feature::Perimeter => (speed(sp.perimeter_mm_s), true),
                Feature::TopSolid => (speed(sp.top_solid_infill_mm_s), false),
                Feature::Solid => (speed(sp.solid_infill_mm_s), false),
                Feature::Infill => (speed(sp.infill_mm_s), false),
            }
        };
        let skirt = l.skirt.iter().map(|q| (q, speed(sp.skirt_mm_s), false));
        let listed: Vec<(Feature, usize)> = if p.order.is_empty() {
            [
                (Feature::Perimeter, p.perimeters.len()),
                (Feature::TopSolid, p.top_solid.len()),
                (Feature::Solid, p.solid.len()),
                (Feature::Infill, p.infill.len()),
            ]
            .into_iter()
            .flat_map(|(f, n)| (0..n).map(move |i| (f, i)))
            .collect()
        } else {
            p.order.clone()
        };
        let layer_paths = listed.into_iter().map(|(f, i)| {
            let (v, wall) = of(f, i);
            (&p.list(f)[i], v, wall)
        });
        {
            for (path, v, wall) in skirt.chain(layer_paths) {
                let Some(&start) = path.first() else { continue };
                if let Some(at) = pos {
                    travel(&mut moves, at, start, s);
                }
                let v = if wall && !first && polyline_length(path) < SMALL_PERIMETER_MM {
                    sp.small_perimeter_mm_s
                } else {
                    v
                };
                simplify::path(path, GCODE_RESOLUTION_MM, &mut simple);
                for w in simple.windows(2) {
                    let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
                    let len = (dx * dx + dy * dy).sqrt();
                    moves.push(Move {
                        delta: [dx, dy, 0.0, len * e_per_mm],
                        feed: v,
                        print: true,
                    });
                }
                pos = path.last().copied();
            }
        }
        slow_down(&mut moves, &s.cooling);
        for m in &moves {
            planner.push(m.delta, m.feed, &lim, k, &mut sink);
        }
    }
    planner.flush(&mut sink);
    sink.0
}

/// The largest distance a path written as G-code may stray from the
/// toolpath, mm (PrusaSlicer's `gcode_resolution`).
pub const GCODE_RESOLUTION_MM: f64 = 0.0125;

/// A travel from `a` to `b`, retracted and lifted when it is long enough.
fn travel(moves: &mut Vec<Move>, a: [f64; 2], b: [f64; 2], s: &MoveSettings) {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = (dx * dx + dy * dy).sqrt();
    if len <= 0.0 {
        return;
    }
    let r = &s.retraction;
    let retract = r.length_mm > 0.0 && len >= r.min_travel_mm;
    if retract {
        moves.push(Move {
            delta: [0.0, 0.0, 0.0, -r.length_mm],
            feed: r.speed_mm_s,
            print: false,
        });
        if r.lift_mm > 0.0 {
            moves.push(Move {
                delta: [0.0, 0.0, r.lift_mm, 0.0],
                feed: s.travel_mm_s,
                print: false,
            });
        }
    }
    moves.push(Move {
        delta: [dx, dy, 0.0, 0.0],
        feed: s.travel_mm_s,
        print: false,
    });
    if retract {
        if r.lift_mm > 0.0 {
            moves.push(Move {
                delta: [0.0, 0.0, -r.lift_mm, 0.0],
                feed: s.travel_mm_s,
                print: false,
            });
        }
        moves.push(Move {
            delta: [0.0, 0.0, 0.0, r.length_mm],
            feed: r.speed_mm_s,
            print: false,
        });
    }
}

/// Length of a move as the slicer times it (XYZ, or |E| alone), mm.
fn move_length(m: &Move) -> f64 {
    let xyz = (m.delta[0].powi(2) + m.delta[1].powi(2) + m.delta[2].powi(2)).sqrt();
    if xyz > 0.0 {
        xyz
    } else {
        m.delta[3].abs()
    }
}

/// The cooling slowdown (the module doc, step 5) on one layer's moves.
fn slow_down(moves: &mut [Move], c: &Cooling) {
    if c.slowdown_below_s <= 0.0 {
        return;
    }
    let (mut fixed, mut adjustable) = (0.0, 0.0);
    for m in moves.iter() {
        let t = move_length(m) / m.feed;
        if m.print {
            adjustable += t;
        } else {
            fixed += t;
        }
    }
    if adjustable <= 0.0 || fixed + adjustable >= c.slowdown_below_s {
        return;
    }
    // The feed of a move at factor f (<= 1): scaled, but not below the
    // minimum speed unless it was already slower.
    let feed = |m: &Move, f: f64| (m.feed * f).max(m.feed.min(c.min_speed_mm_s));
    let time_at = |f: f64| -> f64 {
        fixed
            + moves
                .iter()
                .filter(|m| m.print)
                .map(|m| move_length(m) / feed(m, f))
                .sum::<f64>()
    };
    let target = c.slowdown_below_s;
    let floor = c.min_speed_mm_s.max(1e-9);
    // The slowest the rule allows: every print move at its floor.
    let f_min = moves
        .iter()
        .filter(|m| m.print)
        .map(|m| floor / m.feed)
        .fold(1.0f64, f64::min);
    let f = if time_at(f_min) <= target {
        f_min
    } else {
        // time_at falls as f grows: bisect for time_at(f) = target.
        let (mut lo, mut hi) = (f_min, 1.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if time_at(mid) > target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    for m in moves.iter_mut().filter(|m| m.print) {
        m.feed = feed(m, f);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn print(len: f64, feed: f64) -> Move {
        Move {
            delta: [len, 0.0, 0.0, 0.1],
            feed,
            print: true,
        }
    }

    #[test]
    fn slowdown_stretches_a_short_layer_to_the_target() {
        // 100 mm at 50 mm/s + 1 s of travel: 3 s, slowed to 5 s, so the
        // print moves take 4 s: 25 mm/s.
        let mut m = vec![
            print(60.0, 50.0),
            print(40.0, 50.0),
            Move {
                delta: [150.0, 0.0, 0.0, 0.0],
                feed: 150.0,
                print: false,
            },
        ];
        slow_down(&mut m, &Cooling::prusa());
        assert!((m[0].feed - 25.0).abs() < 1e-9, "{}", m[0].feed);
        assert!((m[1].feed - 25.0).abs() < 1e-9);
        assert_eq!(m[2].feed, 150.0);
    }

    #[test]
    fn slowdown_stops_at_the_minimum_speed() {
        // 10 mm at 50 mm/s: 0.2 s; at 10 mm/s (the floor) 1 s < 5 s.
        let mut m = vec![print(10.0, 50.0), print(5.0, 8.0)];
        slow_down(&mut m, &Cooling::prusa());
        assert!((m[0].feed - 10.0).abs() < 1e-9);
        // Already slower than the floor: kept.
        assert_eq!(m[1].feed, 8.0);
    }

    /// Two 10 mm lines 20 mm apart, on an printer without acceleration or
    /// jerk limits: the time is length over speed, move by move.
    fn two_lines(r: Retraction) -> f64 {
        let mut printer = crate::energy::printer::lookup("mk3s").unwrap();
        let l = &mut printer.limits;
        l.max_feedrate_mm_s = [1e9; 4];
        l.max_accel_mm_s2 = [1e15; 4];
        l.accel_print_mm_s2 = 1e15;
        l.accel_retract_mm_s2 = 1e15;
        l.accel_travel_mm_s2 = 1e15;
        l.jerk_mm_s = [1e9; 4];
        let paths = LayerPaths {
            infill: vec![
                vec![[0.0, 0.0], [10.0, 0.0]],
                vec![[30.0, 0.0], [40.0, 0.0]],
            ],
            ..Default::default()
        };
        let layer = LayerMoves {
            paths: &paths,
            skirt: &[],
            thickness: 0.2,
            bead_mm2: 0.0714,
        };
        let s = MoveSettings {
            printer: &printer,
            speeds: Speeds::uniform(40.0),
            travel_mm_s: 100.0,
            retraction: r,
            cooling: Cooling {
                slowdown_below_s: 0.0,
                min_speed_mm_s: 0.0,
            },
            filament_mm2: 2.405,
        };
        layer_times(&[layer], &s)[0]
    }

    #[test]
    fn retraction_and_lift_add_their_moves() {
        // The layer change (0.2 mm at 100 mm/s), 20 mm of lines at 40 mm/s
        // and 20 mm of travel at 100 mm/s.
        let plain = 0.2 / 100.0 + 20.0 / 40.0 + 20.0 / 100.0;
        assert!((two_lines(Retraction::none()) - plain).abs() < 1e-9);
        // 2 mm out and back at 40 mm/s.
        let r = Retraction::prusa();
        assert!((two_lines(r) - (plain + 2.0 * 2.0 / 40.0)).abs() < 1e-9);
        // A 0.6 mm lift up and down at the travel speed.
        let lifted = Retraction { lift_mm: 0.6, ..r };
        let t = two_lines(lifted);
        assert!((t - (plain + 0.1 + 1.2 / 100.0)).abs() < 1e-9, "{t}");
        // A travel shorter than the threshold does not retract.
        let far = Retraction {
            min_travel_mm: 25.0,
            ..r
        };
        assert!((two_lines(far) - plain).abs() < 1e-9);
    }

    #[test]
    fn slowdown_leaves_a_long_layer_alone() {
        let mut m = vec![print(500.0, 50.0)];
        slow_down(&mut m, &Cooling::prusa());
        assert_eq!(m[0].feed, 50.0);
    }
}
