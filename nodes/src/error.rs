//! The one error of the nodes: settings, DDS entities, a bundle's slots, the lockstep and the
//! transport between DDS and bags, each with its cause kept as `source()`.

use std::time::Duration;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("ROS_DOMAIN_ID={0:?}: expected a whole number from 0 to 232")]
    DomainId(String),
    #[error(
        "ROS_AUTOMATIC_DISCOVERY_RANGE={0:?}: expected LOCALHOST (the default), SUBNET, SYSTEM_DEFAULT or OFF"
    )]
    Range(String),
    #[error(
        "ROS_STATIC_PEERS: {0:?} is on another host, and RustDDS 0.15 has no unicast initial peers \
         to reach it; peers on this machine (127.0.0.1, localhost) are honoured, and \
         ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET reaches other hosts by multicast"
    )]
    StaticPeer(String),
    #[error("cannot start DDS: {0}")]
    Participant(#[source] rustdds::dds::CreateError),
    #[error("cannot start ROS 2 on DDS: {0}")]
    Context(#[source] ros2_client::CreateError),
    #[error("bad ROS name {name:?}: {source}")]
    Name {
        name: String,
        #[source]
        source: ros2_client::names::NameError,
    },
    #[error("cannot create node {name}: {source}")]
    Node {
        name: String,
        #[source]
        source: ros2_client::NodeCreateError,
    },
    #[error("cannot create the {what} of {topic}: {source}")]
    Endpoint {
        topic: String,
        what: &'static str,
        #[source]
        source: ros2_client::CreateError,
    },
    #[error("cannot publish a {type_name}: {source}")]
    Publish {
        type_name: &'static str,
        #[source]
        source: ros2_client::WriteError<()>,
    },
    #[error("{what}: {source}")]
    Io {
        what: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("the bundle has no slot {slot:?}; its slots are {known}")]
    UnknownSlot { slot: String, known: String },
    #[error("no observation arrived within {0:?}: is the simulator running on this domain?")]
    NoSimulator(Duration),
    #[error(transparent)]
    Sim(#[from] env_sim::Error),
    #[error(transparent)]
    Policies(#[from] policies::Error),
    #[error(transparent)]
    Bag(#[from] bags::BagError),
    #[error("cannot decode a {type_name} sample: {source}")]
    Decode {
        type_name: &'static str,
        #[source]
        source: msgs::Error,
    },
    #[error("topic {0:?}: names are absolute, e.g. /env/state")]
    RelativeTopic(String),
    #[error("the rate must be a positive number, not {0}")]
    Rate(f64),
    #[error("{arg}: {reason}")]
    RosArgument { arg: String, reason: String },
    #[error("params file {path}: {reason}")]
    ParamsFile {
        path: std::path::PathBuf,
        reason: String,
    },
    #[error("parameter {name:?} of {node}: {reason}")]
    Parameter {
        node: String,
        name: String,
        reason: String,
    },
    #[error("a managed agent serves the slots it is named: give them with --slot")]
    ManagedWithoutSlots,
    #[error("interrupted")]
    Interrupted,
    #[error("DDS security: {0}")]
    Security(String),
}

impl Error {
    /// An `Io` error's maker, for `map_err`.
    pub(crate) fn io(what: &'static str) -> impl FnOnce(std::io::Error) -> Error {
        move |source| Error::Io { what, source }
    }
}

/// A write error without the sample it gives back (what a caller keeps is the cause).
pub(crate) fn without_data<D>(e: ros2_client::WriteError<D>) -> ros2_client::WriteError<()> {
    use ros2_client::WriteError as W;
    match e {
        W::Serialization { reason, .. } => W::Serialization { reason, data: () },
        W::Poisoned { reason, .. } => W::Poisoned { reason, data: () },
        W::Io(e) => W::Io(e),
        W::WouldBlock { .. } => W::WouldBlock { data: () },
        W::Internal { reason } => W::Internal { reason },
        W::Middleware { reason, .. } => W::Middleware { reason, data: () },
    }
}
