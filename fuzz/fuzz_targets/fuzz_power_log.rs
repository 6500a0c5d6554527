#![no_main]
//! Fuzz target `fuzz_power_log`: power logs (`PowerLog::parse`) and their
//! integral and windows; see `run_power_log` in `fuzz/src/power_log.rs` for the
//! invariants checked.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    morphwatt_fuzz::run_power_log(data);
});
