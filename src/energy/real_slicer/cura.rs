//! CuraEngine's command line as the real slicer ([`super`]): `CuraEngine
//! slice -j DEFINITION -s key=value ... -e0 -s key=value ... -l part.stl -o
//! part.gcode`.
//!
//! **The definition.** A Cura printer definition (`.def.json`): the user's
//! ([`CuraEngine::definition`]) or Cura's generic `fdmprinter.def.json` from
//! Cura's definitions directory ([`CuraEngine::definitions_dir`]: named, or
//! `$MORPHWATT_CURA_DEFS`, or `/usr/share/cura/resources/definitions`, where
//! Debian's `cura` package puts them; CuraEngine's own package has none).
//! CuraEngine finds the definitions it inherits from and the extruder
//! definitions on `CURA_ENGINE_SEARCH_PATH`, set to the definition's
//! directory, Cura's definitions directory and the `extruders` directory
//! beside each.
//!
//! **The settings** ([`cura_settings`]), passed for the machine and again
//! for extruder 0 (an extruder definition's values, `material_diameter`
//! among them, would otherwise win over the machine's), win over the
//! definition's: every setting the mesh model reads
//! ([`crate::energy::slicer_config::READ_KEYS`]), as Cura names it, and the
//! printer's bed, build height and firmware limits; docs/algorithms.md has
//! the table. Everything else (the first layer's height, seams, bridges,
//! start G-code, ...) is the definition's. CuraEngine evaluates no setting
//! formula (Cura's front end does): a setting the definition derives from
//! another one (Cura's `"value"`) has its `default_value` unless it is
//! passed here, so the settings derived from the ones passed are passed too
//! (`infill_line_distance` from the density and pattern, the layer counts
//! from the thicknesses). Where Cura has no exact counterpart the mapping is
//! approximate; each is named in [`cura_settings`].
//!
//! **The start and end G-code** are the definition's, with the placeholders
//! Cura's front end fills in (`{machine_depth}`, ...) filled in from these
//! settings and the definition's (`real_slicer::cura_definition` reads the
//! chain of definitions), since CuraEngine does not.
//!
//! **The part** is centred on the bed and set on it (`center_object`).
//!
//! **Errors.** Besides those of [`super`]: CuraEngine exits with status 0
//! after some errors (a definition it inherits from that it cannot find):
//! any `[ERROR]` line in its output is an error too, naming the executable
//! with those lines.

use super::cura_definition::{self, start_end_gcode};
pub use super::cura_definition::{CURA_DEFINITIONS_ENV, CURA_SYSTEM_DEFINITIONS, FDMPRINTER};
use super::{
    bed_k, run_slicer, save_stl, scratch_dir, tail, tool_error, whole_celsius, RealSlicer,
};
use crate::energy::gcode::GcodeEstimate;
use crate::energy::material::Material;
use crate::energy::model::PrintSettings;
use crate::energy::moves::SMALL_PERIMETER_MM;
use crate::energy::printer::Printer;
use crate::error::Result;
use crate::mesh::Mesh;
use crate::slice::infill::Pattern;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;

/// CuraEngine's executable when none is named (looked up on the PATH).
pub const DEFAULT_CURA_EXECUTABLE: &str = "CuraEngine";

/// How to install CuraEngine, for the error of a missing executable.
const INSTALL: &str =
    "install CuraEngine (Debian: `apt-get install cura-engine`) or name its executable";

/// How to run CuraEngine.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CuraEngine {
    /// The executable: a path, or a name looked up on the PATH.
    pub executable: PathBuf,
    /// A printer definition (`.def.json`) the settings are passed over;
    /// `None`: `fdmprinter.def.json` of the definitions directory.
    pub definition: Option<PathBuf>,
    /// Cura's definitions directory; `None`: `$MORPHWATT_CURA_DEFS`, else
    /// [`CURA_SYSTEM_DEFINITIONS`] (see [`CuraEngine::definitions_dir`]).
    pub definitions: Option<PathBuf>,
}

impl Default for CuraEngine {
    fn default() -> Self {
        CuraEngine {
            executable: PathBuf::from(DEFAULT_CURA_EXECUTABLE),
            definition: None,
            definitions: None,
        }
    }
}

impl CuraEngine {
    /// Cura's definitions directory: [`CuraEngine::definitions`] when set,
    /// else `$MORPHWATT_CURA_DEFS` when set (and not empty), else
    /// [`CURA_SYSTEM_DEFINITIONS`] when it holds [`FDMPRINTER`]; `None` when
    /// none of them is set or there.
    ///
    /// # Errors
    /// [`Error::Io`](crate::Error::Io) naming the missing
    /// `fdmprinter.def.json` when a named directory (the field or the
    /// variable) does not hold it.
    pub fn definitions_dir(&self) -> Result<Option<PathBuf>> {
        cura_definition::definitions_dir(self.definitions.as_deref())
    }

    /// The definition file CuraEngine is given and its search path
    /// (`CURA_ENGINE_SEARCH_PATH`: the definition's directory, the
    /// definitions directory, and the `extruders` directory beside each,
    /// those that exist).
    ///
    /// # Errors
    /// [`Error::Io`](crate::Error::Io) naming a named definition that is no
    /// file; naming `fdmprinter.def.json` when no definition is named and no
    /// definitions directory is found (with how to get one); as
    /// [`CuraEngine::definitions_dir`].
    pub fn resolve(&self) -> Result<(PathBuf, Vec<PathBuf>)> {
        let dir = self.definitions_dir()?;
        cura_definition::definition_and_search(self.definition.as_deref(), dir.as_deref())
    }
}

/// Cura's name of an infill pattern.
fn pattern_name(p: Pattern) -> &'static str {
    match p {
        Pattern::Lines => "lines",
        Pattern::Grid => "grid",
        Pattern::Triangles => "triangles",
        Pattern::Trihexagon => "trihexagon",
    }
}

/// Cura's Boolean.
fn boolean(b: bool) -> String {
    if b { "true" } else { "false" }.into()
}

/// The Cura settings (`key`, `value`) of `s` on `printer`, in Cura's units
/// (mm, mm/s, whole degrees C, percent); `material` gives the bed
/// temperature when `s` does not. Exact unless said:
///
/// * layers: `layer_height`; the first layer's height is the definition's
///   (`layer_height_0`, 0.3 mm in `fdmprinter`), as PrusaSlicer's is its
///   own.
/// * walls: `wall_line_count` (and `wall_thickness` to match).
/// * infill: `infill_pattern` (lines, grid, triangles, trihexagon: Cura has
///   each), `infill_sparse_density`, and `infill_line_distance`, the line
///   spacing CuraEngine fills with (`k w / rho`, Cura's formula and the
///   model's); the sparse infill's direction is Cura's (as PrusaSlicer's
///   is). Solid lines at `skin_angles` = [a, a + 90] (a rounded to a whole
///   degree: Cura's angles are whole).
/// * widths: every feature's (`line_width`, `wall_line_width_0`,
///   `wall_line_width_x`, `skin_line_width`, `roofing_line_width`,
///   `infill_line_width`, `skirt_brim_line_width`, `support_line_width`) the
///   settings' one width.
/// * speeds: outer wall `speed_wall_0`, inner walls `speed_wall_x`, sparse
///   infill `speed_infill`, solid infill (bottom and inner) `speed_topbottom`,
///   the top surface `speed_roofing` with one roofing layer (Cura's
///   roofing: the skin under the air, a part of the top layers), support
///   `speed_support`, travel `speed_travel`; the first layer at
///   `speed_layer_0` / `speed_print_layer_0` (travel at the travel speed)
///   with `speed_slowdown_layers` = 1 (PrusaSlicer slows the first layer
///   alone). Small perimeters approximately: Cura slows every wall shorter
///   than `small_feature_max_length` (2 pi 6.5 mm, PrusaSlicer's) by one
///   factor, `small_feature_speed_factor` = small / external perimeter
///   speed, so an inner small wall prints at that fraction of the inner
///   wall speed rather than at the small-perimeter speed.
/// * solid layers: `top_layers` / `bottom_layers` (and
///   `initial_bottom_layers`) = the count or the least thickness over the
///   layer height, rounded up, whichever is more (as the model counts them);
///   `min_infill_area` for PrusaSlicer's
///   `solid_infill_below_area` (approximately: Cura fills such areas as
///   skin).
/// * anchors, approximately: `zig_zaggify_infill` (Cura joins infill line
///   ends along the walls, with no length limit) when the anchors' joints are
///   on.
/// * skirt: `adhesion_type` skirt (none for no loops or no skirt layers),
///   `skirt_line_count`, `skirt_gap`, no minimum length; approximately: Cura
///   prints the skirt on the first layer only, whatever the skirt's layers.
/// * retraction: `retraction_enable`, `retraction_amount`, the speeds,
///   `retraction_min_travel`, z-hop (`retraction_hop_enabled`,
///   `retraction_hop`); combing off (`retraction_combing`), so that every
///   travel longer than the minimum retracts, as PrusaSlicer's do.
/// * cooling: `cool_min_layer_time`, `cool_min_speed`, no head lift.
/// * supports: `support_enable`, `support_angle` (both from vertical),
///   everywhere (`support_type`); Cura's supports are its own lines, not the
///   model's columns.
/// * temperatures: nozzle (`material_print_temperature`, also for the first
///   layer and as the initial and final temperatures), bed
///   (`material_bed_temperature`, also for the first layer, with
///   `machine_heated_bed`); the temperature gradient is not passed (as to
///   PrusaSlicer).
/// * filament: `material_diameter`.
/// * derived as Cura's definition derives them (CuraEngine would take their
///   defaults, made for 0.4 mm lines, two walls and 0.1 mm layers): the
///   infill and support layer thickness (`infill_sparse_thickness`, no
///   combined layers), the skins' shrink and expansion (the walls' width),
///   `skin_overlap_mm` (5 % of a line), `infill_overlap` (10 %, 0 from 95 %
///   density) and `infill_overlap_mm`, `infill_wipe_dist` (a quarter line),
///   `support_line_distance` (Cura's 15 % zigzag), `roofing_angles`,
///   `retraction_extrusion_window` (the retraction length).
/// * the printer: `machine_width`, `machine_depth` (the bed),
///   `machine_height`, `machine_center_is_zero` false, the firmware limits
///   (`machine_max_feedrate_*`, `machine_max_acceleration_*`,
///   `machine_acceleration` the printing acceleration, `machine_max_jerk_xy`
///   the X jerk, `_z`, `_e`), for Cura's own time estimate (Cura writes no
///   limits into the G-code; the estimate takes the printer's profile), and
///   `machine_gcode_flavor` Marlin.
pub fn cura_settings(
    s: &PrintSettings,
    material: &Material,
    printer: &Printer,
) -> Vec<(&'static str, String)> {
    let mut v: Vec<(&'static str, String)> = Vec::new();
    let mut num = |k: &'static str, x: f64| v.push((k, format!("{x}")));
    let w = s.infill.line_width;
    let lh = s.layer_height_mm;
    num("layer_height", lh);
    for k in [
        "line_width",
        "wall_line_width",
        "wall_line_width_0",
        "wall_line_width_x",
        "skin_line_width",
        "roofing_line_width",
        "infill_line_width",
        "skirt_brim_line_width",
        "support_line_width",
    ] {
        num(k, w);
    }
    num("wall_thickness", s.infill.perimeters as f64 * w);
    num("infill_sparse_density", s.infill.density * 100.0);
    num("infill_line_distance", s.infill.spacing());
    // Cura's own formulas of settings derived from those above (its
    // defaults assume 0.4 mm lines, 2 walls, 0.1 mm layers).
    num("infill_sparse_thickness", lh);
    num("support_infill_sparse_thickness", lh);
    let walls = s.infill.perimeters.max(1) as f64 * w;
    for k in [
        "skin_preshrink",
        "top_skin_preshrink",
        "bottom_skin_preshrink",
        "expand_skins_expand_distance",
        "top_skin_expand_distance",
        "bottom_skin_expand_distance",
    ] {
        num(k, walls);
    }
    num("skin_overlap_mm", 0.05 * w);
    let overlap = if s.infill.density < 0.95 { 10.0 } else { 0.0 };
    num("infill_overlap", overlap);
    num("infill_overlap_mm", overlap / 100.0 * w);
    num("infill_wipe_dist", w / 4.0);
    num("support_line_distance", w / 0.15);
    num("retraction_extrusion_window", s.retraction.length_mm);
    let a = s.shells.solid_angle_deg;
    let sp = &s.speeds;
    for (k, x) in [
        ("speed_print", sp.perimeter_mm_s),
        ("speed_wall", sp.perimeter_mm_s),
        ("speed_wall_x", sp.perimeter_mm_s),
        ("speed_wall_0", sp.external_perimeter_mm_s),
        ("speed_infill", sp.infill_mm_s),
        ("speed_topbottom", sp.solid_infill_mm_s),
        ("speed_roofing", sp.top_solid_infill_mm_s),
        ("speed_support", sp.support_mm_s),
        ("speed_support_infill", sp.support_mm_s),
        ("speed_layer_0", sp.first_layer_mm_s),
        ("speed_print_layer_0", sp.first_layer_mm_s),
        ("skirt_brim_speed", sp.first_layer_mm_s),
        ("speed_travel", s.travel_speed_mm_s),
        ("speed_travel_layer_0", s.travel_speed_mm_s),
        ("small_feature_max_length", SMALL_PERIMETER_MM),
        (
            "small_feature_speed_factor",
            100.0 * sp.small_perimeter_mm_s / sp.external_perimeter_mm_s,
        ),
        ("small_feature_speed_factor_0", 100.0),
        ("skirt_gap", s.skirt.distance_mm),
        ("skirt_brim_minimal_length", 0.0),
        ("min_infill_area", s.shells.solid_below_area_mm2),
        ("retraction_amount", s.retraction.length_mm),
        ("retraction_speed", s.retraction.speed_mm_s),
        ("retraction_retract_speed", s.retraction.speed_mm_s),
        ("retraction_prime_speed", s.retraction.speed_mm_s),
        ("retraction_min_travel", s.retraction.min_travel_mm),
        ("retraction_hop", s.retraction.lift_mm),
        ("cool_min_layer_time", s.cooling.slowdown_below_s),
        ("cool_min_speed", s.cooling.min_speed_mm_s),
        ("material_diameter", s.filament_diameter_mm),
        ("machine_width", printer.bed_size_mm[0]),
        ("machine_depth", printer.bed_size_mm[1]),
        ("machine_height", printer.build_height_mm),
    ] {
        num(k, x);
    }
    let l = &printer.limits;
    for (k, x) in [
        ("machine_max_feedrate_x", l.max_feedrate_mm_s[0]),
        ("machine_max_feedrate_y", l.max_feedrate_mm_s[1]),
        ("machine_max_feedrate_z", l.max_feedrate_mm_s[2]),
        ("machine_max_feedrate_e", l.max_feedrate_mm_s[3]),
        ("machine_max_acceleration_x", l.max_accel_mm_s2[0]),
        ("machine_max_acceleration_y", l.max_accel_mm_s2[1]),
        ("machine_max_acceleration_z", l.max_accel_mm_s2[2]),
        ("machine_max_acceleration_e", l.max_accel_mm_s2[3]),
        ("machine_acceleration", l.accel_print_mm_s2),
        ("machine_max_jerk_xy", l.jerk_mm_s[0]),
        ("machine_max_jerk_z", l.jerk_mm_s[2]),
        ("machine_max_jerk_e", l.jerk_mm_s[3]),
    ] {
        num(k, x);
    }
    let mut text = |k: &'static str, x: String| v.push((k, x));
    text("wall_line_count", s.infill.perimeters.to_string());
    text("infill_pattern", pattern_name(s.infill.pattern).into());
    // Cura's angles are whole degrees.
    let a = a.round() as i64;
    let angles = format!("[{a},{}]", a + 90);
    text("skin_angles", angles.clone());
    text("roofing_angles", angles);
    text("speed_slowdown_layers", "1".into());
    let count = |n: usize, min_mm: f64| n.max((min_mm / lh - 1e-9).ceil().max(0.0) as usize);
    let top = count(s.shells.top_layers, s.shells.top_min_thickness_mm);
    let bottom = count(s.shells.bottom_layers, s.shells.bottom_min_thickness_mm);
    text("top_layers", top.to_string());
    text("bottom_layers", bottom.to_string());
    text("initial_bottom_layers", bottom.to_string());
    text("top_thickness", format!("{}", top as f64 * lh));
    text("bottom_thickness", format!("{}", bottom as f64 * lh));
    text("roofing_layer_count", usize::from(top > 0).to_string());
    text("zig_zaggify_infill", boolean(s.anchors.max_mm > 0.0));
    let skirt = s.skirt.loops > 0 && s.skirt.layers > 0;
    text("adhesion_type", if skirt { "skirt" } else { "none" }.into());
    text("skirt_line_count", s.skirt.loops.to_string());
    text("retraction_enable", boolean(s.retraction.length_mm > 0.0));
    text(
        "retraction_hop_enabled",
        boolean(s.retraction.lift_mm > 0.0),
    );
    text("retraction_combing", "off".into());
    text("cool_lift_head", boolean(false));
    text("support_enable", boolean(s.supports.is_some()));
    if let Some(sup) = &s.supports {
        text("support_angle", format!("{}", sup.threshold_deg));
        text("support_type", "everywhere".into());
    }
    let nozzle = whole_celsius(s.nozzle_temp_k);
    for k in [
        "material_print_temperature",
        "material_print_temperature_layer_0",
        "material_initial_print_temperature",
        "material_final_print_temperature",
    ] {
        text(k, nozzle.clone());
    }
    let bed = whole_celsius(bed_k(s, material));
    text("material_bed_temperature", bed.clone());
    text("material_bed_temperature_layer_0", bed);
    text("machine_heated_bed", boolean(true));
    text("machine_center_is_zero", boolean(false));
    text("machine_gcode_flavor", "RepRap (Marlin/Sprinter)".into());
    v
}

/// The `[ERROR]` lines of CuraEngine's output, if any.
fn error_lines(output: &[u8]) -> Option<String> {
    let text = String::from_utf8_lossy(output);
    let lines: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| l.starts_with("[ERROR]"))
        .collect();
    (!lines.is_empty()).then(|| lines.join("\n"))
}

/// Slice `mesh` (mm, as it lies) with CuraEngine at `settings` on
/// `printer` over the slicer's definition, centred on the bed, into the
/// G-code file `gcode` (see the module doc).
///
/// # Errors
/// [`Error::Io`](crate::Error::Io) naming the executable when it cannot be
/// run (with how to install it), when it fails (its exit status and its
/// `[ERROR]` lines or the end of its output), writes no G-code, or prints
/// an `[ERROR]` line (those lines); as [`CuraEngine::resolve`] for the
/// definition (checked after the executable); [`Error::Io`](crate::Error::Io)
/// or [`Error::Parse`](crate::Error::Parse) for a definition of the chain
/// that cannot be read, or one it inherits that is not on the search path;
/// [`Error::Io`](crate::Error::Io) for the scratch files.
pub fn slice_cura(
    mesh: &Mesh,
    settings: &PrintSettings,
    material: &Material,
    printer: &Printer,
    slicer: &CuraEngine,
    gcode: &Path,
) -> Result<()> {
    let exe = &slicer.executable;
    if !super::on_path_or_file(exe) {
        return Err(tool_error(exe, format!("not found: {INSTALL}")));
    }
    let (definition, search) = slicer.resolve()?;
    let work = scratch_dir()?;
    let stl = save_stl(mesh, work.path())?;
    let mut pairs = cura_settings(settings, material, printer);
    pairs.extend(start_end_gcode(&definition, &search, &pairs)?);
    let mut cmd = Command::new(exe);
    let mut path: Vec<OsString> = search.into_iter().map(PathBuf::into_os_string).collect();
    if let Some(theirs) = std::env::var_os("CURA_ENGINE_SEARCH_PATH") {
        path.push(theirs);
    }
    // The directories are joined with ':'; one that holds a ':' is left out.
    path.retain(|p| !p.to_string_lossy().contains(':'));
    cmd.env(
        "CURA_ENGINE_SEARCH_PATH",
        path.join(std::ffi::OsStr::new(":")),
    );
    cmd.arg("slice").arg("-j").arg(&definition);
    // The machine's settings, then extruder 0's.
    for extruder in [false, true] {
        if extruder {
            cmd.arg("-e0");
        }
        for (k, val) in &pairs {
            cmd.arg("-s").arg(format!("{k}={val}"));
        }
    }
    cmd.arg("-l").arg(&stl);
    for s in [
        "center_object=true",
        "mesh_position_x=0",
        "mesh_position_y=0",
        "mesh_position_z=0",
    ] {
        cmd.arg("-s").arg(s);
    }
    cmd.arg("-o").arg(gcode);
    // CuraEngine's output begins with its licence and its whole command
    // line: its [ERROR] lines say more, when it printed any.
    let shown = |out: &[u8]| error_lines(out).unwrap_or_else(|| tail(out, 20));
    let output = run_slicer(cmd, exe, INSTALL, gcode, shown)?;
    if let Some(errors) = error_lines(&output) {
        return Err(tool_error(
            exe,
            format!(
                "reported errors slicing the part over {}:\n{errors}",
                definition.display()
            ),
        ));
    }
    Ok(())
}

/// Slice `mesh` with CuraEngine and estimate the G-code:
/// [`super::estimate`] with [`RealSlicer::Cura`].
///
/// # Errors
/// As [`super::estimate`].
pub fn estimate_cura(
    mesh: &Mesh,
    material: &Material,
    printer: &Printer,
    settings: &PrintSettings,
    slicer: &CuraEngine,
    keep: Option<&Path>,
) -> Result<GcodeEstimate> {
    let slicer = RealSlicer::Cura(slicer.clone());
    super::estimate(mesh, material, printer, settings, &slicer, keep)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn get<'a>(v: &'a [(&str, String)], k: &str) -> &'a str {
        &v.iter()
            .find(|(key, _)| *key == k)
            .unwrap_or_else(|| panic!("no {k}"))
            .1
    }

    #[test]
    fn derived_settings_are_passed_as_cura_derives_them() {
        let mat = crate::energy::material::resolve("pla").unwrap();
        let prn = crate::energy::printer::resolve("mk3s").unwrap();
        let mut s = PrintSettings::for_material(&mat);
        s.layer_height_mm = 0.25;
        s.infill.pattern = Pattern::Grid;
        s.infill.density = 0.25;
        s.infill.line_width = 0.45;
        s.shells.top_layers = 2;
        s.shells.top_min_thickness_mm = 0.7;
        let v = cura_settings(&s, &mat, &prn);
        // Cura's infill_line_distance formula: w * 100 / P * 2 for grid.
        let d: f64 = get(&v, "infill_line_distance").parse().unwrap();
        assert!((d - 0.45 * 100.0 / 25.0 * 2.0).abs() < 1e-12, "{d}");
        // 0.7 mm over 0.25 mm layers: 3 layers, more than the count.
        assert_eq!(get(&v, "top_layers"), "3");
        assert_eq!(get(&v, "bottom_layers"), "3");
        assert_eq!(get(&v, "infill_pattern"), "grid");
        assert_eq!(get(&v, "material_print_temperature"), "215");
        // Every key once.
        let mut keys: Vec<&str> = v.iter().map(|(k, _)| *k).collect();
        keys.sort_unstable();
        let n = keys.len();
        keys.dedup();
        assert_eq!(keys.len(), n);
    }

    #[test]
    fn error_lines_are_cura_engines_own() {
        assert_eq!(error_lines(b"[WARNING] x\nfine\n"), None);
        assert_eq!(
            error_lines(b"[ERROR] Couldn't find definition file with ID: a\n[WARNING] b\n"),
            Some("[ERROR] Couldn't find definition file with ID: a".into())
        );
    }
}
