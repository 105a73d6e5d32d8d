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
//! 3. Capacity: K gloves at 1 kHz into one bridge process (K pairs); zero loss means every frame reached its
//!    pair's pipeline (no gap, no queue overflow) and every pair kept its command rate. K grows until loss.
//!
//! Children are this same executable (`bench pong|bridge <port> [pairs]`); everything runs on loopback with
//! multicast scouting off. Output: a Markdown table for BENCHMARKS.md.

use std::{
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
    stats::Latencies,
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

/// Publishes `gloves` gloves at 1 kHz for `seconds` (poses every `pose_every` frames); returns frames sent per glove.
fn stream_gloves(session: &zenoh::Session, gloves: usize, seconds: f64, pose_every: u64) -> Result<u64> {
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
    for k in 0..n {
        pace(start, k, 1000.0);
        let t = k as f64 * 1e-3;
        for (glove, pose_pub) in &pubs {
            if k % pose_every == 0 {
                let msg = Message { sent_ns: wire::now_ns(), body: Body::Pose(pose(k / pose_every, t)) };
                pose_pub.put(wire::encode(&msg)).wait()?;
            }
            glove.put(glove_payload(k, t)).wait()?;
        }
    }
    Ok(n)
}

fn bridge_latency(session: &zenoh::Session, port: u16, seconds: f64) -> Result<Latencies> {
    let child = spawn(&["bridge".into(), port.to_string(), "1".into(), "1000".into()])?;
    let lat = Arc::new(Mutex::new((Latencies::default(), None::<u64>)));
    let sink = lat.clone();
    let _sub = session
        .declare_subscriber(pair(0).robot.command())
        .callback(move |s| {
            let now = wire::now_ns();
            if let Ok(Message { body: Body::Command(c), .. }) =
                wire::decode_kind(&s.payload().to_bytes(), Kind::Command)
            {
                let mut g = sink.lock().unwrap();
                // The first command that reflects a new frame; skip the first second (warm-up).
                if g.1 != Some(c.glove_seq) && c.glove_seq >= 1000 {
                    g.0.push(now.saturating_sub(c.glove_sent_ns));
                }
                g.1 = Some(c.glove_seq);
            }
        })
        .wait()?;
    std::thread::sleep(Duration::from_millis(500));
    stream_gloves(session, 1, seconds + 1.0, 1)?;
    std::thread::sleep(Duration::from_millis(200));
    stop(child);
    let out = lat.lock().unwrap().0.clone();
    Ok(out)
}

/// Runs K gloves into one bridge; returns (lost frames, pairs short of their command rate, worst pair's rate).
fn capacity(session: &zenoh::Session, port: u16, gloves: usize, seconds: f64) -> Result<(u64, usize, f64)> {
    let child = spawn(&["bridge".into(), port.to_string(), gloves.to_string(), "100".into()])?;
    std::thread::sleep(Duration::from_secs(1));
    let t0 = Instant::now();
    let sent = stream_gloves(session, gloves, seconds, 10)?;
    let elapsed = t0.elapsed().as_secs_f64() - 1.0;
    std::thread::sleep(Duration::from_millis(300));
    let mut lost = 0;
    let mut slow = 0;
    let mut worst_rate = f64::MAX;
    for i in 0..gloves {
        let replies = session.get(pair(i).robot.status()).timeout(Duration::from_secs(5)).wait()?;
        let reply = replies.recv_timeout(Duration::from_secs(5))?.ok_or("no status reply")?;
        let sample = reply.result().map_err(|e| format!("status error: {e:?}"))?;
        let Body::Status(st) = wire::decode_kind(&sample.payload().to_bytes(), Kind::Status)?.body else {
            return Err("not a status".into());
        };
        let c = st.counters;
        lost += sent.saturating_sub(c.glove_frames) + c.glove_gaps + c.rejected;
        // Commands are published from the first frame on: about `elapsed` seconds at 1 kHz.
        let rate = c.commands as f64 / elapsed.max(1e-3);
        worst_rate = worst_rate.min(rate);
        if rate < 990.0 {
            slow += 1;
        }
    }
    stop(child);
    Ok((lost, slow, worst_rate))
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("pong") => return pong(args[1].parse()?),
        Some("bridge") => return bridge(args[1].parse()?, args[2].parse()?, args[3].parse()?),
        _ => {}
    }
    let seconds: f64 = std::env::var("BENCH_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(5.0);
    let port = std::net::TcpListener::bind("127.0.0.1:0")?.local_addr()?.port();
    let session = options(None, Some(port)).open()?;
    let rtt = ping_pong(&session, port, seconds)?.percentiles();
    let through = bridge_latency(&session, port, seconds)?.percentiles();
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
        "\nbridge adds {:.0} µs at p50 and {:.0} µs at p99 over raw Zenoh\n",
        through.p50_us - rtt.p50_us,
        through.p99_us - rtt.p99_us
    );
    println!(
        "| gloves at 1 kHz into one bridge ({seconds} s) | frames lost | pairs below 990 commands/s | slowest pair, commands/s |"
    );
    println!("|---|---|---|---|");
    let counts: Vec<usize> = std::env::var("BENCH_GLOVES")
        .ok()
        .map(|s| s.split(',').filter_map(|n| n.parse().ok()).collect())
        .unwrap_or_else(|| vec![1, 5, 10, 20, 30, 40]);
    let mut best = 0;
    for k in counts {
        let (lost, slow, worst) = capacity(&session, port, k, seconds)?;
        println!("| {k} | {lost} | {slow} | {worst:.0} |");
        if lost == 0 && slow == 0 {
            best = k;
        } else {
            break;
        }
    }
    println!("\nlargest number of 1 kHz gloves served with zero loss: {best}");
    session.close().wait()?;
    Ok(())
}
