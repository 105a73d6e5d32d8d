//! Two arms on one body (issue 19): one [`Pipeline`] per arm, sharing one collision world, stepped together.
//!
//! # The shared world
//! Each arm's guard has the body (torso, neck, head, pelvis: its robot's base shapes) and the other arm's link
//! and hand capsules as obstacles ([`OtherArm`] in its [`SafetyConfig`]). The other arm moves, so it is not placed
//! at one configuration but as its **motion envelope** ([`Pipeline::set_other_arm_envelope`]): per shape, one
//! capsule (world frame) that holds the shape at every row of the other arm's current plan until rest (the plan,
//! its coasting, the stop after it, stepped exactly as the arm will give them if no new target comes) and in a
//! stop begun at any of those rows (each row's braking distance bound through the joints' lever arms there):
//! [`Pipeline::motion_envelope`]. The FMU, which only knows the other arm's joints, can give a joint box instead
//! ([`Pipeline::set_other_arm_box`]: the capsules grown by `Σᵢ Rᵢ,b·half_widthᵢ`, [`CollisionModel::inflation_m`]),
//! or the other arm at rest ([`Pipeline::set_other_arm`]).
//!
//! # The rule (why no row comes under the margin between the arms)
//! [`Bimanual`] steps the two arms one after the other and, after every call into an arm (a pose, a glove
//! frame, a control period), gives the other arm's guard that arm's new envelope. Every new plan of an arm is
//! checked by its guard (as for a single arm: its next row can brake clear, or every row until rest keeps the
//! margin) against the other arm's envelope *as it is then*. So at any time, of the two current plans, the one
//! taken later was checked against an envelope that holds every row the other arm can give while its plan stands
//! (including any stop from it), and a plan that ends (replaced, or stopped) ends inside its own envelope. By
//! induction from a safe start, every pair of rows keeps the margin (property test over hostile pairs of
//! streams). The guard of the arm whose plan was taken first may then see the other's envelope closer than the
//! margin (the envelope is larger than the arm): it brakes or comes to rest, inside its own envelope: safe.
//!
//! **Who yields**: the arm checked second. Within a pose pair or a period the second arm is checked against the
//! first arm's new plan, so when both move towards each other at once the **second yields** (its target is cut
//! at the first's envelope, status `collision_guard`); across periods the arm that moves into the other's
//! envelope yields, the one already there goes on. The order **alternates** (the left arm first on even pose
//! pairs and periods, the right first on odd ones), so that neither arm always yields; it depends on the count
//! only, never on timing. The price of the envelopes: an arm keeps the margin against the space the other arm
//! could still reach by braking, several centimetres at 1 rad/s; at rest the envelope is the arm itself.
//!
//! # One body frame for both hands
//! [`Bimanual::nominal_calibration`] and [`Bimanual::calibrate`] map both hands with one map, from the operator's
//! body centre (the mid-point between the shoulders, operator frame) to the robot's body origin (the mid-point
//! between its shoulders, body frame): `p_body = R_eyes·s·(p_operator − c_operator)` with the same `R_eyes`, `s` and
//! centres for both arms, so the vector between the hands is kept, scaled by `s`: `p_L − p_R = R_eyes·s·(h_L −
//! h_R)`. Each arm keeps its own hand-to-tool rotation and reference configuration. Each hand's motion about its
//! own shoulder is then scaled by `s` too, with a constant offset of `(robot half spacing) − s·(operator half
//! spacing)` sideways (for `ar601` and the nominal operator, 0.165 − 0.864·0.18 = 0.0095 m).

#[cfg(test)]
use crate::geometry::Pose;
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::{
    OtherArm, Pipeline, PipelineConfig, PipelineError, Rejected, SafetyConfig, TrajectoryRow, guard_of_preset,
    robot_arm_length, robot_reference,
};
use crate::collision::{Capsule, CollisionError, CollisionModel, MinDistance, Scene};
use crate::frame::{GloveFrame, TrackerPose};
use crate::hand::HandModel;
use crate::ik::Solver;
use crate::pipeline::calibration::{
    Calibration, CalibrationError, NOMINAL_HAND_ORIENTATION, NOMINAL_OPERATOR_ARM_M, NOMINAL_OPERATOR_SHOULDER,
    OperatorBody, RobotReference,
};
use crate::robot::{Body, BodyError, Robot};

/// Why a bimanual pipeline cannot be built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BimanualError {
    #[error("arm {arm}: {source}")]
    Pipeline { arm: usize, source: PipelineError },
    #[error("arm {arm}: a bimanual pipeline needs the collision guard (safety) on both arms")]
    NoGuard { arm: usize },
    #[error("body: {0}")]
    Body(#[from] BodyError),
    #[error("arm {arm}: calibration: {source}")]
    Calibration { arm: usize, source: CalibrationError },
    #[error("collision model: {0}")]
    Collision(#[from] CollisionError),
}

/// The operator's two arms, for the shared calibration (operator frame, m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OperatorPair {
    /// The left shoulder; the right one is its mirror image (`y` negated), the body centre their mid-point.
    pub left_shoulder: [f64; 3],
    /// Each arm's length, shoulder to palm centre outstretched, m.
    pub arm_m: f64,
}

impl Default for OperatorPair {
    /// [`NOMINAL_OPERATOR_SHOULDER`] and [`NOMINAL_OPERATOR_ARM_M`].
    fn default() -> OperatorPair {
        OperatorPair { left_shoulder: NOMINAL_OPERATOR_SHOULDER, arm_m: NOMINAL_OPERATOR_ARM_M }
    }
}

impl OperatorPair {
    /// The shoulder of arm `side` (0 left, 1 right), operator frame, m.
    pub fn shoulder(&self, side: usize) -> [f64; 3] {
        let s = self.left_shoulder;
        if side == 0 { s } else { [s[0], -s[1], s[2]] }
    }

    /// The body centre: the mid-point between the shoulders, operator frame, m.
    pub fn centre(&self) -> [f64; 3] {
        [self.left_shoulder[0], 0.0, self.left_shoulder[2]]
    }
}

/// The mirror image of a hand orientation through the operator's sagittal plane (the emulator's `Side::Right`):
/// `M·R·N`, `M = diag(1, −1, 1)`, `N = diag(1, 1, −1)`.
pub fn mirror_orientation(wxyz: [f64; 4]) -> [f64; 4] {
    let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(wxyz[0], wxyz[1], wxyz[2], wxyz[3]));
    let m = nalgebra::Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
    let n = nalgebra::Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
    let r = m * q.to_rotation_matrix().into_inner() * n;
    let out = UnitQuaternion::from_matrix(&r);
    [out.w, out.i, out.j, out.k]
}

/// Two pipelines sharing one collision world, stepped together (see the module documentation).
#[derive(Debug, Clone)]
pub struct Bimanual {
    arms: [Pipeline; 2],
    /// The shared world's exact distances (no boxes), for reports and tests.
    world: SharedWorld,
    /// Scratch: a motion box, rad, and a motion envelope.
    lo: Vec<f64>,
    hi: Vec<f64>,
    envelope: Vec<Capsule>,
    /// Control periods stepped and pose pairs taken (the order alternates with each).
    n_periods: u64,
    n_pushes: u64,
}

impl Bimanual {
    /// Two pipelines from their configurations (checked one after the other, alternating; see the module
    /// documentation). Each configuration needs a guard; its [`SafetyConfig::other_arm`] is set here to the
    /// other arm's robot at its start, so both robots must share a world frame (take them from one [`Body`]).
    /// Fails if either start breaks the margin (against the body, or against the other arm).
    pub fn new(first: PipelineConfig, second: PipelineConfig) -> Result<Bimanual, BimanualError> {
        let mut configs = [first, second];
        for (arm, c) in configs.iter().enumerate() {
            if c.safety.is_none() {
                return Err(BimanualError::NoGuard { arm });
            }
        }
        let starts = [start_of(&configs[0]), start_of(&configs[1])];
        let robots = [configs[0].robot.clone(), configs[1].robot.clone()];
        for (arm, c) in configs.iter_mut().enumerate() {
            let other = 1 - arm;
            if let Some(s) = c.safety.as_mut() {
                s.other_arm = Some(OtherArm { robot: robots[other].clone(), q: starts[other].clone() });
            }
        }
        let [a, b] = configs;
        let mut arms = [
            Pipeline::new(a).map_err(|source| BimanualError::Pipeline { arm: 0, source })?,
            Pipeline::new(b).map_err(|source| BimanualError::Pipeline { arm: 1, source })?,
        ];
        for arm in &mut arms {
            arm.set_shared_ik(Some(SharedIk::default()));
        }
        let world = SharedWorld::new([&robots[0], &robots[1]])?;
        let n = robots.iter().map(|r| r.arm.dof()).max().unwrap_or(0);
        let mut bi = Bimanual {
            arms,
            world,
            lo: vec![0.0; n],
            hi: vec![0.0; n],
            envelope: Vec::new(),
            n_periods: 0,
            n_pushes: 0,
        };
        bi.publish(0);
        bi.publish(1);
        Ok(bi)
    }

    /// Both arms of `body` (`names[0]` first on even pose pairs and periods), each with the operator hand of its side, the body's default
    /// scene and the default guard, and one shared calibration ([`Bimanual::nominal_calibration`] for the nominal
    /// operator). The operator's left hand drives `names[0]`.
    pub fn from_body(body: &Body, names: [&str; 2], operator_hands: [HandModel; 2]) -> Result<Bimanual, BimanualError> {
        let robots = [body.arm(names[0])?.robot.clone(), body.arm(names[1])?.robot.clone()];
        let calibrations = Bimanual::nominal_calibration([&robots[0], &robots[1]], &OperatorPair::default())?;
        let [h0, h1] = operator_hands;
        let [c0, c1] = calibrations;
        let config = |robot: Robot, hand: HandModel, cal: Calibration, side: usize| {
            let mut c = PipelineConfig::new(robot, hand);
            if c.safety.is_none() {
                c.safety = guard_of_preset(&c.robot).or_else(|| Some(SafetyConfig::new(Scene::empty())));
            }
            c.operator =
                OperatorBody { shoulder: OperatorPair::default().shoulder(side), arm_m: NOMINAL_OPERATOR_ARM_M };
            c.home_q = cal.reference_q.clone();
            c.calibration = Some(cal);
            c
        };
        let [r0, r1] = robots;
        Bimanual::new(config(r0, h0, c0, 0), config(r1, h1, c1, 1))
    }

    /// The shared calibration of two arms (see the module documentation) for an operator who holds each hand at
    /// 80 % of the arm's length straight ahead of its shoulder, palm down (the right hand the mirror image of the
    /// left): one map for both hands, from `operator`'s body centre to the robot's body origin.
    pub fn nominal_calibration(
        robots: [&Robot; 2],
        operator: &OperatorPair,
    ) -> Result<[Calibration; 2], BimanualError> {
        let reference = |side: usize| {
            let s = operator.shoulder(side);
            let orientation =
                if side == 0 { NOMINAL_HAND_ORIENTATION } else { mirror_orientation(NOMINAL_HAND_ORIENTATION) };
            TrackerPose { seq: 0, t: 0.0, position: [s[0] + 0.8 * operator.arm_m, s[1], s[2]], orientation }
        };
        let (r0, r1) = (reference(0), reference(1));
        let homes = [super::default_home(&robots[0].arm.limits()), super::default_home(&robots[1].arm.limits())];
        let refs = [std::slice::from_ref(&r0), std::slice::from_ref(&r1)];
        let clear = [midplane_clearance(robots[0])?, midplane_clearance(robots[1])?];
        let clear = [Some((&clear[0].0, clear[0].1)), Some((&clear[1].0, clear[1].1))];
        shared_calibration_from(refs, robots, operator, [&homes[0], &homes[1]], clear)
    }

    /// Fits the shared calibration from a reference recording of each hand (held still; see
    /// [`Calibration::fit`]) and applies it to both arms; on error nothing changes.
    pub fn calibrate(&mut self, references: [&[TrackerPose]; 2], operator: &OperatorPair) -> Result<(), BimanualError> {
        let robots = [self.arms[0].config().robot.clone(), self.arms[1].config().robot.clone()];
        let homes = [self.arms[0].home_q().to_vec(), self.arms[1].home_q().to_vec()];
        let models = [midplane_clearance(&robots[0])?, midplane_clearance(&robots[1])?];
        let clear = [Some((&models[0].0, models[0].1)), Some((&models[1].0, models[1].1))];
        let cals =
            shared_calibration_from(references, [&robots[0], &robots[1]], operator, [&homes[0], &homes[1]], clear)?;
        let [c0, c1] = cals;
        for (arm, cal) in [c0, c1].into_iter().enumerate() {
            self.arms[arm].set_calibration(cal).map_err(|source| BimanualError::Calibration { arm, source })?;
            self.publish(arm);
        }
        Ok(())
    }

    /// The shared calibration [`Bimanual::calibrate`] fits for two arms of one body (`robots`, at homes `homes`,
    /// rad) from each hand's reference recording, without applying it: for one instance per arm (the FMU), each
    /// knowing only its robot, the body and its own hand.
    pub fn shared_calibration(
        references: [&[TrackerPose]; 2],
        robots: [&Robot; 2],
        operator: &OperatorPair,
        homes: [&[f64]; 2],
    ) -> Result<[Calibration; 2], BimanualError> {
        let models = [midplane_clearance(robots[0])?, midplane_clearance(robots[1])?];
        let clear = [Some((&models[0].0, models[0].1)), Some((&models[1].0, models[1].1))];
        shared_calibration_from(references, robots, operator, homes, clear)
    }

    /// The two pipelines (first, second).
    pub fn arms(&self) -> &[Pipeline; 2] {
        &self.arms
    }

    /// One pipeline.
    pub fn arm(&self, i: usize) -> &Pipeline {
        &self.arms[i]
    }

    /// Runs `f` on arm `i`'s pipeline and then gives the other arm its new motion envelope, so that the rule holds
    /// whatever `f` does (a clutch hold, a new calibration).
    pub fn with_arm<T>(&mut self, i: usize, f: impl FnOnce(&mut Pipeline) -> T) -> T {
        let out = f(&mut self.arms[i]);
        self.publish(i);
        out
    }

    /// Takes one tracker pose per arm, the order alternating per pair (each arm's result as
    /// [`Pipeline::push_pose`]'s, in arm order).
    pub fn push_poses(&mut self, poses: [&TrackerPose; 2]) -> [Result<(), Rejected>; 2] {
        let [first, second] = if self.n_pushes.is_multiple_of(2) { [0, 1] } else { [1, 0] };
        self.n_pushes += 1;
        let a = self.arms[first].push_pose(poses[first]);
        self.publish(first);
        let b = self.arms[second].push_pose(poses[second]);
        self.publish(second);
        if first == 0 { [a, b] } else { [b, a] }
    }

    /// Which arm goes first in this period: `[0, 1]` on even periods, `[1, 0]` on odd ones (see the module
    /// documentation: who yields).
    fn order(&self) -> [usize; 2] {
        if self.n_periods.is_multiple_of(2) { [0, 1] } else { [1, 0] }
    }

    /// Takes one glove frame per arm (the fingers are not in the shared world).
    pub fn push_gloves(&mut self, frames: [&GloveFrame; 2]) -> [Result<(), Rejected>; 2] {
        [self.arms[0].push_glove(frames[0]), self.arms[1].push_glove(frames[1])]
    }

    /// Advances both arms one control period, the order alternating per period, and returns both rows (arm order).
    pub fn step(&mut self) -> [&TrajectoryRow; 2] {
        let [first, second] = self.order();
        self.arms[first].step();
        self.publish(first);
        self.arms[second].step();
        self.publish(second);
        self.n_periods += 1;
        [self.arms[0].row(), self.arms[1].row()]
    }

    /// The exact smallest distance of the shared world for the arms' current rows (m): each arm against itself,
    /// the body and the other arm (see [`SharedWorld::distances`]).
    pub fn min_distance(&mut self) -> MinDistance {
        let (n0, n1) = (self.arms[0].n_arm_joints(), self.arms[1].n_arm_joints());
        let q0 = &self.arms[0].row().pos[..n0];
        let q1 = &self.arms[1].row().pos[..n1];
        self.world.distances(q0, q1)
    }

    /// Gives the other arm arm `i`'s motion envelope ([`Pipeline::motion_envelope`]).
    fn publish(&mut self, i: usize) {
        let (a, b) = self.arms.split_at_mut(1);
        let (me, other) = if i == 0 { (&mut a[0], &mut b[0]) } else { (&mut b[0], &mut a[0]) };
        me.motion_envelope(&mut self.envelope);
        if !other.set_other_arm_envelope(&self.envelope) {
            // Cannot happen for two guarded arms of one body; the box of its motion is the fallback.
            let n = me.n_arm_joints();
            let (lo, hi) = (&mut self.lo[..n], &mut self.hi[..n]);
            me.motion_box(lo, hi);
            other.set_other_arm_box(lo, hi);
        }
    }
}

/// The redundancy resolution's rate of the arms of a [`Bimanual`], rad of arm angle per solve (per tracker pose;
/// the control loop's [`super::LOOP_REDUNDANCY_RATE_RAD`] when that is larger): the elbows swing away from each
/// other before the guard has to stop an arm.
pub const BIMANUAL_REDUNDANCY_RATE_RAD: f64 = 0.02;

/// The weight of the clearance term in the redundancy objective of the arms of a [`Bimanual`], per m (see
/// [`crate::ik::RedundancyObjective::clearance_weight`]): a hundred times the single arm's, so that it counts
/// against the loop's reference posture (weight 1e4 per mean squared half-range); measured, 10 and 1000 track
/// alike but for the hand-over's right arm (11.0 against 9.1 mm RMS).
pub const BIMANUAL_CLEARANCE_WEIGHT: f64 = 1000.0;

/// The IK settings of an arm in a shared world ([`Pipeline::set_shared_ik`]). Whatever they are, once the other
/// arm is set ([`Pipeline::set_other_arm_envelope`], [`Pipeline::set_other_arm_box`]) the redundancy objective's
/// clearance is the guard's model: the arm's own pairs, the body and the scene, and the other arm where its
/// envelope or box is (the smaller of the arm's own clearance and its distance to the other arm, m), updated in
/// place (no allocation) each time the other arm is set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SharedIk {
    /// The redundancy resolution's rate, rad per solve (the control loop's when that is larger).
    pub redundancy_rate_rad: f64,
    /// The weight of the objective's clearance term, per m.
    pub clearance_weight: f64,
}

impl Default for SharedIk {
    /// [`BIMANUAL_REDUNDANCY_RATE_RAD`] and [`BIMANUAL_CLEARANCE_WEIGHT`].
    fn default() -> SharedIk {
        SharedIk { redundancy_rate_rad: BIMANUAL_REDUNDANCY_RATE_RAD, clearance_weight: BIMANUAL_CLEARANCE_WEIGHT }
    }
}

impl SharedIk {
    /// The control loop's solver `solver` of a pipeline of `config` with these settings.
    pub(super) fn apply(&self, solver: Solver, config: &PipelineConfig) -> Solver {
        let mut objective = solver.objective().clone();
        objective.clearance_weight = self.clearance_weight;
        // The self-motion capped by the joints' velocity only (the solver's `self_motion_step_s`), not by one
        // solve's acceleration budget (no solve period), and moving while the target moves: with the loop's
        // budgeted self-motion the elbows swung too slowly to leave each other's way (both-reach left an arm stuck
        // 118 mm from its target; with the loop's session-9 settings, which keep the parameter still while the
        // target moves, 73 mm; BENCHMARKS.md "Session 9: issue 19, the arms track"). The trajectory generator keeps
        // every row inside the limits either way.
        let rate = solver.config().redundancy_rate_rad.max(self.redundancy_rate_rad);
        // Without the loop's nearly still test: these arms' self-motion acts while the target moves anyway, and a
        // nearly still target's goal (the arc's global best, found again every solve) pulled the arms off their
        // way around each other (measured, glove-emulator's bimanual test: handover 3.9 / 9.1 -> 9.1 / 7.9 mm RMS,
        // lag 35 / 64 -> 100 / 100 ms; cross 51.3 / 84.1 -> 124.7 / 16.8 mm).
        let ik = crate::ik::SolverConfig {
            solve_period_s: 0.0,
            redundancy_rate_rad: rate,
            near_still_m: 0.0,
            near_still_rad: 0.0,
            near_still_solves: 0,
            ..*solver.config()
        };
        let mut solver = Solver::with_config(&config.robot.arm, ik);
        solver.set_objective(objective);
        solver
    }
}

/// The configuration a pipeline of `config` starts at, rad (as [`Pipeline::new`] chooses it).
fn start_of(config: &PipelineConfig) -> Vec<f64> {
    let limits = config.robot.arm.limits();
    let q = match (&config.home_q, config.calibration.as_ref().and_then(|c| c.reference_q.as_ref())) {
        (Some(q), _) => q.clone(),
        (None, Some(q)) if q.len() == limits.len() => q.clone(),
        _ => super::default_home(&limits),
    };
    q.iter().zip(&limits).map(|(v, l)| l.clamp(*v)).collect()
}

/// How far each arm's reference configuration in the shared calibration keeps from the body, the mid-plane, m.
pub const REFERENCE_CLEARANCE_M: f64 = 0.08;

/// The clearance model of an arm's reference configuration in the shared calibration: its body and the body's
/// mid-plane (`y = 0` of the body frame) as a wall on the other arm's side, with the default margin and target
/// buffer, so that each arm's reference stays on its own side of the body and the two references keep twice that
/// from each other (without it the search put both upper arms across the chest, into each other).
fn midplane_clearance(robot: &Robot) -> Result<(CollisionModel, f64), BimanualError> {
    let shoulder = super::robot_shoulder(robot, &super::default_home(&robot.arm.limits()));
    let sign = if shoulder[1] >= 0.0 { 1.0 } else { -1.0 };
    let text = format!("[[plane]]\nname = \"midplane\"\nnormal = [0.0, {sign:.1}, 0.0]\noffset = 0.0\n");
    let scene = Scene::from_toml_str(&text).map_err(CollisionError::from)?;
    let model = robot.collision_model(&scene)?;
    Ok((model, REFERENCE_CLEARANCE_M))
}

/// The shared calibration (see the module documentation): each arm's [`Calibration::fit`] with the operator's
/// body centre as the operator "shoulder" and the robot's body origin (the world frame's origin, the mid-point
/// between the shoulders of a [`Body`]) as the robot "shoulder", and one scale for both, so both calibrations
/// hold the same map. `clear`: each arm's guard model and clearance for its reference configuration.
fn shared_calibration_from(
    references: [&[TrackerPose]; 2],
    robots: [&Robot; 2],
    operator: &OperatorPair,
    homes: [&[f64]; 2],
    clear: [Option<(&CollisionModel, f64)>; 2],
) -> Result<[Calibration; 2], BimanualError> {
    // One arm length for both (the shorter, so that both arms' reach is kept).
    let arm_m = robot_arm_length(robots[0]).min(robot_arm_length(robots[1]));
    let mut out = Vec::new();
    let op = OperatorBody { shoulder: operator.centre(), arm_m: operator.arm_m };
    for arm in 0..2 {
        let fit = |seed: &[f64]| {
            let robot = RobotReference {
                shoulder: [0.0; 3],
                arm_m,
                clearance: clear[arm],
                ..robot_reference(robots[arm], seed)
            };
            Calibration::fit(references[arm], &op, &robot)
        };
        // The second arm first tries the first arm's reference configuration as its seed: for a body whose arms
        // are mirror images (and an operator whose hands are), it is the mirrored posture, and both arms then move
        // alike (seeded from its own home, the right arm of `ar601` took another posture, and tracked worse).
        let first_ref =
            out.first().and_then(|c: &Calibration| c.reference_q.clone()).filter(|q| q.len() == homes[arm].len());
        let mut cal = match first_ref.map(|q| fit(&q)) {
            Some(Ok(c)) => c,
            _ => fit(homes[arm]).map_err(|source| BimanualError::Calibration { arm, source })?,
        };
        // The search is a local descent with the clearance as a soft cost: when its reference breaks the
        // clearance, search again from seeds with the shoulder turned (deterministic), and keep the first clear one.
        if let Some((model, c)) = clear[arm] {
            let clear_of = |cal: &Calibration| cal.reference_q.as_ref().is_some_and(|q| model.min_distance(q) >= c);
            let seeds = (1..=12).map(|k| {
                let mut q = homes[arm].to_vec();
                let turn = 0.3 * f64::from((k + 1) / 2) * if k % 2 == 0 { -1.0 } else { 1.0 };
                q[0] += turn;
                if q.len() > 2 {
                    q[2] -= turn;
                }
                let limits = robots[arm].arm.limits();
                q.iter().zip(&limits).map(|(v, l)| l.clamp(*v)).collect::<Vec<f64>>()
            });
            if !clear_of(&cal) {
                for seed in seeds {
                    if let Ok(c) = fit(&seed)
                        && clear_of(&c)
                    {
                        cal = c;
                        break;
                    }
                }
            }
        }
        out.push(cal);
    }
    let [a, b]: [Calibration; 2] = out.try_into().map_err(|_| BimanualError::NoGuard { arm: 0 })?;
    Ok([a, b])
}

/// The exact collision world of two arms on one body, for reports and tests: the first arm's model with the
/// second arm's capsules placed exactly (no box), and the second arm's own model (self and body).
#[derive(Debug, Clone)]
pub struct SharedWorld {
    first: CollisionModel,
    second: CollisionModel,
    none: Vec<f64>,
}

impl SharedWorld {
    /// The world of two arms whose robots share a world frame.
    pub fn new(robots: [&Robot; 2]) -> Result<SharedWorld, CollisionError> {
        let mut first = robots[0].collision_model(&Scene::empty())?;
        let second = robots[1].collision_model(&Scene::empty())?;
        first.add_other_arm(&second, "other");
        let none = vec![0.0; second.n_bodies()];
        Ok(SharedWorld { first, second, none })
    }

    /// The smallest distance over every pair of the world for the arms at `q0`, `q1` (rad): each arm's self pairs
    /// and body pairs, and every pair of a first-arm shape with a second-arm shape, m.
    pub fn distances(&mut self, q0: &[f64], q1: &[f64]) -> MinDistance {
        if !self.first.place_other_arm(&self.second, q1, &self.none) {
            return MinDistance { distance_m: f64::NEG_INFINITY, pair: None };
        }
        let a = self.first.distances(q0);
        let b = self.second.distances(q1);
        if b.distance_m < a.distance_m { b } else { a }
    }

    /// The smallest distance between the two arms alone (no self or body pairs), m.
    pub fn arm_distance(&mut self, q0: &[f64], q1: &[f64]) -> f64 {
        if !self.first.place_other_arm(&self.second, q1, &self.none) {
            return f64::NEG_INFINITY;
        }
        let mut d = vec![0.0; self.first.n_pairs()];
        self.first.pair_distances(q0, &mut d);
        let names = self.first.checked_pairs();
        names
            .iter()
            .zip(&d)
            .filter(|((_, b), _)| b.starts_with("other."))
            .map(|(_, d)| *d)
            .fold(f64::INFINITY, f64::min)
    }
}

/// A capsule from its stored form `[a, b, r]` (m).
pub(crate) fn capsule_from(c: &[f64; 7]) -> Capsule {
    Capsule { a: Vector3::new(c[0], c[1], c[2]), b: Vector3::new(c[3], c[4], c[5]), r: c[6] }
}

impl Pipeline {
    /// Sets (or clears) the IK settings of an arm in a shared world (see [`SharedIk`]); the solver is rebuilt
    /// with them (its tracking state restarts from the arm's current target).
    pub fn set_shared_ik(&mut self, shared: Option<SharedIk>) {
        if self.shared_ik == shared {
            return;
        }
        self.shared_ik = shared;
        if let Some(cache) = self.cache.0.as_mut() {
            cache.solver = super::loop_solver(&self.config, &self.calibration, shared);
        }
        self.sync_ik_clearance();
    }

    /// The IK settings of an arm in a shared world, when set.
    pub fn shared_ik(&self) -> Option<SharedIk> {
        self.shared_ik
    }

    /// Gives the redundancy objective the guard's model as its clearance (see [`SharedIk`]): the other arm's
    /// capsules copied in place into the objective's model (allocates only the first time, or when the
    /// objective's model is shared).
    fn sync_ik_clearance(&mut self) {
        if self.guard_mut().is_none_or(|g| !g.model.has_other_arm()) {
            return;
        }
        self.cache();
        let (Some(g), Some(c)) = (self.guard.0.as_deref(), self.cache.0.as_deref_mut()) else {
            return;
        };
        let mut objective = c.solver.objective().clone();
        objective.clearance = None;
        // The solver lets go of its reference, so that the model can be updated in place.
        c.solver.set_objective(objective.clone());
        let updated = c
            .shared_clearance
            .as_mut()
            .and_then(std::sync::Arc::get_mut)
            .is_some_and(|m| m.copy_other_arm_from(&g.model));
        if !updated {
            c.shared_clearance = Some(std::sync::Arc::new(g.model.clone()));
        }
        objective.clearance = c.shared_clearance.clone().map(|m| m as std::sync::Arc<dyn crate::ik::Clearance>);
        c.solver.set_objective(objective);
    }

    /// The other arm of a shared world (see [`OtherArm`]) at rest at `q` (rad): [`Pipeline::set_other_arm_box`]
    /// with `lo = hi = q`.
    pub fn set_other_arm(&mut self, q: &[f64]) -> bool {
        self.set_other_arm_box(q, q)
    }

    /// The other arm of a shared world anywhere in the joint box `[lo, hi]` (rad, per joint): from now on every
    /// plan and row check of this arm keeps the margin against the other arm wherever it is in the box (see the
    /// module documentation; the latest box replaces the one before). A box that holds every row the other arm
    /// gives until the next call is the caller's to give ([`Pipeline::motion_box`] of the other pipeline). A wrong
    /// length or a non-finite value puts the other arm anywhere inside its joint limits (fail-safe: the arm then
    /// keeps clear of the other arm's whole reach) and returns `false`; `false` too without a guard or without
    /// [`SafetyConfig::other_arm`].
    pub fn set_other_arm_box(&mut self, lo: &[f64], hi: &[f64]) -> bool {
        let ok = self.guard_mut().is_some_and(|g| g.set_other_box(lo, hi));
        if ok {
            match &mut self.other_arm_box {
                Some((l, h)) if l.len() == lo.len() && h.len() == hi.len() => {
                    l.copy_from_slice(lo);
                    h.copy_from_slice(hi);
                }
                slot => *slot = Some((lo.to_vec(), hi.to_vec())),
            }
            self.other_arm_capsules = None;
        } else if let Some(g) = self.guard.0.as_deref_mut() {
            let limits = self.config.safety.as_ref().and_then(|s| s.other_arm.as_ref()).map(|o| o.robot.arm.limits());
            if let Some(limits) = limits {
                let (l, h): (Vec<f64>, Vec<f64>) = limits.iter().map(|l| (l.min, l.max)).unzip();
                g.set_other_box(&l, &h);
                self.other_arm_box = Some((l, h));
                self.other_arm_capsules = None;
            }
        }
        self.sync_ik_clearance();
        ok
    }

    /// The other arm of a shared world as an envelope: one capsule per moving shape of the other arm (world frame,
    /// its [`Pipeline::motion_envelope`]), each holding that shape wherever the other arm goes until the next call.
    /// From now on every plan and row check of this arm keeps the margin against them (the latest envelope or box
    /// replaces the one before). Bad capsules (wrong count, not finite, negative radius) put the other arm anywhere
    /// inside its joint limits (fail-safe) and return `false`; `false` too without a guard or another arm.
    pub fn set_other_arm_envelope(&mut self, caps: &[Capsule]) -> bool {
        let ok = self.guard_mut().is_some_and(|g| g.set_other_capsules(caps));
        if ok {
            let flat = caps.iter().map(|c| [c.a.x, c.a.y, c.a.z, c.b.x, c.b.y, c.b.z, c.r]);
            match &mut self.other_arm_capsules {
                Some(v) if v.len() == caps.len() => v.iter_mut().zip(flat).for_each(|(o, c)| *o = c),
                slot => *slot = Some(flat.collect()),
            }
            self.other_arm_box = None;
            self.sync_ik_clearance();
        } else {
            self.set_other_arm_box(&[], &[]);
        }
        ok
    }

    /// This arm's motion envelope (see [`super::guard`]'s `motion_envelope`): one world-frame capsule per moving
    /// shape of its collision model, holding the shape at every row the arm gives from now on while its current
    /// plan stands, and in a stop begun at any of them. Into `out` (cleared first); empty without a guard.
    pub fn motion_envelope(&mut self, out: &mut Vec<Capsule>) {
        out.clear();
        self.guard_mut();
        if let Some(g) = self.guard.0.as_deref_mut() {
            g.motion_envelope(&self.arm, out);
        }
    }

    /// This arm's motion box (rad, into `lo`, `hi`, one value per arm joint): a joint box that holds every row the
    /// arm gives from now on while its current plan stands, including a stop begun at any of them (see the module
    /// documentation). Without a guard, the same box computed on a fresh copy.
    pub fn motion_box(&mut self, lo: &mut [f64], hi: &mut [f64]) {
        self.guard_mut();
        match self.guard.0.as_deref_mut() {
            Some(g) => g.motion_box(&self.arm, lo, hi),
            None => {
                let model = self.config.robot.collision_model(&Scene::empty());
                let safety = SafetyConfig::new(Scene::empty());
                if let Ok(mut g) =
                    model.map_err(super::GuardError::from).and_then(|m| super::guard::Guard::new(m, &safety))
                {
                    g.motion_box(&self.arm, lo, hi);
                }
            }
        }
    }
}

#[cfg(test)]
#[path = "bimanual_tests.rs"]
mod tests;
