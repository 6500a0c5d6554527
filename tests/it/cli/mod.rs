//! The `morphwatt` command line, run as a child process.

mod commands;
mod demo;
mod meter;
mod scad;
