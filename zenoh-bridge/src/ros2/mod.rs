//! The ROS 2 output profile: joint commands as ROS 2 messages that a ROS 2 robot receives with no bridge code of
//! its own.
//!
//! - [`msg`]: `sensor_msgs/msg/JointState`, `trajectory_msgs/msg/JointTrajectory` and
//!   `std_msgs/msg/Float64MultiArray` (with `std_msgs/msg/Header`, `builtin_interfaces/msg/{Time,Duration}`),
//!   written by hand in plain CDR ([`cdr`]); no ROS install needed.
//! - What ros2_control accepts ([`Ros2Controller`]): a short horizon of the planned trajectory per
//!   joint_trajectory_controller (arm and hand apart), or positions per forward_command_controller.
//! - [`graph`]: the liveliness tokens that put the bridge's node, publishers and subscription in the ROS 2 graph.
//! - [`feedback`]: the closed loop on the robot's measured `sensor_msgs/msg/JointState` (start where the arm
//!   stands, divergence and silence watchdog); [`robot`]: the simulated robot's own JointState publisher.
//! - [`keys`]: the key expressions of the two profiles, [`Ros2Profile::RmwZenoh`] (ROS 2 nodes running rmw_zenoh:
//!   domain, topic, DDS type name and Jazzy RIHS01 type hash in the key, plus the 33-byte [`attachment`]) and
//!   [`Ros2Profile::Ros2Dds`] (DDS nodes behind zenoh-plugin-ros2dds / zenoh-bridge-ros2dds: plain topic keys).
//! - [`Ros2Publisher`] and [`Ros2Output`]: pure encoding of what to put (key, payload, attachment); the Zenoh node
//!   only does the `put`.
//!
//! ```
//! use teleglove_zenoh_bridge::ros2::{Distro, PlannedPoint, Ros2Controller, Ros2Output, Ros2Profile, Ros2Topics};
//! let profile = Ros2Profile::RmwZenoh { domain_id: 0, distro: Distro::Jazzy };
//! let names = vec!["arm_1".to_string(), "arm_2".to_string(), "index_mcp".to_string()];
//! let (c, topics) = (Ros2Controller::Trajectory, Ros2Topics::default());
//! let mut out = Ros2Output::new(&profile, &topics, c, names, 2, [7; 16]).unwrap();
//! let state = out.commanded_state(1_000_000_000, &[0.5, -1.0, 0.2], &[0.0; 3]).unwrap();
//! assert!(state.key.starts_with("0/joint_commands/sensor_msgs::msg::dds_::JointState_/RIHS01_a13e"));
//! let point = PlannedPoint { after_s: 0.005, pos: vec![0.5, -1.0, 0.2], vel: vec![0.0; 3], acc: vec![0.0; 3] };
//! let [arm, hand] = <[_; 2]>::try_from(out.trajectory(1_000_000_000, &[point]).unwrap()).unwrap();
//! assert!(arm.key.starts_with("0/arm_controller/joint_trajectory/"));
//! assert!(hand.key.starts_with("0/hand_controller/joint_trajectory/"));
//! assert_eq!(arm.attachment.unwrap().len(), 33);
//! ```

pub mod attachment;
pub mod cdr;
pub mod feedback;
pub mod graph;
pub mod keys;
pub mod msg;
pub mod robot;
pub mod sink;

#[cfg(test)]
mod tests;

pub use attachment::{ATTACHMENT_LEN, Attachment, Gid};
pub use graph::{NodeIdentity, Qos, Ros2Node};
pub use keys::{Distro, RosType, qualify, rmw_zenoh_key, ros2dds_key};
pub use msg::{
    Duration, Float64MultiArray, Header, JointState, JointTrajectory, JointTrajectoryPoint, Time, encode_joint_state,
    encode_joint_trajectory,
};
pub use sink::{PairSink, Ros2Options, Ros2Sink, Ros2SinkError};

/// Why a ROS 2 message, name or attachment could not be encoded or decoded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Ros2Error {
    #[error("CDR data ends at byte {offset}, {needed} more bytes needed")]
    Truncated { offset: usize, needed: usize },
    #[error("unsupported CDR encapsulation header {header:02x?} (expected plain CDR)")]
    Encapsulation { header: [u8; 4] },
    #[error("CDR length {len} at byte {offset} does not fit the message")]
    BadLength { offset: usize, len: usize },
    #[error("CDR string at byte {offset} is not NUL-terminated UTF-8")]
    BadString { offset: usize },
    #[error("{len} bytes left after the end of the CDR message")]
    TrailingBytes { len: usize },
    #[error("a sequence of {len} elements is too long for CDR")]
    TooLong { len: usize },
    #[error("string {value:?} holds a NUL byte")]
    NulInString { value: String },
    #[error("{field} has {len} values, expected {expected} (one per joint)")]
    LengthMismatch { field: &'static str, len: usize, expected: usize },
    #[error("{field}[{index}] is not finite ({value})")]
    NotFinite { field: &'static str, index: usize, value: f64 },
    #[error("time {seconds} s does not fit a ROS 2 time (i32 seconds)")]
    TimeOutOfRange { seconds: f64 },
    #[error("nanosec field {nanosec} is not below 1e9")]
    BadNanosec { nanosec: u32 },
    #[error("trajectory point times must increase, {seconds} s does not")]
    TimeNotIncreasing { seconds: f64 },
    #[error("{name:?} is not a valid ROS 2 name (tokens of ASCII letters, digits and '_', not starting with a digit)")]
    BadName { name: String },
    #[error("ROS domain id {domain_id} is above 232")]
    BadDomain { domain_id: u32 },
    #[error("unknown ROS 2 distribution {name:?} (expected humble, jazzy, iron, kilted or rolling)")]
    UnknownDistro { name: String },
    #[error("unknown ROS 2 profile {name:?} (expected rmw-zenoh or ros2dds)")]
    UnknownProfile { name: String },
    #[error("unknown ROS 2 controller kind {name:?} (expected trajectory or forward)")]
    UnknownController { name: String },
    #[error("rmw_zenoh attachment of {len} bytes is not the 33-byte layout")]
    BadAttachment { len: usize },
}

/// How the ROS 2 robot is reached through Zenoh.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Ros2Profile {
    /// The robot's ROS 2 nodes run rmw_zenoh (`RMW_IMPLEMENTATION=rmw_zenoh_cpp`); connect to its `rmw_zenohd`.
    RmwZenoh {
        /// `ROS_DOMAIN_ID` of the robot, 0..=232.
        domain_id: u32,
        /// The robot's distribution (decides the type-hash chunk of keys).
        distro: Distro,
    },
    /// The robot runs a DDS RMW behind `zenoh-bridge-ros2dds`; connect to that bridge.
    Ros2Dds {
        /// The bridge's `namespace` setting (`""` for none, else e.g. `/bot1`).
        namespace: String,
    },
}

impl Default for Ros2Profile {
    fn default() -> Self {
        Self::RmwZenoh { domain_id: 0, distro: Distro::Jazzy }
    }
}

impl std::str::FromStr for Ros2Profile {
    type Err = Ros2Error;

    /// Parses `rmw-zenoh` (domain 0, Jazzy) or `ros2dds` (no namespace), the values of `--ros2`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "rmw-zenoh" | "rmw_zenoh" => Ok(Self::default()),
            "ros2dds" => Ok(Self::Ros2Dds { namespace: String::new() }),
            _ => Err(Ros2Error::UnknownProfile { name: s.to_owned() }),
        }
    }
}

impl Ros2Profile {
    /// The key expression of `topic` (a ROS 2 name, absolute or relative to the root) carrying `ty`.
    pub fn key(&self, topic: &str, ty: RosType) -> Result<String, Ros2Error> {
        match self {
            Self::RmwZenoh { domain_id, distro } => rmw_zenoh_key(*domain_id, topic, ty, *distro),
            Self::Ros2Dds { namespace } => ros2dds_key(namespace, topic),
        }
    }

    /// Whether samples need the rmw_zenoh attachment.
    pub fn needs_attachment(&self) -> bool {
        matches!(self, Self::RmwZenoh { .. })
    }
}

/// One thing to put on Zenoh: key expression, CDR payload and, for rmw_zenoh, the attachment.
#[derive(Debug, Clone, PartialEq)]
pub struct Ros2Sample {
    /// The key expression.
    pub key: String,
    /// The CDR bytes, encapsulation header included.
    pub payload: Vec<u8>,
    /// The 33-byte rmw_zenoh attachment, `None` for ros2dds.
    pub attachment: Option<[u8; ATTACHMENT_LEN]>,
}

/// One ROS 2 publisher: its key, its GID and its sequence numbers.
#[derive(Debug, Clone)]
pub struct Ros2Publisher {
    key: String,
    ty: RosType,
    gid: Gid,
    needs_attachment: bool,
    sequence_number: i64,
}

impl Ros2Publisher {
    /// A publisher of `ty` on `topic` in `profile`, with the given GID.
    pub fn new(profile: &Ros2Profile, topic: &str, ty: RosType, gid: Gid) -> Result<Self, Ros2Error> {
        Ok(Self {
            key: profile.key(topic, ty)?,
            ty,
            gid,
            needs_attachment: profile.needs_attachment(),
            sequence_number: 0,
        })
    }

    /// The key expression this publisher puts on.
    pub fn key(&self) -> &str {
        &self.key
    }

    /// The message type.
    pub fn ros_type(&self) -> RosType {
        self.ty
    }

    /// The GID its attachments carry.
    pub fn gid(&self) -> Gid {
        self.gid
    }

    /// Gives the publisher the GID of its graph entity (rmw_zenoh: [`Gid::of_token`] of its liveliness token).
    pub fn set_gid(&mut self, gid: Gid) {
        self.gid = gid;
    }

    /// Wraps a CDR payload into a sample, with the next attachment (sequence number from 1, `now_ns` as source
    /// timestamp in ns since the Unix epoch) when the profile needs one.
    pub fn sample(&mut self, payload: Vec<u8>, now_ns: i64) -> Ros2Sample {
        let attachment = self.needs_attachment.then(|| {
            self.sequence_number += 1;
            Attachment { sequence_number: self.sequence_number, source_timestamp_ns: now_ns, gid: self.gid }.to_bytes()
        });
        Ros2Sample { key: self.key.clone(), payload, attachment }
    }
}

/// What the robot's ros2_control runs for the arm and the hand, which decides what the bridge sends them
/// (`--ros2-controller`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Ros2Controller {
    /// joint_trajectory_controller: a `JointTrajectory` per controller, a short horizon of the planned
    /// jerk-limited trajectory (positions, velocities, accelerations, `time_from_start`), at a set rate.
    #[default]
    Trajectory,
    /// forward_command_controller (a position-streaming controller): a `Float64MultiArray` of positions per
    /// controller, every control period.
    Forward,
}

impl std::str::FromStr for Ros2Controller {
    type Err = Ros2Error;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "trajectory" => Ok(Self::Trajectory),
            "forward" => Ok(Self::Forward),
            _ => Err(Ros2Error::UnknownController { name: s.to_owned() }),
        }
    }
}

impl Ros2Controller {
    /// The message type sent to each controller.
    pub fn ros_type(self) -> RosType {
        match self {
            Self::Trajectory => RosType::JointTrajectory,
            Self::Forward => RosType::Float64MultiArray,
        }
    }

    /// The default controller names (arm, hand), as in the shipped `configs/ros2/` files.
    pub fn default_names(self) -> [&'static str; 2] {
        match self {
            Self::Trajectory => ["arm_controller", "hand_controller"],
            Self::Forward => ["forward_position_controller", "hand_forward_position_controller"],
        }
    }

    /// The topic of controller `name`: `/<name>/joint_trajectory` or `/<name>/commands`.
    pub fn topic(self, name: &str) -> String {
        match self {
            Self::Trajectory => format!("/{name}/joint_trajectory"),
            Self::Forward => format!("/{name}/commands"),
        }
    }
}

/// The ROS 2 topics teleglove publishes joint commands on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ros2Topics {
    /// `sensor_msgs/msg/JointState` of every joint as commanded (for monitors, simulators, recorders).
    pub joint_state: String,
    /// The arm's controller topic (its joints only).
    pub arm: String,
    /// The hand's controller topic (the finger joints only).
    pub hand: String,
}

impl Default for Ros2Topics {
    fn default() -> Self {
        Self::for_controller(Ros2Controller::default())
    }
}

impl Ros2Topics {
    /// `/joint_commands` and the default controllers' topics of `controller`.
    pub fn for_controller(controller: Ros2Controller) -> Self {
        let [arm, hand] = controller.default_names();
        Self::for_controllers(controller, arm, hand)
    }

    /// `/joint_commands` and the topics of the arm's and the hand's controllers of kind `controller`, named
    /// `arm` and `hand` as in the robot's ros2_control configuration (e.g. `joint_trajectory_controller` gives
    /// `/joint_trajectory_controller/joint_trajectory`). The names are checked where the keys are made.
    pub fn for_controllers(controller: Ros2Controller, arm: &str, hand: &str) -> Self {
        Self { joint_state: "/joint_commands".into(), arm: controller.topic(arm), hand: controller.topic(hand) }
    }

    /// These topics under the namespace made of `chunks` (e.g. robot and arm names), each turned into a ROS 2 name
    /// token: characters other than ASCII letters, digits and `_` become `_`, and a token starting with a digit
    /// gets a leading `_`. `Ros2Topics::default().under(&["paper", "arm"])` gives `/paper/arm/joint_commands`.
    pub fn under(&self, chunks: &[&str]) -> Self {
        let ns = namespace_of(chunks);
        Self {
            joint_state: format!("{ns}{}", self.joint_state),
            arm: format!("{ns}{}", self.arm),
            hand: format!("{ns}{}", self.hand),
        }
    }
}

/// The ROS 2 namespace made of `chunks` (e.g. robot and arm names), as [`Ros2Topics::under`] makes it:
/// `namespace_of(&["paper", "arm"])` is `/paper/arm`.
pub fn namespace_of(chunks: &[&str]) -> String {
    let mut ns = String::new();
    for chunk in chunks {
        let mut token: String =
            chunk.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' { c } else { '_' }).collect();
        if token.is_empty() || token.starts_with(|c: char| c.is_ascii_digit()) {
            token.insert(0, '_');
        }
        ns.push('/');
        ns.push_str(&token);
    }
    ns
}

/// The key expression a subscriber of `topic` carrying `ty` listens on in `profile`: rmw_zenoh's key with any
/// type hash (a Humble robot writes `TypeHashNotSupported`, a Jazzy one the RIHS01 hash), or ros2dds's plain key.
pub fn subscription_key(profile: &Ros2Profile, topic: &str, ty: RosType) -> Result<String, Ros2Error> {
    let key = profile.key(topic, ty)?;
    Ok(match profile {
        Ros2Profile::RmwZenoh { .. } => match key.rsplit_once('/') {
            Some((head, _hash)) => format!("{head}/*"),
            None => key,
        },
        Ros2Profile::Ros2Dds { .. } => key,
    })
}

/// How much of the planned trajectory a trajectory controller is sent, and how often.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Horizon {
    /// Points per message.
    pub points: usize,
    /// Time between points, s (the first point is this far ahead).
    pub step_s: f64,
    /// Messages per second, Hz.
    pub rate_hz: f64,
}

impl Default for Horizon {
    /// The next 50 ms as points every 5 ms, 100 times a second.
    fn default() -> Self {
        Self { points: 10, step_s: 0.005, rate_hz: 100.0 }
    }
}

/// One point of the planned trajectory: `after_s` (s) from now, every joint's position (rad), velocity (rad/s) and
/// acceleration (rad/s²), arm then hand.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlannedPoint {
    pub after_s: f64,
    pub pos: Vec<f64>,
    pub vel: Vec<f64>,
    pub acc: Vec<f64>,
}

/// Joint commands of one robot as the profile's ROS 2 messages: the commanded `JointState` of every joint, and
/// the arm's and the hand's controller messages.
#[derive(Debug, Clone)]
pub struct Ros2Output {
    joint_names: Vec<String>,
    arm_joints: usize,
    controller: Ros2Controller,
    joint_state: Ros2Publisher,
    arm: Ros2Publisher,
    /// `None` when the robot has no finger joints.
    hand: Option<Ros2Publisher>,
}

impl Ros2Output {
    /// The output of joints `joint_names` (the first `arm_joints` the arm's, the rest the hand's) on `topics`,
    /// for `controller`; `session_id` seeds the publishers' GIDs (pass the Zenoh session id's bytes).
    pub fn new(
        profile: &Ros2Profile,
        topics: &Ros2Topics,
        controller: Ros2Controller,
        joint_names: Vec<String>,
        arm_joints: usize,
        session_id: [u8; 16],
    ) -> Result<Self, Ros2Error> {
        if arm_joints == 0 || arm_joints > joint_names.len() {
            return Err(Ros2Error::LengthMismatch {
                field: "arm joints",
                len: arm_joints,
                expected: joint_names.len(),
            });
        }
        let ty = controller.ros_type();
        let hand = (arm_joints < joint_names.len())
            .then(|| Ros2Publisher::new(profile, &topics.hand, ty, Gid::from_parts(&session_id, 3)))
            .transpose()?;
        Ok(Self {
            joint_state: Ros2Publisher::new(
                profile,
                &topics.joint_state,
                RosType::JointState,
                Gid::from_parts(&session_id, 1),
            )?,
            arm: Ros2Publisher::new(profile, &topics.arm, ty, Gid::from_parts(&session_id, 2))?,
            hand,
            joint_names,
            arm_joints,
            controller,
        })
    }

    /// The controller kind the output is for.
    pub fn controller(&self) -> Ros2Controller {
        self.controller
    }

    /// The publishers: the commanded JointState, the arm's controller, the hand's controller if any.
    pub fn publishers(&self) -> Vec<&Ros2Publisher> {
        [Some(&self.joint_state), Some(&self.arm), self.hand.as_ref()].into_iter().flatten().collect()
    }

    /// The publishers, as [`Ros2Output::publishers`], to give them their graph GIDs.
    pub fn publishers_mut(&mut self) -> Vec<&mut Ros2Publisher> {
        [Some(&mut self.joint_state), Some(&mut self.arm), self.hand.as_mut()].into_iter().flatten().collect()
    }

    fn check(&self, field: &'static str, values: &[f64]) -> Result<(), Ros2Error> {
        if values.len() != self.joint_names.len() {
            return Err(Ros2Error::LengthMismatch { field, len: values.len(), expected: self.joint_names.len() });
        }
        Ok(())
    }

    /// The commanded `JointState` at `now_ns` (ns since the Unix epoch): positions (rad) and velocities (rad/s)
    /// of every joint. Fails on a wrong length or a non-finite value.
    pub fn commanded_state(&mut self, now_ns: i64, pos: &[f64], vel: &[f64]) -> Result<Ros2Sample, Ros2Error> {
        self.check("position", pos)?;
        self.check("velocity", vel)?;
        let state = encode_joint_state(&self.joint_names, pos, vel, Time::from_nanos(now_ns)?)?;
        Ok(self.joint_state.sample(state, now_ns))
    }

    /// The forward controllers' `Float64MultiArray`s (arm, then hand) of positions `pos` (rad, every joint).
    pub fn forward(&mut self, now_ns: i64, pos: &[f64]) -> Result<Vec<Ros2Sample>, Ros2Error> {
        self.check("position", pos)?;
        let (arm, hand) = pos.split_at(self.arm_joints);
        let msg = |data: &[f64]| Float64MultiArray { data: data.to_vec(), ..Default::default() }.to_cdr();
        let mut out = vec![self.arm.sample(msg(arm)?, now_ns)];
        if let Some(h) = &mut self.hand {
            out.push(h.sample(msg(hand)?, now_ns));
        }
        Ok(out)
    }

    /// The trajectory controllers' `JointTrajectory`s (arm, then hand) through `points` (increasing `after_s`),
    /// stamped zero: ros2_control's joint_trajectory_controller starts such a trajectory on receipt. Fails,
    /// publishing nothing, on a wrong length, a non-finite value or times that do not increase.
    pub fn trajectory(&mut self, now_ns: i64, points: &[PlannedPoint]) -> Result<Vec<Ros2Sample>, Ros2Error> {
        let n = self.arm_joints;
        let part = |range: std::ops::Range<usize>| -> Result<Vec<u8>, Ros2Error> {
            let points = points
                .iter()
                .map(|p| {
                    for (field, v) in [("position", &p.pos), ("velocity", &p.vel), ("acceleration", &p.acc)] {
                        self.check(field, v)?;
                    }
                    Ok(JointTrajectoryPoint {
                        positions: p.pos[range.clone()].to_vec(),
                        velocities: p.vel[range.clone()].to_vec(),
                        accelerations: p.acc[range.clone()].to_vec(),
                        effort: vec![],
                        time_from_start: Duration::from_secs_f64(p.after_s)?,
                    })
                })
                .collect::<Result<Vec<_>, Ros2Error>>()?;
            JointTrajectory { header: Header::default(), joint_names: self.joint_names[range].to_vec(), points }
                .to_cdr()
        };
        let arm = part(0..n)?;
        let hand = self.hand.is_some().then(|| part(n..self.joint_names.len())).transpose()?;
        let mut out = vec![self.arm.sample(arm, now_ns)];
        if let (Some(h), Some(bytes)) = (&mut self.hand, hand) {
            out.push(h.sample(bytes, now_ns));
        }
        Ok(out)
    }
}
