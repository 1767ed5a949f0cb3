//! The emitter and the island's scheduler alone.

use crate::common;

use env_sim::{Scenario, Species};
use learner::Archive;
use learner::{Emitter, Island};
use policies::PolicySpec;
use policies::{Noise, Policy, PpoConfig, PpoTrainer, Scratch};

#[test]
fn emitter_proposes_a_retrained_variant_of_an_archived_policy() {
    let scenario = Scenario::load("loose").unwrap();
    let cfg = common::tiny();
    let island = Island::new(&scenario, Species::Rover, &cfg, Noise::new(3), 1);
    let archive: &Archive = &island.archive;
    let emitter = Emitter { cfg: &cfg.islands };
    let ask = || {
        emitter
            .ask(archive, &None, &mut Noise::new(9), 77, 1)
            .train(&scenario, &cfg, None)
            .unwrap()
    };
    let (a, b) = (ask(), ask());
    assert_eq!(
        a.entry.policy, b.entry.policy,
        "the same noise proposes the same policy"
    );
    assert_eq!(a.entry.descriptor, b.entry.descriptor);
    assert_eq!(a.entry.policy.spec, archive.entries[0].policy.spec);
    assert!(
        archive.policies().all(|p| *p != a.entry.policy),
        "the proposal is new"
    );
}

#[test]
fn island_starts_with_its_population_in_a_fitted_behaviour_space() {
    let scenario = Scenario::load("loose").unwrap();
    let cfg = common::tiny();
    let island = Island::new(&scenario, Species::Drone, &cfg, Noise::new(4), 2);
    assert_eq!(island.archive.len(), cfg.islands.population);
    assert_eq!(
        island.pca.components.len(),
        (cfg.islands.population - 1).min(cfg.islands.pca_components)
    );
    for e in &island.archive.entries {
        assert_eq!(
            e.descriptor.len(),
            scenario.steps as usize * learner::FEATURES
        );
        assert_eq!(e.bc, island.pca.project(&e.descriptor));
        assert!(
            e.descriptor
                .iter()
                .all(|v| v.is_finite() && *v >= 0.0 && *v <= 1.0 + 1e-4),
            "normalised features"
        );
    }
    // Fresh random policies behave differently: the archive spans more than a point.
    assert!(island.archive.coverage(1e-3) > 1);
}

#[test]
fn qd_iterations_account_for_every_candidate() {
    let scenario = Scenario::load("loose").unwrap();
    let cfg = common::tiny();
    let mut rovers = Island::new(&scenario, Species::Rover, &cfg, Noise::new(5), 1);
    let r = rovers.qd_iterations(&scenario, &cfg, 2).unwrap();
    assert_eq!(r.added + r.replaced + r.rejected, cfg.islands.qd_iterations);
    assert_eq!(rovers.archive.len(), cfg.islands.population + r.added);
    assert!(rovers.critic.is_some(), "the island keeps a trained critic");
}

/// The comms island is a population searched like the others by default, and the paper's single
/// policy one option away; refinement keeps one policy for the latter.
#[test]
fn comms_are_a_population_or_the_papers_single_policy() {
    let scenario = Scenario::load("loose").unwrap();
    let cfg = common::tiny();
    let mut comms = Island::new(&scenario, Species::Comms, &cfg, Noise::new(6), 1);
    assert_eq!(comms.archive.len(), cfg.islands.population);
    let distinct = comms
        .archive
        .entries
        .windows(2)
        .all(|w| w[0].policy != w[1].policy);
    assert!(distinct, "every station policy is its own");
    let r = comms.qd_iterations(&scenario, &cfg, 1).unwrap();
    assert_eq!(r.added + r.replaced + r.rejected, cfg.islands.qd_iterations);

    let mut single_cfg = cfg.clone();
    single_cfg.islands.comms_qd = false;
    let mut one = Island::new(&scenario, Species::Comms, &single_cfg, Noise::new(6), 1);
    assert_eq!(one.archive.len(), 1);
    let before = one.archive.entries[0].policy.clone();
    let r = one.qd_iterations(&scenario, &single_cfg, 1).unwrap();
    assert_eq!(
        (r.replaced, r.added),
        (1, 0),
        "PPO retrains the one policy in place"
    );
    assert_eq!(one.archive.len(), 1);
    assert_ne!(one.archive.entries[0].policy, before, "PPO changed it");
    let pop: Vec<_> = (0..5).map(|_| before.clone()).collect();
    let _ = one.replace_population(&scenario, pop, &single_cfg, None, 1);
    assert_eq!(one.archive.len(), 1, "refinement keeps one comms policy");
}

/// New stations start moving: the settle output starts at `settle_bias` before the squash, so
/// at -1.5 a fresh station settles with 0.5 (tanh(-1.5) + 1) = 0.047 (the threshold is 0.5),
/// and at the paper's 0 right at the threshold.
#[test]
fn fresh_comms_start_away_from_the_settle_threshold() {
    let scenario = Scenario::load("loose").unwrap();
    for (bias, want) in [(-1.5f32, 0.5 * ((-1.5f32).tanh() + 1.0)), (0.0, 0.5)] {
        let mut cfg = common::tiny();
        cfg.islands.settle_bias = bias;
        let island = Island::new(&scenario, Species::Comms, &cfg, Noise::new(7), 1);
        let mut scratch = Scratch::default();
        for e in &island.archive.entries {
            let obs = vec![0.3f32; e.policy.spec.obs_dim];
            let slot = policies::SlotIndex { index: 0, count: 4 };
            let a = e
                .policy
                .act(&obs, slot, 0, &mut Default::default(), &mut scratch)
                .unwrap();
            // The rest of the head starts 100x smaller than its bias (last layer scaled 0.01).
            assert!(
                (a[2] - want).abs() < 0.05,
                "settle {} for bias {bias}",
                a[2]
            );
        }
    }
}

/// A scenario whose default team has fewer comms stations than an island needs.
const TWO_COMMS: &str = r#"
name = "two-comms"
[team]
rovers = 10
drones = 6
comms = 2
[[pois]]
count = 4
value = 10.0
"#;

/// docs/LEARNER.md: an island trains PPO on "as many agents as the species has in the scenario's
/// default team, at least 4". The island world (where candidates train and are evaluated) holds
/// 10 rovers and 6 drones as the team does, and 4 stations for the team's 2; and PPO learns from
/// all 4: stations spend no energy, so each of them is a sample at every step of every episode.
#[test]
fn an_island_holds_its_species_count_of_the_default_team_and_at_least_four() {
    let scenario = Scenario::from_toml(TWO_COMMS, "two-comms.toml").unwrap();
    let cfg = PpoConfig {
        envs: 3,
        ..common::tiny().ppo
    };
    for (s, want) in [
        (Species::Rover, 10),
        (Species::Drone, 6),
        (Species::Comms, 4),
    ] {
        let (batch, _) =
            policies::island_batch(&scenario, s, false, cfg.reward, cfg.envs, None).unwrap();
        assert_eq!(batch.agent_count(s), cfg.envs * want, "{s} island");
        for other in Species::ALL.into_iter().filter(|&x| x != s) {
            assert_eq!(batch.agent_count(other), 0, "{other} on the {s} island");
        }
    }
    let spec = PolicySpec::for_scenario(&scenario, Species::Comms, &cfg.hidden)
        .with_features(cfg.features);
    let policy = Policy::new(spec, &mut Noise::new(1));
    let mut ppo =
        PpoTrainer::with_policy(&scenario, policy, None, cfg.clone(), Noise::new(2)).unwrap();
    let stats = ppo.update().unwrap();
    assert_eq!(stats.samples, cfg.envs * 4 * scenario.steps as usize);
}

/// A comms descriptor records how the stations move (`motion`) or where they are (`place`):
/// the same rollout, the closest station and settled features shared ((v, station, POI, settled)
/// against (x, y, station, settled)), the first two of `place` positions inside the world.
#[test]
fn comms_descriptor_records_motion_or_place() {
    use learner::config::CommsDescriptor;
    use learner::{FEATURES, island_rollout};
    let scenario = Scenario::load("loose").unwrap();
    let cfg = common::tiny();
    let spec = PolicySpec::for_scenario(&scenario, Species::Comms, &cfg.ppo.hidden);
    let policy = Policy::new(spec, &mut Noise::new(6));
    let play = |kind| {
        let mut cfg = cfg.clone();
        cfg.islands.comms_descriptor = kind;
        island_rollout(&scenario, &policy, &cfg, None, 2, 40)
    };
    let (motion, place) = (play(CommsDescriptor::Motion), play(CommsDescriptor::Place));
    assert_eq!(motion.reward, place.reward);
    let steps = scenario.steps as usize;
    for t in 0..steps {
        let (m, p) = (
            &motion.descriptor[t * FEATURES..(t + 1) * FEATURES],
            &place.descriptor[t * FEATURES..(t + 1) * FEATURES],
        );
        assert_eq!((m[1], m[3]), (p[2], p[3]), "step {t}");
        for &x in &p[..2] {
            assert!((0.0..=1.0 + 1e-6).contains(&x), "step {t}: {p:?}");
        }
    }
    // After one step every station is within a move (2) of the start square (25 +- 5): the
    // mean position of the stations too.
    let half = (5.0 + 2.0) / 50.0;
    for &x in &place.descriptor[..2] {
        assert!(
            (x - 0.5).abs() <= half + 1e-6,
            "{:?}",
            &place.descriptor[..4]
        );
    }
    assert_ne!(motion.descriptor[..2], place.descriptor[..2]);
}

/// Fresh evaluation seeds advance by `eval_episodes` with every candidate; common ones are the
/// same block for every candidate of every step.
#[test]
fn eval_seeds_are_fresh_or_common() {
    use learner::FIRST_EVAL_SEED;
    use learner::config::EvalSeeds;
    let scenario = Scenario::load("loose").unwrap();
    let mut cfg = common::tiny();
    let seeds = |cfg: &learner::TrainConfig| -> Vec<u64> {
        let mut island = Island::new(&scenario, Species::Rover, cfg, Noise::new(3), 1);
        let mut all: Vec<u64> = island.ask(cfg).iter().map(|c| c.eval_seed).collect();
        all.extend(island.ask(cfg).iter().map(|c| c.eval_seed));
        all
    };
    let fresh = seeds(&cfg);
    assert_eq!(fresh.len(), 2 * cfg.islands.qd_iterations);
    let r = cfg.islands.eval_episodes as u64;
    for w in fresh.windows(2) {
        assert_eq!(w[1], w[0] + r, "{fresh:?}");
    }
    // The population's own evaluations came first.
    assert_eq!(
        fresh[0],
        FIRST_EVAL_SEED + cfg.islands.population as u64 * r
    );
    cfg.islands.eval_seeds = EvalSeeds::Common;
    assert!(seeds(&cfg).iter().all(|&s| s == FIRST_EVAL_SEED));
}

/// `islands.start = "greedy"`: the island's first policy is a clone of the `greedy` script's
/// stations (on loose their error on play it never saw is a small part of a fresh network's),
/// the rest of the population mutated copies of it, and the same seed clones the same policy.
#[test]
fn a_greedy_start_island_holds_the_scripts_clone_and_its_mutants() {
    let scenario = Scenario::load("loose").unwrap();
    let mut cfg = common::tiny();
    cfg.islands.start = learner::config::IslandStart::Greedy;
    let island = Island::new(&scenario, Species::Comms, &cfg, Noise::new(4), 2);
    assert_eq!(island.archive.len(), cfg.islands.population);
    let again = Island::new(&scenario, Species::Comms, &cfg, Noise::new(4), 1);
    assert!(
        island.archive.policies().eq(again.archive.policies()),
        "the same seed clones the same policies on any threads"
    );
    let spec = island.archive.entries[0].policy.spec.clone();
    let teams = policies::demonstration_teams(&scenario, Species::Comms);
    let mut teacher = env_sim::scripted::GreedyTeam::new(&scenario);
    let unseen =
        policies::Demonstrations::record(&scenario, &spec, &mut teacher, &teams, 77).unwrap();
    let fresh = Island::new(&scenario, Species::Comms, &common::tiny(), Noise::new(4), 1);
    let fresh_error = unseen.error(&fresh.archive.entries[0].policy);
    let errors: Vec<f64> = island.archive.policies().map(|p| unseen.error(p)).collect();
    let best = errors.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(
        best < fresh_error / 3.0,
        "clone {errors:?}, fresh {fresh_error}"
    );
    let distinct = island
        .archive
        .policies()
        .filter(|p| **p != island.archive.entries[0].policy)
        .count();
    assert!(distinct >= 1, "mutated copies, not one policy four times");
}
