//! A flex sensor (Spectra Symbol-like, 25 kΩ flat) in a voltage divider read by a 10-bit ADC.
//!
//! One sensor per finger runs along its back from the knuckle (thumb: from the CMC joint) to the distal phalanx,
//! so it measures the finger's total bend `β = Σ flexion` (rad). The model:
//! - hysteresis: a play (backlash) operator of seeded width `w` on β, `β_h ∈ [β − w/2, β + w/2]`;
//! - resistance: `R = R_flat · (1 + k1·u + k2·u²)` with `u = β_h / 90°`, `R_flat` 25 kΩ with a seeded ±10 %
//!   (clipped at ±30 %) part-to-part spread, `k1` 0.9 ± 5 %, `k2` 0.15; so 90° doubles R and a full fist
//!   (β ≈ 240°) reaches ≈ 110 kΩ, inside the part's 45–125 kΩ "bent" range;
//! - divider: the sensor on the low side of a fixed 47 kΩ resistor, `V/Vcc = R / (R + R_fix)`, which reads
//!   ≈ 355 flat and ≈ 720 in a fist (about 0.65° per count);
//! - creep (off by default): after a change of bend the resistance overshoots by `creep · (R(β_h) − R(β_s))` and
//!   relaxes with the time constant `creep_tau_s`, `β_s` being `β_h` low-pass filtered with that time constant
//!   (viscoelastic stress relaxation: the resistance decays for seconds after the finger bends);
//! - ADC: `round(1023 · V/Vcc + n)`, `n` white noise (0.7 LSB), clamped to 0..=1023.

use std::f64::consts::PI;

use rand_chacha::ChaCha8Rng;
use teleglove_core::frame::ADC_MAX;

use crate::gauss;

const DEG: f64 = PI / 180.0;

/// The error model of the bend glove's sensors.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BendNoise {
    /// Nominal flat resistance, Ω.
    pub r_flat_ohm: f64,
    /// Part-to-part spread of the flat resistance (standard deviation, 1 = 100 %; clipped at 3σ).
    pub r_flat_spread: f64,
    /// Linear resistance coefficient per 90° of bend.
    pub k1: f64,
    /// Part-to-part spread of `k1` (standard deviation, relative).
    pub k1_spread: f64,
    /// Quadratic resistance coefficient per (90°)².
    pub k2: f64,
    /// The divider's fixed resistor, Ω.
    pub r_fixed_ohm: f64,
    /// Width of the hysteresis (play) band, rad.
    pub hysteresis: f64,
    /// ADC white noise, LSB (standard deviation).
    pub adc_noise_lsb: f64,
    /// Creep overshoot as a fraction of the resistance change (0 turns creep off; a few % is typical).
    pub creep: f64,
    /// Creep relaxation time constant, s.
    pub creep_tau_s: f64,
}

impl BendNoise {
    /// The default sensor: see the module documentation.
    pub fn flex_2_2in() -> Self {
        Self {
            r_flat_ohm: 25_000.0,
            r_flat_spread: 0.10,
            k1: 0.9,
            k1_spread: 0.05,
            k2: 0.15,
            r_fixed_ohm: 47_000.0,
            hysteresis: 3.0 * DEG,
            adc_noise_lsb: 0.7,
            creep: 0.0,
            creep_tau_s: 10.0,
        }
    }

    /// Ideal sensors: no spread, no hysteresis, no creep, no noise (readings are still rounded to integers).
    pub fn none() -> Self {
        Self {
            r_flat_spread: 0.0,
            k1_spread: 0.0,
            hysteresis: 0.0,
            adc_noise_lsb: 0.0,
            creep: 0.0,
            ..Self::flex_2_2in()
        }
    }
}

impl Default for BendNoise {
    fn default() -> Self {
        Self::flex_2_2in()
    }
}

/// One physical flex sensor with its seeded parameters and its hysteresis state.
#[derive(Debug, Clone, PartialEq)]
pub struct FlexSensor {
    r_flat_ohm: f64,
    k1: f64,
    k2: f64,
    r_fixed_ohm: f64,
    play: f64,
    creep: f64,
    creep_tau_s: f64,
    /// The play operator's output, rad (`None` before the first reading).
    state: Option<f64>,
    /// The play operator's output low-pass filtered with the creep time constant, rad.
    slow: f64,
}

impl FlexSensor {
    /// Draws one part.
    pub fn new(noise: &BendNoise, rng: &mut ChaCha8Rng) -> Self {
        let spread = (gauss(rng) * noise.r_flat_spread).clamp(-3.0 * noise.r_flat_spread, 3.0 * noise.r_flat_spread);
        let k1 = noise.k1 * (1.0 + gauss(rng) * noise.k1_spread);
        let play = noise.hysteresis * (1.0 + 0.2 * gauss(rng)).max(0.0);
        Self {
            r_flat_ohm: noise.r_flat_ohm * (1.0 + spread),
            k1,
            k2: noise.k2,
            r_fixed_ohm: noise.r_fixed_ohm,
            play,
            creep: noise.creep,
            creep_tau_s: noise.creep_tau_s,
            state: None,
            slow: 0.0,
        }
    }

    /// The sensor's resistance at a bend `bend` (rad) without hysteresis, Ω.
    pub fn resistance(&self, bend: f64) -> f64 {
        let u = bend / (90.0 * DEG);
        // A hyperextended sensor is straightened, not negative: keep R above half its flat value.
        (self.r_flat_ohm * (1.0 + self.k1 * u + self.k2 * u * u)).max(0.5 * self.r_flat_ohm)
    }

    /// The noiseless divider ratio V/Vcc at a bend (rad), without hysteresis.
    pub fn ratio(&self, bend: f64) -> f64 {
        let r = self.resistance(bend);
        r / (r + self.r_fixed_ohm)
    }

    /// One ADC reading for the finger's true total bend `bend` (rad), `dt_s` after the previous reading; draws the
    /// ADC noise from `rng`.
    pub fn read(&mut self, bend: f64, adc_noise_lsb: f64, dt_s: f64, rng: &mut ChaCha8Rng) -> i32 {
        let half = 0.5 * self.play;
        let held = match self.state {
            None => {
                self.slow = bend;
                bend
            }
            Some(prev) => prev.clamp(bend - half, bend + half),
        };
        self.state = Some(held);
        let mut r = self.resistance(held);
        if self.creep > 0.0 && self.creep_tau_s > 0.0 {
            self.slow += (held - self.slow) * (1.0 - (-dt_s.max(0.0) / self.creep_tau_s).exp());
            r += self.creep * (r - self.resistance(self.slow));
        }
        let ratio = r / (r + self.r_fixed_ohm);
        let analog = f64::from(ADC_MAX) * ratio + gauss(rng) * adc_noise_lsb;
        (analog.round() as i32).clamp(0, ADC_MAX)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn nominal_part_reads_the_documented_counts() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut s = FlexSensor::new(&BendNoise::none(), &mut rng);
        assert_eq!(s.read(0.0, 0.0, 0.01, &mut rng), 355);
        let fist = 80.0 * DEG + 100.0 * DEG + 66.7 * DEG;
        let r = s.read(fist, 0.0, 0.01, &mut rng);
        assert!((700..=740).contains(&r), "fist reads {r}");
    }

    #[test]
    fn hysteresis_lags_by_half_the_band() {
        let noise = BendNoise { hysteresis: 10.0 * DEG, ..BendNoise::none() };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut s = FlexSensor::new(&noise, &mut rng);
        let w = s.play;
        s.read(0.0, 0.0, 0.01, &mut rng);
        s.read(60.0 * DEG, 0.0, 0.01, &mut rng);
        assert!((s.state.unwrap() - (60.0 * DEG - w / 2.0)).abs() < 1e-12);
        s.read(57.0 * DEG, 0.0, 0.01, &mut rng);
        // Turning back by less than the band does not move the output; by more, it drags it down.
        let expected = (60.0 * DEG - w / 2.0).min(57.0 * DEG + w / 2.0);
        assert!((s.state.unwrap() - expected).abs() < 1e-12);
        s.read(30.0 * DEG, 0.0, 0.01, &mut rng);
        assert!((s.state.unwrap() - (30.0 * DEG + w / 2.0)).abs() < 1e-12);
    }

    #[test]
    fn creep_overshoots_then_relaxes() {
        let noise = BendNoise { creep: 0.05, creep_tau_s: 2.0, ..BendNoise::none() };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut s = FlexSensor::new(&noise, &mut rng);
        let ideal = FlexSensor::new(&BendNoise::none(), &mut rng);
        let steady = (f64::from(ADC_MAX) * ideal.ratio(90.0 * DEG)).round() as i32;
        s.read(0.0, 0.0, 0.01, &mut rng);
        // Right after bending to 90° the reading overshoots; 20 s (10 τ) later it has settled.
        let first = s.read(90.0 * DEG, 0.0, 0.01, &mut rng);
        let mut last = first;
        for _ in 0..2000 {
            last = s.read(90.0 * DEG, 0.0, 0.01, &mut rng);
        }
        assert!(first > steady + 3, "first {first}, steady {steady}");
        assert_eq!(last, steady);
        // Off by default.
        assert_eq!(BendNoise::default().creep, 0.0);
    }

    #[test]
    fn reading_increases_with_bend() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let s = FlexSensor::new(&BendNoise::default(), &mut rng);
        let mut prev = 0.0;
        for deg in (0..=270).step_by(5) {
            let r = s.ratio(f64::from(deg) * DEG);
            assert!(r > prev);
            prev = r;
        }
    }
}
