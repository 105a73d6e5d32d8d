//! The paper's arm (Petrenko et al., section IV, formulas 4-6), with its two flaws corrected.
//!
//! The paper writes the hand point as `AD = A_A^0 · A_B^A · A_C^B · CD`:
//! - formula 4, `A_A^0`: the shoulder as ZXZ Euler angles, `Rz(α_A)·Rx(β_A)·Rz(γ_A)`, no translation;
//! - formula 5, `A_B^A`: the upper arm `l_AB` along x, then the elbow `Rz(γ_B)`: `Tx(l_AB)·Rz(γ_B)`;
//! - formula 6, `A_C^B`: the wrist angles `(α_C, β_C, γ_C)`, no translation;
//! - `CD`: the hand vector from the wrist to the hand point, here `l_CD` along the wrist frame's x.
//!
//! **Flaw 1: formula 6 as printed is not a rotation matrix.** Its determinant is not 1 and `M·Mᵀ ≠ I`
//! ([`formula6_printed`]). It equals `Rx(α_C)·Ry(β_C)·Rz(γ_C)` except for three signs: the two `sin α_C·sin β_C`
//! terms of row 2 and the (3,3) entry. We use `Rx(α_C)·Ry(β_C)·Rz(γ_C)` ([`formula6_corrected`]).
//!
//! **Flaw 2: the forearm is missing.** `A_C^B` carries no translation, yet the arm has three link lengths
//! (`l_B1-B2`, `l_B2-B3`, `l_B3-B4`). The corrected `A_C^B` puts the wrist `l_B2-B3` along the forearm (x):
//! `A_C^B = Tx(l_BC)·Rx(α_C)·Ry(β_C)·Rz(γ_C)`; the hand vector carries `l_B3-B4`.
//!
//! The seven joints are `(α_A, β_A, γ_A, γ_B, α_C, β_C, γ_C)` in that order. With the shoulder's three axes
//! meeting at the shoulder, the elbow about z and the wrist's three axes meeting at the wrist, the arm is
//! S-R-S and the analytic solver applies.

use nalgebra::{Matrix3, Matrix4, Vector3};
use serde::{Deserialize, Serialize};

use super::{Chain, ChainError, Joint, Tf, rot_x, rot_y};
use crate::{geometry::Pose, limits::JointLimits};

/// The paper's three link lengths, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PaperArm {
    /// Shoulder to elbow, `l_B1-B2` (`l_AB` in formula 5), m.
    pub upper_arm_m: f64,
    /// Elbow to wrist, `l_B2-B3` (missing from formula 6), m.
    pub forearm_m: f64,
    /// Wrist to the hand point, `l_B3-B4` (the vector CD), m.
    pub hand_m: f64,
}

/// Formula 4 as printed: the shoulder's ZXZ Euler angles (rad) as a homogeneous matrix.
pub fn formula4(alpha_a: f64, beta_a: f64, gamma_a: f64) -> Matrix4<f64> {
    let (sa, ca) = alpha_a.sin_cos();
    let (sb, cb) = beta_a.sin_cos();
    let (sg, cg) = gamma_a.sin_cos();
    Matrix4::new(
        ca * cg - sa * cb * sg,
        -ca * sg - sa * cb * cg,
        sa * sb,
        0.0,
        sa * cg + ca * cb * sg,
        -sa * sg + ca * cb * cg,
        -ca * sb,
        0.0,
        sb * sg,
        sb * cg,
        cb,
        0.0,
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// Formula 5 as printed: the elbow angle γ_B (rad) after the upper arm `l_ab` (m) along x.
pub fn formula5(gamma_b: f64, l_ab: f64) -> Matrix4<f64> {
    let (s, c) = gamma_b.sin_cos();
    Matrix4::new(c, -s, 0.0, l_ab, s, c, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0)
}

/// Formula 6 exactly as printed (rad). **Not a rotation matrix**: see the module docs.
pub fn formula6_printed(alpha_c: f64, beta_c: f64, gamma_c: f64) -> Matrix4<f64> {
    let (sa, ca) = alpha_c.sin_cos();
    let (sb, cb) = beta_c.sin_cos();
    let (sg, cg) = gamma_c.sin_cos();
    Matrix4::new(
        cb * cg,
        -cb * sg,
        sb,
        0.0,
        -sa * sb * cg + ca * sg,
        sa * sb * sg + ca * cg,
        -sa * cb,
        0.0,
        -ca * sb * cg + sa * sg,
        ca * sb * sg + sa * cg,
        -ca * cb,
        0.0,
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// Formula 6 corrected: `Tx(l_bc)·Rx(α_C)·Ry(β_C)·Rz(γ_C)` (rad, m), i.e. the printed matrix with the three
/// signs fixed and the forearm `l_bc` added.
pub fn formula6_corrected(alpha_c: f64, beta_c: f64, gamma_c: f64, l_bc: f64) -> Matrix4<f64> {
    let (sa, ca) = alpha_c.sin_cos();
    let (sb, cb) = beta_c.sin_cos();
    let (sg, cg) = gamma_c.sin_cos();
    Matrix4::new(
        cb * cg,
        -cb * sg,
        sb,
        l_bc,
        sa * sb * cg + ca * sg,
        -sa * sb * sg + ca * cg,
        -sa * cb,
        0.0,
        -ca * sb * cg + sa * sg,
        ca * sb * sg + sa * cg,
        ca * cb,
        0.0,
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// The names of the paper's seven joints.
pub const JOINT_NAMES: [&str; 7] = ["alpha_a", "beta_a", "gamma_a", "gamma_b", "alpha_c", "beta_c", "gamma_c"];

impl PaperArm {
    /// The hand pose `A_A^0·A_B^A·A_C^B·Tx(l_CD)` from the corrected formulas for joints `q` (rad), as a matrix.
    pub fn hand_matrix(&self, q: &[f64; 7]) -> Matrix4<f64> {
        let mut cd = Matrix4::identity();
        cd[(0, 3)] = self.hand_m;
        formula4(q[0], q[1], q[2])
            * formula5(q[3], self.upper_arm_m)
            * formula6_corrected(q[4], q[5], q[6], self.forearm_m)
            * cd
    }

    /// The arm as a [`Chain`] in canonical form, with the given joint names and limits, base and tool.
    ///
    /// `Rx(q) = Ry(π/2)·Rz(q)·Ry(−π/2)` and `Ry(q) = Rx(−π/2)·Rz(q)·Rx(π/2)` turn every joint into a rotation
    /// about a local z axis.
    pub fn chain(&self, names: &[String], limits: &[JointLimits], base: Pose, tool: Pose) -> Result<Chain, ChainError> {
        for (field, value) in
            [("upper_arm_m", self.upper_arm_m), ("forearm_m", self.forearm_m), ("hand_m", self.hand_m)]
        {
            if !value.is_finite() || value <= 0.0 {
                return Err(ChainError::NotFinite { joint: "paper arm".into(), field, value });
            }
        }
        if names.len() != 7 {
            return Err(ChainError::Count { what: "joint names", expected: 7, got: names.len() });
        }
        if limits.len() != 7 {
            return Err(ChainError::Count { what: "joint limits", expected: 7, got: limits.len() });
        }
        let h = std::f64::consts::FRAC_PI_2;
        let rot = |r: Matrix3<f64>| Tf { r, p: Vector3::zeros() };
        let tx = |l: f64| Tf { r: Matrix3::identity(), p: Vector3::new(l, 0.0, 0.0) };
        let placements = [
            Tf::IDENTITY,
            rot(rot_y(h)),
            rot(rot_y(-h)),
            tx(self.upper_arm_m),
            tx(self.forearm_m).mul(&rot(rot_y(h))),
            rot(rot_y(-h) * rot_x(-h)),
            rot(rot_x(h)),
        ];
        let joints = placements
            .iter()
            .zip(names.iter().zip(limits))
            .map(|(p, (name, lim))| Joint { name: name.clone(), placement: p.to_pose(), offset: 0.0, limits: *lim })
            .collect();
        Chain::new(joints, tx(self.hand_m).to_pose(), base, tool)
    }
}
