//! Wrong units are caught (issue 19): a mesh in metres read as mm is never
//! estimated silently, every command that reads a mesh takes one `--scale`,
//! and a command driven by a rig that states its unit scales itself and says
//! so. The hand of these tests is the WebXR right hand, stored in metres.

use crate::common::{bin, data, generated_box, rel, Run};

fn webxr() -> String {
    data::mesh("hand_webxr_right.obj").display().to_string()
}

fn webxr_rig() -> String {
    data::rig("hand_webxr_right.rig.json").display().to_string()
}

#[test]
fn energy_of_a_hand_in_metres_warns_and_names_the_scale_that_fixes_it() {
    let out = bin()
        .args(["energy", &webxr(), "--layer-height", "0.05", "--json"])
        .ok();
    let err = String::from_utf8_lossy(&out.stderr);
    // The file, its size in its own units, the unit and the flag.
    assert!(err.contains("hand_webxr_right.obj"), "{err}");
    assert!(err.contains("too small to print"), "{err}");
    assert!(
        err.contains("if it is in metres, scale it by 1000 (--scale 1000)"),
        "{err}"
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let w = &v["warnings"][0];
    assert_eq!(w["kind"], "too_small");
    assert_eq!(w["scales"][0]["unit"], "m");
    assert_eq!(w["scales"][0]["scale"], 1000.0);
    // The size is the hand's bounding box in the file: under 0.3 m each way.
    let size: Vec<f64> = w["size"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(size.iter().all(|&s| s > 0.0 && s < 0.3), "{size:?}");

    // At the default layer height the slicer refuses, with the same hint.
    let err = bin().args(["energy", &webxr()]).fails();
    assert!(err.contains("larger than the model's height"), "{err}");
    assert!(err.contains("scale it by 1000"), "{err}");

    // Scaled, the same hand is a plausible part: no warning.
    let out = bin()
        .args([
            "energy",
            &webxr(),
            "--scale",
            "1000",
            "--layer-height",
            "0.6",
        ])
        .args(["--json"])
        .ok();
    assert!(!String::from_utf8_lossy(&out.stderr).contains("warning"));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["warnings"].as_array().unwrap().len(), 0);
    assert_eq!(v["size_mm"][2].as_f64().unwrap(), size[2] * 1000.0);
}

#[test]
fn the_suggested_scale_accounts_for_the_scale_given() {
    let dir = tempfile::tempdir().unwrap();
    let b = generated_box(dir.path(), "box.stl", "20,30,10");
    // A mm box scaled by 0.001 is 0.03 mm. The units suggested are the file's
    // (30 mm across: a part in mm, cm or inches), and each flag is the factor
    // from the file to mm, not a factor on top of 0.001.
    let out = bin()
        .arg("energy")
        .arg(&b)
        .args([
            "--scale",
            "0.001",
            "--layer-height",
            "0.001",
            "--line-width",
            "0.002",
        ])
        .ok();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("after --scale 0.001, the model is"), "{err}");
    assert!(
        err.contains("if it is in millimetres, scale it by 1;"),
        "{err}"
    );
    assert!(
        err.contains("(--scale 1 or --scale 10 or --scale 25.4)"),
        "{err}"
    );
    // The hand in metres scaled by 3 (0.64 mm): only metres makes the file a
    // part, so only --scale 1000 is offered (not inches, which would be 5 mm).
    let out = bin().args(["inspect", &webxr(), "--scale", "3"]).ok();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.ends_with("(--scale 1000)\n"), "{err}");
}

#[test]
fn a_part_larger_than_the_build_volume_is_refused_and_one_that_fits_turned_is_turned() {
    let dir = tempfile::tempdir().unwrap();
    // 260 x 230 mm: wider than the mk3s's 210 mm whichever way it lies.
    let b = generated_box(dir.path(), "slab.stl", "260,230,2");
    let err = bin()
        .arg("energy")
        .arg(&b)
        .args(["--layer-height", "1", "--printer", "mk3s", "--json"])
        .fails();
    assert!(err.contains("slab.stl"), "{err}");
    assert!(
        err.contains("260 x 230 x 2 mm") && err.contains("250 x 210 x 210 mm"),
        "{err}"
    );
    // 240 x 20 x 2 mm turned by 90 degrees: as it is it does not fit (the
    // y side), --orient none says so, the default turns it.
    let bar = generated_box(dir.path(), "bar.stl", "20,240,2");
    let err = bin()
        .arg("energy")
        .arg(&bar)
        .args(["--layer-height", "1", "--orient", "none", "--json"])
        .fails();
    assert!(err.contains("--orient fit"), "{err}");
    // OBJ keeps every bit of the coordinates (STL's are float32).
    let placed = dir.path().join("placed.obj");
    let out = bin()
        .arg("energy")
        .arg(&bar)
        .args(["--layer-height", "1", "--json", "--save-placed"])
        .arg(&placed)
        .ok();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["placement"]["moved"], true);
    let size: Vec<f64> = v["placement"]["size_mm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(
        (size[0] - 240.0).abs() < 1e-6 && (size[1] - 20.0).abs() < 1e-6,
        "{size:?}"
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("placed by --orient fit"));
    // The saved mesh is the one estimated: as it is, it fits.
    let again = bin()
        .arg("energy")
        .arg(&placed)
        .args(["--layer-height", "1", "--orient", "none", "--json"])
        .json();
    assert_eq!(again["placement"]["moved"], false);
    assert_eq!(again["energy_kj"]["total"], v["energy_kj"]["total"]);
}

#[test]
fn orient_energy_reports_the_estimate_of_the_placement_it_chose() {
    // A 240 x 20 x 6 mm bar that fits only turned; --orient energy estimates
    // each fitting candidate and keeps the lowest. The report must be that
    // placement's estimate, as a fresh estimate of the saved mesh gives.
    let dir = tempfile::tempdir().unwrap();
    let bar = generated_box(dir.path(), "bar.stl", "20,240,6");
    let placed = dir.path().join("placed.obj");
    let out = bin()
        .arg("energy")
        .arg(&bar)
        .args([
            "--layer-height",
            "1",
            "--orient",
            "energy",
            "--json",
            "--save-placed",
        ])
        .arg(&placed)
        .ok();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["placement"]["moved"], true);
    let chosen_j = v["placement"]["energy_j"].as_f64().unwrap();
    let total_kj = v["energy_kj"]["total"].as_f64().unwrap();
    assert!(
        rel(total_kj * 1000.0, chosen_j, 1e-12),
        "{total_kj} kJ vs {chosen_j} J"
    );
    let again = bin()
        .arg("energy")
        .arg(&placed)
        .args(["--layer-height", "1", "--orient", "none", "--json"])
        .json();
    assert_eq!(again["energy_kj"], v["energy_kj"]);
    assert_eq!(again["time_s"], v["time_s"]);
}

#[test]
fn scale_is_one_option_on_every_command_that_reads_a_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let b = generated_box(dir.path(), "box.stl", "20,30,10");
    // inspect: the measures of the scaled mesh; a tiny one is warned about.
    let v = bin()
        .arg("inspect")
        .arg(&b)
        .args(["--scale", "0.01", "--json"])
        .json();
    assert!(rel(v["volume"].as_f64().unwrap(), 6000.0 * 1e-6, 1e-9));
    let out = bin().arg("inspect").arg(&b).args(["--scale", "0.01"]).ok();
    assert!(String::from_utf8_lossy(&out.stderr).contains("too small to print"));
    // convert writes the scaled mesh.
    let big = dir.path().join("big.stl");
    bin()
        .arg("convert")
        .arg(&b)
        .arg(&big)
        .args(["--scale", "2"])
        .ok();
    let v = bin().arg("inspect").arg(&big).arg("--json").json();
    assert!(rel(v["volume"].as_f64().unwrap(), 6000.0 * 8.0, 1e-9));
    // slice: layers of the scaled height.
    let v = bin()
        .arg("slice")
        .arg(&b)
        .args(["--scale", "2", "--layer-height", "1", "--json"])
        .json();
    assert_eq!(v["layers"].as_array().unwrap().len(), 20);
    // Every one refuses a factor that is not positive and finite, by name.
    for cmd in ["inspect", "convert", "slice", "energy"] {
        let mut c = bin();
        c.arg(cmd).arg(&b);
        if cmd == "convert" {
            c.arg(dir.path().join("x.stl"));
        }
        if cmd == "slice" {
            c.args(["--layer-height", "1"]);
        }
        let err = c.args(["--scale", "-1"]).fails();
        assert!(
            err.contains("--scale -1 must be a positive finite factor"),
            "{cmd}: {err}"
        );
    }
}

#[test]
fn a_rig_in_metres_scales_pose_itself_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let auto = dir.path().join("auto.stl");
    let kept = dir.path().join("kept.stl");
    let pose = |out: &std::path::Path, extra: &[&str]| {
        let o = bin()
            .args(["pose", &webxr(), "--rig", &webxr_rig(), "--preset", "power"])
            .arg("--out")
            .arg(out)
            .args(extra)
            .arg("--json")
            .ok();
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        (v, String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let (va, err) = pose(&auto, &[]);
    assert!(
        err.contains("says its mesh is in metres: scaling mesh and rig by 1000"),
        "{err}"
    );
    let (vk, err) = pose(&kept, &["--scale", "1"]);
    assert!(!err.contains("scaling"), "{err}");
    // Posing in mm (mesh and rig scaled together) is posing in metres, scaled:
    // the rest and posed volumes scale by 1000^3.
    let (pa, pk) = (&va["poses"][0], &vk["poses"][0]);
    for k in ["volume_before", "volume_after"] {
        let (a, b) = (pa[k].as_f64().unwrap(), pk[k].as_f64().unwrap());
        assert!(rel(a, b * 1e9, 1e-6), "{k}: {a} vs {b} x 1e9");
    }
    let ia = bin().arg("inspect").arg(&auto).arg("--json").json();
    let ik = bin().arg("inspect").arg(&kept).arg("--json").json();
    for i in 0..3 {
        let (a, b) = (
            ia["aabb"]["max"][i].as_f64().unwrap(),
            ik["aabb"]["max"][i].as_f64().unwrap(),
        );
        assert!(
            (a - 1000.0 * b).abs() <= 1e-6 * a.abs().max(1.0),
            "axis {i}: {a} vs {b}"
        );
    }
}
