//! The command line's one shape (issue 15): a closed stdout ends the process
//! quietly with status 0; the shared print settings (`PrintArgs`) reach the
//! demo and `scad --estimate` exactly as they reach `energy`; the shared pose
//! target (`PoseTarget`)
//! poses `scad` exactly as it poses `pose`; every `--json` is pretty and the
//! energy's is the model's estimate in kJ; library errors name the CLI's
//! flags only through the CLI.

use crate::common::bin;
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn hand() -> PathBuf {
    root().join("tests/data/hand_webxr_right.obj")
}

fn rig() -> PathBuf {
    root().join("data/rigs/hand_webxr_right.rig.json")
}

fn ok(out: Output) -> Output {
    assert!(
        out.status.success(),
        "exit {:?}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn json(out: Output) -> serde_json::Value {
    serde_json::from_slice(&ok(out).stdout).expect("JSON on stdout")
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// A generated sphere (mm) for commands that need a closed mesh.
fn sphere(dir: &Path, r: &str) -> PathBuf {
    let p = dir.join(format!("sphere_{r}.stl"));
    ok(bin()
        .args(["generate", "sphere"])
        .arg(&p)
        .args(["--size", r, "--segments", "48"])
        .output()
        .unwrap());
    p
}

/// `inspect` writing into a pipe whose reader is already gone gets EPIPE on
/// its first write; it must end with status 0 and no panic (`println!`
/// would panic with "failed printing to stdout").
#[test]
fn a_closed_pipe_ends_quietly_with_status_0() {
    for json in [false, true] {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let mut cmd = bin();
        // (in mm: the hand in metres would warn about its size on stderr)
        cmd.arg("inspect").arg(hand()).args(["--scale", "1000"]);
        if json {
            cmd.arg("--json");
        }
        let out = cmd.stdout(writer).stderr(Stdio::piped()).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "--json {json}: {err}");
        assert!(!err.contains("panicked"), "--json {json}: {err}");
        assert!(err.is_empty(), "--json {json}: {err}");
    }
}

/// As `morphwatt slice ... --json --points | head -1`: the reader takes one
/// line of an output far larger than a pipe's buffer and leaves; the writer
/// must notice, stop and exit 0.
#[test]
fn a_reader_that_leaves_early_is_not_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let s = sphere(dir.path(), "20");
    let mut child = bin()
        .arg("slice")
        .arg(&s)
        .args(["--layer-height", "0.05", "--json", "--points"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let mut first = [0u8; 2];
    std::io::Read::read_exact(&mut stdout, &mut first).unwrap();
    assert_eq!(&first, b"{\n", "pretty JSON starts with a lone brace");
    drop(stdout);
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// The demo takes every print setting of `energy`: with non-default ones
/// its estimate of a pose equals `morphwatt energy`'s on the STL the demo
/// wrote with the same flags (float32 STL coordinates: 1e-3, since the
/// float32 rounding can tip a discrete choice of the slicer model, a joint
/// of two infill lines or a vertex of the simplified path), and differs
/// from the default settings' (so the flags did reach it).
#[test]
fn the_demo_takes_the_print_settings_of_energy() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let print = [
        "--layer-height",
        "1",
        "--speed",
        "20",
        "--travel-speed",
        "90",
        "--infill",
        "grid",
        "--density",
        "12",
        "--perimeters",
        "1",
        "--nozzle-temp",
        "235C",
        "--bed-temp",
        "45C",
        "--temp-gradient",
        "0.2",
        "--min-layer-time",
        "0",
        "--price",
        "0.5",
        "--no-supports",
    ];
    let d = json(
        bin()
            .args(["demo", "--steps", "1", "--mask-resolution", "16", "--json"])
            .args(print)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap(),
    );
    let pose = &d["poses"][1];
    assert_eq!(d["layer_height_mm"].as_f64(), Some(1.0));
    let stl = out.join(pose["mesh"].as_str().unwrap());
    let energy = |flags: &[&str]| {
        json(
            bin()
                .arg("energy")
                .arg(&stl)
                .args(flags)
                .arg("--json")
                .output()
                .unwrap(),
        )
    };
    let e = energy(&print[..print.len() - 1]);
    for key in ["total", "bed", "hot_end", "melting", "motion", "idle"] {
        let (a, b) = (
            pose["energy_kj"][key].as_f64().unwrap(),
            e["energy_kj"][key].as_f64().unwrap(),
        );
        assert!(rel(a, b) < 1e-3, "{key}: demo {a} vs energy {b}");
    }
    let est = &pose["estimate"];
    assert!(
        rel(
            est["time_s"].as_f64().unwrap(),
            e["time_s"].as_f64().unwrap()
        ) < 1e-3
    );
    assert_eq!(est["support_columns"].as_u64(), Some(0), "--no-supports");
    assert!(
        rel(
            est["cost"].as_f64().unwrap(),
            0.5 * est["energy_kwh"].as_f64().unwrap()
        ) < 1e-12,
        "--price"
    );
    // Each layer's set-point is T_n + grad (z_k - z_min), z_min the bed.
    for l in est["layers"].as_array().unwrap() {
        let z = l["z"].as_f64().unwrap();
        let t = l["nozzle_temp_k"].as_f64().unwrap();
        assert!((t - (508.15 + 0.2 * z)).abs() < 1e-6, "z {z}: {t} K");
    }
    // The defaults give another print: the flags were not ignored.
    let default = energy(&["--layer-height", "1"]);
    assert!(
        rel(
            default["time_s"].as_f64().unwrap(),
            e["time_s"].as_f64().unwrap()
        ) > 0.05,
        "default {} s vs {} s",
        default["time_s"],
        e["time_s"]
    );
}

/// `scad` poses through the same `PoseTarget` as `pose`: the same preset,
/// time, iterations and clamping give the same angles and the same mesh
/// (the scad STL scaled by 1000 against pose's in metres), and an angle
/// beyond a joint's limit is refused under --strict by both.
#[test]
fn scad_and_pose_share_the_pose_target() {
    let dir = tempfile::tempdir().unwrap();
    let target = ["--preset", "pinch", "--t", "0.6", "--iterations", "4"];
    let p = json(
        bin()
            .arg("pose")
            .arg(hand())
            .arg("--rig")
            .arg(rig())
            .args(target)
            .arg("--out")
            .arg(dir.path().join("posed.stl"))
            .arg("--json")
            .output()
            .unwrap(),
    );
    let s = json(
        bin()
            .arg("scad")
            .arg(hand())
            .arg("--rig")
            .arg(rig())
            .args(target)
            .args(["--scale", "1000", "--name", "part", "--json", "--out"])
            .arg(dir.path().join("scad"))
            .output()
            .unwrap(),
    );
    let pose = &p["poses"][0];
    assert_eq!(s["angles"], pose["angles"]);
    assert_eq!(s["t"].as_f64(), Some(0.6));
    assert_eq!(s["iterations"], pose["iterations"]);
    let a = morphwatt::Mesh::load(
        dir.path().join("posed.stl"),
        morphwatt::LoadOptions { weld: true },
    )
    .unwrap();
    let b = morphwatt::Mesh::load(
        dir.path().join("scad/part.stl"),
        morphwatt::LoadOptions { weld: true },
    )
    .unwrap();
    // Both in mm: pose scales the metre rig itself, scad by --scale 1000.
    let (va, vb) = (a.measures().volume, b.measures().volume);
    assert!(rel(vb, va) < 1e-5, "scad {vb} mm3 vs pose {va} mm3");
    assert!(
        rel(
            s["rest_volume"].as_f64().unwrap(),
            pose["volume_before"].as_f64().unwrap()
        ) < 1e-9
    );
    // --strict refuses the same angles in both.
    let n = pose["angles"].as_array().unwrap().len();
    let far = vec!["170"; n].join(",");
    for cmd in ["pose", "scad"] {
        let out = bin()
            .arg(cmd)
            .arg(hand())
            .arg("--rig")
            .arg(rig())
            .args(["--angles", &far, "--degrees", "--strict", "--out"])
            .arg(dir.path().join(format!("strict_{cmd}.stl")))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{cmd}: {err}");
        assert!(err.contains("limit"), "{cmd}: {err}");
    }
}

/// `energy --json` is the model's estimate as it serializes, pretty: every
/// breakdown in kJ with `heaters` and `total` adding up, each layer's too,
/// the layers' energies summing to the job's less its heat-up, and
/// `eq27_melting_kj` the paper's Eq 27 (c_p (T_m - T_a) + L) m for the
/// deposited mass.
#[test]
fn energy_json_is_the_estimate_in_kj() {
    let dir = tempfile::tempdir().unwrap();
    let s = sphere(dir.path(), "10");
    let out = ok(bin()
        .arg("energy")
        .arg(&s)
        .args(["--material", "pla", "--layer-height", "0.5", "--json"])
        .output()
        .unwrap());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.starts_with("{\n  \""),
        "pretty: {}",
        &text[..40.min(text.len())]
    );
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let kj = |b: &serde_json::Value| {
        let f = |k: &str| b[k].as_f64().unwrap_or_else(|| panic!("{k} in {b}"));
        let heaters = f("heat_up") + f("bed") + f("hot_end");
        assert!(rel(f("heaters"), heaters) < 1e-12, "{b}");
        assert!(
            rel(f("total"), f("melting") + heaters + f("motion") + f("idle")) < 1e-12,
            "{b}"
        );
        f("total")
    };
    let total = kj(&v["energy_kj"]);
    let layers = v["layers"].as_array().unwrap();
    assert!(!layers.is_empty());
    let per_layer: f64 = layers.iter().map(|l| kj(&l["energy_kj"])).sum();
    let heat_up = v["energy_kj"]["heat_up"].as_f64().unwrap();
    assert!(per_layer <= total + 1e-9 && per_layer > 0.5 * (total - heat_up));
    // kWh: the same total in other units.
    assert!(rel(v["energy_kwh"].as_f64().unwrap(), total / 3600.0) < 1e-12);
    // Eq 27 for PLA (the built-in's c_p, T_m and L, at 22 C room).
    let pla = morphwatt::energy::material::lookup("pla").unwrap();
    let mass_kg = v["mass_g"].as_f64().unwrap() / 1e3;
    let eq27_kj = mass_kg
        * (pla.specific_heat_j_kg_k * (pla.melt_temp_k - 295.15) + pla.latent_heat_j_kg)
        / 1e3;
    assert!(
        rel(v["eq27_melting_kj"].as_f64().unwrap(), eq27_kj) < 1e-9,
        "{} vs {eq27_kj}",
        v["eq27_melting_kj"]
    );
    // No joule-keyed copy of the breakdown is left beside the kJ one.
    assert!(v.get("energy").is_none() && v.get("eq27_melting_j").is_none());
}

/// Every result command prints pretty JSON (two-space indent, one value per
/// line) through the one output path.
#[test]
fn every_json_is_pretty() {
    let dir = tempfile::tempdir().unwrap();
    let s = sphere(dir.path(), "5");
    let runs: Vec<Vec<std::ffi::OsString>> = vec![
        vec!["inspect".into(), s.clone().into(), "--json".into()],
        vec!["mvee".into(), s.clone().into(), "--json".into()],
        vec![
            "slice".into(),
            s.clone().into(),
            "--layer-height".into(),
            "2".into(),
            "--json".into(),
        ],
        vec![
            "energy".into(),
            s.clone().into(),
            "--layer-height".into(),
            "1".into(),
            "--json".into(),
        ],
        vec![
            "scad".into(),
            s.clone().into(),
            "--json".into(),
            "--out".into(),
            dir.path().join("scad").into(),
        ],
    ];
    for args in runs {
        let out = ok(bin().args(&args).output().unwrap());
        let text = String::from_utf8(out.stdout).unwrap();
        assert!(
            text.starts_with("{\n  \"") && text.ends_with("}\n"),
            "{args:?}"
        );
        serde_json::from_str::<serde_json::Value>(&text).unwrap();
        for line in text.lines() {
            let indent = line.len() - line.trim_start().len();
            assert!(indent % 2 == 0, "{args:?}: {line}");
            // One value per line: no compact `{"a":1,"b":2}` runs.
            assert!(
                !line.contains("\":{") && !line.contains(",\""),
                "{args:?}: {line}"
            );
        }
        assert!(text.lines().count() > 10, "{args:?}");
    }
}

/// A library error about a setting gets the flag appended by the CLI (the
/// library's own message names the setting, not the flag).
#[test]
fn errors_name_the_flag_of_the_setting() {
    let dir = tempfile::tempdir().unwrap();
    let s = sphere(dir.path(), "5");
    let cases: [(&[&str], &str, &str); 5] = [
        (
            &["energy", "--layer-height", "0"],
            "layer height",
            "(--layer-height)",
        ),
        (&["energy", "--speed=-1"], "speed", "(--speed)"),
        (
            &["energy", "--perimeters", "20000"],
            "perimeters 20000",
            "(--perimeters)",
        ),
        (
            &["slice", "--adaptive", "2,1"],
            "maximum layer height",
            "(--adaptive)",
        ),
        (
            &["scad", "--name", "cube", "--out", "x"],
            "name \"cube\"",
            "(--name)",
        ),
    ];
    for (args, says, flag) in cases {
        let out = bin()
            .arg(args[0])
            .arg(&s)
            .args(&args[1..])
            .current_dir(dir.path())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains(says) && err.trim_end().ends_with(flag),
            "{args:?}: {err}"
        );
    }
    // The library alone says nothing of flags.
    let e = morphwatt::scad::check_name("cube").unwrap_err().to_string();
    assert!(!e.contains("--"), "{e}");
    let mut settings = morphwatt::demo::DemoSettings::default_hand().unwrap();
    settings.scale = 0.0;
    let e = settings.validate().unwrap_err().to_string();
    assert!(e.contains("scale") && !e.contains("--"), "{e}");
}

/// `scad --estimate` takes the print settings of `energy` and writes the
/// same estimate into NAME.scad (as `NAME_print_*` variables) and its JSON;
/// a print setting without --estimate is refused (it would be ignored).
#[test]
fn scad_estimates_with_the_print_settings_of_energy() {
    let dir = tempfile::tempdir().unwrap();
    let s = sphere(dir.path(), "8");
    let print = [
        "--material",
        "pla",
        "--layer-height",
        "0.5",
        "--speed",
        "35",
        "--infill",
        "lines",
    ];
    let e = json(
        bin()
            .arg("energy")
            .arg(&s)
            .args(print)
            .arg("--json")
            .output()
            .unwrap(),
    );
    let out = dir.path().join("scad");
    let v = json(
        bin()
            .arg("scad")
            .arg(&s)
            .args(["--name", "ball", "--estimate", "--json", "--out"])
            .arg(&out)
            .args(print)
            .output()
            .unwrap(),
    );
    // Scale 1: the very mesh `energy` estimated, so the very numbers.
    assert_eq!(v["estimate"]["energy_kj"], e["energy_kj"]);
    assert_eq!(v["estimate"]["time_s"], e["time_s"]);
    let scad = std::fs::read_to_string(out.join("ball.scad")).unwrap();
    let var = |k: &str| -> f64 {
        let line = scad
            .lines()
            .find(|l| l.starts_with(&format!("ball_{k} = ")))
            .unwrap_or_else(|| panic!("ball_{k} in\n{scad}"));
        line.split(" = ")
            .nth(1)
            .unwrap()
            .trim_end_matches(';')
            .parse()
            .unwrap()
    };
    assert_eq!(
        var("print_energy_kj"),
        e["energy_kj"]["total"].as_f64().unwrap()
    );
    assert_eq!(var("print_mass_g"), e["mass_g"].as_f64().unwrap());
    assert_eq!(var("print_time_s"), e["time_s"].as_f64().unwrap());
    assert!(scad.contains("ball_print_material = \"pla\";"), "{scad}");
    // Without --estimate a print setting is refused by the parser.
    let o = bin()
        .arg("scad")
        .arg(&s)
        .args(["--speed", "35", "--out"])
        .arg(dir.path().join("x"))
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("--estimate"));
    assert!(!dir.path().join("x").exists());
}
