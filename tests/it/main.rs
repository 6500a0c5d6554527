//! morphwatt's integration tests, in one test binary (one link step instead of
//! one per file): `cargo test --test it`, or a part of it by path, e.g.
//! `cargo test --test it core::morph` or `cargo test --test it cli::`.
//!
//! One module per layer:
//! - `core`: the library's Rust API (geometry, energy, grasp, loaders, fuzz
//!   regressions, peer checks against external tools);
//! - `cli`: the `morphwatt` binary, run as a user would;
//! - `ffi`: the C ABI called from Rust, and the committed header.

mod cli;
mod common;
mod core;
mod ffi;
