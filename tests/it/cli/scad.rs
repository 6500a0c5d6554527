//! The OpenSCAD adapter, for real: `morphwatt scad` writes a posed hand (or any
//! mesh), its grasp-space hull and a `.scad` module; OpenSCAD 2021.01
//! (`openscad`, Debian package `openscad`) renders them with `openscad -o`, and
//! the exported STL is measured with morphwatt's own loader. The tests fail,
//! not skip, without `openscad`: `tests/run` installs it.

use crate::common::{bin, data, generated_box, rel, Run};
use morphwatt::mesh::{LoadOptions, Mesh};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn webxr_rig() -> PathBuf {
    data::rig("hand_webxr_right.rig.json")
}

/// `morphwatt COMMAND` of the WebXR right hand with its rig, for the test's
/// own flags.
fn on_hand(command: &str) -> Command {
    let mut c = bin();
    c.arg(command)
        .arg(data::mesh("hand_webxr_right.obj"))
        .arg("--rig")
        .arg(webxr_rig());
    c
}

fn library() -> PathBuf {
    data::repo("plugins/openscad/morphwatt.scad")
}

/// `openscad` with binary STL export (f32: the STL morphwatt wrote, bit for
/// bit; OpenSCAD's ASCII STL keeps only 6 significant digits).
fn openscad(out: &Path, input: &Path, hard: bool) -> Output {
    let mut c = Command::new("openscad");
    if hard {
        c.arg("--hardwarnings");
    }
    c.args(["--export-format", "binstl", "-o"])
        .arg(out)
        .arg(input);
    c.output().unwrap_or_else(|e| {
        panic!("openscad could not be run ({e}): install it (apt-get install openscad)")
    })
}

/// Render `input` to an STL and load it.
fn render(dir: &Path, input: &Path) -> Mesh {
    let out = dir.join(format!(
        "{}.rendered.stl",
        input.file_stem().unwrap().to_string_lossy()
    ));
    let _ = std::fs::remove_file(&out);
    let o = openscad(&out, input, true);
    assert!(
        o.status.success(),
        "openscad {} failed ({}):\n{}",
        input.display(),
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    Mesh::load(&out, LoadOptions::default()).unwrap()
}

fn json(out: &Output) -> serde_json::Value {
    serde_json::from_slice(&out.stdout).unwrap()
}

fn scad_file(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// `morphwatt scad` of a box of `size` ("x,y,z", mm) generated as `box.stl`
/// in `d`, with `args`, writing to `d/out`: the command, to run.
fn scad_of_box(d: &Path, size: &str, args: &[&str], out: &str) -> Command {
    let mut c = bin();
    c.arg("scad")
        .arg(generated_box(d, "box.stl", size))
        .args(args)
        .arg("--out")
        .arg(d.join(out));
    c
}

#[test]
fn posed_hand_renders_with_the_posed_volume_in_mm() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The reference: `morphwatt pose` in the rig's units (m, so --scale 1).
    let posed = on_hand("pose")
        .args(["--preset", "power", "--scale", "1", "--json", "--out"])
        .arg(d.join("posed.obj"))
        .ok();
    let reference = json(&posed)["poses"][0]["volume_after"].as_f64().unwrap();
    assert!(reference > 0.0);
    let v = on_hand("scad")
        .args(["--preset", "power", "--scale", "1000", "--name", "hand"])
        .arg("--out")
        .arg(d.join("build"))
        .arg("--json")
        .json();
    let mm3 = reference * 1e9;
    let written = v["mesh"]["volume"].as_f64().unwrap();
    assert!(rel(written, mm3, 1e-6), "{written} vs {mm3}");
    assert_eq!(v["preset"], "power");
    assert_eq!(v["joints"].as_array().unwrap().len(), 20);
    assert_eq!(v["mesh"]["closed"], true);
    assert!(v["hull"].is_null());
    let scad = d.join("build/hand.scad");
    assert_eq!(v["scad"].as_str().unwrap(), scad.display().to_string());
    let text = std::fs::read_to_string(&scad).unwrap();
    assert!(text.contains("hand_preset = \"power\";"), "{text}");
    assert!(text.contains("hand_scale = 1000.0;"));
    assert!(text.contains("hand_rig_units = \"m\";"));
    assert!(!text.contains("module hand_hull"));

    // OpenSCAD renders the generated file, from another working directory:
    // the import path is relative to the .scad file.
    let m = render(d, &scad);
    let got = m.measures().volume;
    assert!(rel(got, mm3, 1e-5), "openscad's volume {got} vs {mm3}");
    assert!(m.validation().watertight);
    // In mm: the hand is about 0.2 m long.
    let ext = m.measures().aabb;
    let longest = (0..3).map(|k| ext.max[k] - ext.min[k]).fold(0.0, f64::max);
    assert!(longest > 100.0 && longest < 300.0, "{longest} mm");
}

#[test]
fn a_generated_box_scaled_by_2_has_8_times_the_volume() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let v = scad_of_box(d, "10,20,30", &["--scale", "2", "--json"], "b").json();
    assert_eq!(v["name"], "box");
    assert!((v["mesh"]["volume"].as_f64().unwrap() - 48000.0).abs() < 1e-9);
    let m = render(d, &d.join("b/box.scad"));
    let s = m.measures();
    // 10 x 20 x 30 mm, centred on the origin, times 2: exact in f32.
    assert!((s.volume - 48000.0).abs() < 1e-9, "{}", s.volume);
    assert_eq!(s.aabb.min, [-10.0, -20.0, -30.0]);
    assert_eq!(s.aabb.max, [10.0, 20.0, 30.0]);
}

#[test]
fn a_real_torus_scaled_by_2_has_8_times_trimeshs_volume() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let stats: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(data::repo("tests/data/stats.json")).unwrap(),
    )
    .unwrap();
    let reference = stats["torus.obj"]["volume"].as_f64().unwrap();
    bin()
        .arg("scad")
        .arg(data::mesh("torus.obj"))
        .args(["--scale", "2", "--name", "torus2", "--out"])
        .arg(d)
        .ok();
    let m = render(d, &d.join("torus2.scad"));
    assert_eq!(m.face_count(), 4608);
    let got = m.measures().volume;
    assert!(rel(got, 8.0 * reference, 1e-5), "{got} vs 8 x {reference}");
}

#[test]
fn the_hull_module_renders_and_holds_at_least_the_part() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let v = on_hand("scad")
        .args([
            "--preset", "power", "--t", "0.5", "--scale", "1000", "--hull", "--steps", "2",
            "--name", "hand", "--json", "--out",
        ])
        .arg(d.join("h"))
        .json();
    let part = v["mesh"]["volume"].as_f64().unwrap();
    let hull = v["hull"]["volume"].as_f64().unwrap();
    assert!(hull > part, "hull {hull} vs part {part}");
    let text = std::fs::read_to_string(d.join("h/hand.scad")).unwrap();
    assert!(text.contains("module hand_hull() {"));
    assert!(text.contains("  %hand_hull();"));
    assert!(text.contains("hand_t = 0.5;"));
    assert!(text.contains("hand_hull_steps = 2;"));

    // `use` gives the modules only: this file draws the hull alone (the
    // generated file's own top-level call does not run).
    let s = scad_file(
        d,
        "hull_only.scad",
        &format!("use <{}>\nhand_hull();\n", d.join("h/hand.scad").display()),
    );
    let m = render(d, &s);
    let got = m.measures().volume;
    assert!(rel(got, hull, 1e-5), "rendered hull {got} vs {hull}");
    assert!(got >= part);
    assert!(m.validation().watertight);
    // Opening hand.scad itself exports the part: the hull is a % background.
    let p = render(d, &d.join("h/hand.scad"));
    assert!(rel(p.measures().volume, part, 1e-5));
    // The hull of the sweep holds the posed hand's vertices (it is an
    // inscribed polytope of the ellipsoids' hull, so allow 1 mm).
    let inside = morphwatt::grasp::space::GraspSpace {
        ellipsoids: Vec::new(),
        centroid: [0.0; 3],
        area: 0.0,
        volume: hull,
        hull: m,
    }
    .fit(p.positions())
    .unwrap();
    assert!(inside.max_outside < 1.0, "{inside:?}");
    assert!(inside.fraction > 0.95, "{inside:?}");
}

#[test]
fn the_library_and_its_example_render() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scad_of_box(d, "10,20,30", &["--scale", "2", "--name", "part"], "p").ok();
    // The checked part on the bed (20 x 40 x 60, z from 0 to 60), a ghost
    // that is not exported, and the library's own import of part.stl at half
    // scale (10 x 20 x 30), lifted clear to z 85..115.
    let s = scad_file(
        d,
        "scene.scad",
        &format!(
            "use <{lib}>\nuse <{gen}>\n\
             assert(morphwatt_library_version() == 1);\n\
             assert(morphwatt_get(part_info(), \"scale\") == 2);\n\
             assert(morphwatt_get(part_info(), \"nothing\") == undef);\n\
             morphwatt_check(part_info()) morphwatt_on_bed(part_info()) part();\n\
             morphwatt_ghost() translate([100, 0, 0]) part();\n\
             morphwatt_hull(\"{stl}\", scale = 3);\n\
             translate([0, 0, 100]) morphwatt_part(\"{stl}\", scale = 0.5);\n",
            lib = library().display(),
            gen = d.join("p/part.scad").display(),
            stl = d.join("p/part.stl").display(),
        ),
    );
    let m = render(d, &s);
    let ms = m.measures();
    assert!(
        (ms.volume - (48000.0 + 6000.0)).abs() < 1e-6,
        "{}",
        ms.volume
    );
    assert_eq!(ms.aabb.min, [-10.0, -20.0, 0.0]);
    assert_eq!(ms.aabb.max, [10.0, 20.0, 115.0]);

    // A list that is not a generated info list fails the check.
    let s = scad_file(
        d,
        "foreign.scad",
        &format!(
            "use <{}>\nmorphwatt_check([[\"format\", \"x\"]]) cube(1);\n",
            library().display()
        ),
    );
    let o = openscad(&d.join("foreign.stl"), &s, true);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("morphwatt_check: expected"), "{err}");

    // The example, in a copy of the repository layout it expects.
    let r = d.join("repo");
    std::fs::create_dir_all(r.join("plugins/openscad/examples")).unwrap();
    std::fs::copy(library(), r.join("plugins/openscad/morphwatt.scad")).unwrap();
    let ex = r.join("plugins/openscad/examples/hand_on_bed.scad");
    std::fs::copy(
        data::repo("plugins/openscad/examples/hand_on_bed.scad"),
        &ex,
    )
    .unwrap();
    let out = on_hand("scad")
        .args([
            "--preset", "power", "--scale", "1000", "--hull", "--name", "hand", "--json", "--out",
        ])
        .arg(r.join("build/hand"))
        .ok();
    let part = json(&out)["mesh"]["volume"].as_f64().unwrap();
    let m = render(d, &ex);
    let s = m.measures();
    assert!(rel(s.volume, part, 1e-5), "{} vs {part}", s.volume);
    assert!(s.aabb.min[2].abs() < 1e-3, "not on the bed: {:?}", s.aabb);
    let cx = 0.5 * (s.aabb.min[0] + s.aabb.max[0]);
    let cy = 0.5 * (s.aabb.min[1] + s.aabb.max[1]);
    assert!(
        cx.abs() < 1e-3 && cy.abs() < 1e-3,
        "not centred: {:?}",
        s.aabb
    );
}

#[test]
fn a_deleted_stl_makes_openscad_warn_and_fail() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scad_of_box(d, "10,10,10", &["--name", "gone"], "g").ok();
    let stl = d.join("g/gone.stl");
    std::fs::remove_file(&stl).unwrap();
    let scad = d.join("g/gone.scad");
    let expect = format!("WARNING: Can't open import file '{}'", stl.display());
    for hard in [false, true] {
        let out = d.join("gone_out.stl");
        let o = openscad(&out, &scad, hard);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "hard {hard}: exit 0\n{err}");
        assert!(
            err.contains(&expect),
            "hard {hard}: no {expect:?} in\n{err}"
        );
        // Our echo comes first, with the command that regenerates the file.
        let echo = err
            .find("ECHO: \"morphwatt: gone() imports gone.stl (12 faces, volume 1000)")
            .unwrap_or_else(|| panic!("no echo in\n{err}"));
        assert!(echo < err.find(&expect).unwrap());
        assert!(err.contains("regenerate it: morphwatt scad "), "{err}");
        assert!(!out.exists());
    }
    // In a larger design the missing part only warns, unless --hardwarnings:
    // what the README documents.
    let s = scad_file(
        d,
        "bigger.scad",
        &format!("use <{}>\ngone();\ncube(5);\n", scad.display()),
    );
    let o = openscad(&d.join("bigger.stl"), &s, false);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains(&expect));
    let o = openscad(&d.join("bigger2.stl"), &s, true);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains(&expect));
}

#[test]
fn bad_input_is_an_error_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run = |args: &[&std::ffi::OsStr]| {
        let o = bin().arg("scad").args(args).output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        assert!(o.stdout.is_empty());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let os = |s: &str| std::ffi::OsString::from(s);
    // A missing mesh, with and without a rig.
    let missing = d.join("no_such_hand.obj");
    let out = d.join("o");
    let e = run(&[missing.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    assert!(e.starts_with("morphwatt: error: "), "{e}");
    assert!(e.contains(&missing.display().to_string()), "{e}");
    let e = run(&[
        missing.as_os_str(),
        "--rig".as_ref(),
        webxr_rig().as_os_str(),
        "--preset".as_ref(),
        "power".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert!(e.contains(&missing.display().to_string()), "{e}");
    assert!(!out.join("no_such_hand.scad").exists());
    // A missing rig, and a rig that is not JSON.
    let hand = data::mesh("hand_webxr_right.obj");
    let norig = d.join("no_rig.json");
    let e = run(&[
        hand.as_os_str(),
        "--rig".as_ref(),
        norig.as_os_str(),
        "--preset".as_ref(),
        "power".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert!(e.contains(&norig.display().to_string()), "{e}");
    let badrig = d.join("bad.rig.json");
    std::fs::write(&badrig, "{ not json").unwrap();
    let e = run(&[
        hand.as_os_str(),
        "--rig".as_ref(),
        badrig.as_os_str(),
        "--preset".as_ref(),
        "power".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert!(e.contains(&badrig.display().to_string()), "{e}");
    // An unknown preset lists the rig's presets.
    let e = run(&[
        hand.as_os_str(),
        "--rig".as_ref(),
        webxr_rig().as_os_str(),
        "--preset".as_ref(),
        "fist".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert!(e.contains("fist") && e.contains("power"), "{e}");
    // A rig without a pose.
    let e = run(&[
        hand.as_os_str(),
        "--rig".as_ref(),
        webxr_rig().as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert!(e.contains("--preset"), "{e}");
    // An output folder that cannot be made: a file is in the way.
    let file = d.join("a_file");
    std::fs::write(&file, "x").unwrap();
    let under = file.join("sub");
    let boxf = generated_box(d, "box.stl", "10,10,10");
    let e = run(&[boxf.as_os_str(), "--out".as_ref(), under.as_os_str()]);
    assert!(e.contains(&under.display().to_string()), "{e}");
    let e = run(&[boxf.as_os_str(), "--out".as_ref(), file.as_os_str()]);
    assert!(e.contains(&file.display().to_string()), "{e}");
    // Names and numbers.
    for (flag, value, says) in [
        ("--name", "module", "keyword"),
        ("--name", "2x", "digit"),
        ("--name", "a\"b", "letters"),
        ("--scale", "0", "--scale"),
        ("--scale", "-1", "--scale"),
        ("--scale", "inf", "--scale"),
    ] {
        let e = run(&[
            boxf.as_os_str(),
            os(&format!("{flag}={value}")).as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
        ]);
        assert!(e.contains(says), "{flag} {value}: {e}");
    }
    let e = run(&[
        boxf.as_os_str(),
        "--t".as_ref(),
        "0.5".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert!(e.contains("--t needs --rig"), "{e}");
}

/// A preset name with quotes, backslashes, a newline and non-ASCII text
/// reaches OpenSCAD as the same characters and cannot break the file.
#[test]
fn hostile_parameter_text_stays_inside_its_string() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut rig: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(webxr_rig()).unwrap()).unwrap();
    let evil = "po\"wer\\\"); cube(1000); echo(\"\nx\ty\u{1}é😀 // \\";
    let power = rig["presets"]["power"].clone();
    rig["presets"][evil] = power;
    rig["name"] = serde_json::Value::String("rig \"quoted\" \\ name".into());
    let rig_path = d.join("evil.rig.json");
    std::fs::write(&rig_path, serde_json::to_string(&rig).unwrap()).unwrap();
    let out = bin()
        .arg("scad")
        .arg(data::mesh("hand_webxr_right.obj"))
        .arg("--rig")
        .arg(&rig_path)
        .args([
            "--preset", evil, "--scale", "1000", "--name", "hand", "--json", "--out",
        ])
        .arg(d.join("e"))
        .ok();
    let part = json(&out)["mesh"]["volume"].as_f64().unwrap();
    // Include it (variables visible), switch its drawing off, and print the
    // code points OpenSCAD read for the two strings.
    let s = scad_file(
        d,
        "codes.scad",
        &format!(
            "include <{}>\nhand_render = false;\n\
             echo(PRESET = [for (c = hand_preset) ord(c)]);\n\
             echo(RIG = [for (c = hand_rig) ord(c)]);\n\
             cube(1);\n",
            d.join("e/hand.scad").display()
        ),
    );
    let o = openscad(&d.join("codes.stl"), &s, true);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let codes = |key: &str| -> Vec<u32> {
        let line = err
            .lines()
            .find(|l| l.starts_with(&format!("ECHO: {key} = [")))
            .unwrap_or_else(|| panic!("no {key} in\n{err}"));
        let inner = line.split('[').nth(1).unwrap().trim_end_matches(']');
        inner
            .split(',')
            .map(|x| x.trim().parse::<u32>().unwrap())
            .collect()
    };
    assert_eq!(
        codes("PRESET"),
        evil.chars().map(|c| c as u32).collect::<Vec<_>>()
    );
    assert_eq!(
        codes("RIG"),
        "rig \"quoted\" \\ name"
            .chars()
            .map(|c| c as u32)
            .collect::<Vec<_>>()
    );
    // The injected cube(1000) is text, not geometry: the 1 mm cube alone.
    let m = Mesh::load(d.join("codes.stl"), LoadOptions::default()).unwrap();
    assert!((m.measures().volume - 1.0).abs() < 1e-9);
    // And the generated file still renders the hand alone.
    let p = render(d, &d.join("e/hand.scad"));
    assert!(rel(p.measures().volume, part, 1e-5));
}

/// `--angles --degrees` poses as the preset with the same angles; angles
/// beyond a limit are clamped, warned about and listed in `NAME_clamped`.
#[test]
fn angles_in_degrees_match_the_preset_and_clamping_is_recorded() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scad = |extra: &[&str], out: &str| {
        on_hand("scad")
            .args(["--scale", "1000", "--name", "hand", "--json"])
            .args(extra)
            .arg("--out")
            .arg(d.join(out))
            .ok()
    };
    let preset = json(&scad(&["--preset", "power"], "p"));
    let finger = "0,60,75,45";
    let power = format!("35,40,30,35,{finger},{finger},{finger},{finger}");
    let o = scad(&["--angles", &power, "--degrees"], "a");
    let by_angles = json(&o);
    let (pa, aa) = (
        preset["angles"].as_array().unwrap(),
        by_angles["angles"].as_array().unwrap(),
    );
    assert_eq!(pa.len(), 20);
    for (p, a) in pa.iter().zip(aa) {
        assert!((p.as_f64().unwrap() - a.as_f64().unwrap()).abs() < 1e-12);
    }
    let (vp, va) = (
        preset["mesh"]["volume"].as_f64().unwrap(),
        by_angles["mesh"]["volume"].as_f64().unwrap(),
    );
    assert!(rel(vp, va, 1e-9), "{vp} vs {va}");
    let text = std::fs::read_to_string(d.join("a/hand.scad")).unwrap();
    assert!(text.contains("hand_preset = undef;"), "{text}");
    assert!(text.contains("hand_clamped = [];"));

    // index.pip_flexion (joint 6) far beyond its limit.
    let bent = format!("35,40,30,35,0,60,400,45,{finger},{finger},{finger}");
    let o = scad(&["--angles", &bent, "--degrees"], "c");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("warning: joint 6 (index.pip_flexion) clamped"),
        "{err}"
    );
    let v = json(&o);
    assert_eq!(v["clamped"], serde_json::json!([6]));
    let text = std::fs::read_to_string(d.join("c/hand.scad")).unwrap();
    assert!(
        text.contains("hand_clamped = [\"index.pip_flexion\"];"),
        "{text}"
    );
    // --strict refuses it instead.
    let o = on_hand("scad")
        .args(["--angles", &bent, "--degrees", "--strict", "--out"])
        .arg(d.join("s"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(!d.join("s/hand_webxr_right.scad").exists());
    // And the clamped hand renders in OpenSCAD.
    let m = render(d, &d.join("c/hand.scad"));
    assert!(rel(
        m.measures().volume,
        v["mesh"]["volume"].as_f64().unwrap(),
        1e-5
    ));
}
