//! `gcode --save-energy`: on G-code sliced in the test by PrusaSlicer, the
//! bed set-points of the rewritten file (parsed back) are where each rule
//! says; every line without the tag is the original's and undoing the
//! tagged ones gives the original bytes; a second run gives the same bytes;
//! the savings agree with the printer's power model in closed form (the bed
//! held or not over the remaining time, the heaters' heat-up times); a rule
//! that does not apply says so; bad rules, another material's file, a
//! read-only file and a failed write leave the original untouched.

use crate::common::{bin, data, Run};
use std::path::{Path, PathBuf};
use std::process::Command;

const TAG: &str = " ; morphwatt save-energy ";

/// The mk3s profile's numbers (data/printers/mk3s.json).
const BED_C_J_K: f64 = 480.0;
const BED_K_W_K: f64 = 1.155;
const BED_P_W: f64 = 220.0;
const HOT_C_J_K: f64 = 12.0;
const HOT_K_W_K: f64 = 0.09;
const HOT_P_W: f64 = 40.0;
const ETA: f64 = 0.88;
const AMBIENT_C: f64 = 22.0;

/// The soft finger sliced by PrusaSlicer 2.5 (its defaults: the bed waited
/// for first, then the hot end) with a 60 C bed, 215 C nozzle and `extra`.
fn sliced(dir: &Path, name: &str, extra: &[&str]) -> PathBuf {
    let stl = dir.join("finger.stl");
    if !stl.exists() {
        std::fs::copy(data::mesh("softfinger_cable.stl"), &stl).unwrap();
    }
    let out = dir.join(name);
    let mut args: Vec<std::ffi::OsString> = [
        "--export-gcode",
        "--center",
        "100,100",
        "--first-layer-bed-temperature",
        "60",
        "--temperature",
        "215",
        "--first-layer-temperature",
        "215",
    ]
    .iter()
    .map(|a| a.into())
    .collect();
    args.extend(extra.iter().map(|a| a.into()));
    args.extend(["-o".into(), out.clone().into(), stl.into()]);
    crate::common::prusa_slicer(args);
    out
}

fn save(p: &Path, rules: &str, extra: &[&str]) -> serde_json::Value {
    bin()
        .args(["gcode", "--json", "--save-energy", rules])
        .args(extra)
        .arg(p)
        .json()
}

/// The original of a rewritten text, undone as the module doc says, by a
/// separate reading: inserted lines dropped, changed ones given their
/// innermost `was:` text.
fn undone(text: &str) -> String {
    let mut out = String::new();
    for l in text.split_inclusive('\n') {
        let body = l.trim_end_matches(['\n', '\r']);
        let eol = &l[body.len()..];
        let mut cur = body;
        let keep = loop {
            match cur.find(TAG) {
                None => break true,
                Some(p) => match cur[p..].find(", was: ") {
                    Some(q) => cur = &cur[p + q + ", was: ".len()..],
                    None => break false,
                },
            }
        };
        if keep {
            out.push_str(cur);
            out.push_str(eol);
        }
    }
    out
}

/// `(line index, M code, S)` of every bed command (`M140`/`M190`).
fn bed_commands(text: &str) -> Vec<(usize, u32, f64)> {
    text.lines()
        .enumerate()
        .filter_map(|(i, l)| {
            let cmd = l.split(';').next().unwrap().trim();
            let mut w = cmd.split_whitespace();
            let code = match w.next()? {
                "M140" => 140,
                "M190" => 190,
                _ => return None,
            };
            let s = w.find_map(|x| x.strip_prefix('S'))?.parse().ok()?;
            Some((i, code, s))
        })
        .collect()
}

fn layer_starts(text: &str) -> Vec<usize> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| *l == ";LAYER_CHANGE")
        .map(|(i, _)| i)
        .collect()
}

/// The heater's time at full power from ambient to `to_c`, s (the lumped
/// model's closed form).
fn heat_time(c: f64, k: f64, p: f64, to_c: f64) -> f64 {
    c / k * ((p / k) / (p / k - (to_c - AMBIENT_C))).ln()
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn bed_rules_put_the_bed_where_they_say_and_save_what_the_power_model_says() {
    let dir = tempfile::tempdir().unwrap();
    // 55 C for the other layers: PrusaSlicer's own M140 S55 at layer 2.
    let p = sliced(dir.path(), "f.gcode", &["--bed-temperature", "55"]);
    let original = std::fs::read_to_string(&p).unwrap();
    let plain = bin().args(["gcode", "--json"]).arg(&p).json();
    // Without --save-energy nothing changes.
    assert_eq!(std::fs::read_to_string(&p).unwrap(), original);
    let v = save(&p, "bed-min-after,bed-off-after:10", &[]);
    let text = std::fs::read_to_string(&p).unwrap();
    assert_eq!(v["written"], true);
    let layers = layer_starts(&text);
    let bed = bed_commands(&text);
    // Layer 1 at 60 C (the bed wait), layer 2 at PLA's minimum, 47 C
    // (T_g 58 C - 11.5 K, rounded up), from layer 11 off; nothing after
    // the first bed command of layer 2 is above 47 C.
    let (_, code, s) = bed[0];
    assert_eq!((code, s), (190, 60.0));
    assert!(bed[0].0 < layers[0]);
    let setpoint_at = |line: usize| {
        bed.iter()
            .rev()
            .find(|(i, _, _)| *i < line)
            .map(|b| b.2)
            .unwrap()
    };
    assert_eq!(setpoint_at(layers[1]), 47.0, "the bed as layer 2 starts");
    assert_eq!(setpoint_at(layers[10]), 0.0, "the bed as layer 11 starts");
    assert_eq!(setpoint_at(layers[1] + 1), 47.0);
    for &(i, _, s) in &bed {
        if i > layers[1] {
            assert!(s <= 47.0, "line {}: S{s}", i + 1);
        }
        if i > layers[10] {
            assert_eq!(s, 0.0, "line {}", i + 1);
        }
    }
    // Inserted just before the layer markers, tagged with the rule.
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[layers[1] - 1],
        "M140 S47 ; morphwatt save-energy bed-min-after:1"
    );
    assert_eq!(
        lines[layers[10] - 1],
        "M140 S0 ; morphwatt save-energy bed-off-after:10"
    );
    // PrusaSlicer's M140 S55 for the other layers, changed and tagged.
    assert!(text.contains("M140 S47 ; morphwatt save-energy bed-min-after:1, was: M140 S55"));
    // Every line without the tag is the original's, in order; undoing the
    // tagged ones gives the original bytes.
    let kept: Vec<&str> = lines.iter().copied().filter(|l| !l.contains(TAG)).collect();
    let mut orig = original.lines();
    for l in &kept {
        assert!(
            orig.any(|o| o == *l),
            "{l} is not an original line in order"
        );
    }
    assert_eq!(undone(&text), original);
    // The figures: the first rule's before is the plain estimate, each
    // rule's before the one before's after, and the total their chain.
    let r = v["rules"].as_array().unwrap();
    assert_eq!(r.len(), 2);
    assert_eq!(r[0]["rule"], "bed-min-after:1");
    assert_eq!(r[1]["rule"], "bed-off-after:10");
    let total = |x: &serde_json::Value| f(&x["energy_kj"]["total"]);
    assert_eq!(total(&r[0]["before"]), f(&plain["energy_kj"]["total"]));
    assert_eq!(total(&r[1]["before"]), total(&r[0]["after"]));
    assert_eq!(total(&v["total"]["after"]), total(&r[1]["after"]));
    let after = bin().args(["gcode", "--json"]).arg(&p).json();
    assert_eq!(f(&after["energy_kj"]["total"]), total(&v["total"]["after"]));
    // Neither rule changes the print time.
    assert_eq!(f(&after["time_s"]), f(&plain["time_s"]));
    // bed-off-after:10 in closed form: the bed held at 47 C (the
    // original's from layer 2 on after bed-min) is off from layer 11 on, and
    // an unpowered bed draws nothing while it cools, so the saving is the
    // holding power k (T - T_a) / eta times the time left: the layers'
    // times from layer 11 to the end of the file (the last runs to it).
    let t_rest: f64 = plain["layers"].as_array().unwrap()[10..]
        .iter()
        .map(|l| f(&l["time_s"]))
        .sum();
    let hold = |c: f64| BED_K_W_K * (c - AMBIENT_C) / ETA;
    let want = hold(47.0) * t_rest / 1e3;
    let got = f(&r[1]["saving"]["energy_kj"]);
    assert!(
        (got - want).abs() <= 1e-6 * want,
        "bed-off saving {got} kJ, the power model says {want} kJ"
    );
    // bed-min-after:1 in closed form: from layer 2 the original holds 55 C;
    // the rule's bed cools unpowered from 60 C (layer 1's) to 47 C, which
    // takes tau ln((60 - 22) / (47 - 22)), then holds 47 C.
    let tau = BED_C_J_K / BED_K_W_K;
    let t_cool = tau * ((60.0 - AMBIENT_C) / (47.0 - AMBIENT_C)).ln();
    let t2: f64 = plain["layers"].as_array().unwrap()[1..]
        .iter()
        .map(|l| f(&l["time_s"]))
        .sum();
    assert!(t_cool < t2);
    // The original: from 60 C it cools unpowered to 55 C, then holds it.
    // Its M140 S55 comes a few lines after the layer marker, after the Z
    // move (0.2 mm at the profile's 12 mm/s Z feed: under 0.02 s), during
    // which the original still holds 60 C: at most hold(60) x 0.02 s =
    // 1 J more saved than the closed form counts.
    let t_cool55 = tau * ((60.0 - AMBIENT_C) / (55.0 - AMBIENT_C)).ln();
    let want = (hold(55.0) * (t2 - t_cool55) - hold(47.0) * (t2 - t_cool)) / 1e3;
    let got = f(&r[0]["saving"]["energy_kj"]);
    assert!(
        got >= want - 1e-6 * want && got <= want + hold(60.0) * 0.02 / 1e3,
        "bed-min saving {got} kJ, the power model says {want} kJ"
    );
    // A second run of the same rules: the same bytes, nothing written.
    let v2 = save(&p, "bed-min-after,bed-off-after:10", &[]);
    assert_eq!(std::fs::read_to_string(&p).unwrap(), text);
    assert_eq!(v2["written"], false);
    // Two lines inserted, PrusaSlicer's M140 S55 changed.
    assert_eq!(f(&v2["reverted_lines"]), 3.0);
    assert_eq!(total(&v2["total"]["before"]), total(&r[0]["before"]));
    // Other rules on the rewritten file: as on the original.
    let q = dir.path().join("copy.gcode");
    std::fs::write(&q, &original).unwrap();
    save(&q, "bed-off-after:2", &[]);
    save(&p, "bed-off-after:2", &[]);
    assert_eq!(
        std::fs::read_to_string(&p).unwrap(),
        std::fs::read_to_string(&q).unwrap()
    );
}

#[test]
fn heat_together_saves_the_shorter_heat_up_and_says_when_it_does_not_apply() {
    let dir = tempfile::tempdir().unwrap();
    let p = sliced(dir.path(), "f.gcode", &["--bed-temperature", "60"]);
    let original = std::fs::read_to_string(&p).unwrap();
    let v = save(&p, "heat-together", &[]);
    let text = std::fs::read_to_string(&p).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // PrusaSlicer's bed wait is now a set-point followed by the hot end's,
    // and the bed is waited for after the hot end, before the first layer.
    let i = lines
        .iter()
        .position(|l| {
            l.starts_with("M140 S60 ; morphwatt save-energy heat-together, was: M190 S60")
        })
        .expect("the bed wait changed");
    assert_eq!(
        lines[i + 1],
        "M104 S215 ; morphwatt save-energy heat-together"
    );
    let m109 = lines
        .iter()
        .position(|l| l.starts_with("M109 S215"))
        .unwrap();
    assert!(m109 > i);
    assert_eq!(
        lines[m109 + 1],
        "M190 S60 ; morphwatt save-energy heat-together"
    );
    assert!(m109 + 1 < layer_starts(&text)[0]);
    assert_eq!(undone(&text), original);
    // Waited one after the other the heaters take the sum of their heat-up
    // times (less the moves between, during which the hot end heats);
    // together the longer one: the wait saved is the shorter one.
    let t_bed = heat_time(BED_C_J_K, BED_K_W_K, BED_P_W, 60.0);
    let t_hot = heat_time(HOT_C_J_K, HOT_K_W_K, HOT_P_W, 215.0);
    let r = &v["rules"][0];
    assert_eq!(r["applied"], true);
    let saved_wait = f(&r["saving"]["heat_wait_s"]);
    assert!(
        (saved_wait - t_bed.min(t_hot)).abs() < 1e-6,
        "saved {saved_wait} s of waiting, the heaters' model says {}",
        t_bed.min(t_hot)
    );
    assert!(f(&r["saving"]["energy_kj"]) > 0.0);
    // The moves take the same time (to rounding in the sum).
    assert!(f(&r["saving"]["time_s"]).abs() < 1e-9);
    // Run again: the same bytes. On a file whose hot end already heats
    // during the bed wait (Prusa's own start G-code) it does not apply and
    // says why; the file is not rewritten.
    save(&p, "heat-together", &[]);
    assert_eq!(std::fs::read_to_string(&p).unwrap(), text);
    let q = dir.path().join("prusa_start.gcode");
    let start = "M104 S215 ; set extruder temp\nM140 S60 ; set bed temp\nM190 S60 ; wait for bed temp\nM109 S215 ; wait for extruder temp\n";
    let prusa_like = original.replacen(
        "M190 S60 ; set bed temperature and wait for it to be reached\n",
        start,
        1,
    );
    assert_ne!(prusa_like, original);
    std::fs::write(&q, &prusa_like).unwrap();
    let v = save(&q, "heat-together,bed-off-after:100", &[]);
    for (k, why) in [
        (0, "already heats during the bed wait"),
        (1, "not more than 100"),
    ] {
        let r = &v["rules"][k];
        assert_eq!(r["applied"], false);
        assert!(r["note"].as_str().unwrap().contains(why), "{}", r["note"]);
        assert_eq!(r["saving"]["energy_kj"], 0.0);
    }
    assert_eq!(v["written"], false);
    assert_eq!(std::fs::read_to_string(&q).unwrap(), prusa_like);
}

#[test]
fn save_energy_refuses_bad_rules_other_materials_and_files_it_cannot_write() {
    let dir = tempfile::tempdir().unwrap();
    let p = sliced(dir.path(), "f.gcode", &["--bed-temperature", "60"]);
    let original = std::fs::read_to_string(&p).unwrap();
    // Unknown rule: the valid ones listed, the flag named.
    let e = bin()
        .args(["gcode", "--save-energy", "bed-min-after,bed-of"])
        .arg(&p)
        .fails();
    for want in [
        "unknown rule 'bed-of'",
        "bed-off-after",
        "bed-min-after",
        "heat-together",
        "--save-energy",
    ] {
        assert!(e.contains(want), "{want}: {e}");
    }
    // A PETG file: bed-off-after is refused for PETG, and the default
    // material (PLA) is refused for a PETG file.
    let petg = sliced(
        dir.path(),
        "petg.gcode",
        &["--bed-temperature", "85", "--filament-type", "PETG"],
    );
    let petg_text = std::fs::read_to_string(&petg).unwrap();
    let e = bin()
        .args([
            "gcode",
            "--material",
            "petg",
            "--save-energy",
            "bed-off-after",
        ])
        .arg(&petg)
        .fails();
    assert!(
        e.contains("petg needs a heated bed") && e.contains("--material"),
        "{e}"
    );
    let e = bin()
        .args([
            "gcode",
            "--material",
            "pla",
            "--save-energy",
            "bed-min-after",
        ])
        .arg(&petg)
        .fails();
    assert!(e.contains("sliced for PETG") && e.contains("(petg)"), "{e}");
    // Without --material, the file's own: PETG, refused for bed-off-after.
    let e = bin()
        .args(["gcode", "--save-energy", "bed-off-after"])
        .arg(&petg)
        .fails();
    assert!(e.contains("petg needs a heated bed"), "{e}");
    assert_eq!(std::fs::read_to_string(&petg).unwrap(), petg_text);
    // With its own material, PETG's minimum: 70 C (T_g 81 C - 11.5 K).
    let v = save(&petg, "bed-min-after", &[]);
    assert_eq!(v["material"], "petg");
    assert!(
        v["rules"][0]["note"].as_str().unwrap().contains("-> 70 C"),
        "{v}"
    );
    assert!(std::fs::read_to_string(&petg)
        .unwrap()
        .contains("M140 S70 ; morphwatt save-energy bed-min-after:1"));
    // A dry run writes nothing.
    let v = save(&p, "bed-off-after", &["--dry-run"]);
    assert_eq!(v["written"], false);
    assert!(f(&v["total"]["saving"]["energy_kj"]) > 0.0);
    assert_eq!(std::fs::read_to_string(&p).unwrap(), original);
    // Read-only: refused, untouched.
    let mut perm = std::fs::metadata(&p).unwrap().permissions();
    perm.set_readonly(true);
    std::fs::set_permissions(&p, perm.clone()).unwrap();
    let e = bin()
        .args(["gcode", "--save-energy", "bed-off-after"])
        .arg(&p)
        .fails();
    assert!(e.contains("f.gcode") && e.contains("read-only"), "{e}");
    assert_eq!(std::fs::read_to_string(&p).unwrap(), original);
    #[allow(clippy::permissions_set_readonly_false)]
    perm.set_readonly(false);
    std::fs::set_permissions(&p, perm).unwrap();
    // A write that fails part-way (the file-size limit stands in for a full
    // disk): the original as it was, no temporary file left.
    let blocks = original.len() / 2048;
    let out = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f {blocks}; exec \"$0\" gcode --save-energy bed-off-after \"$1\""
        ))
        .arg(env!("CARGO_BIN_EXE_morphwatt"))
        .arg(&p)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("f.gcode"));
    assert_eq!(std::fs::read_to_string(&p).unwrap(), original);
    let mut names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["f.gcode", "finger.stl", "petg.gcode"]);
}

#[test]
fn save_energy_and_annotate_run_as_a_prusaslicer_post_processing_script() {
    let dir = tempfile::tempdir().unwrap();
    let stl = dir.path().join("finger.stl");
    std::fs::copy(data::mesh("softfinger_cable.stl"), &stl).unwrap();
    let out = dir.path().join("finger.gcode");
    // The line a user puts in Print Settings > Output options >
    // Post-processing scripts: the file's material is its own (PETG here).
    let script = format!(
        "{} gcode --save-energy bed-min-after,heat-together --annotate",
        env!("CARGO_BIN_EXE_morphwatt")
    );
    let run = Command::new("prusa-slicer")
        .args([
            "--export-gcode",
            "--center",
            "100,100",
            "--filament-type",
            "PETG",
            "--first-layer-bed-temperature",
            "85",
            "--bed-temperature",
            "85",
            "--post-process",
            &script,
            "-o",
        ])
        .arg(&out)
        .arg(&stl)
        .output()
        .expect("prusa-slicer not found: apt-get install prusa-slicer");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let layers = layer_starts(&text);
    // The annotation's comment for layer 2 comes before the marker, the
    // rule's set-point just before that comment or after it: either way in
    // the gap between the last move of layer 1 and layer 2's marker.
    let gap = &lines[layers[0] + 1..layers[1]];
    assert!(
        gap.contains(&"M140 S70 ; morphwatt save-energy bed-min-after:1"),
        "{gap:?}"
    );
    assert!(text.contains("M104 S200 ; morphwatt save-energy heat-together"));
    // The summary is the estimate of the rewritten file.
    let plain = dir.path().join("plain.gcode");
    let untagged: String = text
        .split_inclusive('\n')
        .filter(|l| !l.starts_with("; morphwatt"))
        .collect();
    std::fs::write(&plain, untagged).unwrap();
    let v = bin()
        .args(["gcode", "--json", "--material", "petg"])
        .arg(&plain)
        .json();
    let kwh: f64 = text
        .lines()
        .find_map(|l| l.strip_prefix("; morphwatt energy_kwh = "))
        .unwrap()
        .parse()
        .unwrap();
    assert!((kwh - f(&v["energy_kwh"])).abs() <= 0.5e-4);
    assert!(text.contains("; morphwatt printer = mk3s, material = petg"));
}
