//! `energy::gcode`: closed-form checks of the planner (trapezoid, triangle,
//! junctions), filament accounting, the energy of heater waits and dwells,
//! bad input (the CLI is in cli::gcode), and the core check: files sliced here
//! by PrusaSlicer 2.5 and CuraEngine 4.13, whose own time and filament figures
//! we must match (time within 2%, filament within 0.5%).
//!
//! The slicer test needs `prusa-slicer` and `CuraEngine` (Debian packages
//! `prusa-slicer`, `cura-engine`) and Cura's definition files (from the
//! `cura` package; tests/run unpacks them and sets MORPHWATT_CURA_DEFS).
//! MORPHWATT_SKIP_SLICERS=1 skips it.

use crate::common::{cura_defs, data, parse_error_line, rel};
use morphwatt::energy::gcode::{estimate_file, estimate_reader, GcodeOptions, Junction, Slicer};
use morphwatt::energy::material::celsius;
use morphwatt::energy::printer::DEFAULT_AMBIENT_K;
use morphwatt::Error;
use std::path::Path;
use std::process::Command;

pub(crate) fn opts() -> GcodeOptions {
    GcodeOptions::named("mk3s", "pla").unwrap()
}

fn est(text: &str) -> morphwatt::Result<morphwatt::energy::gcode::GcodeEstimate> {
    estimate_reader(text.as_bytes(), &opts(), "<test>")
}

/// Closed-form trapezoid / triangle time of a move of length d from v0 to
/// v1 with nominal speed v and acceleration a.
fn trapezoid(d: f64, v0: f64, v: f64, v1: f64, a: f64) -> f64 {
    let d_acc = (v * v - v0 * v0) / (2.0 * a);
    let d_dec = (v * v - v1 * v1) / (2.0 * a);
    if d_acc + d_dec <= d {
        (v - v0) / a + (d - d_acc - d_dec) / v + (v - v1) / a
    } else {
        let peak = ((2.0 * a * d + v0 * v0 + v1 * v1) / 2.0).sqrt();
        (peak - v0) / a + (peak - v1) / a
    }
}

/// Limits that do not bind, accelerations 500 mm/s^2, no jerk.
const SETUP: &str = "M201 X10000 Y10000 Z10000 E10000\nM203 X1000 Y1000 Z1000 E1000\n\
                     M204 P500 R500 T500\nM205 X0 Y0 Z0 E0\n";

#[test]
fn one_move_from_rest_to_rest_is_the_closed_form_trapezoid() {
    // 100 mm at 100 mm/s, a = 500: accelerate 10 mm, cruise 80, decelerate 10.
    let e = est(&format!("{SETUP}G1 X100 F6000\n")).unwrap();
    let want = 2.0 * 100.0 / 500.0 + (100.0 - 100.0 * 100.0 / 500.0) / 100.0;
    assert!(rel(e.time_s, want, 1e-9), "{} vs {want}", e.time_s);
    assert!(rel(e.time_s, 1.2, 1e-9));
    assert_eq!(e.moves, 1);
}

#[test]
fn a_move_too_short_to_cruise_is_a_triangle() {
    // 5 mm: the peak is sqrt(a d) = 50 mm/s < 100; t = 2 sqrt(d / a).
    let e = est(&format!("{SETUP}G1 X5 F6000\n")).unwrap();
    let want = 2.0 * (5.0f64 / 500.0).sqrt();
    assert!(rel(e.time_s, want, 1e-9), "{} vs {want}", e.time_s);
}

#[test]
fn per_axis_limits_scale_speed_and_acceleration() {
    // A diagonal 30,40 (d = 50) at 100 mm/s: Y runs at 80 > 60 so v = 75;
    // accel 500 on Y is 400 > 300, so a = 375.
    let e = est(&format!("{SETUP}M203 Y60\nM201 Y300\nG1 X30 Y40 F6000\n")).unwrap();
    let want = trapezoid(50.0, 0.0, 75.0, 0.0, 375.0);
    assert!(rel(e.time_s, want, 1e-9), "{} vs {want}", e.time_s);
}

#[test]
fn collinear_moves_take_as_long_as_one_move() {
    for jerk in ["M205 X0 Y0 Z0 E0", "M205 X8 Y8 Z0.4 E4.5"] {
        for junction in [Junction::PerAxis, Junction::CuraXy] {
            let mut o = opts();
            o.junction = Some(junction);
            let one = estimate_reader(
                format!("{SETUP}{jerk}\nG1 X100 Y50 F6000\n").as_bytes(),
                &o,
                "one",
            )
            .unwrap();
            let two = estimate_reader(
                format!("{SETUP}{jerk}\nG1 X30 Y15 F6000\nG1 X100 Y50\n").as_bytes(),
                &o,
                "two",
            )
            .unwrap();
            assert_eq!(two.moves, 2);
            assert!(
                rel(one.time_s, two.time_s, 1e-9),
                "{jerk} {junction:?}: {} vs {}",
                one.time_s,
                two.time_s
            );
        }
    }
}

#[test]
fn many_short_moves_through_the_look_ahead_window_take_as_long_as_one() {
    // 1000 collinear 0.5 mm moves pass through several planning rounds (the
    // buffer holds 256); 64 moves of look-ahead (32 mm) are more than the
    // 10 mm needed to stop from 100 mm/s at 500 mm/s^2, so the head never
    // slows down between them.
    let mut g = format!("{SETUP}G1 X0.5 F6000\n");
    for k in 2..=1000 {
        g.push_str(&format!("G1 X{}\n", k as f64 * 0.5));
    }
    let many = est(&g).unwrap();
    assert_eq!(many.moves, 1000);
    let one = est(&format!("{SETUP}G1 X500 F6000\n")).unwrap();
    assert!(
        rel(many.time_s, one.time_s, 1e-9),
        "{} vs {}",
        many.time_s,
        one.time_s
    );
    assert!(rel(
        one.time_s,
        trapezoid(500.0, 0.0, 100.0, 0.0, 500.0),
        1e-9
    ));
}

#[test]
fn a_right_angle_turns_at_the_jerk_speed() {
    // Per axis (PrusaSlicer, Marlin 1.1): X jerk 20, Y jerk 5. The X move
    // starts at its safe speed 20, the Y move ends at its safe speed 5, and
    // they meet at min(20, 5) = 5 mm/s.
    let g = format!("{SETUP}M205 X20 Y5\nG1 X50 F6000\nG1 Y50\n");
    let e = estimate_reader(g.as_bytes(), &opts(), "corner").unwrap();
    assert_eq!(e.junction, Junction::PerAxis);
    let want = trapezoid(50.0, 20.0, 100.0, 5.0, 500.0) + trapezoid(50.0, 5.0, 100.0, 5.0, 500.0);
    assert!(rel(e.time_s, want, 1e-9), "{} vs {want}", e.time_s);
    // Stopping at the corner instead would be slower; not stopping faster.
    let stop = trapezoid(50.0, 20.0, 100.0, 0.0, 500.0) + trapezoid(50.0, 0.0, 100.0, 5.0, 500.0);
    assert!(e.time_s < stop - 1e-3);

    // Cura: the XY speed change as a vector is at most J = 8: the corner
    // at v turns at J / sqrt(2); a move from or to rest starts at J / 2.
    let mut o = opts();
    o.junction = Some(Junction::CuraXy);
    let g = format!("{SETUP}M205 X8 Y8\nG1 X50 F6000\nG1 Y50\n");
    let e = estimate_reader(g.as_bytes(), &o, "corner").unwrap();
    let j = 8.0 / 2f64.sqrt();
    let want = trapezoid(50.0, 4.0, 100.0, j, 500.0) + trapezoid(50.0, j, 100.0, 4.0, 500.0);
    assert!(rel(e.time_s, want, 1e-9), "{} vs {want}", e.time_s);
}

#[test]
fn arcs_are_as_long_as_the_circle() {
    // A half circle of radius 20 (length 20 pi) in I/J and in R form, at
    // low speed so that the time is close to length / speed.
    let jerk = "M205 X100 Y100\n";
    let ij = est(&format!(
        "{SETUP}{jerk}G1 X20 Y0 F600\nG2 X-20 Y0 I-20 J0\n"
    ))
    .unwrap();
    let r = est(&format!("{SETUP}{jerk}G1 X20 Y0 F600\nG2 X-20 Y0 R20\n")).unwrap();
    let line = 20.0 / 10.0;
    let arc = 20.0 * std::f64::consts::PI / 10.0;
    for e in [&ij, &r] {
        assert!(e.moves > 50, "{} segments", e.moves);
        assert!(
            rel(e.time_s, line + arc, 0.01),
            "{} vs {}",
            e.time_s,
            line + arc
        );
    }
    assert!(rel(ij.time_s, r.time_s, 1e-6));
}

#[test]
fn filament_counts_net_positive_extrusion() {
    // Absolute E with a retraction and its re-prime, then a reset.
    let abs = "M82\nG92 E0\nG1 X10 E5 F1200\nG1 E4\nG1 E5\nG1 X20 E8\nG92 E0\nG1 X30 E2\n";
    let e = est(abs).unwrap();
    assert!((e.filament_mm - 10.0).abs() < 1e-12, "{}", e.filament_mm);
    // Relative E, and a re-prime longer than the retraction (0.2 mm extra).
    let r = "M83\nG1 X10 E5 F1200\nG1 E-1\nG1 E1.2\nG1 X20 E3\nG1 X30 E-2\n";
    let e = est(r).unwrap();
    assert!((e.filament_mm - 8.2).abs() < 1e-12, "{}", e.filament_mm);
    let area = std::f64::consts::PI * 1.75 * 1.75 / 4.0;
    assert!(rel(e.volume_mm3, 8.2 * area, 1e-12));
    assert!(rel(e.mass_g, 8.2 * area * 1240.0 * 1e-6, 1e-12));
    // G91 makes E relative too.
    let e = est("G91\nG1 X10 E2 F1200\nG1 X10 E2\n").unwrap();
    assert!((e.filament_mm - 4.0).abs() < 1e-12);
}

#[test]
fn heater_waits_and_a_dwell_cost_the_closed_form_energy() {
    let o = opts();
    let p = &o.printer;
    let ta = DEFAULT_AMBIENT_K;
    let (sb, sh) = (celsius(60.0), celsius(215.0));
    let e = est("M190 S60\nM109 S215\nG4 S600\n").unwrap();
    let tb = p.bed.heat_time_s(ta, sb, ta).unwrap();
    let th = p.hot_end.heat_time_s(ta, sh, ta).unwrap();
    let kb = p.bed.steady_power_w(sb, ta).unwrap();
    let kh = p.hot_end.steady_power_w(sh, ta).unwrap();
    let eta = p.psu_efficiency;
    let b = e.energy;
    assert!(rel(e.heat_wait_s, tb + th, 1e-9));
    assert!(rel(e.time_s, 600.0, 1e-9));
    assert!(rel(
        b.heat_up_j,
        (p.bed.max_power_w * tb + p.hot_end.max_power_w * th) / eta,
        1e-9
    ));
    assert!(
        rel(b.bed_j, kb * (th + 600.0) / eta, 1e-9),
        "{} vs {}",
        b.bed_j,
        kb * (th + 600.0) / eta
    );
    assert!(rel(b.hot_end_j, kh * 600.0 / eta, 1e-9));
    assert!(rel(
        b.idle_j,
        p.electronics_w * (tb + th + 600.0) / eta,
        1e-9
    ));
    assert_eq!(b.motion_j, 0.0);
    assert_eq!(b.melting_j, 0.0);
}

#[test]
fn moves_drive_motors_and_melting_and_layers_split_the_total() {
    let g = "M83\n;LAYER_CHANGE\n;Z:0.2\nG1 Z0.2 F600\nG1 X50 E2 F1200\n;LAYER_CHANGE\n;Z:0.4\n\
             G1 Z0.4\nG1 X0 E3\n";
    let e = est(g).unwrap();
    assert_eq!(e.layers.len(), 2);
    assert_eq!(e.layers[0].z, 0.2);
    assert_eq!(e.layers[1].z, 0.4);
    assert!((e.layers[0].filament_mm - 2.0).abs() < 1e-12);
    assert!((e.layers[1].filament_mm - 3.0).abs() < 1e-12);
    let t: f64 = e.layers.iter().map(|l| l.time_s).sum();
    assert!(rel(t, e.time_s, 1e-9));
    let j: f64 = e.layers.iter().map(|l| l.energy.total_j()).sum();
    assert!(rel(j, e.energy.total_j(), 1e-9));
    let p = &opts().printer;
    let motion = (p.motors_hold_w + p.motion_w) * e.time_s / p.psu_efficiency;
    assert!(rel(e.energy.motion_j, motion, 1e-9));
    assert!(e.energy.melting_j > 0.0);
    // Cura and OrcaSlicer markers; the fallback for unknown files.
    let cura =
        est(";FLAVOR:Marlin\n;LAYER:0\nG1 Z0.3 F600\nG1 X5 E1\n;LAYER:1\nG1 Z0.5\nG1 X0 E2\n")
            .unwrap();
    assert_eq!(cura.slicer, Slicer::Cura);
    assert_eq!(cura.junction, Junction::CuraXy);
    assert_eq!(
        cura.layers.iter().map(|l| l.z).collect::<Vec<_>>(),
        [0.3, 0.5]
    );
    let orca =
        est("; generated by OrcaSlicer 2.0\n; CHANGE_LAYER\n; Z_HEIGHT: 0.25\nG1 X5 E1 F600\n")
            .unwrap();
    assert_eq!(orca.slicer, Slicer::OrcaSlicer);
    assert_eq!(orca.layers.len(), 1);
    assert_eq!(orca.layers[0].z, 0.25);
    let plain =
        est("G1 Z0.2 F600\nG1 X5 E1\nG1 X10 E2\nG1 Z0.4\nG1 X5 E3\nG1 Z5\nG1 X0\n").unwrap();
    assert_eq!(plain.slicer, Slicer::Unknown);
    assert_eq!(
        plain.layers.iter().map(|l| l.z).collect::<Vec<_>>(),
        [0.2, 0.4]
    );
}

#[test]
fn slicer_estimates_are_read() {
    let e = est(
        "; generated by PrusaSlicer 2.5.0\nG1 X1 F600\n; filament used [mm] = 1234.5\n\
         ; estimated printing time (normal mode) = 1d 2h 3m 4s\n",
    )
    .unwrap();
    assert_eq!(e.slicer, Slicer::PrusaSlicer);
    assert_eq!(e.slicer_time_s, Some(93784.0));
    assert_eq!(e.slicer_filament_mm, Some(1234.5));
    let c = est(";FLAVOR:Marlin\n;TIME:6666\n;Filament used: 0m\nG1 X1 F600\n;TIME_ELAPSED:12.5\n")
        .unwrap();
    assert_eq!(c.slicer_time_s, Some(12.5));
    assert_eq!(c.slicer_filament_mm, None);
    let c = est(";FLAVOR:Marlin\n;TIME:2249\n;Filament used: 1.5m\nG1 X1 F600\n").unwrap();
    assert_eq!(c.slicer_time_s, Some(2249.0));
    assert_eq!(c.slicer_filament_mm, Some(1500.0));
    let none = est("G1 X1 F600\n").unwrap();
    assert_eq!(none.slicer_time_s, None);
}

#[test]
fn unknown_words_are_counted_and_skipped() {
    let e = est("G1 X10 F600\nM9999 S1\nG29\nM420 S1\nX5\nG1 X20\n").unwrap();
    assert_eq!(e.unknown_words, 4);
    assert_eq!(e.moves, 2);
}

/// Real start G-code carries free text and vendor commands: PrusaSlicer's
/// MK3S start (`M862.3 P "MK3S"`, `M115 U3.13.2`), messages, Marlin object
/// labels, Klipper macros, Bambu's `M1002` flags, a byte-order mark. They
/// are counted and skipped, and the moves time as without them.
#[test]
fn vendor_commands_and_free_text_are_skipped_not_fatal() {
    let moves = "G1 X10 F600\nG1 X20 Y5\n";
    let plain = est(moves).unwrap();
    let noisy = format!(
        "\u{feff}M862.3 P \"MK3S\" ; printer model check\nM115 U3.13.2\n\
         M117 Printing...\nM486 A\"Shape-Box\"\nPRINT_START BED=60 EXTRUDER=215\n\
         SET_VELOCITY_LIMIT ACCEL=5000\nM1002 judge_flag timelapse_record_flag\n\
         M624 AQAAAAAAAAA=\nM106 P3 S255\n{moves}"
    );
    let e = est(&noisy).unwrap();
    assert_eq!(e.unknown_words, 9, "{:?}", e.warnings);
    assert_eq!(e.moves, plain.moves);
    assert!(rel(e.time_s, plain.time_s, 1e-12));
    // ... but a command that is run still rejects a malformed word.
    let (n, m) = parse_error_line(est("M117 hello world\nG1 X1 Yabc F600\n"));
    assert_eq!(n, 2);
    assert!(m.contains("malformed"), "{m}");
}

/// Limits out of the accepted range are errors, not infinite times.
#[test]
fn tiny_and_huge_limits_are_refused() {
    for cmd in [
        "M204 S0.000001",
        "M203 X0.0000001",
        "M201 X10000000000",
        "M205 X-1",
    ] {
        let (n, m) = parse_error_line(est(&format!("G1 X1 F600\n{cmd}\nG1 X2\n")));
        assert_eq!(n, 2, "{cmd}");
        assert!(m.contains(&cmd[..4]), "{cmd}: {m}");
    }
}

/// Without layer comments, a spiral vase's creeping Z gives one layer per
/// MIN_LAYER_STEP_MM of rise, not one per move.
#[test]
fn a_spiral_vase_without_comments_is_not_a_layer_per_move() {
    let mut t = String::from("G90\nM83\nG1 Z0.2 F600\n");
    for i in 0..2000 {
        let a = i as f64 * 0.1;
        let z = 0.2 + 0.001 * i as f64;
        t += &format!(
            "G1 X{:.3} Y{:.3} Z{z:.4} E0.01 F1800\n",
            50.0 + 20.0 * a.cos(),
            50.0 + 20.0 * a.sin()
        );
    }
    let e = est(&t).unwrap();
    // Z rises 2 mm: about 100 layers of 0.02 mm, far fewer than 2000 moves.
    let step = morphwatt::energy::gcode::MIN_LAYER_STEP_MM;
    let want = (2.0 / step) as usize;
    assert!(
        e.layers.len() <= want + 2 && e.layers.len() >= want / 2,
        "{}",
        e.layers.len()
    );
}

#[test]
fn a_truncated_file_gives_what_was_read_and_a_flag() {
    let full = est("G1 X10 F600\nG1 X20\n").unwrap();
    assert!(!full.truncated);
    // Cut mid-word: the letter has no number yet.
    let cut = est("G1 X10 F600\nG1 X20\nG1 X").unwrap();
    assert!(cut.truncated);
    assert!(rel(cut.time_s, full.time_s, 1e-12));
    assert!(!cut.warnings.is_empty());
    // Cut mid-number: the line parses but is flagged.
    let cut = est("G1 X10 F600\nG1 X20\nG1 X3").unwrap();
    assert!(cut.truncated);
    assert_eq!(cut.moves, 3);
}

#[test]
fn absurd_values_are_errors_naming_the_line() {
    let (n, m) = parse_error_line(est("G1 X1 F600\nM104 S-5\n"));
    assert_eq!(n, 2);
    assert!(m.contains("negative temperature"), "{m}");
    let (n, m) = parse_error_line(est("G28\nG1 X1 F0\n"));
    assert_eq!(n, 2);
    assert!(m.contains("feed rate"), "{m}");
    let (n, _) = parse_error_line(est("G1 X1 F-100\n"));
    assert_eq!(n, 1);
    let (n, m) = parse_error_line(est("G1 X1 F600\n\nG1 Xabc\n"));
    assert_eq!(n, 3);
    assert!(m.contains("malformed"), "{m}");
    let (n, _) = parse_error_line(est(&format!("G1 X1{} F600\n", "0".repeat(400))));
    assert_eq!(n, 1);
    let (n, _) = parse_error_line(est("G1 X1 F600\nM204 S0\n"));
    assert_eq!(n, 2);
    let (n, _) = parse_error_line(est("M190 S1000\n"));
    assert_eq!(n, 1);
}

#[test]
fn a_missing_file_is_an_io_error() {
    let r = estimate_file(Path::new("/nonexistent/x.gcode"), &opts());
    assert!(matches!(r, Err(Error::Io { .. })), "{r:?}");
}

// ---- real slicers -------------------------------------------------------

fn have(bin: &str) -> bool {
    Command::new(bin).arg("--help").output().is_ok()
}

fn run(cmd: &mut Command) -> (String, String) {
    let out = cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        out.status.success(),
        "{cmd:?} failed: {}",
        &err[err.len().saturating_sub(2000)..]
    );
    (String::from_utf8_lossy(&out.stdout).into_owned(), err)
}

/// The mk3s profile's limits, as Cura settings (Cura's estimator has no
/// other way to learn them, and writes none into the file).
const CURA_MK3S: &[&str] = &[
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
    "machine_width=250",
    "machine_depth=210",
    "machine_height=210",
    "mesh_position_x=100",
    "mesh_position_y=100",
    "layer_height=0.2",
    "infill_sparse_density=20",
];

#[test]
fn real_slicers_time_and_filament_match() {
    if std::env::var("MORPHWATT_SKIP_SLICERS").as_deref() == Ok("1") {
        eprintln!("real_slicers_time_and_filament_match: skipped (MORPHWATT_SKIP_SLICERS=1)");
        return;
    }
    assert!(
        have("prusa-slicer"),
        "prusa-slicer not found: apt-get install prusa-slicer"
    );
    assert!(
        have("CuraEngine"),
        "CuraEngine not found: apt-get install cura-engine"
    );
    let defs = cura_defs();
    let extruders = defs.join("../extruders");
    let dir = tempfile::tempdir().unwrap();
    // (mesh, scale, through Cura too): prints of 25-50 minutes. The two hands
    // and the torus are in tests/data; spot and the closed bunny, from the
    // larger shared set, are compared as well when it is present. Two meshes
    // (four when the shared set is there) through Cura keep the test short.
    let mut cases = vec![
        (data::mesh("hand_smpl_closed.obj"), 72.0, true),
        (data::mesh("hand_webxr_right.obj"), 318.0, true),
        (data::mesh("torus.obj"), 16.0, false),
    ];
    for name in ["spot.obj", "bunny_closed.obj"] {
        if let Some(src) = data::extra(name) {
            cases.push((src, 25.0, true));
        }
    }
    let mut rows = Vec::new();
    for (k, (src, scale, cura)) in cases.iter().enumerate() {
        let mesh = src.file_name().unwrap().to_string_lossy();
        let stl = dir.path().join(format!("{k}.stl"));
        run(Command::new("prusa-slicer")
            .args(["--export-stl", "--scale", &scale.to_string(), "-o"])
            .arg(&stl)
            .arg(src));
        // PrusaSlicer with its defaults (it writes them into the file).
        let pg = dir.path().join(format!("{k}_prusa.gcode"));
        run(Command::new("prusa-slicer")
            .args([
                "--export-gcode",
                "--center",
                "100,100",
                "--layer-height",
                "0.2",
            ])
            .args(["--fill-density", "20%", "-o"])
            .arg(&pg)
            .arg(&stl));
        let e = estimate_file(&pg, &opts()).unwrap();
        assert_eq!(e.slicer, Slicer::PrusaSlicer);
        let st = e
            .slicer_time_s
            .expect("PrusaSlicer writes its time estimate");
        let sf = e
            .slicer_filament_mm
            .expect("PrusaSlicer writes its filament length");
        rows.push((
            format!("{mesh} prusaslicer"),
            e.time_s,
            st,
            e.filament_mm,
            sf,
            e.layers.len(),
        ));
        if !cura {
            continue;
        }
        // CuraEngine with the mk3s limits; -v prints the real totals (the
        // file holds command-line placeholders, and per-layer TIME_ELAPSED).
        let cg = dir.path().join(format!("{k}_cura.gcode"));
        let mut cmd = Command::new("CuraEngine");
        cmd.env(
            "CURA_ENGINE_SEARCH_PATH",
            format!("{}:{}", defs.display(), extruders.display()),
        )
        .args(["slice", "-v", "-j"])
        .arg(defs.join("fdmprinter.def.json"));
        for s in CURA_MK3S {
            cmd.args(["-s", s]);
        }
        cmd.args(["-e0", "-s", "material_diameter=1.75", "-l"])
            .arg(&stl)
            .arg("-o")
            .arg(&cg);
        let (out, err) = run(&mut cmd);
        let log = format!("{out}\n{err}").replace('\r', "\n");
        let print_time: f64 = log
            .lines()
            .find_map(|l| l.strip_prefix("Print time (s): "))
            .and_then(|v| v.trim().parse().ok())
            .expect("CuraEngine -v prints 'Print time (s)'");
        let filament_m: f64 = log
            .lines()
            .find_map(|l| l.strip_prefix(";Filament used: "))
            .and_then(|v| v.trim().trim_end_matches('m').parse().ok())
            .expect("CuraEngine -v prints ';Filament used'");
        let e = estimate_file(&cg, &opts()).unwrap();
        assert_eq!(e.slicer, Slicer::Cura);
        assert_eq!(e.junction, Junction::CuraXy);
        let in_file = e.slicer_time_s.expect("Cura's TIME_ELAPSED comments");
        assert!(
            (in_file - print_time).abs() < 2.0,
            "{in_file} vs {print_time}"
        );
        rows.push((
            format!("{mesh} cura"),
            e.time_s,
            print_time,
            e.filament_mm,
            filament_m * 1000.0,
            e.layers.len(),
        ));
    }
    let mut bad = Vec::new();
    for (name, t, st, f, sf, layers) in &rows {
        let (dt, df) = ((t - st) / st * 100.0, (f - sf) / sf * 100.0);
        eprintln!(
            "{name:28} time {t:9.1} s vs {st:9.1} s ({dt:+.2}%)  filament {f:9.1} mm vs {sf:9.1} mm ({df:+.3}%)  {layers} layers"
        );
        if dt.abs() > 2.0 || df.abs() > 0.5 {
            bad.push(name.clone());
        }
        assert!(*layers > 50);
    }
    assert!(bad.is_empty(), "outside 2% time / 0.5% filament: {bad:?}");
}

#[test]
fn gcode_options_refuse_a_bad_room_temperature_before_reading() {
    let ok = GcodeOptions::named("mk3s", "pla").unwrap();
    ok.validate().unwrap();
    for bad in [0.0, -DEFAULT_AMBIENT_K, f64::NAN, f64::INFINITY] {
        let o = GcodeOptions {
            ambient_k: bad,
            ..ok.clone()
        };
        for e in [
            o.validate().unwrap_err(),
            // A file that does not exist: the options are the error.
            estimate_file(Path::new("/nonexistent/part.gcode"), &o).unwrap_err(),
            estimate_reader(&b"G1 X1\n"[..], &o, "<memory>").unwrap_err(),
        ] {
            assert_eq!(e.setting_name(), Some("ambient_k"), "{bad}: {e:?}");
            assert!(
                e.to_string()
                    .starts_with("invalid argument: ambient temperature"),
                "{e}"
            );
        }
    }
    // The printer's and the material's own checks come with it.
    let mut o = ok.clone();
    o.material.density_kg_m3 = -1.0;
    assert!(o.validate().is_err());
}
