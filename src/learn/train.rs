//! Training the network of [`crate::learn::model`] on data sets: the MSE
//! of the standardised energy and time (Eq 36), minimised by Adam (Eq 37's
//! gradient descent with per-weight steps), with a validation split by
//! sample and early stopping.
//!
//! * Split: the samples (poses with their settings, never single layers,
//!   so no pose is on both sides) are shuffled by the seed and a fraction
//!   held out for validation.
//! * Each epoch visits the training layers in a seeded order, in batches;
//!   after it, the validation MSE is measured. The weights of the best
//!   epoch are kept; training stops after `patience` epochs without a
//!   better one.
//! * Reproducible: the weights are drawn and the layers ordered from
//!   ChaCha8 streams of the seed, so one seed gives the same weights.

use crate::learn::family::Ranges;
use crate::learn::layers::SCALAR_COUNT;
use crate::learn::model::{self, Batch, Meta, Model, Shape, Standard};
use crate::learn::store::{self, Dataset, LABELS};
use crate::{Error, Result};
use candle_core::{Device, Tensor};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use serde::Serialize;

/// How to train.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrainSettings {
    /// Most epochs (passes over the training layers).
    pub epochs: usize,
    /// Seed of the weights, the split and the order.
    pub seed: u64,
    /// Layers per step.
    pub batch: usize,
    /// Adam's step size.
    pub learning_rate: f64,
    /// Fraction of the samples held out for validation (0 to 0.5).
    pub validation: f64,
    /// Epochs without a better validation loss before stopping.
    pub patience: usize,
    /// The network's sizes.
    pub shape: Shape,
}

impl Default for TrainSettings {
    /// 15 epochs at most (about 9 minutes on 2 cores for a 200-pose family
    /// of the demo hand), batches of 64, step 2e-3, a tenth held out, a
    /// patience of 4: the default model.
    fn default() -> Self {
        TrainSettings {
            epochs: 15,
            seed: 1,
            batch: 64,
            learning_rate: 2e-3,
            validation: 0.1,
            patience: 4,
            shape: Shape::default(),
        }
    }
}

impl TrainSettings {
    /// Check each setting; the error names the field.
    pub fn validate(&self) -> Result<()> {
        if self.epochs == 0 || self.epochs > 100_000 {
            return Err(Error::setting(
                "epochs",
                format!("{} epochs: 1 to 100000", self.epochs),
            ));
        }
        if self.batch == 0 || self.batch > 65536 {
            return Err(Error::setting(
                "batch",
                format!("batches of {}: 1 to 65536", self.batch),
            ));
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0 && self.learning_rate < 1.0)
        {
            return Err(Error::setting(
                "learning_rate",
                format!("learning rate {} must be in (0, 1)", self.learning_rate),
            ));
        }
        if !(self.validation.is_finite() && (0.0..=0.5).contains(&self.validation)) {
            return Err(Error::setting(
                "validation",
                format!("validation fraction {} must be 0 to 0.5", self.validation),
            ));
        }
        Ok(())
    }
}

/// What training did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrainReport {
    /// Samples and layers trained on.
    pub train_samples: usize,
    /// Training layers.
    pub train_layers: usize,
    /// Samples held out.
    pub validation_samples: usize,
    /// Held-out layers.
    pub validation_layers: usize,
    /// The training loss of each epoch (standardised MSE).
    pub train_mse: Vec<f64>,
    /// The validation loss after each epoch (the training loss when
    /// nothing is held out).
    pub validation_mse: Vec<f64>,
    /// The epoch whose weights were kept (from 1).
    pub best_epoch: usize,
}

/// The layers of some samples, in memory.
#[derive(Default)]
struct Layers {
    masks: Vec<u8>,
    scalars: Vec<f32>,
    labels: Vec<f64>,
}

impl Layers {
    fn count(&self) -> usize {
        self.labels.len() / LABELS.len()
    }
}

fn candle(e: candle_core::Error) -> Error {
    Error::Internal(format!("candle: {e}"))
}

/// The mean squared error of the model on `layers` (standardised), in
/// batches.
fn mse(model: &Model, x: &Layers, norm: &Standard) -> Result<f64> {
    let per = model.meta.frame.resolution.pow(2);
    let n = x.count();
    let mut sum = 0.0;
    for start in (0..n).step_by(1024) {
        let end = (start + 1024).min(n);
        let (m, s, _) = model.tensors(&Batch {
            resolution: model.meta.frame.resolution,
            masks: &x.masks[start * per..end * per],
            scalars: &x.scalars[start * SCALAR_COUNT..end * SCALAR_COUNT],
        })?;
        let y = model.forward(&m, &s)?.to_vec2::<f32>().map_err(candle)?;
        for (k, row) in y.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                let t = (x.labels[(start + k) * LABELS.len() + j] - norm.mean[j]) / norm.std[j];
                sum += (v as f64 - t).powi(2);
            }
        }
    }
    Ok(sum / (n * LABELS.len()).max(1) as f64)
}

/// Train a model on `sets` (one family or several of one material,
/// printer, fixed settings and mask frame), calling `progress(epoch,
/// epochs, train_mse, validation_mse)` after each epoch.
///
/// Errors: no data sets, sets that differ in frame, material, printer or
/// fixed settings (named), fewer than 2 samples with a validation split,
/// a corrupted file (named), invalid settings (the field named).
pub fn train(
    sets: &[Dataset],
    settings: &TrainSettings,
    progress: &mut dyn FnMut(usize, usize, f64, f64),
) -> Result<(Model, TrainReport)> {
    settings.validate()?;
    let first = sets
        .first()
        .ok_or_else(|| Error::InvalidArgument("no data set to train on".into()))?;
    let m0 = &first.manifest;
    let mut ranges: Ranges = m0.ranges;
    for d in sets {
        let m = &d.manifest;
        for (what, same) in [
            ("mask frame", m.frame == m0.frame),
            ("material", m.material == m0.material),
            ("printer", m.printer == m0.printer),
            (
                "fixed print settings",
                m.settings_sha256 == m0.settings_sha256,
            ),
        ] {
            if !same {
                return Err(Error::InvalidArgument(format!(
                    "{} and {} differ in their {what}: a model trains on one",
                    first.dir.display(),
                    d.dir.display()
                )));
            }
        }
        let widen = |a: &mut [f64; 2], b: [f64; 2]| *a = [a[0].min(b[0]), a[1].max(b[1])];
        widen(&mut ranges.nozzle_temp_k, m.ranges.nozzle_temp_k);
        widen(&mut ranges.temp_gradient_k_mm, m.ranges.temp_gradient_k_mm);
        widen(&mut ranges.speed_factor, m.ranges.speed_factor);
        widen(&mut ranges.layer_height_mm, m.ranges.layer_height_mm);
    }
    let mut samples: Vec<(usize, usize)> = sets
        .iter()
        .enumerate()
        .flat_map(|(d, s)| (0..s.manifest.samples.len()).map(move |k| (d, k)))
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
    rng.set_stream(1);
    shuffle(&mut samples, &mut rng);
    let held = (settings.validation * samples.len() as f64).round() as usize;
    let held = if settings.validation > 0.0 {
        held.max(1)
    } else {
        0
    };
    if held >= samples.len() {
        return Err(Error::InvalidArgument(format!(
            "{} samples cannot be split into training and validation: give more, or \
             --validation 0",
            samples.len()
        )));
    }
    let (val_ids, train_ids) = samples.split_at(held);
    let gather = |ids: &[(usize, usize)]| -> Result<Layers> {
        let mut x = Layers::default();
        let mut ids = ids.to_vec();
        ids.sort();
        for (d, k) in ids {
            let a = sets[d].sample(k)?;
            x.masks.extend(a.masks);
            x.scalars.extend(a.scalars);
            x.labels.extend(a.labels);
        }
        Ok(x)
    };
    let train_x = gather(train_ids)?;
    let val_x = gather(val_ids)?;
    let scalar_norm = Standard::fit(train_x.scalars.iter().map(|&v| v as f64), SCALAR_COUNT);
    let label_norm = Standard::fit(train_x.labels.iter().copied(), LABELS.len());
    let meta = Meta {
        format: model::FORMAT.into(),
        architecture: model::ARCHITECTURE.into(),
        architecture_version: model::ARCHITECTURE_VERSION,
        shape: settings.shape,
        frame: m0.frame,
        scalars: m0.scalars.clone(),
        labels: m0.labels.clone(),
        scalar_norm,
        label_norm: label_norm.clone(),
        ranges,
        material: m0.material.clone(),
        printer: m0.printer.clone(),
        settings_sha256: m0.settings_sha256.clone(),
        speeds_mm_s: m0.speeds_mm_s,
        datasets_sha256: sets
            .iter()
            .map(|d| d.manifest.to_bytes().map(|b| store::sha256(&b)))
            .collect::<Result<_>>()?,
        training: serde_json::Value::Null,
    };
    let mut model = Model::new(meta, settings.seed)?;
    let mut opt = AdamW::new(
        model.all_vars(),
        ParamsAdamW {
            lr: settings.learning_rate,
            weight_decay: 0.0,
            ..Default::default()
        },
    )
    .map_err(candle)?;
    let per = model.meta.frame.resolution.pow(2);
    let n = train_x.count();
    let mut order: Vec<usize> = (0..n).collect();
    let mut report = TrainReport {
        train_samples: train_ids.len(),
        train_layers: n,
        validation_samples: val_ids.len(),
        validation_layers: val_x.count(),
        train_mse: Vec::new(),
        validation_mse: Vec::new(),
        best_epoch: 0,
    };
    let mut best: Option<(f64, Vec<Tensor>)> = None;
    let (mut masks, mut scalars, mut targets) = (Vec::new(), Vec::new(), Vec::new());
    for epoch in 1..=settings.epochs {
        let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
        rng.set_stream(1 + epoch as u64);
        shuffle(&mut order, &mut rng);
        let (mut sum, mut count) = (0.0, 0usize);
        for chunk in order.chunks(settings.batch) {
            masks.clear();
            scalars.clear();
            targets.clear();
            for &i in chunk {
                masks.extend_from_slice(&train_x.masks[i * per..(i + 1) * per]);
                scalars
                    .extend_from_slice(&train_x.scalars[i * SCALAR_COUNT..(i + 1) * SCALAR_COUNT]);
                for j in 0..LABELS.len() {
                    let t = (train_x.labels[i * LABELS.len() + j] - label_norm.mean[j])
                        / label_norm.std[j];
                    targets.push(t as f32);
                }
            }
            let (m, s, b) = model.tensors(&Batch {
                resolution: model.meta.frame.resolution,
                masks: &masks,
                scalars: &scalars,
            })?;
            let t =
                Tensor::from_slice(&targets, (b, LABELS.len()), &Device::Cpu).map_err(candle)?;
            let y = model.forward(&m, &s)?;
            let loss = candle_nn::loss::mse(&y, &t).map_err(candle)?;
            opt.backward_step(&loss).map_err(candle)?;
            let l = loss.to_scalar::<f32>().map_err(candle)? as f64;
            if !l.is_finite() {
                return Err(Error::Singular(format!(
                    "the training loss diverged to {l} at epoch {epoch}: lower the learning rate"
                )));
            }
            sum += l * b as f64;
            count += b;
        }
        let train_mse = sum / count.max(1) as f64;
        let val = if val_x.count() > 0 {
            mse(&model, &val_x, &label_norm)?
        } else {
            train_mse
        };
        report.train_mse.push(train_mse);
        report.validation_mse.push(val);
        progress(epoch, settings.epochs, train_mse, val);
        if best.as_ref().is_none_or(|(b, _)| val < *b) {
            let snapshot = model
                .all_vars()
                .iter()
                .map(|v| v.as_tensor().copy())
                .collect::<candle_core::Result<_>>()
                .map_err(candle)?;
            best = Some((val, snapshot));
            report.best_epoch = epoch;
        } else if epoch - report.best_epoch >= settings.patience {
            break;
        }
    }
    if let Some((_, weights)) = best {
        for (v, w) in model.all_vars().iter().zip(&weights) {
            v.set(w).map_err(candle)?;
        }
    }
    model.meta.training = serde_json::json!({
        "settings": settings,
        "report": &report,
    });
    Ok((model, report))
}

/// Fisher-Yates with ChaCha8 draws.
fn shuffle<T>(v: &mut [T], rng: &mut ChaCha8Rng) {
    for i in (1..v.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        v.swap(i, j);
    }
}
