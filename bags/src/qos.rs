//! `offered_qos_profiles`: the QoS a topic was offered with, as rosbag2 (Jazzy) writes it. The
//! same text goes into the MCAP channel's metadata and `metadata.yaml`; `rosbags` compares the
//! two and silently reads nothing from a channel where they differ.

/// The largest DDS duration, rosbag2's "infinite" (deadline, lifespan, lease).
const INFINITE: &str = "sec: 9223372036\n    nsec: 854775807";

/// The profile of every topic of the ROS interface: reliable, volatile, keep-last `depth`, as a
/// YAML list of one entry with `indent` spaces before each line.
pub fn offered_qos_profiles(depth: usize, indent: usize) -> String {
    let text = format!(
        "- history: keep_last\n  depth: {depth}\n  reliability: reliable\n  \
         durability: volatile\n  deadline:\n    {INFINITE}\n  lifespan:\n    {INFINITE}\n  \
         liveliness: automatic\n  liveliness_lease_duration:\n    {INFINITE}\n  \
         avoid_ros_namespace_conventions: false"
    );
    let pad = " ".repeat(indent);
    text.lines()
        .map(|l| format!("{pad}{l}"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The interface's profile, as the MCAP channel metadata carries it.
pub fn interface_profile() -> String {
    offered_qos_profiles(msgs::topics::QOS_DEPTH, 0)
}
