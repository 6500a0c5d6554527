//! The kinematics targets (`fuzz_rig`, `fuzz_dh`): rig and DH chain files,
//! forward kinematics (Eq 17-18), Jacobians (Eq 20), limits and bone
//! transforms, which must stay rigid and finite for moderate numbers.

use super::mesh::check_error;
use morphwatt::error::Error;

/// Below this magnitude (every number of a rig or DH file, every joint
/// variable) nothing in forward kinematics can overflow, so results must be
/// finite and transforms rigid.
const MODERATE: f64 = 1e6;

/// `n` joint variables from the fuzzer's bytes (`data[i]` as `i8` / 16, so
/// within about ±8 rad; cycling when `data` is shorter; 0 without data).
fn q_from_bytes(data: &[u8], n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| match data.len() {
            0 => 0.0,
            len => f64::from(data[(i * 7 + 3) % len] as i8) / 16.0,
        })
        .collect()
}

/// `m` is a rigid transform: finite, bottom row `0 0 0 1`, `R^T R = I` and
/// `det R = 1` to `tol`.
fn assert_rigid(m: &nalgebra::Matrix4<f64>, tol: f64, what: &str) {
    assert!(m.iter().all(|x| x.is_finite()), "{what} is not finite: {m}");
    let bottom = [m[(3, 0)], m[(3, 1)], m[(3, 2)], m[(3, 3)]];
    assert!(
        (bottom[0].abs() + bottom[1].abs() + bottom[2].abs() + (bottom[3] - 1.0).abs()) <= tol,
        "{what}: bottom row {bottom:?} is not 0 0 0 1: {m}"
    );
    let r = m.fixed_view::<3, 3>(0, 0).into_owned();
    let err = (r.transpose() * r - nalgebra::Matrix3::identity())
        .abs()
        .max();
    let det = r.determinant();
    assert!(
        err <= tol && (det - 1.0).abs() <= tol,
        "{what} is not rigid (|R^T R - I| = {err:e}, det R = {det}): {m}"
    );
}

/// The largest magnitude among the numbers of a chain (base, tool, joint
/// parameters).
fn chain_magnitude(c: &morphwatt::grasp::kinematics::Chain) -> f64 {
    let joints = c.joints.iter().flat_map(|j| [j.a, j.alpha, j.d, j.theta]);
    c.base
        .iter()
        .chain(c.tool.iter())
        .copied()
        .chain(joints)
        .fold(0.0f64, |m, x| m.max(x.abs()))
}

/// The `fuzz_rig` target: the bytes (lossily UTF-8) as a rig file,
/// `Rig::from_json`. Parsing may fail (a parse error names a line inside the
/// input), but must not panic. A parsed rig must be self-consistent: `dof`
/// joint names and limits, every finger a valid [`Chain`] (as
/// `Chain::validate` checks: finite parameters, ordered limits, a rigid base);
/// every preset reachable through `preset_at(name, t)` for t = 0, 0.5, 1 (0 at
/// t = 0, the preset at t = 1) and within the limits. For each preset at 0.5
/// and for joint angles from the input bytes, `check_angles(Clamp)` returns
/// angles inside every joint's limits (and leaves angles inside alone), and
/// `bone_transforms` of them gives one transform per bone, finite and rigid
/// (to 1e-6) when every number of the rig is below 1e6 in magnitude.
///
/// [`Chain`]: morphwatt::grasp::kinematics::Chain
pub fn run_rig(data: &[u8]) {
    use morphwatt::grasp::kinematics::LimitPolicy;
    use morphwatt::grasp::rig::Rig;
    let text = String::from_utf8_lossy(data);
    let rig = match Rig::from_json(&text, "<fuzz>") {
        Ok(r) => r,
        Err(e) => {
            assert!(
                matches!(e, Error::Parse { .. } | Error::InvalidArgument(_)),
                "unexpected rig error: {e}"
            );
            check_error(text.as_bytes(), &e);
            return;
        }
    };
    let dof = rig.dof();
    assert!(dof > 0, "a parsed rig has no joints");
    assert_eq!(rig.joint_names().len(), dof);
    let limits = rig.limits();
    assert_eq!(limits.len(), dof);
    assert_eq!(rig.bone_names().len(), rig.bone_count());
    // Every finger must be a valid chain (rigid base): asserted last, below, so
    // that the other invariants are exercised on such rigs too. The rigidity of
    // bone transforms presumes rigid bases.
    let invalid_chain = rig
        .fingers
        .iter()
        .find_map(|f| f.chain.validate().err().map(|e| (f.name.clone(), e)));
    let moderate = invalid_chain.is_none()
        && rig
            .fingers
            .iter()
            .map(|f| chain_magnitude(&f.chain))
            .fold(0.0f64, f64::max)
            <= MODERATE;
    let check_pose = |q: &[f64], what: &str| {
        let (c, clamped) = rig
            .check_angles(q, LimitPolicy::Clamp)
            .unwrap_or_else(|e| panic!("{what}: check_angles(Clamp) failed: {e}"));
        assert_eq!(c.len(), dof);
        for (i, (&v, [lo, hi])) in c.iter().zip(&limits).enumerate() {
            assert!(
                *lo <= v && v <= *hi,
                "{what}: joint {i} = {v} after clamping, outside [{lo}, {hi}]"
            );
            if !clamped.contains(&i) {
                assert_eq!(v, q[i], "{what}: joint {i} changed without being clamped");
            }
        }
        match rig.bone_transforms(&c) {
            Ok(t) => {
                assert_eq!(t.len(), rig.bone_count(), "{what}: one transform per bone");
                if moderate && c.iter().all(|v| v.abs() <= MODERATE) {
                    for (b, m) in t.iter().enumerate() {
                        assert_rigid(m, 1e-6, &format!("{what}: bone {b} transform"));
                    }
                }
            }
            // A singular rest frame cannot come from a valid (rigid) chain.
            Err(e) if invalid_chain.is_none() => {
                panic!("{what}: bone_transforms failed: {e}")
            }
            Err(_) => {}
        }
    };
    for name in rig.preset_names() {
        let at0 = rig.preset_at(name, 0.0).expect("a listed preset at t = 0");
        assert!(
            at0.iter().all(|&v| v == 0.0),
            "preset {name:?} at t = 0 is not rest"
        );
        let full = rig.preset(name).expect("a listed preset");
        assert_eq!(rig.preset_at(name, 1.0).expect("t = 1"), full);
        assert!(
            rig.check_angles(&full, LimitPolicy::Error).is_ok(),
            "preset {name:?} is outside the limits"
        );
        let half = rig.preset_at(name, 0.5).expect("t = 0.5");
        check_pose(&half, &format!("preset {name:?} at 0.5"));
    }
    check_pose(&q_from_bytes(data, dof), "angles from the input");
    assert!(rig.preset_at("\u{0}no such preset", 0.5).is_err());
    assert!(rig
        .check_angles(&vec![0.0; dof + 1], LimitPolicy::Clamp)
        .is_err());
    if let Some((name, e)) = invalid_chain {
        panic!("finger {name:?} of a parsed rig is not a valid chain: {e}");
    }
}

/// The `fuzz_dh` target: the bytes (lossily UTF-8) as a DH file,
/// `Chain::from_json`. Parsing may fail (a parse error names a line inside the
/// input), but must not panic. A parsed chain passes `Chain::validate`; at q = 0
/// and at q from the input bytes, `fk` gives n + 2 frames whose last is `tip`,
/// `jacobian` is 6 x n with zero angular rows for prismatic joints, and
/// `check_limits(Clamp)` stays inside the limits. When every number is below
/// 1e6 in magnitude, frames are finite and rigid (to 1e-6), the Jacobian is
/// finite and a revolute joint's angular column is a unit vector.
pub fn run_dh(data: &[u8]) {
    use morphwatt::grasp::kinematics::{Chain, JointType, LimitPolicy};
    let text = String::from_utf8_lossy(data);
    let chain = match Chain::from_json(&text) {
        Ok(c) => c,
        Err(e) => {
            assert!(
                matches!(e, Error::Parse { .. } | Error::InvalidArgument(_)),
                "unexpected DH error: {e}"
            );
            check_error(text.as_bytes(), &e);
            return;
        }
    };
    if let Err(e) = chain.validate() {
        panic!("a parsed chain does not validate: {e}");
    }
    let n = chain.dof();
    let moderate = chain_magnitude(&chain) <= MODERATE;
    for q in [vec![0.0; n], q_from_bytes(data, n)] {
        let frames = chain.fk(&q).expect("fk of a valid chain at finite q");
        assert_eq!(frames.len(), n + 2);
        let tip = chain.tip(&q).expect("tip");
        assert!(
            tip == frames[n + 1] || tip.iter().chain(frames[n + 1].iter()).any(|x| x.is_nan()),
            "tip differs from the last frame of fk"
        );
        let j = chain
            .jacobian(&q)
            .expect("jacobian of a valid chain at finite q");
        assert_eq!((j.nrows(), j.ncols()), (6, n));
        for (i, joint) in chain.joints.iter().enumerate() {
            if joint.kind == JointType::Prismatic {
                for r in 3..6 {
                    assert_eq!(j[(r, i)], 0.0, "prismatic joint {i}: angular row {r}");
                }
            }
        }
        if moderate {
            for (k, f) in frames.iter().enumerate() {
                assert_rigid(f, 1e-6, &format!("frame {k} at q = {q:?}"));
            }
            assert!(j.iter().all(|x| x.is_finite()), "Jacobian not finite: {j}");
            for (i, joint) in chain.joints.iter().enumerate() {
                if joint.kind == JointType::Revolute {
                    let w = (j[(3, i)].powi(2) + j[(4, i)].powi(2) + j[(5, i)].powi(2)).sqrt();
                    assert!((w - 1.0).abs() <= 1e-9, "revolute joint {i}: |axis| = {w}");
                }
            }
        }
        let (c, _) = chain
            .check_limits(&q, LimitPolicy::Clamp)
            .expect("check_limits of finite q");
        for (i, (v, joint)) in c.iter().zip(&chain.joints).enumerate() {
            if let Some([lo, hi]) = joint.limits {
                assert!(lo <= *v && *v <= hi, "joint {i} = {v} outside [{lo}, {hi}]");
            }
        }
    }
    assert!(chain.fk(&vec![0.0; n + 1]).is_err());
    let mut bad = vec![0.0; n];
    bad[n - 1] = f64::NAN;
    assert!(chain.fk(&bad).is_err() && chain.jacobian(&bad).is_err());
}
