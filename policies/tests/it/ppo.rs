//! PPO learns, and is reproducible.

use env_sim::{Scenario, Species};
use policies::{PpoConfig, PpoTrainer, evaluate_dense};
use std::time::Instant;

/// On loose rovers, a small seeded budget raises the mean dense reward per step clearly above
/// the untrained policy's.
#[test]
fn ppo_raises_the_dense_reward_of_loose_rovers() {
    let scenario = Scenario::load("loose").unwrap();
    // Trained on the reward it is judged by (the default trains on the team's increments).
    let cfg = PpoConfig {
        reward: env_sim::RewardKind::Dense,
        ..PpoConfig::default()
    };
    let mut ppo = PpoTrainer::new(&scenario, Species::Rover, cfg, 7).unwrap();
    let before = evaluate_dense(&scenario, ppo.policy(), 16, 1_000_000).unwrap();
    let start = Instant::now();
    let mut curve = Vec::new();
    for _ in 0..30 {
        let s = ppo.update().unwrap();
        curve.push(s.mean_reward_per_step);
    }
    let after = evaluate_dense(&scenario, ppo.policy(), 16, 1_000_000).unwrap();
    eprintln!(
        "dense reward per step: untrained {before:.3}, trained {after:.3} ({:.1} s); curve {:?}",
        start.elapsed().as_secs_f64(),
        curve.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>()
    );
    assert!(
        after > 1.3 * before && after - before > 0.3,
        "untrained {before}, trained {after}"
    );
}

/// The same seed on one thread gives the same weights, bit for bit.
#[test]
fn ppo_is_reproducible() {
    let scenario = Scenario::load("loose").unwrap();
    let cfg = PpoConfig {
        envs: 2,
        ..PpoConfig::default()
    };
    let train = |seed| {
        let mut ppo = PpoTrainer::new(&scenario, Species::Drone, cfg.clone(), seed).unwrap();
        for _ in 0..2 {
            ppo.update().unwrap();
        }
        ppo.into_parts()
    };
    let (a, ca) = train(3);
    let (b, cb) = train(3);
    assert_eq!(a, b);
    assert_eq!(ca, cb);
    let (c, _) = train(4);
    assert_ne!(a, c);
}

#[test]
fn bad_config_is_refused_with_its_field() {
    let scenario = Scenario::load("loose").unwrap();
    for (cfg, field) in [
        (
            PpoConfig {
                gamma: 1.5,
                ..PpoConfig::default()
            },
            "gamma",
        ),
        (
            PpoConfig {
                minibatch: 0,
                ..PpoConfig::default()
            },
            "minibatch",
        ),
        (
            PpoConfig {
                hidden: vec![],
                ..PpoConfig::default()
            },
            "hidden",
        ),
    ] {
        let e = PpoTrainer::new(&scenario, Species::Rover, cfg, 1)
            .err()
            .unwrap();
        assert!(e.to_string().contains(field), "{e}");
    }
}
