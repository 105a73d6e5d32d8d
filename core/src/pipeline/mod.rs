//! The copy-control pipeline: glove frames and tracker poses in, a safe joint trajectory out.
//!
//! [`Pipeline`] is the one type the CLI, the FMU and the Zenoh node drive. Per input:
//! - a tracker pose ([`Pipeline::push_pose`]) is mapped into the robot base by the [`Calibration`], solved by the
//!   arm's inverse kinematics seeded with the previous solution (continuity), and becomes the arm's joint target;
//! - a glove frame ([`Pipeline::push_glove`]) becomes the fingertip polar angles φ of the operator's fingers, then
//!   the robot fingers' equal joint angles (the paper's method, [`FingerMode::Paper`]) or the measured joint angles
//!   themselves ([`FingerMode::PerJoint`]), and these become the finger joints' targets.
//!
//! Per control period ([`Pipeline::step`]) the two [`TrajectoryGenerator`]s (the arm's 7 joints, time-synchronised;
//! the fingers' 5 equal angles, or 15 joints in per-joint mode, each on its own) advance one period and the pipeline
//! returns a [`TrajectoryRow`]: time, position, velocity and acceleration of every arm and finger joint, and a
//! [`RowStatus`].
//!
//! # Faults
//! - A bad frame (non-finite, out of range, out of order, or one the glove code cannot use) is rejected with a
//!   [`Rejected`] error, counted in [`PipelineStats`] and reported in the next row's status; the trajectory goes on
//!   towards the last good target.
//! - A stale input (no glove frame, or no tracker pose, for [`PipelineConfig::stale_timeout_s`] of control time
//!   after the stream started) brings every joint to a smooth, jerk-limited stop inside its limits; rows say
//!   `stale` until a good frame arrives, after which the motion resumes from the current state without a jump.
//! - An unreachable hand pose gives the IK's closest reachable configuration and the row status `unreachable`;
//!   targets outside the joint limits are clamped (`limited`). The trajectory generator never jumps: every change
//!   of target is a jerk-limited replan from the current state.
//!
//! # Time
//! Row `k` (counted from 1) is at `start_time_s + k · control_period_s`. Inputs are applied when they are pushed;
//! their own time stamps are only checked for order, so the output's timing is independent of the glove's rate and
//! jitter. Staleness is measured in control time, from the step at which the last good input was pushed.

pub mod bimanual;
pub mod calibration;
pub mod engage;
pub mod guard;
pub mod invariants;
pub mod trajectory;

#[cfg(test)]
mod guard_tests;
#[cfg(test)]
mod singularity_tests;
#[cfg(test)]
mod tests;

use serde::{Deserialize, Serialize};

use crate::collision::CollisionModel;
use crate::finger::{self, FingerError, Retargeter};
use crate::frame::{ADC_MAX, FINGER_NAMES, GloveData, GloveFrame, N_FINGERS, N_PHALANGES, TrackerPose};
use crate::geometry::{Pose, pose_from_parts};
use crate::glove::{BendCalibration, GloveConfig, GloveError, GloveProcessor};
use crate::hand::HandModel;
use crate::ik::{IkStatus, Seed, Solver, SolverConfig};
use crate::limits::JointLimits;
use crate::robot::Robot;

pub use bimanual::{Bimanual, BimanualError};
pub use calibration::{
    Calibration, CalibrationError, OperatorBody, RobotReference, SAVED_CALIBRATION_VERSION, SavedCalibration,
    SavedCalibrationError, WORKSPACE_MARGIN, fit_bend_calibration, reference_configuration,
};
pub use guard::{GuardError, OtherArm, SafetyConfig, Workspace};
pub use trajectory::{JointState, Synchronisation, TrajectoryGenerator, TrajectoryStats};

/// Names of the three flexion joints of each long finger, proximal first.
pub const FINGER_JOINTS: [&str; N_PHALANGES] = ["mcp", "pip", "dip"];
/// Names of the thumb's three flexion joints, proximal first.
pub const THUMB_JOINTS: [&str; N_PHALANGES] = ["cmc", "mcp", "ip"];

/// How the robot fingers' joint targets are found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum FingerMode {
    /// The paper's method: keep each fingertip's polar angle φ and bend the robot finger's three joints by one
    /// equal angle (formulas 1-3). The five equal angles are planned as 5 trajectories and expanded to 15 joints.
    #[default]
    Paper,
    /// Copy the measured joint angles: those of `GloveData::Joints` frames, those the inertial glove's segment
    /// orientations give, those of the bend glove's calibrated joint polynomials; fingertip frames fall back to
    /// the paper's equal angles. 15 finger trajectories.
    PerJoint,
}

/// Everything a [`Pipeline`] needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PipelineConfig {
    /// The robot: arm chain with limits, hand model and finger limits.
    pub robot: Robot,
    /// The operator's hand model (for φ from fingertips or joint angles).
    pub operator_hand: HandModel,
    /// The control period, s (e.g. 0.001 for 1 kHz).
    pub control_period_s: f64,
    /// Time of row 0 (the initial state), s; row `k` is at `start_time_s + k · control_period_s`.
    pub start_time_s: f64,
    /// A stream (glove or tracker) that has started and then sends nothing good for this long stops the robot, s.
    pub stale_timeout_s: f64,
    /// How finger targets are found.
    pub finger_mode: FingerMode,
    /// The operator's shoulder and arm length, for the calibration.
    pub operator: OperatorBody,
    /// The operator-to-robot calibration; `None` uses [`Calibration::nominal`] (searched from the home
    /// configuration).
    pub calibration: Option<Calibration>,
    /// The arm's home configuration, rad: where the search for the calibration's reference configuration starts,
    /// and the initial state when it is given; `None` uses [`default_home`] for the search and starts the arm at
    /// the calibration's [`Calibration::reference_q`] (or at [`default_home`] when it has none).
    pub home_q: Option<Vec<f64>>,
    /// The expected period of the tracker poses, s (e.g. 0.01 for 100 Hz): how long the arm coasts at the
    /// operator's speed after the last pose, and the default of the tracking horizon.
    pub input_period_s: f64,
    /// How far ahead the arm plans to meet each new pose's target, s (it aims at the filtered position plus the
    /// filtered velocity times this, moving at that velocity); `None`: [`DEFAULT_HORIZON_POSES`] input periods.
    /// A horizon of a few poses lets a joint with low jerk limits (the iiwa's 100 rad/s³) take up the
    /// tracker's residual velocity jitter without planning past every pose: measured on the emulated scenarios,
    /// the iiwa's lag fell from 15-28 ms (one period) to 11-14 ms (three). Absent from older serialised
    /// configurations (then `None`).
    #[serde(default)]
    pub tracking_horizon_s: Option<f64>,
    /// The arm's joint filter: removes the tracker's jitter from the IK solutions without lagging a steadily
    /// moving hand (see [`JointFilter`]). Absent from older serialised configurations (then the default).
    #[serde(default)]
    pub joint_filter: JointFilter,
    /// The bend glove's calibration (per finger, polynomials of the ADC reading giving φ and the joint angles; see
    /// [`crate::glove::BendCalibration`] and [`fit_bend_calibration`]). Needed for bend frames: without it they
    /// are rejected as not calibrated. Absent from older serialised configurations (then `None`).
    #[serde(default)]
    pub bend: Option<BendCalibration>,
    /// The collision guard (see [`guard`]): the scene and the safety margin; `None`: no guard. Absent from older
    /// serialised configurations (then `None`).
    #[serde(default)]
    pub safety: Option<SafetyConfig>,
}

impl PipelineConfig {
    /// The defaults: 1 kHz control, 100 Hz inputs, 0.1 s stale timeout, the paper's finger method, nominal
    /// calibration at the default home configuration, start time 0, and the collision guard of the robot's preset
    /// ([`guard_of_preset`]: its scene and the 20 mm margin; none for a robot without a collision model). Opt out
    /// with `safety: None`.
    pub fn new(robot: Robot, operator_hand: HandModel) -> PipelineConfig {
        let safety = guard_of_preset(&robot);
        PipelineConfig {
            robot,
            operator_hand,
            control_period_s: 1e-3,
            start_time_s: 0.0,
            stale_timeout_s: 0.1,
            finger_mode: FingerMode::Paper,
            operator: OperatorBody::default(),
            calibration: None,
            home_q: None,
            input_period_s: 0.01,
            joint_filter: JointFilter::default(),
            tracking_horizon_s: None,
            bend: None,
            safety,
        }
    }

    /// The defaults of [`PipelineConfig::new`] with an operator-to-robot calibration (`None`: the nominal one) and
    /// a bend-glove calibration (`None`: bend frames are rejected). The one place the CLI, the FMU and its
    /// reference build a configuration from; set the periods and the rest on the result.
    pub fn calibrated(
        robot: Robot,
        operator_hand: HandModel,
        calibration: Option<Calibration>,
        bend: Option<BendCalibration>,
    ) -> PipelineConfig {
        PipelineConfig { calibration, bend, ..PipelineConfig::new(robot, operator_hand) }
    }

    /// The arm's home configuration this configuration gives (where the calibration's search for its reference
    /// configuration starts): [`PipelineConfig::home_q`] or [`default_home`], clamped into the joint limits as the
    /// trajectory generator clamps its initial state (rad).
    pub fn home(&self) -> Vec<f64> {
        let limits = self.robot.arm.limits();
        let q = self.home_q.clone().unwrap_or_else(|| default_home(&limits));
        q.iter().zip(&limits).map(|(q, l)| trajectory::clamp_inside(l, *q)).collect()
    }

    /// Fits the operator-to-robot calibration from a reference recording (the operator holding still, about a
    /// second; see [`Calibration::fit`], searched from [`PipelineConfig::home`]), stores it in
    /// [`PipelineConfig::calibration`] and returns it. A pipeline built from this configuration without a
    /// [`PipelineConfig::home_q`] starts at the calibration's reference configuration.
    pub fn fit_calibration(&mut self, reference: &[TrackerPose]) -> Result<&Calibration, CalibrationError> {
        let home = self.home();
        let clearance = reference_clearance(self);
        let robot = RobotReference {
            clearance: clearance.as_ref().map(|(m, c)| (m, *c)),
            ..robot_reference(&self.robot, &home)
        };
        Ok(self.calibration.insert(Calibration::fit(reference, &self.operator, &robot)?))
    }

    /// The settings of the glove processing (inertial and bend frames) for this configuration.
    pub fn glove_config(&self) -> GloveConfig {
        let mut glove = GloveConfig::new(self.operator_hand, 1.0 / self.input_period_s);
        glove.bend = self.bend.clone();
        glove
    }
}

/// The arm's joint filter: an alpha-beta filter (the steady-state Kalman filter of a constant-velocity model) on
/// each joint of the IK solutions, run once per tracker pose. With `h` the time since the previous pose (s), `z`
/// the new IK solution (rad), and the filter's position `x` (rad) and velocity `v` (rad/s):
///
/// ```text
/// predicted = x + v·h;   r = z − predicted;   x = predicted + α·r;   v = v + (β / h)·r
/// ```
///
/// `x` and `v` become the arm's tracking target (it meets `x + v·horizon` at the horizon, moving at `v`). Unlike
/// an exponential average of the velocity (session 1's filter, about 40 ms behind a steadily moving hand), it
/// follows a constant-velocity motion with no steady-state lag; a constant acceleration `a` leaves a position
/// offset of `a·h²·(1 − α)/β` (0.3 mrad at 100 Hz for 1 rad/s² with the defaults). The first pose (and the first
/// after a calibration or a stale stop) starts it at `x = z`, `v = 0`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JointFilter {
    /// Position gain α, dimensionless in (0, 1]: the share of a pose's surprise taken into the position (1 takes
    /// the IK solution as it is; smaller values smooth the tracker's jitter more and follow manoeuvres less).
    pub alpha: f64,
    /// Velocity gain β, dimensionless in [0, 2): the share of the surprise per pose period taken into the velocity.
    pub beta: f64,
}

impl JointFilter {
    /// The Benedict-Bordner filter for a position gain `alpha`: `β = α² / (2 − α)`, the least transient error for
    /// its noise reduction.
    pub fn benedict_bordner(alpha: f64) -> JointFilter {
        JointFilter { alpha, beta: alpha * alpha / (2.0 - alpha) }
    }
}

impl Default for JointFilter {
    /// [`JointFilter::benedict_bordner`] with α = 0.5 (β = 1/6): the tracker's jitter in the joint positions
    /// falls to 0.64 of its RMS, in the velocity to 20 σ/s per rad of position jitter σ at 100 Hz (the raw
    /// difference of two poses: 141 σ/s).
    fn default() -> JointFilter {
        JointFilter::benedict_bordner(0.5)
    }
}

/// The default tracking horizon in input periods (see [`PipelineConfig::tracking_horizon_s`]).
pub const DEFAULT_HORIZON_POSES: f64 = 3.0;

/// Why a [`Pipeline`] cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    #[error("control period must be finite and positive, got {0} s")]
    BadPeriod(f64),
    #[error("stale timeout must be finite and positive, got {0} s")]
    BadTimeout(f64),
    #[error("input period must be finite and positive, got {0} s")]
    BadInputPeriod(f64),
    #[error("tracking horizon must be finite and positive, got {0} s")]
    BadHorizon(f64),
    #[error("start time must be finite, got {0} s")]
    BadStartTime(f64),
    #[error("home configuration has {got} values, the arm has {expected} joints")]
    HomeLength { expected: usize, got: usize },
    #[error("trajectory: {0}")]
    Trajectory(#[from] trajectory::TrajectoryError),
    #[error("calibration: {0}")]
    Calibration(#[from] CalibrationError),
    #[error("robot hand: {0}")]
    Hand(#[from] FingerError),
    #[error("glove settings: {0}")]
    Glove(#[from] GloveError),
    #[error("collision guard: {0}")]
    Guard(#[from] GuardError),
}

/// Why an input was rejected. The pipeline goes on with the last good target.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Rejected {
    #[error("{what} is not finite")]
    NotFinite { what: &'static str },
    #[error("{what} = {value} is out of range")]
    OutOfRange { what: &'static str, value: f64 },
    #[error("sequence number {seq} after {last}: duplicate or out of order")]
    OutOfOrder { seq: u64, last: u64 },
    #[error("time stamp {t} s is not after the previous {last} s")]
    TimeNotIncreasing { t: f64, last: f64 },
    #[error("tracker orientation is not a unit quaternion")]
    NotUnitQuaternion,
    #[error("finger {finger}: {message}")]
    Finger { finger: &'static str, message: String },
    #[error("{0} frames cannot be processed yet (the glove processing for them is not available)")]
    Unsupported(&'static str),
    #[error("the latched stop is on: input refused until a reset")]
    Stopped,
}

/// The status of one output row, most important first when several apply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum RowStatus {
    /// No input yet: holding the home configuration.
    Waiting,
    /// Following the operator.
    Tracking,
    /// A target was outside the joint limits and was clamped.
    Limited,
    /// An input was rejected since the previous row; the motion goes on to the last good target.
    Rejected,
    /// The hand pose is out of the arm's reach: following the closest reachable configuration.
    Unreachable,
    /// An input stream is stale: stopping (or stopped) smoothly, waiting for a good frame.
    Stale,
    /// The collision guard holds the arm short of the safety margin: the target was shortened to the closest safe
    /// point, or the arm brakes (see [`guard`]).
    CollisionGuard,
    /// The tool target was outside the guard's workspace and was clamped onto it (see [`SafetyConfig::workspace`]).
    WorkspaceLimited,
}

impl RowStatus {
    /// Every status, in the order of [`RowStatus::code`].
    pub const ALL: [RowStatus; 8] = [
        RowStatus::Waiting,
        RowStatus::Tracking,
        RowStatus::Limited,
        RowStatus::Rejected,
        RowStatus::Unreachable,
        RowStatus::Stale,
        RowStatus::CollisionGuard,
        RowStatus::WorkspaceLimited,
    ];

    /// The status as a small integer (the FMU's `status` output, indices of summaries): 0 waiting, 1 tracking,
    /// 2 limited, 3 rejected, 4 unreachable, 5 stale, 6 collision_guard, 7 workspace_limited.
    pub fn code(self) -> u8 {
        match self {
            RowStatus::Waiting => 0,
            RowStatus::Tracking => 1,
            RowStatus::Limited => 2,
            RowStatus::Rejected => 3,
            RowStatus::Unreachable => 4,
            RowStatus::Stale => 5,
            RowStatus::CollisionGuard => 6,
            RowStatus::WorkspaceLimited => 7,
        }
    }

    /// The status as written in `trajectory.csv`: one lower-case word.
    pub fn as_str(&self) -> &'static str {
        match self {
            RowStatus::Waiting => "waiting",
            RowStatus::Tracking => "tracking",
            RowStatus::Limited => "limited",
            RowStatus::Rejected => "rejected",
            RowStatus::Unreachable => "unreachable",
            RowStatus::Stale => "stale",
            RowStatus::CollisionGuard => "collision_guard",
            RowStatus::WorkspaceLimited => "workspace_limited",
        }
    }
}

impl std::fmt::Display for RowStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One row of the output table: the state of every joint (arm first, then the fingers) at time `t`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryRow {
    /// Time, s.
    pub t: f64,
    /// Positions, rad, in the order of [`Pipeline::joint_names`].
    pub pos: Vec<f64>,
    /// Velocities, rad/s.
    pub vel: Vec<f64>,
    /// Accelerations, rad/s².
    pub acc: Vec<f64>,
    /// What the pipeline was doing.
    pub status: RowStatus,
}

/// Counters since the pipeline was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct PipelineStats {
    /// Rows produced (control periods stepped).
    pub n_rows: u64,
    /// Glove frames accepted.
    pub n_glove_frames: u64,
    /// Glove frames rejected.
    pub n_glove_rejected: u64,
    /// Tracker poses accepted.
    pub n_poses: u64,
    /// Tracker poses rejected.
    pub n_poses_rejected: u64,
    /// Accepted poses whose IK gave only the closest reachable configuration (or failed, keeping the target), or
    /// a step of a reconfiguration.
    pub n_unreachable: u64,
    /// Of those, the poses whose IK was reconfiguring the arm to another branch (the tracked branch had ended; see
    /// `ik::IkStatus::Reconfiguring`).
    #[serde(default)]
    pub n_reconfiguring: u64,
    /// Times an input stream went stale and the robot was stopped.
    pub n_stale_stops: u64,
    /// Rows with status `stale`.
    pub n_stale_rows: u64,
    /// Arm targets the collision guard shortened (absent from older serialised counters: 0).
    #[serde(default)]
    pub n_guarded_targets: u64,
    /// Times the collision guard's row check made the arm brake.
    #[serde(default)]
    pub n_guard_stops: u64,
    /// New arm plans the collision guard refused (neither verified to keep the margin until rest nor inside the
    /// braking bound); the arm went on with its previous plan.
    #[serde(default)]
    pub n_guard_refusals: u64,
    /// Exact collision distance evaluations of the guard.
    #[serde(default)]
    pub n_distance_evaluations: u64,
    /// Tool targets clamped onto the guard's workspace.
    #[serde(default)]
    pub n_workspace_limited: u64,
    /// The arm generator's counters.
    pub arm: TrajectoryStats,
    /// The finger generator's counters.
    pub fingers: TrajectoryStats,
}

/// The last good input of one stream.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct StreamClock {
    seq: u64,
    t: f64,
    /// The control step at which it was pushed.
    step: u64,
}

/// The copy-control pipeline (see the module documentation).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Pipeline {
    config: PipelineConfig,
    calibration: Calibration,
    joint_names: Vec<String>,
    home_q: Vec<f64>,
    finger_limits: Vec<JointLimits>,
    arm: TrajectoryGenerator,
    fingers: TrajectoryGenerator,
    /// The last IK solution, the seed of the next solve, rad.
    ik_q: Vec<f64>,
    /// The joint filter's position, rad (see [`JointFilter`]).
    filter_q: Vec<f64>,
    /// The joint filter's velocity, rad/s.
    ik_vel: Vec<f64>,
    /// The last IK solve's position (m) and orientation (rad) residuals.
    ik_residual: [f64; 2],
    /// Whether the next pose restarts the joint filter (no pose yet, or a new calibration).
    filter_fresh: bool,
    /// Control periods stepped.
    n_steps: u64,
    glove_clock: Option<StreamClock>,
    pose_clock: Option<StreamClock>,
    stale: bool,
    rejected_since_row: bool,
    unreachable: bool,
    limited: bool,
    /// The collision guard holds the arm (a shortened target, or braking): rows say `collision_guard`.
    #[serde(default)]
    guard_active: bool,
    /// The guard's row check is braking the arm (status `collision_guard` until it is at rest).
    #[serde(default)]
    guard_braking: bool,
    /// The arm's current plan was verified to keep the margin on every row until it rests (see [`guard`]): the row
    /// check has nothing to do until the next plan.
    #[serde(default)]
    plan_verified: bool,
    /// The workspace tool targets are kept in (with a guard), m.
    #[serde(default)]
    workspace: Option<Workspace>,
    /// A tool target was clamped onto the workspace since the previous row.
    #[serde(default)]
    workspace_limited: bool,
    /// The other arm's latest joint box of a shared world (rad; see [`Pipeline::set_other_arm_box`]), applied
    /// again when the guard is rebuilt (after a clone or a deserialisation).
    #[serde(default)]
    other_arm_box: Option<(Vec<f64>, Vec<f64>)>,
    /// The other arm's latest envelope (capsules `[a, b, r]`, m; see [`Pipeline::set_other_arm_envelope`]), applied
    /// again when the guard is rebuilt; it replaces the box when it is the later one.
    #[serde(default)]
    other_arm_capsules: Option<Vec<[f64; 7]>>,
    /// The IK settings of an arm in a shared world ([`bimanual::SharedIk`]), applied when the solver is built.
    #[serde(default)]
    shared_ik: Option<bimanual::SharedIk>,
    stats: PipelineStats,
    row: TrajectoryRow,
    #[serde(skip)]
    cache: Cache,
    #[serde(skip)]
    guard: GuardSlot,
}

/// The collision guard's working state, rebuilt from the configuration (not serialised).
#[derive(Debug, Default)]
struct GuardSlot(Option<Box<guard::Guard>>);

impl Clone for GuardSlot {
    fn clone(&self) -> GuardSlot {
        GuardSlot(None)
    }
}

/// The workspace of a configuration with a guard (its own, or the robot's default about the shoulder at `q`, rad).
fn workspace_of(config: &PipelineConfig, q: &[f64]) -> Result<Option<Workspace>, GuardError> {
    let Some(safety) = &config.safety else {
        return Ok(None);
    };
    let w = safety.workspace.unwrap_or_else(|| Workspace::default_for(&config.robot, q));
    if w.is_valid() { Ok(Some(w)) } else { Err(GuardError::BadWorkspace(w)) }
}

/// Builds the guard of a configuration at the arm position `q` (rad), checking that `q` keeps the margin.
fn build_guard(config: &PipelineConfig, q: &[f64]) -> Result<Option<Box<guard::Guard>>, GuardError> {
    let mut g = build_guard_unchecked(config)?;
    if let Some(g) = g.as_deref_mut() {
        g.check_start(q)?;
    }
    Ok(g)
}

/// [`build_guard`] without the check of the start (with another arm, at its configured start).
fn build_guard_unchecked(config: &PipelineConfig) -> Result<Option<Box<guard::Guard>>, GuardError> {
    let Some(safety) = &config.safety else {
        return Ok(None);
    };
    let model = config.robot.collision_model(&safety.scene)?;
    let mut g = guard::Guard::new(model, safety)?;
    if let Some(other) = &safety.other_arm {
        g.add_other_arm(other)?;
    }
    Ok(Some(Box::new(g)))
}

/// Solver objects rebuilt from the configuration (not serialised).
#[derive(Debug, Default)]
struct Cache(Option<Box<CacheInner>>);

impl Clone for Cache {
    fn clone(&self) -> Cache {
        Cache(None)
    }
}

#[derive(Debug)]
struct CacheInner {
    retargeter: Retargeter,
    /// The sensor code's processor for inertial and bend frames (its fusion state is not serialised: a restored
    /// pipeline restarts the orientation fusion).
    glove: Option<GloveProcessor>,
    solver: Solver,
    /// The arm's reach, m ([`robot_arm_length`]): the length unit of [`Pipeline::manipulability`], computed
    /// when first needed.
    reach_m: Option<f64>,
    /// The objective's clearance in a shared world: the guard's model with the other arm (see
    /// [`bimanual::SharedIk`]), updated in place when the other arm moves.
    shared_clearance: Option<std::sync::Arc<CollisionModel>>,
}

/// The default home configuration of an arm: for a 7-joint arm a bent, comfortable posture
/// (0, 0.5, 0, ±1.2, 0, 0.6, 0 rad, the elbow bent the way its limits allow more), otherwise the middle of each
/// joint's range; every value clamped into the limits.
pub fn default_home(limits: &[JointLimits]) -> Vec<f64> {
    if limits.len() != 7 {
        return limits.iter().map(|l| l.mid()).collect();
    }
    let elbow = if limits[3].max >= -limits[3].min { 1.2 } else { -1.2 };
    let nominal: [f64; 7] = [0.0, 0.5, 0.0, elbow, 0.0, 0.6, 0.0];
    limits
        .iter()
        .zip(nominal)
        .map(|(l, q)| q.clamp(l.min + 0.05 * (l.max - l.min), l.max - 0.05 * (l.max - l.min)))
        .collect()
}

impl Pipeline {
    /// A pipeline at rest at the home configuration with the fingers straight (clamped into their limits).
    pub fn new(config: PipelineConfig) -> Result<Pipeline, PipelineError> {
        let dt = config.control_period_s;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(PipelineError::BadPeriod(dt));
        }
        if !(config.stale_timeout_s.is_finite() && config.stale_timeout_s > 0.0) {
            return Err(PipelineError::BadTimeout(config.stale_timeout_s));
        }
        if !config.start_time_s.is_finite() {
            return Err(PipelineError::BadStartTime(config.start_time_s));
        }
        let arm_limits = config.robot.arm.limits();
        if let Some(q) = &config.home_q
            && q.len() != arm_limits.len()
        {
            return Err(PipelineError::HomeLength { expected: arm_limits.len(), got: q.len() });
        }
        if !(config.input_period_s.is_finite() && config.input_period_s > 0.0) {
            return Err(PipelineError::BadInputPeriod(config.input_period_s));
        }
        if let Some(h) = config.tracking_horizon_s
            && !(h.is_finite() && h > 0.0)
        {
            return Err(PipelineError::BadHorizon(h));
        }
        let calibration = match &config.calibration {
            Some(c) => {
                c.validate()?;
                c.clone()
            }
            None => Calibration::nominal(&config.operator, &robot_reference(&config.robot, &config.home()))?,
        };
        // The initial state: the given home, else the calibration's reference configuration, else the default.
        let home = match (&config.home_q, &calibration.reference_q) {
            (Some(q), _) => q.clone(),
            (None, Some(q)) if q.len() == arm_limits.len() => q.clone(),
            _ => default_home(&arm_limits),
        };
        let mut arm = TrajectoryGenerator::new(dt, arm_limits.clone(), Synchronisation::Time, &home)?;
        arm.set_coast_s(1.5 * config.input_period_s);
        let home = arm.state().pos.clone();
        let finger_limit = config.robot.hand.limits;
        let n_finger_dof = match config.finger_mode {
            FingerMode::Paper => N_FINGERS,
            FingerMode::PerJoint => N_FINGERS * N_PHALANGES,
        };
        let finger_limits = vec![finger_limit; n_finger_dof];
        let fingers =
            TrajectoryGenerator::new(dt, finger_limits, Synchronisation::Independent, &vec![0.0; n_finger_dof])?;
        let mut joint_names: Vec<String> = config.robot.arm.joint_names().iter().map(|s| s.to_string()).collect();
        for (finger_idx, finger) in FINGER_NAMES.iter().enumerate() {
            let joints = if finger_idx == 0 { THUMB_JOINTS } else { FINGER_JOINTS };
            for j in joints {
                joint_names.push(format!("{finger}_{j}"));
            }
        }
        // Check the robot hand and the glove settings once, so that the lazily built objects cannot fail later.
        Retargeter::new(&config.robot.hand.model)?;
        GloveProcessor::new(config.glove_config())?;
        let n = joint_names.len();
        let guard = GuardSlot(build_guard(&config, &home)?);
        let workspace = workspace_of(&config, &home)?;
        let mut pipeline = Pipeline {
            calibration,
            joint_names,
            finger_limits: vec![finger_limit; N_FINGERS * N_PHALANGES],
            arm,
            fingers,
            ik_vel: vec![0.0; home.len()],
            filter_q: home.clone(),
            ik_residual: [0.0; 2],
            filter_fresh: true,
            home_q: home.clone(),
            ik_q: home,
            n_steps: 0,
            glove_clock: None,
            pose_clock: None,
            stale: false,
            rejected_since_row: false,
            unreachable: false,
            limited: false,
            guard_active: false,
            guard_braking: false,
            plan_verified: false,
            workspace,
            workspace_limited: false,
            other_arm_box: None,
            other_arm_capsules: None,
            shared_ik: None,
            stats: PipelineStats::default(),
            row: TrajectoryRow {
                t: config.start_time_s,
                pos: vec![0.0; n],
                vel: vec![0.0; n],
                acc: vec![0.0; n],
                status: RowStatus::Waiting,
            },
            guard,
            config,
            cache: Cache(None),
        };
        pipeline.fill_row(RowStatus::Waiting);
        Ok(pipeline)
    }

    /// The configuration.
    pub fn config(&self) -> &PipelineConfig {
        &self.config
    }

    /// The calibration in use.
    pub fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    /// Fits the calibration from a reference recording (the operator holding still for about a second; the
    /// operator's body is [`PipelineConfig::operator`]), see [`Calibration::fit`]: the recorded hand pose maps
    /// onto the tool of a reference configuration searched from the arm's initial configuration. The new
    /// calibration is used from the next tracker pose on and stored in [`PipelineConfig::calibration`] as well
    /// (so that a pipeline rebuilt from [`Pipeline::config`] maps the same way). The arm moves there smoothly:
    /// the reference configuration becomes its target (jerk-limited, inside the limits) until a tracker pose
    /// arrives, and the next pose's IK starts from it. On error nothing changes.
    pub fn calibrate(&mut self, reference: &[TrackerPose]) -> Result<(), CalibrationError> {
        let clearance = reference_clearance(&self.config);
        let robot = RobotReference {
            clearance: clearance.as_ref().map(|(m, c)| (m, *c)),
            ..robot_reference(&self.config.robot, &self.home_q)
        };
        let calibration = Calibration::fit(reference, &self.config.operator, &robot)?;
        self.check_reference(&calibration)?;
        self.apply_calibration(calibration);
        Ok(())
    }

    /// With a guard, an error unless the calibration's reference configuration keeps the guard's margin and
    /// buffer (the arm rests there when the hand is held at the reference).
    fn check_reference(&mut self, calibration: &Calibration) -> Result<(), CalibrationError> {
        let (Some(q), Some(g)) = (calibration.reference_q.as_ref(), self.guard_mut()) else {
            return Ok(());
        };
        let (distance_m, clearance_m) = (g.model.min_distance(q), g.margin_m + g.buffer_m);
        if distance_m >= clearance_m {
            Ok(())
        } else {
            Err(CalibrationError::ReferenceInCollision { distance_m, clearance_m })
        }
    }

    /// Makes `calibration` the one in use (and the configuration's), and moves towards its reference configuration.
    fn apply_calibration(&mut self, calibration: Calibration) {
        if let Some(q) = calibration.reference_q.as_ref().filter(|q| q.len() == self.ik_q.len()) {
            let from = self.arm.state().pos.clone();
            let target: Vec<f64> = match self.guard_mut().map(|g| g.safe_fraction(&from, q)) {
                Some(f) => {
                    self.guard_active = f.blocked;
                    from.iter().zip(q).map(|(a, b)| a + f.s * (b - a)).collect()
                }
                None => q.clone(),
            };
            let (outcome, _) = self.plan_guarded(|arm| arm.set_target(&target));
            self.limited |= outcome.clamped;
            self.ik_q.copy_from_slice(self.arm.target());
            self.ik_vel.iter_mut().for_each(|v| *v = 0.0);
            // The next pose's velocity estimate starts afresh.
            self.filter_fresh = true;
        }
        if let Some(cache) = self.cache.0.as_mut() {
            let objective = crate::ik::RedundancyObjective {
                reference: reference_posture(Some(&calibration), self.ik_q.len()),
                ..cache.solver.objective().clone()
            };
            cache.solver.set_objective(objective);
        }
        self.config.calibration = Some(calibration.clone());
        self.calibration = calibration;
    }

    /// The arm's initial configuration, rad.
    pub fn home_q(&self) -> &[f64] {
        &self.home_q
    }

    /// Replaces the calibration (for example after [`Calibration::fit`] on a reference recording), as
    /// [`Pipeline::calibrate`] does: stored in the configuration too, and the arm moves smoothly to its reference
    /// configuration if it has one.
    pub fn set_calibration(&mut self, calibration: Calibration) -> Result<(), CalibrationError> {
        calibration.validate()?;
        if calibration.reference_q.as_ref().is_some_and(|q| q.len() != self.ik_q.len()) {
            return Err(CalibrationError::Invalid("reference_q length"));
        }
        self.check_reference(&calibration)?;
        self.apply_calibration(calibration);
        Ok(())
    }

    /// The names of every joint of a row: the arm's joints, then `<finger>_<joint>` for the fingers
    /// (`thumb_cmc, thumb_mcp, thumb_ip, index_mcp, index_pip, index_dip, ...`).
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// The number of arm joints (the first entries of a row).
    pub fn n_arm_joints(&self) -> usize {
        self.arm.n_joints()
    }

    /// The planned row `ahead` control periods from now (1: the next [`Pipeline::step`]'s, if no input and no
    /// guard intervenes), written into `pos`, `vel`, `acc` (rad, rad/s, rad/s²; arm then fingers, each of length
    /// [`Pipeline::joint_names`]): what a downstream trajectory controller may be sent as a short horizon.
    ///
    /// Returns whether that row keeps the collision guard's margin: always without a guard, and when the current
    /// plan was verified to the end (see [`guard`]); otherwise the row is checked (by the last exact evaluation's
    /// bound, else exactly). Rows after one that does not keep it must not be sent.
    pub fn preview(&mut self, ahead: u64, pos: &mut [f64], vel: &mut [f64], acc: &mut [f64]) -> bool {
        let n = self.arm.n_joints();
        self.arm.peek_ahead(ahead, &mut pos[..n], &mut vel[..n], &mut acc[..n]);
        self.fingers.peek_ahead(ahead, &mut pos[n..], &mut vel[n..], &mut acc[n..]);
        if self.config.safety.is_none() || self.plan_verified {
            return true;
        }
        self.guard_mut().is_none_or(|g| g.keeps_margin(&pos[..n]))
    }

    /// The limits of every joint of a row, in the order of [`Pipeline::joint_names`].
    pub fn joint_limits(&self) -> Vec<JointLimits> {
        let mut limits = self.arm.limits().to_vec();
        limits.extend_from_slice(&self.finger_limits);
        limits
    }

    /// The control period, s.
    pub fn control_period_s(&self) -> f64 {
        self.config.control_period_s
    }

    /// The current time (that of the last row), s.
    pub fn time_s(&self) -> f64 {
        self.row.t
    }

    /// The last row (row 0, the initial state, before the first step).
    pub fn row(&self) -> &TrajectoryRow {
        &self.row
    }

    /// Counters since the pipeline was made.
    pub fn stats(&self) -> PipelineStats {
        let mut stats = self.stats;
        stats.arm = self.arm.stats();
        stats.fingers = self.fingers.stats();
        stats
    }

    /// The robot tool's target pose in the robot base for a tracker pose, or `None` for a bad pose.
    pub fn target_pose(&self, pose: &TrackerPose) -> Option<Pose> {
        pose_from_parts(pose.position, pose.orientation).map(|p| self.calibration.map(&p))
    }

    /// The last IK solve's residuals: position (m) and orientation (rad) error of the arm target.
    pub fn ik_residual(&self) -> [f64; 2] {
        self.ik_residual
    }

    /// How far ahead the arm plans to meet a pose's target, s (see [`PipelineConfig::tracking_horizon_s`]).
    pub fn tracking_horizon_s(&self) -> f64 {
        self.config.tracking_horizon_s.unwrap_or(DEFAULT_HORIZON_POSES * self.config.input_period_s)
    }

    /// The arm's current joint targets, rad.
    pub fn arm_target(&self) -> &[f64] {
        self.arm.target()
    }

    /// Takes a glove frame: new finger targets. A bad frame is rejected, counted and reported in the next row.
    pub fn push_glove(&mut self, frame: &GloveFrame) -> Result<(), Rejected> {
        self.take_glove(frame, true).map(|_| ())
    }

    /// Takes a glove frame as [`Pipeline::push_glove`] does (checked, fused, counted, keeping the glove alive) but
    /// leaves the fingers where they are going: the clutch's hold (see [`engage`]). Returns the finger targets the
    /// frame gives (rad, as [`Pipeline::finger_targets`]), for the fist gesture.
    pub fn read_glove(&mut self, frame: &GloveFrame) -> Result<Vec<f64>, Rejected> {
        self.take_glove(frame, false)
    }

    fn take_glove(&mut self, frame: &GloveFrame, apply: bool) -> Result<Vec<f64>, Rejected> {
        let res = self.glove_targets(frame);
        match res {
            Ok(targets) => {
                if apply {
                    let outcome = self.fingers.set_target(&targets);
                    self.limited |= outcome.clamped;
                }
                self.glove_clock = Some(StreamClock { seq: frame.seq, t: frame.t, step: self.n_steps });
                self.stats.n_glove_frames += 1;
                Ok(targets)
            }
            Err(e) => {
                self.stats.n_glove_rejected += 1;
                self.rejected_since_row = true;
                Err(e)
            }
        }
    }

    /// Takes a tracker pose: a new arm target through the calibration and the IK. A bad pose is rejected,
    /// counted and reported in the next row.
    pub fn push_pose(&mut self, pose: &TrackerPose) -> Result<(), Rejected> {
        let res = self.check_pose(pose);
        let hand = match res {
            Ok(hand) => hand,
            Err(e) => {
                self.stats.n_poses_rejected += 1;
                self.rejected_since_row = true;
                return Err(e);
            }
        };
        let mut target = self.calibration.map(&hand);
        if let Some(w) = &self.workspace {
            let (p, clamped) = w.clamp(&target.translation.vector);
            if clamped {
                target.translation.vector = p;
                self.workspace_limited = true;
                self.stats.n_workspace_limited += 1;
            }
        }
        let seed = std::mem::take(&mut self.ik_q);
        let solution = self.cache().solver.solve(&target, Seed::Joints(&seed));
        self.ik_q = seed;
        self.ik_residual = [solution.pos_residual_m, solution.rot_residual_rad];
        if solution.status == IkStatus::Failed || solution.q.len() != self.ik_q.len() {
            // Not usable (cannot happen for a checked pose): keep the previous target.
            self.unreachable = true;
            self.stats.n_unreachable += 1;
            return Ok(());
        }
        self.unreachable = solution.status != IkStatus::Converged;
        if self.unreachable {
            self.stats.n_unreachable += 1;
        }
        if solution.status == IkStatus::Reconfiguring {
            self.stats.n_reconfiguring += 1;
        }
        let q = solution.q;
        // The joint filter (see `JointFilter`): the difference of two noisy poses over 10 ms amplifies the
        // tracker's jitter a hundredfold, and the arm would turn it into motion.
        let dt_in = match &self.pose_clock {
            Some(c) if !self.filter_fresh => {
                (pose.t - c.t).clamp(0.2 * self.config.input_period_s, 5.0 * self.config.input_period_s)
            }
            _ => 0.0,
        };
        self.filter_fresh = false;
        let JointFilter { alpha, beta } = self.config.joint_filter;
        let alpha = if alpha.is_finite() { alpha.clamp(1e-3, 1.0) } else { 1.0 };
        let beta = if beta.is_finite() { beta.clamp(0.0, 1.9) } else { 0.0 };
        let mut vel = std::mem::take(&mut self.ik_vel);
        for (idx, qi) in q.iter().enumerate() {
            if dt_in > 0.0 {
                let predicted = self.filter_q[idx] + vel[idx] * dt_in;
                let r = qi - predicted;
                if *qi == self.ik_q[idx] && r.abs() <= FILTER_REST_RAD && (vel[idx] * dt_in).abs() <= FILTER_REST_RAD {
                    // A held answer that the filter has reached to rounding: at rest exactly (see FILTER_REST_RAD).
                    self.filter_q[idx] = *qi;
                    vel[idx] = 0.0;
                    continue;
                }
                self.filter_q[idx] = predicted + alpha * r;
                vel[idx] += beta / dt_in * r;
            } else {
                self.filter_q[idx] = *qi;
                vel[idx] = 0.0;
            }
        }
        let outcome = self.track_guarded(&vel);
        self.limited |= outcome.clamped;
        self.ik_vel = vel;
        self.ik_q.copy_from_slice(&q);
        self.pose_clock = Some(StreamClock { seq: pose.seq, t: pose.t, step: self.n_steps });
        self.stats.n_poses += 1;
        Ok(())
    }

    /// Advances one control period and returns the new row.
    pub fn step(&mut self) -> &TrajectoryRow {
        self.n_steps += 1;
        let timeout_steps = (self.config.stale_timeout_s / self.config.control_period_s).ceil() as u64;
        let is_stale = |clock: &Option<StreamClock>| clock.is_some_and(|c| self.n_steps - c.step > timeout_steps);
        let stale_now = is_stale(&self.glove_clock) || is_stale(&self.pose_clock);
        if stale_now && !self.stale {
            self.stats.n_stale_stops += 1;
        }
        if stale_now {
            // Stopping again each period is free once stopped; it keeps the robot still until a good frame. A
            // verified plan is only left for a stop that keeps the margin too.
            if self.plan_verified && self.arm.plan_kind() == Some(trajectory::PlanKind::Reach) {
                self.plan_guarded(|arm| {
                    let replanned = arm.stop();
                    trajectory::TargetOutcome { clamped: false, replanned, refused: !replanned }
                });
            } else {
                self.arm.stop();
            }
            self.fingers.stop();
            self.filter_fresh = true;
        }
        self.stale = stale_now;
        self.guard_row();
        self.arm.step();
        if self.guard_braking && self.arm.plan_kind().is_none() {
            self.guard_braking = false;
        }
        self.fingers.step();
        let status = if self.stale {
            self.stats.n_stale_rows += 1;
            RowStatus::Stale
        } else if self.guard_active {
            RowStatus::CollisionGuard
        } else if self.unreachable {
            RowStatus::Unreachable
        } else if self.rejected_since_row {
            RowStatus::Rejected
        } else if self.workspace_limited {
            RowStatus::WorkspaceLimited
        } else if self.limited {
            RowStatus::Limited
        } else if self.glove_clock.is_none() && self.pose_clock.is_none() {
            RowStatus::Waiting
        } else {
            RowStatus::Tracking
        };
        self.rejected_since_row = false;
        self.limited = false;
        self.workspace_limited = false;
        self.stats.n_rows += 1;
        self.fill_row(status);
        &self.row
    }

    /// The clutch's hold (see [`engage`]): the arm comes to a smooth stop and holds; the next pose restarts the
    /// joint filter and is not checked for order against the poses before the hold. The fingers go on.
    pub fn hold_arm(&mut self) {
        self.arm.stop();
        self.ik_q.copy_from_slice(self.arm.target());
        self.filter_q.copy_from_slice(self.arm.target());
        self.ik_vel.iter_mut().for_each(|v| *v = 0.0);
        self.filter_fresh = true;
        self.pose_clock = None;
    }

    /// The clutch's hold of the hand (see [`engage`]): the fingers come to a smooth stop; glove frames pushed with
    /// [`Pipeline::read_glove`] then leave them there.
    pub fn hold_fingers(&mut self) {
        self.fingers.stop();
    }

    /// The latched stop (see [`engage`]): the arm and the fingers stop as fast as their limits allow and hold;
    /// no stream is stale while none is pushed.
    pub fn halt(&mut self) {
        self.hold_arm();
        self.fingers.stop();
        self.glove_clock = None;
    }

    /// Puts the fingers at rest at `q` (rad: one angle per finger, or 15 joints in per-joint mode; clamped into
    /// the limits) before the first step, so that a pipeline starts where a measured hand stands (the arm's start
    /// is [`PipelineConfig::home_q`]). Returns false, changing nothing, after the first step or for a wrong length
    /// or a non-finite value.
    pub fn start_fingers_at(&mut self, q: &[f64]) -> bool {
        if self.n_steps > 0 || q.len() != self.fingers.n_joints() || q.iter().any(|v| !v.is_finite()) {
            return false;
        }
        let (dt, limits) = (self.config.control_period_s, self.fingers.limits().to_vec());
        match TrajectoryGenerator::new(dt, limits, Synchronisation::Independent, q) {
            Ok(fingers) => {
                self.fingers = fingers;
                self.fill_row(self.row.status);
                true
            }
            Err(_) => false,
        }
    }

    /// The fingers' current targets, rad (5 equal angles, or 15 joints in per-joint mode).
    pub fn finger_targets(&self) -> &[f64] {
        self.fingers.target()
    }

    /// The guard's mutable state, rebuilt if needed (after a clone or a deserialisation); `None` without a guard.
    fn guard_mut(&mut self) -> Option<&mut guard::Guard> {
        if self.config.safety.is_some() && self.guard.0.is_none() {
            // The configuration was checked when the guard was first built; the arm's position may have moved,
            // and it kept the margin (the guard's invariant), so building again cannot fail but on a changed file.
            let q = self.arm.state().pos.clone();
            self.guard.0 = if self.other_arm_box.is_some() || self.other_arm_capsules.is_some() {
                // The other arm is where it was last set, not at its configured start.
                build_guard_unchecked(&self.config).ok().flatten()
            } else {
                build_guard(&self.config, &q).ok().flatten()
            };
            if let (Some(g), Some((lo, hi))) = (self.guard.0.as_deref_mut(), &self.other_arm_box) {
                g.set_other_box(lo, hi);
            }
            if let (Some(g), Some(caps)) = (self.guard.0.as_deref_mut(), &self.other_arm_capsules) {
                let caps: Vec<crate::collision::Capsule> = caps.iter().map(bimanual::capsule_from).collect();
                g.set_other_capsules(&caps);
            }
        }
        self.guard.0.as_deref_mut()
    }

    /// Sends the arm towards the joint filter's target (`filter_q`, `vel`: rad, rad/s), through the guard's target
    /// check and plan check when there is a guard (see [`guard`]).
    fn track_guarded(&mut self, vel: &[f64]) -> trajectory::TargetOutcome {
        let horizon = self.tracking_horizon_s();
        self.guard_mut();
        let Some(g) = self.guard.0.as_deref_mut() else {
            return self.arm.track(&self.filter_q, vel, horizon);
        };
        // Where the tracking plan aims: the filtered target plus its lead over the horizon, inside the limits.
        let mut aim = std::mem::take(&mut g.aim);
        for (idx, l) in self.arm.limits().iter().enumerate() {
            aim[idx] = trajectory::clamp_inside(l, self.filter_q[idx] + vel[idx] * horizon);
        }
        let from = &self.arm.state().pos;
        let fraction = g.safe_fraction(from, &aim);
        self.stats.n_distance_evaluations = g.n_evaluations;
        let (outcome, accepted) = if fraction.s >= 1.0 {
            self.guard_active = false;
            let filter_q = std::mem::take(&mut self.filter_q);
            let mut tried = self.plan_guarded(|arm| arm.track(&filter_q, vel, horizon));
            self.filter_q = filter_q;
            if !tried.1 {
                // Too fast for the boundary ahead: slow down to rest at the aim (the next pose goes on from there).
                tried = self.plan_guarded_by(|arm| arm.track(&aim, &[], horizon), false);
            }
            tried
        } else {
            // At the boundary, the step's part along it may go on: the target less its approach to the closest
            // pair, as far as that keeps the threshold, when that goes further than the cut target.
            let mut fraction = fraction;
            let mut slide = std::mem::take(&mut g.next_pos);
            let length = |x: &[f64], s: f64| s * x.iter().zip(from).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
            // The second candidate (only the joints that move no pair near the boundary) starts from the target
            // before any slide replaces it.
            let mut free = std::mem::take(&mut g.next_vel);
            let mut free_ok = false;
            if fraction.blocked && g.tangent_target(from, &aim, &mut slide) {
                free_ok = g.free_target(from, &aim, &mut free);
                let along = g.safe_fraction(from, &slide);
                if length(&slide, along.s) > length(&aim, fraction.s) {
                    aim.copy_from_slice(&slide);
                    fraction = along;
                    fraction.blocked = true;
                }
            }
            // Only when the target and its slide are both stuck at the boundary (the Panda over the table).
            if free_ok && length(&aim, fraction.s) < 1e-6 {
                let along = g.safe_fraction(from, &free);
                if length(&free, along.s) > length(&aim, fraction.s) {
                    aim.copy_from_slice(&free);
                    fraction = along;
                    fraction.blocked = true;
                }
            }
            g.next_vel = free;
            g.next_pos = slide;
            self.stats.n_distance_evaluations = g.n_evaluations;
            for (a, f) in aim.iter_mut().zip(from) {
                *a = f + fraction.s * (*a - f);
            }
            // Status `collision_guard` when the boundary cut the target (not the check's evaluation budget). Near
            // the boundary every plan is verified, so that the arm never has to brake from it later.
            self.guard_active = fraction.blocked;
            self.stats.n_guarded_targets += u64::from(fraction.blocked);
            self.plan_guarded_by(|arm| arm.track(&aim, &[], horizon), !fraction.blocked)
        };
        if !accepted {
            self.guard_active = true;
            self.stats.n_guard_refusals += 1;
        }
        if let Some(g) = self.guard.0.as_deref_mut() {
            g.aim = aim;
        }
        outcome
    }

    /// Puts a new arm plan, made by `make` on a copy of the arm, through the guard (see [`guard`]): it replaces
    /// the arm's plan only if its next row passes the braking bound, or every row it gives until the arm rests
    /// keeps the margin (then it is verified, and the row check rests until the next plan); otherwise the arm goes
    /// on with its plan. Returns what `make` did and whether the plan was taken. Without a guard `make` runs on
    /// the arm itself.
    fn plan_guarded(
        &mut self,
        make: impl FnOnce(&mut TrajectoryGenerator) -> trajectory::TargetOutcome,
    ) -> (trajectory::TargetOutcome, bool) {
        self.plan_guarded_by(make, true)
    }

    /// [`Pipeline::plan_guarded`]; with `by_bound` false the plan must be verified (the braking bound alone does
    /// not do: near the boundary, where a plan the bound passes may still have to brake later).
    fn plan_guarded_by(
        &mut self,
        make: impl FnOnce(&mut TrajectoryGenerator) -> trajectory::TargetOutcome,
        by_bound: bool,
    ) -> (trajectory::TargetOutcome, bool) {
        self.guard_mut();
        let Some(g) = self.guard.0.as_deref_mut() else {
            return (make(&mut self.arm), true);
        };
        let mut probe = g.probe.take().unwrap_or_else(|| self.arm.clone());
        probe.copy_from(&self.arm);
        let outcome = make(&mut probe);
        // A plan that did not change needs no check (the other fields of the generator may have).
        let accepted = !outcome.replanned || {
            let (mut pos, mut vel, mut acc) =
                (std::mem::take(&mut g.next_pos), std::mem::take(&mut g.next_vel), std::mem::take(&mut g.next_acc));
            probe.peek_next(&mut pos, &mut vel, &mut acc);
            let by_bound = by_bound && g.row_is_safe(probe.limits(), &pos, &vel, &acc);
            (g.next_pos, g.next_vel, g.next_acc) = (pos, vel, acc);
            if by_bound {
                self.plan_verified = false;
                true
            } else if g.plan_is_safe(&probe) {
                self.plan_verified = true;
                true
            } else {
                false
            }
        };
        if accepted {
            std::mem::swap(&mut self.arm, &mut probe);
        }
        g.probe = Some(probe);
        self.stats.n_distance_evaluations = g.n_evaluations;
        (outcome, accepted)
    }

    /// The guard's row check (see [`guard`]): unless the arm's plan is verified, the row it gives next is accepted
    /// only if the arm can still brake from it without breaking the margin, or the plan turns out to keep the
    /// margin until rest; otherwise the arm brakes now.
    fn guard_row(&mut self) {
        if self.plan_verified {
            return;
        }
        self.guard_mut();
        let Some(g) = self.guard.0.as_deref_mut() else {
            return;
        };
        let (mut pos, mut vel, mut acc) =
            (std::mem::take(&mut g.next_pos), std::mem::take(&mut g.next_vel), std::mem::take(&mut g.next_acc));
        self.arm.peek_next(&mut pos, &mut vel, &mut acc);
        let by_bound = g.row_is_safe(self.arm.limits(), &pos, &vel, &acc);
        (g.next_pos, g.next_vel, g.next_acc) = (pos, vel, acc);
        let verified = !by_bound && g.plan_is_safe(&self.arm);
        self.stats.n_distance_evaluations = g.n_evaluations;
        if verified {
            self.plan_verified = true;
            return;
        }
        if by_bound {
            return;
        }
        // Slow down to rest at the plan's target instead (a plan to a rest target rather than through it), cut
        // where the straight way to it leaves the target threshold (a tracking plan's target, met later than the
        // horizon the guard checked, can lie beyond the boundary), if that keeps the margin; else brake.
        let mut target = std::mem::take(&mut g.aim);
        target.copy_from_slice(self.arm.target());
        let from = &self.arm.state().pos;
        let cut = g.safe_fraction(from, &target);
        for (t, f) in target.iter_mut().zip(from) {
            *t = f + cut.s * (*t - f);
        }
        let (outcome, taken) = self.plan_guarded(|arm| arm.set_target(&target));
        if let Some(g) = self.guard.0.as_deref_mut() {
            g.aim = target;
        }
        if outcome.replanned && taken {
            self.guard_active = true;
        } else {
            if self.arm.plan_kind() != Some(trajectory::PlanKind::Stop) {
                self.stats.n_guard_stops += 1;
            }
            // The current row passed the braking bound one period ago: every row of this stop keeps the margin.
            self.arm.stop();
            self.plan_verified = true;
            self.guard_braking = true;
            self.guard_active = true;
        }
    }

    /// Sets (or with `None` removes) the collision guard: the scene and the margin (see [`guard`]). The arm's
    /// current position must keep the margin. Stored in the configuration too. On error nothing changes.
    pub fn set_collision(&mut self, safety: Option<SafetyConfig>) -> Result<(), GuardError> {
        let mut config = self.config.clone();
        config.safety = safety;
        let g = build_guard(&config, &self.arm.state().pos)?;
        self.workspace = workspace_of(&config, &self.home_q)?;
        self.config.safety = config.safety;
        self.guard.0 = g;
        self.guard_active = false;
        self.guard_braking = false;
        self.plan_verified = false;
        Ok(())
    }

    /// The workspace tool targets are kept in (m, robot base frame), or `None` without a guard: print it.
    pub fn workspace(&self) -> Option<&Workspace> {
        self.workspace.as_ref()
    }

    /// The collision model of the guard, or `None` without a guard.
    pub fn collision_model(&mut self) -> Option<&CollisionModel> {
        self.guard_mut().map(|g| &g.model)
    }

    /// The smallest collision distance at the last row's arm position, m (an exact evaluation; `None` without a
    /// guard). The FMU's and the robot node's minimum-distance output.
    pub fn min_distance_m(&mut self) -> Option<f64> {
        self.guard_mut();
        let q = &self.arm.state().pos;
        self.guard.0.as_deref().map(|g| g.model.min_distance(q))
    }

    /// Yoshikawa's manipulability of the last row's arm configuration (the commanded one), dimensionless:
    /// `√det(J Jᵀ)` with the Jacobian's linear rows divided by the arm's reach ([`robot_arm_length`]; see
    /// `Chain::manipulability`). 0 at a singular configuration (stretched elbow, aligned wrist axes). A per-row
    /// diagnostic like [`Pipeline::min_distance_m`], evaluated when asked (about one Jacobian).
    pub fn manipulability(&mut self) -> f64 {
        let reach_m = match self.cache().reach_m {
            Some(r) => r,
            None => {
                let r = robot_arm_length(&self.config.robot);
                self.cache().reach_m = Some(r);
                r
            }
        };
        self.config.robot.arm.manipulability(&self.arm.state().pos, reach_m)
    }

    fn fill_row(&mut self, status: RowStatus) {
        self.row.t = self.config.start_time_s + self.n_steps as f64 * self.config.control_period_s;
        self.row.status = status;
        let n_arm = self.arm.n_joints();
        let arm = self.arm.state();
        self.row.pos[..n_arm].copy_from_slice(&arm.pos);
        self.row.vel[..n_arm].copy_from_slice(&arm.vel);
        self.row.acc[..n_arm].copy_from_slice(&arm.acc);
        let fingers = self.fingers.state();
        let per_joint = fingers.pos.len() == N_FINGERS * N_PHALANGES;
        for idx in 0..N_FINGERS * N_PHALANGES {
            let src = if per_joint { idx } else { idx / N_PHALANGES };
            self.row.pos[n_arm + idx] = fingers.pos[src];
            self.row.vel[n_arm + idx] = fingers.vel[src];
            self.row.acc[n_arm + idx] = fingers.acc[src];
        }
    }

    fn cache(&mut self) -> &mut CacheInner {
        let (config, calibration, shared_ik) = (&self.config, &self.calibration, self.shared_ik);
        self.cache.0.get_or_insert_with(|| {
            let solver = loop_solver(config, calibration, shared_ik);
            Box::new(CacheInner {
                retargeter: Retargeter::new(&config.robot.hand.model).expect("the robot hand was checked in new"),
                solver,
                glove: GloveProcessor::new(config.glove_config()).ok(),
                reach_m: None,
                shared_clearance: None,
            })
        })
    }

    fn check_pose(&self, pose: &TrackerPose) -> Result<Pose, Rejected> {
        if !pose.t.is_finite() {
            return Err(Rejected::NotFinite { what: "tracker time stamp" });
        }
        if pose.position.iter().any(|v| !v.is_finite()) {
            return Err(Rejected::NotFinite { what: "tracker position" });
        }
        if pose.orientation.iter().any(|v| !v.is_finite()) {
            return Err(Rejected::NotFinite { what: "tracker orientation" });
        }
        // A hand more than 3 m from the operator's eyes is a tracker fault, not a pose.
        let dist = pose.position.iter().map(|v| v * v).sum::<f64>().sqrt();
        if dist > 3.0 {
            return Err(Rejected::OutOfRange { what: "tracker distance (m)", value: dist });
        }
        if let Some(last) = &self.pose_clock {
            check_order(pose.seq, pose.t, last)?;
        }
        pose_from_parts(pose.position, pose.orientation).ok_or(Rejected::NotUnitQuaternion)
    }

    /// The finger targets (5 equal angles, or 15 joints in per-joint mode) for a glove frame.
    fn glove_targets(&mut self, frame: &GloveFrame) -> Result<Vec<f64>, Rejected> {
        if !frame.t.is_finite() {
            return Err(Rejected::NotFinite { what: "glove time stamp" });
        }
        if let Some(last) = &self.glove_clock {
            check_order(frame.seq, frame.t, last)?;
        }
        let per_joint = self.config.finger_mode == FingerMode::PerJoint;
        let operator = self.config.operator_hand;
        let phi: [f64; N_FINGERS] = match &frame.data {
            GloveData::Joints { angles } => {
                for (finger_idx, a) in angles.iter().enumerate() {
                    for q in a {
                        if !q.is_finite() {
                            return Err(Rejected::NotFinite { what: "glove joint angle" });
                        }
                        // A joint bent more than a half turn either way is a sensor fault.
                        if q.abs() > std::f64::consts::PI {
                            return Err(Rejected::Finger {
                                finger: FINGER_NAMES[finger_idx],
                                message: format!("joint angle {q} rad out of range"),
                            });
                        }
                    }
                }
                if per_joint {
                    return Ok(angles.iter().flatten().copied().collect());
                }
                let mut phi = [0.0; N_FINGERS];
                for (finger_idx, a) in angles.iter().enumerate() {
                    let [dx, dy] = operator.fingers[finger_idx].tip_in_plane(*a);
                    phi[finger_idx] = finger::phi_in_plane(dx, dy)
                        .map_err(|e| Rejected::Finger { finger: FINGER_NAMES[finger_idx], message: e.to_string() })?;
                }
                phi
            }
            GloveData::Fingertips { tips } => {
                let mut phi = [0.0; N_FINGERS];
                for (finger_idx, tip) in tips.iter().enumerate() {
                    if tip.iter().any(|v| !v.is_finite()) {
                        return Err(Rejected::NotFinite { what: "fingertip position" });
                    }
                    // A fingertip more than 0.5 m from the hand centre is a sensor fault.
                    let r = tip.iter().map(|v| v * v).sum::<f64>().sqrt();
                    if r > 0.5 {
                        return Err(Rejected::OutOfRange { what: "fingertip distance (m)", value: r });
                    }
                    phi[finger_idx] = finger::phi_from_tip(&operator.fingers[finger_idx], *tip)
                        .map_err(|e| Rejected::Finger { finger: FINGER_NAMES[finger_idx], message: e.to_string() })?;
                }
                phi
            }
            GloveData::Bend { readings } => {
                if let Some(r) = readings.iter().find(|r| !(0..=ADC_MAX).contains(*r)) {
                    return Err(Rejected::OutOfRange { what: "bend reading", value: f64::from(*r) });
                }
                match self.process_with_glove(frame, per_joint)? {
                    GloveTargets::Phi(phi) => phi,
                    GloveTargets::Joints(joints) => return Ok(joints),
                }
            }
            GloveData::Inertial { .. } => match self.process_with_glove(frame, per_joint)? {
                GloveTargets::Phi(phi) => phi,
                GloveTargets::Joints(joints) => return Ok(joints),
            },
        };
        let cache = self.cache();
        let angles =
            cache.retargeter.retarget(phi).map_err(|e| Rejected::Finger { finger: "hand", message: e.to_string() })?;
        let mut targets = Vec::with_capacity(if per_joint { N_FINGERS * N_PHALANGES } else { N_FINGERS });
        for a in &angles {
            if per_joint {
                targets.extend_from_slice(&a.joints());
            } else {
                targets.push(a.theta);
            }
        }
        Ok(targets)
    }
}

/// The solver a pipeline runs: [`tracking_solver`], in a shared world with its [`bimanual::SharedIk`] settings,
/// and with `calibration`'s reference configuration (the calibration in use, the nominal one when the
/// configuration has none) as the objective's reference posture.
fn loop_solver(config: &PipelineConfig, calibration: &Calibration, shared_ik: Option<bimanual::SharedIk>) -> Solver {
    let mut solver = tracking_solver(config);
    if let Some(s) = shared_ik {
        solver = s.apply(solver, config);
    }
    let reference = reference_posture(Some(calibration), config.robot.arm.dof());
    solver.set_objective(crate::ik::RedundancyObjective { reference, ..solver.objective().clone() });
    solver
}

/// Below this the joint filter takes an IK answer that repeats the previous one bit for bit as reached, rad (its
/// residual, and its velocity times the pose period): the filter's position and velocity become the answer and 0
/// exactly. Without it the alpha-beta filter of a still answer ends in a rounding fixed point (measured: a
/// velocity stuck at 5.6e-15 rad/s after the self-motion had settled), and the trajectory generator's tracking
/// plans towards a target moving at that velocity kicked the paper arm by 1.1e-5 rad every 19-27 poses.
pub const FILTER_REST_RAD: f64 = 1e-12;

/// The control loop's IK solver: [`tracking_ik_config`] with the tracker period as its solve period, the
/// calibration's reference configuration as the reference posture of its redundancy objective, and with a
/// collision guard the collision model as the objective's clearance term (the elbow swings away from obstacles
/// before the guard has to stop the arm). The loop's redundancy resolution is on ([`LOOP_REDUNDANCY_RATE_RAD`]):
/// the free parameter follows a jerk-limited profile towards the objective's best (see [`crate::ik::redundancy`]).
pub fn tracking_solver(config: &PipelineConfig) -> Solver {
    let ik = SolverConfig {
        moving_self_motion: loop_moving_self_motion(&config.robot),
        near_still_m: LOOP_NEAR_STILL_M,
        near_still_rad: LOOP_NEAR_STILL_RAD,
        near_still_solves: loop_near_still_solves(config.input_period_s),
        ..loop_ik_config(config.input_period_s, loop_redundancy_rate(&config.robot))
    };
    let mut solver = Solver::with_config(&config.robot.arm, ik);
    let mut objective = solver.objective().clone();
    if let Some(model) = config.safety.as_ref().and_then(|s| config.robot.collision_model(&s.scene).ok()) {
        objective.clearance = Some(std::sync::Arc::new(model));
        objective.clearance_weight = LOOP_CLEARANCE_WEIGHT;
    }
    objective.reference = reference_posture(config.calibration.as_ref(), config.robot.arm.dof());
    objective.reference_weight = LOOP_REFERENCE_WEIGHT;
    solver.set_objective(objective);
    solver
}

/// The control loop's largest arm-angle (or offset-wrist joint 7) change per solve, rad (0 would turn the loop's
/// redundancy resolution off). On, the free parameter follows a jerk-limited profile within the joints' budget
/// left after tracking, and a held hand's arm lands on the objective's best and rests there exactly
/// (BENCHMARKS.md "Session 9: issue 15, redundancy on in the control loop").
pub const LOOP_REDUNDANCY_RATE_RAD: f64 = 0.02;

/// The control loop's redundancy rate per robot, rad per solve: [`LOOP_REDUNDANCY_RATE_RAD`] (on), but 0 (off, the
/// continuous answer nearest the seed, as before session 9) on the single-arm `paper` preset (the `ar601` arms,
/// the same arm on a body, keep it on: their shared world sets its own, [`bimanual::SharedIk`]). Measured
/// (BENCHMARKS.md "Session 9: issue 15, redundancy on in the control loop"): on the paper's arm the held target's
/// self-motion after the singularity sweep's shoulder crossing swings the elbow into the guard (753 guard rows,
/// the tool 25.6 mm off its path, `pipeline::singularity_tests`), which off it does not.
pub fn loop_redundancy_rate(robot: &Robot) -> f64 {
    if robot.name == "paper" { 0.0 } else { LOOP_REDUNDANCY_RATE_RAD }
}

/// The control loop's nearly still tolerance, m ([`SolverConfig::near_still_m`]): a live operator's held hand
/// (tracker noise 0.1-0.5 mm) is never still to the bit; within this (and [`LOOP_NEAR_STILL_RAD`]) of where it was
/// for [`LOOP_NEAR_STILL_S`] the self-motion acts as for a still target (BENCHMARKS.md "Session 9: issue 15,
/// nearly still hands").
pub const LOOP_NEAR_STILL_M: f64 = 1e-3;

/// The control loop's nearly still rotation tolerance, rad (see [`LOOP_NEAR_STILL_M`]).
pub const LOOP_NEAR_STILL_RAD: f64 = 2e-3;

/// How long a target stays within the nearly still tolerances before it counts as nearly still, s.
pub const LOOP_NEAR_STILL_S: f64 = 0.1;

/// [`LOOP_NEAR_STILL_S`] in solves of `period_s` seconds (at least 1).
fn loop_near_still_solves(period_s: f64) -> u32 {
    if period_s > 0.0 && period_s.is_finite() {
        (LOOP_NEAR_STILL_S / period_s).ceil().clamp(1.0, 1e6) as u32
    } else {
        1
    }
}

/// The control loop's self-motion while the target moves ([`SolverConfig::moving_self_motion`]): 0 on every robot,
/// so the free parameter moves only while the target stands still (and brakes to rest when it starts to move).
/// Measured (BENCHMARKS.md "Session 9: issue 15, redundancy on in the control loop"): on the iiwa14 and the Panda
/// every fraction tried (0.05, 0.1, 0.2) made a qualifying e2e run worse (iiwa14 point 2.30 → 2.32-2.42 mm or
/// 14 → 18-24 ms, Panda point 0.87 → 0.88-0.95 mm); on the paper's arm 0.2 improved both qualifying runs but
/// failed the singularity sweep's shoulder crossing (the guard held the arm, 10 mm off the tool path).
pub fn loop_moving_self_motion(_robot: &Robot) -> f64 {
    0.0
}

/// The control loop's IK settings for tracker poses every `period_s` seconds with the redundancy resolution at
/// `redundancy_rate_rad` (rad per solve, 0 off): [`tracking_ik_config`] with the period as the solve period (the
/// self-motion's acceleration and jerk budget), and with the redundancy on without damped least squares' push
/// out of the limit margin (the objective's joint-limit term keeps the joints from their limits, and the push
/// would fight it at rest).
pub fn loop_ik_config(period_s: f64, redundancy_rate_rad: f64) -> SolverConfig {
    let base = tracking_ik_config();
    SolverConfig { solve_period_s: period_s, redundancy_rate_rad, limit_push: base.limit_push, ..base }
}

/// The weight of the reference posture in the control loop's redundancy objective (see
/// [`crate::ik::RedundancyObjective::reference_weight`]): ten thousand times the joint-limit term's, so that a held
/// hand rests close to the calibration's reference configuration (with 1 its best lay 0.08 rad from it, with 100
/// 1.2e-2 rad on the paper arm).
pub const LOOP_REFERENCE_WEIGHT: f64 = 1e4;

/// The weight of the clearance term in the control loop's redundancy objective, per m of clearance (up to its 0.2 m
/// cap; see [`crate::ik::RedundancyObjective::clearance_weight`]): as strong as the reference posture
/// ([`LOOP_REFERENCE_WEIGHT`]; the objective's default, 10 per m, is a ten-thousandth of it), so that the nearest
/// obstacle within 0.2 m of the arm moves a held hand's elbow away from it (measured: 54 mm, from 33 to 46 mm of
/// clearance, `pipeline::guard_tests::a_held_hand_swings_the_elbow_away_from_an_obstacle`).
pub const LOOP_CLEARANCE_WEIGHT: f64 = 1e4;

/// The reference posture of the control loop's redundancy objective: the calibration's reference configuration
/// (rad) when it has one of `dof` joints.
fn reference_posture(calibration: Option<&Calibration>, dof: usize) -> Option<std::sync::Arc<[f64]>> {
    let q = calibration?.reference_q.as_ref()?;
    (q.len() == dof).then(|| std::sync::Arc::from(q.as_slice()))
}

/// The collision guard a robot gets by default: its preset's scene (`robots/<name>.scene.toml`) when it is a
/// preset with a collision model, else none.
pub fn guard_of_preset(robot: &Robot) -> Option<SafetyConfig> {
    let c = &robot.collision;
    if c.capsule.is_empty() && c.sphere.is_empty() && c.boxes.is_empty() {
        return None;
    }
    crate::collision::Scene::preset(&robot.name).ok().map(SafetyConfig::new)
}

/// The IK settings of the control loop: a pose within 10 µm and 0.1 mrad counts as reached, an unreachable pose
/// gets two numeric tries (the seed and one restart) so that a frame's cost stays bounded, and no redundancy rate
/// (`redundancy_rate_rad` 0): [`loop_ik_config`] adds the period and the rate. Reconfigurations to another
/// branch still apply.
pub fn tracking_ik_config() -> SolverConfig {
    SolverConfig {
        accept_pos_m: 1e-5,
        accept_rot_rad: 1e-4,
        max_tries: 2,
        redundancy_rate_rad: 0.0,
        ..SolverConfig::default()
    }
}

/// What the glove code gave for an inertial or bend frame.
enum GloveTargets {
    /// The operator's fingertip polar angles φ, rad (the paper's method follows).
    Phi([f64; N_FINGERS]),
    /// The measured joint angles, 15 values thumb first (per-joint mode), rad.
    Joints(Vec<f64>),
}

impl Pipeline {
    /// Inertial and bend frames through the sensor code's `GloveProcessor`: its φ, or in per-joint mode the joint
    /// angles it measured (inertial: from the segment orientations; bend: from the calibrated joint polynomials).
    /// Bend frames need [`PipelineConfig::bend`]; without it they are rejected as not calibrated.
    fn process_with_glove(&mut self, frame: &GloveFrame, per_joint: bool) -> Result<GloveTargets, Rejected> {
        let cache = self.cache();
        let Some(glove) = cache.glove.as_mut() else {
            return Err(Rejected::Unsupported("inertial or bend"));
        };
        let reading = glove.process(frame).map_err(|e| Rejected::Finger { finger: "glove", message: e.to_string() })?;
        if !per_joint {
            return Ok(GloveTargets::Phi(reading.phi));
        }
        for (finger_idx, a) in reading.joints.iter().enumerate() {
            if let Some(q) = a.iter().find(|q| !(q.is_finite() && q.abs() <= std::f64::consts::PI)) {
                return Err(Rejected::Finger {
                    finger: FINGER_NAMES[finger_idx],
                    message: format!("measured joint angle {q} rad out of range"),
                });
            }
        }
        Ok(GloveTargets::Joints(reading.joints.iter().flatten().copied().collect()))
    }
}

/// Checks that an input comes after the last good one of its stream.
fn check_order(seq: u64, t: f64, last: &StreamClock) -> Result<(), Rejected> {
    if seq <= last.seq {
        return Err(Rejected::OutOfOrder { seq, last: last.seq });
    }
    if t <= last.t {
        return Err(Rejected::TimeNotIncreasing { t, last: last.t });
    }
    Ok(())
}

/// The robot's reference for the calibration, the search for its reference configuration starting at `q` (rad):
/// its arm, its shoulder and its arm length.
pub fn robot_reference<'a>(robot: &'a Robot, q: &'a [f64]) -> RobotReference<'a> {
    RobotReference {
        arm: &robot.arm,
        shoulder: robot_shoulder(robot, q),
        arm_m: robot_arm_length(robot),
        seed_q: q,
        clearance: None,
    }
}

/// The collision model of a configuration's guard (`None` without one) and the clearance its calibration's
/// reference configuration must keep (margin and target buffer), m.
fn reference_clearance(config: &PipelineConfig) -> Option<(CollisionModel, f64)> {
    let safety = config.safety.as_ref()?;
    let model = config.robot.collision_model(&safety.scene).ok()?;
    Some((model, safety.safety_margin_m + safety.target_buffer_m))
}

/// The robot arm's length, m: the largest distance from the shoulder to the tool over 4096 configurations spread
/// over the joint limits (a deterministic low-discrepancy sequence), plus the zero configuration.
pub fn robot_arm_length(robot: &Robot) -> f64 {
    let limits = robot.arm.limits();
    let n = limits.len();
    let mut q = vec![0.0; n];
    let reach = |q: &[f64]| {
        let shoulder = nalgebra::Vector3::from(robot_shoulder(robot, q));
        (robot.arm.fk(q).translation.vector - shoulder).norm()
    };
    let mut best = reach(&limits.iter().map(|l| l.clamp(0.0)).collect::<Vec<_>>());
    // The additive recurrence with the fractional parts of multiples of √primes: even coverage, no randomness.
    let primes = [2.0f64, 3.0, 5.0, 7.0, 11.0, 13.0, 17.0, 19.0, 23.0, 29.0, 31.0, 37.0];
    for k in 1..=4096u32 {
        for (idx, l) in limits.iter().enumerate() {
            let u = (f64::from(k) * primes[idx % primes.len()].sqrt()).fract();
            q[idx] = l.min + u * (l.max - l.min);
        }
        best = best.max(reach(&q));
    }
    best
}

/// The robot's shoulder in its base frame, m: the origin of the second joint's frame (where the first joints'
/// axes meet on an anthropomorphic arm), at configuration `q`.
pub fn robot_shoulder(robot: &Robot, q: &[f64]) -> [f64; 3] {
    let frames = robot.arm.frames(q);
    let idx = 2.min(frames.len() - 1);
    frames[idx].translation.vector.into()
}
