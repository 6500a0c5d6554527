//! Print settings from a slicer's configuration file: PrusaSlicer's `key =
//! value` INI (a full export of File > Export > Export Config, a config
//! bundle's sections, or a few lines as `prusa-slicer --load` takes them),
//! with SuperSlicer's (the same keys) and OrcaSlicer's names of the same
//! settings.
//!
//! What it does, in order ([`SlicerConfig::apply`]):
//!
//! 1. Every print setting the model reads takes the file's value or, when the
//!    file does not set it, PrusaSlicer 2.5's built-in default
//!    ([`PRUSA_DEFAULTS_INI`]: `layer_height = 0.3`, `perimeters = 3`,
//!    `fill_pattern = stars`, ...), as `prusa-slicer --load` does. The
//!    filament's temperatures (`temperature`, `bed_temperature`) come from
//!    the file only when it sets them, else from the material: PrusaSlicer's
//!    defaults for them (200 C, an unheated bed) describe no filament.
//! 2. Values as PrusaSlicer writes them: a percentage where PrusaSlicer takes
//!    one (`external_perimeter_speed = 50%` of `perimeter_speed`,
//!    `solid_infill_speed` of `infill_speed`, `top_solid_infill_speed` of
//!    `solid_infill_speed`, `small_perimeter_speed` of `perimeter_speed`,
//!    `first_layer_speed` of each feature's speed, `infill_anchor` of the
//!    infill width, extrusion widths of the layer height, `fill_density`),
//!    `0` for an automatic width (1.125 x `nozzle_diameter`, PrusaSlicer's
//!    `Flow::auto_extrusion_width`), a comma list per extruder (the first
//!    extruder's value), `nil` for unset.
//! 3. The notes it returns: a key it maps only approximately (a fill
//!    pattern the model does not draw, widths that differ by feature), and
//!    the keys it does not read whose value differs from PrusaSlicer's
//!    default (those at their default change nothing the model would see).
//!
//! Errors name the file and the line: a line that is neither `key = value`,
//! a comment (`#`, `;`) nor a section header (`[print:name]`); a value the
//! model reads that is not a number (or not a known word); a key that is not
//! a PrusaSlicer, SuperSlicer or OrcaSlicer setting and is one or two edits
//! from one the model reads (`layer_heigth`: a typo would silently print
//! with the default). Other unknown keys (another slicer's) are noted.
//!
//! The table of the keys read and ignored is in `docs/algorithms.md`.

use super::model::PrintSettings;
use super::start::HeatOrder;
use crate::error::{Error, Location, Result};
use crate::slice::infill::Pattern;
use crate::slice::support::SupportSettings;
use std::collections::HashMap;
use std::path::Path;

/// PrusaSlicer 2.5.0's built-in defaults, every print, filament and printer
/// key (`prusa-slicer --save` with nothing loaded): the key set a
/// PrusaSlicer file may use, and the value of each key a file leaves out.
pub const PRUSA_DEFAULTS_INI: &str = include_str!("../../data/prusaslicer/defaults-2.5.ini");

/// Largest configuration file read, bytes (a full export is ~15 kB).
pub const MAX_CONFIG_BYTES: u64 = 16 << 20;

/// OrcaSlicer's (and Bambu Studio's) names of settings the model reads, and
/// PrusaSlicer's name of each.
const ORCA_NAMES: [(&str, &str); 30] = [
    ("wall_loops", "perimeters"),
    ("sparse_infill_density", "fill_density"),
    ("sparse_infill_pattern", "fill_pattern"),
    ("line_width", "extrusion_width"),
    (
        "outer_wall_line_width",
        "external_perimeter_extrusion_width",
    ),
    ("inner_wall_line_width", "perimeter_extrusion_width"),
    ("sparse_infill_line_width", "infill_extrusion_width"),
    (
        "internal_solid_infill_line_width",
        "solid_infill_extrusion_width",
    ),
    ("outer_wall_speed", "external_perimeter_speed"),
    ("inner_wall_speed", "perimeter_speed"),
    ("small_perimeter_speed", "small_perimeter_speed"),
    ("sparse_infill_speed", "infill_speed"),
    ("internal_solid_infill_speed", "solid_infill_speed"),
    ("top_surface_speed", "top_solid_infill_speed"),
    ("support_speed", "support_material_speed"),
    ("initial_layer_speed", "first_layer_speed"),
    ("top_shell_layers", "top_solid_layers"),
    ("bottom_shell_layers", "bottom_solid_layers"),
    ("top_shell_thickness", "top_solid_min_thickness"),
    ("bottom_shell_thickness", "bottom_solid_min_thickness"),
    ("skirt_loops", "skirts"),
    ("nozzle_temperature", "temperature"),
    ("hot_plate_temp", "bed_temperature"),
    ("retraction_length", "retract_length"),
    ("retraction_speed", "retract_speed"),
    ("retraction_minimum_travel", "retract_before_travel"),
    ("z_hop", "retract_lift"),
    ("slow_down_layer_time", "slowdown_below_layer_time"),
    ("slow_down_min_speed", "min_print_speed"),
    ("enable_support", "support_material"),
];

/// The PrusaSlicer keys the model reads (after OrcaSlicer's names are
/// translated).
pub const READ_KEYS: [&str; 43] = [
    "layer_height",
    "perimeters",
    "fill_density",
    "fill_pattern",
    "fill_angle",
    "nozzle_diameter",
    "extrusion_width",
    "perimeter_extrusion_width",
    "external_perimeter_extrusion_width",
    "infill_extrusion_width",
    "solid_infill_extrusion_width",
    "temperature",
    "bed_temperature",
    "filament_diameter",
    "perimeter_speed",
    "external_perimeter_speed",
    "small_perimeter_speed",
    "infill_speed",
    "solid_infill_speed",
    "top_solid_infill_speed",
    "support_material_speed",
    "first_layer_speed",
    "travel_speed",
    "top_solid_layers",
    "bottom_solid_layers",
    "top_solid_min_thickness",
    "bottom_solid_min_thickness",
    "solid_infill_below_area",
    "infill_anchor",
    "infill_anchor_max",
    "skirts",
    "skirt_distance",
    "skirt_height",
    "retract_length",
    "retract_speed",
    "retract_before_travel",
    "retract_lift",
    "cooling",
    "slowdown_below_layer_time",
    "min_print_speed",
    "support_material",
    "support_material_threshold",
    "start_gcode",
];

/// One `key = value` line.
#[derive(Debug, Clone)]
struct Entry {
    value: String,
    line: usize,
}

/// A parsed configuration file: its keys (PrusaSlicer's names; OrcaSlicer's
/// translated), the last value of each, and the file's name for errors.
#[derive(Debug, Clone)]
pub struct SlicerConfig {
    source: String,
    entries: HashMap<String, Entry>,
    /// Keys that are no setting of PrusaSlicer 2.5 nor an OrcaSlicer name
    /// the model reads, with their line.
    unknown: Vec<(String, usize)>,
}

/// Levenshtein distance, for the typo check (keys are short).
fn edits(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// PrusaSlicer's defaults, parsed on first use.
fn defaults() -> &'static HashMap<String, Entry> {
    static DEFAULTS: std::sync::OnceLock<HashMap<String, Entry>> = std::sync::OnceLock::new();
    DEFAULTS.get_or_init(|| {
        key_values(PRUSA_DEFAULTS_INI)
            .map(|(k, v, line)| {
                (
                    k.to_string(),
                    Entry {
                        value: v.to_string(),
                        line,
                    },
                )
            })
            .collect()
    })
}

/// The `key = value` lines of `text` (comments, blank lines and section
/// headers skipped), each with its 1-based line; `Err(line)` for the first
/// line that is none of these.
fn key_values(text: &str) -> impl Iterator<Item = (&str, &str, usize)> {
    text.lines().enumerate().filter_map(|(i, l)| {
        let l = l.trim();
        let (k, v) = l.split_once('=')?;
        if l.starts_with(['#', ';', '[']) {
            return None;
        }
        Some((k.trim(), v.trim(), i + 1))
    })
}

impl SlicerConfig {
    /// Read a configuration file (at most [`MAX_CONFIG_BYTES`], UTF-8).
    ///
    /// # Errors
    /// [`Error::Io`] for a missing or unreadable file; [`Error::Parse`] as
    /// [`SlicerConfig::parse`].
    pub fn read(path: &Path) -> Result<Self> {
        let text = crate::file::read_text(path, MAX_CONFIG_BYTES, "slicer configuration file")?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parse the text of a configuration file; `source` names it in errors.
    ///
    /// # Errors
    /// [`Error::Parse`] naming the line: not `key = value`, a comment or a
    /// section header; an empty key; a key one or two edits from a key the
    /// model reads ("did you mean").
    pub fn parse(text: &str, source: &str) -> Result<Self> {
        let known = defaults();
        let mut entries = HashMap::new();
        let mut unknown = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let l = raw.trim().trim_start_matches('\u{feff}');
            if l.is_empty() || l.starts_with(['#', ';']) || (l.starts_with('[') && l.ends_with(']'))
            {
                continue;
            }
            let Some((k, v)) = l.split_once('=') else {
                return Err(Error::parse(
                    source,
                    Location::Line(line),
                    format!("`{l}` is not a `key = value` line"),
                ));
            };
            let k = k.trim();
            if k.is_empty() || k.contains(char::is_whitespace) {
                return Err(Error::parse(
                    source,
                    Location::Line(line),
                    format!("`{k}` is not a setting name"),
                ));
            }
            let key = ORCA_NAMES
                .iter()
                .find(|(orca, _)| *orca == k)
                .map(|&(_, prusa)| prusa)
                .unwrap_or(k);
            if !known.contains_key(key) {
                if let Some(near) = READ_KEYS.iter().find(|r| edits(r, key) <= 2) {
                    return Err(Error::parse(
                        source,
                        Location::Line(line),
                        format!("unknown setting `{key}`: did you mean `{near}`?"),
                    ));
                }
                unknown.push((key.to_string(), line));
                continue;
            }
            entries.insert(
                key.to_string(),
                Entry {
                    value: v.trim().to_string(),
                    line,
                },
            );
        }
        Ok(SlicerConfig {
            source: source.to_string(),
            entries,
            unknown,
        })
    }

    /// The file's value of PrusaSlicer key `key`, if it sets it.
    pub fn get(&self, key: &str) -> Option<&str> {
        self.entries.get(key).map(|e| e.value.as_str())
    }

    /// Set the print settings the file gives (or PrusaSlicer's defaults give,
    /// see the module doc) in `s`; returns the notes (approximations,
    /// ignored keys that differ from the default, unknown keys), each naming
    /// the file.
    ///
    /// # Errors
    /// [`Error::Parse`] naming the file, line and key for a value that is not
    /// what the key takes. The settings themselves are checked by the caller
    /// ([`PrintSettings::validate`]).
    pub fn apply(&self, s: &mut PrintSettings) -> Result<Vec<String>> {
        let defaults = defaults();
        let v = View {
            cfg: self,
            defaults,
        };
        let mut notes = Vec::new();
        let layer = v.mm("layer_height")?;
        s.layer_height_mm = layer;
        s.infill.perimeters = v.count("perimeters")?;
        s.infill.density = v.percent_of("fill_density", 100.0)? / 100.0;
        let (pattern, exact) = match v.word("fill_pattern")? {
            "rectilinear" | "alignedrectilinear" | "line" | "monotonic" => (Pattern::Lines, true),
            "grid" => (Pattern::Grid, true),
            "triangles" => (Pattern::Triangles, true),
            "stars" => (Pattern::Trihexagon, true),
            "cubic" | "adaptivecubic" | "supportcubic" => (Pattern::Triangles, false),
            _ => (Pattern::Lines, false),
        };
        if !exact {
            let (val, line) = v.raw("fill_pattern");
            notes.push(format!(
                "{}:{line}: fill_pattern = {val} is not drawn by the model: {} of the same density stand in",
                self.source,
                pattern.name()
            ));
        }
        s.infill.pattern = pattern;
        s.shells.solid_angle_deg = v.number("fill_angle")?;
        s.infill.angle_deg = s.shells.solid_angle_deg;
        // Widths: absolute, % of the layer height, or 0 for automatic.
        let nozzle = v.mm("nozzle_diameter")?;
        let width = |key: &str| -> Result<f64> {
            let w = v.percent_of(key, layer)?;
            Ok(if w > 0.0 { w } else { 0.0 })
        };
        let general = width("extrusion_width")?;
        let resolve = |w: f64| {
            if w > 0.0 {
                w
            } else if general > 0.0 {
                general
            } else {
                1.125 * nozzle
            }
        };
        let perimeter = resolve(width("perimeter_extrusion_width")?);
        s.infill.line_width = perimeter;
        let others = [
            (
                "external_perimeter_extrusion_width",
                resolve(width("external_perimeter_extrusion_width")?),
            ),
            (
                "infill_extrusion_width",
                resolve(width("infill_extrusion_width")?),
            ),
            (
                "solid_infill_extrusion_width",
                resolve(width("solid_infill_extrusion_width")?),
            ),
        ];
        for (k, w) in others {
            if (w - perimeter).abs() > 1e-9 {
                notes.push(format!(
                    "{}: {k} gives {w:.3} mm, the perimeters {perimeter:.3} mm: the model prints every feature {perimeter:.3} mm wide",
                    self.source
                ));
            }
        }
        if let Some(t) = v.file_number("temperature")? {
            if t > 0.0 {
                s.nozzle_temp_k = t + 273.15;
            }
        }
        if let Some(t) = v.file_number("bed_temperature")? {
            if t > 0.0 {
                s.bed_temp_k = Some(t + 273.15);
            } else {
                let (_, line) = v.raw("bed_temperature");
                notes.push(format!(
                    "{}:{line}: bed_temperature = 0 (an unheated bed) is not modelled: the material's bed temperature stands in",
                    self.source
                ));
            }
        }
        s.filament_diameter_mm = v.mm("filament_diameter")?;
        // Speeds, with PrusaSlicer's percentages of one another.
        let sp = &mut s.speeds;
        sp.perimeter_mm_s = v.number("perimeter_speed")?;
        sp.external_perimeter_mm_s =
            v.percent_or_auto("external_perimeter_speed", sp.perimeter_mm_s)?;
        sp.small_perimeter_mm_s = v.percent_or_auto("small_perimeter_speed", sp.perimeter_mm_s)?;
        sp.infill_mm_s = v.number("infill_speed")?;
        sp.solid_infill_mm_s = v.percent_or_auto("solid_infill_speed", sp.infill_mm_s)?;
        sp.top_solid_infill_mm_s =
            v.percent_or_auto("top_solid_infill_speed", sp.solid_infill_mm_s)?;
        sp.support_mm_s = v.number("support_material_speed")?;
        let (first, _) = v.raw("first_layer_speed");
        if first.ends_with('%') {
            // Scales each feature's speed; the model has one first-layer
            // speed: the perimeters' scaled.
            let f = v.percent_of("first_layer_speed", 1.0)?;
            sp.first_layer_mm_s = f * sp.perimeter_mm_s;
            notes.push(format!(
                "{}: first_layer_speed = {first} scales each feature; the model prints the first layer at {:.1} mm/s ({first} of perimeter_speed)",
                self.source, sp.first_layer_mm_s
            ));
        } else {
            sp.first_layer_mm_s = v.number("first_layer_speed")?;
        }
        s.travel_speed_mm_s = v.number("travel_speed")?;
        s.shells.top_layers = v.count("top_solid_layers")?;
        s.shells.bottom_layers = v.count("bottom_solid_layers")?;
        s.shells.top_min_thickness_mm = v.number("top_solid_min_thickness")?;
        s.shells.bottom_min_thickness_mm = v.number("bottom_solid_min_thickness")?;
        s.shells.solid_below_area_mm2 = v.number("solid_infill_below_area")?;
        let infill_width = resolve(width("infill_extrusion_width")?);
        s.anchors.length_mm = v.percent_of("infill_anchor", infill_width)?;
        s.anchors.max_mm = v.percent_of("infill_anchor_max", infill_width)?;
        s.skirt.loops = v.count("skirts")?;
        s.skirt.distance_mm = v.number("skirt_distance")?;
        s.skirt.layers = v.count("skirt_height")?;
        s.retraction.length_mm = v.number("retract_length")?;
        s.retraction.speed_mm_s = v.number("retract_speed")?;
        s.retraction.min_travel_mm = v.number("retract_before_travel")?;
        s.retraction.lift_mm = v.number("retract_lift")?;
        s.cooling.slowdown_below_s = if v.flag("cooling")? {
            v.number("slowdown_below_layer_time")?
        } else {
            0.0
        };
        s.cooling.min_speed_mm_s = v.number("min_print_speed")?;
        if v.flag("support_material")? {
            // PrusaSlicer's threshold is the steepest unsupported slope from
            // the horizontal (0: automatic, which the model takes as 45);
            // the model's, the overhang from the vertical.
            let t = v.number("support_material_threshold")?;
            let from_horizontal = if t > 0.0 { t } else { 45.0 };
            s.supports = Some(SupportSettings {
                threshold_deg: 90.0 - from_horizontal,
                bed_z: None,
            });
        } else {
            s.supports = None;
        }
        // The order the heaters come up in: PrusaSlicer's commands around
        // the start G-code (the whole value: G-code has commas).
        let start = match self.entries.get("start_gcode") {
            Some(e) => e.value.as_str(),
            None => defaults.get("start_gcode").map_or("", |e| e.value.as_str()),
        };
        s.heat_order = HeatOrder::of_start_gcode(start);
        // What the model does not read and the file changes.
        let mut ignored: Vec<(&str, usize)> = self
            .entries
            .iter()
            .filter(|(k, e)| {
                !READ_KEYS.contains(&k.as_str())
                    && defaults.get(k.as_str()).is_some_and(|d| d.value != e.value)
            })
            .map(|(k, e)| (k.as_str(), e.line))
            .collect();
        ignored.sort_by_key(|&(_, l)| l);
        if !ignored.is_empty() {
            let names: Vec<String> = ignored
                .iter()
                .map(|(k, l)| format!("{k} (line {l})"))
                .collect();
            notes.push(format!(
                "{}: {} setting(s) differ from PrusaSlicer's default and are not modelled: {}",
                self.source,
                names.len(),
                names.join(", ")
            ));
        }
        if !self.unknown.is_empty() {
            let names: Vec<String> = self
                .unknown
                .iter()
                .map(|(k, l)| format!("{k} (line {l})"))
                .collect();
            notes.push(format!(
                "{}: {} key(s) are no PrusaSlicer 2.5 setting and were ignored: {}",
                self.source,
                names.len(),
                names.join(", ")
            ));
        }
        Ok(notes)
    }
}

/// The file's values over PrusaSlicer's defaults, parsed as each key takes.
struct View<'a> {
    cfg: &'a SlicerConfig,
    defaults: &'a HashMap<String, Entry>,
}

impl View<'_> {
    /// The value (the first of a comma list; `nil` as absent) and its line
    /// (0 for a default).
    fn raw(&self, key: &str) -> (&str, usize) {
        fn first(e: &Entry) -> &str {
            e.value.split(',').next().unwrap_or("").trim()
        }
        match self.cfg.entries.get(key) {
            Some(e) if first(e) != "nil" => (first(e), e.line),
            _ => (self.defaults.get(key).map(first).unwrap_or(""), 0),
        }
    }

    fn bad(&self, key: &str, line: usize, what: &str) -> Error {
        let (v, _) = self.raw(key);
        if line == 0 {
            // A default that does not parse is the defaults file's bug.
            return Error::Internal(format!("PrusaSlicer default {key} = {v} is not {what}"));
        }
        Error::parse(
            &self.cfg.source,
            Location::Line(line),
            format!("{key} = {v}: expected {what}"),
        )
    }

    fn number(&self, key: &str) -> Result<f64> {
        let (v, line) = self.raw(key);
        v.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| self.bad(key, line, "a number"))
    }

    /// A length in mm, positive.
    fn mm(&self, key: &str) -> Result<f64> {
        let x = self.number(key)?;
        if x > 0.0 {
            Ok(x)
        } else {
            let (_, line) = self.raw(key);
            Err(self.bad(key, line, "a positive length in mm"))
        }
    }

    fn count(&self, key: &str) -> Result<usize> {
        let (v, line) = self.raw(key);
        v.parse::<usize>()
            .map_err(|_| self.bad(key, line, "a whole number >= 0"))
    }

    fn flag(&self, key: &str) -> Result<bool> {
        match self.raw(key) {
            ("1", _) | ("true", _) => Ok(true),
            ("0", _) | ("false", _) => Ok(false),
            (_, line) => Err(self.bad(key, line, "0 or 1")),
        }
    }

    fn word(&self, key: &str) -> Result<&str> {
        let (v, line) = self.raw(key);
        if v.is_empty() || !v.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(self.bad(key, line, "a name"));
        }
        Ok(v)
    }

    /// A number, or a percentage of `base`.
    fn percent_of(&self, key: &str, base: f64) -> Result<f64> {
        let (v, line) = self.raw(key);
        let (num, pct) = match v.strip_suffix('%') {
            Some(n) => (n.trim(), true),
            None => (v, false),
        };
        let x = num
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| self.bad(key, line, "a number or a percentage"))?;
        Ok(if pct { x / 100.0 * base } else { x })
    }

    /// A speed, a percentage of `base`, or 0 for automatic (`base`).
    fn percent_or_auto(&self, key: &str, base: f64) -> Result<f64> {
        let x = self.percent_of(key, base)?;
        Ok(if x == 0.0 { base } else { x })
    }

    /// The file's number for `key`, `None` when the file does not set it.
    fn file_number(&self, key: &str) -> Result<Option<f64>> {
        if self
            .cfg
            .entries
            .get(key)
            .is_none_or(|e| e.value.starts_with("nil"))
        {
            return Ok(None);
        }
        self.number(key).map(Some)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distance() {
        assert_eq!(edits("layer_height", "layer_heigth"), 2);
        assert_eq!(edits("skirts", "skirt"), 1);
        assert_eq!(edits("abc", "abc"), 0);
    }

    #[test]
    fn every_key_read_is_a_prusaslicer_key_with_a_default() {
        let d = defaults();
        for k in READ_KEYS {
            assert!(d.contains_key(k), "{k}");
        }
        for (_, p) in ORCA_NAMES {
            assert!(d.contains_key(p), "{p}");
        }
    }
}
