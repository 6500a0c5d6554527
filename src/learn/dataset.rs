//! The morphed family as a data set (paper section 4.2): each sample of a
//! [`family`] posed by the rig (`grasp::pose`, ARAP),
//! placed on the bed as `morphwatt energy` places a part
//! (`energy::orient::on_bed`), sliced at its drawn layer thickness, its
//! layers' inputs taken (`learn::layers`) and labelled by the physics
//! model (`energy::model::estimate`: per-layer energy, J, and time, s),
//! then written (`learn::store`).
//!
//! Samples are computed in parallel (rayon; one bound and factorised
//! [`Poser`] per worker) and each depends only on its index and the seed,
//! so the bytes do not depend on the thread count, and shard `i` of `n`
//! ([`Shard`]) writes the samples `[i N / n, (i + 1) N / n)` exactly as the
//! whole run writes them.

use crate::energy::material::Material;
use crate::energy::model::{self, PrintSettings};
use crate::energy::orient;
use crate::energy::printer::Printer;
use crate::grasp::pose::{PoseSettings, Poser};
use crate::grasp::rig::Rig;
use crate::learn::family::{self, FamilySpec, Ranges, Sample};
use crate::learn::layers::{self, Frame, SCALARS};
use crate::learn::npy;
use crate::learn::store::{self, Files, Manifest, SampleRecord, Staging, LABELS};
use crate::mesh::Mesh;
use crate::slice::{self, SliceSettings};
use crate::{Error, Result};
use rayon::prelude::*;
use std::path::Path;
use std::str::FromStr;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Shard `index` of `count` (from 0, as a Slurm array's task id).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard, 0 to `count - 1`.
    pub index: usize,
    /// Shards in all, at least 1.
    pub count: usize,
}

impl Shard {
    /// The samples of this shard of a family of `n`.
    pub fn range(&self, n: usize) -> std::ops::Range<usize> {
        // n <= MAX_POSES and count <= n + ..., in u128 against overflow.
        let at = |i: usize| ((i as u128 * n as u128) / self.count as u128) as usize;
        at(self.index)..at(self.index + 1)
    }
}

impl FromStr for Shard {
    type Err = Error;
    /// `i/n`: shard i of n, 0 <= i < n.
    fn from_str(s: &str) -> Result<Shard> {
        let bad = |why: &str| Error::InvalidArgument(format!("shard '{s}': {why}"));
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| bad("expected i/n, shard i of n counted from 0 (0/4 .. 3/4)"))?;
        let parse = |t: &str| {
            t.trim()
                .parse::<usize>()
                .map_err(|_| bad("i and n must be whole numbers"))
        };
        let (index, count) = (parse(i)?, parse(n)?);
        if count == 0 || count > family::MAX_POSES {
            return Err(bad(&format!("n must be 1 to {}", family::MAX_POSES)));
        }
        if index >= count {
            return Err(bad(&format!(
                "shard {index} of {count} does not exist: shards are numbered 0 to {}",
                count - 1
            )));
        }
        Ok(Shard { index, count })
    }
}

/// What a data set is drawn from: the rest mesh and its rig (both in mm),
/// the fixed settings, and names for the manifest.
pub struct Source<'a> {
    /// The rest mesh, mm.
    pub mesh: &'a Mesh,
    /// Its rig, mm.
    pub rig: &'a Rig,
    /// The mesh's file name.
    pub mesh_name: &'a str,
    /// The factor the file was scaled by to mm.
    pub scale: f64,
    /// The material.
    pub material: &'a Material,
    /// The printer.
    pub printer: &'a Printer,
    /// The fixed settings; the drawn ones replace theirs per sample.
    pub base: &'a PrintSettings,
}

/// What to draw and write.
#[derive(Clone, Debug)]
pub struct Job {
    /// The family.
    pub family: FamilySpec,
    /// Bounds of the drawn settings.
    pub ranges: Ranges,
    /// The masks' frame.
    pub frame: Frame,
    /// This shard (`None`: the whole family).
    pub shard: Option<Shard>,
    /// Keep each pose as printed (binary STL) beside its arrays.
    pub keep_meshes: bool,
}

/// SHA-256 of a mesh: its positions as f64 and faces as u32, little-endian.
pub fn mesh_sha256(mesh: &Mesh) -> String {
    let mut b = Vec::with_capacity(mesh.vertex_count() * 24 + mesh.face_count() * 12);
    for p in mesh.positions() {
        for c in p {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    for f in mesh.faces() {
        for v in f {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    store::sha256(&b)
}

/// SHA-256 of the settings a data set fixes but its speeds: `base` with the
/// drawn fields and the feature speeds set to 0, by its Rust debug text
/// (every field, round-trip precision). The speeds are compared by value
/// (a factor times the data set's, [`crate::learn::store::Manifest`]'s
/// `speeds_mm_s`).
pub fn settings_sha256(base: &PrintSettings) -> String {
    let mut s = family::Draw {
        nozzle_temp_k: 0.0,
        temp_gradient_k_mm: 0.0,
        speed_factor: 1.0,
        layer_height_mm: 0.0,
    }
    .apply(base);
    for v in family::feature_speeds(&mut s.speeds) {
        *v = 0.0;
    }
    store::sha256(format!("{s:?}").as_bytes())
}

/// A sample's error with the sample named.
fn in_sample(s: &Sample, e: Error) -> Error {
    let what = match &s.kind {
        family::PoseKind::Preset { name, t } => format!("sample {} ({name} at t = {t})", s.index),
        family::PoseKind::Random => format!("sample {} (a random pose)", s.index),
    };
    match e {
        Error::InvalidMesh(m) => Error::InvalidMesh(format!("{what}: {m}")),
        other => other.prefixed(&format!("{what}: ")),
    }
}

/// Pose, place, slice, label and write one sample.
fn one(
    poser: &mut Poser,
    src: &Source,
    job: &Job,
    s: &Sample,
    out: &Staging,
) -> Result<SampleRecord> {
    let posed = poser.pose(&s.angles)?;
    let (mesh, _, _) = orient::on_bed(&posed.mesh, src.printer)?;
    let settings = s.settings.apply(src.base);
    let est = model::estimate(&mesh, src.material, src.printer, &settings)?;
    let slices = slice::slice(&mesh, &SliceSettings::uniform(settings.layer_height_mm))?;
    let x = layers::inputs(&slices, &settings, &s.settings, &job.frame)?;
    if est.layers.len() != x.layers {
        return Err(Error::Internal(format!(
            "the estimate has {} layers, the slices {}",
            est.layers.len(),
            x.layers
        )));
    }
    let labels: Vec<f64> = est
        .layers
        .iter()
        .flat_map(|l| [l.energy.total_j(), l.time_s])
        .collect();
    let layer_j: f64 = est.layers.iter().map(|l| l.energy.total_j()).sum();
    let r = job.frame.resolution;
    let stem = format!("sample-{:06}", s.index);
    let files = Files {
        masks: out.write(
            &format!("{stem}.masks.npy"),
            &npy::to_bytes(&[x.layers, r, r], &x.masks)?,
        )?,
        scalars: out.write(
            &format!("{stem}.scalars.npy"),
            &npy::to_bytes(&[x.layers, SCALARS.len()], &x.scalars)?,
        )?,
        labels: out.write(
            &format!("{stem}.labels.npy"),
            &npy::to_bytes(&[x.layers, LABELS.len()], &labels)?,
        )?,
        mesh: if job.keep_meshes {
            let mut b = Vec::new();
            mesh.write_to(&mut b, crate::mesh::Format::Stl)
                .map_err(|e| Error::Internal(format!("an STL in memory: {e}")))?;
            Some(out.write(&format!("{stem}.stl"), &b)?)
        } else {
            None
        },
    };
    Ok(SampleRecord {
        sample: s.clone(),
        layers: x.layers,
        heat_up_j: est.energy.total_j() - layer_j,
        heat_up_s: est.heat_up_s,
        total_j: est.energy.total_j(),
        time_s: est.time_s,
        clipped_mm2: x.clipped_mm2,
        files,
    })
}

/// Draw, compute and write the data set (or the shard) `job` of `src` to
/// the new directory `out`, calling `progress(done, total)` as samples
/// finish. Returns the manifest written.
///
/// Errors: an invalid family, bounds or frame (the error names the field);
/// a rig without the preset asked for; a sample whose pose or settings
/// the model refuses (the sample named); an `out` that exists and is not
/// empty. On an error nothing is left at `out`.
pub fn build(
    src: &Source,
    job: &Job,
    out: &Path,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Manifest> {
    job.frame.validate()?;
    src.material.validate()?;
    src.printer.validate()?;
    src.base.validate(src.material)?;
    let n = job.family.poses;
    let range = job.shard.map_or(0..n, |s| s.range(n));
    let samples = family::samples(src.rig, &job.family, &job.ranges, range)?;
    let staging = Staging::new(out)?;
    let done = AtomicUsize::new(0);
    let total = samples.len();
    progress(0, total);
    let settings = PoseSettings::default();
    let records: Vec<SampleRecord> = samples
        .par_iter()
        .map_init(
            || Poser::new(src.mesh, src.rig.clone(), &settings),
            |poser, s| {
                let r = match poser {
                    Ok(p) => one(p, src, job, s, &staging).map_err(|e| in_sample(s, e)),
                    Err(e) => Err(Error::InvalidArgument(format!(
                        "binding the mesh to its rig: {e}"
                    ))),
                };
                progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                r
            },
        )
        .collect::<Result<_>>()?;
    let manifest = Manifest {
        format: store::FORMAT.into(),
        version: store::VERSION,
        mesh: src.mesh_name.into(),
        mesh_sha256: mesh_sha256(src.mesh),
        rig: src.rig.name.clone(),
        scale: src.scale,
        material: src.material.name.clone(),
        printer: src.printer.name.clone(),
        settings_sha256: settings_sha256(src.base),
        speeds_mm_s: family::speed_values(&src.base.speeds),
        family: job.family.clone(),
        ranges: job.ranges,
        frame: job.frame,
        scalars: SCALARS.iter().map(|s| s.to_string()).collect(),
        labels: LABELS.iter().map(|s| s.to_string()).collect(),
        shard: job.shard.map(|s| [s.index, s.count]),
        samples: records,
    };
    staging.commit(&manifest)?;
    Ok(manifest)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_split_a_family_in_order_and_bad_shards_are_named() {
        for (n, count) in [(10, 4), (3, 5), (1, 1), (7, 7)] {
            let mut next = 0;
            for index in 0..count {
                let r = Shard { index, count }.range(n);
                assert_eq!(r.start, next);
                next = r.end;
            }
            assert_eq!(next, n);
        }
        assert_eq!(
            "2/4".parse::<Shard>().unwrap(),
            Shard { index: 2, count: 4 }
        );
        for bad in ["3/2", "4/4", "1/0", "a/2", "2", "-1/2"] {
            let e = bad.parse::<Shard>().unwrap_err().to_string();
            assert!(e.contains(bad), "{e}");
        }
    }

    #[test]
    fn the_fixed_settings_hash_ignores_the_drawn_ones_and_the_feature_speeds() {
        let m = crate::energy::material::resolve("tpu").unwrap();
        let b = PrintSettings::for_material(&m);
        let drawn = family::Draw {
            nozzle_temp_k: 500.0,
            temp_gradient_k_mm: 0.1,
            speed_factor: 1.0,
            layer_height_mm: 0.3,
        }
        .apply(&b);
        assert_eq!(settings_sha256(&b), settings_sha256(&drawn));
        let mut other = b;
        other.infill.density = 0.3;
        assert_ne!(settings_sha256(&b), settings_sha256(&other));
        let mut faster = b;
        faster.speeds.infill_mm_s *= 2.0;
        assert_eq!(settings_sha256(&b), settings_sha256(&faster));
        faster.travel_speed_mm_s *= 2.0;
        assert_ne!(settings_sha256(&b), settings_sha256(&faster));
    }
}
