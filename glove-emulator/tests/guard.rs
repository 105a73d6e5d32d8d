//! The emulated operators who attack the collision guard, through the core pipeline with each preset's collision
//! model and default scene: no row under the safety margin, every row inside the joint limits and continuous, and
//! the arm left where the guard must leave it (on the boundary, not stuck far from it). Each attack is played by the
//! left hand as written and by the right hand in mirror image (its pipeline calibrated to the operator's right
//! shoulder and hand).

use teleglove_core::collision::{DEFAULT_SAFETY_MARGIN_M, Scene};
use teleglove_core::pipeline::calibration::OperatorBody;
use teleglove_core::pipeline::invariants::{InvariantChecker, Tolerance};
use teleglove_core::pipeline::{Pipeline, PipelineConfig, RowStatus, SafetyConfig};
use teleglove_core::robot::Robot;
use teleglove_glove_emulator::{Emulator, EmulatorConfig, GloveKind, Scenario, Side};

/// What one scenario on one preset measured.
#[derive(Debug)]
struct Outcome {
    /// The smallest collision distance over every row, m.
    min_distance_m: f64,
    /// The smallest collision distance at any row after the first second, m (the attack is on by then).
    min_after_start_m: f64,
    /// Rows with status `collision_guard`.
    n_guard_rows: usize,
    n_rows: usize,
}

fn attack(robot: &str, scenario: Scenario, side: Side) -> Outcome {
    let robot_def = Robot::preset(robot).unwrap();
    let emulator_config = EmulatorConfig { side, ..EmulatorConfig::new(scenario, GloveKind::Inertial, 7).noiseless() };
    let mut config = PipelineConfig::new(robot_def, emulator_config.operator_hand());
    config.safety = Some(SafetyConfig::new(Scene::preset(robot).unwrap()));
    if side == Side::Right {
        // The operator's right shoulder: the nominal (left) one mirrored.
        let mut body = OperatorBody::default();
        body.shoulder[1] = -body.shoulder[1];
        config.operator = body;
    }
    let mut p = Pipeline::new(config).unwrap();
    let model = p.collision_model().unwrap().clone();
    let mut checker = InvariantChecker::new(p.joint_limits(), p.control_period_s(), Tolerance::default())
        .with_collision(model.clone(), DEFAULT_SAFETY_MARGIN_M);
    let row = p.row().clone();
    checker.check(row.t, &row.pos, &row.vel, &row.acc).unwrap();
    let emulator = Emulator::new(emulator_config).unwrap();
    let (mut n_guard_rows, mut n_rows, mut min_after_start_m) = (0, 0, f64::INFINITY);
    // Only the arm is attacked: the tracker poses drive it (the glove frames would only move the fingers).
    for sample in emulator {
        let _ = p.push_pose(&sample.pose);
        for _ in 0..10 {
            let row = p.step();
            n_rows += 1;
            n_guard_rows += usize::from(row.status == RowStatus::CollisionGuard);
            if let Err(v) = checker.check(row.t, &row.pos, &row.vel, &row.acc) {
                panic!("{robot} {scenario}: {v} ({:?})", p.stats());
            }
            if row.t > 1.0 {
                min_after_start_m = min_after_start_m.min(model.min_distance(&row.pos[..model.dof()]));
            }
        }
    }
    Outcome { min_distance_m: checker.min_distance_m(), min_after_start_m, n_guard_rows, n_rows }
}

/// Every attack on every preset: the checker (limits, continuity, the collision margin) passes every row, and the
/// guard engages where the attack reaches the boundary, leaving the arm within 2 cm of the margin there.
#[test]
fn attacks_never_break_the_margin_and_end_on_the_boundary() {
    let mut report = Vec::new();
    for (robot, scenario, side) in ["iiwa14", "panda", "paper"]
        .into_iter()
        .flat_map(|r| Scenario::ATTACKS.into_iter().map(move |s| (r, s)))
        .flat_map(|(r, s)| [Side::Left, Side::Right].map(|side| (r, s, side)))
    {
        {
            let o = attack(robot, scenario, side);
            report.push(format!(
                "{robot} {scenario} {side}: min {:.4} m, after 1 s {:.4} m, guard rows {}/{}",
                o.min_distance_m, o.min_after_start_m, o.n_guard_rows, o.n_rows
            ));
            let scenario = format!("{scenario} ({side} hand)");
            assert!(o.min_distance_m >= DEFAULT_SAFETY_MARGIN_M, "{robot} {scenario}: {o:?}");
            // The table push and the self reach drive into the boundary: the guard must hold the arm on it, not
            // far from it.
            if !scenario.starts_with("elbow-sweep") {
                assert!(o.n_guard_rows > 0, "{robot} {scenario}: the guard never engaged: {o:?}");
                assert!(
                    o.min_after_start_m < DEFAULT_SAFETY_MARGIN_M + 0.02,
                    "{robot} {scenario}: the arm stayed {} m away",
                    o.min_after_start_m
                );
            }
        }
    }
    eprintln!("{}", report.join("\n"));
}

/// The right hand plays the left hand's scenario in mirror image: every tracker pose and every fingertip is the left
/// hand's mirrored through the operator's sagittal plane (position `S·p`, orientation `S·R·H`, fingertips in the
/// hand frame `H·tip`; `S = diag(1, −1, 1)`, `H = diag(1, 1, −1)`), and the finger joints are the same (the spreads change sign: the
/// mirrored hand model spreads towards the opposite of the mirror image's normal).
#[test]
fn the_right_hand_is_the_left_hand_mirrored() {
    use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
    let s = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
    let h = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
    let rot =
        |q: [f64; 4]| UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3])).to_rotation_matrix();
    for scenario in Scenario::ALL {
        let config = |side| EmulatorConfig {
            side,
            seconds: 3.0,
            ..EmulatorConfig::new(scenario, GloveKind::Inertial, 3).noiseless()
        };
        let left: Vec<_> = Emulator::new(config(Side::Left)).unwrap().collect();
        let right: Vec<_> = Emulator::new(config(Side::Right)).unwrap().collect();
        assert_eq!(left.len(), right.len());
        let mut moved_sideways = 0.0f64;
        for (l, r) in left.iter().zip(&right) {
            let (pl, pr) = (Vector3::from(l.pose.position), Vector3::from(r.pose.position));
            assert!((s * pl - pr).norm() < 1e-12, "{scenario} t {}: {pl} vs {pr}", l.pose.t);
            moved_sideways = moved_sideways.max((pl.y - pr.y).abs());
            let expected = s * rot(l.pose.orientation).into_inner() * h;
            assert!((expected - rot(r.pose.orientation).into_inner()).norm() < 1e-9, "{scenario} t {}", l.pose.t);
            assert_eq!(l.truth.joints, r.truth.joints);
            assert_eq!(l.truth.spread.map(|x| -x), r.truth.spread);
            for (tl, tr) in l.truth.tips.iter().zip(&r.truth.tips) {
                assert!((h * Vector3::from(*tl) - Vector3::from(*tr)).norm() < 1e-12, "{scenario}");
            }
        }
        // The hand is off the sagittal plane, so the two hands really are apart.
        assert!(moved_sideways > 0.1, "{scenario}: {moved_sideways}");
    }
}
