//! `metadata.yaml`, rosbag2's description of a bag (version 9, as ROS 2 Jazzy writes it): what
//! `ros2 bag info` prints and what `rosbags` opens the bag by. Written from the writer's own
//! counts, so it agrees with the MCAP file's statistics exactly.

use crate::error::BagError;
use std::collections::BTreeMap;
use std::path::Path;

/// One topic's entry.
#[derive(Clone, Debug, PartialEq)]
pub struct TopicMetadata {
    pub name: String,
    /// `pkg/msg/Type`.
    pub type_name: String,
    /// The YAML list of QoS profiles, exactly as in the MCAP channel's metadata.
    pub offered_qos_profiles: String,
    pub count: u64,
}

/// What `metadata.yaml` says of a one-file bag.
#[derive(Clone, Debug, PartialEq)]
pub struct FileMetadata {
    pub file_name: String,
    /// Log time of the first message, ns since the epoch.
    pub starting_time: u64,
    /// From the first message's log time to the last's, ns.
    pub duration: u64,
    pub message_count: u64,
    pub topics: Vec<TopicMetadata>,
    pub custom: BTreeMap<String, String>,
}

/// A YAML double-quoted scalar (JSON's string escapes are YAML's).
fn quoted(s: &str) -> String {
    serde_json::to_string(s).expect("a string always serialises")
}

fn indented(text: &str, pad: &str) -> String {
    text.lines()
        .map(|l| format!("{pad}{l}\n"))
        .collect::<String>()
}

/// The text of `metadata.yaml`.
pub fn render(m: &FileMetadata) -> String {
    use std::fmt::Write;
    let mut y = String::new();
    // Writing to a String cannot fail.
    let _ = (|| -> std::fmt::Result {
        writeln!(y, "rosbag2_bagfile_information:")?;
        writeln!(y, "  version: 9")?;
        writeln!(y, "  storage_identifier: mcap")?;
        writeln!(y, "  duration:\n    nanoseconds: {}", m.duration)?;
        writeln!(
            y,
            "  starting_time:\n    nanoseconds_since_epoch: {}",
            m.starting_time
        )?;
        writeln!(y, "  message_count: {}", m.message_count)?;
        if m.topics.is_empty() {
            writeln!(y, "  topics_with_message_count: []")?;
        } else {
            writeln!(y, "  topics_with_message_count:")?;
        }
        for t in &m.topics {
            writeln!(y, "    - topic_metadata:")?;
            writeln!(y, "        name: {}", quoted(&t.name))?;
            writeln!(y, "        type: {}", quoted(&t.type_name))?;
            writeln!(y, "        serialization_format: cdr")?;
            if t.offered_qos_profiles.trim().is_empty() {
                writeln!(y, "        offered_qos_profiles: []")?;
            } else {
                writeln!(y, "        offered_qos_profiles:")?;
                y.push_str(&indented(&t.offered_qos_profiles, "          "));
            }
            // Jazzy's rosbag2 writes the type's RIHS01 hash here; empty for a type mcaa does
            // not define (a recording of another package's topic).
            let hash = msgs::type_hash::type_hash_of(&t.type_name).unwrap_or("");
            writeln!(y, "        type_description_hash: {}", quoted(hash))?;
            writeln!(y, "      message_count: {}", t.count)?;
        }
        writeln!(y, "  compression_format: \"\"")?;
        writeln!(y, "  compression_mode: \"\"")?;
        writeln!(y, "  relative_file_paths:\n    - {}", quoted(&m.file_name))?;
        writeln!(y, "  files:\n    - path: {}", quoted(&m.file_name))?;
        writeln!(
            y,
            "      starting_time:\n        nanoseconds_since_epoch: {}",
            m.starting_time
        )?;
        writeln!(y, "      duration:\n        nanoseconds: {}", m.duration)?;
        writeln!(y, "      message_count: {}", m.message_count)?;
        if m.custom.is_empty() {
            writeln!(y, "  custom_data: {{}}")?;
        } else {
            writeln!(y, "  custom_data:")?;
            for (k, v) in &m.custom {
                writeln!(y, "    {}: {}", quoted(k), quoted(v))?;
            }
        }
        writeln!(y, "  ros_distro: jazzy")
    })();
    y
}

/// Writes `text` to `path` through a temporary file and a rename: never half a file.
pub fn write_atomically(path: &Path, text: &str) -> Result<(), BagError> {
    let tmp = path.with_extension("yaml.tmp");
    std::fs::write(&tmp, text).map_err(BagError::io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(BagError::io(path))
}
