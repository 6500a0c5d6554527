//! Several ellipsoids over one point set or mesh (the paper's multiple
//! oblique ellipsoids, section 2.1): parts split along their ellipsoid's
//! axes until each part's envelope error `vol(E) / vol(conv P) - 1` (E its
//! MVEE of Eq 5-6, P its points) meets a bound. Every triangle lies whole
//! inside one part, so the ellipsoids cover the mesh.

use super::{m3, mvee, Ellipsoid, MveeSettings, V3};
use crate::error::Error;
use crate::mesh::directions::sphere_directions;
use crate::mesh::hull::{convex_hull, polytope_filter};
use crate::Result;
use serde::Serialize;

/// Options of [`cover`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CoverSettings {
    /// Envelope error bound per ellipsoid: `vol(E) / vol(conv P) - 1 <=
    /// envelope`, where `P` is the ellipsoid's own points. Positive; default 1.
    /// (A box's corners give 1.72 at best, a cylinder 0.73, points on an
    /// ellipsoid 0: choose it with the shape in mind.)
    pub envelope: f64,
    /// Most ellipsoids (>= 1); default 32. Splitting stops here even if the
    /// envelope is not met.
    pub max_ellipsoids: usize,
    /// Settings of each MVEE.
    pub mvee: MveeSettings,
}

impl Default for CoverSettings {
    fn default() -> Self {
        CoverSettings {
            envelope: 1.0,
            max_ellipsoids: 32,
            mvee: MveeSettings::default(),
        }
    }
}

impl CoverSettings {
    /// Check the settings: an envelope (a relative volume excess, no unit)
    /// positive and finite, at least 1 ellipsoid, and the MVEE's own
    /// ([`MveeSettings::validate`]). The error is an
    /// [`Error::InvalidSetting`] naming the field (`envelope`,
    /// `max_ellipsoids`, or the MVEE's). [`cover_parts`] calls it first.
    pub fn validate(&self) -> Result<()> {
        if !(self.envelope.is_finite() && self.envelope > 0.0) {
            return Err(Error::setting(
                "envelope",
                format!("envelope = {} must be positive and finite", self.envelope),
            ));
        }
        if self.max_ellipsoids == 0 {
            return Err(Error::setting(
                "max_ellipsoids",
                "max_ellipsoids must be at least 1",
            ));
        }
        self.mvee.validate()
    }
}

/// One ellipsoid of [`cover_parts`] and what it covers.
#[derive(Clone, Debug, Serialize)]
pub struct CoverPart {
    /// The part's MVEE.
    pub ellipsoid: Ellipsoid,
    /// Indices of the points assigned to this part (sorted, distinct).
    pub points: Vec<u32>,
    /// Indices of the triangles assigned to this part (empty without triangles).
    pub triangles: Vec<u32>,
    /// `vol(E) / vol(conv points) - 1`.
    pub envelope_error: f64,
}

/// Volume of the convex hull of `points` (0 when it is flat or parry fails).
fn hull_volume(points: &[[f64; 3]]) -> f64 {
    let cand: Vec<[f64; 3]> = if points.len() > 2000 {
        match polytope_filter(points, &sphere_directions(200)) {
            Some(s) => s.iter().map(|&i| points[i]).collect(),
            None => points.to_vec(),
        }
    } else {
        points.to_vec()
    };
    match convex_hull(&cand) {
        Ok(h) if h.faces.len() >= 4 => {
            crate::mesh::measure::signed_volume(&h.vertices, &h.faces).abs()
        }
        _ => 0.0,
    }
}

struct Part {
    units: Vec<u32>,
    points: Vec<u32>,
    ellipsoid: Ellipsoid,
    error: f64,
    splittable: bool,
}

/// Cover `points` by ellipsoids; see [`cover_parts`] (this returns just the
/// ellipsoids).
///
/// # Errors
/// As [`cover_parts`].
pub fn cover(
    points: &[[f64; 3]],
    triangles: Option<&[[u32; 3]]>,
    settings: &CoverSettings,
) -> Result<Vec<Ellipsoid>> {
    Ok(cover_parts(points, triangles, settings)?
        .into_iter()
        .map(|p| p.ellipsoid)
        .collect())
}

/// Cover `points` by at most `settings.max_ellipsoids` MVEEs (the paper's
/// multiple oblique ellipsoids).
///
/// The units of assignment are the triangles (when given; each carries its
/// three vertices, so every triangle lies whole inside one ellipsoid, the
/// paper's rule) and the points no triangle uses. Starting from one part, the
/// part with the largest envelope error `vol(E) / vol(conv P) - 1` above
/// `settings.envelope` is split at the median of its units' centroids along
/// its ellipsoid's longest axis (then the middle, then the shortest, if a
/// child would be flat or too small for an ellipsoid), until every part meets
/// the envelope, `max_ellipsoids` is reached, or no part can be split. Each
/// ellipsoid encloses its part's points, so the union covers every point.
///
/// # Errors
/// [`Error::InvalidSetting`] for settings out of range
/// ([`CoverSettings::validate`]); [`Error::InvalidArgument`] for a point set
/// [`mvee`] refuses; [`Error::IndexOutOfRange`] for a
/// triangle index `>= points.len()`; [`Error::NonFinite`] as [`mvee`].
pub fn cover_parts(
    points: &[[f64; 3]],
    triangles: Option<&[[u32; 3]]>,
    settings: &CoverSettings,
) -> Result<Vec<CoverPart>> {
    settings.validate()?;
    let n = points.len();
    let tris = triangles.unwrap_or(&[]);
    for (f, t) in tris.iter().enumerate() {
        for &i in t {
            if i as usize >= n {
                return Err(Error::IndexOutOfRange {
                    face: f,
                    index: i as u64,
                    vertex_count: n,
                });
            }
        }
    }
    // Units 0..tris.len() are triangles, the rest lone points.
    let mut used = vec![false; n];
    tris.iter().flatten().for_each(|&i| used[i as usize] = true);
    let lone: Vec<u32> = (0..n as u32).filter(|&i| !used[i as usize]).collect();
    let n_units = tris.len() + lone.len();
    let unit_vertices = |k: u32| -> Vec<u32> {
        let k = k as usize;
        if k < tris.len() {
            tris[k].to_vec()
        } else {
            vec![lone[k - tris.len()]]
        }
    };
    let centroid = |k: u32| -> V3 {
        let vs = unit_vertices(k);
        vs.iter()
            .fold(V3::zeros(), |s, &i| s + V3::from(points[i as usize]))
            / vs.len() as f64
    };
    let mut stamp = vec![u32::MAX; n];
    let mut gen = 0u32;
    let mut make = |units: Vec<u32>| -> Result<Part> {
        gen += 1;
        let mut pts = Vec::new();
        for &k in &units {
            for i in unit_vertices(k) {
                if stamp[i as usize] != gen {
                    stamp[i as usize] = gen;
                    pts.push(i);
                }
            }
        }
        pts.sort_unstable();
        let xyz: Vec<[f64; 3]> = pts.iter().map(|&i| points[i as usize]).collect();
        let e = mvee(&xyz, &settings.mvee)?.ellipsoid;
        let hv = hull_volume(&xyz);
        let error = if hv > 0.0 {
            e.volume() / hv - 1.0
        } else {
            f64::INFINITY
        };
        Ok(Part {
            units,
            points: pts,
            ellipsoid: e,
            error,
            splittable: true,
        })
    };
    let mut parts = vec![make((0..n_units as u32).collect())?];
    while parts.len() < settings.max_ellipsoids {
        let Some(at) = parts
            .iter()
            .enumerate()
            .filter(|(_, p)| p.splittable && p.error > settings.envelope)
            .max_by(|a, b| a.1.error.total_cmp(&b.1.error))
            .map(|(i, _)| i)
        else {
            break;
        };
        let rot = m3(&parts[at].ellipsoid.rotation());
        let mut done = false;
        for axis in 0..3 {
            let dir: V3 = rot.column(axis).into_owned();
            let mut keyed: Vec<(f64, u32)> = parts[at]
                .units
                .iter()
                .map(|&k| (centroid(k).dot(&dir), k))
                .collect();
            if keyed.len() < 2 {
                break;
            }
            let mid = keyed.len() / 2;
            keyed.select_nth_unstable_by(mid, |a, b| a.0.total_cmp(&b.0));
            let right: Vec<u32> = keyed[mid..].iter().map(|x| x.1).collect();
            let left: Vec<u32> = keyed[..mid].iter().map(|x| x.1).collect();
            if let (Ok(a), Ok(b)) = (make(left), make(right)) {
                parts[at] = a;
                parts.push(b);
                done = true;
                break;
            }
        }
        if !done {
            parts[at].splittable = false;
        }
    }
    Ok(parts
        .into_iter()
        .map(|p| {
            let mut triangles: Vec<u32> = p
                .units
                .iter()
                .copied()
                .filter(|&k| (k as usize) < tris.len())
                .collect();
            triangles.sort_unstable();
            CoverPart {
                ellipsoid: p.ellipsoid,
                points: p.points,
                triangles,
                envelope_error: p.error,
            }
        })
        .collect())
}
