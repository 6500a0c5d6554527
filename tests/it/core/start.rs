//! `energy::start`: the order the heaters come up in. PrusaSlicer 2.5 writes
//! its own temperature commands around the start G-code; for each start
//! G-code here it slices a box, the G-code estimate times the heater waits
//! in the file PrusaSlicer wrote, and the mesh model (the same start G-code
//! through `--config`'s `start_gcode`) must take the order PrusaSlicer's
//! commands give and the same heat-up time.

use morphwatt::energy::gcode::{estimate_file, GcodeOptions};
use morphwatt::energy::material;
use morphwatt::energy::model::{self, PrintSettings};
use morphwatt::energy::printer::{self, Machine};
use morphwatt::energy::slicer_config::SlicerConfig;
use morphwatt::energy::start::HeatOrder;
use morphwatt::mesh::generate::cuboid;

/// Start G-codes and the order PrusaSlicer's commands around them make
/// (GCode.cpp: `M190` before the start G-code unless it sets the bed, `M104`
/// before and `M109` after it unless it sets the hot end).
const CASES: [(&str, HeatOrder); 5] = [
    // PrusaSlicer's default: no temperatures: M190, M104, G28, M109.
    ("G28 ; home all axes\nG1 Z5 F5000 ; lift nozzle", HeatOrder::BedFirst),
    // Prusa's MK3S profile: both on, then both waited for.
    (
        "M104 S[first_layer_temperature]\nM140 S[first_layer_bed_temperature]\nG28 W\nM190 S[first_layer_bed_temperature]\nM109 S[first_layer_temperature]",
        HeatOrder::Together,
    ),
    // Only the bed: PrusaSlicer's M104 comes first, then the bed's wait.
    (
        "M140 S[first_layer_bed_temperature]\nM190 S[first_layer_bed_temperature]\nG28",
        HeatOrder::Together,
    ),
    // Only the hot end: PrusaSlicer's M190 comes first.
    ("G28\nM109 S[first_layer_temperature]", HeatOrder::BedFirst),
    // The hot end waited for before the bed is switched on.
    (
        "M109 S[first_layer_temperature]\nM190 S[first_layer_bed_temperature]\nG28",
        HeatOrder::HotEndFirst,
    ),
];

#[test]
fn the_heat_order_of_a_start_gcode_is_what_prusaslicer_writes() {
    let dir = tempfile::tempdir().unwrap();
    let stl = dir.path().join("box.stl");
    cuboid([20.0, 20.0, 2.0], [125.0, 105.0, 1.0])
        .save(&stl, None)
        .unwrap();
    let pla = material::resolve("pla").unwrap();
    let mk3s = printer::resolve("mk3s").unwrap();
    let mesh = morphwatt::mesh::Mesh::load(&stl, Default::default()).unwrap();
    let mut seen = Vec::new();
    for (i, (start, want)) in CASES.iter().enumerate() {
        assert_eq!(HeatOrder::of_start_gcode(start), *want, "{start}");
        // The model, through a config file's start_gcode (escaped newlines,
        // as PrusaSlicer saves it).
        let ini = format!(
            "temperature = 215\nfirst_layer_temperature = 215\nbed_temperature = 60\nfirst_layer_bed_temperature = 60\nstart_gcode = {}\n",
            start.replace('\n', "\\n")
        );
        let mut s = PrintSettings::for_material(&pla);
        SlicerConfig::parse(&ini, "t.ini")
            .unwrap()
            .apply(&mut s)
            .unwrap();
        assert_eq!(s.heat_order, *want, "{start}");
        let m = model::estimate(&mesh, &pla, &mk3s, &s).unwrap();
        // PrusaSlicer's G-code of the same start, timed by the estimator.
        let cfg = dir.path().join(format!("c{i}.ini"));
        std::fs::write(&cfg, &ini).unwrap();
        let gcode = dir.path().join(format!("b{i}.gcode"));
        crate::common::prusa_slicer([
            "--export-gcode".as_ref(),
            "--load".as_ref(),
            cfg.as_os_str(),
            "--dont-arrange".as_ref(),
            "-o".as_ref(),
            gcode.as_os_str(),
            stl.as_os_str(),
        ]);
        let g = estimate_file(
            &gcode,
            &GcodeOptions::new(mk3s.clone(), pla.clone(), s.ambient_k),
        )
        .unwrap();
        // Within 3 %: the start G-code's own moves (homing, the lift) run
        // while a heater heats and are not waits in the G-code; the model
        // does not move. A wrong order is 30-50 % off.
        let rel = (m.heat_up_s - g.heat_wait_s).abs() / g.heat_wait_s;
        assert!(
            rel < 0.03,
            "{want:?}: model heats {} s, PrusaSlicer's G-code waits {} s",
            m.heat_up_s,
            g.heat_wait_s
        );
        seen.push((*want, m.heat_up_s));
    }
    // Heating both at once is the quickest; one after the other takes
    // about the sum.
    let t = |o| seen.iter().find(|(w, _)| *w == o).unwrap().1;
    assert!(t(HeatOrder::Together) < t(HeatOrder::BedFirst));
    assert!(t(HeatOrder::Together) < t(HeatOrder::HotEndFirst));
}

#[test]
fn one_after_the_other_takes_the_sum_and_together_the_longer() {
    let mk3s = printer::resolve("mk3s").unwrap();
    let (bed, hot) = (Some(333.15), Some(488.15));
    let alone = |bed_k, hot_k| {
        let mut m = Machine::new(&mk3s, 295.15);
        HeatOrder::Together.heat(&mut m, bed_k, hot_k).unwrap()
    };
    let (t_bed, t_hot) = (alone(bed, None), alone(None, hot));
    let order = |o: HeatOrder| {
        let mut m = Machine::new(&mk3s, 295.15);
        o.heat(&mut m, bed, hot).unwrap()
    };
    assert!(t_bed > 0.0 && t_hot > 0.0);
    assert!((order(HeatOrder::BedFirst) - (t_bed + t_hot)).abs() < 1e-6 * t_bed);
    assert!((order(HeatOrder::HotEndFirst) - (t_bed + t_hot)).abs() < 1e-6 * t_bed);
    assert!((order(HeatOrder::Together) - t_bed.max(t_hot)).abs() < 1e-6 * t_bed);
}
