//! PPO learns, and is reproducible.

use env_sim::{Scenario, Species};
use policies::{PpoConfig, PpoTrainer, evaluate_dense};
use std::time::Instant;

/// On loose rovers, a small seeded budget raises the mean dense reward per step clearly above
/// the untrained policy's.
#[test]
fn ppo_raises_the_dense_reward_of_loose_rovers() {
    let scenario = Scenario::load("loose").unwrap();
    let mut ppo = PpoTrainer::new(&scenario, Species::Rover, PpoConfig::default(), 7).unwrap();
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
