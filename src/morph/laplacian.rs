//! Laplacian editing: differential coordinates (Eq 13), the morph energy E(V')
//! (Eq 15) and its minimiser through the normal equations of the stacked system
//! (Eq 16).
//!
//! With row weights ŵ_ij (see [`super::weights`]), the Laplacian of vertex i is
//! L_i(V) = d_i v_i - Σ_j ŵ_ij v_j with d_i = Σ_j ŵ_ij, so translations are in its
//! kernel, and the differential coordinates are δ_i = L_i(V) of the original mesh
//! (Eq 13; with uniform weights d_i = 1 and this is the paper's formula exactly).
//!
//! The energy minimised is Σ_{i unknown} |L_i(V') - δ_i|² + w² Σ_{h soft} |v'_h - c_h|²:
//! one row per vertex that is solved for (hard-constrained vertices have their
//! position, not a row), the soft handles' rows included. Writing L_UU, L_UK for
//! the columns of unknown and known vertices, the normal equations are
//! (L_UUᵀ L_UU + w² S) x = L_UUᵀ (δ_U - L_UK x_K) + w² c: symmetric positive
//! definite whenever every free part of the mesh is held, factorised once.

use super::cholesky::LowerCsc;
use super::handles::{Roles, KNOWN};
use super::weights::{Adjacency, WeightScheme};
use rayon::prelude::*;

/// The row normalisers s_i (ŵ_ij = w_ij / s_i) and the original δ.
#[derive(Debug, Clone)]
pub(crate) struct LaplacianRows {
    /// s_i: |N_i| (uniform, gauss) or Σ_j w_ij (cotangent); 1 for isolated vertices.
    pub norm: Vec<f64>,
    /// d_i = Σ_j w_ij / s_i.
    pub diag: Vec<f64>,
    /// δ_i = L_i(V) of the original positions (Eq 13).
    pub delta: Vec<[f64; 3]>,
}

impl LaplacianRows {
    pub fn new(adj: &Adjacency, scheme: WeightScheme, p: &[[f64; 3]]) -> LaplacianRows {
        let n = adj.len();
        let norm: Vec<f64> = (0..n)
            .into_par_iter()
            .map(|i| {
                let r = adj.row(i);
                if r.is_empty() {
                    1.0
                } else {
                    match scheme {
                        WeightScheme::Cotangent => adj.row_sum(i),
                        _ => r.len() as f64,
                    }
                }
            })
            .collect();
        let diag: Vec<f64> = (0..n)
            .into_par_iter()
            .map(|i| adj.row_sum(i) / norm[i])
            .collect();
        let mut rows = LaplacianRows {
            norm,
            diag,
            delta: Vec::new(),
        };
        rows.delta = rows.apply(adj, p);
        rows
    }

    /// L_i(X) for every vertex.
    pub fn apply(&self, adj: &Adjacency, x: &[[f64; 3]]) -> Vec<[f64; 3]> {
        (0..adj.len())
            .into_par_iter()
            .map(|i| self.apply_row(adj, x, i))
            .collect()
    }

    #[inline]
    fn apply_row(&self, adj: &Adjacency, x: &[[f64; 3]], i: usize) -> [f64; 3] {
        let d = self.diag[i];
        let mut s = [d * x[i][0], d * x[i][1], d * x[i][2]];
        let inv = 1.0 / self.norm[i];
        for e in adj.row(i) {
            let j = adj.nbr[e] as usize;
            let w = adj.w[e] * inv;
            s[0] -= w * x[j][0];
            s[1] -= w * x[j][1];
            s[2] -= w * x[j][2];
        }
        s
    }

    /// E(V') of Eq 15 over every vertex: Σ_i |L_i(V') - δ_i|² (mm²), plus the
    /// soft-handle term `soft` supplies.
    /// Blocks of 4096 rows run in parallel and are added in block order, so the
    /// value is the same on every run and thread count.
    pub fn energy(&self, adj: &Adjacency, x: &[[f64; 3]]) -> f64 {
        const BLOCK: usize = 4096;
        let n = adj.len();
        let blocks: Vec<f64> = (0..n.div_ceil(BLOCK))
            .into_par_iter()
            .map(|c| {
                (c * BLOCK..((c + 1) * BLOCK).min(n))
                    .map(|i| {
                        let l = self.apply_row(adj, x, i);
                        let d = self.delta[i];
                        let r = [l[0] - d[0], l[1] - d[1], l[2] - d[2]];
                        r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
                    })
                    .sum::<f64>()
            })
            .collect();
        blocks.iter().sum()
    }

    /// The normal-equations matrix L_UUᵀ L_UU + soft·S (lower triangle).
    /// `soft` is the diagonal added for soft handles (w², 0 when hard).
    pub fn normal_matrix(&self, adj: &Adjacency, roles: &Roles, soft: f64) -> LowerCsc {
        let uo = &roles.unknown_of;
        LowerCsc::from_columns(roles.len(), |k, push| {
            let vk = roles.unknowns[k] as usize;
            // Rows r whose Laplacian involves x_k: r = vk (coefficient d_vk) and
            // each unknown neighbour r (coefficient -w_rk / s_r).
            let mut each_row = |r: usize, c: f64| {
                let ur = uo[r] as usize;
                if ur >= k {
                    push(ur, c * self.diag[r]);
                }
                let inv = 1.0 / self.norm[r];
                for e in adj.row(r) {
                    let m = uo[adj.nbr[e] as usize];
                    if m != KNOWN && m as usize >= k {
                        push(m as usize, -c * adj.w[e] * inv);
                    }
                }
            };
            each_row(vk, self.diag[vk]);
            for e in adj.row(vk) {
                let r = adj.nbr[e] as usize;
                if uo[r] != KNOWN {
                    each_row(r, -adj.w[e] / self.norm[r]);
                }
            }
            if soft > 0.0 && roles.role[vk] == super::handles::Role::Moved {
                push(k, soft);
            }
        })
    }

    /// The right-hand side of the normal equations for the displacement
    /// d = x_U - p_U of the unknowns from the rest pose: L_UUᵀ g with
    /// g = δ_U - L_UK x_K - L_UU p_U = Σ_{j known} ŵ_rj (x_j - p_j) per row r (δ
    /// cancels exactly, so a zero displacement is an exact zero right-hand side
    /// and rounding scales with the displacement, not the coordinates). The soft
    /// handles' w² (c - p) is added by the caller. `x` holds the known vertices'
    /// positions, `p` the rest pose; `b` has one row per unknown.
    pub fn rhs(
        &self,
        adj: &Adjacency,
        roles: &Roles,
        p: &[[f64; 3]],
        x: &[[f64; 3]],
        b: &mut [[f64; 3]],
    ) {
        let uo = &roles.unknown_of;
        let g: Vec<[f64; 3]> = roles
            .unknowns
            .par_iter()
            .map(|&r| {
                let r = r as usize;
                let mut s = [0.0; 3];
                let inv = 1.0 / self.norm[r];
                for e in adj.row(r) {
                    let j = adj.nbr[e] as usize;
                    if uo[j] == KNOWN {
                        let w = adj.w[e] * inv;
                        s[0] += w * (x[j][0] - p[j][0]);
                        s[1] += w * (x[j][1] - p[j][1]);
                        s[2] += w * (x[j][2] - p[j][2]);
                    }
                }
                s
            })
            .collect();
        // b_k = d_vk g_k - Σ_{r unknown ∈ N(vk)} (w_kr / s_r) g_r.
        roles
            .unknowns
            .par_iter()
            .zip(b.par_iter_mut())
            .enumerate()
            .for_each(|(k, (&vk, out))| {
                let vk = vk as usize;
                let d = self.diag[vk];
                let mut s = [d * g[k][0], d * g[k][1], d * g[k][2]];
                for e in adj.row(vk) {
                    let r = adj.nbr[e] as usize;
                    let ur = uo[r];
                    if ur != KNOWN {
                        let c = adj.w[e] / self.norm[r];
                        let gr = g[ur as usize];
                        s[0] -= c * gr[0];
                        s[1] -= c * gr[1];
                        s[2] -= c * gr[2];
                    }
                }
                *out = s;
            });
    }
}
