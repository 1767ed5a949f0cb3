//! The player: a bag's messages published again, paced by their simulation time (the bag's
//! publish time), as `ros2 bag play` does with `/clock`: the bag's own `/clock` messages go out
//! with the rest.

use super::wire::{self, Player};
use crate::Error;
use bags::{Bag, BagError, Recorded};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How to play.
#[derive(Clone, Copy, Debug)]
pub struct PlayOptions {
    /// Simulation seconds per wall second.
    pub rate: f64,
    /// Wall time between creating the publishers and the first message, for subscribers to
    /// match (a volatile sample sent before matching is lost).
    pub delay: Duration,
}

/// What a play sent.
#[derive(Clone, Copy, Debug)]
pub struct PlaySummary {
    pub sent: u64,
    pub elapsed: Duration,
}

/// Publishes every message of `bag` whose type is known, message `m` at `(m.publish_time -
/// first) / rate` after the start; `on_message` sees each one as it goes (sent or skipped).
/// Stops early, without an error, when `stop` is set.
pub fn play(
    ctx: &ros2_client::Context,
    bag: &Bag,
    options: PlayOptions,
    stop: &AtomicBool,
    mut on_message: impl FnMut(&Recorded<'_>),
) -> Result<PlaySummary, Error> {
    if !(options.rate.is_finite() && options.rate > 0.0) {
        return Err(Error::Rate(options.rate));
    }
    let mut node = crate::topics::new_node(ctx, "/", "mcaa_bag_player")?;
    let mut players: HashMap<String, Box<dyn Player>> = HashMap::new();
    for t in bag.topics() {
        match wire::by_type_name(&t.type_name).map(|k| k.player(&mut node, &t.name)) {
            Some(p) => {
                players.insert(t.name.clone(), p?);
            }
            None => {
                tracing::warn!(topic = %t.name, "type {} cannot be replayed: skipped", t.type_name)
            }
        }
    }
    std::thread::sleep(options.delay);
    let start = Instant::now();
    let mut first_sim: Option<u64> = None;
    let mut sent = 0u64;
    bag.for_each(|m| {
        if stop.load(Ordering::Relaxed) {
            return Err(BagError::Stopped);
        }
        let first = *first_sim.get_or_insert(m.publish_time);
        let due = Duration::from_secs_f64(
            m.publish_time.saturating_sub(first) as f64 / 1e9 / options.rate,
        );
        if let Some(wait) = due.checked_sub(start.elapsed()) {
            std::thread::sleep(wait);
        }
        if let Some(p) = players.get(m.topic) {
            if let Err(e) = p.publish(m.data) {
                tracing::warn!(topic = %m.topic, "cannot publish: {e}");
            }
            sent += 1;
        }
        on_message(&m);
        Ok(())
    })
    .or_else(|e| match e {
        BagError::Stopped => Ok(()),
        e => Err(e),
    })?;
    // Reliable samples still in flight are lost with the writer: give them time to be acked.
    std::thread::sleep(Duration::from_millis(500));
    Ok(PlaySummary {
        sent,
        elapsed: start.elapsed(),
    })
}
