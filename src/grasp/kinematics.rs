//! Denavit-Hartenberg kinematics of the fingers and the grasp (paper section 3,
//! Eq 17-26): link transforms, forward kinematics, the geometric Jacobian,
//! joint torques from a tip wrench, joint limits, the soft-finger grasp matrix
//! and the hand Jacobian.
//!
//! - [`Chain::link_transform`]: the link transform `A_i` of Eq 17, in the
//!   standard (the paper's) or the modified (Craig) convention.
//! - [`Chain::fk`]: the product of Eq 18, every intermediate frame and the tip.
//! - [`Chain::jacobian`]: the velocity Jacobian of Eq 19-20 as the geometric
//!   Jacobian of the tip point, 6 x n, in the chain's world frame.
//! - [`Chain::torques`]: the statics of Eq 21, `tau = J^T F`.
//! - [`grasp_matrix`]: `G` of Eq 22-24 for soft-finger contacts, `F_o = G F_c`.
//! - [`hand_jacobian`]: `J = diag(S_1 J_1, ..., S_k J_k)` of Eq 25-26.
//!
//! # Frames and units
//!
//! Lengths are in the DH file's units (mm or m, used consistently: a Jacobian's
//! linear rows and a wrench's moment carry the same unit); angles in radians.
//!
//! The *world* frame is the frame in which [`Chain::base`] is expressed: frame
//! 0 of the chain is `base` (identity unless given), frame `i` is
//! `base * A_1 * ... * A_i`, and the tip is `frame_n * tool`. Jacobians,
//! wrenches, contact positions and normals are all in world coordinates.
//!
//! # Conventions
//!
//! - Standard DH (Eq 17): `A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`; joint
//!   `i` moves about (or along) the z axis of frame `i - 1`.
//! - Modified DH (Craig): `A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i)
//!   Tz(d_i)`; joint `i` moves about the z axis of frame `i`. A joint's `a` and
//!   `alpha` fields hold `a_{i-1}` and `alpha_{i-1}`, as in Corke's
//!   `RevoluteMDH`: each [`DhJoint`] is read exactly as written in the formula.
//! - A revolute joint adds its variable `q_i` to `theta`, a prismatic joint to
//!   `d`. Limits bound `q_i`, not `theta + q_i`.
//!
//! ```
//! use morphwatt::grasp::kinematics::{Chain, Convention, DhJoint, JointType};
//! let link = |a: f64| DhJoint {
//!     a, alpha: 0.0, d: 0.0, theta: 0.0,
//!     kind: JointType::Revolute, limits: None, name: None,
//! };
//! // A planar two-link arm, l1 = 100 mm, l2 = 60 mm.
//! let arm = Chain::new(vec![link(100.0), link(60.0)], Convention::Standard).unwrap();
//! let q = [0.3, 0.5];
//! let t = arm.tip(&q).unwrap();
//! let x = 100.0 * 0.3f64.cos() + 60.0 * 0.8f64.cos();
//! assert!((t[(0, 3)] - x).abs() < 1e-12);
//! let j = arm.jacobian(&q).unwrap(); // 6 x 2: vx, vy, vz, wx, wy, wz
//! assert!((j[(5, 0)] - 1.0).abs() < 1e-15);
//! ```

use crate::error::{Error, Location, Result};
use nalgebra::{DMatrix, Matrix3, Matrix4, Vector3};
use serde::{Deserialize, Serialize};

/// What a joint's variable changes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointType {
    /// The variable is added to `theta` (radians).
    Revolute,
    /// The variable is added to `d` (length units).
    Prismatic,
}

/// Which Denavit-Hartenberg convention a chain's parameters follow.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Convention {
    /// `A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha)` (Eq 17; Corke's `DHRobot`).
    #[default]
    Standard,
    /// Craig's `A_i = Rx(alpha) Tx(a) Rz(theta) Tz(d)`, with this joint's `a`,
    /// `alpha` being `a_{i-1}`, `alpha_{i-1}` (Corke's `RevoluteMDH`).
    Modified,
}

/// One joint and its link, in DH parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DhJoint {
    /// Link length (length units).
    pub a: f64,
    /// Link twist (radians).
    pub alpha: f64,
    /// Link offset (length units); a prismatic joint's variable adds to it.
    pub d: f64,
    /// Joint angle offset (radians); a revolute joint's variable adds to it.
    pub theta: f64,
    /// Revolute or prismatic.
    #[serde(rename = "type")]
    pub kind: JointType,
    /// `[lower, upper]` bounds of the joint variable `q_i` (radians or length
    /// units), `lower <= upper`; infinite bounds are allowed, NaN is not.
    #[serde(default)]
    pub limits: Option<[f64; 2]>,
    /// A name for messages (e.g. `"pip"`).
    #[serde(default)]
    pub name: Option<String>,
}

/// What [`Chain::check_limits`] does with a joint variable outside its limits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LimitPolicy {
    /// Move it to the nearest limit and report the joint.
    Clamp,
    /// Fail with [`Error::InvalidArgument`] naming the joint, value and limits.
    Error,
}

/// A serial chain of DH joints: one finger (or arm).
///
/// The fields are public; [`Chain::new`] and [`Chain::from_json`] check them,
/// and [`Chain::validate`] re-checks a chain changed afterwards.
#[derive(Clone, Debug, PartialEq)]
pub struct Chain {
    /// World-from-frame-0 transform (rigid, identity by default).
    pub base: Matrix4<f64>,
    /// The joints from base to tip (at least one).
    pub joints: Vec<DhJoint>,
    /// How the joints' parameters are read.
    pub convention: Convention,
    /// Frame-n-to-tip transform (rigid, identity by default): the fingertip
    /// point and orientation on the distal link.
    pub tool: Matrix4<f64>,
}

/// A DH file (see [`Chain::from_json`]).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ChainFile {
    joints: Vec<DhJoint>,
    #[serde(default)]
    convention: Convention,
    #[serde(default)]
    base: Option<[f64; 16]>,
    #[serde(default)]
    tool: Option<[f64; 16]>,
}

/// `joint 3` or `joint 3 ("pip")` for messages.
fn joint_label(i: usize, j: &DhJoint) -> String {
    match &j.name {
        Some(n) => format!("joint {i} ({n:?})"),
        None => format!("joint {i}"),
    }
}

/// Check that `m` is a rigid transform: finite, bottom row `0 0 0 1`, rotation
/// orthonormal with determinant +1 (to 1e-6).
fn check_rigid(m: &Matrix4<f64>, what: &str) -> Result<()> {
    if let Some(v) = m.iter().find(|v| !v.is_finite()) {
        return Err(Error::InvalidArgument(format!(
            "{what} has a non-finite entry ({v})"
        )));
    }
    if m.fixed_view::<1, 4>(3, 0) != nalgebra::RowVector4::new(0.0, 0.0, 0.0, 1.0) {
        return Err(Error::InvalidArgument(format!(
            "{what}: the bottom row must be 0 0 0 1, got {:?}",
            [m[(3, 0)], m[(3, 1)], m[(3, 2)], m[(3, 3)]]
        )));
    }
    let r = m.fixed_view::<3, 3>(0, 0).into_owned();
    let err = (r.transpose() * r - Matrix3::identity()).amax();
    if err > 1e-6 || r.determinant() < 0.0 {
        return Err(Error::InvalidArgument(format!(
            "{what}: the rotation part is not a proper rotation (|R^T R - I| = {err:.3e}, det = {:.6})",
            r.determinant()
        )));
    }
    Ok(())
}

/// A world-frame 3-vector from column `c` of a transform's top three rows.
#[inline]
fn col3(m: &Matrix4<f64>, c: usize) -> Vector3<f64> {
    Vector3::new(m[(0, c)], m[(1, c)], m[(2, c)])
}

/// `a * b` for rigid transforms: the bottom rows are taken as `0 0 0 1`.
#[inline]
fn mul_rigid(a: &Matrix4<f64>, b: &Matrix4<f64>) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    for c in 0..4 {
        let (b0, b1, b2) = (b[(0, c)], b[(1, c)], b[(2, c)]);
        let t = if c == 3 { 1.0 } else { 0.0 };
        for r in 0..3 {
            m[(r, c)] = a[(r, 0)] * b0 + a[(r, 1)] * b1 + a[(r, 2)] * b2 + a[(r, 3)] * t;
        }
    }
    m
}

impl Chain {
    /// A chain with identity base and tool. Fails with
    /// [`Error::InvalidArgument`] when there are no joints, a parameter is NaN
    /// or infinite, or limits are NaN or have `lower > upper` (the message names
    /// the joint).
    pub fn new(joints: Vec<DhJoint>, convention: Convention) -> Result<Chain> {
        let c = Chain {
            base: Matrix4::identity(),
            joints,
            convention,
            tool: Matrix4::identity(),
        };
        c.validate()?;
        Ok(c)
    }

    /// Check the chain as [`Chain::new`] does, and that `base` and `tool` are
    /// rigid transforms (bottom row `0 0 0 1`, proper rotation to 1e-6).
    pub fn validate(&self) -> Result<()> {
        if self.joints.is_empty() {
            return Err(Error::InvalidArgument("the chain has no joints".into()));
        }
        for (i, j) in self.joints.iter().enumerate() {
            for (field, v) in [
                ("a", j.a),
                ("alpha", j.alpha),
                ("d", j.d),
                ("theta", j.theta),
            ] {
                if !v.is_finite() {
                    return Err(Error::InvalidArgument(format!(
                        "{}: {field} = {v} is not finite",
                        joint_label(i, j)
                    )));
                }
            }
            if let Some([lo, hi]) = j.limits {
                if lo.is_nan() || hi.is_nan() || lo > hi {
                    return Err(Error::InvalidArgument(format!(
                        "{}: limits [{lo}, {hi}] need lower <= upper and no NaN",
                        joint_label(i, j)
                    )));
                }
            }
        }
        check_rigid(&self.base, "base")?;
        check_rigid(&self.tool, "tool")
    }

    /// Parse a DH file:
    ///
    /// ```json
    /// {"joints": [{"a": 0, "alpha": 1.5708, "d": 0, "theta": 0,
    ///              "type": "revolute", "limits": [-1, 1], "name": "mcp"}, ...],
    ///  "convention": "standard",
    ///  "base": [16 numbers, row-major], "tool": [16 numbers, row-major]}
    /// ```
    ///
    /// `convention` ("standard" or "modified"), `base`, `tool` (identity),
    /// `limits` and `name` are optional; every other key is required and
    /// unknown keys are refused. Malformed JSON (an unknown type, a missing or
    /// unknown field) is [`Error::Parse`] naming the line; values that parse but
    /// cannot be used are [`Error::InvalidArgument`] as in [`Chain::new`].
    pub fn from_json(text: &str) -> Result<Chain> {
        Self::from_json_named(text, "<memory>")
    }

    /// Read and parse a DH file ([`Chain::from_json`]); errors name the file.
    pub fn load(path: impl AsRef<std::path::Path>) -> Result<Chain> {
        let path = path.as_ref();
        let text = crate::file::read_text(path, crate::file::MAX_JSON_BYTES, "DH file")?;
        Self::from_json_named(&text, &path.display().to_string())
    }

    fn from_json_named(text: &str, source_name: &str) -> Result<Chain> {
        let f: ChainFile = serde_json::from_str(text).map_err(|e| {
            Error::parse(
                source_name,
                Location::Line(e.line()),
                format!("DH file: {e}"),
            )
        })?;
        let c = Chain {
            base: f
                .base
                .map_or_else(Matrix4::identity, |b| Matrix4::from_row_slice(&b)),
            joints: f.joints,
            convention: f.convention,
            tool: f
                .tool
                .map_or_else(Matrix4::identity, |t| Matrix4::from_row_slice(&t)),
        };
        c.validate()?;
        Ok(c)
    }

    /// Number of joints (degrees of freedom) `n`.
    #[must_use]
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The link transform (Eq 17) of joint `i` (0-based) at joint variable
    /// `q_i`: frame `i + 1` relative to frame `i`, frames numbered as in
    /// [`Chain::fk`] (frame 0 is the base).
    /// Standard: `Rz(theta) Tz(d) Tx(a) Rx(alpha)`; modified:
    /// `Rx(alpha) Tx(a) Rz(theta) Tz(d)`; `q_i` adds to `theta` (revolute) or
    /// `d` (prismatic). Limits are not applied.
    ///
    /// # Panics
    /// When `i >= self.dof()`.
    #[must_use]
    pub fn link_transform(&self, i: usize, q_i: f64) -> Matrix4<f64> {
        let j = &self.joints[i];
        let (theta, d) = match j.kind {
            JointType::Revolute => (j.theta + q_i, j.d),
            JointType::Prismatic => (j.theta, j.d + q_i),
        };
        let (st, ct) = theta.sin_cos();
        let (sa, ca) = j.alpha.sin_cos();
        let a = j.a;
        match self.convention {
            Convention::Standard => Matrix4::new(
                ct,
                -st * ca,
                st * sa,
                a * ct,
                st,
                ct * ca,
                -ct * sa,
                a * st,
                0.0,
                sa,
                ca,
                d,
                0.0,
                0.0,
                0.0,
                1.0,
            ),
            Convention::Modified => Matrix4::new(
                ct,
                -st,
                0.0,
                a,
                st * ca,
                ct * ca,
                -sa,
                -sa * d,
                st * sa,
                ct * sa,
                ca,
                ca * d,
                0.0,
                0.0,
                0.0,
                1.0,
            ),
        }
    }

    /// Check `q` has one finite value per joint.
    fn check_q(&self, q: &[f64]) -> Result<()> {
        if q.len() != self.joints.len() {
            return Err(Error::InvalidArgument(format!(
                "q has {} values but the chain has {} joints",
                q.len(),
                self.joints.len()
            )));
        }
        if let Some((i, v)) = q.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "q[{i}] = {v} is not finite ({})",
                joint_label(i, &self.joints[i])
            )));
        }
        Ok(())
    }

    /// Forward kinematics (Eq 18) at joint variables `q` (one per joint;
    /// limits are not applied, see [`Chain::check_limits`]).
    ///
    /// Returns `n + 2` world-frame transforms: `[0]` is `base` (frame 0),
    /// `[i]` for `1 <= i <= n` is frame `i` = `base * A_1 * ... * A_i`, and
    /// `[n + 1]` is the tip, `frame_n * tool`.
    ///
    /// Errors: [`Error::InvalidArgument`] when `q.len() != dof()` or a value is
    /// NaN or infinite (naming the joint).
    pub fn fk(&self, q: &[f64]) -> Result<Vec<Matrix4<f64>>> {
        let mut frames = Vec::with_capacity(self.joints.len() + 2);
        self.fk_into(q, &mut frames)?;
        Ok(frames)
    }

    /// As [`Chain::fk`], into `frames` (cleared first; no allocation once it
    /// holds `n + 2` transforms). On error `frames` is left unchanged.
    pub fn fk_into(&self, q: &[f64], frames: &mut Vec<Matrix4<f64>>) -> Result<()> {
        self.check_q(q)?;
        frames.clear();
        let mut t = self.base;
        frames.push(t);
        for (i, &qi) in q.iter().enumerate() {
            t = mul_rigid(&t, &self.link_transform(i, qi));
            frames.push(t);
        }
        frames.push(mul_rigid(&t, &self.tool));
        Ok(())
    }

    /// The tip transform `base * A_1 * ... * A_n * tool` (world frame).
    pub fn tip(&self, q: &[f64]) -> Result<Matrix4<f64>> {
        self.check_q(q)?;
        let mut t = self.base;
        for (i, &qi) in q.iter().enumerate() {
            t = mul_rigid(&t, &self.link_transform(i, qi));
        }
        Ok(mul_rigid(&t, &self.tool))
    }

    /// The geometric Jacobian (Eq 19-20) of the tip point, 6 x n, in the world
    /// frame (the frame `base` is expressed in): rows 0-2 are the linear
    /// velocity of the tip origin, rows 3-5 the angular velocity of the tip
    /// frame, per unit `q_i`. A revolute joint about world axis `z` through `o`
    /// gives column `[z x (p_tip - o); z]`, a prismatic one `[z; 0]`.
    pub fn jacobian(&self, q: &[f64]) -> Result<DMatrix<f64>> {
        let n = self.joints.len();
        let mut frames = Vec::with_capacity(n + 2);
        let mut out = vec![0.0; 6 * n];
        self.jacobian_into(q, &mut frames, &mut out)?;
        Ok(DMatrix::from_row_slice(6, n, &out))
    }

    /// As [`Chain::jacobian`], written row-major into `out[..6 * n]` (entry
    /// `(r, i)` at `out[r * n + i]`); `frames_scratch` receives the frames of
    /// [`Chain::fk`]. No allocation once `frames_scratch` holds `n + 2`
    /// transforms. Errors as [`Chain::fk`], and [`Error::BufferTooSmall`] when
    /// `out.len() < 6 * n`; on error `out` is unchanged.
    pub fn jacobian_into(
        &self,
        q: &[f64],
        frames_scratch: &mut Vec<Matrix4<f64>>,
        out: &mut [f64],
    ) -> Result<()> {
        let n = self.joints.len();
        if out.len() < 6 * n {
            return Err(Error::BufferTooSmall {
                needed: 6 * n,
                given: out.len(),
            });
        }
        self.fk_into(q, frames_scratch)?;
        let f = &frames_scratch[..];
        let p = col3(&f[n + 1], 3);
        let axis_frame = match self.convention {
            Convention::Standard => 0,
            Convention::Modified => 1,
        };
        for (i, j) in self.joints.iter().enumerate() {
            let fr = &f[i + axis_frame];
            let z = col3(fr, 2);
            let (lin, ang) = match j.kind {
                JointType::Revolute => (z.cross(&(p - col3(fr, 3))), z),
                JointType::Prismatic => (z, Vector3::zeros()),
            };
            for r in 0..3 {
                out[r * n + i] = lin[r];
                out[(r + 3) * n + i] = ang[r];
            }
        }
        Ok(())
    }

    /// Joint torques (forces for prismatic joints) that balance a wrench at the
    /// tip (Eq 21): `tau = J^T F` with `F = [force; moment]` in the world frame,
    /// the moment about the tip point, no friction or gravity. Units: force
    /// times length for revolute joints, force for prismatic ones.
    pub fn torques(&self, q: &[f64], wrench: [f64; 6]) -> Result<Vec<f64>> {
        if let Some((k, v)) = wrench.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "wrench[{k}] = {v} is not finite"
            )));
        }
        let j = self.jacobian(q)?;
        let f = nalgebra::Vector6::from_column_slice(&wrench);
        Ok((j.transpose() * f).iter().copied().collect())
    }

    /// Apply the joints' limits to `q`: returns the (possibly clamped)
    /// variables and the indices of the joints that were outside their limits
    /// (empty when all are inside; joints without limits are never clamped).
    /// With [`LimitPolicy::Error`] the first joint outside fails with
    /// [`Error::InvalidArgument`] naming it, its value and its limits. Errors
    /// for `q` as [`Chain::fk`].
    pub fn check_limits(&self, q: &[f64], policy: LimitPolicy) -> Result<(Vec<f64>, Vec<usize>)> {
        self.check_q(q)?;
        let mut out = q.to_vec();
        let mut clamped = Vec::new();
        for (i, (j, v)) in self.joints.iter().zip(out.iter_mut()).enumerate() {
            let Some([lo, hi]) = j.limits else { continue };
            if *v < lo || *v > hi {
                if policy == LimitPolicy::Error {
                    return Err(Error::InvalidArgument(format!(
                        "{}: q = {v} is outside its limits [{lo}, {hi}]",
                        joint_label(i, j)
                    )));
                }
                *v = v.clamp(lo, hi);
                clamped.push(i);
            }
        }
        Ok((out, clamped))
    }
}

/// A soft-finger contact between a fingertip and the object, in world
/// coordinates at the grasp configuration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Contact {
    /// Contact point (length units).
    pub position: [f64; 3],
    /// Normal pointing into the object (the direction the finger pushes); any
    /// non-zero length, normalised before use.
    pub normal: [f64; 3],
}

/// The contact frame `R_c = [t1 t2 n]` (columns, world coordinates) of a
/// contact normal: `n` the unit inward normal, `t1`, `t2` the tangents of Duff
/// et al., "Building an orthonormal basis, revisited" (JCGT 2017): the frame
/// is right-handed and depends only on `n` (the tangents jump where `n_z`
/// changes sign). Fails when the normal is not finite or shorter than 1e-12.
pub fn contact_frame(normal: [f64; 3]) -> Result<Matrix3<f64>> {
    let n = Vector3::from(normal);
    let len = n.norm();
    if !len.is_finite() || len < 1e-12 {
        return Err(Error::InvalidArgument(format!(
            "contact normal {normal:?} is not a finite non-zero vector"
        )));
    }
    let n = n / len;
    let sign = 1f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let t1 = Vector3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let t2 = Vector3::new(b, sign + n.y * n.y * a, -n.y);
    Ok(Matrix3::from_columns(&[t1, t2, n]))
}

/// An [`Error::InvalidArgument`] with `what: ` before its message.
fn prefixed(e: Error, what: &str) -> Error {
    match e {
        Error::InvalidArgument(m) => Error::InvalidArgument(format!("{what}: {m}")),
        other => other,
    }
}

fn checked_contact(c: &Contact, k: usize) -> Result<(Vector3<f64>, Matrix3<f64>)> {
    if let Some(v) = c.position.iter().find(|v| !v.is_finite()) {
        return Err(Error::InvalidArgument(format!(
            "contacts[{k}].position has a non-finite coordinate ({v})"
        )));
    }
    let r = contact_frame(c.normal).map_err(|e| prefixed(e, &format!("contacts[{k}]")))?;
    Ok((Vector3::from(c.position), r))
}

/// The grasp matrix `G` (Eq 22-24) of `k` soft-finger contacts, 6 x 4k, with
/// `F_o = G F_c`.
///
/// Contact `i` transmits `F_c^i = [f_t1, f_t2, f_n, m_n]` in its contact frame
/// ([`contact_frame`]: the force the finger exerts on the object and the
/// torque about the normal), so its block is
/// `G_i = [[R_i, 0], [(p_i - o)^ R_i, n_i]]` (6 x 4), and `F_o = [force;
/// moment]` is the resultant on the object in world coordinates, the moment
/// taken about `object_origin` `o`. `G^T u` gives the object's contact-point
/// velocities in the same per-contact coordinates (Eq 25). Fails on no
/// contacts or a bad contact (naming it).
pub fn grasp_matrix(contacts: &[Contact], object_origin: [f64; 3]) -> Result<DMatrix<f64>> {
    if contacts.is_empty() {
        return Err(Error::InvalidArgument("no contacts".into()));
    }
    if let Some(v) = object_origin.iter().find(|v| !v.is_finite()) {
        return Err(Error::InvalidArgument(format!(
            "object_origin has a non-finite coordinate ({v})"
        )));
    }
    let o = Vector3::from(object_origin);
    let mut g = DMatrix::zeros(6, 4 * contacts.len());
    for (k, c) in contacts.iter().enumerate() {
        let (p, r) = checked_contact(c, k)?;
        let moment = (p - o).cross_matrix() * r;
        g.fixed_view_mut::<3, 3>(0, 4 * k).copy_from(&r);
        g.fixed_view_mut::<3, 3>(3, 4 * k).copy_from(&moment);
        g.fixed_view_mut::<3, 1>(3, 4 * k + 3)
            .copy_from(&r.column(2));
    }
    Ok(g)
}

/// The hand Jacobian (Eq 25-26) `J = diag(S_1 J_1, ..., S_k J_k)`, 4k x
/// (n_1 + ... + n_k), for finger `i` at configuration `fingers[i].1` touching
/// the object at `contacts[i]`.
///
/// The contact point is taken as fixed to finger `i`'s distal link (the link
/// carrying its tip), at `contacts[i].position` in world coordinates at this
/// configuration. Block `i` maps joint velocities to that point's velocity in
/// its contact frame ([`contact_frame`]), `[v_t1, v_t2, v_n, w_n]`: the
/// linear velocity (the tip Jacobian shifted from the tip to the contact
/// point) in contact-frame components, and the angular velocity about the
/// normal, which is the soft-finger selection `S_i = diag(I_3, e_3^T)` applied
/// in the contact frame. So `J q_dot = G^T u` is the rolling-free contact
/// constraint, and `J^T F_c` are the joint torques producing contact forces
/// `F_c` (as in [`grasp_matrix`]). Fails when the counts differ, on no
/// fingers, or on a bad configuration or contact.
pub fn hand_jacobian(fingers: &[(&Chain, &[f64])], contacts: &[Contact]) -> Result<DMatrix<f64>> {
    if fingers.is_empty() {
        return Err(Error::InvalidArgument("no fingers".into()));
    }
    if fingers.len() != contacts.len() {
        return Err(Error::InvalidArgument(format!(
            "{} fingers but {} contacts: one contact per finger",
            fingers.len(),
            contacts.len()
        )));
    }
    let cols: usize = fingers.iter().map(|(c, _)| c.dof()).sum();
    let mut h = DMatrix::zeros(4 * fingers.len(), cols);
    let mut frames = Vec::new();
    let mut col = 0;
    for (k, ((chain, q), c)) in fingers.iter().zip(contacts).enumerate() {
        let n = chain.dof();
        let mut jac = vec![0.0; 6 * n];
        chain
            .jacobian_into(q, &mut frames, &mut jac)
            .map_err(|e| prefixed(e, &format!("finger {k}")))?;
        let (p, r) = checked_contact(c, k)?;
        let shift = p - col3(&frames[n + 1], 3);
        let nrm = r.column(2).into_owned();
        for i in 0..n {
            let v = Vector3::new(jac[i], jac[n + i], jac[2 * n + i]);
            let w = Vector3::new(jac[3 * n + i], jac[4 * n + i], jac[5 * n + i]);
            let vc = r.transpose() * (v + w.cross(&shift));
            for row in 0..3 {
                h[(4 * k + row, col + i)] = vc[row];
            }
            h[(4 * k + 3, col + i)] = nrm.dot(&w);
        }
        col += n;
    }
    Ok(h)
}
