//! Minimum-volume enclosing ellipsoids (MVEE, paper Eq 5-11).
//!
//! # What is computed
//! For points `p_1..p_n` in R^3, [`mvee`] finds an ellipsoid
//! `E = {x : (x - c)^T A (x - c) <= 1}` (Eq 5; `A` symmetric positive definite,
//! `c` = the paper's `P_s`) that contains every point (Eq 6) and whose volume is
//! within a certified factor `1 + tolerance` of the smallest such ellipsoid
//! (the paper minimises `log det A^-1`, which is the same problem).
//!
//! # The tolerance, exactly
//! The solver keeps weights `u` on the points (`u_i >= 0`, `sum u_i = 1`), with
//! centre `c(u) = sum u_i p_i` and scatter `M(u) = sum u_i (p_i - c)(p_i - c)^T`.
//! Its ellipsoid has `A_0 = M^-1 / 3`; let `L = max_i (p_i - c)^T A_0 (p_i - c)`
//! (reported as [`MveeReport::max_level`]). The returned ellipsoid is
//! `A = A_0 / L`: it touches the farthest point and contains all of them.
//! For *any* enclosing ellipsoid `H`, `sum u_i (p_i-c)^T H (p_i-c) <= 1` gives
//! `tr(H M) <= 1`, and the AM-GM inequality on the eigenvalues of `H M` gives
//! `vol(H) >= vol(ball) * det(3 M)^(1/2)`; the returned ellipsoid has volume
//! `vol(ball) * det(3 M)^(1/2) * L^(3/2)`. Hence
//!
//! ```text
//! vol(E) <= L^(3/2) * vol(MVEE),   achieved_tolerance = L^(3/2) - 1,
//! ```
//!
//! and the solver stops when `L^(3/2) <= 1 + tolerance`. So `tolerance` means
//! exactly what CGAL's `eps` means for `Approximate_min_ellipsoid_d`
//! (`vol(E) <= (1 + eps) vol(MVEE)`, `achieved_epsilon()`): results at equal
//! tolerance are comparable one to one. In the lifted notation of Khachiyan and
//! Todd–Yildirim (`omega_i = q_i^T X(u)^-1 q_i`, `q_i = (p_i, 1)`, `d = 3`) the
//! stopping rule reads `max omega_i <= 1 + 3 (1 + tolerance)^(2/3)`, which is
//! their `(1 + eps')`-approximate optimality `max omega_i <= (1 + eps') (d + 1)`
//! with `eps' = 3/4 ((1 + tolerance)^(2/3) - 1)`, about `tolerance / 2`.
//!
//! # Method
//! 1. Validation: at least 4 finite points, not coplanar or collinear (the
//!    extent along the thinnest principal direction of the points must be at
//!    least `1e-10` of the widest).
//! 2. Conditioning: the points are mapped by an affine map to the box
//!    `[-1, 1]^3` of their principal axes (the MVEE is affine-equivariant, so
//!    the answer is mapped back exactly). The certificate is evaluated in these
//!    coordinates. A result that double precision cannot represent faithfully
//!    is refused with [`Error::Singular`] rather than returned: a certificate
//!    below 1, or an ellipsoid so thin and oblique that a point's level
//!    `(p-c)^T A (p-c)` carries a rounding error above 1e-6 (axis ratios beyond
//!    about 1e4 off the coordinate axes; found by fuzzing near-coplanar points).
//! 3. Hull prefilter ([`MveeSettings::hull_prefilter`]): the points extreme
//!    along 26 directions span a polytope inside the hull; points inside it
//!    cannot touch the MVEE and are dropped (Akl–Toussaint). When most points
//!    go, a finer polytope (200 directions) and then the exact convex hull
//!    (parry3d) keep only hull vertices. When most points survive the first
//!    polytope (points on a surface), the rest is skipped: the active set
//!    below is what makes that case fast.
//! 4. Active set (core set): Kumar–Yildirim's initial weights (extremes along
//!    three mutually orthogonal spans) on a small working set that also holds
//!    the 26 directional extremes. Each round solves the MVEE of the working
//!    set by Khachiyan's algorithm with Todd–Yildirim away and drop steps
//!    (Frank–Wolfe on `log det X(u)`, exact line search, rank-one updates of
//!    `X^-1`), then checks every candidate in parallel (rayon) and adds the worst
//!    violators. A final pass over all input points guards the prefilter; the
//!    certificate above is always evaluated over every input point.
//!
//! # Axes and angles (Eq 7-11)
//! `A = R diag(a^-2, b^-2, c^-2) R^T` with semi-axes `a >= b >= c`
//! ([`Ellipsoid::semi_axes`]) and `R` a rotation whose columns are the unit axis
//! directions ([`Ellipsoid::rotation`]): a point of the ellipsoid is
//! `x = c + R (a s_x, b s_y, c s_z)` for a unit vector `s`, which is Eq 7 in the
//! ellipsoid's own frame. `R = Rz(θz) Ry(θy) Rx(θx)` (Eq 8-11, column-vector
//! convention) gives [`Ellipsoid::angles`].
//!
//! # Several ellipsoids
//! [`cover`] splits a point set (or a triangle mesh, keeping each triangle's
//! three vertices together, as the paper asks) until each part's envelope error
//! `vol(E) / vol(hull of its points) - 1` is at most a bound.
//!
//! # Files
//! The solver (validation, conditioning, prefilter, active set, certificate)
//! is `solver.rs`, Khachiyan's iteration `khachiyan.rs`, the cover
//! `covering.rs`; hulls come from `mesh::hull`, point files are read by
//! [`crate::grasp::points`].

mod covering;
mod khachiyan;
mod solver;

pub use covering::{cover, cover_parts, CoverPart, CoverSettings};
pub use solver::{mvee, MveeReport, MveeSettings};

use crate::error::Error;
use crate::mesh::Mesh;
use crate::Result;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::Serialize;
use std::f64::consts::PI;

type V3 = Vector3<f64>;

/// An ellipsoid `{x : (x - center)^T matrix (x - center) <= 1}` (Eq 5).
/// `matrix` is symmetric positive definite, row-major, in inverse length units
/// squared (mm^-2 for millimetre input).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Ellipsoid {
    /// Centre `P_s` (input units).
    pub center: [f64; 3],
    /// The matrix `A` of Eq 5, row-major.
    pub matrix: [[f64; 3]; 3],
}

pub(super) fn m3(a: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| a[i][j])
}

pub(super) fn arr3(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [
        [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
        [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
        [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
    ]
}

/// `Rz(θz) Ry(θy) Rx(θx)` of Eq 8-11 (the 3 x 3 part), for `angles = [θx, θy, θz]`
/// in radians; row-major.
#[must_use]
pub fn rotation_from_angles(angles: [f64; 3]) -> [[f64; 3]; 3] {
    let [x, y, z] = angles;
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, x.cos(), -x.sin(), 0.0, x.sin(), x.cos());
    let ry = Matrix3::new(y.cos(), 0.0, y.sin(), 0.0, 1.0, 0.0, -y.sin(), 0.0, y.cos());
    let rz = Matrix3::new(z.cos(), -z.sin(), 0.0, z.sin(), z.cos(), 0.0, 0.0, 0.0, 1.0);
    arr3(&(rz * ry * rx))
}

/// `[θx, θy, θz]` with `R = Rz Ry Rx`, `θy` in `[-π/2, π/2]`, `θx, θz` in
/// `(-π, π]`; at gimbal lock (`|θy| = π/2`) `θx = 0`.
fn angles_of(r: &Matrix3<f64>) -> [f64; 3] {
    let s = (-r[(2, 0)]).clamp(-1.0, 1.0);
    let ty = s.asin();
    if s.abs() > 1.0 - 1e-12 {
        [0.0, ty, (-r[(0, 1)]).atan2(r[(1, 1)])]
    } else {
        [r[(2, 1)].atan2(r[(2, 2)]), ty, r[(1, 0)].atan2(r[(0, 0)])]
    }
}

impl Ellipsoid {
    /// The ellipsoid with centre `center`, semi-axis lengths `semi_axes` (any
    /// order, input units) along the columns of `rotation` (row-major; must be
    /// orthonormal to 1e-9; `det = -1` is accepted, it describes the same
    /// ellipsoid): `A = R diag(semi_axes)^-2 R^T`.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for a non-finite value, a semi-axis `<= 0`, or
    /// a `rotation` that is not orthonormal (naming the entry or the defect).
    pub fn from_axes(
        center: [f64; 3],
        semi_axes: [f64; 3],
        rotation: [[f64; 3]; 3],
    ) -> Result<Ellipsoid> {
        for (i, v) in center.iter().enumerate() {
            if !v.is_finite() {
                return Err(Error::InvalidArgument(format!(
                    "center[{i}] = {v} is not finite"
                )));
            }
        }
        for (i, v) in semi_axes.iter().enumerate() {
            if !(v.is_finite() && *v > 0.0) {
                return Err(Error::InvalidArgument(format!(
                    "semi_axes[{i}] = {v} is not a positive finite length"
                )));
            }
        }
        for (i, row) in rotation.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                if !v.is_finite() {
                    return Err(Error::InvalidArgument(format!(
                        "rotation[{i}][{j}] = {v} is not finite"
                    )));
                }
            }
        }
        let r = m3(&rotation);
        let defect = (r.transpose() * r - Matrix3::identity()).abs().max();
        if defect > 1e-9 {
            return Err(Error::InvalidArgument(format!(
                "rotation is not orthonormal: |R^T R - I| = {defect:.3e} > 1e-9"
            )));
        }
        let d = Matrix3::from_diagonal(&V3::new(
            semi_axes[0].powi(-2),
            semi_axes[1].powi(-2),
            semi_axes[2].powi(-2),
        ));
        let a = r * d * r.transpose();
        let a = (a + a.transpose()) * 0.5;
        Ok(Ellipsoid {
            center,
            matrix: arr3(&a),
        })
    }

    /// Eigen-decomposition: semi-axes descending and their unit directions,
    /// made canonical (see [`Ellipsoid::rotation`]).
    fn frame(&self) -> ([f64; 3], Matrix3<f64>) {
        let a = m3(&self.matrix);
        let e = SymmetricEigen::new((a + a.transpose()) * 0.5);
        // Ascending eigenvalue = descending semi-axis.
        let mut idx = [0usize, 1, 2];
        idx.sort_by(|&i, &j| e.eigenvalues[i].total_cmp(&e.eigenvalues[j]));
        let axes = idx.map(|i| 1.0 / e.eigenvalues[i].sqrt());
        let mut r = Matrix3::from_columns(&idx.map(|i| e.eigenvectors.column(i).into_owned()));
        if r.determinant() < 0.0 {
            r.set_column(2, &(-r.column(2)));
        }
        // Four rotations (column sign pairs) describe the same ellipsoid: take
        // the one with |θx| <= π/2 and |θz| <= π/2 (unique off the boundary).
        let flips = [
            V3::new(1.0, 1.0, 1.0),
            V3::new(1.0, -1.0, -1.0),
            V3::new(-1.0, 1.0, -1.0),
            V3::new(-1.0, -1.0, 1.0),
        ];
        let best = flips
            .iter()
            .map(|f| r * Matrix3::from_diagonal(f))
            .min_by(|p, q| {
                let key = |m: &Matrix3<f64>| {
                    let t = angles_of(m);
                    t[0].abs().max(t[2].abs())
                };
                key(p).total_cmp(&key(q))
            })
            .unwrap_or(r);
        (axes, best)
    }

    /// Semi-axis lengths `[a, b, c]`, descending (input units): `1/sqrt` of the
    /// eigenvalues of `A` (the paper's `x_r, y_r, z_r` of Eq 7 in the
    /// ellipsoid's own frame). NaN when `matrix` is not positive definite.
    #[must_use]
    pub fn semi_axes(&self) -> [f64; 3] {
        self.frame().0
    }

    /// The rotation `R` (row-major) whose columns are the unit directions of
    /// [`Ellipsoid::semi_axes`], in the same order; `det R = +1`. The sign of
    /// each axis is chosen so that [`Ellipsoid::angles`] has `|θx| <= π/2` and
    /// `|θz| <= π/2`. With two equal semi-axes the directions in their plane
    /// are arbitrary.
    #[must_use]
    pub fn rotation(&self) -> [[f64; 3]; 3] {
        arr3(&self.frame().1)
    }

    /// `[θx, θy, θz]` (radians) with [`Ellipsoid::rotation`] `= Rz(θz) Ry(θy)
    /// Rx(θx)` (Eq 8-11). Branch: `θy` in `[-π/2, π/2]`, `θx` and `θz` in
    /// `[-π/2, π/2]`; at gimbal lock (`|θy| = π/2`) `θx = 0`.
    #[must_use]
    pub fn angles(&self) -> [f64; 3] {
        angles_of(&self.frame().1)
    }

    /// Volume `4/3 π a b c = 4/3 π / sqrt(det A)` (input units cubed), from the
    /// semi-axes (the symmetric eigenvalues), which stay accurate for very
    /// elongated ellipsoids where the cofactor determinant of `A` loses its sign.
    #[must_use]
    pub fn volume(&self) -> f64 {
        let [a, b, c] = self.semi_axes();
        4.0 / 3.0 * PI * a * b * c
    }

    /// `(p - c)^T A (p - c)`: below 1 inside, 1 on the surface (dimensionless).
    #[must_use]
    pub fn level(&self, p: [f64; 3]) -> f64 {
        let d = [
            p[0] - self.center[0],
            p[1] - self.center[1],
            p[2] - self.center[2],
        ];
        let a = &self.matrix;
        let mut s = 0.0;
        for i in 0..3 {
            for j in 0..3 {
                s += d[i] * a[i][j] * d[j];
            }
        }
        s
    }

    /// `level(p) <= 1`.
    #[must_use]
    pub fn contains(&self, p: [f64; 3]) -> bool {
        self.level(p) <= 1.0
    }

    /// The surface as a closed, outward-oriented triangle mesh: an icosahedron
    /// midpoint-subdivided `subdivisions` times (clamped to 7; `20 * 4^s`
    /// faces), projected on the unit sphere and mapped by `c + R diag(a, b, c)`.
    /// Its vertices lie on the ellipsoid (level 1, to rounding).
    ///
    /// # Panics
    /// If `matrix` is not symmetric positive definite (an ellipsoid made by
    /// [`Ellipsoid::from_axes`], [`mvee`] or [`cover`] always is).
    #[must_use]
    pub fn to_mesh(&self, subdivisions: u32) -> Mesh {
        let (axes, r) = self.frame();
        let g = (1.0 + 5f64.sqrt()) / 2.0;
        let mut p: Vec<[f64; 3]> = vec![
            [-1.0, g, 0.0],
            [1.0, g, 0.0],
            [-1.0, -g, 0.0],
            [1.0, -g, 0.0],
            [0.0, -1.0, g],
            [0.0, 1.0, g],
            [0.0, -1.0, -g],
            [0.0, 1.0, -g],
            [g, 0.0, -1.0],
            [g, 0.0, 1.0],
            [-g, 0.0, -1.0],
            [-g, 0.0, 1.0],
        ];
        let f: Vec<[u32; 3]> = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        let unit = |q: &mut [f64; 3]| {
            let l = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
            q.iter_mut().for_each(|x| *x /= l);
        };
        p.iter_mut().for_each(unit);
        let mut m = Mesh::new(p, f).expect("icosahedron is valid");
        for _ in 0..subdivisions.min(7) {
            let (mut p, f) = crate::mesh::generate::subdivide(&m).into_parts();
            p.iter_mut().for_each(unit);
            m = Mesh::new(p, f).expect("subdivided icosahedron is valid");
        }
        let (p, f) = m.into_parts();
        let s = Matrix3::from_diagonal(&V3::new(axes[0], axes[1], axes[2]));
        let map = r * s;
        let c = V3::from(self.center);
        let q: Vec<[f64; 3]> = p
            .iter()
            .map(|u| {
                let x = c + map * V3::from(*u);
                [x.x, x.y, x.z]
            })
            .collect();
        Mesh::new(q, f).expect("ellipsoid of a positive definite matrix is finite")
    }
}
