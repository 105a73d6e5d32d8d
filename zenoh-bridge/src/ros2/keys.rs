//! ROS 2 names, type names and type hashes, and the Zenoh key expressions of the two ROS 2 profiles.
//!
//! - rmw_zenoh (a ROS 2 robot running `RMW_IMPLEMENTATION=rmw_zenoh_cpp`): `<domain_id>/<fully qualified topic
//!   without the leading slash>/<DDS type name>/<type hash>`, e.g.
//!   `0/arm_controller/joint_trajectory/trajectory_msgs::msg::dds_::JointTrajectory_/RIHS01_179b…`.
//! - zenoh-plugin-ros2dds (a DDS robot behind `zenoh-bridge-ros2dds`): the topic without its leading slash, under
//!   the bridge's namespace, e.g. `bot1/arm_controller/joint_trajectory`; no domain, type or hash.

use super::Ros2Error;

/// The ROS 2 message types teleglove publishes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RosType {
    /// `sensor_msgs/msg/JointState`.
    JointState,
    /// `trajectory_msgs/msg/JointTrajectory`.
    JointTrajectory,
    /// `std_msgs/msg/Float64MultiArray`.
    Float64MultiArray,
}

/// RIHS01 type hashes (REP 2016, SHA-256 of the type description) of ROS 2 Jazzy, by ROS type name.
///
/// They hold for Iron and later as long as the `.msg` files do not change; `tests/python/test_ros2.py` recomputes
/// each one with the `rosbags` package's own implementation.
pub const TYPE_HASHES: [(&str, &str); 5] = [
    ("sensor_msgs/msg/JointState", "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"),
    ("trajectory_msgs/msg/JointTrajectory", "RIHS01_179b33eba59d676f6d967ac71fe35e7ca2f64b2f3928f4a018cec115e213796e"),
    ("std_msgs/msg/Header", "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01"),
    ("builtin_interfaces/msg/Time", "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197"),
    ("std_msgs/msg/Float64MultiArray", "RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f"),
];

/// What rmw_zenoh on Humble, which predates type hashes, writes in the hash chunk of a key.
pub const TYPE_HASH_NOT_SUPPORTED: &str = "TypeHashNotSupported";

impl RosType {
    /// The ROS type name, e.g. `sensor_msgs/msg/JointState`.
    pub fn ros_name(self) -> &'static str {
        match self {
            Self::JointState => "sensor_msgs/msg/JointState",
            Self::JointTrajectory => "trajectory_msgs/msg/JointTrajectory",
            Self::Float64MultiArray => "std_msgs/msg/Float64MultiArray",
        }
    }

    /// The DDS type name that rmw_zenoh puts in keys, e.g. `sensor_msgs::msg::dds_::JointState_`.
    pub fn dds_name(self) -> &'static str {
        match self {
            Self::JointState => "sensor_msgs::msg::dds_::JointState_",
            Self::JointTrajectory => "trajectory_msgs::msg::dds_::JointTrajectory_",
            Self::Float64MultiArray => "std_msgs::msg::dds_::Float64MultiArray_",
        }
    }

    /// The Jazzy RIHS01 type hash, e.g. `RIHS01_a13e…`.
    pub fn rihs01(self) -> &'static str {
        let name = self.ros_name();
        TYPE_HASHES.iter().find(|(n, _)| *n == name).map(|(_, h)| *h).expect("every RosType has a hash")
    }
}

/// The ROS 2 distribution of the robot, which decides the hash chunk of rmw_zenoh keys.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Distro {
    /// Humble: no type hashes (`TypeHashNotSupported`).
    Humble,
    /// Jazzy (and Iron, Kilted): RIHS01 type hashes.
    #[default]
    Jazzy,
}

impl std::str::FromStr for Distro {
    type Err = Ros2Error;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "humble" => Ok(Self::Humble),
            "jazzy" | "iron" | "kilted" | "rolling" => Ok(Self::Jazzy),
            _ => Err(Ros2Error::UnknownDistro { name: s.to_owned() }),
        }
    }
}

/// The largest ROS domain id (the DDS limit; rmw_zenoh keeps the same range).
pub const MAX_DOMAIN_ID: u32 = 232;

/// Checks one token of a ROS name: ASCII letters, digits and underscores, not starting with a digit, non-empty.
fn check_token(name: &str, token: &str) -> Result<(), Ros2Error> {
    let ok = !token.is_empty()
        && !token.starts_with(|c: char| c.is_ascii_digit())
        && token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if ok { Ok(()) } else { Err(Ros2Error::BadName { name: name.to_owned() }) }
}

/// Checks a ROS namespace (`""`, `/` or `/a/b`, absolute) and returns it without its leading slash.
fn check_namespace(namespace: &str) -> Result<&str, Ros2Error> {
    let rest = match namespace {
        "" | "/" => return Ok(""),
        ns => ns.strip_prefix('/').ok_or_else(|| Ros2Error::BadName { name: namespace.to_owned() })?,
    };
    rest.split('/').try_for_each(|t| check_token(namespace, t))?;
    Ok(rest)
}

/// The fully qualified name of `topic` in `namespace`, without its leading slash: an absolute topic (`/a/b`) is
/// kept, a relative one (`a/b`) goes under the namespace. Fails on anything that is not a valid ROS 2 name
/// (which also keeps Zenoh's wildcard and special characters out of keys).
pub fn qualify(namespace: &str, topic: &str) -> Result<String, Ros2Error> {
    let (prefix, rel) = match topic.strip_prefix('/') {
        Some(abs) => ("", abs),
        None => (check_namespace(namespace)?, topic),
    };
    rel.split('/').try_for_each(|t| check_token(topic, t))?;
    Ok(if prefix.is_empty() { rel.to_owned() } else { format!("{prefix}/{rel}") })
}

/// The rmw_zenoh key expression of `topic` (absolute, or relative to the root namespace) carrying `ty` in ROS
/// domain `domain_id` (0..=232), e.g. `0/joint_states/sensor_msgs::msg::dds_::JointState_/RIHS01_a13e…`.
pub fn rmw_zenoh_key(domain_id: u32, topic: &str, ty: RosType, distro: Distro) -> Result<String, Ros2Error> {
    if domain_id > MAX_DOMAIN_ID {
        return Err(Ros2Error::BadDomain { domain_id });
    }
    let fqn = qualify("/", topic)?;
    let hash = match distro {
        Distro::Jazzy => ty.rihs01(),
        Distro::Humble => TYPE_HASH_NOT_SUPPORTED,
    };
    Ok(format!("{domain_id}/{fqn}/{}/{hash}", ty.dds_name()))
}

/// The zenoh-plugin-ros2dds key expression of `topic` on a bridge configured with `namespace` (`""` or `/` for
/// none, else e.g. `/bot1`), e.g. `bot1/arm_controller/joint_trajectory`.
pub fn ros2dds_key(namespace: &str, topic: &str) -> Result<String, Ros2Error> {
    // The bridge strips the leading slash of the DDS topic and puts its own namespace in front.
    let ns = check_namespace(namespace)?;
    let fqn = qualify("/", topic)?;
    Ok(if ns.is_empty() { fqn } else { format!("{ns}/{fqn}") })
}
