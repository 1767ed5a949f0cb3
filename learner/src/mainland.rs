//! The mainland (algorithm 2): teams sampled from mu and the island populations, evolved for G
//! generations on the team fitness, every team of a generation simulated together in one batch.

use crate::config::{Composition, Crossover, Ranking, SpeciesFitness, TrainConfig};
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
    /// The fitness less each generation's seed difficulty ([`Ranking::Paired`]), summed.
    #[serde(default)]
    pub adjusted_sum: f64,
}

impl Score {
    pub fn fitness(&self) -> f64 {
        self.fitness_sum / self.episodes.max(1) as f64
    }
    /// What the mainland ranks teams by.
    pub fn ranked(&self, ranking: Ranking) -> f64 {
        match ranking {
            Ranking::Mean => self.fitness(),
            Ranking::Paired => self.adjusted_sum / self.episodes.max(1) as f64,
        }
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

/// Each species' count in a team of `n` with shares `mu`: the floors of mu n, then one more
/// for the largest remainders (the lower species first on a tie), so they sum to n.
pub fn fixed_counts(mu: &[f64], n: usize) -> [usize; 3] {
    let total: f64 = mu.iter().sum();
    let exact: Vec<f64> = mu.iter().map(|m| m / total * n as f64).collect();
    let mut counts = [0usize; 3];
    for k in 0..3 {
        counts[k] = exact[k].floor() as usize;
    }
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| {
        (exact[b] - exact[b].floor())
            .total_cmp(&(exact[a] - exact[a].floor()))
            .then(a.cmp(&b))
    });
    let mut left = n - counts.iter().sum::<usize>();
    for &k in order.iter().cycle() {
        if left == 0 {
            break;
        }
        counts[k] += 1;
        left -= 1;
    }
    counts
}

/// The species of slot `slot` of a fixed-composition team: rovers first, then drones, comms.
fn fixed_species(counts: &[usize; 3], slot: usize) -> Species {
    if slot < counts[0] {
        Species::Rover
    } else if slot < counts[0] + counts[1] {
        Species::Drone
    } else {
        Species::Comms
    }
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
        SpeciesFitness::Member => {
            let mut members = [0.0; 3];
            for (spec, sf) in compositions.iter().zip(credit) {
                for (k, s) in Species::ALL.into_iter().enumerate() {
                    f[k] += sf[k];
                    members[k] += spec.count(s) as f64;
                }
            }
            for k in 0..3 {
                f[k] = if members[k] > 0.0 {
                    f[k] / members[k]
                } else {
                    0.0
                };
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

/// A child of a tournament-selected team and an elite: docs/LEARNER.md's crossover (`Swap`: one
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

/// Tournament selection: `size` teams drawn uniformly with replacement, the best by `ranking`
/// wins (on a tie, the lower index). Returns the winner's index.
fn tournament(ranking: &[f64], size: usize, noise: &mut Noise) -> usize {
    (0..size)
        .map(|_| noise.below(ranking.len()))
        .max_by(|&a, &b| ranking[a].total_cmp(&ranking[b]).then(b.cmp(&a)))
        .expect("a tournament of at least one team")
}

/// One generation to the next (docs/LEARNER.md): the top `n_elite` teams by `ranking` pass unchanged,
/// best first and with their scores; every other team is the [`offspring`] of a
/// tournament-selected team and an elite drawn uniformly. New policies are appended to `pool`;
/// none already there changes, so the elites' indices still name the same policies.
#[allow(clippy::too_many_arguments)]
fn next_generation(
    teams: &[Team],
    scores: &[Score],
    ranking: &[f64],
    n_elite: usize,
    pool: &mut Vec<Policy>,
    islands: &PerSpecies<Vec<Policy>>,
    cfg: &TrainConfig,
    noise: &mut Noise,
) -> (Vec<Team>, Vec<Score>) {
    let m = &cfg.mainland;
    let order = rank(ranking);
    let mut next: Vec<Team> = order[..n_elite].iter().map(|&i| teams[i].clone()).collect();
    let mut next_scores: Vec<Score> = order[..n_elite].iter().map(|&i| scores[i]).collect();
    while next.len() < m.teams {
        let sel = tournament(ranking, m.tournament, noise);
        let elite = &teams[order[noise.below(n_elite)]];
        next.push(offspring(&teams[sel], elite, pool, islands, cfg, noise));
        next_scores.push(Score::default());
    }
    (next, next_scores)
}

/// The teams an ecological step starts from, their scores and the pool their slots index.
struct Assembled {
    teams: Vec<Team>,
    scores: Vec<Score>,
    pool: Vec<Policy>,
    /// How many of `teams`, first, are elites carried from the last step.
    kept: usize,
}

/// The carried elites with their scores, then teams drawn from mu (or of the fixed
/// composition), each slot a random member of its species' island population, up to |T|.
fn assemble(
    populations: &PerSpecies<Vec<Policy>>,
    kept: Vec<KeptTeam>,
    mu: &[f64],
    cfg: &TrainConfig,
    noise: &mut Noise,
) -> Assembled {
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
    let fixed = (m.composition == Composition::Fixed).then(|| fixed_counts(mu, m.team_size));
    while teams.len() < m.teams {
        let mut t: Team = (0..m.team_size)
            .map(|slot| {
                let mut s = match &fixed {
                    Some(counts) => fixed_species(counts, slot),
                    None => sample_species(mu, noise),
                };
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
    Assembled {
        teams,
        scores,
        pool,
        kept: n_kept,
    }
}

/// One ecological step of the mainland: the kept elites and teams sampled from mu (or of the
/// fixed composition) and the islands' populations, evolved for G generations; a mutated child
/// slot takes one of `migrants` with probability `mainland.island_migration`.
#[allow(clippy::too_many_arguments)]
pub fn evolve(
    scenario: &Scenario,
    populations: &PerSpecies<Vec<Policy>>,
    migrants: &PerSpecies<Vec<Policy>>,
    kept: Vec<KeptTeam>,
    mu: &[f64],
    cfg: &TrainConfig,
    noise: &mut Noise,
    seed: &mut u64,
    threads: usize,
) -> MainlandOutcome {
    let m = &cfg.mainland;
    let Assembled {
        mut teams,
        mut scores,
        mut pool,
        kept: n_kept,
    } = assemble(populations, kept, mu, cfg, noise);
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
        if !m.keep_elites {
            scores.fill(Score::default());
        }
        let difficulty = seed_difficulty(&scores, &ev.fitness);
        for (n, sc) in scores.iter_mut().enumerate() {
            sc.fitness_sum += ev.fitness[n] * r as f64;
            sc.adjusted_sum += (ev.fitness[n] - difficulty) * r as f64;
            sc.visited_sum += ev.visited[n] * r as f64;
            sc.episodes += r;
        }
        let ranking: Vec<f64> = scores.iter().map(|sc| sc.ranked(m.ranking)).collect();
        generation_best.push(ranking.iter().cloned().fold(f64::MIN, f64::max));
        g += 1;
        if g == m.generations {
            break;
        }
        (teams, scores) = next_generation(
            &teams, &scores, &ranking, n_elite, &mut pool, migrants, cfg, noise,
        );
        compact(&mut teams, &mut pool);
    }

    let ranking: Vec<f64> = scores.iter().map(|sc| sc.ranked(m.ranking)).collect();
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
        SpeciesFitness::Member => (
            species_fitness(
                SpeciesFitness::Member,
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
        best_fitness: scores[best].fitness(),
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
/// How much better than their earlier mean the teams already scored on earlier seeds did on
/// this generation's (common) seeds: the seeds' difficulty, shared by every team that plays
/// them, which [`Ranking::Paired`] takes off. 0 when no team has been scored before.
pub fn seed_difficulty(scores: &[Score], fitness: &[f64]) -> f64 {
    let seen: Vec<f64> = scores
        .iter()
        .zip(fitness)
        .filter(|(sc, _)| sc.episodes > 0)
        .map(|(sc, &f)| f - sc.adjusted_sum / sc.episodes as f64)
        .collect();
    if seen.is_empty() {
        0.0
    } else {
        seen.iter().sum::<f64>() / seen.len() as f64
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

    /// By hand: team A has played 6 episodes (adjusted mean 100), B 3 (80), C none. On this
    /// generation's seeds they score 110, 95 and 120: the seeds are 12.5 easier than before
    /// (A +10, B +15), so C's 120 counts 107.5, still above A's 99.17 and B's 81.25; ranked
    /// by the plain mean C (120) tops A (103.3) by more.
    #[test]
    fn paired_ranking_takes_the_seeds_difficulty_off() {
        let score = |episodes: usize, mean: f64| Score {
            fitness_sum: mean * episodes as f64,
            visited_sum: 0.0,
            episodes,
            adjusted_sum: mean * episodes as f64,
        };
        let mut scores = vec![score(6, 100.0), score(3, 80.0), Score::default()];
        let fitness = [110.0, 95.0, 120.0];
        let d = seed_difficulty(&scores, &fitness);
        assert_eq!(d, 12.5);
        for (sc, &f) in scores.iter_mut().zip(&fitness) {
            sc.fitness_sum += f * 3.0;
            sc.adjusted_sum += (f - d) * 3.0;
            sc.episodes += 3;
        }
        let paired: Vec<f64> = scores.iter().map(|s| s.ranked(Ranking::Paired)).collect();
        let want = [
            (600.0 + 97.5 * 3.0) / 9.0,
            (240.0 + 82.5 * 3.0) / 6.0,
            107.5,
        ];
        for (got, want) in paired.iter().zip(want) {
            assert!((got - want).abs() < 1e-9, "{paired:?}");
        }
        let mean: Vec<f64> = scores.iter().map(|s| s.ranked(Ranking::Mean)).collect();
        assert!((mean[0] - (600.0 + 330.0) / 9.0).abs() < 1e-9);
        assert_eq!(mean[2], 120.0);
        assert_eq!(seed_difficulty(&[Score::default()], &[50.0]), 0.0);
    }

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
        // The selected team: 2 rovers, 1 drone, 1 comms; the elite: 1 rover, 2 comms and no
        // drone. Rovers and comms see the same observations, so a rover slot could run a comms
        // policy without any shape check noticing: only the species rule keeps them apart.
        let selected = vec![
            make(Species::Rover),
            make(Species::Rover),
            make(Species::Drone),
            make(Species::Comms),
        ];
        let elite = vec![
            make(Species::Rover),
            make(Species::Comms),
            make(Species::Comms),
        ];
        (pool, selected, elite)
    }

    /// docs/LEARNER.md's crossover: the child is the selected team with one slot holding a whole
    /// policy of the same species taken from the elite (or itself, when the elite has none of
    /// that species), and one slot a mutated copy of what was there; species never change.
    #[test]
    fn crossover_swaps_whole_same_species_policies() {
        let (pool0, selected, elite) = pool();
        let mut cfg = TrainConfig::default();
        cfg.mainland.crossover = Crossover::Swap;
        let mut swaps = 0;
        let mut swapped = PerSpecies::from_fn(|_| 0);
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
                    swapped[s] += 1;
                }
            }
            assert!(from_elite <= 1, "one swap per child");
            swaps += from_elite;
        }
        assert!(swaps > 50, "swaps happen: {swaps} of 200");
        // Both species the elite has take part; the drone, which it lacks, never swaps.
        assert!(
            swapped[Species::Rover] > 10 && swapped[Species::Comms] > 10,
            "{swapped:?}"
        );
        assert_eq!(swapped[Species::Drone], 0);
    }

    /// P(the winner of a tournament of `size` teams drawn with replacement among `n` distinct
    /// ones has rank `r`), ranks counted from 0 for the best: P(rank <= r) = 1 - (1 - (r+1)/n)^size.
    fn rank_probability(r: usize, n: usize, size: i32) -> f64 {
        let at_most = |r: usize| 1.0 - (1.0 - r as f64 / n as f64).powi(size);
        at_most(r + 1) - at_most(r)
    }

    /// The largest deviation of `counts` from their expectations under probabilities `p`, in
    /// standard deviations of each binomial count.
    fn worst_sd(counts: &[usize], p: &[f64]) -> f64 {
        let draws = counts.iter().sum::<usize>() as f64;
        counts
            .iter()
            .zip(p)
            .map(|(&c, &p)| (c as f64 - draws * p).abs() / (draws * p * (1.0 - p)).sqrt())
            .fold(0.0, f64::max)
    }

    /// Ranks from 0 for the best, counted directly (not through `rank`): how many score higher.
    fn ranks(ranking: &[f64]) -> Vec<usize> {
        ranking
            .iter()
            .map(|&x| ranking.iter().filter(|&&y| y > x).count())
            .collect()
    }

    /// A ranking of distinct values out of index order, so that choosing by index instead of by
    /// fitness shows.
    fn shuffled_ranking(n: usize) -> Vec<f64> {
        (0..n).map(|i| ((i * 7) % n) as f64 + 0.5).collect()
    }

    /// The counts are checked against size 3 and, to show the test can tell them apart, against
    /// sizes 2 and 4, which must lie far outside the tolerance.
    fn assert_tournaments_of_three(counts: &[usize]) {
        let n = counts.len();
        let p = |size| {
            (0..n)
                .map(|r| rank_probability(r, n, size))
                .collect::<Vec<_>>()
        };
        let sd = worst_sd(counts, &p(3));
        assert!(
            sd < 5.0,
            "winners' ranks {counts:?} are {sd:.1} sd off size 3"
        );
        for size in [2, 4] {
            let sd = worst_sd(counts, &p(size));
            assert!(
                sd > 10.0,
                "{counts:?} cannot tell size {size} from 3 ({sd:.1} sd)"
            );
        }
    }

    /// docs/LEARNER.md's tournament selection, size 3: over many tournaments on a shuffled ranking,
    /// the winners' ranks follow the exact distribution of the best of 3 draws with replacement.
    #[test]
    fn tournaments_of_three_pick_ranks_with_their_exact_probabilities() {
        let n = 8;
        let ranking = shuffled_ranking(n);
        let rank_of = ranks(&ranking);
        let mut noise = Noise::new(17);
        let mut counts = vec![0usize; n];
        for _ in 0..60_000 {
            counts[rank_of[tournament(&ranking, 3, &mut noise)]] += 1;
        }
        assert_tournaments_of_three(&counts);
    }

    /// One tournament exactly: it draws `size` indices from the noise and nothing more, the best
    /// of them wins, and among equals the lowest index does.
    #[test]
    fn a_tournament_is_won_by_the_best_of_its_draws_and_ties_go_to_the_lower_index() {
        let n = 8;
        let ranking = shuffled_ranking(n);
        let level = vec![1.0; n];
        for seed in 0..200 {
            let mut replay = Noise::new(seed);
            let drawn: Vec<usize> = (0..3).map(|_| replay.below(n)).collect();
            let mut noise = Noise::new(seed);
            let w = tournament(&ranking, 3, &mut noise);
            assert!(drawn.contains(&w), "{w} was not drawn: {drawn:?}");
            assert!(drawn.iter().all(|&d| ranking[d] <= ranking[w]));
            assert_eq!(noise.below(1 << 30), replay.below(1 << 30), "three draws");
            let w = tournament(&level, 3, &mut Noise::new(seed));
            assert_eq!(w, *drawn.iter().min().unwrap(), "ties: the lower index");
        }
    }

    /// Ten teams of six distinct policies each (3 rovers, 2 drones, 1 comms), ranked out of index
    /// order, scored on two episodes each.
    fn generation() -> (Vec<Policy>, Vec<Team>, Vec<Score>, Vec<f64>) {
        let scenario = Scenario::load("loose").unwrap();
        let mut noise = Noise::new(2);
        let mut pool = Vec::new();
        let mut teams = Vec::new();
        let layout = [
            Species::Rover,
            Species::Rover,
            Species::Rover,
            Species::Drone,
            Species::Drone,
            Species::Comms,
        ];
        for _ in 0..10 {
            let team: Team = layout
                .iter()
                .map(|&s| {
                    let spec = PolicySpec::for_scenario(&scenario, s, &[2]);
                    pool.push(Policy::new(spec, &mut noise));
                    (s, pool.len() - 1)
                })
                .collect();
            teams.push(team);
        }
        let ranking = shuffled_ranking(teams.len());
        let scores = ranking
            .iter()
            .enumerate()
            .map(|(i, &f)| Score {
                fitness_sum: 2.0 * f,
                visited_sum: i as f64 / 10.0,
                episodes: 2,
                adjusted_sum: 2.0 * f,
            })
            .collect();
        (pool, teams, scores, ranking)
    }

    /// docs/LEARNER.md's generation step: the top e teams pass into the next generation unchanged
    /// (the same members holding the same policies, their scores kept), and every other team is
    /// a child of a tournament winner (at most two slots changed: one swapped from an elite team,
    /// one mutated). Over many generations the winners' ranks follow tournaments of size 3, the
    /// configured default.
    #[test]
    fn the_top_teams_pass_unchanged_and_the_rest_are_children_of_tournament_winners() {
        let (pool0, teams, scores, ranking) = generation();
        let mut cfg = TrainConfig::default();
        cfg.mainland.teams = teams.len();
        let n_elite = 2;
        let rank_of = ranks(&ranking);
        let order: Vec<usize> = (0..teams.len())
            .map(|r| rank_of.iter().position(|&x| x == r).unwrap())
            .collect();
        let elite_policies: Vec<usize> = order[..n_elite]
            .iter()
            .flat_map(|&t| teams[t].iter().map(|&(_, p)| p))
            .collect();
        let mut counts = vec![0usize; teams.len()];
        for seed in 0..3000 {
            let mut pool = pool0.clone();
            let (next, next_scores) = next_generation(
                &teams,
                &scores,
                &ranking,
                n_elite,
                &mut pool,
                &PerSpecies::default(),
                &cfg,
                &mut Noise::new(seed),
            );
            assert_eq!(next.len(), teams.len());
            assert_eq!(pool[..pool0.len()], pool0[..], "no policy changed in place");
            for k in 0..n_elite {
                assert_eq!(next[k], teams[order[k]], "elite {k} changed");
                assert_eq!(next_scores[k], scores[order[k]], "elite {k} lost its score");
            }
            for (child, score) in next[n_elite..].iter().zip(&next_scores[n_elite..]) {
                assert_eq!(*score, Score::default(), "a child starts unscored");
                let same = |t: &Team| child.iter().zip(t).filter(|(a, b)| a == b).count();
                let parents: Vec<usize> = (0..teams.len())
                    .filter(|&t| same(&teams[t]) >= child.len() - 2)
                    .collect();
                assert_eq!(parents.len(), 1, "{child:?}");
                let parent = &teams[parents[0]];
                for (&(s, p), &(s0, p0)) in child.iter().zip(parent) {
                    assert_eq!(s, s0, "a slot changed species");
                    assert!(
                        p == p0 || p >= pool0.len() || elite_policies.contains(&p),
                        "a slot took a policy from a team that is not an elite"
                    );
                }
                counts[rank_of[parents[0]]] += 1;
            }
        }
        assert_tournaments_of_three(&counts);
    }

    /// Species are drawn from mu in `Species::ALL` order (rover, drone, comms): over many draws
    /// each count lies within 5 sd of its expectation; uniform draws, or mu read in another order,
    /// would miss by far more.
    #[test]
    fn species_are_drawn_in_proportion_to_mu() {
        let mu = [0.5, 0.3, 0.2];
        let mut noise = Noise::new(23);
        let mut counts = [0usize; 3];
        for _ in 0..30_000 {
            counts[sample_species(&mu, &mut noise).index()] += 1;
        }
        let sd = worst_sd(&counts, &mu);
        assert!(sd < 5.0, "{counts:?} is {sd:.1} sd off mu {mu:?}");
        for wrong in [[1.0 / 3.0; 3], [0.2, 0.3, 0.5], [0.3, 0.5, 0.2]] {
            let sd = worst_sd(&counts, &wrong);
            assert!(
                sd > 10.0,
                "{counts:?} cannot tell mu from {wrong:?} ({sd:.1} sd)"
            );
        }
        // A species of weight 0 is never drawn.
        for (k, s) in Species::ALL.into_iter().enumerate() {
            let mut only = [0.0; 3];
            only[k] = 1.0;
            assert!((0..1000).all(|_| sample_species(&only, &mut noise) == s));
        }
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
