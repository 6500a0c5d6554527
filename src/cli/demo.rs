//! `demo`, the main job: a hand posed through a grasp, its grasp space, and
//! every pose sliced, masked and estimated, written as an HTML report
//! ([`morphwatt::demo`] does the work).

use crate::args::{flagged, Flags, PrintArgs, PRINT_FLAGS};
use crate::output::{emit, ln, warn};
use crate::scale::{with_flag, ScaleArgs};
use indicatif::{ProgressBar, ProgressStyle};
use morphwatt::demo::{self, DemoSettings};
use morphwatt::grasp::rig::Rig;
use morphwatt::{LoadOptions, Mesh, Result};
use std::path::PathBuf;

/// The main job: pose the bundled hand through a grasp, sweep its grasp
/// space, slice it with masks, infill and supports, estimate the energy of
/// every pose layer by layer, and write an HTML report with plots.
#[derive(clap::Args)]
pub struct DemoArgs {
    /// Folder for the report (index.html, PNG figures, report.json, the posed
    /// meshes as STL); created if missing.
    #[arg(long, default_value = "morphwatt-demo")]
    out: PathBuf,
    /// The rig preset the grasp sequence ends in.
    #[arg(long, default_value = "power")]
    preset: String,
    /// Poses after the open hand (the sequence has STEPS + 1 poses).
    #[arg(long, default_value_t = 4)]
    steps: usize,
    #[command(flatten)]
    print: PrintArgs,
    /// Side of the layer masks, pixels.
    #[arg(long, default_value_t = 96)]
    mask_resolution: usize,
    /// Your own hand mesh instead of the bundled one (needs --rig), in the
    /// rig's rest pose, frame and units.
    #[arg(long, requires = "rig")]
    mesh: Option<PathBuf>,
    /// The rig of --mesh (JSON, format morphwatt-rig).
    #[arg(long, requires = "mesh")]
    rig: Option<PathBuf>,
    #[command(flatten)]
    scale: ScaleArgs,
    /// Leave the palm's ellipsoid out of the grasp space.
    #[arg(long)]
    no_palm: bool,
    /// Print the report's figures as JSON on stdout.
    #[arg(long)]
    json: bool,
}

/// The fields of [`DemoSettings`] with a flag (the print settings' are
/// [`PRINT_FLAGS`]; `mask_layers` and `iterations` have none).
pub const DEMO_FLAGS: Flags = &[
    ("steps", "--steps"),
    ("scale", "--scale"),
    ("mask_resolution", "--mask-resolution"),
    ("include_palm", "--no-palm"),
];

pub fn run_demo(a: &DemoArgs) -> Result<()> {
    let table = [DEMO_FLAGS, PRINT_FLAGS].concat();
    let flag = |e| flagged(e, &table);
    let material = a.print.material()?;
    let printer = a.print.printer()?;
    let print = a.print.settings(&material, true)?;
    let mut s = DemoSettings::new(material, printer);
    s.preset = a.preset.clone();
    s.steps = a.steps;
    // The bundled rig is in metres (1000, the settings' default).
    if let Some(f) = a.scale.scale {
        s.scale = f;
    }
    s.print = print;
    s.mask_resolution = a.mask_resolution;
    s.include_palm = !a.no_palm;
    s.validate().map_err(flag)?;
    // Hidden when stderr is not a terminal (CI logs, pipes).
    let bar = ProgressBar::new(demo::step_count(&s) as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:30.cyan/blue} {pos}/{len} [{elapsed}] {msg}")
            .expect("a valid progress template")
            .progress_chars("=> "),
    );
    let mut progress = |p: demo::Progress| {
        bar.set_position(p.done as u64);
        bar.set_message(p.message);
    };
    let t0 = std::time::Instant::now();
    let result = match (&a.mesh, &a.rig) {
        (Some(m), Some(r)) => {
            let rig = Rig::load(r)?;
            s.scale = a.scale.factor(Some(&rig))?;
            let mesh = Mesh::load(m, LoadOptions { weld: true })?;
            demo::run(&mesh, rig, &m.display().to_string(), &s, &mut progress)
        }
        _ => demo::run_bundled(&s, &mut progress),
    };
    let d = match result {
        Ok(d) => d,
        Err(e) => {
            bar.abandon();
            return Err(flag(e));
        }
    };
    bar.set_message("writing the report");
    let w = demo::report::write(&d, &a.out)?;
    bar.finish_and_clear();
    // A pose that is implausible as a print (your own hand in other units than
    // its rig says, or larger than the bed): said once per kind.
    let mut said = Vec::new();
    for p in &d.poses {
        for w in &p.estimate.warnings {
            if !said.contains(&w.bit()) {
                said.push(w.bit());
                warn(&format!("pose t = {:.2}: {}", p.t, with_flag(w, s.scale)));
            }
        }
    }
    emit(a.json, &demo::report::to_json(&d), || {
        let mut t = String::new();
        for p in &d.poses {
            let e = &p.estimate;
            ln!(
                t,
                "t = {:.2}: {} layers, {:.2} h, {:.1} g, {:.1} kJ ({:.3} kWh)",
                p.t,
                p.layers,
                e.time_s / 3600.0,
                e.mass_g,
                e.energy.total_j() / 1e3,
                e.energy_kwh
            );
        }
        ln!(
            t,
            "grasp space: {:.1} cm3 over {} ellipsoids",
            d.space.volume_mm3 / 1e3,
            d.space.ellipsoids.len()
        );
        ln!(
            t,
            "report: {} ({:.1} s)",
            w.index.display(),
            t0.elapsed().as_secs_f64()
        );
        t
    })
}
