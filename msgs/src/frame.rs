//! The messages of one state of an episode, built as the simulator node publishes them, so that
//! what goes over DDS and what a bag records in-process (`mcaa simulate --record`) are the same
//! messages, made by the same code.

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
        agent_id: env_sim::snapshot::agent_id(s, index),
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
        .map(|(s, i)| observation(batch, out, e, s, i, stamp))
        .collect()
}

/// `/clock`, `/env/state` and `/env/markers` of the current state of episode `e`.
pub fn world(
    batch: &EnvBatch,
    e: usize,
    episode: u32,
    scenario: &Scenario,
) -> (Clock, EnvState, MarkerArray) {
    let stamp = stamp(batch, episode, scenario);
    let state = crate::state_to_msg(&batch.snapshot(e, episode), stamp);
    let markers = crate::markers::of_state(&state, scenario);
    (Clock { clock: stamp }, state, markers)
}

impl Frame {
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
        let (clock, state, markers) = world(batch, e, episode, scenario);
        let observations = observations(batch, out, e, clock.clock);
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
                            agent_id: env_sim::snapshot::agent_id(s, i),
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
