//! Benchmark of the paper's finger retargeting: one whole hand (five fingers) from fingertip polar angles φ to the
//! robot fingers' equal joint angles θ'. Goal: under 1 µs per hand.
//!
//! Run with `cargo bench -p teleglove-core --bench hand`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use teleglove_core::finger::{self, Retargeter};
use teleglove_core::hand::HandModel;

/// A spread of hand postures in degrees (thumb first): open, the CLI example, half closed, a fist beyond reach.
const POSTURES_DEG: [[f64; 5]; 4] = [
    [2.0, 1.0, 0.5, 1.5, 3.0],
    [30.0, 45.0, 60.0, 20.0, 10.0],
    [70.0, 85.0, 95.0, 90.0, 80.0],
    [120.0, 140.0, 150.0, 160.0, 170.0],
];

fn bench_hand(c: &mut Criterion) {
    let robot = HandModel::robot_default();
    let retargeter = Retargeter::new(&robot).expect("the default robot hand is valid");
    let postures = POSTURES_DEG.map(|p| p.map(f64::to_radians));

    // The pipeline's path: a retargeter built once, one call per glove frame.
    let mut k = 0;
    c.bench_function("retarget_hand", |b| {
        b.iter(|| {
            k = (k + 1) % postures.len();
            retargeter.retarget(black_box(postures[k]))
        })
    });

    // The one-shot function, which also computes each finger's bound.
    let mut k = 0;
    c.bench_function("retarget_hand_with_bounds", |b| {
        b.iter(|| {
            k = (k + 1) % postures.len();
            finger::retarget(black_box(&robot), black_box(postures[k]))
        })
    });

    let human = HandModel::human(0.19).expect("a valid hand length");
    c.bench_function("hand_forward_kinematics", |b| {
        b.iter(|| {
            let q = black_box([0.4, 0.6, 0.3]);
            let mut acc = 0.0;
            for i in 0..5 {
                acc += human.fingertip(i, q, 0.05)[0];
            }
            acc
        })
    });
}

criterion_group!(benches, bench_hand);
criterion_main!(benches);
