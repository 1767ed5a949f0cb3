//! The simulator node: `env_sim` behind the topics of the ROS interface, one episode at a time,
//! in lockstep. On each state it publishes `/clock` (simulation time), `/env/state`,
//! `/env/markers` and every agent's observation, then waits for each active agent's action for
//! that step (re-sending the observations of those that have not answered, so that a sample lost
//! while discovery settles costs a retry, not a step), then steps the world.
//!
//! What arrives on a topic never stops the simulator: an action that is late (another step),
//! malformed, of the wrong length, non-finite or out of range is logged and the agent acts with
//! the zero action; an agent that misses `max_missed` steps in a row is marked inactive for the
//! rest of the episode, as if its energy had run out.

use crate::topics;
use crate::{Declared, Error, RosArgs};
use env_sim::{ACTION_DIM, EnvBatch, EpisodeScore, PerSpecies, Scenario, Species, TeamSpec};
use msgs::mcaa_msgs::{AgentAction, AgentObservation, EnvState};
use msgs::mcaa_srv::{
    StartEpisode, StartEpisodeRequest, StartEpisodeResponse, StopEpisode, StopEpisodeRequest,
    StopEpisodeResponse,
};
use msgs::rosgraph_msgs::Clock;
use msgs::visualization_msgs::MarkerArray;
use msgs::{FrameMessage, FrameRef};
use ros2_client::parameters::ParameterValue;
use ros2_client::{Node, Publisher, Server, Subscription};
use rustdds::mio1::{Events, Interest, Poll, Token};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The lockstep's patience.
#[derive(Clone, Copy, Debug)]
pub struct Lockstep {
    /// How long the first state of the first episode waits for every agent: discovery.
    pub start_timeout: Duration,
    /// How long any later state waits for the actions.
    pub step_timeout: Duration,
    /// Observations of agents that have not answered are sent again this often.
    pub resend: Duration,
    /// Missed steps in a row after which an agent counts as lost (inactive).
    pub max_missed: u32,
    /// Live pacing: a state goes out when due, this long after the one before was due
    /// (`--rate HZ` is 1 / HZ), across episodes too, so the rate holds on average; a state more
    /// than a period late starts the schedule again from it. `None`: as soon as the team has
    /// answered.
    pub period: Option<Duration>,
    /// Watchers (RViz, Foxglove, `ros2 topic echo`, a recorder) the first state waits for, up
    /// to `start_timeout`: a short run is otherwise over before they match. A watcher is a
    /// subscriber of `/env/state` or `/env/markers`, the topics only watchers read (any
    /// rclpy node and any ros2-client spinner reads `/clock`).
    pub watchers: usize,
}

impl Lockstep {
    /// Pacing at `hz` states a second of wall-clock time.
    pub fn with_rate(self, hz: f64) -> Result<Lockstep, Error> {
        if !(hz.is_finite() && hz > 0.0) {
            return Err(Error::Rate(hz));
        }
        Ok(Lockstep {
            period: Some(Duration::from_secs_f64(1.0 / hz)),
            ..self
        })
    }
}

impl Default for Lockstep {
    fn default() -> Self {
        Lockstep {
            start_timeout: Duration::from_secs(30),
            step_timeout: Duration::from_secs(2),
            resend: Duration::from_millis(50),
            max_missed: 3,
            period: None,
            watchers: 0,
        }
    }
}

/// Every how many states the simulator asks discovery which agents' action writers it knows.
const GRAPH_CHECK_STEPS: u32 = 8;

/// How long the first state waits once the watchers asked for have matched (their side of the
/// match may still be settling).
const WATCHER_SETTLE: Duration = Duration::from_secs(1);

/// How often a serving simulator, idle between episodes, repeats the last final observations.
const IDLE_SIGN: Duration = Duration::from_secs(1);

/// The simulator node's name.
pub const SIM_NODE_NAME: &str = "mcaa_sim";

/// Every simulator parameter is fixed when the node starts.
const SIM_READ_ONLY: &[&str] = &[
    "scenario",
    "rate",
    "watchers",
    "step_timeout",
    "start_timeout",
    "max_missed",
];

/// The simulator node's parameters (docs/ROS.md's table).
pub fn sim_parameters(scenario: &Scenario, lockstep: &Lockstep) -> Vec<Declared> {
    vec![
        Declared {
            name: "scenario",
            default: ParameterValue::String(scenario.name.clone()),
            description: "the scenario played (read-only)",
        },
        Declared {
            name: "step_timeout",
            default: ParameterValue::Double(lockstep.step_timeout.as_secs_f64()),
            description: "seconds a state waits for the actions (read-only)",
        },
        Declared {
            name: "start_timeout",
            default: ParameterValue::Double(lockstep.start_timeout.as_secs_f64()),
            description: "seconds the first state waits for every agent (read-only)",
        },
        Declared {
            name: "rate",
            default: ParameterValue::Double(lockstep.period.map_or(0.0, |p| 1.0 / p.as_secs_f64())),
            description: "states a second of wall-clock time (0: as fast as the team answers; read-only)",
        },
        Declared {
            name: "watchers",
            default: ParameterValue::Integer(lockstep.watchers as i64),
            description: "subscribers of /env/state or /env/markers the first state waits for (read-only)",
        },
        Declared {
            name: "max_missed",
            default: ParameterValue::Integer(lockstep.max_missed as i64),
            description: "missed steps in a row after which an agent is lost (read-only)",
        },
        Declared {
            name: "use_sim_time",
            default: ParameterValue::Boolean(false),
            description: "every ROS node has it; the simulator publishes /clock itself",
        },
    ]
}

struct AgentLink {
    agent_id: String,
    species: Species,
    /// Index within its species in the (one-episode) batch.
    index: usize,
    obs: Publisher<AgentObservation>,
    act: Subscription<AgentAction>,
    /// Its action topic's name (after the remaps), as discovery knows it.
    act_topic: String,
    missed: u32,
    /// Lost (silent `max_missed` steps in a row, or its action writer gone): it starts every
    /// later episode inactive, and nothing waits for it, until it answers again.
    lost: bool,
    /// Whether discovery ever showed a writer of its action topic (so that its going away
    /// means the agent left). Never for an agent in the simulator's own participant, whose
    /// writers discovery does not list: such an agent cannot leave on its own.
    matched: bool,
}

/// What a played state shows a recorder: the state and the messages published on it.
pub struct PublishedState<'a> {
    pub batch: &'a EnvBatch,
    /// The observations and dense rewards of this state.
    pub out: &'a env_sim::StepOutput,
    /// The state's messages as published (observations in agent order), with the actions that
    /// produced it as received (`None` on state 0 and for agents that did not answer).
    pub frame: FrameRef<'a>,
    /// Whether each agent was active on the state its action answered: an inactive agent's
    /// action moves nothing, and whether it arrived before the others' is a race, so what the
    /// simulator applied is `frame.actions[k]` where this holds and nothing elsewhere.
    pub acting: &'a [bool],
}

impl Drop for SimulatorNode {
    fn drop(&mut self) {
        crate::rosout::unregister(&self._node.fully_qualified_name());
    }
}

/// The simulator node of one scenario and team.
pub struct SimulatorNode {
    scenario: Scenario,
    team: TeamSpec,
    lockstep: Lockstep,
    _node: Node,
    agents: Vec<AgentLink>,
    state_pub: Publisher<EnvState>,
    markers_pub: Publisher<MarkerArray>,
    clock_pub: Publisher<Clock>,
    poll: Poll,
    /// Episodes played so far: the next one's number on the wire and on the clock.
    episodes_played: u32,
    first_state_sent: bool,
    /// When the next state may go out, under live pacing.
    next_due: Option<Instant>,
    /// The world topics' names (after the remaps): a watcher subscribes to one of them.
    watched_topics: [String; 2],
    services: SimServices,
    /// The seed of episode `k` when no request names one: `episode_seed(run_seed, k)`.
    run_seed: u64,
    /// What a request asked of the running episode.
    asked: Option<Asked>,
    /// The seed of the episode a reset asked for, to play next.
    queued: Option<u64>,
    /// The number of the run's first episode (0, or where an earlier run's clock stopped).
    first_episode: u32,
    /// Who was active on the state the current actions answered (see [`PublishedState`]).
    acting: Vec<bool>,
    /// The last episode's final observations (done), repeated while serving idle.
    final_observations: Vec<AgentObservation>,
}

/// The simulator's services: `~/start_episode`, `~/reset_episode` (mcaa_msgs/srv/StartEpisode)
/// and `~/stop_episode` (mcaa_msgs/srv/StopEpisode).
struct SimServices {
    start: Server<StartEpisodeRequest, StartEpisodeResponse>,
    reset: Server<StartEpisodeRequest, StartEpisodeResponse>,
    stop: Server<StopEpisodeRequest, StopEpisodeResponse>,
}

impl SimServices {
    fn new(node: &mut Node) -> Result<SimServices, Error> {
        let fqn = node.fully_qualified_name();
        Ok(SimServices {
            start: topics::server::<StartEpisode>(node, &format!("{fqn}/start_episode"))?,
            reset: topics::server::<StartEpisode>(node, &format!("{fqn}/reset_episode"))?,
            stop: topics::server::<StopEpisode>(node, &format!("{fqn}/stop_episode"))?,
        })
    }
}

/// What a service request asked of the running episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Asked {
    Stop,
    Reset,
}

impl SimulatorNode {
    /// The node `/mcaa_sim`, with its parameters and `/rosout` ([`SimulatorNode::with_ros`]
    /// with no ROS arguments).
    pub fn new(
        ctx: &ros2_client::Context,
        scenario: &Scenario,
        team: TeamSpec,
        lockstep: Lockstep,
    ) -> Result<SimulatorNode, Error> {
        Self::with_ros(ctx, scenario, team, lockstep, &RosArgs::default())
    }

    /// The simulator node, moved and its topics remapped as `ros` says (an agent's topics are
    /// `/<agent_id>/observation` and `/<agent_id>/action`, its robot's namespace: `-r
    /// /rover_3/observation:=/robot7/observation` speaks to a robot moved with `__ns`); its
    /// settings are read-only parameters ([`sim_parameters`]).
    pub fn with_ros(
        ctx: &ros2_client::Context,
        scenario: &Scenario,
        team: TeamSpec,
        lockstep: Lockstep,
        ros: &RosArgs,
    ) -> Result<SimulatorNode, Error> {
        let place = ros.place("/", SIM_NODE_NAME);
        let values = ros.parameters(&place, &sim_parameters(scenario, &lockstep))?;
        let mut node = topics::new_ros_node(ctx, &place, values, SIM_READ_ONLY)?;
        let topic = |t: &str| ros.topic(&place, SIM_NODE_NAME, t);
        let poll = Poll::new().map_err(Error::io("cannot make a poll"))?;
        let mut agents = Vec::new();
        for s in Species::ALL {
            for i in 0..team.count(s) {
                let agent_id = env_sim::agent_id(s, i);
                let obs = topics::publisher(&mut node, &topic(&topics::observation(&agent_id)))?;
                let act_topic = topic(&topics::action(&agent_id));
                let mut act = topics::lockstep_subscription(&mut node, &act_topic)?;
                poll.registry()
                    .register(&mut act, Token(agents.len()), Interest::READABLE)
                    .map_err(Error::io("cannot watch an action topic"))?;
                agents.push(AgentLink {
                    agent_id,
                    species: s,
                    index: i,
                    obs,
                    act,
                    act_topic,
                    missed: 0,
                    lost: false,
                    matched: false,
                });
            }
        }
        let services = SimServices::new(&mut node)?;
        Ok(SimulatorNode {
            services,
            scenario: scenario.clone(),
            team,
            lockstep,
            state_pub: topics::publisher(&mut node, &topic(topics::ENV_STATE))?,
            markers_pub: topics::publisher(&mut node, &topic(topics::ENV_MARKERS))?,
            clock_pub: topics::publisher(&mut node, &topic(topics::CLOCK))?,
            _node: {
                topics::spin(&mut [&mut node])?;
                crate::rosout::register(&node, None);
                node
            },
            agents,
            poll,
            episodes_played: 0,
            first_state_sent: false,
            next_due: None,
            watched_topics: [topic(topics::ENV_STATE), topic(topics::ENV_MARKERS)],
            run_seed: scenario.seed,
            asked: None,
            queued: None,
            first_episode: 0,
            acting: Vec::new(),
            final_observations: Vec::new(),
        })
    }

    /// The run's seed: episode `k` plays `episode_seed(seed, k)` unless a request names one.
    pub fn set_run_seed(&mut self, seed: u64) {
        self.run_seed = seed;
    }

    /// Episodes played so far (the next one's number).
    pub fn episodes_played(&self) -> u32 {
        self.episodes_played
    }

    /// Numbers the episodes from `first` on: the simulation clock (episode `k`, state `t` is
    /// `k * (steps + 1) + t` seconds) then goes on from where an earlier run left it.
    pub fn set_first_episode(&mut self, first: u32) {
        self.episodes_played = first;
        self.first_episode = first;
    }

    /// The seed a `reset_episode` asked the next episode to play, if one did (taken).
    pub fn take_queued(&mut self) -> Option<u64> {
        self.queued.take()
    }

    /// The seed a start or reset request asks for: its own, or the run's next.
    fn requested_seed(&self, req: &StartEpisodeRequest) -> u64 {
        if req.use_seed {
            req.seed
        } else {
            env_sim::episode_seed(
                self.run_seed,
                (self.episodes_played - self.first_episode) as u64,
            )
        }
    }

    /// Between episodes: waits for a `start_episode` or `reset_episode` request and answers
    /// it; the seed of the episode to play (a reset queued while running comes first). A stop
    /// is refused: nothing runs.
    pub fn next_requested(&mut self, stop: &Arc<AtomicBool>) -> Result<u64, Error> {
        let mut last_sign = Instant::now();
        loop {
            // A sign of life for the agents (a done observation changes nothing in them), so
            // that waiting for a request never looks to them like a simulator gone.
            if last_sign.elapsed() >= IDLE_SIGN {
                for (a, o) in self.agents.iter().zip(&self.final_observations) {
                    let _ = topics::publish(&a.obs, o.clone(), Duration::from_millis(50));
                }
                last_sign = Instant::now();
            }
            if let Some(seed) = self.queued.take() {
                return Ok(seed);
            }
            if stop.load(Ordering::Relaxed) {
                return Err(Error::Interrupted);
            }
            for (id, _) in topics::requests(&self.services.stop, "stop_episode") {
                let response = StopEpisodeResponse {
                    success: false,
                    message: "no episode is running".into(),
                    episode: self.episodes_played,
                    steps: 0,
                };
                topics::respond(&self.services.stop, "stop_episode", id, response);
            }
            for which in [&self.services.start, &self.services.reset] {
                if let Some((id, req)) = topics::requests(which, "start_episode").pop() {
                    let seed = self.requested_seed(&req);
                    let response = StartEpisodeResponse {
                        success: true,
                        message: format!("episode {} on seed {seed}", self.episodes_played),
                        episode: self.episodes_played,
                        seed,
                    };
                    topics::respond(which, "start_episode", id, response);
                    return Ok(seed);
                }
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// While episode `episode` runs at state `t`: a stop or a reset ends it (a reset queues
    /// its seed), a start is refused.
    fn serve_running(&mut self, episode: u32, t: u32) {
        for (id, _) in topics::requests(&self.services.start, "start_episode") {
            let response = StartEpisodeResponse {
                success: false,
                message: format!(
                    "episode {episode} is running (state {t}): stop_episode or reset_episode first"
                ),
                episode,
                seed: 0,
            };
            topics::respond(&self.services.start, "start_episode", id, response);
        }
        for (id, _) in topics::requests(&self.services.stop, "stop_episode") {
            let response = if self.asked.is_some() {
                StopEpisodeResponse {
                    success: false,
                    message: format!("episode {episode} is ending already"),
                    episode,
                    steps: t,
                }
            } else {
                self.asked = Some(Asked::Stop);
                StopEpisodeResponse {
                    success: true,
                    message: format!("episode {episode} stopped at state {t}"),
                    episode,
                    steps: t,
                }
            };
            topics::respond(&self.services.stop, "stop_episode", id, response);
        }
        for (id, req) in topics::requests(&self.services.reset, "reset_episode") {
            let response = if self.asked.is_some() {
                StartEpisodeResponse {
                    success: false,
                    message: format!("episode {episode} is ending already"),
                    episode,
                    seed: 0,
                }
            } else {
                self.asked = Some(Asked::Reset);
                // The next episode's seed, counted as if this one had ended.
                let seed = if req.use_seed {
                    req.seed
                } else {
                    env_sim::episode_seed(self.run_seed, (episode - self.first_episode) as u64 + 1)
                };
                self.queued = Some(seed);
                StartEpisodeResponse {
                    success: true,
                    message: format!(
                        "episode {episode} ended at state {t}; episode {} on seed {seed} next",
                        episode + 1
                    ),
                    episode: episode + 1,
                    seed,
                }
            };
            topics::respond(&self.services.reset, "reset_episode", id, response);
        }
    }

    /// The agent ids of the team, in agent order.
    pub fn agent_ids(&self) -> Vec<String> {
        self.agents.iter().map(|a| a.agent_id.clone()).collect()
    }

    /// Plays one episode on `seed`; `on_state` sees every state with what was published on it.
    pub fn run_episode(
        &mut self,
        seed: u64,
        stop: &Arc<AtomicBool>,
        mut on_state: impl FnMut(PublishedState<'_>),
    ) -> Result<EpisodeScore, Error> {
        let episode = self.episodes_played;
        let mut batch = EnvBatch::uniform(&self.scenario, self.team, 1)?;
        let mut out = batch.new_output();
        let mut actions = batch.new_actions();
        batch.reset(&[seed], &mut out)?;
        for a in &mut self.agents {
            a.missed = 0;
            // An agent that left between episodes, or while nothing waited for it (out of
            // energy, say), is lost now: else the new episode would wait for it, active.
            if !a.lost {
                let writers = self._node.publisher_count(&a.act_topic);
                if writers > 0 {
                    a.matched = true;
                } else if a.matched {
                    tracing::warn!(agent = %a.agent_id, "its action writer is gone: lost");
                    a.matched = false;
                    a.lost = true;
                }
            }
            if a.lost {
                // Lost in an earlier episode: inactive from the start, nobody waits for it;
                // its observations still go out, and an answer brings it back next episode.
                tracing::info!(agent = %a.agent_id, "lost earlier: inactive until it answers again");
                batch.deactivate(a.species, a.index);
            }
        }
        let mut received: Vec<Option<AgentAction>> = vec![None; self.agents.len()];
        self.acting = vec![false; self.agents.len()];
        if !self.first_state_sent {
            self.wait_for_watchers(stop)?;
        }
        self.pace(stop)?;
        let mut observations = self.publish_observations(&batch, &out, episode);
        // The very first state goes out to watchers only once the team has answered it: by
        // then discovery has settled, and a watcher started with the agents sees state 0 too
        // (volatile topics keep nothing for late joiners).
        let mut world_pending = !self.first_state_sent;
        if !world_pending {
            self.publish_world(
                &batch,
                &out,
                episode,
                &observations,
                &received,
                &mut on_state,
            );
        }
        self.asked = None;
        while !batch.is_done() {
            if stop.load(Ordering::Relaxed) {
                return Err(Error::Interrupted);
            }
            let t = batch.t();
            self.serve_running(episode, t);
            if self.asked.is_some() {
                break;
            }
            let timeout = if self.first_state_sent {
                self.lockstep.step_timeout
            } else {
                self.lockstep.start_timeout
            };
            let heard;
            (received, heard) = self.collect_actions(&batch, &out, episode, t, timeout, stop)?;
            if t % GRAPH_CHECK_STEPS == 0 {
                self.note_matched_writers(&heard);
            }
            if self.asked.is_some() {
                break;
            }
            self.first_state_sent = true;
            if world_pending {
                let none = vec![None; self.agents.len()];
                self.publish_world(&batch, &out, episode, &observations, &none, &mut on_state);
                world_pending = false;
            }
            self.acting.clear();
            self.acting.extend(
                self.agents
                    .iter()
                    .map(|a| batch.agents(a.species).active[a.index]),
            );
            self.fill_actions(&mut batch, &received, &heard, &mut actions);
            batch.step(&actions, &mut out);
            self.pace(stop)?;
            observations = self.publish_observations(&batch, &out, episode);
            self.publish_world(
                &batch,
                &out,
                episode,
                &observations,
                &received,
                &mut on_state,
            );
        }
        if let Some(asked) = self.asked.take() {
            // Ended by a request: the agents see the episode's end (done) on the state it
            // stopped at, and start afresh with the next one.
            tracing::info!(
                episode,
                state = batch.t(),
                "{asked:?} requested: episode ended"
            );
            let stamp = self.stamp(&batch, episode);
            for a in &self.agents {
                let mut o = self.observation(a, &batch, &out, stamp);
                o.done = true;
                let _ = topics::publish(&a.obs, o, Duration::from_millis(500));
            }
        }
        // What a serving simulator repeats while it waits for the next request.
        let stamp = self.stamp(&batch, episode);
        self.final_observations = self
            .agents
            .iter()
            .map(|a| AgentObservation {
                done: true,
                ..self.observation(a, &batch, &out, stamp)
            })
            .collect();
        self.episodes_played += 1;
        Ok(batch.episode_score(0))
    }

    /// Marks matched the agents heard on this state whose action writer discovery now lists,
    /// so that a later departure is seen even where nothing waits for them (an agent out of
    /// energy is not waited for). A graph query copies every discovered writer: a few a
    /// episode, not one a state.
    fn note_matched_writers(&mut self, heard: &[bool]) {
        for (a, &heard) in self.agents.iter_mut().zip(heard) {
            if heard && !a.matched && self._node.publisher_count(&a.act_topic) > 0 {
                a.matched = true;
            }
        }
    }

    /// Waits until the world topics have the watchers asked for, or the start timeout (then
    /// says so and goes on).
    fn wait_for_watchers(&self, stop: &Arc<AtomicBool>) -> Result<(), Error> {
        let want = self.lockstep.watchers;
        if want == 0 {
            return Ok(());
        }
        // Discovery's count of the readers on each topic (remote ones: this participant's own
        // are not discovered).
        let count = || {
            self.watched_topics
                .iter()
                .map(|t| self._node.subscription_count(t))
                .max()
                .unwrap_or(0)
        };
        let start = Instant::now();
        let mut seen = count();
        while seen < want {
            if stop.load(Ordering::Relaxed) {
                return Err(Error::Interrupted);
            }
            if start.elapsed() > self.lockstep.start_timeout {
                tracing::warn!(
                    "{seen} of {want} watchers after {:?}: starting without the rest",
                    self.lockstep.start_timeout
                );
                return Ok(());
            }
            std::thread::sleep(Duration::from_millis(20));
            seen = count();
        }
        // Matched here is not yet matched there: the watcher drops what comes before it has
        // seen this writer's own announcement, so give discovery a moment to finish.
        let settle = Instant::now() + WATCHER_SETTLE;
        while Instant::now() < settle {
            if stop.load(Ordering::Relaxed) {
                return Err(Error::Interrupted);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        tracing::info!("{seen} watchers of /env/state or /env/markers: starting");
        Ok(())
    }

    /// Under live pacing, waits until the next state is due (the stop flag still heard).
    fn pace(&mut self, stop: &Arc<AtomicBool>) -> Result<(), Error> {
        let Some(period) = self.lockstep.period else {
            return Ok(());
        };
        if let Some(due) = self.next_due {
            loop {
                if stop.load(Ordering::Relaxed) {
                    return Err(Error::Interrupted);
                }
                let now = Instant::now();
                if now >= due {
                    break;
                }
                std::thread::sleep((due - now).min(Duration::from_millis(50)));
            }
        }
        // From the due time, not from now: the period holds on average even when a sleep
        // overshoots; a state later than due (a slow team) restarts the schedule from now.
        let now = Instant::now();
        self.next_due = Some(match self.next_due {
            Some(due) if now < due + period => due + period,
            _ => now + period,
        });
        Ok(())
    }

    fn observation(
        &self,
        a: &AgentLink,
        batch: &EnvBatch,
        out: &env_sim::StepOutput,
        stamp: msgs::builtin_interfaces::Time,
    ) -> AgentObservation {
        msgs::Frame::observation(batch, out, 0, a.species, a.index, stamp)
    }

    fn stamp(&self, batch: &EnvBatch, episode: u32) -> msgs::builtin_interfaces::Time {
        msgs::Frame::stamp(batch, episode, &self.scenario)
    }

    /// Publishes every agent's observation of the current state.
    fn publish_observations(
        &self,
        batch: &EnvBatch,
        out: &env_sim::StepOutput,
        episode: u32,
    ) -> Vec<AgentObservation> {
        let stamp = self.stamp(batch, episode);
        let observations: Vec<AgentObservation> = self
            .agents
            .iter()
            .map(|a| self.observation(a, batch, out, stamp))
            .collect();
        for (a, o) in self.agents.iter().zip(&observations) {
            topics::publish(&a.obs, o.clone(), Duration::from_millis(500)).unwrap_or_else(|e| {
                tracing::warn!("cannot publish {}: {e}", topics::observation(&a.agent_id))
            });
        }
        observations
    }

    /// Publishes the world's messages of the current state (`/clock`, `/env/state`,
    /// `/env/markers`: the observations went out before, the actions are the agents') and shows
    /// the whole frame to `on_state`.
    #[allow(clippy::too_many_arguments)]
    fn publish_world(
        &self,
        batch: &EnvBatch,
        out: &env_sim::StepOutput,
        episode: u32,
        observations: &[AgentObservation],
        received: &[Option<AgentAction>],
        on_state: &mut impl FnMut(PublishedState<'_>),
    ) {
        let (clock, state, markers) = msgs::Frame::world(batch, 0, episode, &self.scenario);
        let frame = FrameRef {
            actions: received,
            observations,
            clock: &clock,
            state: &state,
            markers: &markers,
        };
        let patience = Duration::from_millis(500);
        for m in frame.messages() {
            let sent = match m {
                FrameMessage::Action { .. } | FrameMessage::Observation { .. } => continue,
                FrameMessage::Clock(c) => topics::publish(&self.clock_pub, c.clone(), patience),
                FrameMessage::State(s) => topics::publish(&self.state_pub, s.clone(), patience),
                FrameMessage::Markers { msg, .. } => {
                    topics::publish(&self.markers_pub, msg.clone(), patience)
                }
            };
            if let Err(e) = sent {
                tracing::warn!("cannot publish {}: {e}", m.topic());
            }
        }
        on_state(PublishedState {
            batch,
            out,
            frame,
            acting: &self.acting,
        });
    }

    /// Waits for the actions of step `t` from every active agent, until `timeout`.
    fn collect_actions(
        &mut self,
        batch: &EnvBatch,
        out: &env_sim::StepOutput,
        episode: u32,
        t: u32,
        timeout: Duration,
        stop: &Arc<AtomicBool>,
    ) -> Result<(Vec<Option<AgentAction>>, Vec<bool>), Error> {
        let mut got: Vec<Option<AgentAction>> = vec![None; self.agents.len()];
        let mut heard = vec![false; self.agents.len()];
        let mut refused = vec![false; self.agents.len()];
        let waiting = |got: &[Option<AgentAction>], refused: &[bool], agents: &[AgentLink]| {
            (0..agents.len())
                .filter(|&k| {
                    got[k].is_none()
                        && !refused[k]
                        && batch.agents(agents[k].species).active[agents[k].index]
                })
                .collect::<Vec<usize>>()
        };
        let stamp = self.stamp(batch, episode);
        let start = Instant::now();
        let mut last_send = Instant::now();
        let mut last_serve = Instant::now();
        let mut events = Events::with_capacity(64);
        // The topics to read: all of them first, then those the poll says have data (and all
        // again after a wait that ended without any).
        let mut ready: Vec<usize> = (0..self.agents.len()).collect();
        loop {
            for &k in &ready {
                self.drain(k, t, stamp, &mut got, &mut heard, &mut refused);
            }
            // An agent whose action writer DDS matched and then lost has left: no waiting. Asked
            // of a late agent only, once the node's spinner has long tracked the graph.
            let late = self.first_state_sent && start.elapsed() >= self.lockstep.resend;
            for k in waiting(&got, &refused, &self.agents)
                .into_iter()
                .filter(|_| late)
            {
                let writers = self._node.publisher_count(&self.agents[k].act_topic);
                let a = &mut self.agents[k];
                if writers > 0 {
                    a.matched = true;
                } else if a.matched {
                    tracing::warn!(agent = %a.agent_id, step = t, "its action writer is gone: lost");
                    a.matched = false;
                    a.missed = self.lockstep.max_missed.saturating_sub(1);
                    refused[k] = true;
                }
            }
            let pending = waiting(&got, &refused, &self.agents);
            if pending.is_empty() {
                break;
            }
            // A team that does not answer (an agent still unconfigured) must not keep a stop
            // or reset from being heard.
            if last_serve.elapsed() >= self.lockstep.resend {
                self.serve_running(episode, t);
                last_serve = Instant::now();
                if self.asked.is_some() {
                    break;
                }
            }
            if stop.load(Ordering::Relaxed) {
                return Err(Error::Interrupted);
            }
            let elapsed = start.elapsed();
            if elapsed >= timeout {
                for &k in &pending {
                    tracing::warn!(agent = %self.agents[k].agent_id, step = t, "no action within {timeout:?}: zero action");
                }
                break;
            }
            if last_send.elapsed() >= self.lockstep.resend {
                for &k in &pending {
                    let o = self.observation(&self.agents[k], batch, out, stamp);
                    let _ = topics::publish(&self.agents[k].obs, o, Duration::from_millis(50));
                }
                last_send = Instant::now();
            }
            let wait = self
                .lockstep
                .resend
                .min(timeout - elapsed)
                .max(Duration::from_micros(100));
            if let Err(e) = self.poll.poll(&mut events, Some(wait))
                && e.kind() != std::io::ErrorKind::Interrupted
            {
                return Err(Error::Io {
                    what: "waiting for actions",
                    source: e,
                });
            }
            ready.clear();
            ready.extend(events.iter().map(|e| e.token().0));
            if ready.is_empty() {
                ready.extend(0..self.agents.len());
            }
        }
        Ok((got, heard))
    }

    /// Takes every action waiting on agent `k`'s topic, keeping the first valid one for step `t`.
    #[allow(clippy::too_many_arguments)]
    fn drain(
        &mut self,
        k: usize,
        t: u32,
        stamp: msgs::builtin_interfaces::Time,
        got: &mut [Option<AgentAction>],
        heard: &mut [bool],
        refused: &mut [bool],
    ) {
        let a = &mut self.agents[k];
        loop {
            let msg = match a.act.take() {
                Ok(Some((msg, _))) => msg,
                Ok(None) => return,
                Err(e) => {
                    tracing::warn!(agent = %a.agent_id, "undecodable action: {e}");
                    continue;
                }
            };
            heard[k] = true;
            if a.lost {
                tracing::info!(agent = %a.agent_id, step = t, "answers again: active from the next episode");
                a.lost = false;
                return;
            }
            if got[k].is_some() || refused[k] {
                continue; // a repeat of the answer already judged
            }
            let earlier = msg.header.stamp != stamp && msg.header.stamp.as_nanos() != 0;
            if (msg.step < t || earlier) && msg.agent_id == a.agent_id {
                // The answer to an observation sent again: its step is already played.
                tracing::debug!(agent = %a.agent_id, step = t, "repeat answer for step {}", msg.step);
                continue;
            }
            match check_action(a.species, &a.agent_id, t, stamp, &msg) {
                Ok(()) => got[k] = Some(msg),
                Err(why) => {
                    // It answered, badly: the zero action, and no more waiting for it.
                    tracing::warn!(agent = %a.agent_id, step = t, "action refused ({why}): zero action");
                    refused[k] = true;
                }
            }
        }
    }

    /// Copies the received actions into the batch's buffer: zero for every agent without a
    /// valid one; an agent silent for `max_missed` steps in a row (nothing at all on its topic,
    /// not even a malformed action) is lost and goes inactive.
    fn fill_actions(
        &mut self,
        batch: &mut EnvBatch,
        received: &[Option<AgentAction>],
        heard: &[bool],
        actions: &mut PerSpecies<Vec<f32>>,
    ) {
        for ((a, r), &heard) in self.agents.iter_mut().zip(received).zip(heard) {
            let slot = &mut actions[a.species][a.index * ACTION_DIM..(a.index + 1) * ACTION_DIM];
            match r {
                Some(msg) => {
                    slot.copy_from_slice(&msg.data);
                    a.missed = 0;
                }
                None => {
                    slot.fill(0.0);
                    if heard {
                        a.missed = 0;
                    } else if batch.agents(a.species).active[a.index] {
                        a.missed += 1;
                        if a.missed >= self.lockstep.max_missed {
                            tracing::warn!(agent = %a.agent_id, "{} steps without an action: lost, inactive", a.missed);
                            batch.deactivate(a.species, a.index);
                            a.lost = true;
                        }
                    }
                }
            }
        }
    }
}

/// Why an action was refused: the agent then acts with the zero action for that step.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Refusal {
    #[error("addressed from {0:?}")]
    OtherAgent(String),
    #[error("for step {0}, stale")]
    Stale(u32),
    #[error("stamped {0:?}, from another episode")]
    OtherEpisode(msgs::builtin_interfaces::Time),
    #[error("{0} values, want {ACTION_DIM}")]
    Length(usize),
    #[error("component {component} is {value}")]
    NotFinite { component: usize, value: f32 },
    #[error("component {component} = {value} outside [{low}, {high}]")]
    OutOfRange {
        component: usize,
        value: f32,
        low: f32,
        high: f32,
    },
}

/// Why an action for step `t` (the observation stamped `stamp`) cannot be used, if it cannot.
/// An action carries its observation's stamp (episodes reuse step numbers); a zero stamp (a
/// peer that leaves the header empty) is matched on the step alone.
pub fn check_action(
    s: Species,
    agent_id: &str,
    t: u32,
    stamp: msgs::builtin_interfaces::Time,
    msg: &AgentAction,
) -> Result<(), Refusal> {
    if msg.agent_id != agent_id {
        return Err(Refusal::OtherAgent(msg.agent_id.clone()));
    }
    if msg.step != t {
        return Err(Refusal::Stale(msg.step));
    }
    if msg.header.stamp != stamp && msg.header.stamp.as_nanos() != 0 {
        return Err(Refusal::OtherEpisode(msg.header.stamp));
    }
    if msg.data.len() != ACTION_DIM {
        return Err(Refusal::Length(msg.data.len()));
    }
    let (lo, hi) = (s.action_low(), s.action_high());
    for (c, &v) in msg.data.iter().enumerate() {
        if !v.is_finite() {
            return Err(Refusal::NotFinite {
                component: c,
                value: v,
            });
        }
        if v < lo[c] || v > hi[c] {
            return Err(Refusal::OutOfRange {
                component: c,
                value: v,
                low: lo[c],
                high: hi[c],
            });
        }
    }
    Ok(())
}
