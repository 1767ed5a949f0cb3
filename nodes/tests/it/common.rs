//! A team bundle of random policies and a context per test domain.

use env_sim::{Scenario, TeamSpec};
use policies::TeamBundle;

/// One random policy per species, every slot of `team` on its species' policy.
pub fn random_bundle(scenario: &Scenario, team: TeamSpec, seed: u64) -> TeamBundle {
    TeamBundle::untrained(scenario, team, seed)
}

/// As [`random_bundle`], with stations that read their slot code (`ppo.slot_input`), their
/// action head scaled up so that the slot moves what they do: a slot-reading agent node must
/// still equal the in-process team.
pub fn slot_reading_bundle(scenario: &Scenario, team: TeamSpec, seed: u64) -> TeamBundle {
    let b = TeamBundle::untrained(scenario, team, seed);
    let mut noise = policies::Noise::new(seed ^ 0x5107);
    let policies: Vec<policies::Policy> = b
        .policies
        .iter()
        .map(|p| {
            if p.spec.species != env_sim::Species::Comms {
                return p.clone();
            }
            let mut p = policies::Policy::new(p.spec.clone().with_slot_input(true), &mut noise);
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
    }
    .context()
    .unwrap()
}

pub fn small_team() -> TeamSpec {
    TeamSpec::new(3, 1, 2)
}
