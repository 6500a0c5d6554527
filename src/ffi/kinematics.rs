//! `MwChain`: Denavit-Hartenberg finger chains from C: forward kinematics
//! (Eq 17-18) and the geometric Jacobian (Eq 20).

use super::args::{arg_buf, arg_enum, arg_optional_buf, arg_out, arg_path, arg_ref, arg_slice};
use super::boundary::call;
use super::cenum::c_enum;
use super::handle::{release, Handle};
use super::MwStatus;
use crate::error::Error;
use crate::grasp::kinematics::{Chain, Convention, DhJoint, JointType};
use nalgebra::Matrix4;
use std::ffi::c_char;

/// `mw_chain_new` convention.
#[repr(u32)]
#[allow(non_camel_case_types)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MwDhConvention {
    /// Standard DH, `A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha)` (the paper's Eq 17).
    MW_DH_STANDARD = 0,
    /// Modified (Craig) DH, `A_i = Rx(alpha) Tx(a) Rz(theta) Tz(d)`, each
    /// joint's `a`, `alpha` being `a_{i-1}`, `alpha_{i-1}`.
    MW_DH_MODIFIED = 1,
}
c_enum!(MwDhConvention {
    MW_DH_STANDARD,
    MW_DH_MODIFIED
});

/// `MwDhJoint.kind`: what the joint variable moves.
#[repr(u32)]
#[allow(non_camel_case_types)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MwJointKind {
    /// The joint variable adds to `theta` (radians).
    MW_JOINT_REVOLUTE = 0,
    /// The joint variable adds to `d` (length units).
    MW_JOINT_PRISMATIC = 1,
}
c_enum!(MwJointKind {
    MW_JOINT_REVOLUTE,
    MW_JOINT_PRISMATIC
});

/// One joint in DH parameters (lengths in the caller's units, angles in
/// radians).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct MwDhJoint {
    /// Link length.
    pub a: f64,
    /// Link twist (radians).
    pub alpha: f64,
    /// Link offset; a prismatic joint's variable adds to it.
    pub d: f64,
    /// Joint angle offset (radians); a revolute joint's variable adds to it.
    pub theta: f64,
    /// An `MwJointKind` value.
    pub kind: u32,
    /// Lower limit of the joint variable; `-HUGE_VAL` for none. Not NaN.
    pub lower: f64,
    /// Upper limit of the joint variable; `HUGE_VAL` for none. Not NaN, and
    /// `lower <= upper`. Limits are stored with the chain; FK does not apply
    /// them.
    pub upper: f64,
}

/// A serial chain of DH joints (opaque). Make one with `mw_chain_new` or
/// `mw_chain_from_json`; release it with `mw_chain_free`. Immutable: several
/// threads may use one chain at once.
pub struct MwChain {
    chain: Chain,
}

fn joint_from(j: &MwDhJoint, i: usize) -> Result<DhJoint, Error> {
    let kind = match arg_enum(j.kind, &format!("joints[{i}].kind"))? {
        MwJointKind::MW_JOINT_REVOLUTE => JointType::Revolute,
        MwJointKind::MW_JOINT_PRISMATIC => JointType::Prismatic,
    };
    let limits = if j.lower == f64::NEG_INFINITY && j.upper == f64::INFINITY {
        None
    } else {
        Some([j.lower, j.upper])
    };
    Ok(DhJoint {
        a: j.a,
        alpha: j.alpha,
        d: j.d,
        theta: j.theta,
        kind,
        limits,
        name: None,
    })
}

/// Build a chain from `n` joints (base to tip) with identity base and tool.
/// On success `*out` receives a new handle.
///
/// Errors: `MW_ERR_NULL_POINTER` (joints NULL with n > 0, out NULL),
/// `MW_ERR_INVALID_ARGUMENT` (n = 0, unknown convention or kind, a NaN or
/// infinite parameter, NaN limits or lower > upper; the message names the
/// joint).
///
/// # Safety
/// `joints` NULL or `n` readable `MwDhJoint`; `out` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_chain_new(
    joints: *const MwDhJoint,
    n: usize,
    convention: u32,
    out: *mut *mut MwChain,
) -> MwStatus {
    call("mw_chain_new", || {
        // SAFETY: checked by the helpers; contract above.
        let joints = unsafe { arg_slice(joints, n, "joints") }?;
        let out = unsafe { arg_out(out, "out") }?;
        let convention = match arg_enum(convention, "convention")? {
            MwDhConvention::MW_DH_STANDARD => Convention::Standard,
            MwDhConvention::MW_DH_MODIFIED => Convention::Modified,
        };
        let joints = joints
            .iter()
            .enumerate()
            .map(|(i, j)| joint_from(j, i))
            .collect::<Result<Vec<_>, _>>()?;
        let chain = Chain::new(joints, convention)?;
        MwChain { chain }.give(out);
        Ok(())
    })
}

/// Load a chain from a DH JSON file (the format of `morphwatt fk --dh`:
/// `{"joints": [{"a", "alpha", "d", "theta", "type": "revolute" | "prismatic",
/// "limits"?: [lo, hi], "name"?}], "convention"?: "standard" | "modified",
/// "base"?: 16 numbers row-major, "tool"?: 16 numbers}`). On success `*out`
/// receives a new handle.
///
/// Errors: `MW_ERR_NULL_POINTER`, `MW_ERR_IO` (missing, not a regular file,
/// over 64 MiB), `MW_ERR_PARSE` (malformed JSON, invalid UTF-8, unknown or
/// missing keys; the message names the line),
/// `MW_ERR_INVALID_ARGUMENT` (no joints, non-finite values, bad limits, a base
/// or tool that is not a rigid transform).
///
/// # Safety
/// `path` NULL or a NUL-terminated string; `out` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_chain_from_json(
    path: *const c_char,
    out: *mut *mut MwChain,
) -> MwStatus {
    call("mw_chain_from_json", || {
        // SAFETY: checked by the helpers; contract above.
        let path = unsafe { arg_path(path, "path") }?;
        let out = unsafe { arg_out(out, "out") }?;
        let chain = Chain::load(path)?;
        MwChain { chain }.give(out);
        Ok(())
    })
}

/// The number of joints of `chain` to `*out`.
///
/// Errors: `MW_ERR_NULL_POINTER` (chain or out NULL).
///
/// # Safety
/// `chain` NULL or a live handle; `out` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_chain_dof(chain: *const MwChain, out: *mut usize) -> MwStatus {
    call("mw_chain_dof", || {
        // SAFETY: checked by the helpers; contract above.
        let c = unsafe { arg_ref(chain, "chain") }?;
        unsafe { arg_out(out, "out") }?.put(c.chain.dof());
        Ok(())
    })
}

/// `m` row-major, appended to `out`.
fn push_row_major(m: &Matrix4<f64>, out: &mut Vec<f64>) {
    // Column-major storage of m^T is row-major m.
    out.extend_from_slice(m.transpose().as_slice());
}

/// Forward kinematics at joint variables `q` (`n_q` doubles, one per joint;
/// limits are not applied). `tip` (16 doubles) receives the world-from-tip
/// transform `base * A_1 * ... * A_n * tool`, row-major. `frames` (capacity
/// `frames_len` doubles) receives frames 0 to n (`16 * (n + 1)` doubles, each
/// row-major): frame 0 is the base, frame i is `base * A_1 * ... * A_i`; pass
/// NULL with `frames_len` 0 to skip them. `*needed` (may be NULL) receives
/// `16 * (n + 1)` on success and on `MW_ERR_BUFFER_TOO_SMALL`. On any other
/// error nothing is written.
///
/// Errors: `MW_ERR_NULL_POINTER` (chain, q or tip NULL, or frames NULL with
/// `frames_len` > 0), `MW_ERR_INVALID_ARGUMENT` (`n_q` differs from the joint
/// count, a NaN or infinite q, naming the joint; a misaligned pointer),
/// `MW_ERR_BUFFER_TOO_SMALL` (`0 < frames_len < 16 * (n + 1)`).
///
/// # Safety
/// `chain` NULL or a live handle; `q` NULL or `n_q` readable doubles; `tip`
/// NULL or 16 writable doubles; `frames` NULL or `frames_len` writable
/// doubles; `needed` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_chain_fk(
    chain: *const MwChain,
    q: *const f64,
    n_q: usize,
    tip: *mut f64,
    frames: *mut f64,
    frames_len: usize,
    needed: *mut usize,
) -> MwStatus {
    call("mw_chain_fk", || {
        // SAFETY: checked by the helpers; contract above.
        let c = &unsafe { arg_ref(chain, "chain") }?.chain;
        if q.is_null() {
            return Err(Error::NullPointer("q"));
        }
        let q = unsafe { arg_slice(q, n_q, "q") }?;
        let tip = unsafe { arg_buf(tip, 16, std::ptr::null_mut(), 16, "tip") }?;
        let n = c.dof();
        if frames.is_null() && frames_len != 0 {
            return Err(Error::NullPointer("frames (with frames_len > 0)"));
        }
        let frames =
            unsafe { arg_optional_buf(frames, frames_len, needed, 16 * (n + 1), "frames") }?;
        let f = c.fk(q)?;
        let mut t = Vec::with_capacity(16);
        push_row_major(&f[n + 1], &mut t);
        let mut all = Vec::with_capacity(16 * (n + 1));
        for m in &f[..=n] {
            push_row_major(m, &mut all);
        }
        tip.fill(&t)?;
        frames.fill(&all)
    })
}

/// The geometric Jacobian of the tip point at `q` (`n_q` doubles), 6 x n,
/// row-major into `jac` (capacity `jac_len` doubles, `6 * n` needed): rows 0-2
/// the tip's linear velocity, rows 3-5 its angular velocity, in the world
/// frame (the frame the chain's base is given in), per unit joint velocity.
/// `*needed` (may be NULL) receives `6 * n` on success and on
/// `MW_ERR_BUFFER_TOO_SMALL` (so `jac = NULL, jac_len = 0` asks for the
/// size). On any other error nothing is written.
///
/// Errors: `MW_ERR_NULL_POINTER`, `MW_ERR_INVALID_ARGUMENT` (`n_q` differs
/// from the joint count, a NaN or infinite q, a misaligned pointer),
/// `MW_ERR_BUFFER_TOO_SMALL` (`jac_len < 6 * n`).
///
/// # Safety
/// `chain` NULL or a live handle; `q` NULL or `n_q` readable doubles; `jac`
/// NULL or `jac_len` writable doubles; `needed` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_chain_jacobian(
    chain: *const MwChain,
    q: *const f64,
    n_q: usize,
    jac: *mut f64,
    jac_len: usize,
    needed: *mut usize,
) -> MwStatus {
    call("mw_chain_jacobian", || {
        // SAFETY: checked by the helpers; contract above.
        let c = &unsafe { arg_ref(chain, "chain") }?.chain;
        if q.is_null() {
            return Err(Error::NullPointer("q"));
        }
        let q = unsafe { arg_slice(q, n_q, "q") }?;
        let n = c.dof();
        let jac = unsafe { arg_buf(jac, jac_len, needed, 6 * n, "jac") }?;
        let mut frames = Vec::with_capacity(n + 2);
        let mut out = vec![0.0; 6 * n];
        c.jacobian_into(q, &mut frames, &mut out)?;
        jac.fill(&out)
    })
}

/// Release a chain. NULL is ignored. The handle must not be used after.
///
/// # Safety
/// `chain` must be NULL or a handle from `mw_chain_new` / `mw_chain_from_json`
/// not yet freed.
#[no_mangle]
pub unsafe extern "C" fn mw_chain_free(chain: *mut MwChain) {
    // SAFETY: contract above.
    unsafe { release("mw_chain_free", chain) }
}
