//! Publishing the ROS 2 profile on a Zenoh session: one Zenoh publisher per ROS 2 topic.

use std::sync::Arc;

use zenoh::{
    Session, Wait,
    qos::{CongestionControl, Priority},
};

use super::{Horizon, PlannedPoint, Ros2Controller, Ros2Error, Ros2Output, Ros2Profile, Ros2Topics, graph};
use crate::bridge::Row;

/// Why the ROS 2 sink could not publish.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Ros2SinkError {
    #[error(transparent)]
    Encode(#[from] Ros2Error),
    #[error("zenoh: {0}")]
    Zenoh(#[source] zenoh::Error),
}

/// Joint commands of one robot published as the profile's ROS 2 messages: one Zenoh publisher per topic.
pub struct Ros2Sink {
    output: Ros2Output,
    publishers: Vec<zenoh::pubsub::Publisher<'static>>,
    /// The node in the ROS 2 graph and its publishers' liveliness tokens (rmw_zenoh only), alive with the sink.
    _graph: Option<(Arc<graph::Ros2Node>, Vec<zenoh::liveliness::LivelinessToken>)>,
}

impl std::fmt::Debug for Ros2Sink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ros2Sink").field("keys", &self.keys()).finish_non_exhaustive()
    }
}

impl Ros2Sink {
    /// Declares the publishers of `output` on `session` (latest value wins under congestion, as rmw_zenoh does
    /// for keep-last). With `node` (rmw_zenoh), each publisher is also declared in the ROS 2 graph as that
    /// node's, on `topics`.
    pub fn new(
        session: &Session,
        profile: &Ros2Profile,
        topics: &Ros2Topics,
        output: Ros2Output,
        node: Option<&Arc<graph::Ros2Node>>,
    ) -> Result<Self, Ros2SinkError> {
        let publishers = output
            .publishers()
            .iter()
            .map(|p| {
                session
                    .declare_publisher(p.key().to_owned())
                    .congestion_control(CongestionControl::Drop)
                    .priority(Priority::RealTime)
                    .express(true)
                    .wait()
                    .map_err(Ros2SinkError::Zenoh)
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mut output = output;
        let graph = match node {
            Some(node) if profile.needs_attachment() => {
                let mut tokens = Vec::new();
                // The output's publishers come in the order of the topics: JointState, the arm's, the hand's.
                for (p, topic) in
                    output.publishers_mut().into_iter().zip([&topics.joint_state, &topics.arm, &topics.hand])
                {
                    let kind = graph::EntityKind::Publisher;
                    let entity = node.declare_entity(session, kind, topic, p.ros_type(), graph::Qos::PUBLISHER)?;
                    tracing::debug!(key = entity.key, "ROS 2 graph: publisher declared");
                    // rmw_zenoh's subscribers know a publisher by the GID of its token.
                    p.set_gid(entity.gid);
                    tokens.push(entity.token);
                }
                Some((node.clone(), tokens))
            }
            _ => None,
        };
        Ok(Self { output, publishers, _graph: graph })
    }

    /// Whether every publisher has a matching subscriber (a ROS 2 robot) on the network right now.
    pub fn matched(&self) -> bool {
        self.publishers.iter().all(|p| p.matching_status().wait().is_ok_and(|m| m.matching()))
    }

    /// The key expressions published on: the commanded JointState, the arm's controller, the hand's if any.
    pub fn keys(&self) -> Vec<String> {
        self.output.publishers().iter().map(|p| p.key().to_owned()).collect()
    }

    /// The messages' encoder.
    pub fn output(&mut self) -> &mut Ros2Output {
        &mut self.output
    }

    /// Puts samples made by [`Ros2Sink::output`] on their publishers.
    pub fn put(&self, samples: Vec<super::Ros2Sample>) -> Result<(), Ros2SinkError> {
        for sample in samples {
            let publisher = self
                .publishers
                .iter()
                .find(|p| p.key_expr().as_str() == sample.key)
                .expect("every sample's key is one of the output's publishers");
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

/// What the bridge sends a ROS 2 robot, beyond the profile: the controllers it runs, the trajectory horizon,
/// the node it appears as, and the closed loop on the robot's measured joint states.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Ros2Options {
    pub controller: Ros2Controller,
    /// The names of the arm's and the hand's controllers in the robot's ros2_control configuration, which name
    /// their topics; `None`: the defaults of `controller` ([`Ros2Controller::default_names`]), as in the shipped
    /// `configs/ros2/` files.
    pub controller_names: Option<[String; 2]>,
    pub horizon: Horizon,
    pub node: graph::NodeName,
    /// The robot's measured `sensor_msgs/msg/JointState` topic (e.g. `/joint_states`): the bridge waits for it,
    /// starts from it and watches it ([`super::feedback::ClosedLoop`]); `None`: open loop.
    pub joint_states: Option<String>,
    /// The closed loop's bounds.
    pub watchdog: super::feedback::Watchdog,
}

/// The ROS 2 output of one bridge pair: a [`Ros2Sink`], the schedule of its trajectory messages, and a
/// rate-limited log of its failures, so that a ROS 2 problem never stops the control loop (the FlatBuffers
/// command has already left when this publishes).
pub struct PairSink {
    sink: Ros2Sink,
    horizon: Horizon,
    period_s: f64,
    /// Control periods until the next trajectory message.
    due_in: u64,
    preview: Row,
    log: crate::stats::RateLimited,
    failures: u64,
}

impl std::fmt::Debug for PairSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PairSink").field("sink", &self.sink).field("failures", &self.failures).finish()
    }
}

impl PairSink {
    /// The sink of `pair`, whose `controller` gives the joints (arm first) and the control period. With one pair
    /// the default topics are used; with several (`shared`), each robot's topics are put under the namespace
    /// `/<robot>/<arm>` (non-name characters replaced by `_`).
    pub fn new(
        session: &Session,
        profile: &Ros2Profile,
        options: &Ros2Options,
        pair: &crate::keys::Pair,
        shared: bool,
        controller: &dyn crate::bridge::Controller,
        node: Option<&Arc<graph::Ros2Node>>,
    ) -> Result<Self, crate::Error> {
        let (joint_names, arm_joints, period_s) =
            (controller.joint_names(), controller.arm_joints(), controller.period_s());
        let err = |source| crate::Error::Ros2 { pair: pair.to_string(), source };
        let topics = match &options.controller_names {
            Some([arm, hand]) => Ros2Topics::for_controllers(options.controller, arm, hand),
            None => Ros2Topics::for_controller(options.controller),
        };
        let topics = if shared { topics.under(&[&pair.robot.robot, &pair.robot.arm]) } else { topics };
        let output =
            Ros2Output::new(profile, &topics, options.controller, joint_names, arm_joints, session.zid().to_le_bytes())
                .map_err(|e| err(e.into()))?;
        let sink = Ros2Sink::new(session, profile, &topics, output, node).map_err(err)?;
        for key in sink.keys() {
            tracing::info!(%pair, key, "ROS 2 output");
        }
        Ok(Self {
            sink,
            horizon: options.horizon,
            period_s,
            due_in: 0,
            preview: Row::default(),
            log: crate::stats::RateLimited::new(std::time::Duration::from_secs(1)),
            failures: 0,
        })
    }

    /// The key expressions published on: the commanded JointState, the arm's controller, the hand's if any.
    pub fn keys(&self) -> Vec<String> {
        self.sink.keys()
    }

    /// Publishes one control period's command `row`; `preview(k, row)` writes the planned row `k` periods
    /// ahead and says whether it keeps the collision margin (`None`: the controller cannot preview, and the
    /// horizon holds `row`). A failure is counted and logged at most once a second.
    pub fn publish(&mut self, row: &Row, preview: &mut dyn FnMut(u64, &mut Row) -> Option<bool>) {
        let now_ns = i64::try_from(crate::wire::now_ns()).unwrap_or(i64::MAX);
        if let Err(e) = self.publish_at(now_ns, row, preview) {
            self.failures += 1;
            self.log.log(|held| tracing::warn!(held_back = held, "ROS 2 output failed: {e}"));
        }
    }

    fn publish_at(
        &mut self,
        now_ns: i64,
        row: &Row,
        preview: &mut dyn FnMut(u64, &mut Row) -> Option<bool>,
    ) -> Result<(), Ros2SinkError> {
        let state = self.sink.output().commanded_state(now_ns, &row.pos, &row.vel)?;
        self.sink.put(vec![state])?;
        match self.sink.output().controller() {
            Ros2Controller::Forward => {
                let samples = self.sink.output().forward(now_ns, &row.pos)?;
                self.sink.put(samples)
            }
            Ros2Controller::Trajectory => {
                if self.due_in > 0 {
                    self.due_in -= 1;
                    return Ok(());
                }
                self.due_in = ((1.0 / self.horizon.rate_hz / self.period_s).round() as u64).max(1) - 1;
                let points = self.horizon_points(row, preview);
                let samples = self.sink.output().trajectory(now_ns, &points)?;
                self.sink.put(samples)
            }
        }
    }

    /// The horizon's points: the planned rows `step_s`, `2·step_s`, ... ahead of `row`, up to the first that does
    /// not keep the collision margin (the robot's controller holds the last point it was sent, so the horizon
    /// ends where the guard has not cleared the plan). At least one point: the next planned row, or `row` itself
    /// (which the guard checked) at rest.
    fn horizon_points(
        &mut self,
        row: &Row,
        preview: &mut dyn FnMut(u64, &mut Row) -> Option<bool>,
    ) -> Vec<PlannedPoint> {
        let mut points = Vec::with_capacity(self.horizon.points);
        for i in 1..=self.horizon.points {
            let after_s = i as f64 * self.horizon.step_s;
            let ahead = ((after_s / self.period_s).round() as u64).max(1);
            self.preview.set(row.t, &row.pos, &row.vel, &row.acc);
            let p = match preview(ahead, &mut self.preview) {
                Some(true) => &self.preview,
                Some(false) => break,
                None => row,
            };
            points.push(PlannedPoint { after_s, pos: p.pos.clone(), vel: p.vel.clone(), acc: p.acc.clone() });
        }
        if points.is_empty() {
            let n = row.pos.len();
            let at_rest = PlannedPoint {
                after_s: self.horizon.step_s,
                pos: row.pos.clone(),
                vel: vec![0.0; n],
                acc: vec![0.0; n],
            };
            points.push(at_rest);
        }
        points
    }

    /// How many commands could not be published.
    pub fn failures(&self) -> u64 {
        self.failures
    }
}
