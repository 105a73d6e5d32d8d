//! Publishing the ROS 2 profile on a Zenoh session: one Zenoh publisher per ROS 2 topic.

use zenoh::{
    Session, Wait,
    qos::{CongestionControl, Priority},
};

use super::{Ros2Error, Ros2Output, Ros2Profile, Ros2Topics};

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
}

impl std::fmt::Debug for Ros2Sink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let keys = self.output.publishers().map(|p| p.key().to_owned());
        f.debug_struct("Ros2Sink").field("keys", &keys).finish_non_exhaustive()
    }
}

impl Ros2Sink {
    /// Declares the two publishers of `profile` on `session` (express, latest value wins, as rmw_zenoh's
    /// best-effort default); the publishers' GIDs derive from the session's id.
    pub fn new(
        session: &Session,
        profile: &Ros2Profile,
        topics: &Ros2Topics,
        joint_names: Vec<String>,
        time_from_start_s: f64,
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
        Ok(Self { output, publishers })
    }

    /// The key expressions published on (JointState, JointTrajectory).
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
