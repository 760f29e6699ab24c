//! The node on the ROS 2 graph: a DDS participant on the run's domain, and a node of it that
//! `ros2 node list` shows.

use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, QosProfile,
    qos::{Durability, History, WhenFull},
};
use rustdds::DomainParticipantBuilder;
use std::net::Ipv4Addr;

/// The largest DDS domain ID (its UDP ports must fit below 65536).
pub const MAX_DOMAIN: u16 = 232;

/// Why the graph could not be joined, or a topic made.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ros2Error(pub String);

impl std::fmt::Display for Ros2Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Ros2Error {}

/// The domain: `flag` (`--ros2-domain`) if given, else `ROS_DOMAIN_ID`, else 0.
pub fn domain(flag: Option<u16>, env: Option<&str>) -> Result<u16, Ros2Error> {
    let id = match (flag, env.map(str::trim).filter(|e| !e.is_empty())) {
        (Some(id), _) => id,
        (None, Some(text)) => text.parse().map_err(|_| {
            Ros2Error(format!(
                "ROS_DOMAIN_ID={text}: expected a domain ID, 0 to {MAX_DOMAIN}"
            ))
        })?,
        (None, None) => 0,
    };
    if id > MAX_DOMAIN {
        return Err(Ros2Error(format!(
            "domain {id}: a DDS domain ID is 0 to {MAX_DOMAIN}"
        )));
    }
    Ok(id)
}

/// Whether discovery stays on this host, as ROS 2 says it: `ROS_AUTOMATIC_DISCOVERY_RANGE`
/// `LOCALHOST` (Jazzy), or `ROS_LOCALHOST_ONLY=1` (older) when the range is not set.
pub fn localhost_only(range: Option<&str>, localhost: Option<&str>) -> bool {
    match range.map(str::trim).filter(|r| !r.is_empty()) {
        Some(r) => r.eq_ignore_ascii_case("LOCALHOST"),
        None => localhost.map(str::trim) == Some("1"),
    }
}

/// The domain and whether discovery stays on this host, as `flag` (`--ros2-domain`) and the
/// environment (`ROS_DOMAIN_ID`, `ROS_AUTOMATIC_DISCOVERY_RANGE`, `ROS_LOCALHOST_ONLY`) say.
pub fn from_env(flag: Option<u16>) -> Result<(u16, bool), Ros2Error> {
    let var = |k: &str| std::env::var(k).ok();
    let id = domain(flag, var("ROS_DOMAIN_ID").as_deref())?;
    let local = localhost_only(
        var("ROS_AUTOMATIC_DISCOVERY_RANGE").as_deref(),
        var("ROS_LOCALHOST_ONLY").as_deref(),
    );
    Ok((id, local))
}

/// The sensor-data QoS of mocap readers: best effort (it matches best-effort and reliable
/// writers), volatile, the newest few.
pub const SENSOR: QosProfile = QosProfile::subscription_default()
    .reliability_best_effort()
    .durability(Durability::Volatile)
    .history(History::KeepLast { depth: 5 });

/// The QoS of commands and reports: reliable, volatile, the last 10 (ROS 2's default).
pub const RELIABLE: QosProfile = QosProfile::publisher_default()
    .reliability_reliable(WhenFull::DEFAULT)
    .durability(Durability::Volatile)
    .history(History::KeepLast { depth: 10 });

/// The QoS of a latched fact (the run's start): reliable, transient local, the last one.
pub const LATCHED: QosProfile = QosProfile::publisher_default()
    .reliability_reliable(WhenFull::DEFAULT)
    .durability(Durability::TransientLocal)
    .history(History::KeepLast { depth: 1 });

/// A node on a domain.
pub struct Graph {
    /// The DDS participant's context (its writers are made from it too).
    pub context: Context,
    /// The node.
    pub node: Node,
    /// Its domain.
    pub domain: u16,
    /// Whether discovery stays on this host.
    pub localhost: bool,
}

impl Graph {
    /// Joins domain `domain` as node `name` (in the root namespace); `localhost` keeps
    /// discovery and traffic on the loopback interface.
    pub fn join(name: &str, domain: u16, localhost: bool) -> Result<Self, Ros2Error> {
        let mut builder = DomainParticipantBuilder::new(domain);
        if localhost {
            builder = builder.with_only_networks([Ipv4Addr::LOCALHOST]);
        }
        let participant = builder
            .build()
            .map_err(|e| Ros2Error(format!("cannot join DDS domain {domain}: {e:?}")))?;
        let context = Context::from_domain_participant(participant)
            .map_err(|e| Ros2Error(format!("cannot start ROS 2 on domain {domain}: {e:?}")))?;
        let node_name = NodeName::new("/", name)
            .map_err(|e| Ros2Error(format!("'{name}' cannot be a node's name: {e:?}")))?;
        // No parameter services and no /rosout: both need a spinner thread, and the loop's
        // report is /diagnostics.
        let options = NodeOptions::new()
            .enable_rosout(false)
            .start_parameter_services(false);
        let node = context
            .new_node(node_name, options)
            .map_err(|e| Ros2Error(format!("cannot make the node {name}: {e:?}")))?;
        Ok(Self {
            context,
            node,
            domain,
            localhost,
        })
    }

    /// The topic `name` (absolute, `/a/b`) of ROS type `pkg/msg/Type`.
    pub fn topic(
        &self,
        name: &str,
        ros_type: &str,
        qos: &QosProfile,
    ) -> Result<rustdds::Topic, Ros2Error> {
        let parsed =
            Name::parse(name).map_err(|e| Ros2Error(format!("{name}: not a topic name: {e:?}")))?;
        let (package, kind) = split_type(ros_type)?;
        self.node
            .create_topic(&parsed, MessageTypeName::new(package, kind), qos)
            .map_err(|e| Ros2Error(format!("{name}: cannot make the topic: {e:?}")))
    }
}

/// `pkg/msg/Type` as `(pkg, Type)`.
fn split_type(ros_type: &str) -> Result<(&str, &str), Ros2Error> {
    let mut parts = ros_type.split('/');
    match (parts.next(), parts.next(), parts.next(), parts.next()) {
        (Some(p), Some("msg"), Some(t), None) if !p.is_empty() && !t.is_empty() => Ok((p, t)),
        _ => Err(Ros2Error(format!("{ros_type}: expected pkg/msg/Type"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_domain_is_the_flag_then_the_environment_then_zero() {
        assert_eq!(domain(Some(7), Some("3")), Ok(7));
        assert_eq!(domain(None, Some(" 3 ")), Ok(3));
        assert_eq!(domain(None, Some("")), Ok(0));
        assert_eq!(domain(None, None), Ok(0));
        assert!(domain(None, Some("x")).is_err());
        assert!(domain(Some(233), None).is_err());
        assert!(domain(None, Some("-1")).is_err());
    }

    #[test]
    fn localhost_only_as_jazzy_and_older_distributions_say_it() {
        assert!(localhost_only(Some("LOCALHOST"), None));
        assert!(localhost_only(Some("localhost"), Some("0")));
        assert!(!localhost_only(Some("SUBNET"), Some("1")));
        assert!(localhost_only(None, Some("1")));
        assert!(!localhost_only(None, Some("0")));
        assert!(!localhost_only(None, None));
    }

    #[test]
    fn a_type_is_a_package_and_a_name() {
        assert_eq!(
            split_type("geometry_msgs/msg/Twist"),
            Ok(("geometry_msgs", "Twist"))
        );
        assert!(split_type("geometry_msgs/Twist").is_err());
    }
}
