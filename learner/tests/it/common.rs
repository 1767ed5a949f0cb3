//! A training config small enough for a test: every phase runs, in seconds.

use learner::config::{IslandConfig, MainlandConfig};
use learner::{Metrics, TrainConfig};
use policies::PpoConfig;

pub fn tiny() -> TrainConfig {
    TrainConfig {
        islands: IslandConfig {
            population: 4,
            qd_iterations: 2,
            ppo_updates: 1,
            eval_episodes: 1,
            max_archive: 8,
            ..IslandConfig::default()
        },
        mainland: MainlandConfig {
            teams: 8,
            team_size: 10,
            generations: 4,
            eval_episodes: 2,
            ..MainlandConfig::default()
        },
        ppo: PpoConfig {
            envs: 1,
            minibatch: 128,
            epochs: 2,
            hidden: vec![16, 16],
            ..PpoConfig::default()
        },
        ..TrainConfig::default()
    }
}

/// A step's metrics with the wall-clock fields zeroed: what two runs of the same seed share.
pub fn without_clock(mut m: Metrics) -> Metrics {
    m.zero_wall_clock();
    m
}
