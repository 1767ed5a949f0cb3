//! A team bundle of random policies and a context per test domain.

use env_sim::{PerSpecies, Scenario, Species, TeamSpec};
use policies::policy::{DEFAULT_HIDDEN, PolicySpec};
use policies::{Noise, Policy, TeamBundle};

/// One random policy per species, every slot of `team` on its species' policy.
pub fn random_bundle(scenario: &Scenario, team: TeamSpec, seed: u64) -> TeamBundle {
    let mut noise = Noise::new(seed);
    let policies: Vec<Policy> = Species::ALL
        .iter()
        .map(|&s| {
            Policy::new(
                PolicySpec::for_scenario(scenario, s, &DEFAULT_HIDDEN),
                &mut noise,
            )
        })
        .collect();
    TeamBundle::new(
        &scenario.name,
        "test",
        policies,
        PerSpecies::from_fn(|s| vec![s.index(); team.count(s)]),
    )
    .unwrap()
}

/// A context on loopback, on `domain` (distinct per test, so concurrent tests never meet).
pub fn context(domain: u16) -> ros2_client::Context {
    nodes::agent_cli::init_logging();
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
