//! Exact rigid-body kinematics along a chain of fixed transforms and revolute joints driven by [`Jet`]s.
//!
//! A [`Body`] is a frame moving in the operator frame: its orientation and origin, with the origin's velocity and
//! acceleration and the frame's angular velocity and acceleration, all expressed in the operator frame. Walking
//! down a chain with [`Body::offset`], [`Body::rotate_fixed`] and [`Body::joint`] propagates them exactly
//! (the forward pass of recursive Newton–Euler), so the IMU signals need no numerical differentiation.

use nalgebra::{Rotation3, Unit, UnitQuaternion, Vector3};

use crate::jet::Jet;

/// A moving frame, everything expressed in the operator frame (m, m/s, m/s², rad/s, rad/s²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// Orientation of the frame in the operator frame.
    pub rot: UnitQuaternion<f64>,
    /// Origin, m.
    pub pos: Vector3<f64>,
    /// Velocity of the origin, m/s.
    pub vel: Vector3<f64>,
    /// Acceleration of the origin, m/s².
    pub acc: Vector3<f64>,
    /// Angular velocity, rad/s.
    pub omega: Vector3<f64>,
    /// Angular acceleration, rad/s².
    pub alpha: Vector3<f64>,
}

impl Body {
    /// A frame with orientation `rot` whose origin follows the jets `pos` (one per operator axis, m),
    /// not rotating.
    pub fn translating(rot: UnitQuaternion<f64>, pos: [Jet; 3]) -> Self {
        Self {
            rot,
            pos: Vector3::new(pos[0].v, pos[1].v, pos[2].v),
            vel: Vector3::new(pos[0].d, pos[1].d, pos[2].d),
            acc: Vector3::new(pos[0].dd, pos[1].dd, pos[2].dd),
            omega: Vector3::zeros(),
            alpha: Vector3::zeros(),
        }
    }

    /// The frame rotated by `angle` (rad) about `axis` (a unit vector in this frame), about its own origin.
    pub fn joint(&self, axis: &Unit<Vector3<f64>>, angle: Jet) -> Self {
        let axis_o = self.rot * axis.into_inner();
        let omega_rel = axis_o * angle.d;
        Self {
            rot: self.rot * UnitQuaternion::from_axis_angle(axis, angle.v),
            omega: self.omega + omega_rel,
            alpha: self.alpha + axis_o * angle.dd + self.omega.cross(&omega_rel),
            ..*self
        }
    }

    /// The frame rotated by a constant rotation (given in this frame).
    pub fn rotate_fixed(&self, rot: &UnitQuaternion<f64>) -> Self {
        Self { rot: self.rot * rot, ..*self }
    }

    /// The frame moved to the point `offset` (m, in this frame), rigidly attached to this frame.
    pub fn offset(&self, offset: &Vector3<f64>) -> Self {
        let r = self.rot * offset;
        Self {
            pos: self.pos + r,
            vel: self.vel + self.omega.cross(&r),
            acc: self.acc + self.alpha.cross(&r) + self.omega.cross(&self.omega.cross(&r)),
            ..*self
        }
    }

    /// The rotation matrix of the frame.
    pub fn rotation(&self) -> Rotation3<f64> {
        self.rot.to_rotation_matrix()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::jet::time;

    /// A small chain: moving origin, two joints with offsets in between.
    fn chain(t: f64) -> Body {
        let pos = [(time(t) * 1.3).sin() * 0.1, time(t) * time(t) * 0.05, (time(t) * 0.7).cos() * 0.2];
        let base = Body::translating(UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3), pos);
        let a1 = Vector3::z_axis();
        let a2 = Unit::new_normalize(Vector3::new(1.0, 1.0, 0.0));
        base.joint(&a1, (time(t) * 2.0).sin())
            .offset(&Vector3::new(0.05, 0.0, 0.01))
            .joint(&a2, time(t) * time(t) * 0.4)
            .offset(&Vector3::new(0.0, 0.03, 0.0))
    }

    #[test]
    fn velocities_and_accelerations_match_finite_differences() {
        let h = 1e-5;
        for &t in &[0.2, 0.9, 1.7] {
            let b = chain(t);
            let (bm, bp) = (chain(t - h), chain(t + h));
            let vel_fd = (bp.pos - bm.pos) / (2.0 * h);
            let acc_fd = (bp.vel - bm.vel) / (2.0 * h);
            let alpha_fd = (bp.omega - bm.omega) / (2.0 * h);
            // Angular velocity from the orientation change, in the operator frame.
            let omega_fd = (bp.rot * bm.rot.inverse()).scaled_axis() / (2.0 * h);
            assert!((b.vel - vel_fd).norm() < 1e-8, "vel {} vs {}", b.vel, vel_fd);
            assert!((b.acc - acc_fd).norm() < 1e-7, "acc {} vs {}", b.acc, acc_fd);
            assert!((b.omega - omega_fd).norm() < 1e-8, "omega {} vs {}", b.omega, omega_fd);
            assert!((b.alpha - alpha_fd).norm() < 1e-7, "alpha {} vs {}", b.alpha, alpha_fd);
        }
    }
}
