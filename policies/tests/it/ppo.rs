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
        (
            PpoConfig {
                max_log_std: Some(2.0),
                ..PpoConfig::default()
            },
            "max_log_std",
        ),
        (
            PpoConfig {
                mean_penalty: -1.0,
                ..PpoConfig::default()
            },
            "mean_penalty",
        ),
    ] {
        let e = PpoTrainer::new(&scenario, Species::Rover, cfg, 1)
            .err()
            .unwrap();
        assert!(e.to_string().contains(field), "{e}");
    }
}

/// `critic_time`: the critic reads t / T after the policy's inputs, the actor does not, and a
/// critic trained on a fixed 60-step horizon learns that less of the return is left late in the
/// episode. A critic of the other kind handed to a trainer is replaced by one of its kind.
#[test]
fn a_time_reading_critic_learns_that_less_return_is_left_late() {
    use policies::{Critic, Noise, Policy, Scratch};
    let scenario = Scenario::load("loose").unwrap();
    let cfg = PpoConfig {
        critic_time: true,
        ..PpoConfig::default()
    };
    let mut ppo = PpoTrainer::new(&scenario, Species::Rover, cfg.clone(), 11).unwrap();
    for _ in 0..12 {
        ppo.update().unwrap();
    }
    let spec = ppo.policy().spec.clone();
    let without = PpoConfig {
        critic_time: false,
        ..cfg.clone()
    };
    let plain = without.new_spec(&scenario, Species::Rover).unwrap();
    assert_eq!(spec, plain, "the actor's inputs do not change");
    assert_eq!(ppo.policy().actor.input_dim(), spec.input_dim());
    let critic = ppo.critic();
    assert!(critic.time_input);
    assert_eq!(critic.net.input_dim(), spec.input_dim() + 1);

    // A rover at the centre with full energy and nothing in sight, early and late.
    let mut obs = vec![0.0f32; spec.input_dim()];
    let n = obs.len();
    obs[n - 3] = 1.0;
    obs[n - 2] = 0.5;
    obs[n - 1] = 0.5;
    let value_at = |t: f32| {
        let mut row = obs.clone();
        row.push(t);
        let mut v = [0.0f32];
        critic.values(&row, spec.input_map(), &mut Scratch::default(), &mut v);
        v[0]
    };
    let (early, late) = (value_at(0.0), value_at(59.0 / 60.0));
    eprintln!("value with full energy at t = 0: {early:.3}, at t = 59: {late:.3}");
    assert!(early > late + 0.1, "early {early}, late {late}");

    // Handed a critic without the time, the trainer starts a critic of its own kind.
    let mut noise = Noise::new(5);
    let policy = Policy::new(spec.clone(), &mut noise);
    let old = Critic::new(&spec, false, &mut noise);
    let retrained =
        PpoTrainer::with_policy(&scenario, policy, Some(old), cfg, noise.fork()).unwrap();
    assert!(retrained.critic().time_input);
    assert_eq!(retrained.critic().net.input_dim(), spec.input_dim() + 1);
}

/// `max_log_std`: a policy whose noise has grown above the cap starts PPO at the cap, and no
/// update lifts it; components below it are left alone. Without the cap the same policy keeps
/// its log std.
#[test]
fn the_noise_cap_holds_the_log_std_through_every_update() {
    use policies::{Noise, Policy};
    let scenario = Scenario::load("loose").unwrap();
    let mut noise = Noise::new(21);
    let spec = PpoConfig::default()
        .new_spec(&scenario, Species::Rover)
        .unwrap();
    let mut policy = Policy::new(spec, &mut noise);
    policy.log_std = vec![0.4, -0.2, -1.5];
    let train = |max_log_std: Option<f32>| {
        let cfg = PpoConfig {
            envs: 2,
            max_log_std,
            ..PpoConfig::default()
        };
        let mut ppo =
            PpoTrainer::with_policy(&scenario, policy.clone(), None, cfg, Noise::new(22)).unwrap();
        let start = ppo.policy().log_std.clone();
        let mut seen = start.clone();
        for _ in 0..4 {
            ppo.update().unwrap();
            seen.iter_mut()
                .zip(&ppo.policy().log_std)
                .for_each(|(m, &l)| *m = m.max(l));
        }
        (start, seen, ppo.policy().log_std.clone())
    };
    let (start, highest, _) = train(Some(-1.0));
    assert_eq!(start, vec![-1.0, -1.0, -1.5], "capped from the start");
    assert!(highest[..2].iter().all(|&l| l == -1.0), "{highest:?}");
    assert!(highest[2] <= -1.0, "{highest:?}");
    let (start, _, end) = train(None);
    assert_eq!(start, vec![0.4, -0.2, -1.5], "no cap, no change");
    assert_ne!(end, start, "the updates move the log std");
}

/// A policy carried into the next stage of `adapt` (vanilla POIs, then low-power ones) retrains
/// there: its memory reads the scenario's POI values over every stage, so one spec serves every
/// stage (and crossover and the islands compare equal specs); one whose observation the stage
/// does not give is still refused.
#[test]
fn a_policy_carried_into_a_new_stage_retrains_there() {
    use policies::{MemoryFeature, Noise, Policy};
    let adapt = Scenario::load("adapt").unwrap();
    let (vanilla, low_power) = (adapt.stage(0).unwrap(), adapt.stage(1).unwrap());
    let cfg = PpoConfig::default();
    let spec = cfg.new_spec(&vanilla, Species::Rover).unwrap();
    assert_eq!(spec.memory.features, [MemoryFeature::Served]);
    // Vanilla 10 (stages 1 and 3), timed 30 (stage 3), low-power 10 (stages 2 and 3).
    assert_eq!(spec.memory.values, [10.0, 30.0, 10.0]);
    assert_eq!(cfg.new_spec(&low_power, Species::Rover).unwrap(), spec);
    assert_eq!(adapt.poi_values(), [10.0, 30.0, 10.0]);
    let mut noise = Noise::new(3);
    let policy = Policy::new(spec.clone(), &mut noise);
    let ppo = PpoTrainer::with_policy(&low_power, policy.clone(), None, cfg.clone(), noise.fork())
        .unwrap();
    assert_eq!(ppo.policy().spec, spec);
    // A stage without the own position gives 25 values, not the policy's 27: refused.
    let mut blind = low_power.clone();
    blind.observe_position = false;
    let e = PpoTrainer::with_policy(&blind, policy, None, cfg, noise.fork())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("does not fit the island"), "{e}");
}
