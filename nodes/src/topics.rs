//! The topics of the ROS interface, their QoS, and typed publishers and subscriptions on them.

use msgs::RosMessage;
use ros2_client::{
    Name, Node, NodeName, NodeOptions, Publisher, QosProfile, Subscription,
    qos::{Durability, History, WhenFull},
};

/// Reliable, volatile, keep-last [`QOS_DEPTH`]: the interface's QoS for every topic.
pub fn qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: QOS_DEPTH })
}

pub use msgs::topics::{
    CLOCK, ENV_MARKERS, ENV_STATE, LEARNER_PROGRESS, QOS_DEPTH, action, observation,
};

#[derive(Debug, thiserror::Error)]
pub enum TopicError {
    #[error("bad ROS name {0:?}: {1}")]
    Name(String, String),
    #[error("cannot create {0}: {1}")]
    Create(String, String),
}

/// A node without rosout and parameter services (a lockstep loop has no spinner to serve them).
pub fn new_node(
    ctx: &ros2_client::Context,
    namespace: &str,
    name: &str,
) -> Result<Node, TopicError> {
    let node_name = NodeName::new(namespace, name)
        .map_err(|e| TopicError::Name(format!("{namespace}/{name}"), format!("{e:?}")))?;
    ctx.new_node(
        node_name,
        NodeOptions::new()
            .enable_rosout(false)
            .start_parameter_services(false),
    )
    .map_err(|e| TopicError::Create(format!("node {name}"), format!("{e:?}")))
}

fn topic<M: RosMessage>(node: &mut Node, name: &str) -> Result<rustdds::Topic, TopicError> {
    let n = Name::parse(name).map_err(|e| TopicError::Name(name.into(), format!("{e:?}")))?;
    node.create_topic(&n, M::message_type_name(), &qos())
        .map_err(|e| TopicError::Create(name.into(), format!("{e:?}")))
}

pub fn publisher<M: RosMessage>(node: &mut Node, name: &str) -> Result<Publisher<M>, TopicError> {
    let t = topic::<M>(node, name)?;
    node.create_publisher(&t, None)
        .map_err(|e| TopicError::Create(name.into(), format!("{e:?}")))
}

pub fn subscription<M: RosMessage + 'static>(
    node: &mut Node,
    name: &str,
) -> Result<Subscription<M>, TopicError> {
    let t = topic::<M>(node, name)?;
    node.create_subscription(&t, None)
        .map_err(|e| TopicError::Create(name.into(), format!("{e:?}")))
}

/// Publishes, retrying while the writer's history is full (`WouldBlock`), up to `patience`.
pub fn publish<M: RosMessage>(
    p: &Publisher<M>,
    msg: M,
    patience: std::time::Duration,
) -> Result<(), String> {
    let start = std::time::Instant::now();
    let mut msg = msg;
    loop {
        match p.publish(msg) {
            Ok(()) => return Ok(()),
            Err(ros2_client::WriteError::WouldBlock { data }) if start.elapsed() < patience => {
                msg = data;
                std::thread::sleep(std::time::Duration::from_micros(200));
            }
            Err(e) => return Err(format!("{e:?}")),
        }
    }
}
