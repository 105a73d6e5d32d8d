//! Criterion benchmarks of one IK solve: cold (from the middle of the limits) and tracking (from the previous
//! answer, one step of a smooth path), on every preset. The side-by-side comparison is `bench/ik/run.sh`.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use teleglove_core::{
    ik::{Seed, Solver},
    robot::Robot,
};

fn targets(name: &str, n: usize) -> (Solver, Vec<Vec<f64>>) {
    let chain = Robot::preset(name).unwrap().arm;
    let mut state = 0x1234_5678_u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let qs = (0..n)
        .map(|_| chain.joints().iter().map(|j| j.limits.min + next() * (j.limits.max - j.limits.min)).collect())
        .collect();
    (Solver::new(&chain), qs)
}

fn bench(c: &mut Criterion) {
    for name in ["paper", "iiwa14", "panda"] {
        let (mut solver, qs) = targets(name, 256);
        let chain = solver.chain().clone();
        let poses: Vec<_> = qs.iter().map(|q| chain.fk(q)).collect();
        let mut i = 0;
        c.bench_function(&format!("ik_cold_{name}"), |b| {
            b.iter(|| {
                i = (i + 1) % poses.len();
                black_box(solver.solve(&poses[i], Seed::Mid))
            })
        });
        // Tracking: targets 0.005 rad apart in every joint, seeded with the previous answer.
        let q0 = &qs[0];
        let path: Vec<_> = (0..256)
            .map(|k| {
                let s = 0.005 * (k as f64 - 128.0).abs();
                let q: Vec<f64> = q0.iter().enumerate().map(|(j, v)| chain.joint_limits(j).clamp(v + s)).collect();
                chain.fk(&q)
            })
            .collect();
        solver.solve(&path[0], Seed::Mid);
        let mut k = 0;
        c.bench_function(&format!("ik_track_{name}"), |b| {
            b.iter(|| {
                k = (k + 1) % path.len();
                black_box(solver.solve(&path[k], Seed::Previous))
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
