//! `dataset`: the morphed family of a rigged hand as a data set of layer
//! masks, scalars and physics labels (`learn::dataset`); `dataset merge`
//! joins its shards.

use crate::args::{flagged, parse_temperature, Flags, PrintArgs, PRINT_FLAGS};
use crate::output::{emit, ln};
use crate::scale::ScaleArgs;
use indicatif::{ProgressBar, ProgressStyle};
use morphwatt::grasp::rig::Rig;
use morphwatt::learn::dataset::{self, Job, Shard, Source};
use morphwatt::learn::family::{FamilySpec, Ranges};
use morphwatt::learn::layers::Frame;
use morphwatt::learn::store::{self, Manifest};
use morphwatt::{Error, Result};
use serde::Serialize;
use std::path::PathBuf;

/// Pose a rigged hand through its grasp space (the rig's preset sequences,
/// then random poses near them), draw print settings within bounds for
/// each pose, slice it, and write each layer's mask, scalars and the
/// physics model's energy and time (J, s) as npy arrays with a JSON
/// manifest (docs/learn.md). The same seed gives the same bytes;
/// `--shard i/n` writes one part, `dataset merge` joins the parts.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct DatasetArgs {
    #[command(subcommand)]
    merge: Option<DatasetCmd>,
    /// Hand mesh in the rig's rest pose, frame and units (welded on load).
    #[arg(required = true)]
    mesh: Option<PathBuf>,
    /// Rig file (JSON, format morphwatt-rig; see data/rigs/).
    #[arg(long, required = true)]
    rig: Option<PathBuf>,
    /// Samples in the family.
    #[arg(long, default_value_t = 200)]
    poses: usize,
    /// Seed of every draw.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Points along each preset's sequence before the random poses (0: only
    /// random poses).
    #[arg(long, default_value_t = 4)]
    preset_steps: usize,
    /// Every sample in this preset's pose, only the settings drawn (a
    /// single-pose data set).
    #[arg(long, value_name = "PRESET")]
    only: Option<String>,
    /// How far a random pose's angles move from their blend of presets, as
    /// a fraction of each joint's range.
    #[arg(long, default_value_t = 0.1)]
    jitter: f64,
    /// Bounds of the nozzle set-point T_n, LO:HI (kelvin, or Celsius with
    /// a C) [default: the set-point -+ 10 K].
    #[arg(long, value_name = "LO:HI")]
    nozzle_temp_range: Option<String>,
    /// Bounds of the set-point gradient, LO:HI (K/mm) [default: -0.05:0.05].
    #[arg(long, value_name = "LO:HI", allow_hyphen_values = true)]
    temp_gradient_range: Option<String>,
    /// Bounds of the factor on every feature speed, LO:HI [default: 0.7:1.3].
    #[arg(long, value_name = "LO:HI")]
    speed_factor_range: Option<String>,
    /// Bounds of the layer thickness d, LO:HI (mm) [default: 0.75 to 1.5
    /// times the layer height].
    #[arg(long, value_name = "LO:HI")]
    layer_height_range: Option<String>,
    /// Mask side in pixels.
    #[arg(long, default_value_t = 32)]
    mask_resolution: usize,
    /// Side of the masks' square in mm [default: 1.1 times the rest
    /// mesh's longest side, rounded up to 5 mm].
    #[arg(long, value_name = "MM")]
    mask_frame: Option<f64>,
    /// Write shard i of n only (from 0: 0/4 .. 3/4, as a Slurm array's task
    /// id); `dataset merge` joins the shards.
    #[arg(long, value_name = "i/n")]
    shard: Option<String>,
    /// Keep each pose as printed (binary STL, mm) beside its arrays.
    #[arg(long)]
    keep_meshes: bool,
    /// The new directory to write (must not exist, or be empty).
    #[arg(long, required = true)]
    out: Option<PathBuf>,
    #[command(flatten)]
    print: PrintArgs,
    #[command(flatten)]
    scale: ScaleArgs,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Subcommand)]
enum DatasetCmd {
    Merge(MergeArgs),
}

/// Join the shards of one family (written with `dataset --shard i/n`, each
/// once, in any order) into one data set: byte for byte what one run
/// without --shard writes. Every file is checked against its SHA-256.
#[derive(clap::Args)]
struct MergeArgs {
    /// The shards' directories.
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// The new directory to write (must not exist, or be empty).
    #[arg(long)]
    out: PathBuf,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

/// The data set's fields and the flags that set them.
const DATASET_FLAGS: Flags = &[
    ("poses", "--poses"),
    ("preset_steps", "--preset-steps"),
    ("jitter", "--jitter"),
    ("nozzle_temp_k", "--nozzle-temp-range"),
    ("temp_gradient_k_mm", "--temp-gradient-range"),
    ("speed_factor", "--speed-factor-range"),
    ("layer_height_mm", "--layer-height-range"),
    ("resolution", "--mask-resolution"),
    ("side_mm", "--mask-frame"),
];

/// `LO:HI` of `flag`, each end parsed by `one`.
fn range(
    flag: &str,
    text: &Option<String>,
    one: impl Fn(&str) -> std::result::Result<f64, String>,
) -> Result<Option<[f64; 2]>> {
    let Some(t) = text else { return Ok(None) };
    let bad = |why: String| Error::InvalidArgument(format!("{flag} '{t}': {why}"));
    let (lo, hi) = t
        .split_once(':')
        .ok_or_else(|| bad("expected LO:HI".into()))?;
    Ok(Some([one(lo).map_err(&bad)?, one(hi).map_err(&bad)?]))
}

fn number(s: &str) -> std::result::Result<f64, String> {
    s.trim()
        .parse::<f64>()
        .map_err(|_| format!("'{s}' is not a number"))
}

/// What `dataset` and `dataset merge` report.
#[derive(Serialize)]
struct DatasetReport<'a> {
    out: String,
    samples: usize,
    layers: usize,
    shard: Option<[usize; 2]>,
    frame: Frame,
    ranges: Ranges,
    seconds: f64,
    #[serde(skip)]
    manifest: &'a Manifest,
}

fn report(out: &std::path::Path, m: &Manifest, seconds: f64, json: bool) -> Result<()> {
    let r = DatasetReport {
        out: out.display().to_string(),
        samples: m.samples.len(),
        layers: m.layer_count(),
        shard: m.shard,
        frame: m.frame,
        ranges: m.ranges,
        seconds,
        manifest: m,
    };
    emit(json, &r, || {
        let mut t = String::new();
        let of = match r.manifest.shard {
            Some([i, n]) => format!(" (shard {i}/{n} of {})", r.manifest.family.poses),
            None => String::new(),
        };
        ln!(
            t,
            "{}: {} samples{of}, {} layers, {} x {} masks over {} mm, in {:.1} s",
            r.out,
            r.samples,
            r.layers,
            r.frame.resolution,
            r.frame.resolution,
            r.frame.side_mm,
            seconds
        );
        t
    })
}

pub fn run_dataset(a: &DatasetArgs) -> Result<()> {
    if let Some(DatasetCmd::Merge(m)) = &a.merge {
        let t0 = std::time::Instant::now();
        let manifest = store::merge(&m.shards, &m.out)?;
        return report(&m.out, &manifest, t0.elapsed().as_secs_f64(), m.json);
    }
    // clap requires these without the subcommand.
    let (Some(mesh_path), Some(rig_path), Some(out)) = (&a.mesh, &a.rig, &a.out) else {
        return Err(Error::InvalidArgument(
            "dataset needs MESH, --rig and --out".into(),
        ));
    };
    let table = [DATASET_FLAGS, PRINT_FLAGS].concat();
    let flag = |e| flagged(e, &table);
    let material = a.print.material()?;
    let printer = a.print.printer()?;
    let base = a.print.settings(&material, false)?;
    let rig = Rig::load(rig_path)?;
    let (mesh, rig, scale) = a.scale.load_rigged(mesh_path, rig)?;
    let mut ranges = Ranges::around(&base);
    for (flag_name, text, field, kelvin) in [
        (
            "--nozzle-temp-range",
            &a.nozzle_temp_range,
            &mut ranges.nozzle_temp_k,
            true,
        ),
        (
            "--temp-gradient-range",
            &a.temp_gradient_range,
            &mut ranges.temp_gradient_k_mm,
            false,
        ),
        (
            "--speed-factor-range",
            &a.speed_factor_range,
            &mut ranges.speed_factor,
            false,
        ),
        (
            "--layer-height-range",
            &a.layer_height_range,
            &mut ranges.layer_height_mm,
            false,
        ),
    ] {
        let r = if kelvin {
            range(flag_name, text, parse_temperature)?
        } else {
            range(flag_name, text, number)?
        };
        if let Some(r) = r {
            *field = r;
        }
    }
    let mut frame = Frame::for_rest(&mesh)?;
    frame.resolution = a.mask_resolution;
    if let Some(side) = a.mask_frame {
        frame.side_mm = side;
    }
    let shard = a.shard.as_deref().map(str::parse::<Shard>).transpose()?;
    let job = Job {
        family: FamilySpec {
            preset_steps: a.preset_steps,
            only: a.only.clone(),
            jitter: a.jitter,
            ..FamilySpec::new(a.poses, a.seed)
        },
        ranges,
        frame,
        shard,
        keep_meshes: a.keep_meshes,
    };
    let name = mesh_path.file_name().map_or_else(
        || mesh_path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let src = Source {
        mesh: &mesh,
        rig: &rig,
        mesh_name: &name,
        scale,
        material: &material,
        printer: &printer,
        base: &base,
    };
    // Hidden when stderr is not a terminal (CI logs, pipes).
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("{bar:30.cyan/blue} {pos}/{len} samples [{elapsed}<{eta}]")
            .expect("a valid progress template")
            .progress_chars("=> "),
    );
    let t0 = std::time::Instant::now();
    let progress = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let manifest = match dataset::build(&src, &job, out, &progress) {
        Ok(m) => m,
        Err(e) => {
            bar.abandon();
            return Err(flag(e));
        }
    };
    bar.finish_and_clear();
    report(out, &manifest, t0.elapsed().as_secs_f64(), a.json)
}
