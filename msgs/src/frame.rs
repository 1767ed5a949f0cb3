//! The messages of one state of an episode, built as the simulator node publishes them, so that
//! what goes over DDS and what a bag records in-process (`mcaa simulate --record`) are the same
//! messages, made by the same code.
//!
//! [`FrameRef`] is the one borrowed view of a state's messages: [`FrameRef::messages`] yields
//! them in publication order with their topic, type and publish time. The simulator node
//! publishes a frame, the recorders write one, and both take the order and the topics from
//! here, so a new topic is added in this file (and given a publisher in the node) and nowhere
//! else.

use crate::RosMessage;
use crate::builtin_interfaces::Time;
use crate::mcaa_msgs::{AgentAction, AgentObservation, EnvState, species};
use crate::rosgraph_msgs::Clock;
use crate::std_msgs::Header;
use crate::visualization_msgs::MarkerArray;
use env_sim::{ACTION_DIM, EnvBatch, PerSpecies, Scenario, Species, StepOutput};

/// Every message of one state of episode `e` of a batch.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub clock: Clock,
    pub state: EnvState,
    pub markers: MarkerArray,
    /// In agent order (species-major), as the simulator publishes them.
    pub observations: Vec<AgentObservation>,
    /// The actions that produced this state, in agent order; `None` on state 0 (and, over DDS,
    /// for an agent that did not answer).
    pub actions: Vec<Option<AgentAction>>,
}

// The parts of a frame, made one at a time (what the simulator node publishes as it goes).
impl Frame {
    /// The simulation time of the current state of `batch`, in episode number `episode`.
    pub fn stamp(batch: &EnvBatch, episode: u32, scenario: &Scenario) -> Time {
        crate::sim_time(episode, batch.t(), scenario.steps)
    }

    /// The observation of agent `index` (within its species) of species `s` in episode `e`.
    pub fn observation(
        batch: &EnvBatch,
        out: &StepOutput,
        e: usize,
        s: Species,
        index: usize,
        stamp: Time,
    ) -> AgentObservation {
        let dim = batch.obs_dim(s);
        let i = batch.range(s, e).start + index;
        AgentObservation {
            header: Header::world(stamp),
            agent_id: env_sim::agent_id(s, index),
            species: species::of(s),
            step: batch.t(),
            data: out.obs[s][i * dim..(i + 1) * dim].to_vec(),
            done: batch.is_done(),
        }
    }

    /// Every agent's observation of the current state of episode `e`, in agent order.
    pub fn observations(
        batch: &EnvBatch,
        out: &StepOutput,
        e: usize,
        stamp: Time,
    ) -> Vec<AgentObservation> {
        let team = batch.team(e);
        Species::ALL
            .into_iter()
            .flat_map(|s| (0..team.count(s)).map(move |i| (s, i)))
            .map(|(s, i)| Frame::observation(batch, out, e, s, i, stamp))
            .collect()
    }

    /// `/clock`, `/env/state` and `/env/markers` of the current state of episode `e`.
    pub fn world(
        batch: &EnvBatch,
        e: usize,
        episode: u32,
        scenario: &Scenario,
    ) -> (Clock, EnvState, MarkerArray) {
        let stamp = Frame::stamp(batch, episode, scenario);
        let state = crate::state_to_msg(&batch.snapshot(e, episode), stamp);
        let markers = crate::markers::of_state(&state, scenario);
        (Clock { clock: stamp }, state, markers)
    }
}

impl Frame {
    /// The frame's messages, borrowed.
    pub fn as_ref(&self) -> FrameRef<'_> {
        FrameRef {
            actions: &self.actions,
            observations: &self.observations,
            clock: &self.clock,
            state: &self.state,
            markers: &self.markers,
        }
    }

    /// The frame of the current state of episode `e`, numbered `episode`; `actions` is the
    /// batch's action buffer that produced it (`None` on state 0). An in-process action answers
    /// the previous state's observation, so it carries that state's step and stamp, as an
    /// agent node's does.
    pub fn of(
        batch: &EnvBatch,
        out: &StepOutput,
        e: usize,
        episode: u32,
        scenario: &Scenario,
        actions: Option<&PerSpecies<Vec<f32>>>,
    ) -> Frame {
        let (clock, state, markers) = Frame::world(batch, e, episode, scenario);
        let observations = Frame::observations(batch, out, e, clock.clock);
        let actions = match actions {
            None => vec![None; observations.len()],
            Some(buf) => {
                let t = batch.t().saturating_sub(1);
                let answered = crate::sim_time(episode, t, scenario.steps);
                let team = batch.team(e);
                Species::ALL
                    .into_iter()
                    .flat_map(|s| (0..team.count(s)).map(move |i| (s, i)))
                    .map(|(s, i)| {
                        let j = batch.range(s, e).start + i;
                        Some(AgentAction {
                            header: Header::world(answered),
                            agent_id: env_sim::agent_id(s, i),
                            step: t,
                            data: buf[s][j * ACTION_DIM..(j + 1) * ACTION_DIM].to_vec(),
                        })
                    })
                    .collect()
            }
        };
        Frame {
            clock,
            state,
            markers,
            observations,
            actions,
        }
    }
}

/// Every message of one state, borrowed: what the simulator node shows its callback, what the
/// recorders write.
#[derive(Clone, Copy, Debug)]
pub struct FrameRef<'a> {
    /// The actions that produced this state, in agent order (`None` on state 0, and over DDS
    /// for an agent that did not answer).
    pub actions: &'a [Option<AgentAction>],
    /// In agent order (species-major).
    pub observations: &'a [AgentObservation],
    pub clock: &'a Clock,
    pub state: &'a EnvState,
    pub markers: &'a MarkerArray,
}

/// One message of a frame; `slot` is the agent's place in agent order.
#[derive(Clone, Copy, Debug)]
pub enum FrameMessage<'a> {
    Action {
        slot: usize,
        msg: &'a AgentAction,
    },
    Observation {
        slot: usize,
        msg: &'a AgentObservation,
    },
    Clock(&'a Clock),
    State(&'a EnvState),
    /// Published at the state's stamp (a marker array's own stamps may be absent).
    Markers {
        msg: &'a MarkerArray,
        stamp: Time,
    },
}

impl<'a> FrameRef<'a> {
    /// The messages in the order the simulator node publishes them: the actions that produced
    /// the state (the agents' answers, which came first), the observations, `/clock`,
    /// `/env/state`, `/env/markers`.
    pub fn messages(&self) -> impl Iterator<Item = FrameMessage<'a>> + use<'a> {
        let f = *self;
        let actions = f
            .actions
            .iter()
            .enumerate()
            .filter_map(|(slot, a)| a.as_ref().map(|msg| FrameMessage::Action { slot, msg }));
        let observations = f
            .observations
            .iter()
            .enumerate()
            .map(|(slot, msg)| FrameMessage::Observation { slot, msg });
        let world = [
            FrameMessage::Clock(f.clock),
            FrameMessage::State(f.state),
            FrameMessage::Markers {
                msg: f.markers,
                stamp: f.state.header.stamp,
            },
        ];
        actions.chain(observations).chain(world)
    }
}

/// Where a frame's message goes: a topic of the world, or one of an agent's own topics
/// (`/<agent_id>/<leaf>`), which a writer can name once per agent rather than once per state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TopicName {
    World(&'static str),
    Agent { slot: usize, leaf: &'static str },
}

impl FrameMessage<'_> {
    /// Its topic, by parts.
    pub fn topic_name(&self) -> TopicName {
        use crate::topics;
        match self {
            FrameMessage::Action { slot, .. } => TopicName::Agent {
                slot: *slot,
                leaf: topics::ACTION_LEAF,
            },
            FrameMessage::Observation { slot, .. } => TopicName::Agent {
                slot: *slot,
                leaf: topics::OBSERVATION_LEAF,
            },
            FrameMessage::Clock(_) => TopicName::World(topics::CLOCK),
            FrameMessage::State(_) => TopicName::World(topics::ENV_STATE),
            FrameMessage::Markers { .. } => TopicName::World(topics::ENV_MARKERS),
        }
    }

    /// The agent it is from or for, if it is an agent's.
    pub fn agent_id(&self) -> Option<&str> {
        match self {
            FrameMessage::Action { msg, .. } => Some(&msg.agent_id),
            FrameMessage::Observation { msg, .. } => Some(&msg.agent_id),
            _ => None,
        }
    }

    /// The topic it is published on.
    pub fn topic(&self) -> std::borrow::Cow<'static, str> {
        match (self.topic_name(), self.agent_id()) {
            (TopicName::World(t), _) => t.into(),
            (TopicName::Agent { leaf, .. }, Some(id)) => {
                crate::topics::agent_topic(id, leaf).into()
            }
            (TopicName::Agent { .. }, None) => {
                unreachable!("only agents' messages have agent topics")
            }
        }
    }

    /// Its type's name and `ros2msg` schema (a function, so that a writer builds it once a
    /// channel).
    fn type_info(&self) -> (&'static str, fn() -> String) {
        fn of<M: RosMessage>() -> (&'static str, fn() -> String) {
            (M::TYPE_NAME, M::schema)
        }
        match self {
            FrameMessage::Action { .. } => of::<AgentAction>(),
            FrameMessage::Observation { .. } => of::<AgentObservation>(),
            FrameMessage::Clock(_) => of::<Clock>(),
            FrameMessage::State(_) => of::<EnvState>(),
            FrameMessage::Markers { .. } => of::<MarkerArray>(),
        }
    }

    /// `pkg/msg/Type`.
    pub fn type_name(&self) -> &'static str {
        self.type_info().0
    }

    /// The `ros2msg` schema of its type.
    pub fn schema(&self) -> fn() -> String {
        self.type_info().1
    }

    /// The simulation time it belongs to: its bag publish time.
    pub fn publish_time(&self) -> Time {
        match self {
            FrameMessage::Action { msg, .. } => msg.header.stamp,
            FrameMessage::Observation { msg, .. } => msg.header.stamp,
            FrameMessage::Clock(c) => c.clock,
            FrameMessage::State(s) => s.header.stamp,
            FrameMessage::Markers { stamp, .. } => *stamp,
        }
    }

    /// Appends its CDR (header and payload) to `out`.
    pub fn encode_into(&self, out: &mut Vec<u8>) -> Result<(), crate::Error> {
        use crate::cdr::encode_into;
        match self {
            FrameMessage::Action { msg, .. } => encode_into(out, *msg),
            // Observations are most of a frame's bytes: the hand-written encoder.
            FrameMessage::Observation { msg, .. } => {
                crate::cdr::encode_observation_into(out, msg);
                Ok(())
            }
            FrameMessage::Clock(m) => encode_into(out, *m),
            FrameMessage::State(m) => encode_into(out, *m),
            FrameMessage::Markers { msg, .. } => encode_into(out, *msg),
        }
    }
}
