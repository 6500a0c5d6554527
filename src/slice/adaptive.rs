//! Adaptive layer thicknesses from the surface slope.
//!
//! Printing a facet whose unit normal has vertical component `n_z` in layers
//! `d` thick leaves stair steps whose cusp height is `d |n_z|` (Dolenc and
//! Makela, "Slicing procedures for layered manufacturing", CAD 26(2), 1994).
//! For a cusp tolerance `c`, a facet allows layers up to `c / |n_z|` thick
//! (unbounded on vertical walls). Each layer, bottom to top, takes the
//! smallest allowance of the facets that cross the slab `[z, z + d_max]`,
//! clamped to `[d_min, d_max]`. Facets are swept in order of their lowest z
//! with an active list, so the cost grows with faces plus facet-layer
//! crossings, as in [`super::section`].

use crate::mesh::measure::{cross, norm, sub};
use crate::mesh::Mesh;

/// `(bottom, thickness)` of each layer from `zmin` up to `zmax` (mm). The
/// last layer ends exactly at `zmax`; it is thinner than `min` only when the
/// remaining height leaves no other choice. Degenerate (zero-area) facets are
/// ignored.
pub(crate) fn slabs(
    mesh: &Mesh,
    zmin: f64,
    zmax: f64,
    min: f64,
    max: f64,
    cusp: f64,
) -> Vec<(f64, f64)> {
    let p = mesh.positions();
    // (lowest z, highest z, allowed thickness) of every facet.
    let mut facets: Vec<(f64, f64, f64)> = mesh
        .faces()
        .iter()
        .filter_map(|f| {
            let [a, b, c] = f.map(|i| p[i as usize]);
            let n = cross(sub(b, a), sub(c, a));
            let len = norm(n);
            if len.is_nan() || len <= 0.0 {
                return None;
            }
            let nz = (n[2] / len).abs();
            let allow = if nz > 0.0 { cusp / nz } else { f64::INFINITY };
            let lo = a[2].min(b[2]).min(c[2]);
            let hi = a[2].max(b[2]).max(c[2]);
            Some((lo, hi, allow))
        })
        .collect();
    facets.sort_unstable_by(|x, y| x.0.total_cmp(&y.0));
    let height = zmax - zmin;
    let eps = 1e-12 * height;
    let mut out = Vec::new();
    let mut active: Vec<(f64, f64, f64)> = Vec::new();
    let mut next = 0;
    let mut z = zmin;
    while z < zmax - eps {
        let top = z + max;
        while next < facets.len() && facets[next].0 <= top {
            active.push(facets[next]);
            next += 1;
        }
        active.retain(|f| f.1 >= z);
        let allow = active.iter().fold(f64::INFINITY, |m, f| m.min(f.2));
        let mut d = allow.clamp(min, max);
        let remaining = zmax - z;
        if remaining <= d {
            d = remaining;
        } else if remaining - d < min {
            // Leave at least d_min for the last layer, thinning this one.
            d = if remaining - min >= min {
                remaining - min
            } else if remaining <= max {
                remaining
            } else {
                0.5 * remaining
            };
        }
        out.push((z, d));
        z += d;
    }
    out
}
