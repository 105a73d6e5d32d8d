//! A BNO055-like IMU: what an accelerometer, gyroscope and magnetometer rigidly attached to a moving body report in
//! their own frame, with seeded per-part errors and per-sample noise.
//!
//! The measurement model, per axis of the sensor frame S (R = the sensor's orientation in the operator frame):
//! - `gyr = q(sat(k_g ∘ (Rᵀ ω) + b_g(t) + n_g))`, `b_g(t)` a turn-on bias plus a random walk;
//! - `acc = q(sat(k_a ∘ (Rᵀ (a − g)) + b_a + n_a))` with `g = (0, 0, −9.80665)` m/s², so a sensor at rest reads
//!   +9.81 m/s² along the operator's up direction;
//! - `mag = q(k_m ∘ (Rᵀ (B_earth + B_magnet(p))) + h + n_m)`, `h` a hard-iron offset, `k_m` a soft-iron scale;
//!
//! where `k` are per-axis scale factors near 1, `n` white noise of standard deviation `density · √rate`,
//! `q` the quantisation to the BNO055's LSB and `sat` its range.

use std::f64::consts::PI;

use nalgebra::Vector3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use teleglove_core::frame::ImuSample;

use crate::{body::Body, gauss};

const DEG: f64 = PI / 180.0;

/// Standard gravity, m/s². Gravity points along −z of the operator frame.
pub const GRAVITY: f64 = 9.80665;

/// The Earth's magnetic field in the operator frame, µT: 49 µT with a dip of 66° (mid-latitude Europe), magnetic
/// north along the operator's forward axis x. So a magnetometer-aided (9D) fusion's heading is relative to the
/// operator frame: its "north" is the operator's x.
pub const EARTH_FIELD_UT: [f64; 3] = [19.930_095_510_714_21, 0.0, -44.763_727_424_487_44];

/// The BNO055's least significant bits (datasheet: 1 rps = 900 LSB, 1 m/s² = 100 LSB, 1 µT = 16 LSB).
pub const GYR_LSB: f64 = 1.0 / 900.0;
/// Accelerometer LSB, m/s².
pub const ACC_LSB: f64 = 0.01;
/// Magnetometer LSB, µT.
pub const MAG_LSB: f64 = 1.0 / 16.0;
/// Gyroscope range (±2000 °/s), rad/s.
pub const GYR_RANGE: f64 = 2000.0 * DEG;
/// Accelerometer range (±4 g, the BNO055's fusion-mode default), m/s².
pub const ACC_RANGE: f64 = 4.0 * GRAVITY;
/// Magnetometer range, µT.
pub const MAG_RANGE: f64 = 1300.0;

/// The error model of one kind of IMU. Every field is a standard deviation; zero turns that error off.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImuNoise {
    /// Gyroscope white-noise density, rad/s/√Hz.
    pub gyr_noise_density: f64,
    /// Gyroscope turn-on bias (what remains after the sensor's own calibration), rad/s.
    pub gyr_bias: f64,
    /// Gyroscope bias random walk, rad/s/√s.
    pub gyr_bias_walk: f64,
    /// Gyroscope scale-factor error (1 = 100 %).
    pub gyr_scale: f64,
    /// Accelerometer white-noise density, m/s²/√Hz.
    pub acc_noise_density: f64,
    /// Accelerometer bias, m/s².
    pub acc_bias: f64,
    /// Accelerometer scale-factor error.
    pub acc_scale: f64,
    /// Magnetometer white noise, µT (per sample).
    pub mag_noise: f64,
    /// Magnetometer hard-iron offset, µT.
    pub mag_hard_iron: f64,
    /// Magnetometer soft-iron scale error.
    pub mag_soft_iron: f64,
    /// Whether readings are quantised to the BNO055's LSB and saturated at its ranges.
    pub quantise: bool,
}

impl ImuNoise {
    /// A calibrated BNO055: gyro 0.014 °/s/√Hz, bias 0.25 °/s, walk 0.001 °/s/√s, scale 0.5 %; accelerometer
    /// 150 µg/√Hz, bias 0.05 m/s², scale 0.5 %; magnetometer 0.4 µT noise, 1 µT hard iron, 1 % soft iron;
    /// quantised. (The raw part's turn-on offsets are larger, ±1 °/s and ±80 mg; the BNO055 calibrates them out.)
    pub fn bno055() -> Self {
        Self {
            gyr_noise_density: 0.014 * DEG,
            gyr_bias: 0.25 * DEG,
            gyr_bias_walk: 0.001 * DEG,
            gyr_scale: 0.005,
            acc_noise_density: 150e-6 * GRAVITY,
            acc_bias: 0.05,
            acc_scale: 0.005,
            mag_noise: 0.4,
            mag_hard_iron: 1.0,
            mag_soft_iron: 0.01,
            quantise: true,
        }
    }

    /// A perfect sensor: no noise, no bias, no scale error, no quantisation.
    pub fn none() -> Self {
        Self {
            gyr_noise_density: 0.0,
            gyr_bias: 0.0,
            gyr_bias_walk: 0.0,
            gyr_scale: 0.0,
            acc_noise_density: 0.0,
            acc_bias: 0.0,
            acc_scale: 0.0,
            mag_noise: 0.0,
            mag_hard_iron: 0.0,
            mag_soft_iron: 0.0,
            quantise: false,
        }
    }
}

impl Default for ImuNoise {
    fn default() -> Self {
        Self::bno055()
    }
}

/// A magnetic dipole fixed in the operator frame (a magnet, a speaker, a steel desk's magnetisation).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Magnet {
    /// Position in the operator frame, m.
    pub position: [f64; 3],
    /// Dipole moment in the operator frame, A·m².
    pub moment: [f64; 3],
}

impl Default for Magnet {
    /// A 0.5 A·m² dipole pointing up, 15 cm below the hand's home position: about 30 µT at home, more than half the
    /// Earth's field, and it changes as the hand moves.
    fn default() -> Self {
        let home = crate::scenario::HOME;
        Self { position: [home[0], home[1], home[2] - 0.15], moment: [0.0, 0.0, 0.5] }
    }
}

impl Magnet {
    /// The dipole's field at `p` (operator frame, m), µT: `B = μ0/4π · (3 (m·r̂) r̂ − m) / |r|³`.
    pub fn field_ut(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let r = p - Vector3::from(self.position);
        // Inside 1 cm the dipole model means nothing; clamp the distance so the field stays finite.
        let dist = r.norm().max(0.01);
        let r_hat = r / r.norm().max(1e-12);
        let m = Vector3::from(self.moment);
        (3.0 * m.dot(&r_hat) * r_hat - m) * (1e-7 / dist.powi(3)) * 1e6
    }
}

/// The seeded errors of one physical IMU, and its drifting state.
#[derive(Debug, Clone, PartialEq)]
pub struct ImuPart {
    gyr_bias: Vector3<f64>,
    gyr_scale: Vector3<f64>,
    acc_bias: Vector3<f64>,
    acc_scale: Vector3<f64>,
    mag_hard_iron: Vector3<f64>,
    mag_soft_iron: Vector3<f64>,
}

fn gauss3(rng: &mut ChaCha8Rng, sigma: f64) -> Vector3<f64> {
    Vector3::new(gauss(rng) * sigma, gauss(rng) * sigma, gauss(rng) * sigma)
}

fn quantise(v: f64, lsb: f64, range: f64) -> f64 {
    ((v / lsb).round() * lsb).clamp(-range, range)
}

impl ImuPart {
    /// Draws one part's errors.
    pub fn new(noise: &ImuNoise, rng: &mut ChaCha8Rng) -> Self {
        Self {
            gyr_bias: gauss3(rng, noise.gyr_bias),
            gyr_scale: Vector3::repeat(1.0) + gauss3(rng, noise.gyr_scale),
            acc_bias: gauss3(rng, noise.acc_bias),
            acc_scale: Vector3::repeat(1.0) + gauss3(rng, noise.acc_scale),
            mag_hard_iron: gauss3(rng, noise.mag_hard_iron),
            mag_soft_iron: Vector3::repeat(1.0) + gauss3(rng, noise.mag_soft_iron),
        }
    }

    /// The gyroscope's current bias in the sensor frame, rad/s.
    pub fn gyr_bias(&self) -> [f64; 3] {
        self.gyr_bias.into()
    }

    /// One reading of a sensor whose frame moves as `sensor` (orientation and origin), `dt_s` after the previous
    /// reading. `magnet` adds a disturbance. Draws the white noise and the bias walk from `rng`.
    pub fn measure(
        &mut self,
        sensor: &Body,
        noise: &ImuNoise,
        rate_hz: f64,
        dt_s: f64,
        magnet: Option<&Magnet>,
        rng: &mut ChaCha8Rng,
    ) -> ImuSample {
        let r_t = sensor.rot.inverse();
        let omega = r_t * sensor.omega;
        let specific_force = r_t * (sensor.acc + Vector3::new(0.0, 0.0, GRAVITY));
        let mut field = Vector3::from(EARTH_FIELD_UT);
        if let Some(m) = magnet {
            field += m.field_ut(&sensor.pos);
        }
        let field = r_t * field;
        let sqrt_rate = rate_hz.sqrt();
        self.gyr_bias += gauss3(rng, noise.gyr_bias_walk * dt_s.max(0.0).sqrt());
        let gyr =
            omega.component_mul(&self.gyr_scale) + self.gyr_bias + gauss3(rng, noise.gyr_noise_density * sqrt_rate);
        let acc = specific_force.component_mul(&self.acc_scale)
            + self.acc_bias
            + gauss3(rng, noise.acc_noise_density * sqrt_rate);
        let mag = field.component_mul(&self.mag_soft_iron) + self.mag_hard_iron + gauss3(rng, noise.mag_noise);
        let (gyr, acc, mag): ([f64; 3], [f64; 3], [f64; 3]) = (gyr.into(), acc.into(), mag.into());
        if noise.quantise {
            ImuSample {
                gyr: gyr.map(|v| quantise(v, GYR_LSB, GYR_RANGE)),
                acc: acc.map(|v| quantise(v, ACC_LSB, ACC_RANGE)),
                mag: mag.map(|v| quantise(v, MAG_LSB, MAG_RANGE)),
            }
        } else {
            ImuSample { gyr, acc, mag }
        }
    }
}

/// Draws `true` with probability `p`.
pub(crate) fn bernoulli(rng: &mut ChaCha8Rng, p: f64) -> bool {
    p > 0.0 && rng.random::<f64>() < p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn earth_field_has_the_documented_strength_and_dip() {
        let b = Vector3::from(EARTH_FIELD_UT);
        assert!((b.norm() - 49.0).abs() < 1e-9);
        let dip = (-b.z).atan2(b.x);
        assert!((dip - 66.0 * DEG).abs() < 1e-9);
    }

    #[test]
    fn dipole_on_its_axis() {
        let m = Magnet { position: [0.0; 3], moment: [0.0, 0.0, 0.5] };
        let b = m.field_ut(&Vector3::new(0.0, 0.0, 0.15));
        // B = μ0/4π · 2m / r³ on the axis.
        assert!((b.z - 1e-7 * 2.0 * 0.5 / 0.15f64.powi(3) * 1e6).abs() < 1e-9);
        assert!(b.x.abs() < 1e-12 && b.y.abs() < 1e-12);
    }
}
