//! The library's Rust API, called in-process.

mod bad_input;
mod ellipsoid;
mod energy;
mod fuzz_regressions;
mod gcode;
mod grasp_space;
mod infill;
mod integrate;
mod kinematics;
mod morph;
mod real_meshes;
mod rig;
mod slice;
mod slice_features;
mod support;
