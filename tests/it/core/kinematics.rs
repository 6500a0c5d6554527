//! grasp::kinematics (Eq 17-26): link transforms against products of elementary
//! transforms, the Jacobian against finite differences of FK, statics against
//! virtual work, the Puma 560 against published and closed-form values (and
//! against roboticstoolbox-python when it is installed), planar arms in closed
//! form, modified vs standard DH, the soft-finger grasp matrix and hand
//! Jacobian, limits and bad input (the `fk` CLI is in cli::kinematics, the C
//! ABI in ffi::kinematics).
//!
//! Where the expected values come from:
//! - Puma 560 at qz: the MATLAB Robotics Toolbox wiki, "Arm robot examples"
//!   (petercorke/robotics-toolbox-matlab), `p560.fkine([0 0 0 0 0 0])` printed
//!   as `[1 0 0 0.4521; 0 1 0 -0.15; 0 0 1 0.4318]` (4 significant digits).
//! - Puma 560 at qn: roboticstoolbox-python 1.5.0, `Puma560().fkine(qn)` (run
//!   while writing this test): position (0.596303148575, -0.15005,
//!   0.657475732342) with that model's pedestal d1 = 0.67183, i.e. z =
//!   -0.014354267658 for d1 = 0, and rotation [[0,0,1],[0,1,0],[-1,0,0]].
//! - Puma 560 at any q: the closed-form position derived by hand below
//!   (`puma_position`), and the rotation at qn derived by hand.
//! - Planar arms: x = sum l_k cos(q_1 + ... + q_k), y likewise, heading sum q.
//! - Grasp matrix: the force/moment definitions (moment = r x f) and the rank
//!   of 1, 2 and 3 soft contacts counted by hand.
//! - Random chains: roboticstoolbox-python's `DHRobot.fkine` / `jacob0` at run
//!   time when `$MORPHWATT_PYTHON` (default `python3`) imports it; otherwise
//!   that test says so on stderr and returns.

use crate::common::{assert_close, parse_error_line, Rng};
use morphwatt::error::Error;
use morphwatt::grasp::kinematics::{
    contact_frame, grasp_matrix, hand_jacobian, Chain, Contact, Convention, DhJoint, JointType,
    LimitPolicy,
};
use nalgebra::{DMatrix, Matrix3, Matrix4, Rotation3, Translation3, Unit, Vector3};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
use std::process::Command;

// ---------------------------------------------------------------- helpers --

/// A random rigid motion: a rotation of up to pi about a random axis, then a
/// translation of up to 0.5 along each axis.
fn rigid(rng: &mut Rng) -> Matrix4<f64> {
    let axis = Unit::new_normalize(Vector3::new(
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0) + 0.1,
    ));
    let r = Rotation3::from_axis_angle(&axis, rng.range(-PI, PI)).to_homogeneous();
    Translation3::new(
        rng.range(-0.5, 0.5),
        rng.range(-0.5, 0.5),
        rng.range(-0.5, 0.5),
    )
    .to_homogeneous()
        * r
}

fn joint(a: f64, alpha: f64, d: f64, theta: f64, kind: JointType) -> DhJoint {
    DhJoint {
        a,
        alpha,
        d,
        theta,
        kind,
        limits: None,
        name: None,
    }
}

fn rev(a: f64, alpha: f64, d: f64) -> DhJoint {
    joint(a, alpha, d, 0.0, JointType::Revolute)
}

/// Corke's standard-DH Puma 560 (no pedestal: d1 = 0).
pub(crate) fn puma() -> Chain {
    let a = [0.0, 0.4318, 0.0203, 0.0, 0.0, 0.0];
    let d = [0.0, 0.0, 0.15005, 0.4318, 0.0, 0.0];
    let alpha = [FRAC_PI_2, 0.0, -FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, 0.0];
    let joints = (0..6).map(|i| rev(a[i], alpha[i], d[i])).collect();
    Chain::new(joints, Convention::Standard).unwrap()
}

/// The Puma 560's tip position, derived by hand from Eq 17: the wrist frames
/// 4-6 share one origin, so p = A1 A2 A3 (0, 0, d4). With A3 (0,0,d4) =
/// (a3 c3 - d4 s3, a3 s3 + d4 c3, d3) in frame 2, then A2 and A1 (alpha1 =
/// pi/2, alpha2 = 0):
///   x = c1 (a2 c2 + a3 c23 - d4 s23) + d3 s1
///   y = s1 (a2 c2 + a3 c23 - d4 s23) - d3 c1
///   z = a2 s2 + a3 s23 + d4 c23
fn puma_position(q: &[f64]) -> [f64; 3] {
    let (a2, a3, d3, d4) = (0.4318, 0.0203, 0.15005, 0.4318);
    let (s1, c1) = q[0].sin_cos();
    let (s2, c2) = q[1].sin_cos();
    let (s23, c23) = (q[1] + q[2]).sin_cos();
    let r = a2 * c2 + a3 * c23 - d4 * s23;
    [
        c1 * r + d3 * s1,
        s1 * r - d3 * c1,
        a2 * s2 + a3 * s23 + d4 * c23,
    ]
}

/// A random chain of `n` joints (every third prismatic), link sizes ~0.1-0.4,
/// random base and tool.
pub(crate) fn random_chain(rng: &mut Rng, n: usize, convention: Convention) -> Chain {
    let joints = (0..n)
        .map(|i| {
            joint(
                rng.range(0.0, 0.4),
                rng.range(-PI, PI),
                rng.range(-0.2, 0.2),
                rng.range(-PI, PI),
                if i % 3 == 1 {
                    JointType::Prismatic
                } else {
                    JointType::Revolute
                },
            )
        })
        .collect();
    let mut c = Chain::new(joints, convention).unwrap();
    c.base = rigid(rng);
    c.tool = rigid(rng);
    c.validate().unwrap();
    c
}

fn pos(t: &Matrix4<f64>) -> Vector3<f64> {
    Vector3::new(t[(0, 3)], t[(1, 3)], t[(2, 3)])
}

fn rot(t: &Matrix4<f64>) -> Matrix3<f64> {
    t.fixed_view::<3, 3>(0, 0).into_owned()
}

fn vee(w: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)])
}

/// Central finite differences of FK: the 6 x n Jacobian of the tip position
/// and of the rotation, vee(dR/dq R^T).
fn fd_jacobian(c: &Chain, q: &[f64], h: f64) -> DMatrix<f64> {
    let n = q.len();
    let mut j = DMatrix::zeros(6, n);
    let r0 = rot(&c.tip(q).unwrap());
    for i in 0..n {
        let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
        qp[i] += h;
        qm[i] -= h;
        let (tp, tm) = (c.tip(&qp).unwrap(), c.tip(&qm).unwrap());
        let v = (pos(&tp) - pos(&tm)) / (2.0 * h);
        let w = vee(&((rot(&tp) - rot(&tm)) / (2.0 * h) * r0.transpose()));
        for r in 0..3 {
            j[(r, i)] = v[r];
            j[(r + 3, i)] = w[r];
        }
    }
    j
}

fn tx(a: f64) -> Matrix4<f64> {
    Translation3::new(a, 0.0, 0.0).to_homogeneous()
}
fn tz(d: f64) -> Matrix4<f64> {
    Translation3::new(0.0, 0.0, d).to_homogeneous()
}
fn rx(a: f64) -> Matrix4<f64> {
    Rotation3::from_axis_angle(&Vector3::x_axis(), a).to_homogeneous()
}
fn rz(a: f64) -> Matrix4<f64> {
    Rotation3::from_axis_angle(&Vector3::z_axis(), a).to_homogeneous()
}

// ------------------------------------------------------------ Eq 17 - 18 --

#[test]
fn link_transforms_equal_products_of_elementary_transforms() {
    let mut rng = Rng(1);
    for conv in [Convention::Standard, Convention::Modified] {
        let c = random_chain(&mut rng, 9, conv);
        for (i, j) in c.joints.iter().enumerate() {
            let q = rng.range(-2.0, 2.0);
            let (th, d) = match j.kind {
                JointType::Revolute => (j.theta + q, j.d),
                JointType::Prismatic => (j.theta, j.d + q),
            };
            let want = match conv {
                Convention::Standard => rz(th) * tz(d) * tx(j.a) * rx(j.alpha),
                Convention::Modified => rx(j.alpha) * tx(j.a) * rz(th) * tz(d),
            };
            let got = c.link_transform(i, q);
            assert!((got - want).amax() < 1e-14, "{conv:?} joint {i}");
        }
    }
}

#[test]
fn fk_returns_base_every_frame_and_the_tip() {
    let mut rng = Rng(2);
    let c = random_chain(&mut rng, 5, Convention::Standard);
    let q = rng.vec(5, -1.0, 1.0);
    let f = c.fk(&q).unwrap();
    assert_eq!(f.len(), 5 + 2);
    assert!((f[0] - c.base).amax() < 1e-15);
    let mut t = c.base;
    for i in 0..5 {
        t *= c.link_transform(i, q[i]);
        assert!((f[i + 1] - t).amax() < 1e-14, "frame {}", i + 1);
    }
    assert!((f[6] - t * c.tool).amax() < 1e-14);
    assert!((c.tip(&q).unwrap() - f[6]).amax() < 1e-15);
    // fk_into reuses the buffer: same values, and its capacity is not grown.
    let mut buf = Vec::with_capacity(7);
    let ptr = buf.as_ptr();
    for _ in 0..3 {
        c.fk_into(&q, &mut buf).unwrap();
    }
    assert_eq!(buf, f);
    assert_eq!(buf.as_ptr(), ptr, "fk_into reallocated");
}

#[test]
fn puma560_at_qz_matches_the_toolbox_printout() {
    let t = puma().tip(&[0.0; 6]).unwrap();
    #[rustfmt::skip]
    let printed = [
        1.0, 0.0, 0.0, 0.4521,
        0.0, 1.0, 0.0, -0.15,
        0.0, 0.0, 1.0, 0.4318,
        0.0, 0.0, 0.0, 1.0,
    ];
    for r in 0..4 {
        for c in 0..4 {
            // 4 significant digits as printed (-0.15005 shows as -0.15).
            assert_close(t[(r, c)], printed[4 * r + c], 6e-5, &format!("T[{r}][{c}]"));
        }
    }
}

#[test]
fn puma560_at_qn_matches_rtb_and_the_hand_derivation() {
    let qn = [0.0, FRAC_PI_4, PI, 0.0, FRAC_PI_4, 0.0];
    let t = puma().tip(&qn).unwrap();
    // roboticstoolbox-python 1.5.0 (pedestal removed, see the file comment).
    let rtb = [0.596303148575, -0.15005, 0.657475732342 - 0.67183];
    for k in 0..3 {
        assert_close(t[(k, 3)], rtb[k], 1e-11, &format!("p[{k}]"));
    }
    // By hand: R = Rx(pi/2) Rz(q2+q3) Rx(-pi/2) . Rx(pi/2) Rz(q5) Rx(-pi/2)
    // = Rx(pi/2) Rz(3pi/2) Rx(-pi/2), a turn of 3pi/2 about Rx(pi/2) z = -y,
    // i.e. Ry(pi/2) = [[0,0,1],[0,1,0],[-1,0,0]].
    let want = Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0);
    assert!((rot(&t) - want).amax() < 1e-15 * 10.0);
}

#[test]
fn puma560_position_matches_the_closed_form_on_random_q() {
    let c = puma();
    let mut rng = Rng(3);
    for _ in 0..200 {
        let q = rng.vec(6, -PI, PI);
        let p = pos(&c.tip(&q).unwrap());
        let want = puma_position(&q);
        for k in 0..3 {
            assert_close(p[k], want[k], 1e-14, &format!("p[{k}] at {q:?}"));
        }
    }
}

#[test]
fn planar_three_link_arm_in_closed_form() {
    let l = [0.7, 0.45, 0.2];
    let c = Chain::new(
        l.iter().map(|&a| rev(a, 0.0, 0.0)).collect(),
        Convention::Standard,
    )
    .unwrap();
    let mut rng = Rng(4);
    for _ in 0..100 {
        let q = rng.vec(3, -PI, PI);
        let t = c.tip(&q).unwrap();
        let phi = [q[0], q[0] + q[1], q[0] + q[1] + q[2]];
        let x: f64 = (0..3).map(|k| l[k] * phi[k].cos()).sum();
        let y: f64 = (0..3).map(|k| l[k] * phi[k].sin()).sum();
        assert_close(t[(0, 3)], x, 1e-14, "x");
        assert_close(t[(1, 3)], y, 1e-14, "y");
        assert_close(t[(2, 3)], 0.0, 1e-15, "z");
        assert_close(t[(0, 0)], phi[2].cos(), 1e-14, "heading cos");
        assert_close(t[(1, 0)], phi[2].sin(), 1e-14, "heading sin");
        // Column i: d(x, y)/dq_i = (-sum_{k>=i} l_k s_k, sum_{k>=i} l_k c_k),
        // angular (0, 0, 1).
        let j = c.jacobian(&q).unwrap();
        for i in 0..3 {
            let dx: f64 = (i..3).map(|k| -l[k] * phi[k].sin()).sum();
            let dy: f64 = (i..3).map(|k| l[k] * phi[k].cos()).sum();
            let want = [dx, dy, 0.0, 0.0, 0.0, 1.0];
            for r in 0..6 {
                assert_close(j[(r, i)], want[r], 1e-14, &format!("J[{r}][{i}]"));
            }
        }
    }
}

#[test]
fn modified_dh_of_the_same_arm_gives_the_same_tip_and_jacobian() {
    // Standard: prod Rz(th_i) Tz(d_i) Tx(a_i) Rx(al_i). Since Tx and Rx
    // commute, regroup as Rz(th_1)Tz(d_1) . [Rx(al_1)Tx(a_1) Rz(th_2)Tz(d_2)]
    // ... Tx(a_n)Rx(al_n): modified joint i takes (a_{i-1}, al_{i-1}) with
    // a_0 = al_0 = 0, and the tool gains Tx(a_n) Rx(al_n).
    let mut rng = Rng(5);
    for n in [1, 3, 6, 10] {
        let std = random_chain(&mut rng, n, Convention::Standard);
        let mut joints = Vec::new();
        for i in 0..n {
            let (a, al) = if i == 0 {
                (0.0, 0.0)
            } else {
                (std.joints[i - 1].a, std.joints[i - 1].alpha)
            };
            let s = &std.joints[i];
            joints.push(joint(a, al, s.d, s.theta, s.kind));
        }
        let mut m = Chain::new(joints, Convention::Modified).unwrap();
        let last = &std.joints[n - 1];
        m.base = std.base;
        m.tool = tx(last.a) * rx(last.alpha) * std.tool;
        for _ in 0..10 {
            let q = rng.vec(n, -2.0, 2.0);
            let (ts, tm) = (std.tip(&q).unwrap(), m.tip(&q).unwrap());
            assert!((ts - tm).amax() < 1e-13, "n = {n}: tips differ");
            let (js, jm) = (std.jacobian(&q).unwrap(), m.jacobian(&q).unwrap());
            assert!((js - jm).amax() < 1e-13, "n = {n}: Jacobians differ");
        }
    }
}

// ------------------------------------------------------------ Eq 19 - 21 --

#[test]
fn jacobian_matches_finite_differences_of_fk() {
    let mut rng = Rng(6);
    let mut chains = vec![puma()];
    for (n, conv) in [
        (4, Convention::Standard),
        (7, Convention::Standard),
        (4, Convention::Modified),
        (7, Convention::Modified),
        (20, Convention::Standard),
        (20, Convention::Modified),
    ] {
        chains.push(random_chain(&mut rng, n, conv));
    }
    assert!(chains
        .iter()
        .any(|c| c.joints.iter().any(|j| j.kind == JointType::Prismatic)));
    for (k, c) in chains.iter().enumerate() {
        for _ in 0..10 {
            let q = rng.vec(c.dof(), -PI, PI);
            let j = c.jacobian(&q).unwrap();
            let fd = fd_jacobian(c, &q, 1e-5);
            let err = (&j - &fd).amax();
            assert!(
                err < 1e-7,
                "chain {k} ({:?}): |J - FD| = {err:.3e}",
                c.convention
            );
            // The allocation-free form agrees.
            let mut frames = Vec::new();
            let mut out = vec![0.0; 6 * c.dof()];
            c.jacobian_into(&q, &mut frames, &mut out).unwrap();
            assert_eq!(DMatrix::from_row_slice(6, c.dof(), &out), j);
        }
    }
}

#[test]
fn torques_do_the_same_virtual_work_as_the_wrench() {
    // tau . dq = F . (dp, dphi) for small dq, with dp and dphi taken from FK.
    let mut rng = Rng(7);
    for conv in [Convention::Standard, Convention::Modified] {
        let c = random_chain(&mut rng, 8, conv);
        for _ in 0..10 {
            let q = rng.vec(8, -PI, PI);
            let w: Vec<f64> = rng.vec(6, -10.0, 10.0);
            let wrench = [w[0], w[1], w[2], w[3], w[4], w[5]];
            let tau = c.torques(&q, wrench).unwrap();
            let dir = rng.vec(8, -1.0, 1.0);
            // Central: dx = x(q + eps dir) - x(q - eps dir) = 2 eps J dir + O(eps^3).
            let eps = 1e-5;
            let step =
                |s: f64| -> Vec<f64> { q.iter().zip(&dir).map(|(a, b)| a + s * eps * b).collect() };
            let (t0, t1) = (c.tip(&step(-1.0)).unwrap(), c.tip(&step(1.0)).unwrap());
            let dp = pos(&t1) - pos(&t0);
            // The small rotation from t0 to t1: R = I + [dphi]x + O(eps^2), and
            // vee of its skew part is dphi to O(|dphi|^3) (an acos-based
            // axis-angle would lose half the digits at this size).
            let r = rot(&t1) * rot(&t0).transpose();
            let dphi = vee(&((r - r.transpose()) / 2.0));
            let work_f =
                Vector3::new(w[0], w[1], w[2]).dot(&dp) + Vector3::new(w[3], w[4], w[5]).dot(&dphi);
            let work_q: f64 = tau.iter().zip(&dir).map(|(t, d)| t * 2.0 * eps * d).sum();
            assert!(
                (work_f - work_q).abs() < 1e-12,
                "{conv:?}: F.dx = {work_f:e}, tau.dq = {work_q:e}"
            );
        }
    }
}

#[test]
fn planar_torques_are_the_moments_of_the_tip_force_about_each_joint() {
    let (l1, l2) = (0.3, 0.25);
    let c = Chain::new(
        vec![rev(l1, 0.0, 0.0), rev(l2, 0.0, 0.0)],
        Convention::Standard,
    )
    .unwrap();
    let q = [0.4, -1.1];
    let (fx, fy) = (2.0, -3.0);
    let tau = c.torques(&q, [fx, fy, 0.0, 0.0, 0.0, 0.5]).unwrap();
    let (x1, y1) = (l1 * q[0].cos(), l1 * q[0].sin());
    let (x, y) = (x1 + l2 * (q[0] + q[1]).cos(), y1 + l2 * (q[0] + q[1]).sin());
    // Moment about z of the force at (x, y) about the joint, plus the couple.
    assert_close(tau[0], x * fy - y * fx + 0.5, 1e-14, "tau1");
    assert_close(tau[1], (x - x1) * fy - (y - y1) * fx + 0.5, 1e-14, "tau2");
}

// ------------------------------------------------ roboticstoolbox-python --

const RTB_SCRIPT: &str = r#"
import json, sys
import numpy as np
from roboticstoolbox import DHRobot, RevoluteDH, PrismaticDH, RevoluteMDH, PrismaticMDH
from spatialmath import SE3
doc = json.load(sys.stdin)
out = []
for case in doc:
    c = case["chain"]
    mdh = c.get("convention", "standard") == "modified"
    links = []
    for j in c["joints"]:
        if j["type"] == "revolute":
            L = RevoluteMDH if mdh else RevoluteDH
            links.append(L(a=j["a"], alpha=j["alpha"], d=j["d"], offset=j["theta"]))
        else:
            L = PrismaticMDH if mdh else PrismaticDH
            links.append(L(a=j["a"], alpha=j["alpha"], theta=j["theta"], offset=j["d"]))
    r = DHRobot(links)
    r.base = SE3(np.array(c["base"]).reshape(4, 4), check=False)
    r.tool = SE3(np.array(c["tool"]).reshape(4, 4), check=False)
    res = []
    for q in case["q"]:
        res.append({"tip": r.fkine(q).A.tolist(), "jacob0": r.jacob0(q).tolist()})
    out.append(res)
json.dump(out, sys.stdout)
"#;

fn chain_json(c: &Chain) -> serde_json::Value {
    let rm = |m: &Matrix4<f64>| -> Vec<f64> { m.transpose().as_slice().to_vec() };
    serde_json::json!({
        "joints": c.joints,
        "convention": c.convention,
        "base": rm(&c.base),
        "tool": rm(&c.tool),
    })
}

#[test]
fn random_chains_match_roboticstoolbox_python() {
    let python = std::env::var("MORPHWATT_PYTHON").unwrap_or_else(|_| "python3".into());
    let probe = Command::new(&python)
        .args(["-c", "import roboticstoolbox"])
        .output();
    if !probe.is_ok_and(|o| o.status.success()) {
        eprintln!(
            "SKIPPED random_chains_match_roboticstoolbox_python: `{python}` cannot import \
             roboticstoolbox (pip install roboticstoolbox-python, or set MORPHWATT_PYTHON \
             to a Python that has it)"
        );
        return;
    }
    let mut rng = Rng(8);
    let mut chains = vec![puma()];
    for (n, conv) in [
        (5, Convention::Standard),
        (5, Convention::Modified),
        (12, Convention::Standard),
        (12, Convention::Modified),
    ] {
        chains.push(random_chain(&mut rng, n, conv));
    }
    let qs: Vec<Vec<Vec<f64>>> = chains
        .iter()
        .map(|c| (0..5).map(|_| rng.vec(c.dof(), -PI, PI)).collect())
        .collect();
    let input: Vec<serde_json::Value> = chains
        .iter()
        .zip(&qs)
        .map(|(c, q)| serde_json::json!({"chain": chain_json(c), "q": q}))
        .collect();
    let mut child = Command::new(&python)
        .args(["-c", RTB_SCRIPT])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    serde_json::to_writer(child.stdin.take().unwrap(), &input).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "rtb script failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let res: Vec<Vec<serde_json::Value>> = serde_json::from_slice(&out.stdout).unwrap();
    let mut compared = 0;
    for (k, (c, q)) in chains.iter().zip(&qs).enumerate() {
        for (s, q) in q.iter().enumerate() {
            let tip = c.tip(q).unwrap();
            let jac = c.jacobian(q).unwrap();
            let rt: Vec<Vec<f64>> = serde_json::from_value(res[k][s]["tip"].clone()).unwrap();
            let rj: Vec<Vec<f64>> = serde_json::from_value(res[k][s]["jacob0"].clone()).unwrap();
            for r in 0..4 {
                for col in 0..4 {
                    assert_close(tip[(r, col)], rt[r][col], 1e-12, &format!("chain {k} tip"));
                }
            }
            for r in 0..6 {
                for col in 0..c.dof() {
                    assert_close(jac[(r, col)], rj[r][col], 1e-12, &format!("chain {k} J"));
                }
            }
            compared += 1;
        }
    }
    assert_eq!(compared, 25);
}

// ------------------------------------------------------------ Eq 22 - 26 --

fn rank(m: &DMatrix<f64>) -> usize {
    let s = m.clone().svd(false, false).singular_values;
    let tol = 1e-10 * s.max();
    s.iter().filter(|&&v| v > tol).count()
}

/// A contact force given as a world force `f` and normal torque `m`, in the
/// contact's own coordinates [f_t1, f_t2, f_n, m_n].
fn local_force(normal: [f64; 3], f: Vector3<f64>, m: f64) -> [f64; 4] {
    let r = contact_frame(normal).unwrap();
    let l = r.transpose() * f;
    [l[0], l[1], l[2], m]
}

/// A point uniform in the cube [-1, 1)^3 (also a random, unnormalised normal).
fn in_cube(rng: &mut Rng) -> [f64; 3] {
    [
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
    ]
}

/// `n` contacts, each at a point of [-1, 1)^3 with a normal drawn from the
/// same cube (position first, then normal, from `rng`).
fn random_contacts(rng: &mut Rng, n: usize) -> Vec<Contact> {
    (0..n)
        .map(|_| Contact {
            position: in_cube(rng),
            normal: in_cube(rng),
        })
        .collect()
}

#[test]
fn contact_frames_are_right_handed_with_z_the_unit_normal() {
    let mut rng = Rng(9);
    let mut normals = vec![
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
        [1.0, 0.0, 0.0],
        [0.0, -3.0, 0.0],
    ];
    normals.extend((0..50).map(|_| in_cube(&mut rng)));
    for n in normals {
        let r = contact_frame(n).unwrap();
        assert!((r.transpose() * r - Matrix3::identity()).amax() < 1e-14);
        assert_close(r.determinant(), 1.0, 1e-14, "det");
        let u = Vector3::from(n).normalize();
        assert!((r.column(2) - u).amax() < 1e-15);
    }
    assert!(contact_frame([0.0, 0.0, 0.0]).is_err());
    assert!(contact_frame([f64::NAN, 0.0, 1.0]).is_err());
}

#[test]
fn grasp_matrix_maps_contact_forces_to_the_object_wrench() {
    // F_o = sum_i [f_i; (p_i - o) x f_i + m_i n_i], forces and moments in world.
    let mut rng = Rng(10);
    let o = [0.1, -0.2, 0.05];
    let contacts = random_contacts(&mut rng, 3);
    let g = grasp_matrix(&contacts, o).unwrap();
    assert_eq!(g.shape(), (6, 12));
    let mut fc = Vec::new();
    let (mut force, mut moment) = (Vector3::zeros(), Vector3::zeros());
    for c in &contacts {
        let f = Vector3::new(
            rng.range(-5.0, 5.0),
            rng.range(-5.0, 5.0),
            rng.range(-5.0, 5.0),
        );
        let m = rng.range(-1.0, 1.0);
        fc.extend(local_force(c.normal, f, m));
        let r = Vector3::from(c.position) - Vector3::from(o);
        force += f;
        moment += r.cross(&f) + m * Vector3::from(c.normal).normalize();
    }
    let fo = &g * nalgebra::DVector::from_vec(fc);
    for k in 0..3 {
        assert_close(fo[k], force[k], 1e-13, "force");
        assert_close(fo[k + 3], moment[k], 1e-13, "moment");
    }
}

#[test]
fn opposed_soft_contacts_on_a_sphere_squeeze_to_zero_wrench() {
    let (o, r) = (Vector3::new(0.1, -0.2, 0.05), 0.03);
    let p1 = o + Vector3::new(r, 0.0, 0.0);
    let p2 = o - Vector3::new(r, 0.0, 0.0);
    let contacts = [
        Contact {
            position: p1.into(),
            normal: [-1.0, 0.0, 0.0],
        },
        Contact {
            position: p2.into(),
            normal: [1.0, 0.0, 0.0],
        },
    ];
    let g = grasp_matrix(&contacts, o.into()).unwrap();
    assert_eq!(g.shape(), (6, 8));
    // Equal and opposite normal forces (a squeeze), and equal torques about
    // the two opposite normals: both internal, zero net wrench.
    for fc in [
        [0.0, 0.0, 4.0, 0.0, 0.0, 0.0, 4.0, 0.0],
        [0.0, 0.0, 0.0, 0.7, 0.0, 0.0, 0.0, 0.7],
    ] {
        let w = &g * nalgebra::DVector::from_row_slice(&fc);
        assert!(w.amax() < 1e-15, "internal force {fc:?} gives {w}");
    }
    // One-sided push is not internal: net force 4 along -x.
    let w = &g * nalgebra::DVector::from_row_slice(&[0.0, 0.0, 4.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert_close(w[0], -4.0, 1e-15, "push");
    // By hand: f1 + f2 spans 3 forces, (p1 - o) x (f1 - f2) the 2 moments
    // normal to x, the soft torques the moment about x: rank 6, and the
    // 2-dimensional null space is the squeeze and the twist above.
    assert_eq!(rank(&g), 6);
    // One soft contact: 3 forces and 1 torque, independent: rank 4.
    assert_eq!(rank(&grasp_matrix(&contacts[..1], o.into()).unwrap()), 4);
    // Three soft contacts around the equator: rank 6 (null space 12 - 6 = 6).
    let three: Vec<Contact> = (0..3)
        .map(|k| {
            let a = 2.0 * PI * k as f64 / 3.0;
            let u = Vector3::new(a.cos(), a.sin(), 0.0);
            Contact {
                position: (o + r * u).into(),
                normal: (-u).into(),
            }
        })
        .collect();
    let g3 = grasp_matrix(&three, o.into()).unwrap();
    assert_eq!(g3.shape(), (6, 12));
    assert_eq!(rank(&g3), 6);
}

#[test]
fn grasp_matrix_transpose_gives_contact_point_velocities() {
    // Eq 25: G^T u = [R_i^T (v_o + w x (p_i - o)); n_i . w] per contact.
    let mut rng = Rng(11);
    let o = [0.3, 0.1, -0.2];
    let contacts = random_contacts(&mut rng, 4);
    let g = grasp_matrix(&contacts, o).unwrap();
    let u = rng.vec(6, -1.0, 1.0);
    let xdot = g.transpose() * nalgebra::DVector::from_vec(u.clone());
    let (v, w) = (
        Vector3::new(u[0], u[1], u[2]),
        Vector3::new(u[3], u[4], u[5]),
    );
    for (k, c) in contacts.iter().enumerate() {
        let r = contact_frame(c.normal).unwrap();
        let vp = r.transpose() * (v + w.cross(&(Vector3::from(c.position) - Vector3::from(o))));
        for i in 0..3 {
            assert_close(xdot[4 * k + i], vp[i], 1e-14, "contact velocity");
        }
        assert_close(
            xdot[4 * k + 3],
            Vector3::from(c.normal).normalize().dot(&w),
            1e-14,
            "spin",
        );
    }
}

#[test]
fn hand_jacobian_is_block_diagonal_and_matches_finite_differences() {
    let mut rng = Rng(12);
    let f1 = random_chain(&mut rng, 3, Convention::Standard);
    let f2 = random_chain(&mut rng, 4, Convention::Modified);
    let q1 = rng.vec(3, -1.0, 1.0);
    let q2 = rng.vec(4, -1.0, 1.0);
    // Contacts near (not at) each tip, fixed to the distal link.
    let offsets = [
        Vector3::new(0.01, -0.02, 0.005),
        Vector3::new(-0.015, 0.0, 0.02),
    ];
    let fingers: [(&Chain, &[f64]); 2] = [(&f1, &q1), (&f2, &q2)];
    let contacts: Vec<Contact> = fingers
        .iter()
        .zip(&offsets)
        .map(|((c, q), off)| Contact {
            position: (pos(&c.tip(q).unwrap()) + off).into(),
            normal: in_cube(&mut rng),
        })
        .collect();
    let h = hand_jacobian(&fingers, &contacts).unwrap();
    assert_eq!(h.shape(), (8, 7));
    assert!(
        h.view((0, 3), (4, 4)).iter().all(|&v| v == 0.0),
        "block (0, 1)"
    );
    assert!(
        h.view((4, 0), (4, 3)).iter().all(|&v| v == 0.0),
        "block (1, 0)"
    );
    let (mut row, mut col) = (0, 0);
    for (k, ((c, q), ct)) in fingers.iter().zip(&contacts).enumerate() {
        let n = c.dof();
        let t0 = c.tip(q).unwrap();
        let local = t0.try_inverse().unwrap() * Vector3::from(ct.position).push(1.0);
        let r = contact_frame(ct.normal).unwrap();
        let nrm = r.column(2).into_owned();
        let eps = 1e-5;
        for i in 0..n {
            let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
            qp[i] += eps;
            qm[i] -= eps;
            let (tp, tm) = (c.tip(&qp).unwrap(), c.tip(&qm).unwrap());
            let v = ((tp - tm) * local).xyz() / (2.0 * eps);
            let w = vee(&((rot(&tp) - rot(&tm)) / (2.0 * eps) * rot(&t0).transpose()));
            let want = r.transpose() * v;
            for j in 0..3 {
                assert_close(
                    h[(row + j, col + i)],
                    want[j],
                    1e-8,
                    &format!("finger {k} v"),
                );
            }
            assert_close(
                h[(row + 3, col + i)],
                nrm.dot(&w),
                1e-8,
                &format!("finger {k} w_n"),
            );
        }
        row += 4;
        col += n;
    }
    // Duality: H^T F_c equals each finger's J^T of the equivalent tip wrench.
    let fc: Vec<f64> = rng.vec(8, -3.0, 3.0);
    let tau = h.transpose() * nalgebra::DVector::from_vec(fc.clone());
    let mut col = 0;
    for (k, ((c, q), ct)) in fingers.iter().zip(&contacts).enumerate() {
        let r = contact_frame(ct.normal).unwrap();
        let f = r * Vector3::new(fc[4 * k], fc[4 * k + 1], fc[4 * k + 2]);
        let arm = Vector3::from(ct.position) - pos(&c.tip(q).unwrap());
        let m = arm.cross(&f) + fc[4 * k + 3] * r.column(2);
        let t = c.torques(q, [f[0], f[1], f[2], m[0], m[1], m[2]]).unwrap();
        for (i, ti) in t.iter().enumerate() {
            assert_close(tau[col + i], *ti, 1e-12, "duality");
        }
        col += c.dof();
    }
}

#[test]
fn grasp_and_hand_jacobian_refuse_bad_input() {
    let c = Contact {
        position: [0.0; 3],
        normal: [0.0, 0.0, 1.0],
    };
    assert!(grasp_matrix(&[], [0.0; 3]).is_err());
    let bad = Contact {
        normal: [0.0; 3],
        ..c
    };
    let e = grasp_matrix(&[c, bad], [0.0; 3]).unwrap_err().to_string();
    assert!(e.contains("contacts[1]"), "{e}");
    let nan = Contact {
        position: [0.0, f64::NAN, 0.0],
        ..c
    };
    assert!(grasp_matrix(&[nan], [0.0; 3]).is_err());
    let f = puma();
    let q = [0.0; 6];
    assert!(hand_jacobian(&[], &[]).is_err());
    assert!(hand_jacobian(&[(&f, &q)], &[c, c]).is_err());
    let e = hand_jacobian(&[(&f, &q), (&f, &q[..5])], &[c, c])
        .unwrap_err()
        .to_string();
    assert!(e.contains("finger 1") && e.contains("5 values"), "{e}");
}

// ---------------------------------------------------- limits, bad input --

#[test]
fn limits_clamp_or_fail_naming_the_joint() {
    let mut j = vec![rev(0.1, 0.0, 0.0), rev(0.1, 0.0, 0.0), rev(0.1, 0.0, 0.0)];
    j[0].limits = Some([-1.0, 1.0]);
    j[2].limits = Some([-0.5, 0.25]);
    j[2].name = Some("dip".into());
    let c = Chain::new(j, Convention::Standard).unwrap();
    let (q, clamped) = c
        .check_limits(&[0.5, 9.0, -0.7], LimitPolicy::Clamp)
        .unwrap();
    assert_eq!(q, vec![0.5, 9.0, -0.5]);
    assert_eq!(clamped, vec![2]);
    let (q, clamped) = c
        .check_limits(&[1.5, -9.0, 0.3], LimitPolicy::Clamp)
        .unwrap();
    assert_eq!(q, vec![1.0, -9.0, 0.25]);
    assert_eq!(clamped, vec![0, 2]);
    let (q, clamped) = c
        .check_limits(&[1.0, 0.0, -0.5], LimitPolicy::Error)
        .unwrap();
    assert_eq!(
        (q, clamped),
        (vec![1.0, 0.0, -0.5], vec![]),
        "limits are inclusive"
    );
    let e = c
        .check_limits(&[0.0, 0.0, 0.3], LimitPolicy::Error)
        .unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, Error::InvalidArgument(_)));
    for needle in ["joint 2", "dip", "0.3", "-0.5", "0.25"] {
        assert!(msg.contains(needle), "{msg:?} lacks {needle}");
    }
}

#[test]
fn bad_joint_values_are_refused() {
    let c = puma();
    let e = c.fk(&[0.0; 5]).unwrap_err().to_string();
    assert!(e.contains("5 values") && e.contains("6 joints"), "{e}");
    assert!(c.jacobian(&[0.0; 7]).is_err());
    assert!(c.tip(&[]).is_err());
    let e = c
        .tip(&[0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("q[1]") && e.contains("NaN"), "{e}");
    assert!(c.fk(&[f64::INFINITY, 0.0, 0.0, 0.0, 0.0, 0.0]).is_err());
    assert!(c
        .torques(&[0.0; 6], [0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0])
        .is_err());
    let mut frames = Vec::new();
    let mut small = [0.0; 35];
    assert!(matches!(
        c.jacobian_into(&[0.0; 6], &mut frames, &mut small),
        Err(Error::BufferTooSmall {
            needed: 36,
            given: 35
        })
    ));
    assert!(small.iter().all(|&v| v == 0.0));
}

#[test]
fn bad_chains_are_refused() {
    assert!(Chain::new(vec![], Convention::Standard)
        .unwrap_err()
        .to_string()
        .contains("no joints"));
    let mut j = rev(0.1, 0.0, 0.0);
    j.a = f64::NAN;
    let e = Chain::new(vec![rev(0.1, 0.0, 0.0), j.clone()], Convention::Standard)
        .unwrap_err()
        .to_string();
    assert!(e.contains("joint 1") && e.contains("a = NaN"), "{e}");
    j.a = 0.1;
    j.limits = Some([1.0, -1.0]);
    assert!(Chain::new(vec![j.clone()], Convention::Standard).is_err());
    j.limits = Some([f64::NAN, 1.0]);
    assert!(Chain::new(vec![j.clone()], Convention::Standard).is_err());
    j.limits = Some([f64::NEG_INFINITY, 1.0]);
    assert!(Chain::new(vec![j], Convention::Standard).is_ok());
    let mut c = puma();
    c.tool[(0, 0)] = 2.0;
    assert!(c.validate().unwrap_err().to_string().contains("tool"));
}

fn parse_err(text: &str) -> (usize, String) {
    parse_error_line(Chain::from_json(text))
}

#[test]
fn dh_json_round_trip_and_malformed_files() {
    let text = r#"{
  "convention": "modified",
  "joints": [
    {"a": 0, "alpha": 0, "d": 0.1, "theta": 0, "type": "revolute", "limits": [-1, 1], "name": "mcp"},
    {"a": 0.05, "alpha": 1.5707963267948966, "d": 0, "theta": 0.2, "type": "prismatic"}
  ],
  "base": [1,0,0,0.5, 0,1,0,0, 0,0,1,0, 0,0,0,1],
  "tool": [0,-1,0,0, 1,0,0,0, 0,0,1,0.02, 0,0,0,1]
}"#;
    let c = Chain::from_json(text).unwrap();
    assert_eq!(c.dof(), 2);
    assert_eq!(c.convention, Convention::Modified);
    assert_eq!(c.joints[0].limits, Some([-1.0, 1.0]));
    assert_eq!(c.joints[0].name.as_deref(), Some("mcp"));
    assert_eq!(c.joints[1].kind, JointType::Prismatic);
    assert_eq!(c.base[(0, 3)], 0.5);
    assert_eq!(
        (c.tool[(0, 1)], c.tool[(1, 0)], c.tool[(2, 3)]),
        (-1.0, 1.0, 0.02)
    );
    // Defaults: standard, identity base and tool.
    let c = Chain::from_json(r#"{"joints":[{"a":1,"alpha":0,"d":0,"theta":0,"type":"revolute"}]}"#)
        .unwrap();
    assert_eq!(c.convention, Convention::Standard);
    assert_eq!(c.base, Matrix4::identity());
    assert_eq!(c.tool, Matrix4::identity());

    let (line, msg) = parse_err(
        "{\"joints\": [\n {\"a\":1,\"alpha\":0,\"d\":0,\"theta\":0,\"type\":\"hinge\"}]}",
    );
    assert_eq!(line, 2);
    assert!(msg.contains("hinge") && msg.contains("revolute"), "{msg}");
    let (_, msg) = parse_err(r#"{"joints": [{"a":1,"d":0,"theta":0,"type":"revolute"}]}"#);
    assert!(msg.contains("missing field `alpha`"), "{msg}");
    let (_, msg) = parse_err(
        r#"{"joints": [{"a":1,"alpha":0,"d":0,"theta":0,"offset":1,"type":"revolute"}]}"#,
    );
    assert!(msg.contains("unknown field `offset`"), "{msg}");
    let (_, msg) = parse_err(r#"{"joints": [], "bse": []}"#);
    assert!(msg.contains("unknown field `bse`"), "{msg}");
    let (_, msg) = parse_err(r#"{"joints": [], "convention": "craig"}"#);
    assert!(msg.contains("craig"), "{msg}");
    let (_, msg) = parse_err(r#"{"joints": [], "base": [1, 0, 0]}"#);
    assert!(msg.contains("16"), "{msg}");
    parse_err("not json");
    parse_err("");
    // Parses, but unusable.
    assert!(matches!(
        Chain::from_json(r#"{"joints": []}"#),
        Err(Error::InvalidArgument(_))
    ));
    let e = Chain::from_json(
        r#"{"joints":[{"a":1,"alpha":0,"d":0,"theta":0,"type":"revolute"}],
            "base":[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,1,1]}"#,
    )
    .unwrap_err();
    assert!(e.to_string().contains("base"), "{e}");
}

// ------------------------------------------- fixtures of cli:: and ffi:: --

/// A planar two-joint finger (links 30 and 20 mm, `mcp` limited to [-1, 1]) as
/// a DH file in `dir`.
pub(crate) fn write_dh(dir: &std::path::Path) -> std::path::PathBuf {
    let p = dir.join("DH.json");
    std::fs::write(
        &p,
        r#"{"joints": [
            {"a": 30, "alpha": 0, "d": 0, "theta": 0, "type": "revolute", "name": "mcp", "limits": [-1, 1]},
            {"a": 20, "alpha": 0, "d": 0, "theta": 0, "type": "revolute", "name": "pip"}
        ]}"#,
    )
    .unwrap();
    p
}
