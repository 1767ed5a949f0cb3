//! `/learner/progress`: the learner's figures after each ecological step.

use crate::Error;
use crate::topics;
use msgs::mcaa_msgs::TrainingProgress;
use ros2_client::{Node, Publisher};
use std::time::Duration;

pub struct ProgressPublisher {
    _node: Node,
    publisher: Publisher<TrainingProgress>,
}

impl ProgressPublisher {
    pub fn new(ctx: &ros2_client::Context) -> Result<ProgressPublisher, Error> {
        let mut node = topics::new_node(ctx, "/", "mcaa_learner")?;
        let publisher = topics::publisher(&mut node, topics::LEARNER_PROGRESS)?;
        Ok(ProgressPublisher {
            _node: node,
            publisher,
        })
    }

    /// Publishes; a failure is logged, never stops training.
    pub fn publish(&self, msg: TrainingProgress) {
        if let Err(e) = topics::publish(&self.publisher, msg, Duration::from_millis(200)) {
            tracing::warn!("cannot publish {}: {e}", topics::LEARNER_PROGRESS);
        }
    }

    /// Keeps the node up a moment so that the last message, published reliably, reaches its
    /// subscribers before the process (and its participant) goes away.
    pub fn linger(&self) {
        std::thread::sleep(Duration::from_millis(500));
    }
}
