//! Learning the per-layer energy (paper section 4.2, Eq 32-37): the morphed
//! family of a hand as a data set, and the residual network trained on it.
//!
//! * [`family`]: which poses and print settings a data set holds, drawn by
//!   seed (the preset sequences of the rig, random poses near the grasp
//!   space they span, print settings within bounds).
//! * [`layers`]: what the network sees of one layer: its layer customised
//!   mask (LCM, Fig 9) in a fixed physical frame and the layer's scalars
//!   (h_n of Eq 30, the area of Eq 31, the set-point, ...).
//! * [`dataset`]: the family posed, sliced and labelled by the physics
//!   model (`energy::model`), written as npy arrays and a JSON manifest,
//!   in shards that merge to the one-machine run byte for byte.
//! * [`model`]: the residual CNN over a layer's mask and scalars (Eq
//!   32-35) and its safetensors file; [`train`]: its training (MSE, Eq 36;
//!   Adam, Eq 37) with a validation split and early stopping.

pub mod dataset;
pub mod family;
pub mod layers;
pub mod model;
pub mod npy;
pub mod predict;
pub mod store;
pub mod train;
