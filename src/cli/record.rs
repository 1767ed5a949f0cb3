//! `mcaa record`: a DDS subscriber that records topics to a bag, like `ros2 bag record`
//! (`nodes::transport::Recorder`): every topic of a known type as it appears, or only the
//! `--topics` named, until Ctrl-C, SIGTERM or `--duration`.

use anyhow::{Result, bail};
use clap::Args;
use nodes::transport::{RecordOptions, Recorder};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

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

pub fn run(args: RecordArgs) -> Result<()> {
    let duration = match args.duration {
        Some(d) if !(d.is_finite() && d > 0.0) => {
            bail!("--duration must be a positive number of seconds, not {d}")
        }
        d => d.map(Duration::from_secs_f64),
    };
    let settings = nodes::DdsSettings::from_env()?;
    let ctx = settings.context()?;
    let custom = BTreeMap::from([
        ("recorder".to_string(), "mcaa record".to_string()),
        ("ros_domain_id".to_string(), settings.domain_id.to_string()),
    ]);
    let options = RecordOptions {
        topics: args.topics,
        duration,
        max_messages: args.max_messages,
    };
    let recorder = Recorder::create(&ctx, &args.out, custom, options)?;
    eprintln!(
        "recording to {} (domain {}); Ctrl-C stops",
        args.out.display(),
        settings.domain_id
    );
    let meta = recorder.run(&nodes::stop_on_signals())?;
    eprintln!(
        "recorded {} messages on {} topics to {}",
        meta.message_count,
        meta.topics.len(),
        args.out.display()
    );
    Ok(())
}
