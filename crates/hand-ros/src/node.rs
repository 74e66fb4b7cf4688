//! DDS participant, node and typed topics (ros2-client on RustDDS).

use ros2_client::{Context, MessageTypeName, Node, NodeName, NodeOptions, Publisher, Subscription};

use crate::config::{QosConfig, RosConfig};
use crate::msg::RosMessage;
use crate::topic::topic_name;
use crate::RosError;

/// A ROS 2 node on its own DDS participant in `domain_id`, optionally confined to loopback.
pub struct RosNode {
    /// The node (topics, publishers, subscriptions are created through it).
    pub node: Node,
    /// Keeps the participant alive.
    pub context: Context,
}

impl RosNode {
    /// Creates the participant and the node `/<name>`.
    pub fn new(domain_id: u16, loopback_only: bool, name: &str) -> Result<RosNode, RosError> {
        let mut builder = rustdds::DomainParticipantBuilder::new(domain_id);
        if loopback_only {
            builder = builder.with_only_networks([std::net::Ipv4Addr::LOCALHOST]);
        }
        let participant = builder
            .build()
            .map_err(|e| RosError::Dds(format!("domain {domain_id}: participant: {e:?}")))?;
        let context = Context::from_domain_participant(participant).map_err(|e| RosError::Dds(format!("context: {e:?}")))?;
        let node_name = NodeName::new("/", name).map_err(|e| RosError::Config(format!("node name '{name}': {e}")))?;
        let node = context
            .new_node(node_name, NodeOptions::new().enable_rosout(false))
            .map_err(|e| RosError::Dds(format!("node '{name}': {e:?}")))?;
        Ok(RosNode { node, context })
    }

    /// As configured in `[ros2]` with the node name `name`.
    pub fn from_config(config: &RosConfig, name: &str) -> Result<RosNode, RosError> {
        Self::new(config.domain_id, config.loopback_only, name)
    }

    fn topic<M: RosMessage>(&mut self, topic: &str, qos: &QosConfig) -> Result<rustdds::Topic, RosError> {
        let name = topic_name(topic)?;
        self.node
            .create_topic(&name, MessageTypeName::new(M::TYPE.0, M::TYPE.1), &qos.profile())
            .map_err(|e| RosError::Dds(format!("topic {topic}: {e:?}")))
    }

    /// A publisher of `M` on `topic`.
    pub fn publisher<M: RosMessage>(&mut self, topic: &str, qos: &QosConfig) -> Result<Publisher<M>, RosError> {
        let t = self.topic::<M>(topic, qos)?;
        self.node
            .create_publisher(&t, Some(qos.profile()))
            .map_err(|e| RosError::Dds(format!("publisher {topic}: {e:?}")))
    }

    /// A subscription to `M` on `topic`.
    pub fn subscription<M: RosMessage>(&mut self, topic: &str, qos: &QosConfig) -> Result<Subscription<M>, RosError> {
        let t = self.topic::<M>(topic, qos)?;
        self.node
            .create_subscription(&t, Some(qos.profile()))
            .map_err(|e| RosError::Dds(format!("subscription {topic}: {e:?}")))
    }
}
