#![no_main]
//! Fuzz target `fuzz_learn`: model files, data set manifests and npy
//! arrays; see `run_learn` in `fuzz/src/learn.rs` for the invariants.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    morphwatt_fuzz::run_learn(data);
});
