//! The mainland alone: teams follow mu, the exported best team is the one the mainland scored,
//! and refinement sends back at most a population per species.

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
fn the_best_team_rescored_on_the_last_generations_seeds_gives_the_mainlands_figure() {
    let scenario = Scenario::load("loose").unwrap();
    let cfg = common::tiny();
    let pops = populations(&scenario, 3, &cfg.ppo.hidden);
    let mut seed = 1000;
    let out = evolve(
        &scenario,
        &pops,
        &[1.0 / 3.0; 3],
        &cfg,
        &mut Noise::new(4),
        &mut seed,
    );
    let m = &cfg.mainland;
    assert_eq!(
        seed,
        1000 + (m.generations * m.eval_episodes) as u64,
        "fresh seeds per generation"
    );
    assert_eq!(out.generation_best.len(), m.generations);
    assert_eq!(out.best_fitness, *out.generation_best.last().unwrap());
    let last_seed = seed - m.eval_episodes as u64;
    let (f, v) = out
        .best_team
        .evaluate(&scenario, m.eval_episodes, last_seed);
    assert_eq!((f, v), (out.best_team.fitness, out.best_team.visited));
    assert_eq!(out.best_team.team().total(), m.team_size);
    for s in Species::ALL {
        assert!(out.refined[s].len() <= cfg.islands.population);
    }
    assert!(out.mean_fitness <= out.best_fitness);
}

#[test]
fn teams_are_drawn_from_mu() {
    let scenario = Scenario::load("loose").unwrap();
    let cfg = common::tiny();
    let pops = populations(&scenario, 2, &cfg.ppo.hidden);
    let out = evolve(
        &scenario,
        &pops,
        &[1.0, 0.0, 0.0],
        &cfg,
        &mut Noise::new(5),
        &mut 7,
    );
    let team = out.best_team.team();
    assert_eq!(
        (
            team.count(Species::Rover),
            team.count(Species::Drone),
            team.count(Species::Comms)
        ),
        (cfg.mainland.team_size, 0, 0)
    );
    // Without comms no POI of `loose` can be captured: eq. 2 gives every species nothing.
    assert_eq!(out.species_fitness, [0.0; 3]);
    assert!(out.refined[Species::Drone].is_empty() && out.refined[Species::Comms].is_empty());
}
