//! Small helpers over nalgebra's types shared by the modules of this crate.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

/// A rigid transform: rotation and translation (m).
pub type Pose = Isometry3<f64>;

/// Builds a pose from a position (m) and a quaternion `[w, x, y, z]`.
///
/// Returns `None` when any value is not finite or the quaternion's norm is far from 1
/// (more than 1e-3 off); a nearly unit quaternion is normalised.
pub fn pose_from_parts(position: [f64; 3], wxyz: [f64; 4]) -> Option<Pose> {
    if position.iter().chain(wxyz.iter()).any(|v| !v.is_finite()) {
        return None;
    }
    let q = Quaternion::new(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
    if (q.norm() - 1.0).abs() > 1e-3 {
        return None;
    }
    let rotation = UnitQuaternion::from_quaternion(q);
    Some(Isometry3::from_parts(Translation3::from(Vector3::from(position)), rotation))
}

/// The angle between two rotations, rad, in `[0, π]`.
pub fn rotation_distance(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    a.angle_to(b)
}

/// Whether every component of a pose is finite.
pub fn pose_is_finite(pose: &Pose) -> bool {
    pose.translation.vector.iter().all(|v| v.is_finite()) && pose.rotation.coords.iter().all(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_parts() {
        assert!(pose_from_parts([0.0, f64::NAN, 0.0], [1.0, 0.0, 0.0, 0.0]).is_none());
        assert!(pose_from_parts([0.0, 0.0, 0.0], [2.0, 0.0, 0.0, 0.0]).is_none());
        assert!(pose_from_parts([0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]).is_some());
    }
}
