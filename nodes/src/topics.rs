//! The topics of the ROS interface, their QoS, and typed publishers and subscriptions on them.

use crate::Error;
use crate::error::without_data;
use msgs::RosMessage;
use msgs::topics::{Durability as D, Qos, Reliability as R};
use ros2_client::{
    MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile, Subscription,
    qos::{Durability, History, WhenFull},
};

pub use msgs::topics::{
    ACTION_LEAF, CLOCK, ENV_MARKERS, ENV_STATE, INTERFACE_QOS, LEARNER_PROGRESS, OBSERVATION_LEAF,
    QOS_DEPTH, action, observation,
};

/// A message the nodes can put on a DDS topic.
pub trait WireMessage: RosMessage + ros2_client::Message {}
impl<M: RosMessage + ros2_client::Message> WireMessage for M {}

/// `qos` as ros2-client's profile: the one definition ([`INTERFACE_QOS`] for the interface)
/// that the bags also write as `offered_qos_profiles`.
pub fn profile(qos: &Qos) -> QosProfile {
    let p = QosProfile::publisher_default();
    let p = match qos.reliability {
        R::Reliable => p.reliability_reliable(WhenFull::DEFAULT),
        R::BestEffort => p.reliability_best_effort(),
    };
    p.durability(match qos.durability {
        D::Volatile => Durability::Volatile,
        D::TransientLocal => Durability::TransientLocal,
    })
    .history(History::KeepLast { depth: qos.depth })
}

/// The interface's QoS for every topic: [`INTERFACE_QOS`].
pub fn qos() -> QosProfile {
    profile(&INTERFACE_QOS)
}

/// The type name as ros2-client takes it.
pub fn type_name<M: RosMessage>() -> MessageTypeName {
    MessageTypeName::new(M::PACKAGE, M::NAME)
}

/// A node without rosout and parameter services (a lockstep loop has no spinner to serve them).
pub fn new_node(ctx: &ros2_client::Context, namespace: &str, name: &str) -> Result<Node, Error> {
    make_node(
        ctx,
        namespace,
        name,
        NodeOptions::new()
            .enable_rosout(false)
            .start_parameter_services(false),
    )
}

/// A node as ROS users expect one: at `place`, logging to `/rosout`, its `parameters` declared
/// and served by the six parameter services once [`spin`] runs its spinner; a set of a name in
/// `read_only` is refused with the reason.
pub fn new_ros_node(
    ctx: &ros2_client::Context,
    place: &crate::NodePlace,
    parameters: Vec<(String, ros2_client::parameters::ParameterValue)>,
    read_only: &'static [&'static str],
) -> Result<Node, Error> {
    ros_node(ctx, place, parameters, read_only, true)
}

/// A node as [`new_ros_node`] makes one, but whose parameter services its own loop serves
/// ([`crate::params::ParameterServices::serve`]): it needs no spinner, and so no reader of
/// `/clock` or of the graph (what a team host of many agent nodes cannot afford).
pub fn new_served_node(
    ctx: &ros2_client::Context,
    place: &crate::NodePlace,
    parameters: Vec<(String, ros2_client::parameters::ParameterValue)>,
    declared: &[crate::Declared],
    read_only: &'static [&'static str],
) -> Result<(Node, crate::params::ParameterServices), Error> {
    let mut node = ros_node(ctx, place, parameters, read_only, false)?;
    let services = crate::params::ParameterServices::new(&mut node, declared, read_only)?;
    Ok((node, services))
}

fn ros_node(
    ctx: &ros2_client::Context,
    place: &crate::NodePlace,
    parameters: Vec<(String, ros2_client::parameters::ParameterValue)>,
    read_only: &'static [&'static str],
    spinner_services: bool,
) -> Result<Node, Error> {
    let mut options = NodeOptions::new()
        .enable_rosout(true)
        .start_parameter_services(spinner_services);
    // Read-only: only the value it starts with is accepted (the store checks the declared
    // values too).
    let fixed: Vec<(String, ros2_client::parameters::ParameterValue)> = parameters
        .iter()
        .filter(|(n, _)| read_only.contains(&n.as_str()))
        .cloned()
        .collect();
    for (name, value) in parameters {
        options = options.declare_parameter(&name, value);
    }
    if !fixed.is_empty() {
        options = options.parameter_validator(Box::new(move |name, value| {
            match fixed.iter().find(|(n, _)| n == name) {
                Some((_, v)) if v != value => Err(format!(
                    "{name} is read-only: it is fixed when the node starts"
                )),
                _ => Ok(()),
            }
        }));
    }
    make_node(ctx, &place.namespace, &place.name, options)
}

fn make_node(
    ctx: &ros2_client::Context,
    namespace: &str,
    name: &str,
    options: NodeOptions,
) -> Result<Node, Error> {
    let full = if namespace == "/" {
        format!("/{name}")
    } else {
        format!("{namespace}/{name}")
    };
    let node_name = NodeName::new(namespace, name).map_err(|source| Error::Name {
        name: full.clone(),
        source,
    })?;
    ctx.new_node(node_name, options)
        .map_err(|source| Error::Node { name: full, source })
}

/// Runs the spinners of `nodes` (parameter services, `/parameter_events`, the graph, sim time)
/// on one thread of their own; each stops when its node is dropped.
pub fn spin(nodes: &mut [&mut Node]) -> Result<(), Error> {
    let mut spinners = Vec::new();
    for n in nodes.iter_mut() {
        let name = n.fully_qualified_name();
        spinners.push(n.spinner().map_err(|source| Error::Endpoint {
            topic: name,
            what: "spinner",
            source,
        })?);
    }
    std::thread::Builder::new()
        .name("ros-spinner".into())
        .spawn(move || {
            futures::executor::block_on(futures::future::join_all(
                spinners.into_iter().map(|s| s.spin()),
            ))
        })
        .map_err(Error::io("cannot start the spinner thread"))?;
    Ok(())
}

fn endpoint(topic: &str, what: &'static str) -> impl FnOnce(ros2_client::CreateError) -> Error {
    let topic = topic.to_string();
    move |source| Error::Endpoint {
        topic,
        what,
        source,
    }
}

fn topic<M: RosMessage>(node: &mut Node, name: &str) -> Result<rustdds::Topic, Error> {
    let n = Name::parse(name).map_err(|source| Error::Name {
        name: name.into(),
        source,
    })?;
    node.create_topic(&n, type_name::<M>(), &qos())
        .map_err(endpoint(name, "topic"))
}

pub fn publisher<M: WireMessage>(node: &mut Node, name: &str) -> Result<Publisher<M>, Error> {
    let t = topic::<M>(node, name)?;
    node.create_publisher(&t, None)
        .map_err(endpoint(name, "publisher"))
}

pub fn subscription<M: WireMessage + 'static>(
    node: &mut Node,
    name: &str,
) -> Result<Subscription<M>, Error> {
    let t = topic::<M>(node, name)?;
    node.create_subscription(&t, None)
        .map_err(endpoint(name, "subscription"))
}

/// A reader of a lockstep topic (an agent's observations, the simulator's actions). It asks for
/// best-effort delivery, which every writer matches, reliable ones included, so what goes on
/// the wire as offered stays the interface's reliable QoS. A reliable writer piggybacks a
/// heartbeat on every sample and a reliable reader answers each with an ACKNACK: asking for
/// best effort drops those, about half the datagrams of a step. The lockstep repairs a lost
/// sample itself: the simulator sends an unanswered observation again after its `resend`
/// period, and an agent answers a repeated observation with the action it sent.
pub fn lockstep_subscription<M: WireMessage + 'static>(
    node: &mut Node,
    name: &str,
) -> Result<Subscription<M>, Error> {
    let t = topic::<M>(node, name)?;
    node.create_subscription(&t, Some(qos().reliability_best_effort()))
        .map_err(endpoint(name, "subscription"))
}

/// Publishes, retrying while the writer's history is full (`WouldBlock`), up to `patience`.
pub fn publish<M: WireMessage>(
    p: &Publisher<M>,
    msg: M,
    patience: std::time::Duration,
) -> Result<(), Error> {
    let start = std::time::Instant::now();
    let mut msg = msg;
    loop {
        match p.publish(msg) {
            Ok(()) => return Ok(()),
            Err(ros2_client::WriteError::WouldBlock { data }) if start.elapsed() < patience => {
                msg = data;
                std::thread::sleep(std::time::Duration::from_micros(200));
            }
            Err(e) => {
                return Err(Error::Publish {
                    type_name: M::TYPE_NAME,
                    source: without_data(e),
                });
            }
        }
    }
}

/// The server of service `S` at `name` (absolute), on the services' QoS (reliable, volatile,
/// keep-last 10: the interface's). Requests are taken with `receive_request`, which never
/// blocks, from the node's own loop.
pub fn server<S: msgs::RosService>(
    node: &mut Node,
    name: &str,
) -> Result<ros2_client::Server<S::Request, S::Response>, Error>
where
    S::Request: ros2_client::Message + 'static,
    S::Response: ros2_client::Message + 'static,
{
    let n = Name::parse(name).map_err(|source| Error::Name {
        name: name.into(),
        source,
    })?;
    node.create_server::<S::Request, S::Response>(
        ros2_client::ServiceMapping::Enhanced,
        &n,
        &ros2_client::ServiceTypeName::new(S::PACKAGE, S::NAME),
        qos(),
        qos(),
    )
    .map_err(endpoint(name, "service server"))
}

/// Every request waiting on `server` (never blocks); one that does not decode is logged.
pub fn requests<Req, Resp>(
    server: &ros2_client::Server<Req, Resp>,
    service: &str,
) -> Vec<(ros2_client::service::RmwRequestId, Req)>
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    let mut out = Vec::new();
    loop {
        match server.receive_request() {
            Ok(Some(r)) => out.push(r),
            Ok(None) => return out,
            Err(e) => tracing::warn!("{service}: undecodable request: {e}"),
        }
    }
}

/// Answers request `id`; a response that cannot be sent is logged.
pub fn respond<Req, Resp>(
    server: &ros2_client::Server<Req, Resp>,
    service: &str,
    id: ros2_client::service::RmwRequestId,
    response: Resp,
) where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    if let Err(e) = server.send_response(id, response) {
        tracing::warn!("{service}: cannot send the response: {e:?}");
    }
}
