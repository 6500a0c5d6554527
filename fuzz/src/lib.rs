//! Shared code of the morphwatt fuzz targets.
//!
//! Each target turns the fuzzer's bytes into one or more `(bytes, hint)` cases
//! ([`cases`]) and loads each with `Mesh::from_bytes`, weld on and off
//! ([`check`]). A load may fail, but must not panic, and:
//!
//! * on success: every face index is `< vertex_count`, every coordinate is
//!   finite, and `validation()` and `measures()` run without panicking (and the
//!   validation counts match the mesh); the oriented bounding box has no
//!   negative extent and, for coordinates below 1e100, is finite and encloses
//!   every vertex;
//! * on `Error::Parse`: the location is inside the input (a line number from 1
//!   to the number of lines, a byte offset at most the length).
//!
//! This file has no dependency on libfuzzer: `tests/it/core/fuzz_regressions.rs`
//! includes it with `#[path]`, so the regression test replays saved inputs
//! through exactly the same cases and checks.
//!
//! One file per target family: `mesh.rs` (the loaders), `morph.rs`, `rig.rs`
//! (rig and DH files), `points.rs`, `slice.rs`, `power_log.rs`, `gcode.rs`, `slicer_config.rs`, `learn.rs`;
//! this file re-exports them. (When included with `#[path]`, the files beside
//! it are found as its submodules.)

mod gcode;
mod learn;
mod mesh;
mod morph;
mod points;
mod power_log;
mod rig;
mod slice;
mod slicer_config;

// The fuzz targets use these; `tests/it/core/fuzz_regressions.rs`, which includes
// this file as a private module, uses only some.
#[allow(unused_imports)]
pub use gcode::run_gcode;
#[allow(unused_imports)]
pub use learn::run_learn;
#[allow(unused_imports)]
pub use mesh::{
    cases, check, check_error, check_mesh, check_obb_encloses, consistent_stl, hint_of,
    quantised_stl, run,
};
#[allow(unused_imports)]
pub use morph::run_morph;
#[allow(unused_imports)]
pub use points::{run_points, POINTS_MAX, POINTS_MAX_COORD};
#[allow(unused_imports)]
pub use power_log::run_power_log;
#[allow(unused_imports)]
pub use rig::{run_dh, run_rig};
#[allow(unused_imports)]
pub use slice::run_slice;
#[allow(unused_imports)]
pub use slicer_config::run_slicer_config;

/// The fuzz targets, in the order the scripts run them.
pub const TARGETS: &[&str] = &[
    "fuzz_stl_binary",
    "fuzz_stl_ascii",
    "fuzz_obj",
    "fuzz_off",
    "fuzz_any",
];

/// The fuzz targets that are not mesh loaders (each has its own `run_*`).
pub const STRUCTURED_TARGETS: &[&str] = &[
    "fuzz_morph",
    "fuzz_rig",
    "fuzz_dh",
    "fuzz_points",
    "fuzz_slice",
    "fuzz_gcode",
    "fuzz_power_log",
    "fuzz_learn",
];

/// Run structured target `target` (one of [`STRUCTURED_TARGETS`]) on `data`.
///
/// # Panics
/// For an unknown target name, or (the point) a violated invariant.
pub fn run_structured(target: &str, data: &[u8]) {
    match target {
        "fuzz_morph" => run_morph(data),
        "fuzz_rig" => run_rig(data),
        "fuzz_dh" => run_dh(data),
        "fuzz_points" => run_points(data),
        "fuzz_gcode" => run_gcode(data),
        "fuzz_slice" => run_slice(data),
        "fuzz_power_log" => run_power_log(data),
        "fuzz_slicer_config" => run_slicer_config(data),
        "fuzz_learn" => run_learn(data),
        other => panic!("unknown structured fuzz target `{other}`"),
    }
}
