//! Tests of the collision model: the closed form against parry, the presets' geometry, scenes.

use nalgebra::Vector3;
use proptest::prelude::*;

use super::distance::{self, Capsule};
use super::*;
use crate::robot::Robot;

fn model(name: &str) -> CollisionModel {
    let robot = Robot::preset(name).unwrap();
    robot.collision_model(&Scene::preset(name).unwrap()).unwrap()
}

fn capsule_strategy() -> impl Strategy<Value = Capsule> {
    let point = || prop::array::uniform3(-0.3f64..0.3);
    (point(), prop::array::uniform3(-0.15f64..0.15), 0.01f64..0.09).prop_map(|(c, h, r)| Capsule {
        a: Vector3::from(c) - Vector3::from(h),
        b: Vector3::from(c) + Vector3::from(h),
        r,
    })
}

proptest! {
    /// The closed form agrees with parry's GJK on capsules (within parry's own GJK tolerance, measured up to
    /// 1.4e-5 m, see the reference notes) for separated capsules and reports overlap for overlapping ones; and
    /// with parry's closed-form segment distance to 1e-9 m.
    #[test]
    fn closed_form_agrees_with_parry(c1 in capsule_strategy(), c2 in capsule_strategy()) {
        let ours = distance::capsule_capsule(&c1, &c2);
        let gjk = distance::parry_capsule_capsule(&c1, &c2);
        let segments = distance::parry_segments_minus_radii(&c1, &c2);
        prop_assert!((ours - segments).abs() < 1e-9, "closed form {ours} against parry's segments {segments}");
        if ours > 0.0 {
            prop_assert!((ours - gjk).abs() < 5e-5, "closed form {ours} against parry GJK {gjk}");
        } else {
            prop_assert!(gjk < 5e-5, "overlap {ours} but parry GJK says {gjk}");
        }
    }

    /// Parallel and degenerate (point) segments are handled like any other.
    #[test]
    fn degenerate_capsules_agree_with_parry(
        c in prop::array::uniform3(-0.3f64..0.3),
        d in prop::array::uniform3(-0.3f64..0.3),
        h in prop::array::uniform3(-0.15f64..0.15),
        shift in -0.2f64..0.2,
    ) {
        let (c, d, h) = (Vector3::from(c), Vector3::from(d), Vector3::from(h));
        let point = Capsule { a: c, b: c, r: 0.02 };
        let seg = Capsule { a: d - h, b: d + h, r: 0.03 };
        let parallel = Capsule { a: d - h + Vector3::new(0.0, 0.0, shift), b: d + h + Vector3::new(0.0, 0.0, shift), r: 0.03 };
        for (x, y) in [(point, seg), (seg, point), (seg, parallel), (point, point)] {
            let ours = distance::capsule_capsule(&x, &y);
            let reference = distance::parry_segments_minus_radii(&x, &y);
            prop_assert!((ours - reference).abs() < 1e-9, "{ours} against {reference}");
        }
    }

    /// The closed-form capsule–box distance agrees with parry's segment–cuboid GJK to 1e-9 m for random poses and
    /// sizes: separated, touching (the core's end on a face, edge or corner), crossing and inside, for segments and
    /// points, some parallel to the box's faces; when the core touches or enters the box both are `-r`.
    #[test]
    fn closed_form_box_agrees_with_parry(
        centre in prop::array::uniform3(-0.3f64..0.3),
        axis in prop::array::uniform3(-1.0f64..1.0),
        angle in -3.2f64..3.2,
        half in prop::array::uniform3(0.005f64..0.2),
        local in prop::array::uniform3(-1.6f64..1.6),
        dir in prop::array::uniform3(-0.3f64..0.3),
        snap in prop::array::uniform3(0usize..4),
        r in 0.0f64..0.09,
    ) {
        let pose = nalgebra::Isometry3::new(Vector3::from(centre), Vector3::from(axis) * angle);
        let half = Vector3::from(half);
        let b = BoxShape { pose, cuboid: parry3d_f64::shape::Cuboid::new(half) };
        // One end in the box's frame, in units of the half extents (|u| ≤ 1 inside); `snap` puts coordinates on a
        // face plane exactly (touching cases) and makes the segment parallel to faces.
        let mut p = Vector3::from_fn(|i, _| local[i] * half[i]);
        let mut d = Vector3::from(dir);
        for i in 0..3 {
            match snap[i] {
                1 => p[i] = half[i] * local[i].signum(),
                2 => d[i] = 0.0,
                _ => {}
            }
        }
        let points = [(p, p + d), (p, p), (p + d, p)];
        for (a, e) in points {
            let c = Capsule { a: (pose * nalgebra::Point3::from(a)).coords, b: (pose * nalgebra::Point3::from(e)).coords, r };
            let ours = distance::capsule_box(&c, &b);
            let reference = distance::parry_capsule_box(&c, &b);
            prop_assert!((ours - reference).abs() < 1e-9, "closed form {ours} against parry {reference} for {c:?}");
            prop_assert!(ours >= -r - 1e-15, "{ours} below -r");
        }
    }

    /// The sweep bound holds: no distance changes by more than Σ Rᵢ·|Δqᵢ| between two configurations.
    #[test]
    fn distances_change_no_faster_than_the_sweep_bound(
        robot in prop::sample::select(vec!["iiwa14", "panda", "paper"]),
        u in prop::array::uniform7(0.0f64..1.0),
        dq in prop::array::uniform7(-0.3f64..0.3),
    ) {
        let m = model(robot);
        let limits = Robot::preset(robot).unwrap().arm.limits();
        let q: Vec<f64> = limits.iter().zip(u).map(|(l, u)| l.min + u * (l.max - l.min)).collect();
        let q2: Vec<f64> = q.iter().zip(dq).map(|(q, d)| q + d).collect();
        let (d1, d2) = (m.min_distance(&q), m.min_distance(&q2));
        prop_assert!((d1 - d2).abs() <= m.sweep_bound_m(&dq) + 1e-12, "{d1} -> {d2}, bound {}", m.sweep_bound_m(&dq));
        // And per pair, over the joints that move the pair.
        let (mut p1, mut p2) = (vec![0.0; m.n_pairs()], vec![0.0; m.n_pairs()]);
        m.pair_distances(&q, &mut p1);
        m.pair_distances(&q2, &mut p2);
        let nb = m.n_bodies();
        for (k, (&(lo, hi), &b)) in m.pair_joints().iter().zip(m.pair_bodies()).enumerate() {
            let bound: f64 =
                (lo as usize..hi as usize).map(|i| m.reach_body_m()[i * nb + b as usize] * dq[i].abs()).sum();
            prop_assert!((p1[k] - p2[k]).abs() <= bound + 1e-12, "pair {:?}: {} -> {}, bound {bound}", m.checked_pairs()[k], p1[k], p2[k]);
        }
    }
}

#[test]
fn capsule_against_plane_and_box() {
    let c = Capsule { a: Vector3::new(0.0, 0.0, 0.3), b: Vector3::new(0.2, 0.0, 0.1), r: 0.05 };
    assert!((distance::capsule_plane(&c, &Vector3::z(), 0.0) - 0.05).abs() < 1e-12);
    let b = BoxShape {
        pose: nalgebra::Isometry3::translation(0.5, 0.0, 0.1),
        cuboid: parry3d_f64::shape::Cuboid::new(Vector3::new(0.1, 0.1, 0.1)),
    };
    // The capsule's end (0.2, 0, 0.1) faces the box's side at x = 0.4: 0.2 minus the radius.
    assert!((distance::capsule_box(&c, &b) - 0.15).abs() < 1e-9, "{}", distance::capsule_box(&c, &b));
    let inside = Capsule { a: Vector3::new(0.5, 0.0, 0.1), b: Vector3::new(0.5, 0.0, 0.1), r: 0.05 };
    assert!(distance::capsule_box(&inside, &b) <= -0.05 + 1e-12);
}

/// Every preset loads its geometry, checks pairs, and holds its reference and default home configurations with
/// more than the default margin.
#[test]
fn presets_are_clear_at_home() {
    for name in ["iiwa14", "panda", "paper"] {
        let robot = Robot::preset(name).unwrap();
        let m = model(name);
        assert!(m.n_pairs() > 5, "{name}: {} pairs", m.n_pairs());
        let config = crate::pipeline::PipelineConfig::new(robot.clone(), crate::hand::HandModel::human(0.19).unwrap());
        let p = crate::pipeline::Pipeline::new(config).unwrap();
        let home = crate::pipeline::default_home(&robot.arm.limits());
        for q in [p.home_q().to_vec(), home] {
            let d = m.distances(&q);
            let pair = d.pair.map(|(a, b)| (m.body_name(a).to_string(), m.body_name(b).to_string()));
            eprintln!("{name}: {:.4} m between {pair:?} at {q:.3?}", d.distance_m);
            assert!(d.distance_m > DEFAULT_SAFETY_MARGIN_M, "{name}: {} m between {pair:?}", d.distance_m);
        }
    }
}

/// Each preset's reach bounds are not negative, and the first joint's, which moves everything, is the largest.
#[test]
fn reach_bounds_are_ordered() {
    for name in ["iiwa14", "panda", "paper"] {
        let m = model(name);
        let r = m.reach_m();
        assert_eq!(r.len(), 7);
        assert!(r.iter().all(|v| *v >= 0.0), "{name}: {r:?}");
        assert!(r.iter().all(|v| *v <= r[0] + 1e-12) && r[0] > 0.5, "{name}: {r:?}");
    }
}

/// The table: the iiwa's hand pressed down (elbow up, hand pointing at the table) comes under the margin; the
/// base and link 1 are never checked against it.
#[test]
fn table_is_checked_except_for_base_and_link1() {
    let m = model("iiwa14");
    let pairs = m.checked_pairs();
    assert!(pairs.contains(&("hand", "table")));
    assert!(!pairs.iter().any(|p| p.1 == "table" && (p.0 == "a1" || p.0 == "base")));
    // Shoulder bent 120° forward, elbow bent: the wrist goes down to the table.
    let q = [0.0, 2.0, 0.0, -1.2, 0.0, 0.0, 0.0];
    let d = m.distances(&q);
    assert!(d.distance_m < 0.0, "{d:?}");
    assert_eq!(m.body_name(d.pair.unwrap().1), "table");
}

/// The paper arm's hand brought across to the chest touches the torso; the upper arm is checked against the head.
#[test]
fn paper_hand_reaches_into_the_torso() {
    let m = model("paper");
    let pairs = m.checked_pairs();
    let has = |x: &str, y: &str| pairs.contains(&(x, y)) || pairs.contains(&(y, x));
    assert!(has("hand", "gamma_a") && has("gamma_a", "base") && has("hand", "base"), "{pairs:?}");
    assert!(!has("gamma_b", "gamma_a") && !has("hand", "gamma_b"));
    // Scan the shoulder and the elbow for a configuration with the hand inside the robot's own body.
    let mut hand_in_body = false;
    for i in 0..24 {
        for j in 0..8 {
            for k in 0..12 {
                let q = [-1.5 + 3.0 * i as f64 / 24.0, 0.2 * j as f64, -1.5, 2.5 * k as f64 / 12.0, 0.0, 0.0, 0.0];
                let d = m.distances(&q);
                let names = d.pair.map(|(a, b)| (m.body_name(a), m.body_name(b)));
                hand_in_body |= d.distance_m < 0.0 && names == Some(("hand", "base"));
            }
        }
    }
    assert!(hand_in_body, "no scanned configuration put the hand into the body");
}

#[test]
fn non_finite_joint_values_are_never_safe() {
    let m = model("panda");
    assert_eq!(m.min_distance(&[0.0, f64::NAN, 0.0, -1.5, 0.0, 1.5, 0.0]), f64::NEG_INFINITY);
}

#[test]
fn robot_file_without_collision_section_loads_empty() {
    let text: String = crate::robot::PRESETS[1].1.split("\n[collision]").next().unwrap().to_string();
    let robot = Robot::from_toml_str(&text).unwrap();
    assert!(robot.collision.is_empty());
    let m = robot.collision_model(&Scene::empty()).unwrap();
    assert!(m.is_empty());
    assert_eq!(m.min_distance(&[0.0; 7]), f64::INFINITY);
}

#[test]
fn bad_geometry_is_refused() {
    let base = crate::robot::PRESETS[1].1;
    let unknown = format!("{base}\n[[collision.sphere]]\nbody = \"a9\"\ncenter = [0.0, 0.0, 0.0]\nradius = 0.1\n");
    assert!(matches!(
        Robot::from_toml_str(&unknown),
        Err(crate::robot::RobotError::Collision(CollisionError::UnknownBody(b))) if b == "a9"
    ));
    let negative = format!("{base}\n[[collision.sphere]]\nbody = \"a3\"\ncenter = [0.0, 0.0, 0.0]\nradius = -0.1\n");
    assert!(matches!(
        Robot::from_toml_str(&negative),
        Err(crate::robot::RobotError::Collision(CollisionError::NotPositive { .. }))
    ));
    let moving_box =
        format!("{base}\n[[collision.box]]\nbody = \"a3\"\ncenter = [0.0, 0.0, 0.0]\nhalf_extents = [0.1, 0.1, 0.1]\n");
    assert!(matches!(
        Robot::from_toml_str(&moving_box),
        Err(crate::robot::RobotError::Collision(CollisionError::BoxOnMovingBody(_)))
    ));
}

#[test]
fn scene_files_parse_and_are_checked() {
    let text = r#"
        [[plane]]
        name = "wall"
        normal = [-2.0, 0.0, 0.0]
        offset = -0.8
        [[box]]
        center = [0.6, 0.0, 0.1]
        half_extents = [0.1, 0.2, 0.1]
        [[sphere]]
        center = [0.5, 0.3, 0.4]
        radius = 0.05
        [[capsule]]
        a = [0.4, -0.3, 0.0]
        b = [0.4, -0.3, 0.5]
        radius = 0.03
        exclude = ["hand"]
    "#;
    let scene = Scene::from_toml_str(text).unwrap();
    assert_eq!(scene.len(), 4);
    let robot = Robot::preset("panda").unwrap();
    let m = robot.collision_model(&scene).unwrap();
    // The wall x = 0.8 (normal normalised to -x): the Panda stretched forward reaches past it.
    let d = m.distances(&[0.0, 1.5, 0.0, -0.1, 0.0, 1.6, 0.0]);
    assert!(d.distance_m < 0.0, "{d:?}");
    assert_eq!(m.body_name(d.pair.unwrap().1), "wall");
    assert!(!m.checked_pairs().contains(&("hand", "capsule3")));

    assert!(matches!(
        Scene::from_toml_str("[[plane]]\nnormal = [0.0, 0.0, 0.0]\n"),
        Err(SceneError::ZeroNormal { index: 0 })
    ));
    assert!(matches!(
        Scene::from_toml_str("[[sphere]]\ncenter = [0.0, 0.0, 0.0]\nradius = 0.0\n"),
        Err(SceneError::NotPositive { what: "sphere", .. })
    ));
    assert!(matches!(Scene::from_toml_str("[[cylinder]]\n"), Err(SceneError::Parse(_))));
    assert!(matches!(Scene::preset("ur5"), Err(SceneError::UnknownPreset(_))));
    let bad_exclude =
        Scene::from_toml_str("[[sphere]]\ncenter = [0.0, 0.0, 0.0]\nradius = 0.1\nexclude = [\"elbow\"]\n").unwrap();
    assert!(matches!(robot.collision_model(&bad_exclude), Err(CollisionError::UnknownBody(_))));
}

const TWO_LINK_URDF: &str = r#"<?xml version="1.0"?>
<robot name="two">
  <link name="base_link">
    <collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.1" length="0.2"/></geometry></collision>
  </link>
  <link name="link1">
    <collision><origin xyz="0 0 0.2"/><geometry><cylinder radius="0.05" length="0.4"/></geometry></collision>
  </link>
  <link name="link1b">
    <collision><geometry><sphere radius="0.04"/></geometry></collision>
    <collision><geometry><mesh filename="package://two/bracket.stl"/></geometry></collision>
  </link>
  <link name="link2">
    <collision><origin xyz="0 0 0.15"/><geometry><box size="0.1 0.06 0.3"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base_link"/><child link="link1"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" velocity="1"/>
  </joint>
  <joint name="fixed1" type="fixed">
    <parent link="link1"/><child link="link1b"/><origin xyz="0 0 0.4"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="link1b"/><child link="link2"/><origin xyz="0 0 0.02"/><axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" velocity="1"/>
  </joint>
</robot>"#;

/// URDF `<collision>` geometry lands on the right bodies in the right place: a plane at z = 0 sees link1's
/// capsule (the cylinder from 0.3 to 0.7 m above the base, turning about y at 0.3 m) at its computed height.
#[test]
fn urdf_collision_geometry_becomes_capsules() {
    let opts = crate::urdf::UrdfOptions::default();
    let chain = crate::urdf::chain_from_urdf(TWO_LINK_URDF, "base_link", "link2", &opts).unwrap();
    let c = crate::urdf::collision_from_urdf(TWO_LINK_URDF, "base_link", "link2").unwrap();
    assert_eq!(c.skipped_meshes, vec!["link1b: package://two/bracket.stl".to_string()]);
    let bodies: Vec<&str> = c.spec.capsule.iter().map(|s| s.body.as_str()).collect();
    assert_eq!(bodies, ["base", "j1", "j2"]);
    assert_eq!(c.spec.sphere[0].body, "j1");
    // The box 0.1 × 0.06 × 0.3: along its z, half length 0.15, radius √(0.05² + 0.03²).
    assert!((c.spec.capsule[2].radius - (0.05f64.powi(2) + 0.03f64.powi(2)).sqrt()).abs() < 1e-12);
    let only_link1 = CollisionSpec { capsule: vec![c.spec.capsule[1].clone()], ..CollisionSpec::default() };
    let table = Scene::from_toml_str("[[plane]]\nnormal = [0.0, 0.0, 1.0]\n").unwrap();
    let m = CollisionModel::new(&chain, &only_link1, &table).unwrap();
    let r = 0.05;
    // Upright: the lower end at 0.3 m. Turned a quarter about y: both ends at 0.3 m. Turned half: the far end
    // at 0.3 - 0.4 = -0.1 m.
    for (q1, lowest) in [(0.0, 0.3), (std::f64::consts::FRAC_PI_2, 0.3), (std::f64::consts::PI - 1e-9, -0.1)] {
        let d = m.min_distance(&[q1, 0.0]);
        assert!((d - (lowest - r)).abs() < 1e-6, "q1 {q1}: {d}");
    }
    // The whole model builds, with the sphere on j1 and the box on j2 checked against the base.
    let full = CollisionModel::new(&chain, &c.spec, &Scene::empty()).unwrap();
    assert!(full.checked_pairs().contains(&("j2", "base")));
}
