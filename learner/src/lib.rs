//! The MCAA learner (`docs/LEARNER.md`): islands search for diverse policies (PPO and
//! quality-diversity in a PCA behaviour space), the mainland evolves teams on the team fitness,
//! and mu, the team composition, follows the species' contributions (eq. 1-3).
//!
//! One ecological step on a deliberately tiny budget (the defaults are docs/LEARNER.md's):
//!
//! ```
//! use env_sim::Scenario;
//! use learner::{Mcaa, TrainConfig};
//!
//! let scenario = Scenario::load("loose").unwrap();
//! let mut cfg = TrainConfig::default();
//! (cfg.islands.population, cfg.islands.qd_iterations, cfg.islands.ppo_updates) = (2, 1, 1);
//! (cfg.mainland.teams, cfg.mainland.team_size, cfg.mainland.generations) = (4, 6, 2);
//! (cfg.ppo.envs, cfg.ppo.hidden) = (1, vec![8, 8]);
//! let mut run = Mcaa::new(&scenario, cfg, 1, 2).unwrap(); // seed 1, two threads
//! let m = run.step(|_phase| {}).unwrap();
//! assert_eq!((m.iteration, run.iteration), (1, 1));
//! assert!((run.mu().iter().sum::<f64>() - 1.0).abs() < 1e-12);
//! let bundle = run.best_bundle().unwrap().expect("a best team after a step");
//! bundle.check_fits(&scenario).unwrap();
//!
//! // The bundle played and scored on fresh episodes, as `mcaa simulate --bundle` does.
//! let what = learner::Play {
//!     scenario: &scenario,
//!     player: learner::Player::Bundle(&bundle),
//!     swaps: &[],
//!     episodes: 3,
//!     seed: 7,
//!     batch: 2,
//! };
//! let played = learner::play(&what, |_state, _first| {}).unwrap();
//! assert_eq!((played.fitness.len(), played.team), (3, bundle.team()));
//! ```
//!
//! A whole run as `mcaa train` makes one, its checkpoint, metrics, plots and bundle in `out`:
//!
//! ```no_run
//! let mut opts = learner::RunOptions::new("loose", "/tmp/mcaa-run");
//! opts.iterations = Some(3);
//! let done = learner::train(&opts, |event| {
//!     if let learner::RunEvent::Stepped { metrics, .. } = event {
//!         println!("step {}: {:.1}", metrics.iteration, metrics.best_team_fitness);
//!     }
//! })?;
//! println!("exported team: {:?}", done.export());
//! # Ok::<(), learner::Error>(())
//! ```

mod archive;
mod balance;
pub mod config;
mod descriptor;
mod error;
mod island;
mod leaders;
mod mainland;
mod mcaa;
mod parallel;
mod pca;
mod play;
pub mod plot;
mod run;
pub mod work;

pub use archive::{Archive, Entry, Insert};
pub use balance::TeamBalance;
pub use config::TrainConfig;
pub use descriptor::{FEATURES, island_rollout};
pub use error::{Error, Result};
pub use island::{Emitter, FIRST_EVAL_SEED, Island};
pub use mainland::{KeptTeam, TeamSnapshot, evolve_on, fixed_counts, species_fitness};
pub use mcaa::{
    CHECKPOINT_VERSION, EXPORT_SEED, FAULT_CHECKPOINT, Mcaa, Metrics, Phase, TrainError,
};
pub use parallel::{available_threads, par_map};
pub use pca::Pca;
pub use play::{BuiltIn, KindTally, Play, Played, Player, play};
pub use run::{BUNDLE, CHECKPOINT, RunEvent, RunOptions, SAVE_EVERY, Trained, train};
pub use work::{
    Executor, OverTheWire, Threads, WORK_VERSION, WorkContext, WorkError, WorkItem, WorkResult,
};
