//! The mainland alone: teams follow mu, the exported candidates are the teams the mainland
//! scored, elites carry over with their episodes, and refinement sends back at most a population
//! per species.

use crate::common;

use env_sim::{PerSpecies, Scenario, Species};
use learner::{KeptTeam, TeamSnapshot, Threads, evolve_on};
use policies::PolicySpec;
use policies::{Noise, Policy};

fn populations(scenario: &Scenario, n: usize, hidden: &[usize]) -> PerSpecies<Vec<Policy>> {
    let mut noise = Noise::new(21);
    PerSpecies::from_fn(|s| {
        (0..n)
            .map(|_| Policy::new(PolicySpec::for_scenario(scenario, s, hidden), &mut noise))
            .collect()
    })
}

#[test]
fn the_papers_mainland_rescored_on_the_last_generations_seeds_gives_its_figure() {
    let scenario = Scenario::load("loose").unwrap();
    let mut cfg = common::tiny();
    cfg.mainland.keep_elites = false;
    // Every team of the last generation a candidate, so that all of them can be re-scored.
    cfg.mainland.export_candidates = cfg.mainland.teams;
    let pops = populations(&scenario, 3, &cfg.ppo.hidden);
    let mut seed = 1000;
    let out = evolve_on(
        &scenario,
        &pops,
        &pops,
        Vec::new(),
        &[1.0 / 3.0; 3],
        &cfg,
        &mut Noise::new(4),
        &mut seed,
        &Threads(2),
    )
    .unwrap();
    let m = &cfg.mainland;
    assert_eq!(
        seed,
        1000 + (m.generations * m.eval_episodes) as u64,
        "fresh seeds per generation"
    );
    assert_eq!(out.generation_best.len(), m.generations);
    assert_eq!(out.best_fitness, *out.generation_best.last().unwrap());
    assert!(out.kept.is_empty(), "the paper's mainland keeps nothing");
    let last_seed = seed - m.eval_episodes as u64;
    // Every team of the last generation, re-scored on its seeds, gives its figures; the best
    // is the outcome's best, the mean of all the outcome's mean.
    assert_eq!(out.candidates.len(), m.teams);
    let mut total = 0.0;
    for c in &out.candidates {
        let (f, v) = c.evaluate(&scenario, m.eval_episodes, last_seed, 3);
        assert!((f - c.fitness).abs() < 1e-9 && (v - c.visited).abs() < 1e-9);
        assert_eq!(c.team().total(), m.team_size);
        total += f;
    }
    let mean = total / m.teams as f64;
    assert!(
        (mean - out.mean_fitness).abs() < 1e-9,
        "re-scored mean {mean}, outcome {}",
        out.mean_fitness
    );
    let best = &out.candidates[0];
    assert_eq!(best.fitness, out.best_fitness);
    assert!(out.mean_fitness < out.best_fitness, "the teams differ");
    // Refinement sends each island its population: the elites' policies, then crossovers of
    // the other teams' (every species is in some team of 10 drawn uniformly).
    for s in Species::ALL {
        assert_eq!(out.refined[s].len(), cfg.islands.population, "{s}");
    }
    // Candidates come best first.
    assert!(
        out.candidates
            .windows(2)
            .all(|w| w[0].fitness >= w[1].fitness),
        "{:?}",
        out.candidates.iter().map(|c| c.fitness).collect::<Vec<_>>()
    );
}

/// A kept team as a snapshot, to be re-scored: each member its own policy.
fn snapshot(k: &KeptTeam) -> TeamSnapshot {
    let mut slots = PerSpecies::from_fn(|_| Vec::new());
    for (i, (s, _)) in k.members.iter().enumerate() {
        slots[*s].push(i);
    }
    TeamSnapshot {
        fitness: k.score.fitness(),
        visited: k.score.visited(),
        policies: k.members.iter().map(|(_, p)| p.clone()).collect(),
        slots,
    }
}

#[test]
fn elites_survive_an_ecological_step_and_accumulate_their_episodes() {
    let scenario = Scenario::load("loose").unwrap();
    let cfg = common::tiny();
    let pops = populations(&scenario, 3, &cfg.ppo.hidden);
    let (mut noise, mut seed) = (Noise::new(8), 500);
    let first = evolve_on(
        &scenario,
        &pops,
        &pops,
        Vec::new(),
        &[1.0 / 3.0; 3],
        &cfg,
        &mut noise,
        &mut seed,
        &Threads(1),
    )
    .unwrap();
    let m = &cfg.mainland;
    let n_elite = (m.elite_fraction * m.teams as f32).round() as usize;
    assert_eq!(first.kept.len(), n_elite);
    // An elite has been scored in each generation it lived, the last k of the G, on their
    // seeds, which follow each other: its score is a fresh evaluation of its members on
    // exactly those k x R episodes.
    for (n, k) in first.kept.iter().enumerate() {
        let episodes = k.score.episodes;
        assert!(
            episodes % m.eval_episodes == 0
                && (1..=m.generations * m.eval_episodes).contains(&episodes),
            "elite {n}: {episodes} episodes"
        );
        let (f, v) = snapshot(k).evaluate(&scenario, episodes, seed - episodes as u64, 2);
        assert!(
            (f - k.score.fitness()).abs() < 1e-9 && (v - k.score.visited()).abs() < 1e-9,
            "elite {n}: re-scored ({f}, {v}), kept {:?}",
            k.score
        );
    }
    assert!(
        first.kept[0].score.fitness() >= first.kept[n_elite - 1].score.fitness(),
        "best first"
    );
    // Carry the elites with a score no new team can reach: they stay elites for the whole next
    // step, re-scored every generation, and come out with G x R more episodes, the step's
    // G x R seeds in a row, whose fresh evaluation their scores add.
    let mut kept = first.kept.clone();
    for k in &mut kept {
        k.score.fitness_sum = 1e9;
        k.score.visited_sum = 0.0;
        k.score.episodes = 1;
    }
    let step_seed = seed;
    let second = evolve_on(
        &scenario,
        &pops,
        &pops,
        kept.clone(),
        &[1.0 / 3.0; 3],
        &cfg,
        &mut noise,
        &mut seed,
        &Threads(1),
    )
    .unwrap();
    assert_eq!(second.kept.len(), n_elite);
    for k in &second.kept {
        assert!(
            kept.iter().any(|old| old.members == k.members),
            "a carried elite was lost"
        );
        let episodes = m.generations * m.eval_episodes;
        assert_eq!(k.score.episodes, 1 + episodes);
        let (f, v) = snapshot(k).evaluate(&scenario, episodes, step_seed, 2);
        let added = (k.score.fitness_sum - 1e9) / episodes as f64;
        assert!(
            (f - added).abs() < 1e-6 && (v - k.score.visited_sum / episodes as f64).abs() < 1e-9,
            "re-scored ({f}, {v}), accumulated {:?}",
            k.score
        );
    }
}

#[test]
fn teams_are_drawn_from_mu() {
    let scenario = Scenario::load("loose").unwrap();
    let cfg = common::tiny();
    let pops = populations(&scenario, 2, &cfg.ppo.hidden);
    let out = evolve_on(
        &scenario,
        &pops,
        &pops,
        Vec::new(),
        &[1.0, 0.0, 0.0],
        &cfg,
        &mut Noise::new(5),
        &mut 7,
        &Threads(1),
    )
    .unwrap();
    let team = out.candidates[0].team();
    assert_eq!(
        (
            team.count(Species::Rover),
            team.count(Species::Drone),
            team.count(Species::Comms)
        ),
        (cfg.mainland.team_size, 0, 0)
    );
    // Without comms no POI of `loose` can be captured: every team scores nothing, and under
    // "team" species fitness every species sees that mean.
    assert_eq!(out.species_fitness, [0.0; 3]);
    assert!(out.refined[Species::Drone].is_empty() && out.refined[Species::Comms].is_empty());
}

/// A whole mainland step computes the same on 1, 2 or 5 threads.
#[test]
fn the_mainland_is_the_same_on_any_number_of_threads() {
    let scenario = Scenario::load("loose").unwrap();
    let cfg = common::tiny();
    let pops = populations(&scenario, 3, &cfg.ppo.hidden);
    let run = |threads| {
        let mut seed = 40;
        let out = evolve_on(
            &scenario,
            &pops,
            &pops,
            Vec::new(),
            &[0.5, 0.2, 0.3],
            &cfg,
            &mut Noise::new(3),
            &mut seed,
            &Threads(threads),
        )
        .unwrap();
        (
            out.generation_best,
            out.candidates,
            out.kept,
            out.species_fitness,
            seed,
        )
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(5));
}
