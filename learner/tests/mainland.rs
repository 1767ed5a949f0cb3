//! The mainland alone: teams follow mu, the exported candidates are the teams the mainland
//! scored, elites carry over with their episodes, and refinement sends back at most a population
//! per species.

mod common;

use env_sim::{PerSpecies, Scenario, Species};
use learner::mainland::evolve;
use policies::policy::PolicySpec;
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
    let pops = populations(&scenario, 3, &cfg.ppo.hidden);
    let mut seed = 1000;
    let out = evolve(
        &scenario,
        &pops,
        Vec::new(),
        &[1.0 / 3.0; 3],
        &cfg,
        &mut Noise::new(4),
        &mut seed,
        2,
    );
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
    let best = &out.candidates[0];
    let (f, v) = best.evaluate(&scenario, m.eval_episodes, last_seed, 3);
    assert!((f - best.fitness).abs() < 1e-9 && (v - best.visited).abs() < 1e-9);
    assert_eq!(best.fitness, out.best_fitness);
    assert_eq!(best.team().total(), m.team_size);
    for s in Species::ALL {
        assert!(out.refined[s].len() <= cfg.islands.population);
    }
    // Candidates come best first.
    assert!(
        out.candidates
            .windows(2)
            .all(|w| w[0].fitness >= w[1].fitness)
    );
}

#[test]
fn elites_survive_an_ecological_step_and_accumulate_their_episodes() {
    let scenario = Scenario::load("loose").unwrap();
    let cfg = common::tiny();
    let pops = populations(&scenario, 3, &cfg.ppo.hidden);
    let (mut noise, mut seed) = (Noise::new(8), 500);
    let first = evolve(
        &scenario,
        &pops,
        Vec::new(),
        &[1.0 / 3.0; 3],
        &cfg,
        &mut noise,
        &mut seed,
        1,
    );
    let m = &cfg.mainland;
    let n_elite = (m.elite_fraction * m.teams as f32).round() as usize;
    assert_eq!(first.kept.len(), n_elite);
    // The best elite has been scored in at least its last generation.
    assert!(first.kept[0].score.episodes >= m.eval_episodes);
    // Carry the elites with a score no new team can reach: they stay elites for the whole next
    // step, re-scored every generation, and come out with G x R more episodes.
    let mut kept = first.kept.clone();
    for k in &mut kept {
        k.score.fitness_sum = 1e9;
        k.score.episodes = 1;
    }
    let second = evolve(
        &scenario,
        &pops,
        kept.clone(),
        &[1.0 / 3.0; 3],
        &cfg,
        &mut noise,
        &mut seed,
        1,
    );
    assert_eq!(second.kept.len(), n_elite);
    for k in &second.kept {
        assert!(
            kept.iter().any(|old| old.members == k.members),
            "a carried elite was lost"
        );
        assert_eq!(k.score.episodes, 1 + m.generations * m.eval_episodes);
    }
}

#[test]
fn teams_are_drawn_from_mu() {
    let scenario = Scenario::load("loose").unwrap();
    let cfg = common::tiny();
    let pops = populations(&scenario, 2, &cfg.ppo.hidden);
    let out = evolve(
        &scenario,
        &pops,
        Vec::new(),
        &[1.0, 0.0, 0.0],
        &cfg,
        &mut Noise::new(5),
        &mut 7,
        1,
    );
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
        let out = evolve(
            &scenario,
            &pops,
            Vec::new(),
            &[0.5, 0.2, 0.3],
            &cfg,
            &mut Noise::new(3),
            &mut seed,
            threads,
        );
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
