//! Print estimates: `energy` (a mesh and print settings through the model,
//! Eq 27-28) and `gcode` (a slicer's G-code file through a firmware-style
//! planner and the printer power model).

use crate::args::{flagged, parse_temperature, print_flagged, Flags, PrintArgs};
use crate::output::{emit, ln, warn};
use crate::scale::{warn_all, ScaleArgs};
use morphwatt::energy::gcode::annotate::{annotate_file, AnnotateOptions};
use morphwatt::energy::gcode::save::{
    material_of_file, save_energy_file, Figures, Rule, SaveOptions, Saved,
};
use morphwatt::energy::gcode::{estimate_file, GcodeEstimate, GcodeOptions, Junction};
use morphwatt::energy::model::{self, Estimate};
use morphwatt::energy::orient::{self, Orient, Placement};
use morphwatt::energy::real_slicer::cura::FDMPRINTER;
use morphwatt::energy::real_slicer::{self, CuraEngine, PrusaSlicer, RealSlicer};
use morphwatt::energy::{BreakdownKj, J_PER_KWH};
use morphwatt::mesh::Mesh;
use morphwatt::{Error, Result};
use serde::Serialize;
use std::path::PathBuf;

/// Predict a print's time, filament and energy from a mesh (mm) and print
/// settings (Eq 27-28 and the printer power model): slices it, lays
/// perimeters, infill and optional supports, heats the bed and hot end, and
/// runs each layer; the energy is broken down into melting, heat-up, bed,
/// hot end, motion and idle, per layer and in total.
#[derive(clap::Args)]
pub struct EnergyArgs {
    /// Mesh file in mm (welded on load; must be closed).
    mesh: PathBuf,
    #[command(flatten)]
    print: PrintArgs,
    #[command(flatten)]
    scale: ScaleArgs,
    /// Who slices: the mesh model (`model`), PrusaSlicer's command line
    /// (`prusa`: these print settings over --config's file) or CuraEngine's
    /// (`cura`: these print settings over --definition's Cura definition);
    /// with a slicer, the report is `gcode`'s of the G-code it writes.
    #[arg(long, value_enum, default_value = "model")]
    slicer: SlicerArg,
    /// With --slicer prusa or cura: the slicer's executable [default:
    /// prusa-slicer, CuraEngine on the PATH].
    #[arg(long, value_name = "EXE")]
    slicer_path: Option<PathBuf>,
    /// With --slicer cura: the Cura printer definition the settings are
    /// passed over [default: fdmprinter.def.json in Cura's definitions
    /// directory, $MORPHWATT_CURA_DEFS or /usr/share/cura/resources/definitions].
    #[arg(long, value_name = "FILE.def.json")]
    definition: Option<PathBuf>,
    /// With --slicer prusa or cura: keep the G-code in this file.
    #[arg(long, value_name = "FILE.gcode")]
    keep_gcode: Option<PathBuf>,
    /// How the part is placed in the printer's build volume: `none` (as it
    /// is; refused when it does not fit), `fit` (as it is when it fits;
    /// otherwise turned about z when that fits, else the lowest orientation
    /// that fits with the least support volume), `energy` (the least
    /// estimated energy of the part as it is and the 4 best `fit`
    /// orientations).
    #[arg(long, value_enum, default_value = "fit")]
    orient: OrientArg,
    /// Write the mesh as it was placed (turned and set on the bed) to this
    /// file (STL, OBJ or OFF by its extension).
    #[arg(long, value_name = "FILE")]
    save_placed: Option<PathBuf>,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

/// `energy --orient`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum OrientArg {
    /// As it is; refused when it does not fit.
    None,
    /// As it is when it fits, else the best-scored orientation that fits.
    Fit,
    /// The least estimated energy among the part as it is and the best
    /// `fit` candidates.
    Energy,
}

impl OrientArg {
    fn mode(self) -> Orient {
        match self {
            OrientArg::None => Orient::None,
            OrientArg::Fit => Orient::Fit,
            OrientArg::Energy => Orient::Energy,
        }
    }
}

/// `energy --slicer`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum SlicerArg {
    /// The mesh model (`energy::model`).
    Model,
    /// PrusaSlicer's command line, then the G-code estimate.
    Prusa,
    /// CuraEngine's command line, then the G-code estimate.
    Cura,
}

/// What `energy --slicer prusa|cura` reports: `gcode`'s report of the
/// G-code the slicer wrote for the mesh.
#[derive(Serialize)]
struct RealSliceReport {
    mesh: String,
    backend: &'static str,
    gcode: Option<String>,
    placement: Placement,
    #[serde(flatten)]
    report: GcodeReport,
}

/// What `energy` reports: the mesh and the model's estimate as it is
/// (energies in kJ).
#[derive(Serialize)]
struct EnergyReport<'a> {
    mesh: String,
    placement: Placement,
    #[serde(flatten)]
    estimate: &'a Estimate,
}

pub fn run_energy(a: &EnergyArgs) -> Result<()> {
    let mat = a.print.material()?;
    let prn = a.print.printer()?;
    let s = a.print.settings(&mat, false)?;
    let (m, scale) = a.scale.load(&a.mesh)?;
    if a.slicer == SlicerArg::Model && (a.keep_gcode.is_some() || a.slicer_path.is_some()) {
        return Err(Error::InvalidArgument(
            "--keep-gcode and --slicer-path go with --slicer prusa or --slicer cura".into(),
        ));
    }
    if a.slicer != SlicerArg::Cura && a.definition.is_some() {
        return Err(Error::InvalidArgument(
            "--definition (a Cura definition) goes with --slicer cura".into(),
        ));
    }
    if a.slicer != SlicerArg::Model && a.print.heat_order.is_some() {
        return Err(Error::InvalidArgument(
            "--heat-order goes with the mesh model: a real slicer heats as its start G-code says (start_gcode in --config)".into(),
        ));
    }
    let mesh_error = |e| match e {
        // The file, and where to see the defects one by one.
        Error::InvalidMesh(msg) => Error::InvalidMesh(format!(
            "{}: {msg}. `morphwatt inspect {}` lists the mesh's defects",
            a.mesh.display(),
            a.mesh.display()
        )),
        other => other,
    };
    let energy_of =
        |placed: &Mesh| model::estimate(placed, &mat, &prn, &s).map(|e| e.energy.total_j());
    let (m, placement) = orient::place(&m, &prn, a.orient.mode(), &energy_of)
        .map_err(|e| orient_error(e, &a.mesh))
        .map_err(mesh_error)?;
    if let Some(p) = &a.save_placed {
        m.save(p, None)?;
    }
    if placement.moved {
        eprintln!("{}", placed_text(&a.mesh, &placement));
    }
    let slicer = match a.slicer {
        SlicerArg::Model => None,
        SlicerArg::Prusa => Some(RealSlicer::Prusa(PrusaSlicer {
            config: a.print.config.clone(),
            ..PrusaSlicer::default()
        })),
        SlicerArg::Cura => Some(RealSlicer::Cura(CuraEngine {
            definition: a.definition.clone(),
            ..CuraEngine::default()
        })),
    };
    if let Some(mut slicer) = slicer {
        if let Some(p) = &a.slicer_path {
            match &mut slicer {
                RealSlicer::Prusa(x) => x.executable = p.clone(),
                RealSlicer::Cura(x) => x.executable = p.clone(),
            }
        }
        return run_energy_slicer(a, &m, placement, &mat, &prn, &s, &slicer);
    }
    let e = print_flagged(model::estimate(&m, &mat, &prn, &s)).map_err(mesh_error)?;
    warn_all(&a.mesh, &e.warnings, scale);
    let r = EnergyReport {
        mesh: a.mesh.display().to_string(),
        placement,
        estimate: &e,
    };
    emit(a.json, &r, || energy_text(&r))
}

/// `energy --slicer prusa|cura`: the slicer slices, the G-code estimate
/// prices.
fn run_energy_slicer(
    a: &EnergyArgs,
    m: &morphwatt::mesh::Mesh,
    placement: Placement,
    mat: &morphwatt::energy::material::Material,
    prn: &morphwatt::energy::printer::Printer,
    s: &morphwatt::energy::model::PrintSettings,
    slicer: &RealSlicer,
) -> Result<()> {
    let t0 = std::time::Instant::now();
    let exe = slicer.executable();
    let e = print_flagged(real_slicer::estimate(
        m,
        mat,
        prn,
        s,
        slicer,
        a.keep_gcode.as_deref(),
    ))
    .map_err(|e| match e {
        // The slicer itself, or Cura's definitions: say which flag names it.
        Error::Io { path, source } if path == exe => Error::Io {
            path,
            source: std::io::Error::new(
                source.kind(),
                format!("{source} (--slicer-path EXE names the executable)"),
            ),
        },
        Error::Io { path, source }
            if a.slicer == SlicerArg::Cura
                && source.kind() == std::io::ErrorKind::NotFound
                && path.file_name().is_some_and(|n| n == FDMPRINTER) =>
        {
            Error::Io {
                path,
                source: std::io::Error::new(
                    source.kind(),
                    format!("{source} (--definition FILE.def.json names a printer definition)"),
                ),
            }
        }
        other => other,
    })?;
    let elapsed = t0.elapsed().as_secs_f64();
    for w in &e.warnings {
        warn(w);
    }
    let opts = GcodeOptions::new(prn.clone(), mat.clone(), s.ambient_k);
    let file = match &a.keep_gcode {
        Some(p) => p.display().to_string(),
        None => format!("{} (sliced by {})", a.mesh.display(), exe.display()),
    };
    let r = RealSliceReport {
        mesh: a.mesh.display().to_string(),
        backend: slicer.name(),
        gcode: a.keep_gcode.as_ref().map(|p| p.display().to_string()),
        placement,
        report: gcode_report(file, &opts, &e, s.price_per_kwh, elapsed, None),
    };
    emit(a.json, &r, || gcode_text(&r.report, &e, s.price_per_kwh))
}

/// The build-volume errors of `--orient` with the file and the flag that
/// changes the placement.
fn orient_error(e: Error, mesh: &std::path::Path) -> Error {
    match e {
        Error::InvalidSetting {
            setting: "orient",
            message,
        } => Error::InvalidArgument(format!(
            "{}: {message}; --orient fit turns it",
            mesh.display()
        )),
        Error::InvalidSetting {
            setting: "printer",
            message,
        } => Error::InvalidArgument(format!(
            "{}: {message}; a larger --printer, or a --scale, would",
            mesh.display()
        )),
        other => other,
    }
}

/// One line on stderr saying how the part was turned to fit.
fn placed_text(mesh: &std::path::Path, p: &Placement) -> String {
    let d = p.down;
    let mut t = format!(
        "note: {}: placed by --orient {}: turned with its ({:.3}, {:.3}, {:.3}) side down and {:.1} degrees about z, {:.1} x {:.1} x {:.1} mm in the {:.0} x {:.0} x {:.0} mm build volume ({} of {} orientations tried fit)",
        mesh.display(),
        p.mode,
        d[0], d[1], d[2],
        p.turn_deg,
        p.size_mm[0], p.size_mm[1], p.size_mm[2],
        p.build_volume_mm[0], p.build_volume_mm[1], p.build_volume_mm[2],
        p.fitting,
        p.candidates
    );
    if let Some(e) = p.energy_j {
        t.push_str(&format!(", estimated {:.1} kJ", e / 1e3));
    }
    t
}

fn energy_text(r: &EnergyReport) -> String {
    let e = r.estimate;
    let b = &e.energy;
    let total = b.total_j();
    let pct = |x: f64| if total > 0.0 { 100.0 * x / total } else { 0.0 };
    let mut t = String::new();
    ln!(
        t,
        "{}: {} on {}, {} layers",
        r.mesh,
        e.material,
        e.printer,
        e.layers.len()
    );
    ln!(
        t,
        "time {:.0} s ({:.2} h; heat-up {:.0} s, {}), filament {:.0} mm, {:.2} g",
        e.time_s,
        e.time_s / 3600.0,
        e.heat_up_s,
        e.heat_order.name(),
        e.filament_mm,
        e.mass_g
    );
    for (name, j) in [
        ("melting", b.melting_j),
        ("heat-up", b.heat_up_j),
        ("bed", b.bed_j),
        ("hot end", b.hot_end_j),
        ("motion", b.motion_j),
        ("idle", b.idle_j),
    ] {
        ln!(t, "  {name:<8} {:>10.1} kJ  {:>5.1} %", j / 1e3, pct(j));
    }
    ln!(
        t,
        "  total    {:>10.1} kJ = {:.4} kWh, mean {:.1} W, cost {:.4}",
        total / 1e3,
        e.energy_kwh,
        e.mean_power_w,
        e.cost
    );
    t
}

/// Estimate a G-code file from any slicer (PrusaSlicer, Cura, OrcaSlicer,
/// Slic3r): print time with firmware-style motion planning (acceleration,
/// jerk, look-ahead), filament length and mass, and energy (heaters,
/// motors, electronics, melting) in total and per layer; beside the
/// slicer's own time estimate. Streams the file.
#[derive(clap::Args)]
pub struct GcodeArgs {
    /// G-code file.
    file: PathBuf,
    /// Printer profile: built-in name (mk3s, cr10, corexy) or a JSON file.
    #[arg(long, default_value = "mk3s")]
    printer: String,
    /// Filament material: built-in name (pla, petg, abs, tpu) or a JSON file.
    /// Default pla; with --save-energy, the file's own filament_type when it
    /// names one of them.
    #[arg(long)]
    material: Option<String>,
    /// Ambient temperature: kelvin, or Celsius with a C (default 22C).
    #[arg(long, value_parser = parse_temperature)]
    ambient: Option<f64>,
    /// Rewrite FILE in place with energy comments: one per layer, a summary
    /// block (`; morphwatt energy_kwh = ...`); an earlier annotation is
    /// replaced, every other byte kept. Atomic. As a PrusaSlicer /
    /// SuperSlicer / OrcaSlicer post-processing script: `morphwatt gcode
    /// --annotate` (the slicer appends the path; SLIC3R_PP_OUTPUT_NAME names
    /// the file in the summary).
    #[arg(long)]
    annotate: bool,
    /// With --annotate: an M117 display message per layer with the energy
    /// so far.
    #[arg(long, requires = "annotate")]
    m117: bool,
    /// Rewrite FILE in place with energy-saving rules, comma-separated and
    /// applied in that order: bed-off-after[:N] (bed off after N layers,
    /// default 3; refused for PETG and ABS), bed-min-after[:N] (bed at the
    /// material's minimum after N layers, default 1), heat-together (bed and
    /// hot end heat at once). Prints each rule's saving, before and after,
    /// from the same estimate. Atomic; every changed or added line is tagged
    /// `; morphwatt save-energy <rule>`, and a second run replaces the first.
    #[arg(long, value_name = "RULES")]
    save_energy: Option<String>,
    /// With --save-energy: print the savings, write nothing.
    #[arg(long, requires = "save_energy", conflicts_with = "annotate")]
    dry_run: bool,
    /// Electricity price per kWh, for the cost line.
    #[arg(long, default_value_t = 0.30)]
    price: f64,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

/// The settings fields `gcode`'s errors name, and their flags.
pub const GCODE_FLAGS: Flags = &[
    ("ambient_k", "--ambient"),
    ("price_per_kwh", "--price"),
    ("rules", "--save-energy"),
    ("material", "--material"),
];

/// What `gcode --annotate` changed in the file.
#[derive(Serialize)]
struct AnnotateReport {
    added_lines: usize,
    replaced_lines: usize,
    bytes_before: u64,
    bytes_after: u64,
}

/// One layer of the `gcode` JSON: its z (null when it extrudes nothing),
/// time (s), filament (mm) and energy (kJ).
#[derive(Serialize)]
struct GcodeLayerReport {
    index: usize,
    z: Option<f64>,
    time_s: f64,
    filament_mm: f64,
    energy_kj: f64,
}

/// What `gcode` reports.
#[derive(Serialize)]
struct GcodeReport {
    file: String,
    printer: String,
    material: String,
    slicer: &'static str,
    junction: Junction,
    time_s: f64,
    heat_wait_s: f64,
    slicer_time_s: Option<f64>,
    slicer_filament_mm: Option<f64>,
    filament_mm: f64,
    volume_mm3: f64,
    mass_g: f64,
    filament_diameter_mm: f64,
    density_kg_m3: f64,
    energy_kj: BreakdownKj,
    energy_kwh: f64,
    cost: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    annotated: Option<AnnotateReport>,
    layers: Vec<GcodeLayerReport>,
    lines: u64,
    moves: u64,
    unknown_words: u64,
    truncated: bool,
    warnings: Vec<String>,
    elapsed_s: f64,
}

pub fn run_gcode(a: &GcodeArgs) -> Result<()> {
    let mut opts = GcodeOptions::named(&a.printer, a.material.as_deref().unwrap_or("pla"))?;
    if let Some(k) = a.ambient {
        opts.ambient_k = k;
    }
    let ao = AnnotateOptions {
        estimate: opts.clone(),
        price_per_kwh: a.price,
        m117: a.m117,
        output_name: std::env::var("SLIC3R_PP_OUTPUT_NAME").ok(),
    };
    // The price is checked for both (the cost line), before any reading.
    print_flagged(ao.validate())?;
    if let Some(spec) = &a.save_energy {
        return run_save_energy(a, spec, opts, &ao);
    }
    let t0 = std::time::Instant::now();
    let (e, annotated) = if a.annotate {
        let done = print_flagged(annotate_file(&a.file, &ao))?;
        let r = AnnotateReport {
            added_lines: done.added_lines,
            replaced_lines: done.replaced_lines,
            bytes_before: done.bytes_before,
            bytes_after: done.bytes_after,
        };
        (done.estimate, Some(r))
    } else {
        (estimate_file(&a.file, &opts)?, None)
    };
    let elapsed = t0.elapsed().as_secs_f64();
    for w in &e.warnings {
        warn(w);
    }
    let r = gcode_report(
        a.file.display().to_string(),
        &opts,
        &e,
        a.price,
        elapsed,
        annotated,
    );
    emit(a.json, &r, || gcode_text(&r, &e, a.price))
}

/// The `gcode` summary of `r` (`e` its estimate).
fn gcode_text(r: &GcodeReport, e: &GcodeEstimate, price: f64) -> String {
    let hms = |t: f64| {
        let s = t.round() as u64;
        format!("{}h {:02}m {:02}s", s / 3600, s / 60 % 60, s % 60)
    };
    let mut t = String::new();
    ln!(
        t,
        "file        {} ({}, {} lines)",
        r.file,
        r.slicer,
        r.lines
    );
    match r.slicer_time_s {
        Some(s) => ln!(
            t,
            "time        {} ({:.1} s; slicer says {}, {:+.2}%)",
            hms(r.time_s),
            r.time_s,
            hms(s),
            (r.time_s - s) / s * 100.0
        ),
        None => ln!(t, "time        {} ({:.1} s)", hms(r.time_s), r.time_s),
    }
    ln!(t, "heat wait   {:.1} s", r.heat_wait_s);
    match r.slicer_filament_mm {
        Some(f) => ln!(
            t,
            "filament    {:.1} mm ({:.2} g of {}; slicer says {:.1} mm, {:+.2}%)",
            r.filament_mm,
            r.mass_g,
            r.material,
            f,
            (r.filament_mm - f) / f * 100.0
        ),
        None => ln!(
            t,
            "filament    {:.1} mm ({:.2} g of {})",
            r.filament_mm,
            r.mass_g,
            r.material
        ),
    }
    let b = &e.energy;
    ln!(
        t,
        "energy      {:.1} kJ ({:.4} kWh): heaters {:.1} (heat-up {:.1}, bed {:.1}, hot end {:.1}), melting {:.2}, motion {:.1}, idle {:.1} kJ",
        b.total_j() / 1e3,
        b.total_j() / J_PER_KWH,
        b.heaters_j() / 1e3,
        b.heat_up_j / 1e3,
        b.bed_j / 1e3,
        b.hot_end_j / 1e3,
        b.melting_j / 1e3,
        b.motion_j / 1e3,
        b.idle_j / 1e3
    );
    ln!(
        t,
        "layers      {}; moves {}; unknown words {}{}",
        r.layers.len(),
        r.moves,
        r.unknown_words,
        if r.truncated { "; TRUNCATED" } else { "" }
    );
    ln!(t, "cost        {:.4} (at {} per kWh)", r.cost, price);
    if let Some(x) = &r.annotated {
        ln!(
            t,
            "annotated   {}: {} lines added{}",
            r.file,
            x.added_lines,
            if x.replaced_lines > 0 {
                format!(", {} of an earlier annotation replaced", x.replaced_lines)
            } else {
                String::new()
            }
        );
    }
    t
}

/// The `gcode` report of estimate `e` of `file`.
fn gcode_report(
    file: String,
    opts: &GcodeOptions,
    e: &GcodeEstimate,
    price: f64,
    elapsed_s: f64,
    annotated: Option<AnnotateReport>,
) -> GcodeReport {
    GcodeReport {
        file,
        printer: opts.printer.name.clone(),
        material: opts.material.name.clone(),
        slicer: e.slicer.name(),
        junction: e.junction,
        time_s: e.time_s,
        heat_wait_s: e.heat_wait_s,
        slicer_time_s: e.slicer_time_s,
        slicer_filament_mm: e.slicer_filament_mm,
        filament_mm: e.filament_mm,
        volume_mm3: e.volume_mm3,
        mass_g: e.mass_g,
        filament_diameter_mm: e.filament_diameter_mm,
        density_kg_m3: e.density_kg_m3,
        energy_kj: e.energy.to_kj(),
        energy_kwh: e.energy.total_j() / J_PER_KWH,
        cost: e.energy.total_j() / J_PER_KWH * price,
        annotated,
        layers: e
            .layers
            .iter()
            .map(|l| GcodeLayerReport {
                index: l.index,
                z: l.z.is_finite().then_some(l.z),
                time_s: l.time_s,
                filament_mm: l.filament_mm,
                energy_kj: l.energy.total_j() / 1e3,
            })
            .collect(),
        lines: e.lines,
        moves: e.moves,
        unknown_words: e.unknown_words,
        truncated: e.truncated,
        warnings: e.warnings.clone(),
        elapsed_s,
    }
}

/// Figures of one estimate in the `gcode --save-energy` JSON.
#[derive(Serialize)]
struct FiguresReport {
    energy_kj: BreakdownKj,
    energy_kwh: f64,
    time_s: f64,
    heat_wait_s: f64,
}

impl FiguresReport {
    fn of(f: &Figures) -> Self {
        FiguresReport {
            energy_kj: f.energy.to_kj(),
            energy_kwh: f.energy.total_j() / J_PER_KWH,
            time_s: f.time_s,
            heat_wait_s: f.heat_wait_s,
        }
    }
}

/// What a rule (or all of them) saves: before - after.
#[derive(Serialize)]
struct SavingReport {
    energy_kj: f64,
    energy_kwh: f64,
    percent: f64,
    time_s: f64,
    heat_wait_s: f64,
}

impl SavingReport {
    fn of(before: &Figures, after: &Figures) -> Self {
        let (b, a) = (before.energy.total_j(), after.energy.total_j());
        SavingReport {
            energy_kj: (b - a) / 1e3,
            energy_kwh: (b - a) / J_PER_KWH,
            percent: if b > 0.0 { (b - a) / b * 100.0 } else { 0.0 },
            time_s: before.time_s - after.time_s,
            heat_wait_s: before.heat_wait_s - after.heat_wait_s,
        }
    }
}

/// One rule of the `gcode --save-energy` report.
#[derive(Serialize)]
struct RuleReport {
    rule: String,
    applied: bool,
    note: String,
    changed_lines: usize,
    inserted_lines: usize,
    before: FiguresReport,
    after: FiguresReport,
    saving: SavingReport,
}

/// All rules together.
#[derive(Serialize)]
struct TotalReport {
    before: FiguresReport,
    after: FiguresReport,
    saving: SavingReport,
    cost_before: f64,
    cost_after: f64,
}

/// What `gcode --save-energy` reports.
#[derive(Serialize)]
struct SaveReport {
    file: String,
    printer: String,
    material: String,
    dry_run: bool,
    written: bool,
    reverted_lines: usize,
    bytes_before: u64,
    bytes_after: u64,
    rules: Vec<RuleReport>,
    total: TotalReport,
    #[serde(skip_serializing_if = "Option::is_none")]
    annotated: Option<AnnotateReport>,
    warnings: Vec<String>,
    elapsed_s: f64,
}

/// `gcode --save-energy RULES` (then `--annotate`, if asked, on the
/// result).
fn run_save_energy(
    a: &GcodeArgs,
    spec: &str,
    mut opts: GcodeOptions,
    ao: &AnnotateOptions,
) -> Result<()> {
    let rules = Rule::parse_list(spec).map_err(|e| flagged(e, GCODE_FLAGS))?;
    if a.material.is_none() {
        if let Some(m) = material_of_file(&a.file)? {
            opts.material = m;
        }
    }
    let ao = &AnnotateOptions {
        estimate: opts.clone(),
        ..ao.clone()
    };
    let so = SaveOptions {
        estimate: opts.clone(),
        rules,
        dry_run: a.dry_run,
    };
    let t0 = std::time::Instant::now();
    let saved = save_energy_file(&a.file, &so).map_err(|e| flagged(e, GCODE_FLAGS))?;
    let annotated = if a.annotate {
        let done = print_flagged(annotate_file(&a.file, ao))?;
        Some(AnnotateReport {
            added_lines: done.added_lines,
            replaced_lines: done.replaced_lines,
            bytes_before: done.bytes_before,
            bytes_after: done.bytes_after,
        })
    } else {
        None
    };
    for w in &saved.after.warnings {
        warn(w);
    }
    let r = save_report(a, &opts, &saved, annotated, t0.elapsed().as_secs_f64());
    emit(a.json, &r, || save_text(&r))
}

fn save_report(
    a: &GcodeArgs,
    opts: &GcodeOptions,
    s: &Saved,
    annotated: Option<AnnotateReport>,
    elapsed_s: f64,
) -> SaveReport {
    let before = Figures {
        energy: s.before.energy,
        time_s: s.before.time_s,
        heat_wait_s: s.before.heat_wait_s,
    };
    let after = Figures {
        energy: s.after.energy,
        time_s: s.after.time_s,
        heat_wait_s: s.after.heat_wait_s,
    };
    let kwh = |f: &Figures| f.energy.total_j() / J_PER_KWH;
    SaveReport {
        file: a.file.display().to_string(),
        printer: opts.printer.name.clone(),
        material: opts.material.name.clone(),
        dry_run: a.dry_run,
        written: s.written,
        reverted_lines: s.reverted_lines,
        bytes_before: s.bytes_before,
        bytes_after: s.bytes_after,
        rules: s
            .rules
            .iter()
            .map(|o| RuleReport {
                rule: o.rule.to_string(),
                applied: o.applied,
                note: o.note.clone(),
                changed_lines: o.changed_lines,
                inserted_lines: o.inserted_lines,
                before: FiguresReport::of(&o.before),
                after: FiguresReport::of(&o.after),
                saving: SavingReport::of(&o.before, &o.after),
            })
            .collect(),
        total: TotalReport {
            before: FiguresReport::of(&before),
            after: FiguresReport::of(&after),
            saving: SavingReport::of(&before, &after),
            cost_before: kwh(&before) * a.price,
            cost_after: kwh(&after) * a.price,
        },
        annotated,
        warnings: s.after.warnings.clone(),
        elapsed_s,
    }
}

/// The `gcode --save-energy` summary of `r`.
fn save_text(r: &SaveReport) -> String {
    let hms = |t: f64| {
        let s = t.round() as u64;
        format!("{}h {:02}m {:02}s", s / 3600, s / 60 % 60, s % 60)
    };
    let line = |name: &str, b: &FiguresReport, a: &FiguresReport, s: &SavingReport| {
        format!(
            "{name:<18} {:>9.1} -> {:>9.1} kJ  saves {:>7.1} kJ ({:>5.1} %, {:.4} kWh); time {} -> {}",
            b.energy_kj.total,
            a.energy_kj.total,
            s.energy_kj,
            s.percent,
            s.energy_kwh,
            hms(b.time_s + b.heat_wait_s),
            hms(a.time_s + a.heat_wait_s)
        )
    };
    let mut t = String::new();
    ln!(
        t,
        "save-energy {} ({} on {}; time with heater waits)",
        r.file,
        r.material,
        r.printer
    );
    for x in &r.rules {
        ln!(t, "{}", line(&x.rule, &x.before, &x.after, &x.saving));
        ln!(t, "{:<18} {}", "", x.note);
    }
    ln!(
        t,
        "{}",
        line("total", &r.total.before, &r.total.after, &r.total.saving)
    );
    ln!(
        t,
        "{:<18} cost {:.4} -> {:.4}",
        "",
        r.total.cost_before,
        r.total.cost_after
    );
    let (changed, inserted): (usize, usize) = r.rules.iter().fold((0, 0), |(c, i), x| {
        (c + x.changed_lines, i + x.inserted_lines)
    });
    let undone = if r.reverted_lines > 0 {
        format!(
            " ({} lines of an earlier run undone first)",
            r.reverted_lines
        )
    } else {
        String::new()
    };
    if r.dry_run {
        ln!(t, "dry run     nothing written");
    } else if r.written {
        ln!(
            t,
            "written     {}: {changed} line(s) changed, {inserted} added{undone}",
            r.file
        );
    } else {
        ln!(
            t,
            "unchanged   {}: it already is what these rules make of it",
            r.file
        );
    }
    if let Some(x) = &r.annotated {
        ln!(t, "annotated   {}: {} lines added", r.file, x.added_lines);
    }
    t
}
