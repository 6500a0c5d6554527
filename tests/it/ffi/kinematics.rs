//! The C ABI of grasp::kinematics: `mw_chain_new` / `_fk` / `_jacobian` /
//! `_from_json` bit for bit against the Rust `Chain` on random chains, and every
//! bad argument refused with nothing written.

use crate::common::{assert_close, Rng};
use crate::core::kinematics::{puma, random_chain, write_dh};
use morphwatt::ffi::{self, MwDhJoint, MwStatus};
use morphwatt::grasp::kinematics::{Chain, Convention, JointType};
use nalgebra::Matrix4;

fn mw_joints(c: &Chain) -> Vec<MwDhJoint> {
    c.joints
        .iter()
        .map(|j| MwDhJoint {
            a: j.a,
            alpha: j.alpha,
            d: j.d,
            theta: j.theta,
            kind: match j.kind {
                JointType::Revolute => ffi::MwJointKind::MW_JOINT_REVOLUTE as u32,
                JointType::Prismatic => ffi::MwJointKind::MW_JOINT_PRISMATIC as u32,
            },
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
        })
        .collect()
}

/// `mw_chain_dof` (a status and an out-pointer since ABI 2).
fn chain_dof(h: *const ffi::MwChain) -> Result<usize, MwStatus> {
    let mut n = usize::MAX;
    match unsafe { ffi::mw_chain_dof(h, &mut n) } {
        MwStatus::MW_OK => Ok(n),
        s => Err(s),
    }
}

fn last_error() -> String {
    unsafe { std::ffi::CStr::from_ptr(ffi::mw_last_error()) }
        .to_string_lossy()
        .into_owned()
}

/// `mw_chain_fk` for the tip alone: no frames buffer (NULL, capacity 0) and
/// no `needed`.
///
/// # Safety
/// As `mw_chain_fk`: each pointer is NULL or valid for what it names (`q` for
/// `n_q` values, `tip` for 16).
unsafe fn fk_tip(h: *const ffi::MwChain, q: *const f64, n_q: usize, tip: *mut f64) -> MwStatus {
    unsafe {
        ffi::mw_chain_fk(
            h,
            q,
            n_q,
            tip,
            std::ptr::null_mut(),
            0,
            std::ptr::null_mut(),
        )
    }
}

#[test]
fn ffi_chain_fk_and_jacobian() {
    let mut rng = Rng(13);
    for conv in [Convention::Standard, Convention::Modified] {
        let mut c = random_chain(&mut rng, 5, conv);
        c.base = Matrix4::identity();
        c.tool = Matrix4::identity();
        let joints = mw_joints(&c);
        let code = match conv {
            Convention::Standard => ffi::MwDhConvention::MW_DH_STANDARD as u32,
            Convention::Modified => ffi::MwDhConvention::MW_DH_MODIFIED as u32,
        };
        let mut h = std::ptr::null_mut();
        assert_eq!(
            unsafe { ffi::mw_chain_new(joints.as_ptr(), 5, code, &mut h) },
            MwStatus::MW_OK
        );
        assert_eq!(chain_dof(h), Ok(5));
        let q = rng.vec(5, -1.0, 1.0);
        let mut tip = [0.0; 16];
        let mut frames = vec![0.0; 16 * 6];
        assert_eq!(
            unsafe {
                ffi::mw_chain_fk(
                    h,
                    q.as_ptr(),
                    5,
                    tip.as_mut_ptr(),
                    frames.as_mut_ptr(),
                    96,
                    std::ptr::null_mut(),
                )
            },
            MwStatus::MW_OK
        );
        let f = c.fk(&q).unwrap();
        for r in 0..4 {
            for col in 0..4 {
                assert_eq!(tip[4 * r + col], f[6][(r, col)]);
                for i in 0..6 {
                    assert_eq!(frames[16 * i + 4 * r + col], f[i][(r, col)]);
                }
            }
        }
        let mut jac = vec![0.0; 30];
        assert_eq!(
            unsafe {
                ffi::mw_chain_jacobian(h, q.as_ptr(), 5, jac.as_mut_ptr(), 30, std::ptr::null_mut())
            },
            MwStatus::MW_OK
        );
        let j = c.jacobian(&q).unwrap();
        for r in 0..6 {
            for col in 0..5 {
                assert_eq!(jac[5 * r + col], j[(r, col)]);
            }
        }
        // Frames are optional.
        assert_eq!(
            unsafe { fk_tip(h, q.as_ptr(), 5, tip.as_mut_ptr()) },
            MwStatus::MW_OK
        );
        unsafe { ffi::mw_chain_free(h) };
    }
}

#[test]
fn ffi_chain_refuses_bad_arguments_and_writes_nothing() {
    let c = puma();
    let joints = mw_joints(&c);
    let mut h = std::ptr::null_mut();
    assert_eq!(
        unsafe {
            ffi::mw_chain_new(
                joints.as_ptr(),
                6,
                ffi::MwDhConvention::MW_DH_STANDARD as u32,
                &mut h,
            )
        },
        MwStatus::MW_OK
    );
    let q = [0.1; 6];
    let mut tip = [7.0; 16];
    let mut frames = [7.0; 16 * 7];
    let mut jac = [7.0; 36];
    unsafe {
        assert_eq!(
            fk_tip(std::ptr::null(), q.as_ptr(), 6, tip.as_mut_ptr()),
            MwStatus::MW_ERR_NULL_POINTER
        );
        assert_eq!(
            fk_tip(h, std::ptr::null(), 6, tip.as_mut_ptr()),
            MwStatus::MW_ERR_NULL_POINTER
        );
        assert_eq!(
            fk_tip(h, q.as_ptr(), 6, std::ptr::null_mut()),
            MwStatus::MW_ERR_NULL_POINTER
        );
        assert_eq!(
            fk_tip(h, q.as_ptr(), 5, tip.as_mut_ptr()),
            MwStatus::MW_ERR_INVALID_ARGUMENT
        );
        assert!(last_error().contains("5 values"), "{}", last_error());
        assert_eq!(
            ffi::mw_chain_fk(
                h,
                q.as_ptr(),
                6,
                tip.as_mut_ptr(),
                frames.as_mut_ptr(),
                16 * 7 - 1,
                std::ptr::null_mut()
            ),
            MwStatus::MW_ERR_BUFFER_TOO_SMALL
        );
        assert_eq!(
            ffi::mw_chain_fk(
                h,
                q.as_ptr(),
                6,
                tip.as_mut_ptr(),
                std::ptr::null_mut(),
                16,
                std::ptr::null_mut()
            ),
            MwStatus::MW_ERR_NULL_POINTER
        );
        let nan_q = [0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0];
        assert_eq!(
            ffi::mw_chain_fk(
                h,
                nan_q.as_ptr(),
                6,
                tip.as_mut_ptr(),
                frames.as_mut_ptr(),
                112,
                std::ptr::null_mut()
            ),
            MwStatus::MW_ERR_INVALID_ARGUMENT
        );
        assert!(last_error().contains("q[2]"), "{}", last_error());
        assert_eq!(
            ffi::mw_chain_jacobian(h, q.as_ptr(), 6, jac.as_mut_ptr(), 35, std::ptr::null_mut()),
            MwStatus::MW_ERR_BUFFER_TOO_SMALL
        );
        assert_eq!(
            ffi::mw_chain_jacobian(h, q.as_ptr(), 7, jac.as_mut_ptr(), 36, std::ptr::null_mut()),
            MwStatus::MW_ERR_INVALID_ARGUMENT
        );
        assert_eq!(
            ffi::mw_chain_jacobian(
                h,
                q.as_ptr(),
                6,
                std::ptr::null_mut(),
                36,
                std::ptr::null_mut()
            ),
            MwStatus::MW_ERR_NULL_POINTER
        );
        assert_eq!(
            ffi::mw_chain_jacobian(
                std::ptr::null(),
                q.as_ptr(),
                6,
                jac.as_mut_ptr(),
                36,
                std::ptr::null_mut()
            ),
            MwStatus::MW_ERR_NULL_POINTER
        );
    }
    assert!(
        tip.iter().chain(&frames).chain(&jac).all(|&v| v == 7.0),
        "a failed call wrote"
    );
    // A successful call with a larger buffer succeeds and clears the message.
    assert_eq!(
        unsafe {
            ffi::mw_chain_jacobian(h, q.as_ptr(), 6, jac.as_mut_ptr(), 36, std::ptr::null_mut())
        },
        MwStatus::MW_OK
    );
    assert_eq!(last_error(), "");
    unsafe { ffi::mw_chain_free(h) };
    unsafe { ffi::mw_chain_free(std::ptr::null_mut()) };
    assert_eq!(
        chain_dof(std::ptr::null()),
        Err(MwStatus::MW_ERR_NULL_POINTER)
    );

    // mw_chain_new: NULL out, NULL joints, empty, bad enums, NaN limits.
    let mut h = std::ptr::null_mut();
    unsafe {
        assert_eq!(
            ffi::mw_chain_new(joints.as_ptr(), 6, 0, std::ptr::null_mut()),
            MwStatus::MW_ERR_NULL_POINTER
        );
        assert_eq!(
            ffi::mw_chain_new(std::ptr::null(), 6, 0, &mut h),
            MwStatus::MW_ERR_NULL_POINTER
        );
        assert_eq!(
            ffi::mw_chain_new(std::ptr::null(), 0, 0, &mut h),
            MwStatus::MW_ERR_INVALID_ARGUMENT
        );
        assert_eq!(
            ffi::mw_chain_new(joints.as_ptr(), 6, 2, &mut h),
            MwStatus::MW_ERR_INVALID_ARGUMENT
        );
        let mut bad = joints.clone();
        bad[3].kind = 9;
        assert_eq!(
            ffi::mw_chain_new(bad.as_ptr(), 6, 0, &mut h),
            MwStatus::MW_ERR_INVALID_ARGUMENT
        );
        assert!(
            last_error().contains("joints[3].kind = 9"),
            "{}",
            last_error()
        );
        let mut bad = joints.clone();
        bad[1].lower = f64::NAN;
        assert_eq!(
            ffi::mw_chain_new(bad.as_ptr(), 6, 0, &mut h),
            MwStatus::MW_ERR_INVALID_ARGUMENT
        );
        let mut bad = joints.clone();
        bad[1].lower = 1.0;
        bad[1].upper = -1.0;
        assert_eq!(
            ffi::mw_chain_new(bad.as_ptr(), 6, 0, &mut h),
            MwStatus::MW_ERR_INVALID_ARGUMENT
        );
        assert!(last_error().contains("joint 1"), "{}", last_error());
    }
    assert!(h.is_null(), "a failed mw_chain_new wrote out");
}

#[test]
fn ffi_chain_from_json() {
    let dir = tempfile::tempdir().unwrap();
    let dh = write_dh(dir.path());
    let path = std::ffi::CString::new(dh.to_str().unwrap()).unwrap();
    let mut h = std::ptr::null_mut();
    assert_eq!(
        unsafe { ffi::mw_chain_from_json(path.as_ptr(), &mut h) },
        MwStatus::MW_OK
    );
    assert_eq!(chain_dof(h), Ok(2));
    let q = [0.25, 0.5];
    let mut tip = [0.0; 16];
    assert_eq!(
        unsafe { fk_tip(h, q.as_ptr(), 2, tip.as_mut_ptr()) },
        MwStatus::MW_OK
    );
    assert_close(
        tip[3],
        30.0 * 0.25f64.cos() + 20.0 * 0.75f64.cos(),
        1e-12,
        "x",
    );
    unsafe { ffi::mw_chain_free(h) };

    let missing = std::ffi::CString::new(dir.path().join("nope.json").to_str().unwrap()).unwrap();
    let mut h = std::ptr::null_mut();
    unsafe {
        assert_eq!(
            ffi::mw_chain_from_json(missing.as_ptr(), &mut h),
            MwStatus::MW_ERR_IO
        );
        assert_eq!(
            ffi::mw_chain_from_json(std::ptr::null(), &mut h),
            MwStatus::MW_ERR_NULL_POINTER
        );
    }
    std::fs::write(
        dir.path().join("bad.json"),
        r#"{"joints": [{"type": "hinge"}]}"#,
    )
    .unwrap();
    let bad = std::ffi::CString::new(dir.path().join("bad.json").to_str().unwrap()).unwrap();
    assert_eq!(
        unsafe { ffi::mw_chain_from_json(bad.as_ptr(), &mut h) },
        MwStatus::MW_ERR_PARSE
    );
    assert!(last_error().contains("bad.json"), "{}", last_error());
    assert!(h.is_null());
}
