//! What the pipeline benchmarks share: the operator's input stream and a pipeline warmed up onto it.

use teleglove_core::frame::{GloveData, GloveFrame, N_FINGERS, TrackerPose};
use teleglove_core::hand::HandModel;
use teleglove_core::pipeline::calibration::{
    NOMINAL_HAND_ORIENTATION, NOMINAL_OPERATOR_ARM_M, NOMINAL_OPERATOR_SHOULDER,
};
use teleglove_core::pipeline::{Pipeline, PipelineConfig};
use teleglove_core::robot::Robot;

/// The operator's input number `k` (100 Hz): the hand on a 5 cm circle at 0.5 Hz around the nominal reference,
/// the fingers opening and closing.
pub fn inputs(k: u64) -> (TrackerPose, GloveFrame) {
    let t = k as f64 * 0.01;
    let w = std::f64::consts::TAU * 0.5;
    let s = NOMINAL_OPERATOR_SHOULDER;
    let pose = TrackerPose {
        seq: k + 1,
        t,
        position: [
            s[0] + 0.8 * NOMINAL_OPERATOR_ARM_M,
            s[1] + 0.05 * (w * t).sin(),
            s[2] + 0.05 * (w * t).cos() - 0.05,
        ],
        orientation: NOMINAL_HAND_ORIENTATION,
    };
    let flex = 0.5 + 0.4 * (w * t).sin();
    let frame =
        GloveFrame { seq: k + 1, t, data: GloveData::Joints { angles: [[flex, 1.1 * flex, 0.7 * flex]; N_FINGERS] } };
    (pose, frame)
}

/// The preset `robot`'s configuration with the default human hand.
pub fn config(robot: &str) -> PipelineConfig {
    PipelineConfig::new(Robot::preset(robot).unwrap(), HandModel::human(0.19).unwrap())
}

/// A pipeline of `config` warmed up onto the motion (the first 200 inputs, 2 s), so that a benchmark measures
/// steady tracking.
pub fn warmed_up(config: PipelineConfig) -> Pipeline {
    let mut p = Pipeline::new(config).unwrap();
    for k in 0..200 {
        let (pose, frame) = inputs(k);
        p.push_pose(&pose).unwrap();
        p.push_glove(&frame).unwrap();
        for _ in 0..10 {
            p.step();
        }
    }
    p
}
