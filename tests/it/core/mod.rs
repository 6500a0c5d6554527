//! The library's Rust API, called in-process, against closed forms, invariants
//! and peers (trimesh figures, roboticstoolbox, PrusaSlicer, CuraEngine).

mod bad_input;
pub(crate) mod ellipsoid;
pub(crate) mod energy;
mod fuzz_regressions;
pub(crate) mod gcode;
mod grasp_space;
pub(crate) mod infill;
mod integrate;
pub(crate) mod kinematics;
mod learn;
mod morph;
mod orient;
mod real_meshes;
mod real_slicer;
mod rig;
mod shells;
mod slice;
mod slice_features;
mod slicer_config;
mod start;
pub(crate) mod support;
