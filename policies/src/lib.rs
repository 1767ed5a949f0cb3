//! Policies for the asymmetric rover domain: Gaussian MLPs per species, a fast frozen forward
//! pass for batched rollouts, PPO (the islands' gradient step), weight-space operators for the
//! evolutionary parts, and frozen team bundles.

pub mod bundle;
pub mod candle_net;
pub mod mlp;
pub mod noise;
pub mod operators;
pub mod policy;
pub mod ppo;
pub mod team;

pub use bundle::{BundleError, TeamBundle};
pub use mlp::{Mlp, Scratch};
pub use noise::Noise;
pub use policy::{Critic, Policy, PolicySpec};
pub use ppo::{PpoConfig, PpoTrainer, UpdateStats, evaluate_dense, island_team};
pub use team::TeamController;
