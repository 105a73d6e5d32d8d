//! The wire format: owned Rust values to and from verified FlatBuffers `Message` buffers.
//!
//! The schema is `schema/teleglove.fbs`; the generated code is [`crate::generated`]. Every payload is one
//! `Message` (file identifier `TGLV`, a version, the sender's wall clock and one body). [`decode`] checks the
//! identifier, runs the FlatBuffers verifier (with tight size limits), checks the version, and then checks every
//! value it converts: array lengths and finiteness. A payload that fails any check is a [`WireError`], never a
//! panic, so a node counts it and carries on.

use flatbuffers::{FlatBufferBuilder, WIPOffset};
use teleglove_core::frame::{GloveData, GloveFrame, ImuSample, N_FINGERS, N_PHALANGES, TrackerPose};
pub use teleglove_core::pipeline::engage::EngageState;

use crate::generated::teleglove::wire as fb;

/// The binary schema (`flatc -b --schema`), embedded in recordings.
pub const BFBS: &[u8] = include_bytes!("../schema/teleglove.bfbs");
/// The schema's source text.
pub const FBS: &str = include_str!("../schema/teleglove.fbs");
/// The fully qualified name of the root table, as MCAP wants it.
pub const ROOT_TABLE: &str = "teleglove.wire.Message";
/// The FlatBuffers file identifier of every payload.
pub const FILE_IDENTIFIER: &str = "TGLV";
/// The version this build writes and accepts.
pub const VERSION: u16 = fb::WireVersion::Current.0;
/// The largest payload a node accepts, bytes.
pub const MAX_PAYLOAD: usize = 1 << 20;

const N_JOINTS_HAND: usize = N_FINGERS * N_PHALANGES;

/// Why a payload was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum WireError {
    #[error("payload of {len} bytes is too short or too long for a teleglove message")]
    Size { len: usize },
    #[error("payload is not a teleglove message (file identifier {found:?}, expected \"TGLV\")")]
    Identifier { found: String },
    #[error("payload failed FlatBuffers verification: {0}")]
    Invalid(#[from] flatbuffers::InvalidFlatbuffer),
    #[error("wire version {found} is not supported (this build speaks version {VERSION})")]
    Version { found: u16 },
    #[error("expected a {expected} message, got {found}")]
    WrongKind { expected: &'static str, found: &'static str },
    #[error("field {field} is missing")]
    Missing { field: &'static str },
    #[error("field {field} has {len} entries, expected {expected}")]
    Length { field: &'static str, len: usize, expected: usize },
    #[error("field {field} holds a non-finite value")]
    NotFinite { field: &'static str },
}

/// Which hand a glove is worn on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Side {
    Left,
    #[default]
    Right,
}

/// The state of one operator/robot pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub enum ControlState {
    #[default]
    Waiting,
    Tracking,
    Stale,
    Fault,
}

/// One control period's joint command (rad, rad/s, rad/s²).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Command {
    pub seq: u64,
    /// Controller time, s.
    pub t: f64,
    pub positions: Vec<f64>,
    pub velocities: Vec<f64>,
    pub accelerations: Vec<f64>,
    pub state: ControlState,
    /// The newest glove frame this command reflects.
    pub glove_seq: u64,
    /// That glove message's `sent_ns`.
    pub glove_sent_ns: u64,
}

/// Consecutive trajectory rows, row-major (`positions[row * n_joints + joint]`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    pub seq: u64,
    /// Time of the first row, s.
    pub t0: f64,
    /// Time between rows, s.
    pub dt: f64,
    pub n_joints: u32,
    pub positions: Vec<f64>,
    pub velocities: Vec<f64>,
    pub accelerations: Vec<f64>,
}

/// A robot's measured joint state.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RobotState {
    pub seq: u64,
    /// Robot time, s.
    pub t: f64,
    /// rad.
    pub positions: Vec<f64>,
    /// rad/s.
    pub velocities: Vec<f64>,
    /// Commands received.
    pub commands: u64,
    /// Commands that broke a limit.
    pub limit_violations: u64,
    /// The glove frames whose first command arrived since the previous state: (`glove_seq`, the robot's wall clock
    /// at that arrival, ns since the Unix epoch).
    pub glove_received: Vec<(u64, u64)>,
}

/// The counters of a bridge pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct Counters {
    pub glove_frames: u64,
    pub poses: u64,
    pub commands: u64,
    pub glove_gaps: u64,
    pub bad_messages: u64,
    pub stale_events: u64,
    pub rejected: u64,
    pub missed_periods: u64,
}

/// One latency stage over a window, µs (nearest-rank percentiles of `n` frames; all 0 when `n` is 0).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct StageLatency {
    pub n: u32,
    pub p50_us: f64,
    pub p99_us: f64,
}

impl std::fmt::Display for StageLatency {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.n == 0 {
            return write!(f, "-");
        }
        write!(f, "p50 {:.0} µs, p99 {:.0} µs", self.p50_us, self.p99_us)
    }
}

/// Where a bridge pair's glove frames spent their time, each stage cumulative from the glove's `sent_ns` (see the
/// schema's `Latency` table).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct LatencyReport {
    /// Frames in the window.
    pub window: u32,
    /// Sent -> received by the bridge.
    pub received: StageLatency,
    /// -> pushed into the pipeline (fused).
    pub fused: StageLatency,
    /// -> the step that first reflects it ran (planned).
    pub planned: StageLatency,
    /// -> its command handed to zenoh.
    pub command_put: StageLatency,
    /// -> the robot received that command.
    pub robot_received: StageLatency,
    /// Arrival -> command put, every frame of the window.
    pub in_bridge: StageLatency,
    /// Frames whose `sent_ns` was no plausible time on the bridge's clock (replayed, or another clock).
    pub untrusted_sent: u64,
}

impl LatencyReport {
    /// The cumulative stages in order, with their names.
    pub fn stages(&self) -> [(&'static str, StageLatency); 5] {
        [
            ("received", self.received),
            ("fused", self.fused),
            ("planned", self.planned),
            ("command_put", self.command_put),
            ("robot_received", self.robot_received),
        ]
    }
}

impl std::fmt::Display for LatencyReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "from glove sent ({} frames):", self.received.n)?;
        for (name, s) in self.stages() {
            write!(f, " {name} {s};")?;
        }
        write!(f, " in the bridge {}", self.in_bridge)?;
        if self.untrusted_sent > 0 {
            write!(f, "; {} frames with an implausible sent time (replayed?) left out", self.untrusted_sent)?;
        }
        Ok(())
    }
}

/// A node's health report.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StatusReport {
    pub seq: u64,
    /// s.
    pub t: f64,
    pub node: String,
    pub state: ControlState,
    pub message: String,
    pub counters: Counters,
    /// The clutch (absent from older statuses: engaged).
    pub engage: EngageState,
    /// Latency per stage (absent from older statuses: empty).
    pub latency: LatencyReport,
    /// The manipulability of the newest command's arm configuration, and the smallest of any command the pair
    /// sent (dimensionless, see `teleglove_core::pipeline::Pipeline::manipulability`); `None` when not known (on
    /// the wire NaN, the default: older statuses and controllers without an arm model).
    pub manipulability: Option<f64>,
    pub min_manipulability: Option<f64>,
}

/// The operator's clutch input (level-triggered).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EngageInput {
    pub seq: u64,
    /// Sender's time stamp, s.
    pub t: f64,
    pub engaged: bool,
}

/// The latched stop of one arm, or (`reset`) its release.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StopRequest {
    pub seq: u64,
    pub reset: bool,
    /// Who asked (free text).
    pub by: String,
}

/// The operator's calibration.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Calibration {
    pub seq: u64,
    /// m.
    pub hand_length: f64,
    /// One polynomial per finger (coefficients of reading^k, result in rad), or empty.
    pub bend: Vec<Vec<f64>>,
}

/// The body of a message.
// The inertial glove frame is the large variant; bodies are moved, not copied, on the hot path.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Body {
    Glove { frame: GloveFrame, side: Side },
    Pose(TrackerPose),
    Command(Command),
    Trajectory(Trajectory),
    State(RobotState),
    Status(StatusReport),
    Calibration(Calibration),
    Engage(EngageInput),
    Stop(StopRequest),
}

/// What kind of body a message holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    Glove,
    Pose,
    Command,
    Trajectory,
    State,
    Status,
    Calibration,
    Engage,
    Stop,
}

impl Kind {
    /// The schema's table name.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Glove => "GloveFrame",
            Kind::Pose => "TrackerPose",
            Kind::Command => "JointCommand",
            Kind::Trajectory => "TrajectoryChunk",
            Kind::State => "JointState",
            Kind::Status => "Status",
            Kind::Calibration => "Calibration",
            Kind::Engage => "Engage",
            Kind::Stop => "StopRequest",
        }
    }
}

impl Body {
    /// The kind of this body.
    pub fn kind(&self) -> Kind {
        match self {
            Body::Glove { .. } => Kind::Glove,
            Body::Pose(_) => Kind::Pose,
            Body::Command(_) => Kind::Command,
            Body::Trajectory(_) => Kind::Trajectory,
            Body::State(_) => Kind::State,
            Body::Status(_) => Kind::Status,
            Body::Calibration(_) => Kind::Calibration,
            Body::Engage(_) => Kind::Engage,
            Body::Stop(_) => Kind::Stop,
        }
    }
    /// The sequence number the body carries.
    pub fn seq(&self) -> u64 {
        match self {
            Body::Glove { frame, .. } => frame.seq,
            Body::Pose(p) => p.seq,
            Body::Command(c) => c.seq,
            Body::Trajectory(c) => c.seq,
            Body::State(s) => s.seq,
            Body::Status(s) => s.seq,
            Body::Calibration(c) => c.seq,
            Body::Engage(e) => e.seq,
            Body::Stop(s) => s.seq,
        }
    }
}

/// One message: the sender's wall clock and a body.
#[derive(Debug, Clone, PartialEq)]
pub struct Message {
    /// Sender's wall clock at publication, ns since the Unix epoch.
    pub sent_ns: u64,
    pub body: Body,
}

/// The wall clock, ns since the Unix epoch.
pub fn now_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}

fn v3(v: &[f64; 3]) -> fb::Vec3 {
    fb::Vec3::new(v[0], v[1], v[2])
}

fn imu(s: &ImuSample) -> fb::Imu {
    fb::Imu::new(&v3(&s.gyr), &v3(&s.acc), &v3(&s.mag))
}

fn engage_to_fb(s: EngageState) -> fb::EngageState {
    match s {
        EngageState::Engaged => fb::EngageState::Engaged,
        EngageState::Disengaged => fb::EngageState::Disengaged,
        EngageState::Stopped => fb::EngageState::Stopped,
    }
}

/// An unknown value (from a newer schema) reads as stopped: the safe side.
fn engage_from_fb(s: fb::EngageState) -> EngageState {
    match s {
        fb::EngageState::Engaged => EngageState::Engaged,
        fb::EngageState::Disengaged => EngageState::Disengaged,
        _ => EngageState::Stopped,
    }
}

fn state_to_fb(s: ControlState) -> fb::ControlState {
    match s {
        ControlState::Waiting => fb::ControlState::Waiting,
        ControlState::Tracking => fb::ControlState::Tracking,
        ControlState::Stale => fb::ControlState::Stale,
        ControlState::Fault => fb::ControlState::Fault,
    }
}

fn state_from_fb(s: fb::ControlState) -> ControlState {
    match s {
        fb::ControlState::Tracking => ControlState::Tracking,
        fb::ControlState::Stale => ControlState::Stale,
        fb::ControlState::Fault => ControlState::Fault,
        _ => ControlState::Waiting,
    }
}

/// Encodes a message into a fresh buffer.
pub fn encode(msg: &Message) -> Vec<u8> {
    let mut fbb = FlatBufferBuilder::with_capacity(1024);
    encode_into(&mut fbb, msg);
    fbb.finished_data().to_vec()
}

/// Encodes a message into `fbb` (which is reset first); the result is `fbb.finished_data()`.
pub fn encode_into(fbb: &mut FlatBufferBuilder<'_>, msg: &Message) {
    fbb.reset();
    let (body_type, body) = match &msg.body {
        Body::Glove { frame, side } => (fb::Body::GloveFrame, glove_body(fbb, frame, *side)),
        Body::Pose(p) => {
            let args = fb::TrackerPoseArgs {
                seq: p.seq,
                t: p.t,
                position: Some(&v3(&p.position)),
                orientation: Some(&fb::Quat::new(
                    p.orientation[0],
                    p.orientation[1],
                    p.orientation[2],
                    p.orientation[3],
                )),
            };
            (fb::Body::TrackerPose, fb::TrackerPose::create(fbb, &args).as_union_value())
        }
        Body::Command(c) => {
            let positions = Some(fbb.create_vector(&c.positions));
            let velocities = Some(fbb.create_vector(&c.velocities));
            let accelerations = Some(fbb.create_vector(&c.accelerations));
            let args = fb::JointCommandArgs {
                seq: c.seq,
                t: c.t,
                positions,
                velocities,
                accelerations,
                state: state_to_fb(c.state),
                glove_seq: c.glove_seq,
                glove_sent_ns: c.glove_sent_ns,
            };
            (fb::Body::JointCommand, fb::JointCommand::create(fbb, &args).as_union_value())
        }
        Body::Trajectory(c) => {
            let positions = Some(fbb.create_vector(&c.positions));
            let velocities = Some(fbb.create_vector(&c.velocities));
            let accelerations = Some(fbb.create_vector(&c.accelerations));
            let args = fb::TrajectoryChunkArgs {
                seq: c.seq,
                t0: c.t0,
                dt: c.dt,
                n_joints: c.n_joints,
                positions,
                velocities,
                accelerations,
            };
            (fb::Body::TrajectoryChunk, fb::TrajectoryChunk::create(fbb, &args).as_union_value())
        }
        Body::State(s) => {
            let positions = Some(fbb.create_vector(&s.positions));
            let velocities = Some(fbb.create_vector(&s.velocities));
            let (seqs, received): (Vec<u64>, Vec<u64>) = s.glove_received.iter().copied().unzip();
            let glove_seqs = Some(fbb.create_vector(&seqs));
            let glove_received_ns = Some(fbb.create_vector(&received));
            let args = fb::JointStateArgs {
                seq: s.seq,
                t: s.t,
                positions,
                velocities,
                commands: s.commands,
                limit_violations: s.limit_violations,
                glove_seqs,
                glove_received_ns,
            };
            (fb::Body::JointState, fb::JointState::create(fbb, &args).as_union_value())
        }
        Body::Status(s) => {
            let node = Some(fbb.create_string(&s.node));
            let message = Some(fbb.create_string(&s.message));
            let latency = Some(latency_table(fbb, &s.latency));
            let c = &s.counters;
            let args = fb::StatusArgs {
                seq: s.seq,
                t: s.t,
                node,
                state: state_to_fb(s.state),
                message,
                glove_frames: c.glove_frames,
                poses: c.poses,
                commands: c.commands,
                glove_gaps: c.glove_gaps,
                bad_messages: c.bad_messages,
                stale_events: c.stale_events,
                rejected: c.rejected,
                missed_periods: c.missed_periods,
                engage: engage_to_fb(s.engage),
                latency,
                manipulability: s.manipulability.unwrap_or(f64::NAN),
                min_manipulability: s.min_manipulability.unwrap_or(f64::NAN),
            };
            (fb::Body::Status, fb::Status::create(fbb, &args).as_union_value())
        }
        Body::Calibration(c) => {
            let polys: Vec<_> = c
                .bend
                .iter()
                .map(|p| {
                    let coefficients = Some(fbb.create_vector(p));
                    fb::BendCalibration::create(fbb, &fb::BendCalibrationArgs { coefficients })
                })
                .collect();
            let bend = Some(fbb.create_vector(&polys));
            let args = fb::CalibrationArgs { seq: c.seq, hand_length: c.hand_length, bend };
            (fb::Body::Calibration, fb::Calibration::create(fbb, &args).as_union_value())
        }
        Body::Engage(e) => {
            let args = fb::EngageArgs { seq: e.seq, t: e.t, engaged: e.engaged };
            (fb::Body::Engage, fb::Engage::create(fbb, &args).as_union_value())
        }
        Body::Stop(r) => {
            let by = Some(fbb.create_string(&r.by));
            let args = fb::StopRequestArgs { seq: r.seq, reset: r.reset, by };
            (fb::Body::StopRequest, fb::StopRequest::create(fbb, &args).as_union_value())
        }
    };
    let root = fb::Message::create(
        fbb,
        &fb::MessageArgs { version: fb::WireVersion::Current, sent_ns: msg.sent_ns, body_type, body: Some(body) },
    );
    fb::finish_message_buffer(fbb, root);
}

fn glove_body(
    fbb: &mut FlatBufferBuilder<'_>,
    frame: &GloveFrame,
    side: Side,
) -> WIPOffset<flatbuffers::UnionWIPOffset> {
    let (data_type, data) = match &frame.data {
        GloveData::Inertial { hand, phalanges } => {
            let mut present = 0u16;
            let mut imus = Vec::with_capacity(N_JOINTS_HAND);
            for (i, slot) in phalanges.iter().flatten().enumerate() {
                match slot {
                    Some(s) => {
                        present |= 1 << i;
                        imus.push(imu(s));
                    }
                    None => imus.push(imu(&ImuSample::default())),
                }
            }
            let phalanges = Some(fbb.create_vector(&imus));
            let hand_imu = hand.as_ref().map(imu);
            let args = fb::InertialDataArgs { hand: hand_imu.as_ref(), phalanges, phalanx_present: present };
            (fb::GloveData::InertialData, fb::InertialData::create(fbb, &args).as_union_value())
        }
        GloveData::Bend { readings } => {
            let readings = Some(fbb.create_vector(readings));
            (fb::GloveData::BendData, fb::BendData::create(fbb, &fb::BendDataArgs { readings }).as_union_value())
        }
        GloveData::Fingertips { tips } => {
            let v: Vec<fb::Vec3> = tips.iter().map(v3).collect();
            let tips = Some(fbb.create_vector(&v));
            (
                fb::GloveData::FingertipsData,
                fb::FingertipsData::create(fbb, &fb::FingertipsDataArgs { tips }).as_union_value(),
            )
        }
        GloveData::Joints { angles } => {
            let flat: Vec<f64> = angles.iter().flatten().copied().collect();
            let angles = Some(fbb.create_vector(&flat));
            (fb::GloveData::JointsData, fb::JointsData::create(fbb, &fb::JointsDataArgs { angles }).as_union_value())
        }
    };
    let hand = match side {
        Side::Left => fb::Hand::Left,
        Side::Right => fb::Hand::Right,
    };
    let args = fb::GloveFrameArgs { seq: frame.seq, t: frame.t, hand, data_type, data: Some(data) };
    fb::GloveFrame::create(fbb, &args).as_union_value()
}

/// Verifies a payload and returns the root table, without converting the body.
pub fn verify(bytes: &[u8]) -> Result<fb::Message<'_>, WireError> {
    if bytes.len() < 8 || bytes.len() > MAX_PAYLOAD {
        return Err(WireError::Size { len: bytes.len() });
    }
    if !fb::message_buffer_has_identifier(bytes) {
        return Err(WireError::Identifier { found: String::from_utf8_lossy(&bytes[4..8]).into_owned() });
    }
    let opts = flatbuffers::VerifierOptions {
        max_depth: 16,
        max_tables: 256,
        max_apparent_size: MAX_PAYLOAD,
        ..Default::default()
    };
    let msg = fb::root_as_message_with_opts(&opts, bytes)?;
    if msg.version() != fb::WireVersion::Current {
        return Err(WireError::Version { found: msg.version().0 });
    }
    Ok(msg)
}

/// Verifies and converts a payload.
pub fn decode(bytes: &[u8]) -> Result<Message, WireError> {
    let msg = verify(bytes)?;
    let body = match msg.body_type() {
        fb::Body::GloveFrame => decode_glove(msg.body_as_glove_frame().ok_or(WireError::Missing { field: "body" })?)?,
        fb::Body::TrackerPose => {
            let p = msg.body_as_tracker_pose().ok_or(WireError::Missing { field: "body" })?;
            let pos = p.position().ok_or(WireError::Missing { field: "TrackerPose.position" })?;
            let q = p.orientation().ok_or(WireError::Missing { field: "TrackerPose.orientation" })?;
            let pose = TrackerPose {
                seq: p.seq(),
                t: p.t(),
                position: [pos.x(), pos.y(), pos.z()],
                orientation: [q.w(), q.x(), q.y(), q.z()],
            };
            finite("TrackerPose", pose.position.iter().chain(&pose.orientation).chain([&pose.t]))?;
            Body::Pose(pose)
        }
        fb::Body::JointCommand => {
            let c = msg.body_as_joint_command().ok_or(WireError::Missing { field: "body" })?;
            let positions = doubles("JointCommand.positions", c.positions(), None)?;
            let n = Some(positions.len());
            Body::Command(Command {
                seq: c.seq(),
                t: finite_scalar("JointCommand.t", c.t())?,
                velocities: doubles("JointCommand.velocities", c.velocities(), n)?,
                accelerations: doubles("JointCommand.accelerations", c.accelerations(), n)?,
                positions,
                state: state_from_fb(c.state()),
                glove_seq: c.glove_seq(),
                glove_sent_ns: c.glove_sent_ns(),
            })
        }
        fb::Body::TrajectoryChunk => {
            let c = msg.body_as_trajectory_chunk().ok_or(WireError::Missing { field: "body" })?;
            let positions = doubles("TrajectoryChunk.positions", c.positions(), None)?;
            let n_joints = c.n_joints() as usize;
            if n_joints == 0 {
                return Err(WireError::Missing { field: "TrajectoryChunk.n_joints" });
            }
            if positions.len() % n_joints != 0 {
                let len = positions.len();
                return Err(WireError::Length {
                    field: "TrajectoryChunk.positions",
                    len,
                    expected: len - len % n_joints,
                });
            }
            let n = Some(positions.len());
            Body::Trajectory(Trajectory {
                seq: c.seq(),
                t0: finite_scalar("TrajectoryChunk.t0", c.t0())?,
                dt: finite_scalar("TrajectoryChunk.dt", c.dt())?,
                n_joints: c.n_joints(),
                velocities: doubles("TrajectoryChunk.velocities", c.velocities(), n)?,
                accelerations: doubles("TrajectoryChunk.accelerations", c.accelerations(), n)?,
                positions,
            })
        }
        fb::Body::JointState => {
            let s = msg.body_as_joint_state().ok_or(WireError::Missing { field: "body" })?;
            let positions = doubles("JointState.positions", s.positions(), None)?;
            let n = Some(positions.len());
            Body::State(RobotState {
                seq: s.seq(),
                t: finite_scalar("JointState.t", s.t())?,
                velocities: doubles("JointState.velocities", s.velocities(), n)?,
                positions,
                commands: s.commands(),
                limit_violations: s.limit_violations(),
                glove_received: glove_received(&s)?,
            })
        }
        fb::Body::Status => {
            let s = msg.body_as_status().ok_or(WireError::Missing { field: "body" })?;
            Body::Status(StatusReport {
                seq: s.seq(),
                t: s.t(),
                node: s.node().unwrap_or_default().to_owned(),
                state: state_from_fb(s.state()),
                message: s.message().unwrap_or_default().to_owned(),
                counters: Counters {
                    glove_frames: s.glove_frames(),
                    poses: s.poses(),
                    commands: s.commands(),
                    glove_gaps: s.glove_gaps(),
                    bad_messages: s.bad_messages(),
                    stale_events: s.stale_events(),
                    rejected: s.rejected(),
                    missed_periods: s.missed_periods(),
                },
                engage: engage_from_fb(s.engage()),
                latency: s.latency().map(latency_from).transpose()?.unwrap_or_default(),
                manipulability: Some(s.manipulability()).filter(|m| m.is_finite()),
                min_manipulability: Some(s.min_manipulability()).filter(|m| m.is_finite()),
            })
        }
        fb::Body::Calibration => {
            let c = msg.body_as_calibration().ok_or(WireError::Missing { field: "body" })?;
            let mut bend = Vec::new();
            for poly in c.bend().into_iter().flatten() {
                bend.push(doubles("BendCalibration.coefficients", poly.coefficients(), None)?);
            }
            Body::Calibration(Calibration {
                seq: c.seq(),
                hand_length: finite_scalar("Calibration.hand_length", c.hand_length())?,
                bend,
            })
        }
        fb::Body::Engage => {
            let e = msg.body_as_engage().ok_or(WireError::Missing { field: "body" })?;
            Body::Engage(EngageInput { seq: e.seq(), t: finite_scalar("Engage.t", e.t())?, engaged: e.engaged() })
        }
        fb::Body::StopRequest => {
            let r = msg.body_as_stop_request().ok_or(WireError::Missing { field: "body" })?;
            Body::Stop(StopRequest { seq: r.seq(), reset: r.reset(), by: r.by().unwrap_or_default().to_owned() })
        }
        _ => return Err(WireError::Missing { field: "body" }),
    };
    Ok(Message { sent_ns: msg.sent_ns(), body })
}

fn stage_to_fb(s: &StageLatency) -> fb::StageLatency {
    fb::StageLatency::new(s.n, s.p50_us, s.p99_us)
}

fn latency_table<'b>(fbb: &mut FlatBufferBuilder<'b>, l: &LatencyReport) -> WIPOffset<fb::Latency<'b>> {
    let stages =
        [l.received, l.fused, l.planned, l.command_put, l.robot_received, l.in_bridge].map(|s| stage_to_fb(&s));
    let [received, fused, planned, command_put, robot_received, in_bridge] = &stages;
    fb::Latency::create(
        fbb,
        &fb::LatencyArgs {
            window: l.window,
            received: Some(received),
            fused: Some(fused),
            planned: Some(planned),
            command_put: Some(command_put),
            robot_received: Some(robot_received),
            in_bridge: Some(in_bridge),
            untrusted_sent: l.untrusted_sent,
        },
    )
}

fn stage_from(field: &'static str, s: Option<&fb::StageLatency>) -> Result<StageLatency, WireError> {
    let Some(s) = s else { return Ok(StageLatency::default()) };
    Ok(StageLatency { n: s.n(), p50_us: finite_scalar(field, s.p50_us())?, p99_us: finite_scalar(field, s.p99_us())? })
}

fn latency_from(l: fb::Latency<'_>) -> Result<LatencyReport, WireError> {
    Ok(LatencyReport {
        window: l.window(),
        received: stage_from("Latency.received", l.received())?,
        fused: stage_from("Latency.fused", l.fused())?,
        planned: stage_from("Latency.planned", l.planned())?,
        command_put: stage_from("Latency.command_put", l.command_put())?,
        robot_received: stage_from("Latency.robot_received", l.robot_received())?,
        in_bridge: stage_from("Latency.in_bridge", l.in_bridge())?,
        untrusted_sent: l.untrusted_sent(),
    })
}

fn glove_received(s: &fb::JointState<'_>) -> Result<Vec<(u64, u64)>, WireError> {
    let seqs = s.glove_seqs().map(|v| v.iter().collect::<Vec<u64>>()).unwrap_or_default();
    let received = s.glove_received_ns().map(|v| v.iter().collect::<Vec<u64>>()).unwrap_or_default();
    length("JointState.glove_received_ns", received.len(), seqs.len())?;
    Ok(seqs.into_iter().zip(received).collect())
}

/// Verifies and converts a payload that must hold a body of `kind`.
pub fn decode_kind(bytes: &[u8], kind: Kind) -> Result<Message, WireError> {
    let msg = decode(bytes)?;
    if msg.body.kind() != kind {
        return Err(WireError::WrongKind { expected: kind.name(), found: msg.body.kind().name() });
    }
    Ok(msg)
}

fn finite<'a>(field: &'static str, values: impl IntoIterator<Item = &'a f64>) -> Result<(), WireError> {
    if values.into_iter().all(|v| v.is_finite()) { Ok(()) } else { Err(WireError::NotFinite { field }) }
}

fn finite_scalar(field: &'static str, v: f64) -> Result<f64, WireError> {
    if v.is_finite() { Ok(v) } else { Err(WireError::NotFinite { field }) }
}

fn doubles(
    field: &'static str,
    v: Option<flatbuffers::Vector<'_, f64>>,
    expected: Option<usize>,
) -> Result<Vec<f64>, WireError> {
    let v: Vec<f64> = v.map(|v| v.iter().collect()).unwrap_or_default();
    if let Some(expected) = expected
        && v.len() != expected
    {
        return Err(WireError::Length { field, len: v.len(), expected });
    }
    finite(field, &v)?;
    Ok(v)
}

fn length(field: &'static str, len: usize, expected: usize) -> Result<(), WireError> {
    if len == expected { Ok(()) } else { Err(WireError::Length { field, len, expected }) }
}

fn imu_from(s: &fb::Imu) -> ImuSample {
    let a = |v: &fb::Vec3| [v.x(), v.y(), v.z()];
    ImuSample { gyr: a(s.gyr()), acc: a(s.acc()), mag: a(s.mag()) }
}

fn decode_glove(g: fb::GloveFrame<'_>) -> Result<Body, WireError> {
    let side = if g.hand() == fb::Hand::Left { Side::Left } else { Side::Right };
    let t = finite_scalar("GloveFrame.t", g.t())?;
    let data = match g.data_type() {
        fb::GloveData::InertialData => {
            let d = g.data_as_inertial_data().ok_or(WireError::Missing { field: "GloveFrame.data" })?;
            let imus = d.phalanges().ok_or(WireError::Missing { field: "InertialData.phalanges" })?;
            length("InertialData.phalanges", imus.len(), N_JOINTS_HAND)?;
            let mut phalanges = [[None; N_PHALANGES]; N_FINGERS];
            for (i, s) in imus.iter().enumerate() {
                if d.phalanx_present() & (1 << i) != 0 {
                    let s = imu_from(s);
                    finite("InertialData.phalanges", s.gyr.iter().chain(&s.acc).chain(&s.mag))?;
                    phalanges[i / N_PHALANGES][i % N_PHALANGES] = Some(s);
                }
            }
            let hand = d.hand().map(imu_from);
            if let Some(s) = &hand {
                finite("InertialData.hand", s.gyr.iter().chain(&s.acc).chain(&s.mag))?;
            }
            GloveData::Inertial { hand, phalanges }
        }
        fb::GloveData::BendData => {
            let d = g.data_as_bend_data().ok_or(WireError::Missing { field: "GloveFrame.data" })?;
            let r = d.readings().ok_or(WireError::Missing { field: "BendData.readings" })?;
            length("BendData.readings", r.len(), N_FINGERS)?;
            let mut readings = [0; N_FINGERS];
            for (dst, src) in readings.iter_mut().zip(r.iter()) {
                *dst = src;
            }
            GloveData::Bend { readings }
        }
        fb::GloveData::FingertipsData => {
            let d = g.data_as_fingertips_data().ok_or(WireError::Missing { field: "GloveFrame.data" })?;
            let v = d.tips().ok_or(WireError::Missing { field: "FingertipsData.tips" })?;
            length("FingertipsData.tips", v.len(), N_FINGERS)?;
            let mut tips = [[0.0; 3]; N_FINGERS];
            for (dst, src) in tips.iter_mut().zip(v.iter()) {
                *dst = [src.x(), src.y(), src.z()];
            }
            finite("FingertipsData.tips", tips.iter().flatten())?;
            GloveData::Fingertips { tips }
        }
        fb::GloveData::JointsData => {
            let d = g.data_as_joints_data().ok_or(WireError::Missing { field: "GloveFrame.data" })?;
            let v = d.angles().ok_or(WireError::Missing { field: "JointsData.angles" })?;
            length("JointsData.angles", v.len(), N_JOINTS_HAND)?;
            let mut angles = [[0.0; N_PHALANGES]; N_FINGERS];
            for (i, a) in v.iter().enumerate() {
                angles[i / N_PHALANGES][i % N_PHALANGES] = a;
            }
            finite("JointsData.angles", angles.iter().flatten())?;
            GloveData::Joints { angles }
        }
        _ => return Err(WireError::Missing { field: "GloveFrame.data" }),
    };
    Ok(Body::Glove { frame: GloveFrame { seq: g.seq(), t, data }, side })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn imu(i: usize) -> ImuSample {
        let f = i as f64;
        ImuSample { gyr: [f, 0.1, -0.2], acc: [0.0, 0.0, 9.81 + f], mag: [20.0, -f, 40.0] }
    }

    fn samples() -> Vec<Message> {
        let mut phalanges = [[None; N_PHALANGES]; N_FINGERS];
        for (i, slot) in phalanges.iter_mut().flatten().enumerate() {
            if i != 7 {
                *slot = Some(imu(i));
            }
        }
        let bodies = vec![
            Body::Glove {
                frame: GloveFrame { seq: 7, t: 0.25, data: GloveData::Inertial { hand: Some(imu(99)), phalanges } },
                side: Side::Left,
            },
            Body::Glove {
                frame: GloveFrame { seq: 8, t: 0.26, data: GloveData::Inertial { hand: None, phalanges } },
                side: Side::Right,
            },
            Body::Glove {
                frame: GloveFrame { seq: 9, t: 0.5, data: GloveData::Bend { readings: [0, 100, 512, 1023, 2000] } },
                side: Side::Right,
            },
            Body::Glove {
                frame: GloveFrame { seq: 10, t: 0.5, data: GloveData::Fingertips { tips: [[0.01, 0.02, 0.03]; 5] } },
                side: Side::Right,
            },
            Body::Glove {
                frame: GloveFrame { seq: 11, t: 0.5, data: GloveData::Joints { angles: [[0.1, 0.2, 0.3]; 5] } },
                side: Side::Right,
            },
            Body::Pose(TrackerPose { seq: 3, t: 1.0, position: [0.3, -0.1, 0.2], orientation: [1.0, 0.0, 0.0, 0.0] }),
            Body::Command(Command {
                seq: 1,
                t: 0.001,
                positions: vec![0.1, 0.2],
                velocities: vec![0.0, -0.5],
                accelerations: vec![1.0, 2.0],
                state: ControlState::Tracking,
                glove_seq: 9,
                glove_sent_ns: 123,
            }),
            Body::Trajectory(Trajectory {
                seq: 2,
                t0: 0.0,
                dt: 0.001,
                n_joints: 2,
                positions: vec![0.0, 1.0, 2.0, 3.0],
                velocities: vec![0.0; 4],
                accelerations: vec![0.0; 4],
            }),
            Body::State(RobotState {
                seq: 4,
                t: 2.0,
                positions: vec![0.5],
                velocities: vec![0.0],
                commands: 10,
                limit_violations: 0,
                glove_received: vec![(7, 1_765_000_000_000_000_123), (8, 1_765_000_000_001_000_456)],
            }),
            Body::Status(StatusReport {
                seq: 5,
                t: 3.0,
                node: "bridge/a/b=c/d".into(),
                state: ControlState::Stale,
                message: "stale".into(),
                counters: Counters {
                    glove_frames: 1,
                    poses: 2,
                    commands: 3,
                    glove_gaps: 4,
                    bad_messages: 5,
                    stale_events: 6,
                    rejected: 7,
                    missed_periods: 8,
                },
                engage: EngageState::Disengaged,
                latency: LatencyReport {
                    window: 100,
                    received: StageLatency { n: 90, p50_us: 120.0, p99_us: 400.5 },
                    fused: StageLatency { n: 90, p50_us: 180.0, p99_us: 500.0 },
                    planned: StageLatency { n: 90, p50_us: 210.0, p99_us: 600.0 },
                    command_put: StageLatency { n: 90, p50_us: 230.0, p99_us: 650.0 },
                    robot_received: StageLatency { n: 90, p50_us: 330.0, p99_us: 900.0 },
                    in_bridge: StageLatency { n: 100, p50_us: 110.0, p99_us: 250.0 },
                    untrusted_sent: 10,
                },
                manipulability: Some(0.042),
                min_manipulability: Some(1.5e-6),
            }),
            Body::Engage(EngageInput { seq: 7, t: 4.5, engaged: true }),
            Body::Stop(StopRequest { seq: 8, reset: true, by: "safety".into() }),
            Body::Calibration(Calibration {
                seq: 6,
                hand_length: 0.19,
                bend: vec![vec![0.0, 1e-3], vec![0.1, 2e-3, 1e-7]],
            }),
        ];
        bodies.into_iter().enumerate().map(|(i, body)| Message { sent_ns: 1_000 + i as u64, body }).collect()
    }

    #[test]
    fn every_kind_round_trips() {
        for msg in samples() {
            let bytes = encode(&msg);
            assert_eq!(&bytes[4..8], FILE_IDENTIFIER.as_bytes());
            assert_eq!(decode(&bytes).as_ref(), Ok(&msg), "{:?}", msg.body.kind());
            assert_eq!(decode_kind(&bytes, msg.body.kind()).map(|m| m.body.seq()), Ok(msg.body.seq()));
        }
    }

    #[test]
    fn truncated_and_random_payloads_are_errors() {
        let bytes = encode(&samples()[0]);
        for len in 0..bytes.len() {
            assert!(decode(&bytes[..len]).is_err(), "truncated to {len} bytes was accepted");
        }
        // A deterministic pseudo-random stream (xorshift), including buffers that carry our identifier.
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        for round in 0..2000 {
            let len = 8 + (round % 300);
            let mut buf: Vec<u8> = (0..len)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    x as u8
                })
                .collect();
            if round % 2 == 0 {
                buf[4..8].copy_from_slice(FILE_IDENTIFIER.as_bytes());
            }
            // Must not panic; almost all are errors, and anything accepted has been fully checked.
            let _ = decode(&buf);
        }
        assert!(matches!(decode(b"not a flatbuffer at all"), Err(WireError::Identifier { .. })));
    }

    #[test]
    fn wrong_kind_version_and_values_are_refused() {
        let all = samples();
        let cmd = encode(&all[6]);
        assert_eq!(
            decode_kind(&cmd, Kind::Glove).unwrap_err(),
            WireError::WrongKind { expected: "GloveFrame", found: "JointCommand" }
        );
        // Version: rewrite the Message with another version through the generated builder.
        let mut fbb = FlatBufferBuilder::new();
        let root = fb::Message::create(
            &mut fbb,
            &fb::MessageArgs { version: fb::WireVersion(7), sent_ns: 0, body_type: fb::Body::NONE, body: None },
        );
        fb::finish_message_buffer(&mut fbb, root);
        assert_eq!(decode(fbb.finished_data()).unwrap_err(), WireError::Version { found: 7 });
        let mut nan = all[5].clone();
        if let Body::Pose(p) = &mut nan.body {
            p.position[1] = f64::NAN;
        }
        assert_eq!(decode(&encode(&nan)).unwrap_err(), WireError::NotFinite { field: "TrackerPose" });
        let mut short = all[6].clone();
        if let Body::Command(c) = &mut short.body {
            c.velocities.pop();
        }
        assert!(matches!(decode(&encode(&short)), Err(WireError::Length { field: "JointCommand.velocities", .. })));
    }

    #[test]
    fn embedded_schema_is_the_committed_bfbs() {
        assert_eq!(&BFBS[4..8], b"BFBS");
        assert!(FBS.contains("file_identifier \"TGLV\""));
    }
}
