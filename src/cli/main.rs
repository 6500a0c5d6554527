//! The `morphwatt` command line: the subcommands, and the dispatch to their
//! handlers. Each family of subcommands has its own module (one `XArgs`
//! struct and one `run_x` handler per subcommand, its description on the
//! struct); the option groups they share are in [`args`], the one output
//! path (JSON or human text, quiet on a closed stdout) in [`output`].

mod args;
mod dataset;
mod demo;
mod energy;
mod features;
mod gcode;
mod grasp;
mod learn;
mod mesh;
mod morph;
mod output;
mod power;
mod scad;
mod scale;
mod slice;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "morphwatt",
    version,
    about = "Morph, slice and estimate the print energy of soft, biomimetic meshes"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

// The subcommands, in the order `morphwatt --help` lists them; each one's
// description is the doc comment of its `XArgs` struct (no `///` here: it
// would become the description of `morphwatt` itself).
#[derive(Subcommand)]
enum Cmd {
    Demo(demo::DemoArgs),
    Inspect(mesh::InspectArgs),
    Convert(mesh::ConvertArgs),
    Morph(morph::MorphArgs),
    Mvee(grasp::MveeArgs),
    Pose(morph::PoseArgs),
    GraspSpace(grasp::GraspSpaceArgs),
    Slice(slice::SliceArgs),
    LayerError(slice::LayerErrorArgs),
    Gcode(gcode::GcodeArgs),
    Energy(energy::EnergyArgs),
    Dataset(dataset::DatasetArgs),
    Train(learn::TrainArgs),
    Predict(learn::PredictArgs),
    Meter(power::MeterArgs),
    Integrate(power::IntegrateArgs),
    Generate(mesh::GenerateArgs),
    Fk(morph::FkArgs),
    Scad(scad::ScadArgs),
}

fn main() -> ExitCode {
    // candle reads RAYON_NUM_THREADS before each matrix product and, when it
    // is unset, re-reads /proc/cpuinfo every time: `predict` took 0.28 s on
    // the demo hand unset and 0.12 s set (docs/learn.md). Set it to rayon's
    // own default, before any thread starts.
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        let n = std::thread::available_parallelism().map_or(1, |n| n.get());
        std::env::set_var("RAYON_NUM_THREADS", n.to_string());
    }
    let cli = Cli::parse();
    match run(cli.cmd) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            output::error(&e.to_string());
            ExitCode::from(1)
        }
    }
}

fn run(cmd: Cmd) -> morphwatt::Result<()> {
    match cmd {
        Cmd::Demo(a) => demo::run_demo(&a),
        Cmd::Inspect(a) => mesh::run_inspect(&a),
        Cmd::Convert(a) => mesh::run_convert(&a),
        Cmd::Morph(a) => morph::run_morph(&a),
        Cmd::Mvee(a) => grasp::run_mvee(&a),
        Cmd::Pose(a) => morph::run_pose(&a),
        Cmd::GraspSpace(a) => grasp::run_grasp_space(&a),
        Cmd::Slice(a) => slice::run_slice(&a),
        Cmd::LayerError(a) => slice::run_layer_error(&a),
        Cmd::Gcode(a) => gcode::run_gcode(&a),
        Cmd::Energy(a) => energy::run_energy(&a),
        Cmd::Dataset(a) => dataset::run_dataset(&a),
        Cmd::Train(a) => learn::run_train(&a),
        Cmd::Predict(a) => learn::run_predict(&a),
        Cmd::Meter(a) => power::run_meter(&a),
        Cmd::Integrate(a) => power::run_integrate(&a),
        Cmd::Generate(a) => mesh::run_generate(&a),
        Cmd::Fk(a) => morph::run_fk(&a),
        Cmd::Scad(a) => scad::run_scad(&a),
    }
}
