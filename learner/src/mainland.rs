//! The mainland (algorithm 2): teams sampled from mu and the island populations, evolved for G
//! generations on the team fitness, every team of a generation simulated together in one batch.

use crate::config::TrainConfig;
use env_sim::scripted::run_episodes;
use env_sim::{EnvBatch, PerSpecies, Scenario, Species, TeamSpec};
use policies::operators::{crossover, mutate};
use policies::{Noise, Policy, TeamController};

/// A team: pool indices of its slots, rovers first, then drones, then comms.
type Team = Vec<(Species, usize)>;

/// A frozen copy of a team, ready to become a bundle.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TeamSnapshot {
    pub fitness: f64,
    pub visited: f64,
    pub policies: Vec<Policy>,
    /// For each species, the index into `policies` of each agent, in agent order.
    pub slots: PerSpecies<Vec<usize>>,
}

impl TeamSnapshot {
    /// Team fitness and fraction of POIs visited, averaged over `episodes` seeds from `seed`.
    pub fn evaluate(&self, scenario: &Scenario, episodes: usize, seed: u64) -> (f64, f64) {
        let mut team: Team = Vec::new();
        for s in Species::ALL {
            team.extend(self.slots[s].iter().map(|&p| (s, p)));
        }
        let mut pool = self.policies.clone();
        let ev = evaluate(scenario, &[team], &mut pool, episodes, seed);
        (ev.fitness[0], ev.visited[0])
    }

    pub fn team(&self) -> TeamSpec {
        TeamSpec::new(
            self.slots[Species::Rover].len(),
            self.slots[Species::Drone].len(),
            self.slots[Species::Comms].len(),
        )
    }
}

pub struct MainlandOutcome {
    /// Best and mean team fitness of the last generation.
    pub best_fitness: f64,
    pub mean_fitness: f64,
    /// Fraction of POIs visited by the last generation's best team.
    pub best_visited: f64,
    /// Best team fitness of each generation.
    pub generation_best: Vec<f64>,
    pub best_team: TeamSnapshot,
    /// Eq. 2: each species' fitness averaged over the last generation's teams.
    pub species_fitness: [f64; 3],
    /// Behaviour refinement: for each species, the policies that go back to its island (empty
    /// when no team had that species).
    pub refined: PerSpecies<Vec<Policy>>,
}

struct Evaluated {
    fitness: Vec<f64>,
    visited: Vec<f64>,
    species: Vec<[f64; 3]>,
}

fn sample_species(mu: &[f64], noise: &mut Noise) -> Species {
    let u = noise.uniform() as f64;
    let mut acc = 0.0;
    for (s, &m) in Species::ALL.iter().zip(mu) {
        acc += m;
        if u < acc {
            return *s;
        }
    }
    Species::Comms
}

fn spec_of(team: &Team) -> TeamSpec {
    let n = |s| team.iter().filter(|(x, _)| *x == s).count();
    TeamSpec::new(n(Species::Rover), n(Species::Drone), n(Species::Comms))
}

/// Evaluates every team over `episodes` seeds (the same seeds for every team: common random
/// numbers make the ranking fairer), all in one batch.
fn evaluate(
    scenario: &Scenario,
    teams: &[Team],
    pool: &mut Vec<Policy>,
    episodes: usize,
    seed: u64,
) -> Evaluated {
    let specs: Vec<TeamSpec> = teams
        .iter()
        .flat_map(|t| std::iter::repeat_n(spec_of(t), episodes))
        .collect();
    let mut batch = EnvBatch::new(scenario, specs).expect("a resolved scenario");
    let assignment = PerSpecies::from_fn(|s| {
        teams
            .iter()
            .flat_map(|t| {
                let rows: Vec<usize> = t.iter().filter(|(x, _)| *x == s).map(|&(_, p)| p).collect();
                std::iter::repeat_n(rows, episodes).flatten()
            })
            .collect::<Vec<usize>>()
    });
    let mut controller = TeamController::new(std::mem::take(pool), assignment);
    let seeds: Vec<u64> = (0..teams.len() * episodes)
        .map(|e| seed + (e % episodes) as u64)
        .collect();
    run_episodes(&mut batch, &mut controller, &seeds, |_| {}).expect("seed count");
    *pool = std::mem::take(&mut controller.policies);
    let r = episodes as f64;
    let mut ev = Evaluated {
        fitness: Vec::new(),
        visited: Vec::new(),
        species: Vec::new(),
    };
    for n in 0..teams.len() {
        let (mut f, mut v, mut sf) = (0.0, 0.0, [0.0; 3]);
        for e in n * episodes..(n + 1) * episodes {
            let sc = batch.episode_score(e);
            f += sc.team_fitness / r;
            v += sc.fraction_visited() / r;
            let s = batch.species_fitness(e);
            for (acc, x) in sf.iter_mut().zip(s.0) {
                *acc += x / r;
            }
        }
        ev.fitness.push(f);
        ev.visited.push(v);
        ev.species.push(sf);
    }
    ev
}

/// Keeps only the policies the teams use, renumbered.
fn compact(teams: &mut [Team], pool: &mut Vec<Policy>) {
    let mut map = vec![usize::MAX; pool.len()];
    let mut kept = Vec::new();
    let old = std::mem::take(pool);
    let mut old: Vec<Option<Policy>> = old.into_iter().map(Some).collect();
    for t in teams.iter_mut() {
        for (_, p) in t.iter_mut() {
            if map[*p] == usize::MAX {
                map[*p] = kept.len();
                kept.push(old[*p].take().unwrap());
            }
            *p = map[*p];
        }
    }
    *pool = kept;
}

/// One ecological step of the mainland.
pub fn evolve(
    scenario: &Scenario,
    populations: &PerSpecies<Vec<Policy>>,
    mu: &[f64],
    cfg: &TrainConfig,
    noise: &mut Noise,
    seed: &mut u64,
) -> MainlandOutcome {
    let m = &cfg.mainland;
    let mut pool: Vec<Policy> = Vec::new();
    let mut offset = PerSpecies::from_fn(|_| 0usize);
    for s in Species::ALL {
        offset[s] = pool.len();
        pool.extend(populations[s].iter().cloned());
    }
    let mut teams: Vec<Team> = (0..m.teams)
        .map(|_| {
            let mut t: Team = (0..m.team_size)
                .map(|_| {
                    let mut s = sample_species(mu, noise);
                    // A species whose island is empty cannot be sampled; fall back to rovers.
                    if populations[s].is_empty() {
                        s = Species::Rover;
                    }
                    (s, offset[s] + noise.below(populations[s].len()))
                })
                .collect();
            t.sort_by_key(|&(s, _)| s);
            t
        })
        .collect();
    compact(&mut teams, &mut pool);

    let n_elite = ((m.elite_fraction * m.teams as f32).round() as usize).clamp(1, m.teams - 1);
    let mut generation_best = Vec::new();
    let mut ev;
    let mut g = 0;
    loop {
        ev = evaluate(scenario, &teams, &mut pool, m.eval_episodes, *seed);
        *seed += m.eval_episodes as u64;
        generation_best.push(ev.fitness.iter().cloned().fold(f64::MIN, f64::max));
        g += 1;
        if g == m.generations {
            break;
        }
        let order = rank(&ev.fitness);
        let mut next: Vec<Team> = order[..n_elite].iter().map(|&i| teams[i].clone()).collect();
        while next.len() < m.teams {
            let sel = (0..m.tournament)
                .map(|_| noise.below(teams.len()))
                .max_by(|&a, &b| ev.fitness[a].total_cmp(&ev.fitness[b]).then(b.cmp(&a)))
                .unwrap();
            let elite = &teams[order[noise.below(n_elite)]];
            let mut child = teams[sel].clone();
            let i = noise.below(child.len());
            let (s, p) = child[i];
            let mates: Vec<usize> = elite
                .iter()
                .filter(|(x, _)| *x == s)
                .map(|&(_, q)| q)
                .collect();
            let mut offspring = if mates.is_empty() {
                pool[p].clone()
            } else {
                crossover(&pool[p], &pool[mates[noise.below(mates.len())]], noise)
            };
            mutate(
                &mut offspring,
                cfg.islands.mutation_prob,
                cfg.islands.mutation_sigma,
                noise,
            );
            pool.push(offspring);
            child[i] = (s, pool.len() - 1);
            next.push(child);
        }
        teams = next;
        compact(&mut teams, &mut pool);
    }

    let order = rank(&ev.fitness);
    let best = order[0];
    let mut species_fitness = [0.0; 3];
    for sf in &ev.species {
        for k in 0..3 {
            species_fitness[k] += sf[k] / teams.len() as f64;
        }
    }
    let refined = refine(
        &teams,
        &order,
        n_elite,
        &pool,
        cfg.islands.population,
        noise,
    );
    MainlandOutcome {
        best_fitness: ev.fitness[best],
        mean_fitness: ev.fitness.iter().sum::<f64>() / ev.fitness.len() as f64,
        best_visited: ev.visited[best],
        generation_best,
        best_team: snapshot(&teams[best], &pool, ev.fitness[best], ev.visited[best]),
        species_fitness,
        refined,
    }
}

/// Team indices by fitness, best first (ties: lower index first).
fn rank(fitness: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..fitness.len()).collect();
    order.sort_by(|&a, &b| fitness[b].total_cmp(&fitness[a]).then(a.cmp(&b)));
    order
}

fn snapshot(team: &Team, pool: &[Policy], fitness: f64, visited: f64) -> TeamSnapshot {
    let mut policies = Vec::new();
    let mut index: Vec<(usize, usize)> = Vec::new();
    let mut slots = PerSpecies::from_fn(|_| Vec::new());
    for &(s, p) in team {
        let k = match index.iter().find(|(q, _)| *q == p) {
            Some(&(_, k)) => k,
            None => {
                policies.push(pool[p].clone());
                index.push((p, policies.len() - 1));
                policies.len() - 1
            }
        };
        slots[s].push(k);
    }
    TeamSnapshot {
        fitness,
        visited,
        policies,
        slots,
    }
}

/// The elite teams' policies, best team first, then crossover children of the others' policies,
/// up to `size` per species.
fn refine(
    teams: &[Team],
    order: &[usize],
    n_elite: usize,
    pool: &[Policy],
    size: usize,
    noise: &mut Noise,
) -> PerSpecies<Vec<Policy>> {
    PerSpecies::from_fn(|s| {
        let mut chosen: Vec<usize> = Vec::new();
        for &t in &order[..n_elite] {
            for &(x, p) in &teams[t] {
                if x == s && !chosen.contains(&p) && chosen.len() < size {
                    chosen.push(p);
                }
            }
        }
        let rest: Vec<usize> = order[n_elite..]
            .iter()
            .flat_map(|&t| teams[t].iter().filter(|(x, _)| *x == s).map(|&(_, p)| p))
            .collect();
        let mut out: Vec<Policy> = chosen.iter().map(|&p| pool[p].clone()).collect();
        while out.len() < size && !rest.is_empty() {
            let a = rest[noise.below(rest.len())];
            let b = rest[noise.below(rest.len())];
            out.push(crossover(&pool[a], &pool[b], noise));
        }
        out
    })
}
