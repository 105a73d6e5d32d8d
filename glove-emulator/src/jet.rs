//! Second-order jets: a value with its first and second time derivatives, so that every trajectory of the
//! ground-truth operator is differentiated exactly (no finite differences) and the IMU signals derived from it are
//! consistent with the orientation and position it reports.

use std::ops::{Add, Mul, Neg, Sub};

/// A scalar function of time evaluated at one instant: value, first and second derivative (units of the value,
/// per s and per s²).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Jet {
    /// The value.
    pub v: f64,
    /// The first time derivative, per s.
    pub d: f64,
    /// The second time derivative, per s².
    pub dd: f64,
}

impl Jet {
    /// A jet with the given value, first and second derivative.
    pub const fn new(v: f64, d: f64, dd: f64) -> Self {
        Self { v, d, dd }
    }

    /// A constant.
    pub const fn constant(v: f64) -> Self {
        Self { v, d: 0.0, dd: 0.0 }
    }

    /// The sine of the jet (chain rule).
    pub fn sin(self) -> Self {
        let (s, c) = self.v.sin_cos();
        Self { v: s, d: c * self.d, dd: c * self.dd - s * self.d * self.d }
    }

    /// The cosine of the jet (chain rule).
    pub fn cos(self) -> Self {
        let (s, c) = self.v.sin_cos();
        Self { v: c, d: -s * self.d, dd: -s * self.dd - c * self.d * self.d }
    }

    /// The jet scaled by a constant.
    pub fn scale(self, k: f64) -> Self {
        Self { v: k * self.v, d: k * self.d, dd: k * self.dd }
    }
}

impl Add for Jet {
    type Output = Jet;
    fn add(self, o: Jet) -> Jet {
        Jet { v: self.v + o.v, d: self.d + o.d, dd: self.dd + o.dd }
    }
}

impl Sub for Jet {
    type Output = Jet;
    fn sub(self, o: Jet) -> Jet {
        Jet { v: self.v - o.v, d: self.d - o.d, dd: self.dd - o.dd }
    }
}

impl Neg for Jet {
    type Output = Jet;
    fn neg(self) -> Jet {
        self.scale(-1.0)
    }
}

/// The product rule.
impl Mul for Jet {
    type Output = Jet;
    fn mul(self, o: Jet) -> Jet {
        Jet { v: self.v * o.v, d: self.d * o.v + self.v * o.d, dd: self.dd * o.v + 2.0 * self.d * o.d + self.v * o.dd }
    }
}

impl Add<f64> for Jet {
    type Output = Jet;
    fn add(self, k: f64) -> Jet {
        Jet { v: self.v + k, ..self }
    }
}

impl Mul<f64> for Jet {
    type Output = Jet;
    fn mul(self, k: f64) -> Jet {
        self.scale(k)
    }
}

/// The time itself, as a jet (derivative 1).
pub fn time(t: f64) -> Jet {
    Jet::new(t, 1.0, 0.0)
}

/// The minimum-jerk blend `s(u) = 10u³ − 15u⁴ + 6u⁵` from 0 at `t0` to 1 at `t1`, held at 0 before and 1 after.
/// Its first and second derivatives vanish at both ends, so a trajectory made of such blends is C2.
pub fn min_jerk(t: f64, t0: f64, t1: f64) -> Jet {
    let span = t1 - t0;
    if span <= 0.0 || t <= t0 {
        return Jet::constant(if t <= t0 { 0.0 } else { 1.0 });
    }
    if t >= t1 {
        return Jet::constant(1.0);
    }
    let u = (t - t0) / span;
    let u2 = u * u;
    let u3 = u2 * u;
    let v = u3 * (10.0 - 15.0 * u + 6.0 * u2);
    let d = 30.0 * u2 * (1.0 - u) * (1.0 - u) / span;
    let dd = 60.0 * u * (1.0 - 3.0 * u + 2.0 * u2) / (span * span);
    Jet::new(v, d, dd)
}

/// A piecewise minimum-jerk path through `(time s, value)` knots (times increasing), holding the first value before
/// the first knot and the last value after the last one. The velocity and acceleration are zero at every knot.
pub fn keyframes(t: f64, knots: &[(f64, f64)]) -> Jet {
    let Some(&(t_first, v_first)) = knots.first() else {
        return Jet::constant(0.0);
    };
    if t <= t_first {
        return Jet::constant(v_first);
    }
    for pair in knots.windows(2) {
        let (t0, v0) = pair[0];
        let (t1, v1) = pair[1];
        if t < t1 {
            return min_jerk(t, t0, t1) * (v1 - v0) + v0;
        }
    }
    Jet::constant(knots[knots.len() - 1].1)
}

/// A periodic minimum-jerk path: `knots` cover one period `[0, period]` (the first and last values should agree
/// for continuity) and repeat.
pub fn periodic_keyframes(t: f64, period: f64, knots: &[(f64, f64)]) -> Jet {
    let phase = t.rem_euclid(period);
    keyframes(phase, knots)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Checks a jet-valued function against central finite differences.
    #[track_caller]
    fn check_derivatives(f: impl Fn(f64) -> Jet, t: f64) {
        let h = 1e-4;
        let j = f(t);
        let d_fd = (f(t + h).v - f(t - h).v) / (2.0 * h);
        let dd_fd = (f(t + h).d - f(t - h).d) / (2.0 * h);
        assert!((j.d - d_fd).abs() < 1e-6 * (1.0 + j.d.abs()), "d {} vs {d_fd} at t {t}", j.d);
        assert!((j.dd - dd_fd).abs() < 1e-5 * (1.0 + j.dd.abs()), "dd {} vs {dd_fd} at t {t}", j.dd);
    }

    #[test]
    fn derivatives_match_finite_differences() {
        for &t in &[0.13, 0.5, 0.77, 1.3, 2.9] {
            check_derivatives(|t| (time(t) * 2.0).sin() * time(t).cos() + time(t) * time(t), t);
            check_derivatives(|t| min_jerk(t, 0.1, 1.6), t);
            check_derivatives(|t| keyframes(t, &[(0.0, 1.0), (1.0, -2.0), (2.5, 0.5)]), t);
            check_derivatives(|t| periodic_keyframes(t, 1.2, &[(0.0, 0.0), (0.6, 1.0), (1.2, 0.0)]), t);
        }
    }

    #[test]
    fn min_jerk_is_c2_at_its_ends() {
        for t in [0.1, 1.6] {
            let before = min_jerk(t - 1e-9, 0.1, 1.6);
            let after = min_jerk(t + 1e-9, 0.1, 1.6);
            assert!((before.v - after.v).abs() < 1e-8);
            assert!(before.d.abs() < 1e-6 && after.d.abs() < 1e-6);
            assert!(before.dd.abs() < 1e-6 && after.dd.abs() < 1e-6);
        }
    }
}
