//! `energy`: a mesh and print settings through the model (Eq 27-28) or a
//! real slicer (`--slicer`), with the part fitted to the printer.

use crate::args::{print_flagged, PrintArgs};
use crate::gcode::{gcode_report, gcode_text, GcodeReport};
use crate::output::{emit, ln, warn};
use crate::scale::{warn_all, ScaleArgs};
use morphwatt::energy::gcode::GcodeOptions;
use morphwatt::energy::model::{self, Estimate};
use morphwatt::energy::orient::{self, Orient, Placement};
use morphwatt::energy::real_slicer::cura::FDMPRINTER;
use morphwatt::energy::real_slicer::{self, CuraEngine, PrusaSlicer, RealSlicer};
use morphwatt::mesh::Mesh;
use morphwatt::{Error, Result};
use serde::Serialize;
use std::cell::RefCell;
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
    // `--orient energy` estimates each candidate; the lowest one's estimate
    // is kept (the same rule as `orient::place`: strictly lower replaces),
    // so the chosen placement is not estimated a second time.
    let lowest: RefCell<Option<Estimate>> = RefCell::new(None);
    let energy_of = |placed: &Mesh| {
        let e = model::estimate(placed, &mat, &prn, &s)?;
        let j = e.energy.total_j();
        let mut low = lowest.borrow_mut();
        if low.as_ref().is_none_or(|l| j < l.energy.total_j()) {
            *low = Some(e);
        }
        Ok(j)
    };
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
    let e = match lowest.into_inner() {
        Some(e) if placement.energy_j.is_some() => e,
        _ => print_flagged(model::estimate(&m, &mat, &prn, &s)).map_err(mesh_error)?,
    };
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
