//! The `morphwatt` command line: `inspect` output (table and JSON keys),
//! errors on stderr with a non-zero status, `generate` and `convert`.

use crate::common::data;
use crate::common::{bin, generated_box, slice_box, Run};

#[test]
fn inspect_json_has_the_documented_keys_and_values() {
    let v = bin()
        .args(["inspect", "--json"])
        .arg(data::mesh("softfinger_cable.stl"))
        .json();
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
        .arg(data::mesh("hand_smpl_lowres_open.obj"))
        .ok();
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

/// A mesh too large to measure in f64 is refused as the C ABI refuses it
/// (mw_mesh_measure, mw_mesh_validate), not printed with infinite figures.
#[test]
fn inspect_refuses_a_mesh_whose_measures_overflow() {
    let d = tempfile::tempdir().unwrap();
    for (s, what) in [("1e100", "area overflows"), ("1e200", "overflows")] {
        let big = d.path().join("big.obj");
        std::fs::write(
            &big,
            format!(
                "v 0 0 0\nv {s} 0 0\nv 0 {s} 0\nv 0 0 {s}\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
            ),
        )
        .unwrap();
        for json in [false, true] {
            let mut c = bin();
            c.arg("inspect").arg(&big);
            if json {
                c.arg("--json");
            }
            let out = c.output().unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(1), "{s}: {err}");
            assert!(out.stdout.is_empty(), "{s}: printed figures");
            assert!(
                err.contains("invalid mesh") && err.contains(what),
                "{s}: {err}"
            );
        }
    }
    // At 1e50 every figure fits: inspected as usual.
    let ok = d.path().join("ok.obj");
    std::fs::write(
        &ok,
        "v 0 0 0\nv 1e50 0 0\nv 0 1e50 0\nv 0 0 1e50\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
    )
    .unwrap();
    let v = bin().args(["inspect", "--json"]).arg(&ok).json();
    let vol = v["volume"].as_f64().unwrap();
    assert!((vol / (1e150 / 6.0) - 1.0).abs() < 1e-12, "{vol}");
}

/// The side files of `morph --handles` and `integrate --layers` are read as
/// the library reads its inputs: a directory or a device is refused by name
/// without reading it.
#[test]
fn side_files_that_are_no_regular_files_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let zero = d.path().join("zero.json");
    std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
    for (h, says) in [
        (zero.as_path(), "not a regular file"),
        (d.path(), "directory"),
    ] {
        let err = bin()
            .arg("morph")
            .arg(data::mesh("torus.obj"))
            .arg("--handles")
            .arg(h)
            .arg("--out")
            .arg(d.path().join("o.off"))
            .fails();
        assert!(err.contains(says) && err.contains("handles file"), "{err}");
    }
    let log = d.path().join("p.csv");
    std::fs::write(&log, "0,100\n1,100\n").unwrap();
    for (l, says) in [
        (zero.as_path(), "not a regular file"),
        (d.path(), "directory"),
    ] {
        let err = bin()
            .arg("integrate")
            .arg(&log)
            .arg("--layers")
            .arg(l)
            .fails();
        assert!(
            err.contains(says) && err.contains("layer times file"),
            "{err}"
        );
    }
    for p in [zero.as_path(), d.path()] {
        let err = bin().arg("integrate").arg(p).fails();
        assert!(err.contains("power log"), "{err}");
    }
}

#[test]
fn generate_and_convert_preserve_the_analytic_box() {
    let d = tempfile::tempdir().unwrap();
    let stl = d.path().join("box.stl");
    bin()
        .args(["generate", "box", "--size", "10,20,30"])
        .arg(&stl)
        .ok();
    let off = d.path().join("box4.off");
    bin()
        .arg("convert")
        .arg(&stl)
        .arg(&off)
        .args(["--subdivide", "2"])
        .ok();
    let v = bin().args(["inspect", "--json"]).arg(&off).json();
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

/// `morph`: the torus (2304 vertices) with x < -1 fixed and x > 1 lifted by 0.2.
#[test]
fn morph_writes_the_deformed_mesh_and_the_documented_json() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = morphwatt::Mesh::load(
        data::mesh("torus.obj"),
        morphwatt::LoadOptions { weld: false },
    )
    .unwrap();
    let p = mesh.positions();
    let fixed: Vec<usize> = (0..p.len()).filter(|&i| p[i][0] < -1.0).collect();
    let moved: Vec<serde_json::Value> = (0..p.len())
        .filter(|&i| p[i][0] > 1.0)
        .map(|i| serde_json::json!({"index": i, "position": [p[i][0], p[i][1] + 0.2, p[i][2]]}))
        .collect();
    let h = dir.path().join("h.json");
    std::fs::write(
        &h,
        serde_json::json!({"fixed": fixed, "moved": moved}).to_string(),
    )
    .unwrap();
    for (method, weights) in [
        ("arap", "cotan"),
        ("laplacian", "uniform"),
        ("laplacian", "gauss"),
    ] {
        let out_path = dir.path().join(format!("{method}_{weights}.off"));
        let v = bin()
            .args(["morph"])
            .arg(data::mesh("torus.obj"))
            .arg("--handles")
            .arg(&h)
            .arg("--out")
            .arg(&out_path)
            .args([
                "--method",
                method,
                "--weights",
                weights,
                "--iterations",
                "4",
                "--json",
            ])
            .json();
        for k in [
            "energy",
            "iterations",
            "max_displacement",
            "volume_before",
            "volume_after",
            "timing",
        ] {
            assert!(v.get(k).is_some(), "{method}: JSON lacks {k}: {v}");
        }
        let expect_it = if method == "arap" { 4 } else { 1 };
        assert_eq!(v["iterations"], expect_it);
        assert_eq!(
            v["arap_energy"].as_array().unwrap().len(),
            if method == "arap" { 4 } else { 0 }
        );
        // The torus's volume, as the trimesh reference gives it (tests/data/stats.json).
        assert!((v["volume_before"].as_f64().unwrap() - 1.219).abs() < 1e-3);
        let md = v["max_displacement"].as_f64().unwrap();
        assert!(
            (0.2 - 1e-12..0.3).contains(&md),
            "{method}: max displacement {md}"
        );
        let back =
            morphwatt::Mesh::load(&out_path, morphwatt::LoadOptions { weld: false }).unwrap();
        assert_eq!(back.vertex_count(), mesh.vertex_count());
        assert_eq!(back.faces(), mesh.faces());
        for &i in &fixed {
            assert_eq!(back.positions()[i], p[i]);
        }
    }
}

#[test]
fn morph_errors_name_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let run = |handles: &str| {
        let h = dir.path().join("h.json");
        std::fs::write(&h, handles).unwrap();
        let err = bin()
            .args(["morph"])
            .arg(data::mesh("torus.obj"))
            .arg("--handles")
            .arg(&h)
            .arg("--out")
            .arg(dir.path().join("o.off"))
            .fails();
        assert!(
            !dir.path().join("o.off").exists(),
            "{handles}: an output was written"
        );
        err
    };
    let e = run("{\"fixed\": [0],\n \"moved\": [{\"index\": 1, \"position\": [0, 0]}]}");
    assert!(e.contains("h.json: line 2"), "{e}");
    assert!(run("{\"fixed\": [99999]}").contains("fixed[0] = 99999 is out of range"));
    assert!(
        run("{\"fixed\": [5], \"moved\": [{\"index\": 5, \"position\": [0,0,0]}]}")
            .contains("vertex 5 is both fixed and moved")
    );
    assert!(run("{}").contains("no fixed or moved vertex"));
    assert!(run("{\"fixd\": [1]}").contains("unknown field"));
    let err = bin()
        .args(["morph"])
        .arg(data::mesh("torus.obj"))
        .arg("--handles")
        .arg(dir.path().join("missing.json"))
        .arg("--out")
        .arg(dir.path().join("o.off"))
        .fails();
    assert!(err.contains("missing.json"));
}

#[test]
fn pose_writes_presets_sequences_and_the_documented_json() {
    let dir = tempfile::tempdir().unwrap();
    let out_path = dir.path().join("power.obj");
    let v = bin()
        .arg("pose")
        .arg(data::mesh("hand_webxr_right.obj"))
        .arg("--rig")
        .arg(data::rig("hand_webxr_right.rig.json"))
        .args(["--preset", "power", "--steps", "2", "--json", "--out"])
        .arg(&out_path)
        .json();
    for k in [
        "rig", "preset", "joints", "bound", "fixed", "free", "setup_s", "poses",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    let poses = v["poses"].as_array().unwrap();
    assert_eq!(poses.len(), 3);
    assert_eq!(v["joints"].as_array().unwrap().len(), 20);
    for (k, p) in poses.iter().enumerate() {
        let path = dir.path().join(format!("power_{k:03}.obj"));
        assert_eq!(p["out"].as_str().unwrap(), path.display().to_string());
        let m = morphwatt::mesh::Mesh::load(&path, Default::default()).unwrap();
        // The reported volume is the written mesh's (OBJ keeps 17 digits).
        let vol = m.measures().volume;
        assert!((p["volume_after"].as_f64().unwrap() / vol - 1.0).abs() < 1e-9);
        assert_eq!(p["closed"], true);
        assert!((p["t"].as_f64().unwrap() - k as f64 / 2.0).abs() < 1e-15);
    }
    assert!(poses[0]["volume_change"].as_f64().unwrap().abs() < 1e-12);
    assert!(poses[2]["volume_change"].as_f64().unwrap().abs() > 1e-4);

    // Angles in degrees, one clamped (a warning on stderr), or refused with --strict.
    let mut angles = vec!["0"; 20];
    angles[7] = "300";
    let a = angles.join(",");
    let out = bin()
        .arg("pose")
        .arg(data::mesh("hand_webxr_right.obj"))
        .arg("--rig")
        .arg(data::rig("hand_webxr_right.rig.json"))
        .args(["--angles", &a, "--degrees", "--out"])
        .arg(dir.path().join("one.stl"))
        .ok();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("warning") && err.contains("index.dip_flexion"),
        "{err}"
    );
    bin()
        .arg("pose")
        .arg(data::mesh("hand_webxr_right.obj"))
        .arg("--rig")
        .arg(data::rig("hand_webxr_right.rig.json"))
        .args(["--angles", &a, "--degrees", "--strict", "--out"])
        .arg(dir.path().join("two.stl"))
        .fails();
    assert!(!dir.path().join("two.stl").exists());
}

#[test]
fn pose_errors_name_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--preset".into(), "wave".into()], "capisce"),
        (vec!["--angles".into(), "0,0,0".into()], "3 joint angles"),
        (
            vec!["--preset".into(), "power".into(), "--t".into(), "2".into()],
            "[0, 1]",
        ),
    ];
    for (args, want) in cases {
        let err = bin()
            .arg("pose")
            .arg(data::mesh("hand_webxr_right.obj"))
            .arg("--rig")
            .arg(data::rig("hand_webxr_right.rig.json"))
            .args(&args)
            .arg("--out")
            .arg(dir.path().join("x.obj"))
            .fails();
        assert!(err.contains(want), "{args:?}: {err}");
    }
    // A rig file that is not a rig.
    let err = bin()
        .arg("pose")
        .arg(data::mesh("hand_webxr_right.obj"))
        .arg("--rig")
        .arg(data::mesh("torus.obj"))
        .args(["--preset", "power", "--out"])
        .arg(dir.path().join("x.obj"))
        .fails();
    assert!(err.contains("torus.obj"));
}

#[test]
fn grasp_space_prints_the_documented_json_and_writes_the_hull() {
    let dir = tempfile::tempdir().unwrap();
    let hull = dir.path().join("hull.stl");
    let obj = dir.path().join("probe.xyz");
    // Probe points: the hull's centroid region and one far point.
    std::fs::write(&obj, "0.015 -0.03 0.002\n0.016 -0.031 0.002\n10 10 10\n").unwrap();
    let v = bin()
        .arg("grasp-space")
        .arg(data::mesh("hand_webxr_right.obj"))
        .arg("--rig")
        .arg(data::rig("hand_webxr_right.rig.json"))
        .args(["--preset", "power", "--json", "--hull"])
        .arg(&hull)
        .arg("--object")
        .arg(&obj)
        .json();
    for k in ["ellipsoids", "centroid", "area", "volume", "hull", "fit"] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    let e = v["ellipsoids"].as_array().unwrap();
    assert_eq!(e.len(), 76);
    for k in [
        "pose",
        "bone",
        "center",
        "matrix",
        "semi_axes",
        "angles",
        "volume",
    ] {
        assert!(e[0].get(k).is_some(), "ellipsoid lacks {k}");
    }
    assert_eq!(e[75]["bone"], "palm");
    let m = morphwatt::mesh::Mesh::load(&hull, Default::default()).unwrap();
    let meas = m.measures();
    // Binary STL stores float32: agree to float precision.
    assert!((meas.volume / v["volume"].as_f64().unwrap() - 1.0).abs() < 1e-5);
    assert!((meas.area / v["area"].as_f64().unwrap() - 1.0).abs() < 1e-5);
    assert_eq!(v["fit"]["total"], 3);
    assert_eq!(v["fit"]["inside"], 2);
}

#[test]
fn slice_json_has_the_layers_of_a_box() {
    let (_dir, path, v) = slice_box("20,30,50", &["--layer-height", "5", "--json"]);
    let layers = v["layers"].as_array().unwrap();
    assert_eq!(layers.len(), 10);
    for l in layers {
        for k in ["z", "h_n", "area", "loops"] {
            assert!(l.get(k).is_some(), "missing {k}");
        }
        assert_eq!(l["loops"], 1);
        assert!((l["area"].as_f64().unwrap() - 600.0).abs() < 1e-6);
    }
    assert_eq!(v["open_chains"], 0);
    let err = bin()
        .arg("slice")
        .arg(&path)
        .args(["--layer-height", "0"])
        .fails();
    assert!(err.contains("layer height"));
}

#[test]
fn slice_adaptive_and_layer_error_print_the_documented_json() {
    let dir = tempfile::tempdir().unwrap();
    let a = generated_box(dir.path(), "a.stl", "20,30,50");
    let b = generated_box(dir.path(), "b.stl", "20,30,40");
    // Adaptive layers of a box: vertical walls allow d_max, the top and
    // bottom faces (n_z = 1) limit their layers to the cusp tolerance.
    let v = bin()
        .arg("slice")
        .arg(&a)
        .args(["--adaptive", "0.1,2", "--cusp", "0.5", "--json"])
        .json();
    let layers = v["layers"].as_array().unwrap();
    let t: Vec<f64> = layers
        .iter()
        .map(|l| l["thickness"].as_f64().unwrap())
        .collect();
    assert!((t.iter().sum::<f64>() - 50.0).abs() < 1e-9);
    assert!((t[0] - 0.5).abs() < 1e-12 && (t[1] - 2.0).abs() < 1e-12);
    bin()
        .arg("slice")
        .arg(&a)
        .args(["--adaptive", "0.1,2", "--layer-height", "1"])
        .fails();
    // Both boxes are centred on the origin: at a plane both cross, the 20 x 30
    // and the 20 x 30 sections coincide (error 0); b is 40 tall, so the planes
    // above z = 20 and below -20 cut only a.
    let v = bin()
        .arg("layer-error")
        .arg(&a)
        .arg(&b)
        .args(["--layer-height", "5", "--json"])
        .json();
    let layers = v["layers"].as_array().unwrap();
    assert_eq!(layers.len(), 10);
    for l in layers {
        let z = l["z"].as_f64().unwrap();
        if z.abs() < 20.0 {
            assert!(l["error"].as_f64().unwrap() < 1e-9, "{l}");
        } else {
            assert!(l["error"].is_null(), "{l}");
        }
    }
    assert_eq!(v["missing_layers"], 2);
    assert!(v["max_error"].as_f64().unwrap() < 1e-9);
}

#[test]
fn slice_features_give_a_fixed_length_vector_per_layer() {
    let (_dir, path, v) = slice_box(
        "20,20,10",
        &[
            "--layer-height",
            "2",
            "--features",
            "3",
            "--resolution",
            "16",
            "--json",
        ],
    );
    let layers = v["layers"].as_array().unwrap();
    assert_eq!(layers.len(), 5);
    for l in layers {
        let f = l["features"].as_array().unwrap();
        // 3 scales x 4 kernels x (mean, mean |.|).
        assert_eq!(f.len(), 24);
        // A square filling the model frame: the blur's mean over the full mask
        // is 1 minus what the zero padding loses on the border, 9/16 at each
        // corner and 12/16 along the edges: (n^2 - (4 (n - 2) 4 + 4 7) / 16) / n^2.
        let n = 16.0;
        let want = (n * n - (4.0 * (n - 2.0) * 4.0 + 4.0 * 7.0) / 16.0) / (n * n);
        assert!((f[0].as_f64().unwrap() - want).abs() < 1e-6, "{}", f[0]);
    }
    let err = bin()
        .arg("slice")
        .arg(&path)
        .args(["--layer-height", "2", "--features", "0", "--json"])
        .fails();
    assert!(err.contains("scales 0"));
}
