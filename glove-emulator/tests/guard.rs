//! The emulated operators who attack the collision guard, through the core pipeline with each preset's collision
//! model and default scene: no row under the safety margin, every row inside the joint limits and continuous, and
//! the arm left where the guard must leave it (on the boundary, not stuck far from it).

use teleglove_core::collision::{DEFAULT_SAFETY_MARGIN_M, Scene};
use teleglove_core::hand::HandModel;
use teleglove_core::pipeline::invariants::{InvariantChecker, Tolerance};
use teleglove_core::pipeline::{Pipeline, PipelineConfig, RowStatus, SafetyConfig};
use teleglove_core::robot::Robot;
use teleglove_glove_emulator::{Emulator, EmulatorConfig, GloveKind, Scenario};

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

fn attack(robot: &str, scenario: Scenario) -> Outcome {
    let robot_def = Robot::preset(robot).unwrap();
    let mut config = PipelineConfig::new(robot_def, HandModel::human(0.19).unwrap());
    config.safety = Some(SafetyConfig::new(Scene::preset(robot).unwrap()));
    let mut p = Pipeline::new(config).unwrap();
    let model = p.collision_model().unwrap().clone();
    let mut checker = InvariantChecker::new(p.joint_limits(), p.control_period_s(), Tolerance::default())
        .with_collision(model.clone(), DEFAULT_SAFETY_MARGIN_M);
    let row = p.row().clone();
    checker.check(row.t, &row.pos, &row.vel, &row.acc).unwrap();
    let emulator = Emulator::new(EmulatorConfig::new(scenario, GloveKind::Inertial, 7).noiseless()).unwrap();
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
    for robot in ["iiwa14", "panda", "paper"] {
        for scenario in Scenario::ATTACKS {
            let o = attack(robot, scenario);
            report.push(format!(
                "{robot} {scenario}: min {:.4} m, guard rows {}/{}",
                o.min_distance_m, o.n_guard_rows, o.n_rows
            ));
            assert!(o.min_distance_m >= DEFAULT_SAFETY_MARGIN_M, "{robot} {scenario}: {o:?}");
            // The table push and the self reach drive into the boundary: the guard must hold the arm on it, not
            // far from it.
            if scenario != Scenario::ElbowSweep {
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
