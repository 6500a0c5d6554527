//! The motion planner: Marlin-style blocks with trapezoid speed profiles,
//! classic-jerk junctions and a fixed-size look-ahead buffer.
//!
//! Each linear move becomes a block: length d (mm; the XYZ length, or |E| for
//! an extruder-only move), nominal speed v (the feed rate, scaled down so that
//! no axis exceeds its `M203` maximum), acceleration a (`M204` print / retract
//! / travel, scaled down so that no axis exceeds its `M201` maximum). The
//! speed at the junction with the previous block is limited by classic jerk
//! (`M205`), by one of two rules ([`Junction`]). Then, as in the firmware, a
//! reverse pass lowers every entry speed so that each block can still
//! decelerate to the next block's entry (`v_entry <= sqrt(v_next^2 + 2 a d)`),
//! and a forward pass lowers it so that each block can reach it from its own
//! entry. Each block's time is its trapezoid (accelerate, cruise, decelerate)
//! or triangle (when it is too short to reach v):
//!
//! ```text
//! t = (v_c - v_0)/a + (d - d_acc - d_dec)/v_c + (v_c - v_1)/a,
//! d_acc = (v_c^2 - v_0^2)/(2a),  d_dec = (v_c^2 - v_1^2)/(2a)
//! ```
//!
//! with `v_c = v` when `d_acc + d_dec <= d`, else the peak
//! `v_c = sqrt((2 a d + v_0^2 + v_1^2)/2)`.
//!
//! The buffer holds at most [`PLAN_CAPACITY`] blocks: when it is full, the
//! whole buffer is planned (the newest block assumed to end at its jerk-safe
//! speed, as the firmware assumes), and all but the newest [`LOOK_AHEAD`]
//! blocks are finished. Every finished block thus had at least `LOOK_AHEAD`
//! blocks of look-ahead (PrusaSlicer's estimator works the same way: 256 and
//! 64). A finished block's exit speed pins the next block's entry.

/// Blocks kept unplanned behind the ones finished: the look-ahead, blocks.
pub const LOOK_AHEAD: usize = 64;
/// Blocks buffered before a planning round, blocks.
pub const PLAN_CAPACITY: usize = 256;

/// How the junction speed between two moves follows from the jerk limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Junction {
    /// Per-axis classic jerk as Marlin 1.1 and PrusaSlicer's estimator
    /// compute it: every axis's speed change (exit of the previous block to
    /// entry of the next, a reversal counting the larger magnitude) is at most
    /// its `M205` jerk; a 90 degree corner at speed v > J turns at J.
    PerAxis,
    /// Cura's estimator: the X-Y speed change as a vector is at most the X-Y
    /// jerk (`M205 X`), Z and E separately; a 90 degree corner turns at
    /// J / sqrt(2).
    CuraXy,
}

/// Limits in force when a block is made (after the file's `M201`-`M205`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Highest speed per axis X, Y, Z, E, mm/s.
    pub max_feedrate: [f64; 4],
    /// Highest acceleration per axis, mm/s^2.
    pub max_accel: [f64; 4],
    /// Printing moves, mm/s^2.
    pub accel_print: f64,
    /// Extruder-only moves (retract, unretract), mm/s^2.
    pub accel_retract: f64,
    /// Moves without extrusion, mm/s^2.
    pub accel_travel: f64,
    /// Classic jerk per axis, mm/s.
    pub jerk: [f64; 4],
    /// Lowest feed rate of extruding moves, mm/s (`M205 S`).
    pub min_extruding: f64,
    /// Lowest feed rate of travel moves, mm/s (`M205 T`).
    pub min_travel: f64,
}

impl Limits {
    /// A printer profile's limits, with no lowest feed rates (`M205 S T` 0).
    pub fn of(pl: &crate::energy::printer::MotionLimits) -> Self {
        Limits {
            max_feedrate: pl.max_feedrate_mm_s,
            max_accel: pl.max_accel_mm_s2,
            accel_print: pl.accel_print_mm_s2,
            accel_retract: pl.accel_retract_mm_s2,
            accel_travel: pl.accel_travel_mm_s2,
            jerk: pl.jerk_mm_s,
            min_extruding: 0.0,
            min_travel: 0.0,
        }
    }
}

/// One planned move.
#[derive(Debug, Clone)]
pub(crate) struct Block<P> {
    distance: f64,
    accel: f64,
    nominal: f64,
    entry: f64,
    max_entry: f64,
    safe: f64,
    nominal_length: bool,
    /// What the caller attached (filament, pending events).
    pub payload: P,
}

/// Where finished blocks go, in order.
pub(crate) trait Sink<P> {
    /// A block of `time_s` seconds carrying `payload` has run.
    fn block(&mut self, time_s: f64, payload: P);
}

/// The previous move, for the junction.
#[derive(Debug, Clone, Copy)]
struct Prev {
    nominal: f64,
    safe: f64,
    axis_v: [f64; 4],
}

/// The look-ahead planner. `P` is the payload each block carries to the sink.
#[derive(Debug)]
pub(crate) struct Planner<P> {
    buf: std::collections::VecDeque<Block<P>>,
    prev: Option<Prev>,
    /// The oldest block's entry is fixed (its predecessor finished with it).
    pinned: bool,
    /// Junction rule.
    pub junction: Junction,
}

/// `sqrt(v^2 + 2 a d)`: the highest speed from which `a` brings the head to
/// `v` within `d`.
#[inline]
fn max_allowable(a: f64, v: f64, d: f64) -> f64 {
    (v * v + 2.0 * a * d).sqrt()
}

/// Whether `delta` (X, Y, Z, E, mm) is a move the planner takes (not of
/// zero length).
#[inline]
pub(crate) fn is_move(delta: &[f64; 4]) -> bool {
    let xyz2 = delta[0] * delta[0] + delta[1] * delta[1] + delta[2] * delta[2];
    xyz2.sqrt() > 1e-9 || delta[3].abs() > 1e-9
}

/// Time of a block of length `d` with entry `v0`, exit `v1`, nominal `v`,
/// acceleration `a` (trapezoid or triangle), s.
#[inline]
pub fn trapezoid_time(d: f64, v0: f64, v: f64, v1: f64, a: f64) -> f64 {
    if d <= 0.0 {
        return 0.0;
    }
    let inv_a = 1.0 / a;
    let d_acc = ((v * v - v0 * v0) * 0.5 * inv_a).max(0.0);
    let d_dec = ((v * v - v1 * v1) * 0.5 * inv_a).max(0.0);
    let cruise = d - d_acc - d_dec;
    if cruise >= 0.0 {
        let t_cruise = if v > 0.0 { cruise / v } else { 0.0 };
        ((v - v0).max(0.0) + (v - v1).max(0.0)) * inv_a + t_cruise
    } else {
        // Triangle: accelerate to the peak, then decelerate.
        let peak2 = (2.0 * a * d + v0 * v0 + v1 * v1) / 2.0;
        let peak = peak2.max(v0 * v0).max(v1 * v1).sqrt();
        (2.0 * peak - v0 - v1) * inv_a
    }
}

// Axes index four parallel arrays (delta, speeds, limits): plain indexing
// reads better than zipped iterators here.
#[allow(clippy::needless_range_loop)]
impl<P> Planner<P> {
    /// An empty planner; the head is at rest.
    pub fn new(junction: Junction) -> Self {
        Planner {
            buf: std::collections::VecDeque::with_capacity(PLAN_CAPACITY + 1),
            prev: None,
            pinned: false,
            junction,
        }
    }

    /// Add a move of `delta` (X, Y, Z, E, mm) at feed rate `feed` (mm/s,
    /// positive), under `lim`. Finished blocks go to `sink(time_s, payload)`.
    /// A move of zero length is not a block (its payload is returned).
    pub fn push(
        &mut self,
        delta: [f64; 4],
        feed: f64,
        lim: &Limits,
        payload: P,
        sink: &mut impl Sink<P>,
    ) -> Option<P> {
        let xyz2 = delta[0] * delta[0] + delta[1] * delta[1] + delta[2] * delta[2];
        let xyz = xyz2.sqrt();
        let (distance, extruder_only) = if xyz > 1e-9 {
            (xyz, false)
        } else if delta[3].abs() > 1e-9 {
            (delta[3].abs(), true)
        } else {
            return Some(payload);
        };
        let inv = 1.0 / distance;
        let mut nominal = if delta[3] > 0.0 && !extruder_only {
            feed.max(lim.min_extruding)
        } else {
            feed.max(lim.min_travel)
        };
        // Axis speed limits.
        let mut factor: f64 = 1.0;
        for a in 0..4 {
            let v_axis = nominal * delta[a].abs() * inv;
            if v_axis > lim.max_feedrate[a] {
                factor = factor.min(lim.max_feedrate[a] / v_axis);
            }
        }
        nominal *= factor;
        // Acceleration by kind, then axis limits.
        let mut accel = if extruder_only {
            lim.accel_retract
        } else if delta[3] > 0.0 {
            lim.accel_print
        } else {
            lim.accel_travel
        };
        for a in 0..4 {
            let share = delta[a].abs() * inv;
            if share > 0.0 && accel * share > lim.max_accel[a] {
                accel = lim.max_accel[a] / share;
            }
        }
        let axis_v = [
            nominal * delta[0] * inv,
            nominal * delta[1] * inv,
            nominal * delta[2] * inv,
            nominal * delta[3] * inv,
        ];
        let (safe, vmax_junction) = match self.junction {
            Junction::PerAxis => self.junction_per_axis(nominal, &axis_v, lim),
            Junction::CuraXy => self.junction_cura(nominal, &axis_v, lim),
        };
        let v_allowable = max_allowable(accel, safe, distance);
        let block = Block {
            distance,
            accel,
            nominal,
            entry: vmax_junction.min(v_allowable),
            max_entry: vmax_junction,
            safe,
            nominal_length: nominal <= v_allowable,
            payload,
        };
        self.prev = Some(Prev {
            nominal,
            safe,
            axis_v,
        });
        self.buf.push_back(block);
        if self.buf.len() > PLAN_CAPACITY {
            self.plan();
            let n = self.buf.len() - LOOK_AHEAD;
            self.finish(n, sink);
        }
        None
    }

    /// PrusaSlicer / Marlin 1.1 junction: (safe speed, max junction speed).
    fn junction_per_axis(&self, nominal: f64, axis_v: &[f64; 4], lim: &Limits) -> (f64, f64) {
        let mut safe = nominal;
        for a in 0..4 {
            let j = if axis_v[a].abs() > lim.jerk[a] {
                lim.jerk[a]
            } else {
                nominal
            };
            safe = safe.min(j);
        }
        let mut vmax = safe;
        if let Some(p) = self.prev.filter(|p| p.nominal > 1e-4) {
            let prev_larger = p.nominal > nominal;
            let smaller = if prev_larger {
                nominal / p.nominal
            } else {
                1.0
            };
            vmax = nominal.min(p.nominal);
            // Speed changes at rounding level (collinear moves) are no jerk.
            let eps = 1e-9 * (nominal + p.nominal);
            // Once an axis limits the junction, the later axes are checked at
            // the reduced speeds (a factor of 1 until then).
            let mut v_factor = 1.0;
            for a in 0..4 {
                let v_exit = p.axis_v[a] * smaller * v_factor;
                let v_entry = axis_v[a] * v_factor;
                // Same direction: the difference; a reversal (or a start or
                // stop of the axis): the larger magnitude.
                let jerk = if v_exit * v_entry > 0.0 {
                    (v_exit - v_entry).abs()
                } else {
                    v_exit.abs().max(v_entry.abs())
                };
                let f = if jerk > lim.jerk[a] && jerk > eps {
                    lim.jerk[a] / jerk
                } else {
                    1.0
                };
                v_factor *= f;
            }
            vmax *= v_factor;
            // Not coasting: both moves start and stop at their safe speeds
            // anyway, so the junction can use the larger of them.
            let threshold = vmax * 0.99;
            if p.safe > threshold && safe > threshold {
                vmax = safe;
            }
        }
        (safe, vmax)
    }

    /// Cura's junction: (safe speed, max junction speed).
    fn junction_cura(&self, nominal: f64, axis_v: &[f64; 4], lim: &Limits) -> (f64, f64) {
        let mut vmax = lim.jerk[0] / 2.0;
        if axis_v[2].abs() > lim.jerk[2] / 2.0 {
            vmax = vmax.min(lim.jerk[2] / 2.0);
        }
        if axis_v[3].abs() > lim.jerk[3] / 2.0 {
            vmax = vmax.min(lim.jerk[3] / 2.0);
        }
        vmax = vmax.min(nominal);
        let safe = vmax;
        if let Some(p) = self.prev.filter(|p| p.nominal > 1e-4) {
            let dx = axis_v[0] - p.axis_v[0];
            let dy = axis_v[1] - p.axis_v[1];
            let xy = (dx * dx + dy * dy).sqrt();
            // Speed changes at rounding level (collinear moves) are no jerk.
            let eps = 1e-9 * (nominal + p.nominal);
            let mut f: f64 = 1.0;
            if xy > lim.jerk[0] && xy > eps {
                f = lim.jerk[0] / xy;
            }
            let dz = (axis_v[2] - p.axis_v[2]).abs();
            if dz > lim.jerk[2] && dz > eps {
                f = f.min(lim.jerk[2] / dz);
            }
            let de = (axis_v[3] - p.axis_v[3]).abs();
            if de > lim.jerk[3] && de > eps {
                f = f.min(lim.jerk[3] / de);
            }
            vmax = p.nominal.min(nominal * f);
        }
        (safe, vmax)
    }

    /// Reverse then forward pass over the whole buffer; the newest block
    /// ends at its safe speed, the oldest starts at its pinned entry.
    fn plan(&mut self) {
        let first = usize::from(self.pinned);
        let b = self.buf.make_contiguous();
        let n = b.len();
        if n == 0 {
            return;
        }
        // Reverse pass.
        let mut next_entry = b[n - 1].safe;
        for (i, blk) in b.iter_mut().enumerate().skip(first).rev() {
            if blk.entry != blk.max_entry || i == n - 1 {
                blk.entry = if !blk.nominal_length && blk.max_entry > next_entry {
                    blk.max_entry
                        .min(max_allowable(blk.accel, next_entry, blk.distance))
                } else {
                    blk.max_entry
                };
            }
            next_entry = blk.entry;
        }
        // Forward pass.
        for i in 1..n {
            let (head, tail) = b.split_at_mut(i);
            let p = &head[i - 1];
            let blk = &mut tail[0];
            if !p.nominal_length && p.entry < blk.entry {
                blk.entry = blk.entry.min(max_allowable(p.accel, p.entry, p.distance));
            }
        }
    }

    /// Finish the oldest `n` blocks (planned) into `sink`.
    fn finish(&mut self, n: usize, sink: &mut impl Sink<P>) {
        for _ in 0..n {
            let Some(b) = self.buf.pop_front() else {
                return;
            };
            let exit = self.buf.front().map_or(b.safe, |nx| nx.entry);
            // Rounding can leave an exit a hair out of reach: clamp.
            let exit = exit.min(max_allowable(b.accel, b.entry, b.distance));
            let t = trapezoid_time(b.distance, b.entry, b.nominal, exit, b.accel);
            sink.block(t, b.payload);
        }
        self.pinned = !self.buf.is_empty();
    }

    /// Plan and finish everything: the last block ends at its safe speed and
    /// the head is at rest after it (a dwell, a heater wait, the end).
    pub fn flush(&mut self, sink: &mut impl Sink<P>) {
        self.plan();
        let n = self.buf.len();
        self.finish(n, sink);
        self.prev = None;
        self.pinned = false;
    }
}
