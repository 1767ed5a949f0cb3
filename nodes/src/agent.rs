//! Agent nodes: each slot of a bundle answers its observations with its policy's action, as it
//! would on a robot. One process can host one slot (`mcaa agent --slot rover_3`) or every slot of
//! a team, each its own node (the team host).

use crate::Error;
use crate::topics;
use msgs::mcaa_msgs::{AgentAction, AgentObservation};
use msgs::std_msgs::Header;
use policies::{Policy, Scratch, TeamBundle};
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

struct SlotNode {
    agent_id: String,
    policy: usize,
    /// Its place among its species' slots (what a slot-reading policy also sees).
    slot: policies::SlotIndex,
    // Kept alive: the node owns the DDS entities' registrations.
    _node: Node,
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
    /// Nodes for `slots` of `bundle` (all of them when empty), on `ctx`.
    pub fn new(
        ctx: &ros2_client::Context,
        bundle: &TeamBundle,
        slots: &[String],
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
        let poll = Poll::new().map_err(Error::io("cannot make a poll"))?;
        let mut nodes = Vec::new();
        for (k, &b) in wanted.iter().enumerate() {
            let slot = &bundle.meta.slots[b];
            let mut node = topics::new_node(ctx, "/", &format!("mcaa_agent_{}", slot.agent_id))?;
            let mut obs = topics::subscription::<AgentObservation>(
                &mut node,
                &topics::observation(&slot.agent_id),
            )?;
            let act = topics::publisher::<AgentAction>(&mut node, &topics::action(&slot.agent_id))?;
            poll.registry()
                .register(&mut obs, Token(k), Interest::READABLE)
                .map_err(Error::io("cannot watch an observation topic"))?;
            nodes.push(SlotNode {
                agent_id: slot.agent_id.clone(),
                policy: slot.policy,
                slot: bundle.slot_index(b),
                _node: node,
                obs,
                act,
                last: None,
                memory: policies::AgentMemory::default(),
            });
        }
        Ok(AgentHost {
            policies: bundle.policies.clone(),
            slots: nodes,
            scratch: Scratch::default(),
            poll,
        })
    }

    /// The agent ids served.
    pub fn agent_ids(&self) -> Vec<String> {
        self.slots.iter().map(|s| s.agent_id.clone()).collect()
    }

    /// Serves until `stop` is set, the simulator has been silent for `timeouts.idle`, or (error)
    /// no observation came within `timeouts.start`.
    pub fn run(
        &mut self,
        stop: &Arc<AtomicBool>,
        timeouts: AgentTimeouts,
    ) -> Result<AgentExit, Error> {
        let mut events = Events::with_capacity(64);
        let started = Instant::now();
        let mut last_obs: Option<Instant> = None;
        loop {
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
