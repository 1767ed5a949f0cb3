//! Scoring teams: every team of a generation simulated together, in slices over the threads,
//! and eq. 2's species fitness and the paired ranking's seed difficulty from the scores.

use super::{Score, Team, spec_of};
use crate::config::SpeciesFitness;
use crate::work::{Executor, WorkContext, WorkError, WorkItem, WorkResult};
use env_sim::scripted::run_episodes;
use env_sim::{EnvBatch, PerSpecies, Scenario, Species, TeamSpec};
use policies::{Policy, TeamController};

/// Per team: team fitness, POIs visited, and each species' credit (eq. 1-2), averaged over the
/// episodes.
pub(super) type Evaluated = crate::work::TeamScores;

/// Evaluates every team over `episodes` seeds (the same seeds for every team: common random
/// numbers make the ranking fairer). Teams are split into slices simulated on up to `threads`
/// threads; every episode is independent of the others in its batch and every row's action of
/// the rows beside it, so the results are the same for any number of threads.
pub(super) fn evaluate(
    scenario: &Scenario,
    cfg: &crate::TrainConfig,
    teams: &[Team],
    pool: &[Policy],
    episodes: usize,
    seed: u64,
    exec: &dyn Executor,
) -> Result<Evaluated, WorkError> {
    let parallel = exec.parallelism();
    let slices = if parallel <= 1 {
        1
    } else {
        (parallel * 2).min(teams.len())
    };
    let per = teams.len().div_ceil(slices.max(1)).max(1);
    let items: Vec<WorkItem> = teams
        .chunks(per)
        .map(|chunk| WorkItem::Teams {
            teams: chunk.to_vec(),
            episodes,
            seed,
        })
        .collect();
    let mut ctx = WorkContext::new(scenario, cfg);
    ctx.pool = pool.to_vec();
    let mut ev = Evaluated::default();
    for r in exec.run(&ctx, items)? {
        match r {
            WorkResult::Teams(p) => {
                ev.fitness.extend(p.fitness);
                ev.visited.extend(p.visited);
                ev.species.extend(p.species);
            }
            WorkResult::Failed(e) => return Err(WorkError::Item(e)),
            WorkResult::Trained(_) => {
                return Err(WorkError::Executor(
                    "a team slice came back as a candidate".into(),
                ));
            }
        }
    }
    Ok(ev)
}

pub(crate) fn evaluate_slice(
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

pub(super) fn mean_sd(x: &[f64]) -> (f64, f64) {
    let n = x.len().max(1) as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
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
pub(super) fn rank(fitness: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..fitness.len()).collect();
    order.sort_by(|&a, &b| fitness[b].total_cmp(&fitness[a]).then(a.cmp(&b)));
    order
}
