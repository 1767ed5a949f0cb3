//! `mcaa bag replay`: a bag's messages published again over DDS, paced by their simulation time
//! (`nodes::transport::play`), with a progress bar.

use anyhow::{Result, bail};
use bags::Bag;
use nodes::transport::{PlayOptions, play};
use std::path::Path;
use std::time::Duration;

pub fn run(path: &Path, rate: f64, delay: f64) -> Result<()> {
    if !(rate.is_finite() && rate > 0.0) {
        bail!("--rate must be a positive number, not {rate}");
    }
    if !(delay.is_finite() && delay >= 0.0) {
        bail!("--delay must be zero or more seconds, not {delay}");
    }
    let bag = Bag::open(path)?;
    let ctx = nodes::DdsSettings::from_env()?.context()?;
    let bar = indicatif::ProgressBar::new(bag.message_count()).with_style(
        indicatif::ProgressStyle::with_template(
            "replay {bar:40} {pos}/{len} messages, sim time {msg}",
        )
        .unwrap(),
    );
    let options = PlayOptions {
        rate,
        delay: Duration::from_secs_f64(delay),
    };
    let summary = play(&ctx, &bag, options, &nodes::stop_on_signals(), |m| {
        bar.inc(1);
        bar.set_message(format!("{:.0} s", m.publish_time as f64 / 1e9));
    })?;
    bar.finish_and_clear();
    eprintln!(
        "replayed {} messages in {:.1} s",
        summary.sent,
        summary.elapsed.as_secs_f64()
    );
    Ok(())
}
