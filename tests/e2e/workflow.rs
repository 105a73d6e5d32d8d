//! The operator's workflow through the real binaries: the clutch (engage / disengage on the operator's key) and
//! the latched stop (`teleglove stop`, `teleglove stop --reset`), watched on the commands the bridge puts.

use std::{
    sync::{Arc, Mutex},
    time::{Duration, Instant},
};

use teleglove_core::robot::Robot;
use teleglove_zenoh_bridge::{
    keys::{OperatorHand, RobotArm},
    wire::{self, Body, EngageInput, EngageState, Kind},
    zenoh::{self, Wait},
};

use crate::nodes::{Node, args, free_port};
use crate::zenoh::{client_session, net, pair_counters, robot, with};

/// One command as the test saw it: when (since the test's start), positions and velocities.
#[derive(Debug, Clone)]
struct Seen {
    at: Duration,
    pos: Vec<f64>,
    vel: Vec<f64>,
}

fn status(session: &zenoh::Session, arm: &RobotArm) -> wire::StatusReport {
    let replies = session.get(arm.status()).timeout(Duration::from_secs(5)).wait().unwrap();
    let reply = replies.recv_timeout(Duration::from_secs(5)).unwrap().expect("a status reply");
    let msg = wire::decode_kind(&reply.result().unwrap().payload().to_bytes(), Kind::Status).unwrap();
    let Body::Status(s) = msg.body else { unreachable!() };
    s
}

fn engage(session: &zenoh::Session, hand: &OperatorHand, seq: u64, engaged: bool) {
    let payload = wire::encode(&wire::Message {
        sent_ns: wire::now_ns(),
        body: Body::Engage(EngageInput { seq, t: seq as f64, engaged }),
    });
    session.put(hand.engage(), payload).congestion_control(zenoh::qos::CongestionControl::Block).wait().unwrap();
}

/// The commands the bridge puts for `arm`, as the test sees them (time since `start`), while the subscriber lives.
fn watch_commands(
    session: &zenoh::Session,
    arm: &RobotArm,
    start: Instant,
) -> (Arc<Mutex<Vec<Seen>>>, zenoh::pubsub::Subscriber<()>) {
    let seen = Arc::new(Mutex::new(Vec::<Seen>::new()));
    let sink = seen.clone();
    let sub = session
        .declare_subscriber(arm.command())
        .callback(move |sample| {
            if let Ok(wire::Message { body: Body::Command(c), .. }) =
                wire::decode_kind(&sample.payload().to_bytes(), Kind::Command)
            {
                sink.lock().unwrap().push(Seen { at: start.elapsed(), pos: c.positions, vel: c.velocities });
            }
        })
        .wait()
        .unwrap();
    (seen, sub)
}

/// The commands seen in `[from, to)` (test time).
fn window(seen: &Mutex<Vec<Seen>>, from: Duration, to: Duration) -> Vec<Seen> {
    seen.lock().unwrap().iter().filter(|s| s.at >= from && s.at < to).cloned().collect()
}

/// The largest change of the first `n` joints over `rows`, rad.
fn spread(rows: &[Seen], n: usize) -> f64 {
    let Some(first) = rows.first() else { return f64::INFINITY };
    rows.iter().flat_map(|r| r.pos[..n].iter().zip(&first.pos[..n]).map(|(a, b)| (a - b).abs())).fold(0.0, f64::max)
}

/// The latency stages of a live bridge's status: present, finite, each cumulative stage at least the one before
/// it (p50 and p99), over the same frames; with a robot, its receive time is the last stage.
fn check_latency(l: &wire::LatencyReport, robot: bool) {
    eprintln!("latency per stage: {l}");
    // One machine, one clock: a frame counts as untrusted only when it came more than 1 s after it was sent, which
    // a loaded machine does (a load of 16 on 2 cores delayed 173 of 251 frames so); the others are measured.
    assert!(l.window > 100 && l.untrusted_sent < u64::from(l.window), "{l:?}");
    let stages = l.stages();
    let n = stages[0].1.n;
    assert!(n > 10, "{l:?}");
    let mut previous = (0.0, 0.0);
    for (name, s) in if robot { &stages[..] } else { &stages[..4] } {
        assert_eq!(s.n, n, "{name}: every stage over the same frames: {l:?}");
        assert!(s.p50_us.is_finite() && s.p99_us.is_finite() && s.p50_us <= s.p99_us, "{name}: {l:?}");
        assert!(s.p50_us >= previous.0 && s.p99_us >= previous.1, "{name} before the previous stage: {l:?}");
        previous = (s.p50_us, s.p99_us);
    }
    // The network alone takes some time, and the whole way stays under a second on one machine.
    assert!(l.received.p50_us > 0.0 && previous.1 < 1e6, "{l:?}");
    assert_eq!(l.robot_received.n > 0, robot, "{l:?}");
}

/// A latency report as the demo's JSON summary writes it.
fn latency_from_json(v: &serde_json::Value) -> wire::LatencyReport {
    let stage = |name: &str| {
        let s = &v[name];
        let f = |k: &str| s[k].as_f64().unwrap_or_else(|| panic!("{name}.{k} in {v}"));
        wire::StageLatency { n: f("n") as u32, p50_us: f("p50_us"), p99_us: f("p99_us") }
    };
    wire::LatencyReport {
        window: v["window"].as_u64().unwrap() as u32,
        received: stage("received"),
        fused: stage("fused"),
        planned: stage("planned"),
        command_put: stage("command_put"),
        robot_received: stage("robot_received"),
        in_bridge: stage("in_bridge"),
        untrusted_sent: v["untrusted_sent"].as_u64().unwrap(),
    }
}

fn sleep_until(start: Instant, at: Duration) {
    if let Some(d) = (start + at).checked_duration_since(Instant::now()) {
        std::thread::sleep(d);
    }
}

/// Disengaged, the arm holds while the operator's hand moves on; re-engaged, it continues from where it stands;
/// `teleglove stop` latches a stop that holds every joint and refuses the glove, and `--reset` releases it into
/// the disengaged state. The simulated robot sees no command outside the limits throughout.
#[test]
fn clutch_and_latched_stop_through_the_binaries() {
    let _serial = crate::nodes::one_at_a_time();
    let port = free_port();
    let router = Node::spawn("router", &with(args(&["router"]), net("router", &[], &[port])));
    std::thread::sleep(Duration::from_millis(500));
    let client = || net("client", &[port], &[]);
    let pair = "frank/right=clutch/arm";
    let bridge = Node::spawn("bridge", &with(args(&["bridge", "--pair", pair, "--rt-priority", "0"]), client()));
    let robot_node = Node::spawn("robot", &robot("clutch", client()));
    let session = client_session(port);
    let hand = OperatorHand::new("frank", "right").unwrap();
    let arm = RobotArm::new("clutch", "arm").unwrap();
    let start = Instant::now();
    let (seen, _sub) = watch_commands(&session, &arm, start);
    std::thread::sleep(Duration::from_secs(1));
    let glove = Node::spawn(
        "glove",
        &with(
            args(&[
                "emulate",
                "--publish",
                "--operator",
                "frank",
                "--hand",
                "right",
                "--data",
                "fingertips",
                "--scenario",
                "reach-grasp",
                "--seconds",
                "9",
                "--seed",
                "3",
            ]),
            client(),
        ),
    );
    let n_arm = Robot::preset("paper").unwrap().arm.joint_names().len();
    let s = |x: f64| Duration::from_secs_f64(x);
    // Tracking first.
    sleep_until(start, s(3.0));
    assert_eq!(status(&session, &arm).engage, EngageState::Engaged);
    let tracking = window(&seen, s(2.0), s(3.0));
    assert!(tracking.len() > 500, "{} commands", tracking.len());
    assert!(spread(&tracking, n_arm) > 0.01, "the arm follows the reaching hand");
    check_latency(&status(&session, &arm).latency, true);

    // Disengaged: the arm comes to rest and holds while the hand reaches on.
    engage(&session, &hand, 1, false);
    std::thread::sleep(Duration::from_millis(200));
    let st = status(&session, &arm);
    assert_eq!(st.engage, EngageState::Disengaged, "{st:?}");
    assert!(st.message.contains("disengaged"), "{st:?}");
    sleep_until(start, s(5.0));
    let held = window(&seen, s(4.0), s(5.0));
    assert!(held.len() > 500, "commands go on while disengaged: {}", held.len());
    assert!(spread(&held, n_arm) < 1e-9, "the arm holds: {} rad", spread(&held, n_arm));

    // Re-engaged: continues from where it stands (the tool moves at the hand's pace, no rush).
    engage(&session, &hand, 2, true);
    let engaged_at = start.elapsed();
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(status(&session, &arm).engage, EngageState::Engaged);
    let chain = Robot::preset("paper").unwrap().arm;
    let after = window(&seen, engaged_at, engaged_at + s(0.2));
    let tool = |r: &Seen| chain.fk(&r.pos[..n_arm]).translation.vector;
    let moved = after.iter().map(|r| (tool(r) - tool(&after[0])).norm()).fold(0.0, f64::max);
    // The emulated hand reaches at up to about 0.5 m/s: 0.1 m in 200 ms bounds what the mapped hand does.
    eprintln!("the tool moved {moved:.4} m in the 200 ms after the re-engage");
    assert!(moved < 0.1, "the tool moved {moved} m in the 200 ms after the re-engage");

    // The latched stop, through `teleglove stop`: confirmed, every joint at rest and held, the glove refused.
    sleep_until(start, s(6.0));
    let stop = Node::spawn("stop", &with(args(&["stop", "--arm", "clutch/arm", "--by", "e2e"]), client()));
    let stop = stop.wait_json(Duration::from_secs(10));
    assert_eq!(stop["state"], "stopped", "{stop}");
    eprintln!("teleglove stop: {stop}");
    let stopped_at = start.elapsed();
    let rejected_before = status(&session, &arm).counters.rejected;
    sleep_until(start, stopped_at + s(1.5));
    let stopped = window(&seen, stopped_at + s(0.5), stopped_at + s(1.5));
    let n_all = stopped.first().map_or(0, |r| r.pos.len());
    assert!(stopped.len() > 500, "commands go on to hold the arm: {}", stopped.len());
    assert!(spread(&stopped, n_all) < 1e-9, "every joint holds: {} rad", spread(&stopped, n_all));
    assert!(stopped.iter().all(|r| r.vel.iter().all(|v| *v == 0.0)));
    let st = status(&session, &arm);
    assert_eq!(st.engage, EngageState::Stopped, "{st:?}");
    assert!(st.counters.rejected > rejected_before + 50, "glove frames refused: {st:?}");
    // An engage does not release it.
    engage(&session, &hand, 3, true);
    std::thread::sleep(Duration::from_millis(200));
    assert_eq!(status(&session, &arm).engage, EngageState::Stopped);

    // `--reset` on the same key: disengaged (the next engage re-anchors).
    let reset = Node::spawn("reset", &with(args(&["stop", "--arm", "clutch/arm", "--reset"]), client()));
    let reset = reset.wait_json(Duration::from_secs(10));
    assert_eq!(reset["state"], "disengaged", "{reset}");
    engage(&session, &hand, 4, true);
    std::thread::sleep(Duration::from_millis(200));
    assert_eq!(status(&session, &arm).engage, EngageState::Engaged);

    let _ = glove.wait_json(Duration::from_secs(30));
    let bridge = bridge.interrupt();
    let robot = robot_node.interrupt();
    drop(router);
    assert_eq!(robot["limit_violations"], 0, "{robot}");
    assert!(pair_counters(&bridge, pair)["commands"].as_u64().unwrap() > 5000, "{bridge}");
}

/// `teleglove demo --stop-at 2`: the latched stop two seconds into the stream brings every joint to rest within
/// the stopping time its limits give, holds it to the end, and shows in the plot.
#[test]
fn the_demo_shows_a_latched_stop() {
    let _serial = crate::nodes::one_at_a_time();
    let out = std::env::temp_dir().join(format!("teleglove-e2e-demo-stop-{}", std::process::id()));
    let demo = Node::spawn(
        "demo",
        &args(&[
            "demo",
            "--seconds",
            "4",
            "--stop-at",
            "2",
            "--data",
            "fingertips",
            "--rt-priority",
            "0",
            "--json",
            "--out",
            out.to_str().unwrap(),
        ]),
    );
    let summary = demo.wait_json(Duration::from_secs(60));
    let stop = &summary["stop"];
    eprintln!("demo --stop-at: {stop}");
    let t = stop["t_s"].as_f64().unwrap();
    assert!((1.8..2.6).contains(&t), "{stop}");
    let to_rest = stop["to_rest_ms"].as_f64().expect("at rest");
    assert!(to_rest < 600.0, "{stop}");
    assert!(stop["held_commands"].as_u64().unwrap() > 1000, "{stop}");
    assert_eq!(stop["moved_after_rest_rad"].as_f64(), Some(0.0), "{stop}");
    assert_eq!(summary["limit_violations"], 0);
    assert!(summary["bridge"]["rejected"].as_u64().unwrap() > 100, "the glove refused after the stop");
    let svg = std::fs::read_to_string(out.join("demo.svg")).unwrap();
    assert!(svg.contains("latched stop"), "the plot shows the stop");
    // The summary's latency per stage, from the bridge's window (the frames before the stop).
    let stages: wire::LatencyReport = latency_from_json(&summary["stages"]);
    check_latency(&stages, true);
    let _ = std::fs::remove_dir_all(out);
}

/// The saved calibration end to end: `emulate --with-calibration` writes a recording, `calibrate` fits one file
/// for alice, `plan --calibration` plans with it (and gives the same rows as the online fit it replaces, fitted on
/// the same poses), a file of another version or for another robot is refused with a clear error, and
/// `bridge --calibration` starts with it.
#[test]
fn a_saved_calibration_drives_plan_and_bridge() {
    let _serial = crate::nodes::one_at_a_time();
    let dir = std::env::temp_dir().join(format!("teleglove-e2e-calibration-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let rec = dir.join("rec");
    let path = |p: &std::path::Path| p.to_str().unwrap().to_owned();
    let run = |a: &[String]| {
        let out = std::process::Command::new(crate::nodes::teleglove()).args(a).output().expect("teleglove runs");
        (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
    };
    let emulate =
        args(&["emulate", "--scenario", "reach-grasp", "--glove", "bend", "--seconds", "2", "--with-calibration"]);
    let (ok, err) = run(&with(emulate, args(&["--out", &path(&rec)])));
    assert!(ok, "{err}");
    let alice = dir.join("alice.json");
    let (ok, err) =
        run(&args(&["calibrate", "--recording", &path(&rec), "--operator", "alice", "--out", &path(&alice)]));
    assert!(ok, "{err}");
    let saved: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&alice).unwrap()).unwrap();
    assert_eq!(saved["version"], 1);
    assert_eq!((saved["operator"].as_str(), saved["robot"].as_str()), (Some("alice"), Some("paper")));
    assert!(saved["bend"].is_object(), "a bend glove's file holds its polynomials: {saved}");

    let sensors = path(&rec.join("sensors.csv"));
    let plan = |extra: &[&str], out: &str| {
        let mut a = args(&["plan", "--glove", &sensors, "--out", &path(&dir.join(out))]);
        a.extend(args(extra));
        run(&a)
    };
    let (ok, err) = plan(&["--calibration", &path(&alice)], "saved.csv");
    assert!(ok, "{err}");
    let (ok, err) = plan(&[], "online.csv");
    assert!(ok, "{err}");
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
    assert_eq!(read("saved.csv"), read("online.csv"), "the file holds exactly what the online fit finds");

    // Another version, another robot: clear errors.
    let mut other = saved.clone();
    other["version"] = 2.into();
    std::fs::write(dir.join("v2.json"), other.to_string()).unwrap();
    let (ok, err) = plan(&["--calibration", &path(&dir.join("v2.json"))], "x.csv");
    assert!(!ok && err.contains("format version 2, this build reads version 1"), "{err}");
    let (ok, err) = plan(&["--calibration", &path(&alice), "--robot", "panda"], "x.csv");
    assert!(!ok && err.contains("is for robot \"paper\", not \"panda\""), "{err}");

    let port = free_port();
    let bridge = Node::spawn(
        "bridge",
        &with(
            args(&["bridge", "--calibration", &path(&alice), "--rt-priority", "0", "--seconds", "1"]),
            net("peer", &[], &[port]),
        ),
    );
    let summary = bridge.wait_json(Duration::from_secs(30));
    assert_eq!(summary["node"], "bridge", "{summary}");
    let (ok, err) = run(&args(&["bridge", "--calibration", &path(&dir.join("v2.json")), "--seconds", "1"]));
    assert!(!ok && err.contains("format version 2"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Record and replay: the demo's recording, replayed into a fresh bridge in lockstep (stepping by the frames'
/// sensor time, not the wall clock), gives that bridge every glove frame and pose the demo's bridge got, in order
/// (no gap, nothing refused), and its commands, row by row from the trajectory it publishes, are the rows
/// `plan --glove session.mcap` writes from the same recording (to 1e-9; in fact to the bit). The replayed frames
/// carry the demo's original `sent_ns`, seconds old: the status flags every one of them and gives no latency from
/// them. `plan --glove session.mcap` also gives, to the last digit, the rows of `plan` over the emulator's CSV of
/// the same operator.
#[test]
fn a_recorded_demo_replays_into_a_fresh_bridge() {
    let _serial = crate::nodes::one_at_a_time();
    let dir = std::env::temp_dir().join(format!("teleglove-e2e-replay-{}", std::process::id()));
    let demo = Node::spawn(
        "demo",
        &args(&["demo", "--seconds", "2", "--rt-priority", "0", "--json", "--out", dir.to_str().unwrap()]),
    );
    let demo = demo.wait_json(Duration::from_secs(60));
    let recorded = dir.join("session.mcap");
    let port = free_port();
    let pair = "alice/right=paper/arm";
    let bridge = Node::spawn(
        "bridge",
        &with(args(&["bridge", "--pair", pair, "--rt-priority", "0", "--lockstep"]), net("peer", &[], &[port])),
    );
    let session = client_session_peer(port);
    let arm = RobotArm::new("paper", "arm").unwrap();
    let rows: Arc<Mutex<Vec<PlanRow>>> = Arc::default();
    let _sub = {
        let rows = rows.clone();
        session
            .declare_subscriber(arm.trajectory())
            .callback(move |sample| {
                if let Ok(wire::Message { body: Body::Trajectory(c), .. }) =
                    wire::decode_kind(&sample.payload().to_bytes(), Kind::Trajectory)
                {
                    let n = c.n_joints as usize;
                    let mut rows = rows.lock().unwrap();
                    for r in 0..c.positions.len() / n {
                        let at = |v: &[f64]| v[r * n..(r + 1) * n].to_vec();
                        let t = c.t0 + r as f64 * c.dt;
                        rows.push((t, at(&c.positions), at(&c.velocities), at(&c.accelerations)));
                    }
                }
            })
            .wait()
            .unwrap()
    };
    std::thread::sleep(Duration::from_millis(500));
    let replay = Node::spawn(
        "replay",
        &with(args(&["replay", recorded.to_str().unwrap(), "--speed", "1"]), net("peer", &[port], &[])),
    );
    let replay = replay.wait_json(Duration::from_secs(60));
    std::thread::sleep(Duration::from_millis(300));
    let st = status(&session, &arm);
    let bridge = bridge.interrupt();
    std::thread::sleep(Duration::from_millis(300));
    let c = pair_counters(&bridge, pair);
    let keys = &replay["keys"];
    assert_eq!(c["glove_frames"], keys["teleglove/alice/right/glove"], "{c} {replay}");
    assert_eq!(c["poses"], keys["teleglove/alice/right/pose"], "{c} {replay}");
    assert_eq!(c["glove_frames"], demo["bridge"]["glove_frames"], "as many frames as the demo's bridge got");
    assert_eq!(
        (c["glove_gaps"].as_u64(), c["bad_messages"].as_u64(), c["rejected"].as_u64()),
        (Some(0), Some(0), Some(0))
    );
    assert_eq!(replay["refused"], 0);
    // Replayed: every frame's sent time is the demo's, not a latency on this clock.
    eprintln!("replay latency: {}", st.latency);
    let frames = c["glove_frames"].as_u64().unwrap();
    // Every frame a command reflects: all but the last, which in lockstep waits for a next frame to be stepped.
    assert_eq!(st.latency.untrusted_sent, frames - 1, "{:?}", st.latency);
    assert_eq!((st.latency.received.n, st.latency.robot_received.n), (0, 0), "{:?}", st.latency);
    assert!(st.latency.in_bridge.n > 0 && st.latency.in_bridge.p50_us.is_finite(), "{:?}", st.latency);

    let run = |a: &[String]| {
        let out = std::process::Command::new(crate::nodes::teleglove()).args(a).output().expect("teleglove runs");
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    };
    let p = |f: &str| dir.join(f).to_str().unwrap().to_owned();
    // The same pipeline as the bridge's: the nominal mapping (no online fit), the bridge's stale timeout and input
    // period (1/100 s, not the recording's median 0.010000000000000009 s: that one ulp, 3.5e-18 rad at row 66,
    // grows to 3e-8 rad by 1.05 s and then, through a plan decision, to 2.8 rad/s² in the accelerations).
    run(&args(&[
        "plan",
        "--glove",
        &p("session.mcap"),
        "--calibrate-s",
        "0",
        "--stale-timeout",
        "0.25",
        "--input-rate",
        "100",
        "--out",
        &p("lockstep-plan.csv"),
    ]));
    let planned = read_plan(&dir.join("lockstep-plan.csv"));
    let rows = std::mem::take(&mut *rows.lock().unwrap());
    assert!(rows.len() + 1 >= (frames as usize - 1) * 10, "{} rows for {frames} frames", rows.len());
    let mut worst = 0.0f64;
    for (k, (t, pos, vel, acc)) in rows.iter().enumerate() {
        // The bridge's first row is plan's row 1 (plan's row 0 is the initial state).
        let (pt, ppos, pvel, pacc) = &planned[k + 1];
        // (The chunk's rows are at t0 + r·dt, the plan's at k·dt: equal to rounding.)
        assert!((t - pt).abs() < 1e-12, "row {k}: control time {t} s against {pt} s");
        for (what, a, b) in [("pos", pos, ppos), ("vel", vel, pvel), ("acc", acc, pacc)] {
            let d = a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
            if d > 0.0 && worst == 0.0 {
                eprintln!("first difference: row {k} (t = {t} s), {what}: {d:e}");
            }
            if d > 1e-9 && worst <= 1e-9 {
                eprintln!("first difference above 1e-9: row {k} (t = {t} s), {what}: {d:e}");
            }
            worst = worst.max(d);
        }
    }
    eprintln!("lockstep replay against plan: {} rows, largest difference {worst:e}", rows.len());
    assert!(worst <= 1e-9, "the replayed commands differ from plan's by {worst}");

    // `plan --glove session.mcap` plans from the recording: the same rows as from the emulator's CSV of the same
    // operator (the demo's defaults: reach-grasp, inertial glove, seed 0, 100 Hz, 2 s), to the last digit.
    run(&args(&["emulate", "--scenario", "reach-grasp", "--glove", "inertial", "--seconds", "2", "--out", &p("rec")]));
    run(&args(&["plan", "--glove", &p("session.mcap"), "--out", &p("from-mcap.csv")]));
    run(&args(&["plan", "--glove", &p("rec/sensors.csv"), "--out", &p("from-csv.csv")]));
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
    let (mcap_rows, csv_rows) = (read("from-mcap.csv"), read("from-csv.csv"));
    assert!(mcap_rows.lines().count() > 2000, "{} rows", mcap_rows.lines().count());
    assert!(mcap_rows == csv_rows, "plan from the recording differs from plan from the CSV");
    let _ = std::fs::remove_dir_all(dir);
}

/// One trajectory row: time (s), every joint's position (rad), velocity (rad/s) and acceleration (rad/s²).
type PlanRow = (f64, Vec<f64>, Vec<f64>, Vec<f64>);

/// The rows of a `teleglove plan` CSV.
fn read_plan(path: &std::path::Path) -> Vec<PlanRow> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip(1)
        .map(|line| {
            let cells: Vec<&str> = line.split(',').collect();
            let v: Vec<f64> = cells[1..cells.len() - 1].iter().map(|c| c.parse().unwrap()).collect();
            let pick = |k: usize| v.iter().skip(k).step_by(3).copied().collect::<Vec<f64>>();
            (cells[0].parse().unwrap(), pick(0), pick(1), pick(2))
        })
        .collect()
}

/// A peer session connecting to `port` (the bridge listens there as a peer).
fn client_session_peer(port: u16) -> zenoh::Session {
    let opts = teleglove_zenoh_bridge::SessionOptions {
        mode: Some("peer".into()),
        connect: vec![format!("tcp/127.0.0.1:{port}")],
        no_multicast_scouting: true,
        ..Default::default()
    };
    opts.open().unwrap()
}

/// The fist gesture through the real bridge (`--fist-gesture 0.5`, for gloves without a button): a fist held
/// 0.5 s disengages (the arm holds while disengaged), an open hand changes nothing, the next fist engages again.
#[test]
fn a_fist_toggles_the_clutch_through_the_binaries() {
    use teleglove_core::frame::{GloveData, GloveFrame, TrackerPose};
    use teleglove_core::pipeline::calibration::{
        NOMINAL_HAND_ORIENTATION, NOMINAL_OPERATOR_ARM_M, NOMINAL_OPERATOR_SHOULDER,
    };
    let _serial = crate::nodes::one_at_a_time();
    let port = free_port();
    let router = Node::spawn("router", &with(args(&["router"]), net("router", &[], &[port])));
    std::thread::sleep(Duration::from_millis(500));
    let client = || net("client", &[port], &[]);
    let pair = "frank/right=fist/arm";
    let bridge_args = args(&["bridge", "--pair", pair, "--rt-priority", "0", "--fist-gesture", "0.5"]);
    let bridge = Node::spawn("bridge", &with(bridge_args, client()));
    let robot_node = Node::spawn("robot", &robot("fist", client()));
    let session = client_session(port);
    let hand = OperatorHand::new("frank", "right").unwrap();
    let arm = RobotArm::new("fist", "arm").unwrap();
    let start = Instant::now();
    let (seen, _sub) = watch_commands(&session, &arm, start);
    std::thread::sleep(Duration::from_secs(1));
    // The glove at 100 Hz from 1 s: open 1 s, fist 1 s (disengages 0.5 s into it), open 1 s, fist 1 s (engages),
    // open 0.5 s; the hand still at the nominal reference, so only the gesture changes anything.
    let fist = |t: f64| (1.0..2.0).contains(&t) || (3.0..4.0).contains(&t);
    let publisher = {
        let session = session.clone();
        let (glove_key, pose_key) = (hand.glove(), hand.pose());
        std::thread::spawn(move || {
            let s = NOMINAL_OPERATOR_SHOULDER;
            for k in 0..450u64 {
                let t = k as f64 * 0.01;
                sleep_until(start, Duration::from_secs_f64(1.0 + t));
                let flex = if fist(t) { 1.4 } else { 0.1 };
                let frame = GloveFrame { seq: k + 1, t, data: GloveData::Joints { angles: [[flex; 3]; 5] } };
                let pose = TrackerPose {
                    seq: k + 1,
                    t,
                    position: [s[0] + 0.8 * NOMINAL_OPERATOR_ARM_M, s[1], s[2] - 0.05],
                    orientation: NOMINAL_HAND_ORIENTATION,
                };
                let put = |key: &str, body: Body| {
                    let payload = wire::encode(&wire::Message { sent_ns: wire::now_ns(), body });
                    session.put(key, payload).wait().unwrap();
                };
                put(pose_key.as_str(), Body::Pose(pose));
                put(glove_key.as_str(), Body::Glove { frame, side: wire::Side::Right });
            }
        })
    };
    let s = |x: f64| Duration::from_secs_f64(1.0 + x);
    sleep_until(start, s(0.9));
    assert_eq!(status(&session, &arm).engage, EngageState::Engaged, "engaged before any fist");
    sleep_until(start, s(1.9));
    let st = status(&session, &arm);
    assert_eq!(st.engage, EngageState::Disengaged, "a fist held 0.5 s disengages: {st:?}");
    sleep_until(start, s(2.9));
    assert_eq!(status(&session, &arm).engage, EngageState::Disengaged, "opening the hand changes nothing");
    let n_arm = Robot::preset("paper").unwrap().arm.joint_names().len();
    let held = window(&seen, s(2.2), s(2.9));
    assert!(held.len() > 300, "commands go on while disengaged: {}", held.len());
    assert!(spread(&held, n_arm) < 1e-9, "the arm holds: {} rad", spread(&held, n_arm));
    sleep_until(start, s(3.9));
    assert_eq!(status(&session, &arm).engage, EngageState::Engaged, "the next fist engages again");
    publisher.join().unwrap();
    let bridge = bridge.interrupt();
    let robot = robot_node.interrupt();
    drop(router);
    assert_eq!(robot["limit_violations"], 0, "{robot}");
    assert!(pair_counters(&bridge, pair)["commands"].as_u64().unwrap() > 2000, "{bridge}");
}
