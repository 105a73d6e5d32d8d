//! Benchmark of the copy-control loop: glove frames and tracker poses in at 100 Hz, trajectory rows out at 1 kHz,
//! for a 7-joint arm and five fingers (22 joints in a row). Every case runs the realistic stream: one glove frame
//! and one tracker pose every ten control periods, time stamps 10 ms apart.
//!
//! - `control_period_mean/<robot>`: ten control periods, the first with a new frame and pose (calibration map,
//!   IK, finger retargeting, replanning of arm and fingers) and nine stepping along the plan: criterion's time
//!   divided by ten is the mean cost per control period. Goal ≤ 20 µs.
//! - `period_with_frame/<robot>`: the same stream, timing only the period in which the frame arrives (push both,
//!   replan, step). Goal ≤ 60 µs.
//! - `period_without_frame/<robot>`: the same stream, timing only the nine periods between frames, per period.
//!
//! Run with `cargo bench -p teleglove-core --bench pipeline`.
//!
//! Instruction counts (independent of the machine's load): with `PIPELINE_BENCH_COUNT=<robot>:<n>` the bench binary
//! runs no criterion case but the same stream for `n` input periods after the warm-up, each period with a frame in
//! the function `period_with_frame` (never inlined); under
//! `valgrind --tool=callgrind --collect-atstart=no --toggle-collect='*period_with_frame*'` the count divided by `n`
//! is the instructions of one period with a frame, and without the toggle the difference of two `n` over their
//! difference is the instructions of one input period (ten control periods).

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group};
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

/// One control period in which a new frame and pose arrive: push both, step once.
#[inline(never)]
fn period_with_frame(p: &mut Pipeline, pose: &TrackerPose, frame: &GloveFrame) {
    let _ = p.push_pose(black_box(pose));
    let _ = p.push_glove(black_box(frame));
    black_box(p.step());
}

/// The callgrind driver: `<robot>:<n>` runs `n` input periods after the warm-up.
fn count(spec: &str) {
    let (robot, n) = spec.split_once(':').expect("PIPELINE_BENCH_COUNT=<robot>:<n>");
    let n: u64 = n.parse().expect("a number of input periods");
    let mut p = pipeline(robot);
    for k in 200..200 + n {
        let (pose, frame) = inputs(k);
        period_with_frame(&mut p, &pose, &frame);
        for _ in 0..9 {
            black_box(p.step());
        }
    }
    println!("{robot}: {n} input periods, {} plans", p.stats().arm.n_plans + p.stats().fingers.n_plans);
}

fn bench_pipeline(c: &mut Criterion) {
    for robot in ["iiwa14", "paper", "panda"] {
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

        // One iteration is one input period: the period with the frame is timed, the nine after it are not.
        let mut p = pipeline(robot);
        let mut k = 200;
        c.bench_function(&format!("period_with_frame/{robot}"), |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    let (pose, frame) = inputs(k);
                    k += 1;
                    let start = Instant::now();
                    period_with_frame(&mut p, &pose, &frame);
                    total += start.elapsed();
                    for _ in 0..9 {
                        black_box(p.step());
                    }
                }
                total
            })
        });

        // The nine periods between frames, per period.
        let mut p = pipeline(robot);
        let mut k = 200;
        c.bench_function(&format!("period_without_frame/{robot}"), |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    let (pose, frame) = inputs(k);
                    k += 1;
                    let _ = p.push_pose(black_box(&pose));
                    let _ = p.push_glove(black_box(&frame));
                    black_box(p.step());
                    let start = Instant::now();
                    for _ in 0..9 {
                        black_box(p.step());
                    }
                    total += start.elapsed() / 9;
                }
                total
            })
        });
    }
}

criterion_group!(benches, bench_pipeline);

fn main() {
    if let Ok(spec) = std::env::var("PIPELINE_BENCH_COUNT") {
        count(&spec);
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
