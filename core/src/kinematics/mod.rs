//! Serial chains of revolute joints: Denavit-Hartenberg rows, forward kinematics, the geometric Jacobian.
//!
//! A [`Chain`] is stored in one canonical form, whatever convention it was built from:
//!
//! `T(q) = base · P₁·Rz(q₁+o₁) · P₂·Rz(q₂+o₂) · … · Pₙ·Rz(qₙ+oₙ) · E · tool`
//!
//! where `Pᵢ` is the fixed placement of joint i's frame in the previous link (m, rad), `oᵢ` its joint offset
//! (rad), `E` the fixed transform from the last joint to the flange and `tool` the tool frame on the flange.
//! Every joint turns about its own local z axis.
//!
//! - **Standard DH** (Denavit-Hartenberg; the iiwa): row i is `Rz(θᵢ)·Tz(dᵢ)·Tx(aᵢ)·Rx(αᵢ)`; since `Rz` and
//!   `Tz` commute, `Pᵢ₊₁ = Tz(dᵢ)·Tx(aᵢ)·Rx(αᵢ)`, `P₁ = I` and `E` is the last row's fixed part.
//! - **Modified DH** (Craig; the Panda): row i is `Rx(αᵢ₋₁)·Tx(aᵢ₋₁)·Rz(θᵢ)·Tz(dᵢ)`, so
//!   `Pᵢ = Rx(αᵢ₋₁)·Tx(aᵢ₋₁)·Tz(dᵢ)`; an optional flange row gives `E`.
//! - **The paper's arm** (formulas 4-6, corrected): see [`paper`].
//!
//! θᵢ = qᵢ + oᵢ everywhere: `q` is the joint value the robot reports and the limits apply to.

pub mod paper;
pub mod spec;
pub mod srs;
#[cfg(test)]
mod tests;

use nalgebra::{Matrix3, Matrix6xX, Rotation3, Translation3, UnitQuaternion, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use crate::{
    geometry::Pose,
    limits::{JointLimits, LimitsError},
};

/// The largest number of joints a chain may have.
pub const MAX_DOF: usize = 16;

/// Which Denavit-Hartenberg convention a table uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DhConvention {
    /// Standard (distal) DH: `Rz(θ)·Tz(d)·Tx(a)·Rx(α)`.
    Standard,
    /// Modified (proximal, Craig) DH: `Rx(α)·Tx(a)·Rz(θ)·Tz(d)`, with `a`, `α` of the previous link.
    Modified,
}

/// One row of a Denavit-Hartenberg table.
///
/// In the modified convention `a` and `alpha` are the previous link's `aᵢ₋₁`, `αᵢ₋₁`, as the tables print them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DhRow {
    /// Link length, m.
    pub a: f64,
    /// Link twist, rad.
    pub alpha: f64,
    /// Link offset along z, m.
    pub d: f64,
    /// Joint offset, rad: θ = q + offset.
    #[serde(default)]
    pub offset: f64,
}

/// One revolute joint of a chain in canonical form.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Joint {
    /// The joint's name, e.g. `a1`.
    pub name: String,
    /// The fixed placement of the joint frame in the previous link's frame (m).
    pub placement: Pose,
    /// Joint offset, rad: the frame turns by `q + offset` about its z axis.
    pub offset: f64,
    /// Position (rad), velocity, acceleration and jerk limits.
    pub limits: JointLimits,
}

/// Why a chain cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ChainError {
    #[error("a chain needs at least one joint")]
    Empty,
    #[error("a chain has at most {max} joints, got {got}")]
    TooManyJoints { got: usize, max: usize },
    #[error("joint {joint}: {source}")]
    Limits {
        joint: String,
        #[source]
        source: LimitsError,
    },
    #[error("joint {joint}: {field} is not finite ({value})")]
    NotFinite { joint: String, field: &'static str, value: f64 },
    #[error("joint name {0:?} is used twice")]
    DuplicateName(String),
    #[error("{what} is not finite")]
    NonFiniteTransform { what: &'static str },
    #[error("expected {expected} {what}, got {got}")]
    Count { what: &'static str, expected: usize, got: usize },
}

/// A rigid transform as a rotation matrix and a translation (m): the fast internal form of a [`Pose`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Tf {
    pub r: Matrix3<f64>,
    pub p: Vector3<f64>,
}

impl Tf {
    pub const IDENTITY: Tf =
        Tf { r: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), p: Vector3::new(0.0, 0.0, 0.0) };

    pub fn from_pose(pose: &Pose) -> Tf {
        Tf { r: *pose.rotation.to_rotation_matrix().matrix(), p: pose.translation.vector }
    }

    pub fn to_pose(self) -> Pose {
        let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(self.r));
        Pose::from_parts(Translation3::from(self.p), rot)
    }

    #[inline]
    pub fn mul(&self, other: &Tf) -> Tf {
        Tf { r: self.r * other.r, p: self.r * other.p + self.p }
    }

    #[inline]
    pub fn inverse(&self) -> Tf {
        let rt = self.r.transpose();
        Tf { r: rt, p: -(rt * self.p) }
    }

    /// `self · Rz(theta)`.
    #[inline]
    pub fn mul_rz(&self, theta: f64) -> Tf {
        let (s, c) = theta.sin_cos();
        let mut r = self.r;
        let c0 = self.r.column(0).into_owned();
        let c1 = self.r.column(1).into_owned();
        r.set_column(0, &(c0 * c + c1 * s));
        r.set_column(1, &(c1 * c - c0 * s));
        Tf { r, p: self.p }
    }

    #[inline]
    pub fn transform_point(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.r * v + self.p
    }
}

/// The elementary rotation about x by `angle` (rad).
pub fn rot_x(angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// The elementary rotation about y by `angle` (rad).
pub fn rot_y(angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// The elementary rotation about z by `angle` (rad).
pub fn rot_z(angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// A pose from a rotation matrix (assumed orthonormal) and a translation (m).
pub fn pose_from_matrix(r: Matrix3<f64>, p: Vector3<f64>) -> Pose {
    Tf { r, p }.to_pose()
}

/// A serial chain of revolute joints with a base and a tool transform.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Chain {
    joints: Vec<Joint>,
    /// Fixed transform from the last joint's frame to the flange.
    end: Pose,
    /// The chain's base in the world (robot base) frame.
    base: Pose,
    /// The tool frame relative to the flange.
    tool: Pose,
}

impl Chain {
    /// A chain from joints in canonical form (see the module docs), a flange transform `end`, a base and a tool.
    pub fn new(joints: Vec<Joint>, end: Pose, base: Pose, tool: Pose) -> Result<Chain, ChainError> {
        if joints.is_empty() {
            return Err(ChainError::Empty);
        }
        if joints.len() > MAX_DOF {
            return Err(ChainError::TooManyJoints { got: joints.len(), max: MAX_DOF });
        }
        for (i, j) in joints.iter().enumerate() {
            j.limits.validate().map_err(|source| ChainError::Limits { joint: j.name.clone(), source })?;
            if !j.offset.is_finite() {
                return Err(ChainError::NotFinite { joint: j.name.clone(), field: "offset", value: j.offset });
            }
            if !crate::geometry::pose_is_finite(&j.placement) {
                return Err(ChainError::NonFiniteTransform { what: "a joint placement" });
            }
            if joints[..i].iter().any(|k| k.name == j.name) {
                return Err(ChainError::DuplicateName(j.name.clone()));
            }
        }
        for (what, pose) in
            [("the flange transform", &end), ("the base transform", &base), ("the tool transform", &tool)]
        {
            if !crate::geometry::pose_is_finite(pose) {
                return Err(ChainError::NonFiniteTransform { what });
            }
        }
        Ok(Chain { joints, end, base, tool })
    }

    /// A chain from a DH table (one row per joint), its limits and names, an optional flange row
    /// (in the same convention, with no joint), a base and a tool.
    pub fn from_dh(
        convention: DhConvention,
        rows: &[DhRow],
        flange: Option<DhRow>,
        names: &[String],
        limits: &[JointLimits],
        base: Pose,
        tool: Pose,
    ) -> Result<Chain, ChainError> {
        let n = rows.len();
        if names.len() != n {
            return Err(ChainError::Count { what: "joint names", expected: n, got: names.len() });
        }
        if limits.len() != n {
            return Err(ChainError::Count { what: "joint limits", expected: n, got: limits.len() });
        }
        for (row, name) in rows.iter().chain(flange.iter()).zip(names.iter().chain(std::iter::once(&String::new()))) {
            for (field, value) in [("a", row.a), ("alpha", row.alpha), ("d", row.d), ("offset", row.offset)] {
                if !value.is_finite() {
                    return Err(ChainError::NotFinite { joint: name.clone(), field, value });
                }
            }
        }
        let standard_fixed = |r: &DhRow| Tf { r: rot_x(r.alpha), p: Vector3::new(r.a, 0.0, r.d) };
        let modified_fixed = |r: &DhRow| {
            // Rx(α)·Tx(a)·Tz(d): the translation is a along x, then d along the twisted z.
            let rx = rot_x(r.alpha);
            Tf { r: rx, p: rx * Vector3::new(r.a, 0.0, r.d) }
        };
        let mut joints = Vec::with_capacity(n);
        let mut end = Tf::IDENTITY;
        match convention {
            DhConvention::Standard => {
                let mut prev = Tf::IDENTITY;
                for row in rows {
                    joints.push((prev, row.offset));
                    prev = standard_fixed(row);
                }
                end = prev;
                if let Some(f) = flange {
                    // A flange row in the standard convention is one more fixed row with θ = offset.
                    end = end.mul(&Tf::IDENTITY.mul_rz(f.offset)).mul(&standard_fixed(&f));
                }
            }
            DhConvention::Modified => {
                for row in rows {
                    joints.push((modified_fixed(row), row.offset));
                }
                if let Some(f) = flange {
                    end = modified_fixed(&f).mul_rz(f.offset);
                }
            }
        }
        let joints = joints
            .into_iter()
            .zip(names.iter().zip(limits))
            .map(|((placement, offset), (name, lim))| Joint {
                name: name.clone(),
                placement: placement.to_pose(),
                offset,
                limits: *lim,
            })
            .collect();
        Chain::new(joints, end.to_pose(), base, tool)
    }

    /// The number of joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The joints in order from the base.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// The joints' limits.
    pub fn limits(&self) -> Vec<JointLimits> {
        self.joints.iter().map(|j| j.limits).collect()
    }

    /// The joints' limits, in place of a vector, for joint `i`.
    pub fn joint_limits(&self, i: usize) -> &JointLimits {
        &self.joints[i].limits
    }

    /// The joints' names.
    pub fn joint_names(&self) -> Vec<&str> {
        self.joints.iter().map(|j| j.name.as_str()).collect()
    }

    /// The chain's base in the world frame.
    pub fn base(&self) -> &Pose {
        &self.base
    }

    /// The tool frame relative to the flange.
    pub fn tool(&self) -> &Pose {
        &self.tool
    }

    /// The fixed transform from the last joint's frame to the flange.
    pub fn flange(&self) -> &Pose {
        &self.end
    }

    /// The same chain with another tool frame.
    pub fn with_tool(mut self, tool: Pose) -> Chain {
        self.tool = tool;
        self
    }

    /// The middle of every joint's position range, rad.
    pub fn mid(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.limits.mid()).collect()
    }

    /// Whether every joint value is finite and inside its position limits (with `slack_rad` of slack).
    pub fn within_limits(&self, q: &[f64], slack_rad: f64) -> bool {
        q.len() == self.dof()
            && q.iter()
                .zip(&self.joints)
                .all(|(v, j)| v.is_finite() && *v >= j.limits.min - slack_rad && *v <= j.limits.max + slack_rad)
    }

    /// Whether the chain is S-R-S: three joints whose axes meet at a shoulder point, one elbow joint and three
    /// joints whose axes meet at a wrist point, consecutive axes perpendicular in shoulder and wrist.
    pub fn is_srs(&self) -> bool {
        srs::SrsGeometry::detect(self).is_some()
    }

    pub(crate) fn tf_joint(&self, i: usize) -> Tf {
        Tf::from_pose(&self.joints[i].placement)
    }

    /// The tool pose in the world frame for joint values `q` (rad). Missing values count as 0; extra are ignored.
    pub fn fk(&self, q: &[f64]) -> Pose {
        self.fk_tf(q).to_pose()
    }

    pub(crate) fn fk_tf(&self, q: &[f64]) -> Tf {
        let mut t = Tf::from_pose(&self.base);
        for (i, j) in self.joints.iter().enumerate() {
            let qi = q.get(i).copied().unwrap_or(0.0);
            t = t.mul(&Tf::from_pose(&j.placement)).mul_rz(qi + j.offset);
        }
        t.mul(&Tf::from_pose(&self.end)).mul(&Tf::from_pose(&self.tool))
    }

    /// Every frame for joint values `q` (rad), in the world frame: the base, the frame of each joint
    /// (after its rotation, so its z axis is the joint axis), the flange and the tool: `dof() + 3` poses.
    pub fn frames(&self, q: &[f64]) -> Vec<Pose> {
        let mut out = Vec::with_capacity(self.dof() + 3);
        let mut t = Tf::from_pose(&self.base);
        out.push(t.to_pose());
        for (i, j) in self.joints.iter().enumerate() {
            let qi = q.get(i).copied().unwrap_or(0.0);
            t = t.mul(&Tf::from_pose(&j.placement)).mul_rz(qi + j.offset);
            out.push(t.to_pose());
        }
        t = t.mul(&Tf::from_pose(&self.end));
        out.push(t.to_pose());
        out.push(t.mul(&Tf::from_pose(&self.tool)).to_pose());
        out
    }

    /// The geometric Jacobian at the tool point in the world frame: rows 0-2 the linear velocity (m/s per rad/s),
    /// rows 3-5 the angular velocity (rad/s per rad/s), one column per joint.
    pub fn jacobian(&self, q: &[f64]) -> Matrix6xX<f64> {
        let mut cols = [Vector6::zeros(); MAX_DOF];
        self.jacobian_into(q, &mut cols);
        Matrix6xX::from_fn(self.dof(), |r, c| cols[c][r])
    }

    /// Yoshikawa's manipulability of the tool at `q` (rad): `√det(J Jᵀ)` of the geometric Jacobian (see
    /// [`Chain::jacobian`]) with its linear rows divided by `length_m` (m, the arm's reach), so that every entry
    /// is per radian and the measure is dimensionless (`√det(Jᵀ J)` for a chain of fewer than 6 joints). It is
    /// 0 at a singular configuration (the Jacobian loses rank: the tool cannot move some way, and IK near it
    /// asks large joint motions for small tool motions), and larger the further away. Allocates nothing for up
    /// to 6 joints' Gram matrix (any chain of 6 or more joints).
    pub fn manipulability(&self, q: &[f64], length_m: f64) -> f64 {
        let n = self.dof();
        let mut cols = [Vector6::zeros(); MAX_DOF];
        self.jacobian_into(q, &mut cols);
        for c in cols.iter_mut().take(n) {
            for r in 0..3 {
                c[r] /= length_m;
            }
        }
        let det = if n >= 6 {
            let mut jjt = nalgebra::Matrix6::<f64>::zeros();
            for c in cols.iter().take(n) {
                jjt += c * c.transpose();
            }
            jjt.determinant()
        } else {
            nalgebra::DMatrix::from_fn(n, n, |a, b| cols[a].dot(&cols[b])).determinant()
        };
        det.max(0.0).sqrt()
    }

    /// The geometric Jacobian (see [`Chain::jacobian`]) written into `cols` (one column per joint), returning
    /// the tool pose as well. Allocates nothing.
    pub(crate) fn jacobian_into(&self, q: &[f64], cols: &mut [Vector6<f64>]) -> Tf {
        let mut axes = [(Vector3::zeros(), Vector3::zeros()); MAX_DOF];
        let mut t = Tf::from_pose(&self.base);
        for (i, j) in self.joints.iter().enumerate() {
            let qi = q.get(i).copied().unwrap_or(0.0);
            t = t.mul(&Tf::from_pose(&j.placement)).mul_rz(qi + j.offset);
            axes[i] = (t.r.column(2).into_owned(), t.p);
        }
        let tip = t.mul(&Tf::from_pose(&self.end)).mul(&Tf::from_pose(&self.tool));
        for (i, (z, p)) in axes.iter().take(self.dof()).enumerate() {
            let v = z.cross(&(tip.p - p));
            cols[i] = Vector6::new(v.x, v.y, v.z, z.x, z.y, z.z);
        }
        tip
    }
}

/// A cache of a chain's fixed transforms in matrix form, for allocation-free FK and Jacobians in the solvers.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct FastChain {
    pub placements: Vec<Tf>,
    pub offsets: Vec<f64>,
    pub base: Tf,
    /// Flange times tool.
    pub end_tool: Tf,
}

impl FastChain {
    pub fn new(chain: &Chain) -> FastChain {
        FastChain {
            placements: chain.joints.iter().map(|j| Tf::from_pose(&j.placement)).collect(),
            offsets: chain.joints.iter().map(|j| j.offset).collect(),
            base: Tf::from_pose(&chain.base),
            end_tool: Tf::from_pose(&chain.end).mul(&Tf::from_pose(&chain.tool)),
        }
    }

    #[inline]
    pub fn fk(&self, q: &[f64]) -> Tf {
        let mut t = self.base;
        for ((p, o), qi) in self.placements.iter().zip(&self.offsets).zip(q) {
            t = t.mul(p).mul_rz(qi + o);
        }
        t.mul(&self.end_tool)
    }

    /// FK and the geometric Jacobian at the tool point (world frame) into `cols`.
    #[inline]
    pub fn jacobian(&self, q: &[f64], cols: &mut [Vector6<f64>]) -> Tf {
        let mut axes = [(Vector3::zeros(), Vector3::zeros()); MAX_DOF];
        let mut t = self.base;
        let n = self.placements.len();
        for i in 0..n {
            t = t.mul(&self.placements[i]).mul_rz(q[i] + self.offsets[i]);
            axes[i] = (t.r.column(2).into_owned(), t.p);
        }
        let tip = t.mul(&self.end_tool);
        for i in 0..n {
            let (z, p) = &axes[i];
            let v = z.cross(&(tip.p - p));
            cols[i] = Vector6::new(v.x, v.y, v.z, z.x, z.y, z.z);
        }
        tip
    }
}
