//! Print energy (Section 4.1, Eq 27-29): what a print costs, predicted from a
//! mesh and settings, estimated from any slicer's G-code, and measured from a
//! power meter.
//!
//! * [`material`]: the filament constants of Eq 27 (TPU, PLA, PETG, ABS, or
//!   from a file) and the melting energy itself.
//! * [`model`]: a print from a mesh and settings: Eq 27, Eq 28 (from volume
//!   and from the slicer's toolpaths), energy per layer and in total.
//! * [`bead`]: the extruded line's cross-section and spacing (Slic3r's flow).
//! * [`moves`]: the model's toolpaths as a slicer's moves (feature speeds,
//!   retraction, skirt, cooling slowdown), timed by the G-code planner.
//! * [`orient`]: the part in the printer's build volume: the check that it
//!   fits and the search for an orientation that does.
//! * [`printer`]: printer profiles and the power model (heated bed, hot end,
//!   motors, electronics) with exact heat-up, hold and cool-down of each
//!   heater; [`printer::Machine`] runs it forward in time.
//! * [`gcode`]: time (firmware-style motion planning), filament and energy,
//!   in total and per layer, of a G-code file from any slicer, streamed;
//!   compared with the estimate the slicer wrote into it.
//! * the measured side (a live power meter, its log, and Eq 29 over it) is
//!   its own module, [`crate::power`].
//!
//! Energies are joules at the wall (through the power supply), split into the
//! lines of a [`Breakdown`]; times are seconds, lengths mm, temperatures K.

pub mod bead;
pub mod gcode;
pub mod material;
pub mod model;
pub mod moves;
pub mod orient;
pub mod printer;
mod profiles;
pub mod real_slicer;
pub mod slicer_config;
pub mod start;

use crate::error::{Error, Location, Result};
use serde::Serialize;
use std::path::Path;

/// One JSON object or a list of them as `T`s (materials, printer profiles).
/// Parsed to a value first, then to the type, so that serde names a misspelt
/// or missing field (an untagged one-or-many enum would not). `what` names
/// the type in the message.
pub(crate) fn json_list<T: serde::de::DeserializeOwned>(
    text: &str,
    source_name: &str,
    what: &str,
) -> Result<Vec<T>> {
    let err = |e: serde_json::Error| {
        let at = if e.line() > 0 {
            Location::Line(e.line())
        } else {
            Location::Whole
        };
        Error::parse(
            source_name,
            at,
            format!("not a {what} (or list of them): {e}"),
        )
    };
    let value: serde_json::Value = serde_json::from_str(text).map_err(err)?;
    if value.is_array() {
        serde_json::from_value(value).map_err(err)
    } else {
        Ok(vec![serde_json::from_value(value).map_err(err)?])
    }
}

/// A built-in name (in `names`, matched case-insensitively; it wins over a
/// same-named file in the working directory), or a JSON file (`*.json`, or
/// any existing file) holding exactly one item, read by `parse`.
pub(crate) fn resolve_named<T>(
    name_or_path: &str,
    names: &[&str],
    plural: &str,
    parse: impl Fn(&str, &str) -> Result<Vec<T>>,
    lookup: impl Fn(&str) -> Result<T>,
) -> Result<T> {
    let p = Path::new(name_or_path);
    let key = name_or_path.trim().to_ascii_lowercase();
    let builtin = names.iter().any(|n| *n == key);
    if name_or_path.ends_with(".json") || (!builtin && p.is_file()) {
        let text = crate::file::read_text(p, crate::file::MAX_JSON_BYTES, "JSON file")?;
        let mut list = parse(&text, name_or_path)?;
        if list.len() != 1 {
            return Err(Error::InvalidArgument(format!(
                "{name_or_path}: holds {} {plural}; give a file with exactly one",
                list.len()
            )));
        }
        return Ok(list.remove(0));
    }
    lookup(name_or_path)
}

/// Where the energy of a print goes, J at the wall. The lines add up to
/// [`Breakdown::total_j`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Breakdown {
    /// Heating and melting the extruded filament (Eq 27 at the nozzle
    /// temperature): the part of the hot end's draw that goes into the plastic.
    pub melting_j: f64,
    /// Heaters at full power below their set-points (initial heat-up and any
    /// later raise).
    pub heat_up_j: f64,
    /// The bed holding its set-point (its loss to ambient).
    pub bed_j: f64,
    /// The hot end holding its set-point (its loss to ambient).
    pub hot_end_j: f64,
    /// Stepper motors: holding current while enabled, plus the extra while
    /// moving.
    pub motion_j: f64,
    /// Electronics and fans, all the time the printer is on.
    pub idle_j: f64,
}

impl Breakdown {
    /// All heater lines except melting: heat-up + bed + hot end, J.
    pub fn heaters_j(&self) -> f64 {
        self.heat_up_j + self.bed_j + self.hot_end_j
    }

    /// Everything, J.
    pub fn total_j(&self) -> f64 {
        self.melting_j + self.heaters_j() + self.motion_j + self.idle_j
    }

    /// Line by line `self - earlier` (for per-layer figures from snapshots).
    pub fn since(&self, earlier: &Breakdown) -> Breakdown {
        Breakdown {
            melting_j: self.melting_j - earlier.melting_j,
            heat_up_j: self.heat_up_j - earlier.heat_up_j,
            bed_j: self.bed_j - earlier.bed_j,
            hot_end_j: self.hot_end_j - earlier.hot_end_j,
            motion_j: self.motion_j - earlier.motion_j,
            idle_j: self.idle_j - earlier.idle_j,
        }
    }

    /// The breakdown in kJ as the CLI prints it, with the heaters' and the
    /// total's sums.
    pub fn to_kj(&self) -> BreakdownKj {
        BreakdownKj {
            melting: self.melting_j / 1e3,
            heat_up: self.heat_up_j / 1e3,
            bed: self.bed_j / 1e3,
            hot_end: self.hot_end_j / 1e3,
            heaters: self.heaters_j() / 1e3,
            motion: self.motion_j / 1e3,
            idle: self.idle_j / 1e3,
            total: self.total_j() / 1e3,
        }
    }

    /// [`Breakdown::to_kj`] as JSON: `melting`, `heat_up`, `bed`, `hot_end`,
    /// `heaters`, `motion`, `idle`, `total`.
    pub fn to_kj_json(&self) -> serde_json::Value {
        serde_json::to_value(self.to_kj()).unwrap_or_default()
    }

    /// Serialize `b` as its [`BreakdownKj`] (for `#[serde(serialize_with)]`
    /// on result fields named `energy_kj`).
    pub fn serialize_kj<S: serde::Serializer>(
        b: &Breakdown,
        s: S,
    ) -> std::result::Result<S::Ok, S::Error> {
        b.to_kj().serialize(s)
    }
}

/// A [`Breakdown`] in kJ (every line, plus `heaters` = heat-up + bed + hot
/// end and `total`), the unit the CLI prints energies in.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct BreakdownKj {
    /// Melting the extruded filament, kJ.
    pub melting: f64,
    /// Heaters below their set-points, kJ.
    pub heat_up: f64,
    /// The bed holding its set-point, kJ.
    pub bed: f64,
    /// The hot end holding its set-point, kJ.
    pub hot_end: f64,
    /// heat_up + bed + hot_end, kJ.
    pub heaters: f64,
    /// Stepper motors, kJ.
    pub motion: f64,
    /// Electronics and fans, kJ.
    pub idle: f64,
    /// Everything, kJ.
    pub total: f64,
}

/// Joules in a kilowatt-hour.
pub const J_PER_KWH: f64 = 3.6e6;
