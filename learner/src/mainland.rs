//! The mainland (algorithm 2): teams sampled from mu and the island populations, evolved for G
//! generations on the team fitness, every team of a generation simulated together in one batch.

use crate::config::{Crossover, SpeciesFitness, TrainConfig};
use crate::parallel::par_map;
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
    /// Team fitness and fraction of POIs visited, averaged over `episodes` seeds from `seed`,
    /// the episodes spread over `threads` (each episode's score kept apart and summed in order,
    /// so the result is the same for any thread count).
    pub fn evaluate(
        &self,
        scenario: &Scenario,
        episodes: usize,
        seed: u64,
        threads: usize,
    ) -> (f64, f64) {
        let mut team: Team = Vec::new();
        for s in Species::ALL {
            team.extend(self.slots[s].iter().map(|&p| (s, p)));
        }
        let seeds: Vec<u64> = (0..episodes as u64).map(|i| seed + i).collect();
        let per = episodes.div_ceil(threads.max(1) * 2).max(1);
        let chunks: Vec<&[u64]> = seeds.chunks(per).collect();
        let parts = par_map(threads, chunks, |chunk| {
            chunk
                .iter()
                .map(|&sd| {
                    let ev = evaluate_slice(
                        scenario,
                        std::slice::from_ref(&team),
                        &self.policies,
                        1,
                        sd,
                    );
                    (ev.fitness[0], ev.visited[0])
                })
                .collect::<Vec<_>>()
        });
        let (mut f, mut v) = (0.0, 0.0);
        for (fe, ve) in parts.into_iter().flatten() {
            f += fe;
            v += ve;
        }
        (f / episodes as f64, v / episodes as f64)
    }

    pub fn team(&self) -> TeamSpec {
        TeamSpec::new(
            self.slots[Species::Rover].len(),
            self.slots[Species::Drone].len(),
            self.slots[Species::Comms].len(),
        )
    }
}

/// An elite team carried from one ecological step to the next: its policies frozen as they were
/// (the islands go on changing theirs) and the episodes it has been scored on.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct KeptTeam {
    /// Slots in team order (rovers, drones, comms).
    pub members: Vec<(Species, Policy)>,
    pub score: Score,
}

/// A team's accumulated evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Score {
    pub fitness_sum: f64,
    pub visited_sum: f64,
    pub episodes: usize,
}

impl Score {
    pub fn fitness(&self) -> f64 {
        self.fitness_sum / self.episodes.max(1) as f64
    }
    pub fn visited(&self) -> f64 {
        self.visited_sum / self.episodes.max(1) as f64
    }
}

pub struct MainlandOutcome {
    /// Best team fitness (by the ranking score) and mean team fitness of the last generation.
    pub best_fitness: f64,
    pub mean_fitness: f64,
    /// Under "team" species fitness: mean and standard deviation of the team fitness of the
    /// teams drawn from mu this step (first generation), which eq. 3 standardises f by.
    pub balance_mean: f64,
    pub balance_sd: f64,
    /// Fraction of POIs visited by the last generation's best team.
    pub best_visited: f64,
    /// Best team fitness of each generation.
    pub generation_best: Vec<f64>,
    /// The last generation's best teams, best first (`export_candidates` of them).
    pub candidates: Vec<TeamSnapshot>,
    /// Eq. 2 by the configured mode: "credit" over the last generation's teams, "team" over the
    /// teams drawn from mu at the start of the step (the gradient of the expected team fitness
    /// is a property of mu's samples, not of the teams evolution made of them).
    pub species_fitness: [f64; 3],
    /// Behaviour refinement: for each species, the policies that go back to its island (empty
    /// when no team had that species).
    pub refined: PerSpecies<Vec<Policy>>,
    /// The elite teams to carry to the next ecological step (empty unless `keep_elites`).
    pub kept: Vec<KeptTeam>,
}

struct Evaluated {
    fitness: Vec<f64>,
    visited: Vec<f64>,
    /// Per team: each species' credit (eq. 1-2) averaged over the episodes.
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
/// numbers make the ranking fairer). Teams are split into slices simulated on up to `threads`
/// threads; every episode is independent of the others in its batch and every row's action of
/// the rows beside it, so the results are the same for any number of threads.
fn evaluate(
    scenario: &Scenario,
    teams: &[Team],
    pool: &[Policy],
    episodes: usize,
    seed: u64,
    threads: usize,
) -> Evaluated {
    let slices = if threads <= 1 {
        1
    } else {
        (threads * 2).min(teams.len())
    };
    let per = teams.len().div_ceil(slices.max(1)).max(1);
    let chunks: Vec<&[Team]> = teams.chunks(per).collect();
    let parts = par_map(threads, chunks, |chunk| {
        evaluate_slice(scenario, chunk, pool, episodes, seed)
    });
    let mut ev = Evaluated {
        fitness: Vec::new(),
        visited: Vec::new(),
        species: Vec::new(),
    };
    for p in parts {
        ev.fitness.extend(p.fitness);
        ev.visited.extend(p.visited);
        ev.species.extend(p.species);
    }
    ev
}

fn evaluate_slice(
    scenario: &Scenario,
    teams: &[Team],
    pool: &[Policy],
    episodes: usize,
    seed: u64,
) -> Evaluated {
    // The slice's own copy of the policies it uses, renumbered.
    let mut local: Vec<Policy> = Vec::new();
    let mut map = std::collections::HashMap::new();
    let mut index = |p: usize| {
        *map.entry(p).or_insert_with(|| {
            local.push(pool[p].clone());
            local.len() - 1
        })
    };
    let renumbered: Vec<Team> = teams
        .iter()
        .map(|t| t.iter().map(|&(s, p)| (s, index(p))).collect())
        .collect();
    let specs: Vec<TeamSpec> = renumbered
        .iter()
        .flat_map(|t| std::iter::repeat_n(spec_of(t), episodes))
        .collect();
    let mut batch = EnvBatch::new(scenario, specs).expect("a resolved scenario");
    let assignment = PerSpecies::from_fn(|s| {
        renumbered
            .iter()
            .flat_map(|t| {
                let rows: Vec<usize> = t.iter().filter(|(x, _)| *x == s).map(|&(_, p)| p).collect();
                std::iter::repeat_n(rows, episodes).flatten()
            })
            .collect::<Vec<usize>>()
    });
    let mut controller = TeamController::new(local, assignment);
    let seeds: Vec<u64> = (0..teams.len() * episodes)
        .map(|e| seed + (e % episodes) as u64)
        .collect();
    run_episodes(&mut batch, &mut controller, &seeds, |_| {}).expect("seed count");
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

fn mean_sd(x: &[f64]) -> (f64, f64) {
    let n = x.len().max(1) as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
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

/// Eq. 2 by `mode`, over a generation's teams.
pub fn species_fitness(
    mode: SpeciesFitness,
    compositions: &[TeamSpec],
    team_fitness: &[f64],
    credit: &[[f64; 3]],
) -> [f64; 3] {
    let mut f = [0.0; 3];
    match mode {
        SpeciesFitness::Credit => {
            for sf in credit {
                for k in 0..3 {
                    f[k] += sf[k] / credit.len().max(1) as f64;
                }
            }
        }
        SpeciesFitness::Team => {
            let mut members = [0.0; 3];
            for (spec, phi) in compositions.iter().zip(team_fitness) {
                for (k, s) in Species::ALL.into_iter().enumerate() {
                    let n = spec.count(s) as f64;
                    f[k] += n * phi;
                    members[k] += n;
                }
            }
            // A species in no team carries no information: it sees the mean team.
            let mean = team_fitness.iter().sum::<f64>() / team_fitness.len().max(1) as f64;
            for k in 0..3 {
                f[k] = if members[k] > 0.0 {
                    f[k] / members[k]
                } else {
                    mean
                };
            }
        }
    }
    f
}

/// A child of a tournament-selected team and an elite: LEARNER.md's crossover (`Swap`: one
/// slot takes a whole policy of the same species from the elite) or the first version's
/// neuron-wise mix, then one slot mutated as on the islands.
fn offspring(
    selected: &Team,
    elite: &Team,
    pool: &mut Vec<Policy>,
    islands: &PerSpecies<Vec<Policy>>,
    cfg: &TrainConfig,
    noise: &mut Noise,
) -> Team {
    let mut child = selected.clone();
    let i = noise.below(child.len());
    let (s, p) = child[i];
    let mates: Vec<usize> = elite
        .iter()
        .filter(|(x, _)| *x == s)
        .map(|&(_, q)| q)
        .collect();
    let mutate_slot = match cfg.mainland.crossover {
        Crossover::Swap => {
            if !mates.is_empty() {
                child[i] = (s, mates[noise.below(mates.len())]);
            }
            noise.below(child.len())
        }
        Crossover::Neuron => {
            let mixed = if mates.is_empty() {
                pool[p].clone()
            } else {
                crossover(&pool[p], &pool[mates[noise.below(mates.len())]], noise)
            };
            pool.push(mixed);
            child[i] = (s, pool.len() - 1);
            i
        }
    };
    let (ms, mp) = child[mutate_slot];
    let migrate = cfg.mainland.island_migration;
    let m = if migrate > 0.0 && !islands[ms].is_empty() && noise.uniform() < migrate {
        islands[ms][noise.below(islands[ms].len())].clone()
    } else {
        let mut m = pool[mp].clone();
        mutate(
            &mut m,
            cfg.islands.mutation_prob,
            cfg.islands.mutation_sigma,
            noise,
        );
        m
    };
    pool.push(m);
    child[mutate_slot] = (ms, pool.len() - 1);
    child
}

/// One ecological step of the mainland: the kept elites and teams sampled from mu and the
/// islands, evolved for G generations.
#[allow(clippy::too_many_arguments)]
pub fn evolve(
    scenario: &Scenario,
    populations: &PerSpecies<Vec<Policy>>,
    kept: Vec<KeptTeam>,
    mu: &[f64],
    cfg: &TrainConfig,
    noise: &mut Noise,
    seed: &mut u64,
    threads: usize,
) -> MainlandOutcome {
    let m = &cfg.mainland;
    let mut pool: Vec<Policy> = Vec::new();
    let mut teams: Vec<Team> = Vec::new();
    let mut scores: Vec<Score> = Vec::new();
    let n_kept = kept.len().min(m.teams);
    for k in kept.into_iter().take(m.teams) {
        let team = k
            .members
            .into_iter()
            .map(|(s, p)| {
                pool.push(p);
                (s, pool.len() - 1)
            })
            .collect();
        teams.push(team);
        scores.push(k.score);
    }
    let mut offset = PerSpecies::from_fn(|_| 0usize);
    for s in Species::ALL {
        offset[s] = pool.len();
        pool.extend(populations[s].iter().cloned());
    }
    while teams.len() < m.teams {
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
        teams.push(t);
        scores.push(Score::default());
    }
    compact(&mut teams, &mut pool);

    let n_elite = ((m.elite_fraction * m.teams as f32).round() as usize).clamp(1, m.teams - 1);
    // The teams drawn from mu this step (not the carried elites): what "team" species fitness
    // is measured on, the sample its gradient estimate needs.
    let sampled = n_kept..teams.len();
    let mut first_generation: Option<(Vec<TeamSpec>, Vec<f64>)> = None;
    let mut generation_best = Vec::new();
    let mut ev;
    let mut g = 0;
    loop {
        ev = evaluate(scenario, &teams, &pool, m.eval_episodes, *seed, threads);
        *seed += m.eval_episodes as u64;
        if first_generation.is_none() {
            first_generation = Some((
                teams[sampled.clone()].iter().map(spec_of).collect(),
                ev.fitness[sampled.clone()].to_vec(),
            ));
        }
        let r = m.eval_episodes;
        for (n, sc) in scores.iter_mut().enumerate() {
            if !m.keep_elites {
                *sc = Score::default();
            }
            sc.fitness_sum += ev.fitness[n] * r as f64;
            sc.visited_sum += ev.visited[n] * r as f64;
            sc.episodes += r;
        }
        let ranking: Vec<f64> = scores.iter().map(Score::fitness).collect();
        generation_best.push(ranking.iter().cloned().fold(f64::MIN, f64::max));
        g += 1;
        if g == m.generations {
            break;
        }
        let order = rank(&ranking);
        let mut next: Vec<Team> = order[..n_elite].iter().map(|&i| teams[i].clone()).collect();
        let mut next_scores: Vec<Score> = order[..n_elite].iter().map(|&i| scores[i]).collect();
        while next.len() < m.teams {
            let sel = (0..m.tournament)
                .map(|_| noise.below(teams.len()))
                .max_by(|&a, &b| ranking[a].total_cmp(&ranking[b]).then(b.cmp(&a)))
                .unwrap();
            let elite = teams[order[noise.below(n_elite)]].clone();
            next.push(offspring(
                &teams[sel],
                &elite,
                &mut pool,
                populations,
                cfg,
                noise,
            ));
            next_scores.push(Score::default());
        }
        teams = next;
        scores = next_scores;
        compact(&mut teams, &mut pool);
    }

    let ranking: Vec<f64> = scores.iter().map(Score::fitness).collect();
    let order = rank(&ranking);
    let best = order[0];
    let compositions: Vec<TeamSpec> = teams.iter().map(spec_of).collect();
    let (sampled_specs, sampled_fitness) = first_generation.expect("at least one generation");
    let (species_fitness, balance_mean, balance_sd) = match cfg.balance.species_fitness {
        // Eq. 1-2 as written: the last generation's credit.
        SpeciesFitness::Credit => (
            species_fitness(
                SpeciesFitness::Credit,
                &compositions,
                &ev.fitness,
                &ev.species,
            ),
            0.0,
            0.0,
        ),
        SpeciesFitness::Team => {
            let f = species_fitness(SpeciesFitness::Team, &sampled_specs, &sampled_fitness, &[]);
            let (mean, sd) = mean_sd(&sampled_fitness);
            (f, mean, sd)
        }
    };
    let refined = refine(
        &teams,
        &order,
        n_elite,
        &pool,
        cfg.islands.population,
        noise,
    );
    let candidates = order
        .iter()
        .take(m.export_candidates)
        .map(|&n| snapshot(&teams[n], &pool, scores[n].fitness(), scores[n].visited()))
        .collect();
    let kept = if m.keep_elites {
        order[..n_elite]
            .iter()
            .map(|&n| KeptTeam {
                members: teams[n]
                    .iter()
                    .map(|&(s, p)| (s, pool[p].clone()))
                    .collect(),
                score: scores[n],
            })
            .collect()
    } else {
        Vec::new()
    };
    let mean_fitness = ev.fitness.iter().sum::<f64>() / ev.fitness.len() as f64;
    MainlandOutcome {
        best_fitness: ranking[best],
        mean_fitness,
        balance_mean,
        balance_sd,
        best_visited: scores[best].visited(),
        generation_best,
        candidates,
        species_fitness,
        refined,
        kept,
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

#[cfg(test)]
mod tests {
    use super::*;
    use policies::policy::PolicySpec;

    /// Eq. 2 both ways, by hand. Teams (rovers, drones, comms) = (2, 1, 1) scoring 10 and
    /// (1, 0, 3) scoring 4. "team": rover (2 x 10 + 1 x 4) / 3 = 8, drone 10 / 1 = 10, comms
    /// (10 + 3 x 4) / 4 = 5.5. "credit": the credits averaged over the two teams.
    #[test]
    fn species_fitness_by_hand() {
        let comps = [TeamSpec::new(2, 1, 1), TeamSpec::new(1, 0, 3)];
        let phi = [10.0, 4.0];
        let credit = [[12.0, 3.0, 10.0], [4.0, 0.0, 2.0]];
        assert_eq!(
            species_fitness(SpeciesFitness::Team, &comps, &phi, &credit),
            [8.0, 10.0, 5.5]
        );
        assert_eq!(
            species_fitness(SpeciesFitness::Credit, &comps, &phi, &credit),
            [8.0, 1.5, 6.0]
        );
        // A species in no team sees the mean team fitness: no push either way.
        let only_rovers = [TeamSpec::new(3, 0, 0), TeamSpec::new(2, 0, 0)];
        assert_eq!(
            species_fitness(SpeciesFitness::Team, &only_rovers, &[6.0, 2.0], &credit),
            [(18.0 + 4.0) / 5.0, 4.0, 4.0]
        );
    }

    fn pool() -> (Vec<Policy>, Team, Team) {
        let scenario = Scenario::load("loose").unwrap();
        let mut noise = Noise::new(1);
        let mut pool = Vec::new();
        let mut make = |s: Species| {
            pool.push(Policy::new(
                PolicySpec::for_scenario(&scenario, s, &[4]),
                &mut noise,
            ));
            (s, pool.len() - 1)
        };
        // The selected team: 2 rovers, 1 comms; the elite: 1 rover, 1 drone, 2 comms.
        let selected = vec![
            make(Species::Rover),
            make(Species::Rover),
            make(Species::Comms),
        ];
        let elite = vec![
            make(Species::Rover),
            make(Species::Drone),
            make(Species::Comms),
            make(Species::Comms),
        ];
        (pool, selected, elite)
    }

    /// LEARNER.md's crossover: the child is the selected team with one slot holding a whole
    /// policy of the same species taken from the elite (or itself, when the elite has none of
    /// that species), and one slot a mutated copy of what was there; species never change.
    #[test]
    fn crossover_swaps_whole_same_species_policies() {
        let (pool0, selected, elite) = pool();
        let mut cfg = TrainConfig::default();
        cfg.mainland.crossover = Crossover::Swap;
        let mut swaps = 0;
        for seed in 0..200 {
            let mut pool = pool0.clone();
            let child = offspring(
                &selected,
                &elite,
                &mut pool,
                &PerSpecies::default(),
                &cfg,
                &mut Noise::new(seed),
            );
            assert_eq!(child.len(), selected.len());
            assert_eq!(
                pool.len(),
                pool0.len() + 1,
                "one new policy: the mutated one"
            );
            let mutated = pool.len() - 1;
            let mut from_elite = 0;
            for (slot, (&(s, p), &(s0, p0))) in child.iter().zip(&selected).enumerate() {
                assert_eq!(s, s0, "slot {slot} changed species");
                assert_eq!(pool[p].spec.species, s);
                if p == mutated {
                    continue;
                }
                if p != p0 {
                    assert!(
                        elite.iter().any(|&(es, ep)| es == s && ep == p),
                        "slot {slot} holds a policy that is neither its own nor an elite's"
                    );
                    // Whole: bit for bit the elite's policy.
                    assert_eq!(pool[p], pool0[p]);
                    from_elite += 1;
                }
            }
            assert!(from_elite <= 1, "one swap per child");
            swaps += from_elite;
        }
        assert!(swaps > 50, "swaps happen: {swaps} of 200");
    }

    /// Migration: the mutated slot takes a policy of its species from the island, whole.
    #[test]
    fn migration_brings_island_policies_into_a_child() {
        let (pool0, selected, elite) = pool();
        let scenario = Scenario::load("loose").unwrap();
        let islands = PerSpecies::from_fn(|s| {
            vec![Policy::new(
                PolicySpec::for_scenario(&scenario, s, &[4]),
                &mut Noise::new(50 + s.index() as u64),
            )]
        });
        let mut cfg = TrainConfig::default();
        cfg.mainland.island_migration = 1.0;
        for seed in 0..20 {
            let mut pool = pool0.clone();
            let child = offspring(
                &selected,
                &elite,
                &mut pool,
                &islands,
                &cfg,
                &mut Noise::new(seed),
            );
            let (s, p) = *child.iter().find(|&&(_, p)| p == pool.len() - 1).unwrap();
            assert_eq!(pool[p], islands[s][0], "the island's policy, unmutated");
        }
    }

    /// The first version's crossover mixes neurons instead: the crossed slot holds a new policy.
    #[test]
    fn neuron_crossover_makes_a_new_policy() {
        let (pool0, selected, elite) = pool();
        let mut cfg = TrainConfig::default();
        cfg.mainland.crossover = Crossover::Neuron;
        let mut pool = pool0.clone();
        let child = offspring(
            &selected,
            &elite,
            &mut pool,
            &PerSpecies::default(),
            &cfg,
            &mut Noise::new(3),
        );
        assert_eq!(
            pool.len(),
            pool0.len() + 2,
            "a mixed policy and a mutated one"
        );
        assert!(child.iter().any(|&(_, p)| p >= pool0.len()));
    }
}
