//! The part in the printer's build volume: the check that it fits, and the
//! search for an orientation that does (the paper checks its model against
//! the print space, section 4.1).
//!
//! # The build volume
//! A printer's build volume is the box `bed_size_mm[0] x bed_size_mm[1] x
//! build_height_mm` ([`Printer`]). A part fits as it is oriented when its
//! axis-aligned extent is no larger along each axis (to a relative 1e-9):
//! slicers place parts by translation only, so a part that fits only turned
//! about z does not fit as it is.
//!
//! # Candidate orientations
//! A part rests on the bed on a face of its convex hull (a stable resting
//! pose), so the candidate "down" directions are: the part's own -z, the six
//! axis directions, and the outward normals of its convex hull's planes (its
//! coplanar triangles merged), the [`MAX_HULL_PLANES`] of largest area. For a
//! down direction the part is turned so that it points to -z (the shortest
//! rotation's frame; the identity for -z), then about z: the turns tried are
//! every 1 degree of 0 .. 180 and the direction of every edge of the
//! footprint's convex hull (where the minimum-area rectangle lies, Freeman and
//! Shapira 1975); a turn fits when the footprint's rectangle, either way
//! round, fits the bed and the height fits. Of the turns that fit, the one
//! leaving the largest margin (the smallest of the four ratios of size to bed
//! side) is taken. The part is then set on the bed (lowest point at z = 0),
//! centred on it.
//!
//! # Scores
//! * **support volume** (mm^3): the volume under the overhanging facets,
//!   `sum A |n_z| z` over facets whose downward slope exceeds the support
//!   threshold (`-n_z > sin(alpha)`, `alpha` = 45 degrees as in
//!   [`crate::slice::support`]), `A` the facet's area and `z` its centroid's
//!   height above the bed. It ignores the part below a facet (a column stops
//!   there, not at the bed), so it ranks orientations rather than predicts
//!   a support's size;
//! * **height** (mm): the part's z extent (fewer layers, less time).
//!
//! [`Orient::Fit`] keeps the part as it is when it fits; otherwise it orders
//! the candidates that fit: the part's own down side first (a turn about z
//! alone keeps the side it was designed to stand on), then the low ones (a
//! low part stands firm and has few layers: heights within [`HEIGHT_TIE`]
//! of the lowest count as one), and among those the least support volume;
//! [`Orient::Energy`] estimates the [`ENERGY_CANDIDATES`] best of that order
//! (and the part as it is, when it fits) with the caller's estimator and
//! keeps the least energy.
//!
//! # Cost
//! One convex hull of the mesh (parry3d, `mesh::hull`), then per
//! candidate a pass over the hull's vertices per turn (180 + the footprint's
//! edges), and one pass over the facets for the support volume of the
//! candidates that fit. [`Orient::Energy`] adds its estimates.

use crate::energy::printer::Printer;
use crate::mesh::units::SizeWarning;
use crate::mesh::{hull, obb, Aabb, Mesh};
use crate::{Error, Result};
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;
use std::fmt;
use std::str::FromStr;

type V3 = Vector3<f64>;

/// Hull planes (by area) tried as resting faces.
pub const MAX_HULL_PLANES: usize = 64;

/// Candidates estimated by [`Orient::Energy`] (besides the part as it is).
pub const ENERGY_CANDIDATES: usize = 4;

/// The support threshold of the support volume score (degrees from
/// vertical), as [`crate::slice::support::SupportSettings`]'s default.
const SUPPORT_THRESHOLD_DEG: f64 = 45.0;

/// Heights within this fraction of the lowest candidate's count as one in
/// the [`Orient::Fit`] order.
pub const HEIGHT_TIE: f64 = 0.1;

/// Unit normals closer than this are one hull plane.
const PLANE_TOLERANCE: f64 = 1e-6;

/// How a part is placed in the build volume.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Orient {
    /// As it is oriented; an error when it does not fit.
    None,
    /// As it is oriented when it fits; otherwise turned about z only when
    /// that fits, else the lowest candidate that fits (heights within
    /// [`HEIGHT_TIE`] as one) with the least support volume.
    Fit,
    /// The least estimated energy of the part as it is (when it fits) and
    /// the [`ENERGY_CANDIDATES`] best [`Orient::Fit`] candidates.
    Energy,
}

impl Orient {
    /// The names, as [`FromStr`] takes them.
    pub fn names() -> [&'static str; 3] {
        ["none", "fit", "energy"]
    }
}

impl FromStr for Orient {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "none" => Ok(Orient::None),
            "fit" => Ok(Orient::Fit),
            "energy" => Ok(Orient::Energy),
            _ => Err(Error::setting(
                "orient",
                format!("unknown orientation mode '{s}' (one of none, fit, energy)"),
            )),
        }
    }
}

impl fmt::Display for Orient {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Orient::None => "none",
            Orient::Fit => "fit",
            Orient::Energy => "energy",
        })
    }
}

/// Where the part went: the rigid motion applied (`p' = rotation p +
/// translation`, mm) and the scores of the chosen orientation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Placement {
    /// The mode that chose it.
    pub mode: Orient,
    /// False when the part is as it was given (no motion at all).
    pub moved: bool,
    /// The rotation (rows), the identity when only translated or not moved.
    pub rotation: [[f64; 3]; 3],
    /// The translation after the rotation, mm.
    pub translation_mm: [f64; 3],
    /// The part's direction that now points down (-z), in its own frame.
    pub down: [f64; 3],
    /// The turn about z after the down direction was set, degrees.
    pub turn_deg: f64,
    /// The part's extent as placed, mm.
    pub size_mm: [f64; 3],
    /// The printer's build volume, mm.
    pub build_volume_mm: [f64; 3],
    /// The support volume score of the placement, mm^3 (see the module doc).
    pub support_volume_mm3: f64,
    /// Candidate orientations that fit (of those tried).
    pub fitting: usize,
    /// Candidate orientations tried.
    pub candidates: usize,
    /// With [`Orient::Energy`]: the estimated energy of the chosen one, J.
    pub energy_j: Option<f64>,
}

/// The printer's build volume, mm: bed X, bed Y, height.
pub fn build_volume(printer: &Printer) -> [f64; 3] {
    [
        printer.bed_size_mm[0],
        printer.bed_size_mm[1],
        printer.build_height_mm,
    ]
}

/// True when an axis-aligned extent `size` (mm) fits the box `volume` (mm)
/// by translation, to a relative 1e-9.
pub fn fits(size: [f64; 3], volume: [f64; 3]) -> bool {
    (0..3).all(|i| size[i] <= volume[i] * (1.0 + 1e-9))
}

/// The build-volume check of an estimate: `None` when `mesh` (mm) fits as it
/// is, a [`SizeWarning::OutsideBuildVolume`] when only a turned part fits,
/// and the error of [`place`] when it fits in no orientation.
pub fn check(mesh: &Mesh, printer: &Printer) -> Result<Option<SizeWarning>> {
    let Some(aabb) = Aabb::of(mesh.positions()) else {
        return Ok(None);
    };
    let volume = build_volume(printer);
    let size = aabb.extent();
    if fits(size, volume) {
        return Ok(None);
    }
    let (fitting, _, lowest) = candidates(mesh, volume);
    if fitting.is_empty() {
        return Err(too_large(size, lowest, printer));
    }
    Ok(Some(SizeWarning::OutsideBuildVolume {
        size,
        volume_mm: volume,
    }))
}

/// The error of a part that fits in no orientation: its extent as given and
/// its smallest height over the candidates, against the build volume.
fn too_large(size: [f64; 3], lowest: Option<[f64; 3]>, printer: &Printer) -> Error {
    let v = build_volume(printer);
    let mut msg = format!(
        "the part, {} x {} x {} mm, fits the build volume of printer '{}' ({} x {} x {} mm) in no orientation",
        sig(size[0]),
        sig(size[1]),
        sig(size[2]),
        printer.name,
        sig(v[0]),
        sig(v[1]),
        sig(v[2])
    );
    if let Some(l) = lowest {
        msg.push_str(&format!(
            " (at its lowest, {} mm high, its footprint is at least {} x {} mm)",
            sig(l[2]),
            sig(l[0]),
            sig(l[1])
        ));
    }
    Error::setting("printer", msg)
}

fn sig(v: f64) -> String {
    let r = (v * 10.0).round() / 10.0;
    if r == r.trunc() {
        format!("{r:.0}")
    } else {
        format!("{r:.1}")
    }
}

/// One candidate: a rotation and how it scores.
#[derive(Clone, Debug)]
struct Candidate {
    rotation: Matrix3<f64>,
    down: V3,
    turn_deg: f64,
    size: [f64; 3],
    support: f64,
}

/// Checks `mesh` (mm) against the printer's build volume and places it by
/// `mode` (see the module doc). `energy` estimates a placed part (J): it is
/// called only for [`Orient::Energy`]. Errors: a part that fits in no
/// orientation (its size and the build volume named), with
/// [`Orient::None`] a part that does not fit as it is, and an empty mesh.
pub fn place(
    mesh: &Mesh,
    printer: &Printer,
    mode: Orient,
    energy: &dyn Fn(&Mesh) -> Result<f64>,
) -> Result<(Mesh, Placement)> {
    let aabb = Aabb::of(mesh.positions())
        .ok_or_else(|| Error::InvalidMesh("the mesh has no vertices".into()))?;
    let volume = build_volume(printer);
    let size = aabb.extent();
    let as_is = fits(size, volume);
    let unmoved = || Placement {
        mode,
        moved: false,
        rotation: rows(&Matrix3::identity()),
        translation_mm: [0.0; 3],
        down: [0.0, 0.0, -1.0],
        turn_deg: 0.0,
        size_mm: size,
        build_volume_mm: volume,
        support_volume_mm3: support_volume(mesh, &Matrix3::identity(), aabb.min[2]),
        fitting: 1,
        candidates: 1,
        energy_j: None,
    };
    match mode {
        Orient::None if as_is => return Ok((mesh.clone(), unmoved())),
        Orient::Fit if as_is => return Ok((mesh.clone(), unmoved())),
        _ => {}
    }
    let (fitting, tried, lowest) = candidates(mesh, volume);
    if mode == Orient::None {
        let hint = if fitting.is_empty() {
            "; it fits in no orientation".to_string()
        } else {
            format!("; {} of {tried} orientations tried fit", fitting.len())
        };
        let v = volume;
        return Err(Error::setting(
            "orient",
            format!(
                "the part as it is oriented, {} x {} x {} mm, does not fit the build volume of printer '{}' ({} x {} x {} mm){hint}",
                sig(size[0]), sig(size[1]), sig(size[2]), printer.name, sig(v[0]), sig(v[1]), sig(v[2])
            ),
        ));
    }
    if fitting.is_empty() {
        return Err(too_large(size, lowest, printer));
    }
    let n_fit = fitting.len() + usize::from(as_is);
    let chosen = match mode {
        Orient::Energy => {
            let mut best: Option<(f64, Option<Candidate>, Mesh)> = None;
            if as_is {
                let e = energy(mesh)?;
                best = Some((e, None, mesh.clone()));
            }
            for c in fitting.iter().take(ENERGY_CANDIDATES) {
                let m = apply(mesh, c, volume)?.0;
                let e = energy(&m)?;
                if best.as_ref().is_none_or(|b| e < b.0) {
                    best = Some((e, Some(c.clone()), m));
                }
            }
            let (e, c, m) = best.expect("at least one candidate fits");
            match c {
                None => {
                    let mut p = unmoved();
                    p.energy_j = Some(e);
                    p.fitting = n_fit;
                    p.candidates = tried;
                    return Ok((m, p));
                }
                Some(c) => (c, Some(e)),
            }
        }
        _ => (fitting[0].clone(), None),
    };
    let (c, e) = chosen;
    let (m, t) = apply(mesh, &c, volume)?;
    Ok((
        m,
        Placement {
            mode,
            moved: true,
            rotation: rows(&c.rotation),
            translation_mm: t,
            down: [c.down.x, c.down.y, c.down.z],
            turn_deg: c.turn_deg,
            size_mm: c.size,
            build_volume_mm: volume,
            support_volume_mm3: c.support,
            fitting: n_fit,
            candidates: tried,
            energy_j: e,
        },
    ))
}

/// `mesh` (mm) as a slicer would print it: placed by [`Orient::Fit`] (as it
/// is when it fits, else turned), raised so its lowest point is on the bed
/// (z = 0), and its coordinates rounded to f32, as an STL file holds them,
/// so that `morphwatt energy` on the file written from it gives the same
/// figures (the slicer's discrete choices can tip on the last bits of a
/// coordinate). Returns the mesh, the placement and the lift (mm).
///
/// Errors: as [`place`].
pub fn on_bed(mesh: &Mesh, printer: &Printer) -> Result<(Mesh, Placement, f64)> {
    let (m, placement) = place(mesh, printer, Orient::Fit, &|_| {
        Err(Error::InvalidArgument(
            "the fit mode estimates nothing".into(),
        ))
    })?;
    let lift = -m.measures().aabb.min[2];
    let m = Mesh::new(
        m.positions()
            .iter()
            .map(|q| [q[0], q[1], q[2] + lift].map(|c| c as f32 as f64))
            .collect(),
        m.faces().to_vec(),
    )?;
    Ok((m, placement, lift))
}

/// `mesh` turned by `c` and set on the bed, centred: the mesh and the
/// translation.
fn apply(mesh: &Mesh, c: &Candidate, volume: [f64; 3]) -> Result<(Mesh, [f64; 3])> {
    let r = &c.rotation;
    let turned: Vec<[f64; 3]> = mesh
        .positions()
        .iter()
        .map(|p| {
            let q = r * V3::new(p[0], p[1], p[2]);
            [q.x, q.y, q.z]
        })
        .collect();
    let b = Aabb::of(&turned).expect("the mesh has vertices");
    let t = [
        volume[0] / 2.0 - (b.min[0] + b.max[0]) / 2.0,
        volume[1] / 2.0 - (b.min[1] + b.max[1]) / 2.0,
        -b.min[2],
    ];
    let moved = turned
        .iter()
        .map(|p| [p[0] + t[0], p[1] + t[1], p[2] + t[2]])
        .collect();
    Ok((Mesh::new(moved, mesh.faces().to_vec())?, t))
}

/// The candidates that fit, best first (support volume, then height), how
/// many were tried, and the extent of the lowest candidate (for the error).
fn candidates(mesh: &Mesh, volume: [f64; 3]) -> (Vec<Candidate>, usize, Option<[f64; 3]>) {
    // One hull: its vertices stand for the part's extremes, its planes are
    // the resting faces.
    let hull = hull::hull_of_many(mesh.positions());
    let points: Vec<V3> = match &hull {
        Some(h) => h
            .vertices
            .iter()
            .map(|p| V3::new(p[0], p[1], p[2]))
            .collect(),
        None => mesh
            .positions()
            .iter()
            .map(|p| V3::new(p[0], p[1], p[2]))
            .collect(),
    };
    let mut downs: Vec<V3> = vec![-V3::z(), V3::z(), V3::x(), -V3::x(), V3::y(), -V3::y()];
    if let Some(h) = &hull {
        downs.extend(hull_planes(h));
    }
    let mut unique: Vec<V3> = Vec::new();
    for d in downs {
        if !unique.iter().any(|u| (u - d).norm() < PLANE_TOLERANCE) {
            unique.push(d);
        }
    }
    let mut fitting = Vec::new();
    let mut lowest: Option<[f64; 3]> = None;
    for d in &unique {
        let base = down_frame(*d);
        let turned: Vec<[f64; 3]> = points
            .iter()
            .map(|p| {
                let q = base * p;
                [q.x, q.y, q.z]
            })
            .collect();
        let b = Aabb::of(&turned).expect("points");
        let height = b.max[2] - b.min[2];
        let foot: Vec<[f64; 2]> = turned.iter().map(|p| [p[0], p[1]]).collect();
        let foot = obb::hull2(foot);
        let best_turn = best_turn(&foot, volume, height);
        if lowest.is_none_or(|l| height < l[2]) {
            let [w, d] = min_rect(&foot);
            lowest = Some([w.max(d), w.min(d), height]);
        }
        if let Some((angle, _)) = best_turn {
            let rotation = rot_z(angle) * base;
            let placed: Vec<[f64; 3]> = points
                .iter()
                .map(|p| {
                    let q = rotation * p;
                    [q.x, q.y, q.z]
                })
                .collect();
            let pb = Aabb::of(&placed).expect("points");
            let mut size = pb.extent();
            let mut rotation = rotation;
            let mut turn = angle;
            if !fits(size, volume) {
                // The rectangle fits the other way round: a quarter turn.
                rotation = rot_z(std::f64::consts::FRAC_PI_2) * rotation;
                turn += std::f64::consts::FRAC_PI_2;
                size = [size[1], size[0], size[2]];
            }
            if !fits(size, volume) {
                continue;
            }
            let support = support_volume(mesh, &rotation, pb.min[2]);
            fitting.push(Candidate {
                rotation,
                down: *d,
                turn_deg: turn.to_degrees(),
                size,
                support,
            });
        }
    }
    // The part's own down direction first (only turned about z: the side
    // it was designed to stand on stays down); then by height, heights
    // within HEIGHT_TIE of the lowest as one; then by support volume.
    let own = |c: &Candidate| c.down == -V3::z();
    let low = fitting
        .iter()
        .map(|c| c.size[2])
        .fold(f64::INFINITY, f64::min);
    let band = |c: &Candidate| c.size[2] <= low * (1.0 + HEIGHT_TIE);
    fitting.sort_by(|a, b| {
        own(b)
            .cmp(&own(a))
            .then(band(b).cmp(&band(a)))
            .then(if band(a) {
                a.support.total_cmp(&b.support)
            } else {
                a.size[2].total_cmp(&b.size[2])
            })
    });
    (fitting, unique.len(), lowest)
}

/// The outward unit normals of the hull's planes (coplanar triangles
/// merged), by area, the [`MAX_HULL_PLANES`] largest.
fn hull_planes(h: &hull::Hull) -> Vec<V3> {
    let v = |i: u32| {
        let p = h.vertices[i as usize];
        V3::new(p[0], p[1], p[2])
    };
    let centre = h
        .vertices
        .iter()
        .fold(V3::zeros(), |s, p| s + V3::new(p[0], p[1], p[2]))
        / h.vertices.len().max(1) as f64;
    let mut planes: Vec<(V3, f64)> = Vec::new();
    for t in &h.faces {
        let (a, b, c) = (v(t[0]), v(t[1]), v(t[2]));
        let n = (b - a).cross(&(c - a));
        let area = 0.5 * n.norm();
        if area == 0.0 {
            continue;
        }
        let mut n = n.normalize();
        if n.dot(&(a - centre)) < 0.0 {
            n = -n;
        }
        match planes
            .iter_mut()
            .find(|(m, _)| (m - n).norm() < PLANE_TOLERANCE * 10.0)
        {
            Some(p) => p.1 += area,
            None => planes.push((n, area)),
        }
    }
    planes.sort_by(|a, b| b.1.total_cmp(&a.1));
    planes
        .into_iter()
        .take(MAX_HULL_PLANES)
        .map(|p| p.0)
        .collect()
}

/// A rotation taking `down` to -z: the identity for -z, a half turn about x
/// for +z, otherwise the rotation about `down x (-z)`.
fn down_frame(down: V3) -> Matrix3<f64> {
    let target = -V3::z();
    let d = down.normalize();
    let c = d.dot(&target);
    if c > 1.0 - 1e-12 {
        return Matrix3::identity();
    }
    if c < -1.0 + 1e-12 {
        return Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);
    }
    let axis = d.cross(&target).normalize();
    nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(axis), c.acos())
        .into_inner()
}

/// The rows of `m` (nalgebra's arrays are columns).
fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|i| [m[(i, 0)], m[(i, 1)], m[(i, 2)]])
}

fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// The turn about z (rad) at which the footprint `foot` (a convex polygon)
/// fits the bed either way round, and its margin (the largest of the
/// size-to-side ratios, <= 1 fits); `None` when the height or no turn fits.
/// Turns tried: every degree of 0 .. 180 and every edge direction of the
/// footprint; of those that fit, the one nearest a multiple of 90 degrees
/// (a part is turned as little off the bed's axes as it can be), then the
/// largest margin.
fn best_turn(foot: &[[f64; 2]], volume: [f64; 3], height: f64) -> Option<(f64, f64)> {
    if height > volume[2] * (1.0 + 1e-9) || foot.is_empty() {
        return None;
    }
    let mut angles: Vec<f64> = (0..180).map(|k| (k as f64).to_radians()).collect();
    for i in 0..foot.len() {
        let (a, b) = (foot[i], foot[(i + 1) % foot.len()]);
        let t = (b[1] - a[1])
            .atan2(b[0] - a[0])
            .rem_euclid(std::f64::consts::PI);
        angles.push(t);
    }
    let mut best: Option<(f64, f64, f64)> = None;
    for &t in &angles {
        let [w, d] = turned_extent(foot, t);
        let straight = (w / volume[0]).max(d / volume[1]);
        let crossed = (d / volume[0]).max(w / volume[1]);
        let ratio = straight.min(crossed);
        let quarter = std::f64::consts::FRAC_PI_2;
        let off = (t.rem_euclid(quarter)).min(quarter - t.rem_euclid(quarter));
        if ratio <= 1.0 + 1e-9
            && best.is_none_or(|b| off < b.2 - 1e-9 || (off <= b.2 + 1e-9 && ratio < b.1 - 1e-12))
        {
            // rot_z(-t) aligns the rectangle; the quarter turn is decided
            // from the placed extent.
            best = Some((-t, ratio, off));
        }
    }
    best.map(|b| (b.0, b.1))
}

/// The extent (mm) of the points `foot` turned by `-t` (rad) about z, along
/// x and y.
fn turned_extent(foot: &[[f64; 2]], t: f64) -> [f64; 2] {
    let (s, c) = t.sin_cos();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in foot {
        let x = c * p[0] + s * p[1];
        let y = -s * p[0] + c * p[1];
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    [x1 - x0, y1 - y0]
}

/// The sides of the least-area rectangle around the convex polygon `foot`
/// (its sides along an edge of it, Freeman and Shapira 1975), mm.
fn min_rect(foot: &[[f64; 2]]) -> [f64; 2] {
    let mut best = [f64::INFINITY, f64::INFINITY];
    for i in 0..foot.len() {
        let (a, b) = (foot[i], foot[(i + 1) % foot.len()]);
        let e = turned_extent(foot, (b[1] - a[1]).atan2(b[0] - a[0]));
        if e[0] * e[1] < best[0] * best[1] {
            best = e;
        }
    }
    if foot.len() < 3 {
        return [0.0, 0.0];
    }
    best
}

/// The support volume score of `mesh` turned by `r` with its lowest point
/// at `floor` (see the module doc), mm^3.
fn support_volume(mesh: &Mesh, r: &Matrix3<f64>, floor: f64) -> f64 {
    let limit = SUPPORT_THRESHOLD_DEG.to_radians().sin();
    let p = mesh.positions();
    let z_row = r.row(2);
    let mut total = 0.0;
    for f in mesh.faces() {
        let [a, b, c] = f.map(|i| {
            let q = p[i as usize];
            V3::new(q[0], q[1], q[2])
        });
        let n = (b - a).cross(&(c - a));
        let twice_area = n.norm();
        if twice_area == 0.0 {
            continue;
        }
        let nz = z_row.dot(&n.transpose()) / twice_area;
        if -nz > limit {
            let zc = z_row.dot(&((a + b + c) / 3.0).transpose()) - floor;
            total += 0.5 * twice_area * (-nz) * zc.max(0.0);
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn down_frames_take_their_direction_to_minus_z_and_are_rotations() {
        for d in [
            V3::x(),
            -V3::y(),
            V3::z(),
            -V3::z(),
            V3::new(1.0, 2.0, -3.0).normalize(),
        ] {
            let r = down_frame(d);
            assert!((r * d - (-V3::z())).norm() < 1e-12, "{d:?}");
            assert!((r.determinant() - 1.0).abs() < 1e-12);
            assert!((r * r.transpose() - Matrix3::identity()).norm() < 1e-12);
        }
    }

    #[test]
    fn a_long_footprint_is_turned_onto_the_diagonal_only_when_it_must() {
        // A 10 x 280 rectangle on a 250 x 210 bed: no axis-parallel turn fits,
        // the diagonal (325 mm) does.
        let foot = vec![[0.0, 0.0], [10.0, 0.0], [10.0, 280.0], [0.0, 280.0]];
        let (t, ratio) = best_turn(&foot, [250.0, 210.0, 200.0], 5.0).unwrap();
        assert!(ratio <= 1.0);
        let (s, c) = t.sin_cos();
        let ext = |f: &dyn Fn([f64; 2]) -> f64| {
            let v: Vec<f64> = foot.iter().map(|p| f(*p)).collect();
            v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
        };
        let w = ext(&|p| c * p[0] - s * p[1]);
        let d = ext(&|p| s * p[0] + c * p[1]);
        assert!(
            (w <= 250.0 && d <= 210.0) || (d <= 250.0 && w <= 210.0),
            "{w} x {d}"
        );
        // A 330 mm one fits in no turn; a too tall one neither.
        let long = vec![[0.0, 0.0], [10.0, 0.0], [10.0, 330.0], [0.0, 330.0]];
        assert!(best_turn(&long, [250.0, 210.0, 200.0], 5.0).is_none());
        assert!(best_turn(&foot, [250.0, 210.0, 200.0], 201.0).is_none());
    }
}
