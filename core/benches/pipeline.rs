//! Benchmark of the copy-control loop: glove frames and tracker poses in at 100 Hz, trajectory rows out at 1 kHz,
//! for a 7-joint arm and five fingers (22 joints in a row).
//!
//! - `control_period_mean/<robot>`: ten control periods with one new glove frame and tracker pose (calibration
//!   map, IK, finger retargeting, replanning of arm and fingers, ten rows): criterion's time divided by ten is the
//!   mean cost per control period. Goal ≤ 20 µs.
//! - `period_with_frame/<robot>`: one control period in which a frame arrives (push both, replan, step). Goal ≤ 60 µs.
//!
//! A period without a frame costs `(10 · mean − with_frame) / 9`.
//!
//! Run with `cargo bench -p teleglove-core --bench pipeline`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use teleglove_core::frame::{GloveData, GloveFrame, N_FINGERS, TrackerPose};
use teleglove_core::hand::HandModel;
use teleglove_core::pipeline::calibration::{
    NOMINAL_HAND_ORIENTATION, NOMINAL_OPERATOR_ARM_M, NOMINAL_OPERATOR_SHOULDER,
};
use teleglove_core::pipeline::{Pipeline, PipelineConfig};
use teleglove_core::robot::Robot;

/// The operator's input number `k` (100 Hz): the hand on a 5 cm circle at 0.5 Hz around the nominal reference,
/// the fingers opening and closing.
fn inputs(k: u64) -> (TrackerPose, GloveFrame) {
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

fn pipeline(robot: &str) -> Pipeline {
    let config = PipelineConfig::new(Robot::preset(robot).unwrap(), HandModel::human(0.19).unwrap());
    let mut p = Pipeline::new(config).unwrap();
    // Warm up onto the motion, so that the benchmark measures steady tracking.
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

fn bench_pipeline(c: &mut Criterion) {
    for robot in ["iiwa14", "paper"] {
        let mut p = pipeline(robot);
        let mut k = 200;
        c.bench_function(&format!("control_period_mean/{robot}"), |b| {
            b.iter(|| {
                let (pose, frame) = inputs(k);
                k += 1;
                let _ = p.push_pose(black_box(&pose));
                let _ = p.push_glove(black_box(&frame));
                for _ in 0..10 {
                    black_box(p.step());
                }
            })
        });

        let mut p = pipeline(robot);
        let mut k = 200;
        c.bench_function(&format!("period_with_frame/{robot}"), |b| {
            b.iter(|| {
                let (pose, frame) = inputs(k);
                k += 1;
                let _ = p.push_pose(black_box(&pose));
                let _ = p.push_glove(black_box(&frame));
                black_box(p.step());
            })
        });
    }
}

criterion_group!(benches, bench_pipeline);
criterion_main!(benches);
