//! The safety invariants of a joint trajectory, checked row by row.
//!
//! The same checker runs in the property tests, in the end-to-end tests and in `teleglove plan`: every row is
//! finite; every position is inside its limits; |velocity|, |acceleration| and |jerk| (the difference of
//! consecutive accelerations over the period) are within the limits; consecutive positions agree with the
//! velocities and consecutive velocities with the accelerations; time increases by exactly one control period.
//!
//! # Tolerances
//! - Position: none (the limits hold exactly).
//! - Velocity, acceleration, jerk: a relative [`Tolerance::rel`] of the limit (default 1e-6) plus
//!   [`Tolerance::abs`] (default 1e-9 in the unit of the limit).
//! - Position against velocity: the trapezoidal rule is exact up to `max_jerk·dt³/12` for a jerk-limited motion;
//!   that bound, plus the relative and absolute tolerances, is allowed.
//! - Velocity against acceleration: exact up to `max_jerk·dt²/4` (a jerk reversal inside the period); allowed
//!   likewise.
//! - Time: each step is the period within 1e-9 s.
//! - Collision (with [`InvariantChecker::with_collision`]): the smallest distance between checked bodies of the
//!   collision model at each row's arm position is at least the safety margin; none allowed below it.

use crate::collision::CollisionModel;
use crate::limits::JointLimits;

/// Numerical tolerances of the checks (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Relative tolerance on the velocity, acceleration and jerk limits.
    pub rel: f64,
    /// Absolute tolerance, in the unit of each quantity.
    pub abs: f64,
}

impl Default for Tolerance {
    fn default() -> Tolerance {
        Tolerance { rel: 1e-6, abs: 1e-9 }
    }
}

/// The first invariant a row broke.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Violation {
    #[error("row {row}: a value of joint {joint} is not finite")]
    NotFinite { row: u64, joint: usize },
    #[error("row {row}: expected {expected} joints, got {got}")]
    WrongLength { row: u64, expected: usize, got: usize },
    #[error("row {row}: time {t} s is not finite")]
    BadTime { row: u64, t: f64 },
    #[error("row {row}: time step {step} s differs from the period {period} s")]
    TimeStep { row: u64, step: f64, period: f64 },
    #[error("row {row}: joint {joint} position {value} rad outside [{min}, {max}]")]
    Position { row: u64, joint: usize, value: f64, min: f64, max: f64 },
    #[error("row {row}: joint {joint} |{quantity}| = {value} exceeds its limit {limit}")]
    Limit { row: u64, joint: usize, quantity: &'static str, value: f64, limit: f64 },
    #[error("row {row}: joint {joint} {quantity} disagrees with its derivative by {error} (allowed {allowed})")]
    Inconsistent { row: u64, joint: usize, quantity: &'static str, error: f64, allowed: f64 },
    #[error("row {row}: {a} and {b} are {distance_m} m apart, under the safety margin {margin_m} m")]
    Collision { row: u64, distance_m: f64, a: String, b: String, margin_m: f64 },
}

/// Checks a stream of trajectory rows against the invariants.
#[derive(Debug, Clone)]
pub struct InvariantChecker {
    limits: Vec<JointLimits>,
    period_s: f64,
    tol: Tolerance,
    n_rows: u64,
    prev_t: f64,
    prev_pos: Vec<f64>,
    prev_vel: Vec<f64>,
    prev_acc: Vec<f64>,
    /// The largest jerk seen relative to its limit, over every joint and row.
    max_jerk_ratio: f64,
    /// The collision model and the margin (m) of the collision check, if any.
    collision: Option<(CollisionModel, f64)>,
    /// The smallest collision distance seen, m.
    min_distance_m: f64,
}

impl InvariantChecker {
    /// A checker for joints with `limits`, rows every `period_s` (s).
    pub fn new(limits: Vec<JointLimits>, period_s: f64, tol: Tolerance) -> InvariantChecker {
        InvariantChecker {
            limits,
            period_s,
            tol,
            n_rows: 0,
            prev_t: 0.0,
            prev_pos: Vec::new(),
            prev_vel: Vec::new(),
            prev_acc: Vec::new(),
            max_jerk_ratio: 0.0,
            collision: None,
            min_distance_m: f64::INFINITY,
        }
    }

    /// The same checker that also checks every row's collision distance against `margin_m` (m), with `model`
    /// evaluated at the row's first `model.dof()` positions (the arm's).
    pub fn with_collision(mut self, model: CollisionModel, margin_m: f64) -> InvariantChecker {
        self.collision = Some((model, margin_m));
        self
    }

    /// The smallest collision distance seen so far, m (infinite without a collision check).
    pub fn min_distance_m(&self) -> f64 {
        self.min_distance_m
    }

    /// Rows checked so far.
    pub fn n_rows(&self) -> u64 {
        self.n_rows
    }

    /// The largest |jerk| / max_jerk seen so far.
    pub fn max_jerk_ratio(&self) -> f64 {
        self.max_jerk_ratio
    }

    /// Checks the next row: time `t` (s), positions (rad), velocities (rad/s), accelerations (rad/s²).
    pub fn check(&mut self, t: f64, pos: &[f64], vel: &[f64], acc: &[f64]) -> Result<(), Violation> {
        let row = self.n_rows;
        let n = self.limits.len();
        for got in [pos.len(), vel.len(), acc.len()] {
            if got != n {
                return Err(Violation::WrongLength { row, expected: n, got });
            }
        }
        if !t.is_finite() {
            return Err(Violation::BadTime { row, t });
        }
        let tol = self.tol;
        let allow = |limit: f64| limit * (1.0 + tol.rel) + tol.abs;
        for (joint, l) in self.limits.iter().enumerate() {
            let (p, v, a) = (pos[joint], vel[joint], acc[joint]);
            if !(p.is_finite() && v.is_finite() && a.is_finite()) {
                return Err(Violation::NotFinite { row, joint });
            }
            if p < l.min || p > l.max {
                return Err(Violation::Position { row, joint, value: p, min: l.min, max: l.max });
            }
            if v.abs() > allow(l.max_vel) {
                return Err(Violation::Limit { row, joint, quantity: "velocity", value: v.abs(), limit: l.max_vel });
            }
            if a.abs() > allow(l.max_acc) {
                return Err(Violation::Limit {
                    row,
                    joint,
                    quantity: "acceleration",
                    value: a.abs(),
                    limit: l.max_acc,
                });
            }
        }
        if let Some((model, margin_m)) = &self.collision {
            let d = model.distances(&pos[..model.dof().min(n)]);
            self.min_distance_m = self.min_distance_m.min(d.distance_m);
            if d.distance_m.is_nan() || d.distance_m < *margin_m {
                let name =
                    |i: Option<crate::collision::BodyId>| i.map_or("?".to_string(), |b| model.body_name(b).into());
                return Err(Violation::Collision {
                    row,
                    distance_m: d.distance_m,
                    a: name(d.pair.map(|p| p.0)),
                    b: name(d.pair.map(|p| p.1)),
                    margin_m: *margin_m,
                });
            }
        }
        if row > 0 {
            let dt = self.period_s;
            let step = t - self.prev_t;
            if (step - dt).abs() > 1e-9 {
                return Err(Violation::TimeStep { row, step, period: dt });
            }
            for (joint, l) in self.limits.iter().enumerate() {
                let jerk = (acc[joint] - self.prev_acc[joint]) / dt;
                self.max_jerk_ratio = self.max_jerk_ratio.max(jerk.abs() / l.max_jerk);
                // Rounding of two accelerations divided by a small period.
                let jerk_abs = tol.abs + 4.0 * f64::EPSILON * l.max_acc / dt;
                if jerk.abs() > l.max_jerk * (1.0 + tol.rel) + jerk_abs {
                    return Err(Violation::Limit {
                        row,
                        joint,
                        quantity: "jerk",
                        value: jerk.abs(),
                        limit: l.max_jerk,
                    });
                }
                let dp = pos[joint] - self.prev_pos[joint];
                let trapezoid = 0.5 * (vel[joint] + self.prev_vel[joint]) * dt;
                let err = (dp - trapezoid).abs();
                let allowed = l.max_jerk * dt.powi(3) / 12.0 * (1.0 + tol.rel)
                    + tol.abs * dt
                    + 8.0 * f64::EPSILON * (1.0 + pos[joint].abs());
                if err > allowed {
                    return Err(Violation::Inconsistent { row, joint, quantity: "position", error: err, allowed });
                }
                let dv = vel[joint] - self.prev_vel[joint];
                let trapezoid = 0.5 * (acc[joint] + self.prev_acc[joint]) * dt;
                let err = (dv - trapezoid).abs();
                let allowed = l.max_jerk * dt * dt / 4.0 * (1.0 + tol.rel)
                    + tol.abs * dt
                    + 8.0 * f64::EPSILON * (1.0 + vel[joint].abs());
                if err > allowed {
                    return Err(Violation::Inconsistent { row, joint, quantity: "velocity", error: err, allowed });
                }
            }
        }
        self.prev_t = t;
        self.prev_pos.clear();
        self.prev_pos.extend_from_slice(pos);
        self.prev_vel.clear();
        self.prev_vel.extend_from_slice(vel);
        self.prev_acc.clear();
        self.prev_acc.extend_from_slice(acc);
        self.n_rows += 1;
        Ok(())
    }
}
