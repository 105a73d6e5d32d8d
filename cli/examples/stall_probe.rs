//! What the machine lets a real-time thread do: the benchmark's stall probes alone, for N seconds.
//!
//! ```sh
//! cargo run --release -p teleglove --example stall_probe -- 6
//! ```
//!
//! One SCHED_FIFO thread per CPU sleeps to 1 ms deadlines (`teleglove_demo::instrument::StallProbe`) and reports every wake-up more
//! than 1 ms late. Run it beside a load to see how this VM treats a busy machine, e.g. with two
//! `timeout 8 yes > /dev/null &` (BENCHMARKS.md, "Session 4", "The machine").

use std::time::Duration;

use teleglove_demo::instrument::StallProbe;
use teleglove_zenoh_bridge::bridge::DEFAULT_REALTIME_PRIORITY;

fn main() {
    let seconds: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(6);
    let probe = StallProbe::start(Some(DEFAULT_REALTIME_PRIORITY));
    std::thread::sleep(Duration::from_secs(seconds));
    let (summary, stalls) = probe.stop_with_stalls();
    let mut longest: Vec<f64> = stalls.iter().map(|s| s.to_ns.saturating_sub(s.from_ns) as f64 / 1e6).collect();
    longest.sort_by(|a, b| b.total_cmp(a));
    longest.truncate(8);
    println!("{summary}; longest stalls, ms: {longest:.1?}");
}
