//! The flexible grasping space (FGS, paper section 3 and Fig 4): the convex hull
//! of the oblique ellipsoids that bound the finger bones, swept over a pose
//! sequence; its centroid, area and volume; and whether an object fits in it.
//!
//! Each bone's ellipsoid is the minimum-volume enclosing ellipsoid (Eq 5-6) of
//! the mesh vertices bound to that bone, computed once at rest. Bound vertices
//! move rigidly with their bone, and the MVEE commutes with rigid motions, so the
//! ellipsoid of a bone in pose `q` is exactly the rest ellipsoid moved by the
//! bone's transform: centre `R c + t`, matrix `R A R^T`.
//!
//! The hull is computed over points sampled on every ellipsoid (the vertices of
//! [`Ellipsoid::to_mesh`] at `subdivisions`), so it is an inscribed polytope of
//! the true hull of the ellipsoids: its volume converges from below as the
//! sampling is refined: for a sphere, 0.86% low at the default 3 subdivisions
//! of an icosahedron (642 points per ellipsoid), 0.22% at 4 (2562 points), the
//! error falling 4x per subdivision (`tests/grasp_space.rs`).

use crate::grasp::bind::{Binding, Bound};
use crate::grasp::ellipsoid::{cover, mvee, CoverSettings, Ellipsoid, MveeSettings};
use crate::grasp::rig::Rig;
use crate::mesh::hull::{convex_hull_of, HullPoint};
use crate::mesh::Mesh;
use crate::{Error, Result};
use nalgebra::{Matrix3, Matrix4, Vector3};
use rayon::prelude::*;

/// Settings of [`GraspSpace::sweep`].
#[derive(Clone, Debug)]
pub struct SpaceSettings {
    /// Tolerance of each bone's MVEE (default 1e-7).
    pub mvee: MveeSettings,
    /// Subdivisions of the icosahedron sampled on each ellipsoid for the hull
    /// (default 3).
    pub subdivisions: u32,
    /// Include the palm's ellipsoid (the fixed vertices) in the hull (default
    /// true: the object is held between the palm and the fingers).
    pub include_palm: bool,
    /// `None` (default): one ellipsoid per bone, as in the paper's Fig 4.
    /// `Some(e)`: cover each bone (and the palm) by several ellipsoids until
    /// each meets the envelope error `e` (see [`rest_ellipsoids`]).
    pub envelope: Option<f64>,
}

impl Default for SpaceSettings {
    fn default() -> Self {
        SpaceSettings {
            mvee: MveeSettings::default(),
            subdivisions: 3,
            include_palm: true,
            envelope: None,
        }
    }
}

impl SpaceSettings {
    /// Check the settings: the MVEE's ([`MveeSettings::validate`]) and an
    /// envelope error (a relative volume excess, no unit), when given,
    /// positive and finite. `subdivisions` is always usable (above 7 it is
    /// taken as 7, see [`Ellipsoid::to_mesh`]). The error is an
    /// [`Error::InvalidSetting`] naming the field (`envelope`, or the MVEE's
    /// `tolerance` / `max_iterations`). [`GraspSpace::sweep`] calls it
    /// first.
    pub fn validate(&self) -> Result<()> {
        self.mvee.validate()?;
        if let Some(e) = self.envelope {
            if !(e.is_finite() && e > 0.0) {
                return Err(Error::setting(
                    "envelope",
                    format!("envelope = {e} must be positive and finite"),
                ));
            }
        }
        Ok(())
    }
}

/// One ellipsoid of the sweep.
#[derive(Clone, Debug)]
pub struct SweptEllipsoid {
    /// Index of the pose in the sequence.
    pub pose: usize,
    /// The bone (rig bone order), or `None` for the palm.
    pub bone: Option<usize>,
    /// The ellipsoid in that pose.
    pub ellipsoid: Ellipsoid,
}

/// The flexible grasping space.
#[derive(Clone, Debug)]
pub struct GraspSpace {
    /// Every ellipsoid of every pose: pose by pose, bones in rig order, then
    /// (when included) the palm's, last.
    pub ellipsoids: Vec<SweptEllipsoid>,
    /// The convex hull, a closed outward triangle mesh.
    pub hull: Mesh,
    /// Centroid of the hull's solid (mesh units).
    pub centroid: [f64; 3],
    /// Surface area of the hull (units squared).
    pub area: f64,
    /// Volume of the hull (units cubed).
    pub volume: f64,
}

/// How much of an object lies in the grasp space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fit {
    /// Points inside (or on) the hull.
    pub inside: usize,
    /// Points tested.
    pub total: usize,
    /// `inside / total`.
    pub fraction: f64,
    /// Largest distance of a point outside the hull beyond its faces (0 when all
    /// are inside), units.
    pub max_outside: f64,
}

/// Move an ellipsoid by a rigid transform `m`: centre `R c + t`, matrix `R A R^T`.
pub fn transform(e: &Ellipsoid, m: &Matrix4<f64>) -> Ellipsoid {
    let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
    let t = Vector3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]);
    let c = r * Vector3::from(e.center) + t;
    let a = Matrix3::from_fn(|i, j| e.matrix[i][j]);
    let a2 = r * a * r.transpose();
    let a2 = (a2 + a2.transpose()) * 0.5;
    Ellipsoid {
        center: [c.x, c.y, c.z],
        matrix: std::array::from_fn(|i| std::array::from_fn(|j| a2[(i, j)])),
    }
}

/// Rest-pose ellipsoids of each bone (rig order), then of the palm: one MVEE
/// per group of bound vertices, or, with `envelope`, a cover of the group by
/// several ellipsoids (at most 8), split until each meets the envelope error
/// `vol(E) / vol(conv P) - 1 <= envelope`, keeping the group's triangles whole.
pub fn rest_ellipsoids(
    mesh: &Mesh,
    rig: &Rig,
    bound: &Bound,
    settings: &MveeSettings,
    envelope: Option<f64>,
    include_palm: bool,
) -> Result<Vec<Vec<Ellipsoid>>> {
    let names = rig.bone_names();
    let nb = bound.count.len();
    let group_of = |r: &Binding| match r {
        Binding::Bone(b) => Some(*b as usize),
        Binding::Palm => Some(nb),
        Binding::Free => None,
    };
    let mut groups: Vec<Vec<[f64; 3]>> = vec![Vec::new(); nb + 1];
    let mut local = vec![u32::MAX; bound.role.len()];
    for (v, r) in bound.role.iter().enumerate() {
        if let Some(g) = group_of(r) {
            local[v] = groups[g].len() as u32;
            groups[g].push(mesh.positions()[v]);
        }
    }
    let mut tris: Vec<Vec<[u32; 3]>> = vec![Vec::new(); nb + 1];
    if envelope.is_some() {
        for f in mesh.faces() {
            let g = group_of(&bound.role[f[0] as usize]);
            if g.is_some() && f.iter().all(|&v| group_of(&bound.role[v as usize]) == g) {
                tris[g.unwrap_or(0)].push(f.map(|v| local[v as usize]));
            }
        }
    }
    groups
        .par_iter()
        .zip(&tris)
        .enumerate()
        .map(|(i, (g, t))| {
            let what = || {
                if i == nb {
                    "the palm".to_string()
                } else {
                    format!("bone {}", names.get(i).map_or("?", |s| s.as_str()))
                }
            };
            if i == nb && !include_palm {
                return Ok(Vec::new());
            }
            let r = match envelope {
                None => mvee(g, settings).map(|r| vec![r.ellipsoid]),
                Some(e) => cover(
                    g,
                    Some(t),
                    &CoverSettings {
                        envelope: e,
                        max_ellipsoids: 8,
                        mvee: settings.clone(),
                    },
                ),
            };
            r.map_err(|e| e.prefixed(&format!("ellipsoid of {}: ", what())))
        })
        .collect()
}

/// Most steps per sequence in [`sequence`].
pub const MAX_STEPS: usize = 1000;

/// Most ellipsoids in one grasp space (poses times bones): about 5 M sampled
/// points for the hull at the default sampling.
pub const MAX_ELLIPSOIDS: usize = 8192;

/// The pose sequence of the FGS: open → `preset` at `steps + 1` evenly spaced
/// times (`steps` in `1..=MAX_STEPS`), or, with no preset, the sequences of
/// every preset of the rig.
pub fn sequence(rig: &Rig, preset: Option<&str>, steps: usize) -> Result<Vec<Vec<f64>>> {
    if steps == 0 || steps > MAX_STEPS {
        return Err(Error::setting(
            "steps",
            format!("steps = {steps}: a sequence needs 1 to {MAX_STEPS} steps"),
        ));
    }
    let names: Vec<String> = match preset {
        Some(p) => vec![p.to_string()],
        None => rig.preset_names().into_iter().map(String::from).collect(),
    };
    if names.is_empty() {
        return Err(Error::InvalidArgument(format!(
            "rig {:?} has no presets to sweep",
            rig.name
        )));
    }
    let mut poses = vec![vec![0.0; rig.dof()]];
    for n in &names {
        for k in 1..=steps {
            poses.push(rig.preset_at(n, k as f64 / steps as f64)?);
        }
    }
    Ok(poses)
}

impl GraspSpace {
    /// The FGS of `mesh` (in the rig's rest pose) swept over [`sequence`]`(rig,
    /// preset, steps)`: binds the mesh, fits the rest ellipsoids, moves them.
    pub fn of_rig(
        mesh: &Mesh,
        rig: &Rig,
        preset: Option<&str>,
        steps: usize,
        settings: &SpaceSettings,
    ) -> Result<GraspSpace> {
        settings.validate()?;
        let bound = crate::grasp::bind::bind(mesh, rig)?;
        let poses = sequence(rig, preset, steps)?;
        GraspSpace::sweep(mesh, rig, &bound, &poses, settings)
    }

    /// The FGS of `mesh` bound to `rig` (`bound`), swept over the joint vectors
    /// `poses` (each the rig's dof long).
    pub fn sweep(
        mesh: &Mesh,
        rig: &Rig,
        bound: &Bound,
        poses: &[Vec<f64>],
        settings: &SpaceSettings,
    ) -> Result<GraspSpace> {
        settings.validate()?;
        if poses.is_empty() {
            return Err(Error::InvalidArgument("the pose sequence is empty".into()));
        }
        let count = poses.len().saturating_mul(rig.bone_count());
        if count > MAX_ELLIPSOIDS {
            // Named by the argument: a caller that makes the poses from a
            // step count renames it to its own setting.
            return Err(Error::setting(
                "poses",
                format!(
                    "{} poses x {} bones = {count} ellipsoids, more than the {MAX_ELLIPSOIDS} one grasp space takes: use fewer steps",
                    poses.len(),
                    rig.bone_count()
                ),
            ));
        }
        let rest = rest_ellipsoids(
            mesh,
            rig,
            bound,
            &settings.mvee,
            settings.envelope,
            settings.include_palm,
        )?;
        let nb = rest.len() - 1;
        let mut ellipsoids = Vec::new();
        for (k, q) in poses.iter().enumerate() {
            let t = rig.bone_transforms(q)?;
            for (b, m) in t.iter().enumerate() {
                for e in &rest[b] {
                    ellipsoids.push(SweptEllipsoid {
                        pose: k,
                        bone: Some(b),
                        ellipsoid: transform(e, m),
                    });
                }
            }
        }
        if settings.include_palm {
            // The palm does not move: its ellipsoids once, last.
            for e in &rest[nb] {
                ellipsoids.push(SweptEllipsoid {
                    pose: 0,
                    bone: None,
                    ellipsoid: e.clone(),
                });
            }
        }
        GraspSpace::from_ellipsoids(ellipsoids, settings.subdivisions)
    }

    /// The convex hull of given ellipsoids, sampled at `subdivisions`.
    pub fn from_ellipsoids(
        ellipsoids: Vec<SweptEllipsoid>,
        subdivisions: u32,
    ) -> Result<GraspSpace> {
        if ellipsoids.is_empty() {
            return Err(Error::InvalidArgument(
                "no ellipsoids to take the hull of".into(),
            ));
        }
        // Straight into parry's point type: the set is large and only hulled.
        let pts: Vec<HullPoint> = ellipsoids
            .par_iter()
            .flat_map_iter(|e| {
                let (positions, _) = e.ellipsoid.to_mesh(subdivisions).into_parts();
                positions
                    .into_iter()
                    .map(|p| HullPoint::new(p[0], p[1], p[2]))
            })
            .collect();
        let hull = hull_mesh(&pts)?;
        let meas = hull.measures();
        let diag = meas.aabb.diagonal();
        if meas.volume.is_nan() || meas.volume <= 1e-12 * diag * diag * diag {
            return Err(Error::InvalidArgument(format!(
                "the ellipsoids span no volume (hull volume {:.3e}, diagonal {diag:.3e}): a flat or degenerate grasp space",
                meas.volume
            )));
        }
        let centroid = solid_centroid(&hull);
        Ok(GraspSpace {
            ellipsoids,
            centroid,
            area: meas.area,
            volume: meas.volume,
            hull,
        })
    }

    /// How many of `points` lie inside the hull (within `1e-9` of its size).
    /// Costs O(points x hull faces). A non-finite coordinate is an error naming
    /// the point.
    pub fn fit(&self, points: &[[f64; 3]]) -> Result<Fit> {
        if let Some(i) = points.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
            return Err(Error::NonFinite {
                vertex: i,
                value: points[i]
                    .into_iter()
                    .find(|c| !c.is_finite())
                    .unwrap_or(f64::NAN),
            });
        }
        let planes = planes(&self.hull);
        let scale = self.volume.abs().cbrt();
        let tol = 1e-9 * scale;
        let (inside, max_outside) = points
            .par_iter()
            .map(|p| {
                let d = planes
                    .iter()
                    .map(|(n, o)| n[0] * p[0] + n[1] * p[1] + n[2] * p[2] - o)
                    .fold(f64::NEG_INFINITY, f64::max);
                if d <= tol {
                    (1usize, 0.0)
                } else {
                    (0, d)
                }
            })
            .reduce(|| (0, 0.0), |a, b| (a.0 + b.0, a.1.max(b.1)));
        Ok(Fit {
            inside,
            total: points.len(),
            fraction: if points.is_empty() {
                0.0
            } else {
                inside as f64 / points.len() as f64
            },
            max_outside,
        })
    }
}

/// Outward unit normals and offsets (n·x = o) of a convex mesh's faces.
fn planes(m: &Mesh) -> Vec<([f64; 3], f64)> {
    let p = m.positions();
    m.faces()
        .iter()
        .filter_map(|f| {
            let (a, b, c) = (
                Vector3::from(p[f[0] as usize]),
                Vector3::from(p[f[1] as usize]),
                Vector3::from(p[f[2] as usize]),
            );
            let n = (b - a).cross(&(c - a));
            let l = n.norm();
            (l > 0.0).then(|| {
                let n = n / l;
                ([n.x, n.y, n.z], n.dot(&a))
            })
        })
        .collect()
}

/// Convex hull of points as an outward closed mesh ([`convex_hull_of`]).
fn hull_mesh(pts: &[HullPoint]) -> Result<Mesh> {
    let h = convex_hull_of(pts)
        .map_err(|e| Error::InvalidArgument(format!("convex hull failed: {e:?}")))?;
    if h.faces.len() < 4 {
        return Err(Error::InvalidArgument(
            "the points span no volume (a flat or degenerate grasp space)".into(),
        ));
    }
    h.into_outward_mesh()
}

/// Centroid of the solid bounded by a closed outward mesh (signed tetrahedra
/// from the origin).
fn solid_centroid(m: &Mesh) -> [f64; 3] {
    let p = m.positions();
    let o = p[0];
    let (mut c, mut vol) = ([0.0f64; 3], 0.0);
    for f in m.faces() {
        let a = Vector3::from(p[f[0] as usize]) - Vector3::from(o);
        let b = Vector3::from(p[f[1] as usize]) - Vector3::from(o);
        let d = Vector3::from(p[f[2] as usize]) - Vector3::from(o);
        let v = a.dot(&b.cross(&d)) / 6.0;
        vol += v;
        for k in 0..3 {
            c[k] += v * (a[k] + b[k] + d[k]) / 4.0;
        }
    }
    std::array::from_fn(|k| o[k] + c[k] / vol)
}
