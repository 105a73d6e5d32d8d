//! The arm part of a robot file (`[arm]` in `robots/<name>.toml`), parsed with serde into a [`Chain`].
//!
//! ```toml
//! [arm]
//! convention = "standard"      # "standard" | "modified" (Craig) | "paper"
//! base = { xyz = [0.0, 0.0, 0.0], rpy = [0.0, 0.0, 0.0] }   # optional, m and rad (URDF roll-pitch-yaw)
//! tool = { xyz = [0.0, 0.0, 0.0], rpy = [0.0, 0.0, 0.0] }   # optional, relative to the flange
//! flange = { a = 0.0, alpha = 0.0, d = 0.107 }              # optional fixed DH row after the last joint
//!
//! [[arm.joints]]
//! name = "a1"
//! a = 0.0          # m
//! alpha = -1.5707963267948966   # rad
//! d = 0.36         # m
//! offset = 0.0     # rad, θ = q + offset
//! min = -2.9670597283903604     # rad
//! max = 2.9670597283903604      # rad
//! max_vel = 1.4835298641951802  # rad/s
//! max_acc = 10.0                # rad/s²
//! max_jerk = 100.0              # rad/s³
//! ```
//!
//! `convention = "paper"` takes `upper_arm_m`, `forearm_m`, `hand_m` instead of DH values in the joints.

use nalgebra::{Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::{Chain, ChainError, DhConvention, DhRow, paper::PaperArm};
use crate::{geometry::Pose, limits::JointLimits};

/// A pose in a robot file: a position (m) and URDF roll-pitch-yaw angles (rad, `Rz(yaw)·Ry(pitch)·Rx(roll)`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PoseSpec {
    /// Position, m.
    #[serde(default)]
    pub xyz: [f64; 3],
    /// Roll, pitch, yaw, rad.
    #[serde(default)]
    pub rpy: [f64; 3],
}

impl PoseSpec {
    /// The pose this spec describes.
    pub fn to_pose(&self) -> Pose {
        Pose::from_parts(
            Translation3::from(Vector3::from(self.xyz)),
            UnitQuaternion::from_euler_angles(self.rpy[0], self.rpy[1], self.rpy[2]),
        )
    }
}

/// One joint of a robot file: its DH values (ignored for the paper's arm) and its limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointSpec {
    /// Joint name.
    pub name: String,
    /// DH link length, m.
    #[serde(default)]
    pub a: f64,
    /// DH link twist, rad.
    #[serde(default)]
    pub alpha: f64,
    /// DH link offset, m.
    #[serde(default)]
    pub d: f64,
    /// Joint offset, rad.
    #[serde(default)]
    pub offset: f64,
    /// Lower position limit, rad.
    pub min: f64,
    /// Upper position limit, rad.
    pub max: f64,
    /// Velocity limit, rad/s.
    pub max_vel: f64,
    /// Acceleration limit, rad/s².
    pub max_acc: f64,
    /// Jerk limit, rad/s³.
    pub max_jerk: f64,
}

impl JointSpec {
    fn limits(&self) -> JointLimits {
        JointLimits {
            min: self.min,
            max: self.max,
            max_vel: self.max_vel,
            max_acc: self.max_acc,
            max_jerk: self.max_jerk,
        }
    }

    fn row(&self) -> DhRow {
        DhRow { a: self.a, alpha: self.alpha, d: self.d, offset: self.offset }
    }
}

/// The `[arm]` table of a robot file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "convention", rename_all = "lowercase")]
pub enum ArmSpec {
    /// A standard DH table.
    Standard {
        joints: Vec<JointSpec>,
        #[serde(default)]
        flange: Option<DhRow>,
        #[serde(default)]
        base: PoseSpec,
        #[serde(default)]
        tool: PoseSpec,
    },
    /// A modified (Craig) DH table.
    Modified {
        joints: Vec<JointSpec>,
        #[serde(default)]
        flange: Option<DhRow>,
        #[serde(default)]
        base: PoseSpec,
        #[serde(default)]
        tool: PoseSpec,
    },
    /// The paper's arm (formulas 4-6, corrected), with its three link lengths.
    Paper {
        #[serde(flatten)]
        lengths: PaperArm,
        joints: Vec<JointSpec>,
        #[serde(default)]
        base: PoseSpec,
        #[serde(default)]
        tool: PoseSpec,
    },
}

impl ArmSpec {
    /// The chain this table describes.
    pub fn to_chain(&self) -> Result<Chain, ChainError> {
        let parts = |joints: &[JointSpec]| {
            let names: Vec<String> = joints.iter().map(|j| j.name.clone()).collect();
            let limits: Vec<JointLimits> = joints.iter().map(JointSpec::limits).collect();
            let rows: Vec<DhRow> = joints.iter().map(JointSpec::row).collect();
            (names, limits, rows)
        };
        match self {
            ArmSpec::Standard { joints, flange, base, tool } | ArmSpec::Modified { joints, flange, base, tool } => {
                let convention = if matches!(self, ArmSpec::Standard { .. }) {
                    DhConvention::Standard
                } else {
                    DhConvention::Modified
                };
                let (names, limits, rows) = parts(joints);
                Chain::from_dh(convention, &rows, *flange, &names, &limits, base.to_pose(), tool.to_pose())
            }
            ArmSpec::Paper { lengths, joints, base, tool } => {
                let (names, limits, _) = parts(joints);
                lengths.chain(&names, &limits, base.to_pose(), tool.to_pose())
            }
        }
    }
}
