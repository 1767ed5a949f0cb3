//! Agent nodes: each slot of a bundle answers its observations with its policy's action, as it
//! would on a robot. One process can host one slot (`mcaa agent --slot rover_3`) or every slot of
//! a team, each its own node (the team host).

use crate::lifecycle::{Lifecycle, LifecycleState, Outcome, Transition};
use crate::topics;
use crate::{Declared, Error, RosArgs};
use msgs::lifecycle_msgs::{
    ChangeState, ChangeStateRequest, ChangeStateResponse, GetAvailableStates,
    GetAvailableStatesRequest, GetAvailableStatesResponse, GetAvailableTransitions,
    GetAvailableTransitionsRequest, GetAvailableTransitionsResponse, GetState, GetStateRequest,
    GetStateResponse, TransitionEvent,
};
use msgs::mcaa_msgs::{AgentAction, AgentObservation};
use msgs::mcaa_srv::{LoadBundle, LoadBundleRequest, LoadBundleResponse};
use msgs::std_msgs::Header;
use policies::{Policy, Scratch, TeamBundle};
use ros2_client::parameters::ParameterValue;
use ros2_client::{Node, Publisher, Server, Subscription};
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
    /// Every node was shut down through its lifecycle (managed nodes).
    Shutdown,
}

/// The name of every agent node; its namespace is its robot's (`/rover_3/mcaa_agent`).
pub const AGENT_NODE_NAME: &str = "mcaa_agent";

/// Parameters fixed when the node starts.
const AGENT_READ_ONLY: &[&str] = &["slot"];

/// How often the loop reads the parameters (timeouts, a new `bundle`) and serves requests when
/// no observation wakes it.
const TICK: Duration = Duration::from_millis(50);

/// How long a host whose nodes are all finalized goes on serving before it exits.
const LINGER: Duration = Duration::from_millis(500);

/// How agent nodes are made: the ROS arguments, the bundle's path (the `bundle` parameter), the
/// timeouts the parameters start from, and whether the nodes are managed (lifecycle) nodes.
#[derive(Clone, Debug, Default)]
pub struct AgentSetup {
    pub ros: RosArgs,
    pub bundle_path: String,
    pub timeouts: AgentTimeouts,
    /// Managed: each node starts unconfigured and serves `lifecycle_msgs`' services; configure
    /// loads the bundle, activate starts the answers, deactivate answers with the rest action.
    pub managed: bool,
}

/// The parameters of the agent node serving `slot` (docs/ROS.md's table).
pub fn agent_parameters(bundle: &str, slot: &str, timeouts: AgentTimeouts) -> Vec<Declared> {
    vec![
        Declared {
            name: "bundle",
            default: ParameterValue::String(bundle.to_string()),
            description: "the team bundle the policy comes from; set, the node loads it (a managed node on configure)",
        },
        Declared {
            name: "slot",
            default: ParameterValue::String(slot.to_string()),
            description: "the bundle's slot this node serves (read-only)",
        },
        Declared {
            name: "start_timeout",
            default: ParameterValue::Double(timeouts.start.as_secs_f64()),
            description: "seconds to wait for the first observation (once active)",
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

/// A bundle's slots, for a message: `rover_0, rover_1, ...`.
fn slot_list(bundle: &TeamBundle) -> String {
    let ids: Vec<&str> = bundle
        .meta
        .slots
        .iter()
        .map(|s| s.agent_id.as_str())
        .collect();
    ids.join(", ")
}

/// A slot's policy, loaded from a bundle.
struct Serving {
    policy: Policy,
    /// Its place among its species' slots (what a slot-reading policy also sees).
    slot: policies::SlotIndex,
    /// The bundle it came from (what the `bundle` parameter says once loaded).
    path: String,
}

impl Serving {
    fn from_bundle(bundle: &TeamBundle, path: &str, agent_id: &str) -> Result<Serving, String> {
        let b = bundle
            .meta
            .slots
            .iter()
            .position(|s| s.agent_id == agent_id)
            .ok_or_else(|| {
                format!(
                    "{path} has no slot {agent_id}; its slots are {}",
                    slot_list(bundle)
                )
            })?;
        Ok(Serving {
            policy: bundle.policies[bundle.meta.slots[b].policy].clone(),
            slot: bundle.slot_index(b),
            path: path.to_string(),
        })
    }

    fn load(path: &str, agent_id: &str) -> Result<Serving, String> {
        if path.is_empty() {
            return Err("no bundle: set the bundle parameter".into());
        }
        let bundle = TeamBundle::load(path.as_ref()).map_err(|e| e.to_string())?;
        Serving::from_bundle(&bundle, path, agent_id)
    }
}

/// A managed node's lifecycle and the services `ros2 lifecycle` calls.
struct Managed {
    lifecycle: Lifecycle,
    change_state: Server<ChangeStateRequest, ChangeStateResponse>,
    get_state: Server<GetStateRequest, GetStateResponse>,
    get_available_states: Server<GetAvailableStatesRequest, GetAvailableStatesResponse>,
    get_available_transitions:
        Server<GetAvailableTransitionsRequest, GetAvailableTransitionsResponse>,
    get_transition_graph: Server<GetAvailableTransitionsRequest, GetAvailableTransitionsResponse>,
    events: Publisher<TransitionEvent>,
}

impl Managed {
    fn new(node: &mut Node) -> Result<Managed, Error> {
        let fqn = node.fully_qualified_name();
        let at = |leaf: &str| format!("{fqn}/{leaf}");
        Ok(Managed {
            lifecycle: Lifecycle::default(),
            change_state: topics::server::<ChangeState>(node, &at("change_state"))?,
            get_state: topics::server::<GetState>(node, &at("get_state"))?,
            get_available_states: topics::server::<GetAvailableStates>(
                node,
                &at("get_available_states"),
            )?,
            get_available_transitions: topics::server::<GetAvailableTransitions>(
                node,
                &at("get_available_transitions"),
            )?,
            get_transition_graph: topics::server::<GetAvailableTransitions>(
                node,
                &at("get_transition_graph"),
            )?,
            events: topics::publisher(node, &at("transition_event"))?,
        })
    }
}

struct SlotNode {
    agent_id: String,
    /// The node: its DDS entities' registrations and its parameters.
    node: Node,
    obs: Subscription<AgentObservation>,
    act: Publisher<AgentAction>,
    /// `~/load_bundle`.
    load_bundle: Server<LoadBundleRequest, LoadBundleResponse>,
    /// The parameter services, served from the loop (no spinner: see `params`).
    parameter_services: crate::params::ParameterServices,
    /// The policy; `None` until a managed node is configured.
    serving: Option<Serving>,
    /// `None`: an unmanaged node, active from the start.
    managed: Option<Managed>,
    /// The last observation answered (its stamp and step: steps repeat across episodes) and
    /// the action sent, so a repeated observation gets the same answer without recomputing it,
    /// even if the episode's final observation went missing.
    last: Option<(msgs::builtin_interfaces::Time, u32, Vec<f32>)>,
    /// What the policy remembers of this agent's episode (if it reads any memory): started
    /// again by each step-0 observation and by the end of an episode.
    memory: policies::AgentMemory,
}

impl SlotNode {
    fn state(&self) -> LifecycleState {
        self.managed
            .as_ref()
            .map_or(LifecycleState::Active, |m| m.lifecycle.state())
    }

    /// Takes `serving` as the node's policy: the cached answer and the memory start again.
    fn serve(&mut self, serving: Serving) {
        if let Err(e) = self
            .node
            .set_parameter("bundle", ParameterValue::String(serving.path.clone()))
        {
            tracing::warn!(agent = %self.agent_id, "cannot set the bundle parameter: {e}");
        }
        tracing::info!(agent = %self.agent_id, "serving {}", serving.path);
        self.serving = Some(serving);
        self.last = None;
        self.memory.reset();
    }

    /// Loads the bundle at `path` for this slot; on failure the node keeps what it had.
    fn load(&mut self, path: &str) -> Result<(), String> {
        let serving = Serving::load(path, &self.agent_id)?;
        self.serve(serving);
        Ok(())
    }

    /// A set of the `bundle` parameter on a configured node loads that bundle; one that does
    /// not load is logged and the parameter goes back to the bundle served.
    fn follow_bundle_parameter(&mut self) {
        let Some(current) = self.serving.as_ref().map(|s| s.path.clone()) else {
            return;
        };
        let Some(ParameterValue::String(wanted)) = self.node.get_parameter("bundle") else {
            return;
        };
        if wanted == current {
            return;
        }
        if let Err(why) = self.load(&wanted) {
            tracing::warn!(agent = %self.agent_id, "bundle {wanted}: {why}; keeping {current}");
            let _ = self
                .node
                .set_parameter("bundle", ParameterValue::String(current));
        }
    }

    /// Answers the requests waiting on the node's services: `load_bundle`, and a managed
    /// node's lifecycle services.
    fn serve_requests(&mut self) {
        self.parameter_services.serve(&self.node);
        for (id, req) in topics::requests(&self.load_bundle, "load_bundle") {
            let response = match self.load(&req.path) {
                Ok(()) => LoadBundleResponse {
                    success: true,
                    message: format!("serving {} from {}", self.agent_id, req.path),
                },
                Err(why) => {
                    tracing::warn!(agent = %self.agent_id, "load_bundle {}: {why}", req.path);
                    LoadBundleResponse {
                        success: false,
                        message: why,
                    }
                }
            };
            topics::respond(&self.load_bundle, "load_bundle", id, response);
        }
        let Some(m) = &self.managed else { return };
        for (id, _) in topics::requests(&m.get_state, "get_state") {
            let current_state = m.lifecycle.state().msg();
            topics::respond(
                &m.get_state,
                "get_state",
                id,
                GetStateResponse { current_state },
            );
        }
        for (id, _) in topics::requests(&m.get_available_states, "get_available_states") {
            let available_states = Lifecycle::all_states();
            topics::respond(
                &m.get_available_states,
                "get_available_states",
                id,
                GetAvailableStatesResponse { available_states },
            );
        }
        for (server, name, all) in [
            (
                &m.get_available_transitions,
                "get_available_transitions",
                false,
            ),
            (&m.get_transition_graph, "get_transition_graph", true),
        ] {
            for (id, _) in topics::requests(server, name) {
                let available_transitions = if all {
                    Lifecycle::transition_graph()
                } else {
                    m.lifecycle.available_transitions()
                };
                topics::respond(
                    server,
                    name,
                    id,
                    GetAvailableTransitionsResponse {
                        available_transitions,
                    },
                );
            }
        }
        for (id, req) in topics::requests(&m.change_state, "change_state") {
            let success = self.change_state(req.transition.id, &req.transition.label);
            let m = self.managed.as_ref().expect("managed");
            topics::respond(
                &m.change_state,
                "change_state",
                id,
                ChangeStateResponse { success },
            );
        }
    }

    /// Takes the transition asked for, running its callback (configure loads the bundle of
    /// the `bundle` parameter; cleanup forgets it); whether it succeeded.
    fn change_state(&mut self, id: u8, label: &str) -> bool {
        let Some(m) = &self.managed else { return false };
        let t = match m.lifecycle.lookup(id, label) {
            Ok(t) => t,
            Err(why) => {
                tracing::warn!(agent = %self.agent_id, "change_state: {why}");
                return false;
            }
        };
        let outcome = match t {
            Transition::Configure => {
                let path = match self.node.get_parameter("bundle") {
                    Some(ParameterValue::String(p)) => p,
                    _ => String::new(),
                };
                match Serving::load(&path, &self.agent_id) {
                    Ok(serving) => {
                        self.serve(serving);
                        Outcome::Success
                    }
                    Err(why) => {
                        tracing::error!(agent = %self.agent_id, "configure: {why}: still unconfigured");
                        Outcome::Failure
                    }
                }
            }
            Transition::Cleanup | Transition::Shutdown => {
                self.serving = None;
                Outcome::Success
            }
            Transition::Activate | Transition::Deactivate => Outcome::Success,
        };
        self.last = None;
        let stamp = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        let m = self.managed.as_mut().expect("managed");
        let from = m.lifecycle.state();
        for event in m.lifecycle.apply(t, outcome, stamp) {
            if let Err(e) = topics::publish(&m.events, event, Duration::from_millis(100)) {
                tracing::warn!(agent = %self.agent_id, "cannot publish the transition event: {e}");
            }
        }
        tracing::info!(
            agent = %self.agent_id,
            "{}: {} -> {}",
            t.label(),
            from.label(),
            m.lifecycle.state().label()
        );
        outcome == Outcome::Success
    }
}

/// The slots of one bundle served on one thread.
pub struct AgentHost {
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
        Self::with_ros(ctx, bundle, slots, &AgentSetup::default())
    }

    /// Nodes for `slots` of `bundle` (all of them when empty), on `ctx`. Slot `rover_3` is the
    /// node `/rover_3/mcaa_agent` (the robot's namespace) on the relative topics `observation`
    /// and `action`, moved and remapped as `setup.ros` says, its parameters
    /// ([`agent_parameters`]) set from `setup` then from the ROS arguments, and served by the
    /// parameter services; `~/load_bundle` loads another bundle. With `setup.managed`, each
    /// node starts unconfigured and loads its bundle (`bundle` parameter) on configure.
    pub fn with_ros(
        ctx: &ros2_client::Context,
        bundle: &TeamBundle,
        slots: &[String],
        setup: &AgentSetup,
    ) -> Result<AgentHost, Error> {
        let ids: Vec<String> = if slots.is_empty() {
            bundle
                .meta
                .slots
                .iter()
                .map(|s| s.agent_id.clone())
                .collect()
        } else {
            for name in slots {
                if !bundle.meta.slots.iter().any(|s| &s.agent_id == name) {
                    return Err(Error::UnknownSlot {
                        slot: name.clone(),
                        known: slot_list(bundle),
                    });
                }
            }
            slots.to_vec()
        };
        let serving = ids
            .iter()
            .map(|id| Serving::from_bundle(bundle, &setup.bundle_path, id).ok())
            .collect();
        Self::build(ctx, ids, serving, setup)
    }

    /// Managed nodes for `slots` (named: there is no bundle yet to list them), each
    /// unconfigured until a lifecycle client configures it.
    pub fn managed(
        ctx: &ros2_client::Context,
        slots: &[String],
        setup: &AgentSetup,
    ) -> Result<AgentHost, Error> {
        if slots.is_empty() {
            return Err(Error::ManagedWithoutSlots);
        }
        let setup = AgentSetup {
            managed: true,
            ..setup.clone()
        };
        Self::build(
            ctx,
            slots.to_vec(),
            slots.iter().map(|_| None).collect(),
            &setup,
        )
    }

    fn build(
        ctx: &ros2_client::Context,
        ids: Vec<String>,
        serving: Vec<Option<Serving>>,
        setup: &AgentSetup,
    ) -> Result<AgentHost, Error> {
        if ids.len() > 1 && setup.ros.moves_nodes() {
            return Err(Error::RosArgument {
                arg: "-r __ns / __node".into(),
                reason: format!(
                    "moves one node, and this process serves {} slots: serve one with --slot",
                    ids.len()
                ),
            });
        }
        let poll = Poll::new().map_err(Error::io("cannot make a poll"))?;
        let mut nodes = Vec::new();
        for (k, (agent_id, serving)) in ids.into_iter().zip(serving).enumerate() {
            let place = setup.ros.place(&format!("/{agent_id}"), AGENT_NODE_NAME);
            let declared = agent_parameters(&setup.bundle_path, &agent_id, setup.timeouts);
            let values = setup.ros.parameters(&place, &declared)?;
            let (mut node, parameter_services) =
                topics::new_served_node(ctx, &place, values, &declared, AGENT_READ_ONLY)?;
            let obs_topic = setup
                .ros
                .topic(&place, AGENT_NODE_NAME, topics::OBSERVATION_LEAF);
            let act_topic = setup
                .ros
                .topic(&place, AGENT_NODE_NAME, topics::ACTION_LEAF);
            let mut obs = topics::lockstep_subscription::<AgentObservation>(&mut node, &obs_topic)?;
            let act = topics::publisher::<AgentAction>(&mut node, &act_topic)?;
            poll.registry()
                .register(&mut obs, Token(k), Interest::READABLE)
                .map_err(Error::io("cannot watch an observation topic"))?;
            let fqn = node.fully_qualified_name();
            let load_bundle =
                topics::server::<LoadBundle>(&mut node, &format!("{fqn}/load_bundle"))?;
            let managed = if setup.managed {
                Some(Managed::new(&mut node)?)
            } else {
                None
            };
            crate::rosout::register(&node, Some(&agent_id));
            let mut slot = SlotNode {
                agent_id,
                node,
                obs,
                act,
                load_bundle,
                parameter_services,
                serving: None,
                managed,
                last: None,
                memory: policies::AgentMemory::default(),
            };
            if let Some(s) = serving {
                slot.serving = Some(s);
            }
            nodes.push(slot);
        }

        Ok(AgentHost {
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

    /// Answers the service requests waiting on every node (parameters, `load_bundle`, the
    /// lifecycle), and takes a new `bundle` parameter; `run` does this every tick.
    pub fn serve_requests(&mut self) {
        for s in &mut self.slots {
            s.serve_requests();
            s.follow_bundle_parameter();
        }
    }

    /// The agent ids served.
    pub fn agent_ids(&self) -> Vec<String> {
        self.slots.iter().map(|s| s.agent_id.clone()).collect()
    }

    /// The lifecycle state of each node, in slot order (unmanaged nodes are always active).
    pub fn states(&self) -> Vec<LifecycleState> {
        self.slots.iter().map(SlotNode::state).collect()
    }

    /// Serves until `stop` is set, the simulator has been silent for the idle timeout, every
    /// node was shut down (managed nodes), or (error) no observation came within the start
    /// timeout. The timeouts run while a node is active (a managed node waits unconfigured or
    /// inactive for as long as it takes); both start as `timeouts` and are the nodes'
    /// `start_timeout` and `idle_timeout` parameters from then on.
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
        // When a node last became active (the start timeout counts from then), and the last
        // observation since.
        let mut active_since: Option<Instant> = None;
        let mut last_obs: Option<Instant> = None;
        let mut current = self.timeouts(timeouts);
        let mut next_tick = Instant::now();
        let mut finalized: Option<Instant> = None;
        let mut ready: Vec<usize> = Vec::with_capacity(self.slots.len());
        loop {
            if stop.load(Ordering::Relaxed) {
                return Ok(AgentExit::Stopped);
            }
            if Instant::now() >= next_tick {
                next_tick = Instant::now() + TICK;
                current = self.timeouts(timeouts);
                self.serve_requests();
                let states = self.states();
                if states.iter().all(|&s| s == LifecycleState::Finalized) {
                    // Serve a little longer: the shutdown's response and events are on their
                    // way, and a process gone at once could take them with it.
                    let until = *finalized.get_or_insert_with(|| Instant::now() + LINGER);
                    if Instant::now() >= until {
                        return Ok(AgentExit::Shutdown);
                    }
                }
                let any_active = states.contains(&LifecycleState::Active);
                match (any_active, active_since) {
                    (true, None) => {
                        active_since = Some(Instant::now());
                        last_obs = None;
                    }
                    (false, Some(_)) => active_since = None,
                    _ => {}
                }
            }
            if let Some(since) = active_since {
                match last_obs {
                    None if since.elapsed() > current.start => {
                        return Err(Error::NoSimulator(current.start));
                    }
                    Some(t) if t.elapsed() > current.idle => {
                        tracing::info!(
                            "no observation for {:?}: the simulator is gone",
                            current.idle
                        );
                        return Ok(AgentExit::SimulatorGone);
                    }
                    _ => {}
                }
            }
            // The tick bounds the wait: the stop flag, the services and the timeouts stay
            // responsive.
            let wait = next_tick.saturating_duration_since(Instant::now());
            if let Err(e) = self.poll.poll(&mut events, Some(wait))
                && e.kind() != std::io::ErrorKind::Interrupted
            {
                return Err(Error::Io {
                    what: "waiting for observations",
                    source: e,
                });
            }
            // The slots the poll says have data; all of them after a wait that ended without
            // any (the tick), so that nothing waits on a missed wake-up.
            ready.clear();
            ready.extend(events.iter().map(|e| e.token().0));
            if ready.is_empty() {
                ready.extend(0..self.slots.len());
            }
            for &k in &ready {
                while let Some(obs) = self.take(k) {
                    if self.slots[k].state() == LifecycleState::Active {
                        last_obs = Some(Instant::now());
                    }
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

    /// Answers an observation: active, with the policy's action; inactive (deactivated), with
    /// the rest action; unconfigured or finalized, not at all.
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
        let state = slot.state();
        let data = match (&slot.last, state, &slot.serving) {
            (_, LifecycleState::Unconfigured | LifecycleState::Finalized, _) | (_, _, None) => {
                return;
            }
            (Some((stamp, step, a)), _, _) if *step == obs.step && *stamp == obs.header.stamp => {
                a.clone()
            }
            (_, LifecycleState::Inactive, _) => {
                match msgs::mcaa_msgs::species::from_wire(obs.species) {
                    Some(s) => rest_action(s),
                    None => return,
                }
            }
            (_, _, Some(serving)) => match serving.policy.act(
                &obs.data,
                serving.slot,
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
        slot.last = Some((obs.header.stamp, obs.step, data.clone()));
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

/// What a deactivated agent answers: no move, and the least radius or height its species may
/// set (the zero action, clamped into range, as the simulator applies it to a silent agent).
pub fn rest_action(s: env_sim::Species) -> Vec<f32> {
    let (lo, hi) = (s.action_low(), s.action_high());
    (0..env_sim::ACTION_DIM)
        .map(|c| 0.0f32.clamp(lo[c], hi[c]))
        .collect()
}

impl Drop for AgentHost {
    fn drop(&mut self) {
        for s in &self.slots {
            crate::rosout::unregister(&s.node.fully_qualified_name());
        }
    }
}
