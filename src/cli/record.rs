//! `mcaa record`: a DDS subscriber that records topics to a bag, like `ros2 bag record`. It
//! watches discovery and subscribes to every topic of a known type as it appears (or only to
//! the `--topics` named), until Ctrl-C, SIGTERM or `--duration`.

use super::wire::{self, Tap};
use anyhow::{Result, bail};
use bags::{BagOptions, BagWriter};
use clap::Args;
use std::collections::{BTreeMap, HashSet};
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

#[derive(Args, Debug)]
pub struct RecordArgs {
    /// The bag to write: a rosbag2 directory, created (it must not exist, or be empty).
    #[arg(long)]
    pub out: PathBuf,
    /// Topics to record (e.g. /env/state /rover_0/action); every topic of a known type if none.
    #[arg(long, num_args = 1..)]
    pub topics: Vec<String>,
    /// Stop after this many seconds.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Stop once this many messages are recorded.
    #[arg(long)]
    pub max_messages: Option<u64>,
}

/// `rt/env/state` -> `/env/state`: the ROS name of a DDS topic, if it is a ROS topic.
fn ros_name(dds: &str) -> Option<String> {
    dds.strip_prefix("rt/").map(|n| format!("/{n}"))
}

pub fn run(args: RecordArgs) -> Result<()> {
    if let Some(d) = args.duration
        && !(d.is_finite() && d > 0.0)
    {
        bail!("--duration must be a positive number of seconds, not {d}");
    }
    for t in &args.topics {
        if !t.starts_with('/') {
            bail!("topic {t:?}: names are absolute, e.g. /env/state");
        }
    }
    let wanted: HashSet<String> = args.topics.iter().cloned().collect();
    let settings = nodes::DdsSettings::from_env()?;
    let ctx = settings.context()?;
    let mut node = nodes::topics::new_node(&ctx, "/", "mcaa_recorder")?;
    let custom = BTreeMap::from([
        ("recorder".to_string(), "mcaa record".to_string()),
        ("ros_domain_id".to_string(), settings.domain_id.to_string()),
    ]);
    let mut bag = BagWriter::create(&args.out, BagOptions::default(), custom)?;
    let stop = nodes::stop_on_signals();
    let deadline = args
        .duration
        .map(|d| Instant::now() + Duration::from_secs_f64(d));
    let mut taps: Vec<Box<dyn Tap>> = Vec::new();
    let mut seen: HashSet<String> = HashSet::new();
    let mut last_scan: Option<Instant> = None;
    eprintln!(
        "recording to {} (domain {}); Ctrl-C stops",
        args.out.display(),
        settings.domain_id
    );
    let mut result = Ok(());
    while !stop.load(Ordering::Relaxed) && deadline.is_none_or(|d| Instant::now() < d) {
        if last_scan.is_none_or(|t| t.elapsed() >= Duration::from_millis(100)) {
            for t in ctx.discovered_topics() {
                let Some(name) = ros_name(&t.name) else {
                    continue;
                };
                if seen.contains(&name) || (!wanted.is_empty() && !wanted.contains(&name)) {
                    continue;
                }
                seen.insert(name.clone());
                match wire::tap_for(&mut node, &name, &t.type_name) {
                    Some(Ok(tap)) => {
                        tracing::info!(topic = %name, "recording");
                        taps.push(tap);
                    }
                    Some(Err(e)) => tracing::warn!(topic = %name, "cannot subscribe: {e}"),
                    None => {
                        tracing::info!(topic = %name, "type {} not recordable: skipped", t.type_name)
                    }
                }
            }
            last_scan = Some(Instant::now());
        }
        let mut taken = 0;
        for tap in &mut taps {
            match tap.drain(&mut bag) {
                Ok(n) => taken += n,
                Err(e) => {
                    result = Err(e);
                    break;
                }
            }
        }
        if result.is_err() {
            break;
        }
        if args.max_messages.is_some_and(|m| bag.message_count() >= m) {
            break;
        }
        if taken == 0 {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    let count = bag.message_count();
    let meta = bag.finish()?;
    result?;
    eprintln!(
        "recorded {count} messages on {} topics to {}",
        meta.topics.len(),
        args.out.display()
    );
    Ok(())
}
