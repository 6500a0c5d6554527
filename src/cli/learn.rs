//! `train` and `predict`: the residual network over layer masks
//! (`learn::train`, `learn::predict`).

use crate::args::{print_flagged, PrintArgs};
use crate::output::{emit, ln, warn};
use crate::scale::ScaleArgs;
use morphwatt::energy::orient;
use morphwatt::learn::model::{Model, Shape};
use morphwatt::learn::predict::{self, Prediction};
use morphwatt::learn::store::Dataset;
use morphwatt::learn::train::{self, TrainReport, TrainSettings};
use morphwatt::{Error, Result};
use serde::Serialize;
use std::path::PathBuf;

/// Train the residual network (masks and scalars to per-layer energy and
/// time; MSE, Adam, early stopping on a held-out tenth of the samples) on
/// one or more data sets written by `dataset`, and save it as a
/// safetensors model file.
#[derive(clap::Args)]
pub struct TrainArgs {
    /// Data set directories (of one material, printer and mask frame).
    #[arg(required = true)]
    datasets: Vec<PathBuf>,
    /// The model file to write (safetensors).
    #[arg(long)]
    out: PathBuf,
    /// Most epochs; training stops earlier when the validation loss has
    /// not improved for --patience epochs.
    #[arg(long, default_value_t = TrainSettings::default().epochs)]
    epochs: usize,
    /// Seed of the weights, the split and the order.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Epochs without a better validation loss before stopping.
    #[arg(long, default_value_t = TrainSettings::default().patience)]
    patience: usize,
    /// Fraction of the samples held out for validation.
    #[arg(long, default_value_t = TrainSettings::default().validation)]
    validation: f64,
    /// Adam's step size.
    #[arg(long, default_value_t = TrainSettings::default().learning_rate)]
    learning_rate: f64,
    /// Layers per step.
    #[arg(long, default_value_t = TrainSettings::default().batch)]
    batch: usize,
    /// Channels of the two stages and units of the head, C1,C2,HIDDEN.
    #[arg(long, value_name = "C1,C2,H", default_value = "8,16,32")]
    shape: String,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct TrainOut<'a> {
    model: String,
    seconds: f64,
    #[serde(flatten)]
    report: &'a TrainReport,
}

pub fn run_train(a: &TrainArgs) -> Result<()> {
    let sizes: Vec<usize> = a
        .shape
        .split(',')
        .map(|t| t.trim().parse::<usize>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| Error::InvalidArgument(format!("--shape '{}': expected C1,C2,H", a.shape)))?;
    let [c1, c2, hidden] = sizes[..] else {
        return Err(Error::InvalidArgument(format!(
            "--shape '{}': expected three numbers C1,C2,H",
            a.shape
        )));
    };
    let settings = TrainSettings {
        epochs: a.epochs,
        seed: a.seed,
        batch: a.batch,
        learning_rate: a.learning_rate,
        validation: a.validation,
        patience: a.patience,
        shape: Shape { c1, c2, hidden },
    };
    let flags: crate::args::Flags = &[
        ("epochs", "--epochs"),
        ("batch", "--batch"),
        ("learning_rate", "--learning-rate"),
        ("validation", "--validation"),
    ];
    let sets: Vec<Dataset> = a
        .datasets
        .iter()
        .map(|d| Dataset::open(d))
        .collect::<Result<_>>()?;
    let t0 = std::time::Instant::now();
    let quiet = a.json;
    let mut progress = |e: usize, n: usize, tr: f64, va: f64| {
        if !quiet {
            eprintln!("epoch {e}/{n}: training MSE {tr:.5}, validation MSE {va:.5}");
        }
    };
    let (model, report) = train::train(&sets, &settings, &mut progress)
        .map_err(|e| crate::args::flagged(e, flags))?;
    model.save(&a.out)?;
    let out = TrainOut {
        model: a.out.display().to_string(),
        seconds: t0.elapsed().as_secs_f64(),
        report: &report,
    };
    emit(a.json, &out, || {
        let mut t = String::new();
        ln!(
            t,
            "{}: trained on {} layers of {} samples, {} epochs (best {}: validation MSE {:.5} of \
             the standardised labels, {} layers held out), {:.1} s",
            out.model,
            report.train_layers,
            report.train_samples,
            report.train_mse.len(),
            report.best_epoch,
            report.validation_mse[report.best_epoch.saturating_sub(1)],
            report.validation_layers,
            out.seconds
        );
        t
    })
}

/// Predict a print's per-layer energy (J) and time (s) with a model
/// trained by `train`: the mesh is placed and sliced as `energy` does,
/// each layer's mask and scalars go through the network, and the heat-up
/// comes from the printer model. Settings outside the training set's
/// bounds are predicted but flagged (`extrapolated`) with a warning.
#[derive(clap::Args)]
pub struct PredictArgs {
    /// Model file (safetensors, from `train`).
    model: PathBuf,
    /// Mesh file in mm (welded on load; must be closed).
    mesh: PathBuf,
    #[command(flatten)]
    print: PrintArgs,
    #[command(flatten)]
    scale: ScaleArgs,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct PredictOut<'a> {
    model: String,
    mesh: String,
    total_kj: f64,
    heat_up_kj: f64,
    time_s: f64,
    extrapolated: bool,
    warnings: &'a [String],
    settings: morphwatt::learn::family::Draw,
    layers: &'a [predict::LayerPrediction],
}

pub fn run_predict(a: &PredictArgs) -> Result<()> {
    let model = Model::load(&a.model)?;
    let mat = a.print.material()?;
    let prn = a.print.printer()?;
    let s = a.print.settings(&mat, false)?;
    let (m, _) = a.scale.load(&a.mesh)?;
    let (m, _, _) = orient::on_bed(&m, &prn)?;
    let p: Prediction =
        print_flagged(predict::predict(&model, &m, &mat, &prn, &s)).map_err(|e| match e {
            Error::InvalidMesh(msg) => Error::InvalidMesh(format!("{}: {msg}", a.mesh.display())),
            other => other,
        })?;
    for w in &p.warnings {
        warn(&format!("{}: extrapolating: {w}", a.model.display()));
    }
    let out = PredictOut {
        model: a.model.display().to_string(),
        mesh: a.mesh.display().to_string(),
        total_kj: p.total_j / 1e3,
        heat_up_kj: p.heat_up_j / 1e3,
        time_s: p.time_s,
        extrapolated: p.extrapolated,
        warnings: &p.warnings,
        settings: p.settings,
        layers: &p.layers,
    };
    emit(a.json, &out, || {
        let mut t = String::new();
        ln!(
            t,
            "{}: {:.1} kJ over {:.0} s predicted ({} layers; heat-up {:.1} kJ){}",
            out.mesh,
            out.total_kj,
            out.time_s,
            out.layers.len(),
            out.heat_up_kj,
            if out.extrapolated {
                ", extrapolated"
            } else {
                ""
            }
        );
        t
    })
}
