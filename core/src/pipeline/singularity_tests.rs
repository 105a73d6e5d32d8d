//! Paths through the arms' singularities, through the whole pipeline (calibration, IK, joint filter, guard,
//! trajectory): tracking stays smooth there.
//!
//! Each case sweeps one joint of a configuration through (or, at a joint limit, up to) a singular value and
//! back out the other side, smoothly (zero velocity at both ends, 3 s), with the other joints held: the tool pose
//! of every configuration of the sweep is turned into the tracker pose the calibration maps onto it, and the
//! poses are fed at 100 Hz. The singularities:
//! - shoulder: the wrist centre (the origin of joint 6's frame) on the joint-1 axis (q2 and q3 found by a search,
//!   checked to be on the axis within 1 µm), crossed by sweeping q2 (the paper arm: q3, its upper arm being
//!   perpendicular to joint 3's axis);
//! - elbow: the arm stretched, q4 through 0 (the Panda cannot: its q4 stops at −0.07 rad, so it sweeps up to that
//!   limit and back);
//! - wrist: q6 through 0, where joints 5 and 7 align (the paper arm's XYZ wrist aligns them at ±π/2, beyond its
//!   ±70° limits: it sweeps up to the limit and back; the Panda's q6 = 0 folds the hand onto the forearm, which
//!   the guard holds off, so it sweeps through q6 = π, where its joints 5 and 7 are parallel).
//!
//! Every row is checked by the invariant checker (limits, continuity of position, velocity and acceleration, jerk,
//! and the collision margin); on top, per case:
//! - chatter: sign changes of each arm joint's acceleration, counted with hysteresis (a change counts when the
//!   acceleration has gone beyond ±10 % of the joint's limit on the other side), per second of the sweep, at
//!   most [`MAX_ACC_SIGN_CHANGES_PER_S`] on every joint;
//! - velocity: the peak |q̇| / limit over the arm joints (the invariants bound it by 1), printed;
//! - no jump: no row moves a joint further than its velocity limit allows (the invariants), the commanded tool
//!   never leaves the target tool path by more than [`MAX_DEVIATION_M`], and it ends within 2 mm and 0.02 rad of
//!   the last target after a 1.5 s hold;
//! - manipulability ([`super::Pipeline::manipulability`]), smallest over the rows: at an elbow or wrist
//!   elbow singularity it falls below a tenth of its value at the start (the path really goes through it); at
//!   the shoulder and the wrist of a 7-joint arm the Jacobian keeps its rank (the seventh joint takes over from
//!   the aligned one: these are the arm-angle parametrisation's singularities, where analytic IK loses ψ), so
//!   it is printed only.
//!
//! Run with `cargo test -p teleglove-core --lib singularit -- --nocapture` for the table of figures.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use super::invariants::{InvariantChecker, Tolerance};
use super::{Pipeline, PipelineConfig, RowStatus};
use crate::frame::TrackerPose;
use crate::hand::HandModel;
use crate::robot::Robot;

/// The chatter bound: sign changes of one joint's acceleration per second of a sweep (4.5 s with the hold). A
/// tracking loop that chatters flips at its 100 Hz replanning rate; the smooth sweeps of the iiwa and the paper
/// arm flip at most 1.6 times a second, and the Panda's bang-bang tracking plans (jerk 3750-10000 rad/s³) about 4
/// times a second on a sweep that passes no singularity (its q6 = π case).
const MAX_ACC_SIGN_CHANGES_PER_S: f64 = 8.0;

/// The commanded tool stays this close to the target tool path, m (the tracking lag at the sweep's speed is
/// along the path, not away from it).
const MAX_DEVIATION_M: f64 = 0.01;

/// A sign change of a joint's acceleration counts when the acceleration has gone beyond this share of the joint's
/// limit on both sides (smaller wiggles are the 10 ms replanning's own, and move a joint by microradians).
const CHATTER_ACC_FRACTION: f64 = 0.1;

/// Duration of a sweep, s.
const SWEEP_S: f64 = 3.0;

/// Hold at the end of a sweep before the tool's final error is measured, s.
const HOLD_S: f64 = 1.5;

#[derive(Debug, Clone, Copy)]
enum Singularity {
    Shoulder,
    Elbow,
    Wrist,
}

/// One path: a robot, a singularity, the swept joint's value at the singularity and the sweep's half-width (rad).
#[derive(Debug)]
struct Case {
    robot: &'static str,
    singularity: Singularity,
    /// The swept joint (0-based).
    joint: usize,
    /// The swept joint goes from `centre − half_width` to `centre + half_width`, clamped into its limits (rad).
    half_width: f64,
    /// The sweep turns at the singular value instead of crossing it (a joint limit there): `centre ± half_width`
    /// to the centre and back.
    turns: bool,
    /// The swept joint's value at the singularity (rad), when it is not found by the shoulder's search or 0.
    centre: Option<f64>,
    /// The Jacobian loses rank there: the smallest manipulability must fall below a tenth of the start's.
    rank_loss: bool,
}

/// What one run measured.
#[derive(Debug)]
struct Measured {
    max_sign_changes_per_s: f64,
    worst_joint: usize,
    peak_vel_ratio: f64,
    min_manipulability: f64,
    start_manipulability: f64,
    final_error_m: f64,
    final_error_rad: f64,
    unreachable_rows: u64,
    guard_rows: u64,
    /// The largest distance of the commanded tool from the target tool path, m.
    max_deviation_m: f64,
}

/// The distance of the wrist centre from the joint-1 axis at `q`, m.
fn off_axis(robot: &Robot, q: &[f64]) -> f64 {
    let frames = robot.arm.frames(q);
    let (origin, axis) = (frames[1].translation.vector, frames[1].rotation * Vector3::z());
    let w = frames[6].translation.vector - origin;
    (w - axis * axis.dot(&w)).norm()
}

/// A configuration with the wrist centre on the joint-1 axis, from `q` (its elbow and wrist kept): q2 and q3 are
/// searched, a grid over their limits and then alternating golden-section refinements of each. Returns `q` with
/// those two values.
fn shoulder_singular(robot: &Robot, q: &[f64]) -> Vec<f64> {
    let (l2, l3) = (robot.arm.limits()[1], robot.arm.limits()[2]);
    let with = |v2: f64, v3: f64| {
        let mut q = q.to_vec();
        q[1] = v2;
        q[2] = v3;
        q
    };
    // Only configurations clear of the preset's collision scene (a humanoid's wrist on its shoulder axis can be
    // inside its own torso).
    let model = super::guard_of_preset(robot).map(|s| robot.collision_model(&s.scene).unwrap());
    let clear = |q: &[f64]| model.as_ref().is_none_or(|m| m.min_distance(q) > 0.08);
    let n = 60;
    let grid = |l: crate::limits::JointLimits, k: usize| l.min + (l.max - l.min) * (0.02 + 0.96 * k as f64 / n as f64);
    let mut best = (f64::INFINITY, q[1], q[2]);
    for a in 0..=n {
        for b in 0..=n {
            let (v2, v3) = (grid(l2, a), grid(l3, b));
            let q = with(v2, v3);
            let d = off_axis(robot, &q);
            if d < best.0 && clear(&q) {
                best = (d, v2, v3);
            }
        }
    }
    let golden = |f: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64| {
        let g = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..80 {
            let (c, d) = (b - g * (b - a), a + g * (b - a));
            if f(c) < f(d) {
                b = d;
            } else {
                a = c;
            }
        }
        0.5 * (a + b)
    };
    let (mut v2, mut v3) = (best.1, best.2);
    let (w2, w3) = ((l2.max - l2.min) / n as f64, (l3.max - l3.min) / n as f64);
    for _ in 0..30 {
        v2 = golden(&|v| off_axis(robot, &with(v, v3)), (v2 - w2).max(l2.min), (v2 + w2).min(l2.max));
        v3 = golden(&|v| off_axis(robot, &with(v2, v)), (v3 - w3).max(l3.min), (v3 + w3).min(l3.max));
    }
    with(v2, v3)
}

/// The tracker pose (operator frame) that `p`'s calibration maps onto the tool pose at `q`.
fn tracker_pose_for(p: &Pipeline, robot: &Robot, q: &[f64], seq: u64, t: f64) -> TrackerPose {
    let c = p.calibration();
    let quat = |w: [f64; 4]| UnitQuaternion::from_quaternion(Quaternion::new(w[0], w[1], w[2], w[3]));
    let (eyes, hand_to_tool) = (quat(c.eyes_rotation), quat(c.hand_to_tool));
    let tool = robot.arm.fk(q);
    let position = Vector3::from(c.operator_shoulder)
        + eyes.inverse() * (tool.translation.vector - Vector3::from(c.robot_shoulder)) / c.scale;
    let r = eyes.inverse() * tool.rotation * hand_to_tool.inverse();
    let r = r.into_inner();
    TrackerPose { seq, t, position: position.into(), orientation: [r.w, r.i, r.j, r.k] }
}

fn run(case: &Case) -> Measured {
    let robot = Robot::preset(case.robot).unwrap();
    let limits = robot.arm.limits().to_vec();
    let n = limits.len();
    let mut base = super::default_home(&limits);
    let l = limits[case.joint];
    let centre = match case.singularity {
        Singularity::Shoulder => {
            base = shoulder_singular(&robot, &base);
            let d = off_axis(&robot, &base);
            assert!(d < 1e-6, "{case:?}: the wrist centre is {d} m off the joint-1 axis at {base:?}");
            base[case.joint]
        }
        Singularity::Elbow | Singularity::Wrist => case.centre.unwrap_or(0.0).clamp(l.min + 1e-3, l.max - 1e-3),
    };
    // The sweep: a smooth 0 → 1 → (turning sweeps: → 0) of the swept joint from one side to the other.
    let (from, to) = ((centre - case.half_width).max(l.min + 1e-3), (centre + case.half_width).min(l.max - 1e-3));
    let at = |t: f64| -> Vec<f64> {
        let s = (t / SWEEP_S).clamp(0.0, 1.0);
        let mut q = base.clone();
        q[case.joint] = if case.turns {
            // Out on the free side, to the singular value at the middle, back.
            let side = if to - centre > centre - from { to } else { from };
            centre + (side - centre) * (0.5 * (1.0 + (std::f64::consts::TAU * s).cos()))
        } else {
            from + (to - from) * 0.5 * (1.0 - (std::f64::consts::PI * s).cos())
        };
        q
    };
    let mut config = PipelineConfig::new(robot.clone(), HandModel::human(0.19).unwrap());
    config.home_q = Some(at(0.0));
    let mut p = Pipeline::new(config).unwrap();
    // The poses really map onto the sweep's tool poses.
    let probe = tracker_pose_for(&p, &robot, &at(0.4 * SWEEP_S), 0, 0.0);
    let mapped = p.target_pose(&probe).unwrap();
    let want = robot.arm.fk(&at(0.4 * SWEEP_S));
    assert!((mapped.translation.vector - want.translation.vector).norm() < 1e-9, "{case:?}: the inverse mapping");
    assert!(mapped.rotation.angle_to(&want.rotation) < 1e-9, "{case:?}: the inverse mapping's rotation");

    // The target tool path, sampled every 2 ms: the tube the commanded tool must stay in.
    let tube: Vec<Vector3<f64>> =
        (0..=(SWEEP_S * 500.0) as usize).map(|k| robot.arm.fk(&at(k as f64 * 2e-3)).translation.vector).collect();
    let mut max_deviation_m = 0.0f64;
    let mut checker = InvariantChecker::new(p.joint_limits(), p.control_period_s(), Tolerance::default());
    if let (Some(model), Some(s)) = (p.collision_model().cloned(), p.config().safety.clone()) {
        checker = checker.with_collision(model, s.safety_margin_m);
    }
    let row = p.row();
    checker.check(row.t, &row.pos, &row.vel, &row.acc).unwrap();
    let start_manipulability = p.manipulability();
    let (mut min_manipulability, mut peak_vel_ratio) = (start_manipulability, 0.0f64);
    // Hysteresis sign of each joint's acceleration (0: not yet beyond the threshold), and the flips.
    let mut sign = vec![0i8; n];
    let mut flips = vec![0u64; n];
    let (mut unreachable_rows, mut guard_rows) = (0u64, 0u64);
    let n_inputs = ((SWEEP_S + HOLD_S) * 100.0).round() as u64;
    for k in 0..=n_inputs {
        let t = k as f64 * 0.01;
        p.push_pose(&tracker_pose_for(&p, &robot, &at(t), k + 1, t)).unwrap();
        for _ in 0..10 {
            let row = p.step();
            if let Err(v) = checker.check(row.t, &row.pos, &row.vel, &row.acc) {
                panic!("{case:?}: {v}");
            }
            unreachable_rows += u64::from(row.status == RowStatus::Unreachable);
            guard_rows += u64::from(row.status == RowStatus::CollisionGuard);
            for (j, lim) in limits.iter().enumerate() {
                peak_vel_ratio = peak_vel_ratio.max(row.vel[j].abs() / lim.max_vel);
                let a = row.acc[j];
                let s = if a > CHATTER_ACC_FRACTION * lim.max_acc {
                    1
                } else if a < -CHATTER_ACC_FRACTION * lim.max_acc {
                    -1
                } else {
                    0
                };
                if s != 0 && sign[j] != 0 && s != sign[j] {
                    flips[j] += 1;
                }
                if s != 0 {
                    sign[j] = s;
                }
            }
            min_manipulability = min_manipulability.min(p.manipulability());
            let tool = robot.arm.fk(&p.row().pos[..n]).translation.vector;
            let off = tube.iter().map(|x| (x - tool).norm_squared()).fold(f64::INFINITY, f64::min).sqrt();
            max_deviation_m = max_deviation_m.max(off);
        }
    }
    let (worst_joint, worst) = flips.iter().enumerate().fold((0, 0), |b, (j, f)| if *f > b.1 { (j, *f) } else { b });
    let tool = robot.arm.fk(&p.row().pos[..n]);
    let last = robot.arm.fk(&at(SWEEP_S));
    Measured {
        max_sign_changes_per_s: worst as f64 / (SWEEP_S + HOLD_S),
        worst_joint,
        peak_vel_ratio,
        min_manipulability,
        start_manipulability,
        final_error_m: (tool.translation.vector - last.translation.vector).norm(),
        final_error_rad: tool.rotation.angle_to(&last.rotation),
        unreachable_rows,
        guard_rows,
        max_deviation_m,
    }
}

#[test]
fn tracking_through_singularities_is_smooth() {
    use Singularity::*;
    let pi = std::f64::consts::PI;
    let case = |robot, singularity, joint, half_width, turns, centre, rank_loss| Case {
        robot,
        singularity,
        joint,
        half_width,
        turns,
        centre,
        rank_loss,
    };
    let cases = [
        case("iiwa14", Shoulder, 1, 0.25, false, None, false),
        case("iiwa14", Elbow, 3, 0.5, false, None, true),
        case("iiwa14", Wrist, 5, 0.5, false, None, false),
        case("paper", Shoulder, 2, 0.25, false, None, false),
        // The paper's elbow stops at 0 (stretched): up to it and back.
        case("paper", Elbow, 3, 0.5, true, None, true),
        // Its XYZ wrist aligns joints 5 and 7 at β_C = ±π/2, beyond its ±70° limits: up to the limit and back.
        case("paper", Wrist, 5, 0.5, true, Some(1.3), false),
        case("panda", Shoulder, 1, 0.25, false, None, false),
        // The Panda's q4 stops at −0.07 rad, nearly stretched: up to it and back.
        case("panda", Elbow, 3, 0.7, true, Some(0.0), true),
        // Its q6 = 0 folds the hand onto the forearm (the guard holds it off); joints 5 and 7 are parallel at π.
        case("panda", Wrist, 5, 0.4, false, Some(pi), false),
    ];
    let mut failures = Vec::new();
    for case in &cases {
        let m = run(case);
        eprintln!(
            "{} {:?}: acc sign changes {:.2}/s (joint {}), peak |qdot|/limit {:.3}, manipulability {:.4} -> min \
             {:.2e}, off the tool path {:.1} mm, final error {:.2e} m {:.2e} rad, unreachable rows {}, guard rows {}",
            case.robot,
            case.singularity,
            m.max_sign_changes_per_s,
            m.worst_joint + 1,
            m.peak_vel_ratio,
            m.start_manipulability,
            m.min_manipulability,
            1e3 * m.max_deviation_m,
            m.final_error_m,
            m.final_error_rad,
            m.unreachable_rows,
            m.guard_rows
        );
        if m.max_sign_changes_per_s > MAX_ACC_SIGN_CHANGES_PER_S {
            failures.push(format!("{} {:?}: chatter {:?}", case.robot, case.singularity, m));
        }
        if m.peak_vel_ratio > 1.0 + 1e-6 {
            failures.push(format!("{} {:?}: velocity {:?}", case.robot, case.singularity, m));
        }
        if m.final_error_m > 2e-3 || m.final_error_rad > 0.02 {
            failures.push(format!("{} {:?}: did not follow {:?}", case.robot, case.singularity, m));
        }
        if m.max_deviation_m > MAX_DEVIATION_M {
            failures.push(format!("{} {:?}: left the tool path {:?}", case.robot, case.singularity, m));
        }
        if case.rank_loss && m.min_manipulability > 0.1 * m.start_manipulability {
            failures.push(format!("{} {:?}: never near the singularity {:?}", case.robot, case.singularity, m));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
