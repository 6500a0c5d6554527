#![no_main]
//! Fuzz target `fuzz_slice`: quantised meshes sliced uniformly and adaptively,
//! with masks, features and the self contour error; see `run_slice` in
//! `fuzz/src/slice.rs` for the invariants checked.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    morphwatt_fuzz::run_slice(data);
});
