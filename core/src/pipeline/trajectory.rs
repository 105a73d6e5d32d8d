//! Jerk-limited, time-synchronised online trajectories for a group of joints.
//!
//! A [`TrajectoryGenerator`] holds the kinematic state (position, velocity, acceleration) of a group of joints and
//! steps it forward by one control period at a time. A new target replans the group from its current state with
//! the pure-Rust port of Ruckig ([`rsruckig`]): a time-optimal, jerk-limited profile per joint, synchronised so that
//! every joint of the group arrives at the same time, which respects the position, velocity, acceleration and jerk
//! limits of every joint. Replanning happens only when a target changes; stepping along an unchanged plan samples
//! closed-form polynomials.
//!
//! Tracking bound: [`TrajectoryGenerator::track`] plans with a share of the acceleration limit
//! ([`TRACK_ACC_FRACTION`] by default) and a jerk limit that ramps that acceleration up over no less than
//! [`TRACK_RAMP_S`] (the input period of a 100 Hz glove). Ruckig's profiles always run at the jerk limit, so with a
//! robot's full limits a tracking plan of a Panda (jerk 3750-10000 rad/s³) reaches its acceleration limit within
//! a millisecond and every replan is bang-bang in acceleration, following the IK's jitter at full acceleration.
//! Joints whose jerk limit needs that long anyway to reach their acceleration limit (the iiwa14's and the paper
//! arm's) keep their full limits. A target further from the joint than it travels in [`JUMP_HORIZONS`] tracking
//! horizons at full speed is a jump, not tracking: that plan, and every stop, uses the full limits.
//!
//! Safety: every target is clamped into the position limits; every plan is checked before it is accepted (its
//! position extrema, including the braking distance from the current velocity, lie inside the limits); a plan
//! that fails the check is refused, and the generator keeps following its previous plan, which already ends at
//! rest inside the limits. So the state is always one that can still stop inside the limits.
//!
//! Serialisation: the state, the current plan's start state, target and step count are plain data; the Ruckig
//! trajectory itself is recomputed from them after deserialisation (the computation is deterministic, so a
//! restored generator continues bit for bit as the original would have).

use rsruckig::prelude::*;
use serde::{Deserialize, Serialize};

use crate::limits::{JointLimits, LimitsError};

/// How far inside the position limits targets and plans are kept, rad, so that rounding in the polynomials can
/// never leave the limits.
pub const POSITION_MARGIN_RAD: f64 = 1e-7;

/// The default share of each joint's acceleration limit that a tracking plan ([`TrajectoryGenerator::track`])
/// uses; the rest is the reserve of stops and of catching up after a jump.
pub const TRACK_ACC_FRACTION: f64 = 0.85;

/// The default shortest time in which a tracking plan may ramp a joint's acceleration from zero to its tracking
/// bound, s: the jerk limit of tracking plans is at most `TRACK_ACC_FRACTION · max_acc / TRACK_RAMP_S`.
pub const TRACK_RAMP_S: f64 = 0.01;

/// A tracking target further from a joint than it travels in this many tracking horizons at its velocity limit is
/// a jump: [`TrajectoryGenerator::track`] catches up with the full limits.
pub const JUMP_HORIZONS: f64 = 2.0;

/// The kinematic state of a group of joints: one entry per joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Positions, rad.
    pub pos: Vec<f64>,
    /// Velocities, rad/s.
    pub vel: Vec<f64>,
    /// Accelerations, rad/s².
    pub acc: Vec<f64>,
}

impl JointState {
    /// A state at rest at `pos` (rad).
    pub fn at_rest(pos: &[f64]) -> JointState {
        JointState { pos: pos.to_vec(), vel: vec![0.0; pos.len()], acc: vec![0.0; pos.len()] }
    }

    /// Makes this state a copy of `other`, reusing its buffers (no allocation for equal lengths).
    pub fn copy_from(&mut self, other: &JointState) {
        self.pos.clone_from(&other.pos);
        self.vel.clone_from(&other.vel);
        self.acc.clone_from(&other.acc);
    }

    /// Whether every velocity and acceleration is exactly zero.
    pub fn is_at_rest(&self) -> bool {
        self.vel.iter().chain(self.acc.iter()).all(|v| *v == 0.0)
    }
}

/// How the joints of a group are synchronised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Synchronisation {
    /// Every joint of the group reaches its target at the same time (Ruckig's time synchronisation).
    #[default]
    Time,
    /// Every joint moves time-optimally on its own (cheaper to plan).
    Independent,
}

/// What the current plan does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PlanKind {
    /// Reach the target position and come to rest there.
    Reach,
    /// Come to rest as fast as the limits allow, wherever that is.
    Stop,
}

/// Counters of a generator, since it was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct TrajectoryStats {
    /// Plans accepted.
    pub n_plans: u64,
    /// Plans refused (the planner failed or its plan would leave the limits); the previous plan went on.
    pub n_refused_plans: u64,
    /// Targets that had at least one joint outside its position limits and were clamped.
    pub n_clamped_targets: u64,
}

/// What [`TrajectoryGenerator::set_target`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TargetOutcome {
    /// At least one joint of the target was outside its limits (or not finite) and was clamped (or held).
    pub clamped: bool,
    /// A new plan was made and accepted.
    pub replanned: bool,
    /// A new plan was needed but refused; the previous plan goes on.
    pub refused: bool,
}

/// Why a generator cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TrajectoryError {
    #[error("control period must be finite and positive, got {0} s")]
    BadPeriod(f64),
    #[error("limits of joint {joint}: {source}")]
    BadLimits { joint: usize, source: LimitsError },
    #[error("expected {expected} initial positions, got {got}")]
    WrongLength { expected: usize, got: usize },
    #[error("initial position of joint {joint} is not finite")]
    NotFinite { joint: usize },
    #[error("a group needs at least one joint")]
    Empty,
}

/// The record of the plan being followed: enough to recompute it exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Plan {
    kind: PlanKind,
    start: JointState,
    target: Vec<f64>,
    /// The velocity at the target, rad/s (zero to stop there).
    target_vel: Vec<f64>,
    /// The plan's minimum duration, s (0: none).
    min_duration_s: f64,
    /// The plan's limits, when it does not use the full ones (a tracking plan).
    #[serde(default)]
    bound: Option<Bound>,
    /// Whether Ruckig was given the position limits (see [`Request::position_limits`]).
    #[serde(default = "yes")]
    position_limits: bool,
    /// Control periods stepped along this plan.
    n_steps: u64,
}

impl Plan {
    /// Makes this record a copy of `other`, reusing its buffers.
    fn copy_from(&mut self, other: &Plan) {
        self.kind = other.kind;
        self.start.copy_from(&other.start);
        self.target.clone_from(&other.target);
        self.target_vel.clone_from(&other.target_vel);
        self.min_duration_s = other.min_duration_s;
        self.bound = other.bound;
        self.position_limits = other.position_limits;
        self.n_steps = other.n_steps;
    }
}

/// Makes `dst` sample exactly as `src` does, reusing its buffers: its profiles, section end times, duration and
/// per-joint minimum durations. (Its position-extrema cache is not copied: `Trajectory::get_position_extrema`
/// recomputes it on every call.)
fn copy_trajectory(dst: &mut Trajectory<0>, src: &Trajectory<0>) {
    dst.profiles.truncate(src.profiles.len());
    for (d, s) in dst.profiles.iter_mut().zip(&src.profiles) {
        d.copy_from(s);
    }
    let n = dst.profiles.len();
    dst.profiles.extend(src.profiles[n..].iter().cloned());
    dst.cumulative_times.clone_from(&src.cumulative_times);
    dst.duration = src.duration;
    dst.independent_min_durations.copy_from(&src.independent_min_durations);
}

/// Reduced limits of a plan: a share of every joint's acceleration limit, and a jerk limit that takes at least
/// `ramp_s` to reach that acceleration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Bound {
    /// The share of the acceleration limit, in (0, 1].
    acc_fraction: f64,
    /// The shortest time from zero to the reduced acceleration, s (positive).
    ramp_s: f64,
}

impl Bound {
    /// The acceleration (rad/s²) and jerk (rad/s³) limits of joint `l` under the bound `b` (`None`: the full ones).
    /// A joint whose jerk limit takes `ramp_s` or longer to reach its acceleration limit (the iiwa14's and the
    /// paper arm's 100 rad/s³ against 10 rad/s²) cannot plan bang-bang within `ramp_s`: it keeps its full limits.
    fn limits(b: Option<Bound>, l: &JointLimits) -> (f64, f64) {
        match b {
            Some(b) if l.max_jerk * b.ramp_s > l.max_acc => {
                let acc = b.acc_fraction * l.max_acc;
                (acc, l.max_jerk.min(acc / b.ramp_s))
            }
            _ => (l.max_acc, l.max_jerk),
        }
    }
}

/// A jerk-limited online trajectory generator for one group of joints, stepped at a fixed control period.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrajectoryGenerator {
    period_s: f64,
    limits: Vec<JointLimits>,
    sync: Synchronisation,
    /// How long a plan that ends at a non-zero velocity goes on at that velocity before it stops, s.
    coast_s: f64,
    /// The share of the acceleration limits that tracking plans use, in (0, 1].
    #[serde(default = "default_track_acc_fraction")]
    track_acc_fraction: f64,
    /// The shortest ramp of a tracking plan's acceleration to its bound, s (positive).
    #[serde(default = "default_track_ramp_s")]
    track_ramp_s: f64,
    state: JointState,
    /// The last target asked for, after clamping, rad.
    target: Vec<f64>,
    /// The velocity asked for at the target, after limiting, rad/s.
    target_vel: Vec<f64>,
    plan: Option<Plan>,
    stats: TrajectoryStats,
    /// Scratch space of [`TrajectoryGenerator::track`] (no allocation per call).
    #[serde(skip)]
    scratch_target: Vec<f64>,
    #[serde(skip)]
    engine: Engine,
}

/// Ruckig's working objects. They are not serialised or cloned: they are rebuilt from the plan record.
#[derive(Debug, Default)]
struct Engine(Option<Box<EngineInner>>);

impl Clone for Engine {
    fn clone(&self) -> Engine {
        Engine(None)
    }
}

#[derive(Debug, Clone)]
struct EngineInner {
    otg: Ruckig<0, ThrowErrorHandler>,
    input: InputParameter<0>,
    /// The trajectory of the current plan (meaningful only when a plan is set and `synced`).
    traj: Trajectory<0>,
    scratch: Trajectory<0>,
    pos: DataArrayOrVec<f64, 0>,
    vel: DataArrayOrVec<f64, 0>,
    acc: DataArrayOrVec<f64, 0>,
    /// Whether `traj` is the trajectory of the current plan.
    synced: bool,
    /// The position limits less the margin (min, max), rad, while `input` plans without them.
    stashed_position_limits: (Option<DataArrayOrVec<f64, 0>>, Option<DataArrayOrVec<f64, 0>>),
}

impl EngineInner {
    /// Samples the current plan's trajectory at `t` (s from its start) into `pos`, `vel`, `acc`; returns the
    /// trajectory's duration, s.
    fn sample(&mut self, t: f64) -> f64 {
        self.traj.at_time(
            t,
            &mut Some(&mut self.pos),
            &mut Some(&mut self.vel),
            &mut Some(&mut self.acc),
            &mut None,
            &mut None,
        );
        self.traj.get_duration()
    }

    /// Writes the last sample as a state: positions clamped into `limits` (the plan was checked to stay inside
    /// them; the clamp only removes rounding at the bounds), velocity and acceleration 0 when `rest`.
    fn write(&self, limits: &[JointLimits], rest: bool, pos: &mut [f64], vel: &mut [f64], acc: &mut [f64]) {
        for (idx, l) in limits.iter().enumerate() {
            pos[idx] = self.pos[idx].clamp(l.min, l.max);
            vel[idx] = if rest { 0.0 } else { self.vel[idx] };
            acc[idx] = if rest { 0.0 } else { self.acc[idx] };
        }
    }
}

impl TrajectoryGenerator {
    /// A generator at rest at `initial` (rad, clamped into the limits), stepped every `period_s` (s).
    pub fn new(
        period_s: f64,
        limits: Vec<JointLimits>,
        sync: Synchronisation,
        initial: &[f64],
    ) -> Result<TrajectoryGenerator, TrajectoryError> {
        if !(period_s.is_finite() && period_s > 0.0) {
            return Err(TrajectoryError::BadPeriod(period_s));
        }
        if limits.is_empty() {
            return Err(TrajectoryError::Empty);
        }
        for (joint, l) in limits.iter().enumerate() {
            l.validate().map_err(|source| TrajectoryError::BadLimits { joint, source })?;
        }
        if initial.len() != limits.len() {
            return Err(TrajectoryError::WrongLength { expected: limits.len(), got: initial.len() });
        }
        if let Some(joint) = initial.iter().position(|q| !q.is_finite()) {
            return Err(TrajectoryError::NotFinite { joint });
        }
        let start: Vec<f64> = initial.iter().zip(&limits).map(|(q, l)| clamp_inside(l, *q)).collect();
        Ok(TrajectoryGenerator {
            period_s,
            limits,
            sync,
            coast_s: 0.0,
            track_acc_fraction: TRACK_ACC_FRACTION,
            track_ramp_s: TRACK_RAMP_S,
            state: JointState::at_rest(&start),
            target_vel: vec![0.0; start.len()],
            target: start,
            plan: None,
            stats: TrajectoryStats::default(),
            scratch_target: Vec::new(),
            engine: Engine(None),
        })
    }

    /// Sets how long a plan that ends at a non-zero target velocity goes on at that velocity before the group
    /// stops, s (default 0; negative or non-finite values count as 0). Set it to about the input period, so that
    /// the motion flows from one target to the next; velocities are limited so that the stop after coasting
    /// still stays inside the limits.
    pub fn set_coast_s(&mut self, coast_s: f64) {
        self.coast_s = if coast_s.is_finite() { coast_s.max(0.0) } else { 0.0 };
    }

    /// Sets the tracking bound of [`TrajectoryGenerator::track`]: the share of every joint's acceleration limit
    /// its plans use (default [`TRACK_ACC_FRACTION`]; values outside (0, 1] or not finite count as 1, the full
    /// limits) and the shortest time in which they ramp a joint's acceleration to that share, s (default
    /// [`TRACK_RAMP_S`]; values not finite or not positive count as the default).
    pub fn set_track_bound(&mut self, acc_fraction: f64, ramp_s: f64) {
        self.track_acc_fraction =
            if acc_fraction.is_finite() && acc_fraction > 0.0 && acc_fraction <= 1.0 { acc_fraction } else { 1.0 };
        self.track_ramp_s = if ramp_s.is_finite() && ramp_s > 0.0 { ramp_s } else { TRACK_RAMP_S };
    }

    /// The number of joints.
    pub fn n_joints(&self) -> usize {
        self.limits.len()
    }

    /// The control period, s.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// The limits of every joint.
    pub fn limits(&self) -> &[JointLimits] {
        &self.limits
    }

    /// The current state.
    pub fn state(&self) -> &JointState {
        &self.state
    }

    /// The last target asked for, after clamping into the limits, rad.
    pub fn target(&self) -> &[f64] {
        &self.target
    }

    /// What the plan being followed does, or `None` at rest.
    pub fn plan_kind(&self) -> Option<PlanKind> {
        self.plan.as_ref().map(|p| p.kind)
    }

    /// Makes this generator an exact copy of `other`, including the current plan's trajectory (no recomputation
    /// of it): a scratch copy to try a plan on, or to step ahead without moving `other`.
    ///
    /// Allocates nothing when `self` was copied from a generator of the same joints before (the guard's probe and
    /// simulation copies): every buffer is overwritten in place. Only what determines the copy's future rows is
    /// copied: the state, targets, plan record, counters and the plan's trajectory; Ruckig's calculator, request
    /// and scratch trajectory are working storage that every plan overwrites (a plan depends on its request only,
    /// see `compute`), so they stay `self`'s own.
    pub fn copy_from(&mut self, other: &TrajectoryGenerator) {
        let same_engine = self.limits == other.limits && self.period_s == other.period_s;
        self.period_s = other.period_s;
        self.limits.clone_from(&other.limits);
        self.sync = other.sync;
        self.coast_s = other.coast_s;
        self.track_acc_fraction = other.track_acc_fraction;
        self.track_ramp_s = other.track_ramp_s;
        self.state.copy_from(&other.state);
        self.target.clone_from(&other.target);
        self.target_vel.clone_from(&other.target_vel);
        match (&mut self.plan, &other.plan) {
            (Some(mine), Some(theirs)) => mine.copy_from(theirs),
            (mine, theirs) => mine.clone_from(theirs),
        }
        self.stats = other.stats;
        match (self.engine.0.as_deref_mut(), other.engine.0.as_deref()) {
            (Some(mine), Some(theirs)) if same_engine => {
                copy_trajectory(&mut mine.traj, &theirs.traj);
                mine.synced = theirs.synced;
            }
            // No trajectory to copy: the copy recomputes the plan's when it steps (as after a deserialisation).
            (Some(mine), None) if same_engine => mine.synced = false,
            // Built once per copy target (or again should the joints' limits change).
            (_, theirs) => self.engine = Engine(theirs.map(|inner| Box::new(inner.clone()))),
        }
    }

    /// Counters since the generator was made.
    pub fn stats(&self) -> TrajectoryStats {
        self.stats
    }

    /// Asks the group to move to `target` (rad) and stop there.
    ///
    /// Each joint's target is clamped into its limits; a non-finite value holds that joint's previous target.
    /// Plans only when the (clamped) target differs from the one being followed.
    pub fn set_target(&mut self, target: &[f64]) -> TargetOutcome {
        self.set_target_with_velocity(target, &[])
    }

    /// Asks the group to pass through `target` (rad) with velocity `vel` (rad/s; an empty slice or a missing or
    /// non-finite entry means zero), and to go on at that velocity until the next target, for at most one more
    /// plan: when a plan ends at a non-zero velocity and no new target came, the group stops.
    ///
    /// Each velocity is limited to the joint's velocity limit and to what can still stop inside the position
    /// limits from the target (the braking distance `v²/(2·a_max) + v·a_max/(2·j_max)` plus one control period
    /// of travel, an upper bound of the jerk-limited stopping distance).
    pub fn set_target_with_velocity(&mut self, target: &[f64], vel: &[f64]) -> TargetOutcome {
        self.set_target_inner(target, vel, 0.0, None)
    }

    /// Follows a target that moves at constant velocity from now on: `pos + vel·τ` after τ seconds (rad, rad/s),
    /// as the next input (arriving about `horizon_s` from now) will tell.
    ///
    /// Plans to meet the moving target `horizon_s` from now (a plan of that minimum duration towards
    /// `pos + vel·horizon_s`, arriving with `vel`); when the limits need longer, the meeting point moves further
    /// ahead to the duration they need, up to three plans. A group on track thus moves at constant velocity, and
    /// one that lags catches up as fast as its limits allow, without first moving backwards to build up speed.
    /// Targets and velocities are clamped and limited as by [`TrajectoryGenerator::set_target_with_velocity`].
    ///
    /// The plans use the tracking bound (a share of the acceleration limits, and a jerk limit that reaches it in no
    /// less than a ramp time; see [`TrajectoryGenerator::set_track_bound`]), unless a joint's target is further
    /// away than the joint travels in [`JUMP_HORIZONS`] × `horizon_s` at its velocity limit (a jump: catching up
    /// uses the full limits) or the bounded plan is refused.
    pub fn track(&mut self, pos: &[f64], vel: &[f64], horizon_s: f64) -> TargetOutcome {
        let horizon_s = if horizon_s.is_finite() { horizon_s.max(self.period_s) } else { self.period_s };
        let mut meet_s = horizon_s;
        let mut predicted = std::mem::take(&mut self.scratch_target);
        let mut outcome = TargetOutcome { clamped: false, replanned: false, refused: false };
        let jump = self.limits.iter().enumerate().any(|(idx, l)| {
            let q = pos.get(idx).copied().unwrap_or(f64::NAN) + vel.get(idx).copied().unwrap_or(0.0) * horizon_s;
            // A non-finite target holds the joint's previous target (see `set_target_inner`): not a jump.
            q.is_finite() && (clamp_inside(l, q) - self.state.pos[idx]).abs() > JUMP_HORIZONS * l.max_vel * horizon_s
        });
        let mut bound = (!jump && self.track_acc_fraction < 1.0)
            .then_some(Bound { acc_fraction: self.track_acc_fraction, ramp_s: self.track_ramp_s });
        for _ in 0..3 {
            predicted.clear();
            predicted.extend(pos.iter().enumerate().map(|(idx, q)| q + vel.get(idx).copied().unwrap_or(0.0) * meet_s));
            let mut res = self.set_target_inner(&predicted, vel, meet_s, bound);
            if res.refused && bound.is_some() {
                // The bounded plan was refused: the full limits may still find one.
                bound = None;
                res = self.set_target_inner(&predicted, vel, meet_s, bound);
            }
            outcome.clamped |= res.clamped;
            outcome.replanned |= res.replanned;
            outcome.refused = res.refused;
            let Some(duration) = self.plan_duration_s() else { break };
            if !res.replanned || duration <= meet_s + self.period_s {
                break;
            }
            meet_s = duration;
        }
        self.scratch_target = predicted;
        outcome
    }

    /// The duration of the plan being followed, s, or `None` at rest.
    pub fn plan_duration_s(&self) -> Option<f64> {
        self.plan.as_ref()?;
        self.engine.0.as_ref().filter(|inner| inner.synced).map(|inner| inner.traj.get_duration())
    }

    fn set_target_inner(
        &mut self,
        target: &[f64],
        vel: &[f64],
        min_duration_s: f64,
        bound: Option<Bound>,
    ) -> TargetOutcome {
        debug_assert_eq!(target.len(), self.n_joints());
        let mut clamped = false;
        let mut changed = false;
        for (idx, l) in self.limits.iter().enumerate() {
            let raw = target.get(idx).copied().unwrap_or(f64::NAN);
            let q = if raw.is_finite() {
                let q = clamp_inside(l, raw);
                clamped |= q != raw;
                q
            } else {
                clamped = true;
                self.target[idx]
            };
            let v_raw = vel.get(idx).copied().filter(|v| v.is_finite()).unwrap_or(0.0);
            let v = limit_velocity(l, q, v_raw, self.period_s + self.coast_s);
            changed |= q != self.target[idx] || v != self.target_vel[idx];
            self.target[idx] = q;
            self.target_vel[idx] = v;
        }
        if clamped {
            self.stats.n_clamped_targets += 1;
        }
        let following_target = match &self.plan {
            Some(plan) => {
                plan.kind == PlanKind::Reach && plan.target == self.target && plan.target_vel == self.target_vel
            }
            None => {
                self.state.is_at_rest() && self.state.pos == self.target && self.target_vel.iter().all(|v| *v == 0.0)
            }
        };
        if !changed && following_target {
            return TargetOutcome { clamped, replanned: false, refused: false };
        }
        let target = std::mem::take(&mut self.target);
        let target_vel = std::mem::take(&mut self.target_vel);
        let accepted = self.plan(PlanKind::Reach, &target, &target_vel, min_duration_s, bound);
        self.target = target;
        self.target_vel = target_vel;
        TargetOutcome { clamped, replanned: accepted, refused: !accepted }
    }

    /// Brings the group to rest as fast as its limits allow, inside its position limits.
    ///
    /// Returns whether a stopping plan was accepted; when it is refused, the group goes on with its previous
    /// plan, which also ends at rest inside the limits. The target becomes the position where the group stops.
    pub fn stop(&mut self) -> bool {
        if self.plan.is_none() || self.plan_kind() == Some(PlanKind::Stop) {
            return true;
        }
        let target = self.state.pos.clone();
        let zero = vec![0.0; target.len()];
        let accepted = self.plan(PlanKind::Stop, &target, &zero, 0.0, None);
        if accepted {
            // The final position of the stopping plan is where the group will rest.
            if let Some(inner) = self.engine.0.as_mut() {
                let duration = inner.traj.get_duration();
                inner.traj.at_time(duration, &mut Some(&mut inner.pos), &mut None, &mut None, &mut None, &mut None);
                for (idx, l) in self.limits.iter().enumerate() {
                    self.target[idx] = clamp_inside(l, inner.pos[idx]);
                    self.target_vel[idx] = 0.0;
                }
            }
        }
        accepted
    }

    /// Steps one control period forward and returns the new state.
    pub fn step(&mut self) -> &JointState {
        self.ensure_engine();
        let Some(plan) = self.plan.as_mut() else {
            return &self.state;
        };
        let inner = self.engine.0.as_mut().expect("the engine was just built");
        plan.n_steps += 1;
        let t = plan.n_steps as f64 * self.period_s;
        let duration = inner.sample(t);
        let finished = t >= duration;
        let at_rest = plan.target_vel.iter().all(|v| *v == 0.0);
        inner.write(&self.limits, finished && at_rest, &mut self.state.pos, &mut self.state.vel, &mut self.state.acc);
        if finished && at_rest {
            self.plan = None;
        } else if finished && t >= duration + self.coast_s {
            // The plan passed its target at speed and no new target came while coasting: stop.
            self.stop();
        }
        &self.state
    }

    /// The state the next [`TrajectoryGenerator::step`] will return, written into `pos`, `vel`, `acc` (rad, rad/s,
    /// rad/s²; one entry per joint), without stepping. Allocates nothing once the engine is built.
    pub fn peek_next(&mut self, pos: &mut [f64], vel: &mut [f64], acc: &mut [f64]) {
        self.peek_ahead(1, pos, vel, acc);
    }

    /// The planned state `ahead` control periods from now (1: the next [`TrajectoryGenerator::step`]), written
    /// into `pos`, `vel`, `acc` (rad, rad/s, rad/s²), without stepping: the current plan sampled ahead, as if no
    /// new target came. Past the plan's end it holds the plan's final state (a tracking plan's coast and stop are
    /// not previewed). Allocates nothing once the engine is built.
    pub fn peek_ahead(&mut self, ahead: u64, pos: &mut [f64], vel: &mut [f64], acc: &mut [f64]) {
        self.ensure_engine();
        let n = self.limits.len();
        let Some(plan) = self.plan.as_ref() else {
            pos[..n].copy_from_slice(&self.state.pos);
            vel[..n].copy_from_slice(&self.state.vel);
            acc[..n].copy_from_slice(&self.state.acc);
            return;
        };
        let inner = self.engine.0.as_mut().expect("the engine was just built");
        let t = (plan.n_steps + ahead) as f64 * self.period_s;
        let rest = t >= inner.sample(t) && plan.target_vel.iter().all(|v| *v == 0.0);
        inner.write(&self.limits, rest, pos, vel, acc);
    }

    /// Builds Ruckig's objects if needed, and recomputes the current plan's trajectory (after a clone or a
    /// deserialisation).
    fn ensure_engine(&mut self) {
        let n = self.limits.len();
        let inner = self.engine.0.get_or_insert_with(|| {
            let mut input = InputParameter::<0>::new(Some(n));
            for (idx, l) in self.limits.iter().enumerate() {
                input.max_velocity[idx] = l.max_vel;
                input.max_acceleration[idx] = l.max_acc;
                input.max_jerk[idx] = l.max_jerk;
            }
            let mut min_position = DataArrayOrVec::new(Some(n), 0.0);
            let mut max_position = DataArrayOrVec::new(Some(n), 0.0);
            for (idx, l) in self.limits.iter().enumerate() {
                min_position[idx] = l.min + margin(l);
                max_position[idx] = l.max - margin(l);
            }
            input.min_position = Some(min_position);
            input.max_position = Some(max_position);
            Box::new(EngineInner {
                otg: Ruckig::<0, ThrowErrorHandler>::new(Some(n), self.period_s),
                input,
                traj: Trajectory::new(Some(n)),
                scratch: Trajectory::new(Some(n)),
                pos: DataArrayOrVec::new(Some(n), 0.0),
                vel: DataArrayOrVec::new(Some(n), 0.0),
                acc: DataArrayOrVec::new(Some(n), 0.0),
                synced: false,
                stashed_position_limits: (None, None),
            })
        });
        if inner.synced {
            return;
        }
        inner.synced = true;
        let Some(plan) = &self.plan else {
            return;
        };
        let request = Request {
            kind: plan.kind,
            start: &plan.start,
            target: &plan.target,
            target_vel: &plan.target_vel,
            min_duration_s: plan.min_duration_s,
            bound: plan.bound,
            position_limits: plan.position_limits,
        };
        if !compute(inner, &self.limits, self.sync, &request) {
            // Cannot happen for a plan that was accepted before (the computation is deterministic); should it
            // anyway, hold still rather than follow nothing.
            self.state.vel.iter_mut().for_each(|v| *v = 0.0);
            self.state.acc.iter_mut().for_each(|a| *a = 0.0);
            self.plan = None;
            return;
        }
        std::mem::swap(&mut inner.traj, &mut inner.scratch);
    }

    /// Plans from the current state; returns whether the plan was accepted.
    fn plan(
        &mut self,
        kind: PlanKind,
        target: &[f64],
        target_vel: &[f64],
        min_duration_s: f64,
        bound: Option<Bound>,
    ) -> bool {
        self.ensure_engine();
        let inner = self.engine.0.as_mut().expect("the engine was just built");
        // Ruckig's own position limits cost about a tenth of a plan and matter only near the limits: a plan is
        // first made without them (the check below refuses one that leaves the limits) and then with them. A stop
        // always has them (they cap its target velocity).
        let mut request = Request {
            kind,
            start: &self.state,
            target,
            target_vel,
            min_duration_s,
            bound,
            position_limits: kind == PlanKind::Stop,
        };
        let mut accepted = compute(inner, &self.limits, self.sync, &request);
        if !accepted {
            // The other way round: a reach first planned without Ruckig's position limits tries with them; a stop
            // that Ruckig's position-limit repair refused (it does so for some states far from any limit, e.g. the
            // elbow of `ar601` braking from 2e-4 rad/s at 1.64 rad), the time-optimal brake without them. `compute`
            // checks either against the limits with its own extrema, so nothing refused before is let through
            // unchecked; a refused stop would leave the group on its previous plan, coasting (trying again every
            // period).
            request.position_limits = !request.position_limits;
            accepted = compute(inner, &self.limits, self.sync, &request);
        }
        if !accepted {
            self.stats.n_refused_plans += 1;
            return false;
        }
        let position_limits = request.position_limits;
        std::mem::swap(&mut inner.traj, &mut inner.scratch);
        match &mut self.plan {
            Some(plan) => {
                plan.kind = kind;
                plan.start.clone_from(&self.state);
                plan.target.clear();
                plan.target.extend_from_slice(target);
                plan.target_vel.clear();
                plan.target_vel.extend_from_slice(target_vel);
                plan.min_duration_s = min_duration_s;
                plan.bound = bound;
                plan.position_limits = position_limits;
                plan.n_steps = 0;
            }
            None => {
                self.plan = Some(Plan {
                    kind,
                    start: self.state.clone(),
                    target: target.to_vec(),
                    target_vel: target_vel.to_vec(),
                    min_duration_s,
                    bound,
                    position_limits,
                    n_steps: 0,
                })
            }
        }
        self.stats.n_plans += 1;
        true
    }
}

/// What to plan: from `start` to `target` (rad) at `target_vel` (rad/s), in at least `min_duration_s` (s).
struct Request<'a> {
    kind: PlanKind,
    start: &'a JointState,
    target: &'a [f64],
    target_vel: &'a [f64],
    min_duration_s: f64,
    /// Reduced limits (a tracking plan), or `None` for the full limits.
    bound: Option<Bound>,
    /// Whether Ruckig plans with the position limits (less the margin); without them it may return a plan that
    /// leaves them, which the check refuses.
    position_limits: bool,
}

/// Computes a plan into `inner.scratch` and checks it; returns whether it is usable.
fn compute(inner: &mut EngineInner, limits: &[JointLimits], sync: Synchronisation, request: &Request<'_>) -> bool {
    let Request { kind, start, target, target_vel, min_duration_s, bound, position_limits } = *request;
    let input = &mut inner.input;
    // Move the position limits into or out of the input (no allocation).
    let stash = &mut inner.stashed_position_limits;
    if position_limits != input.min_position.is_some() {
        std::mem::swap(&mut input.min_position, &mut stash.0);
        std::mem::swap(&mut input.max_position, &mut stash.1);
    }
    for (idx, l) in limits.iter().enumerate() {
        (input.max_acceleration[idx], input.max_jerk[idx]) = Bound::limits(bound, l);
    }
    for (idx, q) in target.iter().enumerate().take(limits.len()) {
        input.current_position[idx] = start.pos[idx];
        input.current_velocity[idx] = start.vel[idx];
        input.current_acceleration[idx] = start.acc[idx];
        input.target_position[idx] = *q;
        input.target_velocity[idx] = if kind == PlanKind::Reach { target_vel[idx] } else { 0.0 };
        input.target_acceleration[idx] = 0.0;
    }
    input.control_interface = match kind {
        PlanKind::Reach => ControlInterface::Position,
        PlanKind::Stop => ControlInterface::Velocity,
    };
    input.minimum_duration = if min_duration_s > 0.0 { Some(min_duration_s) } else { None };
    // A stop is time-optimal per joint: every joint comes to rest as fast as it can.
    input.synchronization = match (kind, sync) {
        (PlanKind::Reach, Synchronisation::Time) => Synchronization::Time,
        _ => Synchronization::None,
    };
    // Ruckig reuses what the trajectory object held for some of a profile's fields (a velocity-interface stop
    // read a previous plan's brake segments): start every calculation from blank profiles, so that a plan depends
    // on its request only and a restored generator recomputes exactly the plan the original followed.
    for section in inner.scratch.profiles.iter_mut() {
        section.iter_mut().for_each(|p| *p = Profile::default());
    }
    match inner.otg.calculate(input, &mut inner.scratch) {
        Ok(RuckigResult::Working) => {}
        _ => return false,
    }
    let duration = inner.scratch.get_duration();
    if !duration.is_finite() {
        return false;
    }
    // Every segment of every joint's profile must respect the joint's limits (the planner's own result is checked
    // rather than trusted: a plan that breaks a limit is refused).
    let profiles = &inner.scratch.get_profiles()[0];
    for (idx, l) in limits.iter().enumerate() {
        let p = &profiles[idx];
        let segments_ok = (0..7).all(|i| p.t[i] <= 0.0 || within(p.j[i], l.max_jerk))
            && p.a.iter().all(|a| within(*a, l.max_acc))
            && p.v.iter().all(|v| within(*v, l.max_vel));
        let brake_ok =
            p.brake.duration <= 0.0 || (0..2).all(|i| p.brake.t[i] <= 0.0 || within(p.brake.j[i], l.max_jerk));
        if !(segments_ok && brake_ok) {
            return false;
        }
    }
    // The braking-distance check: the plan's position extrema (which include any overshoot caused by the
    // current velocity) must lie inside the limits; and so must the velocity inside every segment.
    limits.iter().enumerate().all(|(idx, l)| {
        let e = extrema(&profiles[idx]);
        e.finite && e.pos.0 >= l.min && e.pos.1 <= l.max && within(e.vel.0, l.max_vel) && within(e.vel.1, l.max_vel)
    })
}

/// The lowest and highest position (rad) and velocity (rad/s) of a profile.
struct Extrema {
    pos: (f64, f64),
    vel: (f64, f64),
    /// Every value and duration of the profile was finite.
    finite: bool,
}

/// The extrema of a profile: its brake pre-trajectory, its seven phases and its acceleration post-trajectory,
/// each segment's ends and the turning points inside it.
///
/// Computed here rather than by `Trajectory::get_position_extrema`, which looks for turning points only inside
/// segments of non-zero jerk and so misses one inside a segment of constant, non-zero acceleration (a plan that
/// brakes at a constant deceleration through zero velocity past a position limit); the profile's velocities are
/// given only at the ends of its segments, and a segment whose acceleration changes sign peaks in between (a
/// plan whose jerk limit is too low to stop the acceleration before the velocity limit).
fn extrema(p: &Profile) -> Extrema {
    let mut ext =
        Extrema { pos: (f64::INFINITY, f64::NEG_INFINITY), vel: (f64::INFINITY, f64::NEG_INFINITY), finite: true };
    let mut segment = |t: f64, p0: f64, v: f64, a: f64, j: f64| {
        if ![t, p0, v, a, j].iter().all(|x| x.is_finite()) {
            ext.finite = false;
            return;
        }
        if t <= 0.0 {
            return;
        }
        let at = |tau: f64| p0 + tau * (v + tau * (a / 2.0 + tau * j / 6.0));
        let vel_at = |tau: f64| v + tau * (a + tau * j / 2.0);
        let see = |range: &mut (f64, f64), q: f64| *range = (range.0.min(q), range.1.max(q));
        see(&mut ext.pos, p0);
        see(&mut ext.pos, at(t));
        see(&mut ext.vel, v);
        see(&mut ext.vel, vel_at(t));
        // Turning points of the position (v + a·τ + j·τ²/2 = 0) and of the velocity (a + j·τ = 0) inside.
        let inside = |tau: f64| tau > 0.0 && tau < t;
        if j != 0.0 {
            let d = a * a - 2.0 * j * v;
            if d >= 0.0 {
                let d = d.sqrt();
                for tau in [(-a - d) / j, (-a + d) / j] {
                    if inside(tau) {
                        see(&mut ext.pos, at(tau));
                    }
                }
            }
            if inside(-a / j) {
                see(&mut ext.vel, vel_at(-a / j));
            }
        } else if a != 0.0 && inside(-v / a) {
            see(&mut ext.pos, at(-v / a));
        }
    };
    for pre in [&p.brake, &p.accel] {
        if pre.duration > 0.0 {
            for i in 0..2 {
                segment(pre.t[i], pre.p[i], pre.v[i], pre.a[i], pre.j[i]);
            }
        }
    }
    for i in 0..7 {
        segment(p.t[i], p.p[i], p.v[i], p.a[i], p.j[i]);
    }
    // The end state (the phases above may all be empty).
    segment(f64::MIN_POSITIVE, p.p[7], p.v[7], 0.0, 0.0);
    ext
}

/// Whether `value` is finite and within `limit` in magnitude (with a relative tolerance of 1e-9 for rounding).
fn within(value: f64, limit: f64) -> bool {
    value.is_finite() && value.abs() <= limit * (1.0 + 1e-9)
}

/// The largest velocity not above `v` in magnitude (rad/s) from which a joint at `q` (rad) can still stop inside
/// its limits after travelling `dt` (s) more at that velocity, using the bound `v²/(2a) + v·a/(2j)` of the stopping
/// distance with jerk limit `j` and acceleration limit `a`.
fn limit_velocity(l: &JointLimits, q: f64, v: f64, dt: f64) -> f64 {
    if v == 0.0 {
        return 0.0;
    }
    let m = margin(l);
    let room = if v > 0.0 { l.max - m - q } else { q - (l.min + m) };
    let (a, j) = (l.max_acc, l.max_jerk);
    // Largest speed with speed²/(2a) + speed·(a/(2j) + dt) ≤ room: the positive root of the quadratic.
    let b = a / j + 2.0 * dt;
    let stoppable = if room <= 0.0 { 0.0 } else { 0.5 * (-a * b + ((a * b).powi(2) + 8.0 * a * room).sqrt()) };
    let speed = v.abs().min(l.max_vel * (1.0 - 1e-9)).min(stoppable.max(0.0));
    speed.copysign(v)
}

fn default_track_acc_fraction() -> f64 {
    TRACK_ACC_FRACTION
}

fn default_track_ramp_s() -> f64 {
    TRACK_RAMP_S
}

fn yes() -> bool {
    true
}

/// The margin kept inside the limits of `l`, rad.
fn margin(l: &JointLimits) -> f64 {
    POSITION_MARGIN_RAD.min(0.25 * (l.max - l.min))
}

/// `q` clamped into the limits of `l` less the margin.
pub(crate) fn clamp_inside(l: &JointLimits, q: f64) -> f64 {
    let m = margin(l);
    if q.is_nan() { l.mid() } else { q.clamp(l.min + m, l.max - m) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Robot;

    /// What tracking a jittery, slowly moving target measured.
    struct Followed {
        /// Share of control periods with a joint at 99 % or more of its acceleration limit.
        at_acc_limit: f64,
        /// RMS over joints and periods of the distance to the noise-free target, rad.
        rms_rad: f64,
        /// The time shift of the noise-free target (0-50 ms) that minimises that RMS, s.
        lag_s: f64,
    }

    /// The Panda's arm follows what its IK gives on a near-still hand: a slow 0.5 Hz motion of 0.02 rad plus
    /// ±5 mrad of jitter at 100 Hz, with the velocity from the last two targets through a low-pass (0.2), tracked
    /// with the pipeline's horizon of three input periods.
    fn follow_jittery_target(acc_fraction: f64) -> Followed {
        let limits = Robot::preset("panda").unwrap().arm.limits().to_vec();
        let n = limits.len();
        let home = [0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8];
        let clean = |t: f64| -> Vec<f64> {
            (0..n).map(|j| home[j] + 0.02 * (std::f64::consts::TAU * 0.5 * t + j as f64).sin()).collect()
        };
        let mut g = TrajectoryGenerator::new(1e-3, limits.clone(), Synchronisation::Time, &clean(0.0)).unwrap();
        g.set_coast_s(0.015);
        g.set_track_bound(acc_fraction, TRACK_RAMP_S);
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut noise = move || {
            // xorshift64*: deterministic jitter in [-0.005, 0.005] rad.
            seed ^= seed >> 12;
            seed ^= seed << 25;
            seed ^= seed >> 27;
            let u = (seed.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64;
            0.01 * (u - 0.5)
        };
        let (mut last, mut vel) = (clean(0.0), vec![0.0; n]);
        let (mut n_rows, mut n_at_limit) = (0u64, 0u64);
        let mut track: Vec<(f64, Vec<f64>)> = Vec::new();
        for frame in 0..400 {
            let t = frame as f64 * 0.01;
            let q: Vec<f64> = clean(t).iter().map(|q| q + noise()).collect();
            for j in 0..n {
                vel[j] += 0.2 * ((q[j] - last[j]) / 0.01 - vel[j]);
            }
            last.clone_from(&q);
            g.track(&q, &vel, 0.03);
            for k in 1..=10 {
                let s = g.step();
                if frame >= 100 {
                    n_rows += 1;
                    n_at_limit += u64::from(s.acc.iter().zip(&limits).any(|(a, l)| a.abs() >= 0.99 * l.max_acc));
                    track.push((t + k as f64 * 1e-3, s.pos.clone()));
                }
            }
        }
        let rms_at = |lag: f64| {
            let sum: f64 = track
                .iter()
                .map(|(t, pos)| pos.iter().zip(clean(t - lag)).map(|(p, c)| (p - c).powi(2)).sum::<f64>())
                .sum();
            (sum / (track.len() * n) as f64).sqrt()
        };
        let (lag_s, _) = (0..=50)
            .map(|ms| (ms as f64 * 1e-3, rms_at(ms as f64 * 1e-3)))
            .fold((0.0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
        Followed { at_acc_limit: n_at_limit as f64 / n_rows as f64, rms_rad: rms_at(0.0), lag_s }
    }

    /// With the full limits every 10 ms tracking plan of the Panda (jerk 3750-10000 rad/s³) is bang-bang in
    /// acceleration; the tracking bound keeps every joint below its acceleration limit while the arm follows the
    /// motion as closely and with no more lag.
    #[test]
    fn tracking_bound_keeps_the_panda_off_its_acceleration_limits() {
        let full = follow_jittery_target(1.0);
        let bounded = follow_jittery_target(TRACK_ACC_FRACTION);
        eprintln!(
            "full limits: {:.1} % at the acceleration limit, {:.2} mrad RMS, lag {:.0} ms; tracking bound: {:.1} %, \
             {:.2} mrad, {:.0} ms",
            100.0 * full.at_acc_limit,
            1e3 * full.rms_rad,
            1e3 * full.lag_s,
            100.0 * bounded.at_acc_limit,
            1e3 * bounded.rms_rad,
            1e3 * bounded.lag_s
        );
        assert!(full.at_acc_limit > 0.2, "the full limits were expected to saturate: {}", full.at_acc_limit);
        assert!(bounded.at_acc_limit < 0.01, "{} of the periods at the acceleration limit", bounded.at_acc_limit);
        assert!(bounded.rms_rad < 1.2 * full.rms_rad, "{} rad RMS against {}", bounded.rms_rad, full.rms_rad);
        assert!(bounded.lag_s <= full.lag_s + 0.005, "lag {} s against {}", bounded.lag_s, full.lag_s);
    }

    /// A stop that Ruckig's position-limit repair refuses far from any limit (a state the bimanual benchmark's
    /// envelopes met: the paper elbow at 1.64 rad of 0..2.53 braking from 2e-4 rad/s) is planned without Ruckig's
    /// position limits, checked by our own extrema: accepted, at rest inside the limits. Before, the refused stop
    /// left the generator coasting on its old plan, a stop tried again (and refused) every period.
    #[test]
    fn a_stop_ruckig_refuses_far_from_the_limits_brakes_without_its_position_limits() {
        let limits = Robot::preset("paper").unwrap().arm.limits().to_vec();
        let pos =
            [-0.0026058319040956, -1.6909747148806542, -0.9112460889502505, 1.6413018741157812, 0.0098650622090281];
        let pos = [pos[0], pos[1], pos[2], pos[3], pos[4], 0.1045540851452133, 0.0415079834921429];
        let sign = [-1.0, -1.0, 1.0, 1.0, 1.0, -1.0, -1.0];
        let mut g = TrajectoryGenerator::new(1e-3, limits.clone(), Synchronisation::Time, &pos).unwrap();
        for (i, s) in sign.iter().enumerate() {
            g.state.vel[i] = 2e-4 * s;
            g.state.acc[i] = 0.2 * s;
        }
        let zero = vec![0.0; pos.len()];
        let start = g.state.clone();
        g.ensure_engine();
        let request = |position_limits: bool| Request {
            kind: PlanKind::Stop,
            start: &start,
            target: &pos,
            target_vel: &zero,
            min_duration_s: 0.0,
            bound: None,
            position_limits,
        };
        let inner = g.engine.0.as_mut().unwrap();
        assert!(!compute(inner, &limits, Synchronisation::Time, &request(true)), "Ruckig refuses it (the case)");
        assert!(compute(inner, &limits, Synchronisation::Time, &request(false)));
        assert!(g.plan(PlanKind::Stop, &pos, &zero, 0.0, None));
        let mut rows = 0;
        while g.plan_kind().is_some() && rows < 1000 {
            let s = g.step();
            assert!(s.pos.iter().zip(&limits).all(|(q, l)| *q >= l.min && *q <= l.max));
            rows += 1;
        }
        assert!(g.state().is_at_rest() && rows < 100, "{rows} rows");
        assert!(g.state().pos.iter().zip(&pos).all(|(a, b)| (a - b).abs() < 1e-3));
    }

    /// A copy made by [`TrajectoryGenerator::copy_from`] into a reused generator (one that was a copy of other
    /// generators, in other states, before) gives bit for bit the rows of the original, stepping along its plan
    /// and after new targets, tracking plans and stops; so does one copied from a generator whose engine was not
    /// built yet, and one rebuilt by a plain clone (which recomputes the plan).
    #[test]
    fn a_reused_copy_moves_exactly_as_the_original() {
        let limits = Robot::preset("panda").unwrap().arm.limits().to_vec();
        let n = limits.len();
        let home = [0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8];
        let make = || {
            let mut g = TrajectoryGenerator::new(1e-3, limits.clone(), Synchronisation::Time, &home).unwrap();
            g.set_coast_s(0.015);
            g
        };
        let target = |k: usize| -> Vec<f64> {
            (0..n).map(|j| home[j] + 0.3 * ((k * 7 + j) as f64 * 0.37).sin()).collect::<Vec<f64>>()
        };
        // Drives a generator through the step `k` of a deterministic script.
        let act = |g: &mut TrajectoryGenerator, k: usize| match k % 5 {
            0 => {
                g.set_target(&target(k));
            }
            1 => {
                g.track(&target(k), &vec![0.2; n], 0.03);
            }
            2 => {
                g.stop();
            }
            3 => {
                g.set_target_with_velocity(&target(k), &vec![-0.3; n]);
            }
            _ => {}
        };
        let same = |a: &TrajectoryGenerator, b: &TrajectoryGenerator, what: &str| {
            assert_eq!(a.state(), b.state(), "{what}");
            assert_eq!(a.target(), b.target(), "{what}");
            assert_eq!(a.plan_kind(), b.plan_kind(), "{what}");
            assert_eq!(a.stats(), b.stats(), "{what}");
        };
        let mut original = make();
        let mut probe = make();
        // A generator that never stepped has no engine: copying from it first exercises that case.
        probe.copy_from(&original);
        same(&probe, &original, "from an unbuilt engine");
        let mut other = make();
        for k in 0..40 {
            act(&mut original, k);
            act(&mut other, k + 3);
            for _ in 0..(k % 7) * 6 {
                original.step();
                other.step();
            }
            // The probe was last a copy of another generator (another plan, another state).
            probe.copy_from(&other);
            probe.copy_from(&original);
            let mut cloned = original.clone();
            let mut reference = original.clone();
            reference.copy_from(&original);
            for j in 0..25 {
                if j == 10 {
                    act(&mut reference, k + 1);
                    act(&mut probe, k + 1);
                    act(&mut cloned, k + 1);
                }
                reference.step();
                probe.step();
                cloned.step();
                same(&probe, &reference, &format!("script step {k}, row {j}"));
                same(&cloned, &reference, &format!("clone, script step {k}, row {j}"));
            }
        }
    }

    /// The preview `k` periods ahead is the state the generator reaches after `k` steps when no target comes,
    /// for a point-to-point plan and a tracking plan, inside the plan and past its end.
    #[test]
    fn peek_ahead_is_where_the_steps_go() {
        let limits = Robot::preset("iiwa14").unwrap().arm.limits().to_vec();
        let n = limits.len();
        let start = vec![0.1; n];
        for tracking in [false, true] {
            let mut g = TrajectoryGenerator::new(1e-3, limits.clone(), Synchronisation::Time, &start).unwrap();
            let target: Vec<f64> = (0..n).map(|j| 0.1 + 0.2 * (j as f64 + 1.0).sin()).collect();
            if tracking {
                g.track(&target, &vec![0.05; n], 0.03);
            } else {
                g.set_target(&target);
            }
            for _ in 0..7 {
                g.step();
            }
            let (mut pos, mut vel, mut acc) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            let ahead = [1u64, 5, 50];
            let previews: Vec<Vec<f64>> = ahead
                .iter()
                .map(|&k| {
                    g.peek_ahead(k, &mut pos, &mut vel, &mut acc);
                    pos.clone()
                })
                .collect();
            let mut stepped = g.clone();
            let mut k = 0;
            for (&want, preview) in ahead.iter().zip(&previews) {
                while k < want {
                    stepped.step();
                    k += 1;
                }
                for (a, b) in stepped.state().pos.iter().zip(preview) {
                    assert!((a - b).abs() < 1e-9, "tracking {tracking}, {want} ahead: {a} against {b}");
                }
            }
        }
    }
}

#[cfg(test)]
mod extrema_tests {
    use super::*;
    use crate::pipeline::invariants::{InvariantChecker, Tolerance};

    /// A joint running fast towards its upper limit is asked to track a target behind it: with the tracking
    /// bound's lower deceleration no plan can stop inside the limit, and Ruckig returns one that brakes at a
    /// constant deceleration through zero velocity beyond it (a turning point its own extrema miss). The check
    /// refuses it, the full limits stop in time, and every row keeps the invariants.
    #[test]
    fn a_bounded_plan_past_the_limit_is_refused() {
        let l = JointLimits { min: 0.0, max: 1.24, max_vel: 4.5, max_acc: 20.0, max_jerk: 5000.0 };
        let mut g = TrajectoryGenerator::new(1e-3, vec![l], Synchronisation::Time, &[0.2]).unwrap();
        let mut checker = InvariantChecker::new(vec![l], 1e-3, Tolerance::default());
        let mut t = 0.0;
        let mut run = |g: &mut TrajectoryGenerator, n: usize| {
            for _ in 0..n {
                t += 1e-3;
                let s = g.step();
                checker.check(t, &s.pos, &s.vel, &s.acc).unwrap();
            }
        };
        g.set_target_with_velocity(&[0.9], &[4.0]);
        run(&mut g, 1);
        while g.state().pos[0] < 0.85 {
            run(&mut g, 1);
        }
        let refused = g.stats().n_refused_plans;
        assert!(g.state().vel[0] > 3.0, "{:?}", g.state());
        g.track(&[0.8], &[0.0], 0.03);
        assert!(g.stats().n_refused_plans > refused, "the bounded plan should have been refused");
        run(&mut g, 2000);
        assert!(g.state().is_at_rest() && g.state().pos[0] <= l.max);
    }
}
