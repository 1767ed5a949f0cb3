//! Policies for the asymmetric rover domain: Gaussian MLPs per species, a fast frozen forward
//! pass for batched rollouts, PPO (the islands' gradient step), weight-space operators for the
//! evolutionary parts, and frozen team bundles.
//!
//! Training (PPO, with candle as the reference for its hand-written gradients and for the ICM
//! baseline) is the default feature `train`; without it (`default-features =
//! false`) the crate is inference only, with no candle in the build: what a robot's agent node
//! needs.
//!
//! Errors: one type for the crate, [`Error`] (`error.rs`), as candle has one; `PpoError` and
//! `BundleError` are its older names.
//!
//! ```
//! use env_sim::{Scenario, Species};
//! use policies::{PpoConfig, PpoTrainer, TeamBundle, evaluate_dense};
//! use env_sim::PerSpecies;
//!
//! let scenario = Scenario::load("loose").unwrap();
//! let cfg = PpoConfig { envs: 1, ..PpoConfig::default() };
//! let mut ppo = PpoTrainer::new(&scenario, Species::Comms, cfg, 7).unwrap();
//! let stats = ppo.update().unwrap();
//! // One environment, the 4 comms stations of loose's team, 60 steps.
//! assert_eq!(stats.samples, 4 * 60);
//! // The dense reward (eq. 10) is positive while any POI has value left, and a pure function
//! // of policy and seeds.
//! let reward = evaluate_dense(&scenario, ppo.policy(), 2, 100).unwrap();
//! assert!(reward > 0.0);
//! assert_eq!(reward, evaluate_dense(&scenario, ppo.policy(), 2, 100).unwrap());
//!
//! // Four comms stations sharing the trained policy, as a frozen bundle.
//! let bundle = TeamBundle::new("loose", "doc", vec![ppo.policy().clone()],
//!     PerSpecies([vec![], vec![], vec![0; 4]])).unwrap();
//! let again = TeamBundle::from_bytes(&bundle.to_bytes()).unwrap();
//! assert_eq!(again.team().comms, 4);
//!
//! // Every fallible call returns the one `policies::Error`, its cause in typed fields.
//! let bad = PpoConfig { clip: 2.0, ..PpoConfig::default() };
//! match PpoTrainer::new(&scenario, Species::Rover, bad, 7) {
//!     Err(e @ policies::Error::Config { .. }) => {
//!         assert_eq!(e.to_string(), "PPO config: field `clip`: 2 is not in (0, 1)")
//!     }
//!     _ => panic!("a clip of 2 is refused"),
//! }
//! let junk = TeamBundle::from_bytes(b"not a bundle").unwrap_err();
//! assert!(matches!(junk, policies::Error::Corrupt(_)));
//! assert!(std::error::Error::source(&junk).is_some());
//! ```

#[cfg(feature = "train")]
mod backprop;
mod bundle;
#[cfg(feature = "train")]
mod candle_net;
#[cfg(feature = "train")]
mod curiosity;
mod error;
#[cfg(feature = "train")]
mod imitation;
mod memory;
mod mlp;
mod noise;
pub mod operators;
mod policy;
#[cfg(feature = "train")]
mod ppo;
mod team;

pub use bundle::{BundleError, TeamBundle};
#[cfg(feature = "train")]
pub use candle_net::TrainableMlp;
pub use error::{Error, ObsLengthError};
#[cfg(feature = "train")]
pub use imitation::{CloneConfig, Demonstrations, clone_policy, demonstration_teams, fit};
pub use memory::{
    AgentMemory, LAND_CORRIDOR, Memory, MemoryFeature, TRAIL_DIM, TRAIL_HERE, TRAIL_NEAR,
};
pub use mlp::{Features, InputMap, Mlp, Scratch};
pub use noise::Noise;
pub use policy::{Critic, DEFAULT_HIDDEN, Policy, PolicySpec, SlotIndex};
#[cfg(feature = "train")]
pub use ppo::{
    Backend, NoiseSpace, Partners, PpoConfig, PpoError, PpoTrainer, SlotEncoding, SquashGradient,
    UpdateStats, evaluate_dense, evaluate_reward, island_batch, island_team, trained_row,
};
pub use team::TeamController;
