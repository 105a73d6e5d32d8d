//! Robots from URDF: the presets written as URDF from their own tables give the same forward kinematics, limits
//! and S-R-S verdict as the presets; URDFs with arbitrary axes, fixed joints and roll-pitch-yaw origins match a
//! direct evaluation of the URDF; bad URDFs give clear errors.

use std::fmt::Write as _;

use nalgebra::{Translation3, Unit, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use teleglove_core::{
    geometry::Pose,
    kinematics::Chain,
    robot::{PRESETS, Robot},
    urdf::{UrdfError, UrdfOptions, chain_from_urdf, chain_to_urdf},
};

/// The position (m) and rotation (rad) differences of two poses.
fn pose_error(a: &Pose, b: &Pose) -> (f64, f64) {
    ((a.translation.vector - b.translation.vector).norm(), a.rotation.angle_to(&b.rotation))
}

fn random_q(chain: &Chain, rng: &mut ChaCha8Rng) -> Vec<f64> {
    chain.joints().iter().map(|j| rng.random_range(j.limits.min..=j.limits.max)).collect()
}

#[track_caller]
fn assert_same_fk(expected: &Chain, actual: &Chain, seed: u64) {
    assert_eq!(expected.dof(), actual.dof());
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut worst = (0.0f64, 0.0f64);
    for _ in 0..300 {
        let q = random_q(expected, &mut rng);
        let (dp, dr) = pose_error(&expected.fk(&q), &actual.fk(&q));
        worst = (worst.0.max(dp), worst.1.max(dr));
    }
    assert!(worst.0 < 1e-12 && worst.1 < 1e-12, "FK differs by {:.3e} m / {:.3e} rad", worst.0, worst.1);
}

/// One `<joint>` element.
fn joint(out: &mut String, name: &str, kind: &str, parent: &str, child: &str, xyz: [f64; 3], rpy: [f64; 3]) {
    let _ = writeln!(out, r#"  <link name="{child}"/>"#);
    let _ = writeln!(out, r#"  <joint name="{name}" type="{kind}">"#);
    let _ =
        writeln!(out, r#"    <origin xyz="{} {} {}" rpy="{} {} {}"/>"#, xyz[0], xyz[1], xyz[2], rpy[0], rpy[1], rpy[2]);
    let _ = writeln!(out, r#"    <parent link="{parent}"/><child link="{child}"/>"#);
}

fn limit_line(j: &toml::Value) -> String {
    let f = |k: &str| j[k].as_float().unwrap_or_else(|| panic!("{k}"));
    format!(
        r#"    <limit lower="{}" upper="{}" effort="0" velocity="{}" acceleration="{}" jerk="{}"/>"#,
        f("min"),
        f("max"),
        f("max_vel"),
        f("max_acc"),
        f("max_jerk")
    )
}

fn revolute(out: &mut String, j: &toml::Value, parent: &str, child: &str, xyz: [f64; 3], axis: &str, yaw: f64) {
    joint(out, j["name"].as_str().expect("name"), "revolute", parent, child, xyz, [0.0, 0.0, yaw]);
    let _ = writeln!(out, r#"    <axis xyz="{axis}"/>"#);
    let _ = writeln!(out, "{}\n  </joint>", limit_line(j));
}

fn fixed(out: &mut String, name: &str, parent: &str, child: &str, xyz: [f64; 3], rpy: [f64; 3]) {
    joint(out, name, "fixed", parent, child, xyz, rpy);
    let _ = writeln!(out, "  </joint>");
}

fn get(v: &toml::Value, k: &str) -> f64 {
    v.get(k).map(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)).expect("number")).unwrap_or(0.0)
}

fn pose_spec(arm: &toml::Value, k: &str) -> ([f64; 3], [f64; 3]) {
    let arr = |key: &str| -> [f64; 3] {
        arm.get(k)
            .and_then(|p| p.get(key))
            .and_then(|a| a.as_array())
            .map(|a| std::array::from_fn(|i| a[i].as_float().expect("number")))
            .unwrap_or([0.0; 3])
    };
    (arr("xyz"), arr("rpy"))
}

/// The URDF of a robot file, written from its own table (DH rows or the paper's formulas 4-6), independently
/// of the code that builds the preset's chain. Links: `world` → … → `tool`.
fn urdf_from_robot_file(text: &str) -> String {
    let doc: toml::Value = toml::from_str(text).expect("robot file");
    let arm = &doc["arm"];
    let joints = arm["joints"].as_array().expect("joints");
    let mut out = String::from("<robot name=\"from_table\" version=\"1.2\">\n  <link name=\"world\"/>\n");
    let (bxyz, brpy) = pose_spec(arm, "base");
    fixed(&mut out, "base", "world", "l0", bxyz, brpy);
    let mut parent = "l0".to_string();
    let link = |i: usize, s: &str| format!("l{i}{s}");
    match arm["convention"].as_str().expect("convention") {
        // Row i: Rz(q + offset)·Tz(d)·Tx(a)·Rx(alpha); the fixed part of row i places joint i + 1.
        "standard" => {
            for (i, j) in joints.iter().enumerate() {
                revolute(&mut out, j, &parent, &link(i + 1, ""), [0.0; 3], "0 0 1", get(j, "offset"));
                fixed(
                    &mut out,
                    &format!("row{}", i + 1),
                    &link(i + 1, ""),
                    &link(i + 1, "_fixed"),
                    [get(j, "a"), 0.0, get(j, "d")],
                    [get(j, "alpha"), 0.0, 0.0],
                );
                parent = link(i + 1, "_fixed");
            }
            if let Some(f) = arm.get("flange") {
                fixed(&mut out, "flange_rz", &parent, "flange_rz", [0.0; 3], [0.0, 0.0, get(f, "offset")]);
                fixed(
                    &mut out,
                    "flange",
                    "flange_rz",
                    "flange",
                    [get(f, "a"), 0.0, get(f, "d")],
                    [get(f, "alpha"), 0.0, 0.0],
                );
                parent = "flange".into();
            }
        }
        // Row i: Rx(alpha_{i-1})·Tx(a_{i-1})·Rz(q + offset)·Tz(d).
        "modified" => {
            for (i, j) in joints.iter().enumerate() {
                let twisted = link(i + 1, "_twist");
                fixed(
                    &mut out,
                    &format!("twist{}", i + 1),
                    &parent,
                    &twisted,
                    [get(j, "a"), 0.0, 0.0],
                    [get(j, "alpha"), 0.0, 0.0],
                );
                revolute(&mut out, j, &twisted, &link(i + 1, "_rz"), [0.0; 3], "0 0 1", get(j, "offset"));
                fixed(
                    &mut out,
                    &format!("d{}", i + 1),
                    &link(i + 1, "_rz"),
                    &link(i + 1, ""),
                    [0.0, 0.0, get(j, "d")],
                    [0.0; 3],
                );
                parent = link(i + 1, "");
            }
            if let Some(f) = arm.get("flange") {
                fixed(
                    &mut out,
                    "flange_twist",
                    &parent,
                    "flange_twist",
                    [get(f, "a"), 0.0, 0.0],
                    [get(f, "alpha"), 0.0, 0.0],
                );
                fixed(&mut out, "flange_rz", "flange_twist", "flange_rz", [0.0; 3], [0.0, 0.0, get(f, "offset")]);
                fixed(&mut out, "flange", "flange_rz", "flange", [0.0, 0.0, get(f, "d")], [0.0; 3]);
                parent = "flange".into();
            }
        }
        // Formulas 4-6 (corrected): Rz·Rx·Rz at the shoulder, Tx(l_AB)·Rz at the elbow, Tx(l_BC)·Rx·Ry·Rz at the
        // wrist, then Tx(l_CD) to the hand point: joints about x, y and z, as URDF axes.
        "paper" => {
            let l = |k: &str| arm[k].as_float().expect("length");
            let steps = [
                ([0.0; 3], "0 0 1"),
                ([0.0; 3], "1 0 0"),
                ([0.0; 3], "0 0 1"),
                ([l("upper_arm_m"), 0.0, 0.0], "0 0 1"),
                ([l("forearm_m"), 0.0, 0.0], "1 0 0"),
                ([0.0; 3], "0 1 0"),
                ([0.0; 3], "0 0 1"),
            ];
            for (i, (j, (xyz, axis))) in joints.iter().zip(steps).enumerate() {
                revolute(&mut out, j, &parent, &link(i + 1, ""), xyz, axis, 0.0);
                parent = link(i + 1, "");
            }
            fixed(&mut out, "hand", &parent, "hand", [l("hand_m"), 0.0, 0.0], [0.0; 3]);
            parent = "hand".into();
        }
        other => panic!("unknown convention {other}"),
    }
    let (txyz, trpy) = pose_spec(arm, "tool");
    fixed(&mut out, "tool", &parent, "tool", txyz, trpy);
    out.push_str("</robot>\n");
    out
}

#[test]
fn presets_from_their_tables_have_the_same_kinematics() {
    for (name, text) in PRESETS {
        let preset = Robot::preset(name).expect("preset").arm;
        let urdf = urdf_from_robot_file(text);
        let chain = chain_from_urdf(&urdf, "world", "tool", &UrdfOptions::default())
            .unwrap_or_else(|e| panic!("{name}: {e}\n{urdf}"));
        assert_same_fk(&preset, &chain, 3);
        assert_eq!(chain.joint_names(), preset.joint_names(), "{name}");
        assert_eq!(chain.limits(), preset.limits(), "{name}: limits");
        assert_eq!(chain.is_srs(), preset.is_srs(), "{name}: S-R-S verdict");
    }
    // The S-R-S check sees through URDF: the iiwa and the paper's arm are S-R-S, the Panda (offset elbow) is not.
    let srs = |n: &str| {
        let urdf = urdf_from_robot_file(PRESETS.iter().find(|p| p.0 == n).expect("preset").1);
        chain_from_urdf(&urdf, "world", "tool", &UrdfOptions::default()).expect("chain").is_srs()
    };
    assert_eq!((srs("iiwa14"), srs("paper"), srs("panda")), (true, true, false));
}

#[test]
fn exported_chains_load_back() {
    for (name, _) in PRESETS {
        let preset = Robot::preset(name).expect("preset").arm;
        let urdf = chain_to_urdf(&preset, name);
        let chain = chain_from_urdf(&urdf, "world", "tool", &UrdfOptions::default()).expect("own URDF");
        assert_same_fk(&preset, &chain, 4);
        assert_eq!(chain.limits(), preset.limits());
        // A sub-chain between inner links: joints 2..=4 only.
        let sub = chain_from_urdf(&urdf, "link_1", "link_4", &UrdfOptions::default()).expect("sub-chain");
        assert_eq!(sub.joint_names(), preset.joint_names()[1..4]);
    }
}

/// Direct URDF forward kinematics: walk from `tip` up to `base`, composing `origin · rotation(axis, q)`.
fn direct_fk(robot: &urdf_rs::Robot, base: &str, tip: &str, q_of: &dyn Fn(&str) -> f64) -> Pose {
    let mut pose = Pose::identity();
    let mut link = tip.to_string();
    while link != base {
        let j = robot.joints.iter().find(|j| j.child.link == link).expect("parent joint");
        let (x, r) = (j.origin.xyz.0, j.origin.rpy.0);
        let origin =
            Pose::from_parts(Translation3::new(x[0], x[1], x[2]), UnitQuaternion::from_euler_angles(r[0], r[1], r[2]));
        let motion = match j.joint_type {
            urdf_rs::JointType::Fixed => Pose::identity(),
            _ => {
                let axis = Unit::new_normalize(Vector3::from(j.axis.xyz.0));
                Pose::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&axis, q_of(&j.name)))
            }
        };
        pose = origin * motion * pose;
        link = j.parent.link.clone();
    }
    pose
}

#[test]
fn arbitrary_axes_and_origins_match_direct_evaluation() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for case in 0..20 {
        // A random tree: a 6-joint chain with tilted axes, rpy origins and fixed joints in between, plus a side
        // branch that must be ignored.
        let mut out = String::from("<robot name=\"random\">\n  <link name=\"root\"/>\n");
        let mut parent = "root".to_string();
        for i in 0..6 {
            let xyz: [f64; 3] = std::array::from_fn(|_| rng.random_range(-0.4..0.4));
            let rpy: [f64; 3] = std::array::from_fn(|_| rng.random_range(-3.1..3.1));
            let axis: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
            let child = format!("l{i}");
            let kind = if i == 2 { "continuous" } else { "revolute" };
            joint(&mut out, &format!("j{i}"), kind, &parent, &child, xyz, rpy);
            let _ = writeln!(out, r#"    <axis xyz="{} {} {}"/>"#, axis[0], axis[1], axis[2]);
            let _ = writeln!(out, r#"    <limit lower="-2" upper="2" effort="1" velocity="3"/>"#);
            let _ = writeln!(out, "  </joint>");
            if rng.random_bool(0.5) {
                let f_xyz: [f64; 3] = std::array::from_fn(|_| rng.random_range(-0.2..0.2));
                let f_rpy: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.5..1.5));
                fixed(&mut out, &format!("f{i}"), &child, &format!("{child}_f"), f_xyz, f_rpy);
                parent = format!("{child}_f");
            } else {
                parent = child;
            }
            if i == 3 {
                fixed(&mut out, "side", &parent, "side_branch", [0.1, 0.0, 0.0], [0.0; 3]);
            }
        }
        fixed(&mut out, "tcp", &parent, "tcp", [0.0, 0.0, 0.1], [0.3, 0.2, 0.1]);
        out.push_str("</robot>\n");

        let robot = urdf_rs::read_from_string(&out).expect("URDF");
        let chain = chain_from_urdf(&out, "root", "tcp", &UrdfOptions::default()).expect("chain");
        assert_eq!(chain.dof(), 6);
        assert_eq!(chain.limits()[2].max, UrdfOptions::default().continuous_range_rad, "continuous joint range");
        assert_eq!(chain.limits()[0].max_acc, UrdfOptions::default().default_max_acc);
        for _ in 0..50 {
            let q = random_q(&chain, &mut rng);
            let names = chain.joint_names().iter().map(|s| s.to_string()).collect::<Vec<_>>();
            let q_of = |n: &str| q[names.iter().position(|m| m == n).expect("joint")];
            let (dp, dr) = pose_error(&direct_fk(&robot, "root", "tcp", &q_of), &chain.fk(&q));
            assert!(dp < 1e-12 && dr < 1e-12, "case {case}: {dp:e} m, {dr:e} rad");
        }
    }
}

#[track_caller]
fn check_error(urdf_body: &str, base: &str, tip: &str, expect: impl Fn(&UrdfError) -> bool) {
    let urdf = format!(
        "<robot name=\"r\">\n  <link name=\"a\"/>\n  <link name=\"b\"/>\n  <link name=\"c\"/>\n{urdf_body}</robot>"
    );
    match chain_from_urdf(&urdf, base, tip, &UrdfOptions::default()) {
        Err(e) => assert!(expect(&e), "unexpected error: {e}"),
        Ok(_) => panic!("accepted:\n{urdf}"),
    }
}

#[test]
fn bad_urdfs_give_clear_errors() {
    let rev = |name: &str, p: &str, c: &str, extra: &str| {
        format!(
            r#"<joint name="{name}" type="revolute"><parent link="{p}"/><child link="{c}"/><axis xyz="0 0 1"/>
               <limit lower="-1" upper="1" effort="1" velocity="1"/>{extra}</joint>
"#
        )
    };
    check_error("<joint", "a", "b", |e| matches!(e, UrdfError::Parse { .. }));
    check_error(
        &rev("j", "a", "b", ""),
        "a",
        "nope",
        |e| matches!(e, UrdfError::UnknownLink { link } if link == "nope"),
    );
    check_error(&rev("j", "a", "b", ""), "b", "a", |e| matches!(e, UrdfError::NotConnected { .. }));
    check_error(&rev("j", "a", "b", ""), "a", "c", |e| matches!(e, UrdfError::NotConnected { .. }));
    check_error(
        r#"<joint name="slide" type="prismatic"><parent link="a"/><child link="b"/><axis xyz="1 0 0"/>
           <limit lower="0" upper="1" effort="1" velocity="1"/></joint>"#,
        "a",
        "b",
        |e| matches!(e, UrdfError::UnsupportedJoint { kind, .. } if kind == "prismatic"),
    );
    check_error(
        r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/>
           <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#,
        "a",
        "b",
        |e| matches!(e, UrdfError::BadAxis { .. }),
    );
    check_error(
        &(rev("j1", "a", "b", "") + &rev("j2", "b", "c", r#"<mimic joint="j1"/>"#)),
        "a",
        "c",
        |e| matches!(e, UrdfError::Mimic { joint } if joint == "j2"),
    );
    check_error(
        r#"<joint name="j" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint>"#,
        "a",
        "b",
        |e| matches!(e, UrdfError::NoVelocityLimit { .. }),
    );
    check_error(
        &rev("j", "a", "b", r#"<safety_controller soft_lower_limit="0.5" soft_upper_limit="0.2" k_velocity="1"/>"#),
        "a",
        "b",
        |e| matches!(e, UrdfError::EmptyRange { .. }),
    );
    check_error("", "a", "a", |e| matches!(e, UrdfError::Chain(_)));
    check_error(
        r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
           <limit lower="1" upper="-1" effort="1" velocity="1"/></joint>"#,
        "a",
        "b",
        |e| matches!(e, UrdfError::Chain(_)),
    );
}

#[test]
fn soft_limits_and_defaults_apply() {
    let urdf = r#"<robot name="r"><link name="a"/><link name="b"/>
        <joint name="j" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint></robot>"#;
    let opts = UrdfOptions { default_max_vel: Some(1.5), ..UrdfOptions::default() };
    let chain = chain_from_urdf(urdf, "a", "b", &opts).expect("with a default velocity");
    assert_eq!(chain.limits()[0].max_vel, 1.5);
    let urdf = r#"<robot name="r" version="1.2"><link name="a"/><link name="b"/>
        <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="2" acceleration="4" deceleration="3" jerk="50"/>
        <safety_controller soft_lower_limit="-0.9" soft_upper_limit="1.5" k_velocity="1"/></joint></robot>"#;
    let l = chain_from_urdf(urdf, "a", "b", &UrdfOptions::default()).expect("chain").limits()[0];
    assert_eq!((l.min, l.max, l.max_vel, l.max_acc, l.max_jerk), (-0.9, 1.0, 2.0, 3.0, 50.0));
}

/// IK on chains loaded from URDF: the presets written as URDF from their tables are solved by the IK module as the
/// presets are (analytic for the S-R-S iiwa and paper arms, numeric for the Panda), and every solution's forward
/// kinematics reaches its target to 1e-9 m and 1e-9 rad, from a cold start and from a nearby seed.
#[test]
fn ik_solves_chains_loaded_from_urdf() {
    use teleglove_core::ik::{IkStatus, Seed, Solver};

    for (name, text) in PRESETS {
        let chain = chain_from_urdf(&urdf_from_robot_file(text), "world", "tool", &UrdfOptions::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let mut solver = Solver::new(&chain);
        let analytic = name != "panda";
        assert_eq!((chain.is_srs(), solver.is_analytic()), (analytic, analytic), "{name}");
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let (mut worst, mut n_analytic) = ((0.0f64, 0.0f64), 0);
        let cases = if analytic { 60 } else { 20 };
        for case in 0..cases {
            let q = random_q(&chain, &mut rng);
            let target = chain.fk(&q);
            let near: Vec<f64> = q.iter().map(|v| v + rng.random_range(-0.05..0.05)).collect();
            for seed in [Seed::Mid, Seed::Joints(&near)] {
                let sol = solver.solve(&target, seed);
                assert_eq!(sol.status, IkStatus::Converged, "{name} case {case}: {sol:?}");
                assert!(chain.within_limits(&sol.q, 0.0), "{name} case {case}: {:?} outside the limits", sol.q);
                let (dp, dr) = pose_error(&chain.fk(&sol.q), &target);
                worst = (worst.0.max(dp), worst.1.max(dr));
                n_analytic += usize::from(sol.branch.is_some());
            }
        }
        assert!(
            worst.0 <= 1e-9 && worst.1 <= 1e-9,
            "{name}: FK of the IK misses by {:.3e} m / {:.3e} rad",
            worst.0,
            worst.1
        );
        // The analytic path answered (it reports a branch), not only the numeric fallback.
        if analytic {
            assert!(n_analytic * 10 >= cases * 2 * 9, "{name}: only {n_analytic} of {} answers analytic", cases * 2);
        } else {
            assert_eq!(n_analytic, 0, "{name}");
        }
    }
}
