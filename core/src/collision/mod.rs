//! The collision model of a robot: capsules on its links and hand, its own fixed body, and the scene around it;
//! the smallest distance between any two checked bodies for joint values `q`.
//!
//! # Bodies
//! A robot with `n` joints has `n + 2` bodies, one per frame of [`Chain::frames`] up to the flange: `base` (fixed),
//! one per joint, named after the joint (the link the joint turns, in the joint's frame after its rotation, z along
//! its axis; for the Panda these are franka_description's `link1..link7` frames), and `hand` (the flange frame, the
//! robot hand's mounting). Shapes are declared per body in the robot file's `[collision]` section:
//!
//! ```toml
//! [collision]
//! ignore = [["base", "a2"]]          # pairs never checked (besides adjacent bodies), by body name
//!
//! [[collision.capsule]]
//! body = "a1"                          # "base", a joint's name or "hand"
//! a = [0.0, 0.0, 0.26]                 # core segment in the body's frame, m
//! b = [0.0, 0.0, 0.36]
//! radius = 0.101                       # m
//!
//! [[collision.sphere]]
//! body = "hand"
//! center = [0.0, 0.0, 0.05]
//! radius = 0.05
//!
//! [[collision.box]]                    # boxes only on the fixed base (the humanoid's torso)
//! body = "base"
//! center = [0.0, -0.165, -0.30]
//! half_extents = [0.09, 0.085, 0.20]
//! rpy = [0.0, 0.0, 0.0]
//! ```
//!
//! A file without the section loads with no shapes (no checks).
//!
//! # Checked pairs
//! - **Self**: every pair of bodies except adjacent ones and the `ignore` list. Two moving bodies are adjacent when
//!   they are consecutive among the moving bodies that have shapes (a body without shapes, such as the zero-length
//!   links of a spherical wrist, is skipped, so the paper arm's forearm and hand are adjacent through its wrist);
//!   the base is adjacent to the first joint's link only. The base's shapes are the robot's own fixed body (the
//!   humanoid's torso, head, pelvis and other arm; the iiwa's and the Panda's link 0).
//! - **World**: every moving body against every scene obstacle, except the obstacle's `exclude` list.
//!
//! # Distances
//! Capsule–capsule, capsule–plane and capsule–box in closed form, each tested against parry3d-f64 (see
//! [`distance`]). The smallest of them is [`MinDistance::distance_m`]: negative when two bodies overlap (for a box,
//! at least the capsule's radius deep), infinite when nothing is checked.
//!
//! # How fast a distance can change
//! Turning joint `i` by `Δqᵢ` moves no point of a body by more than `Rᵢ·|Δqᵢ|`, where `Rᵢ` bounds the distance of
//! every shape point distal to the joint from the joint's axis ([`CollisionModel::reach_m`], from the link lengths,
//! independent of `q`). So `|d(q + Δq) − d(q)| ≤ Σ Rᵢ·|Δqᵢ|` ([`CollisionModel::sweep_bound_m`]): for a pair of
//! links only the joints between them move one relative to the other, and a fixed obstacle sees one moving body.
//! The pipeline's guard uses this bound to check whole motions, not only sampled rows.

pub mod distance;
pub mod scene;
#[cfg(test)]
mod tests;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::shape::Cuboid;
use serde::{Deserialize, Serialize};

pub use distance::{BoxShape, Capsule};
pub use scene::{Scene, SceneError};

use crate::kinematics::{Chain, MAX_DOF, Tf};

/// The largest number of bodies (frames) of a model: base, `MAX_DOF` links, hand.
pub const MAX_BODIES: usize = MAX_DOF + 2;

/// The largest number of shapes on moving bodies.
pub const MAX_MOVING_SHAPES: usize = 64;

/// How many capsules stand for each moving shape of the other arm of a shared world: its motion envelope is cut
/// into this many consecutive stretches of rows, each covered by its own capsule (see
/// [`CollisionModel::add_other_arm`], [`crate::pipeline::Pipeline::motion_envelope`]). Measured on the two-handed
/// scenarios, 4 pieces tracked no better than 1 (handover 13/17 against 7/22 mm RMS, both-reach 43/67 against 14/76).
pub const OTHER_ARM_PIECES: usize = 1;

/// The default safety margin: no two checked bodies closer than this, m (MoveIt Servo's scene threshold, pink's
/// `d_min`).
pub const DEFAULT_SAFETY_MARGIN_M: f64 = 0.020;

/// A capsule of a robot file, in its body's frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CapsuleSpec {
    /// The body: `base`, a joint's name, or `hand`.
    pub body: String,
    /// One end of the core segment, m.
    pub a: [f64; 3],
    /// The other end, m.
    pub b: [f64; 3],
    /// Radius, m (> 0).
    pub radius: f64,
}

/// A sphere of a robot file, in its body's frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphereSpec {
    /// The body: `base`, a joint's name, or `hand`.
    pub body: String,
    /// Centre, m.
    pub center: [f64; 3],
    /// Radius, m (> 0).
    pub radius: f64,
}

/// A box of a robot file, on the fixed base only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// The body: must be `base`.
    pub body: String,
    /// Centre, m.
    pub center: [f64; 3],
    /// Half sizes along the box's axes, m (each > 0).
    pub half_extents: [f64; 3],
    /// Roll, pitch, yaw (URDF, `Rz·Ry·Rx`), rad.
    #[serde(default)]
    pub rpy: [f64; 3],
}

/// The `[collision]` section of a robot file: the robot's own geometry (see the module documentation).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CollisionSpec {
    /// Capsules on bodies.
    #[serde(default)]
    pub capsule: Vec<CapsuleSpec>,
    /// Spheres on bodies.
    #[serde(default)]
    pub sphere: Vec<SphereSpec>,
    /// Boxes on the base.
    #[serde(default, rename = "box")]
    pub boxes: Vec<BoxSpec>,
    /// Pairs of bodies never checked against each other, besides adjacent ones.
    #[serde(default)]
    pub ignore: Vec<[String; 2]>,
}

impl CollisionSpec {
    /// Whether the robot file declared no shape.
    pub fn is_empty(&self) -> bool {
        self.capsule.is_empty() && self.sphere.is_empty() && self.boxes.is_empty()
    }
}

/// Why a collision model cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CollisionError {
    #[error("unknown body {0:?} (expected base, a joint's name, or hand)")]
    UnknownBody(String),
    #[error("{what} on body {body}: a value is not finite")]
    NotFinite { what: &'static str, body: String },
    #[error("{what} on body {body}: size {value} m must be positive")]
    NotPositive { what: &'static str, body: String, value: f64 },
    #[error("a box on body {0}: boxes are allowed only on the fixed base (use capsules on moving links)")]
    BoxOnMovingBody(String),
    #[error("{got} shapes on moving bodies, at most {max}")]
    TooManyShapes { got: usize, max: usize },
    #[error("scene: {0}")]
    Scene(#[from] SceneError),
}

/// A body of the model: a link of the robot (0 = base, 1..=n the joints' links, n + 1 the hand) or a scene obstacle
/// (its index in the model's obstacle list).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum BodyId {
    /// A robot body, by frame index.
    Link(u8),
    /// A scene obstacle, by index.
    Obstacle(u16),
}

/// The closest checked pair for one configuration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MinDistance {
    /// The smallest distance, m (negative: overlap; infinite: nothing checked; see the module docs).
    pub distance_m: f64,
    /// The two bodies, robot body first; `None` when nothing is checked.
    pub pair: Option<(BodyId, BodyId)>,
}

/// A shape of the model in the world frame (see [`CollisionModel::world_shapes`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldShape {
    /// The body it belongs to: a robot body, or a scene obstacle.
    pub owner: BodyId,
    /// Whether it moves with the joints (a link's or the hand's shape).
    pub moving: bool,
    /// The geometry, world frame, m.
    pub geom: WorldGeom,
}

/// The geometry of a [`WorldShape`], world frame, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WorldGeom {
    /// A capsule (a sphere when `a = b`).
    Capsule(Capsule),
    /// A box: its centre and orientation, and its half sizes along its own axes, m.
    Box { pose: Isometry3<f64>, half_extents: Vector3<f64> },
    /// The plane `normal·x = offset` (unit normal pointing to the allowed side, m).
    Plane { normal: Vector3<f64>, offset: f64 },
}

#[derive(Debug, Clone, PartialEq)]
struct MovingShape {
    body: u8,
    local: Capsule,
}

#[derive(Debug, Clone, PartialEq)]
enum FixedGeom {
    Capsule(Capsule),
    Box(BoxShape),
    Plane { normal: Vector3<f64>, offset: f64 },
}

#[derive(Debug, Clone, PartialEq)]
struct FixedShape {
    owner: BodyId,
    geom: FixedGeom,
}

/// A robot's collision model with its scene (see the module documentation). Queries allocate nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct CollisionModel {
    placements: Vec<Tf>,
    offsets: Vec<f64>,
    base: Tf,
    flange: Tf,
    moving: Vec<MovingShape>,
    fixed: Vec<FixedShape>,
    /// Pairs of moving shapes (indices into `moving`).
    self_pairs: Vec<(u16, u16)>,
    /// Moving shape against fixed shape (indices into `moving`, `fixed`).
    fixed_pairs: Vec<(u16, u16)>,
    /// Per pair (self pairs, then fixed pairs): the range `[lo, hi)` of the joints that move one body of the pair
    /// relative to the other.
    pair_joints: Vec<(u8, u8)>,
    body_names: Vec<String>,
    obstacle_names: Vec<String>,
    /// `Rᵢ` per joint, m (see the module documentation): the largest of `reach_body` over the bodies.
    reach_m: Vec<f64>,
    /// `Rᵢ,b` per joint `i` and body `b` (index `i·(n + 2) + b`), m: the bound for the shapes of body `b` alone.
    reach_body: Vec<f64>,
    /// Per pair, the body whose motion relative to the other changes the pair's distance (the distal link of a
    /// self pair, the link of a world pair).
    pair_body: Vec<u8>,
    /// The other arm of a shared world ([`CollisionModel::add_other_arm`]): the index of its first capsule in
    /// `fixed`, and per capsule the other model's moving shape.
    other: Option<OtherSlots>,
}

/// Where the capsules of another arm sit among the fixed shapes (see [`CollisionModel::add_other_arm`]).
#[derive(Debug, Clone, PartialEq)]
struct OtherSlots {
    first: usize,
    shapes: Vec<MovingShape>,
}

fn vec3(v: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

fn all_finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}

fn box_shape(center: &[f64; 3], half: &[f64; 3], rpy: &[f64; 3]) -> BoxShape {
    BoxShape {
        pose: Isometry3::from_parts(
            Translation3::from(vec3(center)),
            UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
        ),
        cuboid: Cuboid::new(vec3(half)),
    }
}

impl CollisionModel {
    /// Builds the model of `chain` with the robot file's geometry `spec` and the obstacles of `scene`.
    pub fn new(chain: &Chain, spec: &CollisionSpec, scene: &Scene) -> Result<CollisionModel, CollisionError> {
        scene.validate()?;
        let n = chain.dof();
        let mut body_names = vec!["base".to_string()];
        body_names.extend(chain.joint_names().iter().map(|s| s.to_string()));
        body_names.push("hand".to_string());
        let body_index = |name: &str| -> Result<u8, CollisionError> {
            body_names
                .iter()
                .position(|b| b == name)
                .map(|i| i as u8)
                .ok_or_else(|| CollisionError::UnknownBody(name.to_string()))
        };
        let base = Tf::from_pose(chain.base());
        let mut moving = Vec::new();
        let mut fixed = Vec::new();
        let mut add_capsule = |what: &'static str, body: &str, a: &[f64; 3], b: &[f64; 3], r: f64| {
            let idx = body_index(body)?;
            if !(all_finite(a) && all_finite(b) && r.is_finite()) {
                return Err(CollisionError::NotFinite { what, body: body.to_string() });
            }
            if r <= 0.0 {
                return Err(CollisionError::NotPositive { what, body: body.to_string(), value: r });
            }
            let local = Capsule { a: vec3(a), b: vec3(b), r };
            if idx == 0 {
                let world = Capsule { a: base.transform_point(&local.a), b: base.transform_point(&local.b), r };
                fixed.push(FixedShape { owner: BodyId::Link(0), geom: FixedGeom::Capsule(world) });
            } else {
                moving.push(MovingShape { body: idx, local });
            }
            Ok(())
        };
        for c in &spec.capsule {
            add_capsule("capsule", &c.body, &c.a, &c.b, c.radius)?;
        }
        for s in &spec.sphere {
            add_capsule("sphere", &s.body, &s.center, &s.center, s.radius)?;
        }
        for b in &spec.boxes {
            if body_index(&b.body)? != 0 {
                return Err(CollisionError::BoxOnMovingBody(b.body.clone()));
            }
            if !(all_finite(&b.center) && all_finite(&b.half_extents) && all_finite(&b.rpy)) {
                return Err(CollisionError::NotFinite { what: "box", body: b.body.clone() });
            }
            if let Some(h) = b.half_extents.iter().find(|h| **h <= 0.0) {
                return Err(CollisionError::NotPositive { what: "box", body: b.body.clone(), value: *h });
            }
            let mut shape = box_shape(&b.center, &b.half_extents, &b.rpy);
            shape.pose = chain.base() * shape.pose;
            fixed.push(FixedShape { owner: BodyId::Link(0), geom: FixedGeom::Box(shape) });
        }
        if moving.len() > MAX_MOVING_SHAPES {
            return Err(CollisionError::TooManyShapes { got: moving.len(), max: MAX_MOVING_SHAPES });
        }
        // Which bodies have shapes, and so which pairs are adjacent.
        let has_shape = |b: u8| b == 0 && !fixed.is_empty() || moving.iter().any(|m| m.body == b);
        let with_shapes: Vec<u8> = (0..(n + 2) as u8).filter(|b| has_shape(*b)).collect();
        // The base is adjacent to the first link only; moving bodies to the next moving body with shapes.
        let adjacent = |x: u8, y: u8| {
            let (lo, hi) = (x.min(y), x.max(y));
            if lo == 0 {
                return hi == 1;
            }
            with_shapes.windows(2).any(|w| w[0] == lo && w[1] == hi)
        };
        let mut ignored = Vec::new();
        for [x, y] in &spec.ignore {
            ignored.push((body_index(x)?, body_index(y)?));
        }
        let is_ignored = |x: u8, y: u8| ignored.iter().any(|&(a, b)| (a, b) == (x, y) || (a, b) == (y, x));
        let checked = |x: u8, y: u8| x != y && !adjacent(x, y) && !is_ignored(x, y);
        let mut self_pairs = Vec::new();
        for i in 0..moving.len() {
            for j in i + 1..moving.len() {
                if checked(moving[i].body, moving[j].body) {
                    self_pairs.push((i as u16, j as u16));
                }
            }
        }
        let mut obstacle_names = Vec::new();
        let mut obstacle_excludes: Vec<Vec<u8>> = Vec::new();
        let mut add_obstacle = |name: &Option<String>, kind: &str, exclude: &[String], geom: FixedGeom| {
            let idx = obstacle_names.len();
            obstacle_names.push(name.clone().unwrap_or_else(|| format!("{kind}{idx}")));
            let ex = exclude.iter().map(|b| body_index(b)).collect::<Result<Vec<u8>, _>>()?;
            obstacle_excludes.push(ex);
            fixed.push(FixedShape { owner: BodyId::Obstacle(idx as u16), geom });
            Ok::<(), CollisionError>(())
        };
        for p in &scene.plane {
            let normal = vec3(&p.normal);
            let norm = normal.norm();
            add_obstacle(&p.name, "plane", &p.exclude, FixedGeom::Plane { normal: normal / norm, offset: p.offset })?;
        }
        for b in &scene.boxes {
            add_obstacle(&b.name, "box", &b.exclude, FixedGeom::Box(box_shape(&b.center, &b.half_extents, &b.rpy)))?;
        }
        for s in &scene.sphere {
            let c = vec3(&s.center);
            add_obstacle(&s.name, "sphere", &s.exclude, FixedGeom::Capsule(Capsule { a: c, b: c, r: s.radius }))?;
        }
        for c in &scene.capsule {
            let geom = FixedGeom::Capsule(Capsule { a: vec3(&c.a), b: vec3(&c.b), r: c.radius });
            add_obstacle(&c.name, "capsule", &c.exclude, geom)?;
        }
        let mut fixed_pairs = Vec::new();
        for (i, m) in moving.iter().enumerate() {
            for (j, f) in fixed.iter().enumerate() {
                let check = match f.owner {
                    BodyId::Link(b) => checked(m.body, b),
                    BodyId::Obstacle(o) => !obstacle_excludes[o as usize].contains(&m.body),
                };
                if check {
                    fixed_pairs.push((i as u16, j as u16));
                }
            }
        }
        // Joint i turns frame i + 1 and everything after it: bodies a < b move relative to each other by joints
        // a..b, a body b relative to the fixed world by joints 0..b (the hand, frame n + 1, by all n).
        let mut pair_joints: Vec<(u8, u8)> = self_pairs
            .iter()
            .map(|&(i, j)| {
                let (a, b) = (moving[i as usize].body, moving[j as usize].body);
                (a.min(b), a.max(b).min(n as u8))
            })
            .collect();
        // The first joint's axis is fixed in the world: turning about an axis along a plane's normal does not
        // change any distance to the plane.
        let first_axis = base.mul(&chain.tf_joint(0)).r.column(2).into_owned();
        pair_joints.extend(fixed_pairs.iter().map(|&(i, j)| {
            let lo = match &fixed[j as usize].geom {
                FixedGeom::Plane { normal, .. } if normal.cross(&first_axis).norm() < 1e-12 => 1,
                _ => 0,
            };
            let hi = moving[i as usize].body.min(n as u8);
            (lo.min(hi), hi)
        }));
        let placements: Vec<Tf> = (0..n).map(|i| chain.tf_joint(i)).collect();
        let flange = Tf::from_pose(chain.flange());
        let reach_body = reach(&placements, &flange, &moving, n);
        let reach_m = reach_body.chunks(n + 2).map(|r| r.iter().copied().fold(0.0, f64::max)).collect();
        let mut pair_body: Vec<u8> =
            self_pairs.iter().map(|&(i, j)| moving[i as usize].body.max(moving[j as usize].body)).collect();
        pair_body.extend(fixed_pairs.iter().map(|&(i, _)| moving[i as usize].body));
        Ok(CollisionModel {
            offsets: chain.joints().iter().map(|j| j.offset).collect(),
            placements,
            base,
            flange,
            moving,
            fixed,
            self_pairs,
            fixed_pairs,
            pair_joints,
            body_names,
            obstacle_names,
            reach_m,
            reach_body,
            pair_body,
            other: None,
        })
    }

    /// Adds another arm of the same body as obstacles (a shared world, issue 19): [`OTHER_ARM_PIECES`] capsule
    /// obstacles per shape on `other`'s moving bodies (its links and hand; its own base shapes are not added: the
    /// body is this model's base already), named `<prefix>.<body>`, checked against every moving body of this
    /// model. Both
    /// models must have the same world frame (the body frame of [`crate::robot::Body`]). The capsules start at
    /// `other`'s zero configuration; [`CollisionModel::place_other_arm`] moves them. Replaces an arm added before.
    pub fn add_other_arm(&mut self, other: &CollisionModel, prefix: &str) {
        if let Some(slots) = self.other.take() {
            // Drop the previous arm's obstacles and their pairs (they are the last fixed shapes).
            let n_self = self.self_pairs.len();
            let keep: Vec<bool> = self.fixed_pairs.iter().map(|&(_, j)| (j as usize) < slots.first).collect();
            let mut k = keep.iter();
            self.fixed_pairs.retain(|_| *k.next().unwrap_or(&true));
            let mut idx = 0usize;
            self.pair_joints.retain(|_| {
                idx += 1;
                idx <= n_self || keep[idx - 1 - n_self]
            });
            let mut idx = 0usize;
            self.pair_body.retain(|_| {
                idx += 1;
                idx <= n_self || keep[idx - 1 - n_self]
            });
            self.fixed.truncate(slots.first);
            self.obstacle_names.truncate(self.fixed.iter().filter(|f| matches!(f.owner, BodyId::Obstacle(_))).count());
        }
        let first = self.fixed.len();
        let n = self.dof();
        let pieces: Vec<MovingShape> = (0..OTHER_ARM_PIECES).flat_map(|_| other.moving.iter().cloned()).collect();
        for m in &pieces {
            let idx = self.obstacle_names.len();
            self.obstacle_names.push(format!("{prefix}.{}", other.body_name(BodyId::Link(m.body))));
            let j = self.fixed.len() as u16;
            self.fixed.push(FixedShape { owner: BodyId::Obstacle(idx as u16), geom: FixedGeom::Capsule(m.local) });
            for (i, mine) in self.moving.iter().enumerate() {
                self.fixed_pairs.push((i as u16, j));
                self.pair_joints.push((0, mine.body.min(n as u8)));
                self.pair_body.push(mine.body);
            }
        }
        self.other = Some(OtherSlots { first, shapes: pieces });
        let zero = vec![0.0; other.dof()];
        let none = vec![0.0; other.n_bodies()];
        self.place_other_arm(other, &zero, &none);
    }

    /// Whether another arm was added ([`CollisionModel::add_other_arm`]).
    pub fn has_other_arm(&self) -> bool {
        self.other.is_some()
    }

    /// Puts the other arm's capsules ([`CollisionModel::add_other_arm`]) at `other`'s joint values `q` (rad), each
    /// capsule's radius grown by `inflation_m[b]` for its body `b` (m; a body index of `other`: base, links,
    /// hand), so that one placement covers every configuration of a joint box around `q` (see
    /// [`CollisionModel::inflation_m`]). `false`, and nothing moved, without another arm or when a value is not
    /// finite or an inflation is negative. Allocates nothing.
    pub fn place_other_arm(&mut self, other: &CollisionModel, q: &[f64], inflation_m: &[f64]) -> bool {
        let Some(slots) = &self.other else {
            return false;
        };
        if inflation_m.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
            return false;
        }
        let mut frames = [Tf::IDENTITY; MAX_BODIES];
        if !other.fill_frames(q, &mut frames) {
            return false;
        }
        for (k, m) in slots.shapes.iter().enumerate() {
            let f = &frames[m.body as usize];
            let grow = inflation_m.get(m.body as usize).copied().unwrap_or(0.0);
            let c = Capsule { a: f.transform_point(&m.local.a), b: f.transform_point(&m.local.b), r: m.local.r + grow };
            self.fixed[slots.first + k].geom = FixedGeom::Capsule(c);
        }
        true
    }

    /// The number of shapes on moving bodies (links and hand).
    pub fn n_moving_shapes(&self) -> usize {
        self.moving.len()
    }

    /// The body (index: base, links, hand) of each moving shape, in the order of [`CollisionModel::moving_capsules`].
    pub fn moving_shape_body(&self, k: usize) -> u8 {
        self.moving[k].body
    }

    /// Every moving shape's capsule in the world frame for joint values `q` (rad) into `out` (at least
    /// [`CollisionModel::n_moving_shapes`] long), in declaration order; `false` if a value is not finite.
    /// Allocates nothing.
    pub fn moving_capsules(&self, q: &[f64], out: &mut [Capsule]) -> bool {
        let mut frames = [Tf::IDENTITY; MAX_BODIES];
        if !self.fill_frames(q, &mut frames) {
            return false;
        }
        for (o, m) in out.iter_mut().zip(&self.moving) {
            let f = &frames[m.body as usize];
            *o = Capsule { a: f.transform_point(&m.local.a), b: f.transform_point(&m.local.b), r: m.local.r };
        }
        true
    }

    /// [`CollisionModel::moving_capsules`], and each joint's axis in the world frame at `q` into `axes` (at least
    /// [`CollisionModel::dof`] long: a point on the axis and its unit direction, m); `false` if a value is not
    /// finite. Allocates nothing.
    pub fn moving_capsules_and_axes(
        &self,
        q: &[f64],
        out: &mut [Capsule],
        axes: &mut [(Vector3<f64>, Vector3<f64>)],
    ) -> bool {
        let mut frames = [Tf::IDENTITY; MAX_BODIES];
        if !self.fill_frames(q, &mut frames) {
            return false;
        }
        for (o, m) in out.iter_mut().zip(&self.moving) {
            let f = &frames[m.body as usize];
            *o = Capsule { a: f.transform_point(&m.local.a), b: f.transform_point(&m.local.b), r: m.local.r };
        }
        // Joint i turns frame i + 1 about its own z axis (`mul_rz`): that axis, in the world frame.
        for (i, a) in axes.iter_mut().enumerate().take(self.placements.len()) {
            let f = &frames[i + 1];
            *a = (f.p, f.r.column(2).into_owned());
        }
        true
    }

    /// Puts the other arm's capsules ([`CollisionModel::add_other_arm`]) where `caps` says (world frame,
    /// [`OTHER_ARM_PIECES`] times one per moving shape of the other model, piece after piece, each in the other
    /// model's shape order; each may be grown to cover a motion, see
    /// [`crate::pipeline::Pipeline::motion_envelope`]). `false`, and nothing moved, without another arm, for a
    /// wrong count, a non-finite value or a negative radius.
    pub fn place_other_capsules(&mut self, caps: &[Capsule]) -> bool {
        let Some(slots) = &self.other else {
            return false;
        };
        let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        if caps.len() != slots.shapes.len() || caps.iter().any(|c| !(finite(&c.a) && finite(&c.b) && c.r >= 0.0)) {
            return false;
        }
        for (k, c) in caps.iter().enumerate() {
            self.fixed[slots.first + k].geom = FixedGeom::Capsule(*c);
        }
        true
    }

    /// Puts the other arm's capsules where they are in `src` (a model with the same other arm, e.g. a clone of
    /// this one placed since): copies the placed capsules, allocates nothing. `false`, and nothing moved, when
    /// either model has no other arm or their other arms differ in layout.
    pub fn copy_other_arm_from(&mut self, src: &CollisionModel) -> bool {
        let (Some(mine), Some(theirs)) = (&self.other, &src.other) else {
            return false;
        };
        let (a, b, k) = (mine.first, theirs.first, mine.shapes.len());
        if k != theirs.shapes.len() || self.fixed.len() < a + k || src.fixed.len() < b + k {
            return false;
        }
        for j in 0..k {
            self.fixed[a + j].geom = src.fixed[b + j].geom.clone();
        }
        true
    }

    /// How far each body of this model (base, links, hand) can be from where it is at `center` (rad) while every
    /// joint `i` stays within `half_width[i]` (rad) of it, m: `Σᵢ Rᵢ,b·half_widthᵢ` ([`CollisionModel::reach_body_m`];
    /// every core point moves along a path in the box by at most that), into `out` (one value per body). So a
    /// capsule of body `b` placed at `center` and grown by `out[b]` contains the body's capsule anywhere in the box.
    pub fn inflation_m(&self, half_width: &[f64], out: &mut [f64]) {
        let nb = self.n_bodies();
        for (b, o) in out.iter_mut().enumerate().take(nb) {
            *o = half_width.iter().enumerate().map(|(i, h)| self.reach_body[i * nb + b] * h.abs()).sum();
        }
    }

    /// The number of joints the model expects.
    pub fn dof(&self) -> usize {
        self.placements.len()
    }

    /// The number of checked pairs of shapes.
    pub fn n_pairs(&self) -> usize {
        self.self_pairs.len() + self.fixed_pairs.len()
    }

    /// Whether the model checks nothing (no shape, or no pair).
    pub fn is_empty(&self) -> bool {
        self.n_pairs() == 0
    }

    /// The name of a body: `base`, a joint's name, `hand`, or an obstacle's name.
    pub fn body_name(&self, id: BodyId) -> &str {
        match id {
            BodyId::Link(i) => self.body_names.get(i as usize).map_or("?", |s| s.as_str()),
            BodyId::Obstacle(i) => self.obstacle_names.get(i as usize).map_or("?", |s| s.as_str()),
        }
    }

    /// `Rᵢ` per joint, m: no shape point moves by more than `Rᵢ·|Δqᵢ|` when joint `i` turns by `Δqᵢ` (rad).
    pub fn reach_m(&self) -> &[f64] {
        &self.reach_m
    }

    /// `Rᵢ,b` per joint `i` and body `b`, m, at index `i·(n + 2) + b` (bodies: base, the links, the hand): no core
    /// point of body `b` moves by more than `Rᵢ,b·|Δqᵢ|` when joint `i` turns by `Δqᵢ`.
    pub fn reach_body_m(&self) -> &[f64] {
        &self.reach_body
    }

    /// Per pair (in the order of [`CollisionModel::checked_pairs`]), the body whose reach bounds the change of the
    /// pair's distance over [`CollisionModel::pair_joints`]: `|Δd| ≤ Σ_{lo ≤ i < hi} Rᵢ,b·|Δqᵢ|`.
    pub fn pair_bodies(&self) -> &[u8] {
        &self.pair_body
    }

    /// The number of bodies (base, links, hand).
    pub fn n_bodies(&self) -> usize {
        self.placements.len() + 2
    }

    /// `Σ Rᵢ·|Δqᵢ|`, m: a bound on how much any checked distance changes between `q` and `q + dq` (rad), along
    /// any path on which every joint stays between its two values.
    pub fn sweep_bound_m(&self, dq: &[f64]) -> f64 {
        self.reach_m.iter().zip(dq).map(|(r, d)| r * d.abs()).sum()
    }

    /// The pairs the model checks, by body names (each pair of shapes once).
    pub fn checked_pairs(&self) -> Vec<(&str, &str)> {
        let link = |b: u8| self.body_name(BodyId::Link(b));
        let mut out: Vec<(&str, &str)> = self
            .self_pairs
            .iter()
            .map(|&(i, j)| (link(self.moving[i as usize].body), link(self.moving[j as usize].body)))
            .collect();
        out.extend(
            self.fixed_pairs
                .iter()
                .map(|&(i, j)| (link(self.moving[i as usize].body), self.body_name(self.fixed[j as usize].owner))),
        );
        out
    }

    /// The smallest distance over every checked pair for joint values `q` (rad; missing values count as 0), and the
    /// pair. A non-finite joint value gives `-∞` (never safe). Allocates nothing.
    pub fn distances(&self, q: &[f64]) -> MinDistance {
        self.evaluate(q, |_, _| {})
    }

    /// Every checked pair's distance for `q` into `out` (one entry per pair, in the order of
    /// [`CollisionModel::checked_pairs`]; m), and the smallest. `out` must hold [`CollisionModel::n_pairs`] values;
    /// a non-finite joint value gives `-∞` everywhere.
    pub fn pair_distances(&self, q: &[f64], out: &mut [f64]) -> MinDistance {
        let d = self.evaluate(q, |p, d| out[p] = d);
        if d.distance_m == f64::NEG_INFINITY && d.pair.is_none() {
            out.iter_mut().for_each(|v| *v = f64::NEG_INFINITY);
        }
        d
    }

    /// Per pair, the range `[lo, hi)` of joint indices that move its two bodies relative to each other: the pair's
    /// distance changes by at most `Σ_{lo ≤ i < hi} Rᵢ·|Δqᵢ|` (see the module documentation).
    pub fn pair_joints(&self) -> &[(u8, u8)] {
        &self.pair_joints
    }

    /// Evaluates every pair, calling `each(pair index, distance)`, and returns the smallest.
    fn evaluate(&self, q: &[f64], mut each: impl FnMut(usize, f64)) -> MinDistance {
        let mut frames = [Tf::IDENTITY; MAX_BODIES];
        if !self.fill_frames(q, &mut frames) {
            return MinDistance { distance_m: f64::NEG_INFINITY, pair: None };
        }
        let mut world = [Capsule::ZERO; MAX_MOVING_SHAPES];
        for (w, m) in world.iter_mut().zip(&self.moving) {
            let f = &frames[m.body as usize];
            *w = Capsule { a: f.transform_point(&m.local.a), b: f.transform_point(&m.local.b), r: m.local.r };
        }
        let mut best = MinDistance { distance_m: f64::INFINITY, pair: None };
        let mut consider = |p: usize, d: f64, pair: (BodyId, BodyId)| {
            let d = if d.is_nan() { f64::NEG_INFINITY } else { d };
            each(p, d);
            if d < best.distance_m || best.pair.is_none() {
                best = MinDistance { distance_m: d, pair: Some(pair) };
            }
        };
        for (p, &(i, j)) in self.self_pairs.iter().enumerate() {
            let d = distance::capsule_capsule(&world[i as usize], &world[j as usize]);
            let (bi, bj) = (self.moving[i as usize].body, self.moving[j as usize].body);
            consider(p, d, (BodyId::Link(bi), BodyId::Link(bj)));
        }
        let n_self = self.self_pairs.len();
        for (p, &(i, j)) in self.fixed_pairs.iter().enumerate() {
            let c = &world[i as usize];
            let f = &self.fixed[j as usize];
            let d = match &f.geom {
                FixedGeom::Capsule(o) => distance::capsule_capsule(c, o),
                FixedGeom::Plane { normal, offset } => distance::capsule_plane(c, normal, *offset),
                FixedGeom::Box(b) => distance::capsule_box(c, b),
            };
            consider(n_self + p, d, (BodyId::Link(self.moving[i as usize].body), f.owner));
        }
        best
    }

    /// Every shape of the model in the world frame (the chain's root, where its base is placed) for joint values `q`
    /// (rad; missing values count as 0), for display: the moving bodies' capsules (spheres have `a = b`), then the
    /// fixed ones (the robot's own body, then the scene's obstacles), in declaration order. `None` if a value of `q`
    /// is not finite. Allocates (not for the control loop).
    pub fn world_shapes(&self, q: &[f64]) -> Option<Vec<WorldShape>> {
        let mut frames = [Tf::IDENTITY; MAX_BODIES];
        if !self.fill_frames(q, &mut frames) {
            return None;
        }
        let mut out = Vec::with_capacity(self.moving.len() + self.fixed.len());
        for m in &self.moving {
            let f = &frames[m.body as usize];
            let c = Capsule { a: f.transform_point(&m.local.a), b: f.transform_point(&m.local.b), r: m.local.r };
            out.push(WorldShape { owner: BodyId::Link(m.body), moving: true, geom: WorldGeom::Capsule(c) });
        }
        for f in &self.fixed {
            let geom = match &f.geom {
                FixedGeom::Capsule(c) => WorldGeom::Capsule(*c),
                FixedGeom::Box(b) => WorldGeom::Box { pose: b.pose, half_extents: b.cuboid.half_extents },
                FixedGeom::Plane { normal, offset } => WorldGeom::Plane { normal: *normal, offset: *offset },
            };
            out.push(WorldShape { owner: f.owner, moving: false, geom });
        }
        Some(out)
    }

    /// The smallest distance over every checked pair, m (see [`CollisionModel::distances`]): the collision term of
    /// an optimiser's objective, `&[f64] -> f64`.
    pub fn min_distance(&self, q: &[f64]) -> f64 {
        self.distances(q).distance_m
    }

    /// The world frames of every body for `q` into `frames` (base, links, flange); `false` if a value is not finite.
    fn fill_frames(&self, q: &[f64], frames: &mut [Tf; MAX_BODIES]) -> bool {
        let mut t = self.base;
        frames[0] = t;
        for (i, (p, o)) in self.placements.iter().zip(&self.offsets).enumerate() {
            let qi = q.get(i).copied().unwrap_or(0.0);
            if !qi.is_finite() {
                return false;
            }
            t = t.mul(p).mul_rz(qi + o);
            frames[i + 1] = t;
        }
        frames[self.placements.len() + 1] = t.mul(&self.flange);
        true
    }
}

/// The IK's redundancy objective takes the model as its collision clearance: the smallest distance, m.
impl crate::ik::Clearance for CollisionModel {
    fn distance_m(&self, q: &[f64]) -> f64 {
        self.min_distance(q)
    }
}

/// `Rᵢ,b` per joint `i` and body `b` (index `i·(n + 2) + b`; see the module documentation): a bound of the
/// distance of every core point of body `b` from joint `i`'s axis, whatever `q` (0 for a body the joint does not
/// move or one without shapes). The radii do not count: a capsule's distance to anything is its core's distance less
/// the radius, so only the core's motion changes it. Exact for the joint's own link (and for the hand on the last
/// joint, fixed to it through the flange); further out, the axis distance of the next joint's origin plus the
/// lengths of the fixed translations after it plus the body's core extent.
fn reach(placements: &[Tf], flange: &Tf, moving: &[MovingShape], n: usize) -> Vec<f64> {
    let axis_dist = |p: &Vector3<f64>| (p.x * p.x + p.y * p.y).sqrt();
    let nb = n + 2;
    // Core extent of each body's shapes from its own origin.
    let mut extent = vec![f64::NEG_INFINITY; nb];
    for m in moving {
        let e = m.local.a.norm().max(m.local.b.norm());
        extent[m.body as usize] = extent[m.body as usize].max(e);
    }
    // The fixed transform from frame f - 1 to frame f.
    let step = |f: usize| if f <= n { placements[f - 1] } else { *flange };
    let mut out = vec![0.0f64; n * nb];
    for i in 0..n {
        let own = i + 1;
        let row = &mut out[i * nb..(i + 1) * nb];
        for m in moving {
            let b = m.body as usize;
            if b == own {
                row[b] = row[b].max(axis_dist(&m.local.a)).max(axis_dist(&m.local.b));
            } else if b == n + 1 && own == n {
                // The hand is fixed to the last joint's frame through the flange.
                let (a, e) = (flange.transform_point(&m.local.a), flange.transform_point(&m.local.b));
                row[b] = row[b].max(axis_dist(&a)).max(axis_dist(&e));
            }
        }
        if own == n {
            continue;
        }
        let mut along = axis_dist(&step(own + 1).p);
        for (f, e) in extent.iter().enumerate().skip(own + 1) {
            if f > own + 1 {
                along += step(f).p.norm();
            }
            if e.is_finite() {
                row[f] = along + e;
            }
        }
    }
    out
}
