//! A load-independent cost figure for one 16-IMU glove frame: processes N frames of `core/benches/glove.rs`'s
//! synthetic samples, to be counted with callgrind (instructions do not depend on the machine's load, wall-clock
//! times on a shared machine do):
//!
//! ```text
//! cargo build --release -p teleglove-glove-emulator --example glove_frame_cost
//! valgrind --tool=callgrind --callgrind-out-file=/dev/null target/release/examples/glove_frame_cost 2000
//! valgrind --tool=callgrind --callgrind-out-file=/dev/null target/release/examples/glove_frame_cost 12000
//! ```
//!
//! The difference of the two instruction counts over 10,000 is the cost of one frame. `full` as a second argument
//! runs the finger IMUs with VQF's full filter instead of `FusionConfig::lean_6d`, for comparison.

use std::hint::black_box;

use teleglove_core::{
    frame::{GloveData, GloveFrame, ImuSample, N_FINGERS, N_PHALANGES},
    fusion::FusionConfig,
    glove::{GloveConfig, GloveProcessor},
    hand::HandModel,
};

const RATE_HZ: f64 = 100.0;

/// The same moving sample as `core/benches/glove.rs`: IMU `i` at step `n`.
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

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map_or(Ok(1000), |s| s.parse())?;
    let frames: Vec<GloveFrame> = (0..1000).map(frame).collect();
    let mut config = GloveConfig::new(HandModel::human(0.19)?, RATE_HZ);
    if args.get(2).is_some_and(|a| a == "full") {
        config.fusion = FusionConfig::new(RATE_HZ);
    }
    let mut processor = GloveProcessor::new(config)?;
    for step in 0..n {
        let mut f = frames[step % frames.len()].clone();
        f.t = step as f64 / RATE_HZ;
        black_box(processor.process(black_box(&f))?);
    }
    Ok(())
}
