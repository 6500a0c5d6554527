#![no_main]
//! Fuzz target `fuzz_points`: point files (`read_points_named`) and the MVEE of
//! what they hold; see `run_points` in `fuzz/src/points.rs` for the invariants
//! checked and the size and magnitude caps.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    morphwatt_fuzz::run_points(data);
});
