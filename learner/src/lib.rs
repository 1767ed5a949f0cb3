//! The MCAA learner (`shared/spec/LEARNER.md`): islands search for diverse policies (PPO and
//! quality-diversity in a PCA behaviour space), the mainland evolves teams on the team fitness,
//! and mu, the team composition, follows the species' contributions (eq. 1-3).
//!
//! ```no_run
//! use env_sim::Scenario;
//! use learner::{Mcaa, TrainConfig};
//!
//! let scenario = Scenario::load("loose").unwrap();
//! let mut run = Mcaa::new(&scenario, TrainConfig::default(), 1).unwrap();
//! let m = run.step(|_| {}).unwrap();
//! println!("best team fitness {}, mu {:?}", m.best_team_fitness, run.mu());
//! ```

pub mod archive;
pub mod balance;
pub mod config;
pub mod descriptor;
pub mod island;
pub mod mainland;
pub mod mcaa;
pub mod pca;

pub use balance::TeamBalance;
pub use config::TrainConfig;
pub use mcaa::{Mcaa, Metrics, Phase, TrainError};
