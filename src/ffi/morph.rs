//! `MwMorpher`: Laplacian / ARAP deformation from C, factorised once per handle
//! set and solved for any number of handle positions.

use super::args::{
    arg_buf, arg_enum, arg_mut, arg_optional_out, arg_out, arg_ref, arg_slice, copy_out, points_of,
};
use super::boundary::call;
use super::cenum::c_enum;
use super::handle::{release, Handle};
use super::mesh::{give, MwMesh};
use super::MwStatus;
use crate::error::Error;
use crate::mesh::Mesh;
use crate::morph::{Constraint, Handles, Method, MorphSettings, Morpher, WeightScheme};

/// `MwMorphSettings.method`: the deformation energy.
#[repr(u32)]
#[allow(non_camel_case_types)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MwMorphMethod {
    /// Laplacian editing (Eq 15-16).
    MW_MORPH_LAPLACIAN = 0,
    /// As-rigid-as-possible (Sorkine and Alexa 2007).
    MW_MORPH_ARAP = 1,
}
c_enum!(MwMorphMethod {
    MW_MORPH_LAPLACIAN,
    MW_MORPH_ARAP
});

/// `MwMorphSettings.weights`: the Laplacian's edge weights.
#[repr(u32)]
#[allow(non_camel_case_types)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MwWeightScheme {
    /// Uniform (w_ij = 1; rows 1/|N_i|).
    MW_WEIGHTS_UNIFORM = 0,
    /// Clamped cotangent (CGAL's ARAP weights).
    MW_WEIGHTS_COTAN = 1,
    /// The paper's Gaussian-uniform weights (Eq 14).
    MW_WEIGHTS_GAUSS = 2,
}
c_enum!(MwWeightScheme {
    MW_WEIGHTS_UNIFORM,
    MW_WEIGHTS_COTAN,
    MW_WEIGHTS_GAUSS
});

/// Settings of a morpher. Fill with `mw_morph_settings_default`, then change
/// fields.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct MwMorphSettings {
    /// An `MwMorphMethod` value (default `MW_MORPH_ARAP`).
    pub method: u32,
    /// An `MwWeightScheme` value (default `MW_WEIGHTS_COTAN`).
    pub weights: u32,
    /// 0: moved handles are hard constraints (default). > 0: soft, with this
    /// weight w (the energy gains w^2 |v' - c|^2 per handle).
    pub soft_weight: f64,
    /// ARAP iterations (at most; >= 1; default 10).
    pub iterations: u32,
    /// ARAP: stop when the relative energy change is below this (0: run all
    /// iterations; default 0).
    pub tolerance: f64,
}

/// Sizes and timings of a built morpher (see `mw_morpher_setup`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwMorphSetup {
    /// Vertices in the mesh.
    pub vertices: usize,
    /// Vertices solved for.
    pub unknowns: usize,
    /// Moved handles (targets per solve).
    pub moved: usize,
    /// Non-zeros of the system matrix (lower triangle).
    pub matrix_nnz: usize,
    /// Non-zeros of its Cholesky factor.
    pub factor_nnz: usize,
    /// Building the operator and matrix (s).
    pub setup_s: f64,
    /// Factorisation (s).
    pub factorize_s: f64,
}

/// What one solve produced (see `mw_morpher_solve`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwMorphReport {
    /// E(V') of Eq 15 over every vertex (mm^2; plus the soft-handle term).
    pub energy: f64,
    /// ARAP energy after the last iteration (mm^2; 0 for Laplacian).
    pub arap_energy: f64,
    /// Iterations run (1 for Laplacian).
    pub iterations: u32,
    /// Largest vertex displacement (mm).
    pub max_displacement: f64,
    /// Time of the solve (s).
    pub solve_s: f64,
}

/// A factorised morph of one mesh with one handle set (opaque). Make one with
/// `mw_morpher_new`; release it with `mw_morpher_free`. Mutable: the solves
/// change it (they reuse internal buffers and keep the last ARAP energies),
/// so one morpher must not be shared across threads while a call may run on
/// it; use one per thread.
pub struct MwMorpher {
    morpher: Morpher,
    faces: Vec<[u32; 3]>,
    last_arap_energy: Vec<f64>,
}

/// Write the default settings (ARAP, cotangent weights, hard handles, 10
/// iterations, tolerance 0) to `*out`.
///
/// # Safety
/// `out` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_morph_settings_default(out: *mut MwMorphSettings) -> MwStatus {
    call("mw_morph_settings_default", || {
        // SAFETY: checked by the helper; contract above.
        unsafe { arg_out(out, "out") }?.put(MwMorphSettings {
            method: MwMorphMethod::MW_MORPH_ARAP as u32,
            weights: MwWeightScheme::MW_WEIGHTS_COTAN as u32,
            soft_weight: 0.0,
            iterations: 10,
            tolerance: 0.0,
        });
        Ok(())
    })
}

pub(super) fn settings_from(s: &MwMorphSettings) -> Result<MorphSettings, Error> {
    let method = match arg_enum(s.method, "settings.method")? {
        MwMorphMethod::MW_MORPH_LAPLACIAN => Method::Laplacian,
        MwMorphMethod::MW_MORPH_ARAP => Method::Arap,
    };
    let weights = match arg_enum(s.weights, "settings.weights")? {
        MwWeightScheme::MW_WEIGHTS_UNIFORM => WeightScheme::Uniform,
        MwWeightScheme::MW_WEIGHTS_COTAN => WeightScheme::Cotangent,
        MwWeightScheme::MW_WEIGHTS_GAUSS => WeightScheme::Gauss,
    };
    let constraint = if s.soft_weight == 0.0 {
        Constraint::Hard
    } else {
        Constraint::Soft(s.soft_weight)
    };
    Ok(MorphSettings {
        method,
        weights,
        constraint,
        iterations: s.iterations,
        tolerance: s.tolerance,
    })
}

/// Build and factorise a morpher for `mesh`: `fixed` (`n_fixed` vertex indices)
/// stay in place, `moved` (`n_moved`, distinct) go to the targets given to each
/// solve, in this order; `roi` (`n_roi` indices) is the region that may move,
/// or NULL (with `n_roi` 0) for every vertex. The mesh is copied: it may be
/// freed afterwards. On success `*out` receives a new handle.
///
/// Errors: `MW_ERR_NULL_POINTER`, `MW_ERR_INVALID_ARGUMENT` (an index out of
/// range, a vertex both fixed and moved or moved twice, a moved vertex outside
/// the ROI, no constraint holding part of the mesh, unknown method or weights,
/// bad soft weight, iterations or tolerance), `MW_ERR_SINGULAR` (the
/// factorisation failed).
///
/// # Safety
/// `mesh` NULL or a live handle; each array NULL (with length 0) or pointing
/// to its length of uint32; `out` NULL or writable.
#[no_mangle]
#[must_use]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn mw_morpher_new(
    mesh: *const MwMesh,
    settings: *const MwMorphSettings,
    fixed: *const u32,
    n_fixed: usize,
    moved: *const u32,
    n_moved: usize,
    roi: *const u32,
    n_roi: usize,
    out: *mut *mut MwMorpher,
) -> MwStatus {
    call("mw_morpher_new", || {
        // SAFETY: checked by the helpers; contract above.
        let m = unsafe { arg_ref(mesh, "mesh") }?;
        let s = unsafe { arg_ref(settings, "settings") }?;
        let fixed = unsafe { arg_slice(fixed, n_fixed, "fixed") }?;
        let moved = unsafe { arg_slice(moved, n_moved, "moved") }?;
        let roi = if roi.is_null() {
            if n_roi != 0 {
                return Err(Error::NullPointer("roi (with n_roi > 0)"));
            }
            None
        } else {
            Some(unsafe { arg_slice(roi, n_roi, "roi") }?.to_vec())
        };
        let out = unsafe { arg_out(out, "out") }?;
        let settings = settings_from(s)?;
        let handles = Handles {
            fixed: fixed.to_vec(),
            moved: moved.to_vec(),
            roi,
        };
        let morpher = Morpher::new(&m.mesh, &handles, &settings)?;
        MwMorpher {
            morpher,
            faces: m.mesh.faces().to_vec(),
            last_arap_energy: Vec::new(),
        }
        .give(out);
        Ok(())
    })
}

/// Write the morpher's sizes and build times to `*out`.
///
/// # Safety
/// `morpher` NULL or a live handle; `out` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_morpher_setup(
    morpher: *const MwMorpher,
    out: *mut MwMorphSetup,
) -> MwStatus {
    call("mw_morpher_setup", || {
        // SAFETY: checked by the helpers; contract above.
        let m = unsafe { arg_ref(morpher, "morpher") }?;
        let s = m.morpher.setup();
        unsafe { arg_out(out, "out") }?.put(MwMorphSetup {
            vertices: m.morpher.vertex_count(),
            unknowns: s.unknowns,
            moved: m.morpher.moved_count(),
            matrix_nnz: s.matrix_nnz,
            factor_nnz: s.factor_nnz,
            setup_s: s.setup_s,
            factorize_s: s.factorize_s,
        });
        Ok(())
    })
}

/// Read the targets, solve, and keep the per-iteration ARAP energies for
/// `mw_morpher_arap_energies`: the deformed positions and the report.
///
/// # Safety
/// `targets` NULL (only with length 0) or `targets_len` doubles.
unsafe fn solve_checked(
    m: &mut MwMorpher,
    targets: *const f64,
    targets_len: usize,
) -> Result<(Vec<[f64; 3]>, MwMorphReport), Error> {
    // SAFETY: checked by the helper; contract above.
    let flat = unsafe { arg_slice(targets, targets_len, "targets") }?;
    let t = points_of(flat, "targets")?;
    let o = m.morpher.solve(&t)?;
    let report = MwMorphReport {
        energy: o.energy,
        arap_energy: o.arap_energy.last().copied().unwrap_or(0.0),
        iterations: o.iterations,
        max_displacement: o.max_displacement,
        solve_s: o.solve_s,
    };
    m.last_arap_energy = o.arap_energy;
    Ok((o.positions, report))
}

/// Solve for new handle positions: `targets` holds `targets_len` doubles, x, y, z
/// per moved vertex in the order given to `mw_morpher_new` (so `3 * n_moved`).
/// The deformed positions of every vertex (`3 * vertex_count` doubles) are
/// written to `out_xyz` of capacity `out_len`; `*needed` (may be NULL)
/// receives `3 * vertex_count` on success and on `MW_ERR_BUFFER_TOO_SMALL`
/// (checked before solving); `report` (may be NULL) receives the energies
/// and iteration count. On any other error nothing is written.
///
/// Errors: `MW_ERR_NULL_POINTER`, `MW_ERR_INVALID_ARGUMENT` (wrong
/// `targets_len`), `MW_ERR_NON_FINITE` (a NaN or infinite target; the message
/// names the vertex), `MW_ERR_BUFFER_TOO_SMALL` (`out_len` below
/// `3 * vertex_count`), `MW_ERR_SINGULAR` (the solve produced non-finite values).
///
/// # Safety
/// `morpher` NULL or a live handle used by no other thread; `targets` NULL (only
/// with length 0) or `targets_len` doubles; `out_xyz` `out_len` writable
/// doubles; `needed`, `report` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_morpher_solve(
    morpher: *mut MwMorpher,
    targets: *const f64,
    targets_len: usize,
    out_xyz: *mut f64,
    out_len: usize,
    needed: *mut usize,
    report: *mut MwMorphReport,
) -> MwStatus {
    call("mw_morpher_solve", || {
        // SAFETY: checked by the helpers; contract above.
        let m = unsafe { arg_mut(morpher, "morpher") }?;
        let report = unsafe { arg_optional_out(report, "report") }?;
        let need = 3 * m.morpher.vertex_count();
        let buf = unsafe { arg_buf(out_xyz, out_len, needed, need, "out_xyz") }?;
        let (positions, rep) = unsafe { solve_checked(m, targets, targets_len) }?;
        buf.fill(positions.as_flattened())?;
        if let Some(r) = report {
            r.put(rep);
        }
        Ok(())
    })
}

/// As `mw_morpher_solve`, returning the deformed mesh (same triangles) as a new
/// handle in `*out`.
///
/// # Safety
/// As `mw_morpher_solve`; `out` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_morpher_solve_mesh(
    morpher: *mut MwMorpher,
    targets: *const f64,
    targets_len: usize,
    out: *mut *mut MwMesh,
    report: *mut MwMorphReport,
) -> MwStatus {
    call("mw_morpher_solve_mesh", || {
        // SAFETY: checked by the helpers; contract above.
        let m = unsafe { arg_mut(morpher, "morpher") }?;
        let report = unsafe { arg_optional_out(report, "report") }?;
        let out = unsafe { arg_out(out, "out") }?;
        let (positions, rep) = unsafe { solve_checked(m, targets, targets_len) }?;
        give(out, Mesh::new(positions, m.faces.clone())?);
        if let Some(r) = report {
            r.put(rep);
        }
        Ok(())
    })
}

/// Copy the ARAP energy of every iteration of the last successful solve
/// (mm^2; none for Laplacian or before any solve) into `buf` of capacity
/// `len`; `needed` as in `mw_mesh_copy_vertices`.
///
/// # Safety
/// `morpher` NULL or a live handle; `buf` NULL or `len` writable doubles;
/// `needed` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_morpher_arap_energies(
    morpher: *const MwMorpher,
    buf: *mut f64,
    len: usize,
    needed: *mut usize,
) -> MwStatus {
    call("mw_morpher_arap_energies", || {
        // SAFETY: checked by the helpers; contract above.
        let m = unsafe { arg_ref(morpher, "morpher") }?;
        unsafe { copy_out(&m.last_arap_energy, buf, len, needed, "buf") }
    })
}

/// Release a morpher. NULL is ignored. The handle must not be used after.
///
/// # Safety
/// `morpher` must be NULL or a handle from `mw_morpher_new` not yet freed.
#[no_mangle]
pub unsafe extern "C" fn mw_morpher_free(morpher: *mut MwMorpher) {
    // SAFETY: contract above.
    unsafe { release("mw_morpher_free", morpher) }
}
