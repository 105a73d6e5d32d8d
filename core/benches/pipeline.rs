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
//! difference is the instructions of one input period (ten control periods). `PIPELINE_BENCH_GUARD=off` runs that
//! driver without the collision guard (the default configuration has the preset's guard on).

use std::hint::black_box;
use std::time::{Duration, Instant};

mod common;

use common::inputs;
use criterion::{Criterion, criterion_group};
use teleglove_core::frame::{GloveFrame, TrackerPose};
use teleglove_core::pipeline::Pipeline;

fn pipeline(robot: &str) -> Pipeline {
    common::warmed_up(common::config(robot))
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
    let mut config = common::config(robot);
    if std::env::var("PIPELINE_BENCH_GUARD").is_ok_and(|v| v == "off") {
        config.safety = None;
    }
    let mut p = common::warmed_up(config);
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
