//! Multi-process tests of the Zenoh nodes on loopback: every node is a separate `teleglove` process.
//!
//! The binary is built before the tests (`cargo xtask test` does it), never by them: `TELEGLOVE_BIN`, or the
//! debug build in the target directory (cargo does not export `CARGO_BIN_EXE_*` across packages). Every test uses its own OS-assigned loopback ports, multicast
//! scouting off, bounded waits, and reads each node's final JSON line from its stdout after a SIGINT.

use std::{
    path::PathBuf,
    sync::{
        Arc,
        atomic::{AtomicU64, Ordering},
    },
    time::{Duration, Instant},
};

use crate::nodes::{Node, args, free_port};
use teleglove_zenoh_bridge::{
    keys::{OperatorHand, RobotArm},
    wire::{self, Body, Kind},
    zenoh::{self, Wait},
};

fn endpoint(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

pub(crate) fn net(mode: &str, connect: &[u16], listen: &[u16]) -> Vec<String> {
    let mut v = args(&["-m", mode, "--no-multicast-scouting"]);
    for p in connect {
        v.extend(["-e".into(), endpoint(*p)]);
    }
    for p in listen {
        v.extend(["-l".into(), endpoint(*p)]);
    }
    v
}

pub(crate) fn with(mut a: Vec<String>, b: Vec<String>) -> Vec<String> {
    a.extend(b);
    a
}

fn emulate(operator: &str, hand: &str, seconds: f64, seed: u64, net: Vec<String>) -> Vec<String> {
    with(
        args(&[
            "emulate",
            "--publish",
            "--operator",
            operator,
            "--hand",
            hand,
            "--data",
            "fingertips",
            "--scenario",
            "open-close",
            "--seconds",
            &seconds.to_string(),
            "--seed",
            &seed.to_string(),
        ]),
        net,
    )
}

pub(crate) fn robot(name: &str, net: Vec<String>) -> Vec<String> {
    with(args(&["robot", "--name", name, "--arm", "arm"]), net)
}

pub(crate) fn pair_counters(bridge: &serde_json::Value, pair: &str) -> serde_json::Value {
    bridge["pairs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["pair"] == pair)
        .unwrap_or_else(|| panic!("no {pair} in {bridge}"))["counters"]
        .clone()
}

pub(crate) fn client_session(port: u16) -> zenoh::Session {
    let opts = teleglove_zenoh_bridge::SessionOptions {
        mode: Some("client".into()),
        connect: vec![endpoint(port)],
        no_multicast_scouting: true,
        ..Default::default()
    };
    opts.open().unwrap()
}

/// Checks one pair end to end from the nodes' reports.
#[track_caller]
fn check_pair(bridge: &serde_json::Value, robot: &serde_json::Value, emulator: &serde_json::Value, pair: &str) {
    let c = pair_counters(bridge, pair);
    let sent = emulator["frames"].as_u64().unwrap();
    assert!(sent > 0, "{emulator}");
    assert_eq!(c["glove_frames"].as_u64().unwrap(), sent, "{pair}: frames lost between the glove and the bridge: {c}");
    assert_eq!(c["glove_gaps"], 0, "{c}");
    assert_eq!(c["bad_messages"], 0, "{c}");
    let commands = robot["commands"].as_u64().unwrap();
    assert!(commands > sent, "{pair}: the robot got {commands} commands for {sent} frames: {robot}");
    assert_eq!(robot["limit_violations"], 0, "{robot}");
    assert_eq!(robot["bad_messages"], 0, "{robot}");
}

#[test]
fn two_operators_two_robots_through_a_router() {
    let _serial = crate::nodes::one_at_a_time();
    let port = free_port();
    let router = Node::spawn("router", &with(args(&["router"]), net("router", &[], &[port])));
    std::thread::sleep(Duration::from_millis(500));
    let client = || net("client", &[port], &[]);
    let bridge = Node::spawn(
        "bridge",
        &with(args(&["bridge", "--pair", "alice/right=r1/arm", "--pair", "bob/left=r2/arm"]), client()),
    );
    let robot1 = Node::spawn("robot r1", &robot("r1", client()));
    let robot2 = Node::spawn("robot r2", &robot("r2", client()));
    let out = std::env::temp_dir().join(format!("teleglove-e2e-router-{port}.mcap"));
    let recorder = Node::spawn("recorder", &with(args(&["record", "--out", out.to_str().unwrap()]), client()));
    std::thread::sleep(Duration::from_secs(1));
    let alice = Node::spawn("glove alice", &emulate("alice", "right", 3.0, 1, client()));
    let bob = Node::spawn("glove bob", &emulate("bob", "left", 3.0, 2, client()));
    let alice = alice.wait_json(Duration::from_secs(30));
    let bob = bob.wait_json(Duration::from_secs(30));
    std::thread::sleep(Duration::from_millis(500));
    let bridge = bridge.interrupt();
    let (r1, r2) = (robot1.interrupt(), robot2.interrupt());
    let rec = recorder.interrupt();
    drop(router);
    check_pair(&bridge, &r1, &alice, "alice/right=r1/arm");
    check_pair(&bridge, &r2, &bob, "bob/left=r2/arm");
    for key in [
        "teleglove/alice/right/glove",
        "teleglove/bob/left/glove",
        "teleglove/r1/arm/command",
        "teleglove/r2/arm/state",
    ] {
        let k = &rec["keys"][key];
        assert!(k["messages"].as_u64().unwrap_or(0) > 0, "{key} not recorded: {rec}");
    }
    assert_eq!(rec["keys"]["teleglove/alice/right/glove"]["messages"], alice["frames"], "{rec}");
    // Streams that block (glove, pose, trajectory, status, calibration) lose nothing; commands and robot state are
    // latest-value streams (Drop) whose losses under load are counted, not hidden.
    for (key, k) in rec["keys"].as_object().unwrap() {
        if !(key.ends_with("/command") || key.ends_with("/state")) {
            assert_eq!(k["missing"], 0, "{key}: {rec}");
        }
    }
    let _ = std::fs::remove_file(out);
}

#[test]
fn peer_to_peer_without_multicast_scouting() {
    let _serial = crate::nodes::one_at_a_time();
    let port = free_port();
    let bridge =
        Node::spawn("bridge", &with(args(&["bridge", "--pair", "carol/right=p2p/arm"]), net("peer", &[], &[port])));
    std::thread::sleep(Duration::from_millis(500));
    let robot = Node::spawn("robot", &robot("p2p", net("peer", &[port], &[])));
    std::thread::sleep(Duration::from_millis(500));
    let glove = Node::spawn("glove", &emulate("carol", "right", 2.0, 3, net("peer", &[port], &[])));
    let glove = glove.wait_json(Duration::from_secs(30));
    std::thread::sleep(Duration::from_millis(300));
    let bridge = bridge.interrupt();
    let robot = robot.interrupt();
    check_pair(&bridge, &robot, &glove, "carol/right=p2p/arm");
}

#[test]
fn nodes_survive_a_router_restart() {
    let _serial = crate::nodes::one_at_a_time();
    let port = free_port();
    let spawn_router = || Node::spawn("router", &with(args(&["router"]), net("router", &[], &[port])));
    let mut router = spawn_router();
    std::thread::sleep(Duration::from_millis(500));
    let client = || net("client", &[port], &[]);
    let mut bridge = Node::spawn("bridge", &with(args(&["bridge", "--pair", "dave/right=phoenix/arm"]), client()));
    let mut robot = Node::spawn("robot", &robot("phoenix", client()));
    let mut glove = Node::spawn("glove", &emulate("dave", "right", 9.0, 4, client()));
    // Our own observer: commands seen on the robot's key, through the router.
    let session = client_session(port);
    let seen = Arc::new(AtomicU64::new(0));
    let counter = seen.clone();
    let _sub = session
        .declare_subscriber(RobotArm::new("phoenix", "arm").unwrap().command())
        .callback(move |_| {
            counter.fetch_add(1, Ordering::Relaxed);
        })
        .wait()
        .unwrap();
    std::thread::sleep(Duration::from_secs(2));
    let before = seen.load(Ordering::Relaxed);
    assert!(before > 0, "no command before the restart");
    router.signal("-KILL");
    router.wait();
    std::thread::sleep(Duration::from_secs(1));
    for n in [&mut bridge, &mut robot, &mut glove] {
        assert!(n.is_running(), "{} died with the router", n.name());
    }
    router = spawn_router();
    // Reconnection retries back off up to 4 s: wait (bounded) until commands flow again.
    let restarted = seen.load(Ordering::Relaxed);
    let deadline = Instant::now() + Duration::from_secs(8);
    while seen.load(Ordering::Relaxed) < restarted + 100 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(100));
    }
    let after = seen.load(Ordering::Relaxed) - restarted;
    assert!(after >= 100, "data did not resume after the router restart ({after} commands)");
    let glove = glove.wait_json(Duration::from_secs(30));
    let bridge = bridge.interrupt();
    let robot = robot.interrupt();
    drop(router);
    assert!(glove["frames"].as_u64().unwrap() > 0);
    assert_eq!(robot["limit_violations"], 0, "{robot}");
    assert!(pair_counters(&bridge, "dave/right=phoenix/arm")["commands"].as_u64().unwrap() > 0);
}

#[test]
fn bad_payloads_are_counted_and_dropped_while_serving() {
    let _serial = crate::nodes::one_at_a_time();
    let port = free_port();
    let router = Node::spawn("router", &with(args(&["router"]), net("router", &[], &[port])));
    std::thread::sleep(Duration::from_millis(500));
    let client = || net("client", &[port], &[]);
    let bridge = Node::spawn("bridge", &with(args(&["bridge", "--pair", "eve/right=bad/arm"]), client()));
    let robot = Node::spawn("robot", &robot("bad", client()));
    let out = std::env::temp_dir().join(format!("teleglove-e2e-bad-{port}.mcap"));
    let recorder = Node::spawn("recorder", &with(args(&["record", "--out", out.to_str().unwrap()]), client()));
    let session = client_session(port);
    std::thread::sleep(Duration::from_secs(1));

    // For every subscribed key: random bytes, a truncated valid message, and a valid message of the wrong kind.
    let source = OperatorHand::new("eve", "right").unwrap();
    let arm = RobotArm::new("bad", "arm").unwrap();
    let valid_status = wire::encode(&wire::Message {
        sent_ns: 1,
        body: Body::Status(wire::StatusReport { node: "intruder".into(), ..Default::default() }),
    });
    let valid_glove = wire::encode(&wire::Message {
        sent_ns: 1,
        body: Body::Glove {
            frame: teleglove_core::frame::GloveFrame {
                seq: 1,
                t: 0.0,
                data: teleglove_core::frame::GloveData::Joints { angles: [[0.1; 3]; 5] },
            },
            side: wire::Side::Right,
        },
    });
    let mut x: u64 = 0x2545_f491_4f6c_dd1d;
    let mut random = |len: usize| -> Vec<u8> {
        (0..len)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x as u8
            })
            .collect()
    };
    let bridge_keys = [source.glove(), source.pose(), source.calibration()];
    let per_key = 30;
    for key in bridge_keys.iter().chain([&arm.command()]) {
        for i in 0..per_key {
            let payload = match i % 3 {
                0 => random(1 + i * 7),
                1 => valid_glove[..valid_glove.len() / 2 + i % 5].to_vec(),
                _ => {
                    // Wrong schema for this key: a Status where a glove, pose, calibration or command belongs;
                    // on the glove key, a glove frame would be right, so send the Status there as well.
                    valid_status.clone()
                }
            };
            session.put(key.as_str(), payload).congestion_control(zenoh::qos::CongestionControl::Block).wait().unwrap();
        }
    }
    std::thread::sleep(Duration::from_millis(500));
    // The bridge still answers its status queryable ...
    let replies = session.get(arm.status()).timeout(Duration::from_secs(5)).wait().unwrap();
    let reply = replies.recv_timeout(Duration::from_secs(5)).unwrap().expect("a status reply");
    let status = wire::decode_kind(&reply.result().unwrap().payload().to_bytes(), Kind::Status).unwrap();
    let Body::Status(status) = status.body else { unreachable!() };
    assert_eq!(status.counters.bad_messages, (bridge_keys.len() * per_key) as u64, "{status:?}");
    // ... and still serves a glove.
    let glove = Node::spawn("glove", &emulate("eve", "right", 2.0, 5, client()));
    let glove = glove.wait_json(Duration::from_secs(30));
    std::thread::sleep(Duration::from_millis(300));
    let bridge = bridge.interrupt();
    let robot = robot.interrupt();
    let rec = recorder.interrupt();
    drop(router);
    let c = pair_counters(&bridge, "eve/right=bad/arm");
    assert_eq!(c["bad_messages"], (bridge_keys.len() * per_key) as u64, "{c}");
    assert_eq!(c["glove_frames"], glove["frames"], "{c}");
    assert_eq!(robot["bad_messages"], per_key as u64, "{robot}");
    assert!(robot["commands"].as_u64().unwrap() > 0, "{robot}");
    assert_eq!(robot["limit_violations"], 0, "{robot}");
    // The recorder drops what does not verify (random and truncated), and records the well-formed Status.
    let expected_invalid = (bridge_keys.len() + 1) * (per_key - per_key / 3);
    assert_eq!(rec["invalid"], expected_invalid as u64, "{rec}");
    let _ = std::fs::remove_file(out);
}

#[test]
fn example_configs_load() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "json5") {
            let opts = teleglove_zenoh_bridge::SessionOptions { config: Some(path.clone()), ..Default::default() };
            opts.to_config().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            n += 1;
        }
    }
    assert!(n >= 4, "expected the example configs in {}", dir.display());
}
