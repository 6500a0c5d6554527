//! Grasp space (paper sections 2.1 and 3): finger kinematics, the hand rig that
//! drives the morph engine, minimum-volume enclosing ellipsoids and the flexible
//! grasping space (FGS) they sweep.
//!
//! - [`kinematics`]: Denavit-Hartenberg chains, forward kinematics, Jacobians,
//!   statics and the grasp matrix (Eq 17-26).
//! - [`ellipsoid`]: the minimum-volume enclosing ellipsoid (Eq 5-11).
//! - [`points`]: point files (the ellipsoid's input when it is no mesh).
//! - [`rig`]: the hand rig format (palm, DH fingers, bones, presets).
//! - [`bind`]: which vertices follow which bone.
//! - [`pose`]: posing a mesh through the rig and the morph engine.
//! - [`space`]: the flexible grasping space (hull of swept ellipsoids).

pub mod bind;
pub mod ellipsoid;
pub mod kinematics;
pub mod points;
pub mod pose;
pub mod rig;
pub mod space;
