//! The asymmetric rover domain of the MCAA paper, made exact by `shared/spec/ENVIRONMENT.md`.
//!
//! Rovers capture points of interest (POIs), comms stations must cover a POI for the capture to
//! count, drones scout the low-power POIs that rovers barely see. [`EnvBatch`] steps many
//! episodes at once; observations, actions and rewards live in flat per-species buffers, episode
//! by episode, so a policy reads one species of the whole batch in one pass. Everything is a pure
//! function of (scenario, seeds, actions).
//!
//! ```
//! use env_sim::{EnvBatch, Scenario, Species};
//!
//! let scenario = Scenario::load("loose").unwrap();
//! let mut batch = EnvBatch::uniform(&scenario, scenario.team, 4).unwrap();
//! let mut out = batch.new_output();
//! let mut actions = batch.new_actions();
//! batch.reset(&[1, 2, 3, 4], &mut out).unwrap();
//! assert_eq!(out.obs[Species::Rover].len(), 4 * 10 * 27);
//! while !batch.is_done() {
//!     // Every rover heads north-east with its smallest radius.
//!     for a in actions[Species::Rover].chunks_mut(3) {
//!         a.copy_from_slice(&[1.0, 1.0, 3.0]);
//!     }
//!     batch.step(&actions, &mut out);
//! }
//! let score = batch.episode_score(0);
//! assert!(score.team_fitness >= 0.0 && score.pois_visited <= 24);
//! ```

pub mod batch;
pub mod reward;
pub mod rng;
pub mod scenario;
pub mod scripted;
pub mod snapshot;
pub mod species;

pub use batch::{BatchError, EnvBatch, EpisodeScore, NO_AGENT, StepOutput};
pub use reward::RewardKind;
pub use scenario::{PoiGroup, Scenario, ScenarioError, TeamSpec};
pub use snapshot::{AgentState, EnvState, PoiState};
pub use species::{ACTION_DIM, PerSpecies, Species};

/// The seed of episode `i` of a run started with `run_seed`: consecutive, so runs on disjoint seed
/// ranges never share an episode.
pub fn episode_seed(run_seed: u64, i: u64) -> u64 {
    run_seed.wrapping_add(i)
}
