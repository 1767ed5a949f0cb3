//! The topic names of the ROS interface and their one QoS ([`INTERFACE_QOS`]), shared by the
//! nodes (over DDS) and the bags (in `offered_qos_profiles`).

pub const CLOCK: &str = "/clock";
pub const ENV_STATE: &str = "/env/state";
pub const ENV_MARKERS: &str = "/env/markers";
pub const LEARNER_PROGRESS: &str = "/learner/progress";

/// The last part of an agent's observation topic, `/<agent_id>/observation`.
pub const OBSERVATION_LEAF: &str = "observation";
/// The last part of an agent's action topic, `/<agent_id>/action`.
pub const ACTION_LEAF: &str = "action";

/// Whether a sample is resent until acknowledged.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reliability {
    Reliable,
    BestEffort,
}

/// Whether a late subscriber is given samples published before it joined.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Durability {
    Volatile,
    TransientLocal,
}

/// A topic's QoS, in the terms rosbag2 and DDS share: the one definition that the nodes turn
/// into DDS QoS and the bags write as `offered_qos_profiles`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Qos {
    pub reliability: Reliability,
    pub durability: Durability,
    /// Keep-last history of this many samples.
    pub depth: usize,
}

/// The QoS of every topic of the interface: reliable, volatile, keep-last 10 (rclcpp's and
/// rclpy's default profile, so `ros2 topic echo` and RViz match it as they are).
pub const INTERFACE_QOS: Qos = Qos {
    reliability: Reliability::Reliable,
    durability: Durability::Volatile,
    depth: 10,
};

/// The history depth of [`INTERFACE_QOS`].
pub const QOS_DEPTH: usize = INTERFACE_QOS.depth;

/// `/<agent_id>/<leaf>`: one of an agent's own topics.
pub fn agent_topic(agent_id: &str, leaf: &str) -> String {
    format!("/{agent_id}/{leaf}")
}

/// `/<agent_id>/observation`.
pub fn observation(agent_id: &str) -> String {
    agent_topic(agent_id, OBSERVATION_LEAF)
}

/// `/<agent_id>/action`.
pub fn action(agent_id: &str) -> String {
    agent_topic(agent_id, ACTION_LEAF)
}

/// The simulation time a message belongs to: its bag publish time, and what a replay paces by.
pub trait SimStamped {
    fn sim_time(&self) -> crate::builtin_interfaces::Time;
}

macro_rules! stamped_by_header {
    ($($t:ty),*) => {$(
        impl SimStamped for $t {
            fn sim_time(&self) -> crate::builtin_interfaces::Time {
                self.header.stamp
            }
        }
    )*};
}
stamped_by_header!(
    crate::mcaa_msgs::AgentObservation,
    crate::mcaa_msgs::AgentAction,
    crate::mcaa_msgs::EnvState,
    crate::mcaa_msgs::TrainingProgress
);

impl SimStamped for crate::rosgraph_msgs::Clock {
    fn sim_time(&self) -> crate::builtin_interfaces::Time {
        self.clock
    }
}

impl SimStamped for crate::visualization_msgs::MarkerArray {
    fn sim_time(&self) -> crate::builtin_interfaces::Time {
        self.markers
            .first()
            .map(|m| m.header.stamp)
            .unwrap_or_default()
    }
}

/// Calls `$m!(Type)` for every message type that the interface puts on a topic, and gathers
/// the results in an array: the one list of what `mcaa record` can subscribe to and `mcaa bag
/// replay` can publish. A type added to the interface is added here, beside its `SimStamped`.
#[macro_export]
macro_rules! topic_types {
    ($m:ident) => {
        [
            $m!($crate::rosgraph_msgs::Clock),
            $m!($crate::mcaa_msgs::EnvState),
            $m!($crate::visualization_msgs::MarkerArray),
            $m!($crate::mcaa_msgs::AgentObservation),
            $m!($crate::mcaa_msgs::AgentAction),
            $m!($crate::mcaa_msgs::TrainingProgress),
        ]
    };
}
