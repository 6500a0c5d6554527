//! The vertex graph of a mesh and its edge weights (paper Eq 13-14).
//!
//! [`Adjacency`] stores, for each vertex i, its neighbours N(i) (sorted, unique)
//! in compressed rows, built from the triangles alone (no half-edge structure), so
//! open, non-manifold and degenerate meshes work: an edge shared by k triangles
//! gathers the cotangents of all k opposite corners; a degenerate triangle (a
//! repeated index) contributes only its real edges.
//!
//! Three weight schemes (all symmetric, w_ij = w_ji, and strictly positive):
//!
//! - **uniform**: w_ij = 1.
//! - **cotangent**: w_ij = sum over the edge's triangles of max(0, cot θ)/2, θ the
//!   corner opposite the edge (Pinkall–Polthier; negative cotangents of obtuse
//!   corners clamped to 0 exactly as CGAL's `Cotangent_weight`, and each cotangent
//!   capped at [`COT_MAX`] so that slivers cannot blow up the system).
//! - **gauss** (Eq 14, as DESIGN.md reads it): w_ij = exp(-(l_ij / l̄)²), l_ij the
//!   edge length and l̄ the mesh's mean edge length.
//!
//! Every weight is at least [`WEIGHT_FLOOR`] times the scheme's mean, so the graph
//! of positive weights is the mesh's graph (all-right-angle or all-obtuse
//! neighbourhoods cannot disconnect a vertex).
//!
//! The Laplacian method uses row weights w_ij / |N_i| (uniform, gauss: Eq 14's
//! `1/card(N_i)` factor) or w_ij / Σ_k w_ik (cotangent, so that Eq 13's
//! δ_i = v_i - Σ w_ij v_j is a mean-curvature-like displacement in mm); ARAP uses
//! the symmetric weights themselves.

pub(crate) use crate::mesh::measure::sub;
use crate::mesh::measure::{cross, dot, norm};
use crate::mesh::Mesh;
use rayon::prelude::*;

/// Largest cotangent taken from one corner: cot(0.057°). Corners sharper than
/// that are slivers whose angle is noise.
pub const COT_MAX: f64 = 1.0e3;

/// Smallest weight, relative to the mean weight of the scheme.
pub const WEIGHT_FLOOR: f64 = 1.0e-8;

/// Which edge weights the Laplacian (and ARAP) use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WeightScheme {
    /// w_ij = 1 (row weights 1/|N_i|: Eq 13 with the uniform Laplacian).
    Uniform,
    /// Clamped cotangent weights (the ARAP default; CGAL's scheme).
    #[default]
    Cotangent,
    /// The paper's Gaussian-uniform weights (Eq 14).
    Gauss,
}

impl WeightScheme {
    /// Parse `uniform`, `cotan` (or `cotangent`) or `gauss`.
    pub fn parse(s: &str) -> Option<WeightScheme> {
        match s {
            "uniform" => Some(WeightScheme::Uniform),
            "cotan" | "cotangent" => Some(WeightScheme::Cotangent),
            "gauss" | "gaussian" => Some(WeightScheme::Gauss),
            _ => None,
        }
    }

    /// The name `parse` reads back.
    pub fn name(self) -> &'static str {
        match self {
            WeightScheme::Uniform => "uniform",
            WeightScheme::Cotangent => "cotan",
            WeightScheme::Gauss => "gauss",
        }
    }
}

/// Neighbours and symmetric edge weights in compressed rows.
#[derive(Debug, Clone)]
pub struct Adjacency {
    /// Row i is `nbr[off[i]..off[i + 1]]`.
    pub off: Vec<usize>,
    /// Neighbour vertex indices, sorted within each row.
    pub nbr: Vec<u32>,
    /// Symmetric weight of each entry (w_ij == w_ji).
    pub w: Vec<f64>,
}

impl Adjacency {
    /// Build the graph of `mesh` with the given weights. O(F) memory and
    /// O(F log d) time (d the largest degree).
    pub fn new(mesh: &Mesh, scheme: WeightScheme) -> Adjacency {
        let p = mesh.positions();
        let n = p.len();
        // Each triangle gives each of its corners two (neighbour, cot) entries.
        let mut count = vec![0usize; n + 1];
        for f in mesh.faces() {
            if f[0] == f[1] || f[1] == f[2] || f[0] == f[2] {
                // Degenerate by index: only its distinct edge (if any) counts.
                for (a, b) in [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])] {
                    if a != b {
                        count[a as usize] += 1;
                        count[b as usize] += 1;
                    }
                }
                continue;
            }
            for &v in f {
                count[v as usize] += 2;
            }
        }
        let mut off = vec![0usize; n + 1];
        for i in 0..n {
            off[i + 1] = off[i] + count[i];
        }
        let total = off[n];
        let mut fill = off[..n].to_vec();
        let mut raw: Vec<(u32, f64)> = vec![(0, 0.0); total];
        for f in mesh.faces() {
            let degenerate = f[0] == f[1] || f[1] == f[2] || f[0] == f[2];
            for k in 0..3 {
                let a = f[k];
                let b = f[(k + 1) % 3];
                let c = f[(k + 2) % 3];
                if a == b {
                    continue;
                }
                // Edge (a, b) is opposite corner c.
                let cot = if degenerate {
                    0.0
                } else {
                    half_cot(p[c as usize], p[a as usize], p[b as usize])
                };
                raw[fill[a as usize]] = (b, cot);
                fill[a as usize] += 1;
                raw[fill[b as usize]] = (a, cot);
                fill[b as usize] += 1;
            }
        }
        drop(fill);
        // Sort each row and merge repeated neighbours (summing cotangents), in
        // parallel over rows.
        let mut rows: Vec<&mut [(u32, f64)]> = Vec::with_capacity(n);
        {
            let mut rest: &mut [(u32, f64)] = &mut raw;
            for i in 0..n {
                let (row, tail) = rest.split_at_mut(off[i + 1] - off[i]);
                rows.push(row);
                rest = tail;
            }
        }
        let kept: Vec<usize> = rows
            .par_iter_mut()
            .map(|row| {
                row.sort_unstable_by_key(|e| e.0);
                let mut out = 0usize;
                for k in 0..row.len() {
                    if out > 0 && row[out - 1].0 == row[k].0 {
                        row[out - 1].1 += row[k].1;
                    } else {
                        row[out] = row[k];
                        out += 1;
                    }
                }
                out
            })
            .collect();
        drop(rows);
        let mut new_off = vec![0usize; n + 1];
        for i in 0..n {
            new_off[i + 1] = new_off[i] + kept[i];
        }
        let m = new_off[n];
        let mut nbr = Vec::with_capacity(m);
        let mut w = Vec::with_capacity(m);
        for i in 0..n {
            for &(j, c) in &raw[off[i]..off[i] + kept[i]] {
                nbr.push(j);
                w.push(c);
            }
        }
        drop(raw);
        let mut adj = Adjacency {
            off: new_off,
            nbr,
            w,
        };
        match scheme {
            WeightScheme::Cotangent => {}
            WeightScheme::Uniform => adj.w.iter_mut().for_each(|x| *x = 1.0),
            WeightScheme::Gauss => {
                let mean = adj.mean_edge_length(p);
                let (nbr, off) = (&adj.nbr, &adj.off);
                adj.w.par_iter_mut().enumerate().for_each(|(e, x)| {
                    let i = row_of(off, e);
                    let l = dist(p[i], p[nbr[e] as usize]);
                    *x = if mean > 0.0 {
                        (-(l / mean) * (l / mean)).exp()
                    } else {
                        1.0
                    };
                });
            }
        }
        adj.apply_floor();
        adj
    }

    /// The same graph with vertices renumbered: new vertex i is old vertex
    /// `perm[i]`, `inv` the inverse map.
    pub fn permuted(&self, perm: &[u32], inv: &[u32]) -> Adjacency {
        let n = self.len();
        let mut off = Vec::with_capacity(n + 1);
        off.push(0usize);
        for &o in perm {
            let o = o as usize;
            off.push(off.last().unwrap() + (self.off[o + 1] - self.off[o]));
        }
        let mut nbr = vec![0u32; self.nbr.len()];
        let mut w = vec![0.0f64; self.w.len()];
        {
            let mut rows: Vec<(&mut [u32], &mut [f64])> = Vec::with_capacity(n);
            let (mut rn, mut rw): (&mut [u32], &mut [f64]) = (&mut nbr, &mut w);
            for i in 0..n {
                let len = off[i + 1] - off[i];
                let (a, b) = rn.split_at_mut(len);
                let (c, d) = rw.split_at_mut(len);
                rows.push((a, c));
                rn = b;
                rw = d;
            }
            rows.par_iter_mut().enumerate().for_each(|(i, (rn, rw))| {
                let o = perm[i] as usize;
                let mut row: Vec<(u32, f64)> = self
                    .row(o)
                    .map(|e| (inv[self.nbr[e] as usize], self.w[e]))
                    .collect();
                row.sort_unstable_by_key(|e| e.0);
                for (k, (j, x)) in row.into_iter().enumerate() {
                    rn[k] = j;
                    rw[k] = x;
                }
            });
        }
        Adjacency { off, nbr, w }
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.off.len() - 1
    }

    /// True when there are no vertices.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Range of row i's entries.
    #[inline]
    pub fn row(&self, i: usize) -> std::ops::Range<usize> {
        self.off[i]..self.off[i + 1]
    }

    /// Σ_j w_ij of row i.
    #[inline]
    pub fn row_sum(&self, i: usize) -> f64 {
        self.w[self.row(i)].iter().sum()
    }

    /// Mean length over the unique edges (0 with no edges).
    pub fn mean_edge_length(&self, p: &[[f64; 3]]) -> f64 {
        let (sum, count) = (0..self.len())
            .into_par_iter()
            .map(|i| {
                let mut s = 0.0;
                let mut c = 0usize;
                for e in self.row(i) {
                    let j = self.nbr[e] as usize;
                    if j > i {
                        s += dist(p[i], p[j]);
                        c += 1;
                    }
                }
                (s, c)
            })
            .reduce(|| (0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
        if count == 0 {
            0.0
        } else {
            sum / count as f64
        }
    }

    fn apply_floor(&mut self) {
        if self.w.is_empty() {
            return;
        }
        let mean = self.w.iter().sum::<f64>() / self.w.len() as f64;
        let floor = if mean > 0.0 && mean.is_finite() {
            WEIGHT_FLOOR * mean
        } else {
            WEIGHT_FLOOR
        };
        for x in &mut self.w {
            if x.is_nan() || *x < floor {
                *x = floor;
            }
        }
    }
}

/// A cache-friendly vertex order: by Morton (Z-order) code of the position
/// quantised to 21 bits per axis within the bounding box, so that neighbours
/// are mostly near in memory. Returns (perm, inv): new vertex i is old vertex
/// `perm[i]`, and `inv[perm[i]] = i`.
pub fn locality_order(p: &[[f64; 3]]) -> (Vec<u32>, Vec<u32>) {
    let n = p.len();
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for q in p {
        for k in 0..3 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
        }
    }
    let spread = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    let scale = if spread > 0.0 && spread.is_finite() {
        ((1u32 << 21) - 1) as f64 / spread
    } else {
        0.0
    };
    let spread_bits = |mut v: u64| {
        v &= 0x1f_ffff;
        v = (v | v << 32) & 0x1f00000000ffff;
        v = (v | v << 16) & 0x1f0000ff0000ff;
        v = (v | v << 8) & 0x100f00f00f00f00f;
        v = (v | v << 4) & 0x10c30c30c30c30c3;
        (v | v << 2) & 0x1249249249249249
    };
    let mut keyed: Vec<(u64, u32)> = p
        .par_iter()
        .enumerate()
        .map(|(i, q)| {
            let c = |k: usize| (((q[k] - lo[k]) * scale) as u64).min((1 << 21) - 1);
            (
                spread_bits(c(0)) | spread_bits(c(1)) << 1 | spread_bits(c(2)) << 2,
                i as u32,
            )
        })
        .collect();
    keyed.par_sort_unstable();
    let perm: Vec<u32> = keyed.into_iter().map(|(_, i)| i).collect();
    let mut inv = vec![0u32; n];
    for (i, &o) in perm.iter().enumerate() {
        inv[o as usize] = i as u32;
    }
    (perm, inv)
}

/// Row containing entry `e` (binary search over the offsets).
#[inline]
fn row_of(off: &[usize], e: usize) -> usize {
    off.partition_point(|&o| o <= e) - 1
}

/// |a - b|.
#[inline]
pub(crate) fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    norm(sub(a, b))
}

/// max(0, cot of the corner at `c` of triangle (c, a, b)) / 2, capped at
/// `COT_MAX / 2`; 0 for a corner of a zero-area triangle.
#[inline]
fn half_cot(c: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let u = sub(a, c);
    let v = sub(b, c);
    let x = cross(u, v);
    let len = dot(x, x).sqrt();
    if !len.is_finite() || len <= 0.0 {
        return 0.0;
    }
    let cot = dot(u, v) / len;
    if cot > 0.0 {
        0.5 * cot.min(COT_MAX)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate;

    #[test]
    fn cotangent_of_right_isoceles_corners() {
        // Square split by a diagonal: the diagonal is opposite two right angles
        // (cot 0), each side is opposite one 45° corner (cot 1, weight 1/2).
        let m = Mesh::new(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            vec![[0, 1, 2], [0, 2, 3]],
        )
        .unwrap();
        let a = Adjacency::new(&m, WeightScheme::Cotangent);
        let w = |i: usize, j: u32| {
            let r = a.row(i);
            let k = a.nbr[r.clone()].iter().position(|&x| x == j).unwrap();
            a.w[r.start + k]
        };
        assert!((w(0, 1) - 0.5).abs() < 1e-15);
        assert!((w(1, 2) - 0.5).abs() < 1e-15);
        // The diagonal's weight is the floor, far below the others.
        assert!(w(0, 2) < 1e-7);
        assert_eq!(a.nbr[a.row(0)], [1, 2, 3]);
    }

    #[test]
    fn weights_are_symmetric_on_a_closed_mesh() {
        let m = generate::torus(3.0, 1.0, 24, 12);
        for scheme in [
            WeightScheme::Uniform,
            WeightScheme::Cotangent,
            WeightScheme::Gauss,
        ] {
            let a = Adjacency::new(&m, scheme);
            for i in 0..a.len() {
                assert_eq!(a.row(i).len(), 6, "torus grid vertices have 6 neighbours");
                for e in a.row(i) {
                    let j = a.nbr[e] as usize;
                    let r = a.row(j);
                    let k = a.nbr[r.clone()].binary_search(&(i as u32)).unwrap();
                    assert_eq!(a.w[e], a.w[r.start + k]);
                    assert!(a.w[e] > 0.0);
                }
            }
        }
    }
}
