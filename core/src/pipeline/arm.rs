//! The pipeline's arm solver: inverse kinematics seeded with the previous solution.
//!
//! A damped-least-squares (Levenberg-Marquardt style) iteration on the chain's geometric Jacobian, started from
//! the previous solution so that consecutive solutions stay on the same branch (continuity), with every iterate
//! clamped into the joint limits. It returns the closest reachable configuration, flagged, when the target cannot
//! be reached within tolerance. This is the pipeline's own tracking solver, kept small because it only ever starts
//! next to the answer; the IK module's solvers are the reference for cold solves.

use nalgebra::{Matrix6, Vector6};

use crate::geometry::Pose;
use crate::kinematics::Chain;
use crate::limits::JointLimits;

/// Position tolerance of a converged solution, m.
pub const POS_TOL_M: f64 = 1e-5;
/// Orientation tolerance of a converged solution, rad.
pub const ROT_TOL_RAD: f64 = 1e-4;
/// The length that weighs rotation errors against position errors, m per rad.
const ROT_WEIGHT_M: f64 = 0.2;
/// Iterations per solve.
const MAX_ITERS: usize = 30;

/// Whether the arm reached its target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmStatus {
    /// Within [`POS_TOL_M`] and [`ROT_TOL_RAD`].
    Converged,
    /// Not reachable within tolerance (out of reach, or blocked by joint limits): the closest configuration found.
    ClosestReachable,
}

/// One solution.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmSolution {
    /// Status of the solve.
    pub status: ArmStatus,
    /// Position error left, m.
    pub pos_residual_m: f64,
    /// Orientation error left, rad.
    pub rot_residual_rad: f64,
}

/// A tracking IK solver for one chain.
#[derive(Debug, Clone)]
pub struct ArmSolver {
    chain: Chain,
    limits: Vec<JointLimits>,
}

impl ArmSolver {
    /// A solver for `chain`.
    pub fn new(chain: &Chain) -> ArmSolver {
        ArmSolver { chain: chain.clone(), limits: chain.limits() }
    }

    /// Solves for `target` starting from `q` (rad), which holds the solution on return (always finite and inside
    /// the joint limits).
    pub fn solve(&self, target: &Pose, q: &mut [f64]) -> ArmSolution {
        for (qi, l) in q.iter_mut().zip(&self.limits) {
            *qi = l.clamp(*qi);
        }
        let mut best = error(&self.chain.fk(q), target);
        let mut best_q = q.to_vec();
        let mut lambda = 1e-3;
        for _ in 0..MAX_ITERS {
            let (ep, er) = (best.fixed_rows::<3>(0).norm(), best.fixed_rows::<3>(3).norm() / ROT_WEIGHT_M);
            if ep < POS_TOL_M && er < ROT_TOL_RAD {
                break;
            }
            let mut j = self.chain.jacobian(&best_q);
            for c in 0..j.ncols() {
                for r in 3..6 {
                    j[(r, c)] *= ROT_WEIGHT_M;
                }
            }
            let jjt: Matrix6<f64> = &j * j.transpose() + Matrix6::identity() * (lambda * lambda);
            let Some(y) = jjt.lu().solve(&best) else { break };
            let dq = j.transpose() * y;
            for (idx, qi) in q.iter_mut().enumerate() {
                *qi = self.limits[idx].clamp(best_q[idx] + dq[idx]);
            }
            let e = error(&self.chain.fk(q), target);
            if e.norm() < best.norm() && q.iter().all(|v| v.is_finite()) {
                best = e;
                best_q.copy_from_slice(q);
                lambda = (lambda * 0.5).max(1e-6);
            } else {
                lambda *= 10.0;
                if lambda > 10.0 {
                    break;
                }
            }
        }
        q.copy_from_slice(&best_q);
        let pos_residual_m = best.fixed_rows::<3>(0).norm();
        let rot_residual_rad = best.fixed_rows::<3>(3).norm() / ROT_WEIGHT_M;
        let status = if pos_residual_m < POS_TOL_M && rot_residual_rad < ROT_TOL_RAD {
            ArmStatus::Converged
        } else {
            ArmStatus::ClosestReachable
        };
        ArmSolution { status, pos_residual_m, rot_residual_rad }
    }
}

/// The weighted pose error from `current` to `target`: position (m) and rotation vector times the weight (m).
fn error(current: &Pose, target: &Pose) -> Vector6<f64> {
    let dp = target.translation.vector - current.translation.vector;
    let dr = (target.rotation * current.rotation.inverse()).scaled_axis() * ROT_WEIGHT_M;
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}
