//! Posing a hand mesh by its rig: the bound vertices move rigidly with their bones
//! (forward kinematics, Eq 18), the palm stays, and the morph engine (ARAP by
//! default, Eq 15-16) carries the free skin over the joints.
//!
//! [`Poser::new`] binds the mesh and factorises the morph system once; each
//! [`Poser::pose`] then costs one morph solve, so a family of poses (presets,
//! sequences over time as in the paper's Fig 3) reuses the factorisation.

use crate::grasp::bind::{bind, Bound, PALM};
use crate::grasp::kinematics::LimitPolicy;
use crate::grasp::rig::{apply, Rig};
use crate::mesh::Mesh;
use crate::morph::{Handles, MorphOutcome, MorphSettings, Morpher};
use crate::Result;

/// Settings of a [`Poser`].
#[derive(Clone, Debug)]
pub struct PoseSettings {
    /// The morph that carries the free vertices (default ARAP, 10 iterations,
    /// relative tolerance 1e-4). ARAP starts from the bones' motions blended
    /// across each joint, which reaches in 10 iterations a lower energy than 20
    /// iterations from the rest pose (measured on the SMPL hand's presets).
    pub morph: MorphSettings,
    /// What to do with angles outside the joint limits (default: clamp).
    pub limits: LimitPolicy,
}

impl Default for PoseSettings {
    fn default() -> Self {
        let mut morph = MorphSettings::arap(10);
        morph.tolerance = 1e-4;
        PoseSettings {
            morph,
            limits: LimitPolicy::Clamp,
        }
    }
}

impl PoseSettings {
    /// Check the settings: the morph's ([`MorphSettings::validate`]: a soft
    /// weight finite and > 0, at least one ARAP iteration, a relative
    /// tolerance finite and >= 0); every limit policy is valid. The error is
    /// an [`crate::Error::InvalidSetting`] naming the morph's field
    /// (`constraint`, `iterations`, `tolerance`). [`Poser::new`] calls it
    /// first, before binding.
    pub fn validate(&self) -> Result<()> {
        self.morph.validate()
    }
}

/// A posed mesh and how it was made.
#[derive(Clone, Debug)]
pub struct Posed {
    /// The posed mesh (same faces as the input).
    pub mesh: Mesh,
    /// The joint angles used (after clamping), radians.
    pub angles: Vec<f64>,
    /// Indices of the joints that were clamped to their limits.
    pub clamped: Vec<usize>,
    /// The morph solve (energy, iterations, timings).
    pub morph: MorphOutcome,
    /// Signed volume before and after (mesh units cubed).
    pub volume_before: f64,
    /// Signed volume after posing.
    pub volume_after: f64,
}

/// A mesh bound to a rig, with its morph system factorised.
pub struct Poser {
    rig: Rig,
    mesh: Mesh,
    bound: Bound,
    morpher: Morpher,
    limits: LimitPolicy,
    volume: f64,
}

impl Poser {
    /// Bind `mesh` to `rig` and factorise the morph (the mesh must be in the rig's
    /// rest pose, frame and units).
    pub fn new(mesh: &Mesh, rig: Rig, settings: &PoseSettings) -> Result<Poser> {
        settings.validate()?;
        let bound = bind(mesh, &rig)?;
        let handles = Handles {
            fixed: bound.fixed.clone(),
            moved: bound.moved.clone(),
            roi: None,
        };
        let morpher = Morpher::new(mesh, &handles, &settings.morph)?;
        Ok(Poser {
            volume: mesh.measures().volume,
            rig,
            mesh: mesh.clone(),
            bound,
            morpher,
            limits: settings.limits,
        })
    }

    /// The rig.
    pub fn rig(&self) -> &Rig {
        &self.rig
    }

    /// The binding (which vertex follows which bone).
    pub fn binding(&self) -> &Bound {
        &self.bound
    }

    /// The morpher (its setup figures).
    pub fn morpher(&self) -> &Morpher {
        &self.morpher
    }

    /// The rest mesh.
    pub fn rest(&self) -> &Mesh {
        &self.mesh
    }

    /// Pose the mesh by joint angles `q` (radians, relative to rest, rig order).
    pub fn pose(&mut self, q: &[f64]) -> Result<Posed> {
        self.pose_with(q, self.limits)
    }

    /// As [`pose`](Self::pose) with an explicit limit policy.
    pub fn pose_with(&mut self, q: &[f64], limits: LimitPolicy) -> Result<Posed> {
        let (angles, clamped) = self.rig.check_angles(q, limits)?;
        let bones = self.rig.bone_transforms(&angles)?;
        let p = self.mesh.positions();
        let targets: Vec<[f64; 3]> = self
            .bound
            .moved
            .iter()
            .zip(&self.bound.moved_bone)
            .map(|(&v, &b)| apply(&bones[b as usize], p[v as usize]))
            .collect();
        // Start the morph from the bones' motions blended across each joint.
        let mut guess = p.to_vec();
        // Moved handles start at their targets (soft handles are unknowns too).
        for (&v, t) in self.bound.moved.iter().zip(&targets) {
            guess[v as usize] = *t;
        }
        for (&v, &(child, parent, w)) in self.bound.free.iter().zip(&self.bound.free_blend) {
            let a = apply(&bones[child as usize], p[v as usize]);
            let b = if parent == PALM {
                p[v as usize]
            } else {
                apply(&bones[parent as usize], p[v as usize])
            };
            guess[v as usize] = std::array::from_fn(|k| w * a[k] + (1.0 - w) * b[k]);
        }
        let mut positions = vec![[0.0; 3]; p.len()];
        let morph = self.morpher.solve_from(&targets, &guess, &mut positions)?;
        let mesh = Mesh::new(positions, self.mesh.faces().to_vec())?;
        let volume_after = mesh.measures().volume;
        Ok(Posed {
            mesh,
            angles,
            clamped,
            morph,
            volume_before: self.volume,
            volume_after,
        })
    }

    /// Pose at time `t` in `[0, 1]` of the sequence from open to preset `name`.
    pub fn pose_preset(&mut self, name: &str, t: f64) -> Result<Posed> {
        let q = self.rig.preset_at(name, t)?;
        self.pose(&q)
    }

    /// The sequence open → preset `name` sampled at `steps + 1` evenly spaced times
    /// (t = 0, 1/steps, ..., 1): a family of posed meshes.
    pub fn sequence(&mut self, name: &str, steps: usize) -> Result<Vec<Posed>> {
        if steps == 0 || steps > crate::grasp::space::MAX_STEPS {
            return Err(crate::Error::InvalidArgument(format!(
                "steps = {steps}: a sequence needs 1 to {} steps",
                crate::grasp::space::MAX_STEPS
            )));
        }
        (0..=steps)
            .map(|k| self.pose_preset(name, k as f64 / steps as f64))
            .collect()
    }
}
