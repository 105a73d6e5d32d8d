//! The ROS 2 profile against an independent CDR implementation.
//!
//! This test renders seeded cases (message fields, our CDR bytes, keys, attachments) into the committed
//! `tests/python/data/ros2_golden.json` and fails when the file drifts (`UPDATE_EXPECT=1` rewrites it).
//! `tests/python/test_ros2.py` then decodes every case's bytes with the `rosbags` package, compares the fields,
//! re-encodes the fields with `rosbags` and compares the bytes, and recomputes the type hashes.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use teleglove_zenoh_bridge::ros2::{
    Attachment, Distro, Duration, Header, JointState, JointTrajectory, JointTrajectoryPoint, PlannedPoint,
    Ros2Controller, Ros2Output, Ros2Profile, Ros2Topics, RosType, Time, keys::TYPE_HASHES, rmw_zenoh_key, ros2dds_key,
};

const GOLDEN_PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/python/data/ros2_golden.json");

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn time_json(sec: i32, nanosec: u32) -> Value {
    json!({ "sec": sec, "nanosec": nanosec })
}

fn header_json(h: &Header) -> Value {
    json!({ "stamp": time_json(h.stamp.sec, h.stamp.nanosec), "frame_id": h.frame_id })
}

fn state_case(label: &str, m: &JointState) -> Value {
    json!({
        "label": label,
        "type": "sensor_msgs/msg/JointState",
        "msg": { "header": header_json(&m.header), "name": m.name, "position": m.position,
                 "velocity": m.velocity, "effort": m.effort },
        "cdr": hex(&m.to_cdr().expect("valid message")),
    })
}

fn trajectory_case(label: &str, m: &JointTrajectory) -> Value {
    let points: Vec<Value> = m
        .points
        .iter()
        .map(|p| {
            json!({ "positions": p.positions, "velocities": p.velocities, "accelerations": p.accelerations,
                    "effort": p.effort,
                    "time_from_start": time_json(p.time_from_start.sec, p.time_from_start.nanosec) })
        })
        .collect();
    json!({
        "label": label,
        "type": "trajectory_msgs/msg/JointTrajectory",
        "msg": { "header": header_json(&m.header), "joint_names": m.joint_names, "points": points },
        "cdr": hex(&m.to_cdr().expect("valid message")),
    })
}

fn random_values(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(-4.0..4.0)).collect()
}

fn random_name(rng: &mut ChaCha8Rng) -> String {
    // Mixed lengths exercise every padding case of the strings that follow.
    let len = rng.random_range(0..11);
    (0..len).map(|_| char::from(b"abcdefghijklmnopqrstuvwxyz_0123456789"[rng.random_range(0..37)])).collect()
}

fn cases() -> Vec<Value> {
    let stamp = Time { sec: 1, nanosec: 2 };
    let joints: Vec<String> = ["j1", "j2"].map(String::from).to_vec();
    let mut out = vec![
        state_case(
            "notes golden",
            &JointState {
                header: Header { stamp, frame_id: "base".into() },
                name: joints.clone(),
                position: vec![0.5, -1.0],
                ..Default::default()
            },
        ),
        trajectory_case(
            "notes golden",
            &JointTrajectory {
                header: Header { stamp, frame_id: "base".into() },
                joint_names: joints,
                points: vec![JointTrajectoryPoint {
                    positions: vec![0.1, 0.2],
                    time_from_start: Duration { sec: 0, nanosec: 10_000_000 },
                    ..Default::default()
                }],
            },
        ),
        state_case("empty", &JointState::default()),
        state_case(
            "unicode and extremes",
            &JointState {
                header: Header { stamp: Time { sec: i32::MAX, nanosec: 999_999_999 }, frame_id: "hand_ä".into() },
                name: vec!["daumen_ä".into(), String::new(), "x".into()],
                position: vec![-0.0, f64::MIN_POSITIVE, f64::MAX],
                velocity: vec![1e-300, -1e300, std::f64::consts::PI],
                effort: vec![],
            },
        ),
        trajectory_case(
            "negative start, empty arrays",
            &JointTrajectory {
                header: Header::default(),
                joint_names: vec!["a".into()],
                points: vec![
                    JointTrajectoryPoint {
                        positions: vec![1.0],
                        time_from_start: Duration::from_nanos(-500_000_000).expect("in range"),
                        ..Default::default()
                    },
                    JointTrajectoryPoint {
                        positions: vec![2.0],
                        velocities: vec![0.5],
                        accelerations: vec![-0.25],
                        effort: vec![3.0],
                        time_from_start: Duration { sec: 2, nanosec: 0 },
                    },
                ],
            },
        ),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for i in 0..6 {
        let n = rng.random_range(0..9);
        let name: Vec<String> = (0..n).map(|_| random_name(&mut rng)).collect();
        let frame_id = random_name(&mut rng);
        let stamp = Time { sec: rng.random_range(0..i32::MAX), nanosec: rng.random_range(0..1_000_000_000) };
        let m = JointState {
            header: Header { stamp, frame_id },
            position: random_values(&mut rng, n),
            velocity: if i % 2 == 0 { random_values(&mut rng, n) } else { vec![] },
            effort: if i % 3 == 0 { random_values(&mut rng, n) } else { vec![] },
            name,
        };
        out.push(state_case(&format!("seeded {i}"), &m));
        let n_points = rng.random_range(0..4);
        let mut t_ns = 0i64;
        let points = (0..n_points)
            .map(|_| {
                t_ns += rng.random_range(1..2_000_000_000i64);
                JointTrajectoryPoint {
                    positions: random_values(&mut rng, n),
                    velocities: random_values(&mut rng, n),
                    accelerations: if i % 2 == 0 { random_values(&mut rng, n) } else { vec![] },
                    effort: vec![],
                    time_from_start: Duration::from_nanos(t_ns).expect("in range"),
                }
            })
            .collect();
        out.push(trajectory_case(
            &format!("seeded {i}"),
            &JointTrajectory { header: m.header.clone(), joint_names: m.name.clone(), points },
        ));
    }
    out
}

/// The samples the bridge would put for one command of a 7-DOF arm with two finger joints, in both profiles and
/// for both controller kinds: the commanded JointState, the arm's and the hand's JointTrajectory horizon (two
/// points), and their Float64MultiArrays.
fn samples() -> Vec<Value> {
    let mut names: Vec<String> = (1..=7).map(|i| format!("arm_joint_{i}")).collect();
    names.extend(["index_mcp".to_string(), "index_pip".to_string()]);
    let profiles = [
        ("rmw-zenoh jazzy", Ros2Profile::RmwZenoh { domain_id: 0, distro: Distro::Jazzy }),
        ("rmw-zenoh humble domain 7", Ros2Profile::RmwZenoh { domain_id: 7, distro: Distro::Humble }),
        ("ros2dds /bot1", Ros2Profile::Ros2Dds { namespace: "/bot1".into() }),
    ];
    let now_ns = 1_765_500_000_000_000_000;
    let point = |i: usize| PlannedPoint {
        after_s: 0.005 * i as f64,
        pos: (0..9).map(|j| 0.1 * j as f64 + 0.01 * i as f64).collect(),
        vel: vec![0.25; 9],
        acc: vec![-0.5; 9],
    };
    let points = [point(1), point(2)];
    let mut out = vec![];
    for (label, profile) in profiles {
        for controller in [Ros2Controller::Trajectory, Ros2Controller::Forward] {
            let topics = Ros2Topics::for_controller(controller);
            let mut o = Ros2Output::new(&profile, &topics, controller, names.clone(), 7, [0x5a; 16]).expect("valid");
            let mut put = vec![(
                "sensor_msgs/msg/JointState",
                0..9,
                o.commanded_state(now_ns, &points[0].pos, &points[0].vel).expect("valid command"),
            )];
            let parts = match controller {
                Ros2Controller::Trajectory => o.trajectory(now_ns, &points).expect("valid horizon"),
                Ros2Controller::Forward => o.forward(now_ns, &points[0].pos).expect("valid command"),
            };
            let ty = controller.ros_type().ros_name();
            put.extend(parts.into_iter().zip([0..7, 7..9]).map(|(p, range)| (ty, range, p)));
            for (ty, range, sample) in put {
                let part_names = &names[range.clone()];
                let attachment = sample.attachment.map(|a| {
                    let parsed = Attachment::from_bytes(&a).expect("own attachment");
                    json!({ "hex": hex(&a), "sequence_number": parsed.sequence_number,
                            "source_timestamp_ns": parsed.source_timestamp_ns, "gid": hex(&parsed.gid.0) })
                });
                let planned: Vec<Value> = points
                    .iter()
                    .map(|p| {
                        json!({ "after_s": p.after_s, "position": p.pos[range.clone()],
                                     "velocity": p.vel[range.clone()], "acceleration": p.acc[range.clone()] })
                    })
                    .collect();
                out.push(json!({ "label": label, "type": ty, "key": sample.key, "cdr": hex(&sample.payload),
                                 "attachment": attachment, "names": part_names, "points": planned,
                                 "now_ns": now_ns }));
            }
        }
    }
    out
}

/// The graph tokens of a bridge node (its publishers and its joint-state subscription) and of the simulated robot,
/// each with the GID rmw_zenoh derives from it (XXH3-128 of the token); test_ros2.py recomputes every GID with the
/// xxHash project's own C library.
fn graph_tokens() -> Vec<Value> {
    use teleglove_zenoh_bridge::ros2::{
        Gid,
        graph::{EntityKind, NodeIdentity, Qos},
    };
    let zid = "8b20917502ee955ac4476e0266340d5c".to_owned();
    let bridge = NodeIdentity::new(0, zid.clone(), "teleglove_bridge", "/cell1").expect("node");
    let robot = NodeIdentity::new(3, zid, "teleglove_robot", "/").expect("node");
    let mut tokens = vec![bridge.node_token(), robot.node_token()];
    let entities = [
        (&bridge, 1, EntityKind::Publisher, "/joint_commands", RosType::JointState, Distro::Jazzy, Qos::PUBLISHER),
        (
            &bridge,
            2,
            EntityKind::Publisher,
            "/arm_controller/joint_trajectory",
            RosType::JointTrajectory,
            Distro::Jazzy,
            Qos::PUBLISHER,
        ),
        (
            &bridge,
            3,
            EntityKind::Publisher,
            "/forward_position_controller/commands",
            RosType::Float64MultiArray,
            Distro::Humble,
            Qos::PUBLISHER,
        ),
        (&bridge, 4, EntityKind::Subscription, "joint_states", RosType::JointState, Distro::Jazzy, Qos::SUBSCRIPTION),
        (&robot, 1, EntityKind::Publisher, "/joint_states", RosType::JointState, Distro::Jazzy, Qos::default()),
    ];
    for (node, id, kind, topic, ty, distro, qos) in entities {
        tokens.push(node.topic_token(id, kind, topic, ty, distro, qos).expect("token"));
    }
    tokens.into_iter().map(|t| json!({ "token": t, "gid": hex(&Gid::of_token(&t).0) })).collect()
}

fn render() -> String {
    let hashes: serde_json::Map<String, Value> = TYPE_HASHES.iter().map(|(t, h)| (t.to_string(), json!(h))).collect();
    let keys = json!([
        { "key": rmw_zenoh_key(0, "/joint_states", RosType::JointState, Distro::Jazzy).expect("valid"),
          "type": "sensor_msgs/msg/JointState", "domain": 0, "topic": "joint_states" },
        { "key": rmw_zenoh_key(3, "/bot1/arm_controller/joint_trajectory", RosType::JointTrajectory, Distro::Jazzy)
            .expect("valid"),
          "type": "trajectory_msgs/msg/JointTrajectory", "domain": 3, "topic": "bot1/arm_controller/joint_trajectory" },
        { "key": ros2dds_key("/bot1", "/joint_states").expect("valid"), "ros2dds": true },
    ]);
    let doc = json!({
        "generated_by": "tests/e2e/ros2.rs (UPDATE_EXPECT=1 cargo test -p teleglove-tests --test e2e ros2)",
        "type_hashes": hashes,
        "keys": keys,
        "graph": graph_tokens(),
        "cases": cases(),
        "samples": samples(),
    });
    serde_json::to_string_pretty(&doc).expect("JSON") + "\n"
}

#[test]
fn golden_file_is_up_to_date() {
    let fresh = render();
    if std::env::var_os("UPDATE_EXPECT").is_some() {
        std::fs::write(GOLDEN_PATH, &fresh).expect("write the golden file");
        return;
    }
    let committed = std::fs::read_to_string(GOLDEN_PATH).unwrap_or_default();
    assert!(
        committed == fresh,
        "{GOLDEN_PATH} is stale; run `UPDATE_EXPECT=1 cargo test -p teleglove-tests --test e2e ros2` and commit it"
    );
}

#[test]
fn golden_cases_decode_back() {
    let doc: Value = serde_json::from_str(&render()).expect("JSON");
    for case in doc["cases"].as_array().expect("cases") {
        let bytes: Vec<u8> = (0..case["cdr"].as_str().expect("hex").len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&case["cdr"].as_str().expect("hex")[i..i + 2], 16).expect("hex"))
            .collect();
        match case["type"].as_str() {
            Some("sensor_msgs/msg/JointState") => {
                let m = JointState::from_cdr(&bytes).expect("decodes");
                assert_eq!(json!(m.name), case["msg"]["name"]);
                assert_eq!(m.to_cdr().expect("re-encodes"), bytes);
            }
            _ => {
                let m = JointTrajectory::from_cdr(&bytes).expect("decodes");
                assert_eq!(json!(m.joint_names), case["msg"]["joint_names"]);
                assert_eq!(m.to_cdr().expect("re-encodes"), bytes);
            }
        }
    }
}

/// A subscriber as a ROS 2 robot on rmw_zenoh declares it (any type hash, as a tolerant robot may), fed by our
/// sink over a real Zenoh session on loopback.
#[test]
fn sink_publishes_what_an_rmw_zenoh_subscriber_expects() {
    use teleglove_zenoh_bridge::ros2::{Ros2Sink, msg::JointState as Js};
    use zenoh::Wait;

    let router_cfg = zenoh::Config::from_json5(
        r#"{ mode: "router", listen: { endpoints: ["tcp/127.0.0.1:0"] }, scouting: { multicast: { enabled: false } } }"#,
    )
    .expect("config");
    let router = zenoh::open(router_cfg).wait().expect("router");
    let endpoint = router.info().locators().wait()[0].to_string();
    let client = |endpoint: &str| {
        let mut cfg = zenoh::Config::default();
        cfg.insert_json5("mode", r#""client""#).expect("mode");
        cfg.insert_json5("connect/endpoints", &format!("[{endpoint:?}]")).expect("endpoint");
        cfg.insert_json5("scouting/multicast/enabled", "false").expect("scouting");
        zenoh::open(cfg).wait().expect("client")
    };
    let (bridge, robot) = (client(&endpoint), client(&endpoint));
    let sub =
        robot.declare_subscriber("0/joint_commands/sensor_msgs::msg::dds_::JointState_/*").wait().expect("subscriber");
    let traj_sub = robot
        .declare_subscriber("0/arm_controller/joint_trajectory/trajectory_msgs::msg::dds_::JointTrajectory_/*")
        .wait()
        .expect("subscriber");
    let names: Vec<String> = (1..=7).map(|i| format!("arm_joint_{i}")).collect();
    let (profile, topics, controller) = (Ros2Profile::default(), Ros2Topics::default(), Ros2Controller::Trajectory);
    let output = Ros2Output::new(&profile, &topics, controller, names.clone(), 7, [9; 16]).expect("output");
    let mut sink = Ros2Sink::new(&bridge, &profile, &topics, output, None).expect("sink");
    // The robot's subscriptions must have reached the bridge through the router (a fixed pause was not always
    // enough on the loaded machine while the other multi-process tests ran).
    let settle = std::time::Instant::now();
    while !sink.matched() && settle.elapsed() < std::time::Duration::from_secs(10) {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(sink.matched(), "the robot's subscribers never matched the sink's publishers");
    let pos = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7];
    // A NaN is refused before anything is published.
    let mut bad = pos;
    bad[3] = f64::NAN;
    assert!(sink.output().commanded_state(5, &bad, &[0.0; 7]).is_err());
    // The publishers drop under congestion by design (latest value wins), so on a loaded machine a sample may be
    // lost: each command is put again until its JointState arrives, and every arrival must be consistent.
    let base = 1_765_500_000_000_000_000;
    let mut puts = 0i64;
    for i in 0..3i64 {
        let received = (0..5).find_map(|_| {
            puts += 1;
            let now = base + puts;
            let mut samples = vec![sink.output().commanded_state(now, &pos, &[0.0; 7]).expect("valid")];
            let point = PlannedPoint { after_s: 0.005, pos: pos.to_vec(), vel: vec![0.0; 7], acc: vec![0.0; 7] };
            samples.extend(sink.output().trajectory(now, &[point]).expect("valid"));
            sink.put(samples).expect("publish");
            sub.recv_timeout(std::time::Duration::from_secs(1)).expect("channel")
        });
        let s = received.unwrap_or_else(|| panic!("command {i}: no JointState arrived in five puts"));
        assert!(s.key_expr().as_str().ends_with(RosType::JointState.rihs01()));
        let a = Attachment::from_bytes(&s.attachment().expect("rmw_zenoh needs an attachment").to_bytes())
            .expect("33-byte attachment");
        // Sequence numbers count the puts from 1; the source timestamp is the put's own.
        assert_eq!(a.source_timestamp_ns, base + a.sequence_number);
        assert!(a.sequence_number <= puts);
        let m = Js::from_cdr(&s.payload().to_bytes()).expect("CDR");
        assert_eq!((m.name.as_slice(), m.position.as_slice()), (names.as_slice(), pos.as_slice()));
        if let Some(t) = traj_sub.recv_timeout(std::time::Duration::from_secs(1)).expect("channel") {
            let t = JointTrajectory::from_cdr(&t.payload().to_bytes()).expect("CDR");
            assert_eq!(t.points[0].positions, pos);
        }
    }
    assert!(sub.recv_timeout(std::time::Duration::from_millis(300)).expect("channel").is_none(), "NaN was published");
}

/// The real `teleglove bridge` processes with `--ros2 rmw-zenoh` and `--ros2 ros2dds`, fed by an emulated glove
/// process through a router: a ROS 2 robot's subscribers (on the rmw_zenoh key with the Jazzy hash, and on the
/// plain ros2dds keys) receive CDR that decodes, one JointState and one JointTrajectory per joint command, equal to
/// the FlatBuffers command of the same step, with the joint names the bridge announces and inside its limits.
#[test]
fn bridge_process_publishes_the_ros2_profile() {
    let _serial = crate::nodes::one_at_a_time();
    use std::collections::BTreeMap;

    use teleglove_zenoh_bridge::{
        ros2::{
            Float64MultiArray,
            graph::{ParsedToken, parse_token},
            msg::JointState as Js,
        },
        wire::{self, Body, Kind},
    };
    use zenoh::Wait;

    use crate::nodes::{Node, args, free_port};

    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let router = zenoh::Config::from_json5(&format!(
        r#"{{ mode: "router", listen: {{ endpoints: ["{endpoint}"] }}, scouting: {{ multicast: {{ enabled: false }} }} }}"#
    ))
    .expect("config");
    let _router = zenoh::open(router).wait().expect("router");
    let net = || args(&["-m", "client", "--no-multicast-scouting", "-e", &endpoint]);
    let mut test = zenoh::Config::default();
    test.insert_json5("mode", r#""client""#).expect("mode");
    test.insert_json5("connect/endpoints", &format!("[{endpoint:?}]")).expect("endpoint");
    test.insert_json5("scouting/multicast/enabled", "false").expect("scouting");
    let session = zenoh::open(test).wait().expect("client");

    // Callbacks, not bounded channels: thousands of samples must not back up into the session.
    let collect = |key: String| {
        let got = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let sink = got.clone();
        let sub = session
            .declare_subscriber(key)
            .callback(move |s| sink.lock().expect("samples").push(s))
            .wait()
            .expect("subscriber");
        (sub, got)
    };
    let drain = |got: &std::sync::Arc<std::sync::Mutex<Vec<zenoh::sample::Sample>>>| {
        std::mem::take(&mut *got.lock().expect("samples"))
    };
    // The ROS 2 robot's side: exact keys (the hash is part of the type, so a robot subscribes to this one).
    let rmw_state =
        collect(format!("0/joint_commands/{}/{}", RosType::JointState.dds_name(), RosType::JointState.rihs01()));
    let rmw_traj = collect(format!(
        "0/arm_controller/joint_trajectory/{}/{}",
        RosType::JointTrajectory.dds_name(),
        RosType::JointTrajectory.rihs01()
    ));
    let rmw_hand = collect(format!(
        "0/hand_controller/joint_trajectory/{}/{}",
        RosType::JointTrajectory.dds_name(),
        RosType::JointTrajectory.rihs01()
    ));
    let dds_state = collect("joint_commands".to_owned());
    let dds_arm = collect("forward_position_controller/commands".to_owned());
    let dds_hand = collect("hand_forward_position_controller/commands".to_owned());
    let commands = collect("teleglove/r1/arm/command".to_owned());

    let rmw = {
        let mut a = args(&["bridge", "--pair", "alice/right=r1/arm", "--ros2", "rmw-zenoh"]);
        a.extend(args(&["--ros2-node", "teleglove_r1", "--ros2-namespace", "/cell1"]));
        a.extend(net());
        Node::spawn("bridge rmw-zenoh", &a)
    };
    let dds = {
        let mut a =
            args(&["bridge", "--pair", "alice/right=r2/arm", "--ros2", "ros2dds", "--ros2-controller", "forward"]);
        a.extend(net());
        Node::spawn("bridge ros2dds", &a)
    };
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let glove = emulate_glove(&net(), "2", "3").wait_json(std::time::Duration::from_secs(30));
    assert!(glove["frames"].as_u64().unwrap_or(0) > 100, "{glove}");
    std::thread::sleep(std::time::Duration::from_millis(300));

    // The bridge's own account of its joints and limits.
    let config: serde_json::Value = session
        .get("teleglove/r1/arm/config")
        .wait()
        .expect("query")
        .recv_timeout(std::time::Duration::from_secs(5))
        .expect("channel")
        .expect("a config reply")
        .into_result()
        .map(|s| serde_json::from_slice(&s.payload().to_bytes()).expect("JSON"))
        .expect("config");
    // The ROS 2 graph, as rmw_zenoh's graph cache reads it: the rmw_zenoh bridge is one node with a publisher
    // token per topic (type and hash included); the ros2dds bridge declares none (its robot's bridge does).
    let token_keys: Vec<String> = session
        .liveliness()
        .get("@ros2_lv/**")
        .wait()
        .expect("liveliness query")
        .iter()
        .filter_map(|r| r.into_result().ok())
        .map(|s| s.key_expr().as_str().to_owned())
        .collect();
    let tokens: Vec<ParsedToken> =
        token_keys.iter().map(|k| parse_token(k).unwrap_or_else(|| panic!("not an rmw_zenoh token: {k}"))).collect();
    // rmw_zenoh knows a publisher by the GID of its token: the JointState's attachments carry it.
    let commands_gid = token_keys
        .iter()
        .find(|k| k.contains("/MP/") && k.contains("/%joint_commands/"))
        .map(|k| teleglove_zenoh_bridge::ros2::Gid::of_token(k))
        .expect("a /joint_commands publisher token");
    let nodes: Vec<_> = tokens.iter().filter(|t| t.kind == "NN").collect();
    assert_eq!(nodes.len(), 1, "{tokens:?}");
    assert_eq!((nodes[0].node.as_str(), nodes[0].namespace.as_str()), ("teleglove_r1", "/cell1"));
    let mut published: Vec<(String, String, String)> = tokens
        .iter()
        .filter(|t| t.kind == "MP")
        .map(|t| {
            assert_eq!((t.node.as_str(), t.domain_id), ("teleglove_r1", 0));
            let (topic, ty, hash, _qos) = t.topic.clone().expect("a publisher has a topic");
            (topic, ty, hash)
        })
        .collect();
    published.sort();
    let expected = |topic: &str, ty: RosType| (topic.to_owned(), ty.dds_name().to_owned(), ty.rihs01().to_owned());
    assert_eq!(
        published,
        [
            expected("/arm_controller/joint_trajectory", RosType::JointTrajectory),
            expected("/hand_controller/joint_trajectory", RosType::JointTrajectory),
            expected("/joint_commands", RosType::JointState),
        ]
    );
    let (rmw, dds) = (rmw.interrupt(), dds.interrupt());
    let joints = config["joints"].as_array().expect("joints");
    let names: Vec<String> = joints.iter().map(|j| j["name"].as_str().expect("name").to_owned()).collect();
    let limits: Vec<(f64, f64)> =
        joints.iter().map(|j| (j["min_rad"].as_f64().expect("min"), j["max_rad"].as_f64().expect("max"))).collect();
    let sent = |bridge: &serde_json::Value| bridge["pairs"][0]["counters"]["commands"].as_u64().expect("commands");
    let (rmw_sent, dds_sent) = (sent(&rmw), sent(&dds));
    assert!(rmw_sent > 1000 && dds_sent > 1000, "{rmw} {dds}");

    let fb: BTreeMap<u64, Vec<f64>> = drain(&commands.1)
        .into_iter()
        .map(|s| match wire::decode_kind(&s.payload().to_bytes(), Kind::Command).expect("command").body {
            Body::Command(c) => (c.seq, c.positions),
            _ => unreachable!("decode_kind checks the kind"),
        })
        .collect();
    let mut states = BTreeMap::new();
    for s in drain(&rmw_state.1).into_iter() {
        let a = Attachment::from_bytes(&s.attachment().expect("rmw_zenoh attachment").to_bytes()).expect("33 bytes");
        assert_eq!(a.gid, commands_gid, "the attachment's GID is not the token's");
        let m = Js::from_cdr(&s.payload().to_bytes()).expect("JointState CDR");
        assert_eq!(m.name, names);
        assert!(m.position.iter().zip(&limits).all(|(q, (lo, hi))| q >= lo && q <= hi), "{:?}", m.position);
        assert!(states.insert(a.sequence_number, m.position).is_none(), "sequence number {} twice", a.sequence_number);
    }
    // Latest-value streams may drop under load (Drop congestion control, by design): on a quiet loopback nearly
    // all arrive, on a loaded 2-core machine about half (measured 48.7 %), so a quarter is the bound that still
    // catches a stream that stopped or a bridge that sends one sample in several.
    assert!(states.len() as u64 * 4 >= rmw_sent, "{} of {rmw_sent} JointStates arrived", states.len());
    let mut same = 0;
    for (seq, q) in &states {
        // Sequence numbers count from 1, command numbers from 0: the same control step.
        if let Some(cmd) = fb.get(&(*seq as u64 - 1)) {
            assert_eq!(q, cmd, "JointState {seq} differs from command {}", seq - 1);
            same += 1;
        }
    }
    assert!(same * 2 >= states.len(), "only {same} of {} JointStates matched a FlatBuffers command", states.len());
    // The trajectory controllers: the arm's and the hand's joints apart, each message the next 50 ms of the
    // planned motion as points every 5 ms, about 100 messages a second, every point inside the limits.
    let arm_joints = 7;
    let period_s = 1.0 / config["control_rate_hz"].as_f64().expect("rate");
    for (got, range) in [(&rmw_traj.1, 0..arm_joints), (&rmw_hand.1, arm_joints..names.len())] {
        let trajs: Vec<JointTrajectory> =
            drain(got).into_iter().map(|s| JointTrajectory::from_cdr(&s.payload().to_bytes()).expect("CDR")).collect();
        let expected_n = rmw_sent as f64 * period_s / 0.01;
        assert!(
            trajs.len() as f64 >= 0.5 * expected_n && trajs.len() as f64 <= 1.1 * expected_n + 2.0,
            "{} of about {expected_n}",
            trajs.len()
        );
        for t in &trajs {
            assert_eq!(t.joint_names, names[range.clone()]);
            assert_eq!(t.header.stamp, Time::default());
            // Ten points, or fewer where the collision guard has not cleared the plan that far.
            assert!((1..=10).contains(&t.points.len()), "{} points", t.points.len());
            for (i, p) in t.points.iter().enumerate() {
                let d = p.time_from_start;
                assert_eq!(i64::from(d.sec) * 1_000_000_000 + i64::from(d.nanosec), 5_000_000 * (i as i64 + 1));
                let lim = &limits[range.clone()];
                assert!(p.positions.iter().zip(lim).all(|(q, (lo, hi))| q >= lo && q <= hi), "{:?}", p.positions);
                assert_eq!((p.velocities.len(), p.accelerations.len()), (range.len(), range.len()));
            }
        }
    }

    // ros2dds with forward controllers: the same JointStates on the plain topic keys, without an attachment, and
    // a Float64MultiArray of positions per controller every control period.
    let dds_states: Vec<_> = drain(&dds_state.1).into_iter().collect();
    assert!(dds_states.len() as u64 * 4 >= dds_sent, "{} of {dds_sent} arrived", dds_states.len());
    for s in &dds_states {
        assert!(s.attachment().is_none());
        assert_eq!(Js::from_cdr(&s.payload().to_bytes()).expect("CDR").name, names);
    }
    for (got, n) in [(&dds_arm.1, arm_joints), (&dds_hand.1, names.len() - arm_joints)] {
        let arrays = drain(got);
        assert!(arrays.len() as u64 * 4 >= dds_sent, "{} of {dds_sent} arrived", arrays.len());
        for s in arrays {
            let m = Float64MultiArray::from_cdr(&s.payload().to_bytes()).expect("CDR");
            assert_eq!(m.data.len(), n);
        }
    }
}

/// The shipped ros2_control files (`configs/ros2/`) name the controllers the bridge publishes to and, per
/// controller, exactly the joints it sends, in its order; the trajectory file allows the horizon's moving end.
#[test]
fn shipped_controller_files_match_what_the_bridge_sends() {
    use teleglove_core::{
        hand::HandModel,
        pipeline::{Pipeline, PipelineConfig},
        robot::Robot,
    };

    let hand = HandModel::human(0.19).unwrap();
    let pipeline =
        Pipeline::new(PipelineConfig::calibrated(Robot::preset("paper").unwrap(), hand, None, None)).unwrap();
    let (arm, fingers) = pipeline.joint_names().split_at(pipeline.n_arm_joints());
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/ros2");
    for controller in [Ros2Controller::Trajectory, Ros2Controller::Forward] {
        let file = match controller {
            Ros2Controller::Trajectory => "trajectory_controllers.yaml",
            Ros2Controller::Forward => "forward_controllers.yaml",
        };
        let text = std::fs::read_to_string(format!("{dir}/{file}")).expect("shipped file");
        let topics = Ros2Topics::for_controller(controller);
        for (names, topic) in [(arm, &topics.arm), (fingers, &topics.hand)] {
            // `/<controller>/joint_trajectory` or `/<controller>/commands`.
            let name = topic.trim_start_matches('/').split('/').next().expect("controller name");
            let section = text
                .split(&format!("\n{name}:\n"))
                .nth(1)
                .unwrap_or_else(|| panic!("{file}: no section for controller {name}"));
            let joints = section
                .lines()
                .find_map(|l| l.trim().strip_prefix("joints: ["))
                .unwrap_or_else(|| panic!("{file}: {name} has no joints"))
                .trim_end_matches(']');
            let listed: Vec<&str> = joints.split(',').map(str::trim).collect();
            assert_eq!(listed, names, "{file}: {name}");
            assert!(
                text.contains(&format!("    {name}:\n      type: ")),
                "{file}: {name} not in the controller manager"
            );
            if controller == Ros2Controller::Trajectory {
                assert!(section.contains("allow_nonzero_velocity_at_trajectory_end: true"), "{file}: {name}");
            }
        }
    }
}

/// A router in this process on a free loopback port, the node arguments that reach it, and a client session.
fn loop_network() -> (zenoh::Session, Vec<String>, zenoh::Session) {
    use zenoh::Wait;
    let endpoint = format!("tcp/127.0.0.1:{}", crate::nodes::free_port());
    let router = zenoh::Config::from_json5(&format!(
        r#"{{ mode: "router", listen: {{ endpoints: ["{endpoint}"] }}, scouting: {{ multicast: {{ enabled: false }} }} }}"#
    ))
    .expect("config");
    let router = zenoh::open(router).wait().expect("router");
    let mut test = zenoh::Config::default();
    test.insert_json5("mode", r#""client""#).expect("mode");
    test.insert_json5("connect/endpoints", &format!("[{endpoint:?}]")).expect("endpoint");
    test.insert_json5("scouting/multicast/enabled", "false").expect("scouting");
    let session = zenoh::open(test).wait().expect("client");
    (router, crate::nodes::args(&["-m", "client", "--no-multicast-scouting", "-e", &endpoint]), session)
}

/// The bridge's status for `robot` (a query of `teleglove/<robot>/arm/status`).
fn status_of(session: &zenoh::Session, robot: &str) -> teleglove_zenoh_bridge::wire::StatusReport {
    use teleglove_zenoh_bridge::wire::{self, Body, Kind};
    use zenoh::Wait;
    // A bridge process that is still starting on the loaded machine answers nothing yet: ask again for a while.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
    let reply = loop {
        let got = session
            .get(format!("teleglove/{robot}/arm/status"))
            .wait()
            .expect("query")
            .recv_timeout(std::time::Duration::from_secs(5))
            .expect("channel");
        match got {
            Some(r) => break r.into_result().expect("a status"),
            None if std::time::Instant::now() < deadline => std::thread::sleep(std::time::Duration::from_millis(200)),
            None => panic!("no status reply from {robot}'s bridge"),
        }
    };
    match wire::decode_kind(&reply.payload().to_bytes(), Kind::Status).expect("status").body {
        Body::Status(s) => s,
        _ => unreachable!("decode_kind checks the kind"),
    }
}

/// The joint commands the bridge puts for `robot`, collected by a callback: (seq, positions, velocities).
type Commands = std::sync::Arc<std::sync::Mutex<Vec<(u64, Vec<f64>, Vec<f64>)>>>;

fn collect_commands(session: &zenoh::Session, robot: &str) -> (zenoh::pubsub::Subscriber<()>, Commands) {
    use teleglove_zenoh_bridge::wire::{self, Body, Kind};
    use zenoh::Wait;
    let got: Commands = Default::default();
    let sink = got.clone();
    let sub = session
        .declare_subscriber(format!("teleglove/{robot}/arm/command"))
        .callback(move |s| {
            if let Ok(Body::Command(c)) = wire::decode_kind(&s.payload().to_bytes(), Kind::Command).map(|m| m.body) {
                sink.lock().expect("commands").push((c.seq, c.positions, c.velocities));
            }
        })
        .wait()
        .expect("subscriber");
    (sub, got)
}

/// The emulated glove of operator alice (right hand, fingertips, open-close) publishing for `seconds` with `seed`.
fn emulate_glove(net: &[String], seconds: &str, seed: &str) -> crate::nodes::Node {
    let mut a = crate::nodes::args(&[
        "emulate",
        "--publish",
        "--operator",
        "alice",
        "--hand",
        "right",
        "--data",
        "fingertips",
        "--scenario",
        "open-close",
        "--seconds",
        seconds,
        "--seed",
        seed,
    ]);
    a.extend(net.iter().cloned());
    crate::nodes::Node::spawn("glove", &a)
}

/// The paper arm away from its reference configuration (0, 0.5, 0, 1.2, 0, 0.6, 0 rad), every finger joint at
/// 0.3 rad: where the simulated robot stands before the bridge starts.
const START: [f64; 7] = [0.25, 0.75, -0.2, 1.0, 0.15, 0.4, 0.1];
const START_FINGERS: f64 = 0.3;

/// The closed loop through the real processes (rmw_zenoh): `teleglove robot --ros2 rmw-zenoh --start ...` stands
/// at a non-reference pose and publishes its JointState on `/joint_states`; `teleglove bridge
/// --ros2-joint-states` commands nothing while it waits for it (even with the glove running), then its first
/// command is where the robot stands, and it follows the glove with the watchdog quiet. The graph shows the
/// bridge's subscription (`MS`) and the robot's publisher (`MP`) of `/joint_states`.
#[test]
fn the_bridge_starts_where_the_ros2_robot_stands() {
    let _serial = crate::nodes::one_at_a_time();
    use teleglove_zenoh_bridge::{
        ros2::{RosType, graph::parse_token, msg::JointState as Js},
        wire::{ControlState, EngageState},
    };
    use zenoh::Wait;

    use crate::nodes::{Node, args};

    let (_router, net, session) = loop_network();
    let (_cmd_sub, commands) = collect_commands(&session, "r1");
    // The robot's first ROS 2 JointState, kept by a callback (a bounded channel left undrained would block the
    // session's receive thread, and with it every reply).
    let first_state: std::sync::Arc<std::sync::Mutex<Option<zenoh::sample::Sample>>> = Default::default();
    let _states = {
        let keep = first_state.clone();
        session
            .declare_subscriber(format!(
                "0/joint_states/{}/{}",
                RosType::JointState.dds_name(),
                RosType::JointState.rihs01()
            ))
            .callback(move |s| {
                keep.lock().expect("state").get_or_insert(s);
            })
            .wait()
            .expect("subscriber")
    };
    let bridge = {
        let mut a = args(&["bridge", "--pair", "alice/right=r1/arm", "--ros2", "rmw-zenoh", "--ros2-joint-states"]);
        // Wide bounds: this test is about the start, and on the loaded 2-core test machine the robot process
        // stalls for up to half a second (its state then lags the commands by a second's motion at 2 rad/s); the
        // watchdog's own test below trips it on purpose.
        a.extend(args(&["--ros2-max-divergence", "2.0", "--ros2-max-silence-ms", "3000"]));
        a.extend(net.iter().cloned());
        Node::spawn("bridge", &a)
    };
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let glove = emulate_glove(&net, "4", "5");
    std::thread::sleep(std::time::Duration::from_millis(1000));
    // The glove runs, the robot is not there yet: nothing is commanded, and the status says why.
    let waiting = status_of(&session, "r1");
    assert_eq!(waiting.state, ControlState::Waiting, "{waiting:?}");
    assert_eq!(waiting.message, "waiting for the robot's joint states on /joint_states");
    assert!(commands.lock().expect("commands").is_empty(), "a command left before the robot's state came");

    let start: Vec<String> =
        START.iter().copied().chain(std::iter::repeat_n(START_FINGERS, 15)).map(|q| q.to_string()).collect();
    let robot = {
        let mut a = args(&["robot", "--name", "r1", "--ros2", "rmw-zenoh", "--state-rate", "200"]);
        a.extend(["--start".to_string(), start.join(",")]);
        a.extend(net.iter().cloned());
        Node::spawn("robot", &a)
    };
    let glove = glove.wait_json(std::time::Duration::from_secs(30));
    assert!(glove["frames"].as_u64().unwrap_or(0) > 100, "{glove}");
    std::thread::sleep(std::time::Duration::from_millis(300));
    let following = status_of(&session, "r1");
    let tokens: Vec<_> = session
        .liveliness()
        .get("@ros2_lv/**")
        .wait()
        .expect("liveliness query")
        .iter()
        .filter_map(|r| r.into_result().ok())
        .filter_map(|s| parse_token(s.key_expr().as_str()))
        .collect();
    let bridge = bridge.interrupt();
    let robot = robot.interrupt();

    assert_ne!(following.state, ControlState::Fault, "{following:?}");
    assert_eq!(following.engage, EngageState::Engaged, "{following:?}");
    let commands = std::mem::take(&mut *commands.lock().expect("commands"));
    assert!(commands.len() > 500, "{} commands; bridge {bridge}", commands.len());
    // Continuity: the first command is where the robot stood, every joint (the arm exactly, the fingers at their
    // measured angle), at rest.
    let (seq, first, vel) = &commands[0];
    assert!(*seq <= 2, "the first command seen is command {seq}");
    for (j, q) in first.iter().enumerate() {
        let want = START.get(j).copied().unwrap_or(START_FINGERS);
        assert!((q - want).abs() < 0.01, "joint {j}: first command {q} rad, the robot stood at {want} rad");
    }
    assert!(vel.iter().all(|v| v.abs() < 0.05), "the first command moves: {vel:?}");
    // Then it follows the glove: the fingers close and open.
    let finger_travel = commands.iter().map(|(_, q, _)| (q[10] - START_FINGERS).abs()).fold(0.0, f64::max);
    assert!(finger_travel > 0.3, "the fingers moved only {finger_travel} rad");
    assert_eq!(robot["limit_violations"].as_u64(), Some(0), "{robot}");
    // The robot's ROS 2 JointStates: every joint named, the start posture before the first command.
    let first_state = first_state.lock().expect("state").take().expect("a JointState from the robot");
    let m = Js::from_cdr(&first_state.payload().to_bytes()).expect("JointState CDR");
    assert_eq!(m.name.len(), first.len());
    assert!(first_state.attachment().is_some(), "rmw_zenoh needs the attachment");
    // The ROS 2 graph: the bridge subscribes to /joint_states, the robot publishes it.
    let on_states = |kind: &str| {
        tokens
            .iter()
            .filter(|t| t.kind == kind && t.topic.as_ref().is_some_and(|(topic, ..)| topic == "/joint_states"))
            .map(|t| t.node.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(on_states("MS"), ["teleglove_bridge"], "{tokens:?}");
    assert_eq!(on_states("MP"), ["teleglove_robot"], "{tokens:?}");
}

/// A robot played by this test (ros2dds keys, 200 Hz JointState following the FlatBuffers commands from a
/// non-reference start): one freezes (keeps publishing where it stopped) and one falls silent, a second after
/// their first command. Each bridge latches the arm's stop and its status says why, with the bound it broke.
#[test]
fn the_watchdog_stops_the_arm_when_the_ros2_robot_freezes_or_falls_silent() {
    let _serial = crate::nodes::one_at_a_time();
    use std::sync::{
        Arc,
        atomic::{AtomicBool, Ordering},
    };

    use teleglove_zenoh_bridge::{
        ros2::{JointState as Js, msg::Header, ros2dds_key},
        wire::{ControlState, EngageState},
    };
    use zenoh::Wait;

    use crate::nodes::{Node, args};

    let (_router, net, session) = loop_network();
    let names: Vec<String> = {
        let hand = teleglove_core::hand::HandModel::human(0.19).expect("hand");
        let robot = teleglove_core::robot::Robot::preset("paper").expect("preset");
        let p = teleglove_core::pipeline::Pipeline::new(teleglove_core::pipeline::PipelineConfig::new(robot, hand))
            .expect("pipeline");
        p.joint_names().to_vec()
    };
    let done = Arc::new(AtomicBool::new(false));
    let mut players = Vec::new();
    let mut command_logs = Vec::new();
    for (robot, freeze) in [("r2", true), ("r3", false)] {
        let (sub, commands) = collect_commands(&session, robot);
        command_logs.push((robot, sub, commands.clone()));
        let publisher = session
            .declare_publisher(ros2dds_key("", &format!("/{robot}/joint_states")).expect("key"))
            .wait()
            .expect("publisher");
        let (names, done) = (names.clone(), done.clone());
        players.push(std::thread::spawn(move || {
            let mut q: Vec<f64> = (0..names.len()).map(|j| START.get(j).copied().unwrap_or(START_FINGERS)).collect();
            let mut first_command: Option<std::time::Instant> = None;
            while !done.load(Ordering::Relaxed) {
                std::thread::sleep(std::time::Duration::from_millis(5));
                let latest = commands.lock().expect("commands").last().map(|c| c.1.clone());
                let broken = first_command.is_some_and(|t| t.elapsed() > std::time::Duration::from_secs(1));
                if let Some(cmd) = latest {
                    first_command.get_or_insert_with(std::time::Instant::now);
                    if !broken {
                        q = cmd;
                    }
                }
                if broken && !freeze {
                    continue;
                }
                let m = Js { header: Header::default(), name: names.clone(), position: q.clone(), ..Js::default() };
                publisher.put(m.to_cdr().expect("CDR")).wait().expect("put");
            }
        }));
    }
    // One bound each, the other wide, so that each robot trips the one it breaks even when the loaded machine
    // stalls a process (a silent robot's last state also falls behind the commands, and a stall is a silence).
    let bridges: Vec<Node> = [("r2", "0.2", "3000"), ("r3", "3.0", "250")]
        .iter()
        .map(|(robot, divergence, silence)| {
            let mut a = args(&["bridge", "--pair", &format!("alice/right={robot}/arm"), "--ros2", "ros2dds"]);
            a.extend(args(&["--ros2-joint-states", &format!("/{robot}/joint_states"), "--rt-priority", "0"]));
            a.extend(args(&["--ros2-max-divergence", divergence, "--ros2-max-silence-ms", silence]));
            a.extend(net.iter().cloned());
            Node::spawn(robot, &a)
        })
        .collect();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let glove = emulate_glove(&net, "3", "5").wait_json(std::time::Duration::from_secs(30));
    assert!(glove["frames"].as_u64().unwrap_or(0) > 100, "{glove}");
    std::thread::sleep(std::time::Duration::from_millis(300));
    let statuses: Vec<_> = ["r2", "r3"].iter().map(|r| status_of(&session, r)).collect();
    done.store(true, Ordering::Relaxed);
    for p in players {
        p.join().expect("player");
    }
    for b in bridges {
        b.interrupt();
    }
    let frozen = &statuses[0];
    assert_eq!((frozen.state, frozen.engage), (ControlState::Fault, EngageState::Stopped), "{frozen:?}");
    assert!(
        frozen.message.starts_with("ROS 2 watchdog: ")
            && frozen.message.contains(" rad from its command on /r2/joint_states (bound 0.2 rad): latched stop"),
        "{}",
        frozen.message
    );
    let silent = &statuses[1];
    assert_eq!((silent.state, silent.engage), (ControlState::Fault, EngageState::Stopped), "{silent:?}");
    assert!(
        silent.message.starts_with("ROS 2 watchdog: no joint state on /r3/joint_states for ")
            && silent.message.ends_with(" ms (bound 250 ms): latched stop"),
        "{}",
        silent.message
    );
    // Each arm was stopped: its last commands hold still.
    for (robot, _sub, commands) in &command_logs {
        let commands = commands.lock().expect("commands");
        assert!(commands.len() > 500, "{robot}: {} commands", commands.len());
        let (first, last) = (&commands[0].1, &commands[commands.len() - 1]);
        for (j, q) in first.iter().enumerate() {
            let want = START.get(j).copied().unwrap_or(START_FINGERS);
            assert!((q - want).abs() < 0.01, "{robot} joint {j}: first command {q}, the robot stood at {want}");
        }
        assert!(last.2.iter().all(|v| v.abs() < 1e-6), "{robot}: still moving after the stop: {:?}", last.2);
    }
}
