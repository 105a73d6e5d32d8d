//! Orientation fusion of one IMU: gyroscope, accelerometer and (optionally) magnetometer samples in, the sensor's
//! orientation relative to an earth frame out.
//!
//! [`Fusion`] wraps VQF (Laidig & Seel, "VQF: Highly Accurate IMU Orientation Estimation with Bias Estimation and
//! Magnetic Disturbance Rejection", Information Fusion 91 (2023) 187–204) through the `vqf-rs` crate, a direct port
//! of the official C++ implementation. The BROAD check in `tests/e2e/broad.rs` reproduces the reference VQF figures
//! with it (see BENCHMARKS.md), which is why we wrap it rather than write our own.
//!
//! What the wrapper adds:
//! - **validation before the filter sees a sample**: a sample with a NaN, an infinity, a zero accelerometer vector or a
//!   time stamp that does not increase is rejected with a [`FusionError`] and leaves the filter state untouched;
//! - **real time stamps** ([`Fusion::update_at`]): the gyroscope is integrated over the actual interval, a short gap
//!   (dropped samples) is bridged, and a long gap re-synchronises the filter (the orientation is re-initialised from
//!   the next samples while the gyroscope bias estimate and the magnetic field reference are kept);
//! - nalgebra quaternions at the boundary, and [`Madgwick`] as a simple baseline for comparison.
//!
//! Conventions: quaternions rotate sensor coordinates into earth coordinates (sensor to earth). The earth frame of the
//! 9D orientation is ENU (x east, y magnetic north, z up); the 6D earth frame shares the vertical axis but its heading
//! is arbitrary (fixed by the first sample and slowly drifting, since the heading is unobservable without a
//! magnetometer).

use std::fmt;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use vqf_rs::VQF;

use crate::frame::ImuSample;

/// Which sensors the orientation uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum FusionMode {
    /// Gyroscope and accelerometer: inclination is absolute, heading drifts slowly; immune to magnetic disturbances.
    Imu6d,
    /// Gyroscope, accelerometer and magnetometer: absolute heading (magnetic north), disturbances are detected and
    /// rejected for a while.
    Marg9d,
}

/// The settings of one [`Fusion`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FusionConfig {
    /// The sensor's nominal sampling rate, Hz. Use the exact value (BROAD's is 285.714… Hz, and 286 Hz already
    /// shifts the results by degrees).
    pub rate_hz: f64,
    /// The longest interval between two samples that is still bridged by integrating the gyroscope, s. After a
    /// longer gap the filter re-synchronises.
    pub max_gap_s: f64,
    /// VQF's accelerometer time constant, s (default 3 s). Smaller trusts the accelerometer more.
    pub tau_acc_s: f64,
    /// VQF's magnetometer time constant, s (default 9 s). Smaller trusts the magnetometer more.
    pub tau_mag_s: f64,
    /// VQF's gyroscope bias estimation while the sensor moves (default on). Off, the bias is only learnt at rest
    /// (if [`FusionConfig::rest_bias_estimation`] is on) and a residual bias b leaves an inclination error of about
    /// b·τ_acc.
    #[serde(default = "yes")]
    pub motion_bias_estimation: bool,
    /// VQF's rest detection and gyroscope bias estimation at rest (default on).
    #[serde(default = "yes")]
    pub rest_bias_estimation: bool,
    /// VQF's magnetic disturbance detection and rejection (default on). It only matters for 9D; with rest
    /// detection also off, it saves the gyroscope low-pass filter of every step.
    #[serde(default = "yes")]
    pub mag_disturbance_rejection: bool,
    /// The heading's fast start, s (0 keeps VQF's own start). VQF starts the 9D heading as the running mean of every
    /// magnetometer disagreement since the first sample, over its first τ_mag: when the recording starts in the
    /// middle of a motion, the first samples' inclination is poor (linear acceleration), so are their disagreements,
    /// and the mean keeps them for seconds. With a fast start the heading follows the magnetometer with at most
    /// this time constant during those first τ_mag seconds (after creation and after every re-synchronisation),
    /// forgetting the poor first estimates; then VQF's own gain takes over.
    #[serde(default)]
    pub mag_start_tau_s: f64,
}

fn yes() -> bool {
    true
}

/// The default heading fast start ([`FusionConfig::mag_start_tau_s`]), s.
pub const MAG_START_TAU_S: f64 = 0.3;

impl FusionConfig {
    /// VQF's defaults at the given sampling rate (Hz), bridging gaps up to 0.25 s.
    pub fn new(rate_hz: f64) -> Self {
        Self {
            rate_hz,
            max_gap_s: 0.25,
            tau_acc_s: 3.0,
            tau_mag_s: 9.0,
            motion_bias_estimation: true,
            rest_bias_estimation: true,
            mag_disturbance_rejection: true,
            mag_start_tau_s: MAG_START_TAU_S,
        }
    }

    /// The lean 6D filter for sensors whose heading is not used absolutely (the finger IMUs of a glove): VQF's
    /// defaults at the given rate (Hz) without gyroscope bias estimation (neither in motion nor at rest) and without
    /// magnetic disturbance rejection (the magnetometer is not used). Its step costs about 60 % of the full filter's.
    ///
    /// With `vqf-rs`'s motion bias estimation compiled in (the hand IMU needs it), rest bias estimation alone still
    /// runs the full bias filter in every step, so it is off too: the sensor's residual gyroscope bias b is not learnt
    /// and leaves an inclination error of about b·τ_acc.
    pub fn lean_6d(rate_hz: f64) -> Self {
        Self {
            motion_bias_estimation: false,
            rest_bias_estimation: false,
            mag_disturbance_rejection: false,
            ..Self::new(rate_hz)
        }
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<(), FusionError> {
        // The sampling rate bounds keep VQF's filter coefficients meaningful; no IMU runs outside them.
        if !(self.rate_hz.is_finite() && self.rate_hz >= 1e-3 && self.rate_hz <= 1e6) {
            return Err(FusionError::BadConfig { field: "rate_hz", value: self.rate_hz });
        }
        for (field, value) in
            [("max_gap_s", self.max_gap_s), ("tau_acc_s", self.tau_acc_s), ("tau_mag_s", self.tau_mag_s)]
        {
            if !(value.is_finite() && value > 0.0) {
                return Err(FusionError::BadConfig { field, value });
            }
        }
        if !(self.mag_start_tau_s.is_finite() && self.mag_start_tau_s >= 0.0) {
            return Err(FusionError::BadConfig { field: "mag_start_tau_s", value: self.mag_start_tau_s });
        }
        Ok(())
    }
}

/// Why a sample or a configuration was rejected. A rejected sample leaves the filter state untouched.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FusionError {
    #[error("fusion setting {field} is out of range ({value})")]
    BadConfig { field: &'static str, value: f64 },
    #[error("{sensor} axis {axis} is not finite ({value})")]
    NotFinite { sensor: &'static str, axis: usize, value: f64 },
    #[error("accelerometer reads exactly zero: no gravity, the sample carries no information")]
    ZeroAcc,
    #[error("time stamp {t} s is not finite")]
    BadTime { t: f64 },
    #[error("time went backwards or stood still: {t} s after {last_t} s")]
    TimeNotIncreasing { t: f64, last_t: f64 },
}

/// What [`Fusion::update_at`] did with an accepted sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Step {
    /// The first sample after creation or a reset.
    First,
    /// A regular step over the given interval, s.
    Regular { dt_s: f64 },
    /// Samples were missing: the gyroscope was integrated over the whole gap, s.
    Bridged { dt_s: f64 },
    /// The gap was longer than [`FusionConfig::max_gap_s`]: the orientation was re-initialised from this sample,
    /// keeping the gyroscope bias and the magnetic field reference.
    Resynchronised { gap_s: f64 },
}

/// Checks that a sample is usable by the filter.
pub fn validate_sample(sample: &ImuSample, use_mag: bool) -> Result<(), FusionError> {
    // The common case first, cheaply: every value finite and some gravity.
    let finite = |v: &[f64; 3]| v[0].is_finite() && v[1].is_finite() && v[2].is_finite();
    if finite(&sample.gyr) && finite(&sample.acc) && (!use_mag || finite(&sample.mag)) && sample.acc != [0.0; 3] {
        return Ok(());
    }
    let sensors: [(&'static str, &[f64; 3]); 3] = [("gyr", &sample.gyr), ("acc", &sample.acc), ("mag", &sample.mag)];
    for (sensor, v) in sensors.iter().take(if use_mag { 3 } else { 2 }) {
        for (axis, &value) in v.iter().enumerate() {
            if !value.is_finite() {
                return Err(FusionError::NotFinite { sensor, axis, value });
            }
        }
    }
    if sample.acc == [0.0; 3] {
        return Err(FusionError::ZeroAcc);
    }
    Ok(())
}

/// Orientation fusion of one IMU (VQF).
pub struct Fusion {
    vqf: VQF,
    config: FusionConfig,
    ts_s: f64,
    last_t: Option<f64>,
    /// Magnetometer updates left in the heading's fast start.
    mag_start_left: u32,
}

/// Calls `f` on every number of a VQF state, in a fixed order (the one source of the serialised layout).
fn visit_state(state: &mut vqf_rs::State, f: &mut impl FnMut(&mut f64)) {
    let q = |q: &mut vqf_rs::Quaternion, f: &mut dyn FnMut(&mut f64)| {
        f(&mut q.0);
        f(&mut q.1);
        f(&mut q.2);
        f(&mut q.3);
    };
    q(&mut state.gyr_quat, f);
    q(&mut state.acc_quat, f);
    f(&mut state.delta);
    state.last_acc_lp.iter_mut().for_each(&mut *f);
    state.acc_lp_state.iter_mut().flatten().for_each(&mut *f);
    f(&mut state.last_acc_corr_angular_rate);
    f(&mut state.k_mag_init);
    f(&mut state.last_mag_dis_angle);
    f(&mut state.last_mag_corr_angular_rate);
    state.bias.iter_mut().for_each(&mut *f);
    state.bias_p.0.iter_mut().flatten().for_each(&mut *f);
    state.motion_bias_est_rlp_state.iter_mut().flatten().for_each(&mut *f);
    state.motion_bias_est_bias_lp_state.iter_mut().flatten().for_each(&mut *f);
    state.rest_last_squared_deviations.iter_mut().for_each(&mut *f);
    f(&mut state.rest_t);
    state.rest_last_gyr_lp.iter_mut().for_each(&mut *f);
    state.rest_gyr_lp_state.iter_mut().flatten().for_each(&mut *f);
    state.rest_last_acc_lp.iter_mut().for_each(&mut *f);
    state.rest_acc_lp_state.iter_mut().flatten().for_each(&mut *f);
    for v in [
        &mut state.mag_ref_norm,
        &mut state.mag_ref_dip,
        &mut state.mag_undisturbed_t,
        &mut state.mag_reject_t,
        &mut state.mag_candidate_norm,
        &mut state.mag_candidate_dip,
        &mut state.mag_candidate_t,
    ] {
        f(v);
    }
    state.mag_norm_dip.iter_mut().for_each(&mut *f);
    state.mag_norm_dip_lp_state.iter_mut().flatten().for_each(&mut *f);
}

/// The serialised form of a [`Fusion`]: the settings, the time of the last sample and VQF's whole state.
#[derive(Serialize, Deserialize)]
struct FusionSnapshot {
    config: FusionConfig,
    last_t: Option<f64>,
    rest_detected: bool,
    mag_dist_detected: bool,
    #[serde(default)]
    mag_start_left: u32,
    /// VQF's numbers as IEEE-754 bit patterns, so that NaN (VQF's "not initialised yet") and exact values survive
    /// any format, JSON included.
    state_bits: Vec<u64>,
}

impl Serialize for Fusion {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut state = *self.vqf.state();
        let mut state_bits = Vec::with_capacity(128);
        visit_state(&mut state, &mut |v| state_bits.push(v.to_bits()));
        FusionSnapshot {
            config: self.config,
            last_t: self.last_t,
            rest_detected: state.rest_detected,
            mag_dist_detected: state.mag_dist_detected,
            mag_start_left: self.mag_start_left,
            state_bits,
        }
        .serialize(serializer)
    }
}

impl<'de> Deserialize<'de> for Fusion {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let snap = FusionSnapshot::deserialize(deserializer)?;
        let mut fusion = Fusion::new(snap.config).map_err(D::Error::custom)?;
        let mut state = *fusion.vqf.state();
        let mut n = 0usize;
        visit_state(&mut state, &mut |_| n += 1);
        if snap.state_bits.len() != n {
            return Err(D::Error::custom(format!("fusion state has {} numbers, expected {n}", snap.state_bits.len())));
        }
        let mut bits = snap.state_bits.iter();
        visit_state(&mut state, &mut |v| *v = f64::from_bits(*bits.next().expect("length checked above")));
        state.rest_detected = snap.rest_detected;
        state.mag_dist_detected = snap.mag_dist_detected;
        *fusion.vqf.state_mut() = state;
        fusion.last_t = snap.last_t;
        fusion.mag_start_left = snap.mag_start_left;
        Ok(fusion)
    }
}

impl Clone for Fusion {
    fn clone(&self) -> Self {
        // `vqf_rs::VQF` is not `Clone`, but its state is plain data: rebuild the coefficients, copy the state.
        let mut vqf = VQF::new(self.ts_s, None, None, Some(*self.vqf.params()));
        *vqf.state_mut() = *self.vqf.state();
        Self { vqf, config: self.config, ts_s: self.ts_s, last_t: self.last_t, mag_start_left: self.mag_start_left }
    }
}

impl fmt::Debug for Fusion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Fusion")
            .field("config", &self.config)
            .field("last_t", &self.last_t)
            .field("quat_9d", &self.orientation_9d())
            .field("bias", &self.vqf.bias_estimate().0)
            .finish()
    }
}

fn vqf_params(config: &FusionConfig) -> vqf_rs::Params {
    vqf_rs::Params {
        tau_acc: config.tau_acc_s,
        tau_mag: config.tau_mag_s,
        motion_bias_est_enabled: config.motion_bias_estimation,
        rest_bias_est_enabled: config.rest_bias_estimation,
        mag_dist_rejection_enabled: config.mag_disturbance_rejection,
        ..Default::default()
    }
}

/// VQF's output quaternions are products of quaternions it normalises in every step, unit to rounding: no second
/// normalisation.
fn to_unit(q: vqf_rs::Quaternion) -> UnitQuaternion<f64> {
    UnitQuaternion::new_unchecked(Quaternion::new(q.0, q.1, q.2, q.3))
}

impl Fusion {
    /// A filter at rest at the identity orientation, waiting for its first sample.
    pub fn new(config: FusionConfig) -> Result<Self, FusionError> {
        config.validate()?;
        let ts_s = 1.0 / config.rate_hz;
        let vqf = VQF::new(ts_s, None, None, Some(vqf_params(&config)));
        let mut fusion = Self { vqf, config, ts_s, last_t: None, mag_start_left: 0 };
        fusion.start_heading();
        Ok(fusion)
    }

    /// Arms the heading's fast start (see [`FusionConfig::mag_start_tau_s`]) for VQF's first τ_mag of samples.
    fn start_heading(&mut self) {
        self.mag_start_left = if self.config.mag_start_tau_s > 0.0 {
            (self.config.tau_mag_s / self.ts_s).ceil().min(f64::from(u32::MAX)) as u32
        } else {
            0
        };
    }

    /// One magnetometer update, with the fast start's lower bound on VQF's initial gain.
    fn update_mag(&mut self, mag: [f64; 3]) {
        if self.mag_start_left > 0 {
            self.mag_start_left -= 1;
            // VQF's gain is max(its gain, k_mag_init) while k_mag_init is not zero, and k_mag_init follows 1/N:
            // keeping it at least ts/τ makes the start a first-order filter of time constant τ once 1/N is smaller.
            // After the fast start k_mag_init decays as 1/N again until VQF switches it off.
            let k = (self.ts_s / self.config.mag_start_tau_s).min(1.0);
            let state = self.vqf.state_mut();
            state.k_mag_init = state.k_mag_init.max(k);
        }
        self.vqf.update_mag(mag);
    }

    /// One VQF step at the nominal rate.
    fn step(&mut self, sample: &ImuSample, use_mag: bool) {
        self.vqf.update_gyr(sample.gyr);
        self.vqf.update_acc(sample.acc);
        if use_mag {
            self.update_mag(sample.mag);
        }
    }

    /// The settings.
    pub fn config(&self) -> &FusionConfig {
        &self.config
    }

    /// The nominal sampling interval, s.
    pub fn sample_time_s(&self) -> f64 {
        self.ts_s
    }

    /// The time stamp of the last accepted sample, s (only set by [`Fusion::update_at`]).
    pub fn last_t(&self) -> Option<f64> {
        self.last_t
    }

    /// One sample at the nominal rate, without time stamps. The magnetometer is used when `use_mag` is set
    /// (it only affects the 9D orientation).
    pub fn update(&mut self, sample: &ImuSample, use_mag: bool) -> Result<(), FusionError> {
        validate_sample(sample, use_mag)?;
        self.step(sample, use_mag);
        Ok(())
    }

    /// One time-stamped sample (`t` in s). The gyroscope is integrated over the actual interval since the previous
    /// sample; gaps up to [`FusionConfig::max_gap_s`] are bridged, longer ones re-synchronise the filter.
    pub fn update_at(&mut self, t: f64, sample: &ImuSample, use_mag: bool) -> Result<Step, FusionError> {
        if !t.is_finite() {
            return Err(FusionError::BadTime { t });
        }
        validate_sample(sample, use_mag)?;
        self.update_at_validated(t, sample, use_mag)
    }

    /// [`Fusion::update_at`] for a sample that already passed [`validate_sample`] with the same `use_mag`
    /// (the glove checks a whole frame before any filter sees it) and a finite `t`.
    pub(crate) fn update_at_validated(
        &mut self,
        t: f64,
        sample: &ImuSample,
        use_mag: bool,
    ) -> Result<Step, FusionError> {
        let step = match self.last_t {
            None => Step::First,
            Some(last_t) => {
                let dt_s = t - last_t;
                if dt_s.is_nan() || dt_s <= 0.0 {
                    return Err(FusionError::TimeNotIncreasing { t, last_t });
                }
                if dt_s > self.config.max_gap_s {
                    Step::Resynchronised { gap_s: dt_s }
                } else if dt_s > 1.5 * self.ts_s {
                    Step::Bridged { dt_s }
                } else {
                    Step::Regular { dt_s }
                }
            }
        };
        match step {
            Step::First => self.step(sample, use_mag),
            Step::Regular { dt_s } | Step::Bridged { dt_s } => {
                self.vqf.update_gyr_with_ts(sample.gyr, dt_s);
                self.vqf.update_acc(sample.acc);
                if use_mag {
                    self.update_mag(sample.mag);
                }
            }
            Step::Resynchronised { .. } => {
                self.resynchronise();
                self.step(sample, use_mag);
            }
        }
        self.last_t = Some(t);
        Ok(step)
    }

    /// Forgets the orientation, keeping what was learnt about the sensor (gyroscope bias) and the environment
    /// (magnetic field reference). The next sample re-initialises the inclination at once and the heading within
    /// a few samples.
    pub fn resynchronise(&mut self) {
        let (bias, sigma) = self.vqf.bias_estimate();
        let (norm, dip) = (self.vqf.mag_ref_norm(), self.vqf.mag_ref_dip());
        self.vqf.reset_state();
        self.vqf.set_bias_estimate(bias, Some(sigma));
        if norm > 0.0 {
            self.vqf.set_mag_ref(norm, dip);
        }
        self.start_heading();
    }

    /// Forgets everything, as if newly created.
    pub fn reset(&mut self) {
        self.vqf.reset_state();
        self.last_t = None;
        self.start_heading();
    }

    /// The orientation in the given mode, sensor to earth.
    pub fn orientation(&self, mode: FusionMode) -> UnitQuaternion<f64> {
        match mode {
            FusionMode::Imu6d => self.orientation_6d(),
            FusionMode::Marg9d => self.orientation_9d(),
        }
    }

    /// The magnetometer-free orientation, sensor to the 6D earth frame (z up, arbitrary heading).
    pub fn orientation_6d(&self) -> UnitQuaternion<f64> {
        to_unit(self.vqf.quat_6d())
    }

    /// The orientation with the magnetometer, sensor to ENU. Equal to the 6D orientation when no magnetometer
    /// sample was used.
    pub fn orientation_9d(&self) -> UnitQuaternion<f64> {
        to_unit(self.vqf.quat_9d())
    }

    /// The gyroscope bias estimate, rad/s.
    pub fn gyr_bias(&self) -> Vector3<f64> {
        Vector3::from(self.vqf.bias_estimate().0)
    }

    /// Whether the sensor is detected to be at rest.
    pub fn rest_detected(&self) -> bool {
        self.vqf.rest_detected()
    }

    /// Whether a magnetic disturbance is detected (the magnetometer is then ignored for up to 60 s).
    pub fn mag_disturbed(&self) -> bool {
        self.vqf.mag_dist_detected()
    }
}

/// Madgwick's gradient-descent filter (Madgwick, Harrison, Vaidyanathan, ICORR 2011), as in the PyPI `ahrs` package:
/// a baseline to compare VQF with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Madgwick {
    q: Quaternion<f64>,
    /// The filter gain β, rad/s.
    pub beta: f64,
    ts_s: f64,
    initialised: bool,
}

impl Madgwick {
    /// The PyPI `ahrs` default gain for MARG (9D) updates.
    pub const BETA_MARG: f64 = 0.041;
    /// The PyPI `ahrs` default gain for IMU (6D) updates.
    pub const BETA_IMU: f64 = 0.033;

    /// A filter at the given rate (Hz) and gain (rad/s).
    pub fn new(rate_hz: f64, beta: f64) -> Result<Self, FusionError> {
        FusionConfig::new(rate_hz).validate()?;
        if !(beta.is_finite() && beta >= 0.0) {
            return Err(FusionError::BadConfig { field: "beta", value: beta });
        }
        Ok(Self { q: Quaternion::identity(), beta, ts_s: 1.0 / rate_hz, initialised: false })
    }

    /// The orientation, sensor to earth (ENU, like VQF's 9D output).
    pub fn orientation(&self) -> UnitQuaternion<f64> {
        // The filter works in north-west-up coordinates (Madgwick's field reference lies in the x-z plane);
        // a quarter turn about z maps them to east-north-up.
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2)
            * UnitQuaternion::from_quaternion(self.q)
    }

    /// One sample; the magnetometer is used when `use_mag` is set and its reading is not zero. The first sample
    /// initialises the orientation from the accelerometer (and magnetometer), as `ahrs` does.
    pub fn update(&mut self, sample: &ImuSample, use_mag: bool) -> Result<(), FusionError> {
        validate_sample(sample, use_mag)?;
        let acc = Vector3::from(sample.acc).normalize();
        let mag = Vector3::from(sample.mag);
        let use_mag = use_mag && mag.norm() > 0.0;
        if !self.initialised {
            self.q = initial_quaternion(&acc, use_mag.then_some(&mag));
            self.initialised = true;
            return Ok(());
        }
        let q = self.q;
        let (w, x, y, z) = (q.w, q.i, q.j, q.k);
        let gyr = Quaternion::new(0.0, sample.gyr[0], sample.gyr[1], sample.gyr[2]);
        let mut q_dot = 0.5 * (q * gyr);
        let grad = if use_mag {
            let m = mag.normalize();
            // The field in the earth frame, with its horizontal part rotated onto x.
            let h = q * Quaternion::new(0.0, m.x, m.y, m.z) * q.conjugate();
            let bx = (h.i * h.i + h.j * h.j).sqrt();
            let bz = h.k;
            let f = [
                2.0 * (x * z - w * y) - acc.x,
                2.0 * (w * x + y * z) - acc.y,
                2.0 * (0.5 - x * x - y * y) - acc.z,
                2.0 * bx * (0.5 - y * y - z * z) + 2.0 * bz * (x * z - w * y) - m.x,
                2.0 * bx * (x * y - w * z) + 2.0 * bz * (w * x + y * z) - m.y,
                2.0 * bx * (w * y + x * z) + 2.0 * bz * (0.5 - x * x - y * y) - m.z,
            ];
            let j = [
                [-2.0 * y, 2.0 * z, -2.0 * w, 2.0 * x],
                [2.0 * x, 2.0 * w, 2.0 * z, 2.0 * y],
                [0.0, -4.0 * x, -4.0 * y, 0.0],
                [-2.0 * bz * y, 2.0 * bz * z, -4.0 * bx * y - 2.0 * bz * w, -4.0 * bx * z + 2.0 * bz * x],
                [
                    -2.0 * bx * z + 2.0 * bz * x,
                    2.0 * bx * y + 2.0 * bz * w,
                    2.0 * bx * x + 2.0 * bz * z,
                    -2.0 * bx * w + 2.0 * bz * y,
                ],
                [2.0 * bx * y, 2.0 * bx * z - 4.0 * bz * x, 2.0 * bx * w - 4.0 * bz * y, 2.0 * bx * x],
            ];
            gradient(&j, &f)
        } else {
            let f = [2.0 * (x * z - w * y) - acc.x, 2.0 * (w * x + y * z) - acc.y, 2.0 * (0.5 - x * x - y * y) - acc.z];
            let j = [
                [-2.0 * y, 2.0 * z, -2.0 * w, 2.0 * x],
                [2.0 * x, 2.0 * w, 2.0 * z, 2.0 * y],
                [0.0, -4.0 * x, -4.0 * y, 0.0],
            ];
            gradient(&j, &f)
        };
        let norm = grad.norm();
        if norm > 0.0 {
            q_dot -= self.beta * grad / norm;
        }
        let next = q + q_dot * self.ts_s;
        if next.norm() > 0.0 && next.coords.iter().all(|v| v.is_finite()) {
            self.q = next.normalize();
        }
        Ok(())
    }
}

fn gradient<const N: usize>(j: &[[f64; 4]; N], f: &[f64; N]) -> Quaternion<f64> {
    let mut g = [0.0; 4];
    for (row, fi) in j.iter().zip(f) {
        for (gk, jk) in g.iter_mut().zip(row) {
            *gk += jk * fi;
        }
    }
    Quaternion::new(g[0], g[1], g[2], g[3])
}

/// The orientation (sensor to earth) whose earth z is along the measured gravity reaction and, with a
/// magnetometer, whose earth x points to magnetic north (horizontal part of the field); otherwise heading zero.
fn initial_quaternion(acc: &Vector3<f64>, mag: Option<&Vector3<f64>>) -> Quaternion<f64> {
    let up = acc.normalize();
    let east_or_y = match mag {
        Some(m) if up.cross(m).norm() > 1e-9 => up.cross(m).normalize(),
        _ => {
            // Without a usable field, take the sensor's own x axis projected on the horizontal plane as north.
            let x = Vector3::x();
            let h = x - up * up.dot(&x);
            if h.norm() > 1e-6 { up.cross(&h.normalize()) } else { up.cross(&Vector3::y()).normalize() }
        }
    };
    // Columns of the earth-to-sensor matrix expressed in sensor coordinates: north (x), west (y), up (z).
    let west = east_or_y;
    let north = west.cross(&up);
    let m = nalgebra::Matrix3::from_columns(&[north, west, up]);
    // m maps earth coordinates to sensor coordinates; its transpose is sensor to earth.
    let rot = nalgebra::Rotation3::from_matrix_unchecked(m.transpose());
    *UnitQuaternion::from_rotation_matrix(&rot).quaternion()
}

/// The orientation error of an estimate against a reference (both sensor to earth), split as the BROAD benchmark
/// does, rad.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OrientationError {
    /// The whole rotation angle between the two, rad.
    pub total: f64,
    /// The part about the vertical (earth z) axis, rad.
    pub heading: f64,
    /// The part about horizontal axes, rad.
    pub inclination: f64,
}

impl OrientationError {
    /// The error of `estimate` against `reference`, from the error quaternion in the earth frame
    /// `q_err = q_est ⊗ q_ref⁻¹`: total `2·acos(|w|)`, heading `2·atan(|z/w|)`, inclination `2·acos(√(w² + z²))`.
    pub fn between(estimate: &UnitQuaternion<f64>, reference: &UnitQuaternion<f64>) -> Self {
        let e = (estimate * reference.inverse()).into_inner();
        let (w, z) = (e.w.abs(), e.k.abs());
        let total = 2.0 * w.min(1.0).acos();
        let heading = 2.0 * z.atan2(w).min(std::f64::consts::FRAC_PI_2);
        let inclination = 2.0 * (w * w + z * z).sqrt().min(1.0).acos();
        Self { total, heading, inclination }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RATE_HZ: f64 = 100.0;

    /// A sensor turning about its z axis at `rate` rad/s, z up, in a field pointing north and down.
    fn turning(rate: f64, t: f64) -> ImuSample {
        let yaw = rate * t;
        let (s, c) = yaw.sin_cos();
        // The earth field (ENU: north and down) in sensor coordinates, for a sensor yawed by `yaw`.
        let (north, down) = (20.0, -45.0);
        ImuSample { gyr: [0.0, 0.0, rate], acc: [0.0, 0.0, 9.81], mag: [north * s, north * c, down] }
    }

    fn heading(q: &UnitQuaternion<f64>) -> f64 {
        q.euler_angles().2
    }

    #[test]
    fn bad_samples_are_rejected_and_leave_the_state_alone() {
        let mut fusion = Fusion::new(FusionConfig::new(RATE_HZ)).unwrap();
        for i in 0..200 {
            fusion.update_at(i as f64 / RATE_HZ, &turning(0.5, i as f64 / RATE_HZ), true).unwrap();
        }
        let before = (fusion.orientation_9d(), fusion.orientation_6d(), fusion.last_t());
        let t = 200.0 / RATE_HZ;
        let mut bad = turning(0.5, t);
        bad.gyr[1] = f64::NAN;
        assert!(matches!(
            fusion.update_at(t, &bad, true),
            Err(FusionError::NotFinite { sensor: "gyr", axis: 1, value }) if value.is_nan()
        ));
        let mut inf = turning(0.5, t);
        inf.mag[2] = f64::INFINITY;
        assert!(matches!(fusion.update_at(t, &inf, true), Err(FusionError::NotFinite { sensor: "mag", axis: 2, .. })));
        // Without the magnetometer, a broken magnetometer reading does not matter.
        let mut ok_6d = fusion.clone();
        assert!(ok_6d.update_at(t, &inf, false).is_ok());
        let zero = ImuSample { acc: [0.0; 3], ..turning(0.5, t) };
        assert_eq!(fusion.update_at(t, &zero, true), Err(FusionError::ZeroAcc));
        assert!(matches!(
            fusion.update_at(t - 0.5, &turning(0.5, t), true),
            Err(FusionError::TimeNotIncreasing { .. })
        ));
        assert!(matches!(fusion.update_at(f64::NAN, &turning(0.5, t), true), Err(FusionError::BadTime { .. })));
        assert_eq!((fusion.orientation_9d(), fusion.orientation_6d(), fusion.last_t()), before);
        // And the next good sample carries on as if the bad ones never came.
        let mut reference = fusion.clone();
        fusion.update_at(t, &turning(0.5, t), true).unwrap();
        reference.update_at(t, &turning(0.5, t), true).unwrap();
        assert_eq!(fusion.orientation_9d(), reference.orientation_9d());
        assert!(fusion.orientation_9d().coords.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn time_stamps_integrate_the_real_interval() {
        // Half the samples are missing: integrating over the real interval keeps the heading right.
        let rate = 0.8;
        let mut gappy = Fusion::new(FusionConfig::new(RATE_HZ)).unwrap();
        let mut steps = Vec::new();
        for i in (0..400).filter(|i| i % 4 != 1 && i % 4 != 2) {
            let t = i as f64 / RATE_HZ;
            steps.push(gappy.update_at(t, &turning(rate, t), false).unwrap());
        }
        assert_eq!(steps[0], Step::First);
        assert!(steps.iter().any(|s| matches!(s, Step::Bridged { .. })));
        assert!(steps.iter().any(|s| matches!(s, Step::Regular { .. })));
        let t_end = 399.0 / RATE_HZ;
        let truth = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rate * t_end);
        let first = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.0);
        // The 6D frame's heading is fixed by the first sample (yaw 0 here), so it can be compared directly.
        let err = OrientationError::between(&gappy.orientation_6d(), &(truth * first));
        assert!(err.total.to_degrees() < 0.5, "error {}°", err.total.to_degrees());
    }

    #[test]
    fn a_long_gap_resynchronises_and_the_heading_comes_back() {
        let rate = 0.3;
        let mut fusion = Fusion::new(FusionConfig::new(RATE_HZ)).unwrap();
        for i in 0..1000 {
            let t = i as f64 / RATE_HZ;
            fusion.update_at(t, &turning(rate, t), true).unwrap();
        }
        // Two seconds of nothing, then samples again.
        let mut saw_resync = false;
        for i in 1200..1600 {
            let t = i as f64 / RATE_HZ;
            let step = fusion.update_at(t, &turning(rate, t), true).unwrap();
            saw_resync |= matches!(step, Step::Resynchronised { gap_s } if (gap_s - 2.01).abs() < 1e-9);
            let q = fusion.orientation_9d();
            assert!(q.coords.iter().all(|v| v.is_finite()));
        }
        assert!(saw_resync);
        let t_end = 1599.0 / RATE_HZ;
        let expected = rate * t_end;
        let diff = (heading(&fusion.orientation_9d()) - expected + std::f64::consts::PI)
            .rem_euclid(2.0 * std::f64::consts::PI)
            - std::f64::consts::PI;
        assert!(diff.abs().to_degrees() < 1.0, "heading off by {}°", diff.to_degrees());
    }

    #[test]
    fn serialised_fusion_continues_bit_for_bit() {
        let mut fusion = Fusion::new(FusionConfig::new(RATE_HZ)).unwrap();
        // Early, while VQF's filters still hold NaN markers, and later.
        for n in [3, 400] {
            for i in 0..n {
                let t = i as f64 / RATE_HZ + fusion.last_t().map_or(0.0, |t| t + 0.01);
                fusion.update_at(t, &turning(0.4, t), true).unwrap();
            }
            let text = serde_json::to_string(&fusion).unwrap();
            let mut reference = fusion.clone();
            let mut restored: Fusion = serde_json::from_str(&text).unwrap();
            for i in 1..200 {
                let t = fusion.last_t().unwrap() + i as f64 / RATE_HZ;
                reference.update_at(t, &turning(0.4, t), true).unwrap();
                restored.update_at(t, &turning(0.4, t), true).unwrap();
                assert_eq!(reference.orientation_9d(), restored.orientation_9d());
                assert_eq!(reference.gyr_bias(), restored.gyr_bias());
            }
        }
        assert!(serde_json::from_str::<Fusion>(r#"{"config":{"rate_hz":100.0,"max_gap_s":0.25,"tau_acc_s":3.0,"tau_mag_s":9.0},"last_t":null,"rest_detected":false,"mag_dist_detected":false,"state_bits":[1,2]}"#).is_err());
    }

    /// A recording that starts in the middle of a motion: for the first 0.4 s a linear acceleration tilts the
    /// measured gravity by about 17° one way, then the other, so the first inclination estimates, and the heading disagreements measured
    /// with them, are poor. VQF's own start keeps their mean for seconds; the fast start forgets them.
    #[test]
    fn the_heading_fast_start_forgets_a_poor_first_estimate() {
        let run = |mag_start_tau_s: f64| {
            let mut fusion = Fusion::new(FusionConfig { mag_start_tau_s, ..FusionConfig::new(RATE_HZ) }).unwrap();
            let mut errors = Vec::new();
            for i in 0..500 {
                let t = i as f64 / RATE_HZ;
                let mut sample = turning(0.5, t);
                // The hand accelerates, then brakes: the linear acceleration averages out, as over any motion.
                if t < 0.2 {
                    sample.acc[0] += 3.0;
                } else if t < 0.4 {
                    sample.acc[0] -= 3.0;
                }
                fusion.update_at(t, &sample, true).unwrap();
                let truth = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.5 * t);
                errors.push(OrientationError::between(&fusion.orientation_9d(), &truth).heading.to_degrees());
            }
            errors
        };
        let (vqf, fast) = (run(0.0), run(MAG_START_TAU_S));
        // Measured: at 2 s 4.5° with VQF's start, 0.1° with the fast start; at 5 s 1.6° and 0.7°.
        assert!(vqf[200] > 3.0, "{}", vqf[200]);
        assert!(fast[200] < 0.5, "{}", fast[200]);
        assert!(fast[499] < 1.0 && fast[499] < vqf[499], "{} {}", fast[499], vqf[499]);
        assert!(matches!(
            Fusion::new(FusionConfig { mag_start_tau_s: -1.0, ..FusionConfig::new(RATE_HZ) }),
            Err(FusionError::BadConfig { field: "mag_start_tau_s", .. })
        ));
    }

    #[test]
    fn bad_settings_are_rejected() {
        for rate in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(Fusion::new(FusionConfig::new(rate)), Err(FusionError::BadConfig { .. })));
        }
        let cfg = FusionConfig { max_gap_s: 0.0, ..FusionConfig::new(50.0) };
        assert!(matches!(Fusion::new(cfg), Err(FusionError::BadConfig { field: "max_gap_s", .. })));
        assert!(Madgwick::new(100.0, f64::NAN).is_err());
    }

    #[test]
    fn orientation_error_splits_heading_and_inclination() {
        let a = UnitQuaternion::identity();
        let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.2);
        let e = OrientationError::between(&yaw, &a);
        assert!((e.total - 0.2).abs() < 1e-12 && (e.heading - 0.2).abs() < 1e-12 && e.inclination.abs() < 1e-7);
        let tilt = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.3);
        let e = OrientationError::between(&tilt, &a);
        assert!((e.total - 0.3).abs() < 1e-12 && e.heading.abs() < 1e-12 && (e.inclination - 0.3).abs() < 1e-7);
    }
}
