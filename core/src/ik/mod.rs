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
//!   intersection of the joints' sets. See [`analytic`].
//! - **S-R-S but for the last joint's offset** (the Panda): exact semi-analytic, joint 7 the free parameter and
//!   the rest in closed form (`analytic::OffsetWrist`).
//! - **Redundancy** ([`redundancy`]): the free parameter (ψ on its feasible arc, or joint 7) is chosen by a
//!   [`RedundancyObjective`] (joint limits, singularities, an optional collision clearance). A cold solve returns
//!   the best answer by the objective over every branch and arc (complete: if any in-limit solution exists, one is
//!   returned). Tracking moves the parameter towards the objective's best at a bounded rate and stops there.
//! - **Tracking**: on S-R-S chains away from a singularity, the closed form in the previous answer's branch at its
//!   arm angle plus one self-motion step (`analytic::Analytic::track_fast`, a few µs); otherwise damped least
//!   squares from the previous answer (continuous, also through singularities), then one self-motion step; the
//!   analytic continuation when that does not fit. When the tracked branch has ended
//!   (no in-limit continuation reaches the target), the arm moves to an answer on another branch in bounded
//!   steps, [`IkStatus::Reconfiguring`]. The policy is one function, `Solver::select`, over strategies that each
//!   return a candidate.
//! - **Other chains** and **targets out of reach**: Levenberg-Marquardt (Chan's damping λ = k·E) with joint
//!   clamping and deterministic restarts, verified by forward kinematics; out of reach, the closest pose found is
//!   returned as [`IkStatus::ClosestReachable`]. See [`numeric`].
//!
//! No input makes it panic or return NaN: a non-finite target gives [`IkStatus::Failed`] and the seed.

pub mod analytic;
pub mod diagnosis;
pub mod numeric;
pub mod redundancy;
#[cfg(test)]
mod tests;

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

pub use redundancy::{Clearance, RedundancyObjective};

use crate::{
    geometry::Pose,
    kinematics::{Chain, FastChain, MAX_DOF, Tf},
    limits::JointLimits,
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
    /// The target is reachable, but not continuously from the seed: the seed's branch ended (no in-limit
    /// continuation of its self-motion reaches the target). `q` is on the way, a bounded joint-space step
    /// ([`SolverConfig::reconfigure_step_rad`]) from the seed towards the nearest answer on another branch; the
    /// next solves go on until the arm is there (the pipeline's trajectory generator jerk-limits the motion).
    Reconfiguring,
    /// The target is not usable (not finite); `q` is the seed.
    Failed,
}

impl IkStatus {
    /// A short lowercase name: `converged`, `closest_reachable`, `reconfiguring`, `failed`.
    pub fn as_str(self) -> &'static str {
        match self {
            IkStatus::Converged => "converged",
            IkStatus::ClosestReachable => "closest_reachable",
            IkStatus::Reconfiguring => "reconfiguring",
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
    /// A damped-least-squares tracking step up to this (largest joint change, rad) is taken as it is (plus the
    /// self-motion step); a larger one is compared with the analytic continuation.
    pub track_jump_rad: f64,
    /// Tracking never returns a step larger than this (largest joint change, rad): when the only answers that
    /// reach the target are farther from the seed (the joint limits end the seed's self-motion, say), it moves
    /// towards one of them by at most [`SolverConfig::reconfigure_step_rad`] as [`IkStatus::Reconfiguring`]; out
    /// of reach, it returns the closest pose reached continuously from the seed as [`IkStatus::ClosestReachable`]
    /// (a larger step of that continuous motion is cut to this length). The default, 0.2 rad
    /// ([`DEFAULT_TRACK_MAX_JUMP_RAD`]), is continuity first; `None`: the nearest answer that reaches the target
    /// is returned, however far (a re-configuration of the arm in one step).
    #[serde(default = "default_track_max_jump")]
    pub track_max_jump_rad: Option<f64>,
    /// Largest change of the free parameter (an S-R-S chain's arm angle, the offset wrist's joint 7) per tracking
    /// solve, rad (0 turns the redundancy resolution off: the continuous answer nearest the seed).
    #[serde(default = "default_redundancy_rate")]
    pub redundancy_rate_rad: f64,
    /// Largest self-motion of a joint per tracking solve, as a time at its velocity limit, s (0.002: 20 % of the
    /// velocity limit at 100 Hz; the feasible-paths benchmark barely changes between 0.001 and 0.02, a gentle
    /// self-motion keeps the pipeline's jerk-limited trajectory close to the tool's path, and at 1 kHz it still
    /// comes to rest within 1 s).
    #[serde(default = "default_self_motion_step")]
    pub self_motion_step_s: f64,
    /// Largest joint change per solve while reconfiguring to another branch, rad (0.199: just under the 0.2 rad
    /// that counts as a jump, so that a forced switch is as short as that bound allows; 0.19 gave 4-10 % more
    /// reconfiguring rows in `ik_bench feasible`, BENCHMARKS.md "Session 8: issue 15").
    #[serde(default = "default_reconfigure_step")]
    pub reconfigure_step_rad: f64,
    /// The time between two tracking solves, s (the control loop's tracker period), or 0 when unknown. With it
    /// the free parameter follows a jerk-limited profile within what the joints' limits leave after the tracking
    /// motion (see [`SolverConfig::self_motion_limit_share`] and [`redundancy`]), and the self-motion is taken
    /// from the damped-least-squares answer (whose tracking step is then known) instead of the closed-form fast
    /// path.
    #[serde(default)]
    pub solve_period_s: f64,
    /// With [`SolverConfig::solve_period_s`] `T`: the share `s` of each joint's limits the self-motion may use.
    /// Joint i's self-motion moves at most at `min(s, self_motion_step_s / T)·v_i − |track_i|/T` (rad/s),
    /// accelerates at most at `s·a_i − |Δtrack_i|/T²` (rad/s²) and changes its acceleration at most at `s·j_i`
    /// (rad/s³), with `v_i`, `a_i`, `j_i` its limits, `track_i` the tracking step (rad per solve) and `Δtrack_i`
    /// its change since the previous solve.
    #[serde(default = "default_self_motion_limit_share")]
    pub self_motion_limit_share: f64,
    /// The fraction of [`SolverConfig::self_motion_limit_share`] a control loop's self-motion uses while the
    /// target moves (a still target's uses all of it), dimensionless in [0, 1]: a gentle self-motion, which the
    /// trajectory generator follows with little lag, keeps the tool on its path; 0 keeps the free parameter still
    /// while the target moves (it brakes to rest, and moves again when the target stands still).
    #[serde(default = "default_moving_self_motion")]
    pub moving_self_motion: f64,
    /// A nearly still target's tolerance: the target counts as still (the free parameter moves with a still
    /// target's whole budget towards the best of the current target's arc, found again each solve) once it has
    /// stayed for [`SolverConfig::near_still_solves`] solves within this distance (m) and
    /// [`SolverConfig::near_still_rad`] of where it was when that window began, and until it leaves twice these
    /// (hysteresis). 0 (the default): only a target repeated bit for bit is still.
    #[serde(default)]
    pub near_still_m: f64,
    /// The rotation tolerance of [`SolverConfig::near_still_m`], rad.
    #[serde(default)]
    pub near_still_rad: f64,
    /// How many solves a target stays within the tolerances before it counts as nearly still.
    #[serde(default)]
    pub near_still_solves: u32,
}

fn default_moving_self_motion() -> f64 {
    0.2
}

fn default_self_motion_limit_share() -> f64 {
    0.5
}

fn default_redundancy_rate() -> f64 {
    0.02
}

fn default_self_motion_step() -> f64 {
    0.002
}

fn default_reconfigure_step() -> f64 {
    0.199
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
            redundancy_rate_rad: default_redundancy_rate(),
            self_motion_step_s: default_self_motion_step(),
            reconfigure_step_rad: default_reconfigure_step(),
            solve_period_s: 0.0,
            self_motion_limit_share: default_self_motion_limit_share(),
            moving_self_motion: default_moving_self_motion(),
            near_still_m: 0.0,
            near_still_rad: 0.0,
            near_still_solves: 0,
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
    /// The joints' limits.
    limits: Vec<JointLimits>,
    /// What the free parameter maximises.
    objective: RedundancyObjective,
    previous: Option<[f64; MAX_DOF]>,
    /// The previous solve's target (rotation and position), to tell a still target.
    last_target: Option<[f64; 12]>,
    /// For a still target: the branch and arm angle (rad) of the objective's best on the tracked arc.
    rest_goal: Option<(u8, f64)>,
    /// The nearly still test's anchor (the target where the window began, as `last_target`), the solves since,
    /// and whether the target counts as nearly still (see [`SolverConfig::near_still_m`]).
    still_anchor: Option<[f64; 12]>,
    still_count: u32,
    near_still: bool,
    /// Whether this solve's target is nearly but not exactly still: its tracking step is the tracker's jitter,
    /// which the joint filter and the trajectory generator smooth, so the self-motion's budget is not reduced by it.
    jitter: bool,
    /// Whether the previous solve was a step of a reconfiguration (the next one tries the goal first).
    reconfiguring: bool,
    /// The previous solve's tracking step (its continuous answer minus its seed, without the self-motion), rad;
    /// `None` after a cold solve or a reconfiguration.
    last_track: Option<[f64; MAX_DOF]>,
    /// The free parameter's motion in a control loop ([`SolverConfig::solve_period_s`] set): its rate and
    /// acceleration after the previous solve (at rest after any other answer than the self-motion's).
    motion: redundancy::Motion,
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
            limits: chain.limits(),
            objective: RedundancyObjective::default(),
            previous: None,
            last_target: None,
            rest_goal: None,
            still_anchor: None,
            still_count: 0,
            near_still: false,
            jitter: false,
            reconfiguring: false,
            last_track: None,
            motion: redundancy::Motion::default(),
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

    /// The tolerances and budgets.
    pub fn config(&self) -> &SolverConfig {
        &self.config
    }

    /// The redundancy objective the free parameter maximises (see [`redundancy`]).
    pub fn objective(&self) -> &RedundancyObjective {
        &self.objective
    }

    /// Sets the redundancy objective (the pipeline, the FMU or the safety layer's clearance).
    pub fn set_objective(&mut self, objective: RedundancyObjective) {
        self.objective = objective;
    }

    /// The seed's joints (inside the limits) and whether the solve is cold.
    fn seed_joints(&self, seed: Seed<'_>) -> ([f64; MAX_DOF], bool) {
        match seed {
            Seed::Mid => (self.mid_array(), true),
            Seed::Previous => match self.previous {
                Some(p) => (p, false),
                None => (self.mid_array(), true),
            },
            Seed::Joints(q) => {
                let mut buf = self.mid_array();
                for (i, b) in buf.iter_mut().enumerate().take(self.chain.dof()) {
                    *b = self.chain.joint_limits(i).clamp(q.get(i).copied().unwrap_or(f64::NAN));
                }
                (buf, false)
            }
        }
    }

    /// Solves for `target` (the tool pose in the world frame) from `seed`: the strategies' candidates, chosen by
    /// `Solver::select`.
    pub fn solve(&mut self, target: &Pose, seed: Seed<'_>) -> IkSolution {
        let n = self.chain.dof();
        let (seed_q, cold) = self.seed_joints(seed);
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
        let key: [f64; 12] = std::array::from_fn(|i| if i < 9 { target_tf.r[i] } else { target_tf.p[i - 9] });
        let exact = self.last_target == Some(key);
        self.last_target = Some(key);
        let near = self.nearly_still(&key) && !exact;
        self.jitter = near;
        // Exactly still: the goal found once and kept; nearly still: the current target's goal, found again.
        let mut rest_goal = if exact { self.rest_goal.take() } else { None };
        let reconfiguring = self.reconfiguring && !cold;
        let (mut cand, mut status) =
            self.select(&target_tf, &seed_q, cold, reconfiguring, (exact || near).then_some(&mut rest_goal));
        if !exact {
            rest_goal = None;
        }
        self.reconfiguring = status == IkStatus::Reconfiguring;
        self.last_track = if cold || self.reconfiguring {
            None
        } else {
            Some(cand.track.unwrap_or_else(|| std::array::from_fn(|i| cand.q[i] - seed_q[i])))
        };
        self.rest_goal = rest_goal;
        self.motion = cand.motion.unwrap_or_default();
        let mut clamped = false;
        for (i, v) in cand.q.iter_mut().enumerate().take(n) {
            let c = self.chain.joint_limits(i).clamp(*v);
            clamped |= c != *v;
            *v = c;
        }
        if clamped {
            cand.residuals = residuals(&self.fast.fk(&cand.q[..n]), &target_tf);
        }
        let (ep, er) = cand.residuals;
        if status == IkStatus::Converged && !self.reaches(cand.residuals) {
            status = IkStatus::ClosestReachable;
        }
        let (branch, arm_angle) = if status == IkStatus::Converged {
            cand.srs.or_else(|| self.analytic.as_ref().and_then(|an| an.describe(&target_tf, &cand.q[..n]))).unzip()
        } else {
            (None, None)
        };
        self.previous = Some(cand.q);
        IkSolution {
            q: cand.q[..n].to_vec(),
            status,
            pos_residual_m: ep,
            rot_residual_rad: er,
            branch,
            arm_angle,
            iterations: cand.iterations,
        }
    }

    /// The nearly still test (see [`SolverConfig::near_still_m`]) for the target `key` (rotation, then
    /// position): updates the anchor, the count and the state with hysteresis.
    fn nearly_still(&mut self, key: &[f64; 12]) -> bool {
        let (tol_m, tol_rad) = (self.config.near_still_m, self.config.near_still_rad);
        if !(tol_m > 0.0 && tol_rad > 0.0) {
            return false;
        }
        let k = if self.near_still { 2.0 } else { 1.0 };
        let within = self.still_anchor.as_ref().is_some_and(|a| {
            let dp = (0..3).map(|i| (key[9 + i] - a[9 + i]).powi(2)).sum::<f64>().sqrt();
            // The rotation angle between the two: |R - A|_F = 2·sqrt(2)·sin(angle / 2).
            let fro = (0..9).map(|i| (key[i] - a[i]).powi(2)).sum::<f64>().sqrt();
            let angle = 2.0 * (fro / 8f64.sqrt()).min(1.0).asin();
            dp <= k * tol_m && angle <= k * tol_rad
        });
        if within {
            self.still_count = self.still_count.saturating_add(1);
        } else {
            self.still_anchor = Some(*key);
            self.still_count = 0;
        }
        self.near_still = within && self.still_count >= self.config.near_still_solves;
        self.near_still
    }

    /// The selection policy over the strategies' candidates.
    ///
    /// Cold ([`Seed::Mid`]): the best answer by the objective over every branch ([`Solver::cold_by_objective`]);
    /// when there is none, Levenberg-Marquardt with restarts: converged, or the closest pose found.
    ///
    /// Tracking, the first that applies (an answer "fits" when it reaches the target within
    /// [`SolverConfig::track_max_jump_rad`] of the seed):
    /// - S-R-S, a moving target, not in a reconfiguration, at a singular crossing (the predicted configuration,
    ///   the seed plus the previous solve's tracking step, past a shoulder, elbow or wrist singularity the seed is
    ///   near): where two branches meet, more than one continuation reaches the target; the one on the
    ///   prediction's side, nearest the prediction, is taken ([`Solver::crossing_track`]), converged, when it fits
    ///   (the C1 continuation: it keeps every joint's velocity, where the answer nearest the seed turns the
    ///   singular joint back in one period); otherwise the steps below decide;
    /// 0. S-R-S, a moving target, the redundancy resolution on (the control loop, with it off, keeps damped least
    ///    squares: its e2e lag figures were measured so), not in a reconfiguration: the closed form in the seed's
    ///    branch plus one
    ///    self-motion step ([`Solver::fast_track`]), when it fits (near a branch boundary, within
    ///    [`SolverConfig::track_jump_rad`]): converged; in a reconfiguration (the previous solve was one), step 4
    ///    first;
    /// 1. damped least squares from the seed ([`Solver::numeric_track`]; continuous also through singularities),
    ///    when it fits within [`SolverConfig::track_jump_rad`], plus one self-motion step from there towards the
    ///    objective's best ([`Solver::redundant_track`] seeded with it; without the step when that does not fit,
    ///    or near a singularity): converged;
    /// 2. of damped least squares and the analytic continuation from the seed with its self-motion step, the
    ///    smaller step that fits: converged;
    /// 3. with no bound, the nearest answer on any branch ([`Solver::nearest_solution`]): converged;
    /// 4. with a bound, an answer on any branch ([`Solver::reconfiguration_goal`]): converged when it is within the
    ///    bound; otherwise the seed's branch has ended and the arm moves towards it by at most
    ///    [`SolverConfig::reconfigure_step_rad`] per solve, [`IkStatus::Reconfiguring`];
    /// 5. none (out of reach): the continuous closest pose (step 2's), cut to the bound, closest reachable.
    fn select(
        &self,
        target: &Tf,
        seed: &[f64; MAX_DOF],
        cold: bool,
        reconfiguring: bool,
        rest: Option<&mut Option<(u8, f64)>>,
    ) -> (Candidate, IkStatus) {
        if cold {
            if let Some(c) = self.cold_by_objective(target, seed) {
                return (c, IkStatus::Converged);
            }
            let c = self.numeric_closest(target, seed, seed);
            let status = if self.reaches(c.residuals) { IkStatus::Converged } else { IkStatus::ClosestReachable };
            return (c, status);
        }
        let bound = self.config.track_max_jump_rad.unwrap_or(f64::INFINITY);
        let ok = |c: &Candidate| self.reaches(c.residuals) && c.step <= bound;
        if rest.is_none()
            && !reconfiguring
            && let Some(c) = self.crossing_track(target, seed)
            && ok(&c)
        {
            return (c, IkStatus::Converged);
        }
        if rest.is_none()
            && !reconfiguring
            && self.config.redundancy_rate_rad > 0.0
            && self.config.solve_period_s <= 0.0
            && let Some((c, boundary)) = self.fast_track(target, seed)
            && self.reaches(c.residuals)
            && c.step <= if boundary { self.config.track_jump_rad.min(bound) } else { bound }
        {
            return (c, IkStatus::Converged);
        }
        if reconfiguring
            && self.analytic.is_some()
            && self.config.track_max_jump_rad.is_some()
            && let Some(goal) = self.reconfiguration_goal(target, seed)
        {
            // S-R-S on the way to another branch: the goal first (the continuous strategies from an off-target seed
            // cost the most and can only reach what the complete search finds; the offset wrist's grid search is
            // not complete, so it keeps the order below).
            if goal.step <= bound {
                return (goal, IkStatus::Converged);
            }
            return (
                self.towards(target, seed, &goal, self.config.reconfigure_step_rad.min(bound)),
                IkStatus::Reconfiguring,
            );
        }
        let continuous = self.numeric_track(target, seed);
        if ok(&continuous) && continuous.step <= self.config.track_jump_rad {
            // The self-motion step from the continuous answer (its own branch and arm angle, or joint 7); while
            // the target moves, not near a singularity, where the branch the self-motion would choose can end
            // while the path crosses over (a control loop's self-motion brakes there instead of stopping dead).
            // With the redundancy resolution off there is no step to take.
            let n = self.chain.dof();
            let track: [f64; MAX_DOF] = std::array::from_fn(|i| if i < n { continuous.q[i] - seed[i] } else { 0.0 });
            let caps = self.self_motion_caps();
            if self.config.redundancy_rate_rad > 0.0
                && (rest.is_some() || self.config.solve_period_s > 0.0 || !self.near_singular(&continuous.q))
                && let Some(mut c) = self.redundant_track(target, &continuous.q, rest, &caps, Some(&track))
            {
                c.step = step(&c.q[..n], &seed[..n]);
                c.track = Some(track);
                if ok(&c) {
                    return (c, IkStatus::Converged);
                }
            }
            return (Candidate { track: Some(track), ..continuous }, IkStatus::Converged);
        }
        let caps = self.self_motion_caps();
        match (self.redundant_track(target, seed, rest, &caps, None).filter(ok), ok(&continuous)) {
            (Some(c), true) if c.step < continuous.step => return (c, IkStatus::Converged),
            (_, true) => return (continuous, IkStatus::Converged),
            (Some(c), false) => return (c, IkStatus::Converged),
            (None, false) => {}
        }
        if self.config.track_max_jump_rad.is_none() {
            if let Some(nearest) = self.nearest_solution(target, seed) {
                return (nearest, IkStatus::Converged);
            }
        } else if let Some(goal) = self.reconfiguration_goal(target, seed) {
            if goal.step <= bound {
                return (goal, IkStatus::Converged);
            }
            return (
                self.towards(target, seed, &goal, self.config.reconfigure_step_rad.min(bound)),
                IkStatus::Reconfiguring,
            );
        }
        let closest = if continuous.step <= bound {
            continuous
        } else {
            // A hair short of the bound, so that rounding never puts the step above it.
            self.towards(target, seed, &continuous, bound * (1.0 - 1e-9))
        };
        (closest, IkStatus::ClosestReachable)
    }

    /// Whether residuals (m, rad) are within the acceptance tolerances.
    fn reaches(&self, (ep, er): (f64, f64)) -> bool {
        ep <= self.config.accept_pos_m && er <= self.config.accept_rot_rad
    }

    /// A candidate from joint values: their residuals to `target` and their step from `seed`.
    fn candidate(&self, target: &Tf, seed: &[f64; MAX_DOF], q: &[f64], iterations: u32) -> Candidate {
        let n = self.chain.dof();
        let mut buf = *seed;
        buf[..n].copy_from_slice(&q[..n]);
        let residuals = residuals(&self.fast.fk(&buf[..n]), target);
        Candidate {
            q: buf,
            residuals,
            step: step(&buf[..n], &seed[..n]),
            iterations,
            srs: None,
            track: None,
            motion: None,
        }
    }

    /// The straight joint-space line from `seed` towards `goal`, `max_step` rad (largest joint change) along it:
    /// inside the limits (between two in-limit points).
    fn towards(&self, target: &Tf, seed: &[f64; MAX_DOF], goal: &Candidate, max_step: f64) -> Candidate {
        let n = self.chain.dof();
        if goal.step <= max_step {
            return *goal;
        }
        let f = max_step / goal.step;
        let mut q = *seed;
        for (v, g) in q.iter_mut().zip(&goal.q).take(n) {
            *v += (g - *v) * f;
        }
        self.candidate(target, seed, &q[..n], goal.iterations)
    }

    /// The objective's value of joint values `q` (rad) of a 7-joint analytic chain.
    fn score(&self, q: &[f64; 7]) -> f64 {
        let sins = match (&self.analytic, &self.offset_wrist) {
            (Some(an), _) => an.singular_sins(q),
            (None, Some(ow)) => ow.singular_sins(q),
            _ => return self.objective.value(q, &self.limits, &[]),
        };
        self.objective.value(q, &self.limits, &sins)
    }

    /// Whether joint values `q` (rad) are near a shoulder, elbow or wrist singularity (a branch boundary) of an
    /// analytic chain; false for other chains.
    fn near_singular(&self, q: &[f64; MAX_DOF]) -> bool {
        match (&self.analytic, &self.offset_wrist) {
            (Some(an), _) => an.near_singular(&q[..7]),
            (None, Some(ow)) => ow.near_singular(&q[..7]),
            _ => false,
        }
    }

    /// Per joint, the largest self-motion of one solve without a control loop (see
    /// [`Solver::self_motion_budget`] for one), rad: [`SolverConfig::self_motion_step_s`] times the joint's
    /// velocity limit.
    fn self_motion_caps(&self) -> [f64; 7] {
        std::array::from_fn(|i| {
            let cap = self.limits.get(i).map_or(0.0, |l| l.max_vel * self.config.self_motion_step_s);
            if cap.is_finite() { cap } else { 0.0 }
        })
    }

    /// Per joint, what the self-motion may use in a control loop (`None` without [`SolverConfig::solve_period_s`]):
    /// with `s` = [`SolverConfig::self_motion_limit_share`] and `T` the period, the velocity
    /// `min(s, self_motion_step_s / T)·v_max` less the tracking step's velocity, the acceleration `s·a_max` less
    /// the tracking step's (its change since the previous solve over `T²`), and the jerk `s·j_max`; each at least
    /// a thousandth of its share (rad/s, rad/s², rad/s³). `track`: this solve's tracking step, rad (`None`:
    /// unknown, the previous one's taken as it).
    fn self_motion_budget(&self, track: Option<&[f64; MAX_DOF]>, moving: bool) -> Option<redundancy::Budget> {
        let t = self.config.solve_period_s;
        if !(t > 0.0 && t.is_finite()) || self.limits.len() < 7 {
            return None;
        }
        let share = self.config.self_motion_limit_share.clamp(0.0, 1.0)
            * if moving { self.config.moving_self_motion.clamp(0.0, 1.0) } else { 1.0 };
        let vel_share = share.min(self.config.self_motion_step_s / t);
        // A nearly still target's tracking step is jitter (see `Solver::jitter`): the whole share is the budget.
        let track = if self.jitter { None } else { track };
        let joint = std::array::from_fn(|i| {
            let l = &self.limits[i];
            let now = if self.jitter { 0.0 } else { track.or(self.last_track.as_ref()).map_or(0.0, |d| d[i]) };
            let d_track = match (track, &self.last_track) {
                (Some(now), Some(before)) => (now[i] - before[i]).abs(),
                _ => 0.0,
            };
            let vel = (vel_share * l.max_vel - now.abs() / t).max(1e-3 * vel_share * l.max_vel);
            let acc = (share * l.max_acc - d_track / (t * t)).max(1e-3 * share * l.max_acc);
            let jerk = share * l.max_jerk;
            [vel, acc, jerk].map(|v| if v.is_finite() && v > 0.0 { v } else { 1e-9 })
        });
        Some(redundancy::Budget { period_s: t, joint, brake: false })
    }

    /// Strategy: the continuous answer from the seed plus its self-motion towards the objective's best (the arm
    /// angle of an S-R-S chain, joint 7 of the offset wrist; for a still target, `rest`, the goal found once and
    /// kept): in a control loop ([`SolverConfig::solve_period_s`]) one period of the parameter's jerk-limited
    /// profile within the joints' budget ([`Solver::self_motion_budget`] after the tracking step `track`), else
    /// one bounded step (`caps`). `None` for other chains, or when the seed's branch has no in-limit answer near
    /// the seed.
    fn redundant_track(
        &self,
        target: &Tf,
        seed: &[f64; MAX_DOF],
        rest: Option<&mut Option<(u8, f64)>>,
        caps: &[f64; 7],
        track: Option<&[f64; MAX_DOF]>,
    ) -> Option<Candidate> {
        let rate = self.config.redundancy_rate_rad;
        let score = |q: &[f64; 7]| self.score(q);
        let moving = rest.is_none();
        let budget = self.self_motion_budget(track, moving).map(|b| redundancy::Budget {
            brake: moving && (self.near_singular(seed) || self.config.moving_self_motion <= 0.0),
            ..b
        });
        let motion = budget.as_ref().map(|b| (&self.motion, b));
        let (q, state) = if let Some(an) = &self.analytic {
            let (sol, state) = an.track_redundant(target, &seed[..7], rate, caps, score, rest, motion)?;
            (sol.q, state)
        } else {
            let ow = self.offset_wrist.as_ref()?;
            let bound = self.config.track_max_jump_rad.unwrap_or(f64::INFINITY);
            ow.track_redundant(target, &seed[..7], rate, caps, bound, score, rest, motion)?
        };
        let mut c = self.candidate(target, seed, &q, 0);
        c.motion = state;
        Some(c)
    }

    /// Strategy (S-R-S, tracking a moving target through a singular crossing): when the predicted configuration
    /// (the seed plus the previous solve's tracking step, `last_track`, inside the limits) is past a shoulder,
    /// elbow or wrist singularity the seed is near (that angle's sine has the other sign), the answer nearest that
    /// prediction on the branch across those boundaries ([`analytic::Analytic::track_predicted`]). `None` for
    /// other chains, without a previous tracking step, away from a crossing, or when that branch has no in-limit
    /// answer (then the other strategies decide as before).
    fn crossing_track(&self, target: &Tf, seed: &[f64; MAX_DOF]) -> Option<Candidate> {
        let an = self.analytic.as_ref()?;
        let track = self.last_track.as_ref()?;
        if !an.near_singular(&seed[..7]) {
            return None;
        }
        let predicted: [f64; MAX_DOF] =
            std::array::from_fn(|i| if i < 7 { self.limits[i].clamp(seed[i] + track[i]) } else { seed[i] });
        let signed = |q: &[f64]| {
            let (sins, label) = (an.boundary_sins(q), an.branch_of(q));
            let s: [f64; 3] = std::array::from_fn(|b| if label & (1 << b) != 0 { -sins[b] } else { sins[b] });
            (s, label)
        };
        let ((now, label), (next, _)) = (signed(&seed[..7]), signed(&predicted[..7]));
        // The boundaries the prediction has passed.
        let flip = (0..3)
            .filter(|&b| now[b].abs() < analytic::NEAR && (now[b] < 0.0) != (next[b] < 0.0))
            .fold(0u8, |f, b| f | (1 << b));
        if flip == 0 {
            return None;
        }
        let sol = an.track_predicted(target, &seed[..7], &predicted[..7], flip)?;
        if sol.branch == label {
            return None;
        }
        let mut c = self.candidate(target, seed, &sol.q, 0);
        c.srs = Some((sol.branch, sol.psi));
        Some(c)
    }

    /// Strategy (S-R-S, tracking a moving target away from branch boundaries): the closed form in the seed's branch
    /// at the arm angle nearest the seed, plus one self-motion step ([`analytic::Analytic::track_fast`]).
    /// Also returns whether the seed is near a branch boundary.
    fn fast_track(&self, target: &Tf, seed: &[f64; MAX_DOF]) -> Option<(Candidate, bool)> {
        let an = self.analytic.as_ref()?;
        let weights: [f64; 7] = std::array::from_fn(|i| 1.0 / (self.limits[i].max_vel * self.limits[i].max_vel));
        let caps = self.self_motion_caps();
        let (sol, boundary) =
            an.track_fast(target, &seed[..7], &weights, self.config.redundancy_rate_rad, &caps, |q| self.score(q))?;
        let mut c = self.candidate(target, seed, &sol.q, 0);
        c.srs = Some((sol.branch, sol.psi));
        Some((c, boundary))
    }

    /// Strategy: damped least squares from the seed (one try, with the null-space push out of the limit margin):
    /// continuous, also through singularities, and the closest pose reached continuously when the target is out
    /// of reach.
    fn numeric_track(&self, target: &Tf, seed: &[f64; MAX_DOF]) -> Candidate {
        let n = self.chain.dof();
        let (out, res) = numeric::track(&self.fast, &self.chain, target, &seed[..n], &self.config, TRACK_ITERS);
        Candidate {
            q: out.q,
            residuals: res,
            step: step(&out.q[..n], &seed[..n]),
            iterations: out.iterations,
            srs: None,
            track: None,
            motion: None,
        }
    }

    /// Strategy (cold): the answer with the best objective over every branch, S-R-S and offset-wrist chains; `None`
    /// for other chains or when the analytic search finds none.
    fn cold_by_objective(&self, target: &Tf, seed: &[f64; MAX_DOF]) -> Option<Candidate> {
        let score = |q: &[f64; 7]| self.score(q);
        let q = if let Some(an) = &self.analytic {
            an.cold_best(target, score)?.q
        } else {
            self.offset_wrist.as_ref()?.cold_best(target, OFFSET_WRIST_STEPS, score)?
        };
        let c = self.candidate(target, seed, &q, 0);
        self.reaches(c.residuals).then_some(c)
    }

    /// Strategy: where to go when the seed's branch has ended, an answer that reaches the target on any branch:
    /// S-R-S, the nearest to the seed in the largest joint change (a complete search over the branches and their
    /// arcs); the offset wrist, the best by the objective (its joint-7 grid has no cheap nearest); other chains, restarted Levenberg-Marquardt from the seed.
    fn reconfiguration_goal(&self, target: &Tf, seed: &[f64; MAX_DOF]) -> Option<Candidate> {
        if let Some(an) = &self.analytic {
            let sol = an.nearest(target, &seed[..7])?;
            let mut c = self.candidate(target, seed, &sol.q, 0);
            c.srs = Some((sol.branch, sol.psi));
            return self.reaches(c.residuals).then_some(c);
        }
        if let Some(c) = self.cold_by_objective(target, seed) {
            return Some(c);
        }
        let c = self.numeric_closest(target, seed, seed);
        self.reaches(c.residuals).then_some(c)
    }

    /// Strategy: the answer nearest the seed that reaches the target, on any branch (the S-R-S search is complete,
    /// the offset wrist's is up to its joint-7 grid, other chains use restarted Levenberg-Marquardt).
    fn nearest_solution(&self, target: &Tf, seed: &[f64; MAX_DOF]) -> Option<Candidate> {
        let q = if let Some(an) = &self.analytic {
            an.nearest(target, &seed[..7]).map(|s| s.q)
        } else {
            self.offset_wrist.as_ref().and_then(|ow| ow.nearest(target, &seed[..7], OFFSET_WRIST_STEPS))
        };
        let c = match q {
            Some(q) => self.candidate(target, seed, &q, 0),
            None => self.numeric_closest(target, seed, seed),
        };
        self.reaches(c.residuals).then_some(c)
    }

    /// Strategy: Levenberg-Marquardt from `start` with deterministic restarts; the best pose found.
    fn numeric_closest(&self, target: &Tf, seed: &[f64; MAX_DOF], start: &[f64; MAX_DOF]) -> Candidate {
        let n = self.chain.dof();
        let out = numeric::solve(&self.fast, &self.chain, target, &start[..n], &self.config);
        let mut c = self.candidate(target, seed, &out.q[..n], out.iterations);
        c.iterations = out.iterations;
        c
    }
}

/// One strategy's answer.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    /// Joint values, rad.
    q: [f64; MAX_DOF],
    /// Position (m) and orientation (rad) residuals to the target.
    residuals: (f64, f64),
    /// Largest joint change from the seed, rad.
    step: f64,
    /// Numeric iterations spent.
    iterations: u32,
    /// The S-R-S branch and arm angle (rad) when the strategy knows them (else the solve describes the answer).
    srs: Option<(u8, f64)>,
    /// The tracking step (continuous answer minus seed, rad) when the answer adds a self-motion to it.
    track: Option<[f64; MAX_DOF]>,
    /// The free parameter's motion after this answer, when it is a control loop's self-motion.
    motion: Option<redundancy::Motion>,
}

/// The largest joint change between two configurations, rad.
fn step(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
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
