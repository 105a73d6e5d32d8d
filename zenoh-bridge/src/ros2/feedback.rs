//! The robot's measured joint states, for a closed loop: a ROS 2 `sensor_msgs/msg/JointState` mapped by name onto
//! the pipeline's joints, and a watchdog that says when command and measurement part or the measurements stop.
//!
//! All pure (no Zenoh): the bridge feeds them the decoded messages and its clock. [`ClosedLoop`] puts them together
//! for one pair: it waits for the first measurement (the bridge commands nothing before it and starts its pipeline
//! from it), then judges every command, and trips once when the loop breaks (the bridge then latches the arm's
//! stop and says why in its status).

use super::msg::JointState;

/// Why a measured JointState cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FeedbackError {
    #[error("the measured JointState has {names} names but {positions} positions")]
    Lengths { names: usize, positions: usize },
    #[error("the measured JointState lacks joint {joint:?}")]
    Missing { joint: String },
    #[error("the measured position of {joint:?} is not finite ({value})")]
    NotFinite { joint: String, value: f64 },
}

/// The latest measured positions of the joints the bridge commands, in its order.
#[derive(Debug, Clone)]
pub struct JointStateFeed {
    joints: Vec<String>,
    positions: Vec<f64>,
    /// When the latest message was taken, s (the bridge's clock).
    at_s: Option<f64>,
    refused: u64,
}

impl JointStateFeed {
    /// A feed for `joints` (the bridge's joint names; a robot may measure more joints, never fewer).
    pub fn new(joints: Vec<String>) -> Self {
        let n = joints.len();
        Self { joints, positions: vec![0.0; n], at_s: None, refused: 0 }
    }

    /// Takes a measured JointState received at `now_s` (s). A message that lacks one of the joints, or has a
    /// non-finite position for one, changes nothing and is counted.
    pub fn update(&mut self, msg: &JointState, now_s: f64) -> Result<(), FeedbackError> {
        let result = self.map(msg);
        match result {
            Ok(positions) => {
                self.positions = positions;
                self.at_s = Some(now_s);
                Ok(())
            }
            Err(e) => {
                self.refused += 1;
                Err(e)
            }
        }
    }

    fn map(&self, msg: &JointState) -> Result<Vec<f64>, FeedbackError> {
        if msg.name.len() != msg.position.len() {
            return Err(FeedbackError::Lengths { names: msg.name.len(), positions: msg.position.len() });
        }
        self.joints
            .iter()
            .map(|joint| {
                let i = msg
                    .name
                    .iter()
                    .position(|n| n == joint)
                    .ok_or_else(|| FeedbackError::Missing { joint: joint.clone() })?;
                let value = msg.position[i];
                if value.is_finite() {
                    Ok(value)
                } else {
                    Err(FeedbackError::NotFinite { joint: joint.clone(), value })
                }
            })
            .collect()
    }

    /// The latest measured positions (rad) and their age at `now_s` (s), once a message came.
    pub fn latest(&self, now_s: f64) -> Option<(&[f64], f64)> {
        self.at_s.map(|at| (self.positions.as_slice(), (now_s - at).max(0.0)))
    }

    /// Messages refused so far.
    pub fn refused(&self) -> u64 {
        self.refused
    }
}

/// When the loop is broken: command and measurement further apart than a threshold, or no measurement for too
/// long.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Watchdog {
    /// Largest allowed |commanded − measured| of any joint, rad.
    pub max_divergence_rad: f64,
    /// Longest allowed time without a measurement, s.
    pub max_silence_s: f64,
}

impl Default for Watchdog {
    /// 0.2 rad, 0.25 s (the glove's stale timeout; 25 periods of a 100 Hz joint_state_broadcaster).
    fn default() -> Self {
        Self { max_divergence_rad: 0.2, max_silence_s: 0.25 }
    }
}

/// The watchdog's verdict on one control period.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Command and measurement agree.
    Following,
    /// No measurement yet: the loop has not started (the bridge waits).
    Waiting,
    /// Joint `joint` (index in the bridge's order) is `error_rad` from its command.
    Diverged { joint: usize, error_rad: f64 },
    /// The latest measurement is `age_s` old.
    Silent { age_s: f64 },
}

impl Verdict {
    /// Whether the arm must be stopped.
    pub fn must_stop(&self) -> bool {
        matches!(self, Verdict::Diverged { .. } | Verdict::Silent { .. })
    }
}

impl Watchdog {
    /// Judges the commanded positions (rad) against the feed at `now_s` (s).
    pub fn judge(&self, commanded: &[f64], feed: &JointStateFeed, now_s: f64) -> Verdict {
        let Some((measured, age_s)) = feed.latest(now_s) else {
            return Verdict::Waiting;
        };
        if age_s > self.max_silence_s {
            return Verdict::Silent { age_s };
        }
        let worst = commanded.iter().zip(measured).map(|(c, m)| (c - m).abs()).enumerate().fold(
            None,
            |best: Option<(usize, f64)>, (j, e)| match best {
                Some((_, b)) if b >= e => best,
                _ => Some((j, e)),
            },
        );
        match worst {
            Some((joint, error_rad)) if error_rad > self.max_divergence_rad => Verdict::Diverged { joint, error_rad },
            _ => Verdict::Following,
        }
    }
}

/// Where the closed loop of one pair stands.
#[derive(Debug, Clone, PartialEq)]
pub enum LoopPhase {
    /// No usable measurement yet: the bridge commands nothing.
    Waiting,
    /// Started from the first measurement; every command is judged.
    Following,
    /// The loop broke (the verdict says how); the arm's stop is latched.
    Tripped(Verdict),
}

/// The closed loop of one bridge pair on the robot's measured joint states.
#[derive(Debug, Clone)]
pub struct ClosedLoop {
    topic: String,
    feed: JointStateFeed,
    watchdog: Watchdog,
    phase: LoopPhase,
}

impl ClosedLoop {
    /// The loop on the measured JointState of `topic` (for messages) for `joints` (the bridge's joint names, in
    /// command order), judged by `watchdog`.
    pub fn new(topic: &str, joints: Vec<String>, watchdog: Watchdog) -> Self {
        Self { topic: topic.to_owned(), feed: JointStateFeed::new(joints), watchdog, phase: LoopPhase::Waiting }
    }

    /// The measured topic.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// The watchdog's bounds.
    pub fn watchdog(&self) -> Watchdog {
        self.watchdog
    }

    /// Where the loop stands.
    pub fn phase(&self) -> &LoopPhase {
        &self.phase
    }

    /// The measurement feed (latest positions, refused messages).
    pub fn feed(&self) -> &JointStateFeed {
        &self.feed
    }

    /// Takes a measured JointState received at `now_s` (s). The first usable one starts the loop: it returns the
    /// measured positions (rad, in the bridge's joint order) to start the pipeline from.
    pub fn on_state(&mut self, msg: &JointState, now_s: f64) -> Result<Option<Vec<f64>>, FeedbackError> {
        self.feed.update(msg, now_s)?;
        if self.phase != LoopPhase::Waiting {
            return Ok(None);
        }
        self.phase = LoopPhase::Following;
        Ok(self.feed.latest(now_s).map(|(q, _)| q.to_vec()))
    }

    /// Judges the commanded positions (rad) at `now_s` (s); returns the verdict the first time the loop breaks
    /// (later calls return `None`: the loop stays tripped).
    pub fn check(&mut self, commanded: &[f64], now_s: f64) -> Option<Verdict> {
        if self.phase != LoopPhase::Following {
            return None;
        }
        let verdict = self.watchdog.judge(commanded, &self.feed, now_s);
        if !verdict.must_stop() {
            return None;
        }
        self.phase = LoopPhase::Tripped(verdict.clone());
        Some(verdict)
    }

    /// After a reset of the latched stop: a tripped loop is judged again (a loop still broken trips again at the
    /// next command). Returns whether it was tripped.
    pub fn rearm(&mut self) -> bool {
        let tripped = matches!(self.phase, LoopPhase::Tripped(_));
        if tripped {
            self.phase = LoopPhase::Following;
        }
        tripped
    }

    /// What the status says of `verdict`, with the bound it broke; `names` are the bridge's joint names.
    pub fn describe(&self, verdict: &Verdict, names: &[String]) -> String {
        let w = self.watchdog;
        match verdict {
            Verdict::Diverged { joint, error_rad } => format!(
                "ROS 2 watchdog: {} measured {error_rad:.3} rad from its command on {} (bound {} rad): latched stop",
                names.get(*joint).map_or("a joint", String::as_str),
                self.topic,
                w.max_divergence_rad
            ),
            Verdict::Silent { age_s } => format!(
                "ROS 2 watchdog: no joint state on {} for {:.0} ms (bound {:.0} ms): latched stop",
                self.topic,
                age_s * 1e3,
                w.max_silence_s * 1e3
            ),
            Verdict::Waiting => format!("waiting for the robot's joint states on {}", self.topic),
            Verdict::Following => format!("following the robot's joint states on {}", self.topic),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(names: &[&str], positions: &[f64]) -> JointState {
        JointState {
            name: names.iter().map(|s| s.to_string()).collect(),
            position: positions.to_vec(),
            ..Default::default()
        }
    }

    #[test]
    fn measurements_are_mapped_by_name_and_bad_ones_change_nothing() {
        let mut feed = JointStateFeed::new(vec!["a".into(), "b".into()]);
        assert_eq!(feed.latest(0.0), None);
        // The robot's order, with a joint the bridge does not command.
        feed.update(&state(&["gripper", "b", "a"], &[9.0, 0.2, 0.1]), 1.0).unwrap();
        assert_eq!(feed.latest(1.5), Some((&[0.1, 0.2][..], 0.5)));
        let bad = [
            (state(&["a"], &[0.3]), FeedbackError::Missing { joint: "b".into() }),
            (state(&["a", "b"], &[0.3]), FeedbackError::Lengths { names: 2, positions: 1 }),
        ];
        for (msg, want) in bad {
            assert_eq!(feed.update(&msg, 2.0), Err(want));
        }
        let nan = feed.update(&state(&["a", "b"], &[f64::NAN, 0.0]), 2.0).unwrap_err();
        assert!(matches!(nan, FeedbackError::NotFinite { .. }));
        assert_eq!(feed.latest(2.0), Some((&[0.1, 0.2][..], 1.0)), "refused messages change nothing");
        assert_eq!(feed.refused(), 3);
    }

    #[test]
    fn the_watchdog_stops_on_divergence_and_silence_only() {
        let w = Watchdog::default();
        let mut feed = JointStateFeed::new(vec!["a".into(), "b".into()]);
        assert_eq!(w.judge(&[0.0, 0.0], &feed, 0.0), Verdict::Waiting);
        feed.update(&state(&["a", "b"], &[0.0, 0.5]), 0.0).unwrap();
        let cases = [
            ([0.1, 0.45], 0.05, Verdict::Following),
            ([0.0, 0.8], 0.05, Verdict::Diverged { joint: 1, error_rad: 0.30000000000000004 }),
            ([0.0, 0.5], 0.3, Verdict::Silent { age_s: 0.3 }),
        ];
        for (commanded, now, want) in cases {
            let got = w.judge(&commanded, &feed, now);
            assert_eq!(got.must_stop(), want.must_stop(), "{got:?}");
            assert_eq!(got, want);
        }
    }

    #[test]
    fn the_loop_starts_on_the_first_measurement_and_trips_once() {
        let names: Vec<String> = vec!["a".into(), "b".into()];
        let mut l = ClosedLoop::new("/joint_states", names.clone(), Watchdog::default());
        assert_eq!(l.check(&[0.0, 0.0], 0.0), None, "nothing is judged before the first measurement");
        assert_eq!(l.phase(), &LoopPhase::Waiting);
        assert!(l.on_state(&state(&["a"], &[0.3]), 0.0).is_err(), "an unusable message does not start the loop");
        assert_eq!(l.phase(), &LoopPhase::Waiting);
        let start = l.on_state(&state(&["b", "a"], &[-0.7, 0.3]), 0.01).unwrap();
        assert_eq!(start, Some(vec![0.3, -0.7]), "the start is the measurement, in the bridge's order");
        assert_eq!(l.on_state(&state(&["a", "b"], &[0.31, -0.7]), 0.02).unwrap(), None, "started once");
        assert_eq!(l.check(&[0.31, -0.6], 0.03), None);
        let tripped = l.check(&[0.31, -0.2], 0.04).expect("0.5 rad apart");
        assert_eq!(tripped, Verdict::Diverged { joint: 1, error_rad: 0.49999999999999994 });
        assert!(l.describe(&tripped, &names).contains("b measured 0.500 rad from its command on /joint_states"));
        assert_eq!(l.check(&[0.31, -0.2], 0.05), None, "tripped once");
        assert!(matches!(l.phase(), LoopPhase::Tripped(Verdict::Diverged { .. })));
        // Silence trips a loop that follows.
        let mut quiet = ClosedLoop::new("/js", names.clone(), Watchdog { max_divergence_rad: 0.2, max_silence_s: 0.1 });
        quiet.on_state(&state(&["a", "b"], &[0.0, 0.0]), 1.0).unwrap();
        assert_eq!(quiet.check(&[0.0, 0.0], 1.09), None, "90 ms is inside the bound");
        let silent = quiet.check(&[0.0, 0.0], 1.15).expect("silent");
        assert!(quiet.describe(&silent, &names).contains("no joint state on /js for 150 ms (bound 100 ms)"));
    }
}
