//! The ROS 2 output profile: joint commands as ROS 2 messages that a ROS 2 robot receives with no bridge code of
//! its own.
//!
//! - [`msg`]: `sensor_msgs/msg/JointState` and `trajectory_msgs/msg/JointTrajectory` (with `std_msgs/msg/Header`,
//!   `builtin_interfaces/msg/{Time,Duration}`), written by hand in plain CDR ([`cdr`]); no ROS install needed.
//! - [`keys`]: the key expressions of the two profiles, [`Ros2Profile::RmwZenoh`] (ROS 2 nodes running rmw_zenoh:
//!   domain, topic, DDS type name and Jazzy RIHS01 type hash in the key, plus the 33-byte [`attachment`]) and
//!   [`Ros2Profile::Ros2Dds`] (DDS nodes behind zenoh-plugin-ros2dds / zenoh-bridge-ros2dds: plain topic keys).
//! - [`Ros2Publisher`] and [`Ros2Output`]: pure encoding of what to put (key, payload, attachment); the Zenoh node
//!   only does the `put`.
//!
//! ```
//! use teleglove_zenoh_bridge::ros2::{Distro, Ros2Output, Ros2Profile, Ros2Topics};
//! let profile = Ros2Profile::RmwZenoh { domain_id: 0, distro: Distro::Jazzy };
//! let names = vec!["j1".to_string(), "j2".to_string()];
//! let mut out = Ros2Output::new(&profile, &Ros2Topics::default(), names, [7; 16], 0.01).unwrap();
//! let [state, traj] = out.samples(1_000_000_000, &[0.5, -1.0], &[0.0, 0.0], &[0.0, 0.0]).unwrap();
//! assert!(state.key.starts_with("0/joint_commands/sensor_msgs::msg::dds_::JointState_/RIHS01_a13e"));
//! assert_eq!(traj.attachment.unwrap().len(), 33);
//! ```

pub mod attachment;
pub mod cdr;
pub mod graph;
pub mod keys;
pub mod msg;
pub mod sink;

#[cfg(test)]
mod tests;

pub use attachment::{ATTACHMENT_LEN, Attachment, Gid};
pub use graph::{NodeIdentity, Qos, Ros2Node};
pub use keys::{Distro, RosType, qualify, rmw_zenoh_key, ros2dds_key};
pub use msg::{
    Duration, Header, JointState, JointTrajectory, JointTrajectoryPoint, Time, encode_joint_state,
    encode_joint_trajectory,
};
pub use sink::{PairSink, Ros2Sink, Ros2SinkError};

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

/// The ROS 2 topics teleglove publishes joint commands on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ros2Topics {
    /// `sensor_msgs/msg/JointState` commands (e.g. for a position-controller bridge or a simulator).
    pub joint_state: String,
    /// `trajectory_msgs/msg/JointTrajectory` commands, e.g. ros2_control's `/<controller>/joint_trajectory`.
    pub joint_trajectory: String,
}

impl Default for Ros2Topics {
    fn default() -> Self {
        Self { joint_state: "/joint_commands".into(), joint_trajectory: "/arm_controller/joint_trajectory".into() }
    }
}

impl Ros2Topics {
    /// The default topics under the namespace made of `chunks` (e.g. robot and arm names), each turned into a
    /// ROS 2 name token: characters other than ASCII letters, digits and `_` become `_`, and a token starting with
    /// a digit gets a leading `_`. `under(&["paper", "arm"])` gives `/paper/arm/joint_commands`.
    pub fn under(chunks: &[&str]) -> Self {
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
        let d = Self::default();
        Self { joint_state: format!("{ns}{}", d.joint_state), joint_trajectory: format!("{ns}{}", d.joint_trajectory) }
    }
}

/// Joint commands of one robot, as the two ROS 2 messages of the profile.
#[derive(Debug, Clone)]
pub struct Ros2Output {
    joint_names: Vec<String>,
    time_from_start: Duration,
    joint_state: Ros2Publisher,
    joint_trajectory: Ros2Publisher,
}

impl Ros2Output {
    /// The output of joints `joint_names` on `topics`; `session_id` seeds the publishers' GIDs (pass the Zenoh
    /// session id's bytes); each trajectory point is to be reached `time_from_start_s` (s, one control period
    /// or a little more) after it is received.
    pub fn new(
        profile: &Ros2Profile,
        topics: &Ros2Topics,
        joint_names: Vec<String>,
        session_id: [u8; 16],
        time_from_start_s: f64,
    ) -> Result<Self, Ros2Error> {
        Ok(Self {
            time_from_start: Duration::from_secs_f64(time_from_start_s)?,
            joint_state: Ros2Publisher::new(
                profile,
                &topics.joint_state,
                RosType::JointState,
                Gid::from_parts(&session_id, 1),
            )?,
            joint_trajectory: Ros2Publisher::new(
                profile,
                &topics.joint_trajectory,
                RosType::JointTrajectory,
                Gid::from_parts(&session_id, 2),
            )?,
            joint_names,
        })
    }

    /// The two publishers (JointState, JointTrajectory).
    pub fn publishers(&self) -> [&Ros2Publisher; 2] {
        [&self.joint_state, &self.joint_trajectory]
    }

    /// The samples of one joint command at `now_ns` (ns since the Unix epoch): positions (rad), velocities
    /// (rad/s) and accelerations (rad/s²), one per joint. Fails, publishing nothing, on a wrong length or a
    /// non-finite value.
    pub fn samples(
        &mut self,
        now_ns: i64,
        pos: &[f64],
        vel: &[f64],
        acc: &[f64],
    ) -> Result<[Ros2Sample; 2], Ros2Error> {
        let n = self.joint_names.len();
        for (field, values) in [("position", pos), ("velocity", vel), ("acceleration", acc)] {
            if values.len() != n {
                return Err(Ros2Error::LengthMismatch { field, len: values.len(), expected: n });
            }
        }
        let state = encode_joint_state(&self.joint_names, pos, vel, Time::from_nanos(now_ns)?)?;
        let traj = encode_joint_trajectory(&self.joint_names, pos, vel, acc, self.time_from_start)?;
        Ok([self.joint_state.sample(state, now_ns), self.joint_trajectory.sample(traj, now_ns)])
    }
}
