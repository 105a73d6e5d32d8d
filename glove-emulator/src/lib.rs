//! Synthetic glove data with ground truth, deterministic given a seed: the source of every end-to-end test.
//!
//! An [`Emulator`] plays a [`Scenario`] of a ground-truth operator ([`scenario`]) on a hand skeleton built from
//! `core`'s [`HandModel`] ([`skeleton`]), and reads it with one of two gloves ([`GloveKind`]):
//! - **inertial**: a BNO055-like IMU on the back of the hand and on every phalanx (16), each reporting gyroscope,
//!   accelerometer and magnetometer in its own frame ([`imu`], frames in [`skeleton`]);
//! - **bend**: one flex sensor per finger in a voltage divider, read by a 10-bit ADC ([`bend`]).
//!
//! It is an iterator of [`Sample`]s: the glove frame and the tracker pose exactly as `core` consumes them, and the
//! [`GroundTruth`] to check them against. [`csv`] writes and reads the same data as files.
//!
//! Randomness comes from five independent ChaCha8 streams of one seed (another four per further glove of
//! [`TwoHands`]): the scenario's parameters, the sensor parts
//! (biases, scale factors, flex-sensor spread, mounting errors), the per-sample sensor noise, the dropouts and the
//! tracker's jitter. So the same seed gives the same glove parts in every scenario (a calibration recorded with
//! [`Emulator::calibration`] fits the glove of any later run with that seed), and turning dropouts on does not
//! change the noise.
//!
//! ```
//! use teleglove_glove_emulator::{Emulator, EmulatorConfig, GloveKind, Scenario};
//!
//! let config = EmulatorConfig { scenario: Scenario::OpenClose, glove: GloveKind::Bend, seconds: 1.0, ..Default::default() };
//! let samples: Vec<_> = Emulator::new(config).unwrap().collect();
//! assert_eq!(samples.len(), 100);
//! assert!(samples[0].truth.phi.iter().all(|phi| phi.abs() < 0.2));
//! ```
#![forbid(unsafe_code)]

pub mod bend;
pub mod body;
pub mod csv;
pub mod imu;
pub mod jet;
pub mod scenario;
pub mod skeleton;

use std::{fmt, str::FromStr};

use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use teleglove_core::{
    frame::{GloveData, GloveFrame, ImuSample, N_FINGERS, N_IMUS, N_PHALANGES, TrackerPose},
    hand::{HandError, HandModel},
};

pub use bend::{BendNoise, FlexSensor};
pub use imu::{ImuNoise, ImuPart, Magnet};
pub use scenario::{Scenario, Trajectory};
pub use skeleton::{Skeleton, imu_mounting};

use body::Body;
use jet::Jet;

/// Which glove the emulator reads the operator with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GloveKind {
    /// 16 IMUs: hand back and every phalanx.
    Inertial,
    /// One flex sensor per finger, 10-bit ADC.
    Bend,
}

impl GloveKind {
    /// The glove's name on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            GloveKind::Inertial => "inertial",
            GloveKind::Bend => "bend",
        }
    }
}

impl fmt::Display for GloveKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown glove name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown glove {0:?} (expected inertial or bend)")]
pub struct UnknownGlove(pub String);

impl FromStr for GloveKind {
    type Err = UnknownGlove;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "inertial" => Ok(GloveKind::Inertial),
            "bend" => Ok(GloveKind::Bend),
            _ => Err(UnknownGlove(s.to_owned())),
        }
    }
}

/// Which of the operator's hands wears the glove and the tracker.
///
/// The scenarios are written for a left hand. A right hand plays their mirror image through the operator's sagittal
/// plane (operator y → −y): the hand position's y and the yaw and roll angles change sign, the hand frame is
/// mirrored as [`HandModel::mirrored`] mirrors the hand (so its orientation `R` becomes `S·R·H`, `S = diag(1, −1, 1)`,
/// `H = diag(1, 1, −1)`: palm down with the fingers forward is the same orientation for both hands), the finger
/// flexions stay as they are (a spread changes sign: it turns towards the mirrored model's finger normal, which is the
/// mirror image's opposite), and the skeleton is built from [`EmulatorConfig::hand`] mirrored. The left hand's
/// recordings do not change.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Side {
    /// The left hand (the paper's, and every scenario as written).
    #[default]
    Left,
    /// The right hand: the mirror image of the left.
    Right,
}

impl Side {
    /// The side's name on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }
}

impl fmt::Display for Side {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The VR tracker's jitter: white noise on the reported hand pose.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrackerNoise {
    /// Position noise per axis, m (standard deviation).
    pub position_m: f64,
    /// Orientation noise per axis of a small rotation vector, rad (standard deviation).
    pub orientation_rad: f64,
}

impl TrackerNoise {
    /// A lighthouse-class tracker: 0.5 mm and 0.1° jitter.
    pub fn vive() -> Self {
        Self { position_m: 0.0005, orientation_rad: 0.1f64.to_radians() }
    }

    /// A perfect tracker.
    pub fn none() -> Self {
        Self { position_m: 0.0, orientation_rad: 0.0 }
    }
}

impl Default for TrackerNoise {
    fn default() -> Self {
        Self::vive()
    }
}

/// Everything that defines one emulated recording.
#[derive(Debug, Clone, PartialEq)]
pub struct EmulatorConfig {
    /// What the operator does.
    pub scenario: Scenario,
    /// Which glove reads it.
    pub glove: GloveKind,
    /// Duration, s; the recording has `round(seconds · rate_hz)` samples, the first at t = 0.
    pub seconds: f64,
    /// Sample rate of the glove and the tracker, Hz (the BNO055 fuses at 100 Hz).
    pub rate_hz: f64,
    /// The seed of every random choice.
    pub seed: u64,
    /// A magnet near the hand that disturbs the magnetometers; `None` for the Earth's field only.
    pub magnetic_disturbance: Option<Magnet>,
    /// Probability in [0, 1) that a sample is lost: per IMU on the inertial glove (the IMU is `None` in the frame),
    /// per whole frame on the bend glove (the sample is skipped, leaving a gap in `seq`).
    pub dropout_rate: f64,
    /// The operator's hand (a left hand, as `HandModel::human`); the scenarios are written for a left hand.
    pub hand: HandModel,
    /// Which hand plays the scenario: the left as written, or the right in mirror image (see [`Side`]; the skeleton
    /// then uses `hand` mirrored).
    pub side: Side,
    /// The IMUs' error model.
    pub imu_noise: ImuNoise,
    /// The flex sensors' error model.
    pub bend_noise: BendNoise,
    /// The tracker's jitter.
    pub tracker_noise: TrackerNoise,
    /// The magnetometers' output rate, Hz: between two of their samples every frame repeats the last reading
    /// (the BNO055 in NDOF mode: 20 Hz). `None`: a new reading in every frame.
    pub mag_rate_hz: Option<f64>,
    /// A gap in the recording: every sample inside it is lost (glove frame and tracker pose), as when the radio
    /// link drops for a while.
    pub gap: Option<Gap>,
    /// Standard deviation of each IMU's mounting error about each axis, rad: the IMU frame is
    /// `segment · imu_mounting() · error` with a small seeded rotation `error` (see [`Emulator::imu_mountings`]).
    /// 0 mounts every IMU exactly as documented.
    pub mount_error_rad: f64,
}

/// A time window without samples.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Gap {
    /// Start of the gap, s.
    pub start_s: f64,
    /// Length of the gap, s.
    pub seconds: f64,
}

impl Gap {
    /// Whether `t` (s) falls inside the gap.
    pub fn contains(&self, t: f64) -> bool {
        t >= self.start_s && t < self.start_s + self.seconds
    }
}

/// The default operator's hand length, m.
pub const DEFAULT_HAND_LENGTH_M: f64 = 0.19;

impl Default for EmulatorConfig {
    fn default() -> Self {
        Self {
            scenario: Scenario::OpenClose,
            glove: GloveKind::Inertial,
            seconds: Scenario::OpenClose.default_seconds(),
            rate_hz: 100.0,
            seed: 0,
            magnetic_disturbance: None,
            dropout_rate: 0.0,
            hand: HandModel::human(DEFAULT_HAND_LENGTH_M).expect("the default hand length is valid"),
            side: Side::Left,
            imu_noise: ImuNoise::default(),
            bend_noise: BendNoise::default(),
            tracker_noise: TrackerNoise::default(),
            mag_rate_hz: None,
            gap: None,
            mount_error_rad: 0.0,
        }
    }
}

impl EmulatorConfig {
    /// The default configuration for a scenario and glove, with the scenario's natural duration.
    pub fn new(scenario: Scenario, glove: GloveKind, seed: u64) -> Self {
        Self { scenario, glove, seconds: scenario.default_seconds(), seed, ..Default::default() }
    }

    /// The model of the hand that plays the scenario: [`EmulatorConfig::hand`], mirrored for the right hand.
    pub fn operator_hand(&self) -> HandModel {
        match self.side {
            Side::Left => self.hand,
            Side::Right => self.hand.mirrored(),
        }
    }

    /// The same recording without any sensor error: perfect IMUs, ideal flex sensors, a perfect tracker.
    pub fn noiseless(self) -> Self {
        Self { imu_noise: ImuNoise::none(), bend_noise: BendNoise::none(), tracker_noise: TrackerNoise::none(), ..self }
    }
}

/// Why a configuration cannot be emulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EmulatorError {
    #[error("sample rate must be finite and positive, got {0} Hz")]
    BadRate(f64),
    #[error("duration must be finite and not negative, got {0} s")]
    BadSeconds(f64),
    #[error("recording too long: {0} samples (at most 1e9)")]
    TooLong(f64),
    #[error("dropout rate must be in [0, 1), got {0}")]
    BadDropoutRate(f64),
    #[error("magnetometer rate must be finite, positive and at most the sample rate, got {0} Hz")]
    BadMagRate(f64),
    #[error("gap must have a finite start and a finite, non-negative length, got {0:?}")]
    BadGap(Gap),
    #[error("mounting error must be finite and not negative, got {0} rad")]
    BadMountError(f64),
    #[error("invalid operator hand: {0}")]
    Hand(#[from] HandError),
}

/// What really happened at one sample, for checking the processing of the glove's data.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GroundTruth {
    /// Time, s.
    pub t: f64,
    /// The sample's sequence number (that of its glove frame and tracker pose).
    pub seq: u64,
    /// Hand centre in the operator frame, m.
    pub hand_position: [f64; 3],
    /// Hand frame in the operator frame, unit quaternion `[w, x, y, z]`.
    pub hand_orientation: [f64; 4],
    /// Hand angular velocity in the operator frame, rad/s.
    pub hand_angular_velocity: [f64; 3],
    /// Flexion per joint, rad: `[MCP, PIP, DIP]`, thumb `[CMC, MCP, IP]`.
    pub joints: [[f64; N_PHALANGES]; N_FINGERS],
    /// Spread per finger, rad (`core::hand`'s convention).
    pub spread: [f64; N_FINGERS],
    /// Fingertips relative to the hand centre in the hand frame, m (`HandModel::fingertip`).
    pub tips: [[f64; 3]; N_FINGERS],
    /// Formula 1's polar angle per finger, rad: `atan2(D_x, D_y)` of the tip relative to the finger's base in its
    /// finger plane.
    pub phi: [f64; N_FINGERS],
    /// Each finger's total bend (sum of its three flexions), what its flex sensor measures, rad.
    pub bend: [f64; N_FINGERS],
    /// Each phalanx frame (see [`skeleton`]) in the operator frame, `[w, x, y, z]`.
    pub segment_orientations: [[[f64; 4]; N_PHALANGES]; N_FINGERS],
}

/// One emulated sample: what the glove and the tracker report, and the truth.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// The glove frame, as `core` consumes it.
    pub frame: GloveFrame,
    /// The tracker pose (hand in the operator frame), with the tracker's jitter.
    pub pose: TrackerPose,
    /// What really happened.
    pub truth: GroundTruth,
}

/// The emulator: an iterator of [`Sample`]s.
#[derive(Debug, Clone)]
pub struct Emulator {
    config: EmulatorConfig,
    skeleton: Skeleton,
    trajectory: Trajectory,
    imus: Vec<ImuPart>,
    flex: Vec<FlexSensor>,
    mountings: Vec<UnitQuaternion<f64>>,
    /// Per IMU: the magnetometer sample index and reading last output, for `mag_rate_hz`.
    held_mag: Vec<Option<(u64, [f64; 3])>>,
    noise_rng: ChaCha8Rng,
    dropout_rng: ChaCha8Rng,
    tracker_rng: ChaCha8Rng,
    /// Which glove of the operator this is (see [`Emulator::with_glove`]).
    glove: u64,
    next: u64,
    n_samples: u64,
}

/// How far apart the ChaCha8 streams of two gloves of one seed are (see [`TwoHands`]).
const GLOVE_STREAMS: u64 = 16;

fn stream(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// A standard normal variate (Box–Muller).
pub(crate) fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

fn wxyz(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

impl Emulator {
    /// Checks the configuration and draws the scenario and the glove's parts.
    pub fn new(config: EmulatorConfig) -> Result<Self, EmulatorError> {
        Self::with_glove(config, 0)
    }

    /// [`Emulator::new`] for glove `glove` of one operator (0: the only or the left one, 1: [`TwoHands`]' right
    /// one): the scenario from the seed's stream 1 whatever the glove (so both hands play one scenario), the
    /// glove's parts, noise, dropouts and tracker jitter from streams `2..=5` plus [`GLOVE_STREAMS`]`·glove`, so
    /// that each glove of one seed has its own sensor errors.
    fn with_glove(config: EmulatorConfig, glove: u64) -> Result<Self, EmulatorError> {
        if !config.rate_hz.is_finite() || config.rate_hz <= 0.0 {
            return Err(EmulatorError::BadRate(config.rate_hz));
        }
        if !config.seconds.is_finite() || config.seconds < 0.0 {
            return Err(EmulatorError::BadSeconds(config.seconds));
        }
        let n = (config.seconds * config.rate_hz).round();
        if n > 1e9 {
            return Err(EmulatorError::TooLong(n));
        }
        if !(0.0..1.0).contains(&config.dropout_rate) {
            return Err(EmulatorError::BadDropoutRate(config.dropout_rate));
        }
        if let Some(r) = config.mag_rate_hz
            && !(r.is_finite() && r > 0.0 && r <= config.rate_hz)
        {
            return Err(EmulatorError::BadMagRate(r));
        }
        if let Some(g) = config.gap
            && !(g.start_s.is_finite() && g.seconds.is_finite() && g.seconds >= 0.0)
        {
            return Err(EmulatorError::BadGap(g));
        }
        if !config.mount_error_rad.is_finite() || config.mount_error_rad < 0.0 {
            return Err(EmulatorError::BadMountError(config.mount_error_rad));
        }
        config.hand.validate()?;
        let trajectory = Trajectory::new(config.scenario, config.seconds, &mut stream(config.seed, 1));
        let sensors = GLOVE_STREAMS * glove;
        let mut parts_rng = stream(config.seed, 2 + sensors);
        let imus = (0..N_IMUS).map(|_| ImuPart::new(&config.imu_noise, &mut parts_rng)).collect();
        let flex = (0..N_FINGERS).map(|_| FlexSensor::new(&config.bend_noise, &mut parts_rng)).collect();
        // Drawn after the other parts, so that turning mounting errors on does not change them.
        let mountings = (0..N_IMUS)
            .map(|_| {
                let error = Vector3::new(gauss(&mut parts_rng), gauss(&mut parts_rng), gauss(&mut parts_rng));
                imu_mounting() * UnitQuaternion::from_scaled_axis(error * config.mount_error_rad)
            })
            .collect();
        Ok(Self {
            skeleton: Skeleton::from_hand(&config.operator_hand()),
            trajectory,
            imus,
            flex,
            mountings,
            held_mag: vec![None; N_IMUS],
            noise_rng: stream(config.seed, 3 + sensors),
            dropout_rng: stream(config.seed, 4 + sensors),
            tracker_rng: stream(config.seed, 5 + sensors),
            glove,
            next: 0,
            n_samples: n as u64,
            config,
        })
    }

    /// The calibration recording of the same glove (same seed, so the same parts): the [`Scenario::Calibration`]
    /// sequence (flat hand, closing, fist, opening, flat) over its natural duration, without dropouts.
    pub fn calibration(config: &EmulatorConfig) -> Result<Self, EmulatorError> {
        Self::with_glove(Self::calibration_config(config), 0)
    }

    fn calibration_config(config: &EmulatorConfig) -> EmulatorConfig {
        EmulatorConfig {
            scenario: Scenario::Calibration,
            seconds: Scenario::Calibration.default_seconds(),
            dropout_rate: 0.0,
            ..config.clone()
        }
    }

    /// This emulator's calibration recording: [`Emulator::calibration`] of its configuration, with its own glove's
    /// parts (for [`TwoHands`]' right glove too).
    pub fn own_calibration(&self) -> Result<Self, EmulatorError> {
        Self::with_glove(Self::calibration_config(&self.config), self.glove)
    }

    /// The configuration.
    pub fn config(&self) -> &EmulatorConfig {
        &self.config
    }

    /// The hand skeleton the emulator moves.
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// The number of samples of the whole recording, before dropouts.
    pub fn n_samples(&self) -> u64 {
        self.n_samples
    }

    /// The IMUs' parts (their current biases), hand first, then `phalanges[finger][phalanx]` in order.
    pub fn imu_parts(&self) -> &[ImuPart] {
        &self.imus
    }

    /// The flex sensors, thumb first.
    pub fn flex_sensors(&self) -> &[FlexSensor] {
        &self.flex
    }

    /// The moving frames of the hand and fingers at time `t` (s).
    pub fn skeleton_pose(&self, t: f64) -> skeleton::SkeletonPose {
        self.motion_and_pose(t).1
    }

    fn motion_and_pose(&self, t: f64) -> (scenario::Motion, skeleton::SkeletonPose) {
        let motion = self.trajectory.motion_of(t, self.config.side);
        let [yaw, pitch, roll] = motion.hand_angles;
        let hand = Body::translating(UnitQuaternion::identity(), motion.hand_position)
            .joint(&Vector3::z_axis(), yaw)
            .joint(&Vector3::y_axis(), pitch)
            .joint(&Vector3::x_axis(), roll)
            .rotate_fixed(&motion.hand_base);
        let pose = self.skeleton.pose(hand, &motion);
        (motion, pose)
    }

    /// The ground truth at time `t` (s), labelled with `seq`.
    pub fn truth_at(&self, t: f64, seq: u64) -> GroundTruth {
        let (motion, pose) = self.motion_and_pose(t);
        self.truth_from(t, seq, &motion, &pose)
    }

    fn truth_from(&self, t: f64, seq: u64, motion: &scenario::Motion, pose: &skeleton::SkeletonPose) -> GroundTruth {
        let joints = motion.fingers.map(|f| f.flexion.map(|j: Jet| j.v));
        GroundTruth {
            t,
            seq,
            hand_position: pose.hand.pos.into(),
            hand_orientation: wxyz(&pose.hand.rot),
            hand_angular_velocity: pose.hand.omega.into(),
            joints,
            spread: motion.fingers.map(|f| f.spread.v),
            tips: pose.tips.map(Into::into),
            phi: std::array::from_fn(|f| self.skeleton.phi(pose, f)),
            bend: joints.map(|j| j.iter().sum()),
            segment_orientations: pose.segments.map(|segs| segs.map(|s| wxyz(&s.rot))),
        }
    }

    /// The noiseless-motion frames of every IMU at time `t` (s): hand first, then `[finger][phalanx]` in order.
    pub fn imu_bodies(&self, t: f64) -> [Body; N_IMUS] {
        self.imu_bodies_from(&self.skeleton_pose(t))
    }

    fn imu_bodies_from(&self, pose: &skeleton::SkeletonPose) -> [Body; N_IMUS] {
        let m = &self.mountings;
        let mut bodies = [pose.hand.offset(&skeleton::imu_position(None)).rotate_fixed(&m[0]); N_IMUS];
        for f in 0..N_FINGERS {
            for j in 0..N_PHALANGES {
                let len = self.skeleton.fingers[f].lengths[j];
                let i = 1 + f * N_PHALANGES + j;
                bodies[i] = pose.segments[f][j].offset(&skeleton::imu_position(Some(len))).rotate_fixed(&m[i]);
            }
        }
        bodies
    }

    fn tracker_pose(&mut self, truth: &GroundTruth) -> TrackerPose {
        let noise = self.config.tracker_noise;
        let rng = &mut self.tracker_rng;
        let position = truth.hand_position.map(|p| p + gauss(rng) * noise.position_m);
        let rotvec = Vector3::new(gauss(rng), gauss(rng), gauss(rng)) * noise.orientation_rad;
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            truth.hand_orientation[0],
            truth.hand_orientation[1],
            truth.hand_orientation[2],
            truth.hand_orientation[3],
        ));
        let q = q * UnitQuaternion::from_scaled_axis(rotvec);
        TrackerPose { seq: truth.seq, t: truth.t, position, orientation: wxyz(&q) }
    }

    /// Each IMU's frame relative to its segment: [`imu_mounting`] times the seeded mounting error (hand first,
    /// then `[finger][phalanx]` in order). So `q_imu = q_segment · imu_mountings()[i]`.
    pub fn imu_mountings(&self) -> &[UnitQuaternion<f64>] {
        &self.mountings
    }

    /// Applies the magnetometer's output rate: repeats the last reading until a new one is due.
    fn hold_mag(&mut self, imu: usize, k: u64, mut reading: ImuSample) -> ImuSample {
        let Some(mag_rate) = self.config.mag_rate_hz else {
            return reading;
        };
        let mag_index = (k as f64 * mag_rate / self.config.rate_hz).floor() as u64;
        match self.held_mag[imu] {
            Some((index, held)) if index == mag_index => reading.mag = held,
            _ => self.held_mag[imu] = Some((mag_index, reading.mag)),
        }
        reading
    }

    fn sample(&mut self, k: u64) -> Option<Sample> {
        let rate = self.config.rate_hz;
        let t = k as f64 / rate;
        let (motion, skeleton_pose) = self.motion_and_pose(t);
        let truth = self.truth_from(t, k, &motion, &skeleton_pose);
        let pose = self.tracker_pose(&truth);
        let data = match self.config.glove {
            GloveKind::Inertial => {
                let bodies = self.imu_bodies_from(&skeleton_pose);
                let mut samples: [Option<ImuSample>; N_IMUS] = [None; N_IMUS];
                for (i, body) in bodies.iter().enumerate() {
                    let reading = self.imus[i].measure(
                        body,
                        &self.config.imu_noise,
                        rate,
                        1.0 / rate,
                        self.config.magnetic_disturbance.as_ref(),
                        &mut self.noise_rng,
                    );
                    let reading = self.hold_mag(i, k, reading);
                    let lost = imu::bernoulli(&mut self.dropout_rng, self.config.dropout_rate);
                    samples[i] = (!lost).then_some(reading);
                }
                GloveData::Inertial {
                    hand: samples[0],
                    phalanges: std::array::from_fn(|f| std::array::from_fn(|j| samples[1 + f * N_PHALANGES + j])),
                }
            }
            GloveKind::Bend => {
                let readings = std::array::from_fn(|f| {
                    self.flex[f].read(
                        truth.bend[f],
                        self.config.bend_noise.adc_noise_lsb,
                        1.0 / rate,
                        &mut self.noise_rng,
                    )
                });
                if imu::bernoulli(&mut self.dropout_rng, self.config.dropout_rate) {
                    return None;
                }
                GloveData::Bend { readings }
            }
        };
        if self.config.gap.is_some_and(|g| g.contains(t)) {
            return None;
        }
        Some(Sample { frame: GloveFrame { seq: k, t, data }, pose, truth })
    }
}

impl Iterator for Emulator {
    type Item = Sample;

    fn next(&mut self) -> Option<Sample> {
        while self.next < self.n_samples {
            let k = self.next;
            self.next += 1;
            if let Some(s) = self.sample(k) {
                return Some(s);
            }
        }
        None
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = (self.n_samples - self.next) as usize;
        let lossy =
            self.config.gap.is_some() || (self.config.glove == GloveKind::Bend && self.config.dropout_rate > 0.0);
        let lower = if lossy { 0 } else { left };
        (lower, Some(left))
    }
}

/// Both hands of one operator from one configuration and one seed (issue 19): the left hand plays the scenario as
/// written, the right hand in mirror image ([`Side::Right`]), or each its own part of a two-handed scenario
/// ([`Scenario::TWO_HANDED`]; the scenario's seeded parameters, such as the meeting point, are shared). Each
/// glove has its own sensor errors, drawn from its own streams of the seed (parts, noise, dropouts, tracker jitter;
/// the left glove's are those of a one-hand [`Emulator`] of the seed, the right's come from other streams), so
/// two gloves of one operator do not err alike; the scenario and so the ground truth do not depend on them. Deterministic
/// given the seed. [`Emulator::own_calibration`] gives each glove's calibration recording. An iterator
/// of `[left, right]` sample pairs, one per sample time; a sample lost on either glove (a gap, a dropped bend
/// frame) is `None`.
#[derive(Debug, Clone)]
pub struct TwoHands {
    hands: [Emulator; 2],
    next: u64,
}

impl TwoHands {
    /// Both hands of `config` (its [`EmulatorConfig::side`] is ignored).
    pub fn new(config: EmulatorConfig) -> Result<Self, EmulatorError> {
        let left = Emulator::new(EmulatorConfig { side: Side::Left, ..config.clone() })?;
        let right = Emulator::with_glove(EmulatorConfig { side: Side::Right, ..config }, 1)?;
        Ok(Self { hands: [left, right], next: 0 })
    }

    /// The two emulators, left then right.
    pub fn hands(&self) -> &[Emulator; 2] {
        &self.hands
    }

    /// The ground truth of both hands at time `t` (s), labelled with `seq`.
    pub fn truth_at(&self, t: f64, seq: u64) -> [GroundTruth; 2] {
        [self.hands[0].truth_at(t, seq), self.hands[1].truth_at(t, seq)]
    }

    /// The number of sample times.
    pub fn n_samples(&self) -> u64 {
        self.hands[0].n_samples()
    }
}

impl Iterator for TwoHands {
    type Item = [Option<Sample>; 2];

    fn next(&mut self) -> Option<[Option<Sample>; 2]> {
        if self.next >= self.n_samples() {
            return None;
        }
        let k = self.next;
        self.next += 1;
        Some([self.hands[0].sample(k), self.hands[1].sample(k)])
    }
}

#[cfg(test)]
mod two_hands_tests {
    use super::*;

    /// The configurations tried: both gloves, several seeds, a one-handed and a two-handed scenario.
    fn configs() -> Vec<EmulatorConfig> {
        let mut out = Vec::new();
        for seed in 0..3 {
            for (scenario, glove) in [(Scenario::Random, GloveKind::Bend), (Scenario::Handover, GloveKind::Inertial)] {
                let mount_error_rad = if glove == GloveKind::Inertial { 0.02 } else { 0.0 };
                out.push(EmulatorConfig {
                    seconds: 0.5,
                    mount_error_rad,
                    ..EmulatorConfig::new(scenario, glove, seed)
                });
            }
        }
        out
    }

    /// Each glove of [`TwoHands`] has its own sensor errors (flex sensors, IMU biases, mounting errors, tracker
    /// jitter), the left one those of a one-hand emulator of the seed; the ground truth of each hand is the one a
    /// one-hand emulator of that side gives; and the same configuration gives the same samples.
    #[test]
    fn each_hand_has_its_own_sensor_errors_and_the_truth_is_unchanged() {
        for config in configs() {
            let two = TwoHands::new(config.clone()).unwrap();
            let [left, right] = two.hands();
            let one = |side| Emulator::new(EmulatorConfig { side, ..config.clone() }).unwrap();
            let (one_left, one_right) = (one(Side::Left), one(Side::Right));
            let bends = |e: &Emulator| e.flex_sensors().iter().map(|f| f.resistance(0.7)).collect::<Vec<_>>();
            assert_eq!(bends(left), bends(&one_left), "the left glove is the one-hand glove of the seed");
            assert!(bends(left).iter().zip(bends(right)).all(|(a, b)| *a != b), "{:?}", config.seed);
            assert_ne!(left.imu_parts(), right.imu_parts());
            assert_eq!(right.own_calibration().unwrap().flex_sensors(), right.flex_sensors());
            assert_eq!(one_right.flex_sensors(), left.flex_sensors(), "a one-hand right glove keeps the seed's parts");
            if config.mount_error_rad > 0.0 {
                assert_ne!(left.imu_mountings(), right.imu_mountings());
            }
            let pairs: Vec<_> = TwoHands::new(config.clone()).unwrap().collect();
            assert_eq!(pairs, TwoHands::new(config.clone()).unwrap().collect::<Vec<_>>(), "deterministic");
            let singles = [one_left.collect::<Vec<_>>(), one_right.collect::<Vec<_>>()];
            let mut jitter_differs = false;
            for (k, pair) in pairs.iter().enumerate() {
                for side in 0..2 {
                    let s = pair[side].as_ref().unwrap();
                    assert_eq!(s.truth, singles[side][k].truth, "truth of hand {side} at {k}");
                }
                let jitter = |s: &Sample| {
                    let p = s.pose.position;
                    let t = s.truth.hand_position;
                    [p[0] - t[0], p[1] - t[1], p[2] - t[2]]
                };
                let (l, r) = (jitter(pair[0].as_ref().unwrap()), jitter(pair[1].as_ref().unwrap()));
                jitter_differs |= l[0] != r[0] && l[2] != r[2] && l[1].abs() != r[1].abs();
            }
            assert!(jitter_differs, "the trackers' jitter differs");
        }
    }
}
