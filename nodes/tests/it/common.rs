//! A team bundle of random policies and a context per test domain.

use env_sim::{Scenario, TeamSpec};
use policies::TeamBundle;

/// One random policy per species, every slot of `team` on its species' policy.
pub fn random_bundle(scenario: &Scenario, team: TeamSpec, seed: u64) -> TeamBundle {
    TeamBundle::untrained(scenario, team, seed)
}

/// As [`random_bundle`], with policies that read more than their observation: stations their
/// slot code and rovers their slot's cell (`ppo.slot_input`, `ppo.slot_encoding`), every species every memory feature (`ppo.memory`), their action
/// heads scaled up so that slot and memory move what they do. Such an agent node must still
/// equal the in-process team, keeping each agent's memory across steps and starting it again
/// each episode.
pub fn slot_reading_bundle(scenario: &Scenario, team: TeamSpec, seed: u64) -> TeamBundle {
    let b = TeamBundle::untrained(scenario, team, seed);
    let mut noise = policies::Noise::new(seed ^ 0x5107);
    let memory = policies::Memory::new(&policies::MemoryFeature::ALL, scenario);
    let policies: Vec<policies::Policy> = b
        .policies
        .iter()
        .map(|p| {
            let spec = p
                .spec
                .clone()
                .with_slot_input(p.spec.species != env_sim::Species::Drone)
                // Rovers read their slot as its cell (`ppo.slot_encoding = "cell"`).
                .with_slot_cell(
                    (p.spec.species == env_sim::Species::Rover)
                        .then_some([scenario.world.width, scenario.world.height]),
                )
                .with_memory(memory.clone());
            let mut p = policies::Policy::new(spec, &mut noise);
            for w in p.actor.layers.last_mut().unwrap().w.iter_mut() {
                *w *= 30.0;
            }
            p
        })
        .collect();
    TeamBundle::new(
        &b.meta.scenario,
        "slot-reading",
        policies,
        b.slot_policies(),
    )
    .unwrap()
}

/// A context on loopback, on `domain` (distinct per test, so concurrent tests never meet).
pub fn context(domain: u16) -> ros2_client::Context {
    nodes::init_logging();
    nodes::DdsSettings {
        domain_id: domain,
        range: nodes::DiscoveryRange::Localhost,
        security: None,
    }
    .context()
    .unwrap()
}

pub fn small_team() -> TeamSpec {
    TeamSpec::new(3, 1, 2)
}

/// The lockstep of the bit-for-bit tests: a step timeout no loaded machine reaches (a minute), so
/// a slow answer is waited for; a lost one would still show, as [`EveryActionArrived`] checks.
pub fn patient() -> nodes::Lockstep {
    nodes::Lockstep {
        step_timeout: std::time::Duration::from_secs(60),
        ..nodes::Lockstep::default()
    }
}

/// Checks, state by state, that every agent active on the state before answered it: no zero
/// action stood in for a missing one.
#[derive(Default)]
pub struct EveryActionArrived {
    active: Vec<bool>,
}

impl EveryActionArrived {
    pub fn check(&mut self, p: &nodes::PublishedState<'_>) {
        let t = p.batch.t();
        if t > 0 {
            for (k, a) in p.frame.actions.iter().enumerate() {
                assert!(
                    !self.active[k] || a.is_some(),
                    "state {t}: agent {k} was active and its action did not arrive"
                );
            }
        }
        self.active = env_sim::Species::ALL
            .into_iter()
            .flat_map(|s| p.batch.agents(s).active.to_vec())
            .collect();
    }
}
