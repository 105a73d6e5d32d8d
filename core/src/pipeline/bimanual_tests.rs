//! Tests of [`Bimanual`]: the shared world, the rule (proptest over hostile pairs of streams), the shared
//! calibration.

use proptest::prelude::*;

use super::*;
use crate::collision::DEFAULT_SAFETY_MARGIN_M;
use crate::pipeline::invariants::{InvariantChecker, Tolerance};

fn ar601() -> Bimanual {
    let body = Body::preset("ar601").unwrap();
    let hand = HandModel::human(0.19).unwrap();
    Bimanual::from_body(&body, ["left", "right"], [hand, hand.mirrored()]).unwrap()
}

fn pose(seq: u64, t: f64, p: Vector3<f64>, q: UnitQuaternion<f64>) -> TrackerPose {
    let q = q.into_inner();
    TrackerPose { seq, t, position: p.into(), orientation: [q.w, q.i, q.j, q.k] }
}

/// What a run of both arms measured.
#[derive(Debug)]
struct Run {
    /// The smallest distance of the shared world over every row pair (self, body, between the arms), m.
    min_distance_m: f64,
    /// The smallest distance between the two arms alone, m.
    min_arm_distance_m: f64,
    /// Rows with status `collision_guard`, per arm.
    guard_rows: [usize; 2],
}

/// Runs `hands(t)` (both hands' positions and orientations, operator frame) at 100 Hz through both arms, 10 control
/// periods per pose, checking every row of each arm (limits, continuity) and the shared world's exact distance of
/// every pair of rows of the same period.
fn run(seconds: f64, hands: impl Fn(f64) -> [(Vector3<f64>, UnitQuaternion<f64>); 2]) -> Run {
    let mut bi = ar601();
    let robots = [bi.arm(0).config().robot.clone(), bi.arm(1).config().robot.clone()];
    let mut world = SharedWorld::new([&robots[0], &robots[1]]).unwrap();
    let mut checkers = [0, 1].map(|i| {
        let p = bi.arm(i);
        InvariantChecker::new(p.joint_limits(), p.control_period_s(), Tolerance::default())
    });
    let mut out = Run { min_distance_m: f64::INFINITY, min_arm_distance_m: f64::INFINITY, guard_rows: [0; 2] };
    let n = (seconds * 100.0).round() as u64;
    for k in 0..n {
        let t = k as f64 * 0.01;
        let [(p0, r0), (p1, r1)] = hands(t);
        let (a, b) = (pose(k + 1, t, p0, r0), pose(k + 1, t, p1, r1));
        let _ = bi.push_poses([&a, &b]);
        for _ in 0..10 {
            let rows = bi.step();
            let rows = [rows[0].clone(), rows[1].clone()];
            for (i, row) in rows.iter().enumerate() {
                out.guard_rows[i] += usize::from(row.status == super::super::RowStatus::CollisionGuard);
                if let Err(v) = checkers[i].check(row.t, &row.pos, &row.vel, &row.acc) {
                    panic!("arm {i}: {v}");
                }
            }
            let (q0, q1) = (&rows[0].pos[..7], &rows[1].pos[..7]);
            let d = world.distances(q0, q1).distance_m;
            out.min_distance_m = out.min_distance_m.min(d);
            out.min_arm_distance_m = out.min_arm_distance_m.min(world.arm_distance(q0, q1));
            assert!(d >= DEFAULT_SAFETY_MARGIN_M, "t = {t}: {:?} {:?}", world.distances(q0, q1), out);
        }
    }
    out
}

/// The shared calibration maps both hands with one map: the vector between the hands is kept, scaled by the one
/// scale, and each reference configuration keeps the guard's clearance against the body and the other arm.
#[test]
fn one_body_frame_keeps_the_distance_between_the_hands() {
    let bi = ar601();
    let (c0, c1) = (bi.arm(0).calibration().clone(), bi.arm(1).calibration().clone());
    assert_eq!(c0.scale, c1.scale);
    let ident = UnitQuaternion::identity();
    for (h0, h1) in [
        (Vector3::new(0.4, 0.2, -0.3), Vector3::new(0.4, -0.2, -0.3)),
        (Vector3::new(0.3, 0.05, -0.1), Vector3::new(0.5, -0.3, -0.4)),
        (Vector3::new(0.45, -0.1, -0.2), Vector3::new(0.45, 0.1, -0.2)),
    ] {
        let (m0, m1) = (c0.map(&Pose::from_parts(h0.into(), ident)), c1.map(&Pose::from_parts(h1.into(), ident)));
        let robot = m0.translation.vector - m1.translation.vector;
        assert!((robot - c0.scale * (h0 - h1)).norm() < 1e-12, "{robot:?}");
    }
    let mut world = SharedWorld::new([&bi.arm(0).config().robot, &bi.arm(1).config().robot]).unwrap();
    let (q0, q1) = (c0.reference_q.unwrap(), c1.reference_q.unwrap());
    let d = world.distances(&q0, &q1).distance_m;
    assert!(d >= DEFAULT_SAFETY_MARGIN_M + super::super::guard::DEFAULT_TARGET_BUFFER_M, "{d}");
}

/// The exact world against the boxes: an arm's guard, given the other arm's motion box, keeps the margin against
/// every configuration in the box (the inflated capsules contain the arm's capsules anywhere in it).
#[test]
fn an_inflated_box_contains_the_arm_anywhere_in_it() {
    let body = Body::preset("ar601").unwrap();
    let (l, r) = (&body.arm("left").unwrap().robot, &body.arm("right").unwrap().robot);
    let other = r.collision_model(&Scene::empty()).unwrap();
    let mut boxed = l.collision_model(&Scene::empty()).unwrap();
    boxed.add_other_arm(&other, "other");
    let mut world = SharedWorld::new([l, r]).unwrap();
    let centre = [0.3, 0.4, -0.2, 1.2, 0.1, 0.3, 0.0];
    let half = [0.05, 0.08, 0.1, 0.06, 0.2, 0.1, 0.1];
    let mut inflation = vec![0.0; other.n_bodies()];
    other.inflation_m(&half, &mut inflation);
    assert!(boxed.place_other_arm(&other, &centre, &inflation));
    let q_left = [0.2, 0.5, 0.0, 1.4, 0.0, 0.4, 0.0];
    let mut pair_d = vec![0.0; boxed.n_pairs()];
    boxed.pair_distances(&q_left, &mut pair_d);
    let bound = boxed
        .checked_pairs()
        .iter()
        .zip(&pair_d)
        .filter(|((_, b), _)| b.starts_with("other."))
        .map(|(_, d)| *d)
        .fold(f64::INFINITY, f64::min);
    assert!(bound.is_finite() && bound < 0.2, "{bound}");
    // Corners and a low-discrepancy sample of the box.
    for k in 0..400u32 {
        let q1: Vec<f64> = (0..7)
            .map(|i| {
                let u = (f64::from(k) * [2.0f64, 3.0, 5.0, 7.0, 11.0, 13.0, 17.0][i].sqrt()).fract();
                let u = if k < 128 { f64::from((k >> i) & 1) } else { u };
                centre[i] - half[i] + 2.0 * half[i] * u
            })
            .collect();
        let exact = world.arm_distance(&q_left, &q1);
        assert!(exact >= bound - 1e-12, "{k}: exact {exact} under the box's {bound}");
    }
    // A negative or non-finite inflation is refused.
    assert!(!boxed.place_other_arm(&other, &centre, &vec![-1.0; other.n_bodies()]));
    assert!(!boxed.place_other_arm(&other, &[f64::NAN; 7], &inflation));
}

/// A hostile hand: jumps between random points up to 0.5 m from the body centre (into the other hand's space,
/// across the chest, through the body) with random orientations, each held some poses.
fn hostile_hand() -> impl Strategy<Value = Vec<([f64; 3], [f64; 3], u8)>> {
    prop::collection::vec((prop::array::uniform3(-0.5f64..0.5), prop::array::uniform3(-3.2f64..3.2), 1u8..30), 2..5)
}

fn schedule(waypoints: &[([f64; 3], [f64; 3], u8)]) -> Vec<(Vector3<f64>, UnitQuaternion<f64>)> {
    let centre = Vector3::from(OperatorPair::default().centre()) + Vector3::new(0.3, 0.0, 0.0);
    let mut out = Vec::new();
    for (p, rpy, hold) in waypoints {
        let rot = UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]);
        for _ in 0..*hold {
            out.push((centre + Vector3::from(*p), rot));
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10, ..ProptestConfig::default() })]

    /// The invariant of the rule: whatever the two target streams, no pair of rows of one period comes under the
    /// margin, between the arms or with the body (and each arm's rows keep their limits and continuity).
    #[test]
    fn no_hostile_pair_of_streams_brings_the_arms_under_the_margin(
        left in hostile_hand(),
        right in hostile_hand(),
        mirror in any::<bool>(),
    ) {
        let a = schedule(&left);
        // Half the cases: the right hand the left one's mirror image (both drive towards each other at once).
        let b = if mirror {
            a.iter().map(|(p, r)| {
                let m = mirror_orientation([r.w, r.i, r.j, r.k]);
                (Vector3::new(p.x, -p.y, p.z), UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(m[0], m[1], m[2], m[3])))
            }).collect()
        } else {
            schedule(&right)
        };
        let n = a.len().max(b.len());
        let at = |s: &[(Vector3<f64>, UnitQuaternion<f64>)], t: f64| s[((t * 100.0).round() as usize).min(s.len() - 1)];
        let r = run(n as f64 * 0.01 + 0.3, |t| [at(&a, t), at(&b, t)]);
        prop_assert!(r.min_distance_m >= DEFAULT_SAFETY_MARGIN_M, "{r:?}");
    }
}

/// Both hands driven straight at each other and through each other (the right hand the left's mirror image): the
/// arms come near each other, stop short, and no row comes under the margin.
#[test]
fn hands_driven_into_each_other_stop_short() {
    let c = Vector3::from(OperatorPair::default().centre());
    let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(0.5, 0.5, 0.5, -0.5));
    let rot_r = {
        let m = mirror_orientation([rot.w, rot.i, rot.j, rot.k]);
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(m[0], m[1], m[2], m[3]))
    };
    // 2 s: from ahead of each shoulder, both hands sweep across to the other side.
    let r = run(2.5, |t| {
        let y = 0.18 - 0.36 * (t / 2.0).min(1.0);
        let p = c + Vector3::new(0.45, y, 0.0);
        [(p, rot), (Vector3::new(p.x, -p.y, p.z), rot_r)]
    });
    assert!(r.min_distance_m >= DEFAULT_SAFETY_MARGIN_M, "{r:?}");
    assert!(r.min_arm_distance_m < DEFAULT_SAFETY_MARGIN_M + 0.06, "the arms never got near: {r:?}");
    assert!(r.guard_rows[0] > 0 && r.guard_rows[1] > 0, "{r:?}");
}

/// Who yields: the left hand held still in front of the chest, the right hand driven through it. The arm that
/// moves into the other's envelope is the one cut: the right tool stops short of its target, the left one stays
/// where its hand is (the left arm may show `collision_guard` while the right's envelope is near, but it holds).
#[test]
fn the_arm_that_moves_into_the_other_yields() {
    let c = Vector3::from(OperatorPair::default().centre());
    let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(0.5, 0.5, 0.5, -0.5));
    let m = mirror_orientation([rot.w, rot.i, rot.j, rot.k]);
    let rot_r = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(m[0], m[1], m[2], m[3]));
    let held = c + Vector3::new(0.45, 0.06, 0.0);
    let mut bi = ar601();
    let robots = [bi.arm(0).config().robot.clone(), bi.arm(1).config().robot.clone()];
    let mut world = SharedWorld::new([&robots[0], &robots[1]]).unwrap();
    let (mut left_settled, mut left_drift, mut right_short) = (None, 0.0f64, 0.0f64);
    for k in 0..300u64 {
        let t = k as f64 * 0.01;
        let y = -0.18 + 0.36 * ((t - 1.0) / 1.5).clamp(0.0, 1.0);
        let (a, b) = (pose(k + 1, t, held, rot), pose(k + 1, t, c + Vector3::new(0.45, y, 0.0), rot_r));
        let _ = bi.push_poses([&a, &b]);
        for _ in 0..10 {
            let rows = bi.step();
            let (q0, q1) = (rows[0].pos[..7].to_vec(), rows[1].pos[..7].to_vec());
            assert!(world.distances(&q0, &q1).distance_m >= DEFAULT_SAFETY_MARGIN_M);
            let tool0 = robots[0].arm.fk(&q0).translation.vector;
            if t >= 0.9 {
                let settled = *left_settled.get_or_insert(tool0);
                left_drift = left_drift.max((tool0 - settled).norm());
            }
            if t >= 2.5 {
                // The right target is through the left hand by then.
                let target = bi.arm(1).target_pose(&b).unwrap().translation.vector;
                right_short = right_short.max((robots[1].arm.fk(&q1).translation.vector - target).norm());
            }
        }
    }
    assert!(left_drift < 0.002, "the held arm moved {left_drift} m");
    assert!(right_short > 0.05, "the moving arm was not cut ({right_short} m short at most)");
}

/// The IK objective's clearance is the guard's view (issue 19): the arm's own pairs and body, and the other arm
/// where it was last set; updated in place (the same model, no allocation) each time the other arm moves.
#[test]
fn the_ik_objective_sees_the_other_arm() {
    let mut bi = ar601();
    let robots = [bi.arm(0).config().robot.clone(), bi.arm(1).config().robot.clone()];
    let mut world = SharedWorld::new([&robots[0], &robots[1]]).unwrap();
    let q0 = bi.arm(0).home_q().to_vec();
    let own = robots[0].collision_model(&bi.arm(0).config().safety.as_ref().unwrap().scene).unwrap();
    let clearance = |p: &mut Pipeline, q: &[f64]| {
        p.cache();
        let c = p.cache.0.as_ref().unwrap().solver.objective().clearance.clone().unwrap();
        (c.distance_m(q), std::sync::Arc::as_ptr(&c) as *const u8 as usize)
    };
    let mut ptr = None;
    // The right arm at rest at poses swept from its home across to the left arm's side.
    let home1 = bi.arm(1).home_q().to_vec();
    let mut saw_other = 0;
    for k in 0..=8 {
        let mut q1 = home1.clone();
        q1[0] += -0.15 * f64::from(k);
        q1[1] += 0.1 * f64::from(k);
        let limits = robots[1].arm.limits();
        let q1: Vec<f64> = q1.iter().zip(&limits).map(|(v, l)| l.clamp(*v)).collect();
        let (d, p) = bi.with_arm(0, |p| {
            assert!(p.set_other_arm(&q1));
            clearance(p, &q0)
        });
        // Exactly the smaller of the arm's own clearance and its distance to the other arm (both exact at rest).
        let exact = own.min_distance(&q0).min(world.arm_distance(&q0, &q1));
        assert!((d - exact).abs() < 1e-12, "k {k}: {d} against {exact}");
        saw_other += usize::from(d < own.min_distance(&q0) - 1e-6);
        assert_eq!(*ptr.get_or_insert(p), p, "k {k}: the clearance model was rebuilt");
    }
    assert!(saw_other > 0, "the other arm never came closer than the arm's own clearance");
}
