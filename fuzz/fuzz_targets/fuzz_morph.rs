#![no_main]
//! Fuzz target `fuzz_morph`: handle files and settings against a small bar; see
//! `run_morph` in `fuzz/src/morph.rs` for the invariants checked.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    morphwatt_fuzz::run_morph(data);
});
