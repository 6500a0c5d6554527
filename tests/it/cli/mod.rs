//! The `morphwatt` command line, run as a child process as a user would.

mod annotate;
mod commands;
mod demo;
mod ellipsoid;
mod energy;
mod gcode;
mod house;
mod infill;
mod integrate;
mod kinematics;
mod learn;
mod meter;
mod real_slicer;
mod real_slicer_cura;
mod save_energy;
mod scad;
mod support;
mod units;
