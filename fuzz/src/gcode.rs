//! The `fuzz_gcode` target: G-code files estimated (time, filament, energy).

use morphwatt::error::{Error, Location};

/// The `fuzz_gcode` target: the bytes as a G-code file, estimated for the
/// mk3s printer and PLA. It must not panic, and:
///
/// * on success: time, heater wait, filament, volume, mass and every line
///   of the energy breakdown are finite and >= 0, per layer and in total;
///   the layers' filament adds up to at most the total;
/// * on `Error::Parse`: the line named is inside the input (1 to the number
///   of lines).
pub fn run_gcode(data: &[u8]) {
    use morphwatt::energy::gcode::{estimate_reader, GcodeOptions};
    use morphwatt::energy::Breakdown;
    let Ok(opts) = GcodeOptions::named("mk3s", "pla") else {
        panic!("the built-in mk3s / pla profiles must resolve");
    };
    let ok = |x: f64| x.is_finite() && x >= 0.0;
    let check_breakdown = |b: &Breakdown, what: &str| {
        for (name, v) in [
            ("melting", b.melting_j),
            ("heat_up", b.heat_up_j),
            ("bed", b.bed_j),
            ("hot_end", b.hot_end_j),
            ("motion", b.motion_j),
            ("idle", b.idle_j),
        ] {
            // Per-layer lines are differences of running sums: allow rounding.
            assert!(
                v.is_finite() && v >= -1e-6 * (1.0 + b.total_j().abs()),
                "{what}.{name} = {v}"
            );
        }
    };
    match estimate_reader(data, &opts, "<fuzz>") {
        Ok(e) => {
            for (name, v) in [
                ("time_s", e.time_s),
                ("heat_wait_s", e.heat_wait_s),
                ("filament_mm", e.filament_mm),
                ("volume_mm3", e.volume_mm3),
                ("mass_g", e.mass_g),
                ("energy", e.energy.total_j()),
            ] {
                assert!(ok(v), "{name} = {v}");
            }
            check_breakdown(&e.energy, "energy");
            let mut sum = 0.0;
            for l in &e.layers {
                assert!(
                    ok(l.time_s) || l.time_s.abs() < 1e-9,
                    "layer time {}",
                    l.time_s
                );
                assert!(ok(l.filament_mm), "layer filament {}", l.filament_mm);
                check_breakdown(&l.energy, "layer energy");
                sum += l.filament_mm;
            }
            assert!(
                sum <= e.filament_mm * (1.0 + 1e-9) + 1e-9,
                "{sum} > {}",
                e.filament_mm
            );
        }
        Err(Error::Parse {
            location: Location::Line(n),
            ..
        }) => {
            let lines = data.split(|&b| b == b'\n').count();
            assert!(n >= 1 && n <= lines, "line {n} of {lines}");
        }
        Err(Error::Parse { location, .. }) => panic!("G-code errors name a line, not {location:?}"),
        Err(_) => {}
    }
}
