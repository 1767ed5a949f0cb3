//! The baselines' parts, each by hand: fixed compositions, the learner island, Malthusian
//! re-allocation on the species' mean return, and whole baseline runs keeping their shape.

use crate::common;

use env_sim::{Scenario, Species, TeamSpec};
use learner::Island;
use learner::config::{Composition, Search, SpeciesFitness};
use learner::{Mcaa, TeamBalance, TrainConfig};
use learner::{fixed_counts, species_fitness};
use policies::Noise;

#[test]
fn fixed_compositions_round_mu_by_largest_remainders() {
    // Uniform, 20 slots: 6.67 each; the two largest remainders (a tie: the lower species
    // first) take the two slots left.
    assert_eq!(fixed_counts(&[1.0, 1.0, 1.0], 20), [7, 7, 6]);
    assert_eq!(fixed_counts(&[0.5, 0.15, 0.35], 20), [10, 3, 7]);
    // 4.5 / 2 / 3.5 of 10: the floors leave one slot, rovers and comms tie at .5: rovers.
    assert_eq!(fixed_counts(&[0.45, 0.2, 0.35], 10), [5, 2, 3]);
    // Unnormalised shares mean the same.
    assert_eq!(fixed_counts(&[2.0, 0.0, 2.0], 5), [3, 0, 2]);
}

#[test]
fn member_fitness_is_credit_per_member_and_softmax_reallocates() {
    // Team 1: 2 rovers, 1 drone, 1 comms; team 2: 1 rover, 0 drones, 3 comms.
    let comps = [TeamSpec::new(2, 1, 1), TeamSpec::new(1, 0, 3)];
    let credit = [[12.0, 3.0, 10.0], [4.0, 0.0, 2.0]];
    // Rovers (12 + 4) / 3, drones 3 / 1, comms (10 + 2) / 4.
    assert_eq!(
        species_fitness(SpeciesFitness::Member, &comps, &[10.0, 4.0], &credit),
        [16.0 / 3.0, 3.0, 3.0]
    );
    // mu = softmax(f / (T max|f|)) whatever it was: f = (4, 2, 0), T = 0.5 gives w = (2, 1, 0).
    let mut b = TeamBalance::from_mu(&[0.9, 0.05, 0.05]);
    b.reallocate(&[4.0, 2.0, 0.0], 0.5);
    let z = 1.0 + 1f64.exp() + 2f64.exp();
    let mu = b.mu();
    let want = [2f64.exp() / z, 1f64.exp() / z, 1.0 / z];
    for (m, w) in mu.iter().zip(want) {
        assert!((m - w).abs() < 1e-12, "{mu:?} against {want:?}");
    }
    // from_mu gives back the shares it was given.
    let mu = TeamBalance::from_mu(&[2.0, 1.0, 1.0]).mu();
    assert!(
        (mu[0] - 0.5).abs() < 1e-12 && (mu[2] - 0.25).abs() < 1e-12,
        "{mu:?}"
    );
}

#[test]
fn a_learner_island_trains_one_policy_on_and_puts_it_in_place_of_the_worst() {
    let scenario = Scenario::load("loose").unwrap();
    let mut cfg = common::tiny();
    cfg.islands.search = Search::Learner;
    let mut island = Island::new(&scenario, Species::Rover, &cfg, Noise::new(3), 1);
    let worst = (0..island.archive.len())
        .min_by(|&a, &b| {
            island.archive.entries[a]
                .reward
                .total_cmp(&island.archive.entries[b].reward)
        })
        .unwrap();
    let candidates = island.ask(&cfg);
    // One learner with the J x K updates QD would have spent on J candidates.
    assert_eq!(candidates.len(), 1);
    assert_eq!(
        candidates[0].updates,
        cfg.islands.qd_iterations * cfg.islands.ppo_updates
    );
    let trained: Vec<_> = candidates
        .into_iter()
        .map(|c| c.train(&scenario, &cfg, None).unwrap())
        .collect();
    let learnt = trained[0].entry.policy.clone();
    let report = island.tell(trained, &cfg);
    assert_eq!((report.added, report.replaced), (0, 1));
    assert_eq!(island.archive.len(), cfg.islands.population);
    assert_eq!(island.archive.entries[worst].policy, learnt);
    assert_eq!(island.learner.as_ref(), Some(&learnt));
    // What migrates into the mainland's teams is the learner alone.
    assert_eq!(island.migrants(), vec![&learnt]);
    // The next step goes on from it.
    assert_eq!(island.ask(&cfg)[0].policy, learnt);
}

fn step_twice(cfg: TrainConfig) -> Mcaa {
    let scenario = Scenario::load("loose").unwrap();
    let mut run = Mcaa::new(&scenario, cfg, 1, 1).unwrap();
    for _ in 0..2 {
        run.step(|_| {}).unwrap();
    }
    run
}

#[test]
fn merl_teams_keep_their_fixed_composition_and_mu_never_moves() {
    let mut cfg = common::tiny().with_merl();
    cfg.balance.initial_mu = Some([0.5, 0.2, 0.3]);
    assert_eq!(cfg.mainland.composition, Composition::Fixed);
    let run = step_twice(cfg);
    for m in &run.history {
        assert!((m.mu_rover - 0.5).abs() < 1e-12 && (m.mu_drone - 0.2).abs() < 1e-12);
    }
    // Every exported candidate is 5 rovers, 2 drones, 3 comms of 10.
    let best = run.best.as_ref().unwrap().team.team();
    assert_eq!(best, TeamSpec::new(5, 2, 3));
    for island in &run.islands {
        assert!(island.learner.is_some(), "{:?}", island.species);
    }
}

#[test]
fn malthusian_mu_is_the_softmax_of_the_last_steps_member_fitness() {
    let cfg = common::tiny().with_malthusian();
    assert_eq!(cfg.mainland.generations, 1);
    let run = step_twice(cfg.clone());
    let m = run.history.last().unwrap();
    let f = [
        m.species_fitness_rover,
        m.species_fitness_drone,
        m.species_fitness_comms,
    ];
    let mut want = TeamBalance::uniform(3);
    want.reallocate(&f, cfg.balance.temperature);
    let mu = run.mu();
    for (a, b) in mu.iter().zip(want.mu()) {
        assert!((a - b).abs() < 1e-12, "{mu:?} against {:?}", want.mu());
    }
}

#[test]
fn icm_runs_one_shared_policy_per_species_with_a_curiosity_module() {
    let run = step_twice(common::tiny().with_icm());
    for island in &run.islands {
        assert_eq!(island.archive.len(), 1, "{:?}", island.species);
        let critic = island.critic.as_ref().unwrap();
        assert!(critic.curiosity.is_some(), "{:?}", island.species);
    }
    // Every slot of a species runs the same policy.
    let best = &run.best.as_ref().unwrap().team;
    for s in Species::ALL {
        let of: Vec<_> = best.slots[s].iter().map(|&i| &best.policies[i]).collect();
        assert!(!of.is_empty(), "{s:?}");
        assert!(of.windows(2).all(|w| w[0] == w[1]), "{s:?}");
    }
}

/// The baselines run on the same threads as MCAA: every one of them gives the same run on one
/// thread as on two.
#[test]
fn every_baseline_is_the_same_on_one_or_two_threads() {
    let scenario = Scenario::load("loose").unwrap();
    let clockless = |run: &Mcaa| -> Vec<String> {
        run.history
            .iter()
            .map(|m| format!("{:?}", common::without_clock(m.clone())))
            .collect()
    };
    for cfg in [
        common::tiny().with_merl(),
        common::tiny().with_malthusian(),
        common::tiny().with_icm(),
    ] {
        let runs: Vec<Mcaa> = [1, 2]
            .into_iter()
            .map(|threads| {
                let mut run = Mcaa::new(&scenario, cfg.clone(), 5, threads).unwrap();
                for _ in 0..2 {
                    run.step(|_| {}).unwrap();
                }
                run
            })
            .collect();
        assert_eq!(clockless(&runs[0]), clockless(&runs[1]));
        assert_eq!(
            runs[0].best.as_ref().map(|b| &b.team.policies),
            runs[1].best.as_ref().map(|b| &b.team.policies)
        );
    }
}
