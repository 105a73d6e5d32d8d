//! The collision guard: no commanded row brings two checked bodies of the collision model closer than the safety
//! margin, whatever the target stream.
//!
//! Two layers, both on the distance bound of [`CollisionModel::sweep_bound_m`] (`|d(q + Δq) − d(q)| ≤ Σ Rᵢ·|Δqᵢ|`):
//!
//! 1. **Targets** ([`Guard::safe_fraction`]). A new arm target (the IK solution the arm would plan towards,
//!    including the tracking horizon's lead) is checked along the joint-space segment from the arm's current
//!    position by conservative advancement: from a point at distance `d`, the next `(d − threshold) / Σ Rᵢ·|Δqᵢ|`
//!    of the segment cannot come below the threshold, so the whole segment is covered without sampling gaps. The
//!    arm is sent to the last point of the segment that keeps `safety_margin_m + buffer_m` (at rest there): the
//!    tool stops short of the boundary and slides along it as the operator's target moves sideways. Row status
//!    `collision_guard`.
//! 2. **Plans and rows** (in [`super::Pipeline::step`] and wherever the arm gets a new plan). The jerk-limited
//!    trajectory between targets is not the straight segment (it carries velocity, it meets moving targets, it
//!    coasts), so every plan is checked before the arm takes it, in two ways:
//!    - the braking bound: its next row passes if the arm could brake from it without breaking the margin,
//!      `d(next) ≥ margin + Σ Rᵢ·bᵢ`, with `bᵢ` a bound of joint i's jerk-limited braking distance from its
//!      velocity and acceleration ([`braking_distance_bound`]); cheap, and enough away from obstacles;
//!    - else the plan itself ([`Guard::plan_is_safe`]): a copy of the trajectory generator is stepped ahead
//!      through the rest of the plan, its coasting and the stop after it (exactly the rows the arm gives if no new
//!      target comes), and every row is checked. Such a plan is *verified*: the rows that follow need no check.
//!
//!    A plan that passes neither is refused and the arm goes on with the one it has (which passed). So near an
//!    obstacle the arm follows plans that come to rest at the target layer's safe point: it slows down smoothly and
//!    comes to rest on the boundary, instead of braking at full deceleration whenever the bound (conservative at
//!    speed: it held the paper arm 48 mm from its torso) fails. Every period whose plan is not verified checks its
//!    next row by the bound (or verifies the plan then); when both fail, the arm brakes from the current row,
//!    which passed the bound one period earlier: every row of that stop keeps the margin. So every row keeps the
//!    margin by induction from a safe start.
//!
//! Exact distance evaluations are saved with the same bound: the last evaluated distance minus the sweep since
//! then is a lower bound, and a row whose lower bound already passes needs no evaluation.
//!
//! What the guard does not do: moving obstacles or people (the scene is fixed), and the geometry is the model's,
//! not the real robot's (see the robot files for how the capsules were sized).

use serde::{Deserialize, Serialize};

use super::trajectory::TrajectoryGenerator;
use crate::collision::{CollisionModel, DEFAULT_SAFETY_MARGIN_M, MinDistance, Scene};
use crate::limits::JointLimits;

/// The default clearance the guard keeps on top of the margin for targets, m: room for the trajectory to brake
/// before the row check has to stop it.
pub const DEFAULT_TARGET_BUFFER_M: f64 = 0.005;

/// Conservative advancement stops this close to the threshold, m.
const ADVANCE_TOLERANCE_M: f64 = 5e-4;

/// Conservative advancement takes at most this many distance evaluations per target; a long segment that needs
/// more is cut where the check got to (safe, and the next target goes on from there).
const ADVANCE_MAX_STEPS: usize = 48;

/// How much of a target segment is safe.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Fraction {
    /// The safe share of the segment, in [0, 1].
    pub s: f64,
    /// The segment is cut by the boundary (a pair reached the threshold), not by the evaluation budget.
    pub blocked: bool,
}

/// The collision guard's settings, part of [`super::PipelineConfig`] (absent from older configurations: no guard).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SafetyConfig {
    /// The obstacles around the robot (its own body is in the robot file).
    #[serde(default)]
    pub scene: Scene,
    /// No two checked bodies closer than this, m (default [`DEFAULT_SAFETY_MARGIN_M`]).
    #[serde(default = "default_margin")]
    pub safety_margin_m: f64,
    /// Extra clearance of guarded targets, m (default [`DEFAULT_TARGET_BUFFER_M`]).
    #[serde(default = "default_buffer")]
    pub target_buffer_m: f64,
    /// Where tool targets are kept, in the robot base frame; `None`: [`Workspace::default_for`] the robot (a
    /// sphere of the arm's reach about its shoulder). Targets outside are clamped onto it (status
    /// `workspace_limited`).
    #[serde(default)]
    pub workspace: Option<Workspace>,
    /// Another arm of the same body sharing this arm's world (issue 19; see [`OtherArm`]); `None`: none (absent
    /// from older configurations).
    #[serde(default)]
    pub other_arm: Option<OtherArm>,
}

/// The other arm of a shared world (issue 19): its link and hand capsules are obstacles of this arm's guard, at a
/// configuration set from outside ([`super::Pipeline::set_other_arm`], [`super::Pipeline::set_other_arm_box`]).
/// Both arms' robots must share one world frame (the body frame of [`crate::robot::Body`]: take both from
/// [`crate::robot::BodyArm::robot`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OtherArm {
    /// The other arm as a robot (only its arm and its moving collision shapes are used), world frame shared.
    pub robot: crate::robot::Robot,
    /// Where the other arm is at the start (at rest), rad.
    pub q: Vec<f64>,
}

/// A region of the robot base frame that tool targets are kept in, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Workspace {
    /// An axis-aligned box from `min` to `max` (m).
    Box {
        /// The smallest corner, m.
        min: [f64; 3],
        /// The largest corner, m.
        max: [f64; 3],
    },
    /// A ball of `radius_m` about `center` (m).
    Sphere {
        /// The centre, m.
        center: [f64; 3],
        /// The radius, m (> 0).
        radius_m: f64,
    },
}

impl Workspace {
    /// The default of a robot: a ball about its shoulder at configuration `q` (rad) whose radius is the arm's
    /// reach ([`super::robot_arm_length`]), so that a target beyond the reach is pulled back onto it.
    pub fn default_for(robot: &crate::robot::Robot, q: &[f64]) -> Workspace {
        Workspace::Sphere { center: super::robot_shoulder(robot, q), radius_m: super::robot_arm_length(robot) }
    }

    /// Whether every value is finite and the region not empty.
    pub fn is_valid(&self) -> bool {
        match self {
            Workspace::Box { min, max } => min.iter().zip(max).all(|(a, b)| a.is_finite() && b.is_finite() && a <= b),
            Workspace::Sphere { center, radius_m } => {
                center.iter().all(|v| v.is_finite()) && radius_m.is_finite() && *radius_m > 0.0
            }
        }
    }

    /// `p` (m) clamped into the region (the closest point of it), and whether it was outside.
    pub fn clamp(&self, p: &nalgebra::Vector3<f64>) -> (nalgebra::Vector3<f64>, bool) {
        match self {
            Workspace::Box { min, max } => {
                let q = nalgebra::Vector3::from_fn(|i, _| p[i].clamp(min[i], max[i]));
                (q, q != *p)
            }
            Workspace::Sphere { center, radius_m } => {
                let c = nalgebra::Vector3::from(*center);
                let d = p - c;
                let n = d.norm();
                if n <= *radius_m { (*p, false) } else { (c + d * (*radius_m / n), true) }
            }
        }
    }
}

fn default_margin() -> f64 {
    DEFAULT_SAFETY_MARGIN_M
}

fn default_buffer() -> f64 {
    DEFAULT_TARGET_BUFFER_M
}

impl SafetyConfig {
    /// The default margin and buffer with `scene`.
    pub fn new(scene: Scene) -> SafetyConfig {
        SafetyConfig {
            scene,
            safety_margin_m: DEFAULT_SAFETY_MARGIN_M,
            target_buffer_m: DEFAULT_TARGET_BUFFER_M,
            workspace: None,
            other_arm: None,
        }
    }
}

/// Why the guard cannot be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GuardError {
    #[error("safety margin must be finite and not negative, got {0} m")]
    BadMargin(f64),
    #[error("target buffer must be finite and not negative, got {0} m")]
    BadBuffer(f64),
    #[error("workspace {0:?} is not finite or empty")]
    BadWorkspace(Workspace),
    #[error("the arm starts {distance_m} m from collision between {a} and {b}, under the margin {margin_m} m")]
    StartsUnderMargin { distance_m: f64, a: String, b: String, margin_m: f64 },
    #[error("collision model: {0}")]
    Model(#[from] crate::collision::CollisionError),
    #[error("the other arm's configuration has {got} values for {expected} joints, or a value is not finite")]
    BadOtherArm { expected: usize, got: usize },
}

/// An upper bound of the distance a joint travels while braking to rest, jerk-limited, from velocity `v` (rad/s)
/// and acceleration `a` (rad/s²) with limits `max_acc` and `max_jerk`, rad.
///
/// The velocity first grows by at most `a²/(2j)` while the acceleration is brought to zero (time `|a|/j`, covering
/// at most `v_peak·|a|/j`); from `(v_peak, 0)` the jerk-limited stop covers at most `v²/(2a_max) + v·a_max/(2j)`
/// (exact when the profile reaches `a_max`; an upper bound by the AM-GM inequality when it does not).
pub fn braking_distance_bound(l: &JointLimits, v: f64, a: f64) -> f64 {
    let (amax, j) = (l.max_acc, l.max_jerk);
    let v_peak = v.abs() + a * a / (2.0 * j);
    v_peak * a.abs() / j + v_peak * v_peak / (2.0 * amax) + v_peak * amax / (2.0 * j)
}

/// The longest plan the guard verifies row by row, control periods (longer ones are not verified: their rows must
/// pass the braking bound).
const VERIFY_MAX_ROWS: usize = 1500;

/// The longest plan [`Guard::motion_envelope`] steps through, control periods (a longer one gives the whole reach).
const ENVELOPE_MAX_ROWS: usize = 10_000;

/// How far the core of capsule `cap` of body `b` (world frame, m) can move in a stop in which joint `i` travels at
/// most `w[i]` (rad), the joints' axes at the stop's start being `axes` (a point and a unit direction, world
/// frame), `reach` the model's `Rᵢ,b` (index `i·nb + b`, m/rad). The core point's speed is `Σᵢ dᵢ·|q̇ᵢ|`, `dᵢ` its
/// distance from joint `i`'s axis; the joints before `i` and `i` itself keep `dᵢ`, the joints after it change it
/// by at most how far they move the point, `Σ_{j>i} R_{j,b}·w_j`, and at the start `dᵢ` is at most the larger of
/// the core ends' distances (the distance from a line is convex along the core). So the sweep is at most
/// `Σᵢ wᵢ·min(R_{i,b}, dᵢ(start) + Σ_{j>i} R_{j,b}·w_j)`, never more than the configuration-free `Σᵢ R_{i,b}·wᵢ`.
pub(crate) fn stop_sweep_m(
    cap: &crate::collision::Capsule,
    b: usize,
    axes: &[(nalgebra::Vector3<f64>, nalgebra::Vector3<f64>)],
    w: &[f64],
    reach: &[f64],
    nb: usize,
) -> f64 {
    let line = |p: &nalgebra::Vector3<f64>, (o, d): &(nalgebra::Vector3<f64>, nalgebra::Vector3<f64>)| {
        let v = p - o;
        (v - d * d.dot(&v)).norm()
    };
    let (mut g, mut tail) = (0.0, 0.0);
    for i in (0..w.len()).rev() {
        let r = reach[i * nb + b];
        if r > 0.0 {
            let now = line(&cap.a, &axes[i]).max(line(&cap.b, &axes[i]));
            g += w[i] * r.min(now + tail);
        }
        tail += r * w[i];
    }
    g
}

/// The guard's working state: the model and the last exact evaluation of every pair (see the module
/// documentation).
#[derive(Debug, Clone)]
pub(crate) struct Guard {
    pub model: CollisionModel,
    pub margin_m: f64,
    pub buffer_m: f64,
    /// Where every pair was last evaluated, rad, and the distances there, m.
    last_q: Vec<f64>,
    pair_d: Vec<f64>,
    /// Per joint, the largest reach of any body about it, m/rad (`maxᵦ Rᵢ,b`): `Σ reach_max_i·|Δqᵢ|` bounds the
    /// sweep of every pair.
    reach_max: Vec<f64>,
    /// The anchor of [`Guard::keeps_margin`]'s shortcut: a configuration (rad) at which every pair's lower bound
    /// from the current evaluation was `anchor_lb` (m) or more.
    anchor_q: Vec<f64>,
    anchor_lb: f64,
    /// Prefix sums over the joints per body (`(n + 1)` entries for each of the `n + 2` bodies), m: of the sweep
    /// since `last_q`, and of a second weight (the braking sweep, or the sweep of a target segment).
    since: Vec<f64>,
    weight: Vec<f64>,
    /// Per joint, scratch: the joint's displacement (rad) for the prefix sums.
    per_joint: Vec<f64>,
    scratch: Vec<f64>,
    /// Scratch rows (no allocation per period): the next row's position, velocity, acceleration, and a target.
    pub next_pos: Vec<f64>,
    pub next_vel: Vec<f64>,
    pub next_acc: Vec<f64>,
    pub aim: Vec<f64>,
    /// Exact evaluations of every pair so far.
    pub n_evaluations: u64,
    /// Scratch generators (built on first use): a candidate plan, and a copy of one stepped ahead to verify it.
    pub probe: Option<TrajectoryGenerator>,
    sim: Option<TrajectoryGenerator>,
    /// Scratch for the sliding target: every pair's distance at its start, m.
    slide_d: Vec<f64>,
    /// The other arm of a shared world: its own model (for its frames and reach), and scratch for its placement
    /// (the box centre and half widths, rad, and the inflation per body, m).
    other: Option<Box<OtherModel>>,
    /// Scratch of [`Guard::motion_envelope`]: every row's moving capsules, and each one's braking growth, m.
    env_rows: Vec<crate::collision::Capsule>,
    env_grow: Vec<f64>,
}

#[derive(Debug, Clone)]
struct OtherModel {
    model: CollisionModel,
    center: Vec<f64>,
    half: Vec<f64>,
    inflation: Vec<f64>,
}

/// Pairs this close to the target threshold (m) hold their joints in a sliding target (see [`Guard::free_target`]).
const SLIDE_ACTIVE_BAND_M: f64 = 0.01;

/// Per body `b`, the prefix sums `out[b·(n + 1) + i + 1] = out[b·(n + 1) + i] + Rᵢ,b·x[i]` (m).
fn prefix(model: &CollisionModel, x: &[f64], out: &mut [f64]) {
    let (n, nb) = (model.dof(), model.n_bodies());
    let reach = model.reach_body_m();
    for b in 0..nb {
        let row = &mut out[b * (n + 1)..(b + 1) * (n + 1)];
        row[0] = 0.0;
        for i in 0..n {
            row[i + 1] = row[i] + reach[i * nb + b] * x[i];
        }
    }
}

impl Guard {
    pub fn new(model: CollisionModel, config: &SafetyConfig) -> Result<Guard, GuardError> {
        if !(config.safety_margin_m.is_finite() && config.safety_margin_m >= 0.0) {
            return Err(GuardError::BadMargin(config.safety_margin_m));
        }
        if !(config.target_buffer_m.is_finite() && config.target_buffer_m >= 0.0) {
            return Err(GuardError::BadBuffer(config.target_buffer_m));
        }
        let (n, nb) = (model.dof(), model.n_bodies());
        let reach = model.reach_body_m();
        let reach_max = (0..n).map(|i| reach[i * nb..(i + 1) * nb].iter().fold(0.0, |m: f64, r| m.max(*r))).collect();
        Ok(Guard {
            margin_m: config.safety_margin_m,
            buffer_m: config.target_buffer_m,
            last_q: vec![0.0; n],
            pair_d: vec![f64::NEG_INFINITY; model.n_pairs()],
            reach_max,
            anchor_q: vec![0.0; n],
            anchor_lb: f64::NEG_INFINITY,
            since: vec![0.0; (n + 1) * model.n_bodies()],
            weight: vec![0.0; (n + 1) * model.n_bodies()],
            per_joint: vec![0.0; n],
            scratch: vec![0.0; n],
            next_pos: vec![0.0; n],
            next_vel: vec![0.0; n],
            next_acc: vec![0.0; n],
            aim: vec![0.0; n],
            n_evaluations: 0,
            probe: None,
            sim: None,
            slide_d: vec![0.0; model.n_pairs()],
            model,
            other: None,
            env_rows: Vec::new(),
            env_grow: Vec::new(),
        })
    }

    /// Adds the other arm of a shared world (see [`OtherArm`]) at rest at its configuration.
    pub fn add_other_arm(&mut self, other: &OtherArm) -> Result<(), GuardError> {
        let model = other.robot.collision_model(&Scene::empty())?;
        let n = model.dof();
        if other.q.len() != n || other.q.iter().any(|v| !v.is_finite()) {
            return Err(GuardError::BadOtherArm { expected: n, got: other.q.len() });
        }
        self.model.add_other_arm(&model, "other");
        self.pair_d = vec![f64::NEG_INFINITY; self.model.n_pairs()];
        self.slide_d = vec![0.0; self.model.n_pairs()];
        let nb = model.n_bodies();
        self.other =
            Some(Box::new(OtherModel { model, center: vec![0.0; n], half: vec![0.0; n], inflation: vec![0.0; nb] }));
        self.set_other_box(&other.q, &other.q);
        Ok(())
    }

    /// Puts the other arm anywhere in the joint box `[lo, hi]` (rad, per joint; `lo = hi`: at rest there): its
    /// capsules at the box's centre, grown by how far each body can move inside the box
    /// ([`CollisionModel::inflation_m`]), so that every later check keeps the margin against the other arm
    /// wherever it is in the box. Forgets every cached distance. `false`, and nothing changed, without another arm
    /// or for a wrong length or a non-finite value.
    pub fn set_other_box(&mut self, lo: &[f64], hi: &[f64]) -> bool {
        let Some(o) = self.other.as_deref_mut() else {
            return false;
        };
        let n = o.center.len();
        if lo.len() != n || hi.len() != n || lo.iter().chain(hi).any(|v| !v.is_finite()) {
            return false;
        }
        for i in 0..n {
            o.center[i] = 0.5 * (lo[i] + hi[i]);
            o.half[i] = 0.5 * (hi[i] - lo[i]).abs();
        }
        o.model.inflation_m(&o.half, &mut o.inflation);
        if !self.model.place_other_arm(&o.model, &o.center, &o.inflation) {
            return false;
        }
        // The obstacles moved: no lower bound from an earlier evaluation holds.
        self.pair_d.iter_mut().for_each(|d| *d = f64::NEG_INFINITY);
        self.anchor_lb = f64::NEG_INFINITY;
        true
    }

    /// Puts the other arm's capsules where `caps` says (see [`CollisionModel::place_other_capsules`]) and forgets
    /// every cached distance; `false`, and nothing changed, without another arm or for bad capsules.
    pub fn set_other_capsules(&mut self, caps: &[crate::collision::Capsule]) -> bool {
        if self.other.is_none() || !self.model.place_other_capsules(caps) {
            return false;
        }
        self.pair_d.iter_mut().for_each(|d| *d = f64::NEG_INFINITY);
        self.anchor_lb = f64::NEG_INFINITY;
        true
    }

    /// The motion envelope of `arm` (this guard's own arm) into `out`: capsules in the world frame that hold every
    /// moving shape of the model at every row `arm` gives from now on while its plan stands (the rest of its plan,
    /// its coasting and the stop after it, stepped on a copy of the generator as [`Guard::plan_is_safe`] does) and
    /// in every stop begun at one of those rows. The rows are cut into
    /// [`crate::collision::OTHER_ARM_PIECES`] consecutive stretches, and each stretch has one capsule per shape
    /// (piece after piece, shapes in model order): its core is the shape's at the stretch's middle row; its radius grows by the farthest any row's core end gets from that core (a
    /// capsule's core points are convex combinations of its ends, and the distance to a segment is convex) plus,
    /// per row, how far a stop from it can take the shape ([`stop_sweep_m`]: the joints' travels `bᵢ`,
    /// [`braking_distance_bound`] with the row check's 5 %, through the lever arms at that row). A plan that does
    /// not rest within [`ENVELOPE_MAX_ROWS`] rows gives the capsules of the whole reach (the joint box widened to
    /// the limits, see [`Guard::motion_box`]).
    pub fn motion_envelope(&mut self, arm: &TrajectoryGenerator, out: &mut Vec<crate::collision::Capsule>) {
        use crate::collision::{Capsule, distance::segment_segment_sq};
        let k = self.model.n_moving_shapes();
        let (n, nb) = (self.model.dof(), self.model.n_bodies());
        let mut rows = std::mem::take(&mut self.env_rows);
        let mut grow = std::mem::take(&mut self.env_grow);
        rows.clear();
        grow.clear();
        let mut sim = self.sim.take().unwrap_or_else(|| arm.clone());
        sim.copy_from(arm);
        let limits = arm.limits().to_vec();
        let mut caps = [Capsule::ZERO; crate::collision::MAX_MOVING_SHAPES];
        let mut axes = [(nalgebra::Vector3::zeros(), nalgebra::Vector3::zeros()); crate::kinematics::MAX_DOF];
        let reach = self.model.reach_body_m().to_vec();
        let mut push = |state: &super::trajectory::JointState, rows: &mut Vec<Capsule>, grow: &mut Vec<f64>| {
            if !self.model.moving_capsules_and_axes(&state.pos, &mut caps, &mut axes) {
                return false;
            }
            rows.extend_from_slice(&caps[..k]);
            // Each joint's travel in a stop from this row, rad (the row check's 5 %).
            let mut w = [0.0; crate::kinematics::MAX_DOF];
            for (i, l) in limits.iter().enumerate().take(n) {
                w[i] = 1.05 * braking_distance_bound(l, state.vel[i], state.acc[i]) + 1e-7;
            }
            for (shape, cap) in caps.iter().enumerate().take(k) {
                let b = self.model.moving_shape_body(shape) as usize;
                grow.push(stop_sweep_m(cap, b, &axes[..n], &w[..n], &reach, nb));
            }
            true
        };
        let mut ok = push(sim.state(), &mut rows, &mut grow);
        let mut rests = false;
        for _ in 0..ENVELOPE_MAX_ROWS {
            if !ok {
                break;
            }
            if sim.plan_kind().is_none() {
                rests = true;
                break;
            }
            let state = sim.step();
            ok = push(state, &mut rows, &mut grow);
        }
        self.sim = Some(sim);
        out.clear();
        let n_rows = rows.len() / k.max(1);
        if !(ok && rests) || n_rows == 0 {
            // Anywhere in the reach: the box widened to the limits.
            let (mut lo, mut hi) = (vec![0.0; n], vec![0.0; n]);
            for (i, l) in limits.iter().enumerate() {
                (lo[i], hi[i]) = (l.min, l.max);
            }
            let centre: Vec<f64> = lo.iter().zip(&hi).map(|(a, b)| 0.5 * (a + b)).collect();
            let half: Vec<f64> = lo.iter().zip(&hi).map(|(a, b)| 0.5 * (b - a)).collect();
            let mut inflation = vec![0.0; nb];
            self.model.inflation_m(&half, &mut inflation);
            self.model.moving_capsules(&centre, &mut caps);
            for _ in 0..crate::collision::OTHER_ARM_PIECES {
                for (shape, c) in caps.iter().enumerate().take(k) {
                    let b = self.model.moving_shape_body(shape) as usize;
                    out.push(Capsule { r: c.r + inflation[b], ..*c });
                }
            }
        } else {
            // Consecutive stretches of rows, one capsule each (the last stretches repeat when there are fewer
            // rows than pieces).
            let pieces = crate::collision::OTHER_ARM_PIECES;
            for piece in 0..pieces {
                let lo = (piece * n_rows / pieces).min(n_rows - 1);
                let hi = ((piece + 1) * n_rows / pieces).clamp(lo + 1, n_rows);
                let mid = (lo + hi) / 2;
                for shape in 0..k {
                    let core = rows[mid * k + shape];
                    let mut extra = 0.0f64;
                    for r in lo..hi {
                        let c = &rows[r * k + shape];
                        let da = segment_segment_sq(&c.a, &c.a, &core.a, &core.b).sqrt();
                        let db = segment_segment_sq(&c.b, &c.b, &core.a, &core.b).sqrt();
                        extra = extra.max(da.max(db) + grow[r * k + shape]);
                    }
                    // A relative 1e-9 and 1e-9 m for rounding.
                    out.push(Capsule { r: core.r + extra * (1.0 + 1e-9) + 1e-9, ..core });
                }
            }
        }
        self.env_rows = rows;
        self.env_grow = grow;
    }

    /// The joint box (rad) that holds every row `arm` gives from now on while its plan stands: the rest of its plan,
    /// its coasting and the stop after it (stepped on a copy of the generator, up to [`VERIFY_MAX_ROWS`] rows, as
    /// [`Guard::plan_is_safe`] does), each row widened by its joint's braking distance bound
    /// ([`braking_distance_bound`], with the 5 % the row check uses), so that a stop begun at any of those rows
    /// (the row check's, a stale stream's) stays inside too. A plan that does not come to rest within the row
    /// budget gives the box so far widened to the joint limits (any row later is possible). Into `lo`, `hi`.
    pub fn motion_box(&mut self, arm: &TrajectoryGenerator, lo: &mut [f64], hi: &mut [f64]) {
        let mut sim = self.sim.take().unwrap_or_else(|| arm.clone());
        sim.copy_from(arm);
        let limits = arm.limits();
        let widen = |state: &super::trajectory::JointState, lo: &mut [f64], hi: &mut [f64], first: bool| {
            for (i, l) in limits.iter().enumerate() {
                let b = 1.05 * braking_distance_bound(l, state.vel[i], state.acc[i]) + 1e-7;
                let (a, z) = (state.pos[i] - b, state.pos[i] + b);
                if first {
                    (lo[i], hi[i]) = (a, z);
                } else {
                    lo[i] = lo[i].min(a);
                    hi[i] = hi[i].max(z);
                }
            }
        };
        widen(sim.state(), lo, hi, true);
        let mut rests = false;
        for _ in 0..VERIFY_MAX_ROWS {
            if sim.plan_kind().is_none() {
                rests = true;
                break;
            }
            let state = sim.step();
            widen(state, lo, hi, false);
        }
        if !rests {
            for (i, l) in limits.iter().enumerate() {
                lo[i] = lo[i].min(l.min);
                hi[i] = hi[i].max(l.max);
            }
        }
        self.sim = Some(sim);
    }

    /// An error unless `q` keeps the margin.
    pub fn check_start(&mut self, q: &[f64]) -> Result<(), GuardError> {
        let d: MinDistance = self.evaluate(q);
        if d.distance_m >= self.margin_m {
            return Ok(());
        }
        let name = |i: Option<crate::collision::BodyId>| i.map_or("?".to_string(), |b| self.model.body_name(b).into());
        Err(GuardError::StartsUnderMargin {
            distance_m: d.distance_m,
            a: name(d.pair.map(|p| p.0)),
            b: name(d.pair.map(|p| p.1)),
            margin_m: self.margin_m,
        })
    }

    /// Evaluates every pair at `q` exactly and remembers it.
    fn evaluate(&mut self, q: &[f64]) -> MinDistance {
        let n = self.last_q.len();
        self.last_q.copy_from_slice(&q[..n]);
        self.n_evaluations += 1;
        let d = self.model.pair_distances(q, &mut self.pair_d);
        self.anchor_q.copy_from_slice(&q[..n]);
        self.anchor_lb = d.distance_m;
        d
    }

    /// Fills `since` with the prefix sums of the sweep from the last evaluation to `q`.
    fn sweep_since(&mut self, q: &[f64]) {
        for ((x, q), p) in self.per_joint.iter_mut().zip(q).zip(&self.last_q) {
            *x = (q - p).abs();
        }
        prefix(&self.model, &self.per_joint, &mut self.since);
    }

    /// Whether every pair's lower bound (its last distance less the sweep since) is at least `floor` plus the
    /// pair's share of `weight` (per unit of `scale`).
    fn every_pair_keeps(&self, floor: f64, scale: f64) -> bool {
        let stride = self.model.dof() + 1;
        let pairs = self.model.pair_joints().iter().zip(self.model.pair_bodies());
        self.pair_d.iter().zip(pairs).all(|(d, (&(lo, hi), &b))| {
            let (lo, hi) = (b as usize * stride + lo as usize, b as usize * stride + hi as usize);
            d - (self.since[hi] - self.since[lo]) >= floor + scale * (self.weight[hi] - self.weight[lo])
        })
    }

    /// The row check: whether the arm, at `pos` with `vel`, `acc` (rad, rad/s, rad/s²), could brake without any
    /// pair coming under the margin.
    pub fn row_is_safe(&mut self, limits: &[JointLimits], pos: &[f64], vel: &[f64], acc: &[f64]) -> bool {
        for (i, x) in self.per_joint.iter_mut().enumerate() {
            *x = 1.05 * braking_distance_bound(&limits[i], vel[i], acc[i]) + 1e-7;
        }
        prefix(&self.model, &self.per_joint, &mut self.weight);
        self.sweep_since(pos);
        if self.every_pair_keeps(self.margin_m, 1.0) {
            return true;
        }
        self.evaluate(pos);
        self.since.iter_mut().for_each(|v| *v = 0.0);
        self.every_pair_keeps(self.margin_m, 1.0)
    }

    /// Whether the arm at `q` (rad) keeps the margin: by the lower bound of the last exact evaluation, else
    /// exactly.
    ///
    /// Shortcut (saves the per-pair bound on most rows of a plan): at the anchor `q_a` every pair's lower bound
    /// `d_p − sweep_p(q_a)` was at least `anchor_lb`. The sweep since the last evaluation grows from `q_a` to
    /// `q` by at most `Σᵢ reach_max_i·|qᵢ − q_a,i|` for every pair (triangle inequality per joint, `Rᵢ,b ≤
    /// reach_max_i`), so if that is not more than `anchor_lb − margin` every pair's lower bound at `q` keeps the margin: the
    /// per-pair check would pass as well (1e-12 m and a relative 1e-9 are kept for rounding), and the guard's
    /// decisions and evaluations are the same.
    pub(crate) fn keeps_margin(&mut self, q: &[f64]) -> bool {
        let mut travel = 0.0;
        for ((x, a), r) in q.iter().zip(&self.anchor_q).zip(&self.reach_max) {
            travel += r * (x - a).abs();
        }
        if travel * (1.0 + 1e-9) + 1e-12 <= self.anchor_lb - self.margin_m {
            return true;
        }
        self.sweep_since(q);
        if self.every_pair_keeps(self.margin_m, 0.0) {
            let n = self.anchor_q.len();
            self.anchor_q.copy_from_slice(&q[..n]);
            self.anchor_lb = self.least_lower_bound();
            return true;
        }
        self.evaluate(q).distance_m >= self.margin_m
    }

    /// Turns [`Guard::keeps_margin`]'s shortcut off until the next check passes (for the test that it changes
    /// nothing).
    #[cfg(test)]
    pub(crate) fn forget_anchor(&mut self) {
        self.anchor_lb = f64::NEG_INFINITY;
    }

    /// The least lower bound of any pair (its last distance less `since`), m; −∞ if one is NaN.
    fn least_lower_bound(&self) -> f64 {
        let stride = self.model.dof() + 1;
        let pairs = self.model.pair_joints().iter().zip(self.model.pair_bodies());
        self.pair_d.iter().zip(pairs).fold(f64::INFINITY, |m, (d, (&(lo, hi), &b))| {
            let (lo, hi) = (b as usize * stride + lo as usize, b as usize * stride + hi as usize);
            let lb = d - (self.since[hi] - self.since[lo]);
            if lb >= m {
                m
            } else if lb < m {
                lb
            } else {
                f64::NEG_INFINITY
            }
        })
    }

    /// Whether every row `arm` gives from now until it comes to rest keeps the margin: the rest of its plan, any
    /// coasting at the plan's end velocity and the stop after it, stepped on a copy of the generator (so exactly
    /// the rows the arm will give if no new target comes), each checked by the lower bound of the last exact
    /// evaluation, else exactly. A plan longer than [`VERIFY_MAX_ROWS`] rows counts as not verified.
    pub fn plan_is_safe(&mut self, arm: &TrajectoryGenerator) -> bool {
        let mut sim = self.sim.take().unwrap_or_else(|| arm.clone());
        sim.copy_from(arm);
        let mut q = std::mem::take(&mut self.scratch);
        let n = q.len();
        let mut safe = false;
        for _ in 0..VERIFY_MAX_ROWS {
            if sim.plan_kind().is_none() {
                // At rest: every later row repeats the last one, which was checked.
                safe = true;
                break;
            }
            q.copy_from_slice(&sim.step().pos[..n]);
            if !self.keeps_margin(&q) {
                break;
            }
        }
        self.scratch = q;
        self.sim = Some(sim);
        safe
    }

    /// A target that slides along the boundary instead of into it: `to` (rad) less the part of its step from
    /// `from` (rad) that approaches the closest pair (along the joint-space gradient of the smallest distance at
    /// `from`, by central differences of 1e-5 rad), written into `out`. `false` (and `out` untouched) when the step
    /// does not approach it or the gradient vanishes.
    pub fn tangent_target(&mut self, from: &[f64], to: &[f64], out: &mut [f64]) -> bool {
        const H: f64 = 1e-5;
        let n = self.scratch.len();
        let mut probe = std::mem::take(&mut self.scratch);
        probe.copy_from_slice(&from[..n]);
        let mut grad = std::mem::take(&mut self.per_joint);
        for i in 0..n {
            probe[i] = from[i] + H;
            let up = self.model.min_distance(&probe);
            probe[i] = from[i] - H;
            let down = self.model.min_distance(&probe);
            probe[i] = from[i];
            grad[i] = (up - down) / (2.0 * H);
        }
        self.n_evaluations += 2 * n as u64;
        self.scratch = probe;
        let dot: f64 = (0..n).map(|i| (to[i] - from[i]) * grad[i]).sum();
        let norm2: f64 = grad.iter().map(|g| g * g).sum();
        let slides = dot.is_finite() && dot < 0.0 && norm2 > 1e-12;
        if slides {
            for i in 0..n {
                out[i] = to[i] - grad[i] * dot / norm2;
            }
        }
        self.per_joint = grad;
        slides
    }

    /// A second sliding candidate, for when [`Guard::tangent_target`]'s is stuck too: `to` (rad) with the step of
    /// every joint that moves a pair near the boundary (within [`SLIDE_ACTIVE_BAND_M`] of the target threshold at
    /// `from`) removed, into `out`. Its sweep bound leaves those pairs alone, so the conservative advancement does
    /// not hold it at the boundary: the joints that cannot approach it go on (for a table, the first joint, about
    /// the table's normal). `false` when no joint is left to move.
    pub fn free_target(&mut self, from: &[f64], to: &[f64], out: &mut [f64]) -> bool {
        let n = self.scratch.len();
        let active_below = self.margin_m + self.buffer_m + SLIDE_ACTIVE_BAND_M;
        self.model.pair_distances(&from[..n], &mut self.slide_d);
        self.n_evaluations += 1;
        let mut moves = [false; crate::kinematics::MAX_DOF];
        for (d, &(lo, hi)) in self.slide_d.iter().zip(self.model.pair_joints()) {
            if *d < active_below || d.is_nan() {
                moves[lo as usize..hi as usize].iter_mut().for_each(|m| *m = true);
            }
        }
        let mut any = false;
        for i in 0..n {
            out[i] = if moves[i] { from[i] } else { to[i] };
            any |= !moves[i] && (to[i] - from[i]).abs() > 1e-12;
        }
        any
    }

    /// The largest `s` in [0, 1] such that the whole joint-space segment from `from` to `from + s·(to − from)`
    /// (rad) keeps the target threshold: `margin + buffer`, or less near the boundary (the current distance less
    /// the buffer, never below the margin), so that a target may always move away. Conservative advancement per
    /// pair (see the module documentation).
    pub fn safe_fraction(&mut self, from: &[f64], to: &[f64]) -> Fraction {
        let done = |s: f64| Fraction { s, blocked: s < 1.0 };
        let n = self.scratch.len();
        for ((x, a), b) in self.per_joint.iter_mut().zip(from).zip(to) {
            *x = (b - a).abs();
        }
        if !self.per_joint.iter().all(|x| x.is_finite()) {
            return done(0.0);
        }
        prefix(&self.model, &self.per_joint, &mut self.weight);
        let full = self.margin_m + self.buffer_m;
        self.sweep_since(from);
        if self.every_pair_keeps(full, 1.0) {
            return done(1.0);
        }
        let d_min = self.evaluate(from).distance_m;
        let threshold = (d_min - self.buffer_m).clamp(self.margin_m, full);
        let mut s = 0.0;
        // The smallest gap of the step before (with another arm: to tell a segment that leaves the boundary from
        // one that runs into it).
        let mut last_gap = f64::INFINITY;
        for _ in 0..ADVANCE_MAX_STEPS {
            // The largest further step no pair can use to come under the threshold, and the smallest gap of a
            // pair that moves.
            let mut step = f64::INFINITY;
            let mut gap = f64::INFINITY;
            let stride = n + 1;
            let pairs = self.model.pair_joints().iter().zip(self.model.pair_bodies());
            for (d, (&(lo, hi), &b)) in self.pair_d.iter().zip(pairs) {
                let rate =
                    self.weight[b as usize * stride + hi as usize] - self.weight[b as usize * stride + lo as usize];
                if rate > 0.0 {
                    step = step.min((d - threshold) / rate);
                    gap = gap.min(d - threshold);
                }
            }
            // Not positive, or NaN: no safe step.
            if step.is_nan() || step <= 0.0 {
                return done(s);
            }
            if s + step >= 1.0 {
                return done(1.0);
            }
            // Close to the threshold: the boundary. With another arm, a segment that starts close to it (an arm at
            // rest just above the margin) gets one step to show whether it leaves it, and goes on while it does:
            // stopping at once left two arms that had met resting 0.4 mm above the margin, neither able to move
            // away (a fixed obstacle's boundary is left by the sliding targets of `track_guarded` instead).
            let leaving = self.other.is_some() && (last_gap.is_infinite() || gap > last_gap);
            if gap < ADVANCE_TOLERANCE_M && !leaving {
                return done(s);
            }
            last_gap = gap;
            s += step;
            let mut probe = std::mem::take(&mut self.scratch);
            for idx in 0..n {
                probe[idx] = from[idx] + s * (to[idx] - from[idx]);
            }
            self.evaluate(&probe);
            self.scratch = probe;
        }
        Fraction { s, blocked: false }
    }
}
