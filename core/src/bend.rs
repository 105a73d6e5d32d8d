//! Bend sensors: the fingertip polar angle φ as a polynomial of the sensor's 10-bit reading (the paper's φ_i(a)).
//!
//! A [`BendPolynomial`] of degree 1 to 5 is fitted by least squares to calibration pairs (reading `a` in 0..=1023,
//! φ in rad), for example a flat hand and a fist measured with a goniometer, or more poses for a higher degree.
//!
//! The fit is well conditioned: readings are mapped affinely onto `u ∈ [−1, 1]` over the calibration data's own range
//! (`u = (a − centre) / half_span`) before the powers are taken, and the least-squares system is solved by singular
//! value decomposition. A typical flex sensor spans only about 85 counts between 0° and 90°, so scaling by the
//! data's range, not by 1023, is what keeps a degree-5 fit usable.
//!
//! Bad input is an error, never a silent clamp: a reading outside 0..=1023 (in the fit or in [`BendPolynomial::eval`]),
//! a non-finite value, a degree outside 1..=5, or fewer distinct readings than coefficients. A reading inside 0..=1023
//! but outside the calibrated range is evaluated (extrapolated); [`BendPolynomial::calibrated_range`] tells where the
//! fit is supported by data.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::frame::ADC_MAX;

/// Largest polynomial degree.
pub const MAX_DEGREE: usize = 5;

/// φ(a) as a polynomial of a bend sensor's reading `a`, fitted by least squares.
///
/// `φ(a) = Σ_k c_k · u^k` (rad) with `u = (a − centre) / half_span`. Serialised with its coefficients and checked on
/// load.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "BendPolynomialParts", into = "BendPolynomialParts")]
pub struct BendPolynomial {
    degree: usize,
    coeffs: [f64; MAX_DEGREE + 1],
    centre: f64,
    half_span: f64,
    range: (f64, f64),
    rms_residual: f64,
    max_residual: f64,
}

/// The stored form of a [`BendPolynomial`] (for files and saved state).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BendPolynomialParts {
    /// Coefficients `c_0 ..= c_degree`, rad; the degree is their count minus one.
    pub coeffs: Vec<f64>,
    /// The reading mapped to `u = 0`, ADC counts.
    pub centre: f64,
    /// The reading distance mapped to `u = 1`, ADC counts, positive.
    pub half_span: f64,
    /// The smallest and largest calibration reading, ADC counts.
    pub calibrated_range: (f64, f64),
    /// Root-mean-square residual of the fit, rad.
    pub rms_residual: f64,
    /// Largest absolute residual of the fit, rad.
    pub max_residual: f64,
}

/// Why a bend polynomial could not be fitted or evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BendError {
    #[error("polynomial degree must be 1 to {MAX_DEGREE}, got {0}")]
    BadDegree(usize),
    #[error("a degree-{degree} fit needs at least {needed} distinct readings, got {distinct}")]
    TooFewPoints { degree: usize, needed: usize, distinct: usize },
    #[error("calibration pair {index} is not finite: reading {reading}, φ {phi} rad")]
    NonFinite { index: usize, reading: f64, phi: f64 },
    #[error("bend reading {reading} is outside 0..=1023")]
    ReadingOutOfRange { reading: f64 },
    #[error("the calibration readings are too close together for a degree-{degree} fit (condition {condition:e})")]
    IllConditioned { degree: usize, condition: f64 },
    #[error("stored bend polynomial is not valid: {0}")]
    BadParts(&'static str),
}

/// Readings closer than this (ADC counts) are one reading for counting the distinct readings.
pub const MIN_READING_GAP: f64 = 1e-6;

/// Singular values below this fraction of the largest make the fit ill-conditioned.
const MIN_SINGULAR_RATIO: f64 = 1e-10;

impl BendPolynomial {
    /// Fits φ(a) of the given degree (1..=5) by least squares to `(reading, φ)` pairs (ADC counts, rad).
    ///
    /// Needs at least `degree + 1` distinct readings; every reading must be finite and in `0..=1023`, every φ finite.
    pub fn fit(pairs: &[(f64, f64)], degree: usize) -> Result<Self, BendError> {
        if !(1..=MAX_DEGREE).contains(&degree) {
            return Err(BendError::BadDegree(degree));
        }
        for (index, &(reading, phi)) in pairs.iter().enumerate() {
            if !reading.is_finite() || !phi.is_finite() {
                return Err(BendError::NonFinite { index, reading, phi });
            }
            check_reading(reading)?;
        }
        let mut readings: Vec<f64> = pairs.iter().map(|p| p.0).collect();
        readings.sort_by(f64::total_cmp);
        // Readings closer than this count as one: they carry no information on the curve's shape.
        readings.dedup_by(|a, b| (*a - *b).abs() < MIN_READING_GAP);
        let needed = degree + 1;
        if readings.len() < needed {
            return Err(BendError::TooFewPoints { degree, needed, distinct: readings.len() });
        }
        let (lo, hi) = (readings[0], readings[readings.len() - 1]);
        let centre = 0.5 * (lo + hi);
        let half_span = 0.5 * (hi - lo);
        let n = pairs.len();
        let mut a = DMatrix::<f64>::zeros(n, needed);
        let mut b = DVector::<f64>::zeros(n);
        for (row, &(reading, phi)) in pairs.iter().enumerate() {
            let u = (reading - centre) / half_span;
            let mut p = 1.0;
            for col in 0..needed {
                a[(row, col)] = p;
                p *= u;
            }
            b[row] = phi;
        }
        let svd = a.clone().svd(true, true);
        let s_max = svd.singular_values.max();
        let s_min = svd.singular_values.min();
        // A NaN singular value (it cannot arise from finite data) would also count as ill-conditioned.
        if s_min.is_nan() || s_min <= MIN_SINGULAR_RATIO * s_max {
            return Err(BendError::IllConditioned { degree, condition: s_max / s_min });
        }
        let x = svd.solve(&b, 0.0).map_err(|_| BendError::IllConditioned { degree, condition: s_max / s_min })?;
        let mut coeffs = [0.0; MAX_DEGREE + 1];
        for (k, c) in coeffs.iter_mut().take(needed).enumerate() {
            *c = x[k];
        }
        let residuals = &a * &x - &b;
        let rms_residual = (residuals.norm_squared() / n as f64).sqrt();
        let max_residual = residuals.amax();
        Ok(Self { degree, coeffs, centre, half_span, range: (lo, hi), rms_residual, max_residual })
    }

    /// φ for a reading (ADC counts, `0..=1023`), rad. A reading outside `0..=1023` is an error.
    #[inline]
    pub fn eval(&self, reading: i32) -> Result<f64, BendError> {
        if !(0..=ADC_MAX).contains(&reading) {
            return Err(BendError::ReadingOutOfRange { reading: reading as f64 });
        }
        Ok(self.eval_unchecked(reading as f64))
    }

    /// φ for a fractional reading (for example an average of readings), ADC counts in `[0, 1023]`, rad.
    #[inline]
    pub fn eval_f64(&self, reading: f64) -> Result<f64, BendError> {
        if !reading.is_finite() {
            return Err(BendError::ReadingOutOfRange { reading });
        }
        check_reading(reading)?;
        Ok(self.eval_unchecked(reading))
    }

    #[inline]
    fn eval_unchecked(&self, reading: f64) -> f64 {
        let u = (reading - self.centre) / self.half_span;
        // Horner's scheme.
        self.coeffs[..=self.degree].iter().rev().fold(0.0, |acc, &c| acc * u + c)
    }

    /// The polynomial's degree, 1..=5.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// The coefficients `c_0 ..= c_degree` in the scaled reading `u`, rad.
    pub fn coefficients(&self) -> &[f64] {
        &self.coeffs[..=self.degree]
    }

    /// The smallest and largest calibration reading, ADC counts: where the fit is supported by data.
    pub fn calibrated_range(&self) -> (f64, f64) {
        self.range
    }

    /// Root-mean-square residual of the fit over the calibration pairs, rad.
    pub fn rms_residual(&self) -> f64 {
        self.rms_residual
    }

    /// Largest absolute residual of the fit over the calibration pairs, rad.
    pub fn max_residual(&self) -> f64 {
        self.max_residual
    }
}

fn check_reading(reading: f64) -> Result<(), BendError> {
    if (0.0..=ADC_MAX as f64).contains(&reading) { Ok(()) } else { Err(BendError::ReadingOutOfRange { reading }) }
}

impl TryFrom<BendPolynomialParts> for BendPolynomial {
    type Error = BendError;

    fn try_from(p: BendPolynomialParts) -> Result<Self, BendError> {
        let count = p.coeffs.len();
        if !(2..=MAX_DEGREE + 1).contains(&count) {
            return Err(BendError::BadDegree(count.saturating_sub(1)));
        }
        let scalars =
            [p.centre, p.half_span, p.calibrated_range.0, p.calibrated_range.1, p.rms_residual, p.max_residual];
        if p.coeffs.iter().chain(&scalars).any(|v| !v.is_finite()) {
            return Err(BendError::BadParts("every value must be finite"));
        }
        if p.half_span <= 0.0 {
            return Err(BendError::BadParts("half_span must be positive"));
        }
        check_reading(p.calibrated_range.0)?;
        check_reading(p.calibrated_range.1)?;
        if p.calibrated_range.0 > p.calibrated_range.1 {
            return Err(BendError::BadParts("calibrated_range must be ordered"));
        }
        let mut coeffs = [0.0; MAX_DEGREE + 1];
        coeffs[..count].copy_from_slice(&p.coeffs);
        Ok(Self {
            degree: count - 1,
            coeffs,
            centre: p.centre,
            half_span: p.half_span,
            range: p.calibrated_range,
            rms_residual: p.rms_residual,
            max_residual: p.max_residual,
        })
    }
}

impl From<BendPolynomial> for BendPolynomialParts {
    fn from(p: BendPolynomial) -> Self {
        Self {
            coeffs: p.coefficients().to_vec(),
            centre: p.centre,
            half_span: p.half_span,
            calibrated_range: p.range,
            rms_residual: p.rms_residual,
            max_residual: p.max_residual,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const DEG: f64 = std::f64::consts::PI / 180.0;

    #[test]
    fn two_point_linear_calibration() {
        // The Arduino example of glove.md §3.3: 768 counts flat (0°), 853 counts at 90°.
        let p = BendPolynomial::fit(&[(768.0, 0.0), (853.0, 90.0 * DEG)], 1).unwrap();
        let cases = [
            (768, 0.0),
            (853, 90.0),
            (810, 90.0 * 42.0 / 85.0),
            (1023, 90.0 * 255.0 / 85.0),
            (0, -90.0 * 768.0 / 85.0),
        ];
        for (reading, want_deg) in cases {
            let got = p.eval(reading).unwrap() / DEG;
            assert!((got - want_deg).abs() < 1e-10, "{reading}: {got}°, want {want_deg}°");
        }
        assert!((p.eval_f64(810.5).unwrap() - 45.0 * DEG).abs() < 1e-12);
        assert_eq!(p.calibrated_range(), (768.0, 853.0));
        assert!(p.rms_residual() < 1e-12);
    }

    #[test]
    fn least_squares_of_noisy_line() {
        // Residuals ±0.01 rad alternate around φ = 0.02·(a − 800): the fit is the line, rms 0.01 rad.
        let pairs: Vec<(f64, f64)> = (0..10)
            .map(|k| (780.0 + 5.0 * k as f64, 0.02 * 5.0 * k as f64 - 0.4 + if k % 2 == 0 { 0.01 } else { -0.01 }))
            .collect();
        let p = BendPolynomial::fit(&pairs, 1).unwrap();
        // Alternating ±0.01 residuals tilt the line slightly; compare with the closed-form least-squares line.
        let n = pairs.len() as f64;
        let (sx, sy) = pairs.iter().fold((0.0, 0.0), |(sx, sy), &(x, y)| (sx + x, sy + y));
        let (mx, my) = (sx / n, sy / n);
        let sxy: f64 = pairs.iter().map(|&(x, y)| (x - mx) * (y - my)).sum();
        let sxx: f64 = pairs.iter().map(|&(x, _)| (x - mx).powi(2)).sum();
        let slope = sxy / sxx;
        for reading in [780, 800, 825] {
            let want = my + slope * (reading as f64 - mx);
            assert!((p.eval(reading).unwrap() - want).abs() < 1e-12);
        }
        assert!((p.rms_residual() - 0.01).abs() < 2e-3, "{}", p.rms_residual());
    }

    #[test]
    fn every_degree_recovers_its_polynomial_on_a_narrow_span() {
        // 85 counts between flat and 90°, as a real flex sensor spans.
        for degree in 1..=MAX_DEGREE {
            let truth = |a: f64| {
                let x = (a - 768.0) / 85.0;
                (0..=degree).map(|k| (0.7 - 0.2 * k as f64) * x.powi(k as i32)).sum::<f64>()
            };
            let pairs: Vec<(f64, f64)> = (0..=17).map(|k| 768.0 + 5.0 * k as f64).map(|a| (a, truth(a))).collect();
            let p = BendPolynomial::fit(&pairs, degree).unwrap();
            assert_eq!(p.degree(), degree);
            for a in 768..=853 {
                assert!((p.eval(a).unwrap() - truth(a as f64)).abs() < 1e-10, "degree {degree}, reading {a}");
            }
        }
    }

    #[test]
    fn bad_inputs_give_errors() {
        let good = [(700.0, 0.0), (800.0, 0.5), (900.0, 1.2)];
        assert_eq!(BendPolynomial::fit(&good, 0), Err(BendError::BadDegree(0)));
        assert_eq!(BendPolynomial::fit(&good, 6), Err(BendError::BadDegree(6)));
        assert_eq!(BendPolynomial::fit(&good, 3), Err(BendError::TooFewPoints { degree: 3, needed: 4, distinct: 3 }));
        // Repeated readings do not count twice.
        assert_eq!(
            BendPolynomial::fit(&[(700.0, 0.0), (700.0, 0.1), (700.0, 0.2)], 1),
            Err(BendError::TooFewPoints { degree: 1, needed: 2, distinct: 1 })
        );
        assert_eq!(BendPolynomial::fit(&[], 1), Err(BendError::TooFewPoints { degree: 1, needed: 2, distinct: 0 }));
        assert!(matches!(
            BendPolynomial::fit(&[(700.0, f64::NAN), (800.0, 0.5)], 1),
            Err(BendError::NonFinite { index: 0, .. })
        ));
        assert!(matches!(
            BendPolynomial::fit(&[(700.0, 0.0), (f64::INFINITY, 0.5)], 1),
            Err(BendError::NonFinite { index: 1, .. })
        ));
        assert_eq!(
            BendPolynomial::fit(&[(700.0, 0.0), (1024.0, 0.5)], 1),
            Err(BendError::ReadingOutOfRange { reading: 1024.0 })
        );
        assert_eq!(
            BendPolynomial::fit(&[(-1.0, 0.0), (800.0, 0.5)], 1),
            Err(BendError::ReadingOutOfRange { reading: -1.0 })
        );
        // Readings a hair apart count as one.
        let close: Vec<(f64, f64)> = (0..6).map(|k| (500.0 + 1e-9 * k as f64, k as f64)).collect();
        assert_eq!(BendPolynomial::fit(&close, 5), Err(BendError::TooFewPoints { degree: 5, needed: 6, distinct: 1 }));
        // Five readings bunched within 1e-5 counts and one far away cannot pin down a degree-5 curve.
        let mut bunched: Vec<(f64, f64)> = (0..5).map(|k| (500.0 + 2e-6 * k as f64, k as f64)).collect();
        bunched.push((900.0, 1.0));
        assert!(matches!(BendPolynomial::fit(&bunched, 5), Err(BendError::IllConditioned { degree: 5, .. })));
        assert!(BendPolynomial::fit(&bunched, 1).is_ok());

        let p = BendPolynomial::fit(&good, 2).unwrap();
        assert_eq!(p.eval(-1), Err(BendError::ReadingOutOfRange { reading: -1.0 }));
        assert_eq!(p.eval(1024), Err(BendError::ReadingOutOfRange { reading: 1024.0 }));
        assert!(p.eval(0).is_ok() && p.eval(1023).is_ok());
        assert!(matches!(p.eval_f64(f64::NAN), Err(BendError::ReadingOutOfRange { .. })));
        assert!(matches!(p.eval_f64(1023.5), Err(BendError::ReadingOutOfRange { .. })));
    }

    #[test]
    fn serde_round_trip_and_checked_load() {
        let p = BendPolynomial::fit(&[(700.0, 0.0), (800.0, 0.5), (900.0, 1.2), (950.0, 1.4)], 3).unwrap();
        let json = serde_json::to_string(&p).unwrap();
        let back: BendPolynomial = serde_json::from_str(&json).unwrap();
        // JSON float parsing may differ in the last bit.
        assert_eq!(back.degree(), 3);
        for a in [0, 700, 811, 950, 1023] {
            assert!((back.eval(a).unwrap() - p.eval(a).unwrap()).abs() < 1e-12);
        }
        let bad = json.replace("\"half_span\":125.0", "\"half_span\":0.0");
        assert_ne!(bad, json);
        assert!(serde_json::from_str::<BendPolynomial>(&bad).is_err());
        let too_many = r#"{"coeffs":[0,0,0,0,0,0,0],"centre":1,"half_span":1,"calibrated_range":[0,2],"rms_residual":0,"max_residual":0}"#;
        assert!(serde_json::from_str::<BendPolynomial>(too_many).is_err());
    }

    proptest! {
        /// Noise-free samples of a polynomial are reproduced by a fit of the same degree, anywhere in 0..=1023.
        #[test]
        fn fit_reproduces_polynomials(
            degree in 1usize..=MAX_DEGREE,
            coeffs in proptest::collection::vec(-2.0f64..2.0, MAX_DEGREE + 1),
            start in 0.0f64..900.0,
            span in 40.0f64..123.0,
            extra in 0usize..10,
        ) {
            let truth = |a: f64| {
                let x = (a - start) / span;
                (0..=degree).map(|k| coeffs[k] * x.powi(k as i32)).sum::<f64>()
            };
            let n = degree + 1 + extra;
            let pairs: Vec<(f64, f64)> =
                (0..n).map(|k| start + span * k as f64 / (n - 1) as f64).map(|a| (a, truth(a))).collect();
            let p = BendPolynomial::fit(&pairs, degree).unwrap();
            for &(a, phi) in &pairs {
                prop_assert!((p.eval_f64(a).unwrap() - phi).abs() < 1e-9);
            }
        }
    }
}
