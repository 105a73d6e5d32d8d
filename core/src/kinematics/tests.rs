//! Tests of the chains against independent references: hand-computed poses and DH matrices written out.

use nalgebra::{Matrix3, Matrix4, Vector3};

use super::{
    paper::{self, PaperArm},
    *,
};
use crate::robot::Robot;

/// A deterministic stream of numbers in [0, 1) (SplitMix64), so that the tests are seeded.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn in_limits(&mut self, chain: &Chain) -> Vec<f64> {
        chain.joints().iter().map(|j| j.limits.min + self.next() * (j.limits.max - j.limits.min)).collect()
    }
}

fn matrix(pose: &Pose) -> Matrix4<f64> {
    pose.to_homogeneous()
}

#[track_caller]
fn assert_close(a: &Matrix4<f64>, b: &Matrix4<f64>, tol: f64) {
    let err = (a - b).abs().max();
    assert!(err <= tol, "matrices differ by {err:e}:\n{a}\n{b}");
}

/// Standard DH row as printed in textbooks.
fn sdh(theta: f64, d: f64, a: f64, alpha: f64) -> Matrix4<f64> {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    Matrix4::new(ct, -st * ca, st * sa, a * ct, st, ct * ca, -ct * sa, a * st, 0.0, sa, ca, d, 0.0, 0.0, 0.0, 1.0)
}

/// Modified (Craig) DH row as printed in Craig's book, eq. 3.6.
fn mdh(alpha_prev: f64, a_prev: f64, theta: f64, d: f64) -> Matrix4<f64> {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha_prev.sin_cos();
    Matrix4::new(ct, -st, 0.0, a_prev, st * ca, ct * ca, -sa, -sa * d, st * sa, ct * sa, ca, ca * d, 0.0, 0.0, 0.0, 1.0)
}

const IIWA_D: [f64; 7] = [0.36, 0.0, 0.42, 0.0, 0.4, 0.0, 0.126];
const H: f64 = std::f64::consts::FRAC_PI_2;
const IIWA_ALPHA: [f64; 7] = [-H, H, H, -H, -H, H, 0.0];
const PANDA_A: [f64; 7] = [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088];
const PANDA_D: [f64; 7] = [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0];
const PANDA_ALPHA: [f64; 7] = [0.0, -H, H, H, -H, H, H];

#[test]
fn iiwa_zero_pose_is_straight_up() {
    let arm = Robot::preset("iiwa14").unwrap().arm;
    let t = arm.fk(&[0.0; 7]);
    // 0.360 + 0.420 + 0.400 + 0.126 m straight up, flange aligned with the base.
    let mut expect = Matrix4::identity();
    expect[(2, 3)] = 1.306;
    assert_close(&matrix(&t), &expect, 1e-12);
}

#[test]
fn panda_zero_pose_matches_the_known_flange_pose() {
    let arm = Robot::preset("panda").unwrap().arm;
    let t = arm.fk(&[0.0; 7]);
    // Flange at x = a7 = 0.088, z = 0.333 + 0.316 + 0.384 − 0.107, pointing down (Franka's documented zero pose).
    let expect = Matrix4::new(1.0, 0.0, 0.0, 0.088, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.926, 0.0, 0.0, 0.0, 1.0);
    assert_close(&matrix(&t), &expect, 1e-12);
}

#[test]
fn iiwa_matches_the_textbook_standard_dh_product() {
    let arm = Robot::preset("iiwa14").unwrap().arm;
    let mut rng = Rng(1);
    for _ in 0..200 {
        let q = rng.in_limits(&arm);
        let mut m = Matrix4::identity();
        for i in 0..7 {
            m *= sdh(q[i], IIWA_D[i], 0.0, IIWA_ALPHA[i]);
        }
        assert_close(&matrix(&arm.fk(&q)), &m, 1e-12);
    }
}

#[test]
fn panda_matches_the_textbook_modified_dh_product() {
    let arm = Robot::preset("panda").unwrap().arm;
    let mut rng = Rng(2);
    for _ in 0..200 {
        let q = rng.in_limits(&arm);
        let mut m = Matrix4::identity();
        for i in 0..7 {
            m *= mdh(PANDA_ALPHA[i], PANDA_A[i], q[i], PANDA_D[i]);
        }
        m *= mdh(0.0, 0.0, 0.0, 0.107);
        assert_close(&matrix(&arm.fk(&q)), &m, 1e-12);
    }
}

#[test]
fn offsets_base_and_tool_compose() {
    let names: Vec<String> = (1..=2).map(|i| format!("j{i}")).collect();
    let lim = JointLimits { min: -3.0, max: 3.0, max_vel: 1.0, max_acc: 1.0, max_jerk: 1.0 };
    let rows =
        [DhRow { a: 0.5, alpha: 0.3, d: 0.1, offset: 0.2 }, DhRow { a: 0.25, alpha: -0.7, d: 0.05, offset: -0.4 }];
    let base = spec::PoseSpec { xyz: [1.0, 2.0, 3.0], rpy: [0.1, 0.2, 0.3] }.to_pose();
    let tool = spec::PoseSpec { xyz: [0.0, 0.0, 0.2], rpy: [0.0, 0.5, 0.0] }.to_pose();
    let chain = Chain::from_dh(DhConvention::Standard, &rows, None, &names, &[lim, lim], base, tool).unwrap();
    let q = [0.7, -1.1];
    let expect = base.to_homogeneous()
        * sdh(q[0] + 0.2, 0.1, 0.5, 0.3)
        * sdh(q[1] - 0.4, 0.05, 0.25, -0.7)
        * tool.to_homogeneous();
    assert_close(&matrix(&chain.fk(&q)), &expect, 1e-12);
    let chain = Chain::from_dh(DhConvention::Modified, &rows, None, &names, &[lim, lim], base, tool).unwrap();
    let expect = base.to_homogeneous()
        * mdh(0.3, 0.5, q[0] + 0.2, 0.1)
        * mdh(-0.7, 0.25, q[1] - 0.4, 0.05)
        * tool.to_homogeneous();
    assert_close(&matrix(&chain.fk(&q)), &expect, 1e-12);
}

#[test]
fn frames_end_at_the_tool_and_jacobian_matches_finite_differences() {
    for name in ["paper", "iiwa14", "panda"] {
        let arm = Robot::preset(name).unwrap().arm;
        let mut rng = Rng(3);
        for _ in 0..20 {
            let q = rng.in_limits(&arm);
            let frames = arm.frames(&q);
            assert_eq!(frames.len(), arm.dof() + 3);
            assert_close(&matrix(frames.last().unwrap()), &matrix(&arm.fk(&q)), 1e-12);
            let j = arm.jacobian(&q);
            let t0 = arm.fk(&q);
            let h = 1e-6;
            for c in 0..arm.dof() {
                let mut qp = q.clone();
                qp[c] += h;
                let t1 = arm.fk(&qp);
                let v = (t1.translation.vector - t0.translation.vector) / h;
                let w = (t1.rotation * t0.rotation.inverse()).scaled_axis() / h;
                for r in 0..3 {
                    assert!((j[(r, c)] - v[r]).abs() < 1e-5, "{name}: J[{r},{c}] {} vs {}", j[(r, c)], v[r]);
                    assert!((j[(r + 3, c)] - w[r]).abs() < 1e-5, "{name}: J[{},{c}]", r + 3);
                }
            }
        }
    }
}

#[test]
fn srs_detection() {
    assert!(Robot::preset("iiwa14").unwrap().arm.is_srs());
    assert!(Robot::preset("paper").unwrap().arm.is_srs());
    // The Panda's a4, a5 and a7 offsets keep its shoulder and wrist axes apart.
    assert!(!Robot::preset("panda").unwrap().arm.is_srs());
}

#[test]
fn printed_formula_6_is_not_a_rotation() {
    let mut rng = Rng(4);
    let mut worst_det: f64 = 0.0;
    for _ in 0..100 {
        let (a, b, g) = (rng.next() * 6.0 - 3.0, rng.next() * 6.0 - 3.0, rng.next() * 6.0 - 3.0);
        let m = paper::formula6_printed(a, b, g).fixed_view::<3, 3>(0, 0).into_owned();
        worst_det = worst_det.max((m.determinant() - 1.0).abs());
        // It differs from Rx·Ry·Rz in exactly three places, by sign: the two sin α·sin β terms of row 2 and the
        // (3,3) entry.
        let r = rot_x(a) * rot_y(b) * rot_z(g);
        let (sab, cg, sg) = (a.sin() * b.sin(), g.cos(), g.sin());
        let mut fixed = m;
        fixed[(1, 0)] += 2.0 * sab * cg;
        fixed[(1, 1)] -= 2.0 * sab * sg;
        fixed[(2, 2)] = -fixed[(2, 2)];
        assert!((fixed - r).abs().max() < 1e-12);
    }
    assert!(worst_det > 0.5, "the printed matrix was orthonormal for every sample ({worst_det})");
    // One sample in detail: M·Mᵀ is far from the identity.
    let m = paper::formula6_printed(0.7, 0.4, -0.3).fixed_view::<3, 3>(0, 0).into_owned();
    assert!((m * m.transpose() - Matrix3::identity()).abs().max() > 0.1);
}

#[test]
fn corrected_formulas_are_rotations_and_the_chain_is_their_product() {
    let robot = Robot::preset("paper").unwrap();
    let arm = PaperArm { upper_arm_m: 0.28, forearm_m: 0.25, hand_m: 0.08 };
    let mut rng = Rng(5);
    for _ in 0..200 {
        let q = rng.in_limits(&robot.arm);
        let q7: [f64; 7] = q.clone().try_into().unwrap();
        for m in [
            paper::formula4(q[0], q[1], q[2]),
            paper::formula5(q[3], 0.28),
            paper::formula6_corrected(q[4], q[5], q[6], 0.25),
        ] {
            let r = m.fixed_view::<3, 3>(0, 0).into_owned();
            assert!((r * r.transpose() - Matrix3::identity()).abs().max() < 1e-12);
            assert!((r.determinant() - 1.0).abs() < 1e-12);
        }
        assert_close(&matrix(&robot.arm.fk(&q)), &arm.hand_matrix(&q7), 1e-12);
        // Independently: the elementary rotations and translations written out.
        let tx = |l: f64| Matrix4::new_translation(&Vector3::new(l, 0.0, 0.0));
        let r4 = |r: Matrix3<f64>| r.to_homogeneous();
        let expect = r4(rot_z(q[0]) * rot_x(q[1]) * rot_z(q[2]))
            * tx(0.28)
            * r4(rot_z(q[3]))
            * tx(0.25)
            * r4(rot_x(q[4]) * rot_y(q[5]) * rot_z(q[6]))
            * tx(0.08);
        assert_close(&matrix(&robot.arm.fk(&q)), &expect, 1e-12);
    }
    // The forearm is there: with every angle 0 the hand point lies at the sum of the three lengths.
    assert!((robot.arm.fk(&[0.0; 7]).translation.vector - Vector3::new(0.61, 0.0, 0.0)).norm() < 1e-12);
}

#[test]
fn presets_have_names_and_valid_limits() {
    for (name, first) in [("paper", "alpha_a"), ("iiwa14", "a1"), ("panda", "panda_joint1")] {
        let robot = Robot::preset(name).unwrap();
        assert_eq!(robot.name, name);
        assert_eq!(robot.arm.dof(), 7);
        assert_eq!(robot.arm.joint_names()[0], first);
        for j in robot.arm.joints() {
            j.limits.validate().unwrap();
        }
    }
    assert!(matches!(Robot::preset("ur5"), Err(crate::robot::RobotError::UnknownPreset(_))));
}

#[test]
fn bad_robot_files_give_typed_errors() {
    use crate::robot::RobotError;
    let good = crate::robot::PRESETS[1].1;
    assert!(matches!(Robot::from_toml_str("name = 1"), Err(RobotError::Parse(_))));
    let bad = good.replacen("min = -2.9670597283903604", "min = 3.5", 1);
    assert!(matches!(Robot::from_toml_str(&bad), Err(RobotError::Arm(ChainError::Limits { .. }))));
    let bad = good.replacen("name = \"a2\"", "name = \"a1\"", 1);
    assert!(matches!(Robot::from_toml_str(&bad), Err(RobotError::Arm(ChainError::DuplicateName(_)))));
    let bad = good.replacen("model = \"robot_default\"", "model = \"octopus\"", 1);
    assert!(matches!(Robot::from_toml_str(&bad), Err(RobotError::UnknownHand(_))));
    let bad = good.replacen("\nd = 0.36\n", "\nd = nan\n", 1);
    assert!(matches!(Robot::from_toml_str(&bad), Err(RobotError::Arm(ChainError::NotFinite { .. }))));
}

#[test]
fn spherical_normal_form_decomposes() {
    // Rz(a)·Rx(π/2)·Rz(b) is recovered from its matrix.
    let r = rot_z(0.3) * rot_x(H) * rot_z(-1.2);
    let back = rot_z(r[(0, 2)].atan2(-r[(1, 2)])) * rot_x(H) * rot_z(r[(2, 0)].atan2(r[(2, 1)]));
    assert!((r - back).abs().max() < 1e-12);
}

/// The manipulability is the product of the singular values of the Jacobian with its linear rows divided by the
/// length (an independent computation: nalgebra's SVD of `Chain::jacobian`), on random configurations of every
/// preset; it is 0 (to rounding) with the iiwa's and the paper arm's elbow stretched (q4 = 0), not with it bent.
#[test]
fn manipulability_is_the_product_of_singular_values() {
    let mut rng = Rng(0x6d61_6e69);
    for preset in ["iiwa14", "panda", "paper"] {
        let chain = Robot::preset(preset).unwrap().arm;
        let limits = chain.limits().to_vec();
        for _ in 0..50 {
            let q: Vec<f64> = limits.iter().map(|l| l.min + rng.next() * (l.max - l.min)).collect();
            let length = 0.5 + rng.next();
            let mut j = chain.jacobian(&q);
            for mut c in j.column_iter_mut() {
                for r in 0..3 {
                    c[r] /= length;
                }
            }
            let product: f64 = j.clone().svd(false, false).singular_values.iter().product();
            let m = chain.manipulability(&q, length);
            assert!((m - product).abs() <= 1e-9 * product.max(1e-3), "{preset} {q:?}: {m} against {product}");
        }
        if preset != "panda" {
            let mut q: Vec<f64> = limits.iter().map(|l| l.clamp(0.3)).collect();
            q[3] = 0.0;
            let m = chain.manipulability(&q, 1.0);
            assert!(m < 1e-9, "{preset}: the stretched elbow gives {m}");
            q[3] = 0.3;
            assert!(chain.manipulability(&q, 1.0) > 1e-4, "{preset}: the bent elbow");
        }
    }
}
