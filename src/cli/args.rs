//! The option groups several subcommands share (flattened with clap), the
//! parsers of their values, and the mapping from a library error about a
//! setting to the flag that sets it.
//!
//! A library error about one setting is an [`Error::InvalidSetting`] that
//! carries the settings field's Rust name (`layer_height_mm`) beside its
//! message ("layer height must be a positive finite number, got 0 mm");
//! [`flagged`] looks that field up in the command's table and appends the
//! flag a user types for it ("... (--layer-height)"), so the library never
//! has to know about the command line and no message text is read.

use clap::ValueEnum;
use morphwatt::energy::material::{self, Material};
use morphwatt::energy::model::PrintSettings;
use morphwatt::energy::printer::{self, Printer};
use morphwatt::energy::slicer_config::SlicerConfig;
use morphwatt::energy::start::HeatOrder;
use morphwatt::grasp::kinematics::LimitPolicy;
use morphwatt::grasp::rig::Rig;
use morphwatt::grasp::space::MAX_STEPS;
use morphwatt::mesh::Format;
use morphwatt::slice::infill::Pattern;
use morphwatt::slice::support::SupportSettings;
use morphwatt::{Error, Result};
use std::path::Path;

/// `--heat-order`: the library's [`HeatOrder`].
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum HeatOrderArg {
    /// The bed heats and is waited for, then the hot end (M190, M104, M109).
    BedFirst,
    /// Both heat at once (M104, M140, M190, M109).
    Together,
    /// The hot end heats and is waited for, then the bed (M109, M190).
    HotEndFirst,
}

impl HeatOrderArg {
    /// The library's order.
    pub fn order(self) -> HeatOrder {
        match self {
            HeatOrderArg::BedFirst => HeatOrder::BedFirst,
            HeatOrderArg::Together => HeatOrder::Together,
            HeatOrderArg::HotEndFirst => HeatOrder::HotEndFirst,
        }
    }
}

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
    /// A PrusaSlicer (SuperSlicer, OrcaSlicer) configuration file: a full
    /// export or a few `key = value` lines. The settings it gives, and
    /// PrusaSlicer's defaults for those it leaves out, replace morphwatt's
    /// defaults; the options given here override it.
    #[arg(long, value_name = "FILE.ini")]
    pub config: Option<std::path::PathBuf>,
    /// Layer thickness d (mm) [default: 0.2].
    #[arg(long)]
    pub layer_height: Option<f64>,
    /// Travel speed (mm/s) [default: 130].
    #[arg(long)]
    pub travel_speed: Option<f64>,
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
    /// Filament diameter (mm) [default: 1.75].
    #[arg(long)]
    pub filament_diameter: Option<f64>,
    /// Infill pattern [default: triangles].
    #[arg(long, value_enum, ignore_case = true)]
    pub infill: Option<InfillArg>,
    /// Infill density in percent (0 < P <= 100) [default: 20].
    #[arg(long)]
    pub density: Option<f64>,
    /// Extrusion line width (mm) [default: 0.4].
    #[arg(long)]
    pub line_width: Option<f64>,
    /// Perimeter shells [default: 2].
    #[arg(long)]
    pub perimeters: Option<usize>,
    /// Print support columns under overhangs steeper than --support-angle
    /// (energy's default is none; the demo's has them).
    #[arg(long)]
    pub supports: bool,
    /// No support columns (turns off the demo's default supports).
    #[arg(long, conflicts_with = "supports")]
    pub no_supports: bool,
    /// Overhang threshold for supports (degrees from vertical) [default:
    /// 45].
    #[arg(long)]
    pub support_angle: Option<f64>,
    /// Electricity price per kWh, for the cost line.
    #[arg(long, default_value_t = 0.30)]
    pub price: f64,
    /// The order the heaters come up in before the first layer [default:
    /// bed-first, as PrusaSlicer and CuraEngine write it; with --config,
    /// what its start_gcode gives].
    #[arg(long, value_enum)]
    pub heat_order: Option<HeatOrderArg>,
    #[command(flatten)]
    pub features: crate::features::FeatureArgs,
}

/// A command's settings fields (as [`Error::InvalidSetting`] names them)
/// and the flag that sets each.
pub type Flags = &'static [(&'static str, &'static str)];

/// The fields of the print settings ([`PrintSettings`], its
/// [`InfillSettings`] and [`SupportSettings`]) and their flags.
pub const PRINT_FLAGS: Flags = &[
    ("layer_height_mm", "--layer-height"),
    ("travel_speed_mm_s", "--travel-speed"),
    ("nozzle_temp_k", "--nozzle-temp"),
    ("bed_temp_k", "--bed-temp"),
    ("temp_gradient_k_mm", "--temp-gradient"),
    ("ambient_k", "--ambient"),
    ("filament_diameter_mm", "--filament-diameter"),
    ("density", "--density"),
    ("line_width", "--line-width"),
    ("perimeters", "--perimeters"),
    ("threshold_deg", "--support-angle"),
    ("price_per_kwh", "--price"),
    ("perimeter_mm_s", "--perimeter-speed"),
    ("external_perimeter_mm_s", "--external-perimeter-speed"),
    ("small_perimeter_mm_s", "--small-perimeter-speed"),
    ("infill_mm_s", "--infill-speed"),
    ("solid_infill_mm_s", "--solid-infill-speed"),
    ("top_solid_infill_mm_s", "--top-solid-infill-speed"),
    ("support_mm_s", "--support-material-speed"),
    ("first_layer_mm_s", "--first-layer-speed"),
    ("skirt_mm_s", "--skirt-speed"),
    ("top_layers", "--top-solid-layers"),
    ("bottom_layers", "--bottom-solid-layers"),
    ("top_min_thickness_mm", "--top-solid-min-thickness"),
    ("bottom_min_thickness_mm", "--bottom-solid-min-thickness"),
    ("solid_below_area_mm2", "--solid-infill-below-area"),
    ("solid_angle_deg", "--fill-angle"),
    ("infill_anchor_mm", "--infill-anchor"),
    ("infill_anchor_max_mm", "--infill-anchor-max"),
    ("skirt_loops", "--skirts"),
    ("skirt_distance_mm", "--skirt-distance"),
    ("retract_length_mm", "--retract-length"),
    ("retract_speed_mm_s", "--retract-speed"),
    ("retract_min_travel_mm", "--retract-before-travel"),
    ("retract_lift_mm", "--retract-lift"),
    ("min_layer_time_s", "--min-layer-time"),
    ("min_print_speed_mm_s", "--min-print-speed"),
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
        if let Some(d) = self.density {
            if !(d > 0.0 && d <= 100.0) {
                return Err(Error::InvalidArgument(format!(
                    "--density {d} must be in (0, 100] percent"
                )));
            }
        }
        if let Some(v) = self.features.speed {
            // --speed sets nine fields; name the flag the user typed.
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::InvalidArgument(format!(
                    "speed must be a positive finite number, got {v} mm/s (--speed)"
                )));
            }
        }
        // morphwatt's defaults, then the configuration file's settings (and
        // PrusaSlicer's defaults for those it leaves out), then the flags.
        let mut s = PrintSettings::for_material(material);
        s.ambient_k = self.ambient;
        s.supports = supports_by_default.then_some(SupportSettings {
            threshold_deg: 45.0,
            bed_z: None,
        });
        if let Some(path) = &self.config {
            for note in SlicerConfig::read(path)?.apply(&mut s)? {
                crate::output::warn(&note);
            }
        }
        let set = |field: &mut f64, flag: Option<f64>| {
            if let Some(v) = flag {
                *field = v;
            }
        };
        set(&mut s.layer_height_mm, self.layer_height);
        set(&mut s.travel_speed_mm_s, self.travel_speed);
        set(&mut s.nozzle_temp_k, self.nozzle_temp);
        if self.bed_temp.is_some() {
            s.bed_temp_k = self.bed_temp;
        }
        s.temp_gradient_k_mm = self.temp_gradient;
        set(&mut s.filament_diameter_mm, self.filament_diameter);
        if let Some(p) = self.infill {
            s.infill.pattern = p.pattern();
        }
        set(&mut s.infill.density, self.density.map(|d| d / 100.0));
        set(&mut s.infill.line_width, self.line_width);
        if let Some(n) = self.perimeters {
            s.infill.perimeters = n;
        }
        if self.supports && s.supports.is_none() {
            s.supports = Some(SupportSettings {
                threshold_deg: 45.0,
                bed_z: None,
            });
        }
        if self.no_supports {
            s.supports = None;
        }
        if let (Some(sup), Some(a)) = (s.supports.as_mut(), self.support_angle) {
            sup.threshold_deg = a;
        }
        s.price_per_kwh = self.price;
        if let Some(h) = self.heat_order {
            s.heat_order = h.order();
        }
        self.features.apply(&mut s);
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

/// Longest side file (handles JSON, layer start times) a command reads:
/// 64 MiB, as the library's JSON inputs.
pub const MAX_SIDE_FILE_BYTES: u64 = 64 << 20;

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

/// `e` with the flag of the setting it is about appended, e.g. "layer
/// height must be a positive finite number, got 0 mm (--layer-height)": for
/// an [`Error::InvalidSetting`] whose field `table` lists (the first entry
/// for it). Other errors, and settings `table` does not list, are returned
/// as they are.
pub fn flagged(e: Error, table: &[(&str, &str)]) -> Error {
    match e {
        Error::InvalidSetting { setting, message } => {
            let message = match flag_of(setting, table) {
                Some(flag) => format!("{message} ({flag})"),
                None => message,
            };
            Error::InvalidSetting { setting, message }
        }
        other => other,
    }
}

/// The flag `table` gives the settings field `setting`.
fn flag_of<'a>(setting: &str, table: &[(&str, &'a str)]) -> Option<&'a str> {
    table
        .iter()
        .find(|&&(field, _)| field == setting)
        .map(|&(_, flag)| flag)
}

#[cfg(test)]
mod tests {
    use super::*;
    use morphwatt::slice::infill::InfillSettings;

    use clap::CommandFactory;

    /// The flags (`--name`) the subcommand `sub` of the real command line
    /// accepts, from clap's own description of it.
    pub fn longs(sub: &str) -> Vec<String> {
        let cli = crate::Cli::command();
        let c = cli
            .find_subcommand(sub)
            .unwrap_or_else(|| panic!("no subcommand {sub}"));
        c.get_arguments()
            .filter_map(|a| a.get_long())
            .map(|l| format!("--{l}"))
            .collect()
    }

    /// Each field of `named` (the settings fields a library check named)
    /// has a flag in `table`, and every flag of `table` is one `sub` accepts.
    pub fn check_table(sub: &str, table: Flags, named: &[&str]) {
        let accepted = longs(sub);
        for &(field, flag) in table {
            assert!(
                accepted.iter().any(|a| a == flag),
                "{sub}: {field} maps to {flag}, which {sub} does not accept ({accepted:?})"
            );
        }
        for &field in named {
            assert!(
                flag_of(field, table).is_some(),
                "{sub}: the library names {field:?}, which has no flag"
            );
        }
    }

    /// The field `r`'s error names (it must be an `InvalidSetting`).
    pub fn named<T: std::fmt::Debug>(r: Result<T>) -> &'static str {
        match r {
            Err(e) => e
                .setting_name()
                .unwrap_or_else(|| panic!("not about a setting: {e:?}")),
            Ok(v) => panic!("accepted: {v:?}"),
        }
    }

    /// The fields the print settings' checks name, each provoked by a bad
    /// value of its own.
    fn print_fields_named() -> Vec<&'static str> {
        let tpu = material::lookup("tpu").unwrap();
        let base = PrintSettings::for_material(&tpu);
        type Edit = fn(&mut PrintSettings);
        let edits: [Edit; 34] = [
            |s| s.layer_height_mm = 0.0,
            |s| s.speeds.perimeter_mm_s = f64::NAN,
            |s| s.speeds.external_perimeter_mm_s = 0.0,
            |s| s.speeds.small_perimeter_mm_s = -1.0,
            |s| s.speeds.infill_mm_s = 0.0,
            |s| s.speeds.solid_infill_mm_s = 0.0,
            |s| s.speeds.top_solid_infill_mm_s = 0.0,
            |s| s.speeds.support_mm_s = 0.0,
            |s| s.speeds.first_layer_mm_s = 0.0,
            |s| s.speeds.skirt_mm_s = 0.0,
            |s| s.shells.top_layers = usize::MAX,
            |s| s.shells.bottom_layers = usize::MAX,
            |s| s.shells.top_min_thickness_mm = -1.0,
            |s| s.shells.bottom_min_thickness_mm = f64::NAN,
            |s| s.shells.solid_below_area_mm2 = -1.0,
            |s| s.shells.solid_angle_deg = f64::INFINITY,
            |s| s.anchors.length_mm = -1.0,
            |s| s.anchors.max_mm = f64::NAN,
            |s| s.skirt.loops = usize::MAX,
            |s| s.skirt.distance_mm = -1.0,
            |s| s.retraction.length_mm = -1.0,
            |s| s.retraction.speed_mm_s = 0.0,
            |s| s.retraction.min_travel_mm = f64::NAN,
            |s| s.retraction.lift_mm = -0.5,
            |s| s.cooling.min_speed_mm_s = -1.0,
            |s| s.travel_speed_mm_s = -1.0,
            |s| s.filament_diameter_mm = f64::INFINITY,
            |s| s.ambient_k = 0.0,
            |s| s.temp_gradient_k_mm = f64::NAN,
            |s| s.cooling.slowdown_below_s = -1.0,
            |s| s.price_per_kwh = f64::NAN,
            |s| s.nozzle_temp_k = 300.0,
            |s| s.bed_temp_k = Some(f64::NAN),
            |s| s.nozzle_temp_k = f64::NAN,
        ];
        let mut out: Vec<&str> = edits
            .iter()
            .map(|edit| {
                let mut s = base;
                edit(&mut s);
                named(s.validate(&tpu))
            })
            .collect();
        let infill: [fn(&mut InfillSettings); 4] = [
            |i| i.density = 0.0,
            |i| i.angle_deg = f64::NAN,
            |i| i.line_width = -0.4,
            |i| i.perimeters = usize::MAX,
        ];
        for edit in infill {
            let mut i = InfillSettings::default();
            edit(&mut i);
            out.push(named(i.validate()));
        }
        let sup = SupportSettings {
            threshold_deg: 90.0,
            bed_z: None,
        };
        out.push(named(sup.validate()));
        out
    }

    #[test]
    fn every_print_setting_the_library_names_has_a_flag_the_commands_accept() {
        let named = print_fields_named();
        // Each bad value is named by its own field (not one catch-all).
        assert!(named.contains(&"travel_speed_mm_s"), "{named:?}");
        assert!(named.contains(&"nozzle_temp_k"), "{named:?}");
        // The infill's angle has no flag in energy (it is fixed at 0).
        let named: Vec<&str> = named.into_iter().filter(|&f| f != "angle_deg").collect();
        for sub in ["energy", "demo", "scad"] {
            check_table(sub, PRINT_FLAGS, &named);
        }
    }

    #[test]
    fn flagged_appends_the_flag_of_the_field_and_keeps_the_message() {
        let e = flagged(
            Error::setting("perimeters", "perimeters 300 is more than the limit 100"),
            PRINT_FLAGS,
        );
        assert_eq!(
            e.to_string(),
            "invalid argument: perimeters 300 is more than the limit 100 (--perimeters)"
        );
        assert_eq!(e.setting_name(), Some("perimeters"));
        // The field decides, not the words of the message.
        let e = flagged(
            Error::setting("travel_speed_mm_s", "speed must be positive"),
            PRINT_FLAGS,
        );
        assert_eq!(
            e.to_string(),
            "invalid argument: speed must be positive (--travel-speed)"
        );
        // A field the table does not list, and errors about no setting
        // (whatever their text says), stay as they are.
        let e = flagged(Error::setting("bed_z", "support bed_z NaN"), PRINT_FLAGS);
        assert_eq!(e.to_string(), "invalid argument: support bed_z NaN");
        let e = flagged(Error::InvalidArgument("layer height".into()), PRINT_FLAGS);
        assert!(matches!(e, Error::InvalidArgument(m) if m == "layer height"));
        let e = flagged(Error::InvalidMesh("speed".into()), PRINT_FLAGS);
        assert!(matches!(e, Error::InvalidMesh(m) if m == "speed"));
    }

    #[test]
    fn print_settings_errors_get_their_flag_through_the_cli() {
        let tpu = material::lookup("tpu").unwrap();
        let mut s = PrintSettings::for_material(&tpu);
        s.layer_height_mm = 0.0;
        let e = print_flagged(s.validate(&tpu)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid argument: layer height must be a positive finite number, got 0 mm (--layer-height)"
        );
    }

    #[test]
    fn every_command_table_maps_the_fields_the_library_names_to_accepted_flags() {
        use morphwatt::demo::DemoSettings;
        use morphwatt::morph::{Constraint, MorphSettings};
        use morphwatt::slice::SliceSettings;

        let morph = |edit: fn(&mut MorphSettings)| {
            let mut m = MorphSettings::arap(10);
            edit(&mut m);
            named(m.validate())
        };
        let morph_named = [
            morph(|m| m.constraint = Constraint::Soft(0.0)),
            morph(|m| m.iterations = 0),
            morph(|m| m.tolerance = f64::NAN),
        ];
        check_table("morph", crate::morph::MORPH_FLAGS, &morph_named);

        let infill_edits: [fn(&mut InfillSettings); 3] = [
            |i| i.density = 2.0,
            |i| i.angle_deg = f64::INFINITY,
            |i| i.line_width = 0.0,
        ];
        let infill: Vec<&str> = infill_edits
            .into_iter()
            .map(|edit| {
                let mut i = InfillSettings::default();
                edit(&mut i);
                named(i.validate())
            })
            .collect();
        let support = named(
            SupportSettings {
                threshold_deg: f64::NAN,
                bed_z: None,
            }
            .validate(),
        );
        let mut uniform = vec![named(SliceSettings::uniform(-1.0).validate()), support];
        uniform.extend(&infill);
        check_table("slice", crate::slice::SLICE_FLAGS, &uniform);
        let mut adaptive = vec![
            named(SliceSettings::adaptive(0.0, 1.0, 0.1).validate()),
            named(SliceSettings::adaptive(0.1, f64::NAN, 0.1).validate()),
            named(SliceSettings::adaptive(0.2, 0.1, 0.1).validate()),
            named(SliceSettings::adaptive(0.1, 0.2, 0.0).validate()),
            support,
        ];
        adaptive.extend(&infill);
        check_table("slice", crate::slice::ADAPTIVE_FLAGS, &adaptive);

        let (p, f) = morphwatt::mesh::generate::tetrahedron();
        let tet = morphwatt::Mesh::new(p, f).unwrap();
        let step = named(morphwatt::slice::deviation::layer_deviation(
            &tet,
            &tet,
            &SliceSettings::uniform(0.1),
            Some(f64::NAN),
        ));
        let heights = named(SliceSettings::uniform(f64::NAN).validate());
        check_table(
            "layer-error",
            crate::slice::LAYER_ERROR_FLAGS,
            &[heights, step],
        );

        let demo = |edit: fn(&mut DemoSettings)| {
            let mut d = DemoSettings::new(
                material::lookup("tpu").unwrap(),
                printer::lookup("mk3s").unwrap(),
            );
            edit(&mut d);
            named(d.validate())
        };
        let demo_named = [
            demo(|d| d.steps = 0),
            demo(|d| d.scale = f64::NAN),
            demo(|d| d.mask_resolution = 1),
        ];
        check_table("demo", crate::demo::DEMO_FLAGS, &demo_named);
        // The demo's print settings are named by their own fields.
        assert_eq!(demo(|d| d.print.speeds.infill_mm_s = 0.0), "infill_mm_s");

        let scad_named = [
            named(morphwatt::scad::check_name("1st")),
            named(morphwatt::scad::scaled(&tet, 0.0)),
        ];
        check_table("scad", crate::scad::SCAD_FLAGS, &scad_named);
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
