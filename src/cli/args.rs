//! The option groups several subcommands share (flattened with clap), the
//! parsers of their values, and the mapping from a library error about a
//! setting to the flag that sets it.
//!
//! The library names its own settings in its errors ("layer height must be a
//! positive finite number, got 0 mm"); [`flagged`] appends the flag a user
//! types for it ("... (--layer-height)"), so the library never has to know
//! about the command line.

use clap::ValueEnum;
use morphwatt::energy::material::{self, Material};
use morphwatt::energy::model::PrintSettings;
use morphwatt::energy::printer::{self, Printer};
use morphwatt::grasp::kinematics::LimitPolicy;
use morphwatt::grasp::rig::Rig;
use morphwatt::grasp::space::MAX_STEPS;
use morphwatt::mesh::Format;
use morphwatt::slice::infill::{InfillSettings, Pattern};
use morphwatt::slice::support::SupportSettings;
use morphwatt::{Error, Result};
use std::path::Path;

// Every print setting of the energy model (Eq 27-28 and the printer power
// model), as `energy` and `demo` take them. No `///` here: a doc comment on a
// flattened group would replace the subcommand's own description.
#[derive(clap::Args, Clone, Debug)]
pub struct PrintArgs {
    /// Material: tpu, pla, petg, abs, or a JSON file with one material.
    #[arg(long, default_value = "tpu")]
    pub material: String,
    /// Printer profile: mk3s, cr10, corexy, or a JSON file with one printer.
    #[arg(long, default_value = "mk3s")]
    pub printer: String,
    /// Layer thickness d (mm).
    #[arg(long, default_value_t = 0.2)]
    pub layer_height: f64,
    /// Printing velocity V_F (mm/s).
    #[arg(long, default_value_t = 50.0)]
    pub speed: f64,
    /// Travel speed (mm/s).
    #[arg(long, default_value_t = 150.0)]
    pub travel_speed: f64,
    /// Nozzle temperature T_n: kelvin (493.15) or Celsius with a C (220C);
    /// default the material's.
    #[arg(long, value_parser = parse_temperature)]
    pub nozzle_temp: Option<f64>,
    /// Bed temperature, kelvin or Celsius with a C; default the material's.
    #[arg(long, value_parser = parse_temperature)]
    pub bed_temp: Option<f64>,
    /// Temperature gradient: nozzle set-point change per mm of height (K/mm).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub temp_gradient: f64,
    /// Room temperature, kelvin or Celsius with a C.
    #[arg(long, value_parser = parse_temperature, default_value = "22C")]
    pub ambient: f64,
    /// Filament diameter (mm).
    #[arg(long, default_value_t = 1.75)]
    pub filament_diameter: f64,
    /// Infill pattern.
    #[arg(long, value_enum, ignore_case = true, default_value = "triangles")]
    pub infill: InfillArg,
    /// Infill density in percent (0 < P <= 100).
    #[arg(long, default_value_t = 20.0)]
    pub density: f64,
    /// Extrusion line width (mm).
    #[arg(long, default_value_t = 0.4)]
    pub line_width: f64,
    /// Perimeter shells.
    #[arg(long, default_value_t = 2)]
    pub perimeters: usize,
    /// Print support columns under overhangs steeper than --support-angle
    /// (energy's default is none; the demo's has them).
    #[arg(long)]
    pub supports: bool,
    /// No support columns (turns off the demo's default supports).
    #[arg(long, conflicts_with = "supports")]
    pub no_supports: bool,
    /// Overhang threshold for supports (degrees from vertical).
    #[arg(long, default_value_t = 45.0)]
    pub support_angle: f64,
    /// Electricity price per kWh, for the cost line.
    #[arg(long, default_value_t = 0.30)]
    pub price: f64,
    /// Shortest layer time (s): faster layers are slowed to it; 0 turns it off.
    #[arg(long, default_value_t = 5.0)]
    pub min_layer_time: f64,
}

/// How the library's print-settings errors name each setting, and its flag.
pub const PRINT_FLAGS: &[(&str, &str)] = &[
    ("layer height", "--layer-height"),
    ("speed", "--speed"),
    ("travel speed", "--travel-speed"),
    ("nozzle temperature", "--nozzle-temp"),
    ("bed temperature", "--bed-temp"),
    ("temperature gradient", "--temp-gradient"),
    ("ambient temperature", "--ambient"),
    ("filament diameter", "--filament-diameter"),
    ("line_width", "--line-width"),
    ("perimeters", "--perimeters"),
    ("support threshold_deg", "--support-angle"),
    ("price per kWh", "--price"),
    ("shortest layer time", "--min-layer-time"),
];

impl PrintArgs {
    /// The material of `--material` (a built-in name or a JSON file).
    pub fn material(&self) -> Result<Material> {
        material::resolve(&self.material)
    }

    /// The printer of `--printer` (a built-in name or a JSON file).
    pub fn printer(&self) -> Result<Printer> {
        printer::resolve(&self.printer)
    }

    /// The print settings for `material`, checked by the library's
    /// validators (an error names the flag). `supports_by_default`: whether
    /// this command prints supports when neither `--supports` nor
    /// `--no-supports` is given.
    pub fn settings(
        &self,
        material: &Material,
        supports_by_default: bool,
    ) -> Result<PrintSettings> {
        if !(self.density > 0.0 && self.density <= 100.0) {
            return Err(Error::InvalidArgument(format!(
                "--density {} must be in (0, 100] percent",
                self.density
            )));
        }
        let mut s = PrintSettings::for_material(material);
        s.layer_height_mm = self.layer_height;
        s.speed_mm_s = self.speed;
        s.travel_speed_mm_s = self.travel_speed;
        if let Some(t) = self.nozzle_temp {
            s.nozzle_temp_k = t;
        }
        s.bed_temp_k = self.bed_temp;
        s.temp_gradient_k_mm = self.temp_gradient;
        s.ambient_k = self.ambient;
        s.filament_diameter_mm = self.filament_diameter;
        s.infill = InfillSettings {
            pattern: self.infill.pattern(),
            density: self.density / 100.0,
            angle_deg: 0.0,
            line_width: self.line_width,
            perimeters: self.perimeters,
        };
        let supports = self.supports || (supports_by_default && !self.no_supports);
        s.supports = supports.then_some(SupportSettings {
            threshold_deg: self.support_angle,
            bed_z: None,
        });
        s.price_per_kwh = self.price;
        s.min_layer_time_s = self.min_layer_time;
        print_flagged(s.validate(material))?;
        print_flagged(s.infill.validate())?;
        if let Some(sup) = &s.supports {
            print_flagged(sup.validate())?;
        }
        Ok(s)
    }
}

/// `r` with a print-settings error naming its flag (see [`flagged`]).
pub fn print_flagged<T>(r: Result<T>) -> Result<T> {
    r.map_err(|e| flagged(e, PRINT_FLAGS))
}

/// The infill patterns of `slice --infill` and `energy --infill`.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum InfillArg {
    Lines,
    Grid,
    Triangles,
    Trihexagon,
}

impl InfillArg {
    /// The library's pattern.
    pub fn pattern(self) -> Pattern {
        match self {
            InfillArg::Lines => Pattern::Lines,
            InfillArg::Grid => Pattern::Grid,
            InfillArg::Triangles => Pattern::Triangles,
            InfillArg::Trihexagon => Pattern::Trihexagon,
        }
    }
}

// The joint target of a hand pose and the sequence from the open hand to it,
// as `pose` and `scad` take them. No `///`: see `PrintArgs`.
#[derive(clap::Args, Clone, Debug)]
pub struct PoseTarget {
    /// Named preset (open, claw, capisce, power, pinch, tripod, ...).
    #[arg(long, conflicts_with = "angles")]
    pub preset: Option<String>,
    /// Joint angles a,b,... in rig order (radians; degrees with --degrees).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub angles: Option<Vec<f64>>,
    /// --angles are in degrees.
    #[arg(long, requires = "angles")]
    pub degrees: bool,
    /// Time along the sequence from open (0) to the pose (1; the default).
    #[arg(long)]
    pub t: Option<f64>,
    /// The sequence open -> pose in STEPS steps (STEPS + 1 poses): `pose`
    /// writes every one (OUT gets a _000, _001, ... suffix); `scad --hull`
    /// sweeps the hull over it (default 4).
    #[arg(long)]
    pub steps: Option<usize>,
    /// Refuse angles outside the joint limits instead of clamping them.
    #[arg(long)]
    pub strict: bool,
    /// ARAP iterations (most; stops early at relative change 1e-4).
    #[arg(long, default_value_t = 10)]
    pub iterations: u32,
}

impl PoseTarget {
    /// The joint target of `--preset` or `--angles` (radians; degrees with
    /// `--degrees`), checked once against the rig's limits so a bad angle
    /// fails before any work: `--strict` refuses it, otherwise it is clamped
    /// with a warning per joint. Returns the target and the policy to pose
    /// with.
    pub fn joints(&self, rig: &Rig) -> Result<(Vec<f64>, LimitPolicy)> {
        let target = match (&self.preset, &self.angles) {
            (Some(p), _) => rig.preset(p)?,
            (None, Some(q)) if self.degrees => q.iter().map(|v| v.to_radians()).collect(),
            (None, Some(q)) => q.clone(),
            (None, None) => {
                return Err(Error::InvalidArgument(
                    "--rig needs --preset NAME or --angles a,b,...".into(),
                ))
            }
        };
        let policy = if self.strict {
            LimitPolicy::Error
        } else {
            LimitPolicy::Clamp
        };
        let (_, clamped) = rig.check_angles(&target, policy)?;
        let names = rig.joint_names();
        for &j in &clamped {
            crate::output::warn(&format!(
                "joint {} ({}) clamped to its limits {:?}",
                j,
                names[j],
                rig.limits()[j]
            ));
        }
        Ok((target, policy))
    }

    /// `--t`, 1 when not given, in [0, 1].
    pub fn t(&self) -> Result<f64> {
        let t = self.t.unwrap_or(1.0);
        if !(0.0..=1.0).contains(&t) {
            return Err(Error::InvalidArgument(format!("--t {t} is outside [0, 1]")));
        }
        Ok(t)
    }

    /// `--steps` (or `default`), 1 to [`MAX_STEPS`].
    pub fn steps_or(&self, default: Option<usize>) -> Result<Option<usize>> {
        match self.steps.or(default) {
            Some(n) if n == 0 || n > MAX_STEPS => Err(Error::InvalidArgument(format!(
                "--steps {n}: a sequence needs 1 to {MAX_STEPS} steps"
            ))),
            s => Ok(s),
        }
    }

    /// `--iterations`, at least 1.
    pub fn iterations(&self) -> Result<u32> {
        if self.iterations == 0 {
            return Err(Error::InvalidArgument(
                "--iterations must be at least 1".into(),
            ));
        }
        Ok(self.iterations)
    }
}

/// A temperature: kelvin (`488.15`, `488.15K`) or Celsius with a suffix
/// (`215C`).
pub fn parse_temperature(s: &str) -> std::result::Result<f64, String> {
    let t = s.trim();
    let (num, celsius) = match t.char_indices().last() {
        Some((i, 'C' | 'c')) => (&t[..i], true),
        Some((i, 'K' | 'k')) => (&t[..i], false),
        _ => (t, false),
    };
    let v: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a temperature (kelvin, or Celsius as 215C)"))?;
    if !v.is_finite() {
        return Err(format!("'{s}' is not a finite temperature"));
    }
    if !celsius && v < 150.0 {
        return Err(format!(
            "'{s}' would be {v} K, colder than anything a printer meets; \
             temperatures are kelvin unless marked: write {v}C for Celsius"
        ));
    }
    Ok(if celsius { material::celsius(v) } else { v })
}

/// The format to write `path` in: told by its extension, binary STL made
/// ASCII by `--ascii`.
pub fn out_format(path: &Path, ascii: bool) -> Option<Format> {
    match Format::from_extension(path) {
        Some(Format::Stl) if ascii => Some(Format::StlAscii),
        f => f,
    }
}

/// `e` with the flag of the setting it is about appended: of the settings in
/// `table` (the library's name for a setting, and its flag), the one the
/// message names first (as whole words), e.g. "layer height must be a
/// positive finite number, got 0 mm (--layer-height)". Other errors, and
/// messages that name none of them, are returned as they are.
pub fn flagged(e: Error, table: &[(&str, &str)]) -> Error {
    let add = |m: String| match first_named(&m, table) {
        Some(flag) => format!("{m} ({flag})"),
        None => m,
    };
    match e {
        Error::InvalidArgument(m) => Error::InvalidArgument(add(m)),
        Error::Singular(m) => Error::Singular(add(m)),
        other => other,
    }
}

/// The flag of the setting of `table` that `message` names first (the
/// longest name at the same place).
fn first_named<'a>(message: &str, table: &[(&str, &'a str)]) -> Option<&'a str> {
    let word = |c: Option<char>| c.is_some_and(|c| c.is_alphanumeric() || c == '_');
    table
        .iter()
        .filter_map(|&(name, flag)| {
            message.match_indices(name).find_map(|(i, _)| {
                let before = message[..i].chars().next_back();
                let after = message[i + name.len()..].chars().next();
                (!word(before) && !word(after)).then_some((i, std::cmp::Reverse(name.len()), flag))
            })
        })
        .min()
        .map(|(_, _, flag)| flag)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_setting_named_first_gets_its_flag() {
        let t = PRINT_FLAGS;
        let f = |m: &str| first_named(m, t);
        assert_eq!(f("travel speed must be positive"), Some("--travel-speed"));
        assert_eq!(f("speed must be positive"), Some("--speed"));
        assert_eq!(
            f("bed temperature 300 K is not above ambient temperature 301 K"),
            Some("--bed-temp")
        );
        // Whole words only: "speeds" and "line_widths" name no setting.
        assert_eq!(f("speeds vary; line_widths too"), None);
        assert_eq!(f("the mesh is open"), None);
    }

    #[test]
    fn flagged_keeps_the_message_and_the_variant() {
        let e = flagged(
            Error::InvalidArgument("perimeters 300 is more than the limit 100".into()),
            PRINT_FLAGS,
        );
        assert_eq!(
            e.to_string(),
            "invalid argument: perimeters 300 is more than the limit 100 (--perimeters)"
        );
        let e = flagged(Error::InvalidMesh("speed".into()), PRINT_FLAGS);
        assert!(matches!(e, Error::InvalidMesh(m) if m == "speed"));
    }

    #[test]
    fn temperatures_are_kelvin_unless_marked() {
        assert_eq!(parse_temperature("488.15"), Ok(488.15));
        assert_eq!(parse_temperature("488.15K"), Ok(488.15));
        assert!((parse_temperature("215C").unwrap() - 488.15).abs() < 1e-9);
        assert!(parse_temperature("25").unwrap_err().contains("25C"));
        assert_eq!(parse_temperature("215"), Ok(215.0));
        assert!(parse_temperature("hot").is_err());
        assert!(parse_temperature("infC").is_err());
    }
}
