//! `MwRig`, `MwPoser` and `MwGraspSpace`: hand rigs (DH fingers, bones,
//! presets), posing a mesh through a rig and the morph engine, and the flexible
//! grasping space, from C.

use super::args::{
    arg_enum, arg_mut, arg_optional_out, arg_optional_str, arg_out, arg_path, arg_points, arg_ref,
    arg_slice, arg_str, copy_out, nth,
};
use super::boundary::call;
use super::cenum::c_enum;
use super::handle::{release, Handle};
use super::mesh::{give, MwMesh};
use super::morph::{settings_from, MwMorphSettings};
use super::mvee::MwEllipsoid;
use super::MwStatus;
use crate::error::Error;
use crate::grasp::ellipsoid::MveeSettings;
use crate::grasp::kinematics::LimitPolicy;
use crate::grasp::pose::{PoseSettings, Poser};
use crate::grasp::rig::Rig;
use crate::grasp::space::{GraspSpace, SpaceSettings};
use std::ffi::{c_char, CString};

/// `mw_poser_pose` limits: what an angle outside its joint's limits does.
#[repr(u32)]
#[allow(non_camel_case_types)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MwLimitPolicy {
    /// It is clamped (the report counts them).
    MW_LIMITS_CLAMP = 0,
    /// It is an error.
    MW_LIMITS_ERROR = 1,
}
c_enum!(MwLimitPolicy {
    MW_LIMITS_CLAMP,
    MW_LIMITS_ERROR
});

/// A hand rig (opaque). Made by `mw_rig_load`, freed by `mw_rig_free`.
/// Immutable: may be read from several threads at once.
pub struct MwRig {
    rig: Rig,
    joint_names: Vec<CString>,
    preset_names: Vec<CString>,
}

/// A mesh bound to a rig with its morph factorised (opaque). Made by
/// `mw_poser_new`, freed by `mw_poser_free`. Mutable: `mw_poser_pose` changes
/// it (it reuses the morph's buffers), so one poser must not be shared
/// across threads while a call may run on it; use one per thread.
pub struct MwPoser {
    poser: Poser,
}

/// What one `mw_poser_pose` did.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwPoseReport {
    /// Joints clamped to their limits.
    pub clamped: usize,
    /// Vertices moved rigidly with a bone.
    pub bound: usize,
    /// Vertices fixed with the palm.
    pub fixed: usize,
    /// Vertices left to the morph.
    pub free: usize,
    /// Morph iterations run.
    pub iterations: u32,
    /// Laplacian energy of the result (Eq 15).
    pub energy: f64,
    /// Signed volume before posing (mesh units cubed).
    pub volume_before: f64,
    /// Signed volume after posing.
    pub volume_after: f64,
    /// Time of the solve (s).
    pub solve_s: f64,
}

fn cstrings(v: impl IntoIterator<Item = String>) -> Vec<CString> {
    v.into_iter()
        .map(|s| CString::new(s.replace('\0', "?")).unwrap_or_default())
        .collect()
}

/// Read a rig file (JSON, format `morphwatt-rig` version 1) into `*out`.
///
/// Errors: `MW_ERR_NULL_POINTER`; `MW_ERR_IO` (missing, not a regular file,
/// larger than 64 MiB); `MW_ERR_PARSE` (malformed JSON or invalid UTF-8; the
/// message names the line); `MW_ERR_INVALID_ARGUMENT` (values that parse but
/// cannot be used).
///
/// # Safety
/// `path` a NUL-terminated string; `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_rig_load(path: *const c_char, out: *mut *mut MwRig) -> MwStatus {
    call("mw_rig_load", || {
        // SAFETY: checked by the helpers; contract above.
        let path = unsafe { arg_path(path, "path") }?;
        let out = unsafe { arg_out(out, "out") }?;
        let rig = Rig::load(&path)?;
        let joint_names = cstrings(rig.joint_names());
        let preset_names = cstrings(rig.preset_names().into_iter().map(String::from));
        MwRig {
            rig,
            joint_names,
            preset_names,
        }
        .give(out);
        Ok(())
    })
}

/// Number of joints of the rig (the length of a joint-angle vector) to `*out`.
///
/// # Safety
/// `rig` a live rig; `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_rig_dof(rig: *const MwRig, out: *mut usize) -> MwStatus {
    call("mw_rig_dof", || {
        // SAFETY: checked by the helpers; contract above.
        let r = unsafe { arg_ref(rig, "rig") }?;
        unsafe { arg_out(out, "out") }?.put(r.rig.dof());
        Ok(())
    })
}

/// Name of joint `index` (`finger.joint`), or NULL when `rig` is NULL or the
/// index is out of range (`mw_last_error` says which). The string lives as
/// long as the rig.
///
/// # Safety
/// `rig` NULL or a live rig.
#[no_mangle]
pub unsafe extern "C" fn mw_rig_joint_name(rig: *const MwRig, index: usize) -> *const c_char {
    call("mw_rig_joint_name", || {
        // SAFETY: checked by the helper; contract above.
        let r = unsafe { arg_ref(rig, "rig") }?;
        Ok(nth(&r.joint_names, index, "joint")?.as_ptr())
    })
}

/// Joint limits `[lower, upper]` of every joint (radians) into `limits`
/// (capacity `len` doubles, `2 * dof` needed); a joint without limits gives
/// -HUGE_VAL, HUGE_VAL. `*needed` (may be NULL) receives `2 * dof` on success
/// and on `MW_ERR_BUFFER_TOO_SMALL`.
///
/// # Safety
/// `rig` a live rig; `limits` NULL or `len` writable doubles; `needed` NULL
/// or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_rig_limits(
    rig: *const MwRig,
    limits: *mut f64,
    len: usize,
    needed: *mut usize,
) -> MwStatus {
    call("mw_rig_limits", || {
        // SAFETY: checked by the helpers; contract above.
        let r = unsafe { arg_ref(rig, "rig") }?;
        let lim = r.rig.limits();
        let flat: Vec<f64> = lim.iter().flatten().copied().collect();
        unsafe { copy_out(&flat, limits, len, needed, "limits") }
    })
}

/// Number of named presets to `*out`.
///
/// # Safety
/// `rig` a live rig; `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_rig_preset_count(rig: *const MwRig, out: *mut usize) -> MwStatus {
    call("mw_rig_preset_count", || {
        // SAFETY: checked by the helpers; contract above.
        let r = unsafe { arg_ref(rig, "rig") }?;
        unsafe { arg_out(out, "out") }?.put(r.preset_names.len());
        Ok(())
    })
}

/// Name of preset `index` (sorted order), or NULL when `rig` is NULL or the
/// index is out of range (`mw_last_error` says which). The string lives as
/// long as the rig.
///
/// # Safety
/// `rig` NULL or a live rig.
#[no_mangle]
pub unsafe extern "C" fn mw_rig_preset_name(rig: *const MwRig, index: usize) -> *const c_char {
    call("mw_rig_preset_name", || {
        // SAFETY: checked by the helper; contract above.
        let r = unsafe { arg_ref(rig, "rig") }?;
        Ok(nth(&r.preset_names, index, "preset")?.as_ptr())
    })
}

/// The joint angles (radians) of preset `name` at time `t` in [0, 1] of the
/// sequence from open (t = 0) to the preset (t = 1) into `q` (capacity `len`
/// doubles, `dof` needed); `*needed` (may be NULL) receives `dof` on success
/// and on `MW_ERR_BUFFER_TOO_SMALL`.
///
/// # Safety
/// `rig` a live rig; `name` NUL-terminated; `q` NULL or `len` writable
/// doubles; `needed` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_rig_preset(
    rig: *const MwRig,
    name: *const c_char,
    t: f64,
    q: *mut f64,
    len: usize,
    needed: *mut usize,
) -> MwStatus {
    call("mw_rig_preset", || {
        // SAFETY: checked by the helpers; contract above.
        let r = unsafe { arg_ref(rig, "rig") }?;
        let name = unsafe { arg_str(name, "name") }?;
        let angles = r.rig.preset_at(name, t)?;
        unsafe { copy_out(&angles, q, len, needed, "q") }
    })
}

/// Free a rig (NULL is a no-op).
///
/// # Safety
/// `rig` NULL or a live rig, freed once.
#[no_mangle]
pub unsafe extern "C" fn mw_rig_free(rig: *mut MwRig) {
    // SAFETY: contract above.
    unsafe { release("mw_rig_free", rig) }
}

/// Bind `mesh` (in the rig's rest pose and units) to `rig` and factorise the
/// morph into `*out`. `settings` NULL means the posing defaults (ARAP, cotangent
/// weights, 10 iterations, tolerance 1e-4). The rig is copied: it may be freed
/// afterwards.
///
/// # Safety
/// `mesh`, `rig` live handles; `settings` NULL or readable; `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_poser_new(
    mesh: *const MwMesh,
    rig: *const MwRig,
    settings: *const MwMorphSettings,
    out: *mut *mut MwPoser,
) -> MwStatus {
    call("mw_poser_new", || {
        // SAFETY: checked by the helpers; contract above.
        let m = unsafe { arg_ref(mesh, "mesh") }?;
        let r = unsafe { arg_ref(rig, "rig") }?;
        let mut ps = PoseSettings::default();
        if !settings.is_null() {
            ps.morph = settings_from(unsafe { arg_ref(settings, "settings") }?)?;
        }
        let out = unsafe { arg_out(out, "out") }?;
        let poser = Poser::new(&m.mesh, r.rig.clone(), &ps)?;
        MwPoser { poser }.give(out);
        Ok(())
    })
}

/// Pose the mesh by joint angles `q` (`n_q` = the rig's dof, radians relative to
/// rest) into a new mesh `*out` (free with `mw_mesh_free`). `limits` is an
/// `MwLimitPolicy` value. `report` may be NULL.
///
/// # Safety
/// `poser` a live poser no other thread uses during the call; `q` readable
/// for `n_q` doubles; `out` writable;
/// `report` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_poser_pose(
    poser: *mut MwPoser,
    q: *const f64,
    n_q: usize,
    limits: u32,
    out: *mut *mut MwMesh,
    report: *mut MwPoseReport,
) -> MwStatus {
    call("mw_poser_pose", || {
        // SAFETY: checked by the helpers; contract above.
        let p = unsafe { arg_mut(poser, "poser") }?;
        let q = unsafe { arg_slice(q, n_q, "q") }?;
        let out = unsafe { arg_out(out, "out") }?;
        let report = unsafe { arg_optional_out(report, "report") }?;
        let policy = match arg_enum(limits, "limits")? {
            MwLimitPolicy::MW_LIMITS_CLAMP => LimitPolicy::Clamp,
            MwLimitPolicy::MW_LIMITS_ERROR => LimitPolicy::Error,
        };
        let posed = p.poser.pose_with(q, policy)?;
        if let Some(r) = report {
            let b = p.poser.binding();
            r.put(MwPoseReport {
                clamped: posed.clamped.len(),
                bound: b.moved.len(),
                fixed: b.fixed.len(),
                free: b.free_count(),
                iterations: posed.morph.iterations,
                energy: posed.morph.energy,
                volume_before: posed.volume_before,
                volume_after: posed.volume_after,
                solve_s: posed.morph.solve_s,
            });
        }
        give(out, posed.mesh);
        Ok(())
    })
}

/// Free a poser (NULL is a no-op).
///
/// # Safety
/// `poser` NULL or a live poser, freed once.
#[no_mangle]
pub unsafe extern "C" fn mw_poser_free(poser: *mut MwPoser) {
    // SAFETY: contract above.
    unsafe { release("mw_poser_free", poser) }
}

/// The flexible grasping space of a hand (opaque). Made by `mw_grasp_space`,
/// freed by `mw_grasp_space_free`. Immutable: may be read from several
/// threads at once.
pub struct MwGraspSpace {
    space: GraspSpace,
}

/// Summary of a grasp space (see `mw_grasp_space_summary`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwGraspSpaceSummary {
    /// Centroid of the hull's solid (mesh units).
    pub centroid: [f64; 3],
    /// Hull surface area (units squared).
    pub area: f64,
    /// Hull volume (units cubed).
    pub volume: f64,
    /// Ellipsoids swept (bones times poses, plus the palm's).
    pub ellipsoids: usize,
    /// Poses in the sweep (open included).
    pub poses: usize,
    /// Hull vertices.
    pub hull_vertices: usize,
    /// Hull triangles.
    pub hull_faces: usize,
}

/// How much of an object lies in a grasp space (see `mw_grasp_space_fit`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwFit {
    /// Points inside or on the hull.
    pub inside: usize,
    /// Points tested.
    pub total: usize,
    /// inside / total (0 for no points).
    pub fraction: f64,
    /// Farthest distance of a point outside the hull's faces (0 if none).
    pub max_outside: f64,
}

/// The grasp space of `mesh` (in `rig`'s rest pose) swept from open to preset
/// `preset` in `steps` steps (NULL `preset`: every preset of the rig), into
/// `*out`. `tolerance` is the MVEE tolerance (relative volume excess, e.g.
/// 1e-7); `include_palm` adds the palm's ellipsoid to the hull.
///
/// # Safety
/// `mesh`, `rig` live handles; `preset` NULL or NUL-terminated; `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_grasp_space(
    mesh: *const MwMesh,
    rig: *const MwRig,
    preset: *const c_char,
    steps: usize,
    tolerance: f64,
    include_palm: bool,
    out: *mut *mut MwGraspSpace,
) -> MwStatus {
    call("mw_grasp_space", || {
        // SAFETY: checked by the helpers; contract above.
        let m = unsafe { arg_ref(mesh, "mesh") }?;
        let r = unsafe { arg_ref(rig, "rig") }?;
        let preset = unsafe { arg_optional_str(preset, "preset") }?;
        let out = unsafe { arg_out(out, "out") }?;
        let settings = SpaceSettings {
            mvee: MveeSettings {
                tolerance,
                ..MveeSettings::default()
            },
            include_palm,
            ..SpaceSettings::default()
        };
        let space = GraspSpace::of_rig(&m.mesh, &r.rig, preset, steps, &settings)?;
        MwGraspSpace { space }.give(out);
        Ok(())
    })
}

/// Centroid, area, volume and sizes of a grasp space to `*out`.
///
/// # Safety
/// `space` a live grasp space; `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_grasp_space_summary(
    space: *const MwGraspSpace,
    out: *mut MwGraspSpaceSummary,
) -> MwStatus {
    call("mw_grasp_space_summary", || {
        // SAFETY: checked by the helpers; contract above.
        let s = &unsafe { arg_ref(space, "space") }?.space;
        unsafe { arg_out(out, "out") }?.put(MwGraspSpaceSummary {
            centroid: s.centroid,
            area: s.area,
            volume: s.volume,
            ellipsoids: s.ellipsoids.len(),
            poses: s.ellipsoids.iter().map(|e| e.pose + 1).max().unwrap_or(0),
            hull_vertices: s.hull.vertex_count(),
            hull_faces: s.hull.face_count(),
        });
        Ok(())
    })
}

/// Ellipsoid `index` (0 .. summary.ellipsoids) of the sweep to `*out`; its
/// pose index to `*pose` and its bone (rig bone order, or -1 for the palm) to
/// `*bone` when those are not NULL.
///
/// # Safety
/// `space` a live grasp space; `out` writable; `pose`, `bone` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_grasp_space_ellipsoid(
    space: *const MwGraspSpace,
    index: usize,
    out: *mut MwEllipsoid,
    pose: *mut usize,
    bone: *mut i64,
) -> MwStatus {
    call("mw_grasp_space_ellipsoid", || {
        // SAFETY: checked by the helpers; contract above.
        let s = &unsafe { arg_ref(space, "space") }?.space;
        let out = unsafe { arg_out(out, "out") }?;
        let pose = unsafe { arg_optional_out(pose, "pose") }?;
        let bone = unsafe { arg_optional_out(bone, "bone") }?;
        let e = nth(&s.ellipsoids, index, "ellipsoid")?;
        out.put(MwEllipsoid::from(&e.ellipsoid));
        if let Some(p) = pose {
            p.put(e.pose);
        }
        if let Some(b) = bone {
            b.put(e.bone.map_or(-1, |b| b as i64));
        }
        Ok(())
    })
}

/// The hull as a new mesh `*out` (closed, outward; free with `mw_mesh_free`).
///
/// # Safety
/// `space` a live grasp space; `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_grasp_space_hull(
    space: *const MwGraspSpace,
    out: *mut *mut MwMesh,
) -> MwStatus {
    call("mw_grasp_space_hull", || {
        // SAFETY: checked by the helpers; contract above.
        let s = &unsafe { arg_ref(space, "space") }?.space;
        give(unsafe { arg_out(out, "out") }?, s.hull.clone());
        Ok(())
    })
}

/// Which of `n_points` points (`xyz`, 3 doubles each) lie in the grasp space.
///
/// # Safety
/// `space` a live grasp space; `xyz` readable for `3 * n_points` doubles; `out`
/// writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_grasp_space_fit(
    space: *const MwGraspSpace,
    xyz: *const f64,
    n_points: usize,
    out: *mut MwFit,
) -> MwStatus {
    call("mw_grasp_space_fit", || {
        // SAFETY: checked by the helpers; contract above.
        let s = &unsafe { arg_ref(space, "space") }?.space;
        let pts = unsafe { arg_points(xyz, n_points, "xyz") }?;
        let out = unsafe { arg_out(out, "out") }?;
        if let Some((i, &v)) = pts
            .iter()
            .enumerate()
            .find_map(|(i, p)| p.iter().find(|v| !v.is_finite()).map(|v| (i, v)))
        {
            return Err(Error::NonFinite {
                vertex: i,
                value: v,
            });
        }
        let f = s.fit(&pts)?;
        out.put(MwFit {
            inside: f.inside,
            total: f.total,
            fraction: f.fraction,
            max_outside: f.max_outside,
        });
        Ok(())
    })
}

/// Free a grasp space (NULL is a no-op).
///
/// # Safety
/// `space` NULL or a live grasp space, freed once.
#[no_mangle]
pub unsafe extern "C" fn mw_grasp_space_free(space: *mut MwGraspSpace) {
    // SAFETY: contract above.
    unsafe { release("mw_grasp_space_free", space) }
}
