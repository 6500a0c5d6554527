//! The residual network that predicts a layer's energy and time from its
//! mask and scalars (paper section 4.2, Eq 32-35), in candle on the CPU,
//! and its file (safetensors: the weights, and the metadata as JSON).
//!
//! # The network (architecture `lcm-resnet`, version 1)
//! The mask (`R x R`, values / 255) is average-pooled to `R/2`, then:
//! a 3 x 3 convolution of stride 2 to `c1` channels and ReLU; a residual
//! block `y = ReLU(x + W2 * ReLU(W1 * x))` (Eq 32-35: convolutions, ReLU,
//! the identity shortcut); a 3 x 3 convolution of stride 2 to `c2`
//! channels and ReLU; a second residual block; the mean over the pixels.
//! The `c2` features, joined by the layer's normalised scalars, go
//! through a hidden layer of `hidden` units (ReLU) to the two normalised
//! outputs: the layer's energy and time. With the default `c1 = 8, c2 =
//! 16` on 32 x 32 masks that is about 0.34 MFLOP a mask; the scalars
//! (area, exposed areas, set-point, speed, ...) carry what a 7 mm pixel
//! cannot see.
//!
//! # Normalisation
//! Each scalar and each label is standardised by its mean and standard
//! deviation over the training layers (a constant column by 1); the
//! network's outputs are de-standardised. Both are stored with the
//! weights.

use crate::learn::family::Ranges;
use crate::learn::layers::{Frame, SCALARS, SCALAR_COUNT};
use crate::learn::store::LABELS;
use crate::{Error, Result};
use candle_core::{DType, Device, Module, Tensor, Var};
use candle_nn::{Conv2d, Conv2dConfig, Linear, VarBuilder, VarMap};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `format` of a model file's metadata.
pub const FORMAT: &str = "morphwatt-model";

/// The architecture's name.
pub const ARCHITECTURE: &str = "lcm-resnet";

/// The architecture's version: files of another cannot be loaded.
pub const ARCHITECTURE_VERSION: u32 = 1;

/// Largest model file read.
const MAX_MODEL_BYTES: u64 = 256 << 20;

/// The sizes of the network.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shape {
    /// Channels after the first strided convolution.
    pub c1: usize,
    /// Channels after the second.
    pub c2: usize,
    /// Units of the hidden layer of the head.
    pub hidden: usize,
}

impl Default for Shape {
    fn default() -> Self {
        Shape {
            c1: 8,
            c2: 16,
            hidden: 32,
        }
    }
}

/// Mean and standard deviation of each column.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Standard {
    /// Means.
    pub mean: Vec<f64>,
    /// Standard deviations (1 for a constant column).
    pub std: Vec<f64>,
}

impl Standard {
    /// Of `rows` of `width` values (row-major).
    pub fn fit(values: impl Iterator<Item = f64> + Clone, width: usize) -> Standard {
        let mut n = 0usize;
        let mut sum = vec![0.0; width];
        for (k, v) in values.clone().enumerate() {
            sum[k % width] += v;
            n += usize::from(k % width == 0);
        }
        let mean: Vec<f64> = sum.iter().map(|s| s / n.max(1) as f64).collect();
        let mut sq = vec![0.0; width];
        for (k, v) in values.enumerate() {
            sq[k % width] += (v - mean[k % width]).powi(2);
        }
        let std = sq
            .iter()
            .map(|s| {
                let sd = (s / n.max(1) as f64).sqrt();
                if sd > 1e-12 * 1f64.max(sd) && sd.is_finite() {
                    sd
                } else {
                    1.0
                }
            })
            .collect();
        Standard { mean, std }
    }
}

/// What a model file says about itself.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Meta {
    /// [`FORMAT`].
    pub format: String,
    /// [`ARCHITECTURE`].
    pub architecture: String,
    /// [`ARCHITECTURE_VERSION`].
    pub architecture_version: u32,
    /// The network's sizes.
    pub shape: Shape,
    /// The masks' frame (resolution and side, mm) it reads.
    pub frame: Frame,
    /// The scalar columns it reads.
    pub scalars: Vec<String>,
    /// The outputs.
    pub labels: Vec<String>,
    /// Standardisation of the scalars.
    pub scalar_norm: Standard,
    /// Standardisation of the labels.
    pub label_norm: Standard,
    /// The bounds of the drawn settings it was trained on.
    pub ranges: Ranges,
    /// Material of the training set.
    pub material: String,
    /// Printer of the training set.
    pub printer: String,
    /// SHA-256 of the training set's fixed settings.
    pub settings_sha256: String,
    /// The training set's feature speeds at a speed factor of 1, mm/s
    /// (`learn::family::feature_speeds`' order).
    pub speeds_mm_s: [f64; 9],
    /// SHA-256 of each training set's manifest.
    pub datasets_sha256: Vec<String>,
    /// How it was trained.
    pub training: serde_json::Value,
}

impl Meta {
    /// The metadata of an untrained network of `shape` reading masks in
    /// `frame`: identity normalisation, no training set (for benchmarks and
    /// tests of the network itself).
    pub fn untrained(frame: Frame, shape: Shape) -> Meta {
        let identity = |n: usize| Standard {
            mean: vec![0.0; n],
            std: vec![1.0; n],
        };
        Meta {
            format: FORMAT.into(),
            architecture: ARCHITECTURE.into(),
            architecture_version: ARCHITECTURE_VERSION,
            shape,
            frame,
            scalars: SCALARS.iter().map(|s| s.to_string()).collect(),
            labels: LABELS.iter().map(|s| s.to_string()).collect(),
            scalar_norm: identity(SCALAR_COUNT),
            label_norm: identity(LABELS.len()),
            ranges: Ranges {
                nozzle_temp_k: [0.0, 0.0],
                temp_gradient_k_mm: [0.0, 0.0],
                speed_factor: [1.0, 1.0],
                layer_height_mm: [0.0, 0.0],
            },
            material: String::new(),
            printer: String::new(),
            settings_sha256: String::new(),
            speeds_mm_s: [0.0; 9],
            datasets_sha256: Vec::new(),
            training: serde_json::Value::Null,
        }
    }

    /// Check that `self` is a model this build can run: format,
    /// architecture and version, columns, a frame, norms of the right
    /// widths.
    pub fn check(&self, name: &str) -> Result<()> {
        let bad = |m: String| Error::InvalidArgument(format!("{name}: {m}"));
        if self.format != FORMAT {
            return Err(bad(format!(
                "format '{}', not a morphwatt model",
                self.format
            )));
        }
        if self.architecture != ARCHITECTURE || self.architecture_version != ARCHITECTURE_VERSION {
            return Err(bad(format!(
                "architecture {} version {}; this morphwatt runs {ARCHITECTURE} version \
                 {ARCHITECTURE_VERSION}",
                self.architecture, self.architecture_version
            )));
        }
        let scalars: Vec<String> = SCALARS.iter().map(|s| s.to_string()).collect();
        if self.scalars != scalars || self.labels != LABELS.map(String::from) {
            return Err(bad(format!(
                "inputs {:?} and outputs {:?}; this morphwatt has {:?} and {:?}",
                self.scalars, self.labels, scalars, LABELS
            )));
        }
        self.frame.validate().map_err(|e| bad(e.to_string()))?;
        if !self.frame.resolution.is_multiple_of(4) {
            return Err(bad(format!(
                "mask resolution {}: the network needs a multiple of 4",
                self.frame.resolution
            )));
        }
        let s = &self.shape;
        if [s.c1, s.c2, s.hidden].iter().any(|&c| c == 0 || c > 1024) {
            return Err(bad(format!("network sizes {s:?} out of 1 to 1024")));
        }
        for (what, n, width) in [
            ("scalar", &self.scalar_norm, SCALAR_COUNT),
            ("label", &self.label_norm, LABELS.len()),
        ] {
            let ok = n.mean.len() == width
                && n.std.len() == width
                && n.mean.iter().chain(&n.std).all(|v| v.is_finite())
                && n.std.iter().all(|&v| v > 0.0);
            if !ok {
                return Err(bad(format!(
                    "the {what} normalisation is not {width} finite columns"
                )));
            }
        }
        Ok(())
    }
}

/// The network's layers.
struct Net {
    c1: Conv2d,
    r1a: Conv2d,
    r1b: Conv2d,
    c2: Conv2d,
    r2a: Conv2d,
    r2b: Conv2d,
    h: Linear,
    out: Linear,
}

fn candle(e: candle_core::Error) -> Error {
    Error::Internal(format!("candle: {e}"))
}

impl Net {
    fn new(shape: &Shape, vb: VarBuilder) -> Result<Net> {
        let down = Conv2dConfig {
            padding: 1,
            stride: 2,
            ..Default::default()
        };
        let same = Conv2dConfig {
            padding: 1,
            ..Default::default()
        };
        let (c1, c2) = (shape.c1, shape.c2);
        let conv =
            |i, o, cfg, name: &str| candle_nn::conv2d(i, o, 3, cfg, vb.pp(name)).map_err(candle);
        Ok(Net {
            c1: conv(1, c1, down, "c1")?,
            r1a: conv(c1, c1, same, "r1a")?,
            r1b: conv(c1, c1, same, "r1b")?,
            c2: conv(c1, c2, down, "c2")?,
            r2a: conv(c2, c2, same, "r2a")?,
            r2b: conv(c2, c2, same, "r2b")?,
            h: candle_nn::linear(c2 + SCALAR_COUNT, shape.hidden, vb.pp("h")).map_err(candle)?,
            out: candle_nn::linear(shape.hidden, LABELS.len(), vb.pp("out")).map_err(candle)?,
        })
    }

    /// `masks`: `B x 1 x R x R` (0 to 1); `scalars`: `B x S`, normalised.
    fn forward(&self, masks: &Tensor, scalars: &Tensor) -> candle_core::Result<Tensor> {
        let x = masks.avg_pool2d(2)?;
        let x = self.c1.forward(&x)?.relu()?;
        let x = (self.r1b.forward(&self.r1a.forward(&x)?.relu()?)? + &x)?.relu()?;
        let x = self.c2.forward(&x)?.relu()?;
        let x = (self.r2b.forward(&self.r2a.forward(&x)?.relu()?)? + &x)?.relu()?;
        let features = x.mean((2, 3))?;
        let z = Tensor::cat(&[&features, scalars], 1)?;
        self.out.forward(&self.h.forward(&z)?.relu()?)
    }
}

/// A network with its metadata, ready to predict or to train.
pub struct Model {
    /// What the file says.
    pub meta: Meta,
    vars: VarMap,
    net: Net,
}

/// The inputs of a batch of layers.
pub struct Batch<'a> {
    /// Side of the masks in pixels (the model's frame's, or an error).
    pub resolution: usize,
    /// Masks, `layers x R x R`, 0 to 255.
    pub masks: &'a [u8],
    /// Scalars, `layers x SCALAR_COUNT`, raw (the model normalises them).
    pub scalars: &'a [f32],
}

impl Model {
    /// A new network for `meta` (checked), its weights drawn from a
    /// ChaCha8 stream of `seed` (He-uniform weights, zero biases), the
    /// variables in name order: the same seed gives the same weights on
    /// any thread count.
    pub fn new(meta: Meta, seed: u64) -> Result<Model> {
        meta.check("model")?;
        let vars = VarMap::new();
        let vb = VarBuilder::from_varmap(&vars, DType::F32, &Device::Cpu);
        let net = Net::new(&meta.shape, vb)?;
        let m = Model { meta, vars, net };
        m.seed(seed)?;
        Ok(m)
    }

    /// The variables, by name.
    pub fn named_vars(&self) -> Vec<(String, Var)> {
        let data = self.vars.data().lock().unwrap_or_else(|p| p.into_inner());
        let mut v: Vec<(String, Var)> = data.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
        v.sort_by(|a, b| a.0.cmp(&b.0));
        v
    }

    fn seed(&self, seed: u64) -> Result<()> {
        use rand_chacha::ChaCha8Rng;
        use rand_core::{RngCore, SeedableRng};
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for (name, var) in self.named_vars() {
            let dims = var.dims().to_vec();
            let n: usize = dims.iter().product();
            let values: Vec<f32> = if name.ends_with(".bias") {
                vec![0.0; n]
            } else {
                let fan_in: usize = dims[1..].iter().product();
                let b = (6.0 / fan_in.max(1) as f64).sqrt();
                (0..n)
                    .map(|_| {
                        let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                        (b * (2.0 * u - 1.0)) as f32
                    })
                    .collect()
            };
            var.set(&Tensor::from_vec(values, dims, &Device::Cpu).map_err(candle)?)
                .map_err(candle)?;
        }
        Ok(())
    }

    /// Every variable of the network, for an optimiser.
    pub fn all_vars(&self) -> Vec<Var> {
        self.named_vars().into_iter().map(|(_, v)| v).collect()
    }

    /// The inputs of `batch` as tensors: masks `B x 1 x R x R` in 0..1 and
    /// scalars normalised. Errors on lengths that are not whole layers or
    /// on a scalar that is NaN or infinite (its layer and column named).
    pub fn tensors(&self, batch: &Batch) -> Result<(Tensor, Tensor, usize)> {
        let r = self.meta.frame.resolution;
        if batch.resolution != r {
            return Err(Error::InvalidArgument(format!(
                "the masks are {0} x {0}, the model reads {r} x {r} masks (over {1} mm)",
                batch.resolution, self.meta.frame.side_mm
            )));
        }
        let per = r * r;
        if !batch.masks.len().is_multiple_of(per)
            || !batch.scalars.len().is_multiple_of(SCALAR_COUNT)
        {
            return Err(Error::InvalidArgument(format!(
                "{} mask bytes and {} scalars are not whole layers of {r} x {r} masks and \
                 {SCALAR_COUNT} scalars",
                batch.masks.len(),
                batch.scalars.len()
            )));
        }
        let b = batch.masks.len() / per;
        if batch.scalars.len() / SCALAR_COUNT != b {
            return Err(Error::InvalidArgument(format!(
                "{b} masks but {} layers of scalars",
                batch.scalars.len() / SCALAR_COUNT
            )));
        }
        if let Some(k) = batch.scalars.iter().position(|v| !v.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "scalar {} ({}) of layer {} is {}",
                k % SCALAR_COUNT,
                SCALARS[k % SCALAR_COUNT],
                k / SCALAR_COUNT,
                batch.scalars[k]
            )));
        }
        let n = &self.meta.scalar_norm;
        let s: Vec<f32> = batch
            .scalars
            .iter()
            .enumerate()
            .map(|(k, &v)| ((v as f64 - n.mean[k % SCALAR_COUNT]) / n.std[k % SCALAR_COUNT]) as f32)
            .collect();
        let m: Vec<f32> = batch.masks.iter().map(|&v| v as f32 / 255.0).collect();
        let dev = &Device::Cpu;
        Ok((
            Tensor::from_vec(m, (b, 1, r, r), dev).map_err(candle)?,
            Tensor::from_vec(s, (b, SCALAR_COUNT), dev).map_err(candle)?,
            b,
        ))
    }

    /// The normalised outputs of the network, `B x 2`, as a tensor (for
    /// training).
    pub fn forward(&self, masks: &Tensor, scalars: &Tensor) -> Result<Tensor> {
        self.net.forward(masks, scalars).map_err(candle)
    }

    /// Predicted energy (J) and time (s) of each layer of `batch`, in
    /// batches of 1024 layers.
    pub fn predict(&self, batch: &Batch) -> Result<Vec<[f64; 2]>> {
        let per = self.meta.frame.resolution.pow(2);
        let mut out = Vec::with_capacity(batch.scalars.len() / SCALAR_COUNT);
        let chunk = 1024;
        let layers = batch.masks.len() / per.max(1);
        self.tensors(batch)?;
        for start in (0..layers).step_by(chunk) {
            let end = (start + chunk).min(layers);
            let (m, s, _) = self.tensors(&Batch {
                resolution: batch.resolution,
                masks: &batch.masks[start * per..end * per],
                scalars: &batch.scalars[start * SCALAR_COUNT..end * SCALAR_COUNT],
            })?;
            let y = self.forward(&m, &s)?.to_vec2::<f32>().map_err(candle)?;
            let n = &self.meta.label_norm;
            for row in y {
                out.push([0, 1].map(|j| row[j] as f64 * n.std[j] + n.mean[j]));
            }
        }
        Ok(out)
    }

    /// The model file's bytes: safetensors, the weights in f32 by name and
    /// [`Meta`] as JSON under the metadata key `morphwatt`.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let meta = serde_json::to_string(&self.meta)
            .map_err(|e| Error::Internal(format!("model metadata: {e}")))?;
        let vars = self.named_vars();
        let tensors: Vec<(String, Tensor)> = vars
            .iter()
            .map(|(k, v)| (k.clone(), v.as_tensor().clone()))
            .collect();
        let info = std::collections::HashMap::from([("morphwatt".to_string(), meta)]);
        safetensors::serialize(tensors.iter().map(|(k, t)| (k.as_str(), t)), Some(info))
            .map_err(|e| Error::Internal(format!("writing safetensors: {e}")))
    }

    /// Write the model to `path` (whole or not at all).
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::report::write_atomic(path, &self.to_bytes()?)
    }

    /// The model in `bytes` (named `name` in errors): its metadata checked
    /// ([`Meta::check`]), every weight present with its shape.
    pub fn from_bytes(bytes: &[u8], name: &str) -> Result<Model> {
        let bad = |m: String| Error::InvalidArgument(format!("{name}: {m}"));
        let (_, header) = safetensors::SafeTensors::read_metadata(bytes)
            .map_err(|e| bad(format!("not a safetensors model file ({e})")))?;
        let meta_text = header
            .metadata()
            .as_ref()
            .and_then(|m| m.get("morphwatt"))
            .ok_or_else(|| bad("a safetensors file without morphwatt's metadata".into()))?;
        let meta: Meta = serde_json::from_str(meta_text)
            .map_err(|e| bad(format!("its metadata is not a morphwatt model's ({e})")))?;
        meta.check(name)?;
        let tensors = candle_core::safetensors::load_buffer(bytes, &Device::Cpu)
            .map_err(|e| bad(format!("unreadable weights ({e})")))?;
        let model = Model::new(meta, 0)?;
        for (k, var) in model.named_vars() {
            let t = tensors
                .get(&k)
                .ok_or_else(|| bad(format!("the weight '{k}' is missing")))?;
            if t.dims() != var.dims() || t.dtype() != DType::F32 {
                return Err(bad(format!(
                    "the weight '{k}' is {:?} {:?}, the network needs {:?} F32",
                    t.dims(),
                    t.dtype(),
                    var.dims()
                )));
            }
            let v = t
                .flatten_all()
                .and_then(|f| f.to_vec1::<f32>())
                .map_err(candle)?;
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return Err(bad(format!("the weight '{k}' holds {x}")));
            }
            var.set(t).map_err(candle)?;
        }
        if tensors.len() != model.named_vars().len() {
            return Err(bad(format!(
                "{} weights, the network has {}",
                tensors.len(),
                model.named_vars().len()
            )));
        }
        Ok(model)
    }

    /// Load the model file at `path`.
    pub fn load(path: &Path) -> Result<Model> {
        let bytes = crate::file::read_bytes(path, MAX_MODEL_BYTES, "model file")?;
        Model::from_bytes(&bytes, &path.display().to_string())
    }
}
