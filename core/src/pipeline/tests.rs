//! Tests of the trajectory generator and the pipeline.

use proptest::prelude::*;

use super::invariants::{InvariantChecker, Tolerance};
use super::trajectory::{PlanKind, Synchronisation, TrajectoryGenerator};
use crate::limits::JointLimits;

const DT: f64 = 1e-3;

fn limits(min: f64, max: f64, vel: f64, acc: f64, jerk: f64) -> JointLimits {
    JointLimits { min, max, max_vel: vel, max_acc: acc, max_jerk: jerk }
}

fn arm_limits() -> Vec<JointLimits> {
    (0..7).map(|i| limits(-2.0 - 0.1 * i as f64, 2.0, 1.5 + 0.1 * i as f64, 8.0, 80.0)).collect()
}

/// Steps `generator` `n` times, checking every row; returns the rows' final time.
#[track_caller]
fn run_checked(generator: &mut TrajectoryGenerator, checker: &mut InvariantChecker, t: &mut f64, n: usize) {
    for _ in 0..n {
        *t += DT;
        let s = generator.step();
        if let Err(v) = checker.check(*t, &s.pos, &s.vel, &s.acc) {
            panic!("{v}");
        }
    }
}

#[test]
fn reaches_target_time_synchronised() {
    let lim = arm_limits();
    let mut g = TrajectoryGenerator::new(DT, lim.clone(), Synchronisation::Time, &[0.0; 7]).unwrap();
    let target = [1.0, -0.5, 0.2, 0.0, 1.5, -1.9, 0.3];
    let outcome = g.set_target(&target);
    assert!(outcome.replanned && !outcome.clamped && !outcome.refused);
    let mut checker = InvariantChecker::new(lim, DT, Tolerance::default());
    let mut t = 0.0;
    checker.check(t, &g.state().pos, &g.state().vel, &g.state().acc).unwrap();
    let mut arrival = [None; 7];
    for k in 1..5000 {
        run_checked(&mut g, &mut checker, &mut t, 1);
        for (idx, a) in arrival.iter_mut().enumerate() {
            if a.is_none() && (g.state().pos[idx] - target[idx]).abs() < 1e-9 && g.state().vel[idx] == 0.0 {
                *a = Some(k);
            }
        }
    }
    assert_eq!(g.plan_kind(), None);
    for (idx, q) in target.iter().enumerate() {
        assert!((g.state().pos[idx] - q).abs() < 1e-9, "joint {idx}");
    }
    // Time synchronisation: every moving joint arrives in the same control period.
    let moving: Vec<usize> = (0..7).filter(|i| target[*i] != 0.0).map(|i| arrival[i].unwrap()).collect();
    assert!(moving.iter().all(|k| *k == moving[0]), "{moving:?}");
}

#[test]
fn target_beyond_limit_at_speed_stops_inside() {
    let lim = vec![limits(-1.0, 1.0, 2.0, 5.0, 50.0)];
    let mut g = TrajectoryGenerator::new(DT, lim.clone(), Synchronisation::Time, &[-1.0]).unwrap();
    let mut checker = InvariantChecker::new(lim, DT, Tolerance::default());
    let mut t = 0.0;
    // A target far beyond the upper limit: clamped, and the motion must brake in time.
    assert!(g.set_target(&[50.0]).clamped);
    run_checked(&mut g, &mut checker, &mut t, 700);
    assert!(g.state().vel[0] > 1.5, "should be fast by now: {:?}", g.state());
    // Keep pushing the target towards and past the limit while moving at speed.
    for k in 0..3000 {
        g.set_target(&[0.9 + 1e-3 * k as f64]);
        run_checked(&mut g, &mut checker, &mut t, 1);
    }
    assert!(g.state().pos[0] <= 1.0);
    assert!((g.state().pos[0] - 1.0).abs() < 1e-6);
}

#[test]
fn stop_is_smooth_and_at_rest() {
    let lim = arm_limits();
    let mut g = TrajectoryGenerator::new(DT, lim.clone(), Synchronisation::Time, &[0.0; 7]).unwrap();
    let mut checker = InvariantChecker::new(lim, DT, Tolerance::default());
    let mut t = 0.0;
    g.set_target(&[1.9; 7]);
    run_checked(&mut g, &mut checker, &mut t, 400);
    assert!(g.stop());
    assert_eq!(g.plan_kind(), Some(PlanKind::Stop));
    run_checked(&mut g, &mut checker, &mut t, 2000);
    assert!(g.state().is_at_rest());
    assert!(g.state().pos.iter().all(|q| *q < 1.9), "stopped before the old target: {:?}", g.state().pos);
    // Resume from rest without a jump.
    g.set_target(&[0.0; 7]);
    run_checked(&mut g, &mut checker, &mut t, 4000);
    assert!(g.state().pos.iter().all(|q| q.abs() < 1e-9));
}

#[test]
fn serde_round_trip_continues_bit_for_bit() {
    let lim = arm_limits();
    let mut g = TrajectoryGenerator::new(DT, lim, Synchronisation::Time, &[0.0; 7]).unwrap();
    g.set_target(&[1.0, -1.0, 0.5, 0.3, -0.2, 0.1, 1.2]);
    for _ in 0..123 {
        g.step();
    }
    let json = serde_json::to_string(&g).unwrap();
    let mut restored: TrajectoryGenerator = serde_json::from_str(&json).unwrap();
    let mut cloned = g.clone();
    for _ in 0..2000 {
        let a = g.step().clone();
        assert_eq!(&a, restored.step());
        assert_eq!(&a, cloned.step());
    }
}

#[test]
fn rejects_bad_construction() {
    let lim = arm_limits();
    assert!(TrajectoryGenerator::new(0.0, lim.clone(), Synchronisation::Time, &[0.0; 7]).is_err());
    assert!(TrajectoryGenerator::new(DT, lim.clone(), Synchronisation::Time, &[0.0; 6]).is_err());
    assert!(TrajectoryGenerator::new(DT, lim, Synchronisation::Time, &[f64::NAN; 7]).is_err());
    assert!(
        TrajectoryGenerator::new(DT, vec![limits(1.0, -1.0, 1.0, 1.0, 1.0)], Synchronisation::Time, &[0.0]).is_err()
    );
}

/// One command of a random stream fed to a generator.
#[derive(Debug, Clone)]
enum Command {
    Target(Vec<f64>),
    TargetVel(Vec<f64>, Vec<f64>),
    Track(Vec<f64>, Vec<f64>),
    Stop,
    Steps(usize),
}

fn garbage_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -3.0..3.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => -1e9..1e9f64,
        1 => Just(f64::MAX),
    ]
}

fn command(n: usize) -> impl Strategy<Value = Command> {
    prop_oneof![
        4 => proptest::collection::vec(garbage_value(), n).prop_map(Command::Target),
        4 => (proptest::collection::vec(garbage_value(), n), proptest::collection::vec(garbage_value(), n))
            .prop_map(|(q, v)| Command::TargetVel(q, v)),
        4 => (proptest::collection::vec(garbage_value(), n), proptest::collection::vec(garbage_value(), n))
            .prop_map(|(q, v)| Command::Track(q, v)),
        1 => Just(Command::Stop),
        4 => (1usize..60).prop_map(Command::Steps),
    ]
}

fn joint_limits() -> impl Strategy<Value = JointLimits> {
    (-3.0..0.5f64, 0.01..4.0f64, 0.1..5.0f64, 0.5..50.0f64, 5.0..2000.0f64)
        .prop_map(|(min, span, vel, acc, jerk)| limits(min, min + span, vel, acc, jerk))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, rng_seed: proptest::test_runner::RngSeed::Fixed(5), ..ProptestConfig::default() })]

    /// The safety invariants hold for any stream of targets, including garbage, for either synchronisation.
    #[test]
    fn invariants_hold_for_any_target_stream(
        lim in proptest::collection::vec(joint_limits(), 1..8),
        sync in prop_oneof![Just(Synchronisation::Time), Just(Synchronisation::Independent)],
        commands in proptest::collection::vec(command(8), 1..60),
        coast in prop_oneof![Just(0.0), 0.0..0.05f64],
        horizon in prop_oneof![Just(0.0), 0.0..0.05f64],
    ) {
        let n = lim.len();
        let initial: Vec<f64> = lim.iter().map(|l| l.mid()).collect();
        let mut g = TrajectoryGenerator::new(DT, lim.clone(), sync, &initial).unwrap();
        g.set_coast_s(coast);
        let mut checker = InvariantChecker::new(lim, DT, Tolerance::default());
        let mut t = 0.0;
        checker.check(t, &g.state().pos, &g.state().vel, &g.state().acc).unwrap();
        for c in commands {
            match c {
                Command::Target(v) => { g.set_target(&v[..n]); }
                Command::TargetVel(q, v) => { g.set_target_with_velocity(&q[..n], &v[..n]); }
                Command::Track(q, v) => { g.track(&q[..n], &v[..n], horizon); }
                Command::Stop => { g.stop(); }
                Command::Steps(k) => {
                    for _ in 0..k {
                        t += DT;
                        let s = g.step();
                        if let Err(v) = checker.check(t, &s.pos, &s.vel, &s.acc) {
                            return Err(TestCaseError::fail(v.to_string()));
                        }
                    }
                }
            }
            // One step after every command, so that retargeting every period is covered too.
            t += DT;
            let s = g.step();
            if let Err(v) = checker.check(t, &s.pos, &s.vel, &s.acc) {
                return Err(TestCaseError::fail(v.to_string()));
            }
        }
    }
}

#[test]
fn velocity_target_passes_through_and_then_stops() {
    let lim = vec![limits(-1.0, 1.0, 2.0, 10.0, 200.0)];
    let mut g = TrajectoryGenerator::new(DT, lim.clone(), Synchronisation::Time, &[0.0]).unwrap();
    g.set_coast_s(0.015);
    let mut checker = InvariantChecker::new(lim, DT, Tolerance::default());
    let mut t = 0.0;
    // A ramp target q = 0.5·t, sent at 100 Hz with its velocity, from rest: the generator catches up, then
    // follows it closely.
    let mut worst_late = 0.0f64;
    for k in 0..100 {
        let tk = k as f64 * 0.01;
        g.track(&[0.5 * tk], &[0.5], 0.01);
        for i in 0..10 {
            run_checked(&mut g, &mut checker, &mut t, 1);
            if k > 80 {
                let truth = 0.5 * (tk + (i + 1) as f64 * DT);
                worst_late = worst_late.max((g.state().pos[0] - truth).abs());
            }
        }
    }
    // After the start-up transient the lag is about a millisecond (measured 0.6 mrad at 0.5 rad/s).
    assert!(worst_late < 1.5e-3, "tracking error on a ramp {worst_late}");
    // No more targets: it stops, inside the limits, and comes to rest.
    run_checked(&mut g, &mut checker, &mut t, 2000);
    assert!(g.state().is_at_rest());
    // A fast target velocity towards a near limit is reduced so that the stop stays inside.
    g.set_target_with_velocity(&[0.99], &[2.0]);
    run_checked(&mut g, &mut checker, &mut t, 3000);
    assert!(g.state().is_at_rest() && g.state().pos[0] <= 1.0);
}

mod pipeline {
    use proptest::prelude::*;

    use crate::frame::{GloveData, GloveFrame, N_FINGERS, TrackerPose};
    use crate::hand::HandModel;
    use crate::pipeline::invariants::{InvariantChecker, Tolerance};
    use crate::pipeline::{CalibrationError, FingerMode, Pipeline, PipelineConfig, RowStatus};
    use crate::robot::Robot;

    pub(super) fn config(preset: &str) -> PipelineConfig {
        PipelineConfig::new(Robot::preset(preset).unwrap(), HandModel::human(0.19).unwrap())
    }

    fn checker(p: &Pipeline) -> InvariantChecker {
        let mut c = InvariantChecker::new(p.joint_limits(), p.control_period_s(), Tolerance::default());
        let row = p.row();
        c.check(row.t, &row.pos, &row.vel, &row.acc).unwrap();
        c
    }

    #[track_caller]
    fn step_checked(p: &mut Pipeline, c: &mut InvariantChecker) -> RowStatus {
        let row = p.step();
        if let Err(v) = c.check(row.t, &row.pos, &row.vel, &row.acc) {
            panic!("{v}");
        }
        row.status
    }

    /// The nominal reference hand pose (the one the nominal calibration maps onto the robot's home pose), moved by
    /// `offset` (m).
    fn hand(seq: u64, t: f64, offset: [f64; 3]) -> TrackerPose {
        let s = crate::pipeline::calibration::NOMINAL_OPERATOR_SHOULDER;
        let arm = 0.8 * crate::pipeline::calibration::NOMINAL_OPERATOR_ARM_M;
        TrackerPose {
            seq,
            t,
            position: [s[0] + arm + offset[0], s[1] + offset[1], s[2] + offset[2]],
            orientation: crate::pipeline::calibration::NOMINAL_HAND_ORIENTATION,
        }
    }

    fn glove(seq: u64, t: f64, flex: f64) -> GloveFrame {
        GloveFrame { seq, t, data: GloveData::Joints { angles: [[flex, flex * 1.1, flex * 0.7]; N_FINGERS] } }
    }

    #[test]
    fn nominal_hand_orientation_is_palm_down_fingers_forward() {
        let q = crate::geometry::pose_from_parts([0.0; 3], crate::pipeline::calibration::NOMINAL_HAND_ORIENTATION)
            .unwrap()
            .rotation;
        let y = q * nalgebra::Vector3::y();
        let x = q * nalgebra::Vector3::x();
        assert!((y - nalgebra::Vector3::x()).norm() < 1e-12, "{y}");
        assert!((x + nalgebra::Vector3::z()).norm() < 1e-12, "{x}");
    }

    /// The fit maps the operator's shoulder onto the robot's, scales by 0.85 × the arm ratio, and maps the
    /// reference hand pose exactly onto the tool of a reference configuration that keeps every joint away from
    /// its limits; a moving hand is refused.
    #[test]
    fn calibration_fit_maps_shoulder_onto_shoulder_and_the_reference_onto_a_configuration_with_margin() {
        for preset in ["paper", "iiwa14", "panda"] {
            let p = Pipeline::new(config(preset)).unwrap();
            let robot = &p.config().robot;
            let home = crate::pipeline::default_home(&robot.arm.limits());
            let reference = crate::pipeline::robot_reference(robot, &home);
            let operator = crate::pipeline::OperatorBody { shoulder: [0.0, 0.2, -0.2], arm_m: 0.62 };
            // A recording of one second, hand slightly jittering around a resting pose in front and below.
            let poses: Vec<TrackerPose> = (0..100)
                .map(|k| {
                    let j = 1e-3 * ((k as f64) * 0.7).sin();
                    TrackerPose {
                        seq: k,
                        t: k as f64 * 0.01,
                        position: [0.35 + j, 0.15, -0.3 - j],
                        orientation: crate::pipeline::calibration::NOMINAL_HAND_ORIENTATION,
                    }
                })
                .collect();
            let cal = crate::pipeline::Calibration::fit(&poses, &operator, &reference).unwrap();
            assert!((cal.scale - 0.85 * reference.arm_m / 0.62).abs() < 1e-12, "{preset}");
            assert_eq!(cal.robot_shoulder, reference.shoulder, "{preset}");
            let shoulder = crate::geometry::pose_from_parts([0.0, 0.2, -0.2], [1.0, 0.0, 0.0, 0.0]).unwrap();
            let mapped = cal.map(&shoulder).translation.vector;
            assert!((mapped - nalgebra::Vector3::from(reference.shoulder)).norm() < 1e-12, "{preset}");
            let q_ref = cal.reference_q.clone().unwrap();
            let tool = robot.arm.fk(&q_ref);
            let hand = crate::geometry::pose_from_parts(
                [0.35, 0.15, -0.3],
                crate::pipeline::calibration::NOMINAL_HAND_ORIENTATION,
            )
            .unwrap();
            let mapped = cal.map(&hand);
            assert!((mapped.translation.vector - tool.translation.vector).norm() < 1e-3, "{preset}");
            assert!(mapped.rotation.angle_to(&tool.rotation) < 1e-9, "{preset}");
            // Every joint at least 10 % of its half range from its limits (measured: 11 %, the iiwa's elbow,
            // which the tool's distance from the shoulder bends).
            for (q, l) in q_ref.iter().zip(robot.arm.limits()) {
                let margin = (q - l.min).min(l.max - q) / (0.5 * (l.max - l.min));
                assert!(margin > 0.1, "{preset}: joint at {q} in [{}, {}]: {q_ref:?}", l.min, l.max);
            }
            // A hand that moves during the recording is refused.
            let mut moving = poses.clone();
            moving[50].position[0] += 0.2;
            assert!(crate::pipeline::Calibration::fit(&moving, &operator, &reference).is_err());
        }
    }

    /// How far the tool turns about each world axis, both ways (x+, x−, y+, y−, z+, z−), from `q0` with the
    /// position held, by the tracking IK in 2° steps (each converged, no joint jumping more than 0.3 rad), deg,
    /// up to 90.
    fn rotation_range(arm: &crate::kinematics::Chain, q0: &[f64]) -> [f64; 6] {
        let start = arm.fk(q0);
        std::array::from_fn(|k| {
            let axis = [nalgebra::Vector3::x_axis(), nalgebra::Vector3::y_axis(), nalgebra::Vector3::z_axis()][k / 2];
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            let mut solver = crate::ik::Solver::with_config(arm, crate::pipeline::tracking_ik_config());
            let mut q = q0.to_vec();
            let mut deg = 0.0;
            while deg < 90.0 {
                let next = deg + 2.0;
                let rot = nalgebra::UnitQuaternion::from_axis_angle(&axis, sign * f64::to_radians(next));
                let target = crate::geometry::Pose::from_parts(start.translation, rot * start.rotation);
                let sol = solver.solve(&target, crate::ik::Seed::Joints(&q));
                if sol.status != crate::ik::IkStatus::Converged
                    || sol.q.iter().zip(&q).any(|(a, b)| (a - b).abs() > 0.3)
                {
                    break;
                }
                q = sol.q;
                deg = next;
            }
            deg
        })
    }

    /// The reference configuration's tool orientation has margin: from the nominal calibration's reference
    /// configuration the tool turns at least 26° about every world axis both ways with its position held
    /// (measured: 28-30° about the vertical on the paper arm, whose last wrist joints span only ±70° and ±40°,
    /// 78-90° about the other axes; 66-90° on the iiwa14; 80-90° on the Panda).
    #[test]
    fn the_reference_orientation_can_turn_every_way() {
        for preset in ["paper", "iiwa14", "panda"] {
            let p = Pipeline::new(config(preset)).unwrap();
            let q_ref = p.calibration().reference_q.clone().unwrap();
            let range = rotation_range(&p.config().robot.arm, &q_ref);
            assert!(range.iter().all(|d| *d >= 26.0), "{preset}: {range:?}");
        }
    }

    /// `Pipeline::calibrate` while running: the new calibration is the one in use and the configuration's (a
    /// pipeline rebuilt from the configuration maps the same way and starts at its reference configuration), and
    /// the arm moves there smoothly, inside every limit, and stays.
    #[test]
    fn calibrate_updates_the_config_and_moves_smoothly_to_the_reference() {
        for preset in ["paper", "iiwa14", "panda"] {
            let mut p = Pipeline::new(config(preset)).unwrap();
            let nominal = p.calibration().clone();
            let mut c = checker(&p);
            for _ in 0..50 {
                step_checked(&mut p, &mut c);
            }
            // The operator rests the hand lower and to the side of the nominal reference, palm turned.
            let at = |position: [f64; 3]| -> Vec<TrackerPose> {
                (0..20)
                    .map(|k| TrackerPose {
                        seq: k + 1,
                        t: k as f64 * 0.01,
                        position,
                        orientation: [0.9238795325112867, 0.0, 0.0, 0.3826834323650898],
                    })
                    .collect()
            };
            let reference = at([0.35, 0.2, -0.3]);
            p.calibrate(&reference).unwrap_or_else(|e| panic!("{preset}: {e}"));
            let cal = p.calibration().clone();
            assert_ne!(cal, nominal, "{preset}");
            assert_eq!(p.config().calibration.as_ref(), Some(&cal), "{preset}");
            let rebuilt = Pipeline::new(p.config().clone()).unwrap_or_else(|e| panic!("{preset}: {e}"));
            assert_eq!(rebuilt.calibration(), &cal, "{preset}");
            let q_ref = cal.reference_q.clone().unwrap();
            let n_arm = p.n_arm_joints();
            assert_eq!(&rebuilt.row().pos[..n_arm], &q_ref[..], "{preset}");
            let start = p.row().pos[..n_arm].to_vec();
            assert!(start.iter().zip(&q_ref).any(|(a, b)| (a - b).abs() > 0.05), "{preset}: nothing to move");
            for _ in 0..4000 {
                assert_eq!(step_checked(&mut p, &mut c), RowStatus::Waiting, "{preset}");
            }
            let row = p.row();
            let off = row.pos[..n_arm].iter().zip(&q_ref).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(off < 1e-9 && row.vel[..n_arm].iter().all(|v| *v == 0.0), "{preset}: {off} rad from the reference");
            // The reference hand now maps onto the tool there.
            let hand = crate::geometry::pose_from_parts(reference[0].position, reference[0].orientation).unwrap();
            let tool = p.config().robot.arm.fk(&row.pos[..n_arm]);
            let target = p.calibration().map(&hand);
            assert!((tool.translation.vector - target.translation.vector).norm() < 1e-5, "{preset}");
            assert!(tool.rotation.angle_to(&target.rotation) < 1e-6, "{preset}");
        }
    }

    /// With the guard (the default), a calibration whose reference configuration is inside the guard's clearance
    /// (the iiwa's arm pitched down through its table) is refused, and nothing changes.
    #[test]
    fn a_reference_configuration_in_collision_is_refused() {
        let mut p = Pipeline::new(config("iiwa14")).unwrap();
        let before = p.calibration().clone();
        let q_bad = vec![0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert!(p.collision_model().unwrap().min_distance(&q_bad) < 0.0, "the test's configuration is in the table");
        let bad = crate::pipeline::Calibration { reference_q: Some(q_bad), ..before.clone() };
        let err = p.set_calibration(bad).unwrap_err();
        assert!(matches!(err, CalibrationError::ReferenceInCollision { .. }), "{err}");
        assert_eq!(p.calibration(), &before);
    }

    #[test]
    fn rows_have_every_joint_and_wait_without_input() {
        for preset in ["paper", "iiwa14", "panda"] {
            let mut p = Pipeline::new(config(preset)).unwrap();
            assert_eq!(p.joint_names().len(), p.n_arm_joints() + 15);
            assert_eq!(p.joint_names()[p.n_arm_joints()], "thumb_cmc");
            assert_eq!(p.joint_names().last().unwrap(), "little_dip");
            let mut c = checker(&p);
            for _ in 0..100 {
                assert_eq!(step_checked(&mut p, &mut c), RowStatus::Waiting);
            }
            assert!((p.time_s() - 0.1).abs() < 1e-12);
        }
    }

    #[test]
    fn follows_a_moving_hand_and_the_fingers() {
        for preset in ["paper", "iiwa14", "panda"] {
            let mut p = Pipeline::new(config(preset)).unwrap();
            let mut c = checker(&p);
            let mut worst = 0.0f64;
            let (mut sum_sq, mut n_late) = (0.0, 0u32);
            for k in 0..300u64 {
                let t = k as f64 * 0.01;
                // A 5 cm circle at 0.5 Hz in the operator's frontal plane.
                let w = std::f64::consts::TAU * 0.5;
                let offset = [0.0, 0.05 * (w * t).sin(), 0.05 * (w * t).cos() - 0.05];
                let pose = hand(k + 1, t, offset);
                p.push_pose(&pose).unwrap();
                p.push_glove(&glove(k + 1, t, 0.4 + 0.3 * (w * t).sin())).unwrap();
                for _ in 0..10 {
                    step_checked(&mut p, &mut c);
                }
                if k > 150 {
                    let target = p
                        .target_pose(&hand(
                            0,
                            t + 0.01,
                            [0.0, 0.05 * (w * (t + 0.01)).sin(), 0.05 * (w * (t + 0.01)).cos() - 0.05],
                        ))
                        .unwrap();
                    let n_arm = p.n_arm_joints();
                    let tool = p.config().robot.arm.fk(&p.row().pos[..n_arm]);
                    worst = worst.max((tool.translation.vector - target.translation.vector).norm());
                    sum_sq += (tool.translation.vector - target.translation.vector).norm_squared();
                    n_late += 1;
                }
            }
            assert_eq!(p.row().status, RowStatus::Tracking, "{preset}");
            // A 5 cm circle (0.16 m/s before scaling, up to 0.21 m/s after) at 100 Hz, noise-free. Measured with
            // the alpha-beta joint filter and a 30 ms tracking horizon: RMS 3.8 mm (paper arm), 5.4 mm (iiwa14),
            // 0.7 mm (Panda); with session 1's exponential velocity filter (and a 10 ms horizon) on the same
            // calibration it read 5.6, 8.2 and 2.9 mm (about 40 ms of lag on a steadily moving target).
            let rms = (sum_sq / f64::from(n_late)).sqrt();
            assert!(rms < 0.0075 && worst < 0.009, "{preset}: tool error RMS {rms} m, worst {worst} m");
        }
    }

    #[test]
    fn stale_glove_stops_smoothly_and_resumes_without_jump() {
        let mut p = Pipeline::new(config("iiwa14")).unwrap();
        let mut c = checker(&p);
        let mut k = 0u64;
        let push = |p: &mut Pipeline, k: &mut u64| {
            *k += 1;
            let t = *k as f64 * 0.01;
            p.push_pose(&hand(*k, t, [0.1 * t.min(1.0), 0.0, 0.0])).unwrap();
            p.push_glove(&glove(*k, t, 0.8 * t.min(1.0))).unwrap();
        };
        for _ in 0..50 {
            push(&mut p, &mut k);
            for _ in 0..10 {
                step_checked(&mut p, &mut c);
            }
        }
        // The inputs stop: after the timeout the rows say stale, and the robot comes to rest.
        let mut statuses = Vec::new();
        for _ in 0..1500 {
            statuses.push(step_checked(&mut p, &mut c));
        }
        assert_eq!(statuses[50], RowStatus::Tracking);
        assert_eq!(statuses[200], RowStatus::Stale);
        assert!(p.row().vel.iter().chain(&p.row().acc).all(|v| *v == 0.0));
        assert_eq!(p.stats().n_stale_stops, 1);
        // A new glove and pose: the motion resumes (the checker proves there is no jump).
        for _ in 0..50 {
            push(&mut p, &mut k);
            for _ in 0..10 {
                step_checked(&mut p, &mut c);
            }
        }
        assert_eq!(p.row().status, RowStatus::Tracking);
    }

    #[test]
    fn bad_frames_are_rejected_counted_and_reported() {
        let mut p = Pipeline::new(config("iiwa14")).unwrap();
        let mut c = checker(&p);
        p.push_pose(&hand(1, 0.0, [0.0; 3])).unwrap();
        p.push_glove(&glove(1, 0.0, 0.5)).unwrap();
        step_checked(&mut p, &mut c);
        let mut bad = hand(2, 0.01, [0.0; 3]);
        bad.position[1] = f64::NAN;
        assert!(p.push_pose(&bad).is_err());
        assert!(p.push_pose(&hand(1, 0.02, [0.0; 3])).is_err(), "a repeated sequence number");
        let mut not_unit = hand(3, 0.03, [0.0; 3]);
        not_unit.orientation = [2.0, 0.0, 0.0, 0.0];
        assert!(p.push_pose(&not_unit).is_err());
        assert!(p.push_glove(&glove(2, 0.01, f64::INFINITY)).is_err());
        assert!(
            p.push_glove(&GloveFrame { seq: 3, t: 0.02, data: GloveData::Bend { readings: [0, 5000, 0, 0, 0] } })
                .is_err()
        );
        assert_eq!(step_checked(&mut p, &mut c), RowStatus::Rejected);
        assert_eq!(step_checked(&mut p, &mut c), RowStatus::Tracking);
        let s = p.stats();
        assert_eq!((s.n_poses_rejected, s.n_glove_rejected, s.n_poses, s.n_glove_frames), (3, 2, 1, 1));
    }

    #[test]
    fn unreachable_hand_gives_closest_reachable_without_jump() {
        let mut p = Pipeline::new(config("iiwa14")).unwrap();
        let mut c = checker(&p);
        for k in 0..200u64 {
            let t = k as f64 * 0.01;
            // The hand moves 1.5 m forward: far out of the robot's reach after scaling.
            p.push_pose(&hand(k + 1, t, [1.5 * (t / 2.0).min(1.0), 0.0, 0.0])).unwrap();
            for _ in 0..10 {
                step_checked(&mut p, &mut c);
            }
        }
        assert_eq!(p.row().status, RowStatus::Unreachable);
        assert!(p.stats().n_unreachable > 0);
    }

    #[test]
    fn per_joint_mode_copies_measured_joints() {
        let mut cfg = config("iiwa14");
        cfg.finger_mode = FingerMode::PerJoint;
        let mut p = Pipeline::new(cfg).unwrap();
        let mut c = checker(&p);
        for k in 0..100u64 {
            p.push_glove(&glove(k + 1, k as f64 * 0.01, 0.5)).unwrap();
            for _ in 0..10 {
                step_checked(&mut p, &mut c);
            }
        }
        let n = p.n_arm_joints();
        let lim = p.config().robot.hand.limits;
        let want = [0.5, 0.55, 0.35].map(|q: f64| q.clamp(lim.min, lim.max));
        for f in 0..N_FINGERS {
            for (j, w) in want.iter().enumerate() {
                assert!((p.row().pos[n + 3 * f + j] - w).abs() < 1e-6, "finger {f} joint {j}");
            }
        }
    }

    /// A bend calibration for a sensor reading 700 + 40 · (total bend) counts, fitted by the pipeline's
    /// `fit_bend_calibration` on a slow close from flat to the fist `[0.9, 1.2, 0.8]` rad.
    fn bend_calibration() -> (crate::glove::BendCalibration, impl Fn([f64; 3]) -> i32) {
        let reading = |q: [f64; 3]| (700.0 + 40.0 * (q[0] + q[1] + q[2])).round() as i32;
        let recording: Vec<_> = (0..=50u64)
            .map(|k| {
                let u = k as f64 / 50.0;
                let q = [0.9 * u, 1.2 * u, 0.8 * u];
                let frame =
                    GloveFrame { seq: k, t: k as f64 * 0.01, data: GloveData::Bend { readings: [reading(q); 5] } };
                (frame, [q; 5])
            })
            .collect();
        (crate::pipeline::fit_bend_calibration(&HandModel::human(0.19).unwrap(), &recording).unwrap(), reading)
    }

    /// Bend frames are rejected without a bend calibration and followed with one: the paper's equal angle for the
    /// polynomial's φ, or the polynomials' joint angles in per-joint mode.
    #[test]
    fn bend_frames_follow_the_calibration() {
        let half = [0.45, 0.6, 0.4];
        let (bend, reading) = bend_calibration();
        let frame = |k: u64| GloveFrame {
            seq: k + 1,
            t: k as f64 * 0.01,
            data: GloveData::Bend { readings: [reading(half); 5] },
        };
        let mut p = Pipeline::new(config("iiwa14")).unwrap();
        assert!(p.push_glove(&frame(0)).is_err(), "no bend calibration");
        for mode in [FingerMode::Paper, FingerMode::PerJoint] {
            let mut cfg = PipelineConfig::calibrated(
                Robot::preset("iiwa14").unwrap(),
                HandModel::human(0.19).unwrap(),
                None,
                Some(bend.clone()),
            );
            cfg.finger_mode = mode;
            let mut p = Pipeline::new(cfg).unwrap();
            let mut c = checker(&p);
            for k in 0..100u64 {
                p.push_glove(&frame(k)).unwrap();
                for _ in 0..10 {
                    step_checked(&mut p, &mut c);
                }
            }
            let lim = p.config().robot.hand.limits;
            let a = reading(half);
            let want: Vec<f64> = match mode {
                FingerMode::Paper => {
                    let phi: [f64; N_FINGERS] = std::array::from_fn(|f| bend.phi[f].eval(a).unwrap());
                    let angles =
                        crate::finger::Retargeter::new(&p.config().robot.hand.model).unwrap().retarget(phi).unwrap();
                    angles.iter().flat_map(|e| [e.theta; 3]).collect()
                }
                FingerMode::PerJoint => (0..N_FINGERS)
                    .flat_map(|f| (0..3).map(move |j| (f, j)))
                    .map(|(f, j)| bend.joints[f][j].eval(a).unwrap())
                    .collect(),
            };
            let n = p.n_arm_joints();
            for (idx, w) in want.iter().enumerate() {
                let w = w.clamp(lim.min, lim.max);
                assert!(
                    (p.row().pos[n + idx] - w).abs() < 1e-9,
                    "{mode:?} joint {idx}: {} vs {w}",
                    p.row().pos[n + idx]
                );
            }
            if mode == FingerMode::PerJoint {
                // The calibrated joints are those of the sensor's pose (within the fit's rounding of the reading).
                for f in 0..N_FINGERS {
                    for (j, h) in half.iter().enumerate() {
                        assert!((want[3 * f + j] - h).abs() < 0.02, "finger {f} joint {j}: {}", want[3 * f + j]);
                    }
                }
            }
            assert_eq!(p.stats().n_glove_rejected, 0);
        }
    }

    /// A configuration serialised before the bend calibration existed still loads (without one).
    #[test]
    fn config_without_bend_field_loads() {
        let cfg = config("paper");
        let mut json: serde_json::Value = serde_json::to_value(&cfg).unwrap();
        json.as_object_mut().unwrap().remove("bend");
        let back: PipelineConfig = serde_json::from_value(json).unwrap();
        assert_eq!(back, cfg);
    }

    #[test]
    fn serde_round_trip_continues_identically() {
        let mut p = Pipeline::new(config("iiwa14")).unwrap();
        for k in 0..40u64 {
            let t = k as f64 * 0.01;
            p.push_pose(&hand(k + 1, t, [0.05 * t, 0.02 * t, 0.0])).unwrap();
            p.push_glove(&glove(k + 1, t, 0.5 * t)).unwrap();
            for _ in 0..10 {
                p.step();
            }
        }
        let json = serde_json::to_string(&p).unwrap();
        let mut restored: Pipeline = serde_json::from_str(&json).unwrap();
        for k in 40..80u64 {
            let t = k as f64 * 0.01;
            let pose = hand(k + 1, t, [0.05 * t, 0.02 * t, 0.0]);
            let frame = glove(k + 1, t, 0.5 * t);
            p.push_pose(&pose).unwrap();
            restored.push_pose(&pose).unwrap();
            p.push_glove(&frame).unwrap();
            restored.push_glove(&frame).unwrap();
            for _ in 0..10 {
                assert_eq!(p.step(), restored.step());
            }
        }
        // The restored guard rebuilds its cache of distances, so it evaluates more often; nothing else differs.
        let without_evaluations = |p: &Pipeline| super::super::PipelineStats { n_distance_evaluations: 0, ..p.stats() };
        assert_eq!(without_evaluations(&p), without_evaluations(&restored));
    }

    /// One input of a random stream.
    #[derive(Debug, Clone)]
    enum Input {
        Pose { seq: u64, t: f64, position: [f64; 3], orientation: [f64; 4] },
        Glove { seq: u64, t: f64, angles: [f64; 3], tips: Option<[f64; 3]> },
        Steps(usize),
    }

    fn value() -> impl Strategy<Value = f64> {
        prop_oneof![
            8 => -1.0..1.0f64,
            1 => Just(f64::NAN),
            1 => Just(f64::INFINITY),
            1 => -1e6..1e6f64,
        ]
    }

    fn input() -> impl Strategy<Value = Input> {
        prop_oneof![
            4 => (0u64..200, -1.0..20.0f64, [value(), value(), value()], [value(), value(), value(), value()], any::<bool>())
                .prop_map(|(seq, t, position, orientation, unit)| {
                    let orientation = if unit {
                        let n = orientation.iter().map(|v| v * v).sum::<f64>().sqrt();
                        orientation.map(|v| v / n)
                    } else {
                        orientation
                    };
                    Input::Pose { seq, t, position, orientation }
                }),
            4 => (0u64..200, -1.0..20.0f64, [value(), value(), value()], proptest::option::of([value(), value(), value()]))
                .prop_map(|(seq, t, angles, tips)| Input::Glove { seq, t, angles, tips }),
            3 => (1usize..300).prop_map(Input::Steps),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 48, rng_seed: proptest::test_runner::RngSeed::Fixed(9), ..ProptestConfig::default() })]

        /// The safety invariants hold on every row for any input stream, including garbage, on every preset.
        #[test]
        fn invariants_hold_for_any_input_stream(
            preset in prop_oneof![Just("paper"), Just("iiwa14"), Just("panda")],
            per_joint in any::<bool>(),
            inputs in proptest::collection::vec(input(), 1..80),
        ) {
            let mut cfg = config(preset);
            if per_joint {
                cfg.finger_mode = FingerMode::PerJoint;
            }
            let mut p = Pipeline::new(cfg).unwrap();
            let mut c = checker(&p);
            for i in inputs {
                match i {
                    Input::Pose { seq, t, position, orientation } => {
                        let _ = p.push_pose(&TrackerPose { seq, t, position, orientation });
                    }
                    Input::Glove { seq, t, angles, tips } => {
                        let data = match tips {
                            Some(tip) => GloveData::Fingertips { tips: [tip; N_FINGERS] },
                            None => GloveData::Joints { angles: [angles; N_FINGERS] },
                        };
                        let _ = p.push_glove(&GloveFrame { seq, t, data });
                    }
                    Input::Steps(n) => {
                        for _ in 0..n {
                            let row = p.step();
                            if let Err(v) = c.check(row.t, &row.pos, &row.vel, &row.acc) {
                                return Err(TestCaseError::fail(v.to_string()));
                            }
                        }
                    }
                }
                let row = p.step();
                if let Err(v) = c.check(row.t, &row.pos, &row.vel, &row.acc) {
                    return Err(TestCaseError::fail(v.to_string()));
                }
            }
        }
    }
}
