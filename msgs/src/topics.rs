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
