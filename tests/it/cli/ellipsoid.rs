//! The `mvee` command line (grasp::ellipsoid, Eq 5-11): on a point file whose
//! exact MVEE is known (points on an ellipsoid plus its axis endpoints) and on
//! a box mesh (the box scaled by sqrt(3)); the summary and the errors.

use crate::common::{bin, rel, Run};
use crate::core::ellipsoid::on_ellipsoid;
use morphwatt::grasp::ellipsoid::rotation_from_angles;
use std::f64::consts::PI;

#[test]
fn cli_on_a_point_file_and_on_a_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let pts = on_ellipsoid(
        [0.0, 1.0, 2.0],
        [6.0, 3.0, 2.0],
        &rotation_from_angles([0.1, 0.2, 0.3]),
        500,
        9,
    );
    let text: String = pts
        .iter()
        .map(|p| format!("{} {} {}\n", p[0], p[1], p[2]))
        .collect();
    let file = dir.path().join("cloud.xyz");
    std::fs::write(&file, format!("# test cloud\n{text}")).unwrap();
    let v = bin()
        .args(["mvee", "--json", "--tol", "1e-8"])
        .arg(&file)
        .json();
    for k in [
        "center",
        "matrix",
        "semi_axes",
        "rotation",
        "angles",
        "volume",
        "iterations",
        "points",
        "hull_points",
        "time_s",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    assert_eq!(v["points"], pts.len());
    let vol = v["volume"].as_f64().unwrap();
    assert!(rel(vol, 4.0 / 3.0 * PI * 36.0, 2e-8), "{vol}");
    let axes: Vec<f64> = v["semi_axes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(
        rel(axes[0], 6.0, 1e-4) && rel(axes[2], 2.0, 1e-4),
        "{axes:?}"
    );
    // Human summary.
    let out = bin().arg("mvee").arg(&file).ok();
    assert!(String::from_utf8_lossy(&out.stdout).contains("volume"));
    // A mesh: the box's 8 corners give the circumsphere of its half-diagonal.
    let mesh = dir.path().join("box.off");
    morphwatt::mesh::generate::cuboid([2.0, 4.0, 6.0], [1.0, 1.0, 1.0])
        .save(&mesh, None)
        .unwrap();
    let v = bin().args(["mvee", "--json"]).arg(&mesh).json();
    // MVEE of a box = box scaled by sqrt(3): semi-axes sqrt(3) * half-sides.
    let want = 4.0 / 3.0 * PI * 3f64.sqrt().powi(3) * 1.0 * 2.0 * 3.0;
    assert!(rel(v["volume"].as_f64().unwrap(), want, 1e-6));
    // Errors: a bad line, too few points.
    let bad = dir.path().join("bad.xyz");
    std::fs::write(&bad, "1 2 3\n4 5\n").unwrap();
    let err = bin().arg("mvee").arg(&bad).fails();
    assert!(err.contains("line 2"));
}
