//! As-rigid-as-possible refinement (Sorkine and Alexa 2007), as CGAL's
//! `Surface_mesh_deformation` with `ORIGINAL_ARAP`.
//!
//! Energy, over every vertex i whose one-ring touches an unknown:
//! E_arap = Σ_i Σ_{j∈N(i)} w_ij |(v'_i - v'_j) - R_i (v_i - v_j)|² + w² Σ_{h soft} |v'_h - c_h|²
//! (w_ij the symmetric edge weights, R_i a rotation per vertex). Alternating
//! minimisation, each step exact so the energy never increases:
//! - **global**: with the R_i fixed, Σ_j w_ij (v'_i - v'_j) + (w²/2)\[soft\] v'_i =
//!   Σ_j (w_ij / 2)(R_i + R_j)(v_i - v_j) + (w²/2)\[soft\] c_i for each unknown i, one
//!   SPD matrix for every iteration and pose (factorised once);
//! - **local**: R_i maximises tr(R_i S_i) for the cell covariance
//!   S_i = Σ_j w_ij (v_i - v_j)(v'_i - v'_j)ᵀ: R_i = V Uᵀ from the SVD S_i = U Σ Vᵀ,
//!   with the column of U of the smallest singular value negated when det < 0
//!   (reflection-safe). Parallel over vertices.
//!
//! Iterations start from the original positions with R_i = I, so the first global
//! step is the weighted-Laplacian (membrane) solution, as in CGAL.

use super::cholesky::LowerCsc;
use super::handles::{Role, Roles, KNOWN};
use super::weights::{sub, Adjacency};
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

/// The ARAP global-step matrix K_UU (+ w²/2 on soft handles), lower triangle.
pub(crate) fn matrix(adj: &Adjacency, roles: &Roles, soft: f64) -> LowerCsc {
    let uo = &roles.unknown_of;
    LowerCsc::from_columns(roles.len(), |k, push| {
        let vk = roles.unknowns[k] as usize;
        let mut d = adj.row_sum(vk);
        if soft > 0.0 && roles.role[vk] == Role::Moved {
            d += 0.5 * soft;
        }
        push(k, d);
        for e in adj.row(vk) {
            let m = uo[adj.nbr[e] as usize];
            if m != KNOWN && m as usize > k {
                push(m as usize, -adj.w[e]);
            }
        }
    })
}

/// Vertices whose rotation matters (unknowns and their neighbours), as a mask.
pub(crate) fn rotation_set(adj: &Adjacency, roles: &Roles) -> Vec<bool> {
    let mut mark = vec![false; adj.len()];
    for &v in &roles.unknowns {
        mark[v as usize] = true;
        for e in adj.row(v as usize) {
            mark[adj.nbr[e] as usize] = true;
        }
    }
    mark
}

/// The global step's right-hand side for the displacement d = x_U - p_U from the
/// rest pose, for the current rotations (unknowns x 3):
/// Σ_j w_ij ((R_i + R_j)/2 - I)(p_i - p_j) + Σ_{j known} w_ij (x_j - p_j)
/// (+ (soft/2)(c_i - p_i) on a soft handle). With R = I and the handles at rest
/// it is exactly zero. `x` holds the known vertices' positions; `soft_target(v)`
/// the target c of a soft handle.
#[allow(clippy::too_many_arguments)]
pub(crate) fn rhs(
    adj: &Adjacency,
    roles: &Roles,
    p: &[[f64; 3]],
    x: &[[f64; 3]],
    rot: &[Matrix3<f64>],
    soft: f64,
    soft_target: &(dyn Fn(usize) -> [f64; 3] + Sync),
    b: &mut [[f64; 3]],
) {
    let uo = &roles.unknown_of;
    roles
        .unknowns
        .par_iter()
        .zip(b.par_iter_mut())
        .for_each(|(&vi, out)| {
            let i = vi as usize;
            let ri = &rot[i];
            let mut s = Vector3::zeros();
            for e in adj.row(i) {
                let j = adj.nbr[e] as usize;
                let w = adj.w[e];
                let pij = Vector3::from(sub(p[i], p[j]));
                s += ((ri + rot[j]) * pij * 0.5 - pij) * w;
                if uo[j] == KNOWN {
                    s += Vector3::from(sub(x[j], p[j])) * w;
                }
            }
            if soft > 0.0 && roles.role[i] == Role::Moved {
                s += Vector3::from(sub(soft_target(i), p[i])) * (0.5 * soft);
            }
            *out = [s[0], s[1], s[2]];
        });
}

/// Vertices per block of the local step: blocks run in parallel and their
/// energies are added in block order, so the energy is the same on every run and
/// thread count.
const BLOCK: usize = 2048;

/// The local step: the best rotation of every vertex in `set` for positions
/// `q`, written to `rot`, and the ARAP energy (without the soft term) with the
/// new rotations. `basis` holds each vertex's right singular vectors from the
/// previous iteration (identity at the start): the eigen-solver starts from
/// them, so a slowly turning cell needs one or two Jacobi sweeps, not four or five.
pub(crate) fn fit_rotations(
    adj: &Adjacency,
    p: &[[f64; 3]],
    q: &[[f64; 3]],
    set: &[bool],
    rot: &mut [Matrix3<f64>],
    basis: &mut [Matrix3<f64>],
) -> f64 {
    let blocks: Vec<f64> = rot
        .par_chunks_mut(BLOCK)
        .zip(basis.par_chunks_mut(BLOCK))
        .enumerate()
        .map(|(c, (rs, bs))| {
            let mut energy = 0.0;
            for (k, (r, b)) in rs.iter_mut().zip(bs.iter_mut()).enumerate() {
                let i = c * BLOCK + k;
                if !set[i] {
                    continue;
                }
                let mut cov = Matrix3::zeros();
                for e in adj.row(i) {
                    let j = adj.nbr[e] as usize;
                    let pij = Vector3::from(sub(p[i], p[j])) * adj.w[e];
                    let qij = Vector3::from(sub(q[i], q[j]));
                    cov += pij * qij.transpose();
                }
                let (ri, vi) = closest_rotation_from(&cov, b);
                for e in adj.row(i) {
                    let j = adj.nbr[e] as usize;
                    let pij = Vector3::from(sub(p[i], p[j]));
                    let qij = Vector3::from(sub(q[i], q[j]));
                    energy += adj.w[e] * (qij - ri * pij).norm_squared();
                }
                *r = ri;
                *b = vi;
            }
            energy
        })
        .collect();
    blocks.iter().sum()
}

/// The rotation R maximising tr(R S) (so R p ≈ q for S = Σ p qᵀ), reflection-safe:
/// R = V Uᵀ from a signed SVD S = U Σ Vᵀ with U, V rotations (the sign of det S
/// carried by the smallest singular value), which is the same R as the classical
/// V diag(1, 1, det(V Uᵀ)) Uᵀ. V comes from a cyclic Jacobi eigen-decomposition
/// of SᵀS, U from S V by Gram–Schmidt, so rank-2 covariances (flat one-rings) and
/// equal singular values are handled. The identity for a zero or non-finite S.
pub fn closest_rotation(s: &Matrix3<f64>) -> Matrix3<f64> {
    closest_rotation_from(s, &Matrix3::identity()).0
}

/// [`closest_rotation`] with the eigen-solver started from the rotation
/// `guess` (a previous V); returns (R, V).
pub fn closest_rotation_from(
    s: &Matrix3<f64>,
    guess: &Matrix3<f64>,
) -> (Matrix3<f64>, Matrix3<f64>) {
    let id = Matrix3::identity();
    if !s.iter().all(|x| x.is_finite()) {
        return (id, id);
    }
    let scale = s.amax();
    if scale == 0.0 {
        return (id, id);
    }
    let a = s / scale;
    // Eigenvectors of (a g)ᵀ(a g) = gᵀ aᵀa g, near-diagonal for a good guess g.
    let ag = a * guess;
    let (v0, _) = sym_eigen_desc(&(ag.transpose() * ag));
    let v = guess * v0;
    let av = ag * v0;
    // U's columns: normalised S v1, S v2 made orthogonal to it, then u1 x u2.
    let av1 = av.column(0).into_owned();
    let n1 = av1.norm();
    if n1.is_nan() || n1 <= 0.0 {
        return (id, id);
    }
    let u1 = av1 / n1;
    let av2 = av.column(1).into_owned();
    let mut u2 = av2 - u1 * u1.dot(&av2);
    let n2 = u2.norm();
    if n2 > 1e-12 * n1 {
        u2 /= n2;
    } else {
        // Rank 1: any unit vector orthogonal to u1.
        let e = if u1[0].abs() < 0.6 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        u2 = (e - u1 * u1.dot(&e)).normalize();
    }
    let u3 = u1.cross(&u2);
    let u = Matrix3::from_columns(&[u1, u2, u3]);
    (v * u.transpose(), v)
}

/// Eigen-decomposition of a symmetric 3x3 matrix by cyclic Jacobi rotations:
/// (V, λ) with λ descending and V a rotation (det +1), columns the eigenvectors.
fn sym_eigen_desc(b: &Matrix3<f64>) -> (Matrix3<f64>, Vector3<f64>) {
    let mut a = [[0.0f64; 3]; 3];
    for (i, row) in a.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = b[(i, j)];
        }
    }
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let diag2 = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
    for _sweep in 0..8 {
        let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        if off <= 1e-30 * diag2 {
            break;
        }
        // An element already negligible needs no rotation (the common case
        // when warm-started).
        let tiny = 1e-32 * diag2;
        jacobi_rotate(&mut a, &mut v, 0, 1, 2, tiny);
        jacobi_rotate(&mut a, &mut v, 0, 2, 1, tiny);
        jacobi_rotate(&mut a, &mut v, 1, 2, 0, tiny);
    }
    let d = [a[0][0], a[1][1], a[2][2]];
    let mut idx = [0usize, 1, 2];
    idx.sort_unstable_by(|&i, &j| d[j].total_cmp(&d[i]));
    let col = |k: usize| Vector3::new(v[0][k], v[1][k], v[2][k]);
    let mut vs = Matrix3::from_columns(&[col(idx[0]), col(idx[1]), col(idx[2])]);
    if vs.determinant() < 0.0 {
        vs.column_mut(2).neg_mut();
    }
    (vs, Vector3::new(d[idx[0]], d[idx[1]], d[idx[2]]))
}

/// One Jacobi rotation zeroing a[p][q] of the symmetric `a` (r the third index),
/// accumulated into `v`.
#[inline(always)]
fn jacobi_rotate(
    a: &mut [[f64; 3]; 3],
    v: &mut [[f64; 3]; 3],
    p: usize,
    q: usize,
    r: usize,
    tiny: f64,
) {
    let apq = a[p][q];
    if apq * apq <= tiny {
        return;
    }
    let theta = (a[q][q] - a[p][p]) / (2.0 * apq);
    let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
    let c = 1.0 / (t * t + 1.0).sqrt();
    let s = t * c;
    a[p][p] -= t * apq;
    a[q][q] += t * apq;
    a[p][q] = 0.0;
    a[q][p] = 0.0;
    let arp = a[r][p];
    let arq = a[r][q];
    a[r][p] = c * arp - s * arq;
    a[p][r] = a[r][p];
    a[r][q] = s * arp + c * arq;
    a[q][r] = a[r][q];
    for row in v.iter_mut() {
        let vp = row[p];
        let vq = row[q];
        row[p] = c * vp - s * vq;
        row[q] = s * vp + c * vq;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    /// The classical answer from nalgebra's SVD: V diag(1, 1, det(V Uᵀ)) Uᵀ.
    fn reference(s: &Matrix3<f64>) -> Matrix3<f64> {
        let svd = s.svd(true, true);
        let (u, v_t) = (svd.u.unwrap(), svd.v_t.unwrap());
        let v = v_t.transpose();
        let d = (v * u.transpose()).determinant().signum();
        // nalgebra sorts singular values in decreasing order: the last is smallest.
        v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose()
    }

    #[test]
    fn closest_rotation_matches_the_svd_reference_on_random_and_degenerate_cells() {
        // A small deterministic generator (no dev-dependency needed).
        let mut state = 0x2545F4914F6CDD1Du64;
        let mut rnd = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut worst = 0.0f64;
        for case in 0..3000 {
            let mut s = Matrix3::from_fn(|_, _| rnd());
            match case % 4 {
                // Rank 2 (a flat one-ring): zero the third row's direction.
                1 => {
                    let n = Vector3::new(rnd(), rnd(), rnd()).normalize();
                    s -= n * (n.transpose() * s);
                }
                // A mirror: negate one row.
                2 => s.row_mut(0).neg_mut(),
                // Near-isotropic: close to a scaled rotation.
                3 => {
                    let r = *nalgebra::Rotation3::from_euler_angles(rnd(), rnd(), rnd()).matrix();
                    s = r * 5.0 + s * 1e-6;
                }
                _ => {}
            }
            let r = closest_rotation(&s);
            assert!(
                (r.determinant() - 1.0).abs() < 1e-10,
                "case {case}: det {}",
                r.determinant()
            );
            assert!((r * r.transpose() - Matrix3::identity()).norm() < 1e-10);
            // Compare the objective tr(R S): equal optima even where R is not unique.
            let best = (reference(&s) * s).trace();
            let got = (r * s).trace();
            worst = worst.max((best - got) / best.abs().max(1.0));
        }
        assert!(worst < 1e-10, "worst relative objective gap {worst}");
    }

    #[test]
    fn closest_rotation_recovers_a_rotation_and_refuses_reflections() {
        let r0 = *Rotation3::from_euler_angles(0.3, -1.1, 2.0).matrix();
        // Points and their rotated images: S = Σ p (R p)ᵀ.
        let pts = [
            Vector3::new(1.0, 0.2, -0.3),
            Vector3::new(-0.4, 1.0, 0.1),
            Vector3::new(0.3, -0.2, 1.0),
            Vector3::new(0.5, 0.5, 0.5),
        ];
        let mut s = Matrix3::zeros();
        for p in &pts {
            s += p * (r0 * p).transpose();
        }
        let r = closest_rotation(&s);
        assert!((r - r0).norm() < 1e-12);
        // A mirror image: the answer must still be a rotation (det +1).
        let m = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
        let mut s = Matrix3::zeros();
        for p in &pts {
            s += p * (m * p).transpose();
        }
        let r = closest_rotation(&s);
        assert!((r.determinant() - 1.0).abs() < 1e-12);
        assert!((r * r.transpose() - Matrix3::identity()).norm() < 1e-12);
    }
}
