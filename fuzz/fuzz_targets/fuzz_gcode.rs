#![no_main]
//! Fuzz target `fuzz_gcode`: any bytes as a G-code file through the
//! estimate; see `run_gcode` in `fuzz/src/gcode.rs` for the invariants checked.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    morphwatt_fuzz::run_gcode(data);
});
