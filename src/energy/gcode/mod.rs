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
//! * **energy**: the whole file run through [`Machine`](printer::Machine)
//!   (the power model of [`crate::energy::printer`]): `M140`/`M190` bed and
//!   `M104`/`M109` hot-end set-points and waits, `M106`/`M107` part fan,
//!   `M84`/`M18` motors off, every move (motors moving), every dwell (motors
//!   holding), and the melting energy of every extruded mm^3 at the nozzle
//!   set-point;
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
//!
//! The parts, one file each: `parse` (lines and words), `comments` (what
//! slicers write in comments), `interp` (one handler per G/M command),
//! `moves` (targets, segments, arcs), `reader` (the line loop), `pipeline`
//! (the planning thread and the energy accounting) and [`planner`] (the
//! motion planner). On top of the estimate: [`annotate`] (energy comments
//! written into the file) and [`save`] (energy-saving rewrites, each priced
//! by the estimate before and after), both rewriting the file atomically
//! through `in_place`.

pub mod annotate;
mod comments;
mod in_place;
mod interp;
mod moves;
mod parse;
mod pipeline;
pub mod planner;
mod reader;
pub mod save;

use super::material::{self, Material};
use super::printer::{self, Printer};
use super::Breakdown;
use crate::error::{Error, Result};
use comments::{read_tail, TailConfig};
use pipeline::{plan_thread, Account, Pipe};
use planner::Planner;
pub use planner::{Junction, Limits};
use serde::Serialize;
use std::io::Read;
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
    /// Check the options: the printer's and the material's own checks
    /// ([`Printer::validate`], [`Material::validate`]) and a room
    /// temperature positive and finite (K). A bad room temperature is an
    /// [`Error::InvalidSetting`] naming `ambient_k`. [`estimate_file`] and
    /// [`estimate_reader`] call it first, before reading.
    pub fn validate(&self) -> Result<()> {
        self.printer.validate()?;
        self.material.validate()?;
        if !(self.ambient_k.is_finite() && self.ambient_k > 0.0) {
            return Err(Error::setting(
                "ambient_k",
                format!(
                    "ambient temperature {} K must be positive and finite",
                    self.ambient_k
                ),
            ));
        }
        Ok(())
    }

    /// Options for `printer` and `material` at room temperature
    /// `ambient_k` (K): the junction rule by slicer, the file's
    /// configuration comments read.
    pub fn new(printer: Printer, material: Material, ambient_k: f64) -> Self {
        GcodeOptions {
            printer,
            material,
            ambient_k,
            junction: None,
            slicer_config: true,
        }
    }

    /// Options for a built-in or JSON printer and material (see
    /// [`printer::resolve`], [`material::resolve`]), at 22 C ambient.
    pub fn named(printer_name: &str, material_name: &str) -> Result<Self> {
        Ok(Self::new(
            printer::resolve(printer_name)?,
            material::resolve(material_name)?,
            printer::DEFAULT_AMBIENT_K,
        ))
    }
}

/// One layer's share of a print.
#[derive(Debug, Clone, Serialize)]
pub struct GcodeLayer {
    /// 0-based layer index in the file.
    pub index: usize,
    /// The 1-based line where the layer starts: its slicer's marker comment
    /// (`;LAYER_CHANGE`, `;LAYER:n`, `; CHANGE_LAYER`), or the extruding
    /// move one Z step up for files without markers.
    pub line: usize,
    /// Layer height: the slicer's `;Z:` / `; Z_HEIGHT:` when written, else the
    /// Z of the layer's first extrusion, mm (NaN when it has none).
    pub z: f64,
    /// Time from this layer's start to the next one's (moves, dwells, any
    /// heater wait), s.
    pub time_s: f64,
    /// Filament pushed in this layer, mm.
    pub filament_mm: f64,
    /// The hot end's set-point where the layer starts (K); the room
    /// temperature when it is off.
    pub nozzle_temp_k: f64,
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

/// Estimate a G-code file (see the module doc). Reads the slicer's
/// configuration comments from the file's end first (when
/// `opts.slicer_config`), then streams it. A missing or unreadable file is
/// [`Error::Io`].
pub fn estimate_file(path: &Path, opts: &GcodeOptions) -> Result<GcodeEstimate> {
    opts.validate()?;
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

/// The limits the file starts with: the printer profile's, overridden by
/// the file's configuration comments.
fn start_limits(printer: &Printer, tail: &TailConfig) -> Limits {
    let mut limits = Limits::of(&printer.limits);
    tail.apply(&mut limits);
    limits
}

/// The estimate: check the options, then read on this thread and plan on
/// another ([`pipeline`]), and gather the figures.
fn run(
    reader: impl Read,
    opts: &GcodeOptions,
    tail: TailConfig,
    source_name: &str,
    path: Option<&Path>,
) -> Result<GcodeEstimate> {
    opts.validate()?;
    let limits = start_limits(&opts.printer, &tail);
    let diameter = tail.filament_diameter_mm();
    let mut mat = opts.material.clone();
    if let Some(rho) = tail.density_kg_m3() {
        mat.density_kg_m3 = rho;
    }
    let acc = Account::new(&opts.printer, opts.ambient_k, &mat, diameter);
    let planner: Planner<pipeline::Payload> =
        Planner::new(opts.junction.unwrap_or(Junction::PerAxis));
    let (mut pipe, ends) = Pipe::new();
    std::thread::scope(|scope| {
        let planning = scope.spawn(move || plan_thread(ends, acc, planner, limits, source_name));
        let read = reader::read_program(reader, opts, limits, &mut pipe, source_name, path);
        // Closing the pipe ends the planning thread (also after an error).
        drop(pipe);
        let planned = planning
            .join()
            .map_err(|_| Error::Internal("the planning thread panicked".into()))?;
        // A planning error (a heater wait that never ends) comes first: the
        // reading side stopped because of it.
        let (mut acc, junction) = planned?;
        let read = read?;
        acc.close_layer();
        let mut warnings = read.warnings;
        warnings.truncate(20);
        let time_s = acc.machine.time_s - acc.machine.heat_wait_s;
        let mass_g = acc.filament_mm * acc.area_mm2 * mat.density_kg_m3 * 1e-6;
        Ok(GcodeEstimate {
            time_s,
            heat_wait_s: acc.machine.heat_wait_s,
            slicer_time_s: read.meta.slicer_time_s(),
            slicer_filament_mm: read.meta.filament_mm,
            filament_mm: acc.filament_mm,
            volume_mm3: acc.filament_mm * acc.area_mm2,
            mass_g,
            filament_diameter_mm: diameter,
            density_kg_m3: mat.density_kg_m3,
            energy: acc.machine.energy,
            layers: acc.layers,
            lines: read.lines as u64,
            moves: acc.moves,
            unknown_words: read.unknown,
            slicer: read.meta.slicer.unwrap_or(Slicer::Unknown),
            junction,
            truncated: read.truncated,
            warnings,
        })
    })
}
