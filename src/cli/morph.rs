//! Deformation and kinematics: `morph` (Laplacian editing or ARAP on handle
//! vertices), `pose` (a hand by its rig) and `fk` (forward kinematics and the
//! Jacobian of a DH chain).

use crate::args::{flagged, out_format, Flags, PoseTarget, MAX_SIDE_FILE_BYTES};
use crate::output::{emit, ln, print};
use crate::scale::{warn_size, ScaleArgs};
use clap::ValueEnum;
use morphwatt::grasp::kinematics::{Chain, Convention, LimitPolicy};
use morphwatt::grasp::pose::{PoseSettings, Poser};
use morphwatt::grasp::rig::Rig;
use morphwatt::mesh::measure::signed_volume;
use morphwatt::morph::{Constraint, Handles, Method, MorphSettings, Morpher, WeightScheme};
use morphwatt::{Error, LoadOptions, Mesh, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Clone, Copy, ValueEnum)]
enum MethodArg {
    Laplacian,
    Arap,
}

#[derive(Clone, Copy, ValueEnum)]
enum WeightsArg {
    Uniform,
    Cotan,
    Gauss,
}

/// Deform a mesh: move handle vertices, keep fixed ones, and let the rest
/// follow by Laplacian editing or ARAP (factorised once per handle set).
#[derive(clap::Args)]
pub struct MorphArgs {
    /// Mesh file. Handle indices are its vertices in file order (OBJ, OFF are
    /// not welded unless --weld; STL is always welded).
    mesh: PathBuf,
    /// Handle file: {"fixed":[i,...], "moved":[{"index":i,"position":[x,y,z]},...],
    /// "roi":[...]} (roi optional: all vertices).
    #[arg(long)]
    handles: PathBuf,
    /// Output mesh (.stl, .obj, .off); same vertices and faces, moved.
    #[arg(long)]
    out: PathBuf,
    /// Deformation method.
    #[arg(long, value_enum, default_value = "arap")]
    method: MethodArg,
    /// Edge weights (cotan: clamped cotangent; gauss: the paper's Eq 14).
    #[arg(long, value_enum, default_value = "cotan")]
    weights: WeightsArg,
    /// ARAP iterations (most).
    #[arg(long, default_value_t = 10)]
    iterations: u32,
    /// ARAP: stop early when the relative energy change is below this.
    #[arg(long, default_value_t = 0.0)]
    tolerance: f64,
    /// Hold moved handles softly, with this weight (Eq 15), instead of exactly.
    #[arg(long)]
    soft: Option<f64>,
    /// Weld coincident vertices of OBJ/OFF input first (changes the indices).
    #[arg(long)]
    weld: bool,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

/// The fields of [`MorphSettings`] and their flags.
pub const MORPH_FLAGS: Flags = &[
    ("constraint", "--soft"),
    ("iterations", "--iterations"),
    ("tolerance", "--tolerance"),
];

/// How moved handles were held, in the JSON: `"hard"` or `{"soft": w}`.
#[derive(Serialize)]
#[serde(rename_all = "lowercase")]
enum Held {
    Hard,
    Soft(f64),
}

#[derive(Serialize)]
struct MorphTiming {
    setup_s: f64,
    factorize_s: f64,
    solve_s: f64,
    global_s: f64,
    local_s: f64,
}

/// What `morph` reports: sizes, energies (Eq 15 and ARAP per iteration),
/// volumes before and after, and times.
#[derive(Serialize)]
struct MorphReport {
    mesh: String,
    out: String,
    method: &'static str,
    weights: &'static str,
    constraint: Held,
    vertices: usize,
    unknowns: usize,
    fixed: usize,
    moved: usize,
    energy: f64,
    arap_energy: Vec<f64>,
    iterations: u32,
    max_displacement: f64,
    volume_before: f64,
    volume_after: f64,
    matrix_nnz: usize,
    factor_nnz: usize,
    timing: MorphTiming,
}

pub fn run_morph(a: &MorphArgs) -> Result<()> {
    let settings = MorphSettings {
        method: match a.method {
            MethodArg::Laplacian => Method::Laplacian,
            MethodArg::Arap => Method::Arap,
        },
        weights: match a.weights {
            WeightsArg::Uniform => WeightScheme::Uniform,
            WeightsArg::Cotan => WeightScheme::Cotangent,
            WeightsArg::Gauss => WeightScheme::Gauss,
        },
        constraint: a.soft.map_or(Constraint::Hard, Constraint::Soft),
        iterations: a.iterations,
        tolerance: a.tolerance,
    };
    settings.validate().map_err(|e| flagged(e, MORPH_FLAGS))?;
    let mesh = Mesh::load(&a.mesh, LoadOptions { weld: a.weld })?;
    let text = morphwatt::file::read_text(&a.handles, MAX_SIDE_FILE_BYTES, "handles file")?;
    let (handles, targets) = Handles::from_json(&text, &a.handles.display().to_string())?;
    let mut morpher = Morpher::new(&mesh, &handles, &settings)?;
    let outcome = morpher.solve(&targets)?;
    let volume_before = signed_volume(mesh.positions(), mesh.faces());
    let volume_after = signed_volume(&outcome.positions, mesh.faces());
    let deformed = Mesh::new(outcome.positions, mesh.faces().to_vec())?;
    deformed.save(&a.out, out_format(&a.out, false))?;
    let setup = morpher.setup();
    let r = MorphReport {
        mesh: a.mesh.display().to_string(),
        out: a.out.display().to_string(),
        method: settings.method.name(),
        weights: settings.weights.name(),
        constraint: match settings.constraint {
            Constraint::Hard => Held::Hard,
            Constraint::Soft(w) => Held::Soft(w),
        },
        vertices: mesh.vertex_count(),
        unknowns: setup.unknowns,
        fixed: handles.fixed.len(),
        moved: handles.moved.len(),
        energy: outcome.energy,
        arap_energy: outcome.arap_energy,
        iterations: outcome.iterations,
        max_displacement: outcome.max_displacement,
        volume_before,
        volume_after,
        matrix_nnz: setup.matrix_nnz,
        factor_nnz: setup.factor_nnz,
        timing: MorphTiming {
            setup_s: setup.setup_s,
            factorize_s: setup.factorize_s,
            solve_s: outcome.solve_s,
            global_s: outcome.global_s,
            local_s: outcome.local_s,
        },
    };
    emit(a.json, &r, || {
        let mut t = String::new();
        ln!(
            t,
            "{}: {} vertices, {} unknowns, {} {} ({} iterations)",
            r.out,
            r.vertices,
            r.unknowns,
            r.method,
            r.weights,
            r.iterations
        );
        ln!(t, "energy (Eq 15)     {:.6e}", r.energy);
        if let Some(e) = r.arap_energy.last() {
            ln!(t, "ARAP energy        {e:.6e}");
        }
        ln!(t, "max displacement   {:.6}", r.max_displacement);
        ln!(t, "volume before      {:.6}", r.volume_before);
        ln!(t, "volume after       {:.6}", r.volume_after);
        ln!(
            t,
            "time: setup {:.3} s, factorise {:.3} s, solve {:.3} s",
            r.timing.setup_s,
            r.timing.factorize_s,
            r.timing.solve_s
        );
        t
    })
}

/// Pose a hand mesh by its rig: bones follow the finger kinematics, the skin
/// over the joints follows by the morph (ARAP). Angles are relative to the
/// rest pose; angles outside the joint limits are clamped (with a warning)
/// unless --strict.
#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("target").required(true).args(["preset", "angles"])))]
pub struct PoseArgs {
    /// Hand mesh, in the rig's rest pose, frame and units (welded on load).
    mesh: PathBuf,
    /// Rig file (JSON, format morphwatt-rig; see data/rigs/).
    #[arg(long)]
    rig: PathBuf,
    #[command(flatten)]
    target: PoseTarget,
    #[command(flatten)]
    scale: ScaleArgs,
    /// Output mesh (.stl, .obj, .off), in mm (the input times the scale).
    #[arg(long)]
    out: PathBuf,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

/// One pose written by `pose`.
#[derive(Serialize)]
struct PoseLine {
    out: String,
    t: f64,
    angles: Vec<f64>,
    clamped: Vec<usize>,
    iterations: u32,
    arap_energy: Option<f64>,
    volume_before: f64,
    volume_after: f64,
    /// Relative change; undefined (null) for a mesh of zero signed volume.
    volume_change: Option<f64>,
    closed: bool,
    manifold: bool,
    solve_s: f64,
}

impl PoseLine {
    fn text(&self) -> String {
        format!(
            "{}: t = {:.3}, {} iterations, volume {:.6e} -> {:.6e} ({}), closed {}, {:.3} s\n",
            self.out,
            self.t,
            self.iterations,
            self.volume_before,
            self.volume_after,
            self.volume_change
                .map_or("n/a".to_string(), |c| format!("{:+.2}%", 100.0 * c)),
            self.closed,
            self.solve_s
        )
    }
}

/// What `pose` reports: the rig's binding and every pose written.
#[derive(Serialize)]
struct PoseReport {
    rig: String,
    preset: Option<String>,
    joints: Vec<String>,
    bound: usize,
    fixed: usize,
    free: usize,
    setup_s: f64,
    poses: Vec<PoseLine>,
}

/// `path` with a `_NNN` suffix on its stem.
fn numbered(path: &Path, k: usize) -> PathBuf {
    let stem = path
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let name = match path.extension() {
        Some(e) => format!("{stem}_{k:03}.{}", e.to_string_lossy()),
        None => format!("{stem}_{k:03}"),
    };
    path.with_file_name(name)
}

pub fn run_pose(a: &PoseArgs) -> Result<()> {
    let rig = Rig::load(&a.rig)?;
    let (target, policy) = a.target.joints(&rig)?;
    let t_end = a.target.t()?;
    let steps = a.target.steps_or(None)?;
    let names = rig.joint_names();
    let (m, rig, scale) = a.scale.load_rigged(&a.mesh, rig)?;
    // The target in the scaled rig's units (a prismatic joint's travel too).
    let target = rig.scaled_joint_values(&target, scale);
    warn_size(&a.mesh, &m, scale);
    let t0 = Instant::now();
    let mut settings = PoseSettings {
        limits: policy,
        ..PoseSettings::default()
    };
    settings.morph.iterations = a.target.iterations()?;
    let mut poser = Poser::new(&m, rig, &settings)?;
    let setup_s = t0.elapsed().as_secs_f64();
    let times: Vec<f64> = match steps {
        Some(n) => (0..=n).map(|k| t_end * k as f64 / n as f64).collect(),
        None => vec![t_end],
    };
    let mut poses = Vec::new();
    for (k, &t) in times.iter().enumerate() {
        let q: Vec<f64> = target.iter().map(|v| v * t).collect();
        let posed = poser.pose(&q)?;
        let path = if steps.is_some() {
            numbered(&a.out, k)
        } else {
            a.out.clone()
        };
        posed.mesh.save(&path, out_format(&path, false))?;
        let v = posed.mesh.validation();
        let line = PoseLine {
            out: path.display().to_string(),
            t,
            angles: posed.angles,
            clamped: posed.clamped,
            iterations: posed.morph.iterations,
            arap_energy: posed.morph.arap_energy.last().copied(),
            volume_before: posed.volume_before,
            volume_after: posed.volume_after,
            volume_change: (posed.volume_before != 0.0)
                .then(|| posed.volume_after / posed.volume_before - 1.0),
            closed: v.watertight,
            manifold: v.manifold,
            solve_s: posed.morph.solve_s,
        };
        // Each pose's line as it is written (a long sequence shows progress).
        if !a.json {
            print(&line.text());
        }
        poses.push(line);
    }
    let b = poser.binding();
    let r = PoseReport {
        rig: poser.rig().name.clone(),
        preset: a.target.preset.clone(),
        joints: names,
        bound: b.moved.len(),
        fixed: b.fixed.len(),
        free: b.free_count(),
        setup_s,
        poses,
    };
    emit(a.json, &r, || {
        format!(
            "binding: {} vertices bound to bones, {} fixed with the palm, {} free; bind + factorise {:.3} s\n",
            r.bound, r.fixed, r.free, r.setup_s
        )
    })
}

/// Forward kinematics and the geometric Jacobian of a DH chain (Eq 17-20):
/// the base-to-tip transform, frames 0..=n, the 6 x n Jacobian in the base
/// frame (linear-velocity rows first, then angular), and the joints outside
/// their limits (reported, not clamped).
#[derive(clap::Args)]
pub struct FkArgs {
    /// DH file: {"joints":[{"a","alpha","d","theta","type":"revolute"|"prismatic",
    /// "limits"?:[lo,hi],"name"?}], "convention"?:"standard"|"modified",
    /// "base"?:[16 row-major], "tool"?:[16 row-major]}.
    #[arg(long)]
    dh: PathBuf,
    /// Joint variables, one per joint (radians, or length units for
    /// prismatic joints), comma-separated: --q 0.1,-0.2,0.3.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        required = true
    )]
    q: Vec<f64>,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

/// What `fk` reports: transforms as 4 x 4 row-major rows, the Jacobian as 6
/// rows of n.
#[derive(Serialize)]
struct FkReport {
    dh: String,
    convention: &'static str,
    dof: usize,
    q: Vec<f64>,
    tip: Vec<[f64; 4]>,
    frames: Vec<Vec<[f64; 4]>>,
    jacobian: Vec<Vec<f64>>,
    outside_limits: Vec<usize>,
}

pub fn run_fk(a: &FkArgs) -> Result<()> {
    let chain = Chain::load(&a.dh)?;
    if a.q.len() != chain.dof() {
        return Err(Error::InvalidArgument(format!(
            "--q has {} values but {} has {} joints",
            a.q.len(),
            a.dh.display(),
            chain.dof()
        )));
    }
    let frames = chain.fk(&a.q)?;
    let jac = chain.jacobian(&a.q)?;
    let (_, outside) = chain.check_limits(&a.q, LimitPolicy::Clamp)?;
    let n = chain.dof();
    let rows = |m: &nalgebra::Matrix4<f64>| -> Vec<[f64; 4]> {
        (0..4)
            .map(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)], m[(r, 3)]])
            .collect()
    };
    let r = FkReport {
        dh: a.dh.display().to_string(),
        convention: match chain.convention {
            Convention::Standard => "standard",
            Convention::Modified => "modified",
        },
        dof: n,
        q: a.q.clone(),
        tip: rows(&frames[n + 1]),
        frames: frames[..=n].iter().map(rows).collect(),
        jacobian: (0..6)
            .map(|r| (0..n).map(|c| jac[(r, c)]).collect())
            .collect(),
        outside_limits: outside,
    };
    emit(a.json, &r, || {
        let mut t = String::new();
        ln!(t, "{}: {n} joints, {} DH", r.dh, r.convention);
        let tip = &r.tip;
        ln!(
            t,
            "tip position       {:.6}, {:.6}, {:.6}",
            tip[0][3],
            tip[1][3],
            tip[2][3]
        );
        ln!(t, "tip transform (base to tip)");
        for row in tip {
            ln!(
                t,
                "  {:>12.6} {:>12.6} {:>12.6} {:>12.6}",
                row[0],
                row[1],
                row[2],
                row[3]
            );
        }
        ln!(t, "jacobian (6 x {n}, base frame; vx vy vz wx wy wz)");
        for (name, row) in ["vx", "vy", "vz", "wx", "wy", "wz"].iter().zip(&r.jacobian) {
            let cells: Vec<String> = row.iter().map(|v| format!("{v:>12.6}")).collect();
            ln!(t, "  {name} {}", cells.join(" "));
        }
        if !r.outside_limits.is_empty() {
            ln!(t, "outside their limits: joints {:?}", r.outside_limits);
        }
        t
    })
}
