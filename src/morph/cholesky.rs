//! Sparse Cholesky factorisation A = L Lᵀ of the symmetric positive definite
//! systems of the morph (the normal equations of Eq 16, and ARAP's global step),
//! factorised once and solved for many right-hand sides.
//!
//! faer's supernodal Cholesky with an approximate-minimum-degree fill-reducing
//! ordering. LLᵀ rather than LDLᵀ: every matrix here is SPD once the constraints
//! are eliminated, and a non-positive pivot (a singular or indefinite system) is
//! reported as [`Error::Singular`] instead of producing NaNs. Memory is the
//! factor's non-zeros (plus the matrix while factorising).

use crate::error::{Error, Result};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, LltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

/// A factorised SPD matrix of dimension n.
pub struct Cholesky {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    scratch: MemBuffer,
    /// Column-major right-hand sides for [`Cholesky::solve3`] (simplicial).
    work: faer::Mat<f64>,
    /// Permuted rows for [`Cholesky::solve3`] (supernodal).
    rows: Vec<[f64; 3]>,
}

impl std::fmt::Debug for Cholesky {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Cholesky")
            .field("n", &self.symbolic.nrows())
            .field("factor_nnz", &self.values.len())
            .finish()
    }
}

/// The lower triangle (diagonal included) of a symmetric matrix in compressed
/// columns, row indices sorted and unique within each column.
pub struct LowerCsc {
    /// Dimension.
    pub n: usize,
    /// Column j is `row[col_ptr[j]..col_ptr[j + 1]]`.
    pub col_ptr: Vec<usize>,
    /// Row indices (each ≥ its column).
    pub row: Vec<usize>,
    /// Values.
    pub val: Vec<f64>,
}

impl LowerCsc {
    /// Assemble an n x n lower triangle column by column, in parallel:
    /// `column(k, push)` calls `push(m, value)` for entries (m, k) with m ≥ k;
    /// repeated m are summed. O(nnz) memory beyond the result.
    pub fn from_columns<F>(n: usize, column: F) -> LowerCsc
    where
        F: Fn(usize, &mut dyn FnMut(usize, f64)) + Sync,
    {
        use rayon::prelude::*;
        let chunk = n
            .div_ceil(4 * rayon::current_num_threads().max(1))
            .max(1024);
        let parts: Vec<(Vec<usize>, Vec<usize>, Vec<f64>)> = (0..n.div_ceil(chunk))
            .into_par_iter()
            .map(|c| {
                let lo = c * chunk;
                let hi = ((c + 1) * chunk).min(n);
                // Dense accumulator over the rows this chunk can reach.
                let mut acc = vec![0.0f64; n - lo];
                let mut stamp = vec![usize::MAX; n - lo];
                let mut touched: Vec<usize> = Vec::new();
                let mut counts = Vec::with_capacity(hi - lo);
                let mut rows = Vec::new();
                let mut vals = Vec::new();
                for k in lo..hi {
                    touched.clear();
                    column(k, &mut |m, v| {
                        debug_assert!(m >= k && m < n);
                        let s = m - lo;
                        if stamp[s] != k {
                            stamp[s] = k;
                            acc[s] = 0.0;
                            touched.push(m);
                        }
                        acc[s] += v;
                    });
                    touched.sort_unstable();
                    for &m in &touched {
                        rows.push(m);
                        vals.push(acc[m - lo]);
                    }
                    counts.push(touched.len());
                }
                (counts, rows, vals)
            })
            .collect();
        let nnz: usize = parts.iter().map(|p| p.1.len()).sum();
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row = Vec::with_capacity(nnz);
        let mut val = Vec::with_capacity(nnz);
        col_ptr.push(0);
        for (counts, r, v) in parts {
            for c in counts {
                col_ptr.push(col_ptr.last().unwrap() + c);
            }
            row.extend_from_slice(&r);
            val.extend_from_slice(&v);
        }
        LowerCsc {
            n,
            col_ptr,
            row,
            val,
        }
    }

    /// Non-zeros stored (lower triangle).
    pub fn nnz(&self) -> usize {
        self.row.len()
    }
}

/// [`Cholesky::solve3`] uses its own sweeps when the factor has fewer than this
/// many non-zeros per column on average (small supernodes), faer's otherwise.
/// Measured: ARAP factors of 35 per column ran 25% faster with the own sweeps,
/// 68 equal; Laplacian normal-equation factors of 120-200 per column ran 20-30%
/// faster with faer's dense kernels.
const OWN_SWEEPS_BELOW: usize = 64;

/// Columns used per RHS block in the solve scratch (x, y, z).
const RHS_COLS: usize = 3;

impl Cholesky {
    /// Factorise `a` (symbolic analysis with AMD, then numeric LLᵀ). `rhs_cols`
    /// is the number of right-hand sides solves will use (scratch is sized for it).
    pub fn factor(a: &LowerCsc) -> Result<Cholesky> {
        let n = a.n;
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &a.col_ptr, None, &a.row);
        let mat = SparseColMatRef::new(sym, &a.val);
        let symbolic = factorize_symbolic_cholesky(
            mat.symbolic(),
            Side::Lower,
            SymmetricOrdering::Amd,
            Default::default(),
        )
        .map_err(|e| Error::Singular(format!("symbolic factorisation failed: {e:?}")))?;
        let par = faer::get_global_parallelism();
        let mut values = Vec::new();
        values
            .try_reserve_exact(symbolic.len_val())
            .map_err(|_| out_of_memory(symbolic.len_val()))?;
        values.resize(symbolic.len_val(), 0.0);
        {
            let req = symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default());
            let mut buf = MemBuffer::try_new(req).map_err(|_| out_of_memory(0))?;
            symbolic
                .factorize_numeric_llt::<f64>(
                    &mut values,
                    mat,
                    Side::Lower,
                    Default::default(),
                    par,
                    MemStack::new(&mut buf),
                    Default::default(),
                )
                .map_err(|e| {
                    Error::Singular(format!(
                        "the {n} x {n} system is not positive definite ({e}); \
                         some vertices are not held by any constraint"
                    ))
                })?;
        }
        let req = symbolic.solve_in_place_scratch::<f64>(RHS_COLS, Par::Seq);
        let scratch = MemBuffer::try_new(req).map_err(|_| out_of_memory(0))?;
        Ok(Cholesky {
            symbolic,
            values,
            scratch,
            work: faer::Mat::zeros(n, 3),
            rows: vec![[0.0; 3]; n],
        })
    }

    /// Dimension.
    pub fn n(&self) -> usize {
        self.symbolic.nrows()
    }

    /// Non-zeros of the factor L.
    pub fn factor_nnz(&self) -> usize {
        self.values.len()
    }

    /// Solve A X = B in place for up to three columns of `rhs` (n x k, k ≤ 3).
    /// Sequential: with 3 right-hand sides faer's parallel triangular solves were
    /// 8-15x slower here (50k unknowns: 60-120 ms against 8 ms).
    pub fn solve_in_place(&mut self, rhs: MatMut<'_, f64>) {
        debug_assert!(rhs.ncols() <= RHS_COLS);
        let llt = LltRef::new(&self.symbolic, &self.values);
        llt.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut self.scratch));
    }
}

impl Cholesky {
    /// Solve A X = B in place for three right-hand sides stored per row
    /// (`x[i]` is row i of B, then of X).
    ///
    /// For a sparse supernodal factor (see `OWN_SWEEPS_BELOW`) the two
    /// triangular sweeps are plain loops over each supernode's column-major
    /// block, the three columns at once: with a few columns per supernode, faer's
    /// general dense kernels cost more than the arithmetic (ARAP at 50k vertices:
    /// 25% faster). Denser factors and simplicial ones go through faer.
    pub fn solve3(&mut self, x: &mut [[f64; 3]]) {
        let n = self.n();
        assert_eq!(x.len(), n, "right-hand side length");
        let sym = match self.symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(sym) if self.values.len() < OWN_SWEEPS_BELOW * n => sym,
            _ => {
                let mut b = std::mem::replace(&mut self.work, faer::Mat::new());
                if b.nrows() != n {
                    b = faer::Mat::zeros(n, 3);
                }
                for (i, r) in x.iter().enumerate() {
                    b[(i, 0)] = r[0];
                    b[(i, 1)] = r[1];
                    b[(i, 2)] = r[2];
                }
                self.solve_in_place(b.as_mut());
                for (i, r) in x.iter_mut().enumerate() {
                    *r = [b[(i, 0)], b[(i, 1)], b[(i, 2)]];
                }
                self.work = b;
                return;
            }
        };
        let y = &mut self.rows;
        let fwd: Option<&[usize]> = self.symbolic.perm().map(|p| p.arrays().0);
        match fwd {
            Some(f) => {
                for (i, &o) in f.iter().enumerate() {
                    y[i] = x[o];
                }
            }
            None => y.copy_from_slice(x),
        }
        let vals = &self.values;
        let cp = sym.col_ptr_for_val();
        let ns = sym.n_supernodes();
        let ends = sym.supernode_end();
        // Forward: L y = b.
        for s in 0..ns {
            let node = sym.supernode(s);
            let start = node.start();
            let pattern = node.pattern();
            let nc = ends[s] - start;
            let nr = nc + pattern.len();
            let block = &vals[cp[s]..cp[s + 1]];
            for j in 0..nc {
                let col = &block[j * nr..(j + 1) * nr];
                let d = col[j];
                let t = y[start + j];
                let yj = [t[0] / d, t[1] / d, t[2] / d];
                y[start + j] = yj;
                for i in j + 1..nc {
                    let l = col[i];
                    let t = &mut y[start + i];
                    t[0] -= l * yj[0];
                    t[1] -= l * yj[1];
                    t[2] -= l * yj[2];
                }
                for (k, &r) in pattern.iter().enumerate() {
                    let l = col[nc + k];
                    let t = &mut y[r];
                    t[0] -= l * yj[0];
                    t[1] -= l * yj[1];
                    t[2] -= l * yj[2];
                }
            }
        }
        // Backward: Lᵀ x = y.
        for s in (0..ns).rev() {
            let node = sym.supernode(s);
            let start = node.start();
            let pattern = node.pattern();
            let nc = ends[s] - start;
            let nr = nc + pattern.len();
            let block = &vals[cp[s]..cp[s + 1]];
            for j in (0..nc).rev() {
                let col = &block[j * nr..(j + 1) * nr];
                let mut acc = y[start + j];
                for i in j + 1..nc {
                    let l = col[i];
                    let t = y[start + i];
                    acc[0] -= l * t[0];
                    acc[1] -= l * t[1];
                    acc[2] -= l * t[2];
                }
                for (k, &r) in pattern.iter().enumerate() {
                    let l = col[nc + k];
                    let t = y[r];
                    acc[0] -= l * t[0];
                    acc[1] -= l * t[1];
                    acc[2] -= l * t[2];
                }
                let d = col[j];
                y[start + j] = [acc[0] / d, acc[1] / d, acc[2] / d];
            }
        }
        match fwd {
            Some(f) => {
                for (i, &o) in f.iter().enumerate() {
                    x[o] = y[i];
                }
            }
            None => x.copy_from_slice(y),
        }
    }
}

fn out_of_memory(entries: usize) -> Error {
    Error::Singular(format!(
        "out of memory allocating the Cholesky factor ({entries} non-zeros)"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 1-D Laplacian tridiag(-1, 2, -1): SPD; its solve against a known x.
    #[test]
    fn tridiagonal_solve_matches_known_solution() {
        let n = 50;
        let mut col_ptr = vec![0];
        let mut row = vec![];
        let mut val = vec![];
        for j in 0..n {
            row.push(j);
            val.push(2.0);
            if j + 1 < n {
                row.push(j + 1);
                val.push(-1.0);
            }
            col_ptr.push(row.len());
        }
        let a = LowerCsc {
            n,
            col_ptr,
            row,
            val,
        };
        let mut c = Cholesky::factor(&a).unwrap();
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b = faer::Mat::<f64>::zeros(n, 1);
        for i in 0..n {
            let mut s = 2.0 * x[i];
            if i > 0 {
                s -= x[i - 1];
            }
            if i + 1 < n {
                s -= x[i + 1];
            }
            b[(i, 0)] = s;
        }
        c.solve_in_place(b.as_mut());
        for i in 0..n {
            assert!((b[(i, 0)] - x[i]).abs() < 1e-12);
        }
    }

    /// The 9-point Laplacian of a 150 x 150 grid plus a diagonal shift (a
    /// supernodal factor): solve3 reproduces a known solution and agrees with
    /// faer's own solve.
    #[test]
    fn solve3_reproduces_a_known_solution() {
        let m = 150usize;
        let n = m * m;
        let nbrs = |k: usize| {
            let (i, j) = (k % m, k / m);
            let mut v = Vec::new();
            for (di, dj) in [
                (-1i64, -1i64),
                (-1, 0),
                (-1, 1),
                (0, -1),
                (0, 1),
                (1, -1),
                (1, 0),
                (1, 1),
            ] {
                let (a, b) = (i as i64 + di, j as i64 + dj);
                if a >= 0 && b >= 0 && (a as usize) < m && (b as usize) < m {
                    v.push(b as usize * m + a as usize);
                }
            }
            v
        };
        let a = LowerCsc::from_columns(n, |k, push| {
            push(k, 8.01);
            for j in nbrs(k) {
                if j > k {
                    push(j, -1.0);
                }
            }
        });
        let mut c = Cholesky::factor(&a).unwrap();
        let want: Vec<[f64; 3]> = (0..n)
            .map(|i| [(i as f64).sin(), (i as f64 * 0.3).cos(), 1.0])
            .collect();
        let mut x: Vec<[f64; 3]> = (0..n)
            .map(|k| {
                let mut r = want[k].map(|c| 8.01 * c);
                for j in nbrs(k) {
                    for c in 0..3 {
                        r[c] -= want[j][c];
                    }
                }
                r
            })
            .collect();
        assert!(matches!(
            c.symbolic.raw(),
            SymbolicCholeskyRaw::Supernodal(_)
        ));
        let mut b = faer::Mat::<f64>::from_fn(n, 3, |i, j| x[i][j]);
        c.solve_in_place(b.as_mut());
        c.solve3(&mut x);
        for i in 0..n {
            for j in 0..3 {
                assert!((x[i][j] - want[i][j]).abs() < 1e-12, "{i} {j}");
                assert!((x[i][j] - b[(i, j)]).abs() < 1e-13, "{i} {j}");
            }
        }
    }

    #[test]
    fn indefinite_matrix_is_an_error_not_nans() {
        // [[1, 2], [2, 1]] has eigenvalues 3 and -1.
        let a = LowerCsc {
            n: 2,
            col_ptr: vec![0, 2, 3],
            row: vec![0, 1, 1],
            val: vec![1.0, 2.0, 1.0],
        };
        let e = Cholesky::factor(&a).unwrap_err();
        assert!(matches!(e, Error::Singular(_)), "{e}");
    }
}
