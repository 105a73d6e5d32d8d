//! Tests of [`Body`]: the `ar601` preset, the mirror, the arms as single-arm robots, a two-chain URDF.

use nalgebra::{Matrix3, Vector3};

use super::*;
use crate::collision::WorldGeom;

/// The `k`-th configuration of a deterministic low-discrepancy sequence over the limits (fractional parts of
/// multiples of √primes).
fn spread_q(chain: &Chain, k: u32) -> Vec<f64> {
    let primes = [2.0f64, 3.0, 5.0, 7.0, 11.0, 13.0, 17.0];
    chain
        .limits()
        .iter()
        .zip(primes)
        .map(|(l, p)| l.min + (f64::from(k) * p.sqrt()).fract() * (l.max - l.min))
        .collect()
}

/// The right arm at `q` is the left arm at `q` reflected in the body's x-z plane: every frame's origin `M·p`, its
/// axes `M·R·N`, and every link capsule reflected; the left arm is the paper arm moved to `y = +0.165`.
#[test]
fn the_right_arm_is_the_left_arm_mirrored() {
    let body = Body::preset("ar601").unwrap();
    let (left, right) = (&body.arm("left").unwrap().robot, &body.arm("right").unwrap().robot);
    let paper = Robot::preset("paper").unwrap();
    let m = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
    let n = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
    let (lm, rm) = (left.collision_model(&Scene::empty()).unwrap(), right.collision_model(&Scene::empty()).unwrap());
    for k in 1..=200 {
        let q = spread_q(&left.arm, k);
        let (fl, fr, fp) = (left.arm.frames(&q), right.arm.frames(&q), paper.arm.frames(&q));
        for ((l, r), p) in fl.iter().zip(&fr).zip(&fp) {
            assert!((m * l.translation.vector - r.translation.vector).norm() < 1e-12);
            let (rl, rr) = (l.rotation.to_rotation_matrix().into_inner(), r.rotation.to_rotation_matrix().into_inner());
            assert!((m * rl * n - rr).norm() < 1e-12);
            assert!((p.translation.vector + Vector3::new(0.0, 0.165, 0.0) - l.translation.vector).norm() < 1e-12);
        }
        let (tl, tr) = (left.arm.fk(&q), right.arm.fk(&q));
        assert!((m * tl.translation.vector - tr.translation.vector).norm() < 1e-12);
        // Every shape reflected: the moving capsules, and the body's (symmetric) shapes.
        let (sl, sr) = (lm.world_shapes(&q).unwrap(), rm.world_shapes(&q).unwrap());
        assert_eq!(sl.len(), sr.len());
        for (a, b) in sl.iter().zip(&sr) {
            match (a.geom, b.geom) {
                (WorldGeom::Capsule(a), WorldGeom::Capsule(b)) => {
                    assert!((m * a.a - b.a).norm() < 1e-12 && (m * a.b - b.b).norm() < 1e-12 && a.r == b.r);
                }
                (WorldGeom::Box { pose: pa, half_extents: ha }, WorldGeom::Box { pose: pb, half_extents: hb }) => {
                    assert!((m * pa.translation.vector - pb.translation.vector).norm() < 1e-12);
                    assert_eq!(ha, hb);
                }
                other => panic!("shape kinds differ: {other:?}"),
            }
        }
        // The same distances to the body on both sides.
        assert!((lm.min_distance(&q) - rm.min_distance(&q)).abs() < 1e-9);
    }
    assert_eq!(left.arm.limits(), right.arm.limits());
    assert!(right.arm.is_srs() && left.arm.is_srs());
}

/// The preset: two arms 0.33 m apart, the body's four shapes, rest configurations that hang clear of the body,
/// and the single-arm robots `ar601/left` and `ar601/right` keep the other arm at rest as fixed shapes.
#[test]
fn the_ar601_preset_and_its_single_arm_robots() {
    let body = Body::preset("ar601").unwrap();
    assert_eq!(body.arms().iter().map(|a| a.name.as_str()).collect::<Vec<_>>(), ["left", "right"]);
    let (l, r) = (body.arm("left").unwrap(), body.arm("right").unwrap());
    let spacing =
        l.robot.arm.frames(&l.rest_q)[1].translation.vector - r.robot.arm.frames(&r.rest_q)[1].translation.vector;
    assert!((spacing - Vector3::new(0.0, 0.33, 0.0)).norm() < 1e-12);
    assert_eq!(body.collision.boxes.len() + body.collision.capsule.len() + body.collision.sphere.len(), 4);
    for arm in body.arms() {
        let model = arm.robot.collision_model(&Scene::empty()).unwrap();
        let d = model.min_distance(&arm.rest_q);
        assert!(d > 0.03, "{} at rest is {d} m from the body", arm.name);
        // The hand hangs down beside the body, about 0.6 m below the shoulder and outboard of it.
        let tool = arm.robot.arm.fk(&arm.rest_q).translation.vector;
        let shoulder = arm.robot.arm.frames(&arm.rest_q)[1].translation.vector;
        assert!(tool.z < -0.59 && tool.x.abs() < 1e-9 && tool.y.abs() > shoulder.y.abs() + 0.1, "{tool:?}");
        let single = Robot::preset(&format!("ar601/{}", arm.name)).unwrap();
        let n_moving = |s: &CollisionSpec| s.capsule.iter().filter(|c| c.body != "base").count();
        // Three link capsules of the other arm join the base shapes.
        let base = |s: &CollisionSpec| s.capsule.iter().filter(|c| c.body == "base").count();
        assert_eq!(base(&single.collision), base(&arm.robot.collision) + 3);
        assert_eq!(n_moving(&single.collision), n_moving(&arm.robot.collision));
        let single_model = single.collision_model(&Scene::empty()).unwrap();
        assert!(single_model.min_distance(&arm.rest_q) > 0.03);
        assert!(single_model.n_pairs() > model.n_pairs());
    }
    assert!(Body::preset("ar602").is_err());
    assert!(body.arm("middle").unwrap_err().to_string().contains("left, right"));
    assert!(Robot::preset("ar601/middle").is_err());
}

/// A small URDF with a torso and two 2-joint arms fills the same structure from two base/tip pairs.
#[test]
fn a_two_chain_urdf_fills_a_body() {
    let urdf = r#"<robot name="duo">
  <link name="torso"><collision><geometry><box size="0.2 0.2 0.4"/></geometry>
    <origin xyz="0 0 -0.3"/></collision></link>
  <link name="l_base"/><link name="l1"><collision><geometry><cylinder radius="0.04" length="0.3"/></geometry>
    <origin xyz="0 0 0.15"/></collision></link><link name="l_tip"/>
  <link name="r_base"/><link name="r1"><collision><geometry><cylinder radius="0.04" length="0.3"/></geometry>
    <origin xyz="0 0 0.15"/></collision></link><link name="r_tip"/>
  <joint name="l_mount" type="fixed"><parent link="torso"/><child link="l_base"/><origin xyz="0 0.2 0"/></joint>
  <joint name="r_mount" type="fixed"><parent link="torso"/><child link="r_base"/><origin xyz="0 -0.2 0"/></joint>
  <joint name="l_j1" type="revolute"><parent link="l_base"/><child link="l1"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
  <joint name="l_j2" type="revolute"><parent link="l1"/><child link="l_tip"/><origin xyz="0 0 0.3"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
  <joint name="r_j1" type="revolute"><parent link="r_base"/><child link="r1"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
  <joint name="r_j2" type="revolute"><parent link="r1"/><child link="r_tip"/><origin xyz="0 0 0.3"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
</robot>"#;
    let body =
        Body::from_urdf(urdf, "duo", "torso", &[("left", "l_base", "l_tip"), ("right", "r_base", "r_tip")]).unwrap();
    assert_eq!(body.arms().len(), 2);
    // The torso's box becomes a capsule (the URDF rule of `collision_from_urdf`), on the body.
    assert_eq!(body.collision.capsule.len(), 1);
    for (arm, y) in [("left", 0.2), ("right", -0.2)] {
        let robot = &body.arm(arm).unwrap().robot;
        assert_eq!(robot.arm.dof(), 2);
        assert!((robot.arm.frames(&[0.0, 0.0])[1].translation.vector - Vector3::new(0.0, y, 0.0)).norm() < 1e-12);
        assert!((robot.arm.fk(&[0.0, 0.0]).translation.vector - Vector3::new(0.0, y, 0.3)).norm() < 1e-12);
        assert_eq!(robot.name, format!("duo/{arm}"));
        // Its link capsule and the torso, in the body frame.
        let shapes = robot.collision_model(&Scene::empty()).unwrap().world_shapes(&[0.0, 0.0]).unwrap();
        assert_eq!(shapes.iter().map(|s| s.moving).collect::<Vec<_>>(), [true, false]);
    }
    // A moving joint between the body and an arm's base is refused.
    let err = Body::from_urdf(urdf, "duo", "torso", &[("left", "l1", "l_tip")]).unwrap_err();
    assert!(matches!(err, BodyError::UrdfMovingBase { .. }), "{err}");
}

/// The IK of the mirrored arm gives the same joints for the mirrored target (tracking from mirrored seeds).
#[test]
fn the_mirrored_arm_solves_the_mirrored_target_alike() {
    let body = Body::preset("ar601").unwrap();
    let (left, right) = (&body.arm("left").unwrap().robot, &body.arm("right").unwrap().robot);
    let mut sl = crate::ik::Solver::with_config(&left.arm, crate::pipeline::tracking_ik_config());
    let mut sr = crate::ik::Solver::with_config(&right.arm, crate::pipeline::tracking_ik_config());
    let m = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
    let n = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
    let (mut ql, mut qr) = (vec![0.0, 0.5, 0.0, 1.2, 0.0, 0.6, 0.0], vec![0.0, 0.5, 0.0, 1.2, 0.0, 0.6, 0.0]);
    let mut worst = 0.0f64;
    for k in 1..=300u32 {
        // A smooth path of targets: the left arm's FK along a path of joints, mirrored for the right.
        let t = f64::from(k) * 0.01;
        let qp =
            [0.3 * t.sin(), 0.5 + 0.3 * (0.7 * t).sin(), 0.2 * (1.3 * t).cos(), 1.2 + 0.4 * t.sin(), 0.1, 0.6, 0.1 * t];
        let tl = left.arm.fk(&qp);
        let r = m * tl.rotation.to_rotation_matrix().into_inner() * n;
        let tr = crate::kinematics::pose_from_matrix(r, m * tl.translation.vector);
        let a = sl.solve(&tl, crate::ik::Seed::Joints(&ql));
        let b = sr.solve(&tr, crate::ik::Seed::Joints(&qr));
        (ql, qr) = (a.q.clone(), b.q.clone());
        let d = a.q.iter().zip(&b.q).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        worst = worst.max(d);
    }
    assert!(worst < 1e-6, "left and right IK differ by {worst} rad");
}
