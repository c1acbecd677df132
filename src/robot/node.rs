//! A ROS 2 node over RustDDS for the bridge and the simulated robot: one domain, reliable
//! topics, and optionally loopback only (tests and `palpate simhw` on one machine).
use std::net::{IpAddr, Ipv4Addr};

use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::qos::{Durability, History};
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile,
    Subscription,
};
use serde::{de::DeserializeOwned, Serialize};

use super::RobotError;

/// How a node joins the ROS 2 graph.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NodeOptionsPalpate {
    /// The ROS 2 domain (`ROS_DOMAIN_ID`).
    pub domain_id: u16,
    /// Use only the loopback interface for discovery and data.
    pub loopback_only: bool,
}

/// The topics' QoS: reliable, volatile, the last 10 messages (ros2_control's and the
/// Allegro driver's defaults), so that a lock-stepped run loses nothing.
fn qos() -> QosProfile {
    QosProfile::publisher_default()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// Publishes `msg`: `Ok(true)` when sent, `Ok(false)` when the reliable send window stayed
/// full for the writer's blocking time (a slow reader; the message is dropped, as a robot's
/// driver would drop it), an error otherwise.
pub fn publish<M: Serialize>(p: &Publisher<M>, msg: M, topic: &str) -> Result<bool, RobotError> {
    match p.publish(msg) {
        Ok(()) => Ok(true),
        Err(ros2_client::ros2::WriteError::WouldBlock { .. }) => Ok(false),
        Err(e) => Err(RobotError::dds(format!("publishing on {topic}"), e)),
    }
}

/// A node and its context.
pub struct RosNode {
    node: Node,
    _context: Context,
}

impl RosNode {
    /// Joins `opts.domain_id` as `/palpate/NAME`.
    pub fn new(name: &str, opts: NodeOptionsPalpate) -> Result<Self, RobotError> {
        if opts.domain_id > 232 {
            return Err(RobotError::Dds {
                what: "domain".into(),
                message: format!(
                    "domain id {} is above 232, the largest DDS allows",
                    opts.domain_id
                ),
            });
        }
        let mut builder = DomainParticipantBuilder::new(opts.domain_id);
        if opts.loopback_only {
            builder = builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
        }
        let participant = builder
            .build()
            .map_err(|e| RobotError::dds("creating the DDS participant", e))?;
        let context = Context::from_domain_participant(participant)
            .map_err(|e| RobotError::dds("creating the ROS 2 context", e))?;
        let node_name = NodeName::new("/palpate", name)
            .map_err(|e| RobotError::dds(format!("node name {name}"), e))?;
        let mut node = context
            .new_node(node_name, NodeOptions::new().enable_rosout(false))
            .map_err(|e| RobotError::dds("creating the node", e))?;
        // The spinner tracks the graph (who matches whom); it ends when the node is dropped.
        let spinner = node
            .spinner()
            .map_err(|e| RobotError::dds("starting the node's spinner", e))?;
        std::thread::Builder::new()
            .name("palpate-ros2".into())
            .spawn(move || futures::executor::block_on(spinner.spin()))
            .map_err(|e| RobotError::dds("starting the node's spinner", e))?;
        Ok(RosNode {
            node,
            _context: context,
        })
    }

    fn topic(
        &mut self,
        topic: &str,
        ty: MessageTypeName,
    ) -> Result<ros2_client::dds::rustdds::Topic, RobotError> {
        let name = Name::parse(topic).map_err(|e| RobotError::dds(format!("topic {topic}"), e))?;
        self.node
            .create_topic(&name, ty, &qos())
            .map_err(|e| RobotError::dds(format!("topic {topic}"), e))
    }

    /// A publisher of `M` (of ROS 2 type `ty`) on `topic`.
    pub fn publisher<M: Serialize>(
        &mut self,
        topic: &str,
        ty: MessageTypeName,
    ) -> Result<Publisher<M>, RobotError> {
        let t = self.topic(topic, ty)?;
        self.node
            .create_publisher(&t, None)
            .map_err(|e| RobotError::dds(format!("publisher on {topic}"), e))
    }

    /// A subscription to `M` (of ROS 2 type `ty`) on `topic`.
    pub fn subscription<M: DeserializeOwned + 'static>(
        &mut self,
        topic: &str,
        ty: MessageTypeName,
    ) -> Result<Subscription<M>, RobotError> {
        let t = self.topic(topic, ty)?;
        self.node
            .create_subscription(&t, None)
            .map_err(|e| RobotError::dds(format!("subscription to {topic}"), e))
    }

    /// [`Self::subscription`], registered with `poll` under `token` (a new message wakes
    /// the poll).
    pub fn polled_subscription<M: DeserializeOwned + 'static>(
        &mut self,
        topic: &str,
        ty: MessageTypeName,
        poll: &ros2_client::dds::rustdds::mio1::Poll,
        token: usize,
    ) -> Result<Subscription<M>, RobotError> {
        use ros2_client::dds::rustdds::mio1::{Interest, Token};
        let mut sub = self.subscription(topic, ty)?;
        poll.registry()
            .register(&mut sub, Token(token), Interest::READABLE)
            .map_err(|e| RobotError::dds(format!("polling {topic}"), e))?;
        Ok(sub)
    }

    /// How many subscribers match `publisher` now.
    pub fn subscribers<M: Serialize>(&self, publisher: &Publisher<M>) -> usize {
        publisher.get_subscription_count(&self.node)
    }

    /// How many publishers match `subscription` now.
    pub fn publishers<M: 'static>(&self, subscription: &Subscription<M>) -> usize {
        subscription.get_publisher_count(&self.node)
    }
}
