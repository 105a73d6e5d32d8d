//! The model behind the FMU: the adapter between the FMU's flat variables and the core pipeline.
//!
//! TEMPORARY: until `teleglove_core::pipeline::Pipeline` lands on main, this module holds a placeholder model
//! with the interface the FMU needs (build from parameters, push one glove frame and tracker pose, step one
//! control period, serde of the whole state). It computes only φ for fingertip inputs and holds every joint at
//! zero. It is replaced by the real pipeline; it is not the FMU's behaviour.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use teleglove_core::frame::{GloveData, GloveFrame, N_FINGERS, N_PHALANGES, TrackerPose};

use crate::variables::{N_ARM, N_BEND_COEFFS};

/// Which of the glove inputs the model reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum GloveKind {
    Inertial,
    Bend,
    Fingertips,
}

impl GloveKind {
    /// Parses the `glove.kind` parameter.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "inertial" => Some(Self::Inertial),
            "bend" => Some(Self::Bend),
            "fingertips" => Some(Self::Fingertips),
            _ => None,
        }
    }
}

/// Everything the model is built from: the FMU's parameters, and where its resources are.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelParams {
    pub robot: String,
    pub glove_kind: GloveKind,
    /// m.
    pub operator_hand_length: f64,
    pub operator_hand_file: String,
    pub robot_hand_file: String,
    /// m.
    pub calibration_position: [f64; 3],
    /// `[w, x, y, z]`.
    pub calibration_orientation: [f64; 4],
    pub calibration_scale: f64,
    /// Lowest power first, rad per count^k.
    pub bend_coefficients: [[f64; N_BEND_COEFFS]; N_FINGERS],
    pub velocity_scale: f64,
    pub acceleration_scale: f64,
    /// s.
    pub control_period: f64,
    /// The FMU's `resources/` directory, when the importer gave one.
    pub resources: Option<PathBuf>,
}

/// Why the model cannot be built from the parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    #[error("unknown robot {name:?}: neither a preset nor a file {path:?}")]
    UnknownRobot { name: String, path: Option<PathBuf> },
    #[error("cannot read {path:?}: {reason}")]
    Read { path: PathBuf, reason: String },
}

/// What one model step produces.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Outputs {
    /// rad.
    pub arm_q: [f64; N_ARM],
    /// rad/s.
    pub arm_qd: [f64; N_ARM],
    /// rad.
    pub finger_q: [[f64; N_PHALANGES]; N_FINGERS],
    /// rad/s.
    pub finger_qd: [[f64; N_PHALANGES]; N_FINGERS],
    /// rad.
    pub phi: [f64; N_FINGERS],
    pub status: i32,
    pub reachable: bool,
    /// m.
    pub position_residual: f64,
    /// rad.
    pub rotation_residual: f64,
    pub rejected: i32,
}

/// The model: the placeholder until the pipeline lands (see the module documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Model {
    glove_kind: GloveKind,
    control_period: f64,
    outputs: Outputs,
    last_glove: Option<GloveFrame>,
}

const PRESETS: [&str; 3] = ["paper", "iiwa14", "panda"];

/// The path of a named resource file, `resources/<dir>/<name>.toml`, if it exists.
pub fn resource_file(resources: Option<&Path>, dir: &str, name: &str) -> Option<PathBuf> {
    let path = resources?.join(dir).join(format!("{name}.toml"));
    path.is_file().then_some(path)
}

impl Model {
    /// Builds the model from its parameters.
    pub fn new(p: &ModelParams) -> Result<Self, ModelError> {
        if !PRESETS.contains(&p.robot.as_str()) && resource_file(p.resources.as_deref(), "robots", &p.robot).is_none() {
            return Err(ModelError::UnknownRobot {
                name: p.robot.clone(),
                path: p.resources.as_ref().map(|r| r.join("robots").join(format!("{}.toml", p.robot))),
            });
        }
        Ok(Self {
            glove_kind: p.glove_kind,
            control_period: p.control_period,
            outputs: Outputs::default(),
            last_glove: None,
        })
    }

    /// The outputs before any step: the robot's initial state.
    pub fn outputs(&self) -> &Outputs {
        &self.outputs
    }

    /// Hands one glove frame and one tracker pose to the model. Returns the reasons of rejected inputs.
    pub fn push(&mut self, glove: GloveFrame, _pose: TrackerPose) -> Vec<String> {
        self.last_glove = Some(glove);
        Vec::new()
    }

    /// Runs one control period.
    pub fn step(&mut self) -> &Outputs {
        if let Some(GloveFrame { data: GloveData::Fingertips { tips }, .. }) = &self.last_glove {
            for (f, tip) in tips.iter().enumerate() {
                self.outputs.phi[f] = tip[0].atan2(tip[1]);
            }
        }
        let _ = (self.glove_kind, self.control_period);
        &self.outputs
    }
}

/// Fingertips of the straight human hand of this length, m, in the hand frame.
pub fn straight_fingertips(hand_length_m: f64) -> [[f64; 3]; N_FINGERS] {
    let s = hand_length_m / 0.19;
    [
        [0.02 * s, 0.09 * s, 0.0],
        [0.0, 0.17 * s, 0.02 * s],
        [0.0, 0.18 * s, 0.0],
        [0.0, 0.17 * s, -0.02 * s],
        [0.0, 0.14 * s, -0.04 * s],
    ]
}

/// The default bend polynomial, lowest power first: 0 counts straight, 1023 counts 1.5 rad.
pub fn default_bend_coefficients() -> [f64; N_BEND_COEFFS] {
    [0.0, 1.5 / 1023.0, 0.0, 0.0]
}
