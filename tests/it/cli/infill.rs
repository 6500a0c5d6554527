//! `slice --infill`: per-layer toolpath lengths of a box add up to the totals,
//! each layer has one perimeter of the offset rectangle, and the density is in
//! percent (0 and over 100 refused).

use crate::common::{assert_close, bin, slice_box, Run};

#[test]
fn cli_reports_toolpaths_per_layer_and_totals() {
    let (_dir, path, v) = slice_box(
        "20,30,10",
        &[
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
        ],
    );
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
        let err = bin()
            .arg("slice")
            .arg(&path)
            .args(["--layer-height", "2", "--infill", "lines", "--density", bad])
            .fails();
        assert!(err.contains("density"));
    }
    bin()
        .arg("slice")
        .arg(&path)
        .args(["--layer-height", "2", "--infill", "honeycomb"])
        .fails();
}
