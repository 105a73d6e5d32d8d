//! The collision scene as Foxglove draws it: the robot's collision capsules at the commanded configuration, its own
//! fixed body (the humanoid's torso, head, pelvis and other arm; the iiwa's and the Panda's link 0) and the scene's
//! obstacles (the mounting table, a user's boxes, spheres, capsules), as one `foxglove.SceneUpdate` per shown command
//! on `/<robot>/<arm>/collision`, plus the current smallest distance.
//!
//! Pure: [`CollisionView::update`] turns one joint command into a [`SceneUpdate`] from the robot's own copy of the
//! collision model ([`crate::robot::command_collision`]: the preset's scene and margin, the same as its guard's);
//! the live view ([`crate::view::View`]) and the recordings ([`crate::view::McapView`]) log it beside the frames.
//!
//! Every entity is in the [`WORLD_FRAME`] (the chain's root, the frame the collision model computes in) and
//! replaces the one of the same id at each update. Entity ids and their `kind` metadata:
//! - `<robot>/<arm>/link/<body>/<k>`, kind `link`: the `k`-th capsule (a cylinder and two end spheres) or sphere of a
//!   moving body (`<body>` a joint's name or `hand`); one per shape of the robot file's `[collision]` section on a
//!   moving body.
//! - `<robot>/<arm>/body/<k>`, kind `body`: the `k`-th shape of the robot's own fixed body (capsule or box).
//! - `<robot>/<arm>/scene/<name>`, kind `obstacle`: a scene obstacle; a plane is drawn as a thin square
//!   ([`PLANE_SIZE_M`]) whose top face is the plane, centred on the point of the plane closest to the base.
//! - `<robot>/<arm>/min_distance`, kind `distance`: a text above the tool, `d = 21.3 mm (a6 – table)`, with metadata
//!   `distance_m` (m, `inf` when nothing is checked), `margin_m`, `body_a`, `body_b`.
//!
//! The two bodies of the closest pair are drawn orange, red when closer than the margin.

use std::sync::Arc;

use foxglove::{
    Encode,
    messages::{
        Color, CubePrimitive, CylinderPrimitive, KeyValuePair, Pose as FoxPose, Quaternion, SceneEntity, SceneUpdate,
        SpherePrimitive, TextPrimitive, Vector3,
    },
};
use nalgebra::{UnitQuaternion, Vector3 as V3};
use teleglove_core::{
    collision::{BodyId, CollisionModel, WorldGeom, WorldShape},
    kinematics::Chain,
    robot::Robot,
    robot_source::RobotSource,
};

use crate::{
    Error,
    keys::RobotArm,
    view::{ViewError, WORLD_FRAME, timestamp},
};

/// The side of the square a plane obstacle is drawn as, m.
pub const PLANE_SIZE_M: f64 = 2.0;
/// The thickness of a drawn plane, m (below the plane: its top face is the plane).
pub const PLANE_THICKNESS_M: f64 = 0.002;
/// The schema name of the collision topics.
pub const SCENE_UPDATE_SCHEMA_NAME: &str = "foxglove.SceneUpdate";

const LINK_COLOR: Color = Color { r: 0.2, g: 0.5, b: 0.9, a: 0.45 };
const BODY_COLOR: Color = Color { r: 0.6, g: 0.6, b: 0.6, a: 0.45 };
const OBSTACLE_COLOR: Color = Color { r: 0.55, g: 0.4, b: 0.25, a: 0.35 };
const CLOSE_COLOR: Color = Color { r: 1.0, g: 0.55, b: 0.0, a: 0.7 };
const BREACH_COLOR: Color = Color { r: 1.0, g: 0.0, b: 0.0, a: 0.8 };
const TEXT_COLOR: Color = Color { r: 1.0, g: 1.0, b: 1.0, a: 1.0 };

/// The collision topic of an arm: `/<robot>/<arm>/collision`.
pub fn collision_topic(arm: &crate::keys::RobotArm) -> String {
    format!("/{}/{}/collision", arm.robot, arm.arm)
}

/// The drawing of one robot's collision model.
#[derive(Debug, Clone)]
pub struct CollisionView {
    prefix: String,
    arm: Chain,
    model: Arc<CollisionModel>,
    margin_m: f64,
    /// Whether the robot's fixed body is drawn (`false` for the second arm of one body: the first draws it).
    draw_body: bool,
}

fn v3(v: &V3<f64>) -> Vector3 {
    Vector3 { x: v.x, y: v.y, z: v.z }
}

fn pose(p: &V3<f64>, q: &UnitQuaternion<f64>) -> FoxPose {
    FoxPose { position: Some(v3(p)), orientation: Some(Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }) }
}

/// The rotation that turns z onto `dir` (any unit-length or longer vector; identity for a zero one).
fn z_onto(dir: &V3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&V3::z(), dir).unwrap_or_else(|| {
        // `dir` is opposite z (or zero): half a turn about x.
        if dir.z < 0.0 {
            UnitQuaternion::from_axis_angle(&V3::x_axis(), std::f64::consts::PI)
        } else {
            UnitQuaternion::identity()
        }
    })
}

fn sphere(center: &V3<f64>, r: f64, color: Color) -> SpherePrimitive {
    SpherePrimitive {
        pose: Some(pose(center, &UnitQuaternion::identity())),
        size: Some(Vector3 { x: 2.0 * r, y: 2.0 * r, z: 2.0 * r }),
        color: Some(color),
    }
}

fn kv(key: &str, value: impl Into<String>) -> KeyValuePair {
    KeyValuePair { key: key.to_owned(), value: value.into() }
}

impl CollisionView {
    /// The drawing of `robot`'s collision model with its preset's scene and margin, its entities named under
    /// `prefix` (e.g. `paper/arm/`); `None` when the robot has no collision model (nothing is checked).
    pub fn new(robot: &Robot, prefix: impl Into<String>) -> Option<CollisionView> {
        CollisionView::new_in(robot, prefix, None)
    }

    /// As [`CollisionView::new`], with the obstacles of `scene` (a scene file's, robot base frame) instead of the
    /// preset's scene when given: the drawing of what a guard with `--scene` checks.
    pub fn new_in(
        robot: &Robot,
        prefix: impl Into<String>,
        scene: Option<&teleglove_core::collision::Scene>,
    ) -> Option<CollisionView> {
        let (model, margin_m) = crate::robot::command_collision_in(robot, scene)?;
        (!model.is_empty()).then(|| CollisionView::with_model(robot, prefix, model, margin_m))
    }

    /// The drawing of `model` (built for `robot`'s arm) with the margin `margin_m` (m).
    pub fn with_model(
        robot: &Robot,
        prefix: impl Into<String>,
        model: Arc<CollisionModel>,
        margin_m: f64,
    ) -> CollisionView {
        CollisionView { prefix: prefix.into(), arm: robot.arm.clone(), model, margin_m, draw_body: true }
    }

    /// Leaves the robot's fixed body out of the drawing (another arm of the same body draws it).
    pub fn without_body(mut self) -> CollisionView {
        self.draw_body = false;
        self
    }

    /// The collision model drawn.
    pub fn model(&self) -> &CollisionModel {
        &self.model
    }

    /// The scene for the command `positions` (rad: the arm's joints, then any finger joints, which are ignored) at
    /// `t_ns` (ns since the Unix epoch).
    pub fn update(&self, t_ns: u64, positions: &[f64]) -> Result<SceneUpdate, ViewError> {
        let n = self.arm.dof();
        if positions.len() < n {
            return Err(ViewError::JointCount { robot: self.prefix.clone(), expected: n, found: positions.len() });
        }
        let q = &positions[..n];
        if let Some(index) = q.iter().position(|v| !v.is_finite()) {
            return Err(ViewError::NotFinite { index });
        }
        let shapes = self.model.world_shapes(q).ok_or(ViewError::NotFinite { index: 0 })?;
        let closest = self.model.distances(q);
        let highlight = if closest.distance_m < self.margin_m { BREACH_COLOR } else { CLOSE_COLOR };
        let in_pair = |id: BodyId| closest.pair.is_some_and(|(a, b)| a == id || b == id);
        let ts = timestamp(t_ns);
        let mut entities = Vec::with_capacity(shapes.len() + 1);
        let mut per_body: std::collections::HashMap<BodyId, usize> = std::collections::HashMap::new();
        let mut n_fixed_body = 0usize;
        for shape in &shapes {
            if !self.draw_body && !shape.moving && matches!(shape.owner, BodyId::Link(_)) {
                continue;
            }
            let name = self.model.body_name(shape.owner).to_owned();
            let (id, kind, base_color) = match (shape.moving, shape.owner) {
                (true, _) => {
                    let k = per_body.entry(shape.owner).or_insert(0);
                    *k += 1;
                    (format!("{}link/{name}/{}", self.prefix, *k - 1), "link", LINK_COLOR)
                }
                (false, BodyId::Link(_)) => {
                    n_fixed_body += 1;
                    (format!("{}body/{}", self.prefix, n_fixed_body - 1), "body", BODY_COLOR)
                }
                (false, BodyId::Obstacle(_)) => (format!("{}scene/{name}", self.prefix), "obstacle", OBSTACLE_COLOR),
            };
            let color = if in_pair(shape.owner) { highlight } else { base_color };
            let mut entity = SceneEntity {
                timestamp: Some(ts),
                frame_id: WORLD_FRAME.to_owned(),
                id,
                metadata: vec![kv("kind", kind), kv("body", name)],
                ..SceneEntity::default()
            };
            self.draw(shape, color, &mut entity);
            entities.push(entity);
        }
        let (a, b) = closest.pair.map_or(("", ""), |(a, b)| (self.model.body_name(a), self.model.body_name(b)));
        let text = if closest.distance_m.is_finite() {
            format!("d = {:.1} mm ({a} – {b})", closest.distance_m * 1e3)
        } else {
            "d: nothing checked".to_owned()
        };
        let tool = self.arm.fk(q).translation.vector + V3::new(0.0, 0.0, 0.12);
        entities.push(SceneEntity {
            timestamp: Some(ts),
            frame_id: WORLD_FRAME.to_owned(),
            id: format!("{}min_distance", self.prefix),
            metadata: vec![
                kv("kind", "distance"),
                kv("distance_m", format!("{}", closest.distance_m)),
                kv("margin_m", format!("{}", self.margin_m)),
                kv("body_a", a),
                kv("body_b", b),
            ],
            texts: vec![TextPrimitive {
                pose: Some(pose(&tool, &UnitQuaternion::identity())),
                billboard: true,
                font_size: 14.0,
                scale_invariant: true,
                color: Some(if closest.distance_m < self.margin_m { BREACH_COLOR } else { TEXT_COLOR }),
                text,
            }],
            ..SceneEntity::default()
        });
        Ok(SceneUpdate { deletions: Vec::new(), entities })
    }

    /// Adds the primitives of `shape` to `entity`.
    fn draw(&self, shape: &WorldShape, color: Color, entity: &mut SceneEntity) {
        match &shape.geom {
            WorldGeom::Capsule(c) => {
                let axis = c.b - c.a;
                let len = axis.norm();
                entity.spheres.push(sphere(&c.a, c.r, color));
                if len > 1e-9 {
                    entity.spheres.push(sphere(&c.b, c.r, color));
                    entity.cylinders.push(CylinderPrimitive {
                        pose: Some(pose(&((c.a + c.b) / 2.0), &z_onto(&axis))),
                        size: Some(Vector3 { x: 2.0 * c.r, y: 2.0 * c.r, z: len }),
                        bottom_scale: 1.0,
                        top_scale: 1.0,
                        color: Some(color),
                    });
                }
            }
            WorldGeom::Box { pose: p, half_extents: h } => entity.cubes.push(CubePrimitive {
                pose: Some(pose(&p.translation.vector, &p.rotation)),
                size: Some(v3(&(h * 2.0))),
                color: Some(color),
            }),
            WorldGeom::Plane { normal, offset } => {
                // The point of the plane closest to the base, and the square below it.
                let base = self.arm.base().translation.vector;
                let on_plane = base - normal * (normal.dot(&base) - offset);
                let center = on_plane - normal * (PLANE_THICKNESS_M / 2.0);
                entity.cubes.push(CubePrimitive {
                    pose: Some(pose(&center, &z_onto(normal))),
                    size: Some(Vector3 { x: PLANE_SIZE_M, y: PLANE_SIZE_M, z: PLANE_THICKNESS_M }),
                    color: Some(color),
                });
            }
        }
    }
}

/// The schema of the collision topics: `foxglove.SceneUpdate`, protobuf (its file descriptor set).
pub fn scene_update_schema() -> foxglove::Schema {
    SceneUpdate::get_schema().expect("the SDK's well-known types carry their schema")
}

/// The robot a drawing shows for `source`: an arm of a body preset (`ar601/left`) as the shared world has it (its
/// links and hand and the body, the other arm drawn by its own commands: [`crate::world::body_arm`]), else the
/// robot itself.
pub fn drawn_robot(source: &RobotSource) -> Result<Robot, Error> {
    match crate::world::body_arm(source) {
        Some((_, _, arm)) => Ok(arm.robot),
        None => crate::load_robot(source),
    }
}

/// The body an arm belongs to (`ar601` for `ar601/left`), for drawing its fixed body once.
pub fn body_of(source: &RobotSource) -> Option<String> {
    crate::world::body_arm(source).map(|(body, _, _)| body.name)
}

/// The live view's collision drawing of `arm` (robot `source`, with the obstacles of `scene` or else the preset's)
/// and its channel on `ctx`; `None` for a robot without a collision model.
pub(crate) fn live_channel(
    ctx: &Arc<foxglove::Context>,
    source: &RobotSource,
    arm: &RobotArm,
    scene: Option<&teleglove_core::collision::Scene>,
    draw_body: bool,
) -> Result<Option<(CollisionView, foxglove::Channel<SceneUpdate>)>, Error> {
    let robot = drawn_robot(source)?;
    let Some(mut view) = CollisionView::new_in(&robot, format!("{}/{}/", arm.robot, arm.arm), scene) else {
        return Ok(None);
    };
    if !draw_body {
        view = view.without_body();
    }
    Ok(Some((view, ctx.channel_builder(collision_topic(arm)).build::<SceneUpdate>())))
}

/// A recording's collision drawing of `arm` as the robot `model` (with the obstacles of `scene`, else the
/// preset's), and its MCAP channel (the schema added once, kept in `schema`); `None` for an unknown arm or a robot
/// without a collision model.
pub(crate) fn mcap_channel<W: std::io::Write + std::io::Seek>(
    writer: &mut mcap::Writer<W>,
    schema: &mut Option<u16>,
    model: Option<&RobotSource>,
    arm: Option<&RobotArm>,
    scene: Option<&teleglove_core::collision::Scene>,
    draw_body: bool,
) -> Result<Option<(CollisionView, u16)>, mcap::McapError> {
    let Some(arm) = arm else { return Ok(None) };
    let robot = model.and_then(|s| drawn_robot(s).ok());
    let Some(mut view) = robot.and_then(|r| CollisionView::new_in(&r, format!("{}/{}/", arm.robot, arm.arm), scene))
    else {
        return Ok(None);
    };
    if !draw_body {
        view = view.without_body();
    }
    let schema_id = match *schema {
        Some(id) => id,
        None => {
            let s = scene_update_schema();
            let id = writer.add_schema(&s.name, &s.encoding, &s.data)?;
            *schema = Some(id);
            id
        }
    };
    let channel =
        writer.add_channel(schema_id, &collision_topic(arm), "protobuf", &std::collections::BTreeMap::new())?;
    Ok(Some((view, channel)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;
    use teleglove_core::collision::{Capsule, distance};

    fn vec_of(v: &Vector3) -> V3<f64> {
        V3::new(v.x, v.y, v.z)
    }

    fn rot_of(p: &FoxPose) -> UnitQuaternion<f64> {
        let q = p.orientation.as_ref().unwrap();
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z))
    }

    /// A capsule rebuilt from its drawing: the cylinder's two face centres and its radius (a sphere: its centre).
    fn capsule_of(e: &SceneEntity) -> Capsule {
        match e.cylinders.as_slice() {
            [c] => {
                let p = c.pose.as_ref().unwrap();
                let size = c.size.as_ref().unwrap();
                let half = rot_of(p) * V3::new(0.0, 0.0, size.z / 2.0);
                let mid = vec_of(p.position.as_ref().unwrap());
                assert_eq!(e.spheres.len(), 2, "{}", e.id);
                Capsule { a: mid - half, b: mid + half, r: size.x / 2.0 }
            }
            [] => {
                let s = &e.spheres[0];
                let c = vec_of(s.pose.as_ref().unwrap().position.as_ref().unwrap());
                Capsule { a: c, b: c, r: s.size.as_ref().unwrap().x / 2.0 }
            }
            _ => panic!("{}: more than one cylinder", e.id),
        }
    }

    fn q_of(robot: &Robot, seed: u64) -> Vec<f64> {
        // A deterministic configuration inside the limits, plus the 15 finger joints.
        let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let mut q: Vec<f64> = robot
            .arm
            .limits()
            .iter()
            .map(|l| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                let u = (x >> 11) as f64 / (1u64 << 53) as f64;
                l.min + (l.max - l.min) * (0.2 + 0.6 * u)
            })
            .collect();
        q.extend([0.1; 15]);
        q
    }

    /// Every moving shape of the robot file is drawn once, where the arm's own forward kinematics puts it, and the
    /// drawn distance is the model's.
    #[test]
    fn the_capsules_are_drawn_where_the_kinematics_puts_them() {
        for name in ["paper", "iiwa14", "panda"] {
            let robot = Robot::preset(name).unwrap();
            let view = CollisionView::new(&robot, format!("{name}/arm/")).unwrap();
            let n = robot.arm.dof();
            // The expected number of link entities, from the robot file itself.
            let moving_specs: Vec<(&str, [f64; 3], [f64; 3], f64)> = robot
                .collision
                .capsule
                .iter()
                .map(|c| (c.body.as_str(), c.a, c.b, c.radius))
                .chain(robot.collision.sphere.iter().map(|s| (s.body.as_str(), s.center, s.center, s.radius)))
                .filter(|s| s.0 != "base")
                .collect();
            for seed in 0..5 {
                let q = q_of(&robot, seed);
                let update = view.update(1_000_000_123, &q).unwrap();
                let kind = |e: &SceneEntity, k: &str| e.metadata.iter().any(|m| m.key == "kind" && m.value == k);
                let links: Vec<&SceneEntity> = update.entities.iter().filter(|e| kind(e, "link")).collect();
                assert_eq!(links.len(), moving_specs.len(), "{name}");
                // Each spec's capsule, placed by the chain's frames, is drawn by the entity of its body and index.
                let frames = robot.arm.frames(&q[..n]);
                let mut counts = std::collections::BTreeMap::new();
                for (body, a, b, r) in &moving_specs {
                    let k = counts.entry(*body).or_insert(0usize);
                    let id = format!("{name}/arm/link/{body}/{k}");
                    *k += 1;
                    // The hand is on the flange; a joint's link in the joint's frame after its own rotation.
                    let frame = if *body == "hand" {
                        frames[n + 1]
                    } else {
                        frames[1 + robot.arm.joint_names().iter().position(|j| j == body).unwrap()]
                    };
                    let (wa, wb) = (frame * Point3::from(V3::from(*a)), frame * Point3::from(V3::from(*b)));
                    let e = links.iter().find(|e| e.id == id).unwrap_or_else(|| panic!("no entity {id}"));
                    let got = capsule_of(e);
                    let (ea, eb) = if (got.a - wa.coords).norm() < (got.b - wa.coords).norm() {
                        (got.a, got.b)
                    } else {
                        (got.b, got.a)
                    };
                    assert!((ea - wa.coords).norm() < 1e-9 && (eb - wb.coords).norm() < 1e-9, "{id}");
                    assert!((got.r - r).abs() < 1e-12, "{id}");
                    assert_eq!(e.frame_id, WORLD_FRAME);
                }
                // The distance text carries the model's smallest distance, recomputed from the drawn shapes.
                let text = update.entities.iter().find(|e| kind(e, "distance")).unwrap();
                let d: f64 = text.metadata.iter().find(|m| m.key == "distance_m").unwrap().value.parse().unwrap();
                assert_eq!(d, view.model().min_distance(&q[..n]), "{name}");
                let drawn: Vec<Capsule> = links.iter().map(|e| capsule_of(e)).collect();
                // No drawn pair of links is closer than the reported smallest distance: the model checks a subset
                // of these pairs (not adjacent ones), so compare only against the closest pair's bodies.
                let (ba, bb) = (
                    text.metadata.iter().find(|m| m.key == "body_a").unwrap().value.clone(),
                    text.metadata.iter().find(|m| m.key == "body_b").unwrap().value.clone(),
                );
                let of_body = |b: &str| -> Vec<Capsule> {
                    links
                        .iter()
                        .zip(&drawn)
                        .filter(|(e, _)| e.metadata.iter().any(|m| m.key == "body" && m.value == b))
                        .map(|(_, c)| *c)
                        .collect()
                };
                let (ca, cb) = (of_body(&ba), of_body(&bb));
                if !ca.is_empty() && !cb.is_empty() {
                    let best = ca
                        .iter()
                        .flat_map(|x| cb.iter().map(move |y| distance::parry_capsule_capsule(x, y)))
                        .fold(f64::INFINITY, f64::min);
                    // parry is 0 for overlapping shapes and accurate to ~1e-5 m.
                    assert!((best - d.max(0.0)).abs() < 1e-4, "{name}: drawn {best} vs model {d}");
                }
            }
        }
    }

    #[test]
    fn the_table_and_the_humanoids_body_are_drawn() {
        let iiwa = Robot::preset("iiwa14").unwrap();
        let view = CollisionView::new(&iiwa, "iiwa14/arm/").unwrap();
        let update = view.update(0, &q_of(&iiwa, 1)).unwrap();
        let table = update.entities.iter().find(|e| e.id == "iiwa14/arm/scene/table").expect("the table");
        let cube = &table.cubes[0];
        let p = cube.pose.as_ref().unwrap();
        // Its top face is the plane z = 0 of the preset's scene (normal +z).
        let top = vec_of(p.position.as_ref().unwrap()) + rot_of(p) * V3::new(0.0, 0.0, PLANE_THICKNESS_M / 2.0);
        assert!(top.z.abs() < 1e-12, "{top}");
        let paper = Robot::preset("paper").unwrap();
        let view = CollisionView::new(&paper, "paper/arm/").unwrap();
        let update = view.update(0, &q_of(&paper, 2)).unwrap();
        let body = update.entities.iter().filter(|e| e.metadata.iter().any(|m| m.value == "body")).count();
        let expected = paper.collision.capsule.iter().filter(|c| c.body == "base").count()
            + paper.collision.sphere.iter().filter(|c| c.body == "base").count()
            + paper.collision.boxes.len();
        assert!(expected >= 3, "torso, head, pelvis at least");
        assert_eq!(body, expected);
    }

    /// A scene file replaces the preset's obstacles in the drawing (the file's sphere drawn where it is, the
    /// preset's table gone), and the distance text measures against it, as the guard of `--scene` does.
    #[test]
    fn a_scene_file_is_drawn_instead_of_the_presets() {
        let iiwa = Robot::preset("iiwa14").unwrap();
        let scene = teleglove_core::collision::Scene::from_toml_str(
            "[[sphere]]\nname = \"lamp\"\ncenter = [0.5, -0.1, 0.6]\nradius = 0.05\n",
        )
        .unwrap();
        let view = CollisionView::new_in(&iiwa, "iiwa14/arm/", Some(&scene)).unwrap();
        let q = q_of(&iiwa, 3);
        let update = view.update(0, &q).unwrap();
        assert!(update.entities.iter().all(|e| e.id != "iiwa14/arm/scene/table"), "the preset's table is replaced");
        let lamp = update.entities.iter().find(|e| e.id == "iiwa14/arm/scene/lamp").expect("the file's sphere");
        let s = &lamp.spheres[0];
        let c = vec_of(s.pose.as_ref().unwrap().position.as_ref().unwrap());
        assert!((c - V3::new(0.5, -0.1, 0.6)).norm() < 1e-12, "{c}");
        assert!((s.size.as_ref().unwrap().x - 0.1).abs() < 1e-12);
        let text = update.entities.iter().find(|e| e.id == "iiwa14/arm/min_distance").unwrap();
        let drawn: f64 = text.metadata.iter().find(|m| m.key == "distance_m").unwrap().value.parse().unwrap();
        let model = iiwa.collision_model(&scene).unwrap();
        assert_eq!(drawn, model.distances(&q[..iiwa.arm.dof()]).distance_m);
        let preset = CollisionView::new(&iiwa, "iiwa14/arm/").unwrap().update(0, &q).unwrap();
        assert!(preset.entities.iter().any(|e| e.id == "iiwa14/arm/scene/table"));
    }

    /// The two arms of one body: each drawn as the shared world has it (its links and hand, no copy of the other
    /// arm at rest), the body once (with the first arm), the right arm the mirror image of the left at the same
    /// joints.
    #[test]
    fn both_arms_of_a_body_are_drawn_with_the_body_once() {
        let source = |arm: &str| RobotSource::Preset(format!("ar601/{arm}"));
        let (left, right) = (drawn_robot(&source("left")).unwrap(), drawn_robot(&source("right")).unwrap());
        assert_eq!(body_of(&source("left")).as_deref(), Some("ar601"));
        assert_eq!(body_of(&RobotSource::Preset("paper".into())), None);
        let l = CollisionView::new(&left, "ar601/left/").unwrap();
        let r = CollisionView::new(&right, "ar601/right/").unwrap().without_body();
        let q = q_of(&left, 4);
        let (ul, ur) = (l.update(0, &q).unwrap(), r.update(0, &q).unwrap());
        let of_kind = |u: &SceneUpdate, kind: &str| -> Vec<SceneEntity> {
            u.entities
                .iter()
                .filter(|e| e.metadata.iter().any(|m| m.key == "kind" && m.value == kind))
                .cloned()
                .collect()
        };
        let body = teleglove_core::robot::Body::preset("ar601").unwrap();
        let shapes = body.collision.capsule.len() + body.collision.sphere.len() + body.collision.boxes.len();
        assert_eq!(of_kind(&ul, "body").len(), shapes, "the torso, neck, head and pelvis, and no arm at rest");
        assert!(of_kind(&ur, "body").is_empty(), "the body is drawn once");
        let (ll, rl) = (of_kind(&ul, "link"), of_kind(&ur, "link"));
        assert_eq!(ll.len(), rl.len());
        assert!(!ll.is_empty());
        for (a, b) in ll.iter().zip(&rl) {
            for (sa, sb) in a.spheres.iter().zip(&b.spheres) {
                let (pa, pb) = (
                    vec_of(sa.pose.as_ref().unwrap().position.as_ref().unwrap()),
                    vec_of(sb.pose.as_ref().unwrap().position.as_ref().unwrap()),
                );
                assert!((pa - V3::new(pb.x, -pb.y, pb.z)).norm() < 1e-9, "{}: {pa} vs {pb}", a.id);
            }
        }
    }

    #[test]
    fn bad_commands_are_refused() {
        let robot = Robot::preset("panda").unwrap();
        let view = CollisionView::new(&robot, "").unwrap();
        assert!(matches!(view.update(0, &[0.0; 3]), Err(ViewError::JointCount { .. })));
        let mut q = q_of(&robot, 3);
        q[4] = f64::NAN;
        assert_eq!(view.update(0, &q), Err(ViewError::NotFinite { index: 4 }));
    }
}
