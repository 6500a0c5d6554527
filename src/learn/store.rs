//! A data set on disk: a directory holding `manifest.json` and three npy
//! arrays per sample, written whole or not at all, read back checked, and
//! shards merged.
//!
//! # The format (version 1)
//! * `manifest.json`: [`Manifest`]: the family (seed, counts, bounds), the
//!   rest mesh's and the fixed settings' SHA-256, the mask frame, the
//!   names of the scalar and label columns, and per sample its pose, drawn
//!   settings, layer count, heat-up and totals and its files with their
//!   SHA-256. Nothing in it depends on the machine, the thread count or
//!   the time, so one seed gives the same bytes.
//! * `sample-NNNNNN.masks.npy`: u8, `layers x R x R` (0 outside to 255
//!   inside, row 0 at +y).
//! * `sample-NNNNNN.scalars.npy`: f32, `layers x 14`, the columns
//!   `manifest["scalars"]` names (`learn::layers`).
//! * `sample-NNNNNN.labels.npy`: f64, `layers x 2`: the physics model's
//!   energy (J, wall) and time (s) per layer (`manifest["labels"]`).
//! * `sample-NNNNNN.stl`, when asked for: the pose as printed (binary STL,
//!   mm, on the bed): `morphwatt energy` on it gives the labels.
//!
//! In Python: `m = json.load(open(d + "/manifest.json"))`, then
//! `numpy.load(d + "/" + s["files"]["masks"]["name"])` for each sample `s`
//! of `m["samples"]`.
//!
//! A directory is written beside its destination under a hidden name and
//! renamed into place when every file is in; a failed run leaves nothing
//! at the destination.

use crate::learn::family::{FamilySpec, Ranges, Sample};
use crate::learn::layers::Frame;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// The `format` of a manifest.
pub const FORMAT: &str = "morphwatt-dataset";

/// The format version this build writes and reads.
pub const VERSION: u32 = 1;

/// The label columns.
pub const LABELS: [&str; 2] = ["energy_j", "time_s"];

/// The manifest file's name.
pub const MANIFEST: &str = "manifest.json";

/// Largest manifest read.
const MAX_MANIFEST_BYTES: u64 = 256 << 20;

/// Largest array file read (a 1M-layer sample of 512 x 512 masks would not
/// fit; 1 GiB is a 32 x 32 family of a million layers).
const MAX_ARRAY_BYTES: u64 = 1 << 30;

/// One file of a sample.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FileRecord {
    /// File name in the data set's directory.
    pub name: String,
    /// Its SHA-256, hex.
    pub sha256: String,
    /// Its length, bytes.
    pub bytes: u64,
}

/// The files of a sample.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Files {
    /// The masks.
    pub masks: FileRecord,
    /// The scalars.
    pub scalars: FileRecord,
    /// The labels.
    pub labels: FileRecord,
    /// The pose as printed (binary STL, mm, on the bed), when kept.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub mesh: Option<FileRecord>,
}

impl Files {
    /// Every file, the mesh last when kept.
    pub fn all(&self) -> impl Iterator<Item = &FileRecord> {
        [&self.masks, &self.scalars, &self.labels]
            .into_iter()
            .chain(self.mesh.as_ref())
    }
}

/// A sample as the manifest lists it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SampleRecord {
    /// Its pose and drawn settings.
    #[serde(flatten)]
    pub sample: Sample,
    /// Layers printed.
    pub layers: usize,
    /// The heat-up before the first layer: energy (J) and time (s).
    pub heat_up_j: f64,
    /// Heat-up time, s.
    pub heat_up_s: f64,
    /// The whole print, heat-up included: energy, J.
    pub total_j: f64,
    /// The whole print, s.
    pub time_s: f64,
    /// The largest section area outside the mask frame, mm^2.
    pub clipped_mm2: f64,
    /// Its files.
    pub files: Files,
}

/// A data set's manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`FORMAT`].
    pub format: String,
    /// [`VERSION`].
    pub version: u32,
    /// The mesh's file name.
    pub mesh: String,
    /// SHA-256 of the rest mesh in mm (positions as f64 and faces as u32,
    /// little-endian).
    pub mesh_sha256: String,
    /// The rig's name.
    pub rig: String,
    /// The factor from the file's units to mm.
    pub scale: f64,
    /// Material name.
    pub material: String,
    /// Printer name.
    pub printer: String,
    /// SHA-256 of the fixed print settings (every setting not drawn):
    /// data sets merge and train together only when equal.
    pub settings_sha256: String,
    /// The fixed settings' feature speeds, mm/s (perimeters, external and
    /// small perimeters, infill, solid and top solid infill, supports,
    /// first layer, skirt): a speed factor of 1.
    pub speeds_mm_s: [f64; 9],
    /// The family.
    pub family: FamilySpec,
    /// The bounds of the drawn settings.
    pub ranges: Ranges,
    /// The masks' frame.
    pub frame: Frame,
    /// The scalar columns.
    pub scalars: Vec<String>,
    /// The label columns.
    pub labels: Vec<String>,
    /// `[i, n]` for shard i of n (from 0), `None` for a whole set.
    pub shard: Option<[usize; 2]>,
    /// The samples, by index.
    pub samples: Vec<SampleRecord>,
}

impl Manifest {
    /// The manifest's bytes: pretty JSON and a newline.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let mut b = serde_json::to_vec_pretty(self)
            .map_err(|e| Error::Internal(format!("serializing a manifest: {e}")))?;
        b.push(b'\n');
        Ok(b)
    }

    /// Everything but the shard and the samples: what shards of one family
    /// share.
    pub fn header(&self) -> Manifest {
        Manifest {
            shard: None,
            samples: Vec::new(),
            ..self.clone()
        }
    }

    /// The manifest in `bytes` (named `name` in errors), checked: format,
    /// version, columns, frame.
    pub fn from_bytes(bytes: &[u8], name: &str) -> Result<Manifest> {
        let m: Manifest = serde_json::from_slice(bytes).map_err(|e| {
            Error::parse(
                name,
                crate::error::Location::Whole,
                format!("not a data set manifest: {e}"),
            )
        })?;
        let bad = |msg: String| Error::InvalidArgument(format!("{name}: {msg}"));
        if m.format != FORMAT {
            return Err(bad(format!("format '{}', not '{FORMAT}'", m.format)));
        }
        if m.version != VERSION {
            return Err(bad(format!(
                "format version {}, this morphwatt reads version {VERSION}",
                m.version
            )));
        }
        let scalars: Vec<String> = crate::learn::layers::SCALARS
            .iter()
            .map(|s| s.to_string())
            .collect();
        if m.scalars != scalars || m.labels != LABELS.map(String::from) {
            return Err(bad(format!(
                "columns {:?} / {:?}, this morphwatt has {:?} / {:?}",
                m.scalars, m.labels, scalars, LABELS
            )));
        }
        m.frame.validate().map_err(|e| bad(e.to_string()))?;
        Ok(m)
    }

    /// Layers over all samples.
    pub fn layer_count(&self) -> usize {
        self.samples.iter().map(|s| s.layers).sum()
    }
}

/// Hex SHA-256 of `bytes`.
pub fn sha256(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A directory being written: files go into a hidden sibling of `dest`,
/// which [`Staging::commit`] renames to `dest`; dropped uncommitted, it is
/// removed.
pub struct Staging {
    dir: PathBuf,
    dest: PathBuf,
    done: bool,
}

impl Staging {
    /// Start writing `dest`, which must not exist or be an empty directory.
    pub fn new(dest: &Path) -> Result<Staging> {
        if dest.exists() {
            let empty = std::fs::read_dir(dest).map_err(io(dest))?.next().is_none();
            if !empty {
                return Err(Error::InvalidArgument(format!(
                    "{} exists and is not an empty directory: a data set is written to a new one",
                    dest.display()
                )));
            }
        }
        let name = dest.file_name().ok_or_else(|| {
            Error::InvalidArgument(format!("{} names no directory", dest.display()))
        })?;
        let dir = dest.with_file_name(format!(
            ".{}.partial-{}",
            name.to_string_lossy(),
            std::process::id()
        ));
        if dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(io(&dir))?;
        }
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        Ok(Staging {
            dir,
            dest: dest.to_path_buf(),
            done: false,
        })
    }

    /// Write the file `name` and return its record.
    pub fn write(&self, name: &str, bytes: &[u8]) -> Result<FileRecord> {
        let path = self.dir.join(name);
        std::fs::write(&path, bytes).map_err(io(&path))?;
        Ok(FileRecord {
            name: name.to_string(),
            sha256: sha256(bytes),
            bytes: bytes.len() as u64,
        })
    }

    /// Write the manifest and move the directory into place.
    pub fn commit(mut self, manifest: &Manifest) -> Result<()> {
        self.write(MANIFEST, &manifest.to_bytes()?)?;
        if self.dest.exists() {
            std::fs::remove_dir(&self.dest).map_err(io(&self.dest))?;
        }
        std::fs::rename(&self.dir, &self.dest).map_err(io(&self.dest))?;
        self.done = true;
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

/// The arrays of one sample.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleArrays {
    /// Layers.
    pub layers: usize,
    /// Masks, `layers x R x R`.
    pub masks: Vec<u8>,
    /// Scalars, `layers x scalars`.
    pub scalars: Vec<f32>,
    /// Labels, `layers x 2`.
    pub labels: Vec<f64>,
}

/// A data set directory, its manifest read and checked.
#[derive(Clone, Debug)]
pub struct Dataset {
    /// The directory.
    pub dir: PathBuf,
    /// Its manifest.
    pub manifest: Manifest,
}

impl Dataset {
    /// Open the data set in `dir`: its manifest read and checked (format,
    /// version, columns). The arrays are read by [`Dataset::sample`].
    pub fn open(dir: &Path) -> Result<Dataset> {
        let path = dir.join(MANIFEST);
        if !path.exists() && dir.is_dir() {
            return Err(Error::InvalidArgument(format!(
                "{}: no {MANIFEST}: not a data set, or one whose writing did not finish",
                dir.display()
            )));
        }
        let bytes = crate::file::read_bytes(&path, MAX_MANIFEST_BYTES, "data set manifest")?;
        let m = Manifest::from_bytes(&bytes, &path.display().to_string())?;
        Ok(Dataset {
            dir: dir.to_path_buf(),
            manifest: m,
        })
    }

    /// The bytes of `f`, checked against its record.
    fn file(&self, f: &FileRecord) -> Result<Vec<u8>> {
        if f.name.contains('/') || f.name.contains('\\') || f.name.starts_with('.') {
            return Err(Error::InvalidArgument(format!(
                "{}: the manifest names the file '{}' outside the data set",
                self.dir.display(),
                f.name
            )));
        }
        let path = self.dir.join(&f.name);
        let bytes = crate::file::read_bytes(&path, MAX_ARRAY_BYTES, "data set array")?;
        let h = sha256(&bytes);
        if h != f.sha256 {
            return Err(Error::InvalidArgument(format!(
                "{}: corrupted: its SHA-256 is {h}, the manifest says {} ({} bytes, {} expected)",
                path.display(),
                f.sha256,
                bytes.len(),
                f.bytes
            )));
        }
        Ok(bytes)
    }

    /// The arrays of the `k`-th sample of the manifest, each file checked
    /// against its SHA-256 and its shape.
    pub fn sample(&self, k: usize) -> Result<SampleArrays> {
        let s = self.manifest.samples.get(k).ok_or_else(|| {
            Error::InvalidArgument(format!("sample {k} of {}", self.manifest.samples.len()))
        })?;
        let (l, r) = (s.layers, self.manifest.frame.resolution);
        let named = |f: &FileRecord| self.dir.join(&f.name).display().to_string();
        let (_, masks) = super::npy::from_bytes::<u8>(
            &self.file(&s.files.masks)?,
            &named(&s.files.masks),
            &[Some(l), Some(r), Some(r)],
        )?;
        let (_, scalars) = super::npy::from_bytes::<f32>(
            &self.file(&s.files.scalars)?,
            &named(&s.files.scalars),
            &[Some(l), Some(self.manifest.scalars.len())],
        )?;
        let (_, labels) = super::npy::from_bytes::<f64>(
            &self.file(&s.files.labels)?,
            &named(&s.files.labels),
            &[Some(l), Some(LABELS.len())],
        )?;
        Ok(SampleArrays {
            layers: l,
            masks,
            scalars,
            labels,
        })
    }

    /// Check every file of every sample against its SHA-256.
    pub fn verify(&self) -> Result<()> {
        for s in &self.manifest.samples {
            for f in s.files.all() {
                self.file(f)?;
            }
        }
        Ok(())
    }
}

/// Merge the shards in `dirs` (every shard of one family, each once, in
/// any order) into the data set `out`: byte for byte the set one run
/// without `--shard` writes. Every file is checked against its SHA-256
/// first.
///
/// Errors: a directory that is not a shard (or not a data set), shards of
/// different families or shard counts, a shard given twice or missing (by
/// number), a corrupted or missing file (named), an `out` that is not new.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Manifest> {
    if dirs.is_empty() {
        return Err(Error::InvalidArgument("no shards to merge".into()));
    }
    let sets: Vec<Dataset> = dirs
        .iter()
        .map(|d| Dataset::open(d))
        .collect::<Result<_>>()?;
    let n = match sets[0].manifest.shard {
        Some([_, n]) => n,
        None => {
            return Err(Error::InvalidArgument(format!(
                "{} is a whole data set, not a shard",
                sets[0].dir.display()
            )))
        }
    };
    let header = sets[0].manifest.header();
    let mut seen = vec![None::<&Path>; n];
    for d in &sets {
        let [i, count] = d.manifest.shard.ok_or_else(|| {
            Error::InvalidArgument(format!(
                "{} is a whole data set, not a shard",
                d.dir.display()
            ))
        })?;
        if count != n || i >= n {
            return Err(Error::InvalidArgument(format!(
                "{} is shard {i}/{count}, {} is of {n} shards",
                d.dir.display(),
                sets[0].dir.display()
            )));
        }
        if d.manifest.header() != header {
            return Err(Error::InvalidArgument(format!(
                "{} is of another family than {} (mesh, rig, settings, seed or bounds differ)",
                d.dir.display(),
                sets[0].dir.display()
            )));
        }
        if let Some(first) = seen[i] {
            return Err(Error::InvalidArgument(format!(
                "shard {i}/{n} is given twice: {} and {}",
                first.display(),
                d.dir.display()
            )));
        }
        seen[i] = Some(&d.dir);
    }
    if let Some(i) = seen.iter().position(|s| s.is_none()) {
        return Err(Error::InvalidArgument(format!(
            "shard {i}/{n} is missing ({} of {n} given)",
            sets.len()
        )));
    }
    let mut records: Vec<(&Dataset, &SampleRecord)> = sets
        .iter()
        .flat_map(|d| d.manifest.samples.iter().map(move |s| (d, s)))
        .collect();
    records.sort_by_key(|(_, s)| s.sample.index);
    let total = header.family.poses;
    if records.len() != total
        || records
            .iter()
            .enumerate()
            .any(|(k, (_, s))| s.sample.index != k)
    {
        return Err(Error::InvalidArgument(format!(
            "the shards hold {} samples, not the family's {total} indexed 0 to {}",
            records.len(),
            total.saturating_sub(1)
        )));
    }
    let staging = Staging::new(out)?;
    for (d, s) in &records {
        for f in s.files.all() {
            let bytes = d.file(f)?;
            staging.write(&f.name, &bytes)?;
        }
    }
    let merged = Manifest {
        samples: records.iter().map(|(_, s)| (*s).clone()).collect(),
        ..header
    };
    staging.commit(&merged)?;
    Ok(merged)
}
