//! `offered_qos_profiles`: the QoS a topic was offered with, as rosbag2 (Jazzy) writes it. The
//! same text goes into the MCAP channel's metadata and `metadata.yaml`; `rosbags` compares the
//! two and silently reads nothing from a channel where they differ.

use msgs::topics::{Durability, INTERFACE_QOS, Qos, Reliability};

/// The largest DDS duration, rosbag2's "infinite" (deadline, lifespan, lease).
const INFINITE: &str = "sec: 9223372036\n    nsec: 854775807";

/// `qos` as rosbag2 writes an offered profile: a YAML list of one entry with `indent` spaces
/// before each line.
pub fn offered_qos_profiles(qos: &Qos, indent: usize) -> String {
    let depth = qos.depth;
    let reliability = match qos.reliability {
        Reliability::Reliable => "reliable",
        Reliability::BestEffort => "best_effort",
    };
    let durability = match qos.durability {
        Durability::Volatile => "volatile",
        Durability::TransientLocal => "transient_local",
    };
    let text = format!(
        "- history: keep_last\n  depth: {depth}\n  reliability: {reliability}\n  \
         durability: {durability}\n  deadline:\n    {INFINITE}\n  lifespan:\n    {INFINITE}\n  \
         liveliness: automatic\n  liveliness_lease_duration:\n    {INFINITE}\n  \
         avoid_ros_namespace_conventions: false"
    );
    let pad = " ".repeat(indent);
    text.lines()
        .map(|l| format!("{pad}{l}"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The interface's profile ([`INTERFACE_QOS`]), as the MCAP channel metadata carries it.
pub fn interface_profile() -> String {
    offered_qos_profiles(&INTERFACE_QOS, 0)
}
