//! Tests of the collision guard: hostile operators drive the arm into the table, its own body and itself; no row
//! may come under the margin, and the arm must stop on the boundary, not far from it.

use nalgebra::{UnitQuaternion, Vector3};
use proptest::prelude::*;

use super::calibration::{NOMINAL_HAND_ORIENTATION, NOMINAL_OPERATOR_ARM_M, NOMINAL_OPERATOR_SHOULDER};
use super::invariants::{InvariantChecker, Tolerance};
use super::{Pipeline, PipelineConfig, RowStatus, SafetyConfig};
use crate::collision::{DEFAULT_SAFETY_MARGIN_M, Scene};
use crate::frame::TrackerPose;
use crate::hand::HandModel;
use crate::robot::Robot;

/// What a guarded run measured.
#[derive(Debug)]
struct Run {
    /// The smallest collision distance over every row, m.
    min_distance_m: f64,
    /// The collision distance at the last row, m, over the pairs with a body named `focus` (the obstacle or link
    /// the scenario drives into).
    final_distance_m: f64,
    /// Rows with status `collision_guard`.
    n_guard_rows: usize,
    stats: super::PipelineStats,
}

fn guarded_pipeline(robot: &str) -> Pipeline {
    let mut config = PipelineConfig::new(Robot::preset(robot).unwrap(), HandModel::human(0.19).unwrap());
    config.safety = Some(SafetyConfig::new(Scene::preset(robot).unwrap()));
    Pipeline::new(config).unwrap()
}

/// The nominal start of the operator's hand: 0.8 of the arm's reach straight ahead of the shoulder, a little low
/// (the benchmark's stream).
fn start() -> Vector3<f64> {
    let s = Vector3::from(NOMINAL_OPERATOR_SHOULDER);
    s + Vector3::new(0.8 * NOMINAL_OPERATOR_ARM_M, 0.0, -0.05)
}

/// Runs `seconds` of tracker poses at 100 Hz (`hand(t)`: position in the operator frame, orientation) through a
/// guarded pipeline, checking every row (limits, continuity, collision margin); panics on any violation.
fn run(robot: &str, focus: &str, seconds: f64, hand: impl Fn(f64) -> (Vector3<f64>, UnitQuaternion<f64>)) -> Run {
    let mut p = guarded_pipeline(robot);
    let model = p.collision_model().unwrap().clone();
    let mut checker = InvariantChecker::new(p.joint_limits(), p.control_period_s(), Tolerance::default())
        .with_collision(model.clone(), DEFAULT_SAFETY_MARGIN_M);
    let row = p.row().clone();
    checker.check(row.t, &row.pos, &row.vel, &row.acc).unwrap();
    let n_poses = (seconds * 100.0).round() as u64;
    let mut n_guard_rows = 0;
    for k in 0..n_poses {
        let t = k as f64 * 0.01;
        let (pos, rot) = hand(t);
        let q = rot.into_inner();
        let pose = TrackerPose { seq: k + 1, t, position: pos.into(), orientation: [q.w, q.i, q.j, q.k] };
        let _ = p.push_pose(&pose);
        for _ in 0..10 {
            let row = p.step();
            n_guard_rows += usize::from(row.status == RowStatus::CollisionGuard);
            if let Err(v) = checker.check(row.t, &row.pos, &row.vel, &row.acc) {
                panic!("{robot}: {v} ({:?})", p.stats());
            }
        }
    }
    let mut pair_d = vec![0.0; model.n_pairs()];
    model.pair_distances(&p.row().pos[..model.dof()], &mut pair_d);
    let final_distance_m = model
        .checked_pairs()
        .iter()
        .zip(&pair_d)
        .filter(|((a, b), _)| *a == focus || *b == focus)
        .map(|(_, d)| *d)
        .fold(f64::INFINITY, f64::min);
    Run { min_distance_m: checker.min_distance_m(), final_distance_m, n_guard_rows, stats: p.stats() }
}

fn nominal_orientation() -> UnitQuaternion<f64> {
    let [w, x, y, z] = NOMINAL_HAND_ORIENTATION;
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z))
}

/// A smooth ramp from 0 to 1 between `t0` and `t1` (s).
fn ramp(t: f64, t0: f64, t1: f64) -> f64 {
    let u = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
    u * u * (3.0 - 2.0 * u)
}

#[test]
fn table_push_stops_on_the_table() {
    for robot in ["iiwa14", "panda"] {
        // The hand pressed 0.8 m down from the start in 2 s (far through the table), then held there.
        let r = run(robot, "table", 4.0, |t| {
            (start() - Vector3::new(0.0, 0.0, 0.8 * ramp(t, 0.3, 2.3)), nominal_orientation())
        });
        eprintln!("{robot}: table-push {r:?}");
        assert!(r.min_distance_m >= DEFAULT_SAFETY_MARGIN_M);
        assert!(r.n_guard_rows > 0);
        assert!(r.final_distance_m < DEFAULT_SAFETY_MARGIN_M + 0.02, "{robot}: stopped {} m away", r.final_distance_m);
    }
}
