//! Presence in the ROS 2 graph: the liveliness tokens rmw_zenoh declares for a node and its publishers and
//! subscriptions, so that `ros2 node list`, `ros2 topic list`/`info` and matched events see teleglove.
//!
//! Format (rmw_zenoh `liveliness_utils.cpp`, Jazzy and later), parts joined by `/`:
//!
//! ```text
//! @ros2_lv/<domain>/<zid>/<node id>/<entity id>/<NN|MP|MS>/<enclave>/<namespace>/<node name>
//!         [/<topic>/<DDS type name>/<type hash>/<qos>]
//! ```
//!
//! Names are mangled (`/` becomes `%`, so the root namespace and the default enclave `/` are `%`). A node's own
//! token carries its node id as entity id. The QoS part is `<reliability>:<durability>:<history>,<depth>:` then
//! deadline, lifespan and liveliness, each value left empty where it equals rmw_zenoh's default profile (`qos.cpp`:
//! reliable, volatile, keep-last with depth 42, infinite deadline, lifespan and lease).
//!
//! Every entity's GID (the one in the attachment of its samples) is the XXH3 hash of its token
//! ([`super::Gid::of_token`]).
//!
//! The tokens only make teleglove visible: data flows without them.

use std::sync::{
    Arc,
    atomic::{AtomicU64, Ordering},
};

use zenoh::{Session, Wait, liveliness::LivelinessToken};

use super::{Distro, Ros2Error, RosType, keys};

/// The key space of rmw_zenoh's liveliness tokens.
pub const ADMIN_SPACE: &str = "@ros2_lv";

/// What a token announces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EntityKind {
    /// `NN`: a node.
    Node,
    /// `MP`: a message publisher.
    Publisher,
    /// `MS`: a message subscription.
    Subscription,
}

impl EntityKind {
    fn code(self) -> &'static str {
        match self {
            Self::Node => "NN",
            Self::Publisher => "MP",
            Self::Subscription => "MS",
        }
    }
}

/// The reliability a publisher or subscription announces (rmw's enum values).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Reliability {
    /// `RMW_QOS_POLICY_RELIABILITY_RELIABLE` (1), rmw's default.
    #[default]
    Reliable,
    /// `RMW_QOS_POLICY_RELIABILITY_BEST_EFFORT` (2).
    BestEffort,
}

/// The QoS a token announces: volatile, keep-last with a depth, no deadline, lifespan or lease (teleglove sets
/// nothing else). On the wire, a reliable keep-last publisher is a Zenoh publisher with `CongestionControl::Drop`,
/// as rmw_zenoh declares it (`rmw_publisher_data.cpp`); `Block` is only for keep-all.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    pub reliability: Reliability,
    /// Keep-last history depth.
    pub depth: usize,
}

impl Default for Qos {
    /// rmw_zenoh's default profile (`qos.cpp`): reliable, volatile, keep-last 42.
    fn default() -> Self {
        Self { reliability: Reliability::Reliable, depth: 42 }
    }
}

impl Qos {
    /// What teleglove's publishers announce: reliable, keep-last 1 (the newest command wins).
    pub const PUBLISHER: Qos = Qos { reliability: Reliability::Reliable, depth: 1 };
    /// What the measured-joint-state subscription announces: best-effort, keep-last 1 (as a sensor stream).
    pub const SUBSCRIPTION: Qos = Qos { reliability: Reliability::BestEffort, depth: 1 };
}

impl Qos {
    /// The QoS part of a token, e.g. `::,:,:,:,,` for rmw_zenoh's default profile, `::,10:,:,:,,` for rmw's
    /// (keep-last 10) or `2::,1:,:,:,,` for best-effort, keep-last 1.
    pub fn keyexpr(&self) -> String {
        let d = Qos::default();
        let reliability = match self.reliability {
            r if r == d.reliability => String::new(),
            Reliability::Reliable => "1".into(),
            Reliability::BestEffort => "2".into(),
        };
        let depth = if self.depth == d.depth { String::new() } else { self.depth.to_string() };
        // reliability : durability : history,depth : deadline s,ns : lifespan s,ns : liveliness,lease s,ns
        format!("{reliability}::,{depth}:,:,:,,")
    }
}

/// `/` → `%`, as rmw_zenoh mangles names in tokens.
pub fn mangle(name: &str) -> String {
    name.replace('/', "%")
}

/// One ROS 2 node as the graph sees it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeIdentity {
    /// `ROS_DOMAIN_ID`, 0..=232.
    pub domain_id: u32,
    /// The Zenoh session id, as zenoh prints it (lowercase hex).
    pub zid: String,
    /// The node's id within the session.
    pub node_id: u64,
    /// The security enclave, `/` by default.
    pub enclave: String,
    /// The namespace: `/` or `/a/b`.
    pub namespace: String,
    /// The node name, one ROS name token.
    pub name: String,
}

impl NodeIdentity {
    /// Checks the node name (one token) and the namespace (`/` or absolute).
    pub fn new(domain_id: u32, zid: String, name: &str, namespace: &str) -> Result<Self, Ros2Error> {
        if domain_id > keys::MAX_DOMAIN_ID {
            return Err(Ros2Error::BadDomain { domain_id });
        }
        let namespace = match namespace {
            "" | "/" => "/".to_owned(),
            ns => {
                let rest = ns.strip_prefix('/').ok_or_else(|| Ros2Error::BadName { name: ns.to_owned() })?;
                format!("/{}", keys::qualify("/", rest)?)
            }
        };
        if name.contains('/') || keys::qualify("/", name).is_err() {
            return Err(Ros2Error::BadName { name: name.to_owned() });
        }
        Ok(Self { domain_id, zid, node_id: 0, enclave: "/".into(), namespace, name: name.to_owned() })
    }

    fn prefix(&self, entity_id: u64, kind: EntityKind) -> String {
        format!(
            "{ADMIN_SPACE}/{}/{}/{}/{entity_id}/{}/{}/{}/{}",
            self.domain_id,
            self.zid,
            self.node_id,
            kind.code(),
            mangle(&self.enclave),
            mangle(&self.namespace),
            mangle(&self.name)
        )
    }

    /// The node's own token.
    pub fn node_token(&self) -> String {
        self.prefix(self.node_id, EntityKind::Node)
    }

    /// The token of a publisher or subscription `entity_id` of this node on `topic` (absolute, or relative to the
    /// node's namespace) carrying `ty`.
    pub fn topic_token(
        &self,
        entity_id: u64,
        kind: EntityKind,
        topic: &str,
        ty: RosType,
        distro: Distro,
        qos: Qos,
    ) -> Result<String, Ros2Error> {
        let fqn = keys::qualify(&self.namespace, topic)?;
        let hash = match distro {
            Distro::Jazzy => ty.rihs01(),
            Distro::Humble => keys::TYPE_HASH_NOT_SUPPORTED,
        };
        Ok(format!(
            "{}/{}/{}/{hash}/{}",
            self.prefix(entity_id, kind),
            mangle(&format!("/{fqn}")),
            ty.dds_name(),
            qos.keyexpr()
        ))
    }
}

/// A token parsed back, as a ROS 2 graph cache reads it (used by tests and diagnostics).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParsedToken {
    pub domain_id: u32,
    pub kind: String,
    pub namespace: String,
    pub node: String,
    /// Topic, DDS type name, type hash and QoS part, for publishers and subscriptions.
    pub topic: Option<(String, String, String, String)>,
}

/// Parses a token key; `None` when it is not one rmw_zenoh would accept.
pub fn parse_token(key: &str) -> Option<ParsedToken> {
    let parts: Vec<&str> = key.split('/').collect();
    if parts.len() < 9 || parts[0] != ADMIN_SPACE || parts.iter().any(|p| p.is_empty()) {
        return None;
    }
    let demangle = |s: &str| s.replace('%', "/");
    let topic = match parts[5] {
        "NN" => None,
        "MP" | "MS" | "SS" | "SC" if parts.len() == 13 => {
            Some((demangle(parts[9]), demangle(parts[10]), demangle(parts[11]), parts[12].to_owned()))
        }
        _ => return None,
    };
    Some(ParsedToken {
        domain_id: parts[1].parse().ok()?,
        kind: parts[5].to_owned(),
        namespace: demangle(parts[7]),
        node: demangle(parts[8]),
        topic,
    })
}

/// The name and namespace a node appears with in the graph.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeName {
    /// One ROS name token, e.g. `teleglove_bridge`.
    pub name: String,
    /// `/` or an absolute namespace such as `/cell1`.
    pub namespace: String,
}

impl Default for NodeName {
    fn default() -> Self {
        Self { name: "teleglove_bridge".into(), namespace: "/".into() }
    }
}

/// Declares the node `name` on `session` when `profile` is rmw_zenoh's (other profiles have no graph of ours).
pub fn declare_node(
    session: &Session,
    profile: Option<&super::Ros2Profile>,
    name: &NodeName,
) -> Result<Option<Arc<Ros2Node>>, super::Ros2SinkError> {
    match profile {
        Some(super::Ros2Profile::RmwZenoh { domain_id, distro }) => {
            Ros2Node::declare(session, *domain_id, *distro, &name.name, &name.namespace).map(Some)
        }
        _ => Ok(None),
    }
}

/// A node declared in the graph of a Zenoh session: its token lives as long as this value, and it hands out the
/// entity ids of its publishers and subscriptions.
#[derive(Debug)]
pub struct Ros2Node {
    identity: NodeIdentity,
    distro: Distro,
    next_entity: AtomicU64,
    _token: LivelinessToken,
}

impl Ros2Node {
    /// Declares node `name` in `namespace` on `session`, in ROS domain `domain_id` of `distro`.
    pub fn declare(
        session: &Session,
        domain_id: u32,
        distro: Distro,
        name: &str,
        namespace: &str,
    ) -> Result<Arc<Self>, super::Ros2SinkError> {
        let identity = NodeIdentity::new(domain_id, session.zid().to_string(), name, namespace)?;
        let token =
            session.liveliness().declare_token(identity.node_token()).wait().map_err(super::Ros2SinkError::Zenoh)?;
        Ok(Arc::new(Self { identity, distro, next_entity: AtomicU64::new(1), _token: token }))
    }

    /// Who the node is.
    pub fn identity(&self) -> &NodeIdentity {
        &self.identity
    }

    /// Declares a publisher or subscription of this node on `topic` carrying `ty` with `qos`; the token lives as
    /// long as the returned value, with its key and the entity's GID.
    pub fn declare_entity(
        &self,
        session: &Session,
        kind: EntityKind,
        topic: &str,
        ty: RosType,
        qos: Qos,
    ) -> Result<DeclaredEntity, super::Ros2SinkError> {
        let id = self.next_entity.fetch_add(1, Ordering::Relaxed);
        let key = self.identity.topic_token(id, kind, topic, ty, self.distro, qos)?;
        let token = session.liveliness().declare_token(key.clone()).wait().map_err(super::Ros2SinkError::Zenoh)?;
        Ok(DeclaredEntity { gid: super::Gid::of_token(&key), key, token })
    }
}

/// A publisher or subscription in the graph: its token (alive with this value), the token's key and the GID
/// rmw_zenoh derives from it.
#[derive(Debug)]
pub struct DeclaredEntity {
    pub key: String,
    pub gid: super::Gid,
    pub token: LivelinessToken,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node(name: &str, ns: &str) -> NodeIdentity {
        NodeIdentity::new(0, "8b20917502ee955ac4476e0266340d5c".into(), name, ns).unwrap()
    }

    #[test]
    fn tokens_are_rmw_zenohs() {
        // rmw_zenoh's own example shape (zenoh.md §4.1): a talker's publisher of /chatter, keep-last 7.
        let talker = node("talker", "/");
        assert_eq!(talker.node_token(), "@ros2_lv/0/8b20917502ee955ac4476e0266340d5c/0/0/NN/%/%/talker");
        let bridge = node("teleglove_bridge", "/cell1");
        let cases = [
            (
                bridge.topic_token(
                    1,
                    EntityKind::Publisher,
                    "/joint_commands",
                    RosType::JointState,
                    Distro::Jazzy,
                    Qos::default(),
                ),
                "@ros2_lv/0/8b20917502ee955ac4476e0266340d5c/0/1/MP/%/%cell1/teleglove_bridge/%joint_commands/\
                 sensor_msgs::msg::dds_::JointState_/\
                 RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e/::,:,:,:,,",
            ),
            (
                bridge.topic_token(
                    2,
                    EntityKind::Subscription,
                    "joint_states",
                    RosType::JointState,
                    Distro::Humble,
                    Qos { reliability: Reliability::BestEffort, depth: 1 },
                ),
                "@ros2_lv/0/8b20917502ee955ac4476e0266340d5c/0/2/MS/%/%cell1/teleglove_bridge/%cell1%joint_states/\
                 sensor_msgs::msg::dds_::JointState_/TypeHashNotSupported/2::,1:,:,:,,",
            ),
        ];
        for (got, want) in cases {
            assert_eq!(got.unwrap(), want);
        }
    }

    #[test]
    fn tokens_parse_back() {
        let n = node("teleglove_bridge", "/");
        let key = n
            .topic_token(
                3,
                EntityKind::Publisher,
                "/arm_controller/joint_trajectory",
                RosType::JointTrajectory,
                Distro::Jazzy,
                Qos::default(),
            )
            .unwrap();
        let p = parse_token(&key).unwrap();
        assert_eq!((p.kind.as_str(), p.namespace.as_str(), p.node.as_str()), ("MP", "/", "teleglove_bridge"));
        let (topic, ty, hash, _) = p.topic.unwrap();
        assert_eq!(topic, "/arm_controller/joint_trajectory");
        assert_eq!(ty, "trajectory_msgs::msg::dds_::JointTrajectory_");
        assert_eq!(hash, RosType::JointTrajectory.rihs01());
        assert_eq!(parse_token(&n.node_token()).unwrap().topic, None);
        for bad in ["@ros2_lv/0/z/0/0/XX/%/%/n", "other/0/z/0/0/NN/%/%/n", "@ros2_lv/0/z/0/0/MP/%/%/n"] {
            assert_eq!(parse_token(bad), None, "{bad}");
        }
    }

    #[test]
    fn bad_names_are_refused() {
        for (name, ns) in [("a/b", "/"), ("1node", "/"), ("node", "relative/x"), ("no de", "/"), ("node", "/a//b")] {
            let got = NodeIdentity::new(0, "z".into(), name, ns);
            assert!(got.is_err(), "{name} in {ns}: {got:?}");
        }
        assert!(NodeIdentity::new(233, "z".into(), "n", "/").is_err());
    }
}
