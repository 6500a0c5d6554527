//! `energy --slicer cura`: the report is the G-code estimate of the G-code
//! CuraEngine wrote (`gcode` on the kept file gives the same figures); the
//! settings reach CuraEngine (CuraEngine run here by hand with the Cura
//! settings written out from Cura's own definitions gives the same G-code
//! figures; the layer count follows the layer height, the filament the
//! infill density, the temperatures the material's; the part is centred on
//! the bed); and a missing executable or missing definitions, a crashing,
//! silent or complaining CuraEngine, are errors naming them with how to
//! install them or with the engine's output.
//!
//! They need `CuraEngine` (Debian `cura-engine`) and Cura's definitions
//! ([`cura_defs`]: tests/run unpacks the `cura` package and sets
//! MORPHWATT_CURA_DEFS); MORPHWATT_SKIP_SLICERS=1 skips the real slices.

use crate::common::{bin, cura_defs, generated_box, Run};
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::Command;

fn skipped(name: &str) -> bool {
    let skip = std::env::var("MORPHWATT_SKIP_SLICERS").as_deref() == Ok("1");
    if skip {
        eprintln!("{name}: skipped (MORPHWATT_SKIP_SLICERS=1)");
    }
    skip
}

/// `morphwatt energy BOX --material pla --slicer cura ARGS --json`, with the
/// definitions directory `defs`, its G-code kept at `kept`.
fn energy_cura(mesh: &Path, defs: &Path, kept: &Path, args: &[&str]) -> serde_json::Value {
    bin()
        .env("MORPHWATT_CURA_DEFS", defs)
        .arg("energy")
        .arg(mesh)
        .args(["--material", "pla", "--slicer", "cura", "--json"])
        .args(args)
        .arg("--keep-gcode")
        .arg(kept)
        .json()
}

/// `morphwatt gcode --material pla --json FILE`.
fn gcode_json(file: &Path) -> serde_json::Value {
    bin()
        .args(["gcode", "--material", "pla", "--json"])
        .arg(file)
        .json()
}

/// The number after `prefix` on the first line that starts with it.
fn header(gcode: &str, prefix: &str) -> f64 {
    gcode
        .lines()
        .find_map(|l| l.strip_prefix(prefix))
        .unwrap_or_else(|| panic!("no `{prefix}` line"))
        .trim()
        .parse()
        .unwrap()
}

/// The X and Y extent of the extruding moves on the layers (`;LAYER:0` on),
/// the skirt left out: [min x, max x, min y, max y].
fn extrusion_extent(gcode: &str) -> [f64; 4] {
    let mut b = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    let (mut x, mut y, mut e) = (0.0, 0.0, 0.0);
    let (mut on, mut skirt) = (false, false);
    for l in gcode.lines() {
        on |= l.starts_with(";LAYER:0");
        if let Some(t) = l.strip_prefix(";TYPE:") {
            skirt = t == "SKIRT";
        }
        let code = l.split(';').next().unwrap_or("");
        let mut w = code.split_whitespace();
        if !matches!(w.next(), Some("G0" | "G1")) {
            continue;
        }
        let mut e1 = e;
        for f in w {
            let v: f64 = f[1..].parse().unwrap_or(f64::NAN);
            match &f[..1] {
                "X" => x = v,
                "Y" => y = v,
                "E" => e1 = v,
                _ => {}
            }
        }
        if on && !skirt && e1 > e && l.starts_with("G1") {
            b = [b[0].min(x), b[1].max(x), b[2].min(y), b[3].max(y)];
        }
        e = e1;
    }
    b
}

/// The Cura settings of `energy --material pla --printer mk3s
/// --layer-height 0.25 --infill grid --perimeters 3 --density D`, written
/// out here from Cura's setting names (fdmprinter.def.json) and morphwatt's
/// defaults (PrusaSlicer 2.5's: docs/algorithms.md's table), and the mk3s
/// profile's bed, height and limits.
fn expected_settings(density_pct: f64) -> Vec<String> {
    let w = 0.4;
    let mut s: Vec<String> = [
        "layer_height=0.25",
        "wall_line_count=3",
        "wall_thickness=1.2",
        "infill_pattern=grid",
        "skin_angles=[45,135]",
        "speed_print=60",
        "speed_wall=60",
        "speed_wall_x=60",
        "speed_wall_0=30",
        "speed_infill=80",
        "speed_topbottom=20",
        "speed_roofing=15",
        "roofing_layer_count=1",
        "speed_support=60",
        "speed_support_infill=60",
        "speed_layer_0=30",
        "speed_print_layer_0=30",
        "skirt_brim_speed=30",
        "speed_travel=130",
        "speed_travel_layer_0=130",
        "speed_slowdown_layers=1",
        "small_feature_max_length=40.840704496667314",
        "small_feature_speed_factor=50",
        "small_feature_speed_factor_0=100",
        "top_layers=3",
        "bottom_layers=3",
        "initial_bottom_layers=3",
        "infill_sparse_thickness=0.25",
        "support_infill_sparse_thickness=0.25",
        "skin_preshrink=1.2",
        "top_skin_preshrink=1.2",
        "bottom_skin_preshrink=1.2",
        "expand_skins_expand_distance=1.2",
        "top_skin_expand_distance=1.2",
        "bottom_skin_expand_distance=1.2",
        "skin_overlap_mm=0.02",
        "infill_overlap=10",
        "infill_overlap_mm=0.04",
        "infill_wipe_dist=0.1",
        "support_line_distance=2.6666666666666665",
        "retraction_extrusion_window=2",
        "roofing_angles=[45,135]",
        "top_thickness=0.75",
        "bottom_thickness=0.75",
        "min_infill_area=70",
        "zig_zaggify_infill=true",
        "adhesion_type=skirt",
        "skirt_line_count=1",
        "skirt_gap=6",
        "skirt_brim_minimal_length=0",
        "retraction_enable=true",
        "retraction_amount=2",
        "retraction_speed=40",
        "retraction_retract_speed=40",
        "retraction_prime_speed=40",
        "retraction_min_travel=2",
        "retraction_hop_enabled=false",
        "retraction_hop=0",
        "retraction_combing=off",
        "cool_min_layer_time=5",
        "cool_min_speed=10",
        "cool_lift_head=false",
        "support_enable=false",
        "material_print_temperature=215",
        "material_print_temperature_layer_0=215",
        "material_initial_print_temperature=215",
        "material_final_print_temperature=215",
        "material_bed_temperature=60",
        "material_bed_temperature_layer_0=60",
        "machine_heated_bed=true",
        "machine_width=250",
        "machine_depth=210",
        "machine_height=210",
        "machine_center_is_zero=false",
        "machine_gcode_flavor=RepRap (Marlin/Sprinter)",
        "machine_max_feedrate_x=200",
        "machine_max_feedrate_y=200",
        "machine_max_feedrate_z=12",
        "machine_max_feedrate_e=120",
        "machine_max_acceleration_x=1000",
        "machine_max_acceleration_y=1000",
        "machine_max_acceleration_z=200",
        "machine_max_acceleration_e=5000",
        "machine_acceleration=1250",
        "machine_max_jerk_xy=8",
        "machine_max_jerk_z=0.4",
        "machine_max_jerk_e=4.5",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for k in [
        "line_width",
        "wall_line_width",
        "wall_line_width_0",
        "wall_line_width_x",
        "skin_line_width",
        "roofing_line_width",
        "infill_line_width",
        "skirt_brim_line_width",
        "support_line_width",
    ] {
        s.push(format!("{k}={w}"));
    }
    // Cura's formula (fdmprinter.def.json): infill_line_width * 100 /
    // infill_sparse_density * 2 for the grid.
    s.push(format!("infill_sparse_density={density_pct}"));
    s.push(format!(
        "infill_line_distance={}",
        w * 100.0 / density_pct * 2.0
    ));
    s
}

/// CuraEngine run by hand on `stl` over `defs`' fdmprinter with
/// `settings` for the machine (material_diameter for the extruder, whose
/// definition sets it), the part centred, into `out`.
fn cura_by_hand(defs: &Path, stl: &Path, settings: &[String], out: &Path) {
    let mut cmd = Command::new("CuraEngine");
    cmd.args(["slice", "-j"])
        .arg(defs.join("fdmprinter.def.json"));
    for s in settings {
        cmd.args(["-s", s]);
    }
    cmd.args(["-e0", "-s", "material_diameter=1.75", "-l"])
        .arg(stl)
        .args(["-s", "center_object=true", "-o"])
        .arg(out);
    let o = cmd
        .output()
        .expect("CuraEngine runs (apt-get install cura-engine)");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn cura_backend_estimates_the_gcode_cura_engine_wrote_with_the_settings() {
    if skipped("cura_backend_estimates_the_gcode_cura_engine_wrote_with_the_settings") {
        return;
    }
    let defs = cura_defs();
    let dir = tempfile::tempdir().unwrap();
    // 20 x 30 x 10 mm: a box's G-code is the same from run to run.
    let mesh = generated_box(dir.path(), "box.stl", "20,30,10");
    let flags = [
        "--layer-height",
        "0.25",
        "--infill",
        "grid",
        "--perimeters",
        "3",
    ];
    let mut figures = Vec::new();
    for density in [30.0, 60.0] {
        let kept = dir.path().join(format!("kept{density}.gcode"));
        let d = density.to_string();
        let mut args = flags.to_vec();
        args.extend(["--density", d.as_str()]);
        let v = energy_cura(&mesh, &defs, &kept, &args);
        assert_eq!(v["backend"].as_str(), Some("cura"));
        assert_eq!(v["slicer"].as_str(), Some("cura"));
        assert_eq!(v["gcode"].as_str(), kept.to_str());
        // The report is the G-code estimate of the file it kept.
        let g = gcode_json(&kept);
        for k in ["time_s", "filament_mm", "energy_kwh", "heat_wait_s"] {
            assert_eq!(v[k].as_f64(), g[k].as_f64(), "{k}");
        }
        // CuraEngine by hand, with the settings written out here.
        let by_hand = dir.path().join(format!("hand{density}.gcode"));
        cura_by_hand(&defs, &mesh, &expected_settings(density), &by_hand);
        let h = gcode_json(&by_hand);
        for k in ["time_s", "filament_mm", "energy_kwh"] {
            let (got, want) = (v[k].as_f64().unwrap(), h[k].as_f64().unwrap());
            assert!(
                (got - want).abs() <= 1e-9 * want.abs(),
                "{k}: {got} from --slicer cura, {want} from CuraEngine by hand"
            );
        }
        let text = std::fs::read_to_string(&kept).unwrap();
        // 0.3 mm first layer (fdmprinter's layer_height_0), then 0.25 mm
        // layers to 10 mm: 1 + ceil(9.7 / 0.25) = 40.
        assert_eq!(header(&text, ";LAYER_COUNT:"), 40.0);
        assert_eq!(v["layers"].as_array().unwrap().len(), 40);
        assert_eq!(header(&text, ";Layer height:"), 0.25);
        // PLA's set-points, the heated bed on.
        for line in ["M104 S215", "M109 S215", "M140 S60", "M190 S60"] {
            assert!(text.lines().any(|l| l == line), "no `{line}`");
        }
        // Centred on the mk3s's 250 x 210 bed: the walls' outer edge is the
        // box less half a line.
        let [x0, x1, y0, y1] = extrusion_extent(&text);
        for (got, want) in [
            ((x0 + x1) / 2.0, 125.0),
            ((y0 + y1) / 2.0, 105.0),
            (x1 - x0, 20.0 - 0.4),
            (y1 - y0, 30.0 - 0.4),
        ] {
            assert!(
                (got - want).abs() < 0.05,
                "{got} vs {want}: {x0} {x1} {y0} {y1}"
            );
        }
        figures.push((
            v["filament_mm"].as_f64().unwrap(),
            v["time_s"].as_f64().unwrap(),
        ));
    }
    // The density reaches CuraEngine: 30 more percent of the sparse
    // volume. That volume: inside the 3 walls (1.2 mm), between the 3
    // bottom layers (0.3 + 2 x 0.25 mm) and the 3 top ones (0.75 mm); a
    // line of grid infill fills w x h, so the filament's volume grows by
    // 0.3 x the sparse volume, within 10 % (infill overlap, line ends).
    let sparse = (20.0 - 2.4) * (30.0 - 2.4) * (10.0 - 0.8 - 0.75);
    let filament_area = std::f64::consts::PI * 0.875 * 0.875;
    let want = 0.3 * sparse / filament_area;
    let got = figures[1].0 - figures[0].0;
    eprintln!(
        "cura box: filament {:.1} mm at 30 %, {:.1} mm at 60 % (+{got:.1}, {want:.1} expected); time {:.1} s, {:.1} s",
        figures[0].0, figures[1].0, figures[0].1, figures[1].1
    );
    assert!((got - want).abs() < 0.1 * want, "{got} vs {want}");
}

/// An executable script `name` in `dir` running `body`.
fn script(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, format!("#!/bin/sh\n{body}\n")).unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    p
}

#[test]
fn a_missing_failing_or_complaining_cura_engine_is_named_with_its_output() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = generated_box(dir.path(), "box.stl", "10,10,5");
    // A definitions directory as CuraEngine's lookup sees it.
    let defs = dir.path().join("defs");
    std::fs::create_dir(&defs).unwrap();
    std::fs::write(defs.join("fdmprinter.def.json"), "{}").unwrap();
    let run = |exe: &Path, defs: &Path| {
        bin()
            .env("MORPHWATT_CURA_DEFS", defs)
            .arg("energy")
            .arg(&mesh)
            .args(["--slicer", "cura", "--slicer-path"])
            .arg(exe)
            .fails()
    };
    let missing = dir.path().join("no-such-engine");
    let e = run(&missing, &defs);
    for n in [
        missing.to_str().unwrap(),
        "not found",
        "apt-get install cura-engine",
        "--slicer-path",
    ] {
        assert!(e.contains(n), "{n:?} not in {e}");
    }
    // Definitions missing where the variable points.
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let sh = script(dir.path(), "never-run", "exit 9");
    let e = run(&sh, &empty);
    for n in [
        empty.join("fdmprinter.def.json").to_str().unwrap(),
        "MORPHWATT_CURA_DEFS",
        "apt-get install cura",
        "--definition",
    ] {
        assert!(e.contains(n), "{n:?} not in {e}");
    }
    // A crash: its status and its stderr.
    let e = run(
        &script(
            dir.path(),
            "crashing",
            "echo 'Segmentation fault in slicer' >&2; exit 3",
        ),
        &defs,
    );
    assert!(
        e.contains("crashing") && e.contains("exit status: 3") && e.contains("Segmentation fault"),
        "{e}"
    );
    // Status 0 and no G-code.
    let e = run(&script(dir.path(), "silent", "exit 0"), &defs);
    assert!(e.contains("silent") && e.contains("wrote no G-code"), "{e}");
    // Status 0, a G-code file (the argument after -o), and an [ERROR] line:
    // an error with that line.
    let e = run(
        &script(
            dir.path(),
            "complaining",
            "while [ $# -gt 0 ]; do [ \"$1\" = -o ] && : > \"$2\"; shift; done\n\
             echo '[ERROR] Couldn'\"'\"'t find definition file with ID: my_extruder' >&2",
        ),
        &defs,
    );
    assert!(
        e.contains("complaining")
            && e.contains("[ERROR] Couldn't find definition file with ID: my_extruder"),
        "{e}"
    );
    // A named definition that is not there; --definition without cura.
    let e = bin()
        .env("MORPHWATT_CURA_DEFS", &defs)
        .arg("energy")
        .arg(&mesh)
        .args(["--slicer", "cura", "--slicer-path"])
        .arg(&sh)
        .args(["--definition", "/nonexistent/printer.def.json"])
        .fails();
    assert!(
        e.contains("/nonexistent/printer.def.json") && e.contains("not found"),
        "{e}"
    );
    let e = bin()
        .arg("energy")
        .arg(&mesh)
        .args(["--slicer", "prusa", "--definition", "x.def.json"])
        .fails();
    assert!(
        e.contains("--definition") && e.contains("--slicer cura"),
        "{e}"
    );
}

#[test]
fn a_printer_definition_gives_its_start_gcode_with_cura_placeholders_filled_in() {
    if skipped("a_printer_definition_gives_its_start_gcode_with_cura_placeholders_filled_in") {
        return;
    }
    let defs = cura_defs();
    let dir = tempfile::tempdir().unwrap();
    let mesh = generated_box(dir.path(), "box.stl", "20,20,5");
    // Cura 4.13's Ender-3: inherits creality_base (start G-code with a
    // purge line, end G-code `G1 X0 Y{machine_depth} ;Present print`),
    // which inherits fdmprinter; its extruder is in ../extruders.
    let def = defs.join("creality_ender3.def.json");
    let kept = dir.path().join("ender.gcode");
    let v = energy_cura(
        &mesh,
        &defs,
        &kept,
        &["--definition", def.to_str().unwrap()],
    );
    let g = gcode_json(&kept);
    assert_eq!(v["time_s"].as_f64(), g["time_s"].as_f64());
    let text = std::fs::read_to_string(&kept).unwrap();
    // The mk3s's depth (210 mm) wins over the Ender's 235, as every
    // setting passed does.
    assert!(
        text.lines().any(|l| l == "G1 X0 Y210 ;Present print"),
        "no filled-in end G-code"
    );
    assert!(
        text.contains("; Draw the first line"),
        "no start G-code of the definition"
    );
    let unfilled: Vec<&str> = text
        .lines()
        .filter(|l| l.split(';').next().unwrap_or("").contains('{'))
        .collect();
    assert!(unfilled.is_empty(), "{unfilled:?}");
    // The definition alone, without the ones it inherits: named with the
    // directories looked in.
    let lone = dir.path().join("lone");
    std::fs::create_dir(&lone).unwrap();
    std::fs::copy(&def, lone.join("creality_ender3.def.json")).unwrap();
    let e = bin()
        .env_remove("MORPHWATT_CURA_DEFS")
        .arg("energy")
        .arg(&mesh)
        .args(["--slicer", "cura", "--definition"])
        .arg(lone.join("creality_ender3.def.json"))
        .fails();
    assert!(
        e.contains("inherits `creality_base`") && e.contains(lone.to_str().unwrap()),
        "{e}"
    );
}
