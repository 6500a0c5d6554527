//! `scad`, the OpenSCAD adapter: a (posed) mesh and optionally its grasp-space
//! hull written as STL files beside a `NAME.scad` that imports them
//! ([`morphwatt::scad`] writes the files).

use crate::args::{flagged, print_flagged, Flags, PoseTarget, PrintArgs};
use crate::output::{emit, ln};
use crate::scale::{warn_all, warn_size, ScaleArgs};
use morphwatt::energy::model::{self, Estimate};
use morphwatt::grasp::pose::{PoseSettings, Poser};
use morphwatt::grasp::rig::Rig;
use morphwatt::grasp::space::{GraspSpace, SpaceSettings};
use morphwatt::scad::{self, MeshFile, Part, Value};
use morphwatt::{Error, LoadOptions, Mesh, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The OpenSCAD adapter: pose a hand mesh by its rig (as `pose`; or take
/// any mesh as it is, without --rig), scale it to the output units (mm),
/// and write OUT/NAME.stl, optionally the grasp-space hull
/// OUT/NAME_hull.stl (as `grasp-space`), and OUT/NAME.scad: the
/// parameters as OpenSCAD variables and modules NAME() and NAME_hull()
/// that import() the files. `openscad -o part.stl OUT/NAME.scad` renders
/// the part; `use <OUT/NAME.scad>` gives the modules.
#[derive(clap::Args)]
#[command(group(
    clap::ArgGroup::new("posing")
        .args(["preset", "angles", "strict"])
        .multiple(true)
        .requires("rig")
))]
#[command(group(
    clap::ArgGroup::new("print_settings")
        .args([
            "material", "printer", "config", "layer_height", "speed", "travel_speed", "nozzle_temp",
            "bed_temp", "temp_gradient", "ambient", "filament_diameter", "infill", "density",
            "line_width", "perimeters", "supports", "no_supports", "support_angle", "price",
            "perimeter_speed", "external_perimeter_speed", "small_perimeter_speed",
            "infill_speed", "solid_infill_speed", "top_solid_infill_speed",
            "support_material_speed", "first_layer_speed", "skirt_speed", "top_solid_layers",
            "bottom_solid_layers", "top_solid_min_thickness", "bottom_solid_min_thickness",
            "solid_infill_below_area", "fill_angle", "infill_anchor", "infill_anchor_max", "skirts", "skirt_distance", "skirt_height",
            "retract_length", "retract_speed", "retract_before_travel", "retract_lift",
            "min_layer_time", "min_print_speed",
        ])
        .multiple(true)
        .requires("estimate")
))]
pub struct ScadArgs {
    /// Mesh file (STL, OBJ, OFF; welded on load). With --rig: a hand in the
    /// rig's rest pose, frame and units.
    mesh: PathBuf,
    /// Rig file (JSON, format morphwatt-rig; see data/rigs/). Without it the
    /// mesh is written as it is (scaled).
    #[arg(long)]
    rig: Option<PathBuf>,
    #[command(flatten)]
    target: PoseTarget,
    #[command(flatten)]
    scale: ScaleArgs,
    /// Also write the grasp-space hull swept from open to the pose:
    /// NAME_hull.stl and module NAME_hull().
    #[arg(long, requires = "rig")]
    hull: bool,
    /// Hull: leave the palm's ellipsoid out.
    #[arg(long, requires = "hull")]
    no_palm: bool,
    /// Module name and file stem (ASCII letters, digits, _; default: the
    /// mesh file's stem made into one).
    #[arg(long)]
    name: Option<String>,
    /// Output folder (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
    /// Also estimate the part's print as `energy` does (the part after
    /// --scale, in mm, with the print settings below) and write the figures
    /// to NAME.scad as NAME_print_* variables and to the JSON.
    #[arg(long)]
    estimate: bool,
    #[command(flatten, next_help_heading = "Print settings (with --estimate)")]
    print: PrintArgs,
}

/// The settings the OpenSCAD adapter's checks name ([`scad::check_name`],
/// [`scad::scaled`]) and their flags.
pub const SCAD_FLAGS: Flags = &[("name", "--name"), ("scale", "--scale")];

/// `a` quoted for a POSIX shell (as it is when it needs no quotes).
fn shell_quote(a: &str) -> String {
    let plain = !a.is_empty()
        && a.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./,=:+@%".contains(c));
    if plain {
        a.to_string()
    } else {
        format!("'{}'", a.replace('\'', r"'\''"))
    }
}

/// This process's command line, quoted for a POSIX shell.
fn shell_command_line() -> String {
    std::env::args_os()
        .enumerate()
        .map(|(i, a)| {
            if i == 0 {
                "morphwatt".to_string()
            } else {
                shell_quote(&a.to_string_lossy())
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// The pose of a part written with `--rig` (angles in radians, the rest
/// volume in output units cubed).
#[derive(Serialize)]
struct ScadPose {
    rig: String,
    preset: Option<String>,
    t: f64,
    joints: Vec<String>,
    angles: Vec<f64>,
    clamped: Vec<usize>,
    iterations: u32,
    rest_volume: f64,
}

/// One written STL file and its measures (output units).
#[derive(Serialize)]
struct FileReport {
    path: String,
    faces: usize,
    volume: f64,
    area: f64,
    bbox: [[f64; 3]; 2],
    closed: bool,
}

impl FileReport {
    fn of(f: &MeshFile, p: &Path) -> FileReport {
        FileReport {
            path: p.display().to_string(),
            faces: f.faces,
            volume: f.volume,
            area: f.area,
            bbox: f.bbox,
            closed: f.closed,
        }
    }
}

/// What `scad` reports.
#[derive(Serialize)]
struct ScadReport {
    #[serde(flatten)]
    pose: Option<ScadPose>,
    name: String,
    scad: String,
    scale: f64,
    mesh: FileReport,
    hull: Option<FileReport>,
    #[serde(skip_serializing_if = "Option::is_none")]
    estimate: Option<Estimate>,
}

/// The print of `part` (its own units, times `scale` in mm) with the
/// print settings of `a`, and its figures as `NAME_print_*` parameters.
fn print_estimate(
    a: &ScadArgs,
    part: &Mesh,
    scale: f64,
) -> Result<(Estimate, Vec<(String, Value)>)> {
    let mat = a.print.material()?;
    let prn = a.print.printer()?;
    let settings = a.print.settings(&mat, false)?;
    let mm = scad::scaled(part, scale).map_err(|e| flagged(e, SCAD_FLAGS))?;
    let e = print_flagged(model::estimate(&mm, &mat, &prn, &settings))?;
    warn_all(&a.mesh, &e.warnings, scale);
    let params = vec![
        ("print_material".to_string(), Value::Str(e.material.clone())),
        ("print_printer".into(), Value::Str(e.printer.clone())),
        (
            "print_layer_height_mm".into(),
            Value::Num(settings.layer_height_mm),
        ),
        ("print_time_s".into(), Value::Num(e.time_s)),
        ("print_filament_mm".into(), Value::Num(e.filament_mm)),
        ("print_mass_g".into(), Value::Num(e.mass_g)),
        (
            "print_energy_kj".into(),
            Value::Num(e.energy.total_j() / 1e3),
        ),
        ("print_energy_kwh".into(), Value::Num(e.energy_kwh)),
        ("print_cost".into(), Value::Num(e.cost)),
    ];
    Ok((e, params))
}

pub fn run_scad(a: &ScadArgs) -> Result<()> {
    let bad = |m: String| Err(Error::InvalidArgument(m));
    let flag = |e| flagged(e, SCAD_FLAGS);
    let name = match &a.name {
        Some(n) => {
            scad::check_name(n).map_err(flag)?;
            n.clone()
        }
        None => scad::name_from_stem(
            &a.mesh
                .file_stem()
                .map_or_else(String::new, |s| s.to_string_lossy().into_owned()),
        ),
    };
    if a.rig.is_none() && a.target.t.is_some() {
        return bad("--t needs --rig (it is the time along a pose sequence)".into());
    }
    if !a.hull && a.target.steps.is_some() {
        return bad("--steps needs --hull (it is the hull's sweep)".into());
    }
    let t = a.target.t()?;
    let steps = a.target.steps_or(Some(4))?.unwrap_or(4);
    let iterations = a.target.iterations()?;
    let rig = a.rig.as_deref().map(Rig::load).transpose()?;
    let scale = a.scale.factor(rig.as_ref())?;
    let s3 = scale.powi(3);
    let mut params: Vec<(String, Value)> =
        vec![("source".into(), Value::Str(a.mesh.display().to_string()))];
    let (part, hull, pose) = match (&a.rig, rig) {
        (None, _) | (_, None) => (Mesh::load(&a.mesh, LoadOptions { weld: true })?, None, None),
        (Some(rig_path), Some(rig)) => {
            let (target, policy) = a.target.joints(&rig)?;
            let names = rig.joint_names();
            let m = Mesh::load(&a.mesh, LoadOptions { weld: true })?;
            let mut settings = PoseSettings {
                limits: policy,
                ..PoseSettings::default()
            };
            settings.morph.iterations = iterations;
            let q: Vec<f64> = target.iter().map(|v| v * t).collect();
            let mut poser = Poser::new(&m, rig, &settings)?;
            let posed = poser.pose(&q)?;
            // The hull is swept from open to the pose written (clamped angles).
            let hull = if a.hull {
                let poses: Vec<Vec<f64>> = (0..=steps)
                    .map(|k| {
                        let f = k as f64 / steps as f64;
                        posed.angles.iter().map(|v| v * f).collect()
                    })
                    .collect();
                let ss = SpaceSettings {
                    include_palm: !a.no_palm,
                    ..SpaceSettings::default()
                };
                Some(GraspSpace::sweep(&m, poser.rig(), poser.binding(), &poses, &ss)?.hull)
            } else {
                None
            };
            let rig = poser.rig();
            let degrees: Vec<f64> = posed.angles.iter().map(|v| v.to_degrees()).collect();
            let clamped_names: Vec<&str> =
                posed.clamped.iter().map(|&j| names[j].as_str()).collect();
            params.extend([
                ("rig".to_string(), Value::Str(rig.name.clone())),
                (
                    "rig_file".into(),
                    Value::Str(rig_path.display().to_string()),
                ),
                ("rig_units".into(), Value::Str(rig.units.clone())),
                (
                    "preset".into(),
                    a.target.preset.clone().map_or(Value::Undef, Value::Str),
                ),
                ("t".into(), Value::Num(t)),
                ("joints".into(), Value::strs(&names)),
                ("angles_deg".into(), Value::nums(&degrees)),
                ("clamped".into(), Value::strs(&clamped_names)),
                ("rest_volume".into(), Value::Num(posed.volume_before * s3)),
            ]);
            if a.hull {
                params.push(("hull_steps".into(), Value::Int(steps as i64)));
                params.push(("hull_palm".into(), Value::Bool(!a.no_palm)));
            }
            let pose = ScadPose {
                rig: rig.name.clone(),
                preset: a.target.preset.clone(),
                t,
                joints: names,
                angles: posed.angles,
                clamped: posed.clamped,
                iterations: posed.morph.iterations,
                rest_volume: posed.volume_before * s3,
            };
            (posed.mesh, hull, Some(pose))
        }
    };
    if !a.estimate {
        // (--estimate warns with the bed too.)
        warn_size(&a.mesh, &part.clone().scaled(scale)?, scale);
    }
    let estimate = if a.estimate {
        let (e, p) = print_estimate(a, &part, scale)?;
        params.extend(p);
        Some(e)
    } else {
        None
    };
    let w = scad::write_part(
        &a.out,
        &Part {
            name: name.clone(),
            mesh: &part,
            hull: hull.as_ref(),
            scale,
            params,
            command: Some(shell_command_line()),
        },
    )
    .map_err(flag)?;
    let r = ScadReport {
        pose,
        name,
        scad: w.scad.display().to_string(),
        scale,
        mesh: FileReport::of(&w.mesh, &w.mesh_path),
        hull: match (&w.hull, &w.hull_path) {
            (Some(h), Some(p)) => Some(FileReport::of(h, p)),
            _ => None,
        },
        estimate,
    };
    emit(a.json, &r, || {
        let n = &r.name;
        let mut t = String::new();
        ln!(
            t,
            "{}: module {n}() imports {} ({} faces, volume {:.6e}, area {:.6e}, closed {})",
            r.scad,
            w.mesh.file,
            w.mesh.faces,
            w.mesh.volume,
            w.mesh.area,
            w.mesh.closed
        );
        if let Some(h) = &w.hull {
            ln!(
                t,
                "{}: module {n}_hull() imports {} ({} faces, volume {:.6e}, area {:.6e})",
                r.scad,
                h.file,
                h.faces,
                h.volume,
                h.area
            );
        }
        if let Some(e) = &r.estimate {
            ln!(
                t,
                "print: {} layers, {:.2} h, {:.1} g of {} on {}, {:.1} kJ ({:.4} kWh)",
                e.layers.len(),
                e.time_s / 3600.0,
                e.mass_g,
                e.material,
                e.printer,
                e.energy.total_j() / 1e3,
                e.energy_kwh
            );
        }
        // Not NAME.stl: run from the output folder, that would overwrite the
        // part the module imports.
        ln!(
            t,
            "render: openscad -o {} {}",
            shell_quote(&format!("{n}_render.stl")),
            shell_quote(&r.scad)
        );
        t
    })
}
