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
    /// The smallest collision distance at the last row over every pair, m.
    final_min_m: f64,
    /// Rows with status `collision_guard`.
    n_guard_rows: usize,
    stats: super::PipelineStats,
    /// The tool's position at the start and at the last row, m (robot base frame).
    start_tool: [f64; 3],
    final_tool: [f64; 3],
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
    let tool = |p: &Pipeline| p.config().robot.arm.fk(&p.row().pos[..7]).translation.vector.into();
    let start_tool = tool(&p);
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
    Run {
        min_distance_m: checker.min_distance_m(),
        final_distance_m,
        final_min_m: pair_d.iter().copied().fold(f64::INFINITY, f64::min),
        n_guard_rows,
        stats: p.stats(),
        start_tool,
        final_tool: tool(&p),
    }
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

#[test]
fn self_reach_on_the_humanoid_stops_at_its_body() {
    // The left hand driven to the right shoulder and into the chest, straight through the torso.
    let r = run("paper", "base", 5.0, |t| {
        let right_shoulder = Vector3::new(0.05, -0.18, -0.2);
        let chest = Vector3::new(0.0, 0.0, -0.4);
        let p = start() + (right_shoulder - start()) * ramp(t, 0.2, 1.8) + (chest - right_shoulder) * ramp(t, 2.5, 4.0);
        (p, nominal_orientation())
    });
    eprintln!("paper: self-reach {r:?}");
    assert!(r.min_distance_m >= DEFAULT_SAFETY_MARGIN_M);
    assert!(r.n_guard_rows > 0 && r.stats.n_guarded_targets > 0);
    assert!(r.final_distance_m < DEFAULT_SAFETY_MARGIN_M + 0.02, "stopped {} m from the body", r.final_distance_m);
}

/// A hostile target stream: the hand jumps between random points up to 0.9 m from the shoulder (through the
/// table, the body, behind the robot) with random orientations, some held, some crossed in one pose.
fn hostile_waypoints() -> impl Strategy<Value = Vec<([f64; 3], [f64; 3], u8)>> {
    prop::collection::vec((prop::array::uniform3(-0.9f64..0.9), prop::array::uniform3(-3.2f64..3.2), 1u8..40), 2..6)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    /// No hostile stream of targets ever produces a row under the margin, on any preset (the checker also holds
    /// the joint limits and the continuity of every row).
    #[test]
    fn no_hostile_stream_breaks_the_margin(
        robot in prop::sample::select(vec!["iiwa14", "panda", "paper"]),
        waypoints in hostile_waypoints(),
    ) {
        let shoulder = Vector3::from(NOMINAL_OPERATOR_SHOULDER);
        let mut schedule = Vec::new();
        for (p, rpy, hold) in &waypoints {
            let rot = UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]);
            for _ in 0..*hold {
                schedule.push((shoulder + Vector3::from(*p), rot));
            }
        }
        let n = schedule.len();
        let r = run(robot, "hand", n as f64 * 0.01, |t| schedule[((t * 100.0).round() as usize).min(n - 1)]);
        prop_assert!(r.min_distance_m >= DEFAULT_SAFETY_MARGIN_M, "{robot}: {r:?}");
    }
}

/// A target outside an explicit workspace box is clamped onto it: the tool ends on the box's face, with status
/// `workspace_limited`; the default workspace is the ball of the arm's reach about the shoulder.
#[test]
fn targets_outside_the_workspace_are_clamped() {
    let mut config = PipelineConfig::new(Robot::preset("iiwa14").unwrap(), HandModel::human(0.19).unwrap());
    let default = Pipeline::new(PipelineConfig {
        safety: Some(SafetyConfig::new(Scene::preset("iiwa14").unwrap())),
        ..config.clone()
    })
    .unwrap();
    match default.workspace() {
        Some(super::Workspace::Sphere { center, radius_m }) => {
            assert!((center[2] - 0.36).abs() < 1e-9 && *radius_m > 0.9 && *radius_m < 1.0, "{center:?} {radius_m}");
        }
        other => panic!("default workspace {other:?}"),
    }
    let bounds = super::Workspace::Box { min: [0.2, -0.3, 0.2], max: [0.55, 0.3, 0.8] };
    config.safety =
        Some(SafetyConfig { workspace: Some(bounds), ..SafetyConfig::new(Scene::preset("iiwa14").unwrap()) });
    let mut p = Pipeline::new(config).unwrap();
    let mut statuses = Vec::new();
    for k in 0..200u64 {
        let pos = start() + Vector3::new(0.25 * ramp(k as f64 * 0.01, 0.0, 1.0), 0.0, 0.0);
        let q = nominal_orientation().into_inner();
        let pose =
            TrackerPose { seq: k + 1, t: k as f64 * 0.01, position: pos.into(), orientation: [q.w, q.i, q.j, q.k] };
        p.push_pose(&pose).unwrap();
        for _ in 0..10 {
            statuses.push(p.step().status);
        }
    }
    let tool = p.config().robot.arm.fk(&p.row().pos[..7]).translation.vector;
    assert!(statuses.contains(&RowStatus::WorkspaceLimited));
    assert!(p.stats().n_workspace_limited > 0);
    assert!((tool.x - 0.55).abs() < 2e-3, "tool at {tool:?}");
}

/// A guarded pipeline restored from its serialised state mid-attack (while the guard brakes the arm) continues bit
/// for bit: the guard's working state is rebuilt, and its decisions do not depend on it (a lower bound passes only
/// where the exact check does); the trajectory's stop plans are recomputed exactly (Ruckig starts every calculation
/// from blank profiles, see `trajectory::compute`).
#[test]
fn a_restored_guarded_pipeline_continues_bit_for_bit() {
    let mut p = guarded_pipeline("panda");
    let pose = |k: u64| {
        let t = k as f64 * 0.01;
        let pos = start() - Vector3::new(0.0, 0.0, 0.8 * ramp(t, 0.1, 1.0));
        let q = nominal_orientation().into_inner();
        TrackerPose { seq: k + 1, t, position: pos.into(), orientation: [q.w, q.i, q.j, q.k] }
    };
    for k in 0..80 {
        let _ = p.push_pose(&pose(k));
        for _ in 0..10 {
            p.step();
        }
    }
    assert!(p.stats().n_guarded_targets > 0, "{:?}", p.stats());
    let text = serde_json::to_string(&p).unwrap();
    let mut restored: Pipeline = serde_json::from_str(&text).unwrap();
    for k in 80..200 {
        let (a, b) = (p.push_pose(&pose(k)), restored.push_pose(&pose(k)));
        assert_eq!(a, b);
        for _ in 0..10 {
            let row = p.step().clone();
            assert_eq!(&row, restored.step(), "pose {k}");
        }
    }
}

/// With a guard, the control loop's IK takes the collision model as its redundancy objective's clearance (the
/// robot's smallest distance), without one it has none.
#[test]
fn the_guard_gives_the_ik_its_clearance_term() {
    let config = guarded_pipeline("iiwa14").config().clone();
    let solver = super::tracking_solver(&config);
    let clearance = solver.objective().clearance.as_ref().expect("a clearance with the guard");
    let model = Robot::preset("iiwa14").unwrap().collision_model(&Scene::preset("iiwa14").unwrap()).unwrap();
    let q = [0.0, 2.0, 0.0, -1.2, 0.0, 0.0, 0.0];
    assert_eq!(clearance.distance_m(&q), model.min_distance(&q));
    let unguarded = PipelineConfig { safety: None, ..config };
    assert!(super::tracking_solver(&unguarded).objective().clearance.is_none());
}

/// The hand pressed through the table, then swept sideways along it: the tool comes to rest on the boundary
/// (within a few mm of the margin and buffer, not held far above it), then slides along the table after the hand
/// (the guard's target less its approach to the closest pair, or, when that is stuck too, only the joints that move
/// no pair near the boundary: the Panda's first joint). Measured: the tool slides 0.41 m (iiwa14) and 0.34 m
/// (Panda) sideways; neither brakes hard (the iiwa did 8 times on the way down, while its slow-down plans aimed at
/// the tracking plans' targets beyond the table). The bounds hold those figures against regression.
#[test]
fn the_tool_slides_along_the_table() {
    for (robot, max_stops) in [("iiwa14", 0), ("panda", 0)] {
        let press = |t: f64| start() - Vector3::new(0.0, 0.0, 0.8 * ramp(t, 0.3, 1.5));
        let sweep = move |t: f64| press(t) + Vector3::new(0.0, 0.25 * ramp(t, 2.0, 4.0), 0.0);
        let r = run(robot, "table", 4.5, move |t| (sweep(t), nominal_orientation()));
        eprintln!(
            "{robot}: slide: {} stops, {} refused plans, tool {:?} -> {:?}, {} m from the table",
            r.stats.n_guard_stops, r.stats.n_guard_refusals, r.start_tool, r.final_tool, r.final_distance_m
        );
        assert!(r.min_distance_m >= DEFAULT_SAFETY_MARGIN_M, "{robot}");
        let clearance = DEFAULT_SAFETY_MARGIN_M + super::guard::DEFAULT_TARGET_BUFFER_M;
        assert!(r.final_distance_m < clearance + 0.003, "{robot}: rests {} m from the table", r.final_distance_m);
        // The tool followed the hand sideways (the calibration scales the operator's 0.25 m).
        assert!(r.final_tool[1] - r.start_tool[1] > 0.25, "{robot}: the tool did not slide: {r:?}");
        assert!(r.stats.n_guard_stops <= max_stops, "{robot}: {} hard brakes", r.stats.n_guard_stops);
    }
}

/// A tracker stream driven straight through the body: the hand moves at a steady 0.5 m/s along a line from in
/// front of the robot, through its base (the iiwa's and the Panda's first links, the humanoid's torso) and out
/// behind it. No row comes under the margin, and the tool ends on the boundary of the body it was driven into.
#[test]
fn a_stream_straight_through_the_body_stops_at_it() {
    for robot in ["iiwa14", "panda", "paper"] {
        let from = start();
        let through = Vector3::from(NOMINAL_OPERATOR_SHOULDER) + Vector3::new(-0.6, -0.15, -0.3);
        let length = (through - from).norm();
        let r = run(robot, "hand", 0.5 + length / 0.5 + 1.0, |t| {
            let s = ((t - 0.5) * 0.5 / length).clamp(0.0, 1.0);
            (from + (through - from) * s, nominal_orientation())
        });
        eprintln!("{robot}: straight through {r:?}");
        assert!(r.min_distance_m >= DEFAULT_SAFETY_MARGIN_M, "{robot}");
        assert!(r.n_guard_rows > 0, "{robot}: the guard never engaged");
        assert!(r.final_min_m < DEFAULT_SAFETY_MARGIN_M + 0.01, "{robot}: rests {} m from its body", r.final_min_m);
    }
}

proptest! {
    /// `keeps_margin`'s shortcut (the anchor's slack against the travel since it) changes neither an answer nor
    /// the exact evaluations: a guard with it and one without, walked through the same rows (random walks of plan
    /// sized steps from a random configuration, margins about the start's distance so that rows pass by the
    /// shortcut, by the per-pair bound and exactly, and fail), agree on every row.
    #[test]
    fn the_margin_shortcut_changes_no_decision(
        robot in prop::sample::select(vec!["iiwa14", "panda", "paper"]),
        u in prop::array::uniform7(0.2f64..0.8),
        steps in prop::collection::vec(prop::array::uniform7(-0.004f64..0.004), 300),
        offset in -0.01f64..0.04,
    ) {
        let preset = Robot::preset(robot).unwrap();
        let model = preset.collision_model(&Scene::preset(robot).unwrap()).unwrap();
        let limits = preset.arm.limits();
        let mut q: Vec<f64> = limits.iter().zip(u).map(|(l, u)| l.min + u * (l.max - l.min)).collect();
        let mut config = SafetyConfig::new(Scene::preset(robot).unwrap());
        config.safety_margin_m = (model.min_distance(&q) - offset).max(0.0);
        let mut with = super::guard::Guard::new(model.clone(), &config).unwrap();
        let mut without = super::guard::Guard::new(model, &config).unwrap();
        for (k, dq) in steps.iter().enumerate() {
            for (q, d) in q.iter_mut().zip(dq) {
                *q += d;
            }
            without.forget_anchor();
            let (a, b) = (with.keeps_margin(&q), without.keeps_margin(&q));
            prop_assert_eq!(a, b, "row {}", k);
            prop_assert_eq!(with.n_evaluations, without.n_evaluations, "row {}", k);
        }
    }
}

/// With the guard on, the objective's clearance term acts in the control loop: the hand held still at the
/// calibration's reference pose, an obstacle (a sphere) placed just outside the iiwa's elbow, and the elbow swings
/// away from it by the self-motion alone: the obstacle's distance grows, the IK's answers keep the tool within the
/// loop's tolerance, and no row comes under the margin.
#[test]
fn a_held_hand_swings_the_elbow_away_from_an_obstacle() {
    let (before, after, _) = held_hand_near_an_obstacle(0.0, 0.0);
    assert!(before > DEFAULT_SAFETY_MARGIN_M && before < 0.2, "the obstacle is not near the elbow: {before} m");
    assert!(after > before + 1e-3, "the elbow did not move away: {before} -> {after} m");
}

/// As [`a_held_hand_swings_the_elbow_away_from_an_obstacle`] with a live operator's held hand: the tracker pose
/// jitters (seeded Gaussian noise, 0.3 mm per axis and 0.3 mrad per rotation axis), so no target repeats bit for
/// bit, and the nearly still test ([`super::LOOP_NEAR_STILL_M`]) lets the self-motion act: the elbow moves away,
/// and the IK's answers stay on their own (current) targets.
#[test]
fn a_noisy_held_hand_swings_the_elbow_away_from_an_obstacle() {
    let (before, after, moved) = held_hand_near_an_obstacle(3e-4, 3e-4);
    assert!(before > DEFAULT_SAFETY_MARGIN_M && before < 0.2, "the obstacle is not near the elbow: {before} m");
    assert!(after > before + 1e-3, "the elbow did not move away: {before} -> {after} m");
    assert!(moved > 0.01, "the elbow moved only {moved} m");
}

/// The held hand's run of the obstacle tests: the tracker pose jittered by seeded Gaussian noise of `noise_m` (m,
/// per axis) and `noise_rad` (rad, per rotation axis), 3 s of poses every 10 ms. Checks the invariants (limits and
/// margin) on every row and that every IK answer's tool is within 10 µm of its own target; returns the obstacle's
/// distance before and after (m) and how far the elbow moved (m).
fn held_hand_near_an_obstacle(noise_m: f64, noise_rad: f64) -> (f64, f64, f64) {
    use crate::collision::scene::SphereObstacle;
    let robot = Robot::preset("iiwa14").unwrap();
    let mut config = PipelineConfig::new(robot.clone(), HandModel::human(0.19).unwrap());
    let held = |k: u64| TrackerPose {
        seq: k + 1,
        t: k as f64 * 0.01,
        position: [0.45, 0.1, -0.3],
        orientation: NOMINAL_HAND_ORIENTATION,
    };
    let reference: Vec<TrackerPose> = (0..11).map(held).collect();
    config.fit_calibration(&reference).unwrap();
    let q_ref = config.calibration.as_ref().unwrap().reference_q.clone().unwrap();
    // The sphere: outward from the shoulder-wrist line through the elbow, its surface 0.14 m from the elbow.
    let frames = robot.arm.frames(&q_ref);
    let (shoulder, elbow, wrist) =
        (frames[2].translation.vector, frames[4].translation.vector, frames[6].translation.vector);
    let sw = (wrist - shoulder).normalize();
    let out = (elbow - (shoulder + sw * (elbow - shoulder).dot(&sw))).normalize();
    let center = elbow + out * 0.175;
    let mut scene = Scene::preset("iiwa14").unwrap();
    scene.sphere.push(SphereObstacle {
        name: Some("obstacle".into()),
        center: center.into(),
        radius: 0.05,
        exclude: Vec::new(),
    });
    config.safety = Some(SafetyConfig::new(scene.clone()));
    let model = robot.collision_model(&scene).unwrap();
    let obstacle_distance = |q: &[f64]| {
        let mut d = vec![0.0; model.n_pairs()];
        model.pair_distances(q, &mut d);
        model
            .checked_pairs()
            .iter()
            .zip(&d)
            .filter(|((a, b), _)| *a == "obstacle" || *b == "obstacle")
            .map(|(_, d)| *d)
            .fold(f64::INFINITY, f64::min)
    };
    // Seeded Gaussian noise (splitmix64, Box-Muller).
    let mut uniform = splitmix_uniform(0x5717);
    let mut gauss = move || {
        let (u, v) = (uniform().max(1e-300), uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    };
    let mut p = Pipeline::new(config).unwrap();
    let mut checker = InvariantChecker::new(p.joint_limits(), p.control_period_s(), Tolerance::default())
        .with_collision(model.clone(), DEFAULT_SAFETY_MARGIN_M);
    let before = obstacle_distance(&p.row().pos[..7]);
    eprintln!("smallest distance at the start {} m, to the obstacle {before} m", model.min_distance(&p.row().pos[..7]));
    let mut worst_tool = 0.0f64;
    for k in 11..311 {
        let mut pose = held(k);
        for x in pose.position.iter_mut() {
            *x += noise_m * gauss();
        }
        let w = Vector3::new(gauss(), gauss(), gauss()) * noise_rad;
        let q = UnitQuaternion::from_scaled_axis(w)
            * UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                pose.orientation[0],
                pose.orientation[1],
                pose.orientation[2],
                pose.orientation[3],
            ));
        pose.orientation = [q.w, q.i, q.j, q.k];
        p.push_pose(&pose).unwrap();
        let target = p.target_pose(&pose).unwrap();
        let ik_tool = robot.arm.fk(&p.ik_q).translation.vector;
        worst_tool = worst_tool.max((ik_tool - target.translation.vector).norm());
        for _ in 0..10 {
            let row = p.step();
            if let Err(v) = checker.check(row.t, &row.pos, &row.vel, &row.acc) {
                panic!("{v}");
            }
        }
    }
    let after = obstacle_distance(&p.row().pos[..7]);
    let elbow_after = robot.arm.frames(&p.row().pos[..7])[4].translation.vector;
    let moved = (elbow_after - elbow).norm();
    eprintln!(
        "obstacle distance {before:.4} -> {after:.4} m, elbow moved {moved:.4} m, IK tool within {worst_tool:.1e} m"
    );
    assert!(worst_tool <= 1e-5, "the self-motion moved the tool {worst_tool} m");
    (before, after, moved)
}

/// The stop sweep bound of the motion envelope (issue 19, `stop_sweep_m`) holds: on both arms of `ar601`, from
/// 300 configurations spread over the limits (seeded), along paths in which every joint travels at most its
/// allowance `w[i]` (straight, and out-and-back, each sampled at 40 points), no core end of any moving shape gets
/// farther from where it started than the bound; and the bound is never above the configuration-free
/// `Σᵢ Rᵢ,b·wᵢ`, and below it somewhere.
#[test]
fn the_stop_sweep_bound_holds_along_paths() {
    use crate::collision::{Capsule, MAX_MOVING_SHAPES};
    let body = crate::robot::Body::preset("ar601").unwrap();
    let mut next = splitmix_uniform(0x5eed);
    let (mut tighter, mut worst_ratio) = (0usize, 0.0f64);
    for name in ["left", "right"] {
        let robot = body.arm(name).unwrap().robot.clone();
        let model = robot.collision_model(&Scene::empty()).unwrap();
        let limits = robot.arm.limits();
        let (n, nb, k) = (model.dof(), model.n_bodies(), model.n_moving_shapes());
        let reach = model.reach_body_m().to_vec();
        let mut caps0 = [Capsule::ZERO; MAX_MOVING_SHAPES];
        let mut caps = [Capsule::ZERO; MAX_MOVING_SHAPES];
        let mut axes = [(Vector3::zeros(), Vector3::zeros()); crate::kinematics::MAX_DOF];
        for _ in 0..300 {
            let q0: Vec<f64> = limits.iter().map(|l| l.min + next() * (l.max - l.min)).collect();
            let w: Vec<f64> = (0..n).map(|_| 0.3 * next()).collect();
            let dir: Vec<f64> = (0..n).map(|i| w[i] * (2.0 * next() - 1.0).signum() * next().sqrt()).collect();
            assert!(model.moving_capsules_and_axes(&q0, &mut caps0, &mut axes));
            let bounds: Vec<f64> = (0..k)
                .map(|s| {
                    super::guard::stop_sweep_m(
                        &caps0[s],
                        model.moving_shape_body(s) as usize,
                        &axes[..n],
                        &w,
                        &reach,
                        nb,
                    )
                })
                .collect();
            for (s, b) in bounds.iter().enumerate() {
                let body = model.moving_shape_body(s) as usize;
                let free: f64 = (0..n).map(|i| reach[i * nb + body] * w[i]).sum();
                assert!(*b <= free + 1e-12, "{name}: {b} above {free}");
                tighter += usize::from(*b < 0.9 * free);
            }
            for out_and_back in [false, true] {
                for j in 0..=40 {
                    let s = f64::from(j) / 40.0;
                    // Out-and-back: each joint's travel (total variation) is still at most its allowance.
                    let f = if out_and_back { 0.5 * (1.0 - (2.0 * s - 1.0).abs()) } else { s };
                    let q: Vec<f64> = q0.iter().zip(&dir).map(|(a, d)| a + f * d).collect();
                    assert!(model.moving_capsules(&q, &mut caps));
                    for sh in 0..k {
                        let moved = (caps[sh].a - caps0[sh].a).norm().max((caps[sh].b - caps0[sh].b).norm());
                        worst_ratio = worst_ratio.max(moved / bounds[sh].max(1e-12));
                        assert!(moved <= bounds[sh] + 1e-12, "{name} shape {sh}: moved {moved} > bound {}", bounds[sh]);
                    }
                }
            }
        }
    }
    assert!(tighter > 0, "the configuration's lever arms never tightened the bound");
    eprintln!("stop sweep: worst moved/bound {worst_ratio:.3}; {tighter} shape bounds under 0.9 of the free one");
}

/// A seeded stream of uniform numbers in [0, 1) (splitmix64), for the tests' deterministic noise and samples.
fn splitmix_uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}
