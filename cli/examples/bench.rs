//! The Zenoh node benchmark, one command:
//!
//! ```sh
//! cargo run --release -p teleglove --example bench
//! ```
//!
//! 1. Raw Zenoh ping-pong: this process publishes a glove-sized payload at 1 kHz, a `pong` child process echoes it;
//!    round trip time (two hops between two processes).
//! 2. Glove-to-command through the bridge: this process publishes glove frames at 1 kHz, a `bridge` child process
//!    runs the pipeline (1 kHz control) and publishes commands; latency from the frame's publication to the first
//!    command reflecting it (also two hops between two processes, plus the pipeline).
//! 3. Capacity: K gloves at 1 kHz (tracker poses at 100 Hz) into one bridge process (K pairs, 1 kHz control).
//!    Served with zero loss means, for every pair: every glove frame reached the pipeline (the bridge's counters:
//!    frames received = frames sent, no sequence gap, none refused), no control period went without its command
//!    (`missed_periods` = 0), every command published reached this process (no gap in the command sequence
//!    numbers), and every glove frame has a command reflecting it (its `glove_seq`). The sender must also keep
//!    its own schedule (otherwise the row is marked invalid). K grows until one of these fails.
//!
//! Children are this same executable (`bench pong|bridge <port> [pairs]`); everything runs on loopback with
//! multicast scouting off. Output: a Markdown table for BENCHMARKS.md.

use std::{
    collections::HashMap,
    io::Read,
    process::{Child, Command, Stdio},
    sync::{Arc, Mutex},
    time::{Duration, Instant},
};

use teleglove_core::frame::{GloveData, GloveFrame, TrackerPose};
use teleglove_zenoh_bridge::{
    SessionOptions,
    bridge::{Bridge, BridgeConfig},
    controller::PipelineSettings,
    keys::{OperatorHand, Pair, RobotArm},
    stats::{Latencies, StallProbe},
    wire::{self, Body, Kind, Message, Side},
    zenoh::{
        self, Wait,
        qos::{CongestionControl, Priority},
    },
};

type Result<T> = std::result::Result<T, Box<dyn std::error::Error + Send + Sync>>;

fn options(connect: Option<u16>, listen: Option<u16>) -> SessionOptions {
    SessionOptions {
        mode: Some("peer".into()),
        connect: connect.map(|p| vec![format!("tcp/127.0.0.1:{p}")]).unwrap_or_default(),
        listen: listen.map(|p| vec![format!("tcp/127.0.0.1:{p}")]).unwrap_or_default(),
        no_multicast_scouting: true,
        ..Default::default()
    }
}

fn pair(i: usize) -> Pair {
    Pair {
        operator: OperatorHand::new(&format!("op{i}"), "right").unwrap(),
        robot: RobotArm::new(&format!("robot{i}"), "arm").unwrap(),
    }
}

/// Blocks until the parent closes our stdin.
fn wait_for_parent() {
    let mut buf = [0u8; 64];
    while std::io::stdin().read(&mut buf).map(|n| n > 0).unwrap_or(false) {}
}

fn pong(port: u16) -> Result<()> {
    let session = options(Some(port), None).open()?;
    let publisher = session
        .declare_publisher("bench/pong")
        .congestion_control(CongestionControl::Block)
        .priority(Priority::RealTime)
        .express(true)
        .wait()?;
    let _sub = session
        .declare_subscriber("bench/ping")
        .callback(move |s| {
            let _ = publisher.put(s.payload().clone()).wait();
        })
        .wait()?;
    wait_for_parent();
    Ok(())
}

fn bridge(port: u16, pairs: usize, input_rate_hz: f64) -> Result<()> {
    let session = options(Some(port), None).open()?;
    let settings = PipelineSettings { input_rate_hz, ..PipelineSettings::default() };
    let factory = settings.factory();
    let cfg = BridgeConfig { pairs: (0..pairs).map(pair).collect(), ..BridgeConfig::default() };
    let bridge = Bridge::start(&session, cfg, &factory)?;
    wait_for_parent();
    drop(bridge);
    Ok(())
}

fn spawn(args: &[String]) -> Result<Child> {
    Ok(Command::new(std::env::current_exe()?).args(args).stdin(Stdio::piped()).spawn()?)
}

fn stop(mut child: Child) {
    drop(child.stdin.take());
    let deadline = Instant::now() + Duration::from_secs(10);
    while child.try_wait().ok().flatten().is_none() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
}

fn fingertips_frame(seq: u64, t: f64) -> GloveFrame {
    // A slow open-close of every finger: fingertip on an arc in the finger plane.
    let a = 0.6 + 0.5 * (t * 2.0).sin();
    let mut tips = [[0.0; 3]; 5];
    let bases = [[0.02, 0.03, 0.03], [0.0, 0.09, 0.025], [0.0, 0.095, 0.0], [0.0, 0.09, -0.02], [0.0, 0.08, -0.04]];
    for (tip, base) in tips.iter_mut().zip(bases) {
        *tip = [base[0] + 0.06 * a.sin(), base[1] + 0.06 * a.cos(), base[2]];
    }
    GloveFrame { seq, t, data: GloveData::Fingertips { tips } }
}

fn pose(seq: u64, t: f64) -> TrackerPose {
    TrackerPose {
        seq,
        t,
        position: [0.35 + 0.05 * (t * 1.5).sin(), -0.2, -0.1 + 0.05 * (t * 1.5).cos()],
        orientation: [1.0, 0.0, 0.0, 0.0],
    }
}

fn glove_payload(seq: u64, t: f64) -> Vec<u8> {
    wire::encode(&Message {
        sent_ns: wire::now_ns(),
        body: Body::Glove { frame: fingertips_frame(seq, t), side: Side::Right },
    })
}

/// Sleeps until `start + k / rate`.
fn pace(start: Instant, k: u64, rate_hz: f64) {
    let due = start + Duration::from_secs_f64(k as f64 / rate_hz);
    let now = Instant::now();
    if due > now {
        std::thread::sleep(due - now);
    }
}

fn ping_pong(session: &zenoh::Session, port: u16, seconds: f64) -> Result<Latencies> {
    let child = spawn(&["pong".into(), port.to_string()])?;
    let rtts = Arc::new(Mutex::new(Latencies::default()));
    let sink = rtts.clone();
    let _sub = session
        .declare_subscriber("bench/pong")
        .callback(move |s| {
            let now = wire::now_ns();
            let bytes = s.payload().to_bytes();
            let sent = u64::from_le_bytes(bytes[..8].try_into().unwrap());
            if sent > 0 {
                sink.lock().unwrap().push(now - sent);
            }
        })
        .wait()?;
    let publisher = session
        .declare_publisher("bench/ping")
        .congestion_control(CongestionControl::Block)
        .priority(Priority::RealTime)
        .express(true)
        .wait()?;
    std::thread::sleep(Duration::from_secs(1));
    let size = glove_payload(0, 0.0).len();
    let n = (seconds * 1000.0) as u64;
    let warmup = 500;
    let start = Instant::now();
    for k in 0..n + warmup {
        pace(start, k, 1000.0);
        let mut payload = vec![0u8; size];
        let stamp = if k >= warmup { wire::now_ns() } else { 0 };
        payload[..8].copy_from_slice(&stamp.to_le_bytes());
        publisher.put(payload).wait()?;
    }
    std::thread::sleep(Duration::from_millis(200));
    stop(child);
    let out = rtts.lock().unwrap().clone();
    Ok(out)
}

/// What a glove stream did: frames sent per glove, the sender's largest lateness against its schedule.
struct Sent {
    frames: u64,
    max_late: Duration,
}

/// Publishes `gloves` gloves at 1 kHz for `seconds` (poses every `pose_every` frames, sent before the frame).
fn stream_gloves(session: &zenoh::Session, gloves: usize, seconds: f64, pose_every: u64) -> Result<Sent> {
    let mut pubs = Vec::new();
    for i in 0..gloves {
        let p = pair(i);
        let declare = |key: String| {
            session
                .declare_publisher(key)
                .congestion_control(CongestionControl::Block)
                .priority(Priority::RealTime)
                .express(true)
                .wait()
        };
        pubs.push((declare(p.operator.glove())?, declare(p.operator.pose())?));
    }
    std::thread::sleep(Duration::from_secs(1));
    let n = (seconds * 1000.0) as u64;
    let start = Instant::now();
    let mut max_late = Duration::ZERO;
    for k in 0..n {
        pace(start, k, 1000.0);
        max_late = max_late.max(Instant::now().saturating_duration_since(start + Duration::from_micros(k * 1000)));
        let t = k as f64 * 1e-3;
        for (glove, pose_pub) in &pubs {
            if k % pose_every == 0 {
                let msg = Message { sent_ns: wire::now_ns(), body: Body::Pose(pose(k / pose_every, t)) };
                pose_pub.put(wire::encode(&msg)).wait()?;
            }
            glove.put(glove_payload(k, t)).wait()?;
        }
    }
    Ok(Sent { frames: n, max_late })
}

/// What one pair's commands looked like at this end.
#[derive(Default)]
struct CommandLog {
    received: u64,
    last_seq: Option<u64>,
    seq_gaps: u64,
    last_glove: Option<u64>,
    /// Glove sequence numbers some command reflected.
    reflected: Vec<bool>,
    latency: Latencies,
}

impl CommandLog {
    fn observe(&mut self, now_ns: u64, c: &wire::Command, warmup: u64) {
        self.received += 1;
        if let Some(last) = self.last_seq
            && c.seq > last + 1
        {
            self.seq_gaps += c.seq - last - 1;
        }
        self.last_seq = Some(c.seq);
        // The first command that reflects a new frame.
        if self.last_glove != Some(c.glove_seq) && c.glove_sent_ns > 0 {
            if c.glove_seq >= warmup {
                self.latency.push(now_ns.saturating_sub(c.glove_sent_ns));
            }
            let i = c.glove_seq as usize;
            if self.reflected.len() <= i {
                self.reflected.resize(i + 1, false);
            }
            self.reflected[i] = true;
        }
        self.last_glove = Some(c.glove_seq);
    }
}

/// Every pair's command log, keyed by pair index.
type CommandLogs = Arc<Mutex<HashMap<usize, CommandLog>>>;

/// Subscribes to every robot's commands.
fn command_logs(session: &zenoh::Session, warmup: u64) -> Result<(zenoh::pubsub::Subscriber<()>, CommandLogs)> {
    let logs: CommandLogs = Arc::default();
    let sink = logs.clone();
    let sub = session
        .declare_subscriber("teleglove/*/arm/command")
        .callback(move |s| {
            let now = wire::now_ns();
            let Some(i) = s.key_expr().as_str().split('/').nth(1).and_then(|r| r.strip_prefix("robot")) else { return };
            let Ok(i) = i.parse::<usize>() else { return };
            if let Ok(Message { body: Body::Command(c), .. }) =
                wire::decode_kind(&s.payload().to_bytes(), Kind::Command)
            {
                sink.lock().unwrap().entry(i).or_default().observe(now, &c, warmup);
            }
        })
        .wait()?;
    Ok((sub, logs))
}

fn bridge_latency(session: &zenoh::Session, port: u16, seconds: f64) -> Result<Latencies> {
    let child = spawn(&["bridge".into(), port.to_string(), "1".into(), "1000".into()])?;
    // Skip the first second (warm-up).
    let (sub, logs) = command_logs(session, 1000)?;
    std::thread::sleep(Duration::from_millis(500));
    stream_gloves(session, 1, seconds + 1.0, 1)?;
    std::thread::sleep(Duration::from_millis(200));
    stop(child);
    drop(sub);
    let out = logs.lock().unwrap().remove(&0).map(|l| l.latency).unwrap_or_default();
    Ok(out)
}

/// One capacity run.
struct Capacity {
    /// Frames the bridge did not take (not received, gaps, refused), all pairs.
    frames_lost: u64,
    /// Control periods without a command (the bridge's count), all pairs.
    missed_periods: u64,
    /// Commands published but not received here, all pairs.
    commands_lost: u64,
    /// Glove frames no command reflected, all pairs.
    unreflected: u64,
    latency: Latencies,
    /// The worst pair's commands per second of streaming.
    worst_rate: f64,
    sender_max_late: Duration,
}

/// Runs K gloves into one bridge.
fn capacity(session: &zenoh::Session, port: u16, gloves: usize, seconds: f64) -> Result<Capacity> {
    let child = spawn(&["bridge".into(), port.to_string(), gloves.to_string(), "100".into()])?;
    let (sub, logs) = command_logs(session, 0)?;
    std::thread::sleep(Duration::from_secs(1));
    let sent = stream_gloves(session, gloves, seconds, 10)?;
    std::thread::sleep(Duration::from_millis(300));
    let mut out = Capacity {
        frames_lost: 0,
        missed_periods: 0,
        commands_lost: 0,
        unreflected: 0,
        latency: Latencies::default(),
        worst_rate: f64::MAX,
        sender_max_late: sent.max_late,
    };
    for i in 0..gloves {
        let replies = session.get(pair(i).robot.status()).timeout(Duration::from_secs(5)).wait()?;
        let reply = replies.recv_timeout(Duration::from_secs(5))?.ok_or("no status reply")?;
        let sample = reply.result().map_err(|e| format!("status error: {e:?}"))?;
        let Body::Status(st) = wire::decode_kind(&sample.payload().to_bytes(), Kind::Status)?.body else {
            return Err("not a status".into());
        };
        let c = st.counters;
        out.frames_lost += sent.frames.saturating_sub(c.glove_frames) + c.glove_gaps + c.rejected;
        out.missed_periods += c.missed_periods;
        let logs = logs.lock().unwrap();
        let log = logs.get(&i);
        let received = log.map_or(0, |l| l.received);
        // Commands still flow after the stream (the pipeline holds its last target): compare with what the
        // bridge had published when it answered, less what may still have been in flight.
        out.commands_lost += c.commands.saturating_sub(received + 5) + log.map_or(0, |l| l.seq_gaps);
        out.unreflected += (0..sent.frames as usize)
            .filter(|&j| !log.is_some_and(|l| l.reflected.get(j).copied().unwrap_or(false)))
            .count() as u64;
        if let Some(l) = log {
            out.latency.extend(&l.latency);
        }
        out.worst_rate = out.worst_rate.min(c.commands as f64 / (seconds + 0.3));
    }
    stop(child);
    drop(sub);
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
        Some("bridge") => return bridge(args[1].parse()?, args[2].parse()?, args[3].parse()?),
        _ => {}
    }
    let seconds: f64 = std::env::var("BENCH_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(5.0);
    println!("load average before: {}", load_average());
    let port = std::net::TcpListener::bind("127.0.0.1:0")?.local_addr()?.port();
    let session = options(None, Some(port)).open()?;
    // What the machine allows a real-time 1 kHz thread meanwhile (the bridge's clock runs at the same priority).
    let probe = StallProbe::start(Some(teleglove_zenoh_bridge::bridge::DEFAULT_REALTIME_PRIORITY));
    let rtt = ping_pong(&session, port, seconds)?.percentiles();
    let through = bridge_latency(&session, port, seconds)?.percentiles();
    let machine = probe.stop();
    println!("| path (1 kHz, {seconds} s, separate processes, loopback) | p50 µs | p90 µs | p99 µs | max µs | n |");
    println!("|---|---|---|---|---|---|");
    println!(
        "| raw Zenoh ping-pong round trip | {:.0} | {:.0} | {:.0} | {:.0} | {} |",
        rtt.p50_us, rtt.p90_us, rtt.p99_us, rtt.max_us, rtt.n
    );
    println!(
        "| glove → bridge (pipeline) → command | {:.0} | {:.0} | {:.0} | {:.0} | {} |",
        through.p50_us, through.p90_us, through.p99_us, through.max_us, through.n
    );
    println!(
        "\nbridge adds {:.0} µs at p50 and {:.0} µs at p99 over raw Zenoh (load average {})\n",
        through.p50_us - rtt.p50_us,
        through.p99_us - rtt.p99_us,
        load_average()
    );
    println!("machine during the latency runs: {machine}\n");
    println!(
        "| gloves at 1 kHz into one bridge ({seconds} s) | frames lost | periods without command | commands lost | frames without command | slowest pair, commands/s | latency p50 / p99 µs | sender late max ms | probe wake-ups > 10 ms late |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let counts: Vec<usize> = std::env::var("BENCH_GLOVES")
        .ok()
        .map(|s| s.split(',').filter_map(|n| n.parse().ok()).collect())
        .unwrap_or_else(|| vec![1, 5, 10, 20, 30, 40]);
    let mut best = 0;
    for k in counts {
        let probe = StallProbe::start(Some(teleglove_zenoh_bridge::bridge::DEFAULT_REALTIME_PRIORITY));
        let c = capacity(&session, port, k, seconds)?;
        let machine = probe.stop();
        let p = c.latency.percentiles();
        // A sender that fell behind its own schedule did not offer the full load.
        let sender_ok = c.sender_max_late < Duration::from_millis(50);
        println!(
            "| {k} | {} | {} | {} | {} | {:.0} | {:.0} / {:.0} | {:.1}{} | {} (max {:.0} ms) |",
            c.frames_lost,
            c.missed_periods,
            c.commands_lost,
            c.unreflected,
            c.worst_rate,
            p.p50_us,
            p.p99_us,
            c.sender_max_late.as_secs_f64() * 1e3,
            if sender_ok { "" } else { " (sender fell behind: invalid)" },
            machine.late_10ms,
            machine.max_late_ms
        );
        if c.frames_lost == 0 && c.missed_periods == 0 && c.commands_lost == 0 && c.unreflected == 0 && sender_ok {
            best = k;
        } else {
            break;
        }
    }
    println!("\nlargest number of 1 kHz gloves served with zero loss: {best} (load average after: {})", load_average());
    session.close().wait()?;
    Ok(())
}
