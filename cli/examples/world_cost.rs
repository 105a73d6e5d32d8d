//! The cost of one bimanual operator's calls into the bridge's shared world, in one thread, no network:
//!
//! ```sh
//! cargo run --release -p teleglove --example world_cost
//! ```
//!
//! The benchmark's streams (`cli/examples/bench.rs`, `BENCH_BIMANUAL`): each of the operator's two inertial
//! gloves (mirrored `random` motion, seeds 0 and 1) at 1 kHz with its tracker's poses at 100 Hz (the left's on
//! ticks `k % 10 == 0`, the right's on `k % 10 == 1`), into the two `WorldController`s of one `ar601` body
//! (`teleglove_zenoh_bridge::world`). Per tick and arm: the glove frame, the pose when one is due, the control
//! step. Prints each kind of call's mean, p99 and largest wall time, each arm's motion envelopes (how many, their
//! mean and longest time) and the ticks whose calls took longest (the stalls a second arm's thread waits for on the
//! world's lock). `WORLD_COST_SECONDS` (default 10). Wall times: a loaded machine stretches them.

use std::time::Instant;

use teleglove_demo::emulated::{FrameData, emulated_stream};
use teleglove_glove_emulator::{EmulatorConfig, GloveKind, Scenario, Side};
use teleglove_zenoh_bridge::{
    bridge::{Controller, Row},
    controller::PipelineSettings,
    keys::Pair,
};

fn main() -> anyhow::Result<()> {
    let seconds: f64 = std::env::var("WORLD_COST_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(10.0);
    let ticks = (seconds * 1000.0) as usize;
    let sides = [Side::Left, Side::Right];
    let pairs: Vec<(Pair, PipelineSettings)> = sides
        .iter()
        .map(|s| {
            let pair: Pair = format!("op0/{0}=body0/{0}", s.name()).parse().expect("valid pair");
            let robot = teleglove_core::robot_source::RobotSource::Preset(format!("ar601/{}", s.name()));
            (pair, PipelineSettings { robot, input_rate_hz: 100.0, ..PipelineSettings::default() })
        })
        .collect();
    let body = teleglove_core::robot::Body::preset("ar601")?;
    let mut arms = teleglove_zenoh_bridge::world::shared_world(&body, [&pairs[0].1, &pairs[1].1])?;
    let recordings = sides
        .iter()
        .enumerate()
        .map(|(i, side)| {
            let cfg = EmulatorConfig {
                seconds: ticks as f64 / 1000.0,
                rate_hz: 1000.0,
                side: *side,
                ..EmulatorConfig::new(Scenario::Random, GloveKind::Inertial, i as u64)
            };
            emulated_stream(cfg, FrameData::Sensors).map(|(s, _)| s)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let names = ["glove", "pose", "step"];
    // Per kind of call: every duration, µs.
    let mut times: [Vec<f64>; 3] = Default::default();
    // The longest calls: (µs, tick, arm, kind).
    let mut worst: Vec<(f64, usize, usize, usize)> = Vec::new();
    let mut rows = [Row::default(), Row::default()];
    let mut timed = |kind: usize, k: usize, arm: usize, f: &mut dyn FnMut()| {
        let t0 = Instant::now();
        f();
        let us = t0.elapsed().as_secs_f64() * 1e6;
        times[kind].push(us);
        worst.push((us, k, arm, kind));
    };
    let wall = Instant::now();
    let n = ticks.min(recordings[0].len()).min(recordings[1].len());
    for (k, pair) in recordings[0][..n].iter().zip(&recordings[1][..n]).enumerate() {
        for (arm, sample) in [pair.0, pair.1].into_iter().enumerate() {
            timed(0, k, arm, &mut || {
                let _ = arms[arm].push_glove(&sample.frame);
            });
            if k % 10 == arm
                && let Some(pose) = sample.pose
            {
                let pose = teleglove_core::frame::TrackerPose { seq: (k / 10) as u64, ..pose };
                timed(1, k, arm, &mut || {
                    let _ = arms[arm].push_pose(&pose);
                });
            }
            let row = &mut rows[arm];
            timed(2, k, arm, &mut || arms[arm].step(row));
        }
    }
    let wall = wall.elapsed().as_secs_f64();
    println!("one bimanual operator, {ticks} ticks of 1 ms, in {wall:.2} s of wall time (one thread)");
    println!("| call | n | mean us | p99 us | max us | total ms |");
    println!("|---|---|---|---|---|---|");
    for (name, t) in names.iter().zip(times.iter_mut()) {
        t.sort_by(f64::total_cmp);
        let n = t.len();
        let mean = t.iter().sum::<f64>() / n.max(1) as f64;
        let p99 = t.get(n * 99 / 100).copied().unwrap_or(0.0);
        let max = t.last().copied().unwrap_or(0.0);
        println!("| {name} | {n} | {mean:.1} | {p99:.1} | {max:.1} | {:.1} |", t.iter().sum::<f64>() / 1e3);
    }
    for (a, side) in arms.iter().zip(sides) {
        let c = a.envelope_cost();
        println!(
            "{} arm: {} motion envelopes, mean {:.1} us, longest {:.1} us",
            side.name(),
            c.n,
            c.total_us / c.n.max(1) as f64,
            c.max_us
        );
    }
    worst.sort_by(|a, b| b.0.total_cmp(&a.0));
    let over_ms = worst.iter().filter(|w| w.0 > 1000.0).count();
    println!("calls over 1 ms: {over_ms}; the longest:");
    for (us, k, arm, kind) in worst.iter().take(12) {
        println!("  tick {k} arm {arm} {}: {us:.0} us", names[*kind]);
    }
    Ok(())
}
