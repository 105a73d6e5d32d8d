//! The Foxglove view: the robot's arm and fingers as Foxglove frame transforms and joint states, live over the
//! Foxglove SDK's WebSocket server (`teleglove view`) and in the recorder's MCAP files.
//!
//! - [`RobotView`]: pure geometry. From one joint command (arm joints, then the fingers' `<finger>_<joint>`
//!   flexions) it computes every frame with the core's forward kinematics: `world → <p>base → <p>link_1 … <p>link_n
//!   → <p>flange → <p>tool → <p>hand → <p><finger>_base → <p><finger>_1 → _2 → _3 → <p><finger>_tip`, where `<p>`
//!   is `<robot>/<arm>/`. Each transform is the child frame in its parent frame (m, unit quaternion), as
//!   `foxglove.FrameTransforms` wants them; Foxglove's 3D panel then draws the arm and the hand moving.
//! - [`View`]: a Zenoh node that subscribes to the arms' command keys and logs, at most `rate_hz` times a second
//!   (by the commands' own controller time, so the same stream gives the same messages), `foxglove.FrameTransforms`
//!   (protobuf) on [`TF_TOPIC`] and joint states (JSON, schema [`JOINT_STATE_SCHEMA`]) on
//!   `/<robot>/<arm>/joint_states`, on a Foxglove WebSocket server (Foxglove: "Open connection",
//!   `ws://<host>:<port>`).
//! - The bridge pair's status (JSON, schema [`STATUS_SCHEMA`]) on `/<robot>/<arm>/status`, every status the
//!   bridge publishes: the clutch (`engage`: engaged, disengaged or stopped, with `engaged` and `stopped` as
//!   booleans for a Plot or an Indicator panel), the control state, the counters and the latency per stage
//!   (`latency.<stage>.p50_us` and `.p99_us` plot the glove frames' way through the bridge).
//! - [`McapView`]: the same channels in an MCAP file beside the raw FlatBuffers ones; the recorder calls it for
//!   every message it writes. It adds the operator inputs' time stamps as a field of their own: for every glove
//!   frame and tracker pose, a JSON message (schema [`INPUT_STAMP_SCHEMA`]) on `/<operator>/<hand>/input_stamps`
//!   with the sensor time stamp (`sensor_t_s`) beside the publication and receive times, so a reader or a replay
//!   has them without decoding the FlatBuffers.
//!
//! The hand frame is the arm's tool frame (the pipeline maps the operator's hand onto the tool). A finger's base
//! frame has x along its flexion direction, y along the straightened finger and z = x × y (the finger plane's
//! normal), at zero spread; its joints turn about that z axis, flexion (positive) turning y towards x.

use std::{
    collections::BTreeMap,
    io::{Seek, Write},
    sync::{Arc, Mutex},
};

use foxglove::{
    Encode, Schema,
    messages::{FrameTransform, FrameTransforms, Quaternion, Timestamp, Vector3},
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3 as V3};
use teleglove_core::{
    frame::FINGER_NAMES, geometry::Pose, hand::HandModel, kinematics::Chain, robot::Robot, robot_source::RobotSource,
};
use zenoh::{Session, Wait};

use crate::{
    Error,
    keys::RobotArm,
    wire::{self, Body, Command},
};

/// The rate of the Foxglove channels in recordings, Hz (by controller time).
pub const RECORDING_RATE_HZ: f64 = 100.0;
/// The topic of every frame transform.
pub const TF_TOPIC: &str = "/tf";
/// The root frame: the robot's base is placed in it by the arm's base pose.
pub const WORLD_FRAME: &str = "world";
/// The name of the joint-state schema.
pub const JOINT_STATE_SCHEMA_NAME: &str = "teleglove.JointState";
/// The JSON schema of a joint-state message (`/<robot>/<arm>/joint_states`).
pub const JOINT_STATE_SCHEMA: &str = r#"{
  "title": "teleglove.JointState",
  "description": "One joint command of a teleglove robot: every joint's name, position (rad) and velocity (rad/s).",
  "type": "object",
  "properties": {
    "timestamp": { "type": "object", "properties": { "sec": { "type": "integer" }, "nsec": { "type": "integer" } } },
    "seq": { "type": "integer", "description": "The command's sequence number." },
    "t": { "type": "number", "description": "Controller time, s." },
    "state": { "type": "string", "description": "waiting, tracking, stale or fault." },
    "name": { "type": "array", "items": { "type": "string" } },
    "position": { "type": "array", "items": { "type": "number" }, "description": "rad" },
    "velocity": { "type": "array", "items": { "type": "number" }, "description": "rad/s" }
  },
  "required": ["timestamp", "seq", "t", "name", "position", "velocity"]
}"#;

/// The name of the status schema.
pub const STATUS_SCHEMA_NAME: &str = "teleglove.Status";
/// The JSON schema of a bridge pair's status message (`/<robot>/<arm>/status`).
pub const STATUS_SCHEMA: &str = r#"{
  "title": "teleglove.Status",
  "description": "A teleglove bridge pair's status: the clutch, the control state, counters and the latency per stage.",
  "type": "object",
  "properties": {
    "timestamp": { "type": "object", "properties": { "sec": { "type": "integer" }, "nsec": { "type": "integer" } } },
    "seq": { "type": "integer" },
    "node": { "type": "string" },
    "state": { "type": "string", "description": "waiting, tracking, stale or fault." },
    "engage": { "type": "string", "description": "engaged, disengaged or stopped (the latched stop)." },
    "engaged": { "type": "boolean" },
    "stopped": { "type": "boolean" },
    "message": { "type": "string" },
    "counters": { "type": "object" },
    "latency": {
      "type": "object",
      "description": "Cumulative from the glove's sent time, µs: received, fused, planned, command_put, robot_received, each {n, p50_us, p99_us}; in_bridge (arrival to command put); window; untrusted_sent (frames with an implausible sent time, left out)."
    },
    "manipulability": { "type": ["number", "null"], "description": "Yoshikawa's manipulability of the newest command's arm configuration (dimensionless; null when not known)." },
    "min_manipulability": { "type": ["number", "null"], "description": "The smallest manipulability of any command the pair sent (dimensionless; null when not known)." }
  },
  "required": ["timestamp", "seq", "state", "engage", "latency"]
}"#;

/// The name of the input-stamp schema.
pub const INPUT_STAMP_SCHEMA_NAME: &str = "teleglove.InputStamp";
/// The JSON schema of the operator inputs' time stamps in recordings (`/<operator>/<hand>/input_stamps`).
pub const INPUT_STAMP_SCHEMA: &str = r#"{
  "title": "teleglove.InputStamp",
  "description": "The time stamps of one recorded operator input (a glove frame or a tracker pose).",
  "type": "object",
  "properties": {
    "timestamp": { "type": "object", "properties": { "sec": { "type": "integer" }, "nsec": { "type": "integer" } } },
    "input": { "type": "string", "description": "glove or pose." },
    "seq": { "type": "integer", "description": "The input's sequence number." },
    "sensor_t_s": { "type": "number", "description": "The sensor's time stamp (the message's t), s." },
    "sent_ns": { "type": "integer", "description": "The sender's wall clock at publication, ns since the Unix epoch." },
    "received_ns": { "type": "integer", "description": "The recorder's wall clock at reception, ns since the Unix epoch." }
  },
  "required": ["timestamp", "input", "seq", "sensor_t_s", "sent_ns", "received_ns"]
}"#;

/// The status topic of an arm.
pub fn status_topic(arm: &RobotArm) -> String {
    format!("/{}/{}/status", arm.robot, arm.arm)
}

/// The schema of the status topics.
pub fn status_schema() -> Schema {
    Schema::new(STATUS_SCHEMA_NAME, "jsonschema", STATUS_SCHEMA.as_bytes())
}

/// The JSON status message of `s` at `t_ns` (schema [`STATUS_SCHEMA`]).
pub fn status_json(t_ns: u64, s: &wire::StatusReport) -> Vec<u8> {
    let ts = timestamp(t_ns);
    serde_json::json!({
        "timestamp": { "sec": ts.sec(), "nsec": ts.nsec() },
        "seq": s.seq,
        "node": s.node,
        "state": format!("{:?}", s.state).to_lowercase(),
        "engage": s.engage.as_str(),
        "engaged": s.engage == wire::EngageState::Engaged,
        "stopped": s.engage == wire::EngageState::Stopped,
        "message": s.message,
        "counters": s.counters,
        "latency": s.latency,
        "manipulability": s.manipulability.filter(|m| m.is_finite()),
        "min_manipulability": s.min_manipulability.filter(|m| m.is_finite()),
    })
    .to_string()
    .into_bytes()
}

/// Why a command cannot be shown.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ViewError {
    #[error("the command has {found} positions, the {robot} robot {expected} joints")]
    JointCount { robot: String, expected: usize, found: usize },
    #[error("position {index} is not finite")]
    NotFinite { index: usize },
}

/// The joint-state topic of an arm.
pub fn joint_state_topic(arm: &RobotArm) -> String {
    format!("/{}/{}/joint_states", arm.robot, arm.arm)
}

/// The Foxglove geometry of one robot: its arm chain and hand, and the frame names.
#[derive(Debug, Clone)]
pub struct RobotView {
    robot_name: String,
    prefix: String,
    arm: Chain,
    hand: HandModel,
    joint_names: Vec<String>,
}

/// A pose as a Foxglove transform of `child` in `parent`.
fn transform(ts: Timestamp, parent: &str, child: &str, pose: &Pose) -> FrameTransform {
    let t = pose.translation.vector;
    let q = pose.rotation;
    FrameTransform {
        timestamp: Some(ts),
        parent_frame_id: parent.to_owned(),
        child_frame_id: child.to_owned(),
        translation: Some(Vector3 { x: t.x, y: t.y, z: t.z }),
        rotation: Some(Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }),
    }
}

/// A timestamp from ns since the Unix epoch (saturating at u32 seconds).
pub fn timestamp(t_ns: u64) -> Timestamp {
    let sec = u32::try_from(t_ns / 1_000_000_000).unwrap_or(u32::MAX);
    Timestamp::new(sec, (t_ns % 1_000_000_000) as u32)
}

impl RobotView {
    /// The view of `robot` with its frames named under `prefix` (e.g. `paper/arm/`).
    pub fn new(robot: &Robot, prefix: impl Into<String>) -> RobotView {
        let mut joint_names: Vec<String> = robot.arm.joint_names().iter().map(|s| s.to_string()).collect();
        for (i, finger) in FINGER_NAMES.iter().enumerate() {
            let joints = if i == 0 { ["cmc", "mcp", "ip"] } else { ["mcp", "pip", "dip"] };
            joint_names.extend(joints.iter().map(|j| format!("{finger}_{j}")));
        }
        RobotView {
            robot_name: robot.name.clone(),
            prefix: prefix.into(),
            arm: robot.arm.clone(),
            hand: robot.hand.model,
            joint_names,
        }
    }

    /// The view of the robot `source` driving `arm`, its frames under `<robot>/<arm>/`.
    pub fn for_arm(source: &RobotSource, arm: &RobotArm) -> Result<RobotView, Error> {
        let robot = crate::load_robot(source)?;
        Ok(RobotView::new(&robot, format!("{}/{}/", arm.robot, arm.arm)))
    }

    /// Every joint in command order: the arm's, then `<finger>_<joint>` (as the pipeline names them).
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// The frame name `<prefix><name>`.
    pub fn frame(&self, name: &str) -> String {
        format!("{}{name}", self.prefix)
    }

    /// Every frame for the command `positions` (rad, arm then fingers) at `t_ns` (ns since the Unix epoch).
    pub fn transforms(&self, t_ns: u64, positions: &[f64]) -> Result<FrameTransforms, ViewError> {
        if positions.len() != self.joint_names.len() {
            return Err(ViewError::JointCount {
                robot: self.robot_name.clone(),
                expected: self.joint_names.len(),
                found: positions.len(),
            });
        }
        if let Some(index) = positions.iter().position(|v| !v.is_finite()) {
            return Err(ViewError::NotFinite { index });
        }
        let ts = timestamp(t_ns);
        let n = self.arm.dof();
        let frames = self.arm.frames(&positions[..n]);
        let mut out = Vec::with_capacity(frames.len() + 1 + 5 * 5);
        // The base in the world, then each frame relative to the one before it.
        let mut names = vec![self.frame("base")];
        names.extend((1..=n).map(|i| self.frame(&format!("link_{i}"))));
        names.push(self.frame("flange"));
        names.push(self.frame("tool"));
        out.push(transform(ts, WORLD_FRAME, &names[0], &frames[0]));
        for k in 1..frames.len() {
            out.push(transform(ts, &names[k - 1], &names[k], &(frames[k - 1].inverse() * frames[k])));
        }
        let hand = self.frame("hand");
        out.push(transform(ts, &self.frame("tool"), &hand, &Pose::identity()));
        for (i, finger) in self.hand.fingers.iter().enumerate() {
            let name = FINGER_NAMES[i];
            let q = &positions[n + 3 * i..n + 3 * i + 3];
            let axes = nalgebra::Matrix3::from_columns(&[
                V3::from(finger.flexion),
                V3::from(finger.straight),
                V3::from(finger.normal()),
            ]);
            let rot = UnitQuaternion::from_matrix(&axes);
            let base = Isometry3::from_parts(Translation3::from(V3::from(finger.base)), rot);
            let base_name = self.frame(&format!("{name}_base"));
            out.push(transform(ts, &hand, &base_name, &base));
            let lengths = finger.lengths.as_array();
            let mut parent = base_name;
            for k in 0..3 {
                // Joint k sits at the end of link k-1 (at the base for k = 0) and turns about z by −q.
                let along = if k == 0 { 0.0 } else { lengths[k - 1] };
                let joint = Isometry3::from_parts(
                    Translation3::new(0.0, along, 0.0),
                    UnitQuaternion::from_axis_angle(&V3::z_axis(), -q[k]),
                );
                let child = self.frame(&format!("{name}_{}", k + 1));
                out.push(transform(ts, &parent, &child, &joint));
                parent = child;
            }
            let tip = Isometry3::translation(0.0, lengths[2], 0.0);
            out.push(transform(ts, &parent, &self.frame(&format!("{name}_tip")), &tip));
        }
        Ok(FrameTransforms { transforms: out })
    }

    /// The JSON joint-state message of `cmd` at `t_ns` (schema [`JOINT_STATE_SCHEMA`]).
    pub fn joint_state(&self, t_ns: u64, cmd: &Command) -> Vec<u8> {
        let ts = timestamp(t_ns);
        serde_json::json!({
            "timestamp": { "sec": ts.sec(), "nsec": ts.nsec() },
            "seq": cmd.seq,
            "t": cmd.t,
            "state": format!("{:?}", cmd.state).to_lowercase(),
            "name": self.joint_names,
            "position": cmd.positions,
            "velocity": cmd.velocities,
        })
        .to_string()
        .into_bytes()
    }
}

/// The schema of [`TF_TOPIC`]: `foxglove.FrameTransforms`, protobuf (its file descriptor set).
pub fn frame_transforms_schema() -> Schema {
    FrameTransforms::get_schema().expect("the SDK's well-known types carry their schema")
}

/// The schema of the joint-state topics.
pub fn joint_state_schema() -> Schema {
    Schema::new(JOINT_STATE_SCHEMA_NAME, "jsonschema", JOINT_STATE_SCHEMA.as_bytes())
}

/// Encodes a message of the SDK's well-known types (protobuf).
pub(crate) fn encode<M: Encode>(msg: &M) -> Vec<u8> {
    let mut buf = Vec::with_capacity(msg.encoded_len().unwrap_or(4096));
    // Writing into a Vec cannot run out of space.
    msg.encode(&mut buf).expect("protobuf into a Vec");
    buf
}

/// Decides which commands are shown: one every `1/rate_hz` s of controller time.
#[derive(Debug, Clone)]
struct Decimator {
    period_s: f64,
    next_t: Option<f64>,
}

impl Decimator {
    fn new(rate_hz: f64) -> Decimator {
        Decimator { period_s: if rate_hz > 0.0 { 1.0 / rate_hz } else { 0.0 }, next_t: None }
    }

    fn take(&mut self, t: f64) -> bool {
        match self.next_t {
            Some(next) if t < next - 1e-9 && t >= next - 2.0 * self.period_s => false,
            _ => {
                self.next_t = Some(t + self.period_s);
                true
            }
        }
    }
}

/// The view node's settings.
#[derive(Debug, Clone)]
pub struct ViewConfig {
    /// The arms to show, each with its robot (a preset, a robot file or a URDF).
    pub arms: Vec<(RobotArm, RobotSource)>,
    /// The obstacles drawn on `/<robot>/<arm>/collision` (a scene file's, robot base frame: what the guard of
    /// `--scene` checks); `None`: the robot preset's scene.
    pub scene: Option<teleglove_core::collision::Scene>,
    /// Where the WebSocket server listens.
    pub host: String,
    /// The port (0: the OS picks one; see [`View::port`]).
    pub port: u16,
    /// Largest rate of transforms and joint states per arm, Hz (by controller time).
    pub rate_hz: f64,
}

/// A running view: the Foxglove WebSocket server and one Zenoh subscriber per arm.
pub struct View {
    /// Channels and sinks stay connected only while their context lives.
    _context: Arc<foxglove::Context>,
    server: Option<foxglove::WebSocketServerHandle>,
    subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
    shown: Arc<Mutex<BTreeMap<String, u64>>>,
}

impl std::fmt::Debug for View {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("View").field("port", &self.port()).finish_non_exhaustive()
    }
}

impl View {
    /// Starts the WebSocket server and subscribes to every arm's commands. Must not be called from inside a
    /// tokio runtime (the SDK starts its own).
    pub fn start(session: &Session, cfg: ViewConfig) -> Result<View, Error> {
        if cfg.arms.is_empty() {
            return Err(Error::NoArms);
        }
        let ctx = foxglove::Context::new();
        let tf = Arc::new(ctx.channel_builder(TF_TOPIC).build::<FrameTransforms>());
        let server =
            ctx.websocket_server().name("teleglove").bind(cfg.host.clone(), cfg.port).start_blocking().map_err(
                |e| Error::Foxglove { message: format!("cannot start the server on {}:{}: {e}", cfg.host, cfg.port) },
            )?;
        let shown = Arc::new(Mutex::new(BTreeMap::new()));
        let mut subscribers = Vec::new();
        let mut bodies_drawn = std::collections::BTreeSet::new();
        for (arm, model) in &cfg.arms {
            let view = RobotView::for_arm(model, arm)?;
            // The fixed body of a two-arm robot is drawn with its first arm only.
            let draw_body = crate::scene::body_of(model).is_none_or(|b| bodies_drawn.insert(b));
            let scene = crate::scene::live_channel(&ctx, model, arm, cfg.scene.as_ref(), draw_body)?;
            let joints = ctx
                .channel_builder(joint_state_topic(arm))
                .message_encoding("json")
                .schema(joint_state_schema())
                .build_raw()
                .map_err(|e| Error::Foxglove { message: format!("view channel: {e}") })?;
            let tf = tf.clone();
            let shown = shown.clone();
            let key = arm.command();
            let mut decimator = Decimator::new(cfg.rate_hz);
            let mut log = crate::stats::RateLimited::new(std::time::Duration::from_secs(1));
            let sub = session
                .declare_subscriber(key.clone())
                .callback_mut(move |sample| {
                    let Ok(wire::Message { sent_ns, body: Body::Command(cmd) }) =
                        wire::decode_kind(&sample.payload().to_bytes(), wire::Kind::Command)
                    else {
                        return;
                    };
                    if !decimator.take(cmd.t) {
                        return;
                    }
                    match view.transforms(sent_ns, &cmd.positions) {
                        Ok(msg) => {
                            tf.log_with_time(&msg, sent_ns);
                            joints.log_with_meta(
                                &view.joint_state(sent_ns, &cmd),
                                foxglove::PartialMetadata { log_time: Some(sent_ns) },
                            );
                            if let Some((scene, channel)) = &scene
                                && let Ok(update) = scene.update(sent_ns, &cmd.positions)
                            {
                                channel.log_with_time(&update, sent_ns);
                            }
                            *shown.lock().unwrap_or_else(|e| e.into_inner()).entry(key.clone()).or_insert(0) += 1;
                        }
                        Err(e) => log.log(|held| tracing::warn!(%key, held_back = held, "view: {e}")),
                    }
                })
                .wait()?;
            subscribers.push(sub);
        }
        for (arm, _) in &cfg.arms {
            subscribers.push(status_subscriber(session, &ctx, arm, shown.clone())?);
        }
        Ok(View { _context: ctx, server: Some(server), subscribers, shown })
    }

    /// The port the WebSocket server listens on.
    pub fn port(&self) -> u16 {
        self.server.as_ref().map_or(0, |s| s.port())
    }

    /// How many commands were shown, per command key.
    pub fn shown(&self) -> BTreeMap<String, u64> {
        self.shown.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// Undeclares the subscribers and stops the server.
    pub fn stop(mut self) -> BTreeMap<String, u64> {
        for s in self.subscribers.drain(..) {
            if let Err(e) = s.undeclare().wait() {
                tracing::debug!("view: undeclare failed: {e}");
            }
        }
        if let Some(server) = self.server.take() {
            server.stop().wait_blocking();
        }
        self.shown()
    }
}

/// Logs every status of `arm`'s bridge pair on its status channel (counted in `shown` under the status key).
fn status_subscriber(
    session: &Session,
    ctx: &Arc<foxglove::Context>,
    arm: &RobotArm,
    shown: Arc<Mutex<BTreeMap<String, u64>>>,
) -> Result<zenoh::pubsub::Subscriber<()>, Error> {
    let channel = ctx
        .channel_builder(status_topic(arm))
        .message_encoding("json")
        .schema(status_schema())
        .build_raw()
        .map_err(|e| Error::Foxglove { message: format!("view channel: {e}") })?;
    let key = arm.status();
    Ok(session
        .declare_subscriber(key.clone())
        .callback(move |sample| {
            if let Ok(wire::Message { sent_ns, body: Body::Status(s) }) =
                wire::decode_kind(&sample.payload().to_bytes(), wire::Kind::Status)
            {
                channel.log_with_meta(&status_json(sent_ns, &s), foxglove::PartialMetadata { log_time: Some(sent_ns) });
                *shown.lock().unwrap_or_else(|e| e.into_inner()).entry(key.clone()).or_insert(0) += 1;
            }
        })
        .wait()?)
}

/// The Foxglove channels of a recording: for every command key, `foxglove.FrameTransforms` on [`TF_TOPIC`] and
/// the joint states on `/<robot>/<arm>/joint_states`, decimated to `rate_hz` by controller time, written into the
/// recorder's MCAP file beside the raw FlatBuffers channels.
#[derive(Debug)]
pub struct McapView {
    model: String,
    /// The obstacles drawn (a scene file's); `None`: the preset's scene.
    scene: Option<teleglove_core::collision::Scene>,
    rate_hz: f64,
    schemas: Option<(u16, u16)>,
    tf_channel: Option<u16>,
    scene_schema: Option<u16>,
    arms: BTreeMap<String, McapArm>,
    /// The bodies whose fixed shapes a collision channel draws already (one arm of each draws them).
    bodies_drawn: std::collections::BTreeSet<String>,
    /// The status schema and each arm's status channel with its sequence counter.
    status: Option<JsonChannels>,
    /// The input-stamp schema and each operator hand's channel with its sequence counter.
    stamps: Option<JsonChannels>,
    /// Commands that could not be shown (wrong joint count for the model, bad key).
    pub skipped: u64,
}

/// A JSON schema's id, and per key its channel id and the channel's next sequence number.
type JsonChannels = (u16, BTreeMap<String, (u16, u32)>);

#[derive(Debug)]
struct McapArm {
    view: Option<RobotView>,
    channel: u16,
    decimator: Decimator,
    sequence: u32,
    /// The collision scene and its channel (`/<robot>/<arm>/collision`), for a robot with a collision model.
    scene: Option<(crate::scene::CollisionView, u16)>,
}

impl McapView {
    /// Shows every arm as robot `model` (a preset), at most `rate_hz` times a second.
    pub fn new(model: impl Into<String>, rate_hz: f64) -> McapView {
        McapView {
            model: model.into(),
            scene: None,
            rate_hz,
            schemas: None,
            tf_channel: None,
            scene_schema: None,
            arms: BTreeMap::new(),
            bodies_drawn: std::collections::BTreeSet::new(),
            status: None,
            stamps: None,
            skipped: 0,
        }
    }

    /// Draws the obstacles of `scene` (robot base frame) on the collision channels instead of the preset's scene.
    pub fn with_scene(mut self, scene: Option<teleglove_core::collision::Scene>) -> McapView {
        self.scene = scene;
        self
    }

    /// Writes the status of a bridge pair (a message on `teleglove/<robot>/<arm>/status`) on its status channel.
    fn on_status<W: Write + Seek>(
        &mut self,
        writer: &mut mcap::Writer<W>,
        key: &str,
        msg: &wire::Message,
        log_time: u64,
    ) -> Result<(), mcap::McapError> {
        let Body::Status(s) = &msg.body else { return Ok(()) };
        let Some(arm) = key.strip_suffix("/status").and_then(|k| k.strip_prefix("teleglove/")) else {
            return Ok(());
        };
        if self.status.is_none() {
            let schema = status_schema();
            self.status = Some((writer.add_schema(&schema.name, &schema.encoding, &schema.data)?, BTreeMap::new()));
        }
        let (schema, channels) = self.status.as_mut().expect("set above");
        if !channels.contains_key(arm) {
            let topic = arm.parse().map_or_else(|_| format!("/{arm}/status"), |a: RobotArm| status_topic(&a));
            channels.insert(arm.to_owned(), (writer.add_channel(*schema, &topic, "json", &BTreeMap::new())?, 0));
        }
        let (channel, sequence) = channels.get_mut(arm).expect("inserted above");
        let header = mcap::records::MessageHeader {
            channel_id: *channel,
            sequence: *sequence,
            log_time,
            publish_time: msg.sent_ns,
        };
        writer.write_to_known_channel(&header, &status_json(msg.sent_ns, s))?;
        *sequence = sequence.wrapping_add(1);
        Ok(())
    }

    /// Writes the time stamps of an operator input (a message on `teleglove/<operator>/<hand>/{glove,pose}`) on
    /// its hand's input-stamp channel.
    fn on_input<W: Write + Seek>(
        &mut self,
        writer: &mut mcap::Writer<W>,
        key: &str,
        msg: &wire::Message,
        log_time: u64,
    ) -> Result<(), mcap::McapError> {
        let (input, seq, t) = match &msg.body {
            Body::Glove { frame, .. } => ("glove", frame.seq, frame.t),
            Body::Pose(p) => ("pose", p.seq, p.t),
            _ => return Ok(()),
        };
        let Some(hand) = key.strip_prefix("teleglove/").and_then(|k| k.rsplit_once('/')).map(|(h, _)| h) else {
            return Ok(());
        };
        if self.stamps.is_none() {
            let id = writer.add_schema(INPUT_STAMP_SCHEMA_NAME, "jsonschema", INPUT_STAMP_SCHEMA.as_bytes())?;
            self.stamps = Some((id, BTreeMap::new()));
        }
        let (schema, channels) = self.stamps.as_mut().expect("set above");
        if !channels.contains_key(hand) {
            let topic = format!("/{hand}/input_stamps");
            channels.insert(hand.to_owned(), (writer.add_channel(*schema, &topic, "json", &BTreeMap::new())?, 0));
        }
        let (channel, sequence) = channels.get_mut(hand).expect("inserted above");
        let ts = timestamp(msg.sent_ns);
        let json = serde_json::json!({
            "timestamp": { "sec": ts.sec(), "nsec": ts.nsec() },
            "input": input,
            "seq": seq,
            "sensor_t_s": t,
            "sent_ns": msg.sent_ns,
            "received_ns": log_time,
        });
        let header = mcap::records::MessageHeader {
            channel_id: *channel,
            sequence: *sequence,
            log_time,
            publish_time: msg.sent_ns,
        };
        writer.write_to_known_channel(&header, json.to_string().as_bytes())?;
        *sequence = sequence.wrapping_add(1);
        Ok(())
    }

    /// Writes the Foxglove messages derived from one recorded message (commands, bridge statuses and operator
    /// inputs give some).
    pub fn on_message<W: Write + Seek>(
        &mut self,
        writer: &mut mcap::Writer<W>,
        key: &str,
        msg: &wire::Message,
        log_time: u64,
    ) -> Result<(), mcap::McapError> {
        match msg.body {
            Body::Status(_) => return self.on_status(writer, key, msg, log_time),
            Body::Glove { .. } | Body::Pose(_) => return self.on_input(writer, key, msg, log_time),
            _ => {}
        }
        let Body::Command(cmd) = &msg.body else { return Ok(()) };
        let Some(arm) = key.strip_suffix("/command").and_then(|k| k.strip_prefix("teleglove/")) else {
            return Ok(());
        };
        let (tf_schema, js_schema) = match self.schemas {
            Some(s) => s,
            None => {
                let tf = frame_transforms_schema();
                let js = joint_state_schema();
                let s = (
                    writer.add_schema(&tf.name, &tf.encoding, &tf.data)?,
                    writer.add_schema(&js.name, &js.encoding, &js.data)?,
                );
                self.schemas = Some(s);
                s
            }
        };
        let no_metadata = BTreeMap::new();
        if !self.arms.contains_key(arm) {
            let robot_arm: Option<RobotArm> = arm.parse().ok();
            // The key's own robot when it names an arm of a body preset (`ar601/left`), else the recorder's model.
            // (A model that is no single robot is taken as a body preset's name, `ar601`.)
            let model = RobotSource::parse(&self.model, None, None).unwrap_or(RobotSource::Preset(self.model.clone()));
            let source = robot_arm.as_ref().map(|a| a.source_with(Some(&model)));
            let view = robot_arm.as_ref().zip(source.as_ref()).and_then(|(a, s)| RobotView::for_arm(s, a).ok());
            let topic = robot_arm.as_ref().map_or_else(|| format!("/{arm}/joint_states"), joint_state_topic);
            let channel = writer.add_channel(js_schema, &topic, "json", &no_metadata)?;
            let body = source.as_ref().and_then(crate::scene::body_of);
            let draw_body = body.is_none_or(|b| self.bodies_drawn.insert(b));
            let scene = crate::scene::mcap_channel(
                writer,
                &mut self.scene_schema,
                source.as_ref(),
                robot_arm.as_ref(),
                self.scene.as_ref(),
                draw_body,
            )?;
            self.arms.insert(
                arm.to_owned(),
                McapArm { view, channel, decimator: Decimator::new(self.rate_hz), sequence: 0, scene },
            );
        }
        let tf_channel = match self.tf_channel {
            Some(c) => c,
            None => {
                let c = writer.add_channel(tf_schema, TF_TOPIC, "protobuf", &no_metadata)?;
                self.tf_channel = Some(c);
                c
            }
        };
        let entry = self.arms.get_mut(arm).expect("inserted above");
        let Some(view) = &entry.view else {
            self.skipped += 1;
            return Ok(());
        };
        if !entry.decimator.take(cmd.t) {
            return Ok(());
        }
        let transforms = match view.transforms(msg.sent_ns, &cmd.positions) {
            Ok(t) => t,
            Err(_) => {
                self.skipped += 1;
                return Ok(());
            }
        };
        let header = |channel_id, sequence| mcap::records::MessageHeader {
            channel_id,
            sequence,
            log_time,
            publish_time: msg.sent_ns,
        };
        writer.write_to_known_channel(&header(tf_channel, entry.sequence), &encode(&transforms))?;
        writer.write_to_known_channel(&header(entry.channel, entry.sequence), &view.joint_state(msg.sent_ns, cmd))?;
        if let Some((scene, channel)) = &entry.scene
            && let Ok(update) = scene.update(msg.sent_ns, &cmd.positions)
        {
            writer.write_to_known_channel(&header(*channel, entry.sequence), &encode(&update))?;
        }
        entry.sequence = entry.sequence.wrapping_add(1);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose_of(msg: &FrameTransforms, frame: &str) -> Pose {
        // Compose from the world down to `frame` by walking up the parents.
        let by_child: BTreeMap<&str, &FrameTransform> =
            msg.transforms.iter().map(|t| (t.child_frame_id.as_str(), t)).collect();
        let mut chain = Vec::new();
        let mut f = frame;
        while f != WORLD_FRAME {
            let t = by_child.get(f).unwrap_or_else(|| panic!("no transform to {f}"));
            chain.push(*t);
            f = &t.parent_frame_id;
        }
        chain.iter().rev().fold(Pose::identity(), |acc, t| {
            let (p, q) = (t.translation.as_ref().unwrap(), t.rotation.as_ref().unwrap());
            let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z));
            acc * Isometry3::from_parts(Translation3::new(p.x, p.y, p.z), rot)
        })
    }

    #[test]
    fn frames_reproduce_the_cores_forward_kinematics() {
        for model in ["paper", "iiwa14", "panda"] {
            let robot = Robot::preset(model).unwrap();
            let view = RobotView::new(&robot, "r/a/");
            let n = robot.arm.dof();
            assert_eq!(view.joint_names().len(), n + 15);
            let mut q: Vec<f64> = (0..n).map(|i| 0.3 * (i as f64 + 1.0).sin()).collect();
            q.extend((0..15).map(|k| 0.1 + 0.05 * k as f64));
            let msg = view.transforms(1_765_500_000_123_456_789, &q).unwrap();
            let tool = pose_of(&msg, "r/a/tool");
            let fk = robot.arm.fk(&q[..n]);
            assert!((tool.translation.vector - fk.translation.vector).norm() < 1e-12, "{model}");
            assert!(tool.rotation.angle_to(&fk.rotation) < 1e-9, "{model}");
            for (i, name) in FINGER_NAMES.iter().enumerate() {
                let qf = [q[n + 3 * i], q[n + 3 * i + 1], q[n + 3 * i + 2]];
                let tip_in_hand = robot.hand.model.fingertip(i, qf, 0.0);
                let expected = fk * nalgebra::Point3::from(tip_in_hand);
                let got = pose_of(&msg, &format!("r/a/{name}_tip")).translation.vector;
                assert!((got - expected.coords).norm() < 1e-12, "{model} {name}: {got} vs {expected}");
            }
            let ts = msg.transforms[0].timestamp.unwrap();
            assert_eq!((ts.sec(), ts.nsec()), (1_765_500_000, 123_456_789));
        }
    }

    #[test]
    fn bad_commands_are_refused() {
        let view = RobotView::new(&Robot::preset("paper").unwrap(), "");
        assert!(matches!(view.transforms(0, &[0.0; 3]), Err(ViewError::JointCount { expected: 22, found: 3, .. })));
        let mut q = vec![0.0; 22];
        q[9] = f64::NAN;
        assert_eq!(view.transforms(0, &q), Err(ViewError::NotFinite { index: 9 }));
    }

    #[test]
    fn the_status_carries_the_manipulability_and_null_when_unknown() {
        let json = |m: Option<f64>, min: Option<f64>| -> serde_json::Value {
            let s = wire::StatusReport { manipulability: m, min_manipulability: min, ..Default::default() };
            serde_json::from_slice(&status_json(0, &s)).unwrap()
        };
        let v = json(Some(0.042), Some(1.5e-6));
        assert_eq!((v["manipulability"].as_f64(), v["min_manipulability"].as_f64()), (Some(0.042), Some(1.5e-6)));
        let v = json(None, Some(f64::NAN));
        assert!(v["manipulability"].is_null() && v["min_manipulability"].is_null(), "{v}");
        let schema: serde_json::Value = serde_json::from_str(STATUS_SCHEMA).unwrap();
        assert!(schema["properties"]["manipulability"].is_object());
    }

    #[test]
    fn decimation_follows_controller_time() {
        let mut d = Decimator::new(100.0);
        let taken: Vec<usize> = (0..50).filter(|k| d.take(*k as f64 * 1e-3)).collect();
        assert_eq!(taken, [0, 10, 20, 30, 40]);
        // A restarted controller (time going back) is shown at once.
        assert!(d.take(0.0));
    }
}
