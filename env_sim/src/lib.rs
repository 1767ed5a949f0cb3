//! The asymmetric rover domain of the MCAA paper, made exact by `docs/RULES.md`.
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
//! // Every rover heads north-east with its smallest radius, on four seeds.
//! let play = |seeds: &[u64]| {
//!     let mut batch = EnvBatch::uniform(&scenario, scenario.team, seeds.len()).unwrap();
//!     let mut out = batch.new_output();
//!     let mut actions = batch.new_actions();
//!     batch.reset(seeds, &mut out).unwrap();
//!     assert_eq!(out.obs[Species::Rover].len(), seeds.len() * 10 * 27);
//!     while !batch.is_done() {
//!         for a in actions[Species::Rover].chunks_mut(3) {
//!             a.copy_from_slice(&[1.0, 1.0, 3.0]);
//!         }
//!         batch.step(&actions, &mut out);
//!     }
//!     (0..seeds.len()).map(|e| batch.episode_score(e)).collect::<Vec<_>>()
//! };
//! let scores = play(&[1, 2, 3, 4]);
//! // An episode is a pure function of (scenario, seed, actions), whatever its batch.
//! assert_eq!(play(&[3])[0], scores[2]);
//! // Team fitness is the sum of the POIs' best scores; a visited POI scored above 0.
//! assert!(scores.iter().all(|s| (s.team_fitness > 0.0) == (s.pois_visited > 0)));
//! ```
//!
//! A POI's kind is what the sensors and the pictures tell apart: low-power before timed before
//! vanilla. A refused scenario names the field and the reason:
//!
//! ```
//! use env_sim::{Error, PoiKind, Scenario};
//!
//! let loose = Scenario::load("loose").unwrap();
//! let kinds: Vec<PoiKind> = loose.pois.iter().map(|g| g.kind()).collect();
//! assert_eq!(kinds, PoiKind::ALL);
//! assert_eq!(PoiKind::of(true, true), PoiKind::LowPower);
//! assert_eq!(PoiKind::Timed.name(), "timed");
//!
//! let e = Scenario::from_toml("name = \"x\"\n[[pois]]\ncount = 1\nvalue = -1.0\n", "x.toml")
//!     .unwrap_err();
//! assert!(matches!(e, Error::Field { .. }));
//! assert_eq!(e.field(), Some("pois[0].value"));
//! assert_eq!(e.to_string(), "scenario `x.toml`: field `pois[0].value`: -1 must be a positive number");
//! ```

mod batch;
mod error;
mod observe;
mod poi;
mod reward;
mod rng;
mod scenario;
mod score;
pub mod scripted;
mod snapshot;
mod species;

pub use batch::{EnvBatch, NO_AGENT, StepOutput};
pub use error::{BatchError, Error, Result, ScenarioError};
pub use observe::{locate_poi, quadrant};
pub use poi::{PoiKind, PoiSpec};
pub use reward::RewardKind;
pub use rng::EpisodeRng;
pub use scenario::{PoiGroup, Scenario, TeamSpec, toml_field_at};
pub use score::EpisodeScore;
pub use snapshot::{AgentState, EnvState, PoiState, agent_id};
pub use species::{
    ACTION_DIM, DENSITY_CHANNELS, DENSITY_OBS_DIM, DRONE_OBS_DIM, PerSpecies, Species,
};

/// The seed of episode `i` of a run started with `run_seed`: consecutive, so runs on disjoint seed
/// ranges never share an episode.
pub fn episode_seed(run_seed: u64, i: u64) -> u64 {
    run_seed.wrapping_add(i)
}
