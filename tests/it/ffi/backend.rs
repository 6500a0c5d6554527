//! `MwPrintSettings.backend` (ABI 5): the defaults are the mesh model with no
//! slicer strings; unknown backends, bad strings and slicer strings with the
//! model are refused naming the field, the output untouched; a missing
//! PrusaSlicer or CuraEngine is `MW_ERR_IO` naming the executable and how to
//! install it (a missing Cura definition, naming it); and the real
//! PrusaSlicer and CuraEngine through `mw_energy_estimate` give the figures
//! of `morphwatt energy --slicer prusa|cura --json` on the same mesh, and
//! their layers are `mw_gcode_estimate`'s of the G-code the CLI kept. The
//! real slice is of a box: the slicers slice in parallel and are not bit for
//! bit the same from run to run on every mesh (the hand's time varies by
//! about 6e-7 between two PrusaSlicer runs), a box's G-code is.
//! `MORPHWATT_SKIP_SLICERS=1` skips the real slices.

use crate::common::{bin, cura_defs, data, generated_box, Run};
use morphwatt::ffi::{
    mw_energy_estimate, mw_energy_free, mw_energy_layer, mw_energy_summary, mw_gcode_estimate,
    mw_gcode_free, mw_gcode_layer, mw_gcode_summary, mw_last_error, mw_mesh_free, mw_mesh_load,
    mw_print_settings_default, MwBackend, MwEnergyEstimate, MwEnergyLayer, MwEnergySummary,
    MwGcodeEstimate, MwGcodeLayer, MwGcodeSummary, MwMesh, MwPrintSettings, MwStatus,
};
use std::ffi::{c_char, CStr, CString};
use std::mem::MaybeUninit;
use std::ptr::{null, null_mut};

fn last() -> String {
    // SAFETY: never NULL, NUL-terminated.
    unsafe { CStr::from_ptr(mw_last_error()) }
        .to_string_lossy()
        .into_owned()
}

fn c(s: &str) -> CString {
    CString::new(s).unwrap()
}

/// The test mesh `name` as a handle (free it with `mw_mesh_free`).
fn load(name: &str) -> *mut MwMesh {
    load_path(&data::mesh(name))
}

/// The mesh file at `path` as a handle.
fn load_path(path: &std::path::Path) -> *mut MwMesh {
    let path = c(path.to_str().unwrap());
    let mut m = null_mut();
    // SAFETY: a NUL-terminated path, a writable out-pointer.
    let st = unsafe { mw_mesh_load(path.as_ptr(), 0, &mut m) };
    assert_eq!(st, MwStatus::MW_OK, "{}", last());
    m
}

fn defaults(material: &str) -> MwPrintSettings {
    let mut s = MaybeUninit::uninit();
    let mat = c(material);
    // SAFETY: NUL-terminated name, writable out.
    let st = unsafe { mw_print_settings_default(mat.as_ptr(), s.as_mut_ptr()) };
    assert_eq!(st, MwStatus::MW_OK, "{}", last());
    // SAFETY: written on MW_OK.
    unsafe { s.assume_init() }
}

/// `mw_energy_estimate` in PLA on the mk3s: the status and the handle.
fn estimate(mesh: *const MwMesh, s: &MwPrintSettings) -> (MwStatus, *mut MwEnergyEstimate) {
    let sentinel = 0x5ea5_usize as *mut MwEnergyEstimate;
    let mut e = sentinel;
    // SAFETY: live mesh, readable settings (strings NULL or NUL-terminated),
    // writable out.
    let st = unsafe { mw_energy_estimate(mesh, c"pla".as_ptr(), c"mk3s".as_ptr(), s, &mut e) };
    if st != MwStatus::MW_OK {
        assert_eq!(e, sentinel, "an output written on {st:?}");
        e = null_mut();
    }
    (st, e)
}

fn summary(e: *const MwEnergyEstimate) -> MwEnergySummary {
    let mut s = MwEnergySummary::default();
    // SAFETY: a live handle, writable out.
    assert_eq!(unsafe { mw_energy_summary(e, &mut s) }, MwStatus::MW_OK);
    s
}

#[test]
fn defaults_are_the_model_and_bad_backends_are_refused_naming_the_field() {
    let s = defaults("pla");
    assert_eq!(s.backend, MwBackend::MW_BACKEND_MODEL as u32);
    assert!(s.slicer_executable.is_null() && s.slicer_config.is_null());
    let mesh = load("softfinger_cable.stl");
    // The defaults estimate as NULL settings do (the model).
    let (st, e) = estimate(mesh, &s);
    assert_eq!(st, MwStatus::MW_OK, "{}", last());
    let with_defaults = summary(e);
    // SAFETY: a handle not yet freed.
    unsafe { mw_energy_free(e) };
    let mut e = null_mut();
    // SAFETY: as above, NULL settings.
    let st = unsafe { mw_energy_estimate(mesh, c"pla".as_ptr(), null(), null(), &mut e) };
    assert_eq!(st, MwStatus::MW_OK, "{}", last());
    let with_null = summary(e);
    unsafe { mw_energy_free(e) };
    assert_eq!(with_defaults.time_s, with_null.time_s);
    assert_eq!(with_defaults.energy.total, with_null.energy.total);
    assert!(with_defaults.eq28_time_s.is_finite() && with_defaults.extrusion_mm > 0.0);

    let refused = |s: &MwPrintSettings, needles: &[&str]| {
        let (st, _) = estimate(mesh, s);
        assert_eq!(st, MwStatus::MW_ERR_INVALID_ARGUMENT, "{}", last());
        let msg = last();
        for n in needles {
            assert!(msg.contains(n), "{n:?} not in {msg:?}");
        }
    };
    let mut bad = s;
    bad.backend = 7;
    refused(
        &bad,
        &[
            "settings.backend = 7",
            "MW_BACKEND_MODEL (0)",
            "MW_BACKEND_PRUSASLICER (1)",
            "MW_BACKEND_CURAENGINE (2)",
        ],
    );
    let not_utf8: &[u8] = b"prusa-\xff-slicer\0";
    let empty: &[u8] = b"\0";
    for (field, text, why) in [
        ("slicer_executable", not_utf8, "is not valid UTF-8"),
        ("slicer_config", not_utf8, "is not valid UTF-8"),
        ("slicer_executable", empty, "is an empty string"),
    ] {
        let mut bad = s;
        bad.backend = MwBackend::MW_BACKEND_PRUSASLICER as u32;
        let p = text.as_ptr() as *const c_char;
        if field == "slicer_executable" {
            bad.slicer_executable = p;
        } else {
            bad.slicer_config = p;
        }
        refused(&bad, &[format!("settings.{field} {why}").as_str()]);
    }
    // The model runs no slicer: its strings would be ignored, so refused.
    let exe = c("prusa-slicer");
    let mut bad = s;
    bad.slicer_executable = exe.as_ptr();
    refused(
        &bad,
        &["settings.slicer_executable is set", "MW_BACKEND_MODEL"],
    );
    let mut bad = s;
    bad.slicer_config = exe.as_ptr();
    refused(&bad, &["settings.slicer_config is set"]);
    // SAFETY: a handle not yet freed.
    unsafe { mw_mesh_free(mesh) };
}

#[test]
fn a_missing_slicer_is_an_io_error_naming_it_and_how_to_install_it() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = load("softfinger_cable.stl");
    let mut s = defaults("pla");
    s.backend = MwBackend::MW_BACKEND_PRUSASLICER as u32;
    let exe = dir.path().join("no-such-prusa-slicer");
    let exe_c = c(exe.to_str().unwrap());
    s.slicer_executable = exe_c.as_ptr();
    let (st, _) = estimate(mesh, &s);
    assert_eq!(st, MwStatus::MW_ERR_IO, "{}", last());
    let msg = last();
    for n in [
        exe.to_str().unwrap(),
        "not found",
        "apt-get install prusa-slicer",
        "slicer_executable",
    ] {
        assert!(msg.contains(n), "{n:?} not in {msg:?}");
    }
    // A missing configuration file is named before any slicer runs.
    let ini = dir.path().join("missing.ini");
    let ini_c = c(ini.to_str().unwrap());
    s.slicer_config = ini_c.as_ptr();
    let (st, _) = estimate(mesh, &s);
    assert_eq!(st, MwStatus::MW_ERR_IO, "{}", last());
    assert!(last().contains("missing.ini"), "{}", last());
    // SAFETY: a handle not yet freed.
    unsafe { mw_mesh_free(mesh) };
}

/// `energy BOX --material pla --slicer SLICER ARGS --json --keep-gcode`
/// against `mw_energy_estimate` with `backend` (and `config` as
/// `slicer_config`) on the same box: the same figures, and the layers of
/// `mw_gcode_estimate` of the G-code the CLI kept.
fn real_slice_matches_the_cli(
    slicer: &str,
    args: &[&str],
    backend: MwBackend,
    config: Option<&str>,
) {
    let dir = tempfile::tempdir().unwrap();
    let path = generated_box(dir.path(), "box.stl", "20,30,10");
    let kept = dir.path().join("kept.gcode");
    let v = bin()
        .arg("energy")
        .arg(&path)
        .args(["--material", "pla", "--slicer", slicer, "--json"])
        .args(args)
        .arg("--keep-gcode")
        .arg(&kept)
        .json();
    let mesh = load_path(&path);
    let mut s = defaults("pla");
    s.backend = backend as u32;
    let config_c = config.map(c);
    if let Some(cfg) = &config_c {
        s.slicer_config = cfg.as_ptr();
    }
    let (st, e) = estimate(mesh, &s);
    assert_eq!(st, MwStatus::MW_OK, "{}", last());
    let sum = summary(e);
    let f = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("no {k} in {v}"));
    let near = |got: f64, want: f64, what: &str| {
        assert!(
            (got - want).abs() <= 1e-9 * want.abs(),
            "{what}: {got} against the CLI's {want}"
        );
    };
    eprintln!(
        "real slice ({slicer}): print {:.3} s + heat-up {:.3} s, {:.3} mm filament, {:.4} kWh, {} layers",
        sum.print_time_s, sum.heat_up_s, sum.filament_mm, sum.energy_kwh, sum.layers
    );
    assert_eq!(v["backend"].as_str(), Some(slicer));
    near(sum.print_time_s, f("time_s"), "print_time_s");
    near(sum.heat_up_s, f("heat_wait_s"), "heat_up_s");
    near(sum.time_s, f("time_s") + f("heat_wait_s"), "time_s");
    near(sum.filament_mm, f("filament_mm"), "filament_mm");
    near(sum.mass_g, f("mass_g"), "mass_g");
    near(sum.energy_kwh, f("energy_kwh"), "energy_kwh");
    near(sum.cost, f("cost"), "cost");
    near(
        sum.energy.total,
        v["energy_kj"]["total"].as_f64().unwrap() * 1e3,
        "total J",
    );
    assert_eq!(sum.layers, v["layers"].as_array().unwrap().len());
    assert!(sum.eq28_time_s.is_nan() && sum.extrusion_mm.is_nan());
    assert_eq!(sum.support_columns, 0);
    assert_eq!(sum.warnings, 0);
    assert!(sum.size_mm.iter().all(|&x| x > 1.0), "{:?}", sum.size_mm);
    near(
        sum.mean_power_w,
        sum.energy.total / sum.time_s,
        "mean power",
    );

    // The layers are those of the G-code the slicer wrote, as
    // mw_gcode_estimate reads the CLI's copy.
    let kept_c = c(kept.to_str().unwrap());
    let mut g: *mut MwGcodeEstimate = null_mut();
    // SAFETY: NUL-terminated strings, writable out.
    let st =
        unsafe { mw_gcode_estimate(kept_c.as_ptr(), c"mk3s".as_ptr(), c"pla".as_ptr(), &mut g) };
    assert_eq!(st, MwStatus::MW_OK, "{}", last());
    let mut gs = MwGcodeSummary::default();
    assert_eq!(unsafe { mw_gcode_summary(g, &mut gs) }, MwStatus::MW_OK);
    assert_eq!(gs.layers, sum.layers);
    near(sum.print_time_s, gs.time_s, "against mw_gcode_summary");
    let (mut time, mut below) = (0.0, 0.0);
    for k in 0..sum.layers {
        let mut l = MwEnergyLayer::default();
        let mut gl = MwGcodeLayer::default();
        assert_eq!(unsafe { mw_energy_layer(e, k, &mut l) }, MwStatus::MW_OK);
        assert_eq!(unsafe { mw_gcode_layer(g, k, &mut gl) }, MwStatus::MW_OK);
        assert_eq!(l.z.to_bits(), gl.z.to_bits(), "layer {k} z");
        near(l.time_s, gl.time_s, "layer time");
        near(l.energy.total, gl.energy.total, "layer energy");
        assert_eq!(l.filament_mm, gl.filament_mm, "layer {k} filament");
        near(l.thickness, l.z - below, "layer thickness");
        below = l.z;
        // The hot end's set-point from the G-code, as the CLI reads it.
        let cli_t = v["layers"][k]["nozzle_temp_k"].as_f64();
        assert_eq!(Some(l.nozzle_temp_k), cli_t, "layer {k} nozzle set-point");
        assert!(l.nozzle_temp_k > 400.0 && l.nozzle_temp_k < 600.0 && l.travel_mm.is_nan());
        time += l.time_s;
    }
    // The layers' times cover the job from the first layer on.
    assert!(
        time <= sum.time_s * (1.0 + 1e-12),
        "{time} > {}",
        sum.time_s
    );
    // SAFETY: handles not yet freed.
    unsafe {
        mw_gcode_free(g);
        mw_energy_free(e);
        mw_mesh_free(mesh);
    }
}

#[test]
fn prusaslicer_backend_gives_the_clis_real_slice() {
    if std::env::var("MORPHWATT_SKIP_SLICERS").as_deref() == Ok("1") {
        eprintln!(
            "prusaslicer_backend_gives_the_clis_real_slice: skipped (MORPHWATT_SKIP_SLICERS=1)"
        );
        return;
    }
    real_slice_matches_the_cli("prusa", &[], MwBackend::MW_BACKEND_PRUSASLICER, None);
}

#[test]
fn curaengine_backend_gives_the_clis_real_slice() {
    if std::env::var("MORPHWATT_SKIP_SLICERS").as_deref() == Ok("1") {
        eprintln!(
            "curaengine_backend_gives_the_clis_real_slice: skipped (MORPHWATT_SKIP_SLICERS=1)"
        );
        return;
    }
    // The definition named in both (slicer_config and --definition), so
    // that neither needs MORPHWATT_CURA_DEFS in this process.
    let def = cura_defs().join("fdmprinter.def.json");
    let def = def.to_str().unwrap();
    real_slice_matches_the_cli(
        "cura",
        &["--definition", def],
        MwBackend::MW_BACKEND_CURAENGINE,
        Some(def),
    );
}

#[test]
fn a_missing_cura_engine_or_definition_is_an_io_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = load("softfinger_cable.stl");
    let mut s = defaults("pla");
    s.backend = MwBackend::MW_BACKEND_CURAENGINE as u32;
    let exe = dir.path().join("no-such-CuraEngine");
    let exe_c = c(exe.to_str().unwrap());
    s.slicer_executable = exe_c.as_ptr();
    let (st, _) = estimate(mesh, &s);
    assert_eq!(st, MwStatus::MW_ERR_IO, "{}", last());
    let msg = last();
    for n in [
        exe.to_str().unwrap(),
        "not found",
        "apt-get install cura-engine",
        "slicer_executable",
    ] {
        assert!(msg.contains(n), "{n:?} not in {msg:?}");
    }
    // An executable that is there (`sh`, never run) and a definition that
    // is not.
    let sh = c("sh");
    s.slicer_executable = sh.as_ptr();
    let def = dir.path().join("missing.def.json");
    let def_c = c(def.to_str().unwrap());
    s.slicer_config = def_c.as_ptr();
    let (st, _) = estimate(mesh, &s);
    assert_eq!(st, MwStatus::MW_ERR_IO, "{}", last());
    assert!(last().contains(def.to_str().unwrap()), "{}", last());
    // SAFETY: a handle not yet freed.
    unsafe { mw_mesh_free(mesh) };
}
