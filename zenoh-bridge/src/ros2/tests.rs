//! Golden vectors and round trips of the ROS 2 profile.

use proptest::prelude::*;

use super::*;

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn names(n: &[&str]) -> Vec<String> {
    n.iter().map(|s| s.to_string()).collect()
}

/// Bytes written by the `rosbags` package's `serialize_cdr` (an independent implementation), from the notes.
const JOINT_STATE_GOLDEN: &str = "00010000010000000200000005000000626173650000000002000000030000006a310000030000006a32\
                                  00000200000000000000000000000000e03f000000000000f0bf0000000000000000";
const JOINT_TRAJECTORY_GOLDEN: &str = "00010000010000000200000005000000626173650000000002000000030000006a310000030000006a32\
                                       000001000000020000009a9999999999b93f9a9999999999c93f000000000000000000000000000000\
                                       0080969800";

fn golden_state() -> JointState {
    JointState {
        header: Header { stamp: Time { sec: 1, nanosec: 2 }, frame_id: "base".into() },
        name: names(&["j1", "j2"]),
        position: vec![0.5, -1.0],
        ..Default::default()
    }
}

fn golden_trajectory() -> JointTrajectory {
    JointTrajectory {
        header: Header { stamp: Time { sec: 1, nanosec: 2 }, frame_id: "base".into() },
        joint_names: names(&["j1", "j2"]),
        points: vec![JointTrajectoryPoint {
            positions: vec![0.1, 0.2],
            time_from_start: Duration { sec: 0, nanosec: 10_000_000 },
            ..Default::default()
        }],
    }
}

#[test]
fn joint_state_matches_golden() {
    let bytes = golden_state().to_cdr().unwrap();
    assert_eq!(bytes.len(), 76);
    assert_eq!(hex(&bytes), JOINT_STATE_GOLDEN);
    assert_eq!(JointState::from_cdr(&bytes).unwrap(), golden_state());
}

#[test]
fn joint_trajectory_matches_golden() {
    let bytes = golden_trajectory().to_cdr().unwrap();
    assert_eq!(bytes.len(), 88);
    assert_eq!(hex(&bytes), JOINT_TRAJECTORY_GOLDEN);
    assert_eq!(JointTrajectory::from_cdr(&bytes).unwrap(), golden_trajectory());
}

#[test]
fn encode_helpers_match_messages() {
    let stamp = Time { sec: 1, nanosec: 2 };
    let state = encode_joint_state(&names(&["j1", "j2"]), &[0.5, -1.0], &[], stamp).unwrap();
    let mut expected = golden_state();
    expected.header.frame_id.clear();
    assert_eq!(JointState::from_cdr(&state).unwrap(), expected);
    let traj =
        encode_joint_trajectory(&names(&["j1", "j2"]), &[0.1, 0.2], &[], &[], Duration::from_secs_f64(0.01).unwrap())
            .unwrap();
    let mut expected = golden_trajectory();
    expected.header = Header::default();
    assert_eq!(JointTrajectory::from_cdr(&traj).unwrap(), expected);
}

#[test]
fn big_endian_bodies_decode() {
    // The same JointState as the golden vector, written big-endian by hand.
    let mut be = vec![0x00, 0x00, 0x00, 0x00];
    be.extend_from_slice(&1i32.to_be_bytes());
    be.extend_from_slice(&2u32.to_be_bytes());
    be.extend_from_slice(&5u32.to_be_bytes());
    be.extend_from_slice(b"base\0\0\0\0");
    be.extend_from_slice(&2u32.to_be_bytes());
    be.extend_from_slice(&3u32.to_be_bytes());
    be.extend_from_slice(b"j1\0\0");
    be.extend_from_slice(&3u32.to_be_bytes());
    be.extend_from_slice(b"j2\0\0");
    be.extend_from_slice(&2u32.to_be_bytes());
    be.extend_from_slice(&[0; 4]);
    be.extend_from_slice(&0.5f64.to_be_bytes());
    be.extend_from_slice(&(-1.0f64).to_be_bytes());
    be.extend_from_slice(&[0; 8]);
    assert_eq!(JointState::from_cdr(&be).unwrap(), golden_state());
}

#[track_caller]
fn check_encode_error(msg: JointState, expect: Ros2Error) {
    assert_eq!(msg.to_cdr().unwrap_err(), expect);
}

#[test]
fn invalid_messages_are_refused() {
    let mut m = golden_state();
    m.position[1] = f64::NAN;
    let err = m.to_cdr().unwrap_err();
    assert!(matches!(err, Ros2Error::NotFinite { field: "position", index: 1, .. }), "{err}");
    let mut m = golden_state();
    m.velocity = vec![1.0];
    check_encode_error(m, Ros2Error::LengthMismatch { field: "velocity", len: 1, expected: 2 });
    let mut m = golden_state();
    m.name[0] = "a\0b".into();
    check_encode_error(m, Ros2Error::NulInString { value: "a\0b".into() });
    let mut m = golden_state();
    m.header.stamp.nanosec = 1_000_000_000;
    check_encode_error(m, Ros2Error::BadNanosec { nanosec: 1_000_000_000 });
    assert!(matches!(
        encode_joint_state(&names(&["a", "b"]), &[1.0], &[], Time::default()),
        Err(Ros2Error::LengthMismatch { field: "position", len: 1, expected: 2 })
    ));
    assert!(matches!(
        encode_joint_state(&names(&["a"]), &[f64::INFINITY], &[], Time::default()),
        Err(Ros2Error::NotFinite { .. })
    ));
    let mut t = golden_trajectory();
    t.points.push(t.points[0].clone());
    assert!(matches!(t.to_cdr(), Err(Ros2Error::TimeNotIncreasing { .. })));
    assert!(Time::from_secs_f64(f64::NAN).is_err());
    assert!(Time::from_nanos(i64::MAX).is_err());
}

#[test]
fn corrupt_bytes_give_errors() {
    let good = golden_state().to_cdr().unwrap();
    // Every truncation fails cleanly (the last 4 bytes are an empty effort array, so dropping fewer is caught
    // by the count, not by padding).
    for len in 0..good.len() {
        assert!(JointState::from_cdr(&good[..len]).is_err(), "truncated to {len}");
    }
    let mut bad = good.clone();
    bad[1] = 0x07;
    assert!(matches!(JointState::from_cdr(&bad), Err(Ros2Error::Encapsulation { .. })));
    // A name count of 2^31 must be refused before allocating.
    let mut bad = good.clone();
    bad[4 + 20..4 + 24].copy_from_slice(&0x8000_0000u32.to_le_bytes());
    assert!(matches!(JointState::from_cdr(&bad), Err(Ros2Error::BadLength { .. })));
    let mut long = good.clone();
    long.extend_from_slice(&[0; 8]);
    assert!(matches!(JointState::from_cdr(&long), Err(Ros2Error::TrailingBytes { len: 8 })));
    // A JointState is not a JointTrajectory.
    assert!(JointTrajectory::from_cdr(&good).is_err());
}

#[test]
fn rmw_zenoh_keys() {
    let check = |domain, topic, ty, distro, expect: &str| {
        assert_eq!(rmw_zenoh_key(domain, topic, ty, distro).unwrap(), expect);
    };
    check(
        0,
        "/joint_states",
        RosType::JointState,
        Distro::Jazzy,
        "0/joint_states/sensor_msgs::msg::dds_::JointState_/\
         RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
    );
    check(
        42,
        "/bot1/arm_controller/joint_trajectory",
        RosType::JointTrajectory,
        Distro::Jazzy,
        "42/bot1/arm_controller/joint_trajectory/trajectory_msgs::msg::dds_::JointTrajectory_/\
         RIHS01_179b33eba59d676f6d967ac71fe35e7ca2f64b2f3928f4a018cec115e213796e",
    );
    check(
        0,
        "joint_states",
        RosType::JointState,
        Distro::Humble,
        "0/joint_states/sensor_msgs::msg::dds_::JointState_/TypeHashNotSupported",
    );
    for bad in ["", "/", "/a//b", "/a/", "/1a", "/a/*", "/a/**", "/a b", "/a$b", "/a?b", "/ä"] {
        assert!(rmw_zenoh_key(0, bad, RosType::JointState, Distro::Jazzy).is_err(), "{bad:?}");
    }
    assert_eq!(
        rmw_zenoh_key(233, "/a", RosType::JointState, Distro::Jazzy),
        Err(Ros2Error::BadDomain { domain_id: 233 })
    );
}

#[test]
fn ros2dds_keys() {
    assert_eq!(ros2dds_key("", "/arm_controller/joint_trajectory").unwrap(), "arm_controller/joint_trajectory");
    assert_eq!(ros2dds_key("/", "joint_states").unwrap(), "joint_states");
    assert_eq!(
        ros2dds_key("/bot1", "/arm_controller/joint_trajectory").unwrap(),
        "bot1/arm_controller/joint_trajectory"
    );
    assert!(ros2dds_key("bot1", "/a").is_err());
    assert!(ros2dds_key("/bot1/", "/a").is_err());
    assert_eq!(qualify("/ns", "rel/topic").unwrap(), "ns/rel/topic");
    assert_eq!(qualify("/ns", "/abs").unwrap(), "abs");
}

#[test]
fn attachment_layout() {
    // The bytes zenoh_ext::z_serialize(&(1i64, ts, (0..16).collect::<Vec<u8>>())) gives (from the notes).
    let ts = i64::from_le_bytes([0x00, 0x2a, 0x36, 0xfe, 0x9c, 0x97, 0x17, 0x17]);
    let gid = Gid(std::array::from_fn(|i| i as u8));
    let a = Attachment { sequence_number: 1, source_timestamp_ns: ts, gid };
    let bytes = a.to_bytes();
    assert_eq!(hex(&bytes), "0100000000000000002a36fe9c97171710000102030405060708090a0b0c0d0e0f");
    assert_eq!(Attachment::from_bytes(&bytes).unwrap(), a);
    assert!(Attachment::from_bytes(&bytes[..32]).is_err());
    let mut bad = bytes;
    bad[16] = 15;
    assert!(Attachment::from_bytes(&bad).is_err());
}

#[test]
fn gids_are_distinct_and_stable() {
    let a = Gid::from_parts(&[1; 16], 1);
    assert_eq!(a, Gid::from_parts(&[1; 16], 1));
    assert_ne!(a, Gid::from_parts(&[1; 16], 2));
    assert_ne!(a, Gid::from_parts(&[2; 16], 1));
}

fn point(after_s: f64, base: f64) -> PlannedPoint {
    PlannedPoint { after_s, pos: vec![base, base + 0.1, 0.3], vel: vec![0.5, 0.6, 0.7], acc: vec![-1.0, 0.0, 1.0] }
}

#[test]
fn output_samples_follow_the_profile() {
    let joints = names(&["shoulder_1", "elbow", "index_mcp"]);
    let trajectory = Ros2Controller::Trajectory;
    let mut out =
        Ros2Output::new(&Ros2Profile::default(), &Ros2Topics::default(), trajectory, joints.clone(), 2, [3; 16])
            .unwrap();
    for seq in 1..=3i64 {
        let now_ns = 1_700_000_000_123_456_789 + seq;
        let state = out.commanded_state(now_ns, &[0.1, 0.2, 0.3], &[0.3, 0.4, 0.5]).unwrap();
        assert_eq!(state.key, rmw_zenoh_key(0, "/joint_commands", RosType::JointState, Distro::Jazzy).unwrap());
        let s = JointState::from_cdr(&state.payload).unwrap();
        assert_eq!((s.name, s.position, s.velocity), (joints.clone(), vec![0.1, 0.2, 0.3], vec![0.3, 0.4, 0.5]));
        assert_eq!(s.header.stamp.as_nanos(), now_ns);
        let horizon = [point(0.005, 0.1), point(0.010, 0.2)];
        let [arm, hand] = <[_; 2]>::try_from(out.trajectory(now_ns, &horizon).unwrap()).unwrap();
        assert_eq!(
            arm.key,
            rmw_zenoh_key(0, "/arm_controller/joint_trajectory", RosType::JointTrajectory, Distro::Jazzy).unwrap()
        );
        let t = JointTrajectory::from_cdr(&arm.payload).unwrap();
        assert_eq!(t.joint_names, joints[..2]);
        assert_eq!(t.header.stamp, Time::default(), "stamp zero: start on receipt");
        assert_eq!(t.points.len(), 2);
        assert_eq!(
            (t.points[1].positions.clone(), t.points[1].accelerations.clone()),
            (vec![0.2, 0.2 + 0.1], vec![-1.0, 0.0])
        );
        assert_eq!(t.points[0].time_from_start, Duration { sec: 0, nanosec: 5_000_000 });
        let h = JointTrajectory::from_cdr(&hand.payload).unwrap();
        assert_eq!((h.joint_names.as_slice(), h.points[0].velocities.as_slice()), (&joints[2..], &[0.7][..]));
        let (a, b) = (
            Attachment::from_bytes(&state.attachment.unwrap()).unwrap(),
            Attachment::from_bytes(&arm.attachment.unwrap()).unwrap(),
        );
        assert_eq!((a.sequence_number, b.sequence_number), (seq, seq));
        assert_eq!(a.source_timestamp_ns, now_ns);
        assert_ne!(a.gid, b.gid);
    }
    assert!(out.commanded_state(0, &[0.1], &[0.3]).is_err());
    assert!(out.commanded_state(0, &[0.1, f64::NAN, 0.0], &[0.3, 0.4, 0.0]).is_err());
    let mut nan = point(0.005, 0.1);
    nan.vel[1] = f64::NAN;
    assert!(out.trajectory(0, &[nan]).is_err());
    assert!(out.trajectory(0, &[point(0.01, 0.1), point(0.005, 0.1)]).is_err(), "times must increase");

    let dds = Ros2Profile::Ros2Dds { namespace: "/bot1".into() };
    let forward = Ros2Controller::Forward;
    let mut out = Ros2Output::new(&dds, &Ros2Topics::for_controller(forward), forward, joints, 2, [3; 16]).unwrap();
    let state = out.commanded_state(0, &[0.1, 0.2, 0.3], &[0.0; 3]).unwrap();
    assert_eq!((state.key.as_str(), state.attachment), ("bot1/joint_commands", None));
    let [arm, hand] = <[_; 2]>::try_from(out.forward(0, &[0.1, 0.2, 0.3]).unwrap()).unwrap();
    assert_eq!(arm.key, "bot1/forward_position_controller/commands");
    assert_eq!(hand.key, "bot1/hand_forward_position_controller/commands");
    assert_eq!(Float64MultiArray::from_cdr(&arm.payload).unwrap().data, vec![0.1, 0.2]);
    assert_eq!(Float64MultiArray::from_cdr(&hand.payload).unwrap().data, vec![0.3]);
}

#[test]
fn float64_multi_array_round_trips_with_a_layout() {
    let m = Float64MultiArray { dims: vec![("joints".into(), 7, 7)], data_offset: 0, data: vec![0.5; 7] };
    assert_eq!(Float64MultiArray::from_cdr(&m.to_cdr().unwrap()).unwrap(), m);
    assert!(Float64MultiArray { data: vec![f64::INFINITY], ..Default::default() }.to_cdr().is_err());
}

#[test]
fn profiles_parse() {
    assert_eq!("rmw-zenoh".parse::<Ros2Profile>().unwrap(), Ros2Profile::default());
    assert_eq!("ros2dds".parse::<Ros2Profile>().unwrap(), Ros2Profile::Ros2Dds { namespace: String::new() });
    assert!("dds".parse::<Ros2Profile>().is_err());
    assert_eq!("humble".parse::<Distro>().unwrap(), Distro::Humble);
}

fn finite() -> impl Strategy<Value = f64> {
    prop::num::f64::NORMAL | prop::num::f64::ZERO | prop::num::f64::SUBNORMAL
}

proptest! {
    #[test]
    fn joint_state_round_trips(
        stamp_ns in 0i64..i64::from(i32::MAX) * 1_000_000_000,
        frame in "[a-z_]{0,9}",
        joints in prop::collection::vec(("[a-zA-Z0-9_ -]{0,12}", finite(), finite(), finite()), 0..9),
        with_vel in any::<bool>(),
    ) {
        let msg = JointState {
            header: Header { stamp: Time::from_nanos(stamp_ns).unwrap(), frame_id: frame },
            name: joints.iter().map(|j| j.0.clone()).collect(),
            position: joints.iter().map(|j| j.1).collect(),
            velocity: if with_vel { joints.iter().map(|j| j.2).collect() } else { vec![] },
            effort: joints.iter().map(|j| j.3).collect(),
        };
        let bytes = msg.to_cdr().unwrap();
        prop_assert_eq!(JointState::from_cdr(&bytes).unwrap(), msg);
    }

    #[test]
    fn joint_trajectory_round_trips(
        n in 0usize..8,
        points in prop::collection::vec((prop::collection::vec(finite(), 8), 1u32..1_000_000), 0..5),
    ) {
        let mut t_ns = 0i64;
        let msg = JointTrajectory {
            header: Header::default(),
            joint_names: (0..n).map(|i| format!("joint_{i}")).collect(),
            points: points.iter().map(|(v, dt)| {
                t_ns += i64::from(*dt);
                JointTrajectoryPoint {
                    positions: v[..n].to_vec(),
                    velocities: v[..n].iter().map(|x| -x).collect(),
                    accelerations: vec![],
                    effort: vec![],
                    time_from_start: Duration::from_nanos(t_ns).unwrap(),
                }
            }).collect(),
        };
        let bytes = msg.to_cdr().unwrap();
        prop_assert_eq!(JointTrajectory::from_cdr(&bytes).unwrap(), msg);
    }

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        let mut framed = CDR_HEADER.to_vec();
        framed.extend_from_slice(&bytes);
        let _ = JointState::from_cdr(&framed);
        let _ = JointTrajectory::from_cdr(&framed);
        let _ = Attachment::from_bytes(&bytes);
    }
}

const CDR_HEADER: [u8; 4] = cdr::CDR_LE_HEADER;

#[test]
fn topics_under_a_robot_namespace_are_valid_ros2_names() {
    let t = Ros2Topics::default().under(&["paper", "arm"]);
    assert_eq!(t.joint_state, "/paper/arm/joint_commands");
    assert_eq!(t.arm, "/paper/arm/arm_controller/joint_trajectory");
    assert_eq!(t.hand, "/paper/arm/hand_controller/joint_trajectory");
    // Key chunks may hold characters a ROS 2 name may not, or start with a digit.
    let t = Ros2Topics::default().under(&["r-2", "7dof.arm"]);
    assert_eq!(t.joint_state, "/r_2/_7dof_arm/joint_commands");
    let profile = Ros2Profile::default();
    for topic in [&t.joint_state, &t.arm, &t.hand] {
        profile.key(topic, RosType::JointState).unwrap_or_else(|e| panic!("{topic}: {e}"));
    }
}

#[test]
fn controller_names_name_the_topics_and_bad_ones_are_refused() {
    let t = Ros2Topics::for_controllers(Ros2Controller::Trajectory, "joint_trajectory_controller", "gripper_ctrl");
    assert_eq!(t.arm, "/joint_trajectory_controller/joint_trajectory");
    assert_eq!(t.hand, "/gripper_ctrl/joint_trajectory");
    assert_eq!(t.joint_state, "/joint_commands");
    let t = Ros2Topics::for_controllers(Ros2Controller::Forward, "arm_fwd", "hand_fwd");
    assert_eq!((t.arm.as_str(), t.hand.as_str()), ("/arm_fwd/commands", "/hand_fwd/commands"));
    assert_eq!(
        Ros2Topics::for_controllers(Ros2Controller::Trajectory, "arm_controller", "hand_controller"),
        Ros2Topics::for_controller(Ros2Controller::Trajectory)
    );
    let joints: Vec<String> = ["a1", "a2", "f1"].map(String::from).into();
    let trajectory = Ros2Controller::Trajectory;
    for bad in ["7arm", "arm controller", "arm/**", "", "arm$"] {
        let topics = Ros2Topics::for_controllers(trajectory, bad, "hand_controller");
        let made = Ros2Output::new(&Ros2Profile::default(), &topics, trajectory, joints.clone(), 2, [3; 16]);
        assert!(matches!(made, Err(Ros2Error::BadName { .. })), "{bad:?}: {made:?}");
    }
}
