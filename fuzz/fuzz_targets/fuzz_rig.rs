#![no_main]
//! Fuzz target `fuzz_rig`: rig files (`Rig::from_json`), their presets,
//! clamping and bone transforms; see `run_rig` in `fuzz/src/rig.rs` for the
//! invariants checked.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    morphwatt_fuzz::run_rig(data);
});
