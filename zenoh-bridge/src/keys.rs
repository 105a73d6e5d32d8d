//! The key-expression scheme: every key teleglove uses, built in one place.
//!
//! Data (one FlatBuffers `Message` per sample, see `schema/teleglove.fbs`):
//!
//! | key                                     | body              | publisher        |
//! |-----------------------------------------|-------------------|------------------|
//! | `teleglove/<operator>/<hand>/glove`       | `GloveFrame`      | glove            |
//! | `teleglove/<operator>/<hand>/pose`        | `TrackerPose`     | tracker / glove  |
//! | `teleglove/<operator>/<hand>/calibration` | `Calibration`     | operator station |
//! | `teleglove/<operator>/<hand>/engage`      | `Engage`          | glove / operator station |
//! | `teleglove/<robot>/<arm>/command`         | `JointCommand`    | bridge           |
//! | `teleglove/<robot>/<arm>/trajectory`      | `TrajectoryChunk` | bridge           |
//! | `teleglove/<robot>/<arm>/status`          | `Status`          | bridge (also a queryable) |
//! | `teleglove/<robot>/<arm>/state`           | `JointState`      | robot            |
//! | `teleglove/<robot>/<arm>/stop`            | `StopRequest`     | operator, `safety` (`teleglove stop`) |
//!
//! Queryables: `teleglove/<robot>/<arm>/status` answers the pair's current `Status` (FlatBuffers) and
//! `teleglove/<robot>/<arm>/config` answers the pair's configuration as JSON (joint names, limits, rates).
//!
//! Liveliness tokens: `teleglove/alive/glove/<operator>/<hand>`, `teleglove/alive/robot/<robot>/<arm>`,
//! `teleglove/alive/bridge/<robot>/<arm>` (one per pair) and `teleglove/alive/recorder/<name>`.
//!
//! Several operators and robots share one network because every key carries the operator's or robot's name;
//! names are single key chunks (no `/`, no wildcards, no leading `@`), and `alive` is reserved.

use crate::Error;

/// The root of every key.
pub const ROOT: &str = "teleglove";
/// Everything teleglove publishes (what the recorder subscribes to).
pub const ALL: &str = "teleglove/**";
/// Every liveliness token.
pub const ALL_ALIVE: &str = "teleglove/alive/**";

/// Checks that `name` can be one chunk of a key expression.
pub fn check_name(name: &str) -> Result<(), Error> {
    let reason = if name.is_empty() {
        Some("is empty")
    } else if name.contains(['/', '*', '$', '?', '#']) {
        Some("contains one of / * $ ? #")
    } else if name.starts_with('@') {
        Some("starts with @")
    } else if name == "alive" {
        Some("is reserved for liveliness tokens")
    } else if name.chars().any(char::is_whitespace) {
        Some("contains white space")
    } else {
        None
    };
    match reason {
        Some(reason) => Err(Error::Name { name: name.to_owned(), reason }),
        None => Ok(()),
    }
}

/// One operator's hand: the source of glove frames and tracker poses.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct OperatorHand {
    pub operator: String,
    pub hand: String,
}

impl OperatorHand {
    /// Checks both names.
    pub fn new(operator: &str, hand: &str) -> Result<OperatorHand, Error> {
        check_name(operator)?;
        check_name(hand)?;
        Ok(OperatorHand { operator: operator.to_owned(), hand: hand.to_owned() })
    }
    fn key(&self, leaf: &str) -> String {
        format!("{ROOT}/{}/{}/{leaf}", self.operator, self.hand)
    }
    /// Glove frames.
    pub fn glove(&self) -> String {
        self.key("glove")
    }
    /// Tracker poses.
    pub fn pose(&self) -> String {
        self.key("pose")
    }
    /// The operator's calibration.
    pub fn calibration(&self) -> String {
        self.key("calibration")
    }
    /// The clutch (engage / disengage).
    pub fn engage(&self) -> String {
        self.key("engage")
    }
    /// The glove's liveliness token.
    pub fn alive(&self) -> String {
        format!("{ROOT}/alive/glove/{}/{}", self.operator, self.hand)
    }
}

impl std::fmt::Display for OperatorHand {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.operator, self.hand)
    }
}

impl std::str::FromStr for OperatorHand {
    type Err = Error;
    /// Parses `operator/hand`.
    fn from_str(s: &str) -> Result<OperatorHand, Error> {
        let (a, b) =
            s.split_once('/').ok_or_else(|| Error::Name { name: s.into(), reason: "is not <operator>/<hand>" })?;
        OperatorHand::new(a, b)
    }
}

/// One robot arm (with its hand): the sink of joint commands.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct RobotArm {
    pub robot: String,
    pub arm: String,
}

impl RobotArm {
    /// Checks both names.
    pub fn new(robot: &str, arm: &str) -> Result<RobotArm, Error> {
        check_name(robot)?;
        check_name(arm)?;
        Ok(RobotArm { robot: robot.to_owned(), arm: arm.to_owned() })
    }
    fn key(&self, leaf: &str) -> String {
        format!("{ROOT}/{}/{}/{leaf}", self.robot, self.arm)
    }
    /// Joint commands, one per control period.
    pub fn command(&self) -> String {
        self.key("command")
    }
    /// Trajectory chunks (every row, no loss).
    pub fn trajectory(&self) -> String {
        self.key("trajectory")
    }
    /// The bridge pair's status (published and queryable).
    pub fn status(&self) -> String {
        self.key("status")
    }
    /// The bridge pair's configuration (queryable, JSON).
    pub fn config(&self) -> String {
        self.key("config")
    }
    /// The robot's measured joint state.
    pub fn state(&self) -> String {
        self.key("state")
    }
    /// The arm's latched stop and its reset.
    pub fn stop(&self) -> String {
        self.key("stop")
    }
    /// The robot's liveliness token.
    pub fn alive(&self) -> String {
        format!("{ROOT}/alive/robot/{}/{}", self.robot, self.arm)
    }
    /// The liveliness token of the bridge pair driving this arm.
    pub fn bridge_alive(&self) -> String {
        format!("{ROOT}/alive/bridge/{}/{}", self.robot, self.arm)
    }
}

impl std::fmt::Display for RobotArm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.robot, self.arm)
    }
}

impl std::str::FromStr for RobotArm {
    type Err = Error;
    /// Parses `robot/arm`.
    fn from_str(s: &str) -> Result<RobotArm, Error> {
        let (a, b) = s.split_once('/').ok_or_else(|| Error::Name { name: s.into(), reason: "is not <robot>/<arm>" })?;
        RobotArm::new(a, b)
    }
}

impl RobotArm {
    /// The robot this arm's key names, by the one rule of the nodes: `<robot>/<arm>` when that is a preset (an arm
    /// of a body preset: `ar601/left`), else `<robot>` when that is a preset (`iiwa14/arm` is the iiwa14), else
    /// `None` (the caller's default robot).
    pub fn preset_source(&self) -> Option<teleglove_core::robot_source::RobotSource> {
        use teleglove_core::robot_source::RobotSource;
        [self.to_string(), self.robot.clone()].into_iter().find_map(|spec| {
            match RobotSource::parse(&spec, None, None) {
                Ok(source @ RobotSource::Preset(_)) => Some(source),
                _ => None,
            }
        })
    }

    /// The robot driving this arm: `model` when given, but the arm `<model>/<arm>` of a body preset `model`
    /// (`--model ar601` with the key `ar601/left`, or any `<robot>/left`); without `model`, [`Self::preset_source`],
    /// else `paper`.
    pub fn source_with(
        &self,
        model: Option<&teleglove_core::robot_source::RobotSource>,
    ) -> teleglove_core::robot_source::RobotSource {
        use teleglove_core::robot_source::RobotSource;
        match model {
            Some(RobotSource::Preset(body)) => {
                let arm = format!("{body}/{}", self.arm);
                match RobotSource::parse(&arm, None, None) {
                    Ok(source @ RobotSource::Preset(_)) => source,
                    _ => RobotSource::Preset(body.clone()),
                }
            }
            Some(other) => other.clone(),
            None => self.preset_source().unwrap_or_else(|| RobotSource::Preset("paper".into())),
        }
    }
}

/// The liveliness token of a recorder.
pub fn recorder_alive(name: &str) -> String {
    format!("{ROOT}/alive/recorder/{name}")
}

/// One operator hand driving one robot arm through the bridge.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Pair {
    pub operator: OperatorHand,
    pub robot: RobotArm,
}

impl std::str::FromStr for Pair {
    type Err = Error;
    /// Parses `operator/hand=robot/arm`.
    fn from_str(s: &str) -> Result<Pair, Error> {
        let (a, b) = s
            .split_once('=')
            .ok_or_else(|| Error::Name { name: s.into(), reason: "is not <operator>/<hand>=<robot>/<arm>" })?;
        Ok(Pair { operator: a.parse()?, robot: b.parse()? })
    }
}

impl std::fmt::Display for Pair {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}={}", self.operator, self.robot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_follow_the_documented_scheme() {
        let pair: Pair = "alice/right=paper/arm".parse().unwrap();
        assert_eq!(pair.operator.glove(), "teleglove/alice/right/glove");
        assert_eq!(pair.operator.pose(), "teleglove/alice/right/pose");
        assert_eq!(pair.operator.alive(), "teleglove/alive/glove/alice/right");
        assert_eq!(pair.robot.command(), "teleglove/paper/arm/command");
        assert_eq!(pair.robot.trajectory(), "teleglove/paper/arm/trajectory");
        assert_eq!(pair.robot.status(), "teleglove/paper/arm/status");
        assert_eq!(pair.robot.alive(), "teleglove/alive/robot/paper/arm");
        assert_eq!(pair.to_string(), "alice/right=paper/arm");
    }

    /// Which robot an arm's key means: a preset named by the key, else the default; `--model` wins, and picks
    /// the key's arm of a body.
    #[test]
    fn an_arm_key_names_its_robot() {
        use teleglove_core::robot_source::RobotSource;
        let arm = |s: &str| s.parse::<RobotArm>().unwrap();
        let preset = |s: &str| RobotSource::Preset(s.into());
        assert_eq!(arm("iiwa14/arm").preset_source(), Some(preset("iiwa14")));
        assert_eq!(arm("clutch/arm").preset_source(), None);
        assert_eq!(arm("clutch/arm").source_with(None), preset("paper"));
        assert_eq!(arm("panda/x").source_with(None), preset("panda"));
        assert_eq!(arm("panda/x").source_with(Some(&preset("iiwa14"))), preset("iiwa14"));
        let file = RobotSource::File("robots/iiwa14.toml".into());
        assert_eq!(arm("iiwa14/arm").source_with(Some(&file)), file);
        // An arm of a body preset, by its key or by the body as --model.
        for (name, _) in teleglove_core::robot::BODY_PRESETS {
            let body = teleglove_core::robot::Body::preset(name).unwrap();
            for a in body.arms() {
                let key = arm(&format!("{name}/{}", a.name));
                let want = preset(&format!("{name}/{}", a.name));
                assert_eq!(key.preset_source(), Some(want.clone()));
                assert_eq!(key.source_with(Some(&preset(name))), want);
                assert_eq!(arm(&format!("other/{}", a.name)).source_with(Some(&preset(name))), want);
            }
        }
    }

    #[test]
    fn bad_names_are_refused() {
        for bad in ["", "a/b", "*", "**", "@x", "alive", "a b", "x$y", "q?"] {
            assert!(check_name(bad).is_err(), "{bad:?} accepted");
        }
        assert!("alice/right".parse::<Pair>().is_err());
        assert!("alice=paper/arm".parse::<Pair>().is_err());
    }
}
