//! The simulated robot as a ROS 2 robot (`teleglove robot --ros2 ...`): it publishes its joint state as
//! `sensor_msgs/msg/JointState` on `/joint_states`, as a ros2_control joint_state_broadcaster does, so that a bridge
//! with `--ros2-joint-states` closes its loop on it with no ROS install.
//!
//! With rmw_zenoh the robot also appears in the ROS 2 graph: a node (default `teleglove_robot`) with one `MP`
//! token, whose GID its attachments carry.

use std::sync::Arc;

use zenoh::{
    Session, Wait,
    qos::{CongestionControl, Priority},
};

use super::{Gid, JointState, Ros2Profile, Ros2Publisher, Ros2SinkError, RosType, graph, msg::Header, msg::Time};

/// What the simulated robot publishes in ROS 2.
#[derive(Debug, Clone, PartialEq)]
pub struct StateOptions {
    /// How the ROS 2 side is reached.
    pub profile: Ros2Profile,
    /// The measured-state topic, e.g. `/joint_states`.
    pub topic: String,
    /// The joints, in the robot's command order (arm, then the finger joints).
    pub names: Vec<String>,
    /// The node the robot appears as (rmw_zenoh).
    pub node: graph::NodeName,
}

impl StateOptions {
    /// `/joint_states` of `names` in `profile`, from node `teleglove_robot`.
    pub fn new(profile: Ros2Profile, names: Vec<String>) -> Self {
        let node = graph::NodeName { name: "teleglove_robot".into(), ..graph::NodeName::default() };
        Self { profile, topic: "/joint_states".into(), names, node }
    }
}

/// The simulated robot's ROS 2 joint-state publisher.
pub struct StatePublisher {
    names: Vec<String>,
    ros: Ros2Publisher,
    publisher: zenoh::pubsub::Publisher<'static>,
    /// The node and the publisher's token (rmw_zenoh), alive with this value.
    _graph: Option<(Arc<graph::Ros2Node>, zenoh::liveliness::LivelinessToken)>,
}

impl std::fmt::Debug for StatePublisher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StatePublisher").field("key", &self.ros.key()).finish_non_exhaustive()
    }
}

impl StatePublisher {
    /// Declares the publisher (and with rmw_zenoh the node and its `MP` token) on `session`.
    pub fn declare(session: &Session, opts: &StateOptions) -> Result<Self, Ros2SinkError> {
        let mut ros = Ros2Publisher::new(
            &opts.profile,
            &opts.topic,
            RosType::JointState,
            Gid::from_parts(&session.zid().to_le_bytes(), 1),
        )?;
        let graph = match graph::declare_node(session, Some(&opts.profile), &opts.node)? {
            Some(node) => {
                let entity = node.declare_entity(
                    session,
                    graph::EntityKind::Publisher,
                    &opts.topic,
                    RosType::JointState,
                    graph::Qos::PUBLISHER,
                )?;
                ros.set_gid(entity.gid);
                Some((node, entity.token))
            }
            None => None,
        };
        // Measured state: the newest wins (Drop), as rmw_zenoh declares a reliable keep-last publisher.
        let publisher = session
            .declare_publisher(ros.key().to_owned())
            .congestion_control(CongestionControl::Drop)
            .priority(Priority::InteractiveHigh)
            .express(true)
            .wait()
            .map_err(Ros2SinkError::Zenoh)?;
        Ok(Self { names: opts.names.clone(), ros, publisher, _graph: graph })
    }

    /// The key expression it puts on.
    pub fn key(&self) -> &str {
        self.ros.key()
    }

    /// Publishes the measured positions `pos` (rad) and velocities `vel` (rad/s) of every joint, stamped `now_ns`
    /// (ns since the Unix epoch). Fails, publishing nothing, on a wrong length or a non-finite value.
    pub fn publish(&mut self, now_ns: i64, pos: &[f64], vel: &[f64]) -> Result<(), Ros2SinkError> {
        let msg = JointState {
            header: Header { stamp: Time::from_nanos(now_ns)?, frame_id: String::new() },
            name: self.names.clone(),
            position: pos.to_vec(),
            velocity: vel.to_vec(),
            effort: vec![],
        };
        if pos.len() != self.names.len() {
            return Err(super::Ros2Error::LengthMismatch {
                field: "position",
                len: pos.len(),
                expected: self.names.len(),
            }
            .into());
        }
        let sample = self.ros.sample(msg.to_cdr()?, now_ns);
        let put = self.publisher.put(sample.payload);
        match sample.attachment {
            Some(a) => put.attachment(a.to_vec()).wait(),
            None => put.wait(),
        }
        .map_err(Ros2SinkError::Zenoh)
    }
}
