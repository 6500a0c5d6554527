//! Hand rigs and posing: the shipped rigs fit their meshes, poses move bones
//! rigidly and keep the palm, the kinematics compose as rotations about the
//! joint axes, sequences give distinct meshes, and bad rigs or angles fail
//! clearly.

use crate::common::data;
use morphwatt::grasp::bind::Binding;
use morphwatt::grasp::kinematics::{JointType, LimitPolicy};
use morphwatt::grasp::pose::{PoseSettings, Poser};
use morphwatt::grasp::rig::{apply, Rig};
use morphwatt::mesh::{LoadOptions, Mesh};
use morphwatt::Error;

fn rig(name: &str) -> Rig {
    Rig::load(&data::rig(name)).expect("shipped rig loads")
}

/// The test mesh `name` (tests/data), welded.
fn mesh(name: &str) -> Mesh {
    Mesh::load(data::mesh(name), LoadOptions { weld: true }).expect("mesh loads")
}

fn webxr() -> (Mesh, Rig) {
    (
        mesh("hand_webxr_right.obj"),
        rig("hand_webxr_right.rig.json"),
    )
}

/// Generalised winding number (sum of signed solid angles / 4π), computed here
/// independently of the library: 1 inside a closed outward mesh, 0 outside.
fn winding(m: &Mesh, p: [f64; 3]) -> f64 {
    let pos = m.positions();
    let mut total = 0.0;
    for f in m.faces() {
        let v: Vec<[f64; 3]> = f
            .iter()
            .map(|&i| {
                let q = pos[i as usize];
                [q[0] - p[0], q[1] - p[1], q[2] - p[2]]
            })
            .collect();
        let (a, b, c) = (v[0], v[1], v[2]);
        let n = |x: [f64; 3]| (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
        let d = |x: [f64; 3], y: [f64; 3]| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
        let cr = [
            b[1] * c[2] - b[2] * c[1],
            b[2] * c[0] - b[0] * c[2],
            b[0] * c[1] - b[1] * c[0],
        ];
        let num = d(a, cr);
        let den = n(a) * n(b) * n(c) + d(a, b) * n(c) + d(b, c) * n(a) + d(c, a) * n(b);
        total += 2.0 * num.atan2(den);
    }
    total / (4.0 * std::f64::consts::PI)
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

const PRESETS: [&str; 6] = ["open", "claw", "capisce", "power", "pinch", "tripod"];

#[test]
fn shipped_rigs_have_the_presets_and_twenty_joints() {
    for name in ["hand_webxr_right.rig.json", "hand_smpl.rig.json"] {
        let r = rig(name);
        assert_eq!(r.dof(), 20, "{name}");
        assert_eq!(r.fingers.len(), 5);
        assert_eq!(r.bone_count(), 15);
        let names = r.joint_names();
        let mut uniq = names.clone();
        uniq.sort();
        uniq.dedup();
        assert_eq!(uniq.len(), names.len(), "joint names are unique");
        for p in PRESETS {
            let q = r.preset(p).unwrap();
            let (_, clamped) = r.check_angles(&q, LimitPolicy::Error).unwrap();
            assert!(clamped.is_empty());
            if p == "open" {
                assert!(q.iter().all(|&a| a == 0.0));
            } else {
                assert!(q.iter().any(|&a| a != 0.0), "{p} is a real pose");
            }
        }
    }
}

/// The joints were located on the geometry: every joint centre (bone ends but
/// the fingertips) lies inside its closed mesh, by an independent winding number.
#[test]
fn rig_joints_lie_inside_their_meshes() {
    let cases = [
        webxr(),
        (mesh("hand_smpl_closed.obj"), rig("hand_smpl.rig.json")),
    ];
    for (m, r) in cases {
        assert!(m.validation().watertight);
        for f in &r.fingers {
            for b in &f.bones {
                let w = winding(&m, b.start);
                assert!(
                    (w - 1.0).abs() < 1e-6,
                    "{} {} start: winding {w}",
                    f.name,
                    b.name
                );
            }
        }
        // (The palm bone's wrist end is not checked: the WebXR skeleton's wrist
        // joint sits just outside the modelled cuff, and the SMPL one is the
        // centre of the cut wrist cap, on the surface. Neither is used to bind.)
    }
}

#[test]
fn open_pose_is_the_identity() {
    let (m, r) = webxr();
    let mut p = Poser::new(&m, r, &PoseSettings::default()).unwrap();
    let posed = p.pose_preset("open", 1.0).unwrap();
    let err = posed
        .mesh
        .positions()
        .iter()
        .zip(m.positions())
        .map(|(a, b)| dist(*a, *b))
        .fold(0.0, f64::max);
    assert!(err < 1e-12, "open pose moved a vertex by {err}");
    assert_eq!(posed.mesh.faces(), m.faces());
}

/// Bound vertices move rigidly (pairwise distances within a bone kept), palm
/// vertices stay exactly, and the posed mesh stays closed and manifold.
#[test]
fn presets_move_bones_rigidly_and_keep_the_palm() {
    let (m, r) = webxr();
    let mut p = Poser::new(&m, r, &PoseSettings::default()).unwrap();
    let b = p.binding().clone();
    assert!(b.moved.len() > 100 && b.fixed.len() > 100 && b.free_count() > 100);
    let rest = m.positions().to_vec();
    for name in PRESETS {
        let posed = p.pose_preset(name, 1.0).unwrap();
        let x = posed.mesh.positions();
        for &v in &b.fixed {
            assert_eq!(
                x[v as usize], rest[v as usize],
                "{name}: palm vertex {v} moved"
            );
        }
        for bone in 0..b.count.len() as u32 {
            let vs: Vec<usize> = b
                .role
                .iter()
                .enumerate()
                .filter(|(_, r)| **r == Binding::Bone(bone))
                .map(|(i, _)| i)
                .collect();
            for w in vs.windows(2) {
                let (i, j) = (w[0], w[1]);
                let d0 = dist(rest[i], rest[j]);
                let d1 = dist(x[i], x[j]);
                assert!(
                    (d0 - d1).abs() < 1e-12,
                    "{name}: bone {bone} not rigid: {d0} vs {d1}"
                );
            }
        }
        let v = posed.mesh.validation();
        assert!(v.watertight && v.manifold, "{name}: posed mesh not closed");
        let change = posed.volume_after / posed.volume_before - 1.0;
        assert!(change.abs() < 0.2, "{name}: volume change {change}");
        if name != "open" {
            assert!(change.abs() > 1e-6, "{name}: the pose changed nothing");
        }
    }
}

/// Flexing one joint by θ turns the bones after it by exactly θ about that
/// joint's axis and leaves every other bone where it was.
#[test]
fn one_joint_turns_only_its_distal_bones_by_its_angle() {
    let (_, r) = webxr();
    let names = r.joint_names();
    let j = names.iter().position(|n| n == "index.pip_flexion").unwrap();
    let theta = 0.7;
    let mut q = vec![0.0; r.dof()];
    q[j] = theta;
    let t = r.bone_transforms(&q).unwrap();
    let bones = r.bone_names();
    for (k, m) in t.iter().enumerate() {
        let rot = m.fixed_view::<3, 3>(0, 0);
        let ortho = (rot.transpose() * rot - nalgebra::Matrix3::identity()).norm();
        assert!(ortho < 1e-12 && (rot.determinant() - 1.0).abs() < 1e-12);
        let angle = ((rot.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos();
        let moves = bones[k] == "index.intermediate" || bones[k] == "index.distal";
        if moves {
            assert!(
                (angle - theta).abs() < 1e-12,
                "{}: turned {angle}",
                bones[k]
            );
            // The PIP centre (the intermediate bone's start) is on the axis: fixed.
            let (_, b) = r.bones().nth(k).unwrap();
            if bones[k] == "index.intermediate" {
                let s = apply(m, b.start);
                assert!(dist(s, b.start) < 1e-12);
            }
        } else {
            assert!(
                (m - nalgebra::Matrix4::identity()).norm() < 1e-14,
                "{} moved",
                bones[k]
            );
        }
    }
}

/// The sequence open -> preset is a family of distinct meshes whose fingertip
/// moves farther from rest at every step.
#[test]
fn sequences_give_distinct_meshes_moving_monotonically() {
    let (m, r) = webxr();
    let tip = {
        let (_, b) = r
            .bones()
            .find(|(f, b)| r.fingers[*f].name == "index" && b.name == "distal")
            .unwrap();
        let e = b.end;
        (0..m.vertex_count())
            .min_by(|&a, &c| dist(m.positions()[a], e).total_cmp(&dist(m.positions()[c], e)))
            .unwrap()
    };
    let mut p = Poser::new(&m, r, &PoseSettings::default()).unwrap();
    let seq = p.sequence("power", 4).unwrap();
    assert_eq!(seq.len(), 5);
    let mut last = -1.0;
    for (k, s) in seq.iter().enumerate() {
        let d = dist(s.mesh.positions()[tip], m.positions()[tip]);
        assert!(d > last, "step {k}: tip moved {d}, before {last}");
        last = d;
        if k > 0 {
            let diff = s
                .mesh
                .positions()
                .iter()
                .zip(seq[k - 1].mesh.positions())
                .map(|(a, b)| dist(*a, *b))
                .fold(0.0, f64::max);
            assert!(diff > 1e-3 * 0.1, "step {k} equals step {}", k - 1);
        }
    }
}

#[test]
fn smpl_rig_poses_both_smpl_meshes() {
    let r = rig("hand_smpl.rig.json");
    for m in [
        mesh("hand_smpl_lowres_open.obj"),
        mesh("hand_smpl_closed.obj"),
    ] {
        let mut p = Poser::new(&m, r.clone(), &PoseSettings::default()).unwrap();
        for name in ["claw", "pinch"] {
            let posed = p.pose_preset(name, 1.0).unwrap();
            let v = posed.mesh.validation();
            assert_eq!(v.watertight, m.validation().watertight);
            assert!(v.manifold);
        }
    }
}

#[test]
fn limits_clamp_or_refuse() {
    let (m, r) = webxr();
    let names = r.joint_names();
    let j = names
        .iter()
        .position(|n| n == "middle.dip_flexion")
        .unwrap();
    let hi = r.limits()[j][1];
    let mut q = vec![0.0; r.dof()];
    q[j] = hi + 0.5;
    let (c, idx) = r.check_angles(&q, LimitPolicy::Clamp).unwrap();
    assert_eq!(idx, vec![j]);
    assert_eq!(c[j], hi);
    let e = r
        .check_angles(&q, LimitPolicy::Error)
        .unwrap_err()
        .to_string();
    assert!(e.contains("middle"), "{e}");
    let mut p = Poser::new(&m, r.clone(), &PoseSettings::default()).unwrap();
    let posed = p.pose(&q).unwrap();
    assert_eq!(posed.clamped, vec![j]);
    assert!(p.pose_with(&q, LimitPolicy::Error).is_err());
    // wrong count, NaN
    let e = r
        .check_angles(&q[..5], LimitPolicy::Clamp)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("5 joint angles") && e.contains("20 joints"),
        "{e}"
    );
    q[3] = f64::NAN;
    let e = r
        .check_angles(&q, LimitPolicy::Clamp)
        .unwrap_err()
        .to_string();
    assert!(e.contains("thumb.ip_flexion"), "{e}");
    assert!(r
        .preset("wave")
        .unwrap_err()
        .to_string()
        .contains("capisce"));
    assert!(r.preset_at("power", 1.5).is_err());
}

fn minimal(extra: &str, joints: &str, bones: &str) -> String {
    format!(
        r#"{{"format":"morphwatt-rig","version":1,"name":"t","palm":{{"start":[0,0,0],"end":[0,1,0],"normal":[0,0,1]}},
        "fingers":[{{"name":"f","base":[1,0,0,0, 0,1,0,1, 0,0,1,0, 0,0,0,1],
        "joints":[{joints}], "bones":[{bones}]}}]{extra}}}"#
    )
}

const J1: &str = r#"{"a":1,"alpha":0,"d":0,"theta":0,"type":"revolute","limits":[-1,1]}"#;
const B1: &str = r#"{"name":"b","link":1,"start":[0,1,0],"end":[1,1,0]}"#;

#[test]
fn malformed_rigs_are_refused_clearly() {
    assert!(Rig::from_json(&minimal("", J1, B1), "t").is_ok());
    let cases: Vec<(String, &str)> = vec![
        ("{".into(), "t: line"),
        (
            minimal("", J1, B1).replace("morphwatt-rig", "other"),
            "format",
        ),
        (
            minimal("", J1, B1).replace("\"version\":1", "\"version\":9"),
            "version 9",
        ),
        (minimal(",\"colour\":1", J1, B1), "unknown field"),
        (
            minimal("", J1, &B1.replace("\"link\":1", "\"link\":3")),
            "link 3",
        ),
        (
            minimal("", J1, &B1.replace("[1,1,0]", "[0,1,0]")),
            "coincide",
        ),
        (
            minimal("", &J1.replace("revolute", "spherical"), B1),
            "spherical",
        ),
        (minimal("", J1, ""), "no bones"),
        (
            minimal(",\"presets\":{\"p\":{\"g\":[0]}}", J1, B1),
            "unknown finger",
        ),
        (
            minimal(",\"presets\":{\"p\":{\"f\":[0,0]}}", J1, B1),
            "2 angles",
        ),
        (
            minimal(",\"presets\":{\"p\":{\"f\":[5]}}", J1, B1),
            "preset \"p\"",
        ),
        (minimal("", J1, B1).replace("0,1,0,1,", "0,1,0,"), "16"),
        (
            minimal("", &J1.replace("[-1,1]", "[0.5,1]"), B1),
            "exclude 0",
        ),
        (
            minimal("", J1, B1).replace("1,0,0,0, 0,1,0,1", "2,0,0,0, 0,1,0,1"),
            "rotation",
        ),
        (
            minimal("", &format!("{J1},{J1}"), &format!("{B1},{B1}")),
            "used twice",
        ),
        (
            minimal(
                "",
                &format!("{J1},{J1}"),
                &format!(
                    "{},{B1}",
                    B1.replace("\"link\":1", "\"link\":2")
                        .replace("\"b\"", "\"c\"")
                ),
            ),
            "does not follow",
        ),
    ];
    for (text, want) in cases {
        let e = Rig::from_json(&text, "t").unwrap_err().to_string();
        assert!(e.contains(want), "expected {want:?} in {e:?}");
    }
}

/// A rig measured on another mesh (the WebXR rig, in metres, against a mesh
/// 1000x larger) binds no vertex to some bone: refused, naming the bone.
#[test]
fn a_rig_for_another_mesh_is_refused() {
    let (m, r) = webxr();
    let big: Vec<[f64; 3]> = m
        .positions()
        .iter()
        .map(|p| [p[0] * 1000.0 + 500.0, p[1] * 1000.0, p[2] * 1000.0])
        .collect();
    let big = Mesh::new(big, m.faces().to_vec()).unwrap();
    match Poser::new(&big, r, &PoseSettings::default()) {
        Err(Error::InvalidArgument(e)) => assert!(e.contains("binds no vertex"), "{e}"),
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("a rig for another mesh was accepted"),
    }
}

/// The cable-driven soft finger: a planar chain, so the last segment turns by
/// the sum of the joint angles about the common axis, and its bound vertices
/// (the fingertip block) keep their shape; the posed finger stays closed.
#[test]
fn soft_finger_rig_bends_the_fingertip_by_the_sum_of_its_angles() {
    let r = rig("softfinger_cable.rig.json");
    assert_eq!(r.dof(), 3);
    let q = r.preset("curl").unwrap();
    let total: f64 = q.iter().sum();
    let t = r.bone_transforms(&q).unwrap();
    let rot = t[2].fixed_view::<3, 3>(0, 0);
    let angle = ((rot.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos();
    assert!((angle - total).abs() < 1e-12, "{angle} vs {total}");
    // The axis is the finger's width direction (z).
    assert!((rot[(2, 2)] - 1.0).abs() < 1e-12);
    let m = mesh("softfinger_cable.stl");
    let m = morphwatt::mesh::generate::subdivide(&morphwatt::mesh::generate::subdivide(&m));
    let mut p = Poser::new(&m, r, &PoseSettings::default()).unwrap();
    let posed = p.pose(&q).unwrap();
    let v = posed.mesh.validation();
    assert!(v.watertight && v.manifold);
    // The tip face (x = -103.37 at rest) is bound to the last segment: a chord
    // across it turns by `total` in the xy plane.
    let tip: Vec<usize> = (0..m.vertex_count())
        .filter(|&i| m.positions()[i][0] < -103.3)
        .collect();
    assert!(tip.len() >= 3);
    let (a, b) = (tip[0], *tip.last().unwrap());
    let d0 = [
        m.positions()[b][0] - m.positions()[a][0],
        m.positions()[b][1] - m.positions()[a][1],
    ];
    let x = posed.mesh.positions();
    let d1 = [x[b][0] - x[a][0], x[b][1] - x[a][1]];
    let turned = d1[1].atan2(d1[0]) - d0[1].atan2(d0[0]);
    let turned = (turned + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
        - std::f64::consts::PI;
    assert!((turned.abs() - total).abs() < 1e-9, "{turned} vs {total}");
}

/// `Rig::scaled(s)` is the rig drawn s times larger: every finger frame's origin
/// at every pose is s times the original's (rotations unchanged) when the joint
/// values are `scaled_joint_values` (a prismatic joint's travel times s, angles
/// as they are), the palm and bones scale, the presets and limits follow the
/// same rule, and the units become mm when s is the stated unit's factor. The
/// two-finger fuzz seed has a prismatic joint.
#[test]
fn a_scaled_rig_is_the_same_rig_drawn_larger() {
    let seed = Rig::load(&data::repo(
        "fuzz/seeds/fuzz_rig/two_fingers_modified.rig.json",
    ))
    .unwrap();
    let cases = [
        (rig("hand_webxr_right.rig.json"), 1000.0),
        (rig("hand_smpl.rig.json"), 200.0),
        (seed, 10.0),
    ];
    let mut prismatic = 0;
    for (r, s) in cases {
        let name = r.name.clone();
        let big = r.scaled(s);
        assert_eq!(big.dof(), r.dof());
        let kinds: Vec<bool> = r
            .fingers
            .iter()
            .flat_map(|f| {
                f.chain
                    .joints
                    .iter()
                    .map(|j| j.kind == JointType::Prismatic)
            })
            .collect();
        prismatic += kinds.iter().filter(|&&k| k).count();
        for ((lb, l), lin) in big.limits().iter().zip(r.limits()).zip(&kinds) {
            let f = if *lin { s } else { 1.0 };
            assert_eq!(*lb, [l[0] * f, l[1] * f], "{name}: limits");
        }
        for p in r.preset_names() {
            let want: Vec<f64> = r
                .preset(p)
                .unwrap()
                .iter()
                .zip(&kinds)
                .map(|(v, lin)| if *lin { v * s } else { *v })
                .collect();
            assert_eq!(big.preset(p).unwrap(), want, "{name}: preset {p}");
            assert_eq!(r.scaled_joint_values(&r.preset(p).unwrap(), s), want);
        }
        let near = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
        for k in 0..3 {
            assert!(near(big.palm.start[k], s * r.palm.start[k]));
            assert!(near(big.palm.normal[k], r.palm.normal[k]));
        }
        for (f, g) in r.fingers.iter().zip(&big.fingers) {
            for (b, c) in f.bones.iter().zip(&g.bones) {
                for k in 0..3 {
                    assert!(near(c.end[k], s * b.end[k]), "{name}: bone {}", b.name);
                }
            }
            // Frames at the rest pose and at the limits' midpoints.
            let mid: Vec<f64> = f
                .chain
                .joints
                .iter()
                .map(|j| j.limits.map_or(0.3, |l| 0.5 * (l[0] + l[1])))
                .collect();
            for q in [vec![0.0; mid.len()], mid] {
                let qs: Vec<f64> = q
                    .iter()
                    .zip(&f.chain.joints)
                    .map(|(v, j)| {
                        if j.kind == JointType::Prismatic {
                            v * s
                        } else {
                            *v
                        }
                    })
                    .collect();
                let (a, b) = (f.chain.fk(&q).unwrap(), g.chain.fk(&qs).unwrap());
                for (ma, mb) in a.iter().zip(&b) {
                    for row in 0..3 {
                        assert!(near(mb[(row, 3)], s * ma[(row, 3)]), "{name}: origin");
                        for col in 0..3 {
                            assert!(
                                (mb[(row, col)] - ma[(row, col)]).abs() < 1e-12,
                                "{name}: rotation"
                            );
                        }
                    }
                }
            }
        }
    }
    assert!(prismatic > 0, "a prismatic joint is among the cases");
    assert_eq!(rig("hand_webxr_right.rig.json").scaled(1000.0).units, "mm");
    assert_eq!(
        rig("hand_webxr_right.rig.json").unit(),
        Some(morphwatt::mesh::units::Unit::M)
    );
    assert_eq!(
        rig("hand_smpl.rig.json").unit(),
        None,
        "free text is no unit"
    );
}
