//! The bundled default hand: the WebXR generic right hand (MIT, (c) 2019
//! Amazon; `data/meshes/README.md`) and its rig (`data/rigs/`), embedded in the
//! library so the demo needs no file. Both are in metres, in the mesh's rest
//! pose: scale by 1000 to print in mm.

use crate::grasp::rig::Rig;
use crate::mesh::{Format, LoadOptions, Mesh};
use crate::Result;

/// The name the report gives the bundled hand.
pub const HAND_NAME: &str = "hand_webxr_right.obj (bundled)";

/// The mesh file, as in `data/meshes/hand_webxr_right.obj` (Wavefront OBJ, m).
pub const HAND_OBJ: &[u8] = include_bytes!("../../data/meshes/hand_webxr_right.obj");

/// The rig file, as in `data/rigs/hand_webxr_right.rig.json`.
pub const HAND_RIG: &str = include_str!("../../data/rigs/hand_webxr_right.rig.json");

/// The bundled hand (welded, as `morphwatt pose` loads it) and its rig.
pub fn hand() -> Result<(Mesh, Rig)> {
    let mesh = Mesh::from_bytes(HAND_OBJ, Some(Format::Obj), LoadOptions { weld: true })?;
    let rig = Rig::from_json(HAND_RIG, "hand_webxr_right.rig.json (bundled)")?;
    Ok((mesh, rig))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bundled_hand_loads_closed_and_binds() {
        let (m, rig) = hand().unwrap();
        assert!(m.validation().watertight);
        assert_eq!(rig.joint_names().len(), rig.dof());
        assert!(rig.preset("power").is_ok());
    }
}
