//! `dataset`, `dataset merge`, `train` and `predict` as a user runs them:
//! one seed gives the same bytes on any thread count, four shards merge to
//! the one-machine run, the labels are `morphwatt energy`'s figures for
//! the kept pose, numpy reads the arrays, a trained model predicts in the
//! documented shape, and bad input is named.

use crate::common::{bin, data, Run};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The bundled hand's mesh and rig at 1/6.7 of its size (fast).
fn hand(c: &mut Command) -> &mut Command {
    c.arg(data::repo("data/meshes/hand_webxr_right.obj"))
        .arg("--rig")
        .arg(data::rig("hand_webxr_right.rig.json"))
        .args(["--scale", "150"])
}

fn dataset(out: &Path, extra: &[&str], threads: &str) -> Command {
    let mut c = bin();
    c.arg("dataset");
    hand(&mut c).arg("--out").arg(out).args(extra);
    c.env("RAYON_NUM_THREADS", threads);
    c
}

/// Every file of a directory, by name, with its bytes.
fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn one_seed_gives_the_same_bytes_and_four_shards_merge_to_them() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n);
    let args = ["--poses", "7", "--seed", "11"];
    dataset(&d("one"), &args, "1").ok();
    dataset(&d("two"), &args, "2").ok();
    let one = files(&d("one"));
    // A manifest and three arrays per sample.
    assert_eq!(one.len(), 1 + 3 * 7);
    assert_eq!(one, files(&d("two")));
    let mut shards: Vec<PathBuf> = Vec::new();
    for i in 0..4 {
        let out = d(&format!("shard{i}"));
        let shard = format!("{i}/4");
        dataset(&out, &[&args[..], &["--shard", &shard]].concat(), "2").ok();
        shards.push(out);
    }
    // Merged in another order: the same set.
    let mut c = bin();
    c.args(["dataset", "merge"])
        .args([&shards[2], &shards[0], &shards[3], &shards[1]])
        .arg("--out")
        .arg(d("merged"));
    let r = c.json_or_text();
    assert!(r.contains("7 samples"), "{r}");
    assert_eq!(files(&d("merged")), one);
    // Another seed, other bytes.
    dataset(&d("other"), &["--poses", "7", "--seed", "12"], "2").ok();
    assert_ne!(files(&d("other")), one);

    // Missing, repeated and corrupted shards are named; nothing is written.
    let merge = |dirs: &[&PathBuf]| {
        let mut c = bin();
        c.args(["dataset", "merge"])
            .args(dirs)
            .arg("--out")
            .arg(d("bad"));
        c.fails()
    };
    let e = merge(&[&shards[0], &shards[1], &shards[2]]);
    assert!(e.contains("shard 3/4 is missing"), "{e}");
    let e = merge(&[&shards[0], &shards[1], &shards[2], &shards[2]]);
    assert!(e.contains("given twice"), "{e}");
    let victim = shards[1].join("sample-000002.masks.npy");
    let mut b = std::fs::read(&victim).unwrap();
    b[200] ^= 0xff;
    std::fs::write(&victim, b).unwrap();
    let e = merge(&[&shards[0], &shards[1], &shards[2], &shards[3]]);
    assert!(
        e.contains("sample-000002.masks.npy") && e.contains("corrupted"),
        "{e}"
    );
    std::fs::remove_file(shards[3].join("manifest.json")).unwrap();
    let e = merge(&[&shards[0], &shards[1], &shards[2], &shards[3]]);
    assert!(e.contains("shard3") && e.contains("manifest.json"), "{e}");
    assert!(!d("bad").exists());
}

/// Run and return stdout as text.
trait Text {
    fn json_or_text(&mut self) -> String;
}

impl Text for Command {
    fn json_or_text(&mut self) -> String {
        String::from_utf8(self.ok().stdout).unwrap()
    }
}

#[test]
fn the_labels_are_morphwatt_energy_of_the_kept_pose() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("set");
    dataset(&out, &["--poses", "2", "--seed", "4", "--keep-meshes"], "2").ok();
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
    for s in m["samples"].as_array().unwrap() {
        let set = &s["settings"];
        let f = set["speed_factor"].as_f64().unwrap();
        // PrusaSlicer's feature speeds (morphwatt's defaults) times the
        // factor, flag by flag.
        let speeds = [
            ("--perimeter-speed", 60.0),
            ("--external-perimeter-speed", 30.0),
            ("--small-perimeter-speed", 15.0),
            ("--infill-speed", 80.0),
            ("--solid-infill-speed", 20.0),
            ("--top-solid-infill-speed", 15.0),
            ("--support-material-speed", 60.0),
            ("--first-layer-speed", 30.0),
            ("--skirt-speed", 60.0),
        ];
        let mut c = bin();
        c.arg("energy")
            .arg(out.join(s["files"]["mesh"]["name"].as_str().unwrap()))
            .arg("--nozzle-temp")
            .arg(set["nozzle_temp_k"].as_f64().unwrap().to_string())
            .arg("--temp-gradient")
            .arg(set["temp_gradient_k_mm"].as_f64().unwrap().to_string())
            .arg("--layer-height")
            .arg(set["layer_height_mm"].as_f64().unwrap().to_string())
            .arg("--json");
        for (flag, v) in speeds {
            c.arg(flag).arg((v * f).to_string());
        }
        let e = c.json();
        let name = s["files"]["labels"]["name"].as_str().unwrap();
        let labels = read_f64_npy(&out.join(name));
        let layers = e["layers"].as_array().unwrap();
        assert_eq!(labels.len(), 2 * layers.len());
        for (k, l) in layers.iter().enumerate() {
            let ej = l["energy_kj"]["total"].as_f64().unwrap() * 1e3;
            assert!(
                (labels[2 * k] - ej).abs() <= 1e-9 * ej,
                "layer {k}: {} vs {ej}",
                labels[2 * k]
            );
            assert_eq!(labels[2 * k + 1], l["time_s"].as_f64().unwrap());
        }
        let total = e["energy_kj"]["total"].as_f64().unwrap() * 1e3;
        assert!((s["total_j"].as_f64().unwrap() - total).abs() <= 1e-9 * total);
    }
}

/// The values of a little-endian f64 npy file (version 1.0), read by hand
/// from the format's documented layout: magic, version, header length,
/// header, data.
fn read_f64_npy(p: &Path) -> Vec<f64> {
    let b = std::fs::read(p).unwrap();
    assert_eq!(&b[..8], b"\x93NUMPY\x01\x00");
    let n = u16::from_le_bytes([b[8], b[9]]) as usize;
    let header = std::str::from_utf8(&b[10..10 + n]).unwrap();
    assert!(header.contains("'descr': '<f8'"), "{header}");
    b[10 + n..]
        .chunks(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

#[test]
fn numpy_reads_the_arrays_as_the_manifest_describes_them() {
    let py = Path::new("/usr/bin/python3");
    let has_numpy = Command::new(py)
        .args(["-c", "import numpy"])
        .status()
        .is_ok_and(|s| s.success());
    assert!(
        has_numpy,
        "numpy for /usr/bin/python3 (Debian python3-numpy; tests/run installs it)"
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("set");
    dataset(&out, &["--poses", "2"], "2").ok();
    let script = r#"
import json, sys, numpy as np
d = sys.argv[1]
m = json.load(open(d + "/manifest.json"))
r = m["frame"]["resolution"]
px = (m["frame"]["side_mm"] / r) ** 2
for s in m["samples"]:
    masks = np.load(d + "/" + s["files"]["masks"]["name"])
    x = np.load(d + "/" + s["files"]["scalars"]["name"])
    y = np.load(d + "/" + s["files"]["labels"]["name"])
    assert masks.dtype == np.uint8 and masks.shape == (s["layers"], r, r), masks.shape
    assert x.dtype == np.float32 and x.shape == (s["layers"], len(m["scalars"]))
    assert y.dtype == np.float64 and y.shape == (s["layers"], 2)
    # The lit area is the section's area (less what leaves the frame).
    area = x[:, m["scalars"].index("area_mm2")]
    lit = masks.reshape(len(masks), -1).sum(axis=1) / 255.0 * px
    assert np.all(np.abs(lit - area) <= 0.01 * area + s["clipped_mm2"] + px), (lit, area)
    assert abs(y[:, 0].sum() + s["heat_up_j"] - s["total_j"]) <= 1e-6 * s["total_j"]
print("ok")
"#;
    let o = Command::new(py)
        .arg("-c")
        .arg(script)
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_trained_model_predicts_in_the_documented_shape_and_flags_extrapolation() {
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set");
    dataset(&set, &["--poses", "6"], "2").ok();
    let model = dir.path().join("m.safetensors");
    let r = bin()
        .arg("train")
        .arg(&set)
        .arg("--out")
        .arg(&model)
        .args(["--epochs", "2", "--json"])
        .json();
    assert_eq!(r["train_mse"].as_array().unwrap().len(), 2);
    let predict = |extra: &[&str]| {
        let mut c = bin();
        c.arg("predict")
            .arg(&model)
            .arg(data::repo("data/meshes/hand_webxr_right.obj"))
            .args(["--scale", "150", "--json"])
            .args(extra);
        c
    };
    let p = predict(&[]).json();
    let layers = p["layers"].as_array().unwrap();
    assert!(!layers.is_empty());
    let sum: f64 = layers.iter().map(|l| l["energy_j"].as_f64().unwrap()).sum();
    let total = p["total_kj"].as_f64().unwrap();
    assert!((sum / 1e3 + p["heat_up_kj"].as_f64().unwrap() - total).abs() < 1e-9 * total);
    for l in layers {
        assert!(l["z"].is_f64() && l["time_s"].as_f64().unwrap() > 0.0);
    }
    assert_eq!(p["extrapolated"], false);
    // Outside the trained set-points (-+ 10 K about 220 C): flagged, warned.
    let o = predict(&["--nozzle-temp", "250C"]).ok();
    let p: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(p["extrapolated"], true);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("nozzle_temp_k") && err.contains("outside the trained range"),
        "{err}"
    );
    // A missing or foreign model file.
    let e = bin()
        .arg("predict")
        .arg(dir.path().join("none.safetensors"))
        .arg(data::repo("data/meshes/hand_webxr_right.obj"))
        .fails();
    assert!(e.contains("none.safetensors"), "{e}");
    let e = bin()
        .arg("predict")
        .arg(set.join("manifest.json"))
        .arg(data::repo("data/meshes/hand_webxr_right.obj"))
        .fails();
    assert!(e.contains("not a safetensors"), "{e}");
}

#[test]
fn bad_families_are_named_and_leave_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("set");
    for (args, says) in [
        (&["--shard", "3/2"][..], "shard 3 of 2 does not exist"),
        (&["--poses", "0"], "--poses"),
        (&["--only", "wave"], "no preset \"wave\""),
        (&["--layer-height-range", "0.3:0.1"], "--layer-height-range"),
        (&["--nozzle-temp-range", "220C"], "LO:HI"),
        (&["--mask-resolution", "0"], "--mask-resolution"),
    ] {
        let e = dataset(&out, args, "2").fails();
        assert!(e.contains(says), "{args:?}: {e}");
        assert!(!out.exists());
    }
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("x"), "keep me").unwrap();
    let e = dataset(&out, &["--poses", "1"], "2").fails();
    assert!(e.contains("not an empty directory"), "{e}");
    assert_eq!(std::fs::read(out.join("x")).unwrap(), b"keep me");
    let e = bin()
        .arg("train")
        .arg(dir.path())
        .arg("--out")
        .arg(dir.path().join("m"))
        .fails();
    assert!(e.contains("no manifest.json"), "{e}");
}
