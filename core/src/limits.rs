//! Joint limits shared by arm joints and finger joints.

use serde::{Deserialize, Serialize};

/// The limits of one joint.
///
/// Position in rad, velocity in rad/s, acceleration in rad/s², jerk in rad/s³.
/// Every value is finite; `min < max` and the derivatives' limits are positive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JointLimits {
    /// Lower position limit, rad.
    pub min: f64,
    /// Upper position limit, rad.
    pub max: f64,
    /// Largest speed, rad/s.
    pub max_vel: f64,
    /// Largest acceleration, rad/s².
    pub max_acc: f64,
    /// Largest jerk, rad/s³.
    pub max_jerk: f64,
}

/// Why a set of limits is not usable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LimitsError {
    #[error("joint limit {field} is not finite ({value})")]
    NotFinite { field: &'static str, value: f64 },
    #[error("joint position range is empty: min {min} rad >= max {max} rad")]
    EmptyRange { min: f64, max: f64 },
    #[error("joint limit {field} must be positive, got {value}")]
    NotPositive { field: &'static str, value: f64 },
}

impl JointLimits {
    /// Checks that the limits are finite, ordered and positive.
    pub fn validate(&self) -> Result<(), LimitsError> {
        for (field, value) in [
            ("min", self.min),
            ("max", self.max),
            ("max_vel", self.max_vel),
            ("max_acc", self.max_acc),
            ("max_jerk", self.max_jerk),
        ] {
            if !value.is_finite() {
                return Err(LimitsError::NotFinite { field, value });
            }
        }
        if self.min >= self.max {
            return Err(LimitsError::EmptyRange { min: self.min, max: self.max });
        }
        for (field, value) in [("max_vel", self.max_vel), ("max_acc", self.max_acc), ("max_jerk", self.max_jerk)] {
            if value <= 0.0 {
                return Err(LimitsError::NotPositive { field, value });
            }
        }
        Ok(())
    }

    /// Whether `q` (rad) lies inside `[min, max]`.
    pub fn contains(&self, q: f64) -> bool {
        q >= self.min && q <= self.max
    }

    /// The middle of the position range, rad.
    pub fn mid(&self) -> f64 {
        0.5 * (self.min + self.max)
    }

    /// `q` clamped into the position range; a NaN becomes the middle of the range.
    pub fn clamp(&self, q: f64) -> f64 {
        if q.is_nan() { self.mid() } else { q.clamp(self.min, self.max) }
    }
}
