//! The `fk` command line (grasp::kinematics, Eq 17-21): tip frame and Jacobian
//! of a planar two-joint finger against the closed form x = sum l_k cos(q_1 +
//! ... + q_k), y likewise; the limits note; errors naming the file and flag.

use crate::common::{assert_close, bin, Run};
use crate::core::kinematics::write_dh;

#[test]
fn cli_fk_prints_tip_frames_and_jacobian() {
    let dir = tempfile::tempdir().unwrap();
    let dh = write_dh(dir.path());
    let v = bin()
        .args(["fk", "--json", "--dh"])
        .arg(&dh)
        .args(["--q", "-0.3,1.2"])
        .json();
    assert_eq!(v["dof"], 2);
    assert_eq!(v["frames"].as_array().unwrap().len(), 3);
    let tip: Vec<Vec<f64>> = serde_json::from_value(v["tip"].clone()).unwrap();
    let (q1, q12) = (-0.3f64, 0.9f64);
    assert_close(tip[0][3], 30.0 * q1.cos() + 20.0 * q12.cos(), 1e-12, "x");
    assert_close(tip[1][3], 30.0 * q1.sin() + 20.0 * q12.sin(), 1e-12, "y");
    assert_eq!(tip[3], vec![0.0, 0.0, 0.0, 1.0]);
    let j: Vec<Vec<f64>> = serde_json::from_value(v["jacobian"].clone()).unwrap();
    assert_eq!((j.len(), j[0].len()), (6, 2));
    assert_close(j[0][1], -20.0 * q12.sin(), 1e-12, "J[0][1]");
    assert_close(
        j[1][0],
        30.0 * q1.cos() + 20.0 * q12.cos(),
        1e-12,
        "J[1][0]",
    );
    assert_eq!((j[5][0], j[5][1]), (1.0, 1.0));
    assert_eq!(v["outside_limits"], serde_json::json!([]));

    let out = bin()
        .args(["fk", "--dh"])
        .arg(&dh)
        .args(["--q", "1.5,0"])
        .ok();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("tip") && text.contains("jacobian"), "{text}");
    assert!(text.contains("outside their limits: joints [0]"), "{text}");

    let err = bin()
        .args(["fk", "--dh"])
        .arg(&dh)
        .args(["--q", "0.1,0.2,0.3"])
        .fails();
    assert!(
        err.contains("--q has 3 values") && err.contains("2 joints"),
        "{err}"
    );

    std::fs::write(dir.path().join("bad.json"), "{\"joints\": [}").unwrap();
    let err = bin()
        .args(["fk", "--dh"])
        .arg(dir.path().join("bad.json"))
        .args(["--q", "0"])
        .fails();
    assert!(err.contains("bad.json"));
}
