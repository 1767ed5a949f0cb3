//! Between the simulator's states and their messages, and the simulation clock.

use crate::builtin_interfaces::Time;
use crate::mcaa_msgs::{self, species};
use crate::std_msgs::Header;

/// The simulation time of a state: one second per state, episodes one after another, so that
/// `/clock` only moves forward over a run of episodes. State `step` of the `episode`-th episode
/// (from 0) of episodes of `steps` steps (`steps + 1` states).
pub fn sim_time(episode: u32, step: u32, steps: u32) -> Time {
    Time::from_secs(episode.saturating_mul(steps + 1).saturating_add(step))
}

/// The `/env/state` message of a state, stamped `stamp` in the `world` frame.
pub fn state_to_msg(state: &env_sim::EnvState, stamp: Time) -> mcaa_msgs::EnvState {
    mcaa_msgs::EnvState {
        header: Header::world(stamp),
        episode: state.episode,
        step: state.step,
        agents: state
            .agents
            .iter()
            .map(|a| mcaa_msgs::AgentState {
                agent_id: a.agent_id.clone(),
                species: species::of(a.species),
                x: a.x,
                y: a.y,
                z: a.z,
                radius: a.radius,
                energy: a.energy,
                settled: a.settled,
                active: a.active,
            })
            .collect(),
        pois: state
            .pois
            .iter()
            .map(|p| mcaa_msgs::PoiState {
                id: p.id,
                timed: p.timed,
                low_power: p.low_power,
                x: p.x,
                y: p.y,
                value: p.value,
                coupling: p.coupling,
                detected: p.detected,
                best_score: p.best_score,
            })
            .collect(),
        team_fitness: state.team_fitness,
    }
}

/// The simulator's state from its message; `Err` names an agent with an unknown species.
pub fn state_from_msg(msg: &mcaa_msgs::EnvState) -> Result<env_sim::EnvState, crate::Error> {
    let agents = msg
        .agents
        .iter()
        .map(|a| {
            Ok(env_sim::AgentState {
                agent_id: a.agent_id.clone(),
                species: species::from_wire(a.species).ok_or_else(|| {
                    crate::Error::UnknownSpecies {
                        agent_id: a.agent_id.clone(),
                        species: a.species,
                    }
                })?,
                x: a.x,
                y: a.y,
                z: a.z,
                radius: a.radius,
                energy: a.energy,
                settled: a.settled,
                active: a.active,
            })
        })
        .collect::<Result<Vec<_>, crate::Error>>()?;
    Ok(env_sim::EnvState {
        episode: msg.episode,
        step: msg.step,
        agents,
        pois: msg
            .pois
            .iter()
            .map(|p| env_sim::PoiState {
                id: p.id,
                timed: p.timed,
                low_power: p.low_power,
                x: p.x,
                y: p.y,
                value: p.value,
                coupling: p.coupling,
                detected: p.detected,
                best_score: p.best_score,
            })
            .collect(),
        team_fitness: msg.team_fitness,
    })
}
