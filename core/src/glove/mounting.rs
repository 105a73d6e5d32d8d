//! Where the inertial glove's IMUs sit: the one description of the glove's layout, used by [`GloveConfig`]'s default
//! and by `glove-emulator`, which mounts its synthetic IMUs with it.
//!
//! Segment frames are those of the [module documentation](super) (y along the bone, x palmar, z = x × y; the hand
//! segment is the hand frame). Each IMU lies on the back (dorsal side) of its segment: the hand IMU
//! [`HAND_IMU_DEPTH_M`] dorsal of the hand centre, each phalanx IMU halfway along the bone and
//! [`PHALANX_IMU_DEPTH_M`] dorsal of its axis ([`imu_position`]). Its frame relative to the segment is the constant
//! [`imu_mounting`]: IMU x = segment y (distal), IMU y = segment −z, IMU z = segment −x (out of the back of the
//! hand), so `q_imu = q_segment · imu_mounting()` and `q_segment = q_imu · imu_mounting()⁻¹`.
//!
//! [`GloveConfig`]: super::GloveConfig

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// How far the hand IMU sits dorsal of the hand centre, m.
pub const HAND_IMU_DEPTH_M: f64 = 0.015;
/// How far each phalanx IMU sits dorsal of the bone's axis, m.
pub const PHALANX_IMU_DEPTH_M: f64 = 0.008;

/// The IMU frame relative to its segment frame (see the module documentation).
pub fn imu_mounting() -> UnitQuaternion<f64> {
    // Columns: the IMU axes expressed in the segment frame.
    let m = Matrix3::from_columns(&[Vector3::y(), -Vector3::z(), -Vector3::x()]);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
}

/// The IMU's position in its segment frame, m: the hand IMU for `None`, a phalanx IMU for the phalanx's length (m).
pub fn imu_position(phalanx_length_m: Option<f64>) -> Vector3<f64> {
    match phalanx_length_m {
        None => Vector3::new(-HAND_IMU_DEPTH_M, 0.0, 0.0),
        Some(len) => Vector3::new(-PHALANX_IMU_DEPTH_M, 0.5 * len, 0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_imu_lies_on_the_back_of_its_segment() {
        let m = imu_mounting();
        // IMU x along the bone, IMU z out of the back of the segment (segment x is palmar).
        assert!((m * Vector3::x() - Vector3::y()).norm() < 1e-15);
        assert!((m * Vector3::z() + Vector3::x()).norm() < 1e-15);
        assert!((m * Vector3::y() + Vector3::z()).norm() < 1e-15);
        assert!(imu_position(None).x < 0.0 && imu_position(Some(0.04)).x < 0.0);
        assert_eq!(imu_position(Some(0.04)).y, 0.02);
    }
}
