//! A print's energy and time predicted by a trained network: the part
//! sliced, each layer's mask and scalars taken as the data set takes them
//! (`learn::layers`), the network's per-layer energy (J) and time (s), and
//! the heat-up before the first layer from the printer model
//! (`energy::model::heat_up`, which does not depend on the part).
//!
//! The settings are read as the training set drew them: the set-point,
//! gradient and layer thickness as they are, the speed as a factor on the
//! training set's feature speeds. A prediction says where it
//! extrapolates: a drawn setting outside the trained bounds, other fixed
//! settings, material or printer than the training set's.

use crate::energy::material::Material;
use crate::energy::model::{self, PrintSettings};
use crate::energy::printer::Printer;
use crate::learn::dataset::settings_sha256;
use crate::learn::family::{speed_values, Draw};
use crate::learn::layers;
use crate::learn::model::{Batch, Model};
use crate::mesh::Mesh;
use crate::slice::{self, SliceSettings};
use crate::{Error, Result};
use serde::Serialize;

/// One layer's prediction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LayerPrediction {
    /// Cutting-plane height, mm.
    pub z: f64,
    /// Energy, J (wall).
    pub energy_j: f64,
    /// Time, s.
    pub time_s: f64,
}

/// A print's prediction.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Prediction {
    /// Per layer, bottom to top.
    pub layers: Vec<LayerPrediction>,
    /// Heat-up before the first layer (the printer model), J.
    pub heat_up_j: f64,
    /// Heat-up time, s.
    pub heat_up_s: f64,
    /// The whole print, heat-up included, J.
    pub total_j: f64,
    /// The whole print, s.
    pub time_s: f64,
    /// The settings as the network reads them.
    pub settings: Draw,
    /// Whether the prediction extrapolates (see `warnings`).
    pub extrapolated: bool,
    /// What lies outside the training set, one line each.
    pub warnings: Vec<String>,
}

/// The settings of `s` as `model`'s training set drew them, and what
/// differs from its training (one line each).
pub fn read_settings(
    model: &Model,
    material: &Material,
    printer: &Printer,
    s: &PrintSettings,
) -> (Draw, Vec<String>) {
    let meta = &model.meta;
    let mut warnings = Vec::new();
    // The speed factor: the perimeter speed's, when every feature's is the
    // same factor (to a relative 1e-9) of the training set's.
    let given = speed_values(&s.speeds);
    let base = meta.speeds_mm_s;
    let factor = if base[0] > 0.0 {
        given[0] / base[0]
    } else {
        1.0
    };
    let uniform = given
        .iter()
        .zip(&base)
        .all(|(g, b)| (g - factor * b).abs() <= 1e-9 * g.abs().max(factor * b));
    if !uniform {
        warnings.push(format!(
            "the feature speeds {given:?} mm/s are not one factor times the training set's \
             {base:?}"
        ));
    }
    let draw = Draw {
        speed_factor: factor,
        ..Draw::of(s)
    };
    for f in meta.ranges.outside(&draw) {
        let (k, [lo, hi]) = meta
            .ranges
            .fields()
            .into_iter()
            .enumerate()
            .find(|(_, (n, _))| *n == f)
            .map(|(k, (_, r))| (k, r))
            .unwrap_or((0, [0.0, 0.0]));
        warnings.push(format!(
            "{f} = {} is outside the trained range {lo} to {hi}",
            draw.values()[k]
        ));
    }
    if material.name != meta.material {
        warnings.push(format!(
            "the material is {}, the model was trained on {}",
            material.name, meta.material
        ));
    }
    if printer.name != meta.printer {
        warnings.push(format!(
            "the printer is {}, the model was trained on {}",
            printer.name, meta.printer
        ));
    }
    if settings_sha256(s) != meta.settings_sha256 {
        warnings.push(
            "settings other than the set-point, gradient, speeds and layer height differ from \
             the training set's (infill, walls, travel, ...)"
                .into(),
        );
    }
    (draw, warnings)
}

/// Predict a print of `mesh` (mm, placed as it is printed: see
/// `energy::orient::on_bed`) in `material` on `printer` with `settings`.
///
/// Errors: settings the physics model refuses; a mesh that is not closed
/// or has no layers ([`Error::InvalidMesh`]).
pub fn predict(
    model: &Model,
    mesh: &Mesh,
    material: &Material,
    printer: &Printer,
    settings: &PrintSettings,
) -> Result<Prediction> {
    settings.validate(material)?;
    let (draw, warnings) = read_settings(model, material, printer, settings);
    let slices = slice::slice(mesh, &SliceSettings::uniform(settings.layer_height_mm))
        .map_err(|e| e.renamed("heights", "layer_height_mm"))?;
    if slices.layers.is_empty() {
        return Err(Error::InvalidMesh("the mesh has no layers to print".into()));
    }
    if slices.open_chains() > 0 {
        return Err(Error::InvalidMesh(format!(
            "it is not closed: its layer sections have {} open chains",
            slices.open_chains()
        )));
    }
    let x = layers::inputs(&slices, settings, &draw, &model.meta.frame)?;
    let y = model.predict(&Batch {
        resolution: x.frame.resolution,
        masks: &x.masks,
        scalars: &x.scalars,
    })?;
    let (heat_up_s, heat_up_j) = model::heat_up(material, printer, settings)?;
    let layers: Vec<LayerPrediction> = slices
        .layers
        .iter()
        .zip(&y)
        .map(|(l, [e, t])| LayerPrediction {
            z: l.z,
            energy_j: *e,
            time_s: *t,
        })
        .collect();
    let total_j = heat_up_j + layers.iter().map(|l| l.energy_j).sum::<f64>();
    let time_s = heat_up_s + layers.iter().map(|l| l.time_s).sum::<f64>();
    if !(total_j.is_finite() && time_s.is_finite()) {
        return Err(Error::Internal(format!(
            "the network predicted {total_j} J over {time_s} s"
        )));
    }
    Ok(Prediction {
        layers,
        heat_up_j,
        heat_up_s,
        total_j,
        time_s,
        settings: draw,
        extrapolated: !warnings.is_empty(),
        warnings,
    })
}
