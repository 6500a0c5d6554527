//! The energy model (energy::material, energy::printer, energy::model):
//! Eq 27 against a hand computation, the heater closed forms against a
//! numerical integration of the same ODE, the Machine's breakdown against the
//! closed forms, a printer profile against a published wall-power
//! measurement, the mesh model against the box's volume and the toolpath
//! length, invariants and bad input (the CLI is in cli::energy).

use crate::common::{rel, rel_diff};
use morphwatt::energy::bead::Bead;
use morphwatt::energy::material::{self, celsius, melting_energy_j, Material};
use morphwatt::energy::model::{estimate, PrintSettings, Skirt};
use morphwatt::energy::moves::{Cooling, Retraction, Speeds};
use morphwatt::energy::printer::{self, Heater, HeaterState, Machine, Printer};
use morphwatt::mesh::{generate, Mesh};
use morphwatt::slice::connect::Anchors;
use morphwatt::slice::infill::{InfillSettings, Pattern};
use morphwatt::slice::shells::{self, ShellSettings};
use morphwatt::slice::{slice, SliceSettings};
use morphwatt::Error;

const AMBIENT: f64 = 295.15;

#[test]
fn eq27_matches_a_hand_computation() {
    // PLA, 10 cm^3 from 22 C to 215 C:
    // m = 1240 kg/m^3 x 1e-5 m^3 = 0.0124 kg;
    // c dT + X = 1800 x 193 + 25000 = 372400 J/kg; E = 4617.76 J.
    let pla = material::lookup("PLA").unwrap();
    let e = melting_energy_j(&pla, 10_000.0, celsius(215.0), celsius(22.0));
    assert!(rel(e, 4617.76, 1e-12), "{e}");
    // ABS is amorphous (X = 0): 1040 x 1e-5 x 1700 x (255 - 22) = 4119.44 J.
    let abs = material::lookup("abs").unwrap();
    let e = melting_energy_j(&abs, 10_000.0, celsius(255.0), celsius(22.0));
    assert!(rel(e, 4119.44, 1e-12), "{e}");
    // The order of magnitude: about 0.1 kWh per kg of TPU at 230 C.
    let tpu = material::lookup("tpu").unwrap();
    let per_kg = tpu.heat_per_kg(celsius(230.0), AMBIENT) / 3.6e6;
    assert!((0.05..0.15).contains(&per_kg), "{per_kg} kWh/kg");
}

#[test]
fn materials_bed_data_follow_the_glass_transition_and_default_to_unknown() {
    // The built-in minimum bed is T_g - 11.5 K (Zakaria and Mativenga),
    // below the usual bed; PLA and TPU may print on a bed switched off
    // after the first layers, PETG and ABS may not.
    for m in material::builtin() {
        if let Some(b) = m.bed_min_temp_k {
            assert!(rel(b, m.glass_transition_k - 11.5, 1e-15), "{}", m.name);
            assert!(b < m.bed_temp_k, "{}", m.name);
        }
        let off = matches!(m.name.as_str(), "pla" | "tpu");
        assert_eq!(m.unheated_bed_ok, off, "{}", m.name);
    }
    assert!(
        (material::lookup("pla").unwrap().bed_min_temp_k.unwrap() - celsius(46.5)).abs() < 1e-9
    );
    assert_eq!(material::lookup("tpu").unwrap().bed_min_temp_k, None);
    // A material file without them: not known, and the bed rules refuse.
    let mut v = serde_json::to_value(material::lookup("pla").unwrap()).unwrap();
    let o = v.as_object_mut().unwrap();
    o.remove("bed_min_temp_k");
    o.remove("unheated_bed_ok");
    o.insert("name".into(), "mine".into());
    let m = &Material::from_json(&v.to_string(), "m.json").unwrap()[0];
    assert_eq!((m.bed_min_temp_k, m.unheated_bed_ok), (None, false));
    v["bed_min_temp_k"] = serde_json::json!(-1.0);
    let err = Material::from_json(&v.to_string(), "m.json")
        .unwrap_err()
        .to_string();
    assert!(err.contains("bed_min_temp_k"), "{err}");
}

#[test]
fn materials_are_complete_and_round_trip_through_json() {
    let all = material::builtin();
    let names: Vec<_> = all.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["tpu", "pla", "petg", "abs"]);
    for m in &all {
        m.validate().unwrap();
        assert!(m.glass_transition_k < m.melt_temp_k && m.melt_temp_k <= m.nozzle_temp_k);
        let text = serde_json::to_string(m).unwrap();
        assert_eq!(&Material::from_json(&text, "t").unwrap()[0], m);
    }
    let list = serde_json::to_string(&all).unwrap();
    assert_eq!(Material::from_json(&list, "t").unwrap(), all);
    let err = material::lookup("nylon").unwrap_err().to_string();
    assert!(
        err.contains("nylon") && err.contains("tpu, pla, petg, abs"),
        "{err}"
    );
    let mut bad = all[1].clone();
    bad.density_kg_m3 = -1.0;
    let err = Material::from_json(&serde_json::to_string(&bad).unwrap(), "m.json")
        .unwrap_err()
        .to_string();
    assert!(err.contains("density_kg_m3"), "{err}");
    let err = Material::from_json("{\"name\": \"x\"}", "m.json")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("m.json") && err.contains("missing field"),
        "{err}"
    );
    let mut typo = serde_json::to_value(&all[0]).unwrap();
    typo["densty"] = typo["density_kg_m3"].take();
    typo.as_object_mut().unwrap().remove("density_kg_m3");
    let err = Material::from_json(&typo.to_string(), "m.json")
        .unwrap_err()
        .to_string();
    assert!(err.contains("densty"), "{err}");
}

/// Time for `C dT/dt = P - k (T - Ta)` to go from t0 to t1, by RK4 with a
/// fine step and a linear interpolation of the crossing.
fn rk4_heat_time(h: &Heater, t0: f64, t1: f64) -> (f64, f64) {
    let f = |t: f64| (h.max_power_w - h.loss_w_k * (t - AMBIENT)) / h.heat_capacity_j_k;
    let dt = 1e-3;
    let (mut time, mut temp, mut lost) = (0.0, t0, 0.0);
    loop {
        let k1 = f(temp);
        let k2 = f(temp + 0.5 * dt * k1);
        let k3 = f(temp + 0.5 * dt * k2);
        let k4 = f(temp + dt * k3);
        let next = temp + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        if next >= t1 {
            let frac = (t1 - temp) / (next - temp);
            lost += h.loss_w_k * (0.5 * (temp + t1) - AMBIENT) * frac * dt;
            return (time + frac * dt, lost);
        }
        lost += h.loss_w_k * (0.5 * (temp + next) - AMBIENT) * dt;
        temp = next;
        time += dt;
    }
}

#[test]
fn heater_closed_forms_match_a_numerical_integration() {
    for p in printer::builtin() {
        for (h, to) in [(&p.bed, celsius(60.0)), (&p.hot_end, celsius(215.0))] {
            let t = h.heat_time_s(AMBIENT, to, AMBIENT).unwrap();
            let (t_num, lost) = rk4_heat_time(h, AMBIENT, to);
            assert!(rel(t, t_num, 1e-5), "{}: {t} vs {t_num}", p.name);
            // Energy balance: P t = C dT + the loss integrated along the way.
            let balance = h.heat_capacity_j_k * (to - AMBIENT) + lost;
            assert!(rel(h.max_power_w * t, balance, 1e-4), "{}", p.name);
            // Holding: k (S - Ta).
            let hold = h.steady_power_w(to, AMBIENT).unwrap();
            assert!(rel(hold, h.loss_w_k * (to - AMBIENT), 1e-15));
        }
    }
}

#[test]
fn heater_steps_compose() {
    let p = printer::lookup("cr10").unwrap();
    let h = &p.bed;
    let set = celsius(65.0);
    let mut one = HeaterState::cold(AMBIENT);
    one.set_k = Some(set);
    let mut many = one;
    let e1 = one.advance(h, AMBIENT, 900.0);
    let (mut ramp, mut hold) = (0.0, 0.0);
    for _ in 0..900 {
        let e = many.advance(h, AMBIENT, 1.0);
        ramp += e.ramp_j;
        hold += e.hold_j;
    }
    assert!(rel(one.temp_k, many.temp_k, 1e-9));
    assert!(rel(e1.ramp_j, ramp, 1e-9) && rel(e1.hold_j, hold, 1e-6));
    // Heat-up ends at the closed-form time; the rest holds.
    let t_up = h.heat_time_s(AMBIENT, set, AMBIENT).unwrap();
    assert!(rel(e1.ramp_j, h.max_power_w * t_up, 1e-12));
    assert!(rel(
        e1.hold_j,
        h.loss_w_k * (set - AMBIENT) * (900.0 - t_up),
        1e-12
    ));
    // Switched off it cools exponentially: T_a + (S - T_a) e^{-k t / C}.
    one.set_k = None;
    let e = one.advance(h, AMBIENT, 300.0);
    assert_eq!(e.ramp_j + e.hold_j, 0.0);
    let expect = AMBIENT + (set - AMBIENT) * (-h.loss_w_k * 300.0 / h.heat_capacity_j_k).exp();
    assert!(rel(one.temp_k, expect, 1e-12));
    // A set-point above the ceiling is an error naming it.
    let err = h
        .heat_time_s(AMBIENT, h.ceiling_k(AMBIENT) + 1.0, AMBIENT)
        .unwrap_err();
    assert!(err.to_string().contains("ceiling"), "{err}");
}

#[test]
fn machine_breakdown_matches_the_closed_forms() {
    let p = printer::lookup("mk3s").unwrap();
    let pla = material::lookup("pla").unwrap();
    let (bed, hot) = (celsius(60.0), celsius(215.0));
    let mut m = Machine::new(&p, AMBIENT);
    m.set_bed(Some(bed));
    m.set_hot_end(Some(hot));
    let wb = m.wait_bed(false).unwrap();
    let wh = m.wait_hot_end(false).unwrap();
    m.run(600.0, false);
    m.extrude(&pla, 1000.0);
    let tb = p.bed.heat_time_s(AMBIENT, bed, AMBIENT).unwrap();
    let th = p.hot_end.heat_time_s(AMBIENT, hot, AMBIENT).unwrap();
    let (first, second) = if tb >= th { (wb, wh) } else { (wh, wb) };
    assert!(
        rel(first, tb.max(th), 1e-12) && second == 0.0,
        "{wb} {wh} {tb} {th}"
    );
    let total = tb.max(th) + 600.0;
    let eta = p.psu_efficiency;
    let e = m.energy;
    let heat_up = (p.bed.max_power_w * tb + p.hot_end.max_power_w * th) / eta;
    let bed_hold = p.bed.loss_w_k * (bed - AMBIENT) * (total - tb) / eta;
    let hot_hold = p.hot_end.loss_w_k * (hot - AMBIENT) * (total - th) / eta;
    assert!(rel(e.heat_up_j, heat_up, 1e-9), "{} {heat_up}", e.heat_up_j);
    assert!(rel(e.bed_j, bed_hold, 1e-9));
    assert!(rel(e.hot_end_j, hot_hold, 1e-9));
    // Motors never enabled (no move), electronics all the time.
    assert_eq!(e.motion_j, 0.0);
    assert!(rel(e.idle_j, p.electronics_w * total / eta, 1e-12));
    assert!(rel(
        e.melting_j,
        melting_energy_j(&pla, 1000.0, hot, AMBIENT) / eta,
        1e-12
    ));
    assert!(rel(m.time_s, total, 1e-12));
    assert!(rel(
        e.total_j(),
        e.melting_j + e.heaters_j() + e.motion_j + e.idle_j,
        1e-15
    ));
}

/// `printer` from AMBIENT heated to `bed_c` and `hot_end_c` (deg C), both
/// waited for, with the part fan at full speed: the start of a print.
fn heated_with_fan(printer: &Printer, bed_c: f64, hot_end_c: f64) -> Machine<'_> {
    let mut m = Machine::new(printer, AMBIENT);
    m.set_bed(Some(celsius(bed_c)));
    m.set_hot_end(Some(celsius(hot_end_c)));
    m.wait_bed(false).unwrap();
    m.wait_hot_end(false).unwrap();
    m.set_fan(1.0);
    m
}

/// 3dprintscape.com, "Do 3D printers use a lot of power?": a 300 x 300 mm
/// bed printer with a stock 360 W supply, PLA at 225 C / 65 C bed, one hour
/// sampled every 5 s with a Kill A Watt: mean 189.52 W, lowest 10.9 W,
/// highest 279 W. The cr10 profile's figures come from the plate's geometry
/// and the heat-transfer coefficients, not from this measurement.
#[test]
fn cr10_profile_matches_a_published_one_hour_measurement() {
    let p = printer::lookup("cr10").unwrap();
    let pla = material::lookup("pla").unwrap();
    let mut m = heated_with_fan(&p, 65.0, 225.0);
    let left = 3600.0 - m.time_s;
    m.run(left, true);
    // About 12 g of PLA in the hour (a 0.4 mm nozzle at ~2.7 mm^3/s).
    m.extrude(&pla, 12.0 / 1.24 * 1000.0);
    let mean = m.energy.total_j() / 3600.0;
    let err = rel_diff(mean, 189.52);
    eprintln!(
        "cr10 1 h PLA 225/65: mean {mean:.1} W vs 189.52 W measured ({:.1} %)",
        100.0 * err
    );
    assert!(err < 0.08, "{mean}");
    let floor = p.electronics_w / p.psu_efficiency;
    assert!(rel(floor, 10.9, 0.05), "{floor}");
    let peak = (p.bed.max_power_w
        + p.hot_end.max_power_w
        + p.electronics_w
        + p.motors_hold_w
        + p.motion_w
        + p.part_fan_w)
        / p.psu_efficiency;
    assert!(rel(peak, 279.0, 0.05), "{peak}");
    // The bed dominates (published measurements put it at up to 70 %).
    let bed_share = (m.energy.bed_j + m.energy.heat_up_j) / m.energy.total_j();
    let hot_share = m.energy.hot_end_j / m.energy.total_j();
    eprintln!(
        "cr10: bed + heat-up {:.1} %, hot end {:.1} %",
        100.0 * bed_share,
        100.0 * hot_share
    );
    assert!(bed_share > 0.4, "{bed_share}");
}

/// A published plug-in meter log of a Flashforge Adventurer 5M Pro (an
/// enclosed CoreXY) printing PLA at 220 C / 50 C bed (pastebin.com/VZLSGGAm,
/// "Flashforge AD5M Pro Power Results", 2025): printing average 100 W (83 to
/// 116 W); heating peak 288 W. The corexy profile is built from the plate's
/// geometry and the same heat-transfer coefficients as the mk3s profile.
#[test]
fn corexy_profile_matches_a_published_printing_phase_measurement() {
    let p = printer::lookup("corexy").unwrap();
    let mut m = heated_with_fan(&p, 50.0, 220.0);
    let before = (m.energy.total_j(), m.time_s);
    m.run(3600.0, true);
    let mean = (m.energy.total_j() - before.0) / (m.time_s - before.1);
    let err = rel_diff(mean, 100.0);
    eprintln!(
        "corexy PLA 220/50 printing: mean {mean:.1} W vs 100 W measured ({:.1} %)",
        100.0 * err
    );
    assert!(err < 0.08, "{mean}");
    let heating_peak =
        (p.bed.max_power_w + p.hot_end.max_power_w + p.electronics_w + p.motors_hold_w)
            / p.psu_efficiency;
    assert!(rel(heating_peak, 288.0, 0.05), "{heating_peak}");
}

#[test]
fn printers_validate_and_round_trip_through_json() {
    for p in printer::builtin() {
        p.validate().unwrap();
        let text = serde_json::to_string(&p).unwrap();
        assert_eq!(Printer::from_json(&text, "p.json").unwrap()[0], p);
        // Each holds PETG's bed and ABS's nozzle temperature; the stock
        // 12 V CR-10 bed tops out just under ABS's 100 C (a known limit of
        // that class), the others hold it.
        p.bed.steady_power_w(celsius(85.0), AMBIENT).unwrap();
        p.hot_end.steady_power_w(celsius(255.0), AMBIENT).unwrap();
        let abs_bed = p.bed.steady_power_w(celsius(100.0), AMBIENT);
        assert_eq!(abs_bed.is_ok(), p.name != "cr10", "{}", p.name);
    }
    let mut p = printer::lookup("corexy").unwrap();
    p.psu_efficiency = 1.5;
    let err = Printer::from_json(&serde_json::to_string(&p).unwrap(), "p.json").unwrap_err();
    assert!(err.to_string().contains("psu_efficiency"), "{err}");
    let err = printer::lookup("ender").unwrap_err().to_string();
    assert!(err.contains("mk3s, cr10, corexy"), "{err}");
}

pub(crate) fn box_mesh() -> Mesh {
    generate::cuboid([20.0, 20.0, 10.0], [100.0, 100.0, 5.0])
}

fn settings_100(material: &Material) -> PrintSettings {
    let mut s = PrintSettings::for_material(material);
    s.infill = InfillSettings {
        pattern: Pattern::Lines,
        density: 1.0,
        angle_deg: 0.0,
        line_width: 0.4,
        perimeters: 2,
        origin: [0.0, 0.0],
    };
    s
}

#[test]
fn solid_box_deposits_its_volume_and_the_lines_add_up() {
    let pla = material::lookup("pla").unwrap();
    let p = printer::lookup("mk3s").unwrap();
    let s = settings_100(&pla);
    let e = estimate(&box_mesh(), &pla, &p, &s).unwrap();
    assert_eq!(e.layers.len(), 50);
    // 100 % lines + 2 perimeters fill the section: the volume is the box's
    // 4000 mm^3 less the dropped boundary lines (within 3 %).
    assert!(rel(e.volume_mm3, 4000.0, 0.03), "{}", e.volume_mm3);
    assert!(rel(e.mesh_volume_mm3, 4000.0, 1e-9));
    // Filament and mass from the volume.
    let area = std::f64::consts::PI * 0.875f64.powi(2);
    assert!(rel(e.filament_mm, e.volume_mm3 / area, 1e-12));
    assert!(rel(e.mass_g, e.volume_mm3 * 1.24e-3, 1e-12));
    // The melting line is Eq 27 at the nozzle temperature through the PSU.
    let eq27 = melting_energy_j(&pla, e.volume_mm3, s.nozzle_temp_k, s.ambient_k);
    assert!(rel(e.energy.melting_j, eq27 / p.psu_efficiency, 1e-9));
    // Layers and heat-up add up to the total; times too.
    let layers: f64 = e.layers.iter().map(|l| l.energy.total_j()).sum();
    let heat_phase = e.energy.total_j() - layers;
    assert!(heat_phase > 0.0);
    let t_layers: f64 = e.layers.iter().map(|l| l.time_s).sum();
    assert!(rel(e.print_time_s, t_layers, 1e-12));
    assert!(rel(e.time_s, e.heat_up_s + e.print_time_s, 1e-12));
    assert!(rel(e.energy_kwh * 3.6e6, e.energy.total_j(), 1e-12));
    assert!(rel(e.cost, e.energy_kwh * s.price_per_kwh, 1e-12));
    // Melting is about 1 % of the wall energy (the point).
    let share = e.energy.melting_j / e.energy.total_j();
    assert!(share < 0.05, "{share}");
}

/// `s` with one speed `v`, no shells, joints, skirt, retraction or
/// slowdown: the toolpath of `shells::toolpaths` at the bead's spacing,
/// nothing else.
fn plain(mut s: PrintSettings, v: f64) -> PrintSettings {
    s.speeds = Speeds::uniform(v);
    s.shells = ShellSettings::none();
    s.anchors = Anchors::none();
    s.skirt = Skirt::none();
    s.retraction = Retraction::none();
    s.cooling = Cooling {
        slowdown_below_s: 0.0,
        min_speed_mm_s: 0.0,
    };
    s
}

/// The mk3s profile without acceleration, jerk or speed limits.
fn unlimited() -> Printer {
    let mut p = printer::lookup("mk3s").unwrap();
    p.limits.accel_print_mm_s2 = 1e15;
    p.limits.accel_travel_mm_s2 = 1e15;
    p.limits.accel_retract_mm_s2 = 1e15;
    p.limits.max_accel_mm_s2 = [1e15; 4];
    p.limits.jerk_mm_s = [1e9; 4];
    p.limits.max_feedrate_mm_s = [1e9; 4];
    p
}

#[test]
fn without_acceleration_limits_the_time_is_eq28_from_the_toolpath() {
    let pla = material::lookup("pla").unwrap();
    let p = unlimited();
    let s = plain(settings_100(&pla), 40.0);
    let mesh = box_mesh();
    let e = estimate(&mesh, &pla, &p, &s).unwrap();
    let d = s.layer_height_mm;
    let slices = slice(&mesh, &SliceSettings::uniform(d)).unwrap();
    // The walls and lines lie at the bead's spacing (Slic3r's flow).
    let spacing = Bead {
        width_mm: s.infill.line_width,
        height_mm: d,
    }
    .spacing_mm();
    // The model's lines pass through the centre of the part's box.
    let geometry = InfillSettings {
        line_width: spacing,
        origin: [100.0, 100.0],
        ..s.infill
    };
    let paths = shells::toolpaths(
        &slices,
        &geometry,
        s.infill.line_width,
        &s.shells,
        &s.anchors,
    )
    .unwrap();
    // Per layer: the extrusion at V_F, the jumps between paths, the jump
    // from the previous layer's last point and the layer change at the
    // travel speed.
    let mut last: Option<[f64; 2]> = None;
    let mut expect = 0.0;
    for l in &paths {
        let first = l.paths().next().unwrap()[0];
        let jump = last.map_or(0.0, |q| (first[0] - q[0]).hypot(first[1] - q[1]));
        expect += l.extrusion_length / 40.0 + (l.travel_length + jump + d) / s.travel_speed_mm_s;
        last = l.paths().last().unwrap().last().copied();
    }
    assert!(
        rel(e.print_time_s, expect, 1e-6),
        "{} vs {expect}",
        e.print_time_s
    );
    // With real limits it can only be slower.
    let real = estimate(&mesh, &pla, &printer::lookup("mk3s").unwrap(), &s).unwrap();
    assert!(real.print_time_s > e.print_time_s);
    // The cooling slowdown without a minimum speed stretches every layer to
    // the shortest layer time (no acceleration limits: the slicer's length
    // over feed rate is the planner's time).
    let mut slow = s;
    slow.cooling.slowdown_below_s = 60.0;
    let slowed = estimate(&mesh, &pla, &p, &slow).unwrap();
    for (a, b) in slowed.layers.iter().zip(&e.layers) {
        assert!(
            rel(a.time_s, b.time_s.max(60.0), 1e-6),
            "{} {}",
            a.time_s,
            b.time_s
        );
    }
    // A minimum speed at V_F leaves nothing to slow.
    slow.cooling.min_speed_mm_s = 40.0;
    let kept = estimate(&mesh, &pla, &p, &slow).unwrap();
    assert!(rel(kept.print_time_s, e.print_time_s, 1e-9));
}

#[test]
fn solid_shells_fill_the_top_and_bottom_and_cost_time() {
    // A 20 x 20 x 10 box at 20 % lines: the bottom and top 3 layers solid
    // (of 50), the rest sparse, so the deposited volume is about the walls
    // plus 6 solid layers plus 20 % of the 44 others.
    let pla = material::lookup("pla").unwrap();
    let p = unlimited();
    let mut s = plain(settings_100(&pla), 40.0);
    s.infill.density = 0.2;
    let sparse = estimate(&box_mesh(), &pla, &p, &s).unwrap();
    s.shells = ShellSettings {
        solid_below_area_mm2: 0.0,
        ..ShellSettings::prusa()
    };
    let shelled = estimate(&box_mesh(), &pla, &p, &s).unwrap();
    let d = s.layer_height_mm;
    let bead = Bead {
        width_mm: s.infill.line_width,
        height_mm: d,
    };
    // The infill region inside two walls: a square of side 20 - 4 s; the
    // sparse lines end w/2 - s/4 further in (PrusaSlicer's fill surface
    // shrunk by half a spacing, slice::shells::toolpaths).
    // The sparse lines (y = 100 + i s / 0.2: through the centre of the
    // box) are the n inside that square, each sparse_side long.
    let sp = bead.spacing_mm();
    let side = 20.0 - 4.0 * sp;
    let sparse_side = side - 2.0 * (0.5 * s.infill.line_width - 0.25 * sp);
    let half_lines = (0.5 * sparse_side / (sp / 0.2)).floor();
    let sparse_layer = (2.0 * half_lines + 1.0) * sparse_side * bead.area_mm2();
    let extra = 6.0 * (side * side * d - sparse_layer);
    assert!(
        rel(shelled.volume_mm3 - sparse.volume_mm3, extra, 0.03),
        "{} vs {extra}",
        shelled.volume_mm3 - sparse.volume_mm3
    );
    // The solid layers are the first and last three.
    for (k, (a, b)) in shelled.layers.iter().zip(&sparse.layers).enumerate() {
        let solid = !(3..47).contains(&k);
        assert_eq!(a.volume_mm3 > b.volume_mm3 * 1.5, solid, "layer {k}");
    }
    // A minimum thickness of 1 mm asks for 5 layers at 0.2 mm.
    s.shells.top_min_thickness_mm = 1.0;
    let thick = estimate(&box_mesh(), &pla, &p, &s).unwrap();
    for (k, (a, b)) in thick.layers.iter().zip(&sparse.layers).enumerate() {
        let solid = !(3..45).contains(&k);
        assert_eq!(a.volume_mm3 > b.volume_mm3 * 1.5, solid, "layer {k}");
    }
    // Below 70 mm^2 the whole infill region (15 x 15 mm here) would stay
    // sparse; a threshold above its area makes every layer solid.
    s.shells = ShellSettings::none();
    s.shells.solid_below_area_mm2 = side * side + 1.0;
    let small = estimate(&box_mesh(), &pla, &p, &s).unwrap();
    let full = estimate(&box_mesh(), &pla, &p, &plain(settings_100(&pla), 40.0)).unwrap();
    // (Within 2 %: the solid lines turn to 45 and 135 degrees, the full
    // density's stay at 0, so their links along the walls differ.)
    assert!(
        rel(small.volume_mm3, full.volume_mm3, 0.02),
        "{} vs {}",
        small.volume_mm3,
        full.volume_mm3
    );
}

#[test]
fn invariants_translation_gradient_and_supports() {
    let tpu = material::lookup("tpu").unwrap();
    let p = printer::lookup("mk3s").unwrap();
    let mut s = PrintSettings::for_material(&tpu);
    // Lines along x spaced s / rho = 2 mm on a grid fixed to the bed: the
    // bead's spacing s = w - d (1 - pi/4) is 0.4 mm at this width; solid
    // lines along x and y 0.4 mm apart.
    s.infill.pattern = Pattern::Lines;
    s.infill.line_width = 0.4 + 0.2 * (1.0 - std::f64::consts::FRAC_PI_4);
    s.shells.solid_angle_deg = 0.0;
    let a = estimate(&box_mesh(), &tpu, &p, &s).unwrap();
    // A rigid translation in xy by a whole number of line spacings across
    // the lines (x by 40 = 100 x 0.4, y by -112 = -56 x 2) changes nothing.
    let moved = generate::cuboid([20.0, 20.0, 10.0], [140.0, -12.0, 5.0]);
    let b = estimate(&moved, &tpu, &p, &s).unwrap();
    assert!(
        rel(a.energy.total_j(), b.energy.total_j(), 1e-6),
        "{} vs {}",
        a.energy.total_j(),
        b.energy.total_j()
    );
    assert!(
        rel(a.time_s, b.time_s, 1e-6),
        "{} vs {}",
        a.time_s,
        b.time_s
    );
    assert!(
        rel(a.volume_mm3, b.volume_mm3, 1e-9),
        "{} vs {}",
        a.volume_mm3,
        b.volume_mm3
    );
    // A positive gradient raises the nozzle layer by layer and costs more.
    let mut g = s;
    g.temp_gradient_k_mm = 1.0;
    let c = estimate(&box_mesh(), &tpu, &p, &g).unwrap();
    let last = c.layers.last().unwrap();
    assert!(rel(last.nozzle_temp_k - s.nozzle_temp_k, last.z, 1e-9));
    assert!(c.energy.hot_end_j > a.energy.hot_end_j);
    assert!(c.energy.melting_j > a.energy.melting_j);
    // Supports under a bridge (two posts and a slab) add material.
    let mut parts = Vec::new();
    for (size, centre) in [
        ([4.0, 4.0, 10.0], [0.0, 0.0, 5.0]),
        ([4.0, 4.0, 10.0], [20.0, 0.0, 5.0]),
        ([24.0, 4.0, 2.0], [10.0, 0.0, 11.0]),
    ] {
        parts.push(generate::cuboid(size, centre));
    }
    let mut pos = Vec::new();
    let mut faces = Vec::new();
    for m in parts {
        let base = pos.len() as u32;
        let (p, f) = m.into_parts();
        pos.extend(p);
        faces.extend(f.into_iter().map(|t| t.map(|i| i + base)));
    }
    let bridge = Mesh::new(pos, faces).unwrap();
    let plain = estimate(&bridge, &tpu, &p, &s).unwrap();
    let mut sup = s;
    sup.supports = Some(Default::default());
    let with = estimate(&bridge, &tpu, &p, &sup).unwrap();
    assert!(with.support_columns > 0);
    assert!(with.volume_mm3 > plain.volume_mm3);
}

#[test]
fn bad_settings_are_named() {
    let pla = material::lookup("pla").unwrap();
    let p = printer::lookup("mk3s").unwrap();
    let m = box_mesh();
    // `field`: the settings field the error names (`None`: the printer's
    // heater refuses the set-point, an error about no one setting).
    let check = |s: PrintSettings, want: &str, field: Option<&str>| {
        let e = estimate(&m, &pla, &p, &s).unwrap_err();
        match field {
            Some(f) => assert_eq!(e.setting_name(), Some(f), "{e:?}"),
            None => assert!(matches!(e, Error::InvalidArgument(_)), "{e:?}"),
        }
        assert!(e.to_string().starts_with("invalid argument: "), "{e}");
        assert!(e.to_string().contains(want), "{e} lacks {want}");
    };
    let base = PrintSettings::for_material(&pla);
    check(
        PrintSettings {
            speeds: Speeds {
                infill_mm_s: 0.0,
                ..base.speeds
            },
            ..base
        },
        "infill speed",
        Some("infill_mm_s"),
    );
    check(
        PrintSettings {
            shells: ShellSettings {
                solid_below_area_mm2: f64::NAN,
                ..base.shells
            },
            ..base
        },
        "solid infill below area",
        Some("solid_below_area_mm2"),
    );
    check(
        PrintSettings {
            retraction: Retraction {
                speed_mm_s: -40.0,
                ..base.retraction
            },
            ..base
        },
        "retraction speed",
        Some("retract_speed_mm_s"),
    );
    check(
        PrintSettings {
            layer_height_mm: f64::NAN,
            ..base
        },
        "layer height",
        Some("layer_height_mm"),
    );
    check(
        PrintSettings {
            nozzle_temp_k: 215.0,
            ..base
        },
        "kelvin",
        Some("nozzle_temp_k"),
    );
    check(
        PrintSettings {
            nozzle_temp_k: -5.0,
            ..base
        },
        "nozzle",
        Some("nozzle_temp_k"),
    );
    check(
        PrintSettings {
            nozzle_temp_k: celsius(120.0),
            ..base
        },
        "melting point",
        Some("nozzle_temp_k"),
    );
    check(
        PrintSettings {
            bed_temp_k: Some(celsius(250.0)),
            ..base
        },
        "bed",
        None,
    );
    check(
        PrintSettings {
            nozzle_temp_k: celsius(600.0),
            ..base
        },
        "hot end",
        None,
    );
    check(
        PrintSettings {
            price_per_kwh: -1.0,
            ..base
        },
        "price",
        Some("price_per_kwh"),
    );
    // An open mesh has no inside.
    let (pos, mut faces) = m.clone().into_parts();
    faces.pop();
    let open = Mesh::new(pos, faces).unwrap();
    let e = estimate(&open, &pla, &p, &base).unwrap_err();
    assert!(matches!(e, Error::InvalidMesh(_)), "{e}");
}
