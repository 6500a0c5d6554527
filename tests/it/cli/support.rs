//! `slice --supports`: the JSON and the summary of two stacked boxes whose
//! columns are known from the construction (16 of 3 mm onto the lower box, 16
//! of 8 mm to the bed), per layer; a bad angle names the field.

use crate::common::{bin, Run};
use crate::core::support::{close, two_boxes};

#[test]
fn cli_reports_supports_in_json_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("boxes.stl");
    two_boxes(2).save(&path, None).unwrap();
    let j = bin()
        .args(["slice", path.to_str().unwrap(), "--layer-height", "1"])
        .args(["--supports", "--support-angle", "45", "--json"])
        .json();
    let sp = &j["support"];
    // From the construction: 16 columns of 3 onto the lower box, 16 of 8 to the bed.
    assert_eq!(sp["count"], 32);
    assert_eq!(sp["bottom"], 16);
    assert_eq!(sp["non_bottom"], 16);
    let len = |k: &str| sp["length"][k].as_f64().unwrap();
    assert!(close(len("min"), 3.0) && close(len("max"), 8.0));
    assert!(close(len("mean"), 5.5) && close(len("median"), 5.5));
    assert!(close(len("sum"), 16.0 * 3.0 + 16.0 * 8.0));
    assert!(j["support_time_s"].as_f64().unwrap() >= 0.0);
    for l in j["layers"].as_array().unwrap() {
        let z = l["z"].as_f64().unwrap();
        let want = if z < 5.0 {
            16
        } else if z < 8.0 {
            32
        } else {
            0
        };
        assert_eq!(l["supports"], want, "z {z}");
    }
    let out = bin()
        .args(["slice", path.to_str().unwrap(), "--layer-height", "1"])
        .arg("--supports")
        .ok();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("supports: 32 columns (16 bottom, 16 non-bottom)"),
        "{text}"
    );
    // A bad angle is an error naming the field.
    let err = bin()
        .args(["slice", path.to_str().unwrap(), "--layer-height", "1"])
        .args(["--supports", "--support-angle", "95"])
        .fails();
    assert!(err.contains("threshold_deg"));
}
