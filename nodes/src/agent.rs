//! Agent nodes: each slot of a bundle answers its observations with its policy's action, as it
//! would on a robot. One process can host one slot (`mcaa agent --slot rover_3`) or every slot of
//! a team, each its own node (the team host).

use crate::topics;
use crate::{Declared, Error, RosArgs};
use msgs::mcaa_msgs::{AgentAction, AgentObservation};
use msgs::std_msgs::Header;
use policies::{Policy, Scratch, TeamBundle};
use ros2_client::parameters::ParameterValue;
use ros2_client::{Node, Publisher, Subscription};
use rustdds::mio1::{Events, Interest, Poll, Token};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How long an agent waits: for the first observation, and once running, for the next one
/// before it concludes the simulator is gone.
#[derive(Clone, Copy, Debug)]
pub struct AgentTimeouts {
    pub start: Duration,
    pub idle: Duration,
}

impl Default for AgentTimeouts {
    fn default() -> Self {
        AgentTimeouts {
            start: Duration::from_secs(60),
            idle: Duration::from_secs(10),
        }
    }
}

/// Why a host stopped without an error.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AgentExit {
    /// SIGINT or SIGTERM.
    Stopped,
    /// No observation for the idle timeout after the last one.
    SimulatorGone,
}

/// The name of every agent node; its namespace is its robot's (`/rover_3/mcaa_agent`).
pub const AGENT_NODE_NAME: &str = "mcaa_agent";

/// Parameters fixed when the node starts.
const AGENT_READ_ONLY: &[&str] = &["bundle", "slot"];

/// How agent nodes are made: the ROS arguments, the bundle's path (the `bundle` parameter) and
/// the timeouts the parameters start from.
#[derive(Clone, Debug, Default)]
pub struct AgentSetup {
    pub ros: RosArgs,
    pub bundle_path: String,
    pub timeouts: AgentTimeouts,
}

/// The parameters of the agent node serving `slot` (docs/ROS.md's table).
pub fn agent_parameters(bundle: &str, slot: &str, timeouts: AgentTimeouts) -> Vec<Declared> {
    vec![
        Declared {
            name: "bundle",
            default: ParameterValue::String(bundle.to_string()),
            description: "the team bundle the policy comes from (read-only)",
        },
        Declared {
            name: "slot",
            default: ParameterValue::String(slot.to_string()),
            description: "the bundle's slot this node serves (read-only)",
        },
        Declared {
            name: "start_timeout",
            default: ParameterValue::Double(timeouts.start.as_secs_f64()),
            description: "seconds to wait for the first observation",
        },
        Declared {
            name: "idle_timeout",
            default: ParameterValue::Double(timeouts.idle.as_secs_f64()),
            description: "seconds without an observation after which the simulator is gone",
        },
        Declared {
            name: "use_sim_time",
            default: ParameterValue::Boolean(false),
            description: "take time from /clock (every ROS node has it)",
        },
    ]
}

struct SlotNode {
    agent_id: String,
    policy: usize,
    /// Its place among its species' slots (what a slot-reading policy also sees).
    slot: policies::SlotIndex,
    /// The node: its DDS entities' registrations and its parameters.
    node: Node,
    obs: Subscription<AgentObservation>,
    act: Publisher<AgentAction>,
    /// The last step answered and the action sent, so a repeated observation gets the same
    /// answer without recomputing it.
    last: Option<(u32, Vec<f32>)>,
    /// What the policy remembers of this agent's episode (if it reads any memory): started
    /// again by each step-0 observation and by the end of an episode.
    memory: policies::AgentMemory,
}

/// The slots of one bundle served on one thread.
pub struct AgentHost {
    policies: Vec<Policy>,
    slots: Vec<SlotNode>,
    scratch: Scratch,
    poll: Poll,
}

impl AgentHost {
    /// Nodes for `slots` of `bundle` (all of them when empty), on `ctx`, each at
    /// `/<slot>/mcaa_agent` with its parameters and `/rosout`, as [`AgentHost::with_ros`] makes
    /// them with no ROS arguments.
    pub fn new(
        ctx: &ros2_client::Context,
        bundle: &TeamBundle,
        slots: &[String],
    ) -> Result<AgentHost, Error> {
        Self::with_ros(
            ctx,
            bundle,
            slots,
            &AgentSetup {
                ros: RosArgs::default(),
                bundle_path: String::new(),
                timeouts: AgentTimeouts::default(),
            },
        )
    }

    /// Nodes for `slots` of `bundle` (all of them when empty), on `ctx`. Slot `rover_3` is the
    /// node `/rover_3/mcaa_agent` (the robot's namespace) on the relative topics `observation`
    /// and `action`, moved and remapped as `setup.ros` says, its parameters
    /// ([`agent_parameters`]) set from `setup` then from the ROS arguments, and served by the
    /// parameter services.
    pub fn with_ros(
        ctx: &ros2_client::Context,
        bundle: &TeamBundle,
        slots: &[String],
        setup: &AgentSetup,
    ) -> Result<AgentHost, Error> {
        let wanted: Vec<usize> = if slots.is_empty() {
            (0..bundle.meta.slots.len()).collect()
        } else {
            slots
                .iter()
                .map(|name| {
                    bundle
                        .meta
                        .slots
                        .iter()
                        .position(|s| &s.agent_id == name)
                        .ok_or_else(|| Error::UnknownSlot {
                            slot: name.clone(),
                            known: bundle
                                .meta
                                .slots
                                .iter()
                                .map(|s| s.agent_id.as_str())
                                .collect::<Vec<_>>()
                                .join(", "),
                        })
                })
                .collect::<Result<_, _>>()?
        };
        if wanted.len() > 1 && setup.ros.moves_nodes() {
            return Err(Error::RosArgument {
                arg: "-r __ns / __node".into(),
                reason: format!(
                    "moves one node, and this process serves {} slots: serve one with --slot",
                    wanted.len()
                ),
            });
        }
        let poll = Poll::new().map_err(Error::io("cannot make a poll"))?;
        let mut nodes = Vec::new();
        for (k, &b) in wanted.iter().enumerate() {
            let slot = &bundle.meta.slots[b];
            let place = setup
                .ros
                .place(&format!("/{}", slot.agent_id), AGENT_NODE_NAME);
            let declared = agent_parameters(&setup.bundle_path, &slot.agent_id, setup.timeouts);
            let values = setup.ros.parameters(&place, &declared)?;
            let mut node = topics::new_ros_node(ctx, &place, values, AGENT_READ_ONLY)?;
            let obs_topic = setup
                .ros
                .topic(&place, AGENT_NODE_NAME, topics::OBSERVATION_LEAF);
            let act_topic = setup
                .ros
                .topic(&place, AGENT_NODE_NAME, topics::ACTION_LEAF);
            let mut obs = topics::subscription::<AgentObservation>(&mut node, &obs_topic)?;
            let act = topics::publisher::<AgentAction>(&mut node, &act_topic)?;
            poll.registry()
                .register(&mut obs, Token(k), Interest::READABLE)
                .map_err(Error::io("cannot watch an observation topic"))?;
            crate::rosout::register(&node, Some(&slot.agent_id));
            nodes.push(SlotNode {
                agent_id: slot.agent_id.clone(),
                policy: slot.policy,
                slot: bundle.slot_index(b),
                node,
                obs,
                act,
                last: None,
                memory: policies::AgentMemory::default(),
            });
        }
        let mut refs: Vec<&mut Node> = nodes.iter_mut().map(|n| &mut n.node).collect();
        topics::spin(&mut refs)?;
        Ok(AgentHost {
            policies: bundle.policies.clone(),
            slots: nodes,
            scratch: Scratch::default(),
            poll,
        })
    }

    /// The nodes' fully qualified names, in slot order.
    pub fn node_names(&self) -> Vec<String> {
        self.slots
            .iter()
            .map(|s| s.node.fully_qualified_name())
            .collect()
    }

    /// The timeouts as the first node's parameters hold them now (`ros2 param set` changes
    /// them while the node runs); `fallback` for a value that is not a usable number.
    pub fn timeouts(&self, fallback: AgentTimeouts) -> AgentTimeouts {
        let Some(s) = self.slots.first() else {
            return fallback;
        };
        let secs = |name: &str, d: Duration| match s.node.get_parameter(name) {
            Some(ParameterValue::Double(v)) if v.is_finite() && v >= 0.0 => {
                Duration::from_secs_f64(v)
            }
            _ => d,
        };
        AgentTimeouts {
            start: secs("start_timeout", fallback.start),
            idle: secs("idle_timeout", fallback.idle),
        }
    }

    /// The agent ids served.
    pub fn agent_ids(&self) -> Vec<String> {
        self.slots.iter().map(|s| s.agent_id.clone()).collect()
    }

    /// Serves until `stop` is set, the simulator has been silent for the idle timeout, or
    /// (error) no observation came within the start timeout. Both start as `timeouts` and are
    /// the nodes' `start_timeout` and `idle_timeout` parameters from then on.
    pub fn run(
        &mut self,
        stop: &Arc<AtomicBool>,
        timeouts: AgentTimeouts,
    ) -> Result<AgentExit, Error> {
        // The parameters start from these; `ros2 param set` changes them from then on.
        for s in &self.slots {
            for (name, d) in [
                ("start_timeout", timeouts.start),
                ("idle_timeout", timeouts.idle),
            ] {
                if let Err(e) = s
                    .node
                    .set_parameter(name, ParameterValue::Double(d.as_secs_f64()))
                {
                    tracing::warn!(agent = %s.agent_id, "cannot set {name}: {e}");
                }
            }
        }
        let mut events = Events::with_capacity(64);
        let started = Instant::now();
        let mut last_obs: Option<Instant> = None;
        loop {
            let timeouts = self.timeouts(timeouts);
            if stop.load(Ordering::Relaxed) {
                return Ok(AgentExit::Stopped);
            }
            match last_obs {
                None if started.elapsed() > timeouts.start => {
                    return Err(Error::NoSimulator(timeouts.start));
                }
                Some(t) if t.elapsed() > timeouts.idle => {
                    tracing::info!(
                        "no observation for {:?}: the simulator is gone",
                        timeouts.idle
                    );
                    return Ok(AgentExit::SimulatorGone);
                }
                _ => {}
            }
            // A short timeout keeps the stop flag and the timeouts responsive.
            if let Err(e) = self.poll.poll(&mut events, Some(Duration::from_millis(50)))
                && e.kind() != std::io::ErrorKind::Interrupted
            {
                return Err(Error::Io {
                    what: "waiting for observations",
                    source: e,
                });
            }
            for k in 0..self.slots.len() {
                while let Some(obs) = self.take(k) {
                    last_obs = Some(Instant::now());
                    self.answer(k, obs);
                }
            }
        }
    }

    /// The next observation of slot `k`; a sample that does not decode is logged and skipped.
    fn take(&mut self, k: usize) -> Option<AgentObservation> {
        loop {
            match self.slots[k].obs.take() {
                Ok(Some((msg, _))) => return Some(msg),
                Ok(None) => return None,
                Err(e) => {
                    tracing::warn!(agent = %self.slots[k].agent_id, "undecodable observation: {e}");
                }
            }
        }
    }

    fn answer(&mut self, k: usize, obs: AgentObservation) {
        let slot = &mut self.slots[k];
        if obs.done {
            slot.last = None;
            slot.memory.reset();
            return;
        }
        if obs.agent_id != slot.agent_id {
            tracing::warn!(agent = %slot.agent_id, "observation addressed to {:?}: ignored", obs.agent_id);
            return;
        }
        let data = match &slot.last {
            Some((step, a)) if *step == obs.step => a.clone(),
            _ => match self.policies[slot.policy].act(
                &obs.data,
                slot.slot,
                obs.step,
                &mut slot.memory,
                &mut self.scratch,
            ) {
                Ok(a) => a,
                Err(e) => {
                    // Never act on part of an observation: no answer, the simulator times out.
                    tracing::warn!(agent = %slot.agent_id, step = obs.step, "{e}: not answered");
                    return;
                }
            },
        };
        slot.last = Some((obs.step, data.clone()));
        let msg = AgentAction {
            header: Header::world(obs.header.stamp),
            agent_id: slot.agent_id.clone(),
            step: obs.step,
            data,
        };
        if let Err(e) = topics::publish(&slot.act, msg, Duration::from_millis(500)) {
            tracing::warn!(agent = %slot.agent_id, "cannot publish the action: {e}");
        }
    }
}

impl Drop for AgentHost {
    fn drop(&mut self) {
        for s in &self.slots {
            crate::rosout::unregister(&s.node.fully_qualified_name());
        }
    }
}
