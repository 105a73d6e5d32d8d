//! Detection of S-R-S (spherical shoulder, revolute elbow, spherical wrist) chains, and the fixed geometry the
//! analytic arm-angle solver needs.
//!
//! A 7-joint chain is S-R-S here when the axes of joints 1-3 meet in one point (the shoulder S, on axis 1),
//! the axes of joints 5-7 meet in one point (the wrist W, on axis 7), consecutive axes of the shoulder and of
//! the wrist are perpendicular, and the elbow (joint 4) changes the distance |SW|. The test is made on the
//! canonical form of the chain, so it holds for every DH convention and for the paper's arm.
//!
//! With every fixed rotation between perpendicular axes written as `Rz(a)·Rx(π/2)·Rz(b)` (ZXZ Euler angles),
//! the shoulder rotation becomes `Rz(θ₁)·X·Rz(θ₂)·X·Rz(θ₃)` with `X = Rx(π/2)` and `θᵢ = qᵢ + shiftᵢ`, and the
//! wrist `C₅·Rz(θ₅)·X·Rz(θ₆)·X·Rz(θ₇)`: one closed form serves every such arm.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::{Chain, Tf};

/// Relative tolerance of the intersection and perpendicularity tests.
const TOL: f64 = 1e-9;

/// The fixed geometry of an S-R-S chain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct SrsGeometry {
    /// World frame to frame "1−" (the base times joint 1's placement), inverted.
    pub pre_inv: TfSer,
    /// (flange · tool)⁻¹.
    pub post_inv: TfSer,
    /// `θᵢ = qᵢ + shift[i]` in the spherical normal form (index 3: the elbow's own offset).
    pub shift: [f64; 7],
    /// The shoulder point in frame 1− (on its z axis), m.
    pub s1: [f64; 3],
    /// The shoulder point in frame 3 (after joint 3), m.
    pub s3: [f64; 3],
    /// Joint 4's placement in frame 3.
    pub p4: TfSer,
    /// The shoulder point in frame 4− (after P4, before the elbow's rotation), m.
    pub a_elbow: [f64; 3],
    /// The wrist point in frame 4 (after the elbow's rotation), m.
    pub w4: [f64; 3],
    /// The wrist point in frame 7 (after joint 7), m.
    pub w7: [f64; 3],
    /// The constant rotation in front of the wrist's normal form.
    pub c5: [[f64; 3]; 3],
}

/// A transform stored as plain arrays (rotation rows, translation) so that it serialises simply.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(crate) struct TfSer {
    pub r: [[f64; 3]; 3],
    pub p: [f64; 3],
}

impl From<Tf> for TfSer {
    fn from(t: Tf) -> Self {
        TfSer { r: mat_to_rows(&t.r), p: t.p.into() }
    }
}

impl From<TfSer> for Tf {
    fn from(t: TfSer) -> Self {
        Tf { r: rows_to_mat(&t.r), p: t.p.into() }
    }
}

pub(crate) fn mat_to_rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [[m[(0, 0)], m[(0, 1)], m[(0, 2)]], [m[(1, 0)], m[(1, 1)], m[(1, 2)]], [m[(2, 0)], m[(2, 1)], m[(2, 2)]]]
}

pub(crate) fn rows_to_mat(r: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::new(r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2])
}

/// The closest points of two lines `p1 + t·d1` and `p2 + s·d2`; `None` when they are parallel.
fn closest_points(
    p1: &Vector3<f64>,
    d1: &Vector3<f64>,
    p2: &Vector3<f64>,
    d2: &Vector3<f64>,
) -> Option<(Vector3<f64>, Vector3<f64>)> {
    let w0 = p1 - p2;
    let (a, b, c) = (d1.dot(d1), d1.dot(d2), d2.dot(d2));
    let (d, e) = (d1.dot(&w0), d2.dot(&w0));
    let den = a * c - b * b;
    if den.abs() < 1e-12 * a * c {
        return None;
    }
    let t = (b * e - c * d) / den;
    let s = (a * e - b * d) / den;
    Some((p1 + d1 * t, p2 + d2 * s))
}

/// `(a, b)` with `r = Rz(a)·Rx(π/2)·Rz(b)`, when r's (3,3) entry is 0 (its z axis is perpendicular to the
/// previous z axis).
fn zxz_perpendicular(r: &Matrix3<f64>) -> Option<(f64, f64)> {
    if r[(2, 2)].abs() > TOL {
        return None;
    }
    Some((r[(0, 2)].atan2(-r[(1, 2)]), r[(2, 0)].atan2(r[(2, 1)])))
}

impl SrsGeometry {
    /// The S-R-S geometry of a chain, or `None` when the chain is not S-R-S.
    pub fn detect(chain: &Chain) -> Option<SrsGeometry> {
        if chain.dof() != 7 {
            return None;
        }
        let p: Vec<Tf> = (0..7).map(|i| chain.tf_joint(i)).collect();
        let scale = 1.0 + p.iter().map(|t| t.p.norm()).sum::<f64>();
        let tol = TOL * scale;
        let ez = Vector3::z();
        // Shoulder: axis 1 is frame 1's z axis, axis 2 is P2's z axis in frame 1.
        let (s1, on2) = closest_points(&Vector3::zeros(), &ez, &p[1].p, &p[1].r.column(2).into_owned())?;
        if (s1 - on2).norm() > tol {
            return None;
        }
        let s2 = p[1].inverse().transform_point(&s1);
        let s3 = p[2].inverse().transform_point(&s2);
        if s3.xy().norm() > tol {
            return None;
        }
        // Wrist: axis 6 is frame 6's z axis, axis 7 is P7's z axis in frame 6.
        let (w6, on7) = closest_points(&Vector3::zeros(), &ez, &p[6].p, &p[6].r.column(2).into_owned())?;
        if (w6 - on7).norm() > tol {
            return None;
        }
        let w7 = p[6].inverse().transform_point(&w6);
        let w5 = p[5].transform_point(&w6);
        if w5.xy().norm() > tol {
            return None;
        }
        let w4 = p[4].transform_point(&w5);
        let (a2, b2) = zxz_perpendicular(&p[1].r)?;
        let (a3, b3) = zxz_perpendicular(&p[2].r)?;
        let (a6, b6) = zxz_perpendicular(&p[5].r)?;
        let (a7, b7) = zxz_perpendicular(&p[6].r)?;
        let a_elbow = p[3].inverse().transform_point(&s3);
        // The elbow must change |SW|: |a − Rz(θ)·b| depends on θ unless a or b lies on the elbow axis.
        if a_elbow.xy().norm() < tol || w4.xy().norm() < tol {
            return None;
        }
        let o: Vec<f64> = chain.joints().iter().map(|j| j.offset).collect();
        let shift = [o[0] + a2, o[1] + b2 + a3, o[2] + b3, o[3], o[4] + a6, o[5] + b6 + a7, o[6] + b7];
        let pre = Tf::from_pose(chain.base()).mul(&p[0]);
        let post = Tf::from_pose(chain.flange()).mul(&Tf::from_pose(chain.tool()));
        Some(SrsGeometry {
            pre_inv: pre.inverse().into(),
            post_inv: post.inverse().into(),
            shift,
            s1: s1.into(),
            s3: s3.into(),
            p4: p[3].into(),
            a_elbow: a_elbow.into(),
            w4: w4.into(),
            w7: w7.into(),
            c5: mat_to_rows(&p[4].r),
        })
    }
}
