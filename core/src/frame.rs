//! The plain-data inputs of the pipeline: glove frames and tracker poses.
//!
//! # Frames
//! - **Operator frame** (O): the operator's centre of vision, as the VR tracker reports it.
//!   x forward, y left, z up (m).
//! - **Hand frame** (H): origin at the hand centre (the middle of the palm), fixed to the back of the hand.
//!   +y distal (along the straightened middle finger), +x palmar (the direction in which fingers flex),
//!   +z = x × y. Fingertip coordinates [`GloveData::Fingertips`] are given in this frame.
//! - **Finger plane**: each finger's polar frame has its origin at the finger's base (MCP, thumb: CMC),
//!   its polar axis along the straightened finger (the y direction) and flexion towards the palm (x) positive,
//!   so the paper's formula 1 reads φ = atan2(D_x, D_y) with D relative to the finger's base.
//!
//! Finger order is always thumb, index, middle, ring, little; phalanx order proximal, middle, distal.

use serde::{Deserialize, Serialize};

/// Number of fingers of a hand.
pub const N_FINGERS: usize = 5;
/// Number of phalanges (and flexion joints) per finger.
pub const N_PHALANGES: usize = 3;
/// Number of IMUs on the inertial glove: one on the back of the hand, one per phalanx.
pub const N_IMUS: usize = 1 + N_FINGERS * N_PHALANGES;
/// Largest reading of the bend glove's 10-bit ADC.
pub const ADC_MAX: i32 = 1023;

/// The names of the fingers, in order.
pub const FINGER_NAMES: [&str; N_FINGERS] = ["thumb", "index", "middle", "ring", "little"];

/// One raw IMU sample in the sensor's own frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct ImuSample {
    /// Angular rate, rad/s.
    pub gyr: [f64; 3],
    /// Specific force (gravity and motion), m/s².
    pub acc: [f64; 3],
    /// Magnetic field, µT.
    pub mag: [f64; 3],
}

/// What one glove frame carries, for each kind of glove.
// The inertial variant is large (16 IMUs); frames are moved, not copied, on the hot path, and boxing it
// would cost an allocation per frame.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum GloveData {
    /// The inertial glove: the IMU on the back of the hand and one IMU per phalanx
    /// (`phalanges[finger][phalanx]`). `None` marks a sensor that dropped out of this frame.
    Inertial { hand: Option<ImuSample>, phalanges: [[Option<ImuSample>; N_PHALANGES]; N_FINGERS] },
    /// The bend glove: one flex-sensor ADC reading per finger, 0..=1023.
    /// Kept as `i32` so that an out-of-range reading can be reported rather than wrapped.
    Bend { readings: [i32; N_FINGERS] },
    /// Pre-computed fingertip positions D in the hand frame, m.
    Fingertips { tips: [[f64; 3]; N_FINGERS] },
    /// Measured flexion per joint, rad: `[MCP, PIP, DIP]` (thumb: `[CMC, MCP, IP]`), for gloves that measure joints.
    Joints { angles: [[f64; N_PHALANGES]; N_FINGERS] },
}

/// One sample of the glove.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GloveFrame {
    /// Sequence number from the glove; gaps mean lost frames.
    pub seq: u64,
    /// Sensor time stamp, s.
    pub t: f64,
    pub data: GloveData,
}

/// The hand pose from the VR tracker: the hand frame relative to the operator frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackerPose {
    /// Sequence number from the tracker.
    pub seq: u64,
    /// Sensor time stamp, s.
    pub t: f64,
    /// Hand centre in the operator frame, m.
    pub position: [f64; 3],
    /// Hand orientation in the operator frame, unit quaternion `[w, x, y, z]`.
    pub orientation: [f64; 4],
}
