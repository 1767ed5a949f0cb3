//! The recorder: every topic of a known type as discovery finds it (or only the ones named),
//! into a bag, until stopped, a duration or a message count.

use super::wire::{self, Tap};
use crate::Error;
use bags::{BagOptions, BagWriter, FileMetadata};
use std::collections::{BTreeMap, HashSet};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What to record and when to stop.
#[derive(Clone, Debug, Default)]
pub struct RecordOptions {
    /// Absolute topic names (`/env/state`); every topic of a known type when empty.
    pub topics: Vec<String>,
    /// Stop after this long.
    pub duration: Option<Duration>,
    /// Stop once this many messages are recorded.
    pub max_messages: Option<u64>,
}

/// A bag being recorded from DDS.
pub struct Recorder {
    ctx: ros2_client::Context,
    node: ros2_client::Node,
    bag: BagWriter,
    options: RecordOptions,
    wanted: HashSet<String>,
    taps: Vec<Box<dyn Tap>>,
    seen: HashSet<String>,
}

/// `rt/env/state` -> `/env/state`: the ROS name of a DDS topic, if it is a ROS topic.
fn ros_name(dds: &str) -> Option<String> {
    dds.strip_prefix("rt/").map(|n| format!("/{n}"))
}

impl Recorder {
    /// A recorder into a new bag at `out` (it must not exist, or be empty), whose metadata
    /// says `custom`. Refuses relative topic names before creating anything.
    pub fn create(
        ctx: &ros2_client::Context,
        out: &Path,
        custom: BTreeMap<String, String>,
        options: RecordOptions,
    ) -> Result<Recorder, Error> {
        if let Some(t) = options.topics.iter().find(|t| !t.starts_with('/')) {
            return Err(Error::RelativeTopic(t.clone()));
        }
        let node = crate::topics::new_node(ctx, "/", "mcaa_recorder")?;
        let bag = BagWriter::create(out, BagOptions::default(), custom)?;
        Ok(Recorder {
            ctx: ctx.clone(),
            node,
            bag,
            wanted: options.topics.iter().cloned().collect(),
            options,
            taps: Vec::new(),
            seen: HashSet::new(),
        })
    }

    /// Subscribes to the topics discovered since the last look.
    fn scan(&mut self) {
        for t in self.ctx.discovered_topics() {
            let Some(name) = ros_name(&t.name) else {
                continue;
            };
            if self.seen.contains(&name)
                || (!self.wanted.is_empty() && !self.wanted.contains(&name))
            {
                continue;
            }
            self.seen.insert(name.clone());
            match wire::by_dds_type(&t.type_name).map(|k| k.tap(&mut self.node, &name)) {
                Some(Ok(tap)) => {
                    tracing::info!(topic = %name, "recording");
                    self.taps.push(tap);
                }
                Some(Err(e)) => tracing::warn!(topic = %name, "cannot subscribe: {e}"),
                None => {
                    tracing::info!(topic = %name, "type {} not recordable: skipped", t.type_name)
                }
            }
        }
    }

    /// Records until `stop` is set or the options' duration or count is reached, then finishes
    /// the bag (also when a write failed: what was recorded stays readable).
    pub fn run(mut self, stop: &AtomicBool) -> Result<FileMetadata, Error> {
        let deadline = self.options.duration.map(|d| Instant::now() + d);
        let mut last_scan: Option<Instant> = None;
        let mut result = Ok(());
        'record: while !stop.load(Ordering::Relaxed) && deadline.is_none_or(|d| Instant::now() < d)
        {
            if last_scan.is_none_or(|t| t.elapsed() >= Duration::from_millis(100)) {
                self.scan();
                last_scan = Some(Instant::now());
            }
            let mut taken = 0;
            for tap in &mut self.taps {
                match tap.drain(&mut self.bag) {
                    Ok(n) => taken += n,
                    Err(e) => {
                        result = Err(e);
                        break 'record;
                    }
                }
            }
            if self
                .options
                .max_messages
                .is_some_and(|m| self.bag.message_count() >= m)
            {
                break;
            }
            if taken == 0 {
                std::thread::sleep(Duration::from_millis(2));
            }
        }
        let meta = self.bag.finish()?;
        result?;
        Ok(meta)
    }
}
