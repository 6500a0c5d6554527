//! # morphwatt
//!
//! Energy management for 3D printing soft, biomimetic parts (robotic and
//! prosthetic hands, grippers): morph a manifold mesh into grasp poses, bound the
//! space it sweeps, slice it into layers and layer masks, and predict, measure and
//! cut the energy each print costs. The Rust API is the core; [`ffi`] exposes it
//! as a C ABI (`include/morphwatt.h`).
//!
//! Units: lengths in the mesh file's units (mm for printing), areas and volumes
//! in those units squared and cubed.
//!
//! ```
//! use morphwatt::mesh::{generate, Mesh};
//! let m: Mesh = generate::cuboid([10.0, 20.0, 30.0], [0.0, 0.0, 15.0]);
//! let s = m.measures();
//! assert!((s.volume - 6000.0).abs() < 1e-9);
//! assert!(m.validation().watertight);
//! ```

#![deny(unsafe_code)]
#![deny(unsafe_op_in_unsafe_fn)]
#![warn(missing_docs)]

pub mod demo;
pub mod energy;
pub mod error;
#[allow(unsafe_code)]
pub mod ffi;
pub mod file;
pub mod grasp;
pub mod learn;
pub mod mesh;
pub mod morph;
pub mod power;
pub mod raster;
pub mod report;
pub mod scad;
pub mod slice;

pub use error::{Error, Result};
pub use mesh::{Format, LoadOptions, Mesh};
