//! Breeding teams: the first generation drawn from mu and the island populations, tournaments,
//! crossover, mutation and migration into the next generation, and the policies refined back to
//! the islands.

use super::evaluate::rank;
use super::{KeptTeam, Score, Team};
use crate::config::{Composition, Crossover, RefineFill, TrainConfig};
use env_sim::{PerSpecies, Species};
use policies::operators::crossover;
use policies::{Noise, Policy};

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
pub(super) fn fixed_species(counts: &[usize; 3], slot: usize) -> Species {
    if slot < counts[0] {
        Species::Rover
    } else if slot < counts[0] + counts[1] {
        Species::Drone
    } else {
        Species::Comms
    }
}

pub(super) fn sample_species(mu: &[f64], noise: &mut Noise) -> Species {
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

/// Keeps only the policies the teams use, renumbered.
pub(super) fn compact(teams: &mut [Team], pool: &mut Vec<Policy>) {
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

/// A child of a tournament-selected team and an elite: docs/LEARNER.md's crossover (`Swap`: one
/// slot takes a whole policy of the same species from the elite) or the first version's
/// neuron-wise mix, then one slot mutated as on the islands.
pub(super) fn offspring(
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
        cfg.islands.mutation().apply(&mut m, noise);
        m
    };
    pool.push(m);
    child[mutate_slot] = (ms, pool.len() - 1);
    if cfg.mainland.species_move > 0.0 && noise.uniform() < cfg.mainland.species_move {
        move_species(&mut child, elite, pool, islands, noise);
    }
    child
}

/// One slot of `child` moves to another species: a policy of it from `elite` if the elite has
/// any, else from its island population; species without either are not moved to. The team
/// stays grouped by species in [`Species::ALL`] order, as bundles number their agents.
fn move_species(
    child: &mut Team,
    elite: &Team,
    pool: &mut Vec<Policy>,
    islands: &PerSpecies<Vec<Policy>>,
    noise: &mut Noise,
) {
    let i = noise.below(child.len());
    let from = child[i].0;
    let targets: Vec<Species> = Species::ALL
        .into_iter()
        .filter(|&s| s != from && (elite.iter().any(|&(x, _)| x == s) || !islands[s].is_empty()))
        .collect();
    if targets.is_empty() {
        return;
    }
    let to = targets[noise.below(targets.len())];
    let mates: Vec<usize> = elite
        .iter()
        .filter(|(x, _)| *x == to)
        .map(|&(_, q)| q)
        .collect();
    let p = if mates.is_empty() {
        pool.push(islands[to][noise.below(islands[to].len())].clone());
        pool.len() - 1
    } else {
        mates[noise.below(mates.len())]
    };
    child[i] = (to, p);
    child.sort_by_key(|&(s, _)| s.index());
}

/// Tournament selection: `size` teams drawn uniformly with replacement, the best by `ranking`
/// wins (on a tie, the lower index). Returns the winner's index.
pub(super) fn tournament(ranking: &[f64], size: usize, noise: &mut Noise) -> usize {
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
pub(super) fn next_generation(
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
pub(super) struct Assembled {
    pub(super) teams: Vec<Team>,
    pub(super) scores: Vec<Score>,
    pub(super) pool: Vec<Policy>,
    /// How many of `teams`, first, are elites carried from the last step.
    pub(super) kept: usize,
}

/// The carried elites with their scores, then teams drawn from mu (or of the fixed
/// composition), each slot a random member of its species' island population, up to |T|.
pub(super) fn assemble(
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

/// The elite teams' policies, best team first, then up to `size` per species: crossover
/// children of the others' policies, or under [`RefineFill::MutatedElites`] mutated copies of
/// the elite policies in turn (crossovers still when the elites hold none of the species).
pub(super) fn refine(
    teams: &[Team],
    order: &[usize],
    n_elite: usize,
    pool: &[Policy],
    size: usize,
    cfg: &TrainConfig,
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
        if cfg.mainland.refine_fill == RefineFill::MutatedElites && !chosen.is_empty() {
            for k in 0.. {
                if out.len() >= size {
                    break;
                }
                let mut m = pool[chosen[k % chosen.len()]].clone();
                cfg.islands.mutation().apply(&mut m, noise);
                out.push(m);
            }
        }
        while out.len() < size && !rest.is_empty() {
            let a = rest[noise.below(rest.len())];
            let b = rest[noise.below(rest.len())];
            out.push(crossover(&pool[a], &pool[b], noise));
        }
        out
    })
}
