//! Layers: `slice` (sections, masks, features, supports and toolpaths per
//! layer, Eq 30-31) and `layer-error` (the per-layer contour error between
//! two meshes, Eq 4).

use crate::args::{flagged, Flags, InfillArg};
use crate::output::{emit, ln, warn};
use crate::scale::{warn_size, ScaleArgs};
use clap::ValueEnum;
use morphwatt::slice::deviation::layer_deviation;
use morphwatt::slice::infill::{toolpaths, InfillSettings, LayerPaths};
use morphwatt::slice::mask::{masks, MaskFrame, MaskMode};
use morphwatt::slice::support::{per_layer, supports, LengthStats, SupportSettings};
use morphwatt::slice::{slice, Loop, SliceSettings};
use morphwatt::{Error, Result};
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

/// Slice a mesh into layers of closed, oriented polygons (uniform layer
/// height, cut at mid-layer): per layer z, h_n (Eq 30), the signed section
/// area (Eq 31) and the loops; with --infill, perimeters and infill
/// toolpaths and per layer their length L_T, travel and turning points.
#[derive(clap::Args)]
pub struct SliceArgs {
    /// Mesh file (welded on load).
    mesh: PathBuf,
    #[command(flatten)]
    scale: ScaleArgs,
    /// Uniform layer height d (mm after --scale, > 0, at most the model's height).
    #[arg(
        long,
        required_unless_present = "adaptive",
        conflicts_with = "adaptive"
    )]
    layer_height: Option<f64>,
    /// Adaptive layers from the surface slope, DMIN,DMAX thick (mm after --scale).
    #[arg(long, value_delimiter = ',', value_name = "DMIN,DMAX")]
    adaptive: Option<Vec<f64>>,
    /// With --adaptive, the cusp-height tolerance (default DMIN: never a worse
    /// stair step than uniform DMIN layers).
    #[arg(long, requires = "adaptive")]
    cusp: Option<f64>,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
    /// With --json, include every loop's points (x, y).
    #[arg(long)]
    points: bool,
    /// Write one PNG mask per layer here (layer_0000.png, ...).
    #[arg(long)]
    masks: Option<PathBuf>,
    /// Mask side N (pixels); the paper uses 32.
    #[arg(long, default_value_t = 32)]
    resolution: usize,
    /// Mask frame: the model's XY box (the same for every layer) or each
    /// layer's own.
    #[arg(long, value_enum, default_value = "model")]
    mask_frame: MaskFrameArg,
    /// Binary masks (pixel centre inside) instead of exact area coverage.
    #[arg(long)]
    binary: bool,
    /// With --json, each layer's multi-scale 3 x 3 convolution features (Fig 9)
    /// of its mask at --resolution over this many scales: the mean and mean
    /// |response| per scale and kernel (smooth, sobel_x, sobel_y, laplacian).
    #[arg(long, value_name = "SCALES")]
    features: Option<usize>,
    /// Vertical support columns under overhangs (counts, lengths; per layer
    /// with --json).
    #[arg(long)]
    supports: bool,
    /// With --supports, the overhang threshold (degrees from vertical, 0 to 90).
    #[arg(long, requires = "supports", default_value_t = 45.0)]
    support_angle: f64,
    /// Toolpaths of every layer with this infill pattern (perimeters first);
    /// the pattern lines are spaced k W 100 / P apart for k line families
    /// (lines 1, grid 2, triangles and trihexagon 3), as Cura does.
    #[arg(long, value_enum, ignore_case = true)]
    infill: Option<InfillArg>,
    /// Infill density P in percent, 0 < P <= 100, as slicers write it.
    #[arg(long, requires = "infill", default_value_t = 20.0)]
    density: f64,
    /// Direction of the first infill line family (degrees from +x).
    #[arg(long, requires = "infill", default_value_t = 0.0)]
    infill_angle: f64,
    /// Extrusion line width W (mesh units).
    #[arg(long, requires = "infill", default_value_t = 0.4)]
    line_width: f64,
    /// Perimeter shells around each layer's region.
    #[arg(long, requires = "infill", default_value_t = 2)]
    perimeters: usize,
}

#[derive(Clone, Copy, ValueEnum)]
enum MaskFrameArg {
    Model,
    Layer,
}

/// The fields of the slice, support and infill settings and their flags,
/// for uniform layers; [`ADAPTIVE_FLAGS`] for adaptive ones.
pub const SLICE_FLAGS: Flags = &[
    ("heights", "--layer-height"),
    ("threshold_deg", "--support-angle"),
    ("density", "--density"),
    ("angle_deg", "--infill-angle"),
    ("line_width", "--line-width"),
    ("perimeters", "--perimeters"),
];
/// [`SLICE_FLAGS`] for adaptive layers.
pub const ADAPTIVE_FLAGS: Flags = &[
    ("heights.min", "--adaptive"),
    ("heights.max", "--adaptive"),
    ("heights.cusp", "--cusp"),
    ("threshold_deg", "--support-angle"),
    ("density", "--density"),
    ("angle_deg", "--infill-angle"),
    ("line_width", "--line-width"),
    ("perimeters", "--perimeters"),
];
/// The settings of `layer-error` and their flags.
pub const LAYER_ERROR_FLAGS: Flags = &[("heights", "--layer-height"), ("step", "--step")];

/// One loop's points in the `slice --json --points` output.
#[derive(Serialize)]
struct PolygonReport<'a> {
    area: f64,
    depth: usize,
    points: &'a [[f64; 2]],
}

/// A layer's toolpath figures (mesh units).
#[derive(Serialize)]
struct PathCounts {
    extrusion_length: f64,
    infill_length: f64,
    travel_length: f64,
    turning_points: usize,
    perimeters: usize,
    infill_segments: usize,
}

/// One layer of the `slice` JSON; the optional parts come with their flags.
#[derive(Serialize)]
struct LayerReport<'a> {
    z: f64,
    thickness: f64,
    h_n: f64,
    area: f64,
    loops: usize,
    holes: usize,
    open: usize,
    #[serde(flatten)]
    paths: Option<PathCounts>,
    #[serde(skip_serializing_if = "Option::is_none")]
    polygons: Option<Vec<PolygonReport<'a>>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    supports: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    features: Option<Vec<f64>>,
}

#[derive(Serialize)]
struct SupportReport {
    count: usize,
    bottom: usize,
    non_bottom: usize,
    length: LengthStats,
}

#[derive(Serialize)]
struct InfillReport {
    pattern: &'static str,
    density: f64,
    angle_deg: f64,
    line_width: f64,
    perimeters: usize,
    spacing: f64,
}

/// Toolpath figures summed over the layers.
#[derive(Serialize)]
struct Totals {
    extrusion_length: f64,
    infill_length: f64,
    travel_length: f64,
    turning_points: usize,
}

impl Totals {
    fn of(t: &[LayerPaths]) -> Totals {
        t.iter().fold(
            Totals {
                extrusion_length: 0.0,
                infill_length: 0.0,
                travel_length: 0.0,
                turning_points: 0,
            },
            |a, l| Totals {
                extrusion_length: a.extrusion_length + l.extrusion_length,
                infill_length: a.infill_length + l.infill_length,
                travel_length: a.travel_length + l.travel_length,
                turning_points: a.turning_points + l.turning_points,
            },
        )
    }
}

/// What `slice` reports (mesh units; times in s).
#[derive(Serialize)]
struct SliceReport<'a> {
    zmin: f64,
    zmax: f64,
    layer_height: f64,
    layers: Vec<LayerReport<'a>>,
    open_chains: usize,
    time_s: f64,
    mask_time_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    support: Option<SupportReport>,
    #[serde(skip_serializing_if = "Option::is_none")]
    support_time_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    infill: Option<InfillReport>,
    #[serde(skip_serializing_if = "Option::is_none")]
    totals: Option<Totals>,
    #[serde(skip_serializing_if = "Option::is_none")]
    infill_time_s: Option<f64>,
}

pub fn run_slice(a: &SliceArgs) -> Result<()> {
    let (settings, flags) = match (&a.adaptive, a.layer_height) {
        (Some(r), _) if r.len() == 2 => (
            SliceSettings::adaptive(r[0], r[1], a.cusp.unwrap_or(r[0])),
            ADAPTIVE_FLAGS,
        ),
        (Some(r), _) => {
            return Err(Error::InvalidArgument(format!(
                "--adaptive takes DMIN,DMAX (two numbers), not {} values",
                r.len()
            )))
        }
        // clap requires --layer-height without --adaptive.
        (None, d) => (SliceSettings::uniform(d.unwrap_or(f64::NAN)), SLICE_FLAGS),
    };
    let flag = |e| flagged(e, flags);
    settings.validate().map_err(flag)?;
    let support_settings = a.supports.then_some(SupportSettings {
        threshold_deg: a.support_angle,
        bed_z: None,
    });
    if let Some(s) = &support_settings {
        s.validate().map_err(flag)?;
    }
    let infill_settings = match a.infill {
        Some(p) => {
            if !(a.density > 0.0 && a.density <= 100.0) {
                return Err(Error::InvalidArgument(format!(
                    "--density {} must be a percentage in (0, 100]",
                    a.density
                )));
            }
            let s = InfillSettings {
                pattern: p.pattern(),
                density: a.density / 100.0,
                angle_deg: a.infill_angle,
                line_width: a.line_width,
                perimeters: a.perimeters,
                origin: [0.0, 0.0],
            };
            s.validate().map_err(flag)?;
            Some(s)
        }
        None => None,
    };
    let (m, scale) = a.scale.load(&a.mesh)?;
    warn_size(&a.mesh, &m, scale);
    let t0 = Instant::now();
    let s = slice(&m, &settings).map_err(flag)?;
    let elapsed = t0.elapsed().as_secs_f64();
    let sup = match &support_settings {
        Some(st) => {
            let t1 = Instant::now();
            let sp = supports(&m, st)?;
            let pl = per_layer(&sp, &s);
            Some((sp, pl, t1.elapsed().as_secs_f64()))
        }
        None => None,
    };
    let mut mask_s = None;
    let mut feats: Option<Vec<Vec<f64>>> = None;
    if a.masks.is_some() || a.features.is_some() {
        let t1 = Instant::now();
        let frame = match a.mask_frame {
            MaskFrameArg::Model => MaskFrame::Model,
            MaskFrameArg::Layer => MaskFrame::Layer,
        };
        let mode = if a.binary {
            MaskMode::Binary
        } else {
            MaskMode::Coverage
        };
        let ms = masks(&s, a.resolution, frame, mode)?;
        mask_s = Some(t1.elapsed().as_secs_f64());
        if let Some(scales) = a.features {
            use rayon::prelude::*;
            feats = Some(
                ms.par_iter()
                    .map(|m| morphwatt::slice::features::features(m, scales).map(|f| f.summary()))
                    .collect::<Result<_>>()?,
            );
        }
        if let Some(dir) = &a.masks {
            std::fs::create_dir_all(dir).map_err(|source| Error::Io {
                path: dir.clone(),
                source,
            })?;
            for (k, m) in ms.iter().enumerate() {
                m.save_png(&dir.join(format!("layer_{k:04}.png")))?;
            }
        }
    }
    let paths = match infill_settings {
        Some(settings) => {
            let t1 = Instant::now();
            let t = toolpaths(&s, &settings)?;
            Some((settings, t, t1.elapsed().as_secs_f64()))
        }
        None => None,
    };
    let open = s.open_chains();
    if open > 0 {
        warn(&format!(
            "{open} section chains do not close (the mesh is open or non-manifold); they are reported as open polylines"
        ));
    }
    let layers = s
        .layers
        .iter()
        .enumerate()
        .map(|(k, l)| LayerReport {
            z: l.z,
            thickness: l.thickness,
            h_n: l.h_n,
            area: l.area,
            loops: l.loops.len(),
            holes: l.loops.iter().filter(|p| p.depth % 2 == 1).count(),
            open: l.open.len(),
            paths: paths.as_ref().map(|(_, t, _)| {
                let p = &t[k];
                PathCounts {
                    extrusion_length: p.extrusion_length,
                    infill_length: p.infill_length,
                    travel_length: p.travel_length,
                    turning_points: p.turning_points,
                    perimeters: p.perimeters.len(),
                    infill_segments: p.infill.len(),
                }
            }),
            polygons: a.points.then(|| polygons(&l.loops)),
            supports: sup.as_ref().map(|(_, pl, _)| pl[k]),
            features: feats.as_ref().map(|f| f[k].clone()),
        })
        .collect();
    let r = SliceReport {
        zmin: s.zmin,
        zmax: s.zmax,
        layer_height: s.layer_height,
        layers,
        open_chains: open,
        time_s: elapsed,
        mask_time_s: mask_s,
        support: sup.as_ref().map(|(sp, _, _)| SupportReport {
            count: sp.count,
            bottom: sp.bottom,
            non_bottom: sp.non_bottom,
            length: sp.length,
        }),
        support_time_s: sup.as_ref().map(|s| s.2),
        infill: paths.as_ref().map(|(st, _, _)| InfillReport {
            pattern: st.pattern.name(),
            density: st.density,
            angle_deg: st.angle_deg,
            line_width: st.line_width,
            perimeters: st.perimeters,
            spacing: st.spacing(),
        }),
        totals: paths.as_ref().map(|(_, t, _)| Totals::of(t)),
        infill_time_s: paths.as_ref().map(|p| p.2),
    };
    emit(a.json, &r, || slice_text(a, &r))
}

/// The loops of a layer as `--points` prints them.
fn polygons(loops: &[Loop]) -> Vec<PolygonReport<'_>> {
    loops
        .iter()
        .map(|p| PolygonReport {
            area: p.area,
            depth: p.depth,
            points: &p.points,
        })
        .collect()
}

fn slice_text(a: &SliceArgs, r: &SliceReport) -> String {
    let mut t = String::new();
    let loops: usize = r.layers.iter().map(|l| l.loops).sum();
    ln!(
        t,
        "{}: {} layers of {} (z {:.4} to {:.4}), {loops} loops, {} open chains, {:.3} s",
        a.mesh.display(),
        r.layers.len(),
        r.layer_height,
        r.zmin,
        r.zmax,
        r.open_chains,
        r.time_s
    );
    if let (Some(sp), Some(time)) = (&r.support, r.support_time_s) {
        ln!(
            t,
            "supports: {} columns ({} bottom, {} non-bottom), length min {:.4} max {:.4} mean {:.4} median {:.4} sum {:.4}, {time:.3} s",
            sp.count,
            sp.bottom,
            sp.non_bottom,
            sp.length.min,
            sp.length.max,
            sp.length.mean,
            sp.length.median,
            sp.length.sum
        );
    }
    if let Some(time) = r.mask_time_s {
        ln!(
            t,
            "masks: {} x {} per layer in {time:.3} s",
            a.resolution,
            a.resolution
        );
    }
    if let (Some(st), Some(tot), Some(time)) = (&r.infill, &r.totals, r.infill_time_s) {
        ln!(
            t,
            "toolpaths ({} {}%, {} perimeters, line width {}): extruded {:.3} (infill {:.3}), travel {:.3}, {} turning points, {time:.3} s",
            st.pattern,
            100.0 * st.density,
            st.perimeters,
            st.line_width,
            tot.extrusion_length,
            tot.infill_length,
            tot.travel_length,
            tot.turning_points
        );
    }
    t
}

/// Per-layer geometric error between two meshes (Eq 4): both cut by the
/// planes of the first one's layers, the largest xy distance between their
/// contours at each plane (symmetric Hausdorff), e.g. a design against its
/// morphed or scanned print.
#[derive(clap::Args)]
pub struct LayerErrorArgs {
    /// The reference mesh (its layers define the planes).
    reference: PathBuf,
    /// The mesh compared with it (same units and placement).
    other: PathBuf,
    #[command(flatten)]
    scale: ScaleArgs,
    /// Layer height d (mm after --scale).
    #[arg(long)]
    layer_height: f64,
    /// Sampling step along the contours (mm after --scale; the error is low by at
    /// most half of it). Default: a thousandth of the reference's bounding-box
    /// diagonal.
    #[arg(long)]
    step: Option<f64>,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

/// One plane of `layer-error` (mesh units).
#[derive(Serialize)]
struct PlaneError {
    z: f64,
    error: Option<f64>,
    at: Option<[f64; 2]>,
    chains_reference: usize,
    chains_other: usize,
}

/// What `layer-error` reports.
#[derive(Serialize)]
struct LayerErrorReport {
    layers: Vec<PlaneError>,
    max_error: Option<f64>,
    max_error_z: Option<f64>,
    missing_layers: usize,
    time_s: f64,
}

pub fn run_layer_error(a: &LayerErrorArgs) -> Result<()> {
    let settings = SliceSettings::uniform(a.layer_height);
    let flag = |e| flagged(e, LAYER_ERROR_FLAGS);
    settings.validate().map_err(flag)?;
    let (ra, _) = a.scale.load(&a.reference)?;
    let (rb, _) = a.scale.load(&a.other)?;
    let t0 = Instant::now();
    let ls = layer_deviation(&ra, &rb, &settings, a.step).map_err(flag)?;
    let elapsed = t0.elapsed().as_secs_f64();
    let worst = ls.iter().filter_map(|l| l.error.map(|e| (e, l.z))).fold(
        None,
        |m: Option<(f64, f64)>, (e, z)| match m {
            Some((me, _)) if me >= e => m,
            _ => Some((e, z)),
        },
    );
    let r = LayerErrorReport {
        layers: ls
            .iter()
            .map(|l| PlaneError {
                z: l.z,
                error: l.error,
                at: l.at,
                chains_reference: l.chains_a,
                chains_other: l.chains_b,
            })
            .collect(),
        max_error: worst.map(|w| w.0),
        max_error_z: worst.map(|w| w.1),
        missing_layers: ls.iter().filter(|l| l.error.is_none()).count(),
        time_s: elapsed,
    };
    emit(a.json, &r, || {
        match worst {
        Some((e, z)) => format!(
            "{} layers: largest contour error {e:.6} at z = {z:.4}; {} layers where only one mesh has a contour; {elapsed:.3} s\n",
            r.layers.len(),
            r.missing_layers
        ),
        None => format!(
            "{} layers: the meshes share no layer with contours on both sides\n",
            r.layers.len()
        ),
    }
    })
}
