//! The main job: the whole pipeline of the paper on one hand (DESIGN.md's data
//! flow), as `morphwatt demo` runs it.
//!
//! 1. Bind the hand to its rig and factorise the morph (section 3).
//! 2. Pose it through a grasp sequence, open → preset at `steps + 1` evenly
//!    spaced times (ARAP, Eq 7-15), scale each pose to print units (mm), and
//!    place it in the printer's build volume ([`crate::energy::orient`],
//!    mode fit: as it is oriented in the hand's frame when it fits, else
//!    turned) with its lowest point on the bed (z = 0).
//! 3. Sweep the flexible grasping space of the sequence: one MVEE per bone
//!    (Eq 5-6) moved with its bone, and their convex hull (Fig 4).
//! 4. Slice each pose into layers (Eq 30-31), rasterise layer masks (LCM,
//!    Fig 9), and estimate its print: toolpaths, supports under overhangs,
//!    time (Eq 28) and energy per layer with its breakdown (Eq 27, heaters,
//!    motion, idle) from [`crate::energy::model::estimate`].
//!
//! [`run`] returns every figure as data ([`Demo`]); [`crate::report`] turns it
//! into an HTML report. Later stages (a learned predictor, an optimiser over
//! print settings) take a [`Demo`] and add their own sections to the report.
//!
//! With no mesh given, the bundled hand ([`bundled`]) is used: the MIT-licensed
//! WebXR right hand (metres) and its rig, embedded in the binary.

pub mod bundled;
pub mod report;

use crate::energy::material::Material;
use crate::energy::model::{self, Estimate, PrintSettings};
use crate::energy::orient::{self, Placement};
use crate::energy::printer::Printer;
use crate::grasp::pose::{PoseSettings, Poser};
use crate::grasp::rig::Rig;
use crate::grasp::space::{GraspSpace, SpaceSettings, MAX_STEPS};
use crate::mesh::Mesh;
use crate::slice::mask::{self, Mask, MaskMode};
use crate::slice::{self, SliceSettings};
use crate::{Error, Result};
use std::time::Instant;

/// What the demo runs.
#[derive(Clone, Debug)]
pub struct DemoSettings {
    /// The rig preset the sequence ends in (default `power`).
    pub preset: String,
    /// Poses after the open hand: the sequence has `steps + 1` poses (default
    /// 4; 1 to [`MAX_STEPS`]).
    pub steps: usize,
    /// Factor from the rig's units to mm (default 1000: the bundled hand is in
    /// metres).
    pub scale: f64,
    /// Filament (default TPU, the soft-hand material).
    pub material: Material,
    /// Printer profile (default `mk3s`).
    pub printer: Printer,
    /// Print settings (default: the material's, with supports at 45°).
    pub print: PrintSettings,
    /// Side of each layer mask in pixels (default 96; 2 to 1024: every kept
    /// mask is held, and the montage is drawn at this size).
    pub mask_resolution: usize,
    /// Layers per pose whose masks are kept, evenly spread over the height
    /// (default 8).
    pub mask_layers: usize,
    /// Most ARAP iterations per pose (default 10).
    pub iterations: u32,
    /// Include the palm's ellipsoid in the grasp space (default true; a rig
    /// whose palm vertices are coplanar, like the soft finger's, needs false).
    pub include_palm: bool,
}

/// Largest mask side the demo keeps (a 5-pose, 8-layer montage at 1024 is
/// 8 K x 5 K pixels).
const MAX_MASK_RESOLUTION: usize = 1024;

impl DemoSettings {
    /// The defaults listed on each field, for `material` and `printer`.
    pub fn new(material: Material, printer: Printer) -> DemoSettings {
        let mut print = PrintSettings::for_material(&material);
        print.supports = Some(crate::slice::support::SupportSettings::default());
        DemoSettings {
            preset: "power".into(),
            steps: 4,
            scale: 1000.0,
            material,
            printer,
            print,
            mask_resolution: 96,
            mask_layers: 8,
            iterations: 10,
            include_palm: true,
        }
    }

    /// TPU on the `mk3s` profile.
    pub fn default_hand() -> Result<DemoSettings> {
        Ok(DemoSettings::new(
            crate::energy::material::lookup("tpu")?,
            crate::energy::printer::lookup("mk3s")?,
        ))
    }

    /// Check every setting (steps, scale, mask resolution and layers,
    /// iterations, and the material's, printer's and print settings' own
    /// checks). A setting out of range is an [`Error::InvalidSetting`]
    /// naming its field (`steps`, `scale`, `mask_resolution`, `mask_layers`,
    /// `iterations`, or the print settings' own field, see
    /// [`PrintSettings::validate`]). [`run`] calls it first.
    pub fn validate(&self) -> Result<()> {
        if self.steps == 0 || self.steps > MAX_STEPS {
            return Err(Error::setting(
                "steps",
                format!(
                    "steps = {}: a sequence needs 1 to {MAX_STEPS} steps",
                    self.steps
                ),
            ));
        }
        if !(self.scale.is_finite() && self.scale > 0.0) {
            return Err(Error::setting(
                "scale",
                format!("scale {} must be a positive finite factor", self.scale),
            ));
        }
        if !(2..=MAX_MASK_RESOLUTION).contains(&self.mask_resolution) {
            return Err(Error::setting(
                "mask_resolution",
                format!(
                    "mask resolution {} must be 2 to {MAX_MASK_RESOLUTION} pixels",
                    self.mask_resolution
                ),
            ));
        }
        if self.mask_layers == 0 || self.mask_layers > 64 {
            return Err(Error::setting(
                "mask_layers",
                format!("mask layers {} must be 1 to 64", self.mask_layers),
            ));
        }
        self.material.validate()?;
        self.printer.validate()?;
        self.print.validate(&self.material)?;
        if self.iterations == 0 {
            return Err(Error::setting(
                "iterations",
                "ARAP iterations must be at least 1",
            ));
        }
        Ok(())
    }
}

/// One layer mask kept for the report.
#[derive(Clone, Debug)]
pub struct LayerMask {
    /// Layer index, bottom first.
    pub layer: usize,
    /// Height of the cutting plane, mm.
    pub z: f64,
    /// The layer's section area (Eq 31), mm².
    pub area_mm2: f64,
    /// The coverage mask in the pose's model frame.
    pub mask: Mask,
}

/// One pose of the sequence and its print.
#[derive(Clone, Debug)]
pub struct PoseRun {
    /// Time along the sequence, 0 (open) to 1 (the preset).
    pub t: f64,
    /// Joint angles, radians, rig order.
    pub angles: Vec<f64>,
    /// Joints clamped to their limits.
    pub clamped: Vec<usize>,
    /// The posed mesh as printed, mm: scaled, placed in the build volume by
    /// `placement` (turned only when it does not fit as it is), then raised
    /// by `lift_mm` so its lowest point is on the bed (z = 0).
    pub mesh: Mesh,
    /// How the pose was placed in the printer's build volume.
    pub placement: Placement,
    /// The z shift after the placement to the bed, mm.
    pub lift_mm: f64,
    /// ARAP iterations run and the final energy (Eq 15, rig units²).
    pub iterations: u32,
    /// Final ARAP energy, if the morph ran ARAP.
    pub arap_energy: Option<f64>,
    /// Volume of the rest mesh and of the pose, mm³.
    pub rest_volume_mm3: f64,
    /// Volume of the posed mesh, mm³.
    pub volume_mm3: f64,
    /// Surface area of the posed mesh, mm².
    pub area_mm2: f64,
    /// Extent of the pose's bounding box, mm.
    pub extent_mm: [f64; 3],
    /// Layers of the slice at the print's layer height.
    pub layers: usize,
    /// Masks of `mask_layers` layers spread over the height.
    pub masks: Vec<LayerMask>,
    /// The print estimate: time, filament, energy per layer and in total.
    pub estimate: Estimate,
    /// Seconds spent posing, slicing + masks, and estimating.
    pub timings_s: [f64; 3],
}

/// The grasp space of the sequence, in mm.
#[derive(Clone, Debug)]
pub struct Space {
    /// The convex hull, mm.
    pub hull: Mesh,
    /// Ellipsoid centres (mm) and semi-axes (mm), pose by pose, bones in rig
    /// order, the palm's last.
    pub ellipsoids: Vec<([f64; 3], [f64; 3])>,
    /// Hull volume, mm³.
    pub volume_mm3: f64,
    /// Hull area, mm².
    pub area_mm2: f64,
    /// Hull centroid, mm.
    pub centroid_mm: [f64; 3],
    /// Seconds spent.
    pub seconds: f64,
}

/// Everything the demo computed.
#[derive(Clone, Debug)]
pub struct Demo {
    /// Rig name.
    pub rig: String,
    /// Joint names, rig order.
    pub joints: Vec<String>,
    /// Where the mesh came from (a path, or the bundled hand's name).
    pub source: String,
    /// The settings it ran with.
    pub settings: DemoSettings,
    /// Vertices and faces of the hand.
    pub vertices: usize,
    /// Faces of the hand.
    pub faces: usize,
    /// Seconds to bind and factorise.
    pub setup_s: f64,
    /// The poses, open first.
    pub poses: Vec<PoseRun>,
    /// The grasp space of the sequence.
    pub space: Space,
}

/// A unit of work done, for progress bars: `done` of `total` steps, and what
/// comes next.
#[derive(Clone, Debug)]
pub struct Progress {
    /// Steps finished.
    pub done: usize,
    /// Steps in all.
    pub total: usize,
    /// What the step just started does.
    pub message: String,
}

/// The number of progress steps [`run`] reports for `settings`: setup, one per
/// pose to morph, the grasp space, one per pose to slice and estimate.
pub fn step_count(settings: &DemoSettings) -> usize {
    2 + 2 * (settings.steps + 1)
}

/// Run the pipeline on `mesh` (in `rig`'s rest pose, frame and units), calling
/// `progress` before each step. `source` names the mesh in the report.
pub fn run(
    mesh: &Mesh,
    rig: Rig,
    source: &str,
    settings: &DemoSettings,
    progress: &mut dyn FnMut(Progress),
) -> Result<Demo> {
    settings.validate()?;
    rig.preset(&settings.preset)?;
    let total = step_count(settings);
    let mut done = 0;
    let mut step = |done: &mut usize, message: String| {
        progress(Progress {
            done: *done,
            total,
            message,
        });
        *done += 1;
    };
    let s = settings.scale;
    let rig_name = rig.name.clone();
    let joints = rig.joint_names();

    step(&mut done, format!("binding {} to its rig", source));
    let t0 = Instant::now();
    let mut pose_settings = PoseSettings::default();
    pose_settings.morph.iterations = settings.iterations;
    let mut poser = Poser::new(mesh, rig, &pose_settings)?;
    let setup_s = t0.elapsed().as_secs_f64();
    let rest_volume = poser.rest().measures().volume * s * s * s;

    let n = settings.steps;
    let mut posed = Vec::with_capacity(n + 1);
    let mut joint_vectors = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let t = k as f64 / n as f64;
        step(
            &mut done,
            format!("posing {} at t = {t:.2}", settings.preset),
        );
        let t1 = Instant::now();
        let p = poser.pose_preset(&settings.preset, t)?;
        joint_vectors.push(p.angles.clone());
        posed.push((t, p, t1.elapsed().as_secs_f64()));
    }

    step(&mut done, "sweeping the grasp space".into());
    let t2 = Instant::now();
    let space_settings = SpaceSettings {
        include_palm: settings.include_palm,
        ..SpaceSettings::default()
    };
    let gs = GraspSpace::sweep(
        poser.rest(),
        poser.rig(),
        poser.binding(),
        &joint_vectors,
        &space_settings,
    )
    .map_err(|e| match e.renamed("poses", "steps") {
        Error::InvalidArgument(m) | Error::Singular(m)
            if m.contains("palm") && settings.include_palm =>
        {
            Error::setting(
                "include_palm",
                format!("{m}; with include_palm = false the grasp space leaves the palm out"),
            )
        }
        other => other,
    })?;
    let space = Space {
        hull: gs.hull.clone().scaled(s)?,
        ellipsoids: gs
            .ellipsoids
            .iter()
            .map(|e| {
                let a = e.ellipsoid.semi_axes();
                (e.ellipsoid.center.map(|c| c * s), a.map(|v| v * s))
            })
            .collect(),
        volume_mm3: gs.volume * s * s * s,
        area_mm2: gs.area * s * s,
        centroid_mm: gs.centroid.map(|c| c * s),
        seconds: t2.elapsed().as_secs_f64(),
    };

    let mut poses = Vec::with_capacity(n + 1);
    for (t, p, pose_s) in posed {
        step(
            &mut done,
            format!("slicing and estimating the pose at t = {t:.2}"),
        );
        let m = p.mesh.clone().scaled(s)?;
        // Into the build volume (turned only when it does not fit), on the
        // bed, as its STL file holds it (`orient::on_bed`): the report's
        // figures are then those of `morphwatt energy` on that file.
        let (m, placement, lift) = orient::on_bed(&m, &settings.printer).map_err(|e| match e {
            Error::InvalidSetting { message, .. } => {
                Error::InvalidArgument(format!("the pose at t = {t:.2}: {message}"))
            }
            other => other,
        })?;
        let t3 = Instant::now();
        let slices = slice::slice(&m, &SliceSettings::uniform(settings.print.layer_height_mm))
            .map_err(|e| e.renamed("heights", "layer_height_mm"))?;
        let masks = keep_masks(&slices, settings)?;
        let slice_s = t3.elapsed().as_secs_f64();
        let t4 = Instant::now();
        let estimate = model::estimate(&m, &settings.material, &settings.printer, &settings.print)
            .map_err(|e| match e {
                Error::InvalidMesh(msg) => {
                    Error::InvalidMesh(format!("the pose at t = {t:.2}: {msg}"))
                }
                other => other,
            })?;
        let meas = m.measures();
        poses.push(PoseRun {
            t,
            angles: p.angles,
            clamped: p.clamped,
            iterations: p.morph.iterations,
            arap_energy: p.morph.arap_energy.last().copied(),
            rest_volume_mm3: rest_volume,
            volume_mm3: meas.volume,
            area_mm2: meas.area,
            extent_mm: meas.aabb.extent(),
            layers: slices.layers.len(),
            masks,
            estimate,
            timings_s: [pose_s, slice_s, t4.elapsed().as_secs_f64()],
            mesh: m,
            placement,
            lift_mm: lift,
        });
    }
    Ok(Demo {
        rig: rig_name,
        joints,
        source: source.to_string(),
        settings: settings.clone(),
        vertices: mesh.vertex_count(),
        faces: mesh.face_count(),
        setup_s,
        poses,
        space,
    })
}

/// The bundled hand and rig through [`run`].
pub fn run_bundled(settings: &DemoSettings, progress: &mut dyn FnMut(Progress)) -> Result<Demo> {
    let (mesh, rig) = bundled::hand()?;
    run(&mesh, rig, bundled::HAND_NAME, settings, progress)
}

/// Coverage masks of `mask_layers` layers at the middles of equal height
/// bands (fractions (i + 1/2) / k of the layers), in the model frame.
fn keep_masks(slices: &slice::Slices, settings: &DemoSettings) -> Result<Vec<LayerMask>> {
    let n = slices.layers.len();
    if n == 0 {
        return Ok(Vec::new());
    }
    let k = settings.mask_layers.min(n);
    let mut picks: Vec<usize> = (0..k).map(|i| ((2 * i + 1) * n) / (2 * k)).collect();
    picks.dedup();
    let frame = mask::model_box(slices);
    picks
        .into_iter()
        .map(|i| {
            let layer = &slices.layers[i];
            let m = mask::rasterize_in(layer, settings.mask_resolution, frame, MaskMode::Coverage)?;
            Ok(LayerMask {
                layer: i,
                z: layer.z,
                area_mm2: layer.area,
                mask: m,
            })
        })
        .collect()
}
