//! How fast the emulator produces samples: one inertial frame (16 IMUs with noise, the ground truth and the tracker
//! pose) and one bend frame. Run with `cargo bench -p teleglove-glove-emulator`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use teleglove_glove_emulator::{Emulator, EmulatorConfig, GloveKind, Scenario};

fn bench_samples(c: &mut Criterion) {
    for glove in [GloveKind::Inertial, GloveKind::Bend] {
        // A long recording, so that the iterator never runs dry during the measurement.
        let config = EmulatorConfig { seconds: 1e6, ..EmulatorConfig::new(Scenario::Random, glove, 1) };
        let mut emulator = Emulator::new(config).unwrap();
        c.bench_function(&format!("emulator_{glove}_sample_random"), |b| {
            b.iter(|| black_box(emulator.next().unwrap()))
        });
    }
}

criterion_group!(benches, bench_samples);
criterion_main!(benches);
