#![no_main]
//! Fuzz target `fuzz_stl_binary`: see `fuzz/src/mesh.rs` for the inputs built from
//! the fuzzer's bytes and the invariants checked on every successful load.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    morphwatt_fuzz::run("fuzz_stl_binary", data);
});
