//! Print time, filament and energy from a G-code file of any slicer
//! (PrusaSlicer, Cura, OrcaSlicer / Bambu Studio, Slic3r, or none).
//!
//! What it computes, streaming the file line by line (memory does not grow
//! with the file: one 1 MiB read buffer, a fixed look-ahead buffer of moves,
//! a bounded queue of move batches between the reading thread and the
//! planning thread, and one entry per layer):
//!
//! * **time**, s: every move planned as the firmware plans it
//!   ([`planner`]: trapezoid speed profiles, per-axis feed and acceleration
//!   limits, classic-jerk junctions, look-ahead), plus dwells (`G4`) and a
//!   fixed [`HOME_TIME_S`] per `G28`. Heater waits (`M109`, `M190`) are timed
//!   by the heater model and reported apart ([`GcodeEstimate::heat_wait_s`]):
//!   slicers leave them out of their estimates, so [`GcodeEstimate::time_s`]
//!   does too;
//! * **filament**: length (mm of filament pushed, only net positive
//!   extrusion: a retraction and the re-prime after it count zero, as slicers
//!   report "filament used"), volume (length x pi d^2 / 4, mm^3) and mass (g,
//!   from the material's density);
//! * **energy**: the whole file run through [`Machine`] (the power model of
//!   [`crate::energy::printer`]): `M140`/`M190` bed and `M104`/`M109` hot-end
//!   set-points and waits, `M106`/`M107` part fan, `M84`/`M18` motors off,
//!   every move (motors moving), every dwell (motors holding), and the melting
//!   energy of every extruded mm^3 at the nozzle set-point;
//! * **layers**: time, filament and energy per layer, from each slicer's layer
//!   comments (`;LAYER_CHANGE` + `;Z:` of PrusaSlicer, `;LAYER:n` of Cura,
//!   `; CHANGE_LAYER` + `; Z_HEIGHT:` of OrcaSlicer / Bambu Studio); for
//!   Slic3r and unknown files, a Z increase followed by extrusion starts a
//!   layer. What comes before the first layer (start G-code, heating) counts
//!   in the totals only;
//! * **the slicer's own figures**: its time estimate and filament length,
//!   when it wrote them, to compare with.
//!
//! Limits come from the printer profile, overridden by PrusaSlicer's (and
//! OrcaSlicer's) configuration comments at the end of the file (read first by
//! [`estimate_file`], from the last [`TAIL_BYTES`] only) and then by
//! `M201`/`M203`/`M204`/`M205` as the file sets them.
//!
//! Input rules: unknown `G`/`M`/`T` commands are counted
//! ([`GcodeEstimate::unknown_words`]) and skipped; a malformed word (`G1
//! Xabc`), a non-finite or absurd number (a negative temperature, a feed
//! rate of zero or below, a coordinate beyond 1 km) is an [`Error::Parse`]
//! naming the line. A last line without a newline that does not parse (a file
//! cut mid-number) is dropped, and the estimate of what was read comes back
//! with [`GcodeEstimate::truncated`] set.

mod parse;
pub mod planner;

use super::material::{self, Material};
use super::printer::{self, Machine, Printer};
use super::Breakdown;
use crate::error::{Error, Location, Result};
pub use planner::{Junction, Limits};
use planner::{Planner, Sink};
use serde::Serialize;
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom};
use std::path::Path;

/// Time counted for each `G28` (home), s. Slicers count nothing; a homing
/// run (fast approach, back-off, slow approach on each axis) takes a few
/// seconds on a bed-slinger started near home.
pub const HOME_TIME_S: f64 = 2.0;
/// How much of the file's end [`estimate_file`] reads first for the
/// slicer's configuration comments, bytes.
pub const TAIL_BYTES: u64 = 256 * 1024;
/// Longest line accepted, bytes (firmware takes under 100): the size of
/// the one read buffer.
pub const MAX_LINE_BYTES: usize = 1 << 20;
/// Filament diameter assumed when the file does not give one, mm.
pub const DEFAULT_FILAMENT_DIAMETER_MM: f64 = 1.75;
/// Longest chord of an arc (`G2`/`G3`) segment, mm.
pub const ARC_SEGMENT_MM: f64 = 1.0;
/// Most segments one arc is split into.
pub const MAX_ARC_SEGMENTS: usize = 2000;
/// Largest coordinate accepted, mm (larger ones are errors).
pub const MAX_COORDINATE_MM: f64 = 1e6;
/// Longest dwell accepted (`G4`), s.
pub const MAX_DWELL_S: f64 = 1e7;
/// Feed rates (`F`) accepted, mm/min: from this ...
pub const MIN_FEED_MM_MIN: f64 = 1e-3;
/// ... to this.
pub const MAX_FEED_MM_MIN: f64 = 1e9;
/// Limits (`M201`/`M203`/`M204`) and jerk (`M205`) accepted: at most this
/// (mm/s, mm/s^2); feed and acceleration limits at least [`MIN_LIMIT`].
pub const MAX_LIMIT: f64 = 1e9;
/// Smallest feed or acceleration limit accepted (mm/s, mm/s^2).
pub const MIN_LIMIT: f64 = 1e-3;
/// Without layer comments, a layer starts where an extruding move is at
/// least this far above the last layer's start, mm: a spiral vase's creeping
/// Z makes one layer per this much rise, not one per move.
pub const MIN_LAYER_STEP_MM: f64 = 0.02;
/// Highest temperature accepted, degrees C.
pub const MAX_TEMPERATURE_C: f64 = 600.0;

/// The program that wrote the G-code (from its header comments).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Slicer {
    /// PrusaSlicer (and SuperSlicer).
    PrusaSlicer,
    /// Ultimaker Cura / CuraEngine.
    Cura,
    /// OrcaSlicer or Bambu Studio.
    OrcaSlicer,
    /// Slic3r.
    Slic3r,
    /// Not recognised.
    Unknown,
}

impl Slicer {
    /// Lower-case name as the CLI prints it (`prusaslicer`, `cura`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            Slicer::PrusaSlicer => "prusaslicer",
            Slicer::Cura => "cura",
            Slicer::OrcaSlicer => "orcaslicer",
            Slicer::Slic3r => "slic3r",
            Slicer::Unknown => "unknown",
        }
    }
}

/// How to estimate.
#[derive(Debug, Clone)]
pub struct GcodeOptions {
    /// Printer profile: power model and default motion limits.
    pub printer: Printer,
    /// Filament material: density (mass) and melting energy.
    pub material: Material,
    /// Room temperature, K.
    pub ambient_k: f64,
    /// Junction rule; `None` picks by slicer ([`Junction::CuraXy`] for Cura,
    /// [`Junction::PerAxis`] otherwise), as each slicer's estimator does.
    pub junction: Option<Junction>,
    /// Read PrusaSlicer / OrcaSlicer configuration comments at the end of the
    /// file (machine limits, filament diameter and density) before streaming
    /// it ([`estimate_file`] only).
    pub slicer_config: bool,
}

impl GcodeOptions {
    /// Options for a built-in or JSON printer and material (see
    /// [`printer::resolve`], [`material::resolve`]), at 22 C ambient.
    pub fn named(printer_name: &str, material_name: &str) -> Result<Self> {
        Ok(GcodeOptions {
            printer: printer::resolve(printer_name)?,
            material: material::resolve(material_name)?,
            ambient_k: printer::DEFAULT_AMBIENT_K,
            junction: None,
            slicer_config: true,
        })
    }
}

/// One layer's share of a print.
#[derive(Debug, Clone, Serialize)]
pub struct GcodeLayer {
    /// 0-based layer index in the file.
    pub index: usize,
    /// Layer height: the slicer's `;Z:` / `; Z_HEIGHT:` when written, else the
    /// Z of the layer's first extrusion, mm (NaN when it has none).
    pub z: f64,
    /// Time from this layer's start to the next one's (moves, dwells, any
    /// heater wait), s.
    pub time_s: f64,
    /// Filament pushed in this layer, mm.
    pub filament_mm: f64,
    /// Energy drawn during the layer, J at the wall.
    pub energy: Breakdown,
}

/// What a G-code file costs.
#[derive(Debug, Clone, Serialize)]
pub struct GcodeEstimate {
    /// Print time without heater waits (moves, dwells, homing), s: the
    /// figure slicers estimate.
    pub time_s: f64,
    /// Time spent waiting for heaters (`M109`, `M190`), s.
    pub heat_wait_s: f64,
    /// The slicer's own time estimate, s, when the file has one.
    pub slicer_time_s: Option<f64>,
    /// The slicer's own filament length, mm, when the file has one.
    pub slicer_filament_mm: Option<f64>,
    /// Filament pushed (net positive extrusion), mm.
    pub filament_mm: f64,
    /// Filament volume, mm^3.
    pub volume_mm3: f64,
    /// Filament mass, g.
    pub mass_g: f64,
    /// Filament diameter used, mm.
    pub filament_diameter_mm: f64,
    /// Density used, kg/m^3 (the material's, or the file's
    /// `filament_density` when it is positive).
    pub density_kg_m3: f64,
    /// Energy of the whole file (heat-up and waits included), J at the wall.
    pub energy: Breakdown,
    /// Per layer, in file order.
    pub layers: Vec<GcodeLayer>,
    /// Lines read.
    pub lines: u64,
    /// Planned moves (linear moves and arc segments of non-zero length).
    pub moves: u64,
    /// Unknown `G`/`M`/`T` commands, counted and skipped.
    pub unknown_words: u64,
    /// Who wrote the file.
    pub slicer: Slicer,
    /// The junction rule used.
    pub junction: Junction,
    /// The file ended mid-line and that line was dropped.
    pub truncated: bool,
    /// Things worth knowing that did not stop the estimate (at most 20).
    pub warnings: Vec<String>,
}

/// State changes waiting for the next move (or a flush): applied just
/// before that move's time runs, so the energy sees them in file order.
#[derive(Debug, Clone, Copy, Default)]
struct Events {
    hot_end: Option<Option<f64>>,
    bed: Option<Option<f64>>,
    fan: Option<f64>,
    /// A layer starts here; its z when the slicer said it (NaN otherwise).
    layer: Option<f64>,
}

impl Events {
    fn any(&self) -> bool {
        self.hot_end.is_some() || self.bed.is_some() || self.fan.is_some() || self.layer.is_some()
    }
}

/// What each planned move carries to the accounting (small: events are
/// rare and boxed).
#[derive(Debug, Default)]
struct Payload {
    filament_mm: f64,
    z: f64,
    events: Option<Box<Events>>,
}

/// The energy and layer side: consumes finished moves in order.
struct Account<'a> {
    machine: Machine<'a>,
    material: &'a Material,
    area_mm2: f64,
    run_s: f64,
    volume_batch: f64,
    filament_mm: f64,
    moves: u64,
    layers: Vec<GcodeLayer>,
    layer_start: Option<(Breakdown, f64, f64)>,
    layer_z_known: bool,
}

impl<'a> Account<'a> {
    /// Run the batched move time and extrusion through the machine.
    fn settle(&mut self) {
        if self.run_s > 0.0 {
            self.machine.run(self.run_s, true);
            self.run_s = 0.0;
        }
        if self.volume_batch > 0.0 {
            self.machine.extrude(self.material, self.volume_batch);
            self.volume_batch = 0.0;
        }
    }

    fn close_layer(&mut self) {
        if let (Some((e0, t0, f0)), Some(l)) = (self.layer_start, self.layers.last_mut()) {
            l.time_s = self.machine.time_s - t0;
            l.filament_mm = self.filament_mm - f0;
            l.energy = self.machine.energy.since(&e0);
        }
    }

    fn apply(&mut self, ev: &Events) {
        if !ev.any() {
            return;
        }
        self.settle();
        if let Some(h) = ev.hot_end {
            self.machine.set_hot_end(h);
        }
        if let Some(b) = ev.bed {
            self.machine.set_bed(b);
        }
        if let Some(f) = ev.fan {
            self.machine.set_fan(f);
        }
        if let Some(z) = ev.layer {
            self.close_layer();
            self.layers.push(GcodeLayer {
                index: self.layers.len(),
                z,
                time_s: 0.0,
                filament_mm: 0.0,
                energy: Breakdown::default(),
            });
            self.layer_start = Some((self.machine.energy, self.machine.time_s, self.filament_mm));
            self.layer_z_known = z.is_finite();
        }
    }

    /// Apply `events` with the planner empty (a synchronising command: the
    /// head is at rest).
    fn sync(&mut self, planner: &mut Planner<Payload>, events: &Events) {
        planner.flush(self);
        self.apply(events);
        self.settle();
    }
}

/// What the head does after a synchronising command.
#[derive(Debug, Clone, Copy)]
enum After {
    Nothing,
    Dwell(f64),
    Home,
    WaitHotEnd(bool),
    WaitBed(bool),
    MotorsOff,
}

/// One instruction from the reading thread to the planning thread.
#[derive(Debug)]
enum Op {
    Move {
        delta: [f64; 4],
        feed: f64,
        payload: Payload,
    },
    Limits(Box<Limits>),
    Junction(Junction),
    Sync {
        events: Box<Events>,
        after: After,
        line: usize,
    },
}

/// Ops per batch handed between the threads.
const BATCH: usize = 4096;
/// Batches in flight (bounded: memory stays constant).
const IN_FLIGHT: usize = 4;

/// The reading side's end of the pipeline.
struct Pipe {
    batch: Vec<Op>,
    tx: std::sync::mpsc::SyncSender<Vec<Op>>,
    back: std::sync::mpsc::Receiver<Vec<Op>>,
    closed: bool,
}

impl Pipe {
    #[inline]
    fn send(&mut self, op: Op) {
        self.batch.push(op);
        if self.batch.len() >= BATCH {
            self.flush();
        }
    }

    fn flush(&mut self) {
        if self.batch.is_empty() {
            return;
        }
        let fresh = self
            .back
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(BATCH));
        let full = std::mem::replace(&mut self.batch, fresh);
        if self.tx.send(full).is_err() {
            self.closed = true; // the planning side stopped on an error
        }
    }

    fn sync(&mut self, events: &mut Events, after: After, line: usize) {
        self.send(Op::Sync {
            events: Box::new(std::mem::take(events)),
            after,
            line,
        });
    }
}

/// The planning thread: plan, time and account every op in order.
fn plan_thread<'a>(
    rx: std::sync::mpsc::Receiver<Vec<Op>>,
    back: std::sync::mpsc::SyncSender<Vec<Op>>,
    mut acc: Account<'a>,
    mut planner: Planner<Payload>,
    mut limits: Limits,
    source_name: &str,
) -> Result<(Account<'a>, Junction)> {
    while let Ok(mut batch) = rx.recv() {
        for op in batch.drain(..) {
            match op {
                Op::Move {
                    delta,
                    feed,
                    payload,
                } => {
                    if let Some(p) = planner.push(delta, feed, &limits, payload, &mut acc) {
                        if let Some(ev) = p.events {
                            acc.apply(&ev);
                        }
                    }
                }
                Op::Limits(l) => limits = *l,
                Op::Junction(j) => planner.junction = j,
                Op::Sync {
                    events,
                    after,
                    line,
                } => {
                    acc.sync(&mut planner, &events);
                    let m = &mut acc.machine;
                    let waited = match after {
                        After::Nothing => Ok(0.0),
                        After::Dwell(t) => {
                            m.run(t, false);
                            Ok(0.0)
                        }
                        After::Home => {
                            m.run(HOME_TIME_S, true);
                            Ok(0.0)
                        }
                        After::WaitHotEnd(both) => m.wait_hot_end(both).map_err(|e| ("M109", e)),
                        After::WaitBed(both) => m.wait_bed(both).map_err(|e| ("M190", e)),
                        After::MotorsOff => {
                            m.set_motors(false);
                            Ok(0.0)
                        }
                    };
                    if let Err((cmd, e)) = waited {
                        return Err(Error::parse(
                            source_name,
                            Location::Line(line),
                            format!("{cmd}: {e}"),
                        ));
                    }
                }
            }
        }
        let _ = back.try_send(batch);
    }
    Ok((acc, planner.junction))
}

impl Sink<Payload> for Account<'_> {
    fn block(&mut self, t: f64, p: Payload) {
        if let Some(ev) = &p.events {
            self.apply(ev);
        }
        self.moves += 1;
        // The limits keep t finite; never let a stray NaN stop the clock.
        if t.is_finite() {
            self.run_s += t.max(0.0);
        }
        if p.filament_mm > 0.0 {
            self.filament_mm += p.filament_mm;
            self.volume_batch += p.filament_mm * self.area_mm2;
            if !self.layer_z_known {
                if let Some(l) = self.layers.last_mut() {
                    l.z = p.z;
                    self.layer_z_known = true;
                }
            }
        }
    }
}

/// Slicer metadata and configuration found in comments.
#[derive(Debug, Default)]
struct Meta {
    slicer: Option<Slicer>,
    time_s: Option<f64>,
    cura_time_s: Option<f64>,
    last_time_elapsed: Option<f64>,
    filament_mm: Option<f64>,
}

/// Limits and filament data from PrusaSlicer's `; key = value` comments.
#[derive(Debug, Default, Clone, Copy)]
struct TailConfig {
    max_feed: [Option<f64>; 4],
    max_accel: [Option<f64>; 4],
    jerk: [Option<f64>; 4],
    accel_print: Option<f64>,
    accel_retract: Option<f64>,
    accel_travel: Option<f64>,
    min_extruding: Option<f64>,
    min_travel: Option<f64>,
    diameter: Option<f64>,
    density_g_cm3: Option<f64>,
}

impl TailConfig {
    fn read_line(&mut self, comment: &str) {
        let Some((k, v)) = parse::key_value(comment) else {
            return;
        };
        let axis = |s: &str| match s {
            "x" => Some(0),
            "y" => Some(1),
            "z" => Some(2),
            "e" => Some(3),
            _ => None,
        };
        let num = parse::first_number(v);
        // PrusaSlicer writes machine_max_feedrate_*, OrcaSlicer / Bambu Studio
        // machine_max_speed_*.
        let feed = k
            .strip_prefix("machine_max_feedrate_")
            .or_else(|| k.strip_prefix("machine_max_speed_"));
        if let Some(a) = feed.and_then(axis) {
            self.max_feed[a] = num;
        } else if let Some(rest) = k.strip_prefix("machine_max_acceleration_") {
            match rest {
                "extruding" => self.accel_print = num,
                "retracting" => self.accel_retract = num,
                "travel" => self.accel_travel = num,
                r => {
                    if let Some(a) = axis(r) {
                        self.max_accel[a] = num;
                    }
                }
            }
        } else if let Some(a) = k.strip_prefix("machine_max_jerk_").and_then(axis) {
            self.jerk[a] = num;
        } else {
            match k {
                "machine_min_extruding_rate" => self.min_extruding = num,
                "machine_min_travel_rate" => self.min_travel = num,
                "filament_diameter" => self.diameter = num,
                "filament_density" => self.density_g_cm3 = num,
                _ => {}
            }
        }
    }

    fn apply(&self, l: &mut Limits) {
        // Values outside the accepted range are ignored (the profile's stay).
        let pos = |v: Option<f64>| v.filter(|x| (MIN_LIMIT..=MAX_LIMIT).contains(x));
        for a in 0..4 {
            if let Some(v) = pos(self.max_feed[a]) {
                l.max_feedrate[a] = v;
            }
            if let Some(v) = pos(self.max_accel[a]) {
                l.max_accel[a] = v;
            }
            if let Some(v) = self.jerk[a].filter(|x| *x >= 0.0) {
                l.jerk[a] = v;
            }
        }
        if let Some(v) = pos(self.accel_print) {
            l.accel_print = v;
        }
        if let Some(v) = pos(self.accel_retract) {
            l.accel_retract = v;
        }
        if let Some(v) = pos(self.accel_travel) {
            l.accel_travel = v;
        }
        if let Some(v) = self.min_extruding.filter(|x| *x >= 0.0) {
            l.min_extruding = v;
        }
        if let Some(v) = self.min_travel.filter(|x| *x >= 0.0) {
            l.min_travel = v;
        }
    }
}

/// Read the configuration comments in the last [`TAIL_BYTES`] of `f`.
fn read_tail<R: Read + Seek>(f: &mut R) -> std::io::Result<TailConfig> {
    let len = f.seek(SeekFrom::End(0))?;
    let start = len.saturating_sub(TAIL_BYTES);
    f.seek(SeekFrom::Start(start))?;
    let mut r = BufReader::new(f.by_ref().take(TAIL_BYTES));
    let mut cfg = TailConfig::default();
    let mut line = Vec::new();
    let mut first = start > 0;
    loop {
        line.clear();
        if r.read_until(b'\n', &mut line)? == 0 {
            break;
        }
        if std::mem::take(&mut first) {
            continue; // probably cut at the start
        }
        if let Some(rest) = line.strip_prefix(b";") {
            if let Ok(s) = std::str::from_utf8(rest) {
                cfg.read_line(s.trim());
            }
        }
    }
    f.seek(SeekFrom::Start(0))?;
    Ok(cfg)
}

/// Estimate a G-code file (see the module doc). Reads the slicer's
/// configuration comments from the file's end first (when
/// `opts.slicer_config`), then streams it. A missing or unreadable file is
/// [`Error::Io`].
pub fn estimate_file(path: &Path, opts: &GcodeOptions) -> Result<GcodeEstimate> {
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let (mut f, _) = crate::file::open_regular(path, "G-code file")?;
    let tail = if opts.slicer_config {
        read_tail(&mut f).map_err(io)?
    } else {
        TailConfig::default()
    };
    let name = path.display().to_string();
    run(f, opts, tail, &name, Some(path))
}

/// Estimate G-code from a reader (buffered here: a plain `File` or `&[u8]`
/// will do), streaming it (see the module doc).
/// Configuration comments at the end of the text are not seen in time to be
/// used: give the limits through `opts.printer` or use [`estimate_file`].
/// `source_name` names the input in errors.
pub fn estimate_reader(
    reader: impl Read,
    opts: &GcodeOptions,
    source_name: &str,
) -> Result<GcodeEstimate> {
    run(reader, opts, TailConfig::default(), source_name, None)
}

/// The interpreter: modal state, positions, and the planner.
struct Interp {
    pos: [f64; 4],
    abs_xyz: bool,
    abs_e: bool,
    inch: bool,
    feed_mm_s: f64,
    feed_factor: f64,
    e_net: f64,
    e_high: f64,
    limits: Limits,
    pending: Events,
    fallback_layers: bool,
    last_layer_z: f64,
    markers: bool,
}

fn positive(v: f64, cmd: &str, c: u8) -> std::result::Result<f64, String> {
    if (MIN_LIMIT..=MAX_LIMIT).contains(&v) {
        Ok(v)
    } else {
        Err(format!(
            "{cmd}: {} must be between {MIN_LIMIT} and {MAX_LIMIT}, got {v}",
            c as char
        ))
    }
}

fn non_negative(v: f64, cmd: &str, c: u8) -> std::result::Result<f64, String> {
    if (0.0..=MAX_LIMIT).contains(&v) {
        Ok(v)
    } else {
        Err(format!(
            "{cmd}: {} must be between 0 and {MAX_LIMIT}, got {v}",
            c as char
        ))
    }
}

fn check_coordinate(v: f64, c: u8) -> std::result::Result<f64, String> {
    if v.is_nan() {
        Err(format!("{} has no number", c as char))
    } else if v.abs() > MAX_COORDINATE_MM {
        Err(format!(
            "{} = {v} mm is beyond {MAX_COORDINATE_MM} mm",
            c as char
        ))
    } else {
        Ok(v)
    }
}

const AXES: [u8; 4] = [b'X', b'Y', b'Z', b'E'];

/// `M201` (max acceleration), `M203` (max feed rate), `M204` (P/S print,
/// R retract, T travel; S also travel), `M205` (X Y Z E jerk, S and T
/// minimum feed rates) into `l`.
fn limits_cmd(w: &parse::Words, l: &mut Limits) -> std::result::Result<(), String> {
    match w.code {
        201 => {
            for (a, c) in AXES.into_iter().enumerate() {
                if let Some(v) = w.get(c) {
                    l.max_accel[a] = positive(v, "M201", c)?;
                }
            }
        }
        203 => {
            for (a, c) in AXES.into_iter().enumerate() {
                if let Some(v) = w.get(c) {
                    l.max_feedrate[a] = positive(v, "M203", c)?;
                }
            }
        }
        204 => {
            if let Some(v) = w.get(b'S') {
                let v = positive(v, "M204", b'S')?;
                l.accel_print = v;
                l.accel_travel = v;
            }
            if let Some(v) = w.get(b'P') {
                l.accel_print = positive(v, "M204", b'P')?;
            }
            if let Some(v) = w.get(b'R') {
                l.accel_retract = positive(v, "M204", b'R')?;
            }
            if let Some(v) = w.get(b'T') {
                l.accel_travel = positive(v, "M204", b'T')?;
            }
        }
        205 => {
            for (a, c) in AXES.into_iter().enumerate() {
                if let Some(v) = w.get(c) {
                    l.jerk[a] = non_negative(v, "M205", c)?;
                }
            }
            if let Some(v) = w.get(b'S') {
                l.min_extruding = non_negative(v, "M205", b'S')?;
            }
            if let Some(v) = w.get(b'T') {
                l.min_travel = non_negative(v, "M205", b'T')?;
            }
        }
        _ => {}
    }
    Ok(())
}

impl Interp {
    fn scale(&self) -> f64 {
        if self.inch {
            25.4
        } else {
            1.0
        }
    }

    /// The end point of a move (X, Y, Z, E in mm, logical coordinates).
    fn target(&self, w: &parse::Words) -> std::result::Result<[f64; 4], String> {
        let scale = self.scale();
        let mut t = self.pos;
        for (a, c) in AXES.into_iter().enumerate() {
            if let Some(v) = w.get(c) {
                let v = check_coordinate(v * scale, c)?;
                let rel = if a == 3 {
                    !self.abs_e || !self.abs_xyz
                } else {
                    !self.abs_xyz
                };
                t[a] = if rel { self.pos[a] + v } else { v };
                // The extruder's running position may pass any bound over a
                // long print in relative mode; only each word is bounded.
                if a != 3 {
                    check_coordinate(t[a], c)?;
                }
            }
        }
        Ok(t)
    }

    fn set_feed(&mut self, w: &parse::Words) -> std::result::Result<(), String> {
        if let Some(f) = w.get(b'F') {
            if !(f.is_finite() && f > 0.0) {
                return Err(format!("feed rate F{f} must be a positive number (mm/min)"));
            }
            if !(MIN_FEED_MM_MIN..=MAX_FEED_MM_MIN).contains(&f) {
                return Err(format!(
                    "feed rate F{f} is outside {MIN_FEED_MM_MIN}..={MAX_FEED_MM_MIN} mm/min"
                ));
            }
            self.feed_mm_s = f * self.scale() / 60.0;
        }
        Ok(())
    }

    /// One straight segment to `target` (E in the same logical frame).
    fn segment(&mut self, target: [f64; 4], pipe: &mut Pipe) {
        let delta = [
            target[0] - self.pos[0],
            target[1] - self.pos[1],
            target[2] - self.pos[2],
            target[3] - self.pos[3],
        ];
        self.pos = target;
        self.e_net += delta[3];
        let mut filament = 0.0;
        if self.e_net > self.e_high {
            filament = self.e_net - self.e_high;
            self.e_high = self.e_net;
        }
        let xy_move = delta[0] != 0.0 || delta[1] != 0.0;
        if self.fallback_layers && !self.markers && delta[3] > 0.0 && xy_move {
            let z = self.pos[2];
            if z >= self.last_layer_z + MIN_LAYER_STEP_MM {
                self.last_layer_z = z;
                self.pending.layer = Some(z);
            }
        }
        let payload = Payload {
            filament_mm: filament,
            z: self.pos[2],
            events: self
                .pending
                .any()
                .then(|| Box::new(std::mem::take(&mut self.pending))),
        };
        if !planner::is_move(&delta) {
            // Not a move (zero length): its events wait for the next one.
            if let Some(ev) = payload.events {
                self.pending = *ev;
            }
            return;
        }
        pipe.send(Op::Move {
            delta,
            feed: self.feed_mm_s * self.feed_factor,
            payload,
        });
    }

    fn linear(&mut self, target: [f64; 4], pipe: &mut Pipe) {
        self.segment(target, pipe);
    }

    /// `G2` (clockwise) / `G3` arc in the XY plane from the current point to
    /// `target`, centre by `I`/`J` (offsets from the start) or radius `R`
    /// (negative: the long way round), split into chords of at most
    /// [`ARC_SEGMENT_MM`]; Z and E change linearly along it.
    fn arc(
        &mut self,
        w: &parse::Words,
        target: [f64; 4],
        clockwise: bool,
        pipe: &mut Pipe,
    ) -> std::result::Result<(), String> {
        let scale = self.scale();
        let (x0, y0) = (self.pos[0], self.pos[1]);
        let (x1, y1) = (target[0], target[1]);
        let centre = if let Some(r) = w.get(b'R') {
            let r = check_coordinate(r * scale, b'R')?;
            let (dx, dy) = (x1 - x0, y1 - y0);
            let chord = (dx * dx + dy * dy).sqrt();
            if chord == 0.0 || r == 0.0 || chord > 2.0 * r.abs() * (1.0 + 1e-9) {
                None // no such arc: a straight move, as firmware that accepts it does
            } else {
                let h = (r * r - chord * chord / 4.0).max(0.0).sqrt();
                // Centre to the right of the chord for clockwise short arcs.
                let s = if clockwise == (r > 0.0) { 1.0 } else { -1.0 };
                let (mx, my) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
                Some((mx + s * h * dy / chord, my - s * h * dx / chord))
            }
        } else {
            let i = check_coordinate(w.get(b'I').unwrap_or(0.0) * scale, b'I')?;
            let j = check_coordinate(w.get(b'J').unwrap_or(0.0) * scale, b'J')?;
            (i != 0.0 || j != 0.0).then_some((x0 + i, y0 + j))
        };
        let Some((cx, cy)) = centre else {
            self.segment(target, pipe);
            return Ok(());
        };
        let r = ((x0 - cx).powi(2) + (y0 - cy).powi(2)).sqrt();
        let a0 = (y0 - cy).atan2(x0 - cx);
        let a1 = (y1 - cy).atan2(x1 - cx);
        let tau = std::f64::consts::TAU;
        let mut sweep = a1 - a0;
        if clockwise {
            if sweep >= -1e-12 {
                sweep -= tau;
            }
        } else if sweep <= 1e-12 {
            sweep += tau;
        }
        let len = sweep.abs() * r;
        let n = ((len / ARC_SEGMENT_MM).ceil() as usize).clamp(1, MAX_ARC_SEGMENTS);
        let start = self.pos;
        for k in 1..=n {
            let f = k as f64 / n as f64;
            let p = if k == n {
                target
            } else {
                let a = a0 + sweep * f;
                [
                    cx + r * a.cos(),
                    cy + r * a.sin(),
                    start[2] + (target[2] - start[2]) * f,
                    start[3] + (target[3] - start[3]) * f,
                ]
            };
            self.segment(p, pipe);
        }
        Ok(())
    }
}

/// Read one comment: slicer name, estimates, layer markers.
fn comment_line(c: &[u8], line_no: usize, meta: &mut Meta, it: &mut Interp) -> Option<Slicer> {
    // Most comments (`;TYPE:`, `;WIDTH:`, remarks) are none of ours: decide
    // on the first byte before anything else.
    let first_ok = match c.first() {
        Some(b'L' | b'Z' | b'C' | b'T' | b'F' | b'e' | b'f' | b'm' | b't') => true,
        Some(b'g' | b'G') => meta.slicer.is_none(),
        _ => false,
    };
    if !first_ok {
        return None;
    }
    let Ok(c) = std::str::from_utf8(c) else {
        return None;
    };
    let c = c.trim_end();
    let mut found = None;
    if meta.slicer.is_none() && line_no <= 400 {
        let l = c.to_ascii_lowercase();
        if l.starts_with("generated") || l.starts_with("flavor:") {
            found = Some(if l.contains("prusaslicer") || l.contains("superslicer") {
                Slicer::PrusaSlicer
            } else if l.contains("orcaslicer")
                || l.contains("bambustudio")
                || l.contains("bambu studio")
            {
                Slicer::OrcaSlicer
            } else if l.contains("cura") || l.starts_with("flavor:") {
                Slicer::Cura
            } else if l.contains("slic3r") {
                Slicer::Slic3r
            } else {
                Slicer::Unknown
            });
            if found == Some(Slicer::Unknown) {
                found = None;
            } else {
                meta.slicer = found;
            }
        }
    }
    // Layer markers.
    if c == "LAYER_CHANGE" || c == "CHANGE_LAYER" || c.starts_with("LAYER:") {
        it.markers = true;
        it.pending.layer = Some(f64::NAN);
        return found;
    }
    if let Some(z) = c.strip_prefix("Z:").or_else(|| c.strip_prefix("Z_HEIGHT:")) {
        if let (Some(l), Ok(z)) = (it.pending.layer.as_mut(), z.trim().parse::<f64>()) {
            if z.is_finite() {
                *l = z;
            }
        }
        return found;
    }
    // Estimates.
    if let Some(t) = c.strip_prefix("TIME:") {
        if let Ok(t) = t.trim().parse::<f64>() {
            // 6666 is CuraEngine's command-line placeholder.
            if t.is_finite() && t >= 0.0 && t != 6666.0 {
                meta.cura_time_s = Some(t);
            }
        }
    } else if let Some(t) = c.strip_prefix("TIME_ELAPSED:") {
        if let Ok(t) = t.trim().parse::<f64>() {
            if t.is_finite() && t >= 0.0 {
                meta.last_time_elapsed = Some(t);
            }
        }
    } else if let Some(f) = c.strip_prefix("Filament used:") {
        let m: f64 = f
            .split(',')
            .filter_map(|p| p.trim().trim_end_matches('m').trim().parse::<f64>().ok())
            .sum();
        if m > 0.0 && m.is_finite() {
            meta.filament_mm = Some(m * 1000.0);
        }
    } else if c.starts_with("estimated printing time (normal mode)") {
        if let Some(t) = c.split_once('=').and_then(|(_, v)| parse::duration_s(v)) {
            meta.time_s = Some(t);
        }
    } else if let Some(i) = (c.starts_with("model printing time")
        || c.starts_with("total estimated time"))
    .then(|| c.find("total estimated time:"))
    .flatten()
    {
        let rest = &c[i + "total estimated time:".len()..];
        let rest = rest.split(';').next().unwrap_or("");
        if let Some(t) = parse::duration_s(rest) {
            meta.time_s.get_or_insert(t);
        }
    } else if c.starts_with("filament used [mm]") {
        if let Some((_, v)) = c.split_once('=') {
            let m: f64 = v
                .split(',')
                .filter_map(|p| p.trim().parse::<f64>().ok())
                .sum();
            if m.is_finite() && m > 0.0 {
                meta.filament_mm = Some(m);
            }
        }
    }
    found
}

fn run(
    reader: impl Read,
    opts: &GcodeOptions,
    tail: TailConfig,
    source_name: &str,
    path: Option<&Path>,
) -> Result<GcodeEstimate> {
    opts.printer.validate()?;
    opts.material.validate()?;
    if !(opts.ambient_k.is_finite() && opts.ambient_k > 0.0) {
        return Err(Error::InvalidArgument(format!(
            "ambient temperature {} K must be positive and finite",
            opts.ambient_k
        )));
    }
    let pl = &opts.printer.limits;
    let mut limits = Limits {
        max_feedrate: pl.max_feedrate_mm_s,
        max_accel: pl.max_accel_mm_s2,
        accel_print: pl.accel_print_mm_s2,
        accel_retract: pl.accel_retract_mm_s2,
        accel_travel: pl.accel_travel_mm_s2,
        jerk: pl.jerk_mm_s,
        min_extruding: 0.0,
        min_travel: 0.0,
    };
    tail.apply(&mut limits);
    // Take the values out first (NaN when absent), then test them: testing
    // inside the Option lets the optimiser compare an absent value's
    // uninitialised payload before its tag, which valgrind reports.
    let d = tail.diameter.unwrap_or(f64::NAN);
    let diameter = if d.is_finite() && d > 0.0 && d < 100.0 {
        d
    } else {
        DEFAULT_FILAMENT_DIAMETER_MM
    };
    let mut mat = opts.material.clone();
    let rho = tail.density_g_cm3.unwrap_or(f64::NAN);
    if rho.is_finite() && rho > 0.0 {
        mat.density_kg_m3 = rho * 1000.0;
    }
    let acc = Account {
        machine: Machine::new(&opts.printer, opts.ambient_k),
        material: &mat,
        area_mm2: std::f64::consts::PI * diameter * diameter / 4.0,
        run_s: 0.0,
        volume_batch: 0.0,
        filament_mm: 0.0,
        moves: 0,
        layers: Vec::new(),
        layer_start: None,
        layer_z_known: true,
    };
    let planner: Planner<Payload> = Planner::new(opts.junction.unwrap_or(Junction::PerAxis));
    let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<Op>>(IN_FLIGHT);
    let (back_tx, back_rx) = std::sync::mpsc::sync_channel::<Vec<Op>>(IN_FLIGHT + 2);
    let mut pipe = Pipe {
        batch: Vec::with_capacity(BATCH),
        tx,
        back: back_rx,
        closed: false,
    };
    std::thread::scope(|scope| {
        let planning =
            scope.spawn(move || plan_thread(rx, back_tx, acc, planner, limits, source_name));
        let read = (|| -> Result<_> {
            let mut it = Interp {
                pos: [0.0; 4],
                abs_xyz: true,
                abs_e: true,
                inch: false,
                feed_mm_s: 25.0,
                feed_factor: 1.0,
                e_net: 0.0,
                e_high: 0.0,
                limits,
                pending: Events::default(),
                fallback_layers: true,
                last_layer_z: f64::NEG_INFINITY,
                markers: false,
            };
            let mut meta = Meta::default();
            let mut unknown = 0u64;
            let mut warnings: Vec<String> = Vec::new();
            let mut truncated = false;
            let mut line_no = 0usize;
            let mut lines = parse::Lines::new(reader, MAX_LINE_BYTES);
            let mut w = parse::Words::new();
            loop {
                let next = lines.next_line().map_err(|source| match path {
                    Some(p) => Error::Io {
                        path: p.to_path_buf(),
                        source,
                    },
                    None => Error::parse(
                        source_name,
                        Location::Line(line_no + 1),
                        format!("read failed: {source}"),
                    ),
                })?;
                let (line, complete) = match next {
                    parse::Line::Text(l, c) => (l, c),
                    parse::Line::End => break,
                    parse::Line::TooLong => {
                        return Err(Error::parse(
                            source_name,
                            Location::Line(line_no + 1),
                            format!("line longer than {} bytes", MAX_LINE_BYTES),
                        ))
                    }
                };
                line_no += 1;
                if pipe.closed {
                    break;
                }
                // A last line without a newline that ends in a letter, sign or
                // point was cut mid-word: drop it.
                let cut_word = !complete
                    && line
                        .iter()
                        .rev()
                        .find(|b| !b.is_ascii_whitespace())
                        .is_some_and(|b| {
                            b.is_ascii_alphabetic() || matches!(b, b'-' | b'+' | b'.')
                        })
                    && !line.contains(&b';');
                // A UTF-8 byte-order mark before the first line.
                let line = if line_no == 1 {
                    line.strip_prefix(b"\xEF\xBB\xBF".as_slice())
                        .unwrap_or(line)
                } else {
                    line
                };
                let parsed = if cut_word {
                    Err(parse::WordError::Malformed('?'))
                } else {
                    parse::words(line, &mut w)
                };
                // Words that are not numbers are an error only in the commands
                // that are run; anything else (M117 text, M862.3 P "MK3S",
                // M486 A"name", Klipper macros like PRINT_START BED=60, Bambu's
                // M1002 flags) is counted and skipped.
                let parsed = match parsed {
                    Err(parse::WordError::Malformed(_)) if complete && !runs(line) => {
                        unknown += 1;
                        continue;
                    }
                    other => other,
                };
                let comment = match parsed {
                    Ok(x) => x,
                    Err(e) => {
                        if !complete {
                            truncated = true;
                            warnings.push(format!(
                                "line {line_no}: the file ends mid-line{}; that line was dropped",
                                if cut_word {
                                    String::new()
                                } else {
                                    format!(" ({e})")
                                }
                            ));
                            break;
                        }
                        return Err(Error::parse(
                            source_name,
                            Location::Line(line_no),
                            e.to_string(),
                        ));
                    }
                };
                if !complete && w.letter != 0 {
                    // Parsed, but it may have been cut short: flag it and use it.
                    truncated = true;
                    warnings.push(format!(
                "line {line_no}: the file ends without a newline; its last command may be cut short"
            ));
                }
                if let Some(c) = comment {
                    if let Some(s) = comment_line(c, line_no, &mut meta, &mut it) {
                        if opts.junction.is_none() {
                            pipe.send(Op::Junction(if s == Slicer::Cura {
                                Junction::CuraXy
                            } else {
                                Junction::PerAxis
                            }));
                        }
                        it.fallback_layers = matches!(s, Slicer::Slic3r);
                    }
                }
                if w.letter == 0 {
                    if w.any(b"XYZEF") {
                        // A bare parameter line (a modal move): not run, counted.
                        unknown += 1;
                    }
                    continue;
                }
                let err = |msg: String| Error::parse(source_name, Location::Line(line_no), msg);
                match (w.letter, w.code) {
                    (b'G', 0) | (b'G', 1) => {
                        let target = it.target(&w).map_err(err)?;
                        it.set_feed(&w).map_err(err)?;
                        it.linear(target, &mut pipe);
                    }
                    (b'G', 2) | (b'G', 3) => {
                        let target = it.target(&w).map_err(err)?;
                        it.set_feed(&w).map_err(err)?;
                        it.arc(&w, target, w.code == 2, &mut pipe).map_err(err)?;
                    }
                    (b'G', 4) => {
                        let t = match (w.get(b'S'), w.get(b'P')) {
                            (Some(s), _) if !s.is_nan() => s,
                            (_, Some(p)) if !p.is_nan() => p / 1000.0,
                            _ => 0.0,
                        };
                        if t < 0.0 {
                            return Err(err(format!("G4: negative dwell {t} s")));
                        }
                        if t > MAX_DWELL_S {
                            return Err(err(format!("G4: dwell {t} s is over {MAX_DWELL_S} s")));
                        }
                        pipe.sync(&mut it.pending, After::Dwell(t), line_no);
                    }
                    (b'G', 28) => {
                        pipe.sync(&mut it.pending, After::Home, line_no);
                        let all = !w.any(b"XYZ");
                        for (a, c) in [b'X', b'Y', b'Z'].into_iter().enumerate() {
                            if all || w.has(c) {
                                it.pos[a] = 0.0;
                            }
                        }
                    }
                    (b'G', 20) => it.inch = true,
                    (b'G', 21) => it.inch = false,
                    (b'G', 90) => it.abs_xyz = true,
                    (b'G', 91) => it.abs_xyz = false,
                    (b'G', 92) => {
                        let scale = it.scale();
                        let none = !w.any(b"XYZE");
                        for (a, c) in AXES.into_iter().enumerate() {
                            match w.get(c) {
                                Some(v) if !v.is_nan() => {
                                    it.pos[a] = check_coordinate(v * scale, c).map_err(err)?;
                                }
                                _ if none => it.pos[a] = 0.0,
                                _ => {}
                            }
                        }
                    }
                    (b'G', 17) => {}
                    (b'M', 82) => it.abs_e = true,
                    (b'M', 83) => it.abs_e = false,
                    (b'M', 104) | (b'M', 109) | (b'M', 140) | (b'M', 190) => {
                        let hot = w.code == 104 || w.code == 109;
                        let wait = w.code == 109 || w.code == 190;
                        let (s, both) = match (w.get(b'S'), w.get(b'R')) {
                            (Some(s), _) if !s.is_nan() => (Some(s), false),
                            (_, Some(r)) if !r.is_nan() => (Some(r), true),
                            _ => (None, false),
                        };
                        if let Some(c) = s {
                            if c < 0.0 {
                                return Err(err(format!(
                                    "M{}: negative temperature {c} C",
                                    w.code
                                )));
                            }
                            if c > MAX_TEMPERATURE_C {
                                return Err(err(format!(
                                    "M{}: temperature {c} C is above {MAX_TEMPERATURE_C} C",
                                    w.code
                                )));
                            }
                            let set = (c > 0.0).then(|| material::celsius(c));
                            if hot {
                                it.pending.hot_end = Some(set);
                            } else {
                                it.pending.bed = Some(set);
                            }
                        }
                        if wait {
                            let after = if hot {
                                After::WaitHotEnd(both)
                            } else {
                                After::WaitBed(both)
                            };
                            pipe.sync(&mut it.pending, after, line_no);
                        }
                    }
                    // M106 P2 / P3 are Bambu's auxiliary and chamber fans, not
                    // the part fan: counted, not run.
                    (b'M', 106) | (b'M', 107) if w.get(b'P').is_some_and(|p| p >= 2.0) => {
                        unknown += 1;
                    }
                    (b'M', 106) => {
                        let s = w.get(b'S').filter(|s| !s.is_nan()).unwrap_or(255.0);
                        if s < 0.0 {
                            return Err(err(format!("M106: negative fan speed {s}")));
                        }
                        it.pending.fan = Some((s / 255.0).min(1.0));
                    }
                    (b'M', 107) => it.pending.fan = Some(0.0),
                    (b'M', 84) | (b'M', 18) => {
                        // `M84 S<seconds>` only sets the idle time-out.
                        let after = if w.has(b'S') {
                            After::Nothing
                        } else {
                            After::MotorsOff
                        };
                        pipe.sync(&mut it.pending, after, line_no);
                    }
                    (b'M', 201..=205) if w.code != 202 => {
                        limits_cmd(&w, &mut it.limits).map_err(err)?;
                        pipe.send(Op::Limits(Box::new(it.limits)));
                    }
                    (b'M', 220) => {
                        if let Some(v) = w.get(b'S') {
                            if !(0.1..=10000.0).contains(&v) {
                                return Err(err(format!("M220: S{v} is outside 0.1..=10000 %")));
                            }
                            it.feed_factor = v / 100.0;
                        }
                    }
                    // Known, with no effect on time or energy: progress and messages,
                    // temperature reports, wait for moves, flow and linear advance,
                    // tool select, firmware and printer checks.
                    (b'M', 73)
                    | (b'M', 105)
                    | (b'M', 115)
                    | (b'M', 117)
                    | (b'M', 221)
                    | (b'M', 400)
                    | (b'M', 900)
                    | (b'M', 862)
                    | (b'T', _) => {}
                    _ => unknown += 1,
                }
            }
            // The end: a layer marker with nothing after it is no layer.
            it.pending.layer = None;
            pipe.sync(&mut it.pending, After::Nothing, line_no);
            pipe.flush();
            Ok((meta, unknown, warnings, truncated, line_no))
        })();
        drop(pipe);
        let planned = planning
            .join()
            .map_err(|_| Error::Internal("the planning thread panicked".into()))?;
        // A planning error (a heater wait that never ends) comes first: the
        // reading side stopped because of it.
        let (mut acc, junction) = planned?;
        let (meta, unknown, mut warnings, truncated, line_no) = read?;
        acc.close_layer();
        let slicer = meta.slicer.unwrap_or(Slicer::Unknown);
        let slicer_time_s = meta.time_s.or(meta.cura_time_s).or(meta.last_time_elapsed);
        warnings.truncate(20);
        let time_s = acc.machine.time_s - acc.machine.heat_wait_s;
        let mass_g = acc.filament_mm * acc.area_mm2 * mat.density_kg_m3 * 1e-6;
        Ok(GcodeEstimate {
            time_s,
            heat_wait_s: acc.machine.heat_wait_s,
            slicer_time_s,
            slicer_filament_mm: meta.filament_mm,
            filament_mm: acc.filament_mm,
            volume_mm3: acc.filament_mm * acc.area_mm2,
            mass_g,
            filament_diameter_mm: diameter,
            density_kg_m3: mat.density_kg_m3,
            energy: acc.machine.energy,
            layers: acc.layers,
            lines: line_no as u64,
            moves: acc.moves,
            unknown_words: unknown,
            slicer,
            junction,
            truncated,
            warnings,
        })
    })
}

/// Whether a line's command is one the estimate runs (its malformed words are
/// errors): its first word (after an optional `N` line number) is a G or M
/// code of the interpreter's table with a number right after the letter.
fn runs(line: &[u8]) -> bool {
    let mut t = line.trim_ascii_start();
    if let [b'N' | b'n', rest @ ..] = t {
        let digits = rest.iter().take_while(|b| b.is_ascii_digit()).count();
        t = rest[digits..].trim_ascii_start();
    }
    let Some((&l, rest)) = t.split_first() else {
        return false;
    };
    let digits = rest.iter().take_while(|b| b.is_ascii_digit()).count();
    if digits == 0 {
        return false;
    }
    let code: u32 = rest[..digits].iter().fold(0u32, |v, &b| {
        v.saturating_mul(10).saturating_add(u32::from(b - b'0'))
    });
    // The word must end at the number (or a sub-code): `G1X5` is G1, `M1002x`
    // is not a command of ours.
    let after = rest.get(digits).copied();
    if after.is_some_and(|b| b.is_ascii_alphanumeric() && !b.is_ascii_uppercase() && b != b'.') {
        return false;
    }
    match l.to_ascii_uppercase() {
        b'G' => matches!(code, 0..=4 | 17 | 20 | 21 | 28 | 90 | 91 | 92),
        b'M' => matches!(
            code,
            18 | 82 | 83 | 84 | 104 | 106 | 107 | 109 | 140 | 190 | 201 | 203 | 204 | 205 | 220
        ),
        _ => false,
    }
}
