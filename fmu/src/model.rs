//! The model behind the FMU: the adapter between the FMU's flat variables and `teleglove_core::pipeline::Pipeline`.
//!
//! [`Model::new`] builds the pipeline from the FMU's parameters (robot preset or resource file, hand models,
//! calibration, limits, periods); [`Model::push`] hands it one glove frame and one tracker pose; [`Model::step`]
//! runs one control period and maps the pipeline's row to the FMU's outputs. The whole model, pipeline included,
//! is serde, which is what the FMU state stores.
//!
//! The default calibration is fitted online, as `teleglove plan` fits it offline from the first 0.1 s of its
//! recording: the tracker poses of the first [`CalibrationChoice::Fit`] duration are collected and not handed to
//! the pipeline (the arm holds its home pose; glove frames go on), and at the first pose after that window the
//! pipeline is calibrated from them (`Pipeline::calibrate`: their mean maps onto the tool of the calibration's reference configuration, which
//! the arm then moves to smoothly) and the
//! poses from then on drive the arm.
//!
//! A bend glove's calibration is plain parameters (`bend.calibrated` and per finger the stored form of
//! `teleglove_core::bend::BendPolynomial`: centre, half span and the coefficients of φ), so a calibration fitted by
//! `teleglove_core::pipeline::fit_bend_calibration` passes through the XML bit for bit. Only φ is a parameter: the
//! paper's finger method reads only φ, and the per-joint finger mode, which would read the joint polynomials, is not
//! offered.
//!
//! A saved operator calibration (`calibration.file`: a path, a `file:` URI or the JSON itself, as `teleglove
//! calibrate` writes it) replaces all of that: it is read by the core's one loader
//! (`teleglove_core::pipeline::SavedCalibration::from_json`, the one `bridge --calibration` uses), checked against
//! the robot, and gives the mapping, the reference configuration the arm starts at, the hand length and the bend
//! polynomials; there is no calibration window.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use teleglove_core::{
    bend::{BendPolynomial, BendPolynomialParts},
    collision::Scene,
    finger,
    frame::{GloveFrame, N_FINGERS, N_PHALANGES, TrackerPose},
    geometry::{Pose, rotation_distance},
    glove::BendCalibration,
    hand::HandModel,
    kinematics::Chain,
    limits::JointLimits,
    pipeline::{
        Bimanual, Calibration, OperatorBody, OtherArm, Pipeline, PipelineConfig, Rejected, SafetyConfig,
        SavedCalibration,
        bimanual::{OperatorPair, SharedWorld, mirror_orientation},
        engage::{Clutch, ClutchConfig, ClutchInput, EngageState, Transition},
    },
    robot::{Body, BodyArm, Robot},
    robot_source::{LoadError, RobotSource},
};

use crate::variables::{N_ARM, N_BEND_COEFFS};

/// Which of the glove inputs the model reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum GloveKind {
    Inertial,
    Bend,
    Fingertips,
}

impl GloveKind {
    /// Parses the `glove.kind` parameter.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "inertial" => Some(Self::Inertial),
            "bend" => Some(Self::Bend),
            "fingertips" => Some(Self::Fingertips),
            _ => None,
        }
    }
}

/// An explicit operator-to-robot calibration (see `teleglove_core::pipeline::calibration`).
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationParams {
    /// `[w, x, y, z]`.
    pub eyes_rotation: [f64; 4],
    /// m.
    pub robot_shoulder: [f64; 3],
    pub scale: f64,
    /// `[w, x, y, z]`.
    pub hand_to_tool: [f64; 4],
}

/// How the operator-to-robot calibration is found (the `calibration.mode` parameter).
#[derive(Debug, Clone, PartialEq)]
pub enum CalibrationChoice {
    /// Fitted from the tracker poses of the first `duration_s` seconds (from the first pose on), during which the
    /// arm holds its home pose.
    Fit { duration_s: f64 },
    /// `Calibration::nominal`, its reference configuration searched from the robot's home pose.
    Nominal,
    /// An arm of a two-arm body (`ar601/left`): fitted as [`CalibrationChoice::Fit`] from this hand's tracker
    /// poses of the first `duration_s` seconds, but in the body's shared frame, as
    /// `teleglove_core::pipeline::Bimanual::calibrate` maps both hands: one map from the operator's body centre
    /// (the mid-point between the shoulders, `calibration.operator_shoulder` and its mirror image) to the body's
    /// origin, with one scale for both arms, so that two instances (one per arm) keep the vector between the
    /// hands, scaled. The other hand's reference, which only seeds the second (right) arm's posture search, is
    /// taken as this hand's mirror image.
    Body { duration_s: f64 },
    /// As given.
    Explicit(CalibrationParams),
}

/// One finger's bend polynomial φ(u) = Σ c_k u^k with u = (reading − centre) / half_span.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BendFinger {
    /// ADC counts.
    pub centre: f64,
    /// ADC counts, positive.
    pub half_span: f64,
    /// `c_0 ..= c_5`, rad; the degree is that of the last non-zero coefficient (at least 1).
    pub phi: [f64; N_BEND_COEFFS],
}

impl BendFinger {
    /// The finger's polynomial from a fitted calibration's φ polynomial.
    pub fn from_polynomial(p: &BendPolynomial) -> Self {
        let parts = BendPolynomialParts::from(*p);
        let mut phi = [0.0; N_BEND_COEFFS];
        phi[..parts.coeffs.len()].copy_from_slice(&parts.coeffs);
        BendFinger { centre: parts.centre, half_span: parts.half_span, phi }
    }

    fn polynomial(&self, coeffs: &[f64]) -> Result<BendPolynomial, teleglove_core::bend::BendError> {
        let degree = coeffs.iter().rposition(|c| *c != 0.0).unwrap_or(0).max(1);
        BendPolynomial::try_from(BendPolynomialParts {
            coeffs: coeffs[..=degree].to_vec(),
            centre: self.centre,
            half_span: self.half_span,
            calibrated_range: (0.0, f64::from(teleglove_core::frame::ADC_MAX)),
            rms_residual: 0.0,
            max_residual: 0.0,
        })
    }
}

/// The bend glove's calibration as the FMU takes it: φ per finger. The pipeline's `BendCalibration` also has
/// joint-angle polynomials, which only its per-joint finger mode reads; the FMU runs the paper's method (φ), so
/// they are set to zero.
pub fn bend_calibration(fingers: &[BendFinger; N_FINGERS]) -> Result<BendCalibration, ModelError> {
    let mut phi = Vec::with_capacity(N_FINGERS);
    let mut joints = Vec::with_capacity(N_FINGERS);
    for (f, finger) in fingers.iter().enumerate() {
        let invalid = |e: teleglove_core::bend::BendError| ModelError::Invalid {
            what: format!("bend.{}.*", teleglove_core::frame::FINGER_NAMES[f]),
            reason: e.to_string(),
        };
        phi.push(finger.polynomial(&finger.phi).map_err(invalid)?);
        let zero = finger.polynomial(&[0.0, 0.0]).map_err(invalid)?;
        joints.push([zero; N_PHALANGES]);
    }
    Ok(BendCalibration { phi, joints })
}

/// Tolerance of the calibration window's end, s: a pose stamped exactly at its end belongs to it.
const WINDOW_EPS_S: f64 = 1e-9;

/// Everything the model is built from: the FMU's parameters, and where its resources are.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelParams {
    pub robot: String,
    pub glove_kind: GloveKind,
    /// m.
    pub operator_hand_length: f64,
    pub operator_hand_file: String,
    pub robot_hand_file: String,
    pub calibration: CalibrationChoice,
    /// A saved operator calibration (the `calibration.file` parameter): a path (relative: in the resources), a
    /// `file:` URI or the JSON itself; empty: `calibration` decides. When set it replaces `calibration`.
    pub calibration_file: String,
    /// The operator's shoulder of the gloved arm in the operator frame, m.
    pub operator_shoulder: [f64; 3],
    /// The operator's arm length, m.
    pub operator_arm_length: f64,
    /// The bend glove's polynomials (`bend.calibrated`).
    pub bend: Option<[BendFinger; N_FINGERS]>,
    /// Fraction of the velocity limits, (0, 1].
    pub velocity_scale: f64,
    /// Fraction of the acceleration and jerk limits, (0, 1].
    pub acceleration_scale: f64,
    /// s.
    pub control_period: f64,
    /// s.
    pub input_period: f64,
    /// s.
    pub stale_timeout: f64,
    /// s.
    pub start_time: f64,
    /// The FMU's `resources/` directory, when the importer gave one.
    pub resources: Option<PathBuf>,
    /// The collision guard's scene: `default` (the robot preset's), `none`, or a scene file (relative: in the
    /// resources).
    pub safety_scene: String,
    /// The guard's margin, m.
    pub safety_margin: f64,
    /// The clutch: what a re-engage re-anchors, and the fist gesture.
    pub clutch: ClutchConfig,
}

/// Why the model cannot be built from the parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    #[error(
        "unknown robot {name:?}: neither a preset (paper, iiwa14, panda) nor a robot file `*.toml` (relative to the resources {path:?})"
    )]
    UnknownRobot { name: String, path: Option<PathBuf> },
    #[error("unknown hand model {name:?}: no file {path:?}")]
    UnknownHand { name: String, path: Option<PathBuf> },
    #[error("cannot read {path:?}: {reason}")]
    Read { path: PathBuf, reason: String },
    #[error("{what}: {reason}")]
    Invalid { what: String, reason: String },
    #[error("robot {name:?} has {got} arm joints; this FMU's outputs are for a 7-joint arm")]
    ArmDof { name: String, got: usize },
}

/// What one model step produces.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Outputs {
    /// rad.
    pub arm_q: [f64; N_ARM],
    /// rad/s.
    pub arm_qd: [f64; N_ARM],
    /// rad.
    pub finger_q: [[f64; N_PHALANGES]; N_FINGERS],
    /// rad/s.
    pub finger_qd: [[f64; N_PHALANGES]; N_FINGERS],
    /// rad.
    pub phi: [f64; N_FINGERS],
    pub status: i32,
    pub reachable: bool,
    /// m.
    pub position_residual: f64,
    /// rad.
    pub rotation_residual: f64,
    pub rejected: i32,
    /// The smallest distance between two checked bodies at the commanded row, m; -1 without a guard.
    pub min_distance: f64,
    /// This arm's motion box (an arm of a two-arm body): the lowest and highest position of each arm joint while
    /// its plan stands, rad (the commanded position for a single-arm robot). Absent from older states.
    #[serde(default)]
    pub box_min: [f64; N_ARM],
    #[serde(default)]
    pub box_max: [f64; N_ARM],
    /// The smallest distance between this arm and the other arm of its body (at the middle of the other arm's
    /// box), m; -1 for a single-arm robot or without a guard. Absent from older states.
    #[serde(default)]
    pub other_arm_distance: f64,
}

/// Position residual below which the arm's target counts as reaching the hand target, m.
pub const REACH_POSITION_TOL_M: f64 = 1e-3;
/// Rotation residual below which the arm's target counts as reaching the hand target, rad.
pub const REACH_ROTATION_TOL_RAD: f64 = 1e-2;

/// What one [`Model::push`] has to report.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PushOutcome {
    /// Inputs the pipeline rejected, and a calibration that could not be fitted (a warning each).
    pub warnings: Vec<String>,
    /// What happened (the calibration was fitted).
    pub events: Vec<String>,
}

/// The tracker poses collected for a fitted calibration.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct CalibrationWindow {
    /// s.
    duration_s: f64,
    poses: Vec<TrackerPose>,
}

/// The model (see the module documentation).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Model {
    pipeline: Pipeline,
    /// While fitting the calibration: the poses so far.
    window: Option<CalibrationWindow>,
    /// The tool target of the last good tracker pose, in the robot base frame.
    target: Option<Pose>,
    position_residual: f64,
    rotation_residual: f64,
    outputs: Outputs,
    /// The operator's clutch and the latched stop, between the inputs and the pipeline (absent from states of
    /// earlier versions: engaged, no offset).
    #[serde(default)]
    clutch: Clutch,
    /// The other arm of a two-arm body (`robot = "ar601/left"`), when this arm is one (absent from states of
    /// earlier versions: none).
    #[serde(default)]
    other: Option<OtherArmState>,
    /// `calibration.mode = body`: what the shared body frame's fit needs (absent from states of earlier versions:
    /// none, the arm's own fit).
    #[serde(default)]
    body: Option<BodyCalibration>,
}

/// The shared body frame's fit of one arm of a two-arm body ([`CalibrationChoice::Body`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
struct BodyCalibration {
    /// The body preset (`ar601`) and its arms' names, the one the left hand drives first.
    body: String,
    names: [String; 2],
    /// This arm's index in `names` (0: driven by the left hand).
    side: usize,
    operator: OperatorPair,
}

impl BodyCalibration {
    /// This arm's calibration in the body's shared frame from this hand's reference poses (see
    /// [`CalibrationChoice::Body`]): `Bimanual::calibrate` of the body with this hand's poses and their mirror
    /// image as the other hand's.
    fn calibration(&self, poses: &[TrackerPose]) -> Result<Calibration, String> {
        let body = Body::preset(&self.body).map_err(|e| e.to_string())?;
        let arm = |i: usize| body.arm(&self.names[i]).map(|a| a.robot.clone()).map_err(|e| e.to_string());
        let robots = [arm(0)?, arm(1)?];
        // The arms' homes: the references of the body's nominal shared calibration, where both arms start.
        let nominal = Bimanual::nominal_calibration([&robots[0], &robots[1]], &OperatorPair::default())
            .map_err(|e| e.to_string())?;
        let homes: Vec<Vec<f64>> = nominal.iter().map(|c| c.reference_q.clone().unwrap_or_default()).collect();
        let mirrored: Vec<TrackerPose> = poses
            .iter()
            .map(|p| TrackerPose {
                position: [p.position[0], -p.position[1], p.position[2]],
                orientation: mirror_orientation(p.orientation),
                ..*p
            })
            .collect();
        let refs: [&[TrackerPose]; 2] = if self.side == 0 { [poses, &mirrored] } else { [&mirrored, poses] };
        let cals = Bimanual::shared_calibration(refs, [&robots[0], &robots[1]], &self.operator, [&homes[0], &homes[1]])
            .map_err(|e| e.to_string())?;
        let [left, right] = cals;
        Ok(if self.side == 0 { left } else { right })
    }

    /// The event that says what was fitted.
    fn describe(&self, c: &Calibration) -> String {
        format!(
            "calibration.mode = body: {} in the shared frame of {}: operator centre {:?} m onto the body origin {:?} m, workspace scale {:.6}, eyes rotation {:?}",
            self.names[self.side], self.body, c.operator_shoulder, c.robot_shoulder, c.scale, c.eyes_rotation
        )
    }
}

/// Where the other arm of a two-arm body is, as the model last took it.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct OtherArmState {
    /// Its rest configuration (the body file's), rad: where it stands while `other_arm.connected` is false.
    rest_q: Vec<f64>,
    /// Its commanded configuration, rad (for `safety.other_arm_distance`).
    q: Vec<f64>,
    /// The box the guard has, rad.
    #[serde(default)]
    placed: Option<(Vec<f64>, Vec<f64>)>,
    /// The exact world of both arms, for `safety.other_arm_distance`, and this arm's own model (links, hand,
    /// body, scene) without the other arm, for `safety.min_distance` (both rebuilt after a restore).
    #[serde(skip)]
    world: Option<(SharedWorld, teleglove_core::collision::CollisionModel)>,
}

/// The exact world of an arm of a body and the other arm (see [`OtherArmState::world`]).
fn exact_world(config: &PipelineConfig) -> Option<(SharedWorld, teleglove_core::collision::CollisionModel)> {
    let safety = config.safety.as_ref()?;
    let other = safety.other_arm.as_ref()?;
    let world = SharedWorld::new([&config.robot, &other.robot]).ok()?;
    Some((world, config.robot.collision_model(&safety.scene).ok()?))
}

/// The path of a named resource file, `resources/<dir>/<name>.toml`, if it exists.
pub fn resource_file(resources: Option<&Path>, dir: &str, name: &str) -> Option<PathBuf> {
    let path = resources?.join(dir).join(format!("{name}.toml"));
    path.is_file().then_some(path)
}

fn read(path: &Path) -> Result<String, ModelError> {
    std::fs::read_to_string(path).map_err(|e| ModelError::Read { path: path.into(), reason: e.to_string() })
}

fn hand_file(p: &ModelParams, name: &str) -> Result<HandModel, ModelError> {
    let path = resource_file(p.resources.as_deref(), "hands", name).ok_or_else(|| ModelError::UnknownHand {
        name: name.into(),
        path: p.resources.as_ref().map(|r| r.join("hands").join(format!("{name}.toml"))),
    })?;
    HandModel::from_toml_str(&read(&path)?)
        .map_err(|e| ModelError::Invalid { what: format!("hand file {path:?}"), reason: e.to_string() })
}

/// `path` as the parameters name it: a relative path is in the FMU's resources (when the importer gave them).
fn in_resources(p: &ModelParams, path: &Path) -> PathBuf {
    match &p.resources {
        Some(dir) if path.is_relative() => dir.join(path),
        _ => path.to_path_buf(),
    }
}

/// An arm of a body preset (`ar601/left`): the arm in the shared world (its own links and hand and the body) and
/// the other arm of the body, with their `mirrored` flags and rest configurations; `None` for any other robot.
fn body_arms(p: &ModelParams) -> Option<(BodyArm, BodyArm)> {
    let (body, arm) = p.robot.split_once('/')?;
    let body = Body::preset(body).ok()?;
    let me = body.arm(arm).ok()?.clone();
    let other = body.arms().iter().find(|a| a.name != arm)?.clone();
    Some((me, other))
}

/// The robot by the one rule of `teleglove_core::robot_source` (a preset, a robot file `*.toml` or a URDF); a
/// relative path is a file in the FMU's `resources/` directory.
fn robot(p: &ModelParams) -> Result<Robot, ModelError> {
    let unknown = || ModelError::UnknownRobot { name: p.robot.clone(), path: p.resources.clone() };
    let source = RobotSource::parse(&p.robot, None, None).map_err(|e| match e {
        LoadError::Unknown { .. } => unknown(),
        e => ModelError::Invalid { what: format!("robot {:?}", p.robot), reason: e.to_string() },
    })?;
    let read = |path: &Path| std::fs::read_to_string(in_resources(p, path));
    source.load(&read).map_err(|e| ModelError::Invalid { what: format!("robot {:?}", p.robot), reason: e.to_string() })
}

/// The collision guard the parameters choose (see [`ModelParams::safety_scene`]).
fn safety(p: &ModelParams, robot: &Robot) -> Result<Option<SafetyConfig>, ModelError> {
    let invalid = |reason: String| ModelError::Invalid { what: format!("safety.scene {:?}", p.safety_scene), reason };
    if !(p.safety_margin.is_finite() && p.safety_margin >= 0.0) {
        return Err(ModelError::Invalid { what: "safety.margin".into(), reason: "not a distance >= 0 m".into() });
    }
    let config = match p.safety_scene.as_str() {
        "none" => return Ok(None),
        "default" => match teleglove_core::pipeline::guard_of_preset(robot) {
            Some(config) => config,
            None => return Ok(None),
        },
        file => {
            let path = in_resources(p, Path::new(file));
            let text = std::fs::read_to_string(&path).map_err(|e| invalid(format!("cannot read {path:?}: {e}")))?;
            SafetyConfig::new(Scene::from_toml_str(&text).map_err(|e| invalid(e.to_string()))?)
        }
    };
    Ok(Some(SafetyConfig { safety_margin_m: p.safety_margin, ..config }))
}

/// The saved calibration `calibration.file` names (or holds), checked for `robot` by the core's one loader (the
/// one `bridge --calibration` uses); `None` when the parameter is empty.
fn saved_calibration(p: &ModelParams, robot: &Robot) -> Result<Option<SavedCalibration>, ModelError> {
    let spec = p.calibration_file.trim();
    if spec.is_empty() {
        return Ok(None);
    }
    let (text, source) = if spec.starts_with('{') {
        (spec.to_owned(), "the inline JSON".to_owned())
    } else {
        let path = if spec.starts_with("file:") {
            crate::uri::file_uri_to_path(spec).ok_or_else(|| ModelError::Invalid {
                what: "calibration.file".into(),
                reason: format!("{spec:?} is not a local file: URI"),
            })?
        } else {
            in_resources(p, Path::new(spec))
        };
        let text =
            read(&path).map_err(|e| ModelError::Invalid { what: "calibration.file".into(), reason: e.to_string() })?;
        (text, format!("{path:?}"))
    };
    SavedCalibration::from_json(&text, robot)
        .map(Some)
        .map_err(|e| ModelError::Invalid { what: format!("calibration.file ({source})"), reason: e.to_string() })
}

fn scaled(l: JointLimits, vel: f64, acc: f64) -> JointLimits {
    JointLimits { max_vel: l.max_vel * vel, max_acc: l.max_acc * acc, max_jerk: l.max_jerk * acc, ..l }
}

impl Model {
    /// Builds the model from its parameters.
    pub fn new(p: &ModelParams) -> Result<Self, ModelError> {
        // An arm of a two-arm body: the shared world's robot (its own links and hand and the body); the other arm
        // is the guard's moving obstacle, at rest until `other_arm.connected` (see `Model::set_other_arm`).
        let arms = body_arms(p);
        let mut robot = match &arms {
            Some((me, _)) => me.robot.clone(),
            None => robot(p)?,
        };
        if robot.arm.dof() != N_ARM {
            return Err(ModelError::ArmDof { name: robot.name, got: robot.arm.dof() });
        }
        if !p.robot_hand_file.is_empty() {
            robot.hand.model = hand_file(p, &p.robot_hand_file)?;
        }
        if p.velocity_scale != 1.0 || p.acceleration_scale != 1.0 {
            let (v, a) = (p.velocity_scale, p.acceleration_scale);
            let mut joints = robot.arm.joints().to_vec();
            for j in &mut joints {
                j.limits = scaled(j.limits, v, a);
            }
            robot.arm = Chain::new(joints, *robot.arm.flange(), *robot.arm.base(), *robot.arm.tool())
                .map_err(|e| ModelError::Invalid { what: "scaled arm limits".into(), reason: e.to_string() })?;
            robot.hand.limits = scaled(robot.hand.limits, v, a);
        }
        let saved = saved_calibration(p, &robot)?;
        let mirrored = arms.as_ref().is_some_and(|(me, _)| me.mirrored);
        let operator_hand = if p.operator_hand_file.is_empty() {
            let hand = HandModel::human(saved.as_ref().map_or(p.operator_hand_length, |s| s.hand_length_m))
                .map_err(|e| ModelError::Invalid { what: "hand.operator.length".into(), reason: e.to_string() })?;
            // The mirrored arm of a body is driven by the operator's other hand, the mirror image.
            if mirrored { hand.mirrored() } else { hand }
        } else {
            hand_file(p, &p.operator_hand_file)?
        };
        let calibration = match &p.calibration {
            _ if saved.is_some() => saved.as_ref().map(|s| s.calibration.clone()),
            CalibrationChoice::Explicit(c) => Some(Calibration {
                eyes_rotation: c.eyes_rotation,
                operator_shoulder: p.operator_shoulder,
                robot_shoulder: c.robot_shoulder,
                scale: c.scale,
                hand_to_tool: c.hand_to_tool,
                reference_q: None,
            }),
            CalibrationChoice::Fit { .. } | CalibrationChoice::Nominal | CalibrationChoice::Body { .. } => None,
        };
        if matches!(p.calibration, CalibrationChoice::Body { .. }) && arms.is_none() && saved.is_none() {
            return Err(ModelError::Invalid {
                what: "calibration.mode = body".into(),
                reason: format!("{:?} is no arm of a two-arm body (e.g. ar601/left)", p.robot),
            });
        }
        let bend = match p.bend.as_ref().map(bend_calibration).transpose()? {
            None => saved.as_ref().and_then(|s| s.bend.clone()),
            own => own,
        };
        if p.glove_kind == GloveKind::Bend && bend.is_none() {
            return Err(ModelError::Invalid {
                what: "glove.kind = bend".into(),
                reason: "bend frames need a bend calibration: set bend.calibrated = true and the bend.<finger>.* \
                         polynomials"
                    .into(),
            });
        }
        let mut config = PipelineConfig::calibrated(robot, operator_hand, calibration, bend);
        // The operator's shoulder is given for the left arm; the mirrored arm's is its mirror image.
        let [x, y, z] = p.operator_shoulder;
        let shoulder = if mirrored { [x, -y, z] } else { [x, y, z] };
        config.operator = OperatorBody { shoulder, arm_m: p.operator_arm_length };
        config.control_period_s = p.control_period;
        config.input_period_s = p.input_period;
        config.stale_timeout_s = p.stale_timeout;
        config.start_time_s = p.start_time;
        config.safety = safety(p, &config.robot)?;
        if let (Some(safety), Some((_, other))) = (config.safety.as_mut(), &arms) {
            safety.other_arm = Some(OtherArm { robot: other.robot.clone(), q: other.rest_q.clone() });
        }
        if let Some((me, other)) = &arms {
            // Both arms of the body at the default home would reach into each other: an arm of a body starts at
            // the reference configuration of the body's shared nominal calibration (one map from the operator's
            // body centre to the body's), which `nominal` also takes as its calibration.
            let side = usize::from(me.mirrored);
            let robots = if side == 0 { [&config.robot, &other.robot] } else { [&other.robot, &config.robot] };
            let shared = Bimanual::nominal_calibration(robots, &OperatorPair::default())
                .map_err(|e| ModelError::Invalid { what: format!("robot {:?}", p.robot), reason: e.to_string() })?;
            let [c0, c1] = shared;
            let mine = if side == 0 { c0 } else { c1 };
            config.home_q.clone_from(&mine.reference_q);
            if saved.is_none() && p.calibration == CalibrationChoice::Nominal {
                config.calibration = Some(mine);
            }
        }
        let other = match (&config.safety, &arms) {
            (Some(_), Some((_, other))) => {
                Some(OtherArmState { rest_q: other.rest_q.clone(), q: other.rest_q.clone(), placed: None, world: None })
            }
            _ => None,
        };
        let pipeline = Pipeline::new(config)
            .map_err(|e| ModelError::Invalid { what: "pipeline".into(), reason: e.to_string() })?;
        let window = match p.calibration {
            _ if saved.is_some() => None,
            CalibrationChoice::Fit { duration_s } | CalibrationChoice::Body { duration_s } => {
                Some(CalibrationWindow { duration_s, poses: Vec::new() })
            }
            _ => None,
        };
        let mut model = Model {
            pipeline,
            window,
            target: None,
            position_residual: 0.0,
            rotation_residual: 0.0,
            outputs: Outputs::default(),
            clutch: Clutch::new(p.clutch),
            other,
            body: match (&p.calibration, &arms) {
                (CalibrationChoice::Body { .. }, Some((me, other))) => Some(BodyCalibration {
                    body: p.robot.split_once('/').map(|(b, _)| b.to_owned()).unwrap_or_default(),
                    names: if me.mirrored {
                        [other.name.clone(), me.name.clone()]
                    } else {
                        [me.name.clone(), other.name.clone()]
                    },
                    side: usize::from(me.mirrored),
                    operator: OperatorPair { left_shoulder: p.operator_shoulder, arm_m: p.operator_arm_length },
                }),
                _ => None,
            },
        };
        model.fill_outputs();
        Ok(model)
    }

    /// The outputs of the last step (before any step: the initial state, at rest at the home pose).
    pub fn outputs(&self) -> &Outputs {
        &self.outputs
    }

    /// The pipeline inside.
    pub fn pipeline(&self) -> &Pipeline {
        &self.pipeline
    }

    /// Whether the model is still collecting the tracker poses of a fitted calibration.
    pub fn calibrating(&self) -> bool {
        self.window.is_some()
    }

    /// Hands one glove frame and one tracker pose to the pipeline (the pose to the calibration window instead,
    /// while it is open). Returns why inputs were rejected, if any, and what happened.
    pub fn push(&mut self, glove: &GloveFrame, pose: &TrackerPose) -> PushOutcome {
        let mut out = PushOutcome::default();
        match self.clutch.push_glove(&mut self.pipeline, glove) {
            Ok(Transition::None) => {}
            Ok(t) => out.events.push(format!("glove gesture: {t:?} (clutch {})", self.clutch.state().as_str())),
            // Under the latched stop every input is refused: the output clutch.state says so, once.
            Err(Rejected::Stopped) => {}
            Err(e) => out.warnings.push(format!("glove frame rejected: {e}")),
        }
        if let Some(window) = &mut self.window {
            let first = window.poses.first().map_or(pose.t, |p| p.t);
            if pose.t <= first + window.duration_s + WINDOW_EPS_S {
                window.poses.push(*pose);
                return out;
            }
            let window = self.window.take().expect("the window is open");
            let fitted = match &self.body {
                Some(body) => body.calibration(&window.poses).and_then(|c| {
                    out.events.push(body.describe(&c));
                    self.pipeline.set_calibration(c).map_err(|e| e.to_string())
                }),
                None => self.pipeline.calibrate(&window.poses).map_err(|e| e.to_string()),
            };
            match fitted {
                Ok(()) => {
                    // Calibrating sends the arm to the new reference; a disengaged (or stopped) arm holds instead,
                    // and the next engage re-anchors from where it stands.
                    if self.clutch.state() != EngageState::Engaged {
                        self.pipeline.hold_arm();
                    }
                    let c = self.pipeline.calibration();
                    out.events.push(format!(
                        "calibrated from the {} tracker poses of the first {} s: workspace scale {:.4}, robot \
                         shoulder {:?} m",
                        window.poses.len(),
                        window.duration_s,
                        c.scale,
                        c.robot_shoulder
                    ));
                }
                Err(e) => out.warnings.push(format!(
                    "calibration.mode = fit: cannot fit the calibration from the {} tracker poses of the first {} s \
                     ({e}); using the nominal calibration instead",
                    window.poses.len(),
                    window.duration_s
                )),
            }
        }
        match self.clutch.push_pose(&mut self.pipeline, pose) {
            Ok(()) if self.clutch.state() == EngageState::Engaged => {
                self.target = self.pipeline.target_pose(&self.clutch.anchor().apply(pose));
                self.update_residuals();
            }
            Ok(()) | Err(Rejected::Stopped) => {}
            Err(e) => out.warnings.push(format!("tracker pose rejected: {e}")),
        }
        out
    }

    /// A clutch input (the engage flag, the latched stop, its reset); returns what it did.
    pub fn clutch(&mut self, input: ClutchInput) -> Transition {
        self.clutch.input(&mut self.pipeline, input)
    }

    /// The clutch's state.
    pub fn clutch_state(&self) -> EngageState {
        self.clutch.state()
    }

    /// The distance between the tool at the arm's joint target and the hand target.
    fn update_residuals(&mut self) {
        let Some(target) = &self.target else { return };
        let tool = self.pipeline.config().robot.arm.fk(self.pipeline.arm_target());
        self.position_residual = (target.translation.vector - tool.translation.vector).norm();
        self.rotation_residual = rotation_distance(&target.rotation, &tool.rotation);
    }

    /// Whether this arm has another arm in its world (an arm of a two-arm body, with the guard on).
    pub fn has_other_arm(&self) -> bool {
        self.other.is_some()
    }

    /// Puts the other arm of a two-arm body at `q` (rad) and anywhere in the joint box spanned by `lo`, `hi` and
    /// `q` (where it is until the next communication point: its instance's motion box), or at rest (`None`).
    /// Returns `false` (the arm then keeps clear of the other arm's whole reach, fail-safe) for a wrong length or a
    /// non-finite value, and without another arm.
    pub fn set_other_arm(&mut self, other: Option<[&[f64]; 3]>) -> bool {
        let Some(o) = self.other.as_mut() else { return false };
        let rest = o.rest_q.clone();
        let [q, lo, hi] = other.unwrap_or([&rest, &rest, &rest]);
        if q.len() != lo.len() || q.len() != hi.len() {
            self.pipeline.set_other_arm_box(&[], &[]);
            return false;
        }
        let lo: Vec<f64> = lo.iter().zip(q).map(|(a, b)| a.min(*b)).collect();
        let hi: Vec<f64> = hi.iter().zip(q).map(|(a, b)| a.max(*b)).collect();
        if o.placed.as_ref().is_some_and(|(l, h)| *l == lo && *h == hi) && q.iter().all(|v| v.is_finite()) {
            // The same box as before: nothing to tell the guard (a new box forgets its cached distances).
            o.q = q.to_vec();
            return true;
        }
        o.placed = Some((lo.clone(), hi.clone()));
        // A NaN survives min/max only where both are NaN; the pipeline refuses any left (fail-safe).
        let finite = q.iter().all(|v| v.is_finite());
        let ok = self.pipeline.set_other_arm_box(&lo, &hi) && finite;
        if !finite {
            self.pipeline.set_other_arm_box(&[], &[]);
        }
        if !ok {
            o.placed = None;
        }
        if ok {
            o.q = q.to_vec();
        }
        ok
    }

    /// Runs one control period.
    pub fn step(&mut self) -> &Outputs {
        self.pipeline.step();
        self.fill_outputs();
        &self.outputs
    }

    fn fill_outputs(&mut self) {
        let row = self.pipeline.row();
        let o = &mut self.outputs;
        o.arm_q.copy_from_slice(&row.pos[..N_ARM]);
        o.arm_qd.copy_from_slice(&row.vel[..N_ARM]);
        let hand = &self.pipeline.config().robot.hand.model;
        for f in 0..N_FINGERS {
            for j in 0..N_PHALANGES {
                o.finger_q[f][j] = row.pos[N_ARM + f * N_PHALANGES + j];
                o.finger_qd[f][j] = row.vel[N_ARM + f * N_PHALANGES + j];
            }
            let [dx, dy] = hand.fingers[f].tip_in_plane(o.finger_q[f]);
            o.phi[f] = finger::phi_in_plane(dx, dy).unwrap_or_else(|_| dx.atan2(dy));
        }
        o.status = i32::from(row.status.code());
        o.position_residual = self.position_residual;
        o.rotation_residual = self.rotation_residual;
        o.reachable = self.target.is_some()
            && self.position_residual <= REACH_POSITION_TOL_M
            && self.rotation_residual <= REACH_ROTATION_TOL_RAD;
        let stats = self.pipeline.stats();
        o.rejected = i32::try_from(stats.n_glove_rejected + stats.n_poses_rejected).unwrap_or(i32::MAX);
        o.min_distance = self.pipeline.min_distance_m().unwrap_or(-1.0);
        let q: [f64; N_ARM] = o.arm_q;
        match self.other.as_mut() {
            Some(other) => {
                let (mut lo, mut hi) = ([0.0; N_ARM], [0.0; N_ARM]);
                self.pipeline.motion_box(&mut lo, &mut hi);
                let o = &mut self.outputs;
                (o.box_min, o.box_max) = (lo, hi);
                if other.world.is_none() {
                    other.world = exact_world(self.pipeline.config());
                }
                // Exact distances: the guard's own figure holds the other arm as its inflated motion box (a bound,
                // far below the true distance while the other arm moves).
                match other.world.as_mut() {
                    Some((world, own)) => {
                        o.other_arm_distance = world.arm_distance(&q, &other.q);
                        o.min_distance = own.distances(&q).distance_m.min(o.other_arm_distance);
                    }
                    None => o.other_arm_distance = -1.0,
                }
            }
            None => {
                let o = &mut self.outputs;
                (o.box_min, o.box_max) = (q, q);
                o.other_arm_distance = -1.0;
            }
        }
    }
}

/// Fingertips of the straight human hand of this length, m, in the hand frame.
pub fn straight_fingertips(hand_length_m: f64) -> [[f64; 3]; N_FINGERS] {
    let hand = HandModel::human(hand_length_m).expect("the default hand length is valid");
    std::array::from_fn(|f| hand.fingertip(f, [0.0; 3], 0.0))
}

#[cfg(test)]
mod tests {
    use teleglove_core::frame::GloveData;

    use super::*;
    use crate::variables::defaults;

    fn params(calibration: CalibrationChoice) -> ModelParams {
        ModelParams {
            robot: defaults::ROBOT.into(),
            glove_kind: GloveKind::Fingertips,
            operator_hand_length: defaults::OPERATOR_HAND_LENGTH_M,
            operator_hand_file: String::new(),
            robot_hand_file: String::new(),
            calibration,
            calibration_file: String::new(),
            operator_shoulder: defaults::OPERATOR_SHOULDER_M,
            operator_arm_length: defaults::OPERATOR_ARM_M,
            bend: None,
            velocity_scale: 1.0,
            acceleration_scale: 1.0,
            control_period: 1e-3,
            input_period: 0.01,
            stale_timeout: 0.1,
            start_time: 0.0,
            resources: None,
            safety_scene: defaults::SAFETY_SCENE.into(),
            safety_margin: defaults::SAFETY_MARGIN_M,
            clutch: ClutchConfig::default(),
        }
    }

    /// Runs the communication steps `steps` (10 ms each) with the hand at `position(k)`; returns the outcomes.
    /// A calibration window that closes while the clutch is open calibrates but leaves the arm where it holds;
    /// the engage then continues from there (re-anchored), and nothing moves towards the reference.
    #[test]
    fn a_window_closing_while_disengaged_calibrates_and_holds() {
        let mut model = Model::new(&params(CalibrationChoice::Fit { duration_s: 0.1 })).unwrap();
        let home = model.outputs().arm_q;
        let hand = [0.45, 0.1, -0.25];
        run(&mut model, 0..5, |_| hand);
        assert_eq!(model.clutch(ClutchInput::Engage(false)), Transition::Disengaged);
        let outcomes = run(&mut model, 5..100, |_| hand);
        assert!(!model.calibrating());
        assert!(outcomes.iter().any(|o| o.events.iter().any(|e| e.contains("calibrated from"))), "{outcomes:?}");
        assert_eq!(model.outputs().arm_q, home, "disengaged, the arm holds through the calibration");
        assert_eq!(model.clutch(ClutchInput::Engage(true)), Transition::Engaged);
        run(&mut model, 100..300, |_| hand);
        // Re-anchored on the tool's position where the arm stood (the orientation follows the hand's, as the
        // position anchor does): the tool stays where it was.
        let chain = model.pipeline().config().robot.arm.clone();
        let tool = |q: &[f64]| chain.fk(q).translation.vector;
        let moved = (tool(&model.outputs().arm_q) - tool(&home)).norm();
        assert!(moved < 1e-4, "re-engaged with the hand held still, the tool stays where it stood: {moved} m");
        // Engaged through the window (the default), the arm goes to the reference: its tool moves.
        let mut engaged = Model::new(&params(CalibrationChoice::Fit { duration_s: 0.1 })).unwrap();
        run(&mut engaged, 0..300, |_| hand);
        let moved = (tool(&engaged.outputs().arm_q) - tool(&home)).norm();
        assert!(moved > 1e-2, "engaged, the arm goes to its reference: {moved} m");
    }

    fn run(model: &mut Model, steps: std::ops::Range<usize>, position: impl Fn(usize) -> [f64; 3]) -> Vec<PushOutcome> {
        let tips = straight_fingertips(defaults::OPERATOR_HAND_LENGTH_M);
        steps
            .map(|k| {
                let t = k as f64 * 0.01;
                let glove = GloveFrame { seq: k as u64, t, data: GloveData::Fingertips { tips } };
                let pose = TrackerPose { seq: k as u64, t, position: position(k), orientation: [1.0, 0.0, 0.0, 0.0] };
                let out = model.push(&glove, &pose);
                for _ in 0..10 {
                    model.step();
                }
                out
            })
            .collect()
    }

    /// Runs a model of `robot` with `calibration` for 0.3 s with the hand held at `position`, `orientation`
    /// (operator frame); returns the model and its events.
    fn held(robot: &str, calibration: CalibrationChoice, position: [f64; 3], orientation: [f64; 4]) -> (Model, String) {
        let mut model = Model::new(&ModelParams { robot: robot.into(), ..params(calibration) }).unwrap();
        let tips = straight_fingertips(defaults::OPERATOR_HAND_LENGTH_M);
        let mut events = String::new();
        for k in 0..30 {
            let t = k as f64 * 0.01;
            let glove = GloveFrame { seq: k, t, data: GloveData::Fingertips { tips } };
            let out = model.push(&glove, &TrackerPose { seq: k, t, position, orientation });
            assert!(out.warnings.is_empty(), "{robot}: {:?}", out.warnings);
            events.push_str(&out.events.join("\n"));
            for _ in 0..10 {
                model.step();
            }
        }
        (model, events)
    }

    /// `calibration.mode = body`: two instances, one per arm of `ar601`, each fitted from its own hand only, map
    /// both hands with one map (the same operator centre, body origin, scale and eyes rotation), so the vector
    /// between the mapped hands is the vector between the hands scaled and turned, to rounding; the left arm's
    /// calibration is exactly `Bimanual::calibrate`'s. Each arm fitted on its own (`fit`) does not keep that
    /// vector. Mode `body` on a single-arm robot is an error.
    #[test]
    fn body_mode_maps_both_hands_in_one_shared_frame() {
        use teleglove_core::pipeline::calibration::NOMINAL_HAND_ORIENTATION;
        let s = OperatorPair::default();
        let (l, r) = (s.shoulder(0), s.shoulder(1));
        // Two hands that are not each other's mirror image.
        let hands = [[l[0] + 0.40, l[1] + 0.03, l[2] + 0.02], [r[0] + 0.36, r[1] - 0.05, r[2] - 0.04]];
        let orientations = [NOMINAL_HAND_ORIENTATION, mirror_orientation(NOMINAL_HAND_ORIENTATION)];
        let robots = ["ar601/left", "ar601/right"];
        let gap = |mode: CalibrationChoice| {
            let models: Vec<(Model, String)> =
                (0..2).map(|i| held(robots[i], mode.clone(), hands[i], orientations[i])).collect();
            let cals: Vec<Calibration> = models.iter().map(|(m, _)| m.pipeline().calibration().clone()).collect();
            let pose = |i: usize| teleglove_core::geometry::pose_from_parts(hands[i], orientations[i]).unwrap();
            let v = |p: [f64; 3]| {
                teleglove_core::geometry::pose_from_parts(p, [1.0, 0.0, 0.0, 0.0]).unwrap().translation.vector
            };
            let mapped = cals[0].map(&pose(0)).translation.vector - cals[1].map(&pose(1)).translation.vector;
            let eyes = teleglove_core::geometry::pose_from_parts([0.0; 3], cals[0].eyes_rotation).unwrap();
            let expected = eyes.transform_vector(&((v(hands[0]) - v(hands[1])) * cals[0].scale));
            ((mapped - expected).norm(), models, cals)
        };
        let (err, models, cals) = gap(CalibrationChoice::Body { duration_s: 0.1 });
        assert!(err < 1e-12, "the vector between the mapped hands is off by {err} m");
        assert_eq!(cals[0].operator_shoulder, s.centre());
        assert_eq!(
            (cals[0].operator_shoulder, cals[0].robot_shoulder),
            (cals[1].operator_shoulder, cals[1].robot_shoulder)
        );
        assert_eq!((cals[0].scale, cals[0].eyes_rotation), (cals[1].scale, cals[1].eyes_rotation));
        assert!(models.iter().all(|(_, events)| events.contains("calibration.mode = body")));
        // The left arm: exactly the shared world's calibration of these two hands (`Bimanual::calibrate`'s).
        let body = Body::preset("ar601").unwrap();
        let robots = [&body.arm("left").unwrap().robot, &body.arm("right").unwrap().robot];
        let nominal = Bimanual::nominal_calibration(robots, &s).unwrap();
        let homes = [nominal[0].reference_q.clone().unwrap(), nominal[1].reference_q.clone().unwrap()];
        let refs: Vec<Vec<TrackerPose>> = (0..2)
            .map(|i| {
                (0..11)
                    .map(|k| TrackerPose {
                        seq: k,
                        t: k as f64 * 0.01,
                        position: hands[i],
                        orientation: orientations[i],
                    })
                    .collect()
            })
            .collect();
        let shared = Bimanual::shared_calibration([&refs[0], &refs[1]], robots, &s, [&homes[0], &homes[1]]).unwrap();
        assert_eq!(cals[0], shared[0]);
        assert_eq!((cals[1].scale, cals[1].operator_shoulder), (shared[1].scale, shared[1].operator_shoulder));
        // Each arm on its own.
        let (err_fit, ..) = gap(CalibrationChoice::Fit { duration_s: 0.1 });
        assert!(err_fit > 0.01, "fitted one by one, the arms keep the vector to {err_fit} m");
        let single =
            Model::new(&ModelParams { robot: "paper".into(), ..params(CalibrationChoice::Body { duration_s: 0.1 }) });
        assert!(matches!(single, Err(ModelError::Invalid { .. })));
    }

    /// The default: the poses of the first 0.1 s (11 poses at 100 Hz, both ends included) are the reference, the arm
    /// holds its initial pose meanwhile, and from then on the held hand maps onto the calibration's reference
    /// configuration: the arm moves there smoothly and rests there, the tool on the hand's target.
    #[test]
    fn fit_calibrates_on_the_first_poses_and_holds_home_meanwhile() {
        let mut model = Model::new(&params(CalibrationChoice::Fit { duration_s: 0.1 })).unwrap();
        let home = model.outputs().arm_q;
        let hand = [0.45, 0.1, -0.25];
        let outcomes = run(&mut model, 0..11, |_| hand);
        assert!(model.calibrating());
        assert!(outcomes.iter().all(|o| o.warnings.is_empty() && o.events.is_empty()), "{outcomes:?}");
        assert_eq!(model.outputs().arm_q, home, "the arm holds its initial pose while calibrating");
        let outcomes = run(&mut model, 11..300, |_| hand);
        assert!(!model.calibrating());
        assert!(outcomes[0].events[0].contains("calibrated from the 11 tracker poses"), "{outcomes:?}");
        assert!(outcomes.iter().all(|o| o.warnings.is_empty()), "{outcomes:?}");
        let reference = model.pipeline().calibration().reference_q.clone().unwrap();
        let off = model.outputs().arm_q.iter().zip(&reference).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        // Within the control loop's IK acceptance (10 µm, 0.1 mrad): the reference configuration keeps the guard's
        // clearance (44 mm here), and the IK stops 3.4 µrad from it.
        assert!(off < 1e-5, "the calibrated hand maps onto the reference configuration: {off} rad away");
        assert!(model.outputs().position_residual < 1e-5);
    }

    /// A hand that moves more than 5 cm during the window cannot be the reference: a warning, and the nominal
    /// calibration is used (the same arm motion as a model built with the nominal calibration).
    #[test]
    fn a_moving_hand_falls_back_to_the_nominal_calibration() {
        let moving = |k: usize| [0.45 + 0.02 * k as f64, 0.1, -0.25];
        let mut fit = Model::new(&params(CalibrationChoice::Fit { duration_s: 0.1 })).unwrap();
        let outcomes = run(&mut fit, 0..12, moving);
        assert!(outcomes[11].warnings[0].contains("using the nominal calibration"), "{outcomes:?}");
        let mut nominal = Model::new(&params(CalibrationChoice::Nominal)).unwrap();
        assert_eq!(fit.pipeline().calibration(), nominal.pipeline().calibration());
        run(&mut nominal, 0..12, moving);
        assert_ne!(fit.outputs().arm_q, nominal.outputs().arm_q, "the nominal model followed the first poses too");
    }

    /// A fitted polynomial goes through the FMU's parameters unchanged: the same φ, bit for bit, for every reading.
    #[test]
    fn bend_parameters_reproduce_a_fitted_polynomial() {
        let pairs: Vec<(f64, f64)> =
            (0..12).map(|k| (80.0 + 70.0 * k as f64, 0.1 * k as f64 + 0.002 * (k * k) as f64)).collect();
        let fitted = BendPolynomial::fit(&pairs, 3).unwrap();
        let finger = BendFinger::from_polynomial(&fitted);
        let calibration = bend_calibration(&[finger; N_FINGERS]).unwrap();
        for reading in 0..=teleglove_core::frame::ADC_MAX {
            assert_eq!(calibration.phi[2].eval(reading).unwrap(), fitted.eval(reading).unwrap(), "reading {reading}");
        }
        let bad = BendFinger { half_span: 0.0, ..finger };
        assert!(matches!(bend_calibration(&[bad; N_FINGERS]), Err(ModelError::Invalid { .. })));
    }

    /// The bend glove needs its polynomials: without them the model is not built, with a message saying what to set.
    /// `safety.scene`: "default" (the default) guards with the preset's scene, "none" opts out (min_distance -1),
    /// a scene file (absolute, or relative to the resources) replaces the preset's scene: a sphere right at the
    /// paper arm's tool shows in min_distance, and a file that does not parse is refused with its name.
    #[test]
    fn the_scene_parameter_takes_default_none_or_a_file() {
        let mut p = params(CalibrationChoice::Nominal);
        assert_eq!(p.safety_scene, "default");
        let mut model = Model::new(&p).unwrap();
        model.step();
        let guarded = model.outputs().min_distance;
        assert!(guarded >= defaults::SAFETY_MARGIN_M, "{guarded}");

        p.safety_scene = "none".into();
        let mut model = Model::new(&p).unwrap();
        model.step();
        assert_eq!(model.outputs().min_distance, -1.0);

        let dir = std::env::temp_dir().join(format!("teleglove-fmu-scene-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let robot = teleglove_core::robot::Robot::preset("paper").unwrap();
        let mut home = Model::new(&params(CalibrationChoice::Nominal)).unwrap();
        home.step();
        let tool = robot.arm.fk(&home.outputs().arm_q).translation.vector;
        // A ball of 5 cm whose surface is 0.2 m from the tool: the smallest distance is at most that.
        let ball = format!(
            "[[sphere]]\nname = \"lamp\"\ncenter = [{}, {}, {}]\nradius = 0.05\n",
            tool.x,
            tool.y,
            tool.z + 0.25
        );
        std::fs::write(dir.join("lamp.toml"), ball).unwrap();
        p.resources = Some(dir.clone());
        p.safety_scene = "lamp.toml".into();
        let mut model = Model::new(&p).unwrap();
        model.step();
        let d = model.outputs().min_distance;
        assert!((defaults::SAFETY_MARGIN_M..=0.2 + 1e-9).contains(&d), "{d}");

        std::fs::write(dir.join("bad.toml"), "[[sphere]]\nradius = -1\n").unwrap();
        p.safety_scene = "bad.toml".into();
        let e = Model::new(&p).unwrap_err();
        assert!(e.to_string().contains("bad.toml"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bend_glove_without_a_calibration_is_refused() {
        let mut p = params(CalibrationChoice::Nominal);
        p.glove_kind = GloveKind::Bend;
        let e = Model::new(&p).unwrap_err();
        assert!(e.to_string().contains("bend.calibrated"), "{e}");
    }
}
