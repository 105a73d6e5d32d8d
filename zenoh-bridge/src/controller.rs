//! The core pipeline as the bridge's [`Controller`].

use teleglove_core::{
    frame::{GloveFrame, TrackerPose},
    hand::HandModel,
    limits::JointLimits,
    pipeline::{
        Pipeline, PipelineConfig, Rejected, SavedCalibration,
        engage::{Clutch, ClutchConfig, ClutchInput, EngageState},
    },
    robot_source::RobotSource,
};

use crate::{
    Error,
    bridge::{Controller, Row},
    keys::Pair,
};

/// One pair's [`Pipeline`].
#[derive(Debug)]
pub struct PipelineController {
    pipeline: Pipeline,
    /// The operator's clutch and the arm's latched stop, between the inputs and the pipeline.
    clutch: Clutch,
}

impl PipelineController {
    /// Wraps a pipeline.
    pub fn new(pipeline: Pipeline) -> PipelineController {
        PipelineController::with_clutch(pipeline, ClutchConfig::default())
    }
    /// Wraps a pipeline behind a clutch with these settings.
    pub fn with_clutch(pipeline: Pipeline, clutch: ClutchConfig) -> PipelineController {
        PipelineController { pipeline, clutch: Clutch::new(clutch) }
    }
    /// The pipeline.
    pub fn pipeline(&self) -> &Pipeline {
        &self.pipeline
    }
    /// The pipeline, to change (the shared world of two arms: `crate::world`).
    pub fn pipeline_mut(&mut self) -> &mut Pipeline {
        &mut self.pipeline
    }
}

impl Controller for PipelineController {
    fn joint_names(&self) -> Vec<String> {
        self.pipeline.joint_names().to_vec()
    }
    fn limits(&self) -> Vec<JointLimits> {
        self.pipeline.joint_limits()
    }
    fn period_s(&self) -> f64 {
        self.pipeline.control_period_s()
    }
    fn push_glove(&mut self, frame: &GloveFrame) -> Result<(), Rejected> {
        self.clutch.push_glove(&mut self.pipeline, frame).map(|_| ())
    }
    fn push_pose(&mut self, pose: &TrackerPose) -> Result<(), Rejected> {
        self.clutch.push_pose(&mut self.pipeline, pose)
    }
    fn clutch(&mut self, input: ClutchInput) -> EngageState {
        self.clutch.input(&mut self.pipeline, input);
        self.clutch.state()
    }
    fn engage_state(&self) -> EngageState {
        self.clutch.state()
    }
    fn stop(&mut self) {
        // The pipeline has its own stale timeout (the same value as the bridge's watchdog): when no input comes
        // it stops smoothly by itself within its jerk limits, so there is nothing more to do here.
    }
    fn step(&mut self, out: &mut Row) {
        let row = self.pipeline.step();
        out.set(row.t, &row.pos, &row.vel, &row.acc);
    }
    fn arm_joints(&self) -> usize {
        self.pipeline.n_arm_joints()
    }
    fn start_at(&mut self, measured: &[f64]) -> Result<(), String> {
        let (n, n_arm) = (self.pipeline.joint_names().len(), self.pipeline.n_arm_joints());
        if measured.len() != n {
            return Err(format!("{} measured positions for {n} joints", measured.len()));
        }
        // The arm starts at rest where it stands; with the nominal calibration the mapping is anchored there too
        // (it maps the operator's reference pose onto the tool at this configuration).
        let mut cfg = self.pipeline.config().clone();
        cfg.home_q = Some(measured[..n_arm].to_vec());
        let mut pipeline = Pipeline::new(cfg).map_err(|e| e.to_string())?;
        // The paper's finger model moves a finger's three joints together: each finger starts at their mean.
        let hand = &measured[n_arm..];
        let per_dof = hand.len() / pipeline.finger_targets().len().max(1);
        let fingers: Vec<f64> = hand.chunks(per_dof.max(1)).map(|c| c.iter().sum::<f64>() / c.len() as f64).collect();
        if !pipeline.start_fingers_at(&fingers) {
            return Err(format!("the measured finger angles {fingers:?} cannot start the hand"));
        }
        self.pipeline = pipeline;
        Ok(())
    }
    fn time_s(&self) -> Option<f64> {
        Some(self.pipeline.time_s())
    }
    fn manipulability(&mut self) -> Option<f64> {
        Some(self.pipeline.manipulability())
    }
    fn preview(&mut self, ahead: u64, out: &mut Row) -> Option<bool> {
        let n = self.pipeline.joint_names().len();
        for v in [&mut out.pos, &mut out.vel, &mut out.acc] {
            v.resize(n, 0.0);
        }
        let keeps_margin = self.pipeline.preview(ahead, &mut out.pos, &mut out.vel, &mut out.acc);
        out.t += ahead as f64 * self.pipeline.control_period_s();
        Some(keeps_margin)
    }
}

/// The settings every pair's pipeline is made from.
#[derive(Debug, Clone)]
pub struct PipelineSettings {
    /// The robot (a preset, a robot file or a URDF: `teleglove_core::robot_source`).
    pub robot: RobotSource,
    /// Operator hand length, m.
    pub hand_length_m: f64,
    /// Control rate, Hz.
    pub control_rate_hz: f64,
    /// Expected input (glove and tracker) rate, Hz.
    pub input_rate_hz: f64,
    /// Stale timeout, s.
    pub stale_after_s: f64,
    /// Run the collision guard (the default): no commanded row closer than its margin (20 mm) between two bodies
    /// of the robot's collision model and its scene.
    pub guard: bool,
    /// The clutch: what a re-engage re-anchors, and the fist gesture (none by default).
    pub clutch: ClutchConfig,
    /// A saved operator calibration (mapping and bend polynomials); `None`: the nominal mapping.
    pub calibration: Option<SavedCalibration>,
    /// The guard's obstacles (robot base frame); `None`: the robot preset's scene (`robots/<name>.scene.toml`).
    pub scene: Option<teleglove_core::collision::Scene>,
}

impl Default for PipelineSettings {
    fn default() -> PipelineSettings {
        PipelineSettings {
            robot: RobotSource::Preset("paper".into()),
            hand_length_m: 0.19,
            control_rate_hz: 1000.0,
            input_rate_hz: 100.0,
            stale_after_s: 0.25,
            guard: true,
            scene: None,
            clutch: ClutchConfig::default(),
            calibration: None,
        }
    }
}

impl PipelineSettings {
    /// The pipeline configuration these settings describe.
    pub fn config(&self) -> Result<PipelineConfig, Error> {
        let err = |message: String| Error::Controller { pair: String::new(), message };
        let robot = crate::load_robot(&self.robot)?;
        let saved = self.calibration.as_ref();
        if let Some(s) = saved {
            s.check(&robot).map_err(|e| err(format!("calibration of {}: {e}", s.operator)))?;
        }
        let hand_length = saved.map_or(self.hand_length_m, |s| s.hand_length_m);
        let hand = HandModel::human(hand_length).map_err(|e| err(e.to_string()))?;
        let mut cfg = PipelineConfig::calibrated(
            robot,
            hand,
            saved.map(|s| s.calibration.clone()),
            saved.and_then(|s| s.bend.clone()),
        );
        cfg.control_period_s = 1.0 / self.control_rate_hz;
        cfg.input_period_s = 1.0 / self.input_rate_hz;
        cfg.stale_timeout_s = self.stale_after_s;
        // The collision guard: of the given scene, else of the robot's preset scene (none for a robot without a
        // collision model); none when opted out.
        cfg.safety = match (&self.guard, &self.scene) {
            (false, _) => None,
            (true, Some(scene)) => Some(teleglove_core::pipeline::SafetyConfig::new(scene.clone())),
            (true, None) => teleglove_core::pipeline::guard_of_preset(&cfg.robot),
        };
        Ok(cfg)
    }

    /// A factory for [`crate::bridge::Bridge::start`]: one pipeline per pair.
    pub fn factory(self) -> impl Fn(&Pair) -> Result<Box<dyn Controller>, Error> + Send + Sync {
        move |pair: &Pair| {
            let cfg = self.config()?;
            let pipeline =
                Pipeline::new(cfg).map_err(|e| Error::Controller { pair: pair.to_string(), message: e.to_string() })?;
            Ok(Box::new(PipelineController::with_clutch(pipeline, self.clutch)) as Box<dyn Controller>)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robot_limits_match_the_pipeline_rows() {
        for model in ["paper", "iiwa14", "panda"] {
            let settings = PipelineSettings { robot: RobotSource::Preset(model.into()), ..PipelineSettings::default() };
            let pipeline = Pipeline::new(settings.config().unwrap()).unwrap();
            let robot = teleglove_core::robot::Robot::preset(model).unwrap();
            assert_eq!(crate::robot::command_limits(&robot), pipeline.joint_limits(), "{model}");
            assert_eq!(pipeline.joint_names().len(), pipeline.joint_limits().len());
        }
    }

    /// The closed loop's start: a controller started at a measured configuration (away from its reference)
    /// commands it at rest on its first step, every joint; a wrong length changes nothing.
    #[test]
    fn a_controller_starts_where_the_arm_stands() {
        let factory = PipelineSettings::default().factory();
        let pair: Pair = "a/b=c/d".parse().unwrap();
        let mut c = factory(&pair).unwrap();
        let n = c.joint_names().len();
        let mut measured = vec![0.3; n];
        measured[..7].copy_from_slice(&[0.25, 0.75, -0.2, 1.0, 0.15, 0.4, 0.1]);
        assert!(c.start_at(&measured[..n - 1]).is_err());
        c.start_at(&measured).unwrap();
        let mut row = Row::default();
        c.step(&mut row);
        for (j, (q, want)) in row.pos.iter().zip(&measured).enumerate() {
            assert!((q - want).abs() < 1e-9, "joint {j}: {q} rad, measured {want} rad");
        }
        assert!(row.vel.iter().all(|v| *v == 0.0), "{:?}", row.vel);
    }

    #[test]
    fn the_pipeline_controller_steps_and_stays_inside_limits() {
        let factory = PipelineSettings::default().factory();
        let pair: Pair = "a/b=c/d".parse().unwrap();
        let mut c = factory(&pair).unwrap();
        let limits = c.limits();
        let frame = GloveFrame {
            seq: 0,
            t: 0.0,
            data: teleglove_core::frame::GloveData::Joints { angles: [[0.5, 0.6, 0.4]; 5] },
        };
        c.push_glove(&frame).unwrap();
        let mut row = Row::default();
        for _ in 0..500 {
            c.step(&mut row);
            for (j, l) in limits.iter().enumerate() {
                assert!(l.contains(row.pos[j]) && row.vel[j].abs() <= l.max_vel * (1.0 + 1e-9), "joint {j}: {row:?}");
            }
        }
        assert!(c.push_glove(&frame).is_err(), "a repeated sequence number must be refused");
    }
}
