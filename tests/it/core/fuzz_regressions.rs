//! Replays every input saved under `fuzz/regressions/<target>/` (crashes,
//! panics and time-outs the fuzzers found, minimised) through the same cases and
//! checks as the fuzz target of that name: `Mesh::from_bytes` with that
//! target's hint(s), weld on and off, must return `Ok` or `Err` without
//! panicking; an `Ok` mesh must keep its invariants (indices in range, finite
//! coordinates) and survive `validation()` and `measures()`, whose oriented
//! bounding box must have no negative extent and enclose every vertex; an
//! `Error::Parse` must name a location inside the input.
//!
//! The structured targets (`fuzz_morph`, `fuzz_rig`, `fuzz_dh`, `fuzz_points`,
//! `fuzz_slice`, `fuzz_gcode`, `fuzz_slicer_config`)
//! replay their saved inputs and their committed seeds through their `run_*`
//! function; the seeds must also parse.
//!
//! The cases and checks are `fuzz/src/lib.rs`, included here as a module, so the
//! fuzzers and this test cannot drift apart. No libFuzzer is needed: this is a
//! plain `cargo test` test.

#[allow(dead_code)]
#[path = "../../../fuzz/src/lib.rs"]
mod fuzz_common;

use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::sync::{mpsc, Once};
use std::time::Duration;

/// A case that takes longer than this (in a debug build) counts as a hang.
const TIME_LIMIT: Duration = Duration::from_secs(120);

fn regressions_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz")
        .join("regressions")
}

/// The saved inputs of one target, sorted; none when the folder is missing.
fn saved_inputs(target: &str) -> Vec<PathBuf> {
    let Ok(dir) = std::fs::read_dir(regressions_root().join(target)) else {
        return Vec::new();
    };
    let mut paths: Vec<PathBuf> = dir
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.is_file())
        // Notes beside the inputs are not inputs.
        .filter(|p| p.extension().is_none_or(|e| e != "md"))
        .collect();
    paths.sort();
    paths
}

thread_local! {
    /// Where the last panic on this thread happened (set by the hook below).
    static PANIC_AT: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// Record each panic's location for the failure list, then print it as usual.
fn install_panic_hook() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let at = info
                .location()
                .map(|l| format!("{}:{}:{}", l.file(), l.line(), l.column()));
            PANIC_AT.with(|p| *p.borrow_mut() = at);
            default(info);
        }));
    });
}

fn panic_message(e: Box<dyn std::any::Any + Send>) -> String {
    let msg = if let Some(s) = e.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = e.downcast_ref::<String>() {
        s.clone()
    } else {
        "non-string panic payload".to_string()
    };
    match PANIC_AT.with(|p| p.borrow_mut().take()) {
        Some(at) => format!("at {at}: {msg}"),
        None => msg,
    }
}

/// Run every case of `target` on every saved input; panic listing all failures.
fn replay(target: &str) {
    install_panic_hook();
    let inputs = saved_inputs(target);
    let mut failures = Vec::new();
    for path in &inputs {
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        for (i, (case, hint)) in fuzz_common::cases(target, &bytes).into_iter().enumerate() {
            // In a thread, so that a hang is reported instead of blocking the run
            // (a thread still running at the end does not keep the process alive).
            let (tx, rx) = mpsc::channel();
            std::thread::spawn(move || {
                let r = std::panic::catch_unwind(|| fuzz_common::check(&case, hint));
                let _ = tx.send(r.map_err(panic_message));
            });
            let what = format!("{} (case {i}, hint {hint:?})", path.display());
            match rx.recv_timeout(TIME_LIMIT) {
                Ok(Ok(())) => {}
                Ok(Err(msg)) => failures.push(format!("{what}: panicked: {msg}")),
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    failures.push(format!("{what}: still running after {TIME_LIMIT:?}"))
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    failures.push(format!("{what}: thread died"))
                }
            }
        }
    }
    eprintln!("{target}: replayed {} saved input(s)", inputs.len());
    assert!(
        failures.is_empty(),
        "{} of the saved fuzz inputs of {target} fail:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn fuzz_stl_binary_regressions() {
    replay("fuzz_stl_binary");
}

#[test]
fn fuzz_stl_ascii_regressions() {
    replay("fuzz_stl_ascii");
}

#[test]
fn fuzz_obj_regressions() {
    replay("fuzz_obj");
}

#[test]
fn fuzz_off_regressions() {
    replay("fuzz_off");
}

#[test]
fn fuzz_any_regressions() {
    replay("fuzz_any");
}

/// Every folder under fuzz/regressions/ is a known target (an input saved under
/// a misspelt name would never be replayed).
#[test]
fn regression_folders_are_known_targets() {
    let Ok(dir) = std::fs::read_dir(regressions_root()) else {
        return;
    };
    for e in dir.filter_map(|e| e.ok()) {
        if e.path().is_dir() {
            let name = e.file_name().to_string_lossy().into_owned();
            assert!(
                fuzz_common::TARGETS.contains(&name.as_str())
                    || fuzz_common::STRUCTURED_TARGETS.contains(&name.as_str()),
                "fuzz/regressions/{name} is not a fuzz target ({:?}, {:?})",
                fuzz_common::TARGETS,
                fuzz_common::STRUCTURED_TARGETS
            );
        }
    }
}

/// The committed seeds are valid meshes: each loads with its target's hint.
#[test]
fn seeds_load() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz")
        .join("seeds");
    for target in fuzz_common::TARGETS {
        let Ok(dir) = std::fs::read_dir(root.join(target)) else {
            continue;
        };
        for e in dir.filter_map(|e| e.ok()) {
            let bytes = std::fs::read(e.path()).unwrap();
            let hint = fuzz_common::hint_of(target);
            let mesh = morphwatt::Mesh::from_bytes(&bytes, hint, morphwatt::LoadOptions::default())
                .unwrap_or_else(|err| panic!("seed {}: {err}", e.path().display()));
            assert!(
                mesh.face_count() > 0,
                "seed {} has no faces",
                e.path().display()
            );
            fuzz_common::check_mesh(&mesh);
        }
    }
}

/// `fuzz_morph`: saved handle-file inputs, and the committed seeds (which must
/// build and solve), through `run_morph`.
#[test]
fn fuzz_morph_regressions_and_seeds() {
    install_panic_hook();
    let mut inputs = saved_inputs("fuzz_morph");
    let seeds = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/seeds/fuzz_morph");
    let seed_files: Vec<PathBuf> = std::fs::read_dir(&seeds)
        .map(|d| d.filter_map(|e| e.ok()).map(|e| e.path()).collect())
        .unwrap_or_default();
    assert!(!seed_files.is_empty(), "no seeds in {}", seeds.display());
    for s in &seed_files {
        let bytes = std::fs::read(s).unwrap();
        let text = String::from_utf8_lossy(&bytes[1..]).into_owned();
        morphwatt::morph::Handles::from_json(&text, "seed")
            .unwrap_or_else(|e| panic!("seed {}: {e}", s.display()));
    }
    inputs.extend(seed_files);
    for path in &inputs {
        let bytes = std::fs::read(path).unwrap();
        if let Err(e) = std::panic::catch_unwind(|| fuzz_common::run_morph(&bytes)) {
            panic!("{}: {}", path.display(), panic_message(e));
        }
    }
}

/// The files of `dir` (sorted; none when it is missing), notes excepted.
fn files_in(dir: &Path) -> Vec<PathBuf> {
    let Ok(d) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut v: Vec<PathBuf> = d
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.is_file() && p.extension().is_none_or(|e| e != "md"))
        .collect();
    v.sort();
    v
}

/// Structured target `target`: every seed (`fuzz/seeds/<target>/` plus
/// `extra_seeds`) must satisfy `seed_ok` (parse), then the seeds and every saved
/// input go through `run_structured`, each in a thread with a time limit.
fn replay_structured(
    target: &str,
    extra_seeds: Vec<PathBuf>,
    seed_ok: fn(&str) -> Result<(), String>,
) {
    install_panic_hook();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut seeds = files_in(&root.join("fuzz/seeds").join(target));
    seeds.extend(extra_seeds);
    assert!(!seeds.is_empty(), "no seeds for {target}");
    let mut failures = Vec::new();
    for s in &seeds {
        let text = String::from_utf8_lossy(&std::fs::read(s).unwrap()).into_owned();
        if let Err(e) = seed_ok(&text) {
            failures.push(format!("seed {}: does not parse: {e}", s.display()));
        }
    }
    let saved = saved_inputs(target);
    for path in seeds.iter().chain(&saved) {
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let (tx, rx) = mpsc::channel();
        let t = target.to_string();
        std::thread::spawn(move || {
            let r = std::panic::catch_unwind(|| fuzz_common::run_structured(&t, &bytes));
            let _ = tx.send(r.map_err(panic_message));
        });
        match rx.recv_timeout(TIME_LIMIT) {
            Ok(Ok(())) => {}
            Ok(Err(msg)) => failures.push(format!("{}: panicked: {msg}", path.display())),
            Err(mpsc::RecvTimeoutError::Timeout) => failures.push(format!(
                "{}: still running after {TIME_LIMIT:?}",
                path.display()
            )),
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                failures.push(format!("{}: thread died", path.display()))
            }
        }
    }
    eprintln!(
        "{target}: {} seed(s), {} saved input(s)",
        seeds.len(),
        saved.len()
    );
    assert!(
        failures.is_empty(),
        "{} failure(s) in {target}:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// `fuzz_rig`: the committed seeds and the shipped rigs (data/rigs), which
/// must parse, and the saved inputs, through `run_rig`.
#[test]
fn fuzz_rig_regressions_and_seeds() {
    let rigs: Vec<PathBuf> = files_in(&Path::new(env!("CARGO_MANIFEST_DIR")).join("data/rigs"))
        .into_iter()
        .filter(|p| p.to_string_lossy().ends_with(".rig.json"))
        .collect();
    assert!(rigs.len() >= 2, "the shipped rigs are missing: {rigs:?}");
    replay_structured("fuzz_rig", rigs, |text| {
        morphwatt::grasp::rig::Rig::from_json(text, "seed")
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

/// `fuzz_dh`: seeds (must parse) and saved inputs through `run_dh`.
#[test]
fn fuzz_dh_regressions_and_seeds() {
    replay_structured("fuzz_dh", Vec::new(), |text| {
        morphwatt::grasp::kinematics::Chain::from_json(text)
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

/// `fuzz_points`: seeds (must read, and hold 4 or more points, so the MVEE
/// runs) and saved inputs through `run_points`.
#[test]
fn fuzz_points_regressions_and_seeds() {
    replay_structured("fuzz_points", Vec::new(), |text| {
        match morphwatt::grasp::points::read_points_named(text, "seed") {
            Ok(p) if p.len() >= 4 => Ok(()),
            Ok(p) => Err(format!("only {} points", p.len())),
            Err(e) => Err(e.to_string()),
        }
    });
}

/// `fuzz_slice`: seeds (quantised meshes: a cube at three layer heights, a
/// hollow box) and saved inputs through `run_slice`.
#[test]
fn fuzz_slice_regressions_and_seeds() {
    replay_structured("fuzz_slice", Vec::new(), |_| Ok(()));
}

/// `fuzz_power_log`: seeds (must parse and integrate) and saved inputs
/// through `run_power_log`.
#[test]
fn fuzz_power_log_regressions_and_seeds() {
    replay_structured("fuzz_power_log", Vec::new(), |text| {
        let log = morphwatt::power::PowerLog::parse(text, "seed").map_err(|e| e.to_string())?;
        log.integrate(&Default::default(), "seed")
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

/// `fuzz_gcode`: seeds (a PrusaSlicer-style file with arcs and a dwell, a
/// Cura-style file, a truncated file) and saved inputs through `run_gcode`;
/// the seeds must estimate without error.
#[test]
fn fuzz_gcode_regressions_and_seeds() {
    replay_structured("fuzz_gcode", Vec::new(), |text| {
        let opts = morphwatt::energy::gcode::GcodeOptions::named("mk3s", "pla")
            .map_err(|e| e.to_string())?;
        morphwatt::energy::gcode::estimate_reader(text.as_bytes(), &opts, "seed")
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

/// `fuzz_slicer_config`: seeds (a partial file with percentages, lists, an
/// OrcaSlicer name and a section header; PrusaSlicer's full defaults) and
/// saved inputs through `run_slicer_config`; the seeds must parse and apply.
#[test]
fn fuzz_slicer_config_regressions_and_seeds() {
    replay_structured("fuzz_slicer_config", Vec::new(), |text| {
        let m = morphwatt::energy::material::resolve("pla").map_err(|e| e.to_string())?;
        let mut s = morphwatt::energy::model::PrintSettings::for_material(&m);
        morphwatt::energy::slicer_config::SlicerConfig::parse(text, "seed")
            .and_then(|c| c.apply(&mut s))
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

/// `fuzz_learn`: the seeds (a model file, a data set manifest, arrays of
/// masks, scalars and labels, each after its selector byte) load through
/// their readers, and the seeds and saved inputs replay through
/// `run_learn` without a panic.
#[test]
fn fuzz_learn_regressions_and_seeds() {
    use morphwatt::learn::{layers::SCALAR_COUNT, model::Model, npy, store::Manifest};
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/seeds/fuzz_learn");
    let seeds = files_in(&dir);
    assert!(seeds.len() >= 5, "{seeds:?}");
    for s in &seeds {
        let b = std::fs::read(s).unwrap();
        let (kind, rest) = b.split_first().unwrap();
        let ok = match kind % 5 {
            0 => Model::from_bytes(rest, "seed").map(|_| ()),
            1 => Manifest::from_bytes(rest, "seed").map(|_| ()),
            2 => npy::from_bytes::<u8>(rest, "seed", &[None, None, None]).map(|_| ()),
            3 => npy::from_bytes::<f32>(rest, "seed", &[None, Some(SCALAR_COUNT)]).map(|_| ()),
            _ => npy::from_bytes::<f64>(rest, "seed", &[None, Some(2)]).map(|_| ()),
        };
        assert!(ok.is_ok(), "{}: {}", s.display(), ok.unwrap_err());
    }
    replay_structured("fuzz_learn", Vec::new(), |_| Ok(()));
}
