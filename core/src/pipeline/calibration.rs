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
//! [`Calibration::fit`] fits them from a recorded reference pose: the operator holds the hand still in a
//! comfortable posture (for example the resting hand in front of the body, or the arm straight ahead) for about a
//! second. The fit maps the operator's shoulder onto the robot's real shoulder, with the scale
//! [`WORKSPACE_MARGIN`] × robot reach / operator arm length, so that the operator's full reach stays 15 % inside
//! the robot's. The averaged reference hand position then maps onto a point inside the robot's workspace, and the
//! fit chooses the robot's **reference configuration** there: the tool at that point, the orientation free, the
//! joints as far from their limits and from singular postures as the position allows
//! ([`reference_configuration`]). `R_hand_tool` maps the operator's reference hand orientation onto that
//! configuration's tool orientation, so the reference hand pose maps exactly onto a pose the arm holds with margin
//! to move (and turn) in every direction. The pipeline starts at (or moves smoothly to) that configuration.

use nalgebra::{DMatrix, DVector, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::frame::{GloveFrame, N_FINGERS, N_PHALANGES, TrackerPose};
use crate::geometry::{Pose, pose_from_parts};
use crate::glove::{BendCalibration, CalibrationPose, GloveError};
use crate::hand::HandModel;
use crate::kinematics::Chain;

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

/// The share of the robot's reach the operator's full reach maps onto: the workspace scale is this times the
/// robot arm's length over the operator arm's length, so that the operator's outstretched arm stays 15 % inside
/// the robot's reach (dimensionless).
pub const WORKSPACE_MARGIN: f64 = 0.85;

/// What the calibration needs to know of the robot, in its base frame.
#[derive(Debug, Clone, Copy)]
pub struct RobotReference<'a> {
    /// The arm, with its joint limits.
    pub arm: &'a Chain,
    /// The shoulder, m.
    pub shoulder: [f64; 3],
    /// The arm's length: the farthest the tool gets from the shoulder, m.
    pub arm_m: f64,
    /// Where the search for the reference configuration starts (the home configuration), rad.
    pub seed_q: &'a [f64],
    /// With a collision guard: its collision model, and the clearance the reference configuration must keep
    /// (the guard's margin and target buffer), m; the search keeps [`REFERENCE_ROOM_M`] more where it can (see
    /// [`reference_configuration_clear_of`]).
    pub clearance: Option<(&'a crate::collision::CollisionModel, f64)>,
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
    /// Workspace scale: robot arm length over operator arm length, times [`WORKSPACE_MARGIN`] for a fitted
    /// calibration (dimensionless, > 0).
    pub scale: f64,
    /// Rotation from the operator's hand frame to the robot's tool frame, unit quaternion `[w, x, y, z]`.
    pub hand_to_tool: [f64; 4],
    /// The robot's reference configuration, rad: the configuration whose tool pose the reference hand pose maps
    /// onto (see [`reference_configuration`]). The pipeline starts there, or moves there smoothly when it is
    /// calibrated while running. `None` for an explicit calibration without one (absent from older serialised
    /// calibrations).
    #[serde(default)]
    pub reference_q: Option<Vec<f64>>,
}

/// Why a calibration cannot be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationError {
    #[error("the reference recording holds no usable tracker pose")]
    NoPose,
    #[error("the reference hand is {0} m from the operator's shoulder: too close to fit an arm length")]
    HandAtShoulder(f64),
    #[error("the reference hand maps {0} m away from the tool's closest reachable position")]
    ReferenceOutOfReach(f64),
    #[error("the reference hand moved by {0} m during the recording (at most 0.05 m allowed)")]
    NotStill(f64),
    #[error("calibration value {0} is not finite or not positive")]
    Invalid(&'static str),
    #[error(
        "the reference configuration is {distance_m} m from collision, closer than the guard's {clearance_m} m \
         (margin and buffer): the arm could never rest there"
    )]
    ReferenceInCollision { distance_m: f64, clearance_m: f64 },
}

impl Calibration {
    /// Fits the calibration from a reference recording of tracker poses (the operator holding still) and the
    /// robot (see the module documentation).
    ///
    /// The operator's shoulder maps onto the robot's shoulder; the scale is [`WORKSPACE_MARGIN`] times the ratio
    /// of the arm lengths; the operator frame's axes map onto the robot base's (forward onto +x, up onto +z: the
    /// robot's eyes look where its arm points at the middle of its first joint's range); the averaged reference
    /// hand pose maps onto the tool pose of the reference configuration ([`reference_configuration`] from
    /// `robot.seed_q`), stored in [`Calibration::reference_q`]. Non-finite or non-unit poses in the recording are
    /// skipped; a hand that moves more than 5 cm during the recording is refused, and so is a reference hand that
    /// maps outside the arm's reach.
    pub fn fit(
        reference: &[TrackerPose],
        operator: &OperatorBody,
        robot: &RobotReference<'_>,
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
        if !(operator.shoulder.iter().chain(&robot.shoulder).all(|v| v.is_finite())) {
            return Err(CalibrationError::Invalid("shoulder"));
        }
        let n = poses.len() as f64;
        // The mean as the first pose plus the mean offset from it: exactly the pose when every pose is the same (a
        // sum of n copies divided by n is not, and the reference configuration's search below is sensitive to the
        // last bits: the FMU held still with 1, 2 or 10 ms steps rested up to 2e-2 rad apart, issue 15).
        let p0 = poses[0].translation.vector;
        let mean_p = p0 + poses.iter().fold(Vector3::zeros(), |acc, p| acc + (p.translation.vector - p0)) / n;
        let spread = poses.iter().map(|p| (p.translation.vector - mean_p).norm()).fold(0.0, f64::max);
        if spread > 0.05 {
            return Err(CalibrationError::NotStill(spread));
        }
        // Mean orientation: the normalised sum of quaternions, each flipped into the first one's hemisphere.
        let q0 = poses[0].rotation.into_inner();
        let sum = poses.iter().fold(Quaternion::new(0.0, 0.0, 0.0, 0.0), |acc, p| {
            let q = p.rotation.into_inner();
            if q.dot(&q0) < 0.0 { acc - q - q0 } else { acc + q - q0 }
        });
        let mean_q = UnitQuaternion::from_quaternion(q0 + sum / n);

        let op_arm = mean_p - Vector3::from(operator.shoulder);
        if op_arm.norm() < 0.05 {
            return Err(CalibrationError::HandAtShoulder(op_arm.norm()));
        }
        let scale = WORKSPACE_MARGIN * robot.arm_m / operator.arm_m;
        let eyes = UnitQuaternion::identity();
        let tool_position = Vector3::from(robot.shoulder) + eyes * (scale * op_arm);
        // With a guard, the search keeps [`REFERENCE_ROOM_M`] beyond its clearance where it can (measured on the
        // emulated scenarios: a reference searched again only when it broke the clearance left the Panda's random
        // hand at the table, 27 mm RMS; with the room 2.1 mm).
        let room = robot.clearance.map(|(model, clearance_m)| (model, clearance_m + REFERENCE_ROOM_M));
        let (q_ref, miss, _) = descend(robot.arm, &tool_position, robot.seed_q, room);
        if miss > REFERENCE_TOLERANCE_M {
            return Err(CalibrationError::ReferenceOutOfReach(miss));
        }
        let tool = robot.arm.fk(&q_ref);
        let hand_to_tool = (eyes * mean_q).inverse() * tool.rotation;
        let cal = Calibration {
            eyes_rotation: wxyz(&eyes),
            operator_shoulder: operator.shoulder,
            robot_shoulder: robot.shoulder,
            scale,
            hand_to_tool: wxyz(&hand_to_tool),
            reference_q: Some(q_ref),
        };
        cal.validate()?;
        Ok(cal)
    }

    /// A nominal calibration, without a recording: as if the operator had held the hand at 80 % of the arm's
    /// length straight ahead of the shoulder, palm down ([`NOMINAL_HAND_ORIENTATION`]).
    pub fn nominal(operator: &OperatorBody, robot: &RobotReference<'_>) -> Result<Calibration, CalibrationError> {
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
        if self.reference_q.as_ref().is_some_and(|q| q.iter().any(|v| !v.is_finite())) {
            return Err(CalibrationError::Invalid("reference_q"));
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

/// How close the reference configuration's tool must come to the mapped reference hand position, m.
pub const REFERENCE_TOLERANCE_M: f64 = 1e-6;

/// Weight of the manipulability term in the reference configuration's cost (see [`reference_configuration`]).
const MANIPULABILITY_WEIGHT: f64 = 0.15;

/// The reference configuration of an arm for a tool position (robot base, m), searched from `seed` (rad; the
/// home configuration, whose posture, elbow and wrist branch, the search keeps): the
/// tool at `position`, its orientation free, and the remaining freedom (four of a 7-joint arm's seven) spent on
/// margin: the configuration minimises
///
/// ```text
/// H(q) = Σ_i ((q_i − mid_i) / half_range_i)²  −  0.15 · ln det(J(q) J(q)ᵀ)
/// ```
///
/// (every joint as near the middle of its range as possible, dimensionless, and away from singular postures,
/// where the 6 × n Jacobian `J` loses rank and a small turn of the tool needs a large joint motion). Gradient
/// descent from `seed`, projected into the position task's null space (damped least squares on the position
/// error), every joint kept inside its limits: the cost's local minimum nearest the seed's posture (a global
/// search finds postures on other branches, which measured worse on the emulated scenarios). Deterministic. Returns the configuration and its tool's distance to `position`
/// (m; more than [`REFERENCE_TOLERANCE_M`] when the position is out of reach).
pub fn reference_configuration(chain: &Chain, position: &Vector3<f64>, seed: &[f64]) -> (Vec<f64>, f64) {
    let (q, miss, _) = descend(chain, position, seed, None);
    (q, miss)
}

/// Weight of the clearance term in the reference configuration's cost (see [`reference_configuration_clear_of`]).
const CLEARANCE_WEIGHT: f64 = 100.0;

/// How much further than the guard's clearance a reference configuration keeps from collision where it can, m:
/// room to move the hand about the reference without the guard engaging.
pub const REFERENCE_ROOM_M: f64 = 0.02;

/// [`reference_configuration`] for an arm with a collision guard: the cost also holds
/// `100 · ((c − d(q)) / c)²` while the collision distance `d(q)` (m, of `model`) is under the clearance `c`
/// (m), so that the elbow and the hand turn away from the robot's body and the table where the tool position
/// leaves room. Returns the configuration and its tool's distance to `position` (m).
pub fn reference_configuration_clear_of(
    chain: &Chain,
    position: &Vector3<f64>,
    seed: &[f64],
    model: &crate::collision::CollisionModel,
    clearance_m: f64,
) -> (Vec<f64>, f64) {
    let (q, miss, _) = descend(chain, position, seed, Some((model, clearance_m)));
    (q, miss)
}

fn descend(
    chain: &Chain,
    position: &Vector3<f64>,
    seed: &[f64],
    clearance: Option<(&crate::collision::CollisionModel, f64)>,
) -> (Vec<f64>, f64, f64) {
    let limits = chain.limits();
    let n = limits.len();
    let mut q: Vec<f64> = (0..n).map(|i| limits[i].clamp(seed.get(i).copied().unwrap_or(f64::NAN))).collect();
    let inside = |i: usize, v: f64| {
        let l = &limits[i];
        let m = 1e-3 * (l.max - l.min);
        v.clamp(l.min + m, l.max - m)
    };
    for (i, v) in q.iter_mut().enumerate() {
        *v = inside(i, *v);
    }
    let cost = |q: &[f64]| -> f64 {
        let margin: f64 = q
            .iter()
            .zip(&limits)
            .map(|(v, l)| {
                let half = 0.5 * (l.max - l.min);
                if half > 0.0 { ((v - l.mid()) / half).powi(2) } else { 0.0 }
            })
            .sum();
        let j = chain.jacobian(q);
        let det = (&j * j.transpose()).determinant();
        let crowded = clearance.map_or(0.0, |(model, c)| {
            let short = (c - model.min_distance(q)).max(0.0) / c;
            CLEARANCE_WEIGHT * short * short
        });
        margin - MANIPULABILITY_WEIGHT * det.max(1e-300).ln() + crowded
    };
    let miss = |q: &[f64]| (position - chain.fk(q).translation.vector).norm();
    let mut gain = 0.1;
    for iter in 0..600 {
        let j = chain.jacobian(&q);
        let jp = DMatrix::from_fn(3, n, |r, c| j[(r, c)]);
        let e = position - chain.fk(&q).translation.vector;
        let e = DVector::from_column_slice(e.as_slice());
        // Damped pseudo-inverse of the position Jacobian and its null-space projector.
        let jjt = &jp * jp.transpose() + DMatrix::identity(3, 3) * 1e-6;
        let Some(inv) = jjt.try_inverse() else { break };
        let pinv = jp.transpose() * inv;
        let null = DMatrix::identity(n, n) - &pinv * &jp;
        let capped = |mut step: DVector<f64>| {
            let largest = step.amax();
            if largest > 0.1 {
                step *= 0.1 / largest;
            }
            step
        };
        let position_step = capped(&pinv * e);
        let moved = |step: &DVector<f64>| -> Vec<f64> { (0..n).map(|i| inside(i, q[i] + step[i])).collect() };
        let mut next = moved(&position_step);
        // The first iterations also descend the cost in the position task's null space; the last ones only polish
        // the position. A null-space step that raises the cost overshot: the gain halves and only the position
        // step is taken; one that lowers it lets the gain grow.
        if iter < 550 {
            let eps = 1e-6;
            let grad = DVector::from_fn(n, |i, _| {
                let mut a = q.clone();
                let mut b = q.clone();
                a[i] += eps;
                b[i] -= eps;
                (cost(&a) - cost(&b)) / (2.0 * eps)
            });
            let candidate = moved(&capped(&position_step - &null * grad * gain));
            if cost(&candidate) <= cost(&next) {
                next = candidate;
                gain = (gain * 1.2).min(1.0);
            } else {
                gain *= 0.5;
            }
        }
        q = next;
    }
    let d = miss(&q);
    let c = cost(&q);
    (q, d, c)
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

/// The version of [`SavedCalibration`]'s format this build writes and reads.
pub const SAVED_CALIBRATION_VERSION: u32 = 1;

/// One operator's calibration as a file keeps it (`teleglove calibrate` writes it as JSON): the workspace mapping
/// (shoulders, scale, orientation, reference configuration), the hand length and, for bend gloves, the
/// polynomials; for one robot, in a versioned format.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedCalibration {
    /// [`SAVED_CALIBRATION_VERSION`] when written.
    pub version: u32,
    /// The operator's name.
    pub operator: String,
    /// The robot's name ([`crate::robot::Robot::name`]) the mapping was fitted for.
    pub robot: String,
    /// The operator's hand length, m.
    pub hand_length_m: f64,
    /// The operator-to-robot mapping.
    pub calibration: Calibration,
    /// The bend glove's polynomials, for bend gloves.
    #[serde(default)]
    pub bend: Option<BendCalibration>,
}

/// Why a saved calibration cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SavedCalibrationError {
    #[error("calibration file format version {got}, this build reads version {expected}: calibrate again")]
    Version { got: u64, expected: u32 },
    #[error("the calibration file has no format version: not a calibration file of teleglove calibrate")]
    NoVersion,
    #[error("not a calibration file: {0}")]
    Parse(String),
    #[error("the calibration file is for robot {file:?}, not {robot:?}: calibrate again for this robot")]
    OtherRobot { file: String, robot: String },
    #[error("the calibration file's reference configuration has {got} joints; robot {robot:?} has {expected}")]
    Joints { robot: String, got: usize, expected: usize },
    #[error("the calibration file's hand length {0} m is not a hand length")]
    HandLength(f64),
    #[error("the calibration file's mapping is invalid: {0}")]
    Invalid(#[from] CalibrationError),
}

impl SavedCalibration {
    /// A file's contents for this operator and robot, at the current version.
    pub fn new(
        operator: &str,
        robot: &crate::robot::Robot,
        hand_length_m: f64,
        calibration: Calibration,
        bend: Option<BendCalibration>,
    ) -> SavedCalibration {
        SavedCalibration {
            version: SAVED_CALIBRATION_VERSION,
            operator: operator.to_owned(),
            robot: robot.name.clone(),
            hand_length_m,
            calibration,
            bend,
        }
    }

    /// A file's contents (JSON, as `teleglove calibrate` writes it) for `robot`: its version first (a file of
    /// another version is refused before its fields are read), then its fields, then [`SavedCalibration::check`].
    /// The one loader of the CLI (`bridge --calibration`, `plan --calibration`) and the FMU (`calibration.file`).
    pub fn from_json(text: &str, robot: &crate::robot::Robot) -> Result<SavedCalibration, SavedCalibrationError> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| SavedCalibrationError::Parse(e.to_string()))?;
        match value.get("version").and_then(serde_json::Value::as_u64) {
            None => return Err(SavedCalibrationError::NoVersion),
            Some(got) if got != u64::from(SAVED_CALIBRATION_VERSION) => {
                return Err(SavedCalibrationError::Version { got, expected: SAVED_CALIBRATION_VERSION });
            }
            Some(_) => {}
        }
        let saved: SavedCalibration =
            serde_json::from_value(value).map_err(|e| SavedCalibrationError::Parse(e.to_string()))?;
        saved.check(robot)?;
        Ok(saved)
    }

    /// Checks that this file can drive `robot`: its version, its robot's name, its reference configuration's
    /// length, its hand length and its mapping's values.
    pub fn check(&self, robot: &crate::robot::Robot) -> Result<(), SavedCalibrationError> {
        if self.version != SAVED_CALIBRATION_VERSION {
            return Err(SavedCalibrationError::Version {
                got: u64::from(self.version),
                expected: SAVED_CALIBRATION_VERSION,
            });
        }
        if self.robot != robot.name {
            return Err(SavedCalibrationError::OtherRobot { file: self.robot.clone(), robot: robot.name.clone() });
        }
        let expected = robot.arm.dof();
        if let Some(q) = &self.calibration.reference_q
            && q.len() != expected
        {
            return Err(SavedCalibrationError::Joints { robot: robot.name.clone(), got: q.len(), expected });
        }
        if !(self.hand_length_m.is_finite() && self.hand_length_m > 0.0) {
            return Err(SavedCalibrationError::HandLength(self.hand_length_m));
        }
        self.calibration.validate()?;
        Ok(())
    }
}

#[cfg(test)]
mod saved_tests {
    use super::*;
    use crate::robot::Robot;

    #[test]
    fn a_saved_calibration_is_checked_against_the_robot() {
        let paper = Robot::preset("paper").unwrap();
        let pipeline = crate::pipeline::Pipeline::new(crate::pipeline::PipelineConfig::new(
            paper.clone(),
            HandModel::human(0.19).unwrap(),
        ))
        .unwrap();
        let good = SavedCalibration::new("alice", &paper, 0.19, pipeline.calibration().clone(), None);
        assert_eq!(good.check(&paper), Ok(()));
        let json = serde_json::to_string(&good).unwrap();
        assert_eq!(serde_json::from_str::<SavedCalibration>(&json).unwrap(), good);
        let mut short = good.clone();
        short.calibration.reference_q = Some(vec![0.0; 6]);
        let mut scaled = good.clone();
        scaled.calibration.scale = -1.0;
        let cases = [
            (SavedCalibration { version: 2, ..good.clone() }, SavedCalibrationError::Version { got: 2, expected: 1 }),
            (
                SavedCalibration { robot: "panda".into(), ..good.clone() },
                SavedCalibrationError::OtherRobot { file: "panda".into(), robot: "paper".into() },
            ),
            (short, SavedCalibrationError::Joints { robot: "paper".into(), got: 6, expected: 7 }),
            (SavedCalibration { hand_length_m: 0.0, ..good.clone() }, SavedCalibrationError::HandLength(0.0)),
            (scaled, SavedCalibrationError::Invalid(CalibrationError::Invalid("scale"))),
        ];
        for (file, expected) in cases {
            assert_eq!(file.check(&paper), Err(expected));
        }
        // The same file for another robot of another name.
        let panda = Robot::preset("panda").unwrap();
        assert!(matches!(good.check(&panda), Err(SavedCalibrationError::OtherRobot { .. })));
    }

    #[test]
    fn the_json_loader_checks_the_version_first_then_the_fields_then_the_robot() {
        let paper = Robot::preset("paper").unwrap();
        let pipeline = crate::pipeline::Pipeline::new(crate::pipeline::PipelineConfig::new(
            paper.clone(),
            HandModel::human(0.19).unwrap(),
        ))
        .unwrap();
        let good = SavedCalibration::new("alice", &paper, 0.19, pipeline.calibration().clone(), None);
        let json = serde_json::to_string(&good).unwrap();
        assert_eq!(SavedCalibration::from_json(&json, &paper), Ok(good.clone()));
        // A version 2 file may hold anything else: it is refused for its version, not for its fields.
        let v2 = r#"{"version": 2, "mapping": "something new"}"#;
        assert_eq!(
            SavedCalibration::from_json(v2, &paper),
            Err(SavedCalibrationError::Version { got: 2, expected: SAVED_CALIBRATION_VERSION })
        );
        type Expect = fn(&SavedCalibrationError) -> bool;
        let cases: [(&str, Expect); 3] = [
            (r#"{"operator": "alice"}"#, |e| *e == SavedCalibrationError::NoVersion),
            ("not json", |e| matches!(e, SavedCalibrationError::Parse(_))),
            (r#"{"version": 1, "operator": "alice"}"#, |e| matches!(e, SavedCalibrationError::Parse(_))),
        ];
        for (text, expected) in cases {
            let e = SavedCalibration::from_json(text, &paper).unwrap_err();
            assert!(expected(&e), "{text}: {e}");
        }
        let panda = Robot::preset("panda").unwrap();
        assert!(matches!(SavedCalibration::from_json(&json, &panda), Err(SavedCalibrationError::OtherRobot { .. })));
    }
}
