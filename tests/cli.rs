//! The `morphwatt` command line: `inspect` output (table and JSON keys),
//! errors on stderr with a non-zero status, `generate` and `convert`.

use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_morphwatt"))
}

fn data(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

#[test]
fn inspect_json_has_the_documented_keys_and_values() {
    let out = bin()
        .args(["inspect", "--json"])
        .arg(data("softfinger_cable.stl"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in [
        "vertices",
        "faces",
        "watertight",
        "manifold",
        "area",
        "volume",
        "centroid",
        "aabb",
        "diagonal",
        "obb",
    ] {
        assert!(v.get(k).is_some(), "missing key {k}");
    }
    assert_eq!(v["vertices"], 155);
    assert_eq!(v["faces"], 306);
    assert_eq!(v["watertight"], true);
    assert_eq!(v["manifold"], true);
    // trimesh's figures for this file (tests/data/stats.json).
    assert!((v["volume"].as_f64().unwrap() / 18508.661225 - 1.0).abs() < 1e-9);
    assert!((v["area"].as_f64().unwrap() / 6163.098533 - 1.0).abs() < 1e-9);
    assert_eq!(v["centroid"].as_array().unwrap().len(), 3);
    assert_eq!(v["aabb"]["min"].as_array().unwrap().len(), 3);
    assert_eq!(v["aabb"]["max"].as_array().unwrap().len(), 3);
    for k in ["center", "extents", "axes"] {
        assert!(v["obb"].get(k).is_some(), "missing obb.{k}");
    }
    assert_eq!(v["obb"]["axes"].as_array().unwrap().len(), 3);
    let min: Vec<f64> = v["aabb"]["min"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let max: Vec<f64> = v["aabb"]["max"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let diag = ((0..3).map(|i| (max[i] - min[i]).powi(2)).sum::<f64>()).sqrt();
    assert!((v["diagonal"].as_f64().unwrap() - diag).abs() < 1e-12 * diag);
}

#[test]
fn inspect_table_names_what_it_measured() {
    let out = bin()
        .arg("inspect")
        .arg(data("hand_smpl_lowres_open.obj"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "vertices",
        "810",
        "1602",
        "watertight",
        "no",
        "boundary edges",
        "centroid (surface)",
    ] {
        assert!(text.contains(needle), "table lacks `{needle}`:\n{text}");
    }
}

#[test]
fn errors_name_the_file_and_location_and_exit_non_zero() {
    let d = tempfile::tempdir().unwrap();
    let bad = d.path().join("bad.obj");
    std::fs::write(&bad, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap();
    let out = bin()
        .args(["inspect", "--json"])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(out.stdout.is_empty());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("bad.obj") && err.contains("line 4"), "{err}");

    let out = bin()
        .arg("inspect")
        .arg(d.path().join("missing.stl"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.stl"));

    let out = bin().arg("inspect").arg(d.path()).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("directory"));
}

#[test]
fn generate_and_convert_preserve_the_analytic_box() {
    let d = tempfile::tempdir().unwrap();
    let stl = d.path().join("box.stl");
    let st = bin()
        .args(["generate", "box", "--size", "10,20,30"])
        .arg(&stl)
        .status()
        .unwrap();
    assert!(st.success());
    let off = d.path().join("box4.off");
    let st = bin()
        .arg("convert")
        .arg(&stl)
        .arg(&off)
        .args(["--subdivide", "2"])
        .status()
        .unwrap();
    assert!(st.success());
    let out = bin()
        .args(["inspect", "--json"])
        .arg(&off)
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["faces"], 12 * 16);
    assert_eq!(v["watertight"], true);
    assert!((v["volume"].as_f64().unwrap() - 6000.0).abs() < 1e-9);
    assert!((v["area"].as_f64().unwrap() - 2200.0).abs() < 1e-9);
    let e: Vec<f64> = v["obb"]["extents"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    for (a, b) in e.iter().zip([30.0, 20.0, 10.0]) {
        assert!((a - b).abs() < 1e-9, "{e:?}");
    }
    // Bad size is a clear error.
    let out = bin()
        .args(["generate", "torus", "--size", "1,2"])
        .arg(d.path().join("t.stl"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("R > r"));
}
