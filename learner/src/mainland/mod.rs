//! The mainland (algorithm 2): teams sampled from mu and the island populations, evolved for G
//! generations on the team fitness, every team of a generation simulated together in one batch.

mod breed;
mod evaluate;
#[cfg(test)]
mod tests;

pub use breed::fixed_counts;
pub use evaluate::{seed_difficulty, species_fitness};

use crate::config::{Ranking, SpeciesFitness, TrainConfig};
use crate::work::{Executor, WorkContext, WorkError, WorkItem, WorkResult};
use breed::{Assembled, assemble, compact, next_generation, refine};
use env_sim::{PerSpecies, Scenario, Species, TeamSpec};
pub(crate) use evaluate::evaluate_slice as score_teams;
use evaluate::{evaluate, mean_sd, rank};
use policies::{MemoryFeature, Noise, Policy};

/// A team: pool indices of its slots, rovers first, then drones, then comms.
use crate::work::Team;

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
        let cfg = crate::TrainConfig::default();
        let exec = crate::work::Threads(threads.max(1));
        self.evaluate_on(scenario, &cfg, episodes, seed, &exec)
            .expect("threads run every item")
    }

    /// [`TeamSnapshot::evaluate`] with its episodes as work items on `exec`, an episode an
    /// item (the team's policies the context's pool): the same figures on any executor.
    pub fn evaluate_on(
        &self,
        scenario: &Scenario,
        cfg: &crate::TrainConfig,
        episodes: usize,
        seed: u64,
        exec: &dyn Executor,
    ) -> Result<(f64, f64), WorkError> {
        let mut team: Team = Vec::new();
        for s in Species::ALL {
            team.extend(self.slots[s].iter().map(|&p| (s, p)));
        }
        let items: Vec<WorkItem> = (0..episodes as u64)
            .map(|i| WorkItem::Teams {
                teams: vec![team.clone()],
                episodes: 1,
                seed: seed + i,
            })
            .collect();
        let mut ctx = WorkContext::new(scenario, cfg);
        ctx.pool = self.policies.clone();
        let (mut f, mut v) = (0.0, 0.0);
        for r in exec.run(&ctx, items)? {
            match r {
                WorkResult::Teams(s) if s.fitness.len() == 1 && s.visited.len() == 1 => {
                    f += s.fitness[0];
                    v += s.visited[0];
                }
                WorkResult::Failed(e) => return Err(WorkError::Item(e)),
                _ => {
                    return Err(WorkError::Executor(
                        "an episode of a team came back as something else".into(),
                    ));
                }
            }
        }
        Ok((f / episodes as f64, v / episodes as f64))
    }

    /// The same team with its rovers landing their moves (`MemoryFeature::Land` added to each
    /// rover policy's memory, under `scenario`'s constants where it read none): the team
    /// `mainland.export_land` exports. Nothing else changes, so it plays as the team does
    /// until a rover's move would pass a POI it has located.
    pub fn landed(&self, scenario: &Scenario) -> TeamSnapshot {
        let mut landed = self.clone();
        for &p in &self.slots[Species::Rover] {
            let memory = &mut landed.policies[p].spec.memory;
            if memory.is_empty() {
                *memory = policies::Memory::new(&[MemoryFeature::Land], scenario);
            } else if !memory.reads(MemoryFeature::Land) {
                // Its own constants kept; the features stay sorted (`Land` sorts last).
                memory.features.push(MemoryFeature::Land);
                memory.features.sort();
            }
        }
        landed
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

fn spec_of(team: &Team) -> TeamSpec {
    let n = |s| team.iter().filter(|(x, _)| *x == s).count();
    TeamSpec::new(n(Species::Rover), n(Species::Drone), n(Species::Comms))
}

/// One ecological step of the mainland: the kept elites and teams sampled from mu (or of the
/// fixed composition) and the islands' populations, evolved for G generations; a mutated child
/// slot takes one of `migrants` with probability `mainland.island_migration`. Each
/// generation's team evaluations run on `exec` (`Threads(n)` for this process's threads); the
/// result is the same for any executor.
#[allow(clippy::too_many_arguments)]
pub fn evolve_on(
    scenario: &Scenario,
    populations: &PerSpecies<Vec<Policy>>,
    migrants: &PerSpecies<Vec<Policy>>,
    kept: Vec<KeptTeam>,
    mu: &[f64],
    cfg: &TrainConfig,
    noise: &mut Noise,
    seed: &mut u64,
    exec: &dyn Executor,
) -> Result<MainlandOutcome, WorkError> {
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
        ev = evaluate(scenario, cfg, &teams, &pool, m.eval_episodes, *seed, exec)?;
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
        cfg,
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
    Ok(MainlandOutcome {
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
    })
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
