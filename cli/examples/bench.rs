//! The Zenoh node benchmark, one command:
//!
//! ```sh
//! cargo run --release -p teleglove --example bench
//! ```
//!
//! Every node is a separate process on loopback (multicast scouting off); children are this same executable
//! (`bench pong|bridge ...`). Three parts, each with a probe of the machine beside it:
//!
//! 1. Latency, raw Zenoh against the bridge, interleaved in one run. This process (peer, listening) sends, from
//!    one real-time thread, every millisecond a ping and a glove frame a quarter period apart, in turns which one
//!    goes first (tracker poses at 100 Hz, three quarters into the period). A `pong` child echoes each ping; a `bridge`
//!    child (one pair) runs the pipeline on each frame and publishes its command. Both children are peers
//!    connected to this process the same way, and the two paths are made alike on purpose: the ping carries a
//!    real encoded glove frame (same size, same encoding work before it leaves), the pong answers with a payload
//!    of a joint command's size, under the command publisher's QoS (Drop, RealTime, no express) and with one
//!    allocation, as the bridge does. So the difference between the two round trips is what the bridge does
//!    with a frame: verify, decode, pipeline step, encode, put.
//! 2. Capacity: K gloves at 1 kHz (each its own Zenoh session, a client of the bridge, as a glove device is; 100 Hz
//!    poses, staggered) into one bridge process (K pairs, 1 kHz control); the robots are one further session in
//!    this process that subscribes to every pair's commands (zenoh's receive threads check them). Gloves and
//!    robots are in this process, on other threads than the bridge's.
//! 3. The machine: stall probes (one SCHED_FIFO thread per CPU sleeping to 1 ms deadlines, `instrument::StallProbe`)
//!    run through both parts, and the glove sender itself records when it woke more than 1 ms late. Each such
//!    stall, with its drain time after it, is a stall window (`instrument::StallWindows`).
//!
//! The gloves' streams are the glove emulator's (`teleglove_glove_emulator`): the inertial glove's raw IMU samples
//! at 1 kHz, which the bridge fuses, and the tracker's poses at 100 Hz, of an operator moving hand and fingers at
//! random (scenario `random`, one seed per glove), so the bridge does the work a real glove asks of it.
//!
//! "Served with zero loss" (per K, every pair), counted message by message:
//! - every glove frame sent reached the bridge and went into its pipeline (the bridge's counters: frames received =
//!   frames sent, no sequence gap, none refused), and a command reflecting it or a newer frame of its glove reached
//!   the robot;
//! - every command the bridge published reached its robot (no gap in the command sequence numbers, the first 0);
//! - no robot went without a command for more than ten control periods outside stall windows;
//! - the bridge keeps up on average: the median latency of the run's last second outside stall windows is below
//!   1 ms (a growing backlog would push it up without bound).
//!
//! The strict verdict counts every command lost; the second one forgives commands dropped (Drop QoS, by design:
//! a stale command must not hold up the next one) while a stall window was open.
//!
//! What is not loss: joint commands are latest-sample data (ARCHITECTURE.md). The control loop makes one row per
//! period whatever the input does, so when two frames of one glove reach the pipeline within one control period
//! (the network or a busy receive thread bunched them), the step reflects the newer one and the older is
//! *superseded*: its data went into the pipeline (the IMU fusion integrates every sample) and the command that
//! left carries the newer sample. Giving it a command of its own would mean bursting rows ahead of the clock, which a
//! robot taking the newest command would skip anyway. Superseded frames are counted (in and outside stall
//! windows), with the freshness of every frame: from its tick until the first command reflecting it or a newer
//! frame reached the robot. The last column says whether every frame outside stall windows had a command of its
//! own. Control periods the bridge skipped after a stall longer than ten periods are reported next to the probe's
//! stalls. Percentiles are given over all samples and, labelled, over the samples outside stall windows.
//!
//! The gloves and the robots run on the same two CPUs as the bridge (this process), so the measured capacity is
//! that of the whole system on one machine; the CPU of both sides is reported.
//!
//! Settings (environment): `BENCH_SECONDS` (per part and K, default 5), `BENCH_GLOVES` (the K, default
//! `1,2,5,10,20,30`), `BENCH_BIMANUAL` (K bimanual operators instead of K gloves: each operator's left and right
//! glove, mirrored random motion, drive the left and right arm of one `ar601` body, the two pipelines sharing one
//! collision world in the bridge: `teleglove_zenoh_bridge::world`), `BENCH_SKIP_LATENCY` (capacity only), `BENCH_ZENOH_CONFIG` (a zenoh JSON5 file every session
//! of the benchmark reads first, to try zenoh settings).

use std::{
    collections::HashMap,
    io::Read,
    process::{Child, Command, Stdio},
    sync::{Arc, Mutex},
    time::{Duration, Instant},
};

use teleglove_core::frame::TrackerPose;
use teleglove_demo::{
    emulated::{FrameData, emulated_stream},
    instrument::{FrameFates, STALL_THRESHOLD, Stall, StallProbe, StallSummary, StallWindows},
};
use teleglove_glove_emulator::{EmulatorConfig, GloveKind, Scenario};
use teleglove_zenoh_bridge::{
    SessionOptions,
    bridge::{Bridge, BridgeConfig, DEFAULT_REALTIME_PRIORITY, TimingSummary},
    controller::PipelineSettings,
    glove::GloveSample,
    keys::{OperatorHand, Pair, RobotArm},
    stats::{Latencies, SeqTracker, StageSummary, set_realtime},
    wire::{self, Body, ControlState, Kind, Message, Side},
    zenoh::{
        self, Wait,
        qos::{CongestionControl, Priority},
    },
};

type Result<T> = std::result::Result<T, Box<dyn std::error::Error + Send + Sync>>;

/// Glove frames (and pings) per second.
const RATE_HZ: u64 = 1000;
/// Tracker poses every this many glove frames (100 Hz).
const POSE_EVERY: u64 = 10;
/// Samples sent in the first second are warm-up: counted for loss, left out of the latency figures.
const WARMUP_TICKS: u64 = 1000;

fn endpoint(port: u16) -> Vec<String> {
    vec![format!("tcp/127.0.0.1:{port}")]
}

fn options(mode: &str, connect: Option<u16>, listen: Option<u16>) -> SessionOptions {
    SessionOptions {
        mode: Some(mode.into()),
        connect: connect.map(endpoint).unwrap_or_default(),
        listen: listen.map(endpoint).unwrap_or_default(),
        no_multicast_scouting: true,
        config: std::env::var_os("BENCH_ZENOH_CONFIG").map(Into::into),
    }
}

/// Bimanual operators (`BENCH_BIMANUAL`): each operator's two gloves drive the two arms of one `ar601` body,
/// whose pipelines share one collision world in the bridge.
fn bimanual() -> bool {
    std::env::var_os("BENCH_BIMANUAL").is_some()
}

/// Glove `i`'s side: with bimanual operators, even gloves are left hands and odd ones right hands.
fn side(i: usize) -> teleglove_glove_emulator::Side {
    if bimanual() && i % 2 == 1 { teleglove_glove_emulator::Side::Right } else { teleglove_glove_emulator::Side::Left }
}

fn pair(i: usize) -> Pair {
    if bimanual() {
        let hand = side(i).name();
        return Pair {
            operator: OperatorHand::new(&format!("op{}", i / 2), hand).expect("valid name"),
            robot: RobotArm::new(&format!("body{}", i / 2), hand).expect("valid name"),
        };
    }
    Pair {
        operator: OperatorHand::new(&format!("op{i}"), "right").expect("valid name"),
        robot: RobotArm::new(&format!("robot{i}"), "arm").expect("valid name"),
    }
}

fn settings() -> PipelineSettings {
    // Poses come at 100 Hz (the pipeline's input period is the tracker's); glove frames at 1 kHz.
    PipelineSettings { input_rate_hz: (RATE_HZ / POSE_EVERY) as f64, ..PipelineSettings::default() }
}

/// Blocks until the parent closes our stdin.
fn wait_for_parent() {
    let mut buf = [0u8; 64];
    while std::io::stdin().read(&mut buf).map(|n| n > 0).unwrap_or(false) {}
}

/// The size of the bridge's joint command for the benchmark's robot (a payload of that size is the pong).
fn command_size() -> Result<usize> {
    let n = teleglove_zenoh_bridge::load_robot(&settings().robot)?.joint_names().len()
        + teleglove_core::frame::N_FINGERS * teleglove_core::frame::N_PHALANGES;
    Ok(wire::encode(&Message {
        sent_ns: wire::now_ns(),
        body: Body::Command(wire::Command {
            seq: 1,
            t: 1.0,
            positions: vec![0.5; n],
            velocities: vec![0.5; n],
            accelerations: vec![0.5; n],
            state: ControlState::Tracking,
            glove_seq: 1,
            glove_sent_ns: 1,
        }),
    })
    .len())
}

/// The raw echo: every ping back at once, as a command-sized payload under the command publisher's QoS.
fn pong(port: u16) -> Result<()> {
    let session = options("peer", Some(port), None).open()?;
    let size = command_size()?;
    let publisher = session
        .declare_publisher("bench/pong")
        .congestion_control(CongestionControl::Drop)
        .priority(Priority::RealTime)
        .express(false)
        .wait()?;
    let _sub = session
        .declare_subscriber("bench/ping")
        .callback(move |s| {
            let bytes = s.payload().to_bytes();
            if bytes.len() >= 8 {
                let mut reply = vec![0u8; size];
                reply[..8].copy_from_slice(&bytes[..8]);
                let _ = publisher.put(reply).wait();
            }
        })
        .wait()?;
    wait_for_parent();
    Ok(())
}

/// The bridge under test: `pairs` pairs, connecting to or listening on `port`.
fn bridge(how: &str, port: u16, pairs: usize) -> Result<()> {
    let session = match how {
        "listen" => options("peer", None, Some(port)),
        _ => options("peer", Some(port), None),
    }
    .open()?;
    let per_pair = (0..pairs)
        .map(|i| {
            let p = pair(i);
            let robot = if bimanual() {
                teleglove_core::robot_source::RobotSource::Preset(format!("ar601/{}", p.robot.arm))
            } else {
                settings().robot
            };
            (p, PipelineSettings { robot, ..settings() })
        })
        .collect();
    let factory = teleglove_zenoh_bridge::world::pair_factory(per_pair);
    let cfg = BridgeConfig { pairs: (0..pairs).map(pair).collect(), ..BridgeConfig::default() };
    let bridge = Bridge::start(&session, cfg, &factory)?;
    wait_for_parent();
    // Where the bridge's time went, for the parent (one JSON line on stdout).
    let timings: Vec<_> = bridge.timings().into_iter().map(|(_, t)| t).collect();
    drop(bridge);
    println!("{}", serde_json::to_string(&timings)?);
    Ok(())
}

struct ChildNode {
    child: Child,
}

impl ChildNode {
    fn spawn(args: &[String]) -> Result<ChildNode> {
        let child =
            Command::new(std::env::current_exe()?).args(args).stdin(Stdio::piped()).stdout(Stdio::piped()).spawn()?;
        Ok(ChildNode { child })
    }

    /// Stops the child and returns what it printed.
    fn finish(mut self) -> String {
        self.stop();
        let mut out = String::new();
        if let Some(mut pipe) = self.child.stdout.take() {
            let _ = pipe.read_to_string(&mut out);
        }
        out
    }

    fn stop(&mut self) {
        drop(self.child.stdin.take());
        let deadline = Instant::now() + Duration::from_secs(10);
        while self.child.try_wait().ok().flatten().is_none() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// User plus system CPU time of the child so far, s.
    fn cpu_s(&self) -> Option<f64> {
        cpu_s(self.child.id())
    }
}

/// User plus system CPU time of process `pid` so far, s (/proc, in USER_HZ ticks of 10 ms).
fn cpu_s(pid: u32) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The fields after the command name (which is in parentheses and may hold spaces).
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: u64 = f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?;
    Some(ticks as f64 / 100.0)
}

impl Drop for ChildNode {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The bridge child's timings (one per pair), from its last stdout line.
fn timings(out: &str) -> Vec<TimingSummary> {
    out.lines().last().and_then(|l| serde_json::from_str::<Vec<serde_json::Value>>(l).ok()).map_or_else(Vec::new, |v| {
        v.iter()
            .map(|t| {
                let stage = |name: &str| StageSummary {
                    n: t[name]["n"].as_u64().unwrap_or(0),
                    mean_us: t[name]["mean_us"].as_f64().unwrap_or(0.0),
                    p50_us: t[name]["p50_us"].as_f64().unwrap_or(0.0),
                    p99_us: t[name]["p99_us"].as_f64().unwrap_or(0.0),
                };
                TimingSummary {
                    decode: stage("decode"),
                    push: stage("push"),
                    step: stage("step"),
                    encode: stage("encode"),
                    put: stage("put"),
                    frame_to_command: stage("frame_to_command"),
                }
            })
            .collect()
    })
}

/// One emulated operator's recording at the glove rate: what a glove and its tracker send (the glove emulator's
/// inertial glove, its raw IMU samples, which the bridge fuses; smooth random motion of the hand and every finger,
/// seeded by `glove`). The paper arm reaches about 95 % of the poses; the rest are solved as the closest
/// reachable pose, which costs the IK more, and the benchmark pays for that too.
fn recording(glove: usize, ticks: u64) -> Result<Vec<GloveSample>> {
    let cfg = EmulatorConfig {
        seconds: ticks as f64 / RATE_HZ as f64,
        rate_hz: RATE_HZ as f64,
        side: side(glove),
        ..EmulatorConfig::new(Scenario::Random, GloveKind::Inertial, glove as u64)
    };
    let (samples, _) = emulated_stream(cfg, FrameData::Sensors)?;
    if (samples.len() as u64) < ticks {
        return Err(format!("the emulator gave {} samples for {ticks} ticks", samples.len()).into());
    }
    Ok(samples)
}

/// Tick `k`'s glove frame on the wire, stamped (`sent_ns`) before it is encoded.
fn glove_payload(samples: &[GloveSample], k: u64, glove: usize) -> Vec<u8> {
    let frame = samples[k as usize].frame.clone();
    let side = match side(glove) {
        teleglove_glove_emulator::Side::Left => Side::Left,
        teleglove_glove_emulator::Side::Right => Side::Right,
    };
    wire::encode(&Message { sent_ns: wire::now_ns(), body: Body::Glove { frame, side } })
}

/// Tick `k`'s tracker pose on the wire (poses are numbered at their own rate).
fn pose_payload(samples: &[GloveSample], k: u64) -> Result<Vec<u8>> {
    let pose = samples[k as usize].pose.ok_or("the emulator gave a sample without a pose")?;
    let pose = TrackerPose { seq: k / POSE_EVERY, ..pose };
    Ok(wire::encode(&Message { sent_ns: wire::now_ns(), body: Body::Pose(pose) }))
}

fn declare(session: &zenoh::Session, key: String) -> Result<zenoh::pubsub::Publisher<'static>> {
    // The glove publisher's QoS (teleglove_zenoh_bridge::glove).
    session
        .declare_publisher(key)
        .congestion_control(CongestionControl::Block)
        .priority(Priority::RealTime)
        .express(false)
        .wait()
}

/// What a paced sender did.
struct Paced {
    /// Wall-clock time of each tick's first send, ns.
    tick_ns: Vec<u64>,
    /// Moments the sender itself woke more than 1 ms late (it is a probe too).
    stalls: Vec<Stall>,
    /// Wall time of the whole stream.
    elapsed: Duration,
}

/// Runs `send(tick, slot)` for `ticks` ticks of 1 ms, `slots` evenly spaced slots each, from one SCHED_FIFO
/// thread, catching up without sleeping when late.
fn paced(ticks: u64, slots: u32, send: impl FnMut(u64, u32) -> Result<()> + Send) -> Result<Paced> {
    std::thread::scope(|scope| {
        std::thread::Builder::new()
            .name("glove sender".into())
            .spawn_scoped(scope, move || paced_here(ticks, slots, send))?
            .join()
            .map_err(|_| "the sender thread panicked")?
    })
}

fn paced_here(ticks: u64, slots: u32, mut send: impl FnMut(u64, u32) -> Result<()>) -> Result<Paced> {
    // The same priority as the bridge's clock and the probes: a glove device keeps its own rate.
    let _ = set_realtime(DEFAULT_REALTIME_PRIORITY);
    let period = Duration::from_nanos(1_000_000_000 / RATE_HZ);
    let slot = period / slots;
    let mut out = Paced { tick_ns: Vec::with_capacity(ticks as usize), stalls: Vec::new(), elapsed: Duration::ZERO };
    let start = Instant::now() + Duration::from_millis(1);
    let mut behind = false;
    for k in 0..ticks {
        for s in 0..slots {
            let due = start + period * k as u32 + slot * s;
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
            let now = Instant::now();
            let wall = wire::now_ns();
            let late = now.saturating_duration_since(due);
            if late > STALL_THRESHOLD {
                // One stall per episode: the slots that catch up after it extend it until the sender is on time.
                match out.stalls.last_mut() {
                    Some(last) if behind => last.to_ns = wall,
                    _ => out.stalls.push(Stall { from_ns: wall.saturating_sub(late.as_nanos() as u64), to_ns: wall }),
                }
                behind = true;
            } else {
                behind = false;
            }
            if s == 0 {
                out.tick_ns.push(wall);
            }
            send(k, s)?;
        }
    }
    out.elapsed = start.elapsed();
    Ok(out)
}

/// Latency samples as (sent, received) wall-clock ns.
#[derive(Default, Clone)]
struct Samples(Vec<(u64, u64)>);

impl Samples {
    fn all(&self) -> Latencies {
        let mut l = Latencies::default();
        for &(a, b) in &self.0 {
            l.push(b.saturating_sub(a));
        }
        l
    }
    /// The samples whose flight does not overlap a stall window.
    fn outside(&self, w: &StallWindows) -> Latencies {
        let mut l = Latencies::default();
        for &(a, b) in self.0.iter().filter(|(a, b)| !w.overlaps(*a, *b)) {
            l.push(b.saturating_sub(a));
        }
        l
    }
    fn sent_after(&self, t_ns: u64) -> Samples {
        Samples(self.0.iter().copied().filter(|s| s.0 >= t_ns).collect())
    }
}

/// What one pair's commands looked like at the robot.
#[derive(Default)]
struct CommandLog {
    seq: SeqTracker,
    last_ns: u64,
    /// Commands missing before a received one: how many, and between which receive times (ns).
    gaps: Vec<(u64, u64, u64)>,
    last_glove: Option<u64>,
    /// For every glove sequence number, when the first command reflecting it arrived (wall-clock ns; 0: none did).
    reflected_ns: Vec<u64>,
    latency: Samples,
    /// Stretches longer than [`SILENCE_NS`] between two commands arriving (receive times, ns).
    silences: Vec<(u64, u64)>,
}

/// A robot without a command for longer than this was starved (ten control periods: the bridge skips steps when
/// it is that far behind).
const SILENCE_NS: u64 = 10_000_000;

impl CommandLog {
    fn observe(&mut self, now_ns: u64, c: &wire::Command) {
        let gap = self.seq.observe(c.seq);
        if gap > 0 {
            self.gaps.push((gap, self.last_ns, now_ns));
        }
        if self.last_ns > 0 && now_ns.saturating_sub(self.last_ns) > SILENCE_NS {
            self.silences.push((self.last_ns, now_ns));
        }
        self.last_ns = now_ns;
        // The first command that reflects a new frame.
        if self.last_glove != Some(c.glove_seq) && c.glove_sent_ns > 0 {
            self.latency.0.push((c.glove_sent_ns, now_ns));
            let i = c.glove_seq as usize;
            if self.reflected_ns.len() <= i {
                self.reflected_ns.resize(i + 1, 0);
            }
            self.reflected_ns[i] = now_ns;
        }
        self.last_glove = Some(c.glove_seq);
    }
}

/// Every pair's command log, keyed by pair index.
type CommandLogs = Arc<Mutex<HashMap<usize, CommandLog>>>;

/// Subscribes to every robot's commands (the robots' side).
/// The index of the pair whose command key is `key` (`teleglove/robot<i>/arm/command`, or with bimanual operators
/// `teleglove/body<n>/left|right/command`, the gloves `2n` and `2n + 1`).
fn pair_index(key: &str) -> Option<usize> {
    let mut parts = key.split('/').skip(1);
    let (robot, arm) = (parts.next()?, parts.next()?);
    if bimanual() {
        let n: usize = robot.strip_prefix("body")?.parse().ok()?;
        return match arm {
            "left" => Some(2 * n),
            "right" => Some(2 * n + 1),
            _ => None,
        };
    }
    (arm == "arm").then_some(())?;
    robot.strip_prefix("robot")?.parse().ok()
}

fn command_logs(session: &zenoh::Session) -> Result<(zenoh::pubsub::Subscriber<()>, CommandLogs)> {
    let logs: CommandLogs = Arc::default();
    let sink = logs.clone();
    let sub = session
        .declare_subscriber("teleglove/*/*/command")
        .callback(move |s| {
            let now = wire::now_ns();
            let Some(i) = pair_index(s.key_expr().as_str()) else { return };
            if let Ok(Message { body: Body::Command(c), .. }) =
                wire::decode_kind(&s.payload().to_bytes(), Kind::Command)
            {
                sink.lock().unwrap_or_else(|e| e.into_inner()).entry(i).or_default().observe(now, &c);
            }
        })
        .wait()?;
    Ok((sub, logs))
}

fn machine(probe: StallProbe, sender: &[Stall]) -> (StallSummary, StallWindows, Vec<Stall>) {
    let (summary, mut stalls) = probe.stop_with_stalls();
    stalls.extend_from_slice(sender);
    (summary, StallWindows::new(&stalls), stalls)
}

fn pct(l: &Latencies) -> String {
    let p = l.percentiles();
    format!("{:.0} | {:.0} | {:.0} | {:.0}", p.p50_us, p.p90_us, p.p99_us, p.max_us)
}

/// Part 1: raw ping-pong and glove → bridge → command, interleaved.
fn latency(session: &zenoh::Session, port: u16, seconds: f64) -> Result<()> {
    let pong_node = ChildNode::spawn(&["pong".into(), port.to_string()])?;
    let bridge_node = ChildNode::spawn(&["bridge".into(), "connect".into(), port.to_string(), "1".into()])?;
    let rtts = Arc::new(Mutex::new(Samples::default()));
    let sink = rtts.clone();
    let _pong_sub = session
        .declare_subscriber("bench/pong")
        .callback(move |s| {
            let now = wire::now_ns();
            let bytes = s.payload().to_bytes();
            if let Some(sent) = bytes.get(..8).and_then(|b| b.try_into().ok()).map(u64::from_le_bytes) {
                sink.lock().unwrap_or_else(|e| e.into_inner()).0.push((sent, now));
            }
        })
        .wait()?;
    let (commands_sub, logs) = command_logs(session)?;
    let ping = declare(session, "bench/ping".into())?;
    let p = pair(0);
    let glove = declare(session, p.operator.glove())?;
    let pose_pub = declare(session, p.operator.pose())?;
    std::thread::sleep(Duration::from_millis(1500));

    let ticks = WARMUP_TICKS + (seconds * RATE_HZ as f64) as u64;
    let samples = recording(0, ticks)?;
    let probe = StallProbe::start(Some(DEFAULT_REALTIME_PRIORITY));
    // Slots of 250 µs: a ping and a glove frame at 0 and 250 µs, in turns (even periods the ping first, odd
    // ones the frame: on this VM the first message after a quiet spell pays for waking idle CPUs and threads, so
    // neither path may always go first), and the pose (every tenth period) at 750 µs, away from both measured
    // round trips, as is the bridge's clock thread, which wakes half a period after each frame.
    let sent = paced(ticks, 4, |k, slot| {
        let ping_slot = (k % 2) as u32;
        match slot {
            0 | 1 if slot == ping_slot => {
                let stamp = wire::now_ns();
                let mut payload = glove_payload(&samples, k, 0);
                payload[..8].copy_from_slice(&stamp.to_le_bytes());
                ping.put(payload).wait()?;
            }
            0 | 1 => glove.put(glove_payload(&samples, k, 0)).wait()?,
            3 if k % POSE_EVERY == 0 => pose_pub.put(pose_payload(&samples, k)?).wait()?,
            _ => {}
        }
        Ok(())
    })?;
    std::thread::sleep(Duration::from_millis(300));
    let (summary, windows, _) = machine(probe, &sent.stalls);
    let bridge_out = bridge_node.finish();
    drop((pong_node, commands_sub));

    let after = sent.tick_ns.get(WARMUP_TICKS as usize).copied().unwrap_or(0);
    let end = sent.tick_ns.last().copied().unwrap_or(after) + 1_000_000;
    let raw = rtts.lock().unwrap_or_else(|e| e.into_inner()).sent_after(after);
    let through = logs.lock().unwrap_or_else(|e| e.into_inner()).remove(&0).map(|l| l.latency).unwrap_or_default();
    let through = through.sent_after(after);
    let (raw_all, raw_out) = (raw.all(), raw.outside(&windows));
    let (br_all, br_out) = (through.all(), through.outside(&windows));
    println!(
        "## Latency: raw Zenoh ping-pong against glove → bridge → command ({seconds} s at 1 kHz each, interleaved)\n"
    );
    println!("| path | sent | received | p50 µs | p90 µs | p99 µs | max µs | outside stall windows: n, p50 / p99 µs |");
    println!("|---|---|---|---|---|---|---|---|");
    let measured = ticks - WARMUP_TICKS;
    for (name, all, out) in
        [("raw Zenoh ping → pong", &raw_all, &raw_out), ("glove → bridge (pipeline) → command", &br_all, &br_out)]
    {
        let o = out.percentiles();
        println!("| {name} | {measured} | {} | {} | {}, {:.0} / {:.0} |", all.len(), pct(all), o.n, o.p50_us, o.p99_us);
    }
    let (a, b) = (raw_all.percentiles(), br_all.percentiles());
    let (ao, bo) = (raw_out.percentiles(), br_out.percentiles());
    println!(
        "\nthe bridge adds {:.0} µs at p50 (outside stall windows {:.0} µs); p99 through the bridge {:.0} µs, outside stall windows {:.0} µs",
        b.p50_us - a.p50_us,
        bo.p50_us - ao.p50_us,
        b.p99_us,
        bo.p99_us
    );
    println!(
        "machine meanwhile: {summary}; sender late > 1 ms {} times; stall windows {} covering {:.1} % of the run\n",
        sent.stalls.len(),
        windows.len(),
        100.0 * windows.covered(sent.tick_ns.first().copied().unwrap_or(0), end)
    );
    if let Some(t) = timings(&bridge_out).first() {
        println!("The bridge's own work (measured inside the bridge process, warm-up included):\n");
        println!("| stage | n | mean µs | p50 µs | p99 µs |");
        println!("|---|---|---|---|---|");
        for (name, s) in [
            ("verify + decode the frame", t.decode),
            ("pipeline: push the frame", t.push),
            ("pipeline: step", t.step),
            ("encode the command", t.encode),
            ("zenoh put of the command", t.put),
            ("frame arrival → command put done", t.frame_to_command),
        ] {
            println!("| {name} | {} | {:.1} | {:.0} | {:.0} |", s.n, s.mean_us, s.p50_us, s.p99_us);
        }
        println!();
    }
    Ok(())
}

/// One capacity run's verdict and figures.
struct Capacity {
    sent: u64,
    frames_lost: u64,
    commands_lost: u64,
    /// Of `commands_lost`, those dropped (Drop QoS) while a stall window was open.
    commands_lost_in_stalls: u64,
    /// Frames that no command reflected because a newer frame of the same glove went into the pipeline before
    /// the next control step (latest-sample semantics): sent in (or just before) a stall window, and outside.
    superseded_in_stalls: u64,
    superseded_outside: u64,
    missed_periods: u64,
    /// Robots left without a command for more than ten periods while the gloves streamed, outside stall windows.
    silences_outside: u64,
    /// The longest such stretch at any robot, inside stall windows or not, ms.
    longest_silence_ms: f64,
    all: Latencies,
    outside: Latencies,
    /// For the frames sent outside stall windows after the warm-up: from the frame's tick until the first command
    /// reflecting it or a newer frame of its glove reached the robot.
    freshness: Latencies,
    last_second_p50_us: f64,
    machine: StallSummary,
    windows_pct: f64,
    bridge_cpu_pct: Option<f64>,
    /// This process: the gloves' and the robots' sessions, the sender and the probes.
    gloves_robots_cpu_pct: Option<f64>,
    sender_stretch: f64,
    /// The bridge's own mean time from a frame's arrival to its command's put, µs.
    frame_to_command_us: f64,
    /// The bridge's mean time per stage over every pair, µs: decode, push, step, encode, put.
    stages_us: [f64; 5],
}

impl Capacity {
    /// No message lost, no backlog (see the module documentation).
    fn zero_loss(&self) -> bool {
        self.commands_lost == 0 && self.zero_loss_but_dropped_in_stalls()
    }

    /// The same, except commands dropped (Drop QoS) while the machine stalled.
    fn zero_loss_but_dropped_in_stalls(&self) -> bool {
        self.frames_lost == 0
            && self.commands_lost == self.commands_lost_in_stalls
            && self.silences_outside == 0
            && self.last_second_p50_us < 1000.0
            && !self.all.is_empty()
    }

    /// Zero loss, and outside stall windows every frame had a command of its own (none superseded).
    fn own_command_per_frame(&self) -> bool {
        self.zero_loss() && self.superseded_outside == 0
    }
}

/// Part 2: K gloves into one bridge.
fn capacity(gloves: usize, seconds: f64) -> Result<Capacity> {
    let port = std::net::TcpListener::bind("127.0.0.1:0")?.local_addr()?.port();
    let bridge_node = ChildNode::spawn(&["bridge".into(), "listen".into(), port.to_string(), gloves.to_string()])?;
    std::thread::sleep(Duration::from_millis(700));
    let robots = options("client", Some(port), None).open()?;
    let (commands_sub, logs) = command_logs(&robots)?;
    let mut sessions = Vec::new();
    let mut pubs = Vec::new();
    for i in 0..gloves {
        let s = options("client", Some(port), None).open()?;
        let p = pair(i);
        pubs.push((declare(&s, p.operator.glove())?, declare(&s, p.operator.pose())?));
        sessions.push(s);
    }
    let ticks = WARMUP_TICKS + (seconds * RATE_HZ as f64) as u64;
    let recordings = (0..gloves).map(|i| recording(i, ticks)).collect::<Result<Vec<_>>>()?;
    std::thread::sleep(Duration::from_millis(1500));

    let probe = StallProbe::start(Some(DEFAULT_REALTIME_PRIORITY));
    let (cpu0, own0) = (bridge_node.cpu_s(), cpu_s(std::process::id()));
    let sent = paced(ticks, 1, |k, _| {
        for (i, ((glove, pose_pub), samples)) in pubs.iter().zip(&recordings).enumerate() {
            // Poses staggered over the ten periods, so that their IK does not all fall on one.
            if k % POSE_EVERY == i as u64 % POSE_EVERY {
                pose_pub.put(pose_payload(samples, k)?).wait()?;
            }
            glove.put(glove_payload(samples, k, i)).wait()?;
        }
        Ok(())
    })?;
    let (cpu1, own1) = (bridge_node.cpu_s(), cpu_s(std::process::id()));
    std::thread::sleep(Duration::from_secs(1));
    let (machine, windows, _) = machine(probe, &sent.stalls);

    let mut out = Capacity {
        sent: ticks * gloves as u64,
        frames_lost: 0,
        commands_lost: 0,
        commands_lost_in_stalls: 0,
        superseded_in_stalls: 0,
        superseded_outside: 0,
        missed_periods: 0,
        silences_outside: 0,
        longest_silence_ms: 0.0,
        all: Latencies::default(),
        outside: Latencies::default(),
        freshness: Latencies::default(),
        last_second_p50_us: 0.0,
        machine,
        windows_pct: 0.0,
        bridge_cpu_pct: cpu0.zip(cpu1).map(|(a, b)| 100.0 * (b - a) / sent.elapsed.as_secs_f64()),
        gloves_robots_cpu_pct: own0.zip(own1).map(|(a, b)| 100.0 * (b - a) / sent.elapsed.as_secs_f64()),
        sender_stretch: sent.elapsed.as_secs_f64() / (ticks as f64 / RATE_HZ as f64),
        frame_to_command_us: 0.0,
        stages_us: [0.0; 5],
    };
    let first = sent.tick_ns.first().copied().unwrap_or(0);
    let last = sent.tick_ns.last().copied().unwrap_or(first);
    out.windows_pct = 100.0 * windows.covered(first, last + 1_000_000);
    let after = sent.tick_ns.get(WARMUP_TICKS as usize).copied().unwrap_or(first);
    let mut last_second = Samples::default();
    for i in 0..gloves {
        let replies = robots.get(pair(i).robot.status()).timeout(Duration::from_secs(5)).wait()?;
        let reply = replies.recv_timeout(Duration::from_secs(5))?.ok_or("no status reply")?;
        let sample = reply.result().map_err(|e| format!("status error: {e:?}"))?;
        let Body::Status(st) = wire::decode_kind(&sample.payload().to_bytes(), Kind::Status)?.body else {
            return Err("not a status".into());
        };
        let c = st.counters;
        out.frames_lost += ticks.saturating_sub(c.glove_frames) + c.glove_gaps + c.rejected;
        out.missed_periods += c.missed_periods;
        let logs = logs.lock().unwrap_or_else(|e| e.into_inner());
        let Some(log) = logs.get(&i) else {
            out.commands_lost += c.commands;
            out.frames_lost += ticks;
            continue;
        };
        out.commands_lost += log.seq.missing + log.seq.first.unwrap_or(0);
        out.commands_lost_in_stalls +=
            log.gaps.iter().filter(|(_, from, to)| windows.overlaps(*from, *to)).map(|g| g.0).sum::<u64>();
        for &(from, to) in log.silences.iter().filter(|(from, _)| (first..=last).contains(from)) {
            out.silences_outside += u64::from(!windows.overlaps(from, to));
            out.longest_silence_ms = out.longest_silence_ms.max((to - from) as f64 / 1e6);
        }
        let fates = FrameFates::of(&sent.tick_ns, &log.reflected_ns, &windows, WARMUP_TICKS as usize);
        out.frames_lost += fates.lost;
        out.superseded_in_stalls += fates.superseded_in_stalls;
        out.superseded_outside += fates.superseded_outside;
        out.freshness.extend(&fates.freshness);
        let measured = log.latency.sent_after(after);
        out.all.extend(&measured.all());
        out.outside.extend(&measured.outside(&windows));
        last_second.0.extend(log.latency.sent_after(last.saturating_sub(1_000_000_000)).0);
    }
    out.last_second_p50_us = last_second.outside(&windows).percentiles().p50_us;
    drop(commands_sub);
    let t = timings(&bridge_node.finish());
    let mean = |stage: fn(&TimingSummary) -> StageSummary| {
        t.iter().map(|t| stage(t).mean_us * stage(t).n as f64).sum::<f64>()
            / t.iter().map(|t| stage(t).n as f64).sum::<f64>().max(1.0)
    };
    out.frame_to_command_us = mean(|t| t.frame_to_command);
    out.stages_us = [mean(|t| t.decode), mean(|t| t.push), mean(|t| t.step), mean(|t| t.encode), mean(|t| t.put)];
    for s in sessions {
        let _ = s.close().wait();
    }
    let _ = robots.close().wait();
    Ok(out)
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("pong") => return pong(args[1].parse()?),
        Some("bridge") => return bridge(&args[1], args[2].parse()?, args[3].parse()?),
        _ => {}
    }
    let seconds: f64 = std::env::var("BENCH_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(5.0);
    println!("load average before: {}\n", load_average());
    if std::env::var("BENCH_SKIP_LATENCY").is_err() {
        let port = std::net::TcpListener::bind("127.0.0.1:0")?.local_addr()?.port();
        let session = options("peer", None, Some(port)).open()?;
        latency(&session, port, seconds)?;
        session.close().wait()?;
    }
    let per_operator = if bimanual() { 2 } else { 1 };
    if bimanual() {
        println!(
            "## Capacity: K bimanual operators (two gloves each, on the two arms of one ar601 body sharing one \
             collision world) at 1 kHz into one bridge ({seconds} s + 1 s warm-up each)\n"
        );
    } else {
        println!("## Capacity: K gloves at 1 kHz into one bridge ({seconds} s + 1 s warm-up each)\n");
    }
    println!(
        "| {} | frames sent | frames lost | commands lost (of them in stall windows) | frames superseded in stall windows / outside | periods skipped; robots without command > 10 ms outside stall windows (longest ms) | latency p50 / p99 µs | outside stall windows: p50 / p99 µs | freshness outside stall windows: p50 / p99 / max µs | last second p50 µs | bridge: CPU %, own work per frame µs | gloves + robots CPU % | probe: late > 1 ms / > 10 ms (max ms), steal ms | stall windows % of run | zero loss: strict / but commands dropped in stalls | own command per frame |",
        if bimanual() { "operators (gloves)" } else { "gloves" }
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let counts: Vec<usize> = std::env::var("BENCH_GLOVES")
        .ok()
        .map(|s| s.split(',').filter_map(|n| n.parse().ok()).collect())
        .unwrap_or_else(|| vec![1, 2, 5, 10, 20, 30]);
    // The largest K for which the verdict held at K and at every smaller K measured.
    let mut stages = Vec::new();
    let mut best = [0; 3];
    let mut holding = [true; 3];
    let yes = |b: bool| if b { "yes" } else { "**no**" };
    let cpu = |v: Option<f64>| v.map_or("?".into(), |v| format!("{v:.0}"));
    for k in counts {
        let c = capacity(k * per_operator, seconds)?;
        let (p, o, f) = (c.all.percentiles(), c.outside.percentiles(), c.freshness.percentiles());
        let m = &c.machine;
        let label = if bimanual() { format!("{k} ({})", 2 * k) } else { k.to_string() };
        println!(
            "| {label} | {} | {} | {} ({}) | {} / {} | {}; {} ({:.0}) | {:.0} / {:.0} | {:.0} / {:.0} | {:.0} / {:.0} / {:.0} | {:.0} | {}, {:.0} | {} | {} / {} ({:.0}), {} | {:.1} | {} / {} | {}{} |",
            c.sent,
            c.frames_lost,
            c.commands_lost,
            c.commands_lost_in_stalls,
            c.superseded_in_stalls,
            c.superseded_outside,
            c.missed_periods,
            c.silences_outside,
            c.longest_silence_ms,
            p.p50_us,
            p.p99_us,
            o.p50_us,
            o.p99_us,
            f.p50_us,
            f.p99_us,
            f.max_us,
            c.last_second_p50_us,
            cpu(c.bridge_cpu_pct),
            c.frame_to_command_us,
            cpu(c.gloves_robots_cpu_pct),
            m.late_1ms,
            m.late_10ms,
            m.max_late_ms,
            m.steal_ms.map_or("?".into(), |v| format!("{v:.0}")),
            c.windows_pct,
            yes(c.zero_loss()),
            yes(c.zero_loss_but_dropped_in_stalls()),
            yes(c.own_command_per_frame()),
            if c.sender_stretch > 1.02 {
                format!(" (sender took {:.0} % longer)", 100.0 * (c.sender_stretch - 1.0))
            } else {
                String::new()
            },
        );
        stages.push((k, c.stages_us));
        for (i, held) in
            [c.zero_loss(), c.zero_loss_but_dropped_in_stalls(), c.own_command_per_frame()].into_iter().enumerate()
        {
            holding[i] &= held;
            if holding[i] {
                best[i] = k;
            }
        }
    }
    println!("\nThe bridge's own work per stage (mean µs over every pair, warm-up included):\n");
    println!("| gloves | verify + decode | pipeline push | step | encode | put |");
    println!("|---|---|---|---|---|---|");
    for (k, s) in stages {
        println!("| {k} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |", s[0], s[1], s[2], s[3], s[4]);
    }
    println!(
        "\nlargest number of {} served with zero loss (and every smaller count too): {}; the same but for \
         commands dropped during machine stalls: {}; with zero loss and a command of its own for every frame outside \
         stall windows: {} (load average after: {})",
        if bimanual() { "bimanual operators (2 gloves of 1 kHz each)" } else { "1 kHz gloves" },
        best[0],
        best[1],
        best[2],
        load_average()
    );
    Ok(())
}
