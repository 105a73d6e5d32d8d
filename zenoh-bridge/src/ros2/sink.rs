//! Publishing the ROS 2 profile on a Zenoh session: one Zenoh publisher per ROS 2 topic.

use std::sync::Arc;

use zenoh::{
    Session, Wait,
    qos::{CongestionControl, Priority},
};

use super::{Ros2Error, Ros2Output, Ros2Profile, Ros2Topics, RosType, graph};

/// Why the ROS 2 sink could not publish.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Ros2SinkError {
    #[error(transparent)]
    Encode(#[from] Ros2Error),
    #[error("zenoh: {0}")]
    Zenoh(#[source] zenoh::Error),
}

/// Joint commands of one robot published as ROS 2 `JointState` and `JointTrajectory` messages.
pub struct Ros2Sink {
    output: Ros2Output,
    publishers: [zenoh::pubsub::Publisher<'static>; 2],
    /// The node in the ROS 2 graph and its publishers' liveliness tokens (rmw_zenoh only), alive with the sink.
    _graph: Option<(Arc<graph::Ros2Node>, Vec<zenoh::liveliness::LivelinessToken>)>,
}

impl std::fmt::Debug for Ros2Sink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let keys = self.output.publishers().map(|p| p.key().to_owned());
        f.debug_struct("Ros2Sink").field("keys", &keys).finish_non_exhaustive()
    }
}

impl Ros2Sink {
    /// Declares the two publishers of `profile` on `session` (latest value wins under congestion, as rmw_zenoh
    /// does for keep-last); the publishers' GIDs derive from the session's id. With `node` (rmw_zenoh), each
    /// publisher is also declared in the ROS 2 graph as that node's.
    pub fn new(
        session: &Session,
        profile: &Ros2Profile,
        topics: &Ros2Topics,
        joint_names: Vec<String>,
        time_from_start_s: f64,
        node: Option<&Arc<graph::Ros2Node>>,
    ) -> Result<Self, Ros2SinkError> {
        let zid = session.zid().to_le_bytes();
        let output = Ros2Output::new(profile, topics, joint_names, zid, time_from_start_s)?;
        let declare = |key: &str| {
            session
                .declare_publisher(key.to_owned())
                .congestion_control(CongestionControl::Drop)
                .priority(Priority::RealTime)
                .express(true)
                .wait()
                .map_err(Ros2SinkError::Zenoh)
        };
        let [state, traj] = output.publishers().map(|p| p.key().to_owned());
        let publishers = [declare(&state)?, declare(&traj)?];
        let graph = match node {
            Some(node) if profile.needs_attachment() => {
                let topics =
                    [(&topics.joint_state, RosType::JointState), (&topics.joint_trajectory, RosType::JointTrajectory)];
                let mut tokens = Vec::new();
                for (topic, ty) in topics {
                    let (key, token) =
                        node.declare_entity(session, graph::EntityKind::Publisher, topic, ty, graph::Qos::default())?;
                    tracing::debug!(key, "ROS 2 graph: publisher declared");
                    tokens.push(token);
                }
                Some((node.clone(), tokens))
            }
            _ => None,
        };
        Ok(Self { output, publishers, _graph: graph })
    }

    /// The key expressions published on (JointState, JointTrajectory).
    /// Whether both publishers have a matching subscriber (a ROS 2 robot) on the network right now.
    pub fn matched(&self) -> bool {
        self.publishers.iter().all(|p| p.matching_status().wait().is_ok_and(|m| m.matching()))
    }

    pub fn keys(&self) -> [String; 2] {
        self.output.publishers().map(|p| p.key().to_owned())
    }

    /// Publishes one command at `now_ns` (ns since the Unix epoch): positions (rad), velocities (rad/s) and
    /// accelerations (rad/s²), one per joint. Nothing is published when a value is not finite or a length is
    /// wrong.
    pub fn publish(&mut self, now_ns: i64, pos: &[f64], vel: &[f64], acc: &[f64]) -> Result<(), Ros2SinkError> {
        let samples = self.output.samples(now_ns, pos, vel, acc)?;
        for (publisher, sample) in self.publishers.iter().zip(samples) {
            let put = publisher.put(sample.payload);
            match sample.attachment {
                Some(a) => put.attachment(a.to_vec()).wait(),
                None => put.wait(),
            }
            .map_err(Ros2SinkError::Zenoh)?;
        }
        Ok(())
    }
}

/// The ROS 2 output of one bridge pair: a [`Ros2Sink`] and a rate-limited log of its failures, so that a ROS 2
/// problem never stops the control loop (the FlatBuffers command has already left when this publishes).
pub struct PairSink {
    sink: Ros2Sink,
    log: crate::stats::RateLimited,
    failures: u64,
}

impl std::fmt::Debug for PairSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PairSink").field("sink", &self.sink).field("failures", &self.failures).finish()
    }
}

impl PairSink {
    /// The sink of `pair` with `joint_names`, its trajectory points due one control period (`period_s`, s) after
    /// receipt. With one pair the default topics are used; with several (`shared`), each robot's topics are put
    /// under the namespace `/<robot>/<arm>` (non-name characters replaced by `_`).
    pub fn new(
        session: &Session,
        profile: &Ros2Profile,
        pair: &crate::keys::Pair,
        shared: bool,
        joint_names: Vec<String>,
        period_s: f64,
        node: Option<&Arc<graph::Ros2Node>>,
    ) -> Result<Self, crate::Error> {
        let topics =
            if shared { Ros2Topics::under(&[&pair.robot.robot, &pair.robot.arm]) } else { Ros2Topics::default() };
        let sink = Ros2Sink::new(session, profile, &topics, joint_names, period_s, node)
            .map_err(|source| crate::Error::Ros2 { pair: pair.to_string(), source })?;
        for key in sink.keys() {
            tracing::info!(%pair, key, "ROS 2 output");
        }
        Ok(Self { sink, log: crate::stats::RateLimited::new(std::time::Duration::from_secs(1)), failures: 0 })
    }

    /// The key expressions published on (JointState, JointTrajectory).
    pub fn keys(&self) -> [String; 2] {
        self.sink.keys()
    }

    /// Publishes one control period's command (positions rad, velocities rad/s, accelerations rad/s²); a failure
    /// is counted and logged at most once a second.
    pub fn publish(&mut self, pos: &[f64], vel: &[f64], acc: &[f64]) {
        let now_ns = i64::try_from(crate::wire::now_ns()).unwrap_or(i64::MAX);
        if let Err(e) = self.sink.publish(now_ns, pos, vel, acc) {
            self.failures += 1;
            self.log.log(|held| tracing::warn!(held_back = held, "ROS 2 output failed: {e}"));
        }
    }

    /// How many commands could not be published.
    pub fn failures(&self) -> u64 {
        self.failures
    }
}
