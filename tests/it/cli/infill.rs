//! `slice --infill`: per-layer toolpath lengths of a box add up to the totals,
//! each layer has one perimeter of the offset rectangle, and the density is in
//! percent (0 and over 100 refused).

use crate::core::infill::assert_close;
use std::process::Command;

#[test]
fn cli_reports_toolpaths_per_layer_and_totals() {
    let bin = || Command::new(env!("CARGO_BIN_EXE_morphwatt"));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("box.stl");
    let out = bin()
        .args(["generate", "box"])
        .arg(&path)
        .args(["--size", "20,30,10"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let out = bin()
        .arg("slice")
        .arg(&path)
        .args([
            "--layer-height",
            "2",
            "--infill",
            "grid",
            "--density",
            "25",
            "--infill-angle",
            "45",
            "--perimeters",
            "1",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let layers = v["layers"].as_array().unwrap();
    assert_eq!(layers.len(), 5);
    let keys = [
        "extrusion_length",
        "infill_length",
        "travel_length",
        "turning_points",
    ];
    let mut sums = [0.0; 4];
    for l in layers {
        for (k, key) in keys.iter().enumerate() {
            sums[k] += l[key].as_f64().unwrap_or_else(|| panic!("missing {key}"));
        }
        let (e, i) = (
            l["extrusion_length"].as_f64().unwrap(),
            l["infill_length"].as_f64().unwrap(),
        );
        // One perimeter of the 20 x 30 rectangle, 0.4 mm in: 2 (19.6 + 29.6).
        assert_close(e - i, 98.4, 1e-5, "perimeter");
        assert!(i > 0.0);
    }
    for (k, key) in keys.iter().enumerate() {
        let total = v["totals"][key].as_f64().unwrap();
        assert_close(total, sums[k], 1e-9 * (1.0 + sums[k]), key);
    }
    assert!(v["infill_time_s"].as_f64().unwrap() >= 0.0);
    assert_eq!(v["infill"]["pattern"], "grid");
    assert_eq!(v["infill"]["density"], 0.25);
    // Density is in percent: 0 and over 100 are refused.
    for bad in ["0", "150"] {
        let out = bin()
            .arg("slice")
            .arg(&path)
            .args(["--layer-height", "2", "--infill", "lines", "--density", bad])
            .output()
            .unwrap();
        assert!(!out.status.success());
        assert!(String::from_utf8_lossy(&out.stderr).contains("density"));
    }
    let out = bin()
        .arg("slice")
        .arg(&path)
        .args(["--layer-height", "2", "--infill", "honeycomb"])
        .output()
        .unwrap();
    assert!(!out.status.success());
}
