//! `mcaa bag replay`: a bag's messages published again over DDS, paced by their simulation time
//! (the bag's publish time), as `ros2 bag play` does with `/clock`: the bag's own `/clock`
//! messages go out with the rest.

use super::wire::{self, Player};
use anyhow::{Result, bail};
use bags::Bag;
use std::collections::HashMap;
use std::path::Path;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

pub fn run(path: &Path, rate: f64, delay: f64) -> Result<()> {
    if !(rate.is_finite() && rate > 0.0) {
        bail!("--rate must be a positive number, not {rate}");
    }
    if !(delay.is_finite() && delay >= 0.0) {
        bail!("--delay must be zero or more seconds, not {delay}");
    }
    let bag = Bag::open(path)?;
    let settings = nodes::DdsSettings::from_env()?;
    let ctx = settings.context()?;
    let mut node = nodes::topics::new_node(&ctx, "/", "mcaa_bag_player")?;
    let mut players: HashMap<String, Box<dyn Player>> = HashMap::new();
    for t in bag.topics() {
        match wire::player_for(&mut node, &t.name, &t.type_name) {
            Some(p) => {
                players.insert(t.name.clone(), p?);
            }
            None => {
                tracing::warn!(topic = %t.name, "type {} cannot be replayed: skipped", t.type_name)
            }
        }
    }
    let stop = nodes::stop_on_signals();
    std::thread::sleep(Duration::from_secs_f64(delay));
    let bar = indicatif::ProgressBar::new(bag.message_count()).with_style(
        indicatif::ProgressStyle::with_template(
            "replay {bar:40} {pos}/{len} messages, sim time {msg}",
        )
        .unwrap(),
    );
    let start = Instant::now();
    let mut first_sim: Option<u64> = None;
    let mut sent = 0u64;
    bag.for_each(|m| {
        if stop.load(Ordering::Relaxed) {
            return Err(bags::BagError::Stopped);
        }
        let first = *first_sim.get_or_insert(m.publish_time);
        let due = Duration::from_secs_f64(m.publish_time.saturating_sub(first) as f64 / 1e9 / rate);
        if let Some(wait) = due.checked_sub(start.elapsed()) {
            std::thread::sleep(wait);
        }
        if let Some(p) = players.get(m.topic) {
            if let Err(e) = p.publish(m.data) {
                tracing::warn!(topic = %m.topic, "cannot publish: {e}");
            }
            sent += 1;
        }
        bar.inc(1);
        bar.set_message(format!("{:.0} s", m.publish_time as f64 / 1e9));
        Ok(())
    })
    .or_else(|e| match e {
        bags::BagError::Stopped => Ok(()),
        e => Err(e),
    })?;
    bar.finish_and_clear();
    // Reliable samples still in flight are lost with the writer: give them time to be acked.
    std::thread::sleep(Duration::from_millis(500));
    eprintln!(
        "replayed {sent} messages in {:.1} s",
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
