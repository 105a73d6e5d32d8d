//! Inverse kinematics of an arm: the analytic arm-angle solution for S-R-S chains and a numeric solver for the rest.
//!
//! [`Solver::solve`] takes a target pose of the tool in the world frame and a [`Seed`], and returns an
//! [`IkSolution`]: joint values inside the limits, the position and orientation residuals measured by forward
//! kinematics, the branch and arm angle (S-R-S chains) and a status.
//!
//! - **S-R-S chains** (the paper's arm, the iiwa): Shimizu et al. 2008's arm-angle parametrisation with the
//!   feasible-arm-angle intervals of Faria et al. 2018, made exact: for each of the 8 branches (signs of the
//!   shoulder's middle joint, the elbow and the wrist's middle joint) every joint is a closed-form function of the
//!   arm angle ψ, its limit crossings are the roots of `a·sin ψ + b·cos ψ + c = 0`, and the feasible ψ set is the
//!   intersection of the joints' sets. A cold solve goes through the branches from the seed's outwards and stops
//!   at the first with a non-empty feasible set, at the ψ of its widest arc farthest from the limits (complete: if
//!   any in-limit solution exists, one is returned). See [`analytic`].
//! - **S-R-S but for the last joint's offset** (the Panda): exact semi-analytic, joint 7 swept over a grid and the
//!   rest in closed form (`analytic::OffsetWrist`).
//! - **Tracking** (any chain): damped least squares from the previous answer with a null-space push away from the
//!   limits, continuous by construction; the analytic solutions take over only when it fails.
//! - **Other chains** and **targets out of reach**: Levenberg-Marquardt (Chan's damping λ = k·E) with joint
//!   clamping and deterministic restarts, verified by forward kinematics; out of reach, the closest pose found is
//!   returned as [`IkStatus::ClosestReachable`]. See [`numeric`].
//!
//! No input makes it panic or return NaN: a non-finite target gives [`IkStatus::Failed`] and the seed.

pub mod analytic;
pub mod numeric;
#[cfg(test)]
mod tests;

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::{
    geometry::Pose,
    kinematics::{Chain, FastChain, MAX_DOF, Tf},
};

/// Iterations of the damped-least-squares tracking step before the analytic or restarted solve takes over.
const TRACK_ITERS: u32 = 30;

/// Steps of the semi-analytic solver's sweep of joint 7 over its range.
const OFFSET_WRIST_STEPS: usize = 64;

/// Where a solve starts from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Seed<'a> {
    /// The middle of every joint's limits (a cold solve).
    Mid,
    /// The previous solution of this solver (tracking); the middle of the limits when there is none.
    Previous,
    /// Given joint values, rad (one per joint; non-finite values are replaced by the middle of the limits).
    Joints(&'a [f64]),
}

/// How an answer relates to its target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum IkStatus {
    /// The pose is reached within the tolerances ([`SolverConfig::accept_pos_m`], [`SolverConfig::accept_rot_rad`]).
    Converged,
    /// The target cannot be reached inside the limits (or was not found); `q` is the closest pose found.
    ClosestReachable,
    /// The target is not usable (not finite); `q` is the seed.
    Failed,
}

impl IkStatus {
    /// A short lowercase name: `converged`, `closest_reachable`, `failed`.
    pub fn as_str(self) -> &'static str {
        match self {
            IkStatus::Converged => "converged",
            IkStatus::ClosestReachable => "closest_reachable",
            IkStatus::Failed => "failed",
        }
    }
}

/// One answer of the solver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IkSolution {
    /// Joint values, rad, always finite and inside the position limits.
    pub q: Vec<f64>,
    /// What the answer is.
    pub status: IkStatus,
    /// Distance between the reached and the target position, m (infinite for a non-finite target).
    pub pos_residual_m: f64,
    /// Angle between the reached and the target orientation, rad (infinite for a non-finite target).
    pub rot_residual_rad: f64,
    /// The S-R-S branch: bit 0 set when the shoulder's middle joint is negative, bit 1 the elbow, bit 2 the wrist's
    /// middle joint (in the spherical normal form, see [`analytic`]); `None` for numeric answers.
    pub branch: Option<u8>,
    /// The arm angle ψ, rad, in (−π, π]: the rotation of the elbow about the shoulder-wrist line, 0 when the elbow
    /// axis is horizontal (perpendicular to the base's z axis); `None` for numeric answers.
    pub arm_angle: Option<f64>,
    /// Iterations of the numeric solver (0 for a purely analytic answer).
    pub iterations: u32,
}

/// Tolerances and budgets of the solver.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolverConfig {
    /// Largest position residual of a converged answer, m.
    pub accept_pos_m: f64,
    /// Largest orientation residual of a converged answer, rad.
    pub accept_rot_rad: f64,
    /// The numeric solver stops when every axis of the error is below this, m or rad.
    pub numeric_tol: f64,
    /// Iterations per numeric try before a restart.
    pub iters_per_try: u32,
    /// Numeric tries (the seed, then deterministic random restarts).
    pub max_tries: u32,
    /// Tracking keeps joints this far from their limits when it can, rad.
    pub limit_margin_rad: f64,
    /// How strongly tracking pushes a joint out of that margin: the fraction of its depth in the margin it may
    /// move per solve (0 turns the push off).
    pub limit_push: f64,
    /// A tracking step larger than this (largest joint change, rad) is checked against damped least squares.
    pub track_jump_rad: f64,
    /// Tracking never returns a step larger than this (largest joint change, rad): when the only answers that
    /// reach the target are farther from the seed (the joint limits end the seed's self-motion, say), it returns
    /// the closest pose reached continuously from the seed as [`IkStatus::ClosestReachable`] (a larger step of
    /// that continuous motion is cut to this length); a cold solve ([`Seed::Mid`]) re-configures the arm. The
    /// default, 0.2 rad ([`DEFAULT_TRACK_MAX_JUMP_RAD`]), is continuity first; `None`: the nearest answer that
    /// reaches the target is returned, however far (a re-configuration of the arm in one step).
    #[serde(default = "default_track_max_jump")]
    pub track_max_jump_rad: Option<f64>,
}

/// The default [`SolverConfig::track_max_jump_rad`], rad: tracking never steps a joint further in one solve (the
/// side-by-side benchmark's definition of a jump). `ik_bench continuity` (BENCHMARKS.md) measures the choice.
pub const DEFAULT_TRACK_MAX_JUMP_RAD: f64 = 0.2;

fn default_track_max_jump() -> Option<f64> {
    Some(DEFAULT_TRACK_MAX_JUMP_RAD)
}

impl Default for SolverConfig {
    fn default() -> Self {
        SolverConfig {
            accept_pos_m: 1e-9,
            accept_rot_rad: 1e-9,
            numeric_tol: 1e-11,
            iters_per_try: 40,
            max_tries: 200,
            limit_margin_rad: 0.2,
            track_jump_rad: 0.05,
            track_max_jump_rad: default_track_max_jump(),
            limit_push: 0.2,
        }
    }
}

/// An IK solver for one chain. Keeps its previous solution for [`Seed::Previous`].
#[derive(Debug, Clone)]
pub struct Solver {
    chain: Chain,
    fast: FastChain,
    analytic: Option<analytic::Analytic>,
    /// For a chain that is S-R-S but for its last joint's offset (the Panda): the semi-analytic solver.
    offset_wrist: Option<analytic::OffsetWrist>,
    config: SolverConfig,
    previous: Option<[f64; MAX_DOF]>,
}

impl Solver {
    /// A solver for `chain`, analytic when the chain is S-R-S.
    pub fn new(chain: &Chain) -> Solver {
        Solver::with_config(chain, SolverConfig::default())
    }

    /// A solver with the given tolerances and budgets.
    pub fn with_config(chain: &Chain, config: SolverConfig) -> Solver {
        Solver {
            chain: chain.clone(),
            fast: FastChain::new(chain),
            analytic: analytic::Analytic::new(chain),
            offset_wrist: analytic::OffsetWrist::new(chain),
            config,
            previous: None,
        }
    }

    /// A solver that never uses the analytic solution (for comparisons).
    pub fn numeric_only(chain: &Chain) -> Solver {
        Solver { analytic: None, offset_wrist: None, ..Solver::new(chain) }
    }

    /// The chain this solver solves.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// Whether this solver uses the analytic S-R-S solution.
    pub fn is_analytic(&self) -> bool {
        self.analytic.is_some()
    }

    /// The previous solution, rad.
    pub fn previous(&self) -> Option<&[f64]> {
        self.previous.as_ref().map(|q| &q[..self.chain.dof()])
    }

    /// Sets (or clears) the solution [`Seed::Previous`] starts from, rad.
    pub fn set_previous(&mut self, q: Option<&[f64]>) {
        self.previous = q.map(|q| {
            let mut buf = self.mid_array();
            for (i, b) in buf.iter_mut().enumerate().take(self.chain.dof()) {
                *b = self.chain.joint_limits(i).clamp(q.get(i).copied().unwrap_or(f64::NAN));
            }
            buf
        });
    }

    fn mid_array(&self) -> [f64; MAX_DOF] {
        let mut buf = [0.0; MAX_DOF];
        for (i, b) in buf.iter_mut().enumerate().take(self.chain.dof()) {
            *b = self.chain.joint_limits(i).mid();
        }
        buf
    }

    /// Solves for `target` (the tool pose in the world frame) from `seed`.
    pub fn solve(&mut self, target: &Pose, seed: Seed<'_>) -> IkSolution {
        let n = self.chain.dof();
        let (seed_q, cold) = match seed {
            Seed::Mid => (self.mid_array(), true),
            Seed::Previous => match self.previous {
                Some(p) => (p, false),
                None => (self.mid_array(), true),
            },
            Seed::Joints(q) => {
                let mut buf = self.mid_array();
                for (i, b) in buf.iter_mut().enumerate().take(n) {
                    *b = self.chain.joint_limits(i).clamp(q.get(i).copied().unwrap_or(f64::NAN));
                }
                (buf, false)
            }
        };
        let Some(target_tf) = usable_target(target) else {
            return IkSolution {
                q: seed_q[..n].to_vec(),
                status: IkStatus::Failed,
                pos_residual_m: f64::INFINITY,
                rot_residual_rad: f64::INFINITY,
                branch: None,
                arm_angle: None,
                iterations: 0,
            };
        };
        let mut q = seed_q;
        let mut branch = None;
        let mut arm_angle = None;
        let mut iterations = 0;
        let mut done = false;
        let mut tracked = false;
        let mut reserve: Option<(numeric::NumericResult, (f64, f64))> = None;
        let mut continuous: Option<(numeric::NumericResult, (f64, f64))> = None;
        // The residuals of `q` when they are already known (an analytic answer left as it is).
        let mut known: Option<(f64, f64)> = None;
        let one_try = SolverConfig { max_tries: 1, ..self.config };
        let step = |q: &[f64]| q.iter().zip(&seed_q[..n]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        // The S-R-S branch and arm angle (rad) of an answer, if the chain has the analytic solver.
        let describe = |q: &[f64]| self.analytic.as_ref().and_then(|an| an.describe(&target_tf, q)).unzip();
        if !cold {
            // Tracking: damped least squares from the previous answer follows the target continuously (also
            // through singularities) and lets the redundancy drift away from the limits in the null space.
            let (out, res) =
                numeric::track(&self.fast, &self.chain, &target_tf, &seed_q[..n], &self.config, TRACK_ITERS);
            continuous = Some((out, res));
            if out.converged {
                // A larger step is kept in reserve: the fallbacks below may only find a larger one.
                reserve = Some((out, res));
            }
            if out.converged && step(&out.q[..n]) <= self.config.track_jump_rad {
                q[..n].copy_from_slice(&out.q[..n]);
                iterations = out.iterations;
                known = Some(res);
                done = true;
                tracked = true;
                (branch, arm_angle) = describe(&q[..n]);
            }
        }
        if !done
            && let Some(an) = &self.analytic
            && let Some(sol) =
                an.solve(&target_tf, &seed_q[..n], cold, self.config.limit_margin_rad, self.config.limit_push)
        {
            q[..n].copy_from_slice(&sol.q);
            branch = Some(sol.branch);
            arm_angle = Some(sol.psi);
            let (ep, er) = residuals(&self.fast.fk(&q[..n]), &target_tf);
            done = ep <= self.config.accept_pos_m && er <= self.config.accept_rot_rad;
            known = Some((ep, er));
        }
        if done && !cold && !tracked {
            // Near a double singularity (a stretched elbow with the wrist over the shoulder axis, say) the analytic
            // answer nearest the seed can still be a large step. Damped least squares from the seed follows the
            // continuous solution there; take it when it is a smaller step.
            let singular = self.analytic.as_ref().is_some_and(|an| an.near_singular(&seed_q[..n]));
            if step(&q[..n]) > self.config.track_jump_rad || (singular && step(&q[..n]) > 1e-3) {
                let out = numeric::solve(&self.fast, &self.chain, &target_tf, &seed_q[..n], &one_try);
                if out.converged && step(&out.q[..n]) < step(&q[..n]) {
                    known = None;
                    q[..n].copy_from_slice(&out.q[..n]);
                    iterations = out.iterations;
                    (branch, arm_angle) = describe(&q[..n]);
                }
            }
        }
        if !done {
            // Numeric: polish an analytic answer, solve a non-S-R-S chain, or find the closest reachable pose.
            known = None;
            let start = q;
            let mut out = numeric::NumericResult { q: start, converged: false, iterations: 0 };
            if let Some(ow) = &self.offset_wrist {
                // Semi-analytic: sweep joint 7, solve the rest in closed form; check each answer by FK.
                ow.solve(&target_tf, &seed_q[..n], OFFSET_WRIST_STEPS, !cold, |c| {
                    let (ep, er) = residuals(&self.fast.fk(c), &target_tf);
                    if ep <= self.config.accept_pos_m && er <= self.config.accept_rot_rad {
                        out.q[..n].copy_from_slice(c);
                        out.converged = true;
                        known = Some((ep, er));
                    }
                    out.converged
                });
            }
            if !out.converged {
                out = numeric::solve(&self.fast, &self.chain, &target_tf, &start[..n], &self.config);
            }
            q[..n].copy_from_slice(&out.q[..n]);
            iterations = out.iterations;
            if branch.is_some() && !out.converged {
                branch = None;
                arm_angle = None;
            }
        }
        if !tracked && let Some((out, res)) = reserve {
            // The tracking step was large, but the others found no smaller one (or none at all): keep it.
            let (ep, er) = known.unwrap_or_else(|| residuals(&self.fast.fk(&q[..n]), &target_tf));
            let ok = ep <= self.config.accept_pos_m && er <= self.config.accept_rot_rad;
            if !ok || step(&out.q[..n]) <= step(&q[..n]) {
                q[..n].copy_from_slice(&out.q[..n]);
                iterations = out.iterations;
                known = Some(res);
                (branch, arm_angle) = describe(&q[..n]);
            } else {
                known = Some((ep, er));
            }
        }
        if let Some((out, _)) = continuous
            && !out.converged
            && step(&q[..n]) > self.config.track_jump_rad
            && let (ep, er) = known.unwrap_or_else(|| residuals(&self.fast.fk(&q[..n]), &target_tf))
            && ep <= self.config.accept_pos_m
            && er <= self.config.accept_rot_rad
        {
            // The tracking step stalled (near a singularity, or at a limit) and the others found only a larger
            // step to the target: Levenberg-Marquardt from where the tracking step got to, which is still near
            // the seed, may find a nearer one. (Not for unreachable targets: then the analytic search, which is
            // complete, already found none.)
            let polished = numeric::solve(&self.fast, &self.chain, &target_tf, &out.q[..n], &one_try);
            if polished.converged && step(&polished.q[..n]) < step(&q[..n]) {
                q[..n].copy_from_slice(&polished.q[..n]);
                iterations += polished.iterations;
                known = None;
                (branch, arm_angle) = describe(&q[..n]);
            }
        }
        if let Some((out, res)) = continuous
            && let Some(max_jump) = self.config.track_max_jump_rad
            && step(&q[..n]) > max_jump
        {
            // Continuity first: the answer would jump, so the closest pose reached continuously from the seed (the
            // tracking step's answer). When even that is a larger step (damped least squares swinging through
            // a singularity, or re-configuring towards a far target), only its first `max_jump` of the way:
            // inside the limits (between two in-limit points), and the next solve goes on from there.
            q[..n].copy_from_slice(&out.q[..n]);
            iterations = out.iterations;
            known = Some(res);
            (branch, arm_angle) = describe(&q[..n]);
            let s = step(&q[..n]);
            if s > max_jump {
                // A hair short of the bound, so that rounding never puts the step above it.
                let f = max_jump * (1.0 - 1e-9) / s;
                for (v, s0) in q.iter_mut().zip(&seed_q).take(n) {
                    *v = s0 + (*v - s0) * f;
                }
                known = None;
            }
        }
        for (i, v) in q.iter_mut().enumerate().take(n) {
            let c = self.chain.joint_limits(i).clamp(*v);
            if c != *v {
                known = None;
            }
            *v = c;
        }
        let (ep, er) = known.unwrap_or_else(|| residuals(&self.fast.fk(&q[..n]), &target_tf));
        let status = if ep <= self.config.accept_pos_m && er <= self.config.accept_rot_rad {
            IkStatus::Converged
        } else {
            IkStatus::ClosestReachable
        };
        if status != IkStatus::Converged {
            branch = None;
            arm_angle = None;
        }
        self.previous = Some(q);
        IkSolution {
            q: q[..n].to_vec(),
            status,
            pos_residual_m: ep,
            rot_residual_rad: er,
            branch,
            arm_angle,
            iterations,
        }
    }
}

/// The target as a transform, or `None` when it is not finite. A non-unit quaternion is normalised.
fn usable_target(target: &Pose) -> Option<Tf> {
    if !crate::geometry::pose_is_finite(target) {
        return None;
    }
    let q = target.rotation.quaternion();
    let norm = q.norm();
    if !norm.is_finite() || norm <= 1e-9 {
        return None;
    }
    let unit = nalgebra::UnitQuaternion::from_quaternion(*q);
    Some(Tf { r: *unit.to_rotation_matrix().matrix(), p: target.translation.vector })
}

/// Position (m) and orientation (rad) distance between two transforms.
pub(crate) fn residuals(a: &Tf, b: &Tf) -> (f64, f64) {
    let ep = (a.p - b.p).norm();
    let er = rotation_log(&(b.r * a.r.transpose())).norm();
    (ep, er)
}

/// The rotation vector (axis times angle, rad) of a rotation matrix; exact up to π.
pub(crate) fn rotation_log(r: &Matrix3<f64>) -> Vector3<f64> {
    let v = Vector3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]) * 0.5;
    let s = v.norm();
    let c = 0.5 * (r.trace() - 1.0);
    if c > -0.99 {
        let angle = s.atan2(c);
        if s < 1e-12 {
            // Near the identity, sin(θ)/θ ≈ 1.
            return v;
        }
        return v * (angle / s);
    }
    // Near π: the axis is the dominant column of (R + I)/2, with its sign from v.
    let angle = s.atan2(c);
    let b = (r + Matrix3::identity()) * 0.5;
    let mut k = 0;
    for i in 1..3 {
        if b[(i, i)] > b[(k, k)] {
            k = i;
        }
    }
    let mut axis = b.column(k).into_owned();
    let len = axis.norm();
    if len < 1e-300 {
        return Vector3::zeros();
    }
    axis /= len;
    if axis.dot(&v) < 0.0 {
        axis = -axis;
    }
    axis * angle
}
