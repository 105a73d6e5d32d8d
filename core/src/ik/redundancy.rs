//! Redundancy resolution: how a 7-DOF arm uses the degree of freedom the hand pose leaves free.
//!
//! Every answer of the solver is a point on the target's self-motion manifold, and this module chooses the point
//! by one objective ([`RedundancyObjective`]), never by where the previous solve happened to land:
//! - **S-R-S chains** (the paper's arm, the iiwa): the free parameter is the arm angle ψ within the exact feasible
//!   arcs of the tracked branch ([`super::analytic`]); a change of ψ moves the elbow and never the tool.
//! - **The Panda's offset wrist**: the free parameter is joint 7 (the semi-analytic solver's parameter).
//! - **Other chains**: the numeric tracking step's null-space push away from the joint-limit margin (not the
//!   objective's gradient yet).
//!
//! Each tracking solve first finds the continuous answer (the one nearest the seed), then moves the free parameter
//! towards the objective's best value:
//! - **In a control loop** ([`SolverConfig::solve_period_s`](super::SolverConfig::solve_period_s) set): the
//!   parameter is a 1-D state (value, rate, acceleration) that follows a time-optimal jerk-limited profile
//!   (`profile_step`, Ruckig) towards the best value, one solve period per solve. The parameter's velocity,
//!   acceleration and jerk limits are the joints' budgets left after the tracking motion divided by how fast each
//!   joint moves with the parameter, so no joint's self-motion exceeds its share of its limits. With a still
//!   target the goal is the arc's global best, found once; the profile lands on it exactly and stops (the joints
//!   are then the closed form at (target, branch, best), bit for bit every solve: no creep).
//! - **Otherwise** (benchmarks, single solves): one `step_towards_best`, a Newton step on the objective along
//!   the parameter, at most [`SolverConfig::redundancy_rate_rad`](super::SolverConfig::redundancy_rate_rad), only
//!   if it improves the objective, and none below a deadband.
//!
//! So with a still target the parameter converges to the objective's best on its arc and stops there exactly; a
//! still target's resting configuration depends on the arc it is reached in, not on the path or the solve rate.
//! Anticipation comes from the joint-limit term: it falls steeply near a limit, so the best value moves away from
//! an arc's end before the end arrives.

use std::sync::Arc;

use crate::limits::JointLimits;

/// A collision clearance: the distance (m) of a configuration (joint values, rad) from the nearest obstacle; larger
/// is better. The safety work fills it; any `Fn(&[f64]) -> f64 + Send + Sync` is one.
pub trait Clearance: Send + Sync {
    /// The clearance of joint values `q` (rad), m.
    fn distance_m(&self, q: &[f64]) -> f64;
}

impl<F: Fn(&[f64]) -> f64 + Send + Sync> Clearance for F {
    fn distance_m(&self, q: &[f64]) -> f64 {
        self(q)
    }
}

/// Values of `1 − u²` below this count as this (the logarithm's floor).
const MIN_MARGIN: f64 = 1e-9;

/// |sin| of a singular joint below this counts as this.
const MIN_SIN: f64 = 1e-6;

/// Clearances above this add nothing more, m: far from every obstacle the other terms decide.
const CLEARANCE_CAP_M: f64 = 0.2;

/// The objective the free parameter maximises; larger is better. A weighted sum of:
/// - the joint-limit term, the mean over the joints of `ln(1 − u²)`, `u` the joint's position from the middle of
///   its range in half-ranges (−1 and 1 at the limits; so the term is 0 with every joint centred, smooth, and falls
///   steeply near a limit);
/// - the singularity term, the mean of `ln |sin θ|` over the closed-form singular angles (S-R-S: the shoulder's
///   and the wrist's middle joints in the spherical normal form, 0 at a singularity);
/// - the clearance term, `min(clearance, 0.2 m)` in m, when a [`Clearance`] is set;
/// - the reference-posture term, `−mean(((q − q_ref)/half-range)²)` (0 at the reference, dimensionless), when a
///   reference posture is set (the pipeline sets the calibration's reference configuration, so that a held hand
///   rests at one configuration near it, whatever the path there).
///
/// Clone is cheap (the clearance is shared), and the objective is `Send + Sync`, so a [`super::Solver`] holding one
/// can live in the pipeline and the FMU.
#[derive(Clone)]
pub struct RedundancyObjective {
    /// Weight of the joint-limit term (per unit of mean log margin).
    pub limits: f64,
    /// Weight of the singularity term (per unit of mean log |sin|).
    pub singularity: f64,
    /// Weight of the clearance term, per m.
    pub clearance_weight: f64,
    /// The collision clearance, when the safety layer provides one.
    pub clearance: Option<Arc<dyn Clearance>>,
    /// Weight of the reference-posture term (per unit of mean squared distance in half-ranges).
    pub reference_weight: f64,
    /// The reference posture, rad (one value per joint), when one is set.
    pub reference: Option<Arc<[f64]>>,
}

impl std::fmt::Debug for RedundancyObjective {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RedundancyObjective")
            .field("limits", &self.limits)
            .field("singularity", &self.singularity)
            .field("clearance_weight", &self.clearance_weight)
            .field("clearance", &self.clearance.as_ref().map(|_| "set"))
            .field("reference_weight", &self.reference_weight)
            .field("reference", &self.reference)
            .finish()
    }
}

impl Default for RedundancyObjective {
    /// Joint limits first, singularities a tenth as much (the feasible-paths benchmark: 0.1 holds the most rows on
    /// target of 0, 0.05, 0.1, 0.25 and 1 with the easy paths at 100 % on the paper arm), no clearance, no
    /// reference posture (its weight 1: as strong as the limit term near the middle of the ranges).
    fn default() -> Self {
        RedundancyObjective {
            limits: 1.0,
            singularity: 0.1,
            clearance_weight: 10.0,
            clearance: None,
            reference_weight: 1.0,
            reference: None,
        }
    }
}

impl RedundancyObjective {
    /// The objective of joint values `q` (rad) with joint limits `limits`; `singular_sin` are the |sin| of the
    /// chain's closed-form singular angles at `q` (empty when the chain has none). Always finite for finite input.
    pub fn value(&self, q: &[f64], limits: &[JointLimits], singular_sin: &[f64]) -> f64 {
        let mut v = 0.0;
        if self.limits != 0.0 {
            v += self.limits * limit_term(q, limits);
        }
        if self.singularity != 0.0 && !singular_sin.is_empty() {
            // One logarithm of the product (the factors are at least MIN_SIN each: no underflow).
            let p: f64 = singular_sin.iter().map(|s| s.abs().clamp(MIN_SIN, 1.0)).product();
            v += self.singularity * p.ln() / singular_sin.len() as f64;
        }
        if let Some(c) = &self.clearance
            && self.clearance_weight != 0.0
        {
            let d = c.distance_m(q);
            if d.is_finite() {
                v += self.clearance_weight * d.min(CLEARANCE_CAP_M);
            } else if d.is_nan() {
                v -= self.clearance_weight * CLEARANCE_CAP_M;
            } else {
                v += self.clearance_weight * CLEARANCE_CAP_M * d.signum();
            }
        }
        if let Some(r) = &self.reference
            && self.reference_weight != 0.0
        {
            v -= self.reference_weight * reference_term(q, r, limits);
        }
        if v.is_nan() { f64::NEG_INFINITY } else { v }
    }
}

/// The mean over the joints of `((q − q_ref)/half-range)²` (a joint with a full turn or more counts its range as
/// ±π); 0 at the reference posture.
fn reference_term(q: &[f64], reference: &[f64], limits: &[JointLimits]) -> f64 {
    let mut sum = 0.0;
    let mut n = 0usize;
    for ((v, r), l) in q.iter().zip(reference).zip(limits) {
        let half = (0.5 * (l.max - l.min)).clamp(1e-9, std::f64::consts::PI);
        let u = (v - r) / half;
        sum += u * u;
        n += 1;
    }
    if n == 0 { 0.0 } else { sum / n as f64 }
}

/// The joint-limit term: the mean of `ln(1 − u²)` over the joints whose range is less than a full turn, with
/// `u = (q − mid)/half-range` (a log barrier of both limits: smooth, 0 in the middle, falling steeply near a limit).
fn limit_term(q: &[f64], limits: &[JointLimits]) -> f64 {
    // One logarithm of the product of the margins (each at least MIN_MARGIN, so at most 16 joints never
    // underflow), instead of one per joint.
    let mut prod = 1.0;
    let mut n = 0usize;
    for (v, l) in q.iter().zip(limits) {
        let half = 0.5 * (l.max - l.min);
        if 2.0 * half >= std::f64::consts::TAU {
            continue;
        }
        let u = (v - l.mid()) / half;
        prod *= (1.0 - u * u).max(MIN_MARGIN);
        n += 1;
    }
    if n == 0 { 0.0 } else { prod.ln() / n as f64 }
}

/// Finite-difference spacing of [`step_towards_best`], rad of the parameter.
const FD_STEP: f64 = 1e-4;

/// Steps of the parameter below this are not taken, rad: the deadband that makes it stop.
pub(crate) const DEADBAND: f64 = 1e-10;

/// One move of a free parameter `t` (rad) inside `[lo, hi]` towards the maximum of `f`: a Newton step from
/// `f(t − h)`, `f(t)`, `f(t + h)` (a one-sided stencil at an end), or a step of `rate` uphill where `f` is not
/// concave; at most `rate` long, halved until it improves `f` (up to eleven times), and none below [`DEADBAND`].
/// Returns the new parameter (`t` itself when no step improves `f`). Converges to a local maximum and stays there.
pub(crate) fn step_towards_best(t: f64, lo: f64, hi: f64, rate: f64, f: impl Fn(f64) -> f64) -> f64 {
    if rate <= 0.0 || hi - lo < 4.0 * FD_STEP || !t.is_finite() {
        return t;
    }
    newton_step(t, t.clamp(lo + FD_STEP, hi - FD_STEP), lo, hi, rate, f).unwrap_or(t)
}

/// [`step_towards_best`] without an interval: the stencil is centred on `t`, and `None` when one of its values is
/// not finite (`t` is within [`FD_STEP`] of the end of where `f` is defined).
pub(crate) fn step_towards_best_local(t: f64, rate: f64, f: impl Fn(f64) -> f64) -> Option<f64> {
    if rate <= 0.0 || !t.is_finite() {
        return Some(t);
    }
    newton_step(t, t, f64::NEG_INFINITY, f64::INFINITY, rate, f)
}

/// The Newton step of [`step_towards_best`] from the stencil centred on `c`; `None` when a stencil value is not
/// finite.
fn newton_step(t: f64, c: f64, lo: f64, hi: f64, rate: f64, f: impl Fn(f64) -> f64) -> Option<f64> {
    let h = FD_STEP;
    let (fm, f0, fp) = (f(c - h), f(c), f(c + h));
    if !(fm.is_finite() && f0.is_finite() && fp.is_finite()) {
        return None;
    }
    let grad = (fp - fm) / (2.0 * h);
    let curv = (fp - 2.0 * f0 + fm) / (h * h);
    // The Newton step from the stencil's centre, as a step from t.
    let mut delta = if curv < 0.0 { c - t - grad / curv } else { rate * grad.signum() };
    delta = delta.clamp(-rate, rate);
    let f_t = if c == t { f0 } else { f(t) };
    for _ in 0..12 {
        if delta.abs() < DEADBAND {
            return Some(t);
        }
        let next = (t + delta).clamp(lo, hi);
        if (next - t).abs() >= DEADBAND && f(next) > f_t {
            return Some(next);
        }
        delta *= 0.5;
    }
    Some(t)
}

/// The maximum of `f` on `[lo, hi]` (rad): a scan of about 96 points per turn, then a golden-section search
/// around the best point. Returns the parameter and its value.
pub(crate) fn arc_best(lo: f64, hi: f64, f: impl Fn(f64) -> f64) -> (f64, f64) {
    let width = hi - lo;
    let k = ((width / std::f64::consts::TAU * 96.0).ceil() as usize).max(3);
    let h = width / k as f64;
    let (mut p_best, mut v_best) = (0.5 * (lo + hi), f64::NEG_INFINITY);
    for j in 0..k {
        let p = lo + (j as f64 + 0.5) * h;
        let v = f(p);
        if v > v_best {
            (p_best, v_best) = (p, v);
        }
    }
    let (p, v) = super::analytic::golden_max((p_best - h).max(lo), (p_best + h).min(hi), 40, &f);
    if v > v_best { (p, v) } else { (p_best, v_best) }
}

/// The free parameter's motion between the solves of a control loop (the solver's state; see [`profile_step`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Motion {
    /// The parameter's rate, rad/s.
    pub vel: f64,
    /// The parameter's acceleration, rad/s².
    pub acc: f64,
    /// The last answer's branch and parameter value (rad): for a still target the next solve starts from this
    /// value exactly, not from one derived again from the joints (which differs by rounding).
    pub last: Option<(u8, f64)>,
}

/// What the self-motion of one joint may use in a control loop: velocity (rad/s), acceleration (rad/s²) and
/// jerk (rad/s³), each at least a thousandth of its limit's share (so that a profile can always be planned).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Budget {
    /// The time between two solves, s (positive).
    pub period_s: f64,
    /// Per joint: velocity, acceleration and jerk the self-motion may use.
    pub joint: [[f64; 3]; 7],
    /// Brake instead: the parameter comes to rest as fast as the budget allows, wherever that is (near a
    /// singularity, where the self-motion must not choose a branch), rather than stopping dead.
    pub brake: bool,
}

/// One solve period of the free parameter's jerk-limited motion: from `p` (rad) at the rate and acceleration of
/// `motion` towards `goal` (rad), where it arrives at rest. The parameter's own limits are the joints' budgets
/// divided by how fast each joint moves with the parameter (`tangent`, dq/dp): `min_i budget_i / |tangent_i|` for
/// velocity, acceleration and jerk, so that the self-motion of every joint stays within its budget (to first
/// order). The profile is Ruckig's time-optimal one from the current state, sampled one period ahead; when it ends
/// within the period the answer is the goal itself with rate and acceleration 0, so a still goal is landed on
/// exactly. Returns the new value, rate (rad/s) and acceleration (rad/s²); (`p`, 0, 0) when no profile can be
/// planned (not finite input).
pub(crate) fn profile_step(p: f64, motion: &Motion, goal: f64, tangent: &[f64; 7], budget: &Budget) -> (f64, f64, f64) {
    use rsruckig::prelude::*;
    let t = budget.period_s;
    let mut lim = [f64::INFINITY; 3];
    for (d, b) in tangent.iter().zip(&budget.joint) {
        let d = d.abs();
        if d > 1e-12 {
            for k in 0..3 {
                lim[k] = lim[k].min(b[k] / d);
            }
        }
    }
    // The parameter itself: a turn in a period at most (the joints' budgets bound it first unless every joint
    // is still along it, which a self-motion never is).
    let cap = [std::f64::consts::TAU / t, std::f64::consts::TAU / (t * t), std::f64::consts::TAU / (t * t * t)];
    for k in 0..3 {
        lim[k] = lim[k].min(cap[k]);
    }
    let at_rest = motion.vel == 0.0 && motion.acc == 0.0;
    if !(p.is_finite() && goal.is_finite() && motion.vel.is_finite() && motion.acc.is_finite() && t > 0.0)
        || lim.iter().any(|l| !(l.is_finite() && *l > 0.0))
    {
        return (p, 0.0, 0.0);
    }
    if at_rest && (budget.brake || (goal - p).abs() < DEADBAND) {
        return (p, 0.0, 0.0);
    }
    let mut otg = Ruckig::<1, ThrowErrorHandler>::new(None, t);
    let mut input = InputParameter::<1>::new(None);
    input.current_position[0] = p;
    input.current_velocity[0] = motion.vel;
    input.current_acceleration[0] = motion.acc;
    input.target_position[0] = goal;
    input.target_velocity[0] = 0.0;
    if budget.brake {
        input.control_interface = ControlInterface::Velocity;
    }
    input.target_acceleration[0] = 0.0;
    input.max_velocity[0] = lim[0];
    input.max_acceleration[0] = lim[1];
    input.max_jerk[0] = lim[2];
    let mut traj = Trajectory::<1>::new(None);
    let mut pos = DataArrayOrVec::<f64, 1>::new(None, 0.0);
    match otg.calculate(&input, &mut traj) {
        Ok(RuckigResult::Working) | Ok(RuckigResult::Finished) => {}
        _ => return (p, 0.0, 0.0),
    }
    let duration = traj.get_duration();
    if !duration.is_finite() {
        return (p, 0.0, 0.0);
    }
    if duration <= t {
        if budget.brake {
            traj.at_time(duration, &mut Some(&mut pos), &mut None, &mut None, &mut None, &mut None);
            return if pos[0].is_finite() { (pos[0], 0.0, 0.0) } else { (p, 0.0, 0.0) };
        }
        return (goal, 0.0, 0.0);
    }
    let (mut vel, mut acc) = (DataArrayOrVec::<f64, 1>::new(None, 0.0), DataArrayOrVec::<f64, 1>::new(None, 0.0));
    traj.at_time(t, &mut Some(&mut pos), &mut Some(&mut vel), &mut Some(&mut acc), &mut None, &mut None);
    if pos[0].is_finite() && vel[0].is_finite() && acc[0].is_finite() {
        (pos[0], vel[0], acc[0])
    } else {
        (p, 0.0, 0.0)
    }
}

/// The objective's local best near `t` on `[lo, hi]` (rad) for a moving target: Newton steps on `f` from `t`
/// (each at most `reach` rad, uphill where `f` is not concave) until they stop, up to eight; `t` when `f` is not
/// finite there. The control loop's profile drives the parameter towards it.
pub(crate) fn local_best(t: f64, lo: f64, hi: f64, reach: f64, f: impl Fn(f64) -> f64) -> f64 {
    let mut x = t;
    for _ in 0..8 {
        let next = step_towards_best(x, lo, hi, reach, &f);
        if next == x {
            break;
        }
        x = next;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_step_lands_on_a_maximum_and_stays() {
        // f has its maximum at 0.3 inside [−1, 1]; from −0.9 at 0.05 per step, it arrives and then never moves.
        let f = |t: f64| -(t - 0.3) * (t - 0.3) * (1.0 + 0.5 * t.sin());
        let mut t = -0.9;
        let mut steps = 0;
        while steps < 200 {
            let next = step_towards_best(t, -1.0, 1.0, 0.05, f);
            assert!((next - t).abs() <= 0.05 + 1e-15);
            if next == t {
                break;
            }
            t = next;
            steps += 1;
        }
        assert!((t - 0.3).abs() < 1e-6, "rested at {t}");
        assert!(steps > 20 && steps < 200, "{steps} steps");
        assert_eq!(step_towards_best(t, -1.0, 1.0, 0.05, f), t);
    }

    #[test]
    fn the_step_stays_inside_its_interval() {
        // The maximum lies beyond hi: the parameter goes to hi and stays.
        let f = |t: f64| t;
        let mut t = 0.0;
        for _ in 0..100 {
            t = step_towards_best(t, -1.0, 0.5, 0.05, f);
            assert!((-1.0..=0.5).contains(&t));
        }
        assert!((t - 0.5).abs() < 1e-12, "{t}");
    }

    #[test]
    fn the_limit_term_prefers_the_middle_and_is_finite_at_a_limit() {
        let l = JointLimits { min: -1.0, max: 1.0, max_vel: 1.0, max_acc: 1.0, max_jerk: 1.0 };
        let o = RedundancyObjective::default();
        let mid = o.value(&[0.0], &[l], &[]);
        let near = o.value(&[0.9], &[l], &[]);
        let at = o.value(&[1.0], &[l], &[]);
        assert!(mid == 0.0 && near < mid && at < near && at.is_finite());
    }

    #[test]
    fn a_clearance_adds_to_the_objective() {
        let l = JointLimits { min: -1.0, max: 1.0, max_vel: 1.0, max_acc: 1.0, max_jerk: 1.0 };
        let o = RedundancyObjective {
            clearance: Some(Arc::new(|q: &[f64]| 0.1 + q[0].abs() * 0.01)),
            ..RedundancyObjective::default()
        };
        assert!(o.value(&[0.5], &[l], &[]) > RedundancyObjective::default().value(&[0.5], &[l], &[]));
        let nan = RedundancyObjective { clearance: Some(Arc::new(|_: &[f64]| f64::NAN)), ..o.clone() };
        assert!(nan.value(&[0.5], &[l], &[]).is_finite());
        let _ = format!("{o:?}");
    }

    #[test]
    fn the_reference_posture_term_is_best_at_the_reference() {
        let l = JointLimits { min: -1.0, max: 1.0, max_vel: 1.0, max_acc: 1.0, max_jerk: 1.0 };
        let o = RedundancyObjective {
            limits: 0.0,
            singularity: 0.0,
            reference: Some(Arc::from(vec![0.3, -0.2])),
            ..RedundancyObjective::default()
        };
        let at = o.value(&[0.3, -0.2], &[l, l], &[]);
        assert_eq!(at, 0.0);
        for q in [[0.31, -0.2], [0.3, -0.19], [-0.5, 0.5]] {
            assert!(o.value(&q, &[l, l], &[]) < at, "{q:?}");
        }
        // Off by 0.1 half-ranges in one of two joints: −0.01 / 2.
        assert!((o.value(&[0.4, -0.2], &[l, l], &[]) + 0.005).abs() < 1e-12);
    }
}
