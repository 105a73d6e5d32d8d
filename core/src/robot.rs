//! A robot: its arm (a kinematic [`Chain`]) and its hand, read from a robot file (`robots/<name>.toml`).
//!
//! The three presets `paper`, `iiwa14` and `panda` are the files in `robots/`, embedded at build time; the CLI,
//! the FMU and the Zenoh node load the same files. Format: the `[arm]` table is described in
//! [`crate::kinematics::spec`]; the `[hand]` table holds `model` (the name of a built-in hand, `"robot_default"`)
//! or inline `[[hand.finger]]` tables in the hand-file format of [`HandModel::from_toml_str`], and
//! `[hand.limits]`, the limits of every finger flexion joint (rad, rad/s, rad/s², rad/s³). The optional
//! `[collision]` section holds the capsules of the links and the hand (see [`crate::collision`]).

use nalgebra::{Point3, UnitQuaternion};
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
    #[error("robot body: {0}")]
    Body(Box<BodyError>),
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
    /// One of the embedded presets: `paper`, `iiwa14` or `panda`, or an arm of a body preset as `<body>/<arm>`
    /// (`ar601/left`, `ar601/right`: [`Body::arm_robot`], the other arm at rest as a fixed obstacle).
    pub fn preset(name: &str) -> Result<Robot, RobotError> {
        if let Some((body, arm)) = name.split_once('/')
            && BODY_PRESETS.iter().any(|(n, _)| *n == body)
        {
            let body = Body::preset(body).map_err(|e| RobotError::Body(Box::new(e)))?;
            return body.arm_robot(arm).map_err(|e| RobotError::Body(Box::new(e)));
        }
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

/// The embedded body files (several arms on one body), by name: `ar601` (`robots/ar601.toml`).
pub const BODY_PRESETS: [(&str, &str); 1] = [("ar601", include_str!("../../robots/ar601.toml"))];

/// The reflection of the body frame in its x-z plane, `M = diag(1, −1, 1)` (y → −y).
fn mirror_m() -> nalgebra::Matrix3<f64> {
    nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, -1.0, 1.0))
}

/// The reflection of a link frame in its own x-y plane, `N = diag(1, 1, −1)` (z → −z); it commutes with `Rz`.
fn mirror_n() -> nalgebra::Matrix3<f64> {
    nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, -1.0))
}

/// `A·T·B` for a rigid transform `T = (R, t)` and two reflections `A`, `B` with `det(A)·det(B) = 1`: rotation
/// `A·R·B`, translation `A·t`.
fn conjugate(
    pose: &crate::geometry::Pose,
    a: &nalgebra::Matrix3<f64>,
    b: &nalgebra::Matrix3<f64>,
) -> crate::geometry::Pose {
    let r = a * pose.rotation.to_rotation_matrix().into_inner() * b;
    crate::kinematics::pose_from_matrix(r, a * pose.translation.vector)
}

/// The mirror image of `chain` in its world frame's x-z plane (see [`Body`]): every frame `F` of the chain becomes
/// `M·F·N` (`M`, `N` the reflections of [`Body`]). Since `N·Rz(θ)·N = Rz(θ)`, the joint values, limits and offsets
/// stay the same: the placements become `N·P·N`, the flange `N·E·N`, the tool `N·T·N`, the base `M·B·N`. At any
/// `q` the mirrored chain's frames are the original's reflected (origins `M·p`, axes `M·R·N`).
pub fn mirror_chain(chain: &Chain) -> Result<Chain, ChainError> {
    let (m, n) = (mirror_m(), mirror_n());
    let joints = chain
        .joints()
        .iter()
        .map(|j| crate::kinematics::Joint { placement: conjugate(&j.placement, &n, &n), ..j.clone() })
        .collect();
    Chain::new(
        joints,
        conjugate(chain.flange(), &n, &n),
        conjugate(chain.base(), &m, &n),
        conjugate(chain.tool(), &n, &n),
    )
}

/// The collision shapes of a mirrored chain (see [`mirror_chain`]): a point `p` of a link's frame becomes `N·p`
/// (z negated) in the mirrored link's frame; base shapes (`body = "base"`, in the chain's base frame) too, since
/// the mirrored base frame is `M·B·N`. A box's orientation `R` becomes `N·R·N`.
fn mirror_collision(spec: &CollisionSpec) -> CollisionSpec {
    let flip = |p: &[f64; 3]| [p[0], p[1], -p[2]];
    let n = mirror_n();
    let mut out = spec.clone();
    for c in &mut out.capsule {
        (c.a, c.b) = (flip(&c.a), flip(&c.b));
    }
    for s in &mut out.sphere {
        s.center = flip(&s.center);
    }
    for b in &mut out.boxes {
        b.center = flip(&b.center);
        let r = UnitQuaternion::from_euler_angles(b.rpy[0], b.rpy[1], b.rpy[2]).to_rotation_matrix().into_inner();
        let (x, y, z) = UnitQuaternion::from_matrix(&(n * r * n)).euler_angles();
        b.rpy = [x, y, z];
    }
    out
}

/// A shape of the body frame expressed in an arm's chain base frame (`base`: the chain's base pose in the body).
fn body_shapes_in(base: &crate::geometry::Pose, body: &CollisionSpec) -> CollisionSpec {
    let inv = base.inverse();
    let tp = |p: &[f64; 3]| -> [f64; 3] {
        let q = inv * Point3::new(p[0], p[1], p[2]);
        [q.x, q.y, q.z]
    };
    let mut out = CollisionSpec { ignore: body.ignore.clone(), ..CollisionSpec::default() };
    for c in &body.capsule {
        out.capsule.push(crate::collision::CapsuleSpec { a: tp(&c.a), b: tp(&c.b), body: "base".into(), ..c.clone() });
    }
    for s in &body.sphere {
        out.sphere.push(crate::collision::SphereSpec { center: tp(&s.center), body: "base".into(), ..s.clone() });
    }
    for b in &body.boxes {
        let r = UnitQuaternion::from_euler_angles(b.rpy[0], b.rpy[1], b.rpy[2]);
        let (x, y, z) = (inv.rotation * r).euler_angles();
        out.boxes.push(crate::collision::BoxSpec {
            center: tp(&b.center),
            rpy: [x, y, z],
            body: "base".into(),
            ..b.clone()
        });
    }
    out
}

/// One arm of a [`Body`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodyArm {
    /// The arm's name in the body, e.g. `left`.
    pub name: String,
    /// The arm as a single-arm robot in the shared world (named `<body>/<arm>`): its chain's base is the arm's
    /// pose in the body frame (so the robot's base frame, where tool targets, scenes and workspaces live, is the
    /// body frame), its collision geometry its own links and hand plus the body's fixed shapes, and no other arm
    /// (that is the shared world's job: [`crate::pipeline::guard::OtherArm`]).
    pub robot: Robot,
    /// Whether the arm is the mirror image of its robot file's arm (see [`Body`]).
    pub mirrored: bool,
    /// The arm's configuration at rest (hanging beside the body), rad: where it is taken to be when another arm
    /// of the body is used alone ([`Body::arm_robot`]).
    pub rest_q: Vec<f64>,
}

/// Several arms on one body: the body's fixed collision shapes in one body frame, and each arm's chain placed in
/// it. The preset `ar601` (`robots/ar601.toml`) is the paper's AR-601-like humanoid with two paper arms.
///
/// # Format
/// ```toml
/// name = "ar601"
/// [collision]                      # the body's own shapes, all `body = "base"`, in the body frame (m)
/// [[collision.box]]
/// body = "base"
/// center = [0.0, 0.0, -0.30]
/// half_extents = [0.09, 0.085, 0.20]
///
/// [[arms]]
/// name = "left"
/// robot = "paper"                  # a single-arm preset: its arm, hand and link shapes (its base shapes dropped)
/// base = { xyz = [0.0, 0.165, 0.0], rpy = [0.0, 0.0, 0.0] }   # the arm's base in the body frame, m and rad
/// mirror = false                   # true: the robot file's arm reflected in the body's x-z plane
/// rest = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # rad, optional (default: the zero configuration clamped)
/// ```
///
/// # The mirror
/// With `M = diag(1, −1, 1)` (the reflection of the body frame in its x-z plane, y → −y) and `N = diag(1, 1, −1)`
/// (the reflection of each link frame in its own x-y plane), the mirrored arm's frames are `M·F·N` for every frame
/// `F` of the robot file's arm in its base frame ([`mirror_chain`]). `N` commutes with every joint's `Rz`, so the
/// mirrored arm has the **same joint values, limits and offsets**, and at the same `q` its links are the
/// original's reflected: placements `N·P·N`, flange and tool `N·E·N`, base `M·B·N`, link shapes `p → N·p`. Then
/// the arm is placed at `base`. With the left arm at `y = +s` unmirrored and the right arm at `y = −s` mirrored,
/// the right arm at `q` is exactly the left arm at `q` reflected in the body's x-z plane (tested), so one
/// configuration, one limit table and one calibration procedure serve both sides. Each mirrored frame stays
/// right-handed; its z axis (every joint's axis) is the reflected z axis reversed, so a joint turning by `+θ` on
/// the left turns the mirror way on the right.
///
/// A URDF robot with two arm chains fills the same structure with [`Body::from_urdf`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Body {
    /// The body's name, e.g. `ar601`.
    pub name: String,
    /// The body's fixed shapes (torso, neck, head, pelvis), in the body frame, m.
    pub collision: CollisionSpec,
    /// The arms.
    pub arms: Vec<BodyArm>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BodyFile {
    name: String,
    #[serde(default)]
    collision: CollisionSpec,
    arms: Vec<BodyArmFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BodyArmFile {
    name: String,
    robot: String,
    #[serde(default)]
    base: crate::kinematics::spec::PoseSpec,
    #[serde(default)]
    mirror: bool,
    #[serde(default)]
    rest: Option<Vec<f64>>,
}

/// Why a body file cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BodyError {
    #[error("unknown body preset {0:?} (known: ar601)")]
    UnknownPreset(String),
    #[error("body file is not valid TOML for a body: {0}")]
    Parse(String),
    #[error("body {body:?} has no arm {arm:?} (arms: {known})")]
    UnknownArm { body: String, arm: String, known: String },
    #[error("arm {arm:?}: {source}")]
    Robot { arm: String, source: RobotError },
    #[error("arm {0:?} is declared twice")]
    DuplicateArm(String),
    #[error("a body needs at least one arm")]
    NoArm,
    #[error("body shapes must all be on body \"base\", not {0:?}")]
    ShapeNotOnBase(String),
    #[error("arm {arm:?}: rest configuration has {got} values for {expected} joints, or is outside the limits")]
    BadRest { arm: String, expected: usize, got: usize },
    #[error("URDF arm {arm:?}: {source}")]
    Urdf { arm: String, source: crate::urdf::UrdfError },
    #[error("URDF arm {arm:?}: joints between the body link and the arm's base link {base:?} must be fixed")]
    UrdfMovingBase { arm: String, base: String },
}

impl Body {
    /// An embedded body preset: `ar601`.
    pub fn preset(name: &str) -> Result<Body, BodyError> {
        let text = BODY_PRESETS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, t)| *t)
            .ok_or_else(|| BodyError::UnknownPreset(name.to_string()))?;
        Body::from_toml_str(text)
    }

    /// Reads a body file (TOML text; see the type's documentation).
    pub fn from_toml_str(text: &str) -> Result<Body, BodyError> {
        let file: BodyFile = toml::from_str(text).map_err(|e| BodyError::Parse(e.to_string()))?;
        let mut arms = Vec::new();
        for a in &file.arms {
            let err = |source| BodyError::Robot { arm: a.name.clone(), source };
            let single = Robot::preset(&a.robot).map_err(err)?;
            let mut own = single.collision.clone();
            own.capsule.retain(|c| c.body != "base");
            own.sphere.retain(|s| s.body != "base");
            own.boxes.clear();
            own.ignore.retain(|[x, y]| x != "base" && y != "base");
            let (chain, own) = if a.mirror {
                (mirror_chain(&single.arm).map_err(|e| err(e.into()))?, mirror_collision(&own))
            } else {
                (single.arm.clone(), own)
            };
            let placed = a.base.to_pose() * chain.base();
            let joints = chain.joints().to_vec();
            let chain = Chain::new(joints, *chain.flange(), placed, *chain.tool()).map_err(|e| err(e.into()))?;
            let robot = Robot {
                name: format!("{}/{}", file.name, a.name),
                arm: chain,
                hand: single.hand.clone(),
                collision: own,
            };
            arms.push((robot, a.mirror, a.rest.clone(), a.name.clone()));
        }
        Body::assemble(file.name, file.collision, arms)
    }

    /// Checks and assembles the arms: each arm's robot gets the body's shapes (in its base frame).
    fn assemble(
        name: String,
        collision: CollisionSpec,
        arms: Vec<(Robot, bool, Option<Vec<f64>>, String)>,
    ) -> Result<Body, BodyError> {
        if arms.is_empty() {
            return Err(BodyError::NoArm);
        }
        let on_base = collision
            .capsule
            .iter()
            .map(|c| &c.body)
            .chain(collision.sphere.iter().map(|s| &s.body))
            .chain(collision.boxes.iter().map(|b| &b.body))
            .find(|b| *b != "base");
        if let Some(b) = on_base {
            return Err(BodyError::ShapeNotOnBase(b.clone()));
        }
        let mut out = Vec::new();
        for (mut robot, mirrored, rest, arm_name) in arms {
            if out.iter().any(|a: &BodyArm| a.name == arm_name) {
                return Err(BodyError::DuplicateArm(arm_name));
            }
            let body = body_shapes_in(robot.arm.base(), &collision);
            robot.collision.capsule.extend(body.capsule);
            robot.collision.sphere.extend(body.sphere);
            robot.collision.boxes.extend(body.boxes);
            robot.collision.ignore.extend(body.ignore);
            let err = |source| BodyError::Robot { arm: arm_name.clone(), source };
            robot.collision_model(&Scene::empty()).map_err(|e| err(e.into()))?;
            let n = robot.arm.dof();
            let rest_q = rest.unwrap_or_else(|| robot.arm.limits().iter().map(|l| l.clamp(0.0)).collect());
            if rest_q.len() != n || !robot.arm.within_limits(&rest_q, 0.0) {
                return Err(BodyError::BadRest { arm: arm_name, expected: n, got: rest_q.len() });
            }
            out.push(BodyArm { name: arm_name, robot, mirrored, rest_q });
        }
        Ok(Body { name, collision, arms: out })
    }

    /// A body from a URDF with several arm chains: the body frame is the URDF link `body_link`, and each arm
    /// `(name, base_link, tip_link)` is the chain from `base_link` to `tip_link`, placed where `base_link` hangs
    /// from `body_link` (only fixed joints between them; `base_link` may be `body_link`). The body's shapes are
    /// the `<collision>` geometry of `body_link` (and of fixed links up to each arm's first joint), each arm's
    /// the shapes of its links; the hand is the `paper` preset's (as for a single URDF arm).
    pub fn from_urdf(urdf: &str, name: &str, body_link: &str, arms: &[(&str, &str, &str)]) -> Result<Body, BodyError> {
        use crate::urdf::{UrdfOptions, chain_from_urdf, collision_from_urdf};
        let hand = Robot::preset("paper").map_err(|source| BodyError::Robot { arm: "paper".into(), source })?.hand;
        let mut out = Vec::new();
        let mut body = CollisionSpec::default();
        for (i, &(arm, base_link, tip_link)) in arms.iter().enumerate() {
            let urdf_err = |source| BodyError::Urdf { arm: arm.to_string(), source };
            let chain = chain_from_urdf(urdf, body_link, tip_link, &UrdfOptions::default()).map_err(urdf_err)?;
            let own = chain_from_urdf(urdf, base_link, tip_link, &UrdfOptions::default()).map_err(urdf_err)?;
            if own.dof() != chain.dof() {
                return Err(BodyError::UrdfMovingBase { arm: arm.to_string(), base: base_link.to_string() });
            }
            let mut spec = collision_from_urdf(urdf, body_link, tip_link).map_err(urdf_err)?.spec;
            // The base shapes are the body's (from the body link): kept once, in the body frame (the chain's
            // base is the identity at the body link).
            if i == 0 {
                body.capsule = spec.capsule.iter().filter(|c| c.body == "base").cloned().collect();
                body.sphere = spec.sphere.iter().filter(|s| s.body == "base").cloned().collect();
                body.boxes = spec.boxes.clone();
            }
            spec.capsule.retain(|c| c.body != "base");
            spec.sphere.retain(|s| s.body != "base");
            spec.boxes.clear();
            let robot = Robot { name: format!("{name}/{arm}"), arm: chain, hand: hand.clone(), collision: spec };
            out.push((robot, false, None, arm.to_string()));
        }
        Body::assemble(name.to_string(), body, out)
    }

    /// The arms.
    pub fn arms(&self) -> &[BodyArm] {
        &self.arms
    }

    /// An arm by name.
    pub fn arm(&self, name: &str) -> Result<&BodyArm, BodyError> {
        self.arms.iter().find(|a| a.name == name).ok_or_else(|| BodyError::UnknownArm {
            body: self.name.clone(),
            arm: name.to_string(),
            known: self.arms.iter().map(|a| a.name.as_str()).collect::<Vec<_>>().join(", "),
        })
    }

    /// The arm `name` as a single-arm robot for the tools that drive one arm (`--robot ar601/left`): the shared
    /// world's robot ([`BodyArm::robot`]) plus every other arm of the body at rest ([`BodyArm::rest_q`]) as fixed
    /// shapes of its base, so that the guard keeps the arm off them.
    pub fn arm_robot(&self, name: &str) -> Result<Robot, BodyError> {
        let arm = self.arm(name)?;
        let mut robot = arm.robot.clone();
        let inv = robot.arm.base().inverse();
        for other in self.arms.iter().filter(|a| a.name != name) {
            let model = other
                .robot
                .collision_model(&Scene::empty())
                .map_err(|e| BodyError::Robot { arm: other.name.clone(), source: e.into() })?;
            for shape in model.world_shapes(&other.rest_q).unwrap_or_default() {
                if let (true, crate::collision::WorldGeom::Capsule(c)) = (shape.moving, shape.geom) {
                    let (a, b) = (inv * Point3::from(c.a), inv * Point3::from(c.b));
                    robot.collision.capsule.push(crate::collision::CapsuleSpec {
                        body: "base".into(),
                        a: [a.x, a.y, a.z],
                        b: [b.x, b.y, b.z],
                        radius: c.r,
                    });
                }
            }
        }
        Ok(robot)
    }
}

#[cfg(test)]
#[path = "robot_body_tests.rs"]
mod body_tests;
