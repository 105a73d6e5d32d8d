//! Several pairs of one bridge, each with its own robot, and the shared collision world of the two arms of one
//! body.
//!
//! [`pair_factory`] makes each pair's controller from its own [`PipelineSettings`] (its robot). When two pairs
//! drive the two arms of one body preset on one robot key (`--pair alice/left=ar601/left --pair
//! alice/right=ar601/right`), their
//! pipelines share one collision world, as `teleglove_core::pipeline::Bimanual` runs it: each arm's guard has the
//! body and the other arm as obstacles, the other arm as its **motion envelope** (capsules holding every row its current plan
//! gives until rest and any stop from them: `Pipeline::motion_envelope`). The two pairs run on their own threads (each
//! glove's frames step its pair), so the world is one mutex: every call into an arm's pipeline (a glove frame, a
//! pose, a control period, a clutch input) takes it, first gives the arm the other arm's newest motion envelope
//! (`Pipeline::set_other_arm_envelope`) and afterwards publishes the arm's own when the arm took a new plan (the envelope
//! published before holds every row of an unchanged plan until rest, so it stays valid; making it is the
//! expensive part, a step of the plan's copy per row until rest). Then, as in `Bimanual`, every new plan
//! of an arm is checked against an envelope that holds every row the other arm can give while its plan stands, so no
//! pair of rows comes under the margin.
//!
//! **Who yields** in the bridge: the arm whose call comes second (first come, first served), as within a period of
//! `Bimanual`; but where `Bimanual` alternates which arm comes first by count, the bridge takes the calls in the
//! order they arrive (holding one glove's frame or pose back for the other's would add that wait to its arm's
//! latency). For safety the order is equivalent: the induction above does not depend on it (each new plan is checked
//! against the other arm's newest envelope under the world's lock; test
//! `two_pairs_of_one_body_keep_the_margin_between_the_arms`, the order changing every 7 periods). For who yields it
//! is not: with two gloves at a steady phase, the arm whose frames and poses arrive later yields whenever both move
//! into each other at once (test `the_arm_whose_call_comes_second_yields`). Each arm's operator hand is its side's (the mirrored arm's
//! operator hand mirrored), and both arms share one calibration (`Bimanual::nominal_calibration`: one map from the
//! operator's body centre to the body's, so the distance between the hands is kept, scaled).
//!
//! An arm of a body paired alone (`--pair alice/left=ar601/left`) is the single-arm preset: the other arm at rest
//! as a fixed obstacle (`teleglove_core::robot::Body::arm_robot`).

use std::sync::{Arc, Mutex};

use teleglove_core::{
    frame::{GloveFrame, TrackerPose},
    hand::HandModel,
    limits::JointLimits,
    pipeline::{
        Bimanual, Pipeline, PipelineConfig, Rejected,
        bimanual::OperatorPair,
        engage::{ClutchInput, EngageState},
    },
    robot::{Body, BodyArm},
    robot_source::RobotSource,
};

use crate::{
    Error,
    bridge::{Controller, Row},
    controller::{PipelineController, PipelineSettings},
    keys::Pair,
};

/// A factory for [`crate::bridge::Bridge::start`]: each pair's controller from its own settings; the two arms of
/// one body preset, when both are paired, in one shared world (see the module documentation).
pub fn pair_factory(
    settings: Vec<(Pair, PipelineSettings)>,
) -> impl Fn(&Pair) -> Result<Box<dyn Controller>, Error> + Send + Sync {
    // The shared worlds, built at once: pairs whose robots are two arms of one body.
    let mut worlds: Vec<(Pair, Mutex<Option<WorldController>>)> = Vec::new();
    let mut error: Option<String> = None;
    let mut done = vec![false; settings.len()];
    for i in 0..settings.len() {
        let Some((body, arm_i, _)) = body_arm(&settings[i].1.robot) else { continue };
        // The partner: another arm of the same body preset on the same robot key (`ar601/left`, `ar601/right`).
        let partner = (i + 1..settings.len()).find(|&j| {
            !done[j]
                && settings[j].0.robot.robot == settings[i].0.robot.robot
                && body_arm(&settings[j].1.robot).is_some_and(|(b, a, _)| b.name == body.name && a != arm_i)
        });
        let Some(j) = partner.filter(|_| !done[i]) else { continue };
        done[i] = true;
        done[j] = true;
        match shared_world(&body, [&settings[i].1, &settings[j].1]) {
            Ok([a, b]) => {
                worlds.push((settings[i].0.clone(), Mutex::new(Some(a))));
                worlds.push((settings[j].0.clone(), Mutex::new(Some(b))));
            }
            Err(e) => error = Some(format!("{} and {}: {e}", settings[i].0, settings[j].0)),
        }
    }
    let factories: Vec<_> = settings.into_iter().map(|(p, s)| (p, s.factory())).collect();
    move |pair: &Pair| {
        if let Some(e) = &error {
            return Err(Error::Controller { pair: pair.to_string(), message: format!("shared world: {e}") });
        }
        if let Some((_, slot)) = worlds.iter().find(|(p, _)| p == pair) {
            let taken = slot.lock().unwrap_or_else(|e| e.into_inner()).take();
            return taken.map(|c| Box::new(c) as Box<dyn Controller>).ok_or_else(|| Error::Controller {
                pair: pair.to_string(),
                message: "its shared-world controller was taken already (a pair given twice?)".into(),
            });
        }
        let (_, f) = factories
            .iter()
            .find(|(p, _)| p == pair)
            .ok_or_else(|| Error::Controller { pair: pair.to_string(), message: "no settings for this pair".into() })?;
        f(pair)
    }
}

/// The arm `spec` of a body preset (`ar601/left`), as the shared world has it: the body and the arm's own links and
/// hand, without the other arms at rest that the single-arm preset [`teleglove_core::robot::Body::arm_robot`] adds
/// (in a shared world the other arms are where their commands put them). With it, the body and the arm's name.
/// `None` for any other robot.
pub fn body_arm(source: &RobotSource) -> Option<(Body, String, BodyArm)> {
    let RobotSource::Preset(spec) = source else { return None };
    let (body, arm) = spec.split_once('/')?;
    let body = Body::preset(body).ok()?;
    let arm_spec = body.arm(arm).ok()?.clone();
    Some((body, arm.to_owned(), arm_spec))
}

/// The pipeline configuration of one arm of a shared world: `settings` (rates, hand length, guard, clutch, scene)
/// on the arm's shared-world robot, with its side's operator hand; the calibration is set by [`shared_world`].
fn arm_config(arm: &BodyArm, settings: &PipelineSettings) -> Result<PipelineConfig, Error> {
    let err = |message: String| Error::Controller { pair: String::new(), message };
    let mut cfg = settings.config()?;
    let hand = HandModel::human(settings.hand_length_m).map_err(|e| err(e.to_string()))?;
    // The mirrored arm is driven by the other hand, the mirror image of the first.
    cfg.operator_hand = if arm.mirrored { hand.mirrored() } else { hand };
    cfg.robot = arm.robot.clone();
    cfg.safety = match (settings.guard, &settings.scene) {
        (false, _) => None,
        (true, Some(scene)) => Some(teleglove_core::pipeline::SafetyConfig::new(scene.clone())),
        (true, None) => teleglove_core::pipeline::guard_of_preset(&cfg.robot)
            .or_else(|| Some(teleglove_core::pipeline::SafetyConfig::new(teleglove_core::collision::Scene::empty()))),
    };
    Ok(cfg)
}

/// The two pipelines of one shared world as they start (`settings[0]` the first arm's, `settings[1]` the
/// second's; both robots arms of `body`): the shared-world robots, each side's operator hand, the shared nominal
/// calibration, each with the other arm as its guard's moving obstacle.
pub fn shared_pipelines(body: &Body, settings: [&PipelineSettings; 2]) -> Result<Bimanual, Error> {
    let err = |message: String| Error::Controller { pair: String::new(), message };
    let arms: Vec<BodyArm> = settings
        .iter()
        .map(|s| {
            body_arm(&s.robot)
                .map(|(_, _, a)| a)
                .ok_or_else(|| err(format!("{:?} is no arm of {}", s.robot, body.name)))
        })
        .collect::<Result<_, _>>()?;
    let mut configs = [arm_config(&arms[0], settings[0])?, arm_config(&arms[1], settings[1])?];
    if settings.iter().any(|s| s.calibration.is_some()) {
        return Err(err("a saved calibration is for one arm; two arms of one body share the nominal one".into()));
    }
    let side = |a: &BodyArm| usize::from(a.mirrored);
    let cals = Bimanual::nominal_calibration([&configs[0].robot, &configs[1].robot], &OperatorPair::default())
        .map_err(|e| err(e.to_string()))?;
    for ((c, cal), arm) in configs.iter_mut().zip(cals).zip(&arms) {
        c.operator = teleglove_core::pipeline::OperatorBody {
            shoulder: OperatorPair::default().shoulder(side(arm)),
            ..c.operator
        };
        c.home_q = cal.reference_q.clone();
        c.calibration = Some(cal);
    }
    let [c0, c1] = configs;
    Bimanual::new(c0, c1).map_err(|e| err(e.to_string()))
}

/// The two controllers of one shared world: `settings[0]` drives the first arm, `settings[1]` the second (what
/// [`pair_factory`] gives the two pairs; public for in-process drivers such as `cli/examples/world_cost.rs`).
pub fn shared_world(body: &Body, settings: [&PipelineSettings; 2]) -> Result<[WorldController; 2], Error> {
    let bimanual = shared_pipelines(body, settings)?;
    let world = Arc::new(Mutex::new(WorldState::default()));
    let make = |i: usize| {
        let pipeline = bimanual.arm(i).clone();
        let mut c = WorldController {
            inner: PipelineController::with_clutch(pipeline, settings[i].clutch),
            world: world.clone(),
            me: i,
            seen: 0,
            plans: 0,
            envelope: Vec::new(),
            cost: EnvelopeCost::default(),
        };
        c.publish(&mut c.world.clone().lock().unwrap_or_else(|e| e.into_inner()));
        c
    };
    Ok([make(0), make(1)])
}

/// The newest motion envelope of each arm of a shared world (capsules in the body frame, m) and how many it
/// published.
#[derive(Debug, Default)]
struct WorldState {
    envelopes: [Vec<teleglove_core::collision::Capsule>; 2],
    version: [u64; 2],
}

/// One arm's controller in a shared world (see the module documentation).
#[derive(Debug)]
pub struct WorldController {
    inner: PipelineController,
    world: Arc<Mutex<WorldState>>,
    /// This arm's index in the world (0, 1).
    me: usize,
    /// The other arm's envelope version this arm's guard has.
    seen: u64,
    /// The arm plans taken when this arm's envelope was last published.
    plans: u64,
    /// Scratch for this arm's motion envelope.
    envelope: Vec<teleglove_core::collision::Capsule>,
    /// What making this arm's envelopes cost.
    cost: EnvelopeCost,
}

/// What making one arm's motion envelopes cost (wall clock, with the world's lock held).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EnvelopeCost {
    /// Envelopes made.
    pub n: u64,
    /// Their time, in total and the longest one, µs.
    pub total_us: f64,
    pub max_us: f64,
}

impl WorldController {
    /// Runs `f` on the arm inside the world: the other arm's newest envelope first, this arm's new envelope after.
    fn within<T>(&mut self, f: impl FnOnce(&mut PipelineController) -> T) -> T {
        let world = self.world.clone();
        let mut w = world.lock().unwrap_or_else(|e| e.into_inner());
        let other = 1 - self.me;
        if w.version[other] != self.seen {
            self.inner.pipeline_mut().set_other_arm_envelope(&w.envelopes[other]);
            self.seen = w.version[other];
        }
        let out = f(&mut self.inner);
        // The published envelope holds every row of the arm's current plan until rest; it needs to be made again only
        // when the arm took a new plan (a new target, a stop, a guard's cut), which a motion envelope then covers.
        let plans = self.inner.pipeline().stats().arm.n_plans;
        if plans != self.plans {
            self.publish(&mut w);
        }
        out
    }

    fn publish(&mut self, w: &mut WorldState) {
        self.plans = self.inner.pipeline().stats().arm.n_plans;
        let t0 = std::time::Instant::now();
        self.inner.pipeline_mut().motion_envelope(&mut self.envelope);
        let us = t0.elapsed().as_secs_f64() * 1e6;
        self.cost.n += 1;
        self.cost.total_us += us;
        self.cost.max_us = self.cost.max_us.max(us);
        w.envelopes[self.me].clone_from(&self.envelope);
        w.version[self.me] += 1;
    }

    /// What making this arm's motion envelopes cost so far.
    pub fn envelope_cost(&self) -> EnvelopeCost {
        self.cost
    }

    /// The pipeline.
    pub fn pipeline(&self) -> &Pipeline {
        self.inner.pipeline()
    }
}

impl Controller for WorldController {
    fn joint_names(&self) -> Vec<String> {
        self.inner.joint_names()
    }
    fn limits(&self) -> Vec<JointLimits> {
        self.inner.limits()
    }
    fn period_s(&self) -> f64 {
        self.inner.period_s()
    }
    fn push_glove(&mut self, frame: &GloveFrame) -> Result<(), Rejected> {
        self.within(|c| c.push_glove(frame))
    }
    fn push_pose(&mut self, pose: &TrackerPose) -> Result<(), Rejected> {
        self.within(|c| c.push_pose(pose))
    }
    fn stop(&mut self) {
        self.within(|c| c.stop());
    }
    fn clutch(&mut self, input: ClutchInput) -> EngageState {
        let state = self.within(|c| c.clutch(input));
        // A clutch input may re-anchor the mapping: publish the envelope again whatever the plans.
        let world = self.world.clone();
        self.publish(&mut world.lock().unwrap_or_else(|e| e.into_inner()));
        state
    }
    fn engage_state(&self) -> EngageState {
        self.inner.engage_state()
    }
    fn step(&mut self, row: &mut Row) {
        self.within(|c| c.step(row));
    }
    fn arm_joints(&self) -> usize {
        self.inner.arm_joints()
    }
    fn time_s(&self) -> Option<f64> {
        self.inner.time_s()
    }
    fn preview(&mut self, ahead: u64, row: &mut Row) -> Option<bool> {
        self.within(|c| c.preview(ahead, row))
    }
    fn start_at(&mut self, _measured: &[f64]) -> Result<(), String> {
        Err("an arm of a shared world cannot start from a measured configuration (closed loop) yet".into())
    }
}

#[cfg(test)]
mod tests {
    use teleglove_core::{
        frame::GloveData,
        pipeline::{bimanual::SharedWorld, bimanual::mirror_orientation, calibration::NOMINAL_HAND_ORIENTATION},
    };

    use super::*;

    fn pairs() -> Vec<(Pair, PipelineSettings)> {
        ["left", "right"]
            .iter()
            .map(|arm| {
                let pair: Pair = format!("alice/{arm}=ar601/{arm}").parse().unwrap();
                let robot = pair.robot.source_with(None);
                (pair, PipelineSettings { robot, ..PipelineSettings::default() })
            })
            .collect()
    }

    /// The hands of an operator who crosses them in front of the chest: each from straight ahead of its shoulder
    /// across the body to 0.2 m beyond the middle (operator frame, m), over 2 s, then held.
    fn crossing_pose(side: usize, k: u64) -> TrackerPose {
        let s = OperatorPair::default().shoulder(side);
        let f = (k as f64 / 200.0).min(1.0);
        let y = s[1] + f * (-s[1] - s[1].signum() * 0.2);
        let orientation =
            if side == 0 { NOMINAL_HAND_ORIENTATION } else { mirror_orientation(NOMINAL_HAND_ORIENTATION) };
        TrackerPose { seq: k, t: k as f64 * 0.01, position: [s[0] + 0.45, y, s[2] + 0.1], orientation }
    }

    /// Runs both arms' controllers for 3 s at 1 kHz with 100 Hz poses of crossing hands, the arms stepped in turns
    /// as two glove threads would; returns the smallest exact distance between the arms' rows (m).
    fn cross(controllers: &mut [Box<dyn Controller>], robots: [&teleglove_core::robot::Robot; 2]) -> f64 {
        // The order of the arms changes from period to period, as the arrival of two gloves' frames does.
        cross_in_order(controllers, robots, |k| if (k / 7) % 2 == 0 { [0, 1] } else { [1, 0] })
    }

    /// [`cross`] with the arms' calls in period `k` in the order `order(k)`.
    fn cross_in_order<C: std::ops::DerefMut<Target = dyn Controller>>(
        controllers: &mut [C],
        robots: [&teleglove_core::robot::Robot; 2],
        order: impl Fn(u64) -> [usize; 2],
    ) -> f64 {
        let mut world = SharedWorld::new(robots).unwrap();
        let mut rows = [Row::default(), Row::default()];
        let mut min = f64::INFINITY;
        let mut moved = [0.0_f64; 2];
        let mut first: [Option<Vec<f64>>; 2] = [None, None];
        for k in 0..3000u64 {
            for i in order(k) {
                if k % 10 == 0 {
                    let frame = GloveFrame {
                        seq: k / 10,
                        t: k as f64 * 1e-3,
                        data: GloveData::Joints { angles: [[0.2; 3]; 5] },
                    };
                    controllers[i].push_glove(&frame).unwrap();
                    controllers[i].push_pose(&crossing_pose(i, k / 10)).unwrap();
                }
                controllers[i].step(&mut rows[i]);
                let q = rows[i].pos[..7].to_vec();
                let start = first[i].get_or_insert_with(|| q.clone());
                moved[i] = moved[i].max(q.iter().zip(start.iter()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max));
            }
            min = min.min(world.arm_distance(&rows[0].pos[..7], &rows[1].pos[..7]));
        }
        assert!(moved.iter().all(|m| *m > 0.1), "both arms move: {moved:?} rad");
        min
    }

    /// The two pairs of one body share one world: crossing hands bring the arms to the margin between them and
    /// no closer, whatever the order of their steps; without the shared world (each arm's guard with the other
    /// arm at rest) the same hands bring the arms closer than the margin, so the shared world is what keeps them
    /// apart.
    #[test]
    fn two_pairs_of_one_body_keep_the_margin_between_the_arms() {
        let body = Body::preset("ar601").unwrap();
        let robots = [&body.arm("left").unwrap().robot, &body.arm("right").unwrap().robot];
        let settings = pairs();
        let factory = pair_factory(settings.clone());
        let mut shared: Vec<_> = settings.iter().map(|(p, _)| factory(p).unwrap()).collect();
        let d = cross(&mut shared, robots);
        eprintln!("shared world: smallest distance between the arms {:.1} mm", d * 1e3);
        assert!(d >= teleglove_core::collision::DEFAULT_SAFETY_MARGIN_M - 1e-9, "{d} m");

        // Each pair alone: the single-arm presets, the other arm at rest.
        let mut alone: Vec<_> = settings.iter().map(|(p, s)| s.clone().factory()(p).unwrap()).collect();
        let d_alone = cross(&mut alone, robots);
        eprintln!("without the shared world: {:.1} mm", d_alone * 1e3);
        assert!(d_alone < teleglove_core::collision::DEFAULT_SAFETY_MARGIN_M, "{d_alone} m");
    }

    /// Which pairs share a world: the two arms of one body on one robot key; an arm alone, two arms on different
    /// keys, or a pair given twice do not.
    #[test]
    fn only_both_arms_of_one_body_on_one_key_share_a_world() {
        let s = |pair: &str| {
            let pair: Pair = pair.parse().unwrap();
            let robot = pair.robot.source_with(None);
            (pair, PipelineSettings { robot, ..PipelineSettings::default() })
        };
        let factory = pair_factory(vec![s("a/left=ar601/left"), s("b/right=other/right"), s("c/x=paper/arm")]);
        for p in ["a/left=ar601/left", "b/right=other/right", "c/x=paper/arm"] {
            assert!(factory(&p.parse().unwrap()).is_ok(), "{p}");
        }
        let lone = |p: &str| body_arm(&p.parse::<Pair>().unwrap().robot.source_with(None)).is_some();
        assert!(lone("a/left=ar601/left"));
        assert!(!lone("c/x=paper/arm"));
    }

    /// The bridge's yield rule, stated: the arm whose call comes second yields. The crossing hands, both arms
    /// moving into each other at once, with one arm's glove always first: the other arm's targets are the ones
    /// the guard cuts (it yields); with the order turned round, the first arm yields. Either way the margin holds
    /// (the rule's induction does not depend on the order).
    #[test]
    fn the_arm_whose_call_comes_second_yields() {
        let body = Body::preset("ar601").unwrap();
        let robots = [&body.arm("left").unwrap().robot, &body.arm("right").unwrap().robot];
        let mut cut = Vec::new();
        for first in [0usize, 1] {
            let settings = pairs();
            let [mut a, mut b] = shared_world(&body, [&settings[0].1, &settings[1].1]).unwrap();
            let mut arms: Vec<&mut dyn Controller> = vec![&mut a, &mut b];
            let d = cross_in_order(&mut arms, robots, |_| [first, 1 - first]);
            assert!(d >= teleglove_core::collision::DEFAULT_SAFETY_MARGIN_M - 1e-9, "{d} m");
            // The guard's cut targets of each arm.
            let n = [a.pipeline().stats().n_guarded_targets, b.pipeline().stats().n_guarded_targets];
            eprintln!("arm {first} first: guarded targets {n:?}, closest {:.1} mm", d * 1e3);
            cut.push(n);
        }
        assert!(cut[0][1] > cut[0][0], "left first: the right arm yields, {:?}", cut[0]);
        assert!(cut[1][0] > cut[1][1], "right first: the left arm yields, {:?}", cut[1]);
    }
}
