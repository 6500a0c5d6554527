//! `integrate`: the JSON of a log with a marked gap split by a layer-time file
//! (energy, coverage, gaps and per-layer energies from the closed form), and a
//! bad row named by its line.

use crate::common::{bin, Run};

#[test]
fn cli_integrate_json() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("p.csv");
    std::fs::write(
        &log,
        "time_s,power_w,event\n0,100,\n1,100,\n2,100,\n2.2,,gap\n5,100,\n6,100,\n",
    )
    .unwrap();
    let layers = dir.path().join("layers.txt");
    std::fs::write(&layers, "0\n1.5\n").unwrap();
    let v = bin()
        .arg("integrate")
        .arg(&log)
        .arg("--layers")
        .arg(&layers)
        .arg("--json")
        .json();
    assert_eq!(v["energy_j"], 300.0);
    assert_eq!(v["duration_s"], 6.0);
    assert_eq!(v["covered_s"], 3.0);
    assert_eq!(v["samples"], 5);
    assert_eq!(v["mean_power_w"], 100.0);
    assert_eq!(v["gaps"][0]["start_s"], 2.0);
    assert_eq!(v["gaps"][0]["end_s"], 5.0);
    assert_eq!(v["layers"][0]["energy_j"], 150.0);
    assert_eq!(v["layers"][1]["energy_j"], 150.0);
    assert_eq!(v["layers"][1]["end_s"], 6.0);

    std::fs::write(&log, "0,1\nfoo,2\n").unwrap();
    let err = bin().arg("integrate").arg(&log).fails();
    assert!(err.contains("line 2"), "{err}");
}
