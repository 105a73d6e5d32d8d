//! A secured deployment end to end: mutual TLS, user/password and the default-deny access control list of
//! `configs/secure/`, on loopback, with certificates this test makes itself (rcgen).
//!
//! Every node is a client of the one gateway router, as the operator site and the robot site of a two-site
//! deployment are. The example configuration files are loaded as they are; only the certificate paths, the
//! credentials file and the endpoints are pointed at this test's temporary files and ports.

use std::{
    path::{Path, PathBuf},
    sync::atomic::{AtomicUsize, Ordering},
    time::Duration,
};

use rcgen::{
    BasicConstraints, CertificateParams, CertifiedIssuer, DnType, ExtendedKeyUsagePurpose, IsCa, KeyPair,
    KeyUsagePurpose,
};
use zenoh::{
    Session, Wait,
    sample::{Locality, Sample},
};

/// How long declarations take to reach the router and the other side (zenoh's own tests wait as long).
const SETTLE: Duration = Duration::from_millis(700);
/// How long to wait for a sample that should arrive; one that should not gets the same time to show up.
const WAIT: Duration = Duration::from_secs(2);

const COMMAND: &str = "teleglove/paper/arm/command";
const STATE: &str = "teleglove/paper/arm/state";
const GLOVE: &str = "teleglove/alice/right/glove";
const POSE: &str = "teleglove/alice/right/pose";
const STATUS: &str = "teleglove/paper/arm/status";

fn secure_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/secure")
}

/// A deployment's CA and one certificate per identity, plus a rogue CA's certificate for `operator-alice`,
/// written to `certs/` in a temporary directory that is removed on drop. The directory is laid out as the
/// example configurations expect their working directory (`certs/*.pem`, `credentials.txt`), so that the real
/// nodes run there with the files as they are.
struct Pki {
    dir: PathBuf,
}

impl Pki {
    fn new() -> Pki {
        static N: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "teleglove-pki-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(dir.join("certs")).expect("temp dir");
        std::fs::copy(secure_dir().join("credentials.txt"), dir.join("credentials.txt")).expect("credentials");
        let pki = Pki { dir };
        let ca = pki.ca("ca", "teleglove test CA");
        let rogue = pki.ca("rogue-ca", "someone else's CA");
        pki.leaf(&ca, "router", "router", &["localhost", "127.0.0.1"]);
        for id in ["operator-alice", "bridge", "robot-paper", "recorder", "safety"] {
            pki.leaf(&ca, id, id, &[id]);
        }
        pki.leaf(&rogue, "rogue-operator-alice", "operator-alice", &["operator-alice"]);
        pki
    }

    fn ca(&self, file: &str, cn: &str) -> CertifiedIssuer<'static, KeyPair> {
        let mut params = CertificateParams::new(Vec::<String>::new()).expect("params");
        params.distinguished_name.push(DnType::CommonName, cn);
        params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
        params.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
        let ca = CertifiedIssuer::self_signed(params, KeyPair::generate().expect("key")).expect("CA");
        std::fs::write(self.dir.join("certs").join(format!("{file}.pem")), ca.pem()).expect("write CA");
        ca
    }

    fn leaf(&self, ca: &CertifiedIssuer<'static, KeyPair>, file: &str, cn: &str, names: &[&str]) {
        let key = KeyPair::generate().expect("key");
        let mut params = CertificateParams::new(names.iter().map(|s| s.to_string()).collect::<Vec<_>>()).expect("SAN");
        params.distinguished_name.push(DnType::CommonName, cn);
        params.extended_key_usages = vec![ExtendedKeyUsagePurpose::ServerAuth, ExtendedKeyUsagePurpose::ClientAuth];
        params.key_usages = vec![KeyUsagePurpose::DigitalSignature];
        let cert = params.signed_by(&key, ca).expect("sign");
        let certs = self.dir.join("certs");
        std::fs::write(certs.join(format!("{file}.pem")), cert.pem()).expect("write cert");
        std::fs::write(certs.join(format!("{file}-key.pem")), key.serialize_pem()).expect("write key");
    }

    fn path(&self, file: &str) -> String {
        self.dir.join("certs").join(file).to_str().expect("UTF-8 temp path").to_owned()
    }
}

impl Drop for Pki {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn set(cfg: &mut zenoh::Config, key: &str, value: &str) {
    cfg.insert_json5(key, value).unwrap_or_else(|e| panic!("cannot set {key} = {value}: {e}"));
}

fn json(s: &str) -> String {
    serde_json::to_string(s).expect("string")
}

/// The gateway router from `configs/secure/router.json5` on a free loopback port, and the endpoint to reach it.
fn router(pki: &Pki) -> (Session, String) {
    let mut cfg = zenoh::Config::from_file(secure_dir().join("router.json5")).expect("router.json5 loads");
    set(&mut cfg, "listen/endpoints", r#"["tls/127.0.0.1:0"]"#);
    set(&mut cfg, "transport/link/tls/root_ca_certificate", &json(&pki.path("ca.pem")));
    set(&mut cfg, "transport/link/tls/listen_certificate", &json(&pki.path("router.pem")));
    set(&mut cfg, "transport/link/tls/listen_private_key", &json(&pki.path("router-key.pem")));
    let credentials = secure_dir().join("credentials.txt");
    set(&mut cfg, "transport/auth/usrpwd/dictionary_file", &json(credentials.to_str().expect("UTF-8 path")));
    let session = zenoh::open(cfg).wait().expect("the secure router starts");
    let port = session
        .info()
        .locators()
        .wait()
        .iter()
        .find_map(|l| l.as_str().strip_prefix("tls/127.0.0.1:").map(str::to_owned))
        .expect("a TLS locator");
    (session, format!("tls/localhost:{port}"))
}

/// How a client presents itself: which certificate (by file stem, none for no certificate) and which login.
struct Identity<'a> {
    cert: Option<&'a str>,
    user: &'a str,
    password: &'a str,
}

/// A client from `configs/secure/<role>.json5`, reaching `endpoint`, optionally with another identity than
/// the file's.
fn client(pki: &Pki, role: &str, endpoint: &str, identity: Option<Identity<'_>>) -> zenoh::Result<Session> {
    let mut cfg = zenoh::Config::from_file(secure_dir().join(format!("{role}.json5"))).expect("client config loads");
    set(&mut cfg, "connect/endpoints", &format!("[{}]", json(endpoint)));
    set(&mut cfg, "transport/link/tls/root_ca_certificate", &json(&pki.path("ca.pem")));
    let file_cert = cfg
        .get_json("transport/link/tls/connect_certificate")
        .ok()
        .and_then(|v| serde_json::from_str::<String>(&v).ok())
        .expect("the role's certificate path");
    let file_stem = Path::new(&file_cert).file_stem().and_then(|s| s.to_str()).expect("cert file name").to_owned();
    let cert = match &identity {
        Some(id) => id.cert.map(str::to_owned),
        None => Some(file_stem),
    };
    match cert {
        Some(stem) => {
            set(&mut cfg, "transport/link/tls/connect_certificate", &json(&pki.path(&format!("{stem}.pem"))));
            set(&mut cfg, "transport/link/tls/connect_private_key", &json(&pki.path(&format!("{stem}-key.pem"))));
        }
        None => {
            set(&mut cfg, "transport/link/tls/connect_certificate", "null");
            set(&mut cfg, "transport/link/tls/connect_private_key", "null");
        }
    }
    if let Some(id) = identity {
        set(&mut cfg, "transport/auth/usrpwd/user", &json(id.user));
        set(&mut cfg, "transport/auth/usrpwd/password", &json(id.password));
    }
    zenoh::open(cfg).wait()
}

fn payloads(sub: &zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<Sample>>) -> Vec<String> {
    let mut out = vec![];
    while let Ok(Some(s)) = sub.recv_timeout(WAIT) {
        out.push(s.payload().try_to_string().expect("UTF-8").into_owned());
    }
    out
}

fn put(session: &Session, key: &str, value: &str) {
    // A denied put is dropped by the router, silently for the publisher: the put itself succeeds.
    // Remote only: a session's own subscribers would otherwise get its put without the router being asked.
    session.put(key, value).allowed_destination(Locality::Remote).wait().expect("put");
}

#[test]
fn nodes_without_the_deployments_credentials_cannot_connect() {
    let pki = Pki::new();
    let (_router, endpoint) = router(&pki);
    // The valid identity connects, so the refusals below are about the credentials alone.
    client(&pki, "operator", &endpoint, None).expect("alice, with her certificate and password, connects");

    let no_cert = Identity { cert: None, user: "alice", password: "alice-secret" };
    assert!(client(&pki, "operator", &endpoint, Some(no_cert)).is_err(), "a client without a certificate connected");
    let rogue = Identity { cert: Some("rogue-operator-alice"), user: "alice", password: "alice-secret" };
    assert!(client(&pki, "operator", &endpoint, Some(rogue)).is_err(), "a certificate from another CA connected");
    let wrong_password = Identity { cert: Some("operator-alice"), user: "alice", password: "guess" };
    assert!(client(&pki, "operator", &endpoint, Some(wrong_password)).is_err(), "a wrong password connected");
    let plain = endpoint.replace("tls/", "tcp/");
    assert!(client(&pki, "operator", &plain, None).is_err(), "a plain TCP client connected");
}

#[test]
fn only_the_bridge_can_command_the_robot() {
    let pki = Pki::new();
    let (_router, endpoint) = router(&pki);
    let robot = client(&pki, "robot", &endpoint, None).expect("robot connects");
    let recorder = client(&pki, "recorder", &endpoint, None).expect("recorder connects");
    let bridge = client(&pki, "bridge", &endpoint, None).expect("bridge connects");
    let alice = client(&pki, "operator", &endpoint, None).expect("operator connects");
    // Alice's valid certificate with the bridge's (stolen) password: neither the certificate's nor the login's
    // identity alone is the bridge's.
    let mixed = client(
        &pki,
        "operator",
        &endpoint,
        Some(Identity { cert: Some("operator-alice"), user: "bridge", password: "bridge-secret" }),
    )
    .expect("a valid certificate and a valid login connect");

    let robot_sub = robot.declare_subscriber(COMMAND).wait().expect("robot subscribes to its commands");
    let recorder_sub = recorder.declare_subscriber(COMMAND).wait().expect("recorder subscribes");
    std::thread::sleep(SETTLE);

    put(&alice, COMMAND, "from alice");
    put(&mixed, COMMAND, "from alice's certificate with the bridge's login");
    put(&recorder, COMMAND, "from the recorder");
    // The robot itself cannot inject commands for other subscribers either.
    put(&robot, COMMAND, "from the robot");
    std::thread::sleep(SETTLE);
    put(&bridge, COMMAND, "from the bridge");

    assert_eq!(
        payloads(&robot_sub),
        ["from the bridge"],
        "the robot received commands from an identity other than the bridge"
    );
    assert_eq!(payloads(&recorder_sub), ["from the bridge"]);
}

#[test]
fn allowed_paths_work_and_roles_stay_in_their_lanes() {
    let pki = Pki::new();
    let (_router, endpoint) = router(&pki);
    let robot = client(&pki, "robot", &endpoint, None).expect("robot connects");
    let bridge = client(&pki, "bridge", &endpoint, None).expect("bridge connects");
    let alice = client(&pki, "operator", &endpoint, None).expect("operator connects");
    let recorder = client(&pki, "recorder", &endpoint, None).expect("recorder connects");

    let bridge_glove = bridge.declare_subscriber(GLOVE).wait().expect("subscribe");
    let bridge_pose = bridge.declare_subscriber(POSE).wait().expect("subscribe");
    let bridge_state = bridge.declare_subscriber(STATE).wait().expect("subscribe");
    let alice_state = alice.declare_subscriber(STATE).wait().expect("subscribe");
    let recorder_glove = recorder.declare_subscriber(GLOVE).wait().expect("subscribe");
    let alice_status = alice.declare_subscriber(STATUS).wait().expect("subscribe");
    let _status = bridge
        .declare_queryable(STATUS)
        .callback(|q| {
            let _ = q.reply(q.key_expr().clone(), "tracking").wait();
        })
        .wait()
        .expect("queryable");
    let _token = robot.liveliness().declare_token("teleglove/alive/robot/paper/arm").wait().expect("token");
    // Nobody but the glove may announce a glove.
    let _fake = robot.liveliness().declare_token("teleglove/alive/glove/alice/right").wait().expect("token");
    std::thread::sleep(SETTLE);

    // Allowed: operator → glove and pose, robot → state, bridge → status.
    put(&alice, GLOVE, "glove frame");
    put(&alice, POSE, "tracker pose");
    put(&robot, STATE, "joint state");
    put(&bridge, STATUS, "status");
    // Denied: the bridge and the robot cannot forge glove frames, the operator cannot forge a robot's state.
    put(&bridge, GLOVE, "forged by the bridge");
    put(&robot, GLOVE, "forged by the robot");
    put(&alice, STATE, "forged by alice");

    assert_eq!(payloads(&bridge_glove), ["glove frame"]);
    assert_eq!(payloads(&bridge_pose), ["tracker pose"]);
    assert_eq!(payloads(&recorder_glove), ["glove frame"]);
    assert_eq!(payloads(&bridge_state), ["joint state"]);
    assert_eq!(payloads(&alice_state), ["joint state"]);
    assert_eq!(payloads(&alice_status), ["status"]);

    let replies: Vec<String> = alice
        .get(STATUS)
        .wait()
        .expect("query")
        .iter()
        .filter_map(|r| r.into_result().ok())
        .map(|s| s.payload().try_to_string().expect("UTF-8").into_owned())
        .collect();
    assert_eq!(replies, ["tracking"], "the operator could not query the bridge's status");

    // Who is alive, as the bridge sees it: the robot's own token, not the glove token it tried to forge.
    let tokens: Vec<String> = bridge
        .liveliness()
        .get("teleglove/alive/**")
        .wait()
        .expect("liveliness query")
        .iter()
        .filter_map(|r| r.into_result().ok())
        .map(|s| s.key_expr().as_str().to_owned())
        .collect();
    assert_eq!(tokens, ["teleglove/alive/robot/paper/arm"], "liveliness: only the robot's own token may pass");
}

/// The latched stop of an arm: only the operator and the `safety` identity may put it (or its reset); the bridge
/// and the recorder receive it; the robot, the recorder, the bridge and a client with the safety certificate but
/// the recorder's login cannot put it. `safety` may read the status (to confirm), and put nothing else.
#[test]
fn only_the_operator_and_safety_may_stop_an_arm() {
    const STOP: &str = "teleglove/paper/arm/stop";
    let pki = Pki::new();
    let (_router, endpoint) = router(&pki);
    let robot = client(&pki, "robot", &endpoint, None).expect("robot connects");
    let bridge = client(&pki, "bridge", &endpoint, None).expect("bridge connects");
    let alice = client(&pki, "operator", &endpoint, None).expect("operator connects");
    let recorder = client(&pki, "recorder", &endpoint, None).expect("recorder connects");
    let safety = client(&pki, "safety", &endpoint, None).expect("safety connects");
    let mixed = client(
        &pki,
        "safety",
        &endpoint,
        Some(Identity { cert: Some("safety"), user: "recorder", password: "recorder-secret" }),
    )
    .expect("a valid certificate and a valid login connect");
    let bridge_stop = bridge.declare_subscriber(STOP).wait().expect("subscribe");
    let recorder_stop = recorder.declare_subscriber(STOP).wait().expect("subscribe");
    let robot_command = robot.declare_subscriber(COMMAND).wait().expect("subscribe");
    let _status = bridge
        .declare_queryable(STATUS)
        .callback(|q| {
            let _ = q.reply(q.key_expr().clone(), "stopped").wait();
        })
        .wait()
        .expect("queryable");
    std::thread::sleep(SETTLE);

    put(&robot, STOP, "from the robot");
    put(&recorder, STOP, "from the recorder");
    put(&bridge, STOP, "from the bridge");
    put(&mixed, STOP, "from the safety certificate with the recorder's login");
    put(&safety, COMMAND, "a command from safety");
    put(&safety, GLOVE, "a glove frame from safety");
    std::thread::sleep(SETTLE);
    put(&alice, STOP, "from alice");
    put(&safety, STOP, "from safety");

    // Two publishers: their order is not given.
    let sorted = |mut v: Vec<String>| {
        v.sort();
        v
    };
    assert_eq!(sorted(payloads(&bridge_stop)), ["from alice", "from safety"]);
    assert_eq!(sorted(payloads(&recorder_stop)), ["from alice", "from safety"]);
    assert!(payloads(&robot_command).is_empty(), "safety put a command");
    let replies: Vec<String> = safety
        .get(STATUS)
        .wait()
        .expect("query")
        .iter()
        .filter_map(|r| r.into_result().ok())
        .map(|s| s.payload().try_to_string().expect("UTF-8").into_owned())
        .collect();
    assert_eq!(replies, ["stopped"], "safety could not query the bridge's status");
}

#[test]
fn the_ros2_command_topics_are_the_bridges_alone() {
    use teleglove_zenoh_bridge::ros2::{Distro, Ros2Controller, Ros2Topics, RosType, rmw_zenoh_key, ros2dds_key};

    let pki = Pki::new();
    let (_router, endpoint) = router(&pki);
    let robot = client(&pki, "robot", &endpoint, None).expect("robot connects");
    let bridge = client(&pki, "bridge", &endpoint, None).expect("bridge connects");
    let alice = client(&pki, "operator", &endpoint, None).expect("operator connects");

    // The keys `teleglove bridge --ros2` puts on: both profiles, the default topics and the per-robot ones.
    let mut keys = Vec::new();
    let per_controller =
        [Ros2Controller::Trajectory, Ros2Controller::Forward].map(|c| (c, Ros2Topics::for_controller(c)));
    for (controller, topics) in
        per_controller.iter().flat_map(|(c, t)| [(*c, t.clone()), (*c, t.under(&["paper", "arm"]))])
    {
        let ty = controller.ros_type();
        for (topic, ty) in [(&topics.joint_state, RosType::JointState), (&topics.arm, ty), (&topics.hand, ty)] {
            for distro in [Distro::Jazzy, Distro::Humble] {
                keys.push(rmw_zenoh_key(0, topic, ty, distro).expect("rmw_zenoh key"));
            }
            keys.push(ros2dds_key("", topic).expect("ros2dds key"));
        }
    }
    keys.sort();
    keys.dedup();
    let subs: Vec<_> =
        keys.iter().map(|k| robot.declare_subscriber(k.as_str()).wait().expect("robot subscribes")).collect();
    std::thread::sleep(SETTLE);
    for key in &keys {
        put(&alice, key, "from alice");
        put(&bridge, key, "from the bridge");
    }
    // One wait for all of them (each subscriber drained without its own timeout: there are dozens of keys).
    std::thread::sleep(WAIT);
    for (key, sub) in keys.iter().zip(&subs) {
        let mut got = vec![];
        while let Ok(Some(s)) = sub.try_recv() {
            got.push(s.payload().try_to_string().expect("UTF-8").into_owned());
        }
        assert_eq!(got, ["from the bridge"], "on {key}");
    }
}

/// The ROS 2 closed loop and graph through the secure router: the robot's measured `sensor_msgs/msg/JointState`
/// (rmw_zenoh's and ros2dds's keys) reaches the bridge from the robot alone, and the bridge's rmw_zenoh graph tokens
/// (`@ros2_lv/...`, node and subscription) pass the router to every identity that watches the graph.
#[test]
fn the_ros2_graph_and_joint_states_pass_the_router() {
    use teleglove_zenoh_bridge::ros2::{
        Distro, RosType,
        graph::{EntityKind, NodeIdentity, Qos, parse_token},
        rmw_zenoh_key, ros2dds_key,
    };

    let pki = Pki::new();
    let (_router, endpoint) = router(&pki);
    let robot = client(&pki, "robot", &endpoint, None).expect("robot connects");
    let bridge = client(&pki, "bridge", &endpoint, None).expect("bridge connects");
    let alice = client(&pki, "operator", &endpoint, None).expect("operator connects");

    let keys = [
        rmw_zenoh_key(0, "/joint_states", RosType::JointState, Distro::Jazzy).expect("rmw_zenoh key"),
        rmw_zenoh_key(0, "/paper/arm/joint_states", RosType::JointState, Distro::Humble).expect("rmw_zenoh key"),
        ros2dds_key("", "/joint_states").expect("ros2dds key"),
    ];
    let subs: Vec<_> =
        keys.iter().map(|k| bridge.declare_subscriber(k.as_str()).wait().expect("bridge subscribes")).collect();
    let node = NodeIdentity::new(0, bridge.zid().to_string(), "teleglove_bridge", "/").expect("node");
    let subscription = node
        .topic_token(
            1,
            EntityKind::Subscription,
            "/joint_states",
            RosType::JointState,
            Distro::Jazzy,
            Qos::SUBSCRIPTION,
        )
        .expect("token");
    let _node_token = bridge.liveliness().declare_token(node.node_token()).wait().expect("node token");
    let _sub_token = bridge.liveliness().declare_token(subscription.as_str()).wait().expect("subscription token");
    std::thread::sleep(SETTLE);
    for key in &keys {
        put(&alice, key, "forged by alice");
        put(&robot, key, "measured by the robot");
    }
    for (key, sub) in keys.iter().zip(&subs) {
        assert_eq!(payloads(sub), ["measured by the robot"], "on {key}");
    }
    // The graph as the operator's station (or a ROS 2 tool) sees it through the router.
    let mut seen: Vec<String> = alice
        .liveliness()
        .get("@ros2_lv/0/**")
        .wait()
        .expect("liveliness query")
        .iter()
        .filter_map(|r| r.into_result().ok())
        .map(|s| s.key_expr().as_str().to_owned())
        .collect();
    seen.sort();
    let mut want = vec![node.node_token(), subscription.clone()];
    want.sort();
    assert_eq!(seen, want, "the bridge's graph tokens did not pass the router");
    let parsed = parse_token(&subscription).expect("an rmw_zenoh token");
    assert_eq!((parsed.kind.as_str(), parsed.topic.map(|t| t.0)), ("MS", Some("/joint_states".to_owned())));
}

/// A forged joint command: a valid FlatBuffers `JointCommand` for the paper arm whose positions are far outside
/// every limit, so that the robot counts it as a violation if it ever gets it.
fn forged_command(seq: u64) -> Vec<u8> {
    use teleglove_zenoh_bridge::wire::{self, Body, Command, ControlState, Message};
    let n = teleglove_core::robot::Robot::preset("paper").expect("preset").joint_names().len() + 15;
    wire::encode(&Message {
        sent_ns: wire::now_ns(),
        body: Body::Command(Command {
            seq,
            t: seq as f64 * 1e-3,
            positions: vec![100.0; n],
            velocities: vec![0.0; n],
            accelerations: vec![0.0; n],
            state: ControlState::Tracking,
            glove_seq: seq,
            glove_sent_ns: 0,
        }),
    })
}

/// The key case with the real nodes: `teleglove router`, `bridge`, `robot` and `emulate --publish` processes, each
/// run with its file from `configs/secure/` as it is (working directory: this test's PKI, `-e`/`-l` for the
/// ports). The emulated operator's glove drives the robot through the router; meanwhile alice's certificate with
/// her own login and with the bridge's stolen login floods the robot's command key with forged commands. The
/// robot gets the bridge's commands and no forged one (its limit checker would count them); a client without a
/// certificate cannot even connect.
#[test]
fn real_nodes_only_the_bridge_commands_the_robot() {
    let _serial = crate::nodes::one_at_a_time();
    use crate::nodes::{Node, args, free_port};

    let pki = Pki::new();
    let port = free_port();
    let cfg = |role: &str| secure_dir().join(format!("{role}.json5")).to_str().expect("UTF-8 path").to_owned();
    let endpoint = format!("tls/localhost:{port}");
    let node = |name: &str, mut a: Vec<String>, role: &str, flag: &str, ep: &str| {
        a.extend(["-c".into(), cfg(role), flag.into(), ep.into()]);
        Node::spawn_in(name, &a, Some(&pki.dir))
    };
    let router = node("router", args(&["router"]), "router", "-l", &format!("tls/127.0.0.1:{port}"));
    std::thread::sleep(Duration::from_millis(800));
    let bridge = node("bridge", args(&["bridge", "--pair", "alice/right=paper/arm"]), "bridge", "-e", &endpoint);
    let robot = node("robot", args(&["robot", "--name", "paper", "--arm", "arm"]), "robot", "-e", &endpoint);

    assert!(
        client(&pki, "operator", &endpoint, Some(Identity { cert: None, user: "alice", password: "alice-secret" }))
            .is_err(),
        "a client without a certificate connected to the real router"
    );
    let alice = client(&pki, "operator", &endpoint, None).expect("alice connects");
    let stolen = client(
        &pki,
        "operator",
        &endpoint,
        Some(Identity { cert: Some("operator-alice"), user: "bridge", password: "bridge-secret" }),
    )
    .expect("a valid certificate and a valid login connect");
    std::thread::sleep(Duration::from_secs(1));

    let glove = node(
        "glove",
        args(&[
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
            "2",
            "--seed",
            "5",
        ]),
        "operator",
        "-e",
        &endpoint,
    );
    // Forgeries while the real commands flow, interleaved with them.
    let mut forged = 0u64;
    for i in 0..100u64 {
        for (attacker, seq) in [(&alice, 1_000_000 + i), (&stolen, 2_000_000 + i)] {
            attacker
                .put(COMMAND, forged_command(seq))
                .allowed_destination(Locality::Remote)
                .wait()
                .expect("a denied put still succeeds for its publisher");
            forged += 1;
        }
        std::thread::sleep(Duration::from_millis(15));
    }
    let glove = glove.wait_json(Duration::from_secs(30));
    std::thread::sleep(Duration::from_millis(500));
    let bridge = bridge.interrupt();
    let robot = robot.interrupt();
    drop(router);

    let frames = glove["frames"].as_u64().expect("frames");
    let c = &bridge["pairs"][0]["counters"];
    // The operator's path works through the secured router, and loses nothing: the glove publishes with Block.
    // (zenoh 1.10.2's own TLS link lost 5-20 % here, frames and commands alike, whenever the bridge's link broke
    // under full-duplex load: vendor/zenoh-link-tls/PATCH.md.)
    let got = c["glove_frames"].as_u64().expect("glove_frames");
    assert_eq!(got, frames, "only {got} of {frames} glove frames reached the bridge: {bridge}");
    assert_eq!(c["glove_gaps"], 0, "glove frames missing at the bridge: {bridge}");
    let commands = c["commands"].as_u64().expect("commands");
    let received = robot["commands"].as_u64().expect("commands");
    assert!(received > frames, "the allowed path failed: the robot got {received} commands: {robot}");
    assert!(received <= commands, "the robot got {received} commands, the bridge sent {commands}: {robot}");
    assert_eq!(robot["limit_violations"], 0, "{forged} forged commands sent; the robot received some: {robot}");
    assert_eq!(robot["bad_messages"], 0, "{robot}");
}
