//! A robot: its arm (a kinematic [`Chain`]) and its hand, read from a robot file (`robots/<name>.toml`).
//!
//! The three presets `paper`, `iiwa14` and `panda` are the files in `robots/`, embedded at build time; the CLI,
//! the FMU and the Zenoh node load the same files. Format: the `[arm]` table is described in
//! [`crate::kinematics::spec`]; the `[hand]` table holds `model` (the name of a built-in hand, `"robot_default"`)
//! or inline `[[hand.finger]]` tables in the hand-file format of [`HandModel::from_toml_str`], and
//! `[hand.limits]`, the limits of every finger flexion joint (rad, rad/s, rad/s², rad/s³). The optional
//! `[collision]` section holds the capsules of the links and the hand (see [`crate::collision`]).

use serde::{Deserialize, Serialize};

use crate::{
    collision::{CollisionError, CollisionModel, CollisionSpec, Scene},
    hand::{HandError, HandModel},
    kinematics::{Chain, ChainError, spec::ArmSpec},
    limits::{JointLimits, LimitsError},
};

/// The embedded robot files of the presets, by name.
pub const PRESETS: [(&str, &str); 3] = [
    ("paper", include_str!("../../robots/paper.toml")),
    ("iiwa14", include_str!("../../robots/iiwa14.toml")),
    ("panda", include_str!("../../robots/panda.toml")),
];

/// A robot's hand: the finger model and the limits shared by every finger flexion joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotHand {
    /// The robot fingers' geometry.
    pub model: HandModel,
    /// Limits of every finger flexion joint (rad, rad/s, rad/s², rad/s³).
    pub limits: JointLimits,
}

/// A robot: a 7-DOF (or other) arm and a five-finger hand.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Robot {
    /// The robot's name, e.g. `iiwa14`.
    pub name: String,
    /// The arm.
    pub arm: Chain,
    /// The hand.
    pub hand: RobotHand,
    /// The collision geometry of the links, the hand and the robot's own fixed body (the `[collision]` section; see
    /// [`crate::collision`]). Empty for a file without it (and for older serialised robots).
    #[serde(default)]
    pub collision: CollisionSpec,
}

/// Why a robot file cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RobotError {
    #[error("unknown robot preset {0:?} (known: paper, iiwa14, panda)")]
    UnknownPreset(String),
    #[error("robot file is not valid TOML for a robot: {0}")]
    Parse(String),
    #[error("robot arm: {0}")]
    Arm(#[from] ChainError),
    #[error("robot hand: {0}")]
    Hand(#[from] HandError),
    #[error("robot hand limits: {0}")]
    HandLimits(#[from] LimitsError),
    #[error("unknown built-in hand model {0:?} (known: robot_default)")]
    UnknownHand(String),
    #[error("robot collision geometry: {0}")]
    Collision(#[from] CollisionError),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotFile {
    name: String,
    arm: ArmSpec,
    hand: HandSpec,
    #[serde(default)]
    collision: CollisionSpec,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct HandSpec {
    #[serde(default)]
    model: Option<String>,
    #[serde(default)]
    finger: Option<toml::Value>,
    limits: JointLimits,
}

impl Robot {
    /// One of the embedded presets: `paper`, `iiwa14` or `panda`.
    pub fn preset(name: &str) -> Result<Robot, RobotError> {
        let text = PRESETS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, t)| *t)
            .ok_or_else(|| RobotError::UnknownPreset(name.to_string()))?;
        Robot::from_toml_str(text)
    }

    /// Reads a robot file (TOML text).
    pub fn from_toml_str(text: &str) -> Result<Robot, RobotError> {
        let file: RobotFile = toml::from_str(text).map_err(|e| RobotError::Parse(e.to_string()))?;
        let arm = file.arm.to_chain()?;
        let model = match (file.hand.model, file.hand.finger) {
            (_, Some(fingers)) => {
                let mut table = toml::Table::new();
                table.insert("finger".into(), fingers);
                HandModel::from_toml_str(&table.to_string())?
            }
            (None, None) => HandModel::robot_default(),
            (Some(name), None) if name == "robot_default" => HandModel::robot_default(),
            (Some(name), None) => return Err(RobotError::UnknownHand(name)),
        };
        file.hand.limits.validate()?;
        let robot = Robot {
            name: file.name,
            arm,
            hand: RobotHand { model, limits: file.hand.limits },
            collision: file.collision,
        };
        // The geometry must name known bodies and have valid sizes.
        robot.collision_model(&Scene::empty())?;
        Ok(robot)
    }

    /// The robot's collision model (its `[collision]` geometry) with the obstacles of `scene`.
    pub fn collision_model(&self, scene: &Scene) -> Result<CollisionModel, CollisionError> {
        CollisionModel::new(&self.arm, &self.collision, scene)
    }

    /// The joint names of the arm.
    pub fn joint_names(&self) -> Vec<&str> {
        self.arm.joint_names()
    }
}
