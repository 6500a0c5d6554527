//! Enclosing ellipsoids and the grasp space: `mvee` (the minimum-volume
//! enclosing ellipsoid of points, Eq 5-11) and `grasp-space` (the hull of the
//! bones' ellipsoids swept through a grasp, and whether an object fits).

use crate::args::out_format;
use crate::output::{emit, ln, warn};
use crate::scale::{warn_size, ScaleArgs};
use morphwatt::grasp::ellipsoid::{mvee, MveeSettings};
use morphwatt::grasp::points::read_points_named;
use morphwatt::grasp::rig::Rig;
use morphwatt::grasp::space::{GraspSpace, SpaceSettings};
use morphwatt::mesh::MAX_TEXT_BYTES;
use morphwatt::{Error, LoadOptions, Mesh, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The points of `path`: a point file by extension, else a mesh's vertices,
/// else (content no mesh format) a point file.
fn load_points(path: &Path) -> Result<Vec<[f64; 3]>> {
    let read_text = || morphwatt::file::read_text(path, MAX_TEXT_BYTES, "point file");
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if matches!(ext.as_deref(), Some("xyz" | "txt" | "pts" | "csv")) {
        return read_points_named(&read_text()?, &path.display().to_string());
    }
    match Mesh::load(path, LoadOptions { weld: false }) {
        Ok(m) => Ok(m.into_parts().0),
        Err(Error::UnsupportedFormat { .. }) => {
            read_points_named(&read_text()?, &path.display().to_string())
        }
        Err(e) => Err(e),
    }
}

/// Minimum-volume enclosing ellipsoid (Eq 5-11) of a mesh's vertices or of
/// a point file.
#[derive(clap::Args)]
pub struct MveeArgs {
    /// Input: a point file (.xyz, .txt, .pts, .csv: one "x y z" per line,
    /// whitespace or commas, '#' comments) or a mesh (STL, OBJ, OFF; its
    /// vertices). Other extensions: loaded as a mesh, and read as a point
    /// file if the content is no mesh format.
    input: PathBuf,
    /// Certified volume tolerance: vol(E) <= (1 + tol) vol(MVEE), as CGAL's eps.
    #[arg(long, default_value_t = 1e-7)]
    tol: f64,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

/// What `mvee` reports: the ellipsoid (centre, matrix of Eq 5, semi-axes,
/// rotation R = Rz Ry Rx and its angles in radians, volume), the certified
/// tolerance and the solver's counts.
#[derive(Serialize)]
struct MveeReport {
    input: String,
    center: [f64; 3],
    matrix: [[f64; 3]; 3],
    semi_axes: [f64; 3],
    rotation: [[f64; 3]; 3],
    angles: [f64; 3],
    volume: f64,
    tolerance: f64,
    achieved_tolerance: f64,
    max_level: f64,
    iterations: usize,
    rounds: usize,
    points: usize,
    hull_points: usize,
    working_set: usize,
    support: usize,
    time_s: f64,
}

pub fn run_mvee(a: &MveeArgs) -> Result<()> {
    let settings = MveeSettings {
        tolerance: a.tol,
        ..MveeSettings::default()
    };
    // Before reading the points: a bad tolerance fails at once.
    settings.validate()?;
    let points = load_points(&a.input)?;
    let t0 = Instant::now();
    let rep = mvee(&points, &settings)?;
    let time_s = t0.elapsed().as_secs_f64();
    let e = &rep.ellipsoid;
    let r = MveeReport {
        input: a.input.display().to_string(),
        center: e.center,
        matrix: e.matrix,
        semi_axes: e.semi_axes(),
        rotation: e.rotation(),
        angles: e.angles(),
        volume: e.volume(),
        tolerance: a.tol,
        achieved_tolerance: rep.achieved_tolerance,
        max_level: rep.max_level,
        iterations: rep.iterations,
        rounds: rep.rounds,
        points: points.len(),
        hull_points: rep.hull_points,
        working_set: rep.working_set,
        support: rep.support,
        time_s,
    };
    emit(a.json, &r, || {
        let p3 = |a: [f64; 3]| format!("{:.6}, {:.6}, {:.6}", a[0], a[1], a[2]);
        let mut t = String::new();
        ln!(
            t,
            "{}: {} points, {} after the hull prefilter, {} on the ellipsoid",
            r.input,
            r.points,
            r.hull_points,
            r.support
        );
        ln!(t, "centre             {}", p3(r.center));
        ln!(t, "semi-axes          {}", p3(r.semi_axes));
        ln!(
            t,
            "angles (deg)       {}  (R = Rz Ry Rx)",
            p3(r.angles.map(f64::to_degrees))
        );
        ln!(t, "volume             {:.6}", r.volume);
        ln!(
            t,
            "tolerance          {:.3e} achieved (asked {:.1e}), {} iterations, {} rounds",
            r.achieved_tolerance,
            r.tolerance,
            r.iterations,
            r.rounds
        );
        ln!(t, "time               {time_s:.3} s");
        t
    })?;
    if rep.achieved_tolerance > a.tol {
        warn(&format!(
            "the iteration limit was reached at tolerance {:.3e} (asked {:.1e}); the ellipsoid still encloses every point",
            rep.achieved_tolerance, a.tol
        ));
    }
    Ok(())
}

/// The flexible grasping space of a hand: the convex hull of the bones'
/// minimum-volume ellipsoids swept from open to a preset (or every preset),
/// with its centroid, area and volume; optionally whether an object fits.
#[derive(clap::Args)]
pub struct GraspSpaceArgs {
    /// Hand mesh, in the rig's rest pose, frame and units (welded on load).
    mesh: PathBuf,
    /// Rig file (JSON, format morphwatt-rig).
    #[arg(long)]
    rig: PathBuf,
    /// Sweep open -> this preset (default: every preset of the rig).
    #[arg(long)]
    preset: Option<String>,
    /// Poses per sequence after open.
    #[arg(long, default_value_t = 4)]
    steps: usize,
    /// Leave the palm's ellipsoid out of the hull.
    #[arg(long)]
    no_palm: bool,
    /// Cover each bone by several ellipsoids until each meets this envelope
    /// error, vol(E)/vol(hull of its points) - 1 (default: one per bone).
    #[arg(long)]
    envelope: Option<f64>,
    /// MVEE tolerance (relative volume excess).
    #[arg(long, default_value_t = 1e-7)]
    tol: f64,
    /// Write the hull mesh here (.stl, .obj, .off).
    #[arg(long)]
    hull: Option<PathBuf>,
    /// Write every ellipsoid, as one mesh, here.
    #[arg(long)]
    ellipsoids: Option<PathBuf>,
    /// An object to test against the space: a mesh or an xyz point file
    /// (in the hand's frame and units, scaled with it); reports the fraction
    /// inside.
    #[arg(long)]
    object: Option<PathBuf>,
    #[command(flatten)]
    scale: ScaleArgs,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

/// One swept ellipsoid in the `grasp-space` JSON.
#[derive(Serialize)]
struct SweptReport {
    pose: usize,
    bone: String,
    center: [f64; 3],
    matrix: [[f64; 3]; 3],
    semi_axes: [f64; 3],
    angles: [f64; 3],
    volume: f64,
}

/// How much of `--object` lies in the space (points; hand units).
#[derive(Serialize)]
struct FitReport {
    inside: usize,
    total: usize,
    fraction: f64,
    max_outside: f64,
}

#[derive(Serialize)]
struct HullSize {
    vertices: usize,
    faces: usize,
}

/// What `grasp-space` reports (hand units).
#[derive(Serialize)]
struct SpaceReport {
    rig: String,
    preset: Option<String>,
    poses: usize,
    ellipsoids: Vec<SweptReport>,
    centroid: [f64; 3],
    area: f64,
    volume: f64,
    hull: HullSize,
    fit: Option<FitReport>,
    time_s: f64,
}

pub fn run_grasp_space(a: &GraspSpaceArgs) -> Result<()> {
    let t0 = Instant::now();
    let settings = SpaceSettings {
        mvee: MveeSettings {
            tolerance: a.tol,
            ..MveeSettings::default()
        },
        include_palm: !a.no_palm,
        envelope: a.envelope,
        ..SpaceSettings::default()
    };
    // Before loading the rig and the mesh: bad settings fail at once.
    settings.validate()?;
    let (m, rig, scale) = a.scale.load_rigged(&a.mesh, Rig::load(&a.rig)?)?;
    warn_size(&a.mesh, &m, scale);
    let space = GraspSpace::of_rig(&m, &rig, a.preset.as_deref(), a.steps, &settings)?;
    let elapsed = t0.elapsed().as_secs_f64();
    if let Some(p) = &a.hull {
        space.hull.save(p, out_format(p, false))?;
    }
    if let Some(p) = &a.ellipsoids {
        let (mut pos, mut tri) = (Vec::new(), Vec::new());
        for e in &space.ellipsoids {
            let em = e.ellipsoid.to_mesh(2);
            let off = pos.len() as u32;
            pos.extend_from_slice(em.positions());
            tri.extend(em.faces().iter().map(|f| f.map(|i| i + off)));
        }
        Mesh::new(pos, tri)?.save(p, out_format(p, false))?;
    }
    let fit = match &a.object {
        Some(p) => {
            let pts: Vec<[f64; 3]> = load_points(p)?
                .into_iter()
                .map(|q| q.map(|c| c * scale))
                .collect();
            let f = space.fit(&pts)?;
            Some(FitReport {
                inside: f.inside,
                total: f.total,
                fraction: f.fraction,
                max_outside: f.max_outside,
            })
        }
        None => None,
    };
    let bones = rig.bone_names();
    let r = SpaceReport {
        rig: rig.name.clone(),
        preset: a.preset.clone(),
        poses: space
            .ellipsoids
            .iter()
            .map(|e| e.pose)
            .max()
            .map_or(0, |p| p + 1),
        ellipsoids: space
            .ellipsoids
            .iter()
            .map(|e| SweptReport {
                pose: e.pose,
                bone: e.bone.map_or("palm".to_string(), |b| bones[b].clone()),
                center: e.ellipsoid.center,
                matrix: e.ellipsoid.matrix,
                semi_axes: e.ellipsoid.semi_axes(),
                angles: e.ellipsoid.angles(),
                volume: e.ellipsoid.volume(),
            })
            .collect(),
        centroid: space.centroid,
        area: space.area,
        volume: space.volume,
        hull: HullSize {
            vertices: space.hull.vertex_count(),
            faces: space.hull.face_count(),
        },
        fit,
        time_s: elapsed,
    };
    emit(a.json, &r, || {
        let mut t = String::new();
        ln!(
            t,
            "grasp space of {} ({} ellipsoids): volume {:.6e}, area {:.6e}, centroid [{:.6}, {:.6}, {:.6}]",
            r.rig,
            r.ellipsoids.len(),
            r.volume,
            r.area,
            r.centroid[0],
            r.centroid[1],
            r.centroid[2]
        );
        if let Some(f) = &r.fit {
            ln!(
                t,
                "object: {} of {} points inside ({:.2}%), farthest outside {:.6}",
                f.inside,
                f.total,
                100.0 * f.fraction,
                f.max_outside
            );
        }
        ln!(t, "time {elapsed:.3} s");
        t
    })
}
