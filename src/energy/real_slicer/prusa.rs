//! PrusaSlicer's command line as the real slicer ([`super`]).
//!
//! What PrusaSlicer is given ([`prusa_ini`], loaded after the user's own
//! configuration file when there is one, so it wins for these keys):
//! every setting the mesh model reads ([`crate::energy::slicer_config::READ_KEYS`],
//! as PrusaSlicer names them: layer height, perimeters, infill pattern,
//! density and angle, one extrusion width for every feature, the feature
//! speeds, solid layers, anchors, skirt, retraction, cooling slowdown,
//! supports, the nozzle and bed temperatures, filament diameter), the
//! printer's bed (`bed_shape`) and firmware limits (`machine_max_*`, emitted
//! into the G-code so the estimate plans with them) and `gcode_flavor =
//! marlin2`; and the first layer's temperatures equal to the others unless
//! the user's file sets them. Everything else (first layer, seams, bridges, gap fill, ...)
//! comes from the user's file or PrusaSlicer's defaults, as PrusaSlicer would
//! print it. The part is centred on the bed (`--center`).

use super::{bed_k, run_slicer, save_stl, scratch_dir, tail, whole_celsius, RealSlicer};
use crate::energy::gcode::GcodeEstimate;
use crate::energy::material::Material;
use crate::energy::model::PrintSettings;
use crate::energy::printer::Printer;
use crate::energy::slicer_config::SlicerConfig;
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::slice::infill::Pattern;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// PrusaSlicer's executable when none is named (looked up on the PATH).
pub const DEFAULT_PRUSA_EXECUTABLE: &str = "prusa-slicer";

/// How to run PrusaSlicer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PrusaSlicer {
    /// The executable: a path, or a name looked up on the PATH.
    pub executable: PathBuf,
    /// A configuration file of the user's (`--load`), applied before the
    /// print settings; `None`: PrusaSlicer's defaults.
    pub config: Option<PathBuf>,
}

impl Default for PrusaSlicer {
    fn default() -> Self {
        PrusaSlicer {
            executable: PathBuf::from(DEFAULT_PRUSA_EXECUTABLE),
            config: None,
        }
    }
}

/// The PrusaSlicer configuration (`key = value` lines) of `s` on `printer`
/// (see the module doc); temperatures in whole degrees C (rounded), lengths in mm, speeds in mm/s.
/// `material` gives the bed temperature when `s` does not.
pub fn prusa_ini(s: &PrintSettings, material: &Material, printer: &Printer) -> String {
    let mut t = String::new();
    let mut kv = |k: &str, v: String| {
        let _ = writeln!(t, "{k} = {v}");
    };
    kv("layer_height", format!("{}", s.layer_height_mm));
    kv("perimeters", s.infill.perimeters.to_string());
    kv(
        "fill_density",
        format!("{}%", (s.infill.density * 1e8).round() / 1e6),
    );
    kv(
        "fill_pattern",
        match s.infill.pattern {
            Pattern::Lines => "rectilinear",
            Pattern::Grid => "grid",
            Pattern::Triangles => "triangles",
            Pattern::Trihexagon => "stars",
        }
        .into(),
    );
    kv("fill_angle", format!("{}", s.shells.solid_angle_deg));
    for k in [
        "extrusion_width",
        "perimeter_extrusion_width",
        "external_perimeter_extrusion_width",
        "infill_extrusion_width",
        "solid_infill_extrusion_width",
        "top_infill_extrusion_width",
    ] {
        kv(k, format!("{}", s.infill.line_width));
    }
    let sp = &s.speeds;
    for (k, v) in [
        ("perimeter_speed", sp.perimeter_mm_s),
        ("external_perimeter_speed", sp.external_perimeter_mm_s),
        ("small_perimeter_speed", sp.small_perimeter_mm_s),
        ("infill_speed", sp.infill_mm_s),
        ("solid_infill_speed", sp.solid_infill_mm_s),
        ("top_solid_infill_speed", sp.top_solid_infill_mm_s),
        ("support_material_speed", sp.support_mm_s),
        ("first_layer_speed", sp.first_layer_mm_s),
        ("travel_speed", s.travel_speed_mm_s),
    ] {
        kv(k, format!("{v}"));
    }
    kv("top_solid_layers", s.shells.top_layers.to_string());
    kv("bottom_solid_layers", s.shells.bottom_layers.to_string());
    kv(
        "top_solid_min_thickness",
        format!("{}", s.shells.top_min_thickness_mm),
    );
    kv(
        "bottom_solid_min_thickness",
        format!("{}", s.shells.bottom_min_thickness_mm),
    );
    kv(
        "solid_infill_below_area",
        format!("{}", s.shells.solid_below_area_mm2),
    );
    kv("infill_anchor", format!("{}", s.anchors.length_mm));
    kv("infill_anchor_max", format!("{}", s.anchors.max_mm));
    kv("skirts", s.skirt.loops.to_string());
    kv("skirt_distance", format!("{}", s.skirt.distance_mm));
    kv("skirt_height", s.skirt.layers.to_string());
    kv("retract_length", format!("{}", s.retraction.length_mm));
    kv("retract_speed", format!("{}", s.retraction.speed_mm_s));
    kv(
        "retract_before_travel",
        format!("{}", s.retraction.min_travel_mm),
    );
    kv("retract_lift", format!("{}", s.retraction.lift_mm));
    kv(
        "cooling",
        if s.cooling.slowdown_below_s > 0.0 {
            "1"
        } else {
            "0"
        }
        .into(),
    );
    kv(
        "slowdown_below_layer_time",
        format!("{}", s.cooling.slowdown_below_s),
    );
    kv("min_print_speed", format!("{}", s.cooling.min_speed_mm_s));
    match &s.supports {
        Some(sup) => {
            kv("support_material", "1".into());
            kv(
                "support_material_threshold",
                format!("{}", 90.0 - sup.threshold_deg),
            );
        }
        None => kv("support_material", "0".into()),
    }
    kv("temperature", whole_celsius(s.nozzle_temp_k));
    kv("bed_temperature", whole_celsius(bed_k(s, material)));
    kv("filament_diameter", format!("{}", s.filament_diameter_mm));
    let [w, d] = printer.bed_size_mm;
    kv("bed_shape", format!("0x0,{w}x0,{w}x{d},0x{d}"));
    kv("gcode_flavor", "marlin2".into());
    kv("machine_limits_usage", "emit_to_gcode".into());
    let l = &printer.limits;
    // PrusaSlicer keeps a normal and a silent mode: both the same.
    let two = |v: f64| format!("{v},{v}");
    for (i, ax) in ["x", "y", "z", "e"].iter().enumerate() {
        kv(
            &format!("machine_max_feedrate_{ax}"),
            two(l.max_feedrate_mm_s[i]),
        );
        kv(
            &format!("machine_max_acceleration_{ax}"),
            two(l.max_accel_mm_s2[i]),
        );
        kv(&format!("machine_max_jerk_{ax}"), two(l.jerk_mm_s[i]));
    }
    kv(
        "machine_max_acceleration_extruding",
        two(l.accel_print_mm_s2),
    );
    kv(
        "machine_max_acceleration_retracting",
        two(l.accel_retract_mm_s2),
    );
    kv("machine_max_acceleration_travel", two(l.accel_travel_mm_s2));
    t
}

/// How to install PrusaSlicer, for the error of a missing executable.
const INSTALL: &str =
    "install PrusaSlicer (Debian: `apt-get install prusa-slicer`) or name its executable";

/// Slice `mesh` (mm, as it lies) with PrusaSlicer at `settings` on
/// `printer`, centred on the bed, into the G-code file `gcode`.
///
/// # Errors
/// [`Error::Io`] naming the executable when it cannot be run (with how to
/// install it), when it fails (its exit status and the end of its output)
/// or writes no G-code; [`Error::Io`] or [`Error::Parse`] for the user's
/// configuration file; [`Error::Io`] for the scratch files.
pub fn slice_prusa(
    mesh: &Mesh,
    settings: &PrintSettings,
    material: &Material,
    printer: &Printer,
    slicer: &PrusaSlicer,
    gcode: &Path,
) -> Result<()> {
    let work = scratch_dir()?;
    let stl = save_stl(mesh, work.path())?;
    let ini = work.path().join("morphwatt.ini");
    let mut text = prusa_ini(settings, material, printer);
    // The first layer as hot as the rest (as the model prints it), unless
    // the user's file says otherwise.
    let user = match &slicer.config {
        Some(p) => Some(SlicerConfig::read(p)?),
        None => None,
    };
    for (key, k) in [
        ("first_layer_temperature", settings.nozzle_temp_k),
        ("first_layer_bed_temperature", bed_k(settings, material)),
    ] {
        if user.as_ref().and_then(|u| u.get(key)).is_none() {
            text.push_str(&format!("{key} = {}\n", whole_celsius(k)));
        }
    }
    std::fs::write(&ini, text).map_err(|source| Error::Io {
        path: ini.clone(),
        source,
    })?;
    let exe = &slicer.executable;
    let mut cmd = Command::new(exe);
    cmd.arg("--export-gcode");
    if let Some(cfg) = &slicer.config {
        cmd.arg("--load").arg(cfg);
    }
    let [w, d] = printer.bed_size_mm;
    cmd.arg("--load")
        .arg(&ini)
        .arg("--center")
        .arg(format!("{},{}", w / 2.0, d / 2.0))
        .arg("-o")
        .arg(gcode)
        .arg(&stl);
    run_slicer(cmd, exe, INSTALL, gcode, |out| tail(out, 20))?;
    Ok(())
}

/// Slice `mesh` with PrusaSlicer and estimate the G-code:
/// [`super::estimate`] with [`RealSlicer::Prusa`].
///
/// # Errors
/// As [`super::estimate`].
pub fn estimate_prusa(
    mesh: &Mesh,
    material: &Material,
    printer: &Printer,
    settings: &PrintSettings,
    slicer: &PrusaSlicer,
    keep: Option<&Path>,
) -> Result<GcodeEstimate> {
    let slicer = RealSlicer::Prusa(slicer.clone());
    super::estimate(mesh, material, printer, settings, &slicer, keep)
}
