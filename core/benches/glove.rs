//! Throughput of the sensor processing: one IMU fusion step, and one whole 16-IMU glove frame (16 fusion steps plus
//! the finger joints, fingertips and φ). Run with `cargo bench -p teleglove-core --bench glove`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use teleglove_core::{
    frame::{GloveData, GloveFrame, ImuSample, N_FINGERS, N_PHALANGES},
    fusion::{Fusion, FusionConfig},
    glove::{GloveConfig, GloveProcessor},
    hand::HandModel,
};

const RATE_HZ: f64 = 100.0;

/// A plausible moving sample for IMU `i` at step `n`: rotating, tilted, in the Earth's field.
fn sample(i: usize, n: usize) -> ImuSample {
    let t = n as f64 / RATE_HZ;
    let phase = i as f64 * 0.3;
    let (s, c) = (t + phase).sin_cos();
    ImuSample {
        gyr: [0.3 * s, -0.2 * c, 0.5 + 0.1 * s],
        acc: [1.5 * s, 1.2 * c, 9.5],
        mag: [20.0 * c, 20.0 * s, -44.0],
    }
}

fn frame(n: usize) -> GloveFrame {
    let phalanges: [[Option<ImuSample>; N_PHALANGES]; N_FINGERS] =
        std::array::from_fn(|f| std::array::from_fn(|k| Some(sample(1 + f * N_PHALANGES + k, n))));
    GloveFrame {
        seq: n as u64,
        t: n as f64 / RATE_HZ,
        data: GloveData::Inertial { hand: Some(sample(0, n)), phalanges },
    }
}

fn bench(c: &mut Criterion) {
    let frames: Vec<GloveFrame> = (0..1000).map(frame).collect();

    let mut fusion = Fusion::new(FusionConfig::new(RATE_HZ)).expect("a valid configuration");
    let mut n = 0;
    c.bench_function("fusion_update_9d", |b| {
        b.iter(|| {
            n += 1;
            fusion.update(black_box(&sample(0, n % 1000)), true).expect("valid samples");
            black_box(fusion.orientation_9d())
        })
    });
    c.bench_function("fusion_update_6d", |b| {
        b.iter(|| {
            n += 1;
            fusion.update(black_box(&sample(0, n % 1000)), false).expect("valid samples");
            black_box(fusion.orientation_6d())
        })
    });
    // The finger IMUs' filter: no bias estimation, no magnetic disturbance rejection.
    let mut lean = Fusion::new(FusionConfig::lean_6d(RATE_HZ)).expect("a valid configuration");
    c.bench_function("fusion_update_6d_lean", |b| {
        b.iter(|| {
            n += 1;
            lean.update(black_box(&sample(0, n % 1000)), false).expect("valid samples");
            black_box(lean.orientation_6d())
        })
    });
    let hand = HandModel::human(0.19).expect("a valid hand");
    let default = GloveConfig::new(hand, RATE_HZ);
    // For comparison: the finger IMUs with VQF's full filter (motion bias estimation, disturbance rejection).
    let full = GloveConfig { fusion: FusionConfig::new(RATE_HZ), ..default.clone() };
    for (name, config) in [("glove_frame_16_imus", default), ("glove_frame_16_imus_full_vqf", full)] {
        let mut processor = GloveProcessor::new(config).expect("a valid configuration");
        let mut step = 0usize;
        c.bench_function(name, |b| {
            b.iter(|| {
                // Time must increase: every pass over the recorded frames continues where the last one ended.
                let mut f = frames[step % frames.len()].clone();
                f.t = step as f64 / RATE_HZ;
                step += 1;
                black_box(processor.process(black_box(&f)).expect("valid frames"))
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
