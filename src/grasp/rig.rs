//! The hand rig (paper section 3, Fig 4a): a palm, fingers as Denavit-Hartenberg
//! chains with joint limits (Eq 17-18), the bones carried by the chains' links, and
//! named poses.
//!
//! A rig is read from JSON (format `morphwatt-rig`, version 1). Lengths are in the
//! mesh's units, angles in radians; the joint angles `q` are relative to the rest
//! pose, so `q = 0` reproduces the mesh as modelled:
//!
//! ```json
//! {
//!   "format": "morphwatt-rig", "version": 1, "name": "my hand", "units": "mm",
//!   "palm": { "start": [0, 0, 0], "end": [0, 80, 0], "normal": [0, 0, 1] },
//!   "fingers": [{
//!     "name": "index", "convention": "standard",
//!     "base": [1,0,0,10, 0,1,0,80, 0,0,1,0, 0,0,0,1],
//!     "joints": [
//!       { "name": "mcp_abduction", "a": 0, "alpha": 1.5708, "d": 0, "theta": 0,
//!         "type": "revolute", "limits": [-0.35, 0.35] },
//!       { "name": "mcp_flexion", "a": 40, "alpha": 0, "d": 0, "theta": 0,
//!         "type": "revolute", "limits": [-0.35, 1.66] }
//!     ],
//!     "bones": [{ "name": "proximal", "link": 2, "start": [10, 80, 0], "end": [50, 80, 0] }]
//!   }],
//!   "binding": { "joint_zone": 1.0, "reach": 3.0 },
//!   "presets": { "half": { "index": [0, 0.8] } }
//! }
//! ```
//!
//! * `palm`: the palm bone (wrist to the middle finger's knuckle) and the palmar
//!   normal. They describe the hand (and are checked) but do not drive binding:
//!   every vertex that no finger bone claims is palm and stays fixed.
//! * `fingers[].base`: the world-from-chain transform (row-major 4 x 4);
//!   `joints` are DH joints as in [`DhJoint`]; `convention` is `standard` or
//!   `modified`.
//! * `bones[]`: a rest-pose segment (`start`, `end`) carried rigidly by frame
//!   `link` of its chain (1 = after the first joint, `dof` = the last), so under
//!   pose `q` it moves by `F_link(q) F_link(0)^-1`. Bones go proximal to distal
//!   (links strictly increasing), and consecutive bones meet at a joint: the
//!   skin over it blends the two bones' motions. Names are unique per finger.
//! * joint limits must contain 0 (the rest pose).
//! * `binding`: see [`crate::grasp::bind`].
//! * `presets`: per finger, the joint angles (radians, relative to rest); a
//!   finger left out of a preset stays at rest.
//!
//! Angles outside a joint's limits are clamped by default (the joints clamped
//! are reported) or refused with [`LimitPolicy::Error`].

use crate::error::Location;
use crate::grasp::kinematics::{Chain, Convention, DhJoint, JointType, LimitPolicy};
use crate::mesh::units::Unit;
use crate::{Error, Result};
use nalgebra::{Matrix4, Vector4};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The rig file's `format` value.
pub const RIG_FORMAT: &str = "morphwatt-rig";

/// The palm: a fixed bone and the palmar normal.
#[derive(Clone, Debug, PartialEq)]
pub struct Palm {
    /// Wrist end of the palm bone.
    pub start: [f64; 3],
    /// Distal end (the middle finger's knuckle).
    pub end: [f64; 3],
    /// Unit palmar normal (the side the fingers flex toward).
    pub normal: [f64; 3],
}

/// A bone: a rest-pose segment carried by one link frame of its finger.
#[derive(Clone, Debug, PartialEq)]
pub struct Bone {
    /// Name, unique within its finger.
    pub name: String,
    /// Frame index carrying the bone, `1..=dof` (frame 0 is the chain base).
    pub link: usize,
    /// Proximal end at rest.
    pub start: [f64; 3],
    /// Distal end at rest.
    pub end: [f64; 3],
}

/// One finger: a kinematic chain and its bones.
#[derive(Clone, Debug)]
pub struct Finger {
    /// Name, unique within the rig (`thumb`, `index`, ...).
    pub name: String,
    /// The DH chain (Eq 17) from the palm to the fingertip.
    pub chain: Chain,
    /// Bones, proximal to distal.
    pub bones: Vec<Bone>,
}

/// How mesh vertices are bound to bones (see [`crate::grasp::bind`]).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BindingSettings {
    /// Half-width of the free zone around each joint, in bone radii: vertices
    /// there are left to the morph (the falloff). Default 1.
    #[serde(default = "default_joint_zone")]
    pub joint_zone: f64,
    /// Capsule reach, in bone radii: a vertex farther than this from every finger
    /// bone belongs to the palm (fixed). Default 3.
    #[serde(default = "default_reach")]
    pub reach: f64,
}

fn default_joint_zone() -> f64 {
    1.0
}
fn default_reach() -> f64 {
    3.0
}

impl Default for BindingSettings {
    fn default() -> Self {
        BindingSettings {
            joint_zone: default_joint_zone(),
            reach: default_reach(),
        }
    }
}

/// A hand rig: palm, fingers, binding settings and named poses.
#[derive(Clone, Debug)]
pub struct Rig {
    /// Display name.
    pub name: String,
    /// Length unit of the rig and its mesh (free text, e.g. `mm`).
    pub units: String,
    /// The palm.
    pub palm: Palm,
    /// The fingers in file order; the rig's joint vector concatenates their joints.
    pub fingers: Vec<Finger>,
    /// Binding settings.
    pub binding: BindingSettings,
    presets: Vec<(String, Vec<f64>)>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RigFile {
    format: String,
    version: u32,
    name: String,
    #[serde(default)]
    mesh: Option<String>,
    #[serde(default)]
    units: Option<String>,
    #[serde(default)]
    measurement: Option<String>,
    #[serde(default)]
    notes: Option<serde_json::Value>,
    palm: PalmFile,
    fingers: Vec<FingerFile>,
    #[serde(default)]
    binding: BindingSettings,
    #[serde(default)]
    presets: BTreeMap<String, BTreeMap<String, Vec<f64>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PalmFile {
    start: [f64; 3],
    end: [f64; 3],
    normal: [f64; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FingerFile {
    name: String,
    #[serde(default)]
    convention: Convention,
    base: Vec<f64>,
    joints: Vec<DhJoint>,
    bones: Vec<BoneFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BoneFile {
    name: String,
    link: usize,
    start: [f64; 3],
    end: [f64; 3],
}

fn finite3(what: &str, v: [f64; 3]) -> Result<[f64; 3]> {
    match v.iter().find(|c| !c.is_finite()) {
        Some(c) => Err(Error::InvalidArgument(format!(
            "rig: {what} has a non-finite coordinate {c}"
        ))),
        None => Ok(v),
    }
}

impl Rig {
    /// Parse a rig from JSON text; `source` names it in errors.
    pub fn from_json(text: &str, source: &str) -> Result<Rig> {
        let f: RigFile = serde_json::from_str(text).map_err(|e| {
            Error::parse(
                source,
                Location::Line(e.line()),
                format!("not a valid morphwatt rig: {e}"),
            )
        })?;
        let _ = (&f.mesh, &f.measurement, &f.notes);
        let bad = |m: String| Error::InvalidArgument(format!("{source}: {m}"));
        if f.format != RIG_FORMAT {
            return Err(bad(format!(
                "format is {:?}, expected {RIG_FORMAT:?}",
                f.format
            )));
        }
        if f.version != 1 {
            return Err(bad(format!(
                "rig version {} is not supported (this build reads version 1)",
                f.version
            )));
        }
        if f.fingers.is_empty() {
            return Err(bad("the rig has no fingers".into()));
        }
        let palm = Palm {
            start: finite3("palm.start", f.palm.start)?,
            end: finite3("palm.end", f.palm.end)?,
            normal: finite3("palm.normal", f.palm.normal)?,
        };
        let nn = norm(palm.normal);
        if nn == 0.0 {
            return Err(bad("palm.normal is the zero vector".into()));
        }
        let palm = Palm {
            normal: palm.normal.map(|c| c / nn),
            ..palm
        };
        let b = f.binding;
        let ok =
            b.joint_zone >= 0.0 && b.joint_zone.is_finite() && b.reach > 0.0 && b.reach.is_finite();
        if !ok {
            return Err(bad(format!(
                "binding.joint_zone must be >= 0 and binding.reach > 0 (got {} and {})",
                f.binding.joint_zone, f.binding.reach
            )));
        }
        let mut fingers: Vec<Finger> = Vec::with_capacity(f.fingers.len());
        for (fi, ff) in f.fingers.into_iter().enumerate() {
            if fingers.iter().any(|g| g.name == ff.name) {
                return Err(bad(format!("finger name {:?} is used twice", ff.name)));
            }
            if ff.joints.is_empty() {
                return Err(bad(format!("finger {:?} has no joints", ff.name)));
            }
            if ff.base.len() != 16 {
                return Err(bad(format!(
                    "finger {:?}: base has {} numbers, a 4 x 4 row-major transform needs 16",
                    ff.name,
                    ff.base.len()
                )));
            }
            if let Some(c) = ff.base.iter().find(|c| !c.is_finite()) {
                return Err(bad(format!(
                    "finger {:?}: base has a non-finite entry {c}",
                    ff.name
                )));
            }
            let mut chain = Chain::new(ff.joints, ff.convention)
                .map_err(|e| bad(format!("finger {:?}: {e}", ff.name)))?;
            chain.base = Matrix4::from_row_slice(&ff.base);
            chain
                .validate()
                .map_err(|e| bad(format!("finger {:?}: {e}", ff.name)))?;
            // The check allows rounding in the file's digits; snap the rotation
            // to the nearest proper rotation so bone motions are rigid to
            // machine precision (a fuzz finding: 1e-6 of shear survived).
            let r = chain.base.fixed_view::<3, 3>(0, 0).into_owned();
            let snapped = nalgebra::Rotation3::from_matrix_eps(
                &r,
                1e-15,
                100,
                nalgebra::Rotation3::identity(),
            );
            chain
                .base
                .fixed_view_mut::<3, 3>(0, 0)
                .copy_from(snapped.matrix());
            let dof = chain.dof();
            if ff.bones.is_empty() {
                return Err(bad(format!("finger {:?} has no bones", ff.name)));
            }
            for (j, joint) in chain.joints.iter().enumerate() {
                if let Some([lo, hi]) = joint.limits {
                    if lo > 0.0 || hi < 0.0 {
                        return Err(bad(format!(
                            "finger {:?} joint {j}: limits [{lo}, {hi}] exclude 0, the rest pose (angles are relative to the mesh as modelled)",
                            ff.name
                        )));
                    }
                }
                if let Some(n) = &joint.name {
                    if chain.joints[..j]
                        .iter()
                        .any(|o| o.name.as_deref() == Some(n))
                    {
                        return Err(bad(format!(
                            "finger {:?}: joint name {n:?} is used twice",
                            ff.name
                        )));
                    }
                }
            }
            let mut bones: Vec<Bone> = Vec::with_capacity(ff.bones.len());
            for (bi, b) in ff.bones.into_iter().enumerate() {
                if bones.iter().any(|o| o.name == b.name) {
                    return Err(bad(format!(
                        "finger {:?}: bone name {:?} is used twice",
                        ff.name, b.name
                    )));
                }
                if let Some(prev) = bones.last() {
                    // Binding blends across the joint between consecutive bones.
                    if b.link <= prev.link {
                        return Err(bad(format!(
                            "finger {:?} bone {bi} ({:?}): link {} does not follow the previous bone's link {} (bones go proximal to distal)",
                            ff.name, b.name, b.link, prev.link
                        )));
                    }
                }
                if b.link == 0 || b.link > dof {
                    return Err(bad(format!(
                        "finger {:?} bone {bi} ({:?}): link {} is outside 1..={dof}",
                        ff.name, b.name, b.link
                    )));
                }
                let what = format!("finger {} bone {}", ff.name, b.name);
                let (s, e) = (finite3(&what, b.start)?, finite3(&what, b.end)?);
                if s == e {
                    return Err(bad(format!("{what}: start and end coincide")));
                }
                bones.push(Bone {
                    name: b.name,
                    link: b.link,
                    start: s,
                    end: e,
                });
            }
            let _ = fi;
            fingers.push(Finger {
                name: ff.name,
                chain,
                bones,
            });
        }
        let mut rig = Rig {
            name: f.name,
            units: f.units.unwrap_or_default(),
            palm,
            fingers,
            binding: f.binding,
            presets: Vec::new(),
        };
        let mut presets = Vec::new();
        for (pname, per_finger) in f.presets {
            let mut q = vec![0.0; rig.dof()];
            for (fname, angles) in per_finger {
                let (fi, off) = rig.finger_offset(&fname).ok_or_else(|| {
                    bad(format!(
                        "preset {pname:?} names an unknown finger {fname:?}"
                    ))
                })?;
                let dof = rig.fingers[fi].chain.dof();
                if angles.len() != dof {
                    return Err(bad(format!(
                        "preset {pname:?} gives {} angles for finger {fname:?}, which has {dof} joints",
                        angles.len()
                    )));
                }
                q[off..off + dof].copy_from_slice(&angles);
            }
            rig.check_angles(&q, LimitPolicy::Error)
                .map_err(|e| bad(format!("preset {pname:?}: {e}")))?;
            presets.push((pname, q));
        }
        rig.presets = presets;
        Ok(rig)
    }

    /// Read a rig file (see the module documentation for the format).
    pub fn load(path: &Path) -> Result<Rig> {
        let text = crate::file::read_text(path, crate::file::MAX_JSON_BYTES, "rig file")?;
        Rig::from_json(&text, &path.display().to_string())
    }

    /// The unit of the rig and its mesh, when `units` names one
    /// ([`Unit::parse`]: `mm`, `cm`, `m`, `in`); `None` for free text or none.
    pub fn unit(&self) -> Option<Unit> {
        Unit::parse(&self.units)
    }

    /// A joint vector of this rig (`q`, rig order) for the rig scaled by `s`
    /// ([`Rig::scaled`]): prismatic joints' values (lengths) times `s`,
    /// revolute ones (angles) as they are.
    pub fn scaled_joint_values(&self, q: &[f64], s: f64) -> Vec<f64> {
        let kinds = self
            .fingers
            .iter()
            .flat_map(|f| f.chain.joints.iter().map(|j| j.kind));
        q.iter()
            .zip(kinds)
            .map(|(&v, k)| if k == JointType::Prismatic { v * s } else { v })
            .collect()
    }

    /// This rig with every length multiplied by `s` (> 0, finite): the palm,
    /// the chains' bases, tools, `a` and `d`, prismatic limits and presets,
    /// and the bones. Angles, and the binding settings (in bone radii), stay.
    /// A mesh scaled by `s` binds to the scaled rig as the original to the
    /// original, so a command can pose a hand in metres directly in mm.
    /// `units` becomes `mm` when `s` is this rig's unit's factor, else it is
    /// kept with the factor noted.
    pub fn scaled(&self, s: f64) -> Rig {
        let p = |v: [f64; 3]| v.map(|c| c * s);
        let mut r = self.clone();
        for (_, q) in &mut r.presets {
            *q = self.scaled_joint_values(q, s);
        }
        r.palm.start = p(r.palm.start);
        r.palm.end = p(r.palm.end);
        for f in &mut r.fingers {
            let c = &mut f.chain;
            for m in [&mut c.base, &mut c.tool] {
                for row in 0..3 {
                    m[(row, 3)] *= s;
                }
            }
            for j in &mut c.joints {
                j.a *= s;
                j.d *= s;
                if j.kind == JointType::Prismatic {
                    j.limits = j.limits.map(|l| l.map(|v| v * s));
                }
            }
            for b in &mut f.bones {
                b.start = p(b.start);
                b.end = p(b.end);
            }
        }
        r.units = match self.unit() {
            Some(u) if u.mm() == s => "mm".into(),
            _ if s == 1.0 => self.units.clone(),
            _ => format!("{} x {s}", self.units),
        };
        r
    }

    fn finger_offset(&self, name: &str) -> Option<(usize, usize)> {
        let mut off = 0;
        for (i, f) in self.fingers.iter().enumerate() {
            if f.name == name {
                return Some((i, off));
            }
            off += f.chain.dof();
        }
        None
    }

    /// Total number of joints (the length of a joint-angle vector).
    pub fn dof(&self) -> usize {
        self.fingers.iter().map(|f| f.chain.dof()).sum()
    }

    /// Joint names, `finger.joint` (a joint without a name is `finger.jN`).
    pub fn joint_names(&self) -> Vec<String> {
        let mut out = Vec::with_capacity(self.dof());
        for f in &self.fingers {
            for (j, joint) in f.chain.joints.iter().enumerate() {
                match &joint.name {
                    Some(n) => out.push(format!("{}.{}", f.name, n)),
                    None => out.push(format!("{}.j{}", f.name, j + 1)),
                }
            }
        }
        out
    }

    /// Joint limits `[lower, upper]` (radians, or the unit of a prismatic
    /// joint); a joint without limits gives `[-inf, inf]`.
    pub fn limits(&self) -> Vec<[f64; 2]> {
        self.fingers
            .iter()
            .flat_map(|f| f.chain.joints.iter())
            .map(|j| j.limits.unwrap_or([f64::NEG_INFINITY, f64::INFINITY]))
            .collect()
    }

    /// Number of bones over all fingers (the palm is not counted).
    pub fn bone_count(&self) -> usize {
        self.fingers.iter().map(|f| f.bones.len()).sum()
    }

    /// Bone names, `finger.bone`, in the order of [`bone_transforms`](Self::bone_transforms).
    pub fn bone_names(&self) -> Vec<String> {
        self.fingers
            .iter()
            .flat_map(|f| {
                f.bones
                    .iter()
                    .map(move |b| format!("{}.{}", f.name, b.name))
            })
            .collect()
    }

    /// Bones in order, each with the index of its finger.
    pub fn bones(&self) -> impl Iterator<Item = (usize, &Bone)> {
        self.fingers
            .iter()
            .enumerate()
            .flat_map(|(fi, f)| f.bones.iter().map(move |b| (fi, b)))
    }

    /// Names of the presets, sorted.
    pub fn preset_names(&self) -> Vec<&str> {
        self.presets.iter().map(|(n, _)| n.as_str()).collect()
    }

    /// The joint angles of a named preset.
    pub fn preset(&self, name: &str) -> Result<Vec<f64>> {
        self.presets
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, q)| q.clone())
            .ok_or_else(|| {
                Error::InvalidArgument(format!(
                    "rig {:?} has no preset {name:?} (it has: {})",
                    self.name,
                    self.preset_names().join(", ")
                ))
            })
    }

    /// The pose at time `t` in `[0, 1]` of the sequence from rest (open) to the
    /// preset `name` (the paper's Fig 3): each joint angle interpolated linearly,
    /// `q(t) = t q_preset`.
    pub fn preset_at(&self, name: &str, t: f64) -> Result<Vec<f64>> {
        if !(0.0..=1.0).contains(&t) {
            return Err(Error::InvalidArgument(format!(
                "sequence time t = {t} is outside [0, 1]"
            )));
        }
        Ok(self.preset(name)?.into_iter().map(|q| q * t).collect())
    }

    /// Check a joint vector: its length, finiteness and the limits. Returns the
    /// (possibly clamped) angles and the indices of the joints clamped.
    pub fn check_angles(&self, q: &[f64], policy: LimitPolicy) -> Result<(Vec<f64>, Vec<usize>)> {
        if q.len() != self.dof() {
            return Err(Error::InvalidArgument(format!(
                "{} joint angles given, rig {:?} has {} joints ({})",
                q.len(),
                self.name,
                self.dof(),
                self.joint_names().join(", ")
            )));
        }
        if let Some(i) = q.iter().position(|v| !v.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "joint angle {i} ({}) is {}",
                self.joint_names()[i],
                q[i]
            )));
        }
        let names = self.joint_names();
        let mut out = Vec::with_capacity(q.len());
        let mut clamped = Vec::new();
        let mut off = 0;
        for f in &self.fingers {
            let n = f.chain.dof();
            let (c, idx) = match f.chain.check_limits(&q[off..off + n], policy) {
                Ok(r) => r,
                Err(e) => {
                    return Err(Error::InvalidArgument(format!(
                        "finger {:?}: {e} (joints {})",
                        f.name,
                        names[off..off + n].join(", ")
                    )))
                }
            };
            out.extend_from_slice(&c);
            clamped.extend(idx.into_iter().map(|i| off + i));
            off += n;
        }
        Ok((out, clamped))
    }

    /// The rigid motion of every bone under pose `q` (angles already checked):
    /// `F_link(q) F_link(0)^-1`, world frame, in bone order.
    pub fn bone_transforms(&self, q: &[f64]) -> Result<Vec<Matrix4<f64>>> {
        if q.len() != self.dof() {
            return Err(Error::InvalidArgument(format!(
                "{} joint angles given, the rig has {}",
                q.len(),
                self.dof()
            )));
        }
        let mut out = Vec::with_capacity(self.bone_count());
        let mut off = 0;
        for f in &self.fingers {
            let n = f.chain.dof();
            let posed = f.chain.fk(&q[off..off + n])?;
            let rest = f.chain.fk(&vec![0.0; n])?;
            for b in &f.bones {
                let inv = rest[b.link].try_inverse().ok_or_else(|| {
                    Error::Singular(format!(
                        "finger {:?}: link frame {} is singular",
                        f.name, b.link
                    ))
                })?;
                out.push(posed[b.link] * inv);
            }
            off += n;
        }
        Ok(out)
    }

    /// The bones' segments under pose `q`, in bone order.
    pub fn bone_segments(&self, q: &[f64]) -> Result<Vec<([f64; 3], [f64; 3])>> {
        let t = self.bone_transforms(q)?;
        Ok(self
            .bones()
            .zip(t)
            .map(|((_, b), m)| (apply(&m, b.start), apply(&m, b.end)))
            .collect())
    }
}

/// Apply a homogeneous transform to a point.
pub fn apply(m: &Matrix4<f64>, p: [f64; 3]) -> [f64; 3] {
    let v = m * Vector4::new(p[0], p[1], p[2], 1.0);
    [v.x, v.y, v.z]
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}
