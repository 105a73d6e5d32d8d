//! The world around a robot: obstacles in its base frame, read from a scene file (TOML).
//!
//! Each preset ships a default scene beside its robot file, `robots/<name>.scene.toml` ([`Scene::preset`]): the
//! mounting table of the iiwa14 and the Panda, nothing for the paper's humanoid (its torso, head, pelvis and other
//! arm are part of the robot, in the `[collision]` section of `robots/paper.toml`). A user scene replaces the
//! default one; copy the default's table into it to keep the table.
//!
//! ```toml
//! # A plane n·x = offset (unit normal n, offset in m); the robot must stay on the side n points to.
//! [[plane]]
//! name = "table"
//! normal = [0.0, 0.0, 1.0]
//! offset = 0.0
//! exclude = ["base", "a1"]   # bodies not checked against this obstacle (base, a joint's name, or "hand")
//!
//! [[box]]
//! name = "fixture"
//! center = [0.6, 0.0, 0.1]   # m
//! half_extents = [0.1, 0.2, 0.1]   # m
//! rpy = [0.0, 0.0, 0.0]      # rad, optional
//!
//! [[sphere]]
//! center = [0.5, 0.3, 0.4]
//! radius = 0.05
//!
//! [[capsule]]
//! a = [0.4, -0.3, 0.0]
//! b = [0.4, -0.3, 0.5]
//! radius = 0.03
//! ```
//!
//! Units: m and rad. Everything is fixed in the robot's base frame: the scene does not move.

use serde::{Deserialize, Serialize};

/// The embedded default scenes of the presets, by robot name.
pub const PRESET_SCENES: [(&str, &str); 4] = [
    ("ar601", include_str!("../../../robots/ar601.scene.toml")),
    ("paper", include_str!("../../../robots/paper.scene.toml")),
    ("iiwa14", include_str!("../../../robots/iiwa14.scene.toml")),
    ("panda", include_str!("../../../robots/panda.scene.toml")),
];

/// A plane obstacle: the half-space `n·x < offset` is forbidden.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneSpec {
    /// A name for reports, e.g. `table`.
    #[serde(default)]
    pub name: Option<String>,
    /// The plane's normal, pointing to the allowed side (normalised when the model is built).
    pub normal: [f64; 3],
    /// The plane is `n·x = offset`, m (with `n` normalised).
    #[serde(default)]
    pub offset: f64,
    /// Bodies not checked against this obstacle.
    #[serde(default)]
    pub exclude: Vec<String>,
}

/// A box obstacle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxObstacle {
    /// A name for reports.
    #[serde(default)]
    pub name: Option<String>,
    /// The box's centre, m.
    pub center: [f64; 3],
    /// Half the box's size along its own axes, m (each > 0).
    pub half_extents: [f64; 3],
    /// Its orientation as roll, pitch, yaw (URDF, `Rz·Ry·Rx`), rad.
    #[serde(default)]
    pub rpy: [f64; 3],
    /// Bodies not checked against this obstacle.
    #[serde(default)]
    pub exclude: Vec<String>,
}

/// A sphere obstacle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphereObstacle {
    /// A name for reports.
    #[serde(default)]
    pub name: Option<String>,
    /// Centre, m.
    pub center: [f64; 3],
    /// Radius, m (> 0).
    pub radius: f64,
    /// Bodies not checked against this obstacle.
    #[serde(default)]
    pub exclude: Vec<String>,
}

/// A capsule obstacle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CapsuleObstacle {
    /// A name for reports.
    #[serde(default)]
    pub name: Option<String>,
    /// One end of the core segment, m.
    pub a: [f64; 3],
    /// The other end, m.
    pub b: [f64; 3],
    /// Radius, m (> 0).
    pub radius: f64,
    /// Bodies not checked against this obstacle.
    #[serde(default)]
    pub exclude: Vec<String>,
}

/// The obstacles of a scene, in the robot's base frame.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Planes (a table, a wall).
    #[serde(default)]
    pub plane: Vec<PlaneSpec>,
    /// Boxes.
    #[serde(default, rename = "box")]
    pub boxes: Vec<BoxObstacle>,
    /// Spheres.
    #[serde(default)]
    pub sphere: Vec<SphereObstacle>,
    /// Capsules.
    #[serde(default)]
    pub capsule: Vec<CapsuleObstacle>,
}

/// Why a scene file cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    #[error("scene file is not valid TOML for a scene: {0}")]
    Parse(String),
    #[error("no default scene for robot {0:?} (known: paper, iiwa14, panda)")]
    UnknownPreset(String),
    #[error("{what} {index}: {field} is not finite")]
    NotFinite { what: &'static str, index: usize, field: &'static str },
    #[error("{what} {index}: {field} = {value} m must be positive")]
    NotPositive { what: &'static str, index: usize, field: &'static str, value: f64 },
    #[error("plane {index}: the normal has zero length")]
    ZeroNormal { index: usize },
}

impl Scene {
    /// A scene with no obstacle.
    pub fn empty() -> Scene {
        Scene::default()
    }

    /// The default scene of a preset robot (`robots/<name>.scene.toml`); an arm of a body
    /// preset (`ar601/left`) has its body's scene.
    pub fn preset(robot: &str) -> Result<Scene, SceneError> {
        let body = robot.split_once('/').map_or(robot, |(b, _)| b);
        let text = PRESET_SCENES
            .iter()
            .find(|(n, _)| *n == body)
            .map(|(_, t)| *t)
            .ok_or_else(|| SceneError::UnknownPreset(robot.to_string()))?;
        Scene::from_toml_str(text)
    }

    /// Reads and checks a scene file (TOML text).
    pub fn from_toml_str(text: &str) -> Result<Scene, SceneError> {
        let scene: Scene = toml::from_str(text).map_err(|e| SceneError::Parse(e.to_string()))?;
        scene.validate()?;
        Ok(scene)
    }

    /// Checks every value: finite numbers, positive sizes, non-zero normals.
    pub fn validate(&self) -> Result<(), SceneError> {
        for (index, p) in self.plane.iter().enumerate() {
            finite("plane", index, "normal", &p.normal)?;
            finite("plane", index, "offset", &[p.offset])?;
            if p.normal.iter().map(|v| v * v).sum::<f64>() <= 1e-24 {
                return Err(SceneError::ZeroNormal { index });
            }
        }
        for (index, b) in self.boxes.iter().enumerate() {
            finite("box", index, "center", &b.center)?;
            finite("box", index, "rpy", &b.rpy)?;
            finite("box", index, "half_extents", &b.half_extents)?;
            for h in b.half_extents {
                positive("box", index, "half_extents", h)?;
            }
        }
        for (index, s) in self.sphere.iter().enumerate() {
            finite("sphere", index, "center", &s.center)?;
            positive("sphere", index, "radius", s.radius)?;
        }
        for (index, c) in self.capsule.iter().enumerate() {
            finite("capsule", index, "a", &c.a)?;
            finite("capsule", index, "b", &c.b)?;
            positive("capsule", index, "radius", c.radius)?;
        }
        Ok(())
    }

    /// The number of obstacles.
    pub fn len(&self) -> usize {
        self.plane.len() + self.boxes.len() + self.sphere.len() + self.capsule.len()
    }

    /// Whether the scene has no obstacle.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

fn finite(what: &'static str, index: usize, field: &'static str, values: &[f64]) -> Result<(), SceneError> {
    if values.iter().all(|v| v.is_finite()) { Ok(()) } else { Err(SceneError::NotFinite { what, index, field }) }
}

fn positive(what: &'static str, index: usize, field: &'static str, value: f64) -> Result<(), SceneError> {
    if !value.is_finite() {
        return Err(SceneError::NotFinite { what, index, field });
    }
    if value > 0.0 { Ok(()) } else { Err(SceneError::NotPositive { what, index, field, value }) }
}
