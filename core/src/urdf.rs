//! Robots from URDF: the serial chain between two named links, with its limits, as a [`Chain`].
//!
//! The text is parsed with `urdf-rs` (`read_from_string`; no file access here). Between the base link and the
//! tip link the tree is walked joint by joint: fixed joints fold into the placements, revolute and continuous
//! joints become the chain's joints. A URDF joint turns about its `axis` (any unit vector, default x) in the
//! frame placed by its `origin`; the chain's canonical form turns every joint about its local z, so each axis
//! is rotated onto z by a fixed alignment `A` and `A⁻¹` is carried into the next placement: the forward
//! kinematics are the same, only the intermediate frames differ.
//!
//! Limits: `lower`/`upper` (rad) and `velocity` (rad/s) from `<limit>`, narrowed by `<safety_controller>`'s soft
//! limits when present; `acceleration` and `jerk` (URDF 1.2 attributes) when given, else the defaults of
//! [`UrdfOptions`]. Continuous joints (and revolute ones whose position limits are omitted) get
//! `±UrdfOptions::continuous_range_rad`.
//!
//! [`collision_from_urdf`] turns the `<collision>` geometry of the links on the way into the collision model's
//! shapes (see [`crate::collision`]), on the same bodies as the chain's joints.
//!
//! [`chain_to_urdf`] writes a chain back as URDF (for viewers such as Foxglove or RViz): loading that text
//! between `world` and `tool` gives the same forward kinematics.

use std::collections::HashMap;
use std::fmt::Write as _;

use nalgebra::{Translation3, UnitQuaternion, Vector3};

use crate::collision::{CapsuleSpec, CollisionSpec, SphereSpec};
use crate::geometry::Pose;
use crate::kinematics::{Chain, ChainError, Joint};
use crate::limits::JointLimits;

/// Defaults for what URDF does not say.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UrdfOptions {
    /// Acceleration limit when the URDF gives none, rad/s².
    pub default_max_acc: f64,
    /// Jerk limit when the URDF gives none, rad/s³.
    pub default_max_jerk: f64,
    /// Velocity limit of joints whose `<limit velocity>` is missing or zero, rad/s; `None` makes that an error.
    pub default_max_vel: Option<f64>,
    /// Position range of continuous joints: `[-r, r]`, rad.
    pub continuous_range_rad: f64,
}

impl Default for UrdfOptions {
    fn default() -> Self {
        Self {
            default_max_acc: 10.0,
            default_max_jerk: 1000.0,
            default_max_vel: None,
            continuous_range_rad: 2.0 * std::f64::consts::PI,
        }
    }
}

/// Why a URDF did not give a chain.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum UrdfError {
    #[error("cannot parse the URDF: {message}")]
    Parse { message: String },
    #[error("the URDF has no link named {link:?}")]
    UnknownLink { link: String },
    #[error("link {tip:?} is not below link {base:?} in the URDF tree")]
    NotConnected { base: String, tip: String },
    #[error("joint {joint:?} is {kind}; only revolute, continuous and fixed joints can be in the chain")]
    UnsupportedJoint { joint: String, kind: String },
    #[error("joint {joint:?} mimics another joint, which a serial chain cannot express")]
    Mimic { joint: String },
    #[error("joint {joint:?} has an unusable axis {axis:?} (zero or not finite)")]
    BadAxis { joint: String, axis: [f64; 3] },
    #[error("joint {joint:?}: {field} is not finite")]
    NotFinite { joint: String, field: &'static str },
    #[error("joint {joint:?} has no velocity limit (and no default was given)")]
    NoVelocityLimit { joint: String },
    #[error("joint {joint:?}: soft limits leave an empty range [{min}, {max}] rad")]
    EmptyRange { joint: String, min: f64, max: f64 },
    #[error("the chain from the URDF is not valid: {0}")]
    Chain(#[from] ChainError),
}

fn pose_of(joint: &str, origin: &urdf_rs::Pose) -> Result<Pose, UrdfError> {
    let (xyz, rpy) = (origin.xyz.0, origin.rpy.0);
    if xyz.iter().chain(rpy.iter()).any(|v| !v.is_finite()) {
        return Err(UrdfError::NotFinite { joint: joint.to_owned(), field: "origin" });
    }
    Ok(Pose::from_parts(
        Translation3::from(Vector3::from(xyz)),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    ))
}

/// The rotation taking the z axis onto the unit vector `axis`.
fn align_z_to(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::z(), axis)
        .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI))
}

fn limits_of(j: &urdf_rs::Joint, continuous: bool, opts: &UrdfOptions) -> Result<JointLimits, UrdfError> {
    let l = &j.limit;
    let name = || j.name.clone();
    let (mut min, mut max) = if continuous || !l.lower.is_finite() || !l.upper.is_finite() {
        (-opts.continuous_range_rad, opts.continuous_range_rad)
    } else {
        (l.lower, l.upper)
    };
    if let Some(s) = j.safety_controller.as_ref().filter(|_| !continuous) {
        min = min.max(s.soft_lower_limit);
        max = max.min(s.soft_upper_limit);
        if min >= max {
            return Err(UrdfError::EmptyRange { joint: name(), min, max });
        }
    }
    let max_vel = if l.velocity.is_finite() && l.velocity > 0.0 {
        l.velocity
    } else {
        opts.default_max_vel.ok_or_else(|| UrdfError::NoVelocityLimit { joint: name() })?
    };
    let pick = |v: f64, default: f64| if v.is_finite() && v > 0.0 { v } else { default };
    // URDF 1.2's deceleration may be smaller than its acceleration; our single limit takes the smaller one.
    let max_acc = pick(l.acceleration.min(l.deceleration), opts.default_max_acc);
    let max_jerk = pick(l.jerk, opts.default_max_jerk);
    Ok(JointLimits { min, max, max_vel, max_acc, max_jerk })
}

/// The chain of the URDF `urdf` from link `base_link` to link `tip_link`: every revolute or continuous joint on
/// the way is a chain joint (named as in the URDF), fixed joints fold in, the tip link's frame is the flange;
/// base and tool are identity. Fails on a parse error, unknown or unconnected links, prismatic or other
/// joints on the way, mimic joints, bad axes and unusable limits.
pub fn chain_from_urdf(urdf: &str, base_link: &str, tip_link: &str, opts: &UrdfOptions) -> Result<Chain, UrdfError> {
    let robot = urdf_rs::read_from_string(urdf).map_err(|e| UrdfError::Parse { message: e.to_string() })?;
    let path = joint_path(&robot, base_link, tip_link)?;

    let mut joints = Vec::new();
    // The fixed transform accumulated since the last chain joint's frame (in canonical, z-axis form).
    let mut pending = Pose::identity();
    for j in path {
        let origin = pose_of(&j.name, &j.origin)?;
        let continuous = match j.joint_type {
            urdf_rs::JointType::Fixed => {
                pending *= origin;
                continue;
            }
            urdf_rs::JointType::Revolute => false,
            urdf_rs::JointType::Continuous => true,
            ref other => {
                return Err(UrdfError::UnsupportedJoint {
                    joint: j.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                });
            }
        };
        if j.mimic.is_some() {
            return Err(UrdfError::Mimic { joint: j.name.clone() });
        }
        let axis = Vector3::from(j.axis.xyz.0);
        let norm = axis.norm();
        if !norm.is_finite() || norm < 1e-9 {
            return Err(UrdfError::BadAxis { joint: j.name.clone(), axis: j.axis.xyz.0 });
        }
        let align = align_z_to(&(axis / norm));
        let placement = pending * origin * Pose::from_parts(Translation3::identity(), align);
        joints.push(Joint { name: j.name.clone(), placement, offset: 0.0, limits: limits_of(j, continuous, opts)? });
        pending = Pose::from_parts(Translation3::identity(), align.inverse());
    }
    Ok(Chain::new(joints, pending, Pose::identity(), Pose::identity())?)
}

/// The joints from `base_link` down to `tip_link`, in order.
fn joint_path<'a>(
    robot: &'a urdf_rs::Robot,
    base_link: &str,
    tip_link: &str,
) -> Result<Vec<&'a urdf_rs::Joint>, UrdfError> {
    for link in [base_link, tip_link] {
        if !robot.links.iter().any(|l| l.name == link) {
            return Err(UrdfError::UnknownLink { link: link.to_owned() });
        }
    }
    let parent_joint: HashMap<&str, &urdf_rs::Joint> =
        robot.joints.iter().map(|j| (j.child.link.as_str(), j)).collect();
    let mut path = Vec::new();
    let mut link = tip_link;
    while link != base_link {
        // A tree has at most one joint above each link; more steps than joints would mean a cycle.
        let joint = parent_joint
            .get(link)
            .filter(|_| path.len() < robot.joints.len())
            .ok_or_else(|| UrdfError::NotConnected { base: base_link.to_owned(), tip: tip_link.to_owned() })?;
        path.push(*joint);
        link = joint.parent.link.as_str();
    }
    path.reverse();
    Ok(path)
}

/// The collision shapes of a URDF chain (see [`collision_from_urdf`]) and what could not be converted.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfCollision {
    /// The shapes, on the bodies of the chain [`chain_from_urdf`] gives for the same links: `base` for the base
    /// link and the links fixed to it, the chain joint's name for its child link and the links fixed after it.
    pub spec: CollisionSpec,
    /// `<link>: <mesh file>` for every mesh, which core cannot read (no file access): declare a capsule for it in
    /// the robot file's `[collision]` section.
    pub skipped_meshes: Vec<String>,
}

/// The `<collision>` geometry of every link from `base_link` to `tip_link` as capsules and spheres of the
/// collision model (m), in the canonical frames of [`chain_from_urdf`]:
/// - a cylinder becomes the capsule on its axis with its radius and length (conservative: the round ends reach
///   one radius past the flat ones);
/// - a capsule (URDF 1.2 / SDF style: `length` of the cylindrical part) and a sphere are exact;
/// - a box becomes the capsule along its longest axis, of that half length, with the radius of its cross
///   section's circumcircle (conservative: it contains the box);
/// - a mesh is skipped and listed (core reads no files).
///
/// Fails as [`chain_from_urdf`] does on the path, and on non-finite or non-positive sizes.
pub fn collision_from_urdf(urdf: &str, base_link: &str, tip_link: &str) -> Result<UrdfCollision, UrdfError> {
    let robot = urdf_rs::read_from_string(urdf).map_err(|e| UrdfError::Parse { message: e.to_string() })?;
    let path = joint_path(&robot, base_link, tip_link)?;
    let links: HashMap<&str, &urdf_rs::Link> = robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    let mut out = UrdfCollision { spec: CollisionSpec::default(), skipped_meshes: Vec::new() };
    // The current body, and the pose of the current URDF link's frame in that body's canonical frame.
    let mut body = "base".to_string();
    let mut pending = Pose::identity();
    add_link_shapes(links[base_link], &body, &pending, &mut out)?;
    for j in path {
        let origin = pose_of(&j.name, &j.origin)?;
        match j.joint_type {
            urdf_rs::JointType::Fixed => pending *= origin,
            _ => {
                let axis = Vector3::from(j.axis.xyz.0);
                let norm = axis.norm();
                if !norm.is_finite() || norm < 1e-9 {
                    return Err(UrdfError::BadAxis { joint: j.name.clone(), axis: j.axis.xyz.0 });
                }
                body = j.name.clone();
                pending = Pose::from_parts(Translation3::identity(), align_z_to(&(axis / norm)).inverse());
            }
        }
        if let Some(link) = links.get(j.child.link.as_str()) {
            add_link_shapes(link, &body, &pending, &mut out)?;
        }
    }
    Ok(out)
}

/// Adds the shapes of `link`, whose frame is `frame` in `body`'s canonical frame.
fn add_link_shapes(link: &urdf_rs::Link, body: &str, frame: &Pose, out: &mut UrdfCollision) -> Result<(), UrdfError> {
    for c in &link.collision {
        let pose = frame * pose_of(&link.name, &c.origin)?;
        let point = |v: Vector3<f64>| -> [f64; 3] { (pose * nalgebra::Point3::from(v)).coords.into() };
        let bad = |field: &'static str| UrdfError::NotFinite { joint: link.name.clone(), field };
        let ok = |v: f64| v.is_finite() && v > 0.0;
        let capsule = |half: Vector3<f64>, radius: f64| CapsuleSpec {
            body: body.to_string(),
            a: point(-half),
            b: point(half),
            radius,
        };
        match &c.geometry {
            urdf_rs::Geometry::Cylinder { radius, length } | urdf_rs::Geometry::Capsule { radius, length } => {
                if !(ok(*radius) && length.is_finite() && *length >= 0.0) {
                    return Err(bad("cylinder or capsule size"));
                }
                out.spec.capsule.push(capsule(Vector3::new(0.0, 0.0, 0.5 * length), *radius));
            }
            urdf_rs::Geometry::Sphere { radius } => {
                if !ok(*radius) {
                    return Err(bad("sphere radius"));
                }
                out.spec.sphere.push(SphereSpec {
                    body: body.to_string(),
                    center: point(Vector3::zeros()),
                    radius: *radius,
                });
            }
            urdf_rs::Geometry::Box { size } => {
                let h = Vector3::from(size.0) * 0.5;
                if !h.iter().all(|v| ok(*v)) {
                    return Err(bad("box size"));
                }
                let long = h.imax();
                let mut half = Vector3::zeros();
                half[long] = h[long];
                let radius = (h.norm_squared() - h[long] * h[long]).sqrt();
                out.spec.capsule.push(capsule(half, radius));
            }
            urdf_rs::Geometry::Mesh { filename, .. } => out.skipped_meshes.push(format!("{}: {filename}", link.name)),
        }
    }
    Ok(())
}

/// Appends one URDF `<origin>` for `pose`; where the roll-pitch-yaw angles would be near their singularity
/// (pitch ±π/2), the rotation is split over an extra fixed joint so that the angles stay exact.
fn write_fixed(out: &mut String, name: &str, parent: &str, child: &str, pose: &Pose) {
    let r = pose.rotation.to_rotation_matrix();
    if r[(2, 0)].abs() > 0.9 {
        // R = (R·Rz(π/2))·Rz(-π/2), and R·Rz(π/2) maps x to R·y, whose z component is near 0.
        let quarter = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2);
        let first = Pose::from_parts(pose.translation, pose.rotation * quarter);
        let mid = format!("{child}_rpy");
        write_fixed(out, &format!("{name}_rpy"), parent, &mid, &first);
        let second = Pose::from_parts(Translation3::identity(), quarter.inverse());
        write_fixed(out, name, &mid, child, &second);
        return;
    }
    let _ = writeln!(out, "  <link name=\"{child}\"/>");
    let _ = writeln!(out, "  <joint name=\"{name}\" type=\"fixed\">");
    write_origin(out, pose);
    let _ = writeln!(out, "    <parent link=\"{parent}\"/>\n    <child link=\"{child}\"/>\n  </joint>");
}

fn write_origin(out: &mut String, pose: &Pose) {
    let (roll, pitch, yaw) = pose.rotation.euler_angles();
    let p = pose.translation.vector;
    let _ = writeln!(out, "    <origin xyz=\"{} {} {}\" rpy=\"{roll} {pitch} {yaw}\"/>", p.x, p.y, p.z);
}

/// The URDF text of `chain` as robot `name`: links `world` (the base frame), `link_1`…`link_n` (joint frames,
/// z axes as joint axes), `flange` and `tool`, with the limits (acceleration and jerk as URDF 1.2 attributes, so the file says `version="1.2"`).
/// Joint names are written as they are; they must be valid XML attribute text.
pub fn chain_to_urdf(chain: &Chain, name: &str) -> String {
    let mut out =
        format!("<?xml version=\"1.0\"?>\n<robot name=\"{name}\" version=\"1.2\">\n  <link name=\"world\"/>\n");
    write_fixed(&mut out, "base_joint", "world", "base", chain.base());
    let mut parent = "base".to_string();
    for (i, j) in chain.joints().iter().enumerate() {
        let link = format!("link_{}", i + 1);
        // The joint's offset turns its frame before the joint value: Rz(q + o) = Rz(o)·Rz(q).
        let placement = j.placement * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), j.offset);
        let frame = format!("{link}_frame");
        write_fixed(&mut out, &format!("{}_origin", j.name), &parent, &frame, &placement);
        let l = &j.limits;
        let _ = writeln!(out, "  <link name=\"{link}\"/>");
        let _ = writeln!(out, "  <joint name=\"{}\" type=\"revolute\">", j.name);
        let _ =
            writeln!(out, "    <parent link=\"{frame}\"/>\n    <child link=\"{link}\"/>\n    <axis xyz=\"0 0 1\"/>");
        let _ = writeln!(
            out,
            "    <limit lower=\"{}\" upper=\"{}\" effort=\"0\" velocity=\"{}\" acceleration=\"{}\" jerk=\"{}\"/>",
            l.min, l.max, l.max_vel, l.max_acc, l.max_jerk
        );
        let _ = writeln!(out, "  </joint>");
        parent = link;
    }
    write_fixed(&mut out, "flange_joint", &parent, "flange", chain.flange());
    write_fixed(&mut out, "tool_joint", "flange", "tool", chain.tool());
    out.push_str("</robot>\n");
    out
}
