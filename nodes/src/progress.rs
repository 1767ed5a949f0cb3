//! `/learner/progress`: the learner's figures after each ecological step.

use crate::topics;
use crate::{Declared, Error, RosArgs};
use msgs::mcaa_msgs::TrainingProgress;
use ros2_client::parameters::ParameterValue;
use ros2_client::{Node, Publisher};
use std::time::Duration;

pub struct ProgressPublisher {
    node: Node,
    publisher: Publisher<TrainingProgress>,
}

/// The learner node's name.
pub const LEARNER_NODE_NAME: &str = "mcaa_learner";

/// Every learner parameter is fixed when the run starts.
const LEARNER_READ_ONLY: &[&str] = &["scenario", "out", "iterations"];

/// The learner node's parameters (docs/ROS.md's table): what the run trains.
pub fn learner_parameters(scenario: &str, out: &str, iterations: Option<usize>) -> Vec<Declared> {
    vec![
        Declared {
            name: "scenario",
            default: ParameterValue::String(scenario.to_string()),
            description: "the scenario trained on (read-only)",
        },
        Declared {
            name: "out",
            default: ParameterValue::String(out.to_string()),
            description: "the run's directory (read-only)",
        },
        Declared {
            name: "iterations",
            default: ParameterValue::Integer(iterations.map_or(0, |n| n as i64)),
            description: "ecological steps asked for (0: until --minutes; read-only)",
        },
        Declared {
            name: "use_sim_time",
            default: ParameterValue::Boolean(false),
            description: "every ROS node has it",
        },
    ]
}

impl ProgressPublisher {
    /// The node `/mcaa_learner` with its parameters and `/rosout` ([`ProgressPublisher::with_ros`]
    /// with no ROS arguments).
    pub fn new(ctx: &ros2_client::Context) -> Result<ProgressPublisher, Error> {
        Self::with_ros(ctx, &RosArgs::default(), learner_parameters("", "", None))
    }

    /// The learner node, moved and remapped as `ros` says, its `parameters` read-only and
    /// served by the parameter services, its log on `/rosout`.
    pub fn with_ros(
        ctx: &ros2_client::Context,
        ros: &RosArgs,
        parameters: Vec<Declared>,
    ) -> Result<ProgressPublisher, Error> {
        let place = ros.place("/", LEARNER_NODE_NAME);
        let values = ros.parameters(&place, &parameters)?;
        let mut node = topics::new_ros_node(ctx, &place, values, LEARNER_READ_ONLY)?;
        let topic = ros.topic(&place, LEARNER_NODE_NAME, topics::LEARNER_PROGRESS);
        let publisher = topics::publisher(&mut node, &topic)?;
        topics::spin(&mut [&mut node])?;
        crate::rosout::register(&node, None);
        Ok(ProgressPublisher { node, publisher })
    }

    /// The node's fully qualified name.
    pub fn node_name(&self) -> String {
        self.node.fully_qualified_name()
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

impl Drop for ProgressPublisher {
    fn drop(&mut self) {
        crate::rosout::unregister(&self.node.fully_qualified_name());
    }
}
