//! Manifold model morphing (paper Eq 12-16): Laplacian editing and its
//! as-rigid-as-possible refinement, built to bend one mesh into many poses.
//!
//! A [`Morpher`] is built once per (mesh, handle set, settings): it builds the
//! Laplacian operator, eliminates the constrained vertices and factorises the
//! system (the expensive part). Each [`Morpher::solve`] then takes new positions
//! for the moved handles and costs one multi-right-hand-side solve (Laplacian),
//! or one solve plus one parallel rotation fit per ARAP iteration.
//!
//! ```
//! use morphwatt::mesh::generate;
//! use morphwatt::morph::{Handles, MorphSettings, Morpher};
//!
//! let mesh = generate::cuboid([10.0, 10.0, 40.0], [0.0, 0.0, 20.0]);
//! let mesh = generate::subdivide(&generate::subdivide(&mesh));
//! // Fix the bottom, move the top 5 mm along x.
//! let p = mesh.positions();
//! let fixed: Vec<u32> = (0..p.len() as u32).filter(|&i| p[i as usize][2] < 1e-9).collect();
//! let moved: Vec<u32> = (0..p.len() as u32).filter(|&i| p[i as usize][2] > 40.0 - 1e-9).collect();
//! let targets: Vec<[f64; 3]> = moved.iter().map(|&i| {
//!     let q = p[i as usize];
//!     [q[0] + 5.0, q[1], q[2]]
//! }).collect();
//! let handles = Handles { fixed, moved, roi: None };
//! let mut morpher = Morpher::new(&mesh, &handles, &MorphSettings::arap(10)).unwrap();
//! let out = morpher.solve(&targets).unwrap();
//! assert_eq!(out.positions.len(), mesh.vertex_count());
//! assert!(out.arap_energy.windows(2).all(|e| e[1] <= e[0] * (1.0 + 1e-9)));
//! ```
//!
//! Submodules: [`weights`] (the graph and Eq 14's weights), [`laplacian`]
//! (Eq 13, 15, 16), [`arap`] (Sorkine–Alexa), [`cholesky`] (the sparse
//! factorisation), [`handles`] (roles, ROI, the JSON handle file).

pub mod arap;
pub mod cholesky;
pub mod handles;
pub mod laplacian;
pub mod weights;

pub use handles::Handles;
pub use weights::WeightScheme;

use crate::error::{Error, Result};
use crate::mesh::Mesh;
use cholesky::Cholesky;
use handles::{Role, Roles, KNOWN};
use laplacian::LaplacianRows;
use nalgebra::Matrix3;
use std::time::Instant;
use weights::Adjacency;

/// Which deformation to compute.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Laplacian editing: minimise Eq 15 through the normal equations (Eq 16).
    Laplacian,
    /// As-rigid-as-possible (Sorkine and Alexa 2007).
    #[default]
    Arap,
}

impl Method {
    /// Parse `laplacian` or `arap`.
    pub fn parse(s: &str) -> Option<Method> {
        match s {
            "laplacian" => Some(Method::Laplacian),
            "arap" => Some(Method::Arap),
            _ => None,
        }
    }

    /// The name `parse` reads back.
    pub fn name(self) -> &'static str {
        match self {
            Method::Laplacian => "laplacian",
            Method::Arap => "arap",
        }
    }
}

/// How the moved handles are held.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Constraint {
    /// Exactly at their targets (eliminated from the system).
    Hard,
    /// In the least-squares sense of Eq 15, with weight w (dimensionless, > 0):
    /// the energy gains w² |v' - c|² per handle. Fixed and out-of-ROI vertices
    /// are always hard.
    Soft(f64),
}

/// Settings of a morph.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MorphSettings {
    /// Laplacian editing or ARAP.
    pub method: Method,
    /// Edge weights.
    pub weights: WeightScheme,
    /// Hard or soft moved handles.
    pub constraint: Constraint,
    /// ARAP: the most iterations (≥ 1). Ignored by the Laplacian method.
    pub iterations: u32,
    /// ARAP: stop when the relative energy change between two iterations is
    /// below this (0: always run `iterations`).
    pub tolerance: f64,
}

impl Default for MorphSettings {
    fn default() -> Self {
        MorphSettings::arap(10)
    }
}

impl MorphSettings {
    /// ARAP with cotangent weights, hard handles, `iterations` iterations.
    pub fn arap(iterations: u32) -> MorphSettings {
        MorphSettings {
            method: Method::Arap,
            weights: WeightScheme::Cotangent,
            constraint: Constraint::Hard,
            iterations,
            tolerance: 0.0,
        }
    }

    /// Laplacian editing with the given weights and hard handles.
    pub fn laplacian(weights: WeightScheme) -> MorphSettings {
        MorphSettings {
            method: Method::Laplacian,
            weights,
            constraint: Constraint::Hard,
            iterations: 1,
            tolerance: 0.0,
        }
    }

    /// Check the settings: a soft weight finite and > 0, at least one ARAP
    /// iteration, a tolerance finite and >= 0. The error is an
    /// [`Error::InvalidSetting`] naming the field (`constraint`,
    /// `iterations`, `tolerance`). [`Morpher::new`] calls it first.
    pub fn validate(&self) -> Result<()> {
        if let Constraint::Soft(w) = self.constraint {
            if !(w.is_finite() && w > 0.0) {
                return Err(Error::setting(
                    "constraint",
                    format!("soft handle weight must be finite and > 0, not {w}"),
                ));
            }
        }
        if self.method == Method::Arap && self.iterations == 0 {
            return Err(Error::setting(
                "iterations",
                "ARAP needs at least 1 iteration",
            ));
        }
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            return Err(Error::setting(
                "tolerance",
                format!("tolerance must be finite and >= 0, not {}", self.tolerance),
            ));
        }
        Ok(())
    }

    fn soft(&self) -> f64 {
        match self.constraint {
            Constraint::Hard => 0.0,
            Constraint::Soft(w) => w * w,
        }
    }
}

/// Sizes and times of building a morpher.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MorphSetup {
    /// Vertices solved for.
    pub unknowns: usize,
    /// Non-zeros of the system matrix (lower triangle).
    pub matrix_nnz: usize,
    /// Non-zeros of its Cholesky factor.
    pub factor_nnz: usize,
    /// Building the operator and the matrix (s).
    pub setup_s: f64,
    /// Symbolic and numeric factorisation (s).
    pub factorize_s: f64,
}

/// The result of one solve.
#[derive(Debug, Clone, PartialEq)]
pub struct MorphOutcome {
    /// Deformed positions of every vertex (mm).
    pub positions: Vec<[f64; 3]>,
    /// E(V') of Eq 15 over every vertex with the scheme's Laplacian row weights
    /// (mm²), plus w² |v' - c|² per soft handle.
    pub energy: f64,
    /// ARAP energy after each iteration (mm², empty for the Laplacian method).
    pub arap_energy: Vec<f64>,
    /// Iterations run (1 for the Laplacian method).
    pub iterations: u32,
    /// Largest |v' - v| (mm).
    pub max_displacement: f64,
    /// Time of this solve (s).
    pub solve_s: f64,
    /// Of which global steps: right-hand sides and triangular solves (s).
    pub global_s: f64,
    /// Of which ARAP local steps: rotation fits and energies (s).
    pub local_s: f64,
}

/// A factorised morph of one mesh with one handle set; solve it for any number
/// of handle positions. See the [module documentation](self).
#[derive(Debug)]
pub struct Morpher {
    settings: MorphSettings,
    /// Internal vertex i is the caller's vertex perm[i]; inv is the inverse.
    perm: Vec<u32>,
    inv: Vec<u32>,
    /// Rest positions, internal order.
    p: Vec<[f64; 3]>,
    adj: Adjacency,
    rows: LaplacianRows,
    roles: Roles,
    chol: Option<Cholesky>,
    rot_set: Vec<bool>,
    setup: MorphSetup,
}

impl Morpher {
    /// Build and factorise. Fails on an index out of range, a vertex both fixed
    /// and moved, a moved vertex twice or outside the ROI, an underdetermined
    /// system (a free part of the mesh touching no constraint), bad settings, or a
    /// factorisation that fails ([`Error::Singular`]).
    pub fn new(mesh: &Mesh, handles: &Handles, settings: &MorphSettings) -> Result<Morpher> {
        settings.validate()?;
        let t0 = Instant::now();
        let adj = Adjacency::new(mesh, settings.weights);
        let soft = settings.soft();
        // Checked in the caller's numbering (errors name the caller's indices),
        // then everything is renumbered in a cache-friendly order.
        let roles = Roles::new(handles, &adj, soft > 0.0)?;
        let (perm, inv) = weights::locality_order(mesh.positions());
        let adj = adj.permuted(&perm, &inv);
        let roles = roles.permuted(&perm, &inv);
        let p: Vec<[f64; 3]> = perm.iter().map(|&o| mesh.positions()[o as usize]).collect();
        let rows = LaplacianRows::new(&adj, settings.weights, &p);
        let (matrix, rot_set) = match settings.method {
            Method::Laplacian => (rows.normal_matrix(&adj, &roles, soft), Vec::new()),
            Method::Arap => (
                arap::matrix(&adj, &roles, soft),
                arap::rotation_set(&adj, &roles),
            ),
        };
        let t1 = Instant::now();
        let chol = if roles.len() > 0 {
            Some(Cholesky::factor(&matrix)?)
        } else {
            None
        };
        let t2 = Instant::now();
        let setup = MorphSetup {
            unknowns: roles.len(),
            matrix_nnz: matrix.nnz(),
            factor_nnz: chol.as_ref().map_or(0, |c| c.factor_nnz()),
            setup_s: (t1 - t0).as_secs_f64(),
            factorize_s: (t2 - t1).as_secs_f64(),
        };
        Ok(Morpher {
            settings: *settings,
            perm,
            inv,
            p,
            adj,
            rows,
            roles,
            chol,
            rot_set,
            setup,
        })
    }

    /// The settings it was built with.
    pub fn settings(&self) -> &MorphSettings {
        &self.settings
    }

    /// Sizes and build times.
    pub fn setup(&self) -> &MorphSetup {
        &self.setup
    }

    /// Number of mesh vertices.
    pub fn vertex_count(&self) -> usize {
        self.p.len()
    }

    /// Number of moved handles (the targets each solve needs).
    pub fn moved_count(&self) -> usize {
        self.roles.moved.len()
    }

    /// Solve for the moved handles' `targets` (mm, one per moved vertex, in the
    /// order given at build time).
    pub fn solve(&mut self, targets: &[[f64; 3]]) -> Result<MorphOutcome> {
        let mut positions = vec![[0.0; 3]; self.p.len()];
        let mut out = self.solve_into(targets, &mut positions)?;
        out.positions = positions;
        Ok(out)
    }

    /// As [`solve`](Self::solve), writing the positions into `out` (one per
    /// vertex); the returned outcome's `positions` is empty. On error `out` is
    /// unchanged.
    pub fn solve_into(
        &mut self,
        targets: &[[f64; 3]],
        out: &mut [[f64; 3]],
    ) -> Result<MorphOutcome> {
        self.solve_guided(targets, None, out)
    }

    /// As [`solve_into`](Self::solve_into), with ARAP started from `guess` (one
    /// position per vertex, caller order; the entries of the unknowns are read:
    /// free vertices, and moved handles when they are soft) instead of the rest
    /// pose: the first local step fits the rotations
    /// to the guess. A good guess (say, each free vertex carried by a blend of its
    /// neighbouring handles' motions) saves iterations on large rotations; the
    /// minimiser is the same. Laplacian editing ignores the guess.
    pub fn solve_from(
        &mut self,
        targets: &[[f64; 3]],
        guess: &[[f64; 3]],
        out: &mut [[f64; 3]],
    ) -> Result<MorphOutcome> {
        if guess.len() != self.p.len() {
            return Err(Error::InvalidArgument(format!(
                "guess has {} positions, the mesh has {} vertices",
                guess.len(),
                self.p.len()
            )));
        }
        if let Some(v) = guess.iter().position(|g| g.iter().any(|c| !c.is_finite())) {
            return Err(Error::NonFinite {
                vertex: v,
                value: guess[v]
                    .into_iter()
                    .find(|c| !c.is_finite())
                    .unwrap_or(f64::NAN),
            });
        }
        self.solve_guided(targets, Some(guess), out)
    }

    fn solve_guided(
        &mut self,
        targets: &[[f64; 3]],
        guess: Option<&[[f64; 3]]>,
        out: &mut [[f64; 3]],
    ) -> Result<MorphOutcome> {
        let t0 = Instant::now();
        let n = self.p.len();
        if out.len() != n {
            return Err(Error::InvalidArgument(format!(
                "output has room for {} vertices, the mesh has {n}",
                out.len()
            )));
        }
        let moved = &self.roles.moved;
        if targets.len() != moved.len() {
            return Err(Error::InvalidArgument(format!(
                "{} targets given for {} moved vertices",
                targets.len(),
                moved.len()
            )));
        }
        for (k, t) in targets.iter().enumerate() {
            if let Some(&value) = t.iter().find(|c| !c.is_finite()) {
                return Err(Error::NonFinite {
                    vertex: self.perm[moved[k] as usize] as usize,
                    value,
                });
            }
        }
        // Current positions: original, with the moved handles at their targets
        // (the hard ones stay there; the soft ones are the starting point).
        let mut x = self.p.clone();
        for (k, &v) in moved.iter().enumerate() {
            x[v as usize] = targets[k];
        }
        let soft = self.settings.soft();
        // Soft handles' targets by vertex (ARAP's right-hand side reads them).
        let target_of = if soft > 0.0 { x.clone() } else { Vec::new() };
        let nu = self.roles.len();
        let mut arap_energy = Vec::new();
        let mut iterations = 1;
        let (mut global_s, mut local_s) = (0.0, 0.0);
        if let Some(chol) = self.chol.as_mut() {
            let mut b = vec![[0.0f64; 3]; nu];
            match self.settings.method {
                Method::Laplacian => {
                    let tg = Instant::now();
                    self.rows.rhs(&self.adj, &self.roles, &self.p, &x, &mut b);
                    if soft > 0.0 {
                        for (k, &v) in moved.iter().enumerate() {
                            let u = self.roles.unknown_of[v as usize] as usize;
                            for c in 0..3 {
                                b[u][c] += soft * (targets[k][c] - self.p[v as usize][c]);
                            }
                        }
                    }
                    chol.solve3(&mut b);
                    global_s += tg.elapsed().as_secs_f64();
                    scatter(&self.roles, &b, &self.p, &mut x, &self.perm)?;
                }
                Method::Arap => {
                    // Start from the original positions of the unknowns and R = I,
                    // or from the guess and the rotations that fit it.
                    let mut rot = vec![Matrix3::identity(); n];
                    let mut basis = vec![Matrix3::identity(); n];
                    match guess {
                        None => {
                            for &v in &self.roles.unknowns {
                                x[v as usize] = self.p[v as usize];
                            }
                        }
                        Some(g) => {
                            for &v in &self.roles.unknowns {
                                x[v as usize] = g[self.perm[v as usize] as usize];
                            }
                            let tl = Instant::now();
                            arap::fit_rotations(
                                &self.adj,
                                &self.p,
                                &x,
                                &self.rot_set,
                                &mut rot,
                                &mut basis,
                            );
                            local_s += tl.elapsed().as_secs_f64();
                        }
                    }
                    let tol = self.settings.tolerance;
                    iterations = 0;
                    let target = |v: usize| target_of[v];
                    for it in 0..self.settings.iterations {
                        let tg = Instant::now();
                        arap::rhs(
                            &self.adj,
                            &self.roles,
                            &self.p,
                            &x,
                            &rot,
                            soft,
                            &target,
                            &mut b,
                        );
                        chol.solve3(&mut b);
                        global_s += tg.elapsed().as_secs_f64();
                        scatter(&self.roles, &b, &self.p, &mut x, &self.perm)?;
                        let tl = Instant::now();
                        let mut e = arap::fit_rotations(
                            &self.adj,
                            &self.p,
                            &x,
                            &self.rot_set,
                            &mut rot,
                            &mut basis,
                        );
                        local_s += tl.elapsed().as_secs_f64();
                        if soft > 0.0 {
                            e += soft * soft_residual(moved, targets, &x);
                        }
                        iterations += 1;
                        let prev = arap_energy.last().copied();
                        arap_energy.push(e);
                        if let Some(prev) = prev {
                            if tol > 0.0 && it > 0 && (e <= 0.0 || ((prev - e) / e).abs() < tol) {
                                break;
                            }
                        }
                    }
                }
            }
        }
        let mut energy = self.rows.energy(&self.adj, &x);
        if soft > 0.0 {
            energy += soft * soft_residual(moved, targets, &x);
        }
        let max_displacement = x
            .iter()
            .zip(&self.p)
            .map(|(a, b)| weights::dist(*a, *b))
            .fold(0.0, f64::max);
        for (i, q) in x.iter().enumerate() {
            out[self.perm[i] as usize] = *q;
        }
        Ok(MorphOutcome {
            positions: Vec::new(),
            energy,
            arap_energy,
            iterations,
            max_displacement,
            solve_s: t0.elapsed().as_secs_f64(),
            global_s,
            local_s,
        })
    }

    /// The role of vertex `v` (for tests and adapters): 0 free, 1 fixed, 2 moved,
    /// 3 outside the ROI.
    pub fn role(&self, v: usize) -> Option<u8> {
        let i = *self.inv.get(v)? as usize;
        self.roles.role.get(i).map(|r| match r {
            Role::Free => 0,
            Role::Fixed => 1,
            Role::Moved => 2,
            Role::Outside => 3,
        })
    }
}

/// Set the unknowns of `x` to rest pose + solved displacement; a non-finite value
/// means the system was too ill-conditioned (or the input too extreme) to trust.
fn scatter(
    roles: &Roles,
    b: &[[f64; 3]],
    p: &[[f64; 3]],
    x: &mut [[f64; 3]],
    perm: &[u32],
) -> Result<()> {
    for (k, &v) in roles.unknowns.iter().enumerate() {
        let r = p[v as usize];
        let q = [r[0] + b[k][0], r[1] + b[k][1], r[2] + b[k][2]];
        if !q.iter().all(|c| c.is_finite()) {
            return Err(Error::Singular(format!(
                "the solve produced a non-finite position for vertex {}: \
                 the system is numerically singular",
                perm[v as usize]
            )));
        }
        debug_assert!(roles.unknown_of[v as usize] != KNOWN);
        x[v as usize] = q;
    }
    Ok(())
}

fn soft_residual(moved: &[u32], targets: &[[f64; 3]], x: &[[f64; 3]]) -> f64 {
    moved
        .iter()
        .zip(targets)
        .map(|(&v, t)| {
            let d = weights::dist(x[v as usize], *t);
            d * d
        })
        .sum()
}
