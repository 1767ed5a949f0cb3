//! The bag writer, reader and recovery on small hand-made bags.

use bags::{Bag, BagError, BagOptions, BagWriter, recover};
use msgs::builtin_interfaces::Time;
use msgs::mcaa_msgs::AgentAction;
use msgs::rosgraph_msgs::Clock;
use std::path::PathBuf;
use std::time::Duration;

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bags-it-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn action(step: u32) -> AgentAction {
    AgentAction {
        agent_id: "rover_0".into(),
        step,
        data: vec![0.5, -1.0, step as f32],
        ..Default::default()
    }
}

fn write_some(dir: &std::path::Path, options: BagOptions, n: u32) -> BagWriter {
    let mut w = BagWriter::create(dir, options, Default::default()).unwrap();
    for s in 0..n {
        w.write(
            "/clock",
            &Clock {
                clock: Time::from_secs(s),
            },
            Time::from_secs(s),
        )
        .unwrap();
        w.write("/rover_0/action", &action(s), Time::from_secs(s))
            .unwrap();
    }
    w
}

#[test]
fn metadata_yaml_agrees_with_the_file() {
    let dir = scratch("meta");
    // Topics of different counts (5 actions, 7 clocks), so that a count on the wrong topic shows.
    let mut w = write_some(&dir, BagOptions::default(), 5);
    for s in 5..7 {
        let c = Clock {
            clock: Time::from_secs(s),
        };
        w.write("/clock", &c, Time::from_secs(s)).unwrap();
    }
    let meta = w.finish().unwrap();
    let bag = Bag::open(&dir).unwrap();
    assert_eq!(meta.message_count, 12);
    assert_eq!(bag.message_count(), 12);
    let yaml = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    assert!(yaml.contains("  version: 9\n") && yaml.contains("\n  message_count: 12\n"));
    // Each topic's entry carries its own count (not the bag's), and the file's entry the total.
    let mut per_topic = Vec::new();
    let mut name = None;
    for line in yaml.lines() {
        if let Some(n) = line.strip_prefix("        name: ") {
            name = Some(n.trim_matches('"').to_string());
        } else if let Some(c) = line.strip_prefix("      message_count: ")
            && let Some(n) = name.take()
        {
            per_topic.push((n, c.parse::<u64>().unwrap()));
        }
    }
    per_topic.sort();
    assert_eq!(
        per_topic,
        [
            ("/clock".to_string(), 7),
            ("/rover_0/action".to_string(), 5)
        ],
        "{yaml}"
    );
    // Each topic's type hash, as Jazzy's rosbag2 writes it (rosgraph_msgs/Clock's is Jazzy's
    // own, from its share/rosgraph_msgs/msg/Clock.json).
    assert!(
        yaml.contains("        type_description_hash: \"RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564\"\n"),
        "{yaml}"
    );
    let action_hash = format!(
        "        type_description_hash: \"{}\"\n",
        <AgentAction as msgs::RosMessage>::type_hash()
    );
    assert!(yaml.contains(&action_hash), "{yaml}");
    assert!(
        yaml.contains("  files:\n") && yaml.trim_end().contains("      message_count: 12\n"),
        "{yaml}"
    );
    assert!(yaml.contains(&format!("    - \"{}\"", meta.file_name)));
    let (start, end) = bag.log_span();
    assert_eq!((meta.starting_time, meta.duration), (start, end - start));
    for t in bag.topics() {
        let m = meta.topics.iter().find(|m| m.name == t.name).unwrap();
        assert_eq!(
            (m.count, m.type_name.as_str()),
            (t.count, t.type_name.as_str())
        );
        assert!(yaml.contains(&format!("name: \"{}\"", t.name)));
    }
    // Publish time is the simulation time given; log times never go back.
    let mut last = 0;
    let mut publish = Vec::new();
    bag.for_each(|r| {
        assert!(r.log_time >= last);
        last = r.log_time;
        if r.topic == "/clock" {
            publish.push(r.publish_time);
        }
        Ok(())
    })
    .unwrap();
    assert_eq!(
        publish,
        (0..7).map(|s| s * 1_000_000_000).collect::<Vec<u64>>()
    );
    let actions: Vec<AgentAction> = bag.read("/rover_0/action").unwrap();
    assert_eq!(actions[3], action(3));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_dropped_writer_still_finishes_its_bag() {
    let dir = scratch("drop");
    drop(write_some(&dir, BagOptions::default(), 3));
    assert_eq!(Bag::open(&dir).unwrap().message_count(), 6);
    assert!(dir.join("metadata.yaml").exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_topic_keeps_its_type_and_a_bag_its_directory() {
    let dir = scratch("clash");
    let mut w = write_some(&dir, BagOptions::default(), 1);
    let e = w.write("/clock", &action(0), Time::default()).unwrap_err();
    assert!(matches!(e, BagError::TypeClash(..)), "{e}");
    w.finish().unwrap();
    let again = BagWriter::create(&dir, BagOptions::default(), Default::default());
    assert!(matches!(again, Err(BagError::Exists(_))));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn chunks_close_on_size_and_on_age() {
    // By size: 64 KiB chunks of ~60-byte messages hold about a thousand each.
    let dir = scratch("size");
    let opts = BagOptions {
        chunk_bytes: 64 * 1024,
        chunk_age: Duration::from_secs(3600),
        ..Default::default()
    };
    write_some(&dir, opts, 5000).finish().unwrap();
    let chunks = Bag::open(&dir).unwrap().chunk_count();
    assert!((5..=12).contains(&chunks), "{chunks} chunks");
    // By age: a chunk older than chunk_age closes at the next message.
    let dir2 = scratch("age");
    let opts = BagOptions {
        chunk_age: Duration::ZERO,
        ..Default::default()
    };
    write_some(&dir2, opts, 20).finish().unwrap();
    assert_eq!(Bag::open(&dir2).unwrap().chunk_count(), 40);
    std::fs::remove_dir_all(&dir).ok();
    std::fs::remove_dir_all(&dir2).ok();
}

#[test]
fn recovering_a_complete_bag_keeps_every_message() {
    let dir = scratch("whole");
    write_some(&dir, BagOptions::default(), 50)
        .finish()
        .unwrap();
    let before: Vec<AgentAction> = Bag::open(&dir).unwrap().read("/rover_0/action").unwrap();
    let r = recover(&dir).unwrap();
    assert_eq!((r.messages, r.stopped_at.is_none()), (100, true));
    assert!(r.damaged.exists());
    let after: Vec<AgentAction> = Bag::open(&dir).unwrap().read("/rover_0/action").unwrap();
    assert_eq!(before, after);
    // A second recovery would overwrite the kept original: refused.
    assert!(matches!(recover(&dir), Err(BagError::Exists(_))));
    std::fs::remove_dir_all(&dir).ok();
}
