//! The operator's hand skeleton: the moving frames of the hand and of every phalanx, and where the IMUs sit.
//!
//! # Segment frames
//! Every phalanx has a frame with its origin at the joint at its proximal end, **y along the bone** towards the
//! fingertip, **x palmar** (the direction the next joint flexes towards) and z = x × y. With every joint at zero a
//! finger's frames are its finger-plane frame (`core::hand`: x the flexion direction, y the straight direction,
//! z their normal n): flexion is a rotation about the segment's −z axis (it turns y towards x), spread a rotation
//! of the whole finger plane about its x axis at the base (it turns y towards n), exactly as `HandModel::fingertip`.
//!
//! # IMU frames
//! Where each IMU sits is `teleglove_core::glove::mounting`, the glove's one layout, re-exported here: each IMU lies
//! on the back (dorsal side) of its segment, the hand IMU 15 mm dorsal of the hand centre, each phalanx IMU halfway
//! along the bone and 8 mm dorsal of its axis ([`imu_position`]). Its frame relative to its segment is the constant
//! [`imu_mounting`]: IMU x = segment y (distal), IMU y = segment −z, IMU z = segment −x (out of the back of the
//! hand). So `q_imu = q_segment · imu_mounting()`, and `q_segment = q_imu · imu_mounting()⁻¹`.

use nalgebra::{Matrix3, Rotation3, Unit, UnitQuaternion, Vector3};
pub use teleglove_core::glove::mounting::{HAND_IMU_DEPTH_M, PHALANX_IMU_DEPTH_M, imu_mounting, imu_position};
use teleglove_core::{
    frame::{N_FINGERS, N_PHALANGES},
    hand::HandModel,
};

use crate::{body::Body, jet::Jet, scenario::Motion};

/// The kinematic chain of one finger.
#[derive(Debug, Clone, PartialEq)]
pub struct FingerChain {
    /// The finger's base (MCP, thumb: CMC) in the hand frame, m.
    pub base: Vector3<f64>,
    /// The finger frame (all joints at zero) relative to the hand frame.
    pub base_rot: UnitQuaternion<f64>,
    /// The spread axis in the finger frame (positive spread turns the finger towards the thumb; for the thumb,
    /// away from the palm).
    pub spread_axis: Unit<Vector3<f64>>,
    /// Phalanx lengths, proximal to distal, m.
    pub lengths: [f64; N_PHALANGES],
}

impl FingerChain {
    /// The finger-plane frame, the three phalanx frames and the fingertip frame, for a hand frame moving as `hand`.
    pub fn frames(&self, hand: &Body, spread: Jet, flexion: [Jet; N_PHALANGES]) -> (Body, [Body; N_PHALANGES], Body) {
        let flex_axis = -Vector3::z_axis();
        let plane = hand.offset(&self.base).rotate_fixed(&self.base_rot).joint(&self.spread_axis, spread);
        let mut segments = [plane; N_PHALANGES];
        // Each joint sits at the end of the previous phalanx (the first at the finger's base).
        let mut joint_at = plane;
        for (j, (seg, angle)) in segments.iter_mut().zip(flexion).enumerate() {
            *seg = joint_at.joint(&flex_axis, angle);
            joint_at = seg.offset(&Vector3::new(0.0, self.lengths[j], 0.0));
        }
        (plane, segments, joint_at)
    }
}

/// The hand's kinematic model: one chain per finger, thumb first.
#[derive(Debug, Clone, PartialEq)]
pub struct Skeleton {
    /// The fingers, thumb first.
    pub fingers: [FingerChain; N_FINGERS],
}

/// The moving frames of the whole hand at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct SkeletonPose {
    /// The hand frame.
    pub hand: Body,
    /// Each phalanx frame, `segments[finger][phalanx]`.
    pub segments: [[Body; N_PHALANGES]; N_FINGERS],
    /// The finger-plane frames (after spread, before flexion).
    pub planes: [Body; N_FINGERS],
    /// Each fingertip, in the hand frame, m.
    pub tips: [Vector3<f64>; N_FINGERS],
}

impl Skeleton {
    /// The skeleton of a `core` hand model, so that the emulator's fingertips are `HandModel::fingertip`'s.
    pub fn from_hand(hand: &HandModel) -> Self {
        Self {
            fingers: hand.fingers.map(|f| {
                let columns = [Vector3::from(f.flexion), Vector3::from(f.straight), Vector3::from(f.normal())];
                let m = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&columns));
                FingerChain {
                    base: Vector3::from(f.base),
                    base_rot: UnitQuaternion::from_rotation_matrix(&m),
                    spread_axis: Vector3::x_axis(),
                    lengths: f.lengths.as_array(),
                }
            }),
        }
    }

    /// The frames of the hand and fingers for a hand frame moving as `hand` and the joint motion `motion`.
    pub fn pose(&self, hand: Body, motion: &Motion) -> SkeletonPose {
        let mut segments = [[hand; N_PHALANGES]; N_FINGERS];
        let mut planes = [hand; N_FINGERS];
        let mut tips = [Vector3::zeros(); N_FINGERS];
        let hand_inv = hand.rot.inverse();
        for (f, chain) in self.fingers.iter().enumerate() {
            let (plane, segs, tip) = chain.frames(&hand, motion.fingers[f].spread, motion.fingers[f].flexion);
            planes[f] = plane;
            segments[f] = segs;
            tips[f] = hand_inv * (tip.pos - hand.pos);
        }
        SkeletonPose { hand, segments, planes, tips }
    }

    /// The fingertip of one finger relative to the hand centre, in the hand frame (m), for static joint angles
    /// (rad): the same forward kinematics as [`Skeleton::pose`].
    pub fn fingertip(&self, finger: usize, flexion: [f64; N_PHALANGES], spread: f64) -> Vector3<f64> {
        let hand = Body::translating(UnitQuaternion::identity(), [Jet::constant(0.0); 3]);
        let (_, _, tip) = self.fingers[finger].frames(&hand, Jet::constant(spread), flexion.map(Jet::constant));
        tip.pos
    }

    /// The polar angle φ of formula 1 for one finger: `atan2(D_x, D_y)` of the fingertip relative to the finger's
    /// base, in its finger-plane frame (rad).
    pub fn phi(&self, pose: &SkeletonPose, finger: usize) -> f64 {
        let plane = &pose.planes[finger];
        let tip_o = pose.hand.pos + pose.hand.rot * pose.tips[finger];
        let d = plane.rot.inverse() * (tip_o - plane.pos);
        d.x.atan2(d.y)
    }
}
