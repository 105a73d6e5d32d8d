//! Calibration between the operator and the robot: where the operator's hand pose goes in the robot's base frame.
//!
//! The tracker reports the hand in the operator frame (the operator's centre of vision; see [`crate::frame`]).
//! The robot sees the scene from its own "eyes" and reaches from its own shoulder, with its own arm length. The
//! map from a tracker pose to a target pose of the robot's tool, in the robot base frame, is
//!
//! ```text
//! p_base = robot_shoulder + R_eyes · scale · (p_operator − operator_shoulder)
//! R_base = R_eyes · R_operator · R_hand_tool
//! ```
//!
//! - `R_eyes`: the rotation from the operator frame to the robot base (the robot's eyes look where the operator
//!   looks);
//! - `operator_shoulder` (operator frame, m) and `robot_shoulder` (robot base, m): the shoulder offset, so that
//!   motions about the operator's shoulder become motions about the robot's shoulder;
//! - `scale`: the workspace scale, robot arm length over operator arm length;
//! - `R_hand_tool`: the fixed rotation from the operator's hand frame to the robot's tool frame.
//!
//! [`Calibration::fit`] fits them from a recorded reference pose: the operator holds the hand still in a known
//! posture (for example the arm straight ahead) for about a second, and the robot's tool is at its reference pose
//! (its home configuration). The averaged reference hand pose then maps exactly onto the robot's reference pose.

use nalgebra::{Quaternion, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::frame::{GloveFrame, N_FINGERS, N_PHALANGES, TrackerPose};
use crate::geometry::{Pose, pose_from_parts};
use crate::glove::{BendCalibration, CalibrationPose, GloveError};
use crate::hand::HandModel;

/// The nominal operator shoulder relative to the centre of vision, operator frame, m: 0.2 m below and 0.18 m to
/// the left of the eyes (the paper's operator wears the glove on the left hand, as the emulator's does).
pub const NOMINAL_OPERATOR_SHOULDER: [f64; 3] = [0.0, 0.18, -0.2];

/// The nominal distance from the operator's shoulder to the palm centre with the arm outstretched, m.
pub const NOMINAL_OPERATOR_ARM_M: f64 = 0.6;

/// The nominal reference hand orientation in the operator frame, `[w, x, y, z]`: palm down, fingers forward
/// (the hand frame's +y along the operator's +x, its palmar +x along the operator's −z).
pub const NOMINAL_HAND_ORIENTATION: [f64; 4] = [0.5, 0.5, 0.5, -0.5];

/// What the calibration needs to know of the operator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OperatorBody {
    /// The shoulder of the gloved arm in the operator frame, m.
    pub shoulder: [f64; 3],
    /// The arm's length, shoulder to palm centre outstretched, m.
    pub arm_m: f64,
}

impl Default for OperatorBody {
    /// [`NOMINAL_OPERATOR_SHOULDER`] and [`NOMINAL_OPERATOR_ARM_M`].
    fn default() -> OperatorBody {
        OperatorBody { shoulder: NOMINAL_OPERATOR_SHOULDER, arm_m: NOMINAL_OPERATOR_ARM_M }
    }
}

/// What the calibration needs to know of the robot, in its base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotReference {
    /// The tool's pose at the reference (home) configuration.
    pub tool: Pose,
    /// The shoulder, m.
    pub shoulder: [f64; 3],
    /// The arm's length: the farthest the tool gets from the shoulder, m.
    pub arm_m: f64,
}

/// The operator-to-robot calibration (see the module documentation for the formula).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Rotation from the operator frame to the robot base frame, unit quaternion `[w, x, y, z]`.
    pub eyes_rotation: [f64; 4],
    /// The operator's shoulder in the operator frame, m.
    pub operator_shoulder: [f64; 3],
    /// The robot's shoulder in the robot base frame, m.
    pub robot_shoulder: [f64; 3],
    /// Workspace scale: robot arm length over operator arm length (dimensionless, > 0).
    pub scale: f64,
    /// Rotation from the operator's hand frame to the robot's tool frame, unit quaternion `[w, x, y, z]`.
    pub hand_to_tool: [f64; 4],
}

/// Why a calibration cannot be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationError {
    #[error("the reference recording holds no usable tracker pose")]
    NoPose,
    #[error("the reference hand is {0} m from the operator's shoulder: too close to fit an arm length")]
    HandAtShoulder(f64),
    #[error("the robot's reference tool position is {0} m from its shoulder: too close to fit an arm length")]
    ToolAtShoulder(f64),
    #[error("the reference hand moved by {0} m during the recording (at most 0.05 m allowed)")]
    NotStill(f64),
    #[error("calibration value {0} is not finite or not positive")]
    Invalid(&'static str),
}

impl Calibration {
    /// Fits the calibration from a reference recording of tracker poses (the operator holding still) and the
    /// robot's reference (its tool at home).
    ///
    /// The scale is the ratio of the arm lengths; the rotation from the operator frame to the robot base is the
    /// yaw (about the vertical z axis of both frames, so that up stays up) that turns the operator's shoulder-to-
    /// hand direction onto the robot's shoulder-to-tool direction; the robot-side shoulder offset is set so that
    /// the averaged reference hand pose maps exactly onto the robot's reference tool pose, position and
    /// orientation. Non-finite or non-unit poses in the recording are skipped; a hand that moves more than 5 cm
    /// during the recording is refused.
    pub fn fit(
        reference: &[TrackerPose],
        operator: &OperatorBody,
        robot: &RobotReference,
    ) -> Result<Calibration, CalibrationError> {
        let poses: Vec<Pose> = reference.iter().filter_map(|p| pose_from_parts(p.position, p.orientation)).collect();
        if poses.is_empty() {
            return Err(CalibrationError::NoPose);
        }
        if !(operator.arm_m.is_finite() && operator.arm_m > 0.0) {
            return Err(CalibrationError::Invalid("operator arm length"));
        }
        if !(robot.arm_m.is_finite() && robot.arm_m > 0.0) {
            return Err(CalibrationError::Invalid("robot arm length"));
        }
        let n = poses.len() as f64;
        let mean_p = poses.iter().fold(Vector3::zeros(), |acc, p| acc + p.translation.vector) / n;
        let spread = poses.iter().map(|p| (p.translation.vector - mean_p).norm()).fold(0.0, f64::max);
        if spread > 0.05 {
            return Err(CalibrationError::NotStill(spread));
        }
        // Mean orientation: the normalised sum of quaternions, each flipped into the first one's hemisphere.
        let q0 = poses[0].rotation.into_inner();
        let sum = poses.iter().fold(Quaternion::new(0.0, 0.0, 0.0, 0.0), |acc, p| {
            let q = p.rotation.into_inner();
            if q.dot(&q0) < 0.0 { acc - q } else { acc + q }
        });
        let mean_q = UnitQuaternion::from_quaternion(sum);

        let op_arm = mean_p - Vector3::from(operator.shoulder);
        if op_arm.norm() < 0.05 {
            return Err(CalibrationError::HandAtShoulder(op_arm.norm()));
        }
        let rb_arm = robot.tool.translation.vector - Vector3::from(robot.shoulder);
        if rb_arm.norm() < 0.05 {
            return Err(CalibrationError::ToolAtShoulder(rb_arm.norm()));
        }
        let scale = robot.arm_m / operator.arm_m;
        let yaw = rb_arm.y.atan2(rb_arm.x) - op_arm.y.atan2(op_arm.x);
        let eyes = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
        let robot_shoulder_fit = robot.tool.translation.vector - eyes * (scale * op_arm);
        let hand_to_tool = (eyes * mean_q).inverse() * robot.tool.rotation;
        let cal = Calibration {
            eyes_rotation: wxyz(&eyes),
            operator_shoulder: operator.shoulder,
            robot_shoulder: robot_shoulder_fit.into(),
            scale,
            hand_to_tool: wxyz(&hand_to_tool),
        };
        cal.validate()?;
        Ok(cal)
    }

    /// A nominal calibration, without a recording: as if the operator had held the hand at 80 % of the arm's
    /// length straight ahead of the shoulder, palm down ([`NOMINAL_HAND_ORIENTATION`]), while the robot was at
    /// its reference pose.
    pub fn nominal(operator: &OperatorBody, robot: &RobotReference) -> Result<Calibration, CalibrationError> {
        let s = operator.shoulder;
        let hand = TrackerPose {
            seq: 0,
            t: 0.0,
            position: [s[0] + 0.8 * operator.arm_m, s[1], s[2]],
            orientation: NOMINAL_HAND_ORIENTATION,
        };
        Calibration::fit(&[hand], operator, robot)
    }

    /// Checks that every value is finite, the scale positive and the rotations unit quaternions.
    pub fn validate(&self) -> Result<(), CalibrationError> {
        let unit =
            |q: &[f64; 4]| q.iter().all(|v| v.is_finite()) && (q.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-6;
        if !unit(&self.eyes_rotation) {
            return Err(CalibrationError::Invalid("eyes_rotation"));
        }
        if !unit(&self.hand_to_tool) {
            return Err(CalibrationError::Invalid("hand_to_tool"));
        }
        if !self.operator_shoulder.iter().all(|v| v.is_finite()) {
            return Err(CalibrationError::Invalid("operator_shoulder"));
        }
        if !self.robot_shoulder.iter().all(|v| v.is_finite()) {
            return Err(CalibrationError::Invalid("robot_shoulder"));
        }
        if !(self.scale.is_finite() && self.scale > 0.0) {
            return Err(CalibrationError::Invalid("scale"));
        }
        Ok(())
    }

    /// The robot tool's target pose in the robot base frame for a hand pose in the operator frame.
    pub fn map(&self, hand_in_operator: &Pose) -> Pose {
        let eyes = quat(self.eyes_rotation);
        let p = Vector3::from(self.robot_shoulder)
            + eyes * (self.scale * (hand_in_operator.translation.vector - Vector3::from(self.operator_shoulder)));
        let r = eyes * hand_in_operator.rotation * quat(self.hand_to_tool);
        Pose::from_parts(Translation3::from(p), r)
    }
}

/// The degree of the bend polynomials [`fit_bend_calibration`] fits: a cubic follows the flex sensors' bend curve
/// (see BENCHMARKS.md, "Sensor fusion").
pub const BEND_DEGREE: usize = 3;

/// Fits the bend glove's calibration ([`BendCalibration`], the sensor code's polynomials, one source of truth)
/// from a calibration recording: bend frames, each with the operator's joint angles at that instant (`[MCP, PIP,
/// DIP]`, thumb `[CMC, MCP, IP]`, rad; a goniometer's, or the emulator's ground truth in `calibration-truth.csv`).
///
/// Every frame is one pose of [`BendCalibration::fit`], so a recording that closes the hand slowly and opens it
/// again (the emulator's `calibration` scenario: flat, closing, fist, opening, flat) covers the sensor's whole
/// range and averages its hysteresis. Polynomials of degree [`BEND_DEGREE`]. A frame that is not a bend frame,
/// or a reading outside 0..=1023, is an error; so is a recording that does not span enough distinct readings.
pub fn fit_bend_calibration(
    hand: &HandModel,
    recording: &[(GloveFrame, [[f64; N_PHALANGES]; N_FINGERS])],
) -> Result<BendCalibration, GloveError> {
    let poses = recording
        .iter()
        .map(|(frame, joints)| CalibrationPose::from_frames(std::slice::from_ref(frame), *joints))
        .collect::<Result<Vec<_>, _>>()?;
    BendCalibration::fit(hand, &poses, BEND_DEGREE)
}

fn quat(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
}

fn wxyz(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}
