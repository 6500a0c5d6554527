//! `morphwatt demo`, the main job, run for real on the bundled hand: the
//! report's files exist and decode, and its figures agree with independent
//! sources and with the standalone commands run on the same inputs:
//!
//! * the open pose (t = 0, a zero-displacement morph) is the rest mesh: its
//!   volume is trimesh's (`tests/data/stats.json`) times 1000³;
//! * the full pose's volume is `morphwatt pose`'s, the grasp space's volume
//!   is `morphwatt grasp-space`'s, each pose's energy is `morphwatt energy`'s
//!   on the STL the demo wrote;
//! * a rest layer's coverage mask has the section's area (Eq 31);
//! * bad arguments fail with a message naming what is wrong and write nothing.

use crate::common::data;
use crate::common::{assert_rel, bin, Run};
use std::path::{Path, PathBuf};

const STEPS: &str = "2";
const LAYER: &str = "0.4";

fn run_demo(out: &Path) -> serde_json::Value {
    bin()
        .args([
            "demo",
            "--steps",
            STEPS,
            "--layer-height",
            LAYER,
            "--json",
            "--out",
        ])
        .arg(out)
        .json()
}

#[test]
fn the_demo_report_agrees_with_the_standalone_commands() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let d = run_demo(&out);
    let rig = data::rig("hand_webxr_right.rig.json");
    let hand = data::mesh("hand_webxr_right.obj");

    // The page and every figure it shows.
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    let figures: Vec<&str> = html
        .split("<img src=\"")
        .skip(1)
        .map(|s| &s[..s.find('"').unwrap()])
        .collect();
    assert_eq!(figures.len(), 4, "{figures:?}");
    for f in &figures {
        let img = morphwatt::raster::read(&out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(img.width >= 100 && img.height >= 20, "{f}");
    }
    for id in [
        "figures",
        "energy-per-layer",
        "breakdown",
        "masks",
        "grasp-space",
    ] {
        assert!(html.contains(&format!("id=\"{id}\"")), "section {id}");
    }

    let poses = d["poses"].as_array().unwrap();
    assert_eq!(poses.len(), 3);
    // A rerun with fewer poses leaves no pose file the report does not list.
    let names = |dir: &Path| {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with("pose_"))
            .collect();
        v.sort();
        v
    };
    assert_eq!(names(&out), ["pose_00.stl", "pose_01.stl", "pose_02.stl"]);
    let ts: Vec<f64> = poses.iter().map(|p| p["t"].as_f64().unwrap()).collect();
    assert_eq!(ts, [0.0, 0.5, 1.0]);

    // t = 0 is the rest mesh: trimesh's volume, in mm³ (the demo prints the
    // pose as its float32 STL holds it: 1e-7).
    let stats: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(data::repo("tests/data/stats.json")).unwrap(),
    )
    .unwrap();
    let v_trimesh = stats["hand_webxr_right.obj"]["volume"].as_f64().unwrap() * 1e9;
    assert_rel(
        poses[0]["volume_mm3"].as_f64().unwrap(),
        v_trimesh,
        1e-7,
        "open pose volume",
    );
    // ...and its layers are simple: each kept mask covers the section's area.
    for m in poses[0]["masks"].as_array().unwrap() {
        assert_rel(
            m["mask_area_mm2"].as_f64().unwrap(),
            m["area_mm2"].as_f64().unwrap(),
            1e-5,
            "rest mask area vs section area",
        );
    }
    // (the mask is f32: overlap within its rounding)
    assert!(poses[0]["section_overlap"].as_f64().unwrap() < 1e-6);

    // The full pose: `morphwatt pose` on the same mesh and rig.
    let posed = dir.path().join("posed.obj");
    let p = bin()
        .arg("pose")
        .arg(&hand)
        .arg("--rig")
        .arg(&rig)
        .args(["--preset", "power", "--json", "--out"])
        .arg(&posed)
        .json();
    assert_rel(
        poses[2]["volume_mm3"].as_f64().unwrap(),
        p["poses"][0]["volume_after"].as_f64().unwrap(), // pose scales the metre rig to mm itself
        1e-7,                                            // the demo's pose as its float32 STL
        "full pose volume vs morphwatt pose",
    );

    // The grasp space: `morphwatt grasp-space` over the same sequence.
    let g = bin()
        .arg("grasp-space")
        .arg(&hand)
        .arg("--rig")
        .arg(&rig)
        .args(["--preset", "power", "--steps", STEPS, "--json"])
        .json();
    assert_rel(
        d["grasp_space"]["volume_mm3"].as_f64().unwrap(),
        g["volume"].as_f64().unwrap(), // in mm: grasp-space scales the metre rig itself
        1e-9,
        "grasp space volume vs morphwatt grasp-space",
    );

    // Each pose's print: `morphwatt energy` on the STL the demo wrote (float32
    // coordinates, so agreement to 1e-4 rather than exactly).
    for (k, pose) in poses.iter().enumerate() {
        let stl: PathBuf = out.join(pose["mesh"].as_str().unwrap());
        let e = bin()
            .arg("energy")
            .arg(&stl)
            .args([
                "--material",
                "tpu",
                "--printer",
                "mk3s",
                "--layer-height",
                LAYER,
                "--supports",
                "--json",
            ])
            .json();
        for key in ["total", "bed", "hot_end", "melting", "motion", "idle"] {
            assert_rel(
                pose["energy_kj"][key].as_f64().unwrap(),
                e["energy_kj"][key].as_f64().unwrap(),
                1e-4,
                &format!("pose {k} energy {key} vs morphwatt energy"),
            );
        }
        assert_eq!(
            pose["layers"].as_u64().unwrap() as usize,
            e["layers"].as_array().unwrap().len(),
            "pose {k} layers"
        );
        // The print sits on the bed.
        let m = morphwatt::Mesh::load(&stl, morphwatt::LoadOptions { weld: true }).unwrap();
        assert!(
            m.measures().aabb.min[2].abs() < 1e-4,
            "pose {k} is not on the bed"
        );
    }
}

#[test]
fn the_bundled_hand_is_the_test_hand() {
    assert_eq!(
        std::fs::read(data::repo("data/meshes/hand_webxr_right.obj")).unwrap(),
        std::fs::read(data::mesh("hand_webxr_right.obj")).unwrap()
    );
}

#[test]
fn bad_arguments_are_named_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let cases: [(&[&str], &str); 6] = [
        (&["--mask-resolution", "4096"], "mask resolution"),
        (&["--preset", "fist"], "fist"),
        (&["--steps", "0"], "steps"),
        (&["--layer-height=-0.2"], "layer height"),
        (&["--material", "unobtainium"], "unobtainium"),
        (
            &[
                "--mesh",
                "/nonexistent/hand.obj",
                "--rig",
                "/nonexistent/r.json",
            ],
            "/nonexistent/",
        ),
    ];
    for (args, needle) in cases {
        let err = bin().arg("demo").args(args).arg("--out").arg(&out).fails();
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    // An output path that is a file: the error names it.
    let file = dir.path().join("file");
    std::fs::write(&file, "x").unwrap();
    let err = bin()
        .args(["demo", "--steps", "1", "--layer-height", "1", "--out"])
        .arg(&file)
        .fails();
    assert!(err.contains(&*file.to_string_lossy()));
}
