//! A team bundle of random policies and a context per test domain.

use env_sim::{Scenario, TeamSpec};
use policies::TeamBundle;

/// One random policy per species, every slot of `team` on its species' policy.
pub fn random_bundle(scenario: &Scenario, team: TeamSpec, seed: u64) -> TeamBundle {
    TeamBundle::untrained(scenario, team, seed)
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
