#![no_main]
//! Fuzz target `fuzz_dh`: DH files (`Chain::from_json`), forward kinematics
//! and the Jacobian; see `run_dh` in `fuzz/src/rig.rs` for the invariants
//! checked.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    morphwatt_fuzz::run_dh(data);
});
