//! The topic names of the ROS interface and their one QoS, shared by the nodes (over DDS) and
//! the bags (in `offered_qos_profiles`).

pub const CLOCK: &str = "/clock";
pub const ENV_STATE: &str = "/env/state";
pub const ENV_MARKERS: &str = "/env/markers";
pub const LEARNER_PROGRESS: &str = "/learner/progress";

/// Every topic is reliable, volatile and keeps the last `QOS_DEPTH` samples.
pub const QOS_DEPTH: usize = 10;

/// `/<agent_id>/observation`.
pub fn observation(agent_id: &str) -> String {
    format!("/{agent_id}/observation")
}

/// `/<agent_id>/action`.
pub fn action(agent_id: &str) -> String {
    format!("/{agent_id}/action")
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
