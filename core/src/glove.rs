//! From one glove's raw frames to the operator's hand: hand orientation, finger joint angles, fingertips and the
//! fingertip polar angles φ (formula 1), for every kind of glove ([`GloveData`]).
//!
//! [`GloveProcessor`] (one per glove) turns each [`GloveFrame`] into a [`HandReading`]:
//! - **Inertial** (16 IMUs): one [`Fusion`] per IMU. The hand's orientation in the operator frame comes from the hand
//!   IMU (9D by default). Finger joints come from the **relative orientation of adjacent segments using the 6D
//!   (magnetometer-free) orientations**, so a magnetic disturbance cannot bend a finger. Each 6D orientation has its
//!   own, slowly drifting heading; a heading offset per segment (a rotation about the vertical) is estimated from the
//!   joints' kinematic constraints, a magnetometer-free method after Laidig, Seel et al.:
//!   - PIP and DIP (and the thumb's MCP and IP) are hinges: the hinge axis (segment z) is the same in parent and
//!     child, which fixes the child's heading offset whenever that axis is not vertical;
//!   - MCP (thumb: CMC) is a universal joint, spread about the finger plane's x axis fixed in the hand, then flexion
//!     about the proximal segment's z: the two axes stay orthogonal, which fixes the offset where observable.
//!
//!   The offsets follow these constraints with the time constant [`GloveConfig::heading_tau_s`] (faster during the
//!   first frames), weighted by how well the constraint observes the heading. Then the flexion angles (and MCP
//!   spread) follow from the relative rotations, the fingertip from [`FingerModel::fingertip`] with the operator's
//!   phalanx lengths, and φ from formula 1.
//! - **Bend** (one flex sensor per finger): the calibrated polynomials of a [`BendCalibration`] map each reading to φ
//!   and to the three joint angles; the robot's θ' is the pipeline's business.
//! - **Joints** (gloves that measure each joint): the angles pass through, clamped into
//!   [`GloveConfig::joint_limits`] when given.
//! - **Fingertips**: φ directly from the tips; joints are the operator finger's equal angles for that φ.
//!
//! # Frames
//! Segment frames follow `glove-emulator`'s skeleton: the hand segment is the hand frame (see [`crate::frame`]);
//! every phalanx frame has y along the bone, x palmar (the flexion direction) and z = x × y, and with every joint at
//! zero it is the finger plane's frame (`[flexion, straight, normal]` of [`FingerModel`]). Flexion is a rotation about
//! the segment's −z, spread a rotation of the finger plane about its x at the base. Each IMU is mounted on its segment
//! with the constant rotation [`GloveConfig::imu_mounting`] (`q_imu = q_segment · mounting`), by default
//! [`mounting::imu_mounting`]: the glove's layout ([`mounting`]) is defined here, and the emulator mounts its IMUs
//! with it.
//!
//! # Bad input
//! A frame is checked whole before any filter sees it: a NaN or an infinite value, an ADC reading outside 0..=1023,
//! a time stamp that does not increase, a bend frame without calibration, or a frame without any sensor is rejected
//! with a [`GloveError`], and the processor's state stays exactly as it was. A missing IMU (`None`) is a dropout, not
//! an error: the affected fingers keep their last values and are flagged in [`HandReading::stale`].

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::{
    bend::{BendError, BendPolynomial},
    finger::{self, FingerError},
    frame::{ADC_MAX, FINGER_NAMES, GloveData, GloveFrame, ImuSample, N_FINGERS, N_PHALANGES},
    fusion::{Fusion, FusionConfig, FusionError, FusionMode, Step, validate_sample},
    hand::{FingerModel, HandError, HandModel},
    limits::JointLimits,
};

pub mod mounting;

/// The rotation from the fusion's 9D earth frame (ENU: x east, y magnetic north, z up) to the operator frame when the
/// operator faces magnetic north (operator x forward = north, y left = west, z up): a quarter turn about z.
pub fn enu_to_operator_facing_north() -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -std::f64::consts::FRAC_PI_2)
}

/// The settings of a [`GloveProcessor`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GloveConfig {
    /// The operator's hand: finger bases, finger planes and phalanx lengths (m).
    pub hand: HandModel,
    /// Orientation fusion settings of the finger IMUs (rate in Hz, gaps, time constants).
    pub fusion: FusionConfig,
    /// Orientation fusion settings of the hand IMU. Its rate must be the fingers' (one glove, one clock).
    pub hand_fusion: FusionConfig,
    /// Fusion mode of the hand's orientation (the fingers always use 6D).
    pub hand_mode: FusionMode,
    /// Rotation from the fusion's earth frame to the operator frame, `[w, x, y, z]`. For 9D this is the operator's
    /// heading relative to magnetic north ([`enu_to_operator_facing_north`] by default); for 6D the 6D frame's
    /// arbitrary heading makes it a calibration value.
    pub earth_to_operator: [f64; 4],
    /// Each IMU's orientation relative to its segment, `[w, x, y, z]` (`q_imu = q_segment · mounting`).
    pub imu_mounting: [f64; 4],
    /// Time constant of the kinematic heading correction between adjacent segments, s.
    pub heading_tau_s: f64,
    /// Limits applied to measured joint angles in the per-joint mode (rad); `None` passes them unchanged.
    pub joint_limits: Option<JointLimits>,
    /// The bend sensors' calibration, needed for bend frames.
    pub bend: Option<BendCalibration>,
}

impl GloveConfig {
    /// Defaults for an operator hand and a sensor rate (Hz): 9D hand orientation, operator facing north, the
    /// emulator's mounting, a 2 s heading constant, no joint limits, no bend calibration.
    ///
    /// The hand IMU runs the full VQF (motion and rest bias estimation, magnetic disturbance rejection) with
    /// shorter time constants than VQF's defaults (τ_acc 1.5 s, τ_mag 3 s): a consumer IMU's residual gyroscope
    /// bias b (about 0.25 °/s for a calibrated BNO055) leaves a steady error of about b·τ while the hand never rests
    /// long enough for VQF's rest bias estimation, which the defaults (3 s, 9 s) turn into 1-2°; the price is more
    /// sensitivity to linear acceleration and magnetic noise.
    ///
    /// The 15 finger IMUs run [`FusionConfig::lean_6d`] (no bias estimation, no magnetometer: 60 % of a full step,
    /// which keeps a 16-IMU frame within its time budget) with τ_acc 1.5 s, which bounds the unlearnt bias's
    /// inclination error to about b·1.5 s. On the emulated scenarios this is more accurate than the full filter
    /// with the default τ_acc (0.68-1.61° against 0.82-1.75° joint RMS, seed 4). Not learning the bias costs where a
    /// joint's heading is unobservable for long: a flat hand resting palm down lets the proximal phalanges' heading
    /// offsets (their spread) drift at the bias rate until the hand moves again.
    pub fn new(hand: HandModel, rate_hz: f64) -> Self {
        let q = |q: UnitQuaternion<f64>| [q.w, q.i, q.j, q.k];
        Self {
            hand,
            fusion: FusionConfig { tau_acc_s: 1.5, ..FusionConfig::lean_6d(rate_hz) },
            hand_fusion: FusionConfig { tau_acc_s: 1.5, tau_mag_s: 3.0, ..FusionConfig::new(rate_hz) },
            hand_mode: FusionMode::Marg9d,
            earth_to_operator: q(enu_to_operator_facing_north()),
            imu_mounting: q(mounting::imu_mounting()),
            heading_tau_s: 2.0,
            joint_limits: None,
            bend: None,
        }
    }
}

/// Which IMU of the inertial glove.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ImuId {
    /// The IMU on the back of the hand.
    Hand,
    /// The IMU on a phalanx: finger 0..5 (thumb first), phalanx 0..3 (proximal first).
    Phalanx { finger: usize, phalanx: usize },
}

impl std::fmt::Display for ImuId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ImuId::Hand => write!(f, "hand IMU"),
            ImuId::Phalanx { finger, phalanx } => {
                let name = FINGER_NAMES.get(*finger).copied().unwrap_or("?");
                let seg = ["proximal", "middle", "distal"].get(*phalanx).copied().unwrap_or("?");
                write!(f, "{name} {seg} IMU")
            }
        }
    }
}

/// Why a frame, a configuration or a calibration was rejected. A rejected frame leaves the processor untouched.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GloveError {
    #[error("glove time stamp {t} s is not finite")]
    BadTime { t: f64 },
    #[error("glove time went backwards or stood still: {t} s after {last_t} s")]
    TimeNotIncreasing { t: f64, last_t: f64 },
    #[error("{imu}: {error}")]
    Imu { imu: ImuId, error: FusionError },
    #[error("no IMU in the inertial frame")]
    NoSensors,
    #[error("{finger}: bend reading {reading} is outside 0..=1023")]
    AdcOutOfRange { finger: &'static str, reading: i32 },
    #[error("{finger}: {what} is not finite ({value})")]
    NotFinite { finger: &'static str, what: &'static str, value: f64 },
    #[error("a bend frame arrived but the glove has no bend calibration")]
    NotCalibrated,
    #[error("glove setting {field} is invalid")]
    BadConfig { field: &'static str },
    #[error("calibration: {reason}")]
    Calibration { reason: String },
    #[error(transparent)]
    Fusion(#[from] FusionError),
    #[error(transparent)]
    Hand(#[from] HandError),
    #[error(transparent)]
    Finger(#[from] FingerError),
    #[error(transparent)]
    Bend(#[from] BendError),
}

/// The operator's hand at one instant, as the glove measured it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandReading {
    /// Time stamp of the glove frame, s.
    pub t: f64,
    /// The hand frame's orientation in the operator frame (inertial glove with its hand IMU in this frame);
    /// `None` when the glove does not measure it.
    pub hand_orientation: Option<UnitQuaternion<f64>>,
    /// Flexion per joint, rad: `[MCP, PIP, DIP]`, thumb `[CMC, MCP, IP]`.
    pub joints: [[f64; N_PHALANGES]; N_FINGERS],
    /// Spread (ab/adduction) per finger, rad (`crate::hand`'s convention); zero where the glove does not measure it.
    pub spread: [f64; N_FINGERS],
    /// Fingertips relative to the hand centre in the hand frame, m.
    pub tips: [[f64; 3]; N_FINGERS],
    /// Formula 1's fingertip polar angle per finger, rad.
    pub phi: [f64; N_FINGERS],
    /// Fingers whose values were held from an earlier frame because one of their sensors was missing.
    pub stale: [bool; N_FINGERS],
}

/// One recorded calibration pose of the bend glove: the readings and the operator's joint angles in that pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CalibrationPose {
    /// The mean ADC reading of each finger's sensor over the pose, 0..=1023 (fractional after averaging).
    pub readings: [f64; N_FINGERS],
    /// The operator's joint angles in the pose, rad (`[MCP, PIP, DIP]`, thumb `[CMC, MCP, IP]`).
    pub joints: [[f64; N_PHALANGES]; N_FINGERS],
}

impl CalibrationPose {
    /// The flat hand: every joint at zero.
    pub fn flat(readings: [f64; N_FINGERS]) -> Self {
        Self { readings, joints: [[0.0; N_PHALANGES]; N_FINGERS] }
    }

    /// Averages recorded frames of one pose: the mean reading per finger. Every frame must be a valid bend frame.
    pub fn from_frames(frames: &[GloveFrame], joints: [[f64; N_PHALANGES]; N_FINGERS]) -> Result<Self, GloveError> {
        if frames.is_empty() {
            return Err(GloveError::Calibration { reason: "a pose needs at least one frame".into() });
        }
        let mut sum = [0.0; N_FINGERS];
        for frame in frames {
            let GloveData::Bend { readings } = &frame.data else {
                return Err(GloveError::Calibration { reason: "calibration frames must be bend frames".into() });
            };
            check_readings(readings)?;
            for (s, &r) in sum.iter_mut().zip(readings) {
                *s += f64::from(r);
            }
        }
        Ok(Self { readings: sum.map(|s| s / frames.len() as f64), joints })
    }
}

/// The bend glove's calibration: per finger, polynomials of the reading giving φ and each joint angle (rad).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BendCalibration {
    /// φ(a) per finger, the paper's calibrated polynomial.
    pub phi: Vec<BendPolynomial>,
    /// Joint angle (a) per finger and joint.
    pub joints: Vec<[BendPolynomial; N_PHALANGES]>,
}

impl BendCalibration {
    /// Fits the polynomials of the given degree (1 for two poses, e.g. flat hand and fist; up to one less than the
    /// number of distinct poses) to recorded poses of the operator's `hand`.
    pub fn fit(hand: &HandModel, poses: &[CalibrationPose], degree: usize) -> Result<Self, GloveError> {
        if poses.len() < 2 {
            return Err(GloveError::Calibration { reason: format!("need at least 2 poses, got {}", poses.len()) });
        }
        let mut phi = Vec::with_capacity(N_FINGERS);
        let mut joints = Vec::with_capacity(N_FINGERS);
        for (i, finger) in hand.fingers.iter().enumerate() {
            let mut phi_pairs = Vec::with_capacity(poses.len());
            let mut joint_pairs: [Vec<(f64, f64)>; N_PHALANGES] = Default::default();
            for pose in poses {
                let a = pose.readings[i];
                if !(a.is_finite() && (0.0..=f64::from(ADC_MAX)).contains(&a)) {
                    return Err(GloveError::Calibration {
                        reason: format!("{}: reading {a} outside 0..=1023", FINGER_NAMES[i]),
                    });
                }
                let q = pose.joints[i];
                if let Some(&value) = q.iter().find(|v| !v.is_finite()) {
                    return Err(GloveError::NotFinite {
                        finger: FINGER_NAMES[i],
                        what: "calibration joint angle",
                        value,
                    });
                }
                let [dx, dy] = finger.tip_in_plane(q);
                phi_pairs.push((a, finger::phi_in_plane(dx, dy)?));
                for (pairs, &qj) in joint_pairs.iter_mut().zip(&q) {
                    pairs.push((a, qj));
                }
            }
            phi.push(BendPolynomial::fit(&phi_pairs, degree)?);
            let [a, b, c] = joint_pairs;
            joints.push([
                BendPolynomial::fit(&a, degree)?,
                BendPolynomial::fit(&b, degree)?,
                BendPolynomial::fit(&c, degree)?,
            ]);
        }
        Ok(Self { phi, joints })
    }

    fn validate(&self) -> Result<(), GloveError> {
        if self.phi.len() != N_FINGERS || self.joints.len() != N_FINGERS {
            return Err(GloveError::BadConfig { field: "bend" });
        }
        Ok(())
    }
}

fn check_readings(readings: &[i32; N_FINGERS]) -> Result<(), GloveError> {
    for (i, &reading) in readings.iter().enumerate() {
        if !(0..=ADC_MAX).contains(&reading) {
            return Err(GloveError::AdcOutOfRange { finger: FINGER_NAMES[i], reading });
        }
    }
    Ok(())
}

/// Frames of fast heading alignment at the start.
const START_FRAMES: u32 = 100;
/// The heading correction's gain per frame during the fast start.
const START_GAIN: f64 = 0.2;

/// One IMU's fusion and whether it has ever delivered a sample.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Sensor {
    fusion: Fusion,
    seen: bool,
}

/// Per finger, what the processor keeps between frames.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
struct FingerState {
    /// Heading offset of each phalanx's 6D earth frame relative to the hand's, rad.
    heading: [f64; N_PHALANGES],
    /// Frames in which the offsets were updated, for the fast start.
    n_updates: u32,
    joints: [f64; N_PHALANGES],
    spread: f64,
}

/// Constant per-finger geometry, precomputed.
#[derive(Debug, Clone, Copy, PartialEq)]
struct FingerGeometry {
    /// The inverse of the finger plane's frame in the hand frame (columns flexion, straight, normal).
    plane_inv: UnitQuaternion<f64>,
    /// The spread axis (the finger plane's x) in the hand frame.
    spread_axis: Vector3<f64>,
    /// The finger plane's normal (its z, the flexion axis at zero spread) in the hand frame.
    normal: Vector3<f64>,
}

/// Turns one glove's frames into [`HandReading`]s (see the module documentation).
#[derive(Debug, Clone)]
pub struct GloveProcessor {
    config: GloveConfig,
    earth_to_operator: UnitQuaternion<f64>,
    mounting_inv: UnitQuaternion<f64>,
    geometry: [FingerGeometry; N_FINGERS],
    hand: Sensor,
    phalanges: Vec<Sensor>,
    fingers: [FingerState; N_FINGERS],
    last_t: Option<f64>,
    last: Option<HandReading>,
}

/// The serialised form of a [`GloveProcessor`]: its settings and everything it learnt; the derived geometry is
/// recomputed from the settings.
#[derive(Serialize, Deserialize)]
struct GloveSnapshot {
    config: GloveConfig,
    hand: Sensor,
    phalanges: Vec<Sensor>,
    fingers: [FingerState; N_FINGERS],
    last_t: Option<f64>,
    last: Option<HandReading>,
}

impl Serialize for GloveProcessor {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        GloveSnapshot {
            config: self.config.clone(),
            hand: self.hand.clone(),
            phalanges: self.phalanges.clone(),
            fingers: self.fingers,
            last_t: self.last_t,
            last: self.last.clone(),
        }
        .serialize(serializer)
    }
}

impl<'de> Deserialize<'de> for GloveProcessor {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let snap = GloveSnapshot::deserialize(deserializer)?;
        if snap.phalanges.len() != N_FINGERS * N_PHALANGES {
            return Err(D::Error::custom(format!("{} phalanx sensors, expected 15", snap.phalanges.len())));
        }
        let mut processor = GloveProcessor::new(snap.config).map_err(D::Error::custom)?;
        processor.hand = snap.hand;
        processor.phalanges = snap.phalanges;
        processor.fingers = snap.fingers;
        processor.last_t = snap.last_t;
        processor.last = snap.last;
        Ok(processor)
    }
}

fn unit_from(wxyz: [f64; 4], field: &'static str) -> Result<UnitQuaternion<f64>, GloveError> {
    let q = nalgebra::Quaternion::new(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
    if wxyz.iter().any(|v| !v.is_finite()) || (q.norm() - 1.0).abs() > 1e-6 {
        return Err(GloveError::BadConfig { field });
    }
    Ok(UnitQuaternion::from_quaternion(q))
}

fn wrap_pi(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    a - two_pi * ((a + std::f64::consts::PI) / two_pi).floor()
}

fn rot_z(angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle)
}

impl GloveProcessor {
    /// A processor for one glove; checks the configuration.
    pub fn new(config: GloveConfig) -> Result<Self, GloveError> {
        config.hand.validate()?;
        config.fusion.validate()?;
        config.hand_fusion.validate()?;
        if config.hand_fusion.rate_hz != config.fusion.rate_hz {
            return Err(GloveError::BadConfig { field: "hand_fusion.rate_hz" });
        }
        if !(config.heading_tau_s.is_finite() && config.heading_tau_s > 0.0) {
            return Err(GloveError::BadConfig { field: "heading_tau_s" });
        }
        if let Some(limits) = &config.joint_limits {
            limits.validate().map_err(|_| GloveError::BadConfig { field: "joint_limits" })?;
        }
        if let Some(bend) = &config.bend {
            bend.validate()?;
        }
        let earth_to_operator = unit_from(config.earth_to_operator, "earth_to_operator")?;
        let mounting_inv = unit_from(config.imu_mounting, "imu_mounting")?.inverse();
        let geometry = config.hand.fingers.map(|f: FingerModel| {
            let (x, y) = (Vector3::from(f.flexion), Vector3::from(f.straight));
            let m = Matrix3::from_columns(&[x, y, x.cross(&y)]);
            FingerGeometry {
                plane_inv: UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m)).inverse(),
                spread_axis: x,
                normal: x.cross(&y),
            }
        });
        let sensor = Sensor { fusion: Fusion::new(config.fusion)?, seen: false };
        let hand_sensor = Sensor { fusion: Fusion::new(config.hand_fusion)?, seen: false };
        Ok(Self {
            earth_to_operator,
            mounting_inv,
            geometry,
            hand: hand_sensor,
            phalanges: vec![sensor; N_FINGERS * N_PHALANGES],
            fingers: [FingerState::default(); N_FINGERS],
            last_t: None,
            last: None,
            config,
        })
    }

    /// The settings.
    pub fn config(&self) -> &GloveConfig {
        &self.config
    }

    /// Replaces the bend calibration (for instance after [`BendCalibration::fit`]).
    pub fn set_bend_calibration(&mut self, bend: BendCalibration) -> Result<(), GloveError> {
        bend.validate()?;
        self.config.bend = Some(bend);
        Ok(())
    }

    /// The last reading produced.
    pub fn last_reading(&self) -> Option<&HandReading> {
        self.last.as_ref()
    }

    /// Processes one frame. On error nothing changes (see the module documentation).
    pub fn process(&mut self, frame: &GloveFrame) -> Result<HandReading, GloveError> {
        let t = frame.t;
        if !t.is_finite() {
            return Err(GloveError::BadTime { t });
        }
        if let Some(last_t) = self.last_t
            && t <= last_t
        {
            return Err(GloveError::TimeNotIncreasing { t, last_t });
        }
        let reading = match &frame.data {
            GloveData::Inertial { hand, phalanges } => self.inertial(t, hand.as_ref(), phalanges)?,
            GloveData::Bend { readings } => self.bend(t, readings)?,
            GloveData::Joints { angles } => self.joints(t, angles)?,
            GloveData::Fingertips { tips } => self.fingertips(t, tips)?,
        };
        self.last_t = Some(t);
        self.last = Some(reading.clone());
        Ok(reading)
    }

    fn inertial(
        &mut self,
        t: f64,
        hand: Option<&ImuSample>,
        phalanges: &[[Option<ImuSample>; N_PHALANGES]; N_FINGERS],
    ) -> Result<HandReading, GloveError> {
        // Check everything first: a rejected frame must not touch any filter.
        let hand_mag = self.config.hand_mode == FusionMode::Marg9d;
        if let Some(s) = hand {
            validate_sample(s, hand_mag).map_err(|error| GloveError::Imu { imu: ImuId::Hand, error })?;
        }
        let mut any = hand.is_some();
        for (finger, row) in phalanges.iter().enumerate() {
            for (phalanx, s) in row.iter().enumerate() {
                if let Some(s) = s {
                    validate_sample(s, false)
                        .map_err(|error| GloveError::Imu { imu: ImuId::Phalanx { finger, phalanx }, error })?;
                    any = true;
                }
            }
        }
        if !any {
            return Err(GloveError::NoSensors);
        }

        // Fuse. The samples are valid and the time increases, so these updates cannot fail; an error here would be a
        // bug, reported rather than hidden.
        // A sensor that re-synchronised after a long gap has a new 6D heading: its finger's heading offsets
        // start over with the fast alignment.
        if let Some(s) = hand {
            let step = self.hand.fusion.update_at_validated(t, s, hand_mag)?;
            self.hand.seen = true;
            if matches!(step, Step::Resynchronised { .. }) {
                self.fingers.iter_mut().for_each(|f| f.n_updates = 0);
            }
        }
        for (finger, row) in phalanges.iter().enumerate() {
            for (phalanx, s) in row.iter().enumerate() {
                if let Some(s) = s {
                    let sensor = &mut self.phalanges[finger * N_PHALANGES + phalanx];
                    let step = sensor.fusion.update_at_validated(t, s, false)?;
                    sensor.seen = true;
                    if matches!(step, Step::Resynchronised { .. }) {
                        self.fingers[finger].n_updates = 0;
                    }
                }
            }
        }

        let dt = self.last_t.map_or(self.hand.fusion.sample_time_s(), |last| t - last);
        let k_slow = (dt / self.config.heading_tau_s).min(1.0);
        let hand_seg = self.hand.seen.then(|| self.hand.fusion.orientation_6d() * self.mounting_inv);
        let previous = self.last.as_ref();
        let mut reading = HandReading {
            t,
            hand_orientation: hand.map(|_| {
                self.earth_to_operator * self.hand.fusion.orientation(self.config.hand_mode) * self.mounting_inv
            }),
            joints: previous.map_or([[0.0; N_PHALANGES]; N_FINGERS], |r| r.joints),
            spread: previous.map_or([0.0; N_FINGERS], |r| r.spread),
            tips: [[0.0; 3]; N_FINGERS],
            phi: [0.0; N_FINGERS],
            stale: [false; N_FINGERS],
        };
        for (finger, row) in phalanges.iter().enumerate() {
            let present = hand.is_some() && row.iter().all(Option::is_some);
            let sensors = &self.phalanges[finger * N_PHALANGES..(finger + 1) * N_PHALANGES];
            let all_seen = sensors.iter().all(|s| s.seen);
            let state = &mut self.fingers[finger];
            if let (true, true, Some(hand_seg)) = (present, all_seen, hand_seg) {
                let segs: [UnitQuaternion<f64>; N_PHALANGES] =
                    std::array::from_fn(|k| sensors[k].fusion.orientation_6d() * self.mounting_inv);
                // A fast start (gain 0.2 per frame for the first frames), then the slow constant.
                let k = if state.n_updates < START_FRAMES { k_slow.max(START_GAIN) } else { k_slow };
                let offsets = update_headings(state, &self.geometry[finger], &hand_seg, &segs, k);
                state.n_updates = state.n_updates.saturating_add(1);
                let (q, spread) = joint_angles(&offsets, &self.geometry[finger], &hand_seg, &segs);
                state.joints = q;
                state.spread = spread;
            }
            reading.stale[finger] = !present;
            reading.joints[finger] = state.joints;
            reading.spread[finger] = state.spread;
        }
        self.finish(&mut reading)?;
        Ok(reading)
    }

    /// Fills tips and φ from joints and spread.
    fn finish(&self, reading: &mut HandReading) -> Result<(), GloveError> {
        for (i, finger) in self.config.hand.fingers.iter().enumerate() {
            let [dx, dy] = finger.tip_in_plane(reading.joints[i]);
            reading.phi[i] = finger::phi_in_plane(dx, dy)?;
            reading.tips[i] = tip_from_plane(finger, [dx, dy], reading.spread[i]);
        }
        Ok(())
    }

    fn bend(&mut self, t: f64, readings: &[i32; N_FINGERS]) -> Result<HandReading, GloveError> {
        check_readings(readings)?;
        let bend = self.config.bend.as_ref().ok_or(GloveError::NotCalibrated)?;
        let mut reading = empty_reading(t);
        for (i, &a) in readings.iter().enumerate() {
            reading.phi[i] = bend.phi[i].eval(a)?;
            for (joint, poly) in reading.joints[i].iter_mut().zip(&bend.joints[i]) {
                *joint = poly.eval(a)?;
            }
        }
        for (i, finger) in self.config.hand.fingers.iter().enumerate() {
            reading.tips[i] = finger.fingertip(reading.joints[i], 0.0);
        }
        Ok(reading)
    }

    fn joints(&mut self, t: f64, angles: &[[f64; N_PHALANGES]; N_FINGERS]) -> Result<HandReading, GloveError> {
        for (i, q) in angles.iter().enumerate() {
            if let Some(&value) = q.iter().find(|v| !v.is_finite()) {
                return Err(GloveError::NotFinite { finger: FINGER_NAMES[i], what: "joint angle", value });
            }
        }
        let mut reading = empty_reading(t);
        reading.joints = match &self.config.joint_limits {
            Some(limits) => angles.map(|q| q.map(|v| limits.clamp(v))),
            None => *angles,
        };
        self.finish(&mut reading)?;
        Ok(reading)
    }

    fn fingertips(&mut self, t: f64, tips: &[[f64; 3]; N_FINGERS]) -> Result<HandReading, GloveError> {
        let mut reading = empty_reading(t);
        for (i, finger) in self.config.hand.fingers.iter().enumerate() {
            if let Some(&value) = tips[i].iter().find(|v| !v.is_finite()) {
                return Err(GloveError::NotFinite { finger: FINGER_NAMES[i], what: "fingertip", value });
            }
            let phi = finger::phi_from_tip(finger, tips[i])?;
            let [_, d_s, d_n] = finger.to_finger_frame(tips[i]);
            reading.phi[i] = phi;
            reading.joints[i] = finger::equal_angle(&finger.lengths, phi)?.joints();
            reading.spread[i] = d_n.atan2(d_s);
            reading.tips[i] = tips[i];
        }
        Ok(reading)
    }
}

/// [`FingerModel::fingertip`] from the in-plane tip `[D_x, D_y]` (m) already computed for φ, so that the three
/// flexion angles' sines and cosines are evaluated once per finger (bit-for-bit equal, checked by a unit test).
fn tip_from_plane(finger: &FingerModel, [dx, dy]: [f64; 2], spread: f64) -> [f64; 3] {
    let n = finger.normal();
    let (ss, cs) = spread.sin_cos();
    // The same operations in the same order as `fingertip`, so that the result is bit-for-bit the same.
    std::array::from_fn(|k| finger.base[k] + (dx * finger.flexion[k] + dy * (cs * finger.straight[k] + ss * n[k])))
}

fn empty_reading(t: f64) -> HandReading {
    HandReading {
        t,
        hand_orientation: None,
        joints: [[0.0; N_PHALANGES]; N_FINGERS],
        spread: [0.0; N_FINGERS],
        tips: [[0.0; 3]; N_FINGERS],
        phi: [0.0; N_FINGERS],
        stale: [false; N_FINGERS],
    }
}

/// Moves each phalanx's heading offset towards what its joint's kinematic constraint says, by the fraction `k`,
/// weighted by how well the constraint observes the heading; returns the updated offsets as rotations about the
/// vertical.
fn update_headings(
    state: &mut FingerState,
    geometry: &FingerGeometry,
    hand: &UnitQuaternion<f64>,
    segs: &[UnitQuaternion<f64>; N_PHALANGES],
    k: f64,
) -> [UnitQuaternion<f64>; N_PHALANGES] {
    // MCP: the spread axis (fixed in the hand) stays orthogonal to the proximal segment's flexion axis z:
    // g(δ) = a · Rz(δ) b = P cos δ + Q sin δ + C = 0, with two roots δ = ψ ± acos(−C / R), R = hypot(P, Q).
    // R measures how well the heading is observed (zero for a flat hand whose spread axis is vertical). At the start
    // the root nearer the zero-spread heading (proximal z along the finger plane's normal) is taken as the
    // anatomical one; afterwards the root nearer the current estimate.
    let a = hand * geometry.spread_axis;
    let b = segs[0] * Vector3::z();
    let (p, q, c) = (a.x * b.x + a.y * b.y, a.y * b.x - a.x * b.y, a.z * b.z);
    let r = p.hypot(q);
    if r > 0.1 && c.abs() < r {
        let psi = q.atan2(p);
        let half = (-c / r).acos();
        let n = hand * geometry.normal;
        // After the start, continuity decides: the root nearer the current estimate.
        let reference = if state.n_updates < START_FRAMES && n.x.hypot(n.y) > 0.1 && b.x.hypot(b.y) > 0.1 {
            n.y.atan2(n.x) - b.y.atan2(b.x)
        } else {
            state.heading[0]
        };
        let (r1, r2) = (psi + half, psi - half);
        let root = if wrap_pi(r1 - reference).abs() <= wrap_pi(r2 - reference).abs() { r1 } else { r2 };
        let weight = r * r / (r * r + 0.05);
        state.heading[0] = wrap_pi(state.heading[0] + k * weight * wrap_pi(root - state.heading[0]));
    }
    let mut offsets = [UnitQuaternion::identity(); N_PHALANGES];
    offsets[0] = rot_z(state.heading[0]);
    // Hinges: the flexion axis z is common to parent and child.
    for j in 1..N_PHALANGES {
        let a = offsets[j - 1] * (segs[j - 1] * Vector3::z());
        let b = segs[j] * Vector3::z();
        // The heading that turns b's horizontal part onto a's is the angle of a · conj(b) in the horizontal plane;
        // the length of that product, |a_h|·|b_h|, measures how well the heading is observed, normalised so that a
        // fairly tilted axis still converges at close to the full rate.
        let (cross, dot) = (a.y * b.x - a.x * b.y, a.x * b.x + a.y * b.y);
        let observed = (cross * cross + dot * dot).sqrt();
        let weight = observed / (observed + 0.05);
        let measured = cross.atan2(dot);
        state.heading[j] = wrap_pi(state.heading[j] + k * weight * wrap_pi(measured - state.heading[j]));
        offsets[j] = rot_z(state.heading[j]);
    }
    offsets
}

/// The finger's flexion angles and spread (rad) from the segment orientations in their 6D frames, with the
/// heading offsets (rotations about the vertical) applied.
fn joint_angles(
    offsets: &[UnitQuaternion<f64>; N_PHALANGES],
    geometry: &FingerGeometry,
    hand: &UnitQuaternion<f64>,
    segs: &[UnitQuaternion<f64>; N_PHALANGES],
) -> ([f64; N_PHALANGES], f64) {
    let p: [UnitQuaternion<f64>; N_PHALANGES] = std::array::from_fn(|k| offsets[k] * segs[k]);
    // MCP: U = plane⁻¹ · hand⁻¹ · P1 = Rx(σ) · R−z(q1).
    let u = geometry.plane_inv * (hand.inverse() * p[0]);
    let uz = u * Vector3::z();
    let spread = (-uz.y).atan2(uz.z);
    let ux = u.inverse() * Vector3::x();
    let mut q = [ux.y.atan2(ux.x), 0.0, 0.0];
    // Hinges: V = P(k−1)⁻¹ · P(k) = R−z(q), which turns y towards x.
    for k in 1..N_PHALANGES {
        let vy = (p[k - 1].inverse() * p[k]) * Vector3::y();
        q[k] = vy.x.atan2(vy.y);
    }
    (q, spread)
}

#[cfg(test)]
mod tests;
