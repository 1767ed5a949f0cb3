//! Playing a team over episodes and scoring it: a built-in scripted team or a frozen bundle,
//! some species optionally played by a built-in team instead, the episodes stepped in batches.
//! What `mcaa simulate`, `mcaa experiment` and `mcaa demo` score teams with; a caller sees every
//! state through a callback (to dump or record it).

use crate::error::Result;
use env_sim::scripted::{
    GreedyBasicTeam, GreedyTeam, MixedTeam, OracleTeam, PlayedState, RandomTeam, TeamPolicy,
    run_episodes_with,
};
use env_sim::{EnvBatch, PerSpecies, PoiKind, Scenario, Species, TeamSpec, episode_seed};
use policies::TeamBundle;

/// A built-in scripted team.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BuiltIn {
    Random,
    Greedy,
    /// The first greedy script, kept for comparison.
    GreedyBasic,
    Oracle,
}

impl BuiltIn {
    /// The team; `seed` seeds the random one.
    pub fn policy(self, scenario: &Scenario, seed: u64) -> Box<dyn TeamPolicy> {
        match self {
            BuiltIn::Random => Box::new(RandomTeam::new(seed)),
            BuiltIn::Greedy => Box::new(GreedyTeam::new(scenario)),
            BuiltIn::GreedyBasic => Box::new(GreedyBasicTeam::new(scenario)),
            BuiltIn::Oracle => Box::new(OracleTeam::new()),
        }
    }
}

/// Who plays: a built-in team (of the scenario's composition) or a bundle (of its own).
#[derive(Clone, Copy, Debug)]
pub enum Player<'a> {
    BuiltIn(BuiltIn),
    Bundle(&'a TeamBundle),
}

/// What to play.
#[derive(Clone, Copy, Debug)]
pub struct Play<'a> {
    /// The scenario (of one stage) to play.
    pub scenario: &'a Scenario,
    pub player: Player<'a>,
    /// Species played by a built-in team instead (a species named twice by the last).
    pub swaps: &'a [(Species, BuiltIn)],
    /// Episode i plays seed `episode_seed(seed, i)`.
    pub episodes: u64,
    pub seed: u64,
    /// Episodes stepped together (at least 1).
    pub batch: usize,
}

/// One kind of POI over the episodes: each episode's fitness from it, and POIs, visits,
/// closeness and best-step sums.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct KindTally {
    /// Per episode that has POIs of the kind, the team fitness they gave.
    pub fitness: Vec<f64>,
    pub pois: usize,
    pub visited: usize,
    /// Over the visited ones, the sum of best score over the POI's value then.
    pub closeness: f64,
    /// Over the visited ones, the sum of the states on which the best score was first reached.
    pub best_step: f64,
}

/// The episodes' scores.
#[derive(Clone, Debug, PartialEq)]
pub struct Played {
    /// The team played (a bundle's, or the scenario's).
    pub team: TeamSpec,
    /// Per episode, in order.
    pub fitness: Vec<f64>,
    pub visited: Vec<f64>,
    /// Per kind of POI, in the order of [`PoiKind::ALL`].
    pub kinds: [KindTally; PoiKind::COUNT],
    /// Per state 0..=T, the fraction of each species' agents still active, averaged over the
    /// episodes (a species the team lacks reads 0): when a team runs dry.
    pub active: Vec<PerSpecies<f64>>,
}

fn tally_kinds(batch: &EnvBatch, e: usize, tallies: &mut [KindTally; PoiKind::COUNT]) {
    let pois = batch.pois();
    let mut fitness = [0.0f64; PoiKind::COUNT];
    let mut present = [false; PoiKind::COUNT];
    for (kl, k) in batch.poi_range(e).enumerate() {
        let spec = &pois.spec[kl];
        let kind = spec.kind().index();
        present[kind] = true;
        let t = &mut tallies[kind];
        t.pois += 1;
        let best = pois.best[k] as f64;
        fitness[kind] += best;
        if best > 0.0 {
            let step = pois.best_step[k];
            let value = spec.value_at(step as f32);
            t.visited += 1;
            t.closeness += best / value as f64;
            t.best_step += step as f64;
        }
    }
    for kind in 0..PoiKind::COUNT {
        if present[kind] {
            tallies[kind].fitness.push(fitness[kind]);
        }
    }
}

/// `base` with the species in `swaps` played by built-in teams instead (a species named twice
/// by the last); one member per distinct team.
fn mixed(
    base: Box<dyn TeamPolicy>,
    swaps: &[(Species, BuiltIn)],
    scenario: &Scenario,
    seed: u64,
) -> Box<dyn TeamPolicy> {
    let mut choice: PerSpecies<Option<BuiltIn>> = PerSpecies([None; 3]);
    for &(s, kind) in swaps {
        choice[s] = Some(kind);
    }
    let mut kinds: Vec<Option<BuiltIn>> = Vec::new();
    for (_, &c) in choice.iter() {
        if !kinds.contains(&c) {
            kinds.push(c);
        }
    }
    let mut base = Some(base);
    let members = kinds
        .iter()
        .map(|k| match k {
            Some(kind) => kind.policy(scenario, seed),
            None => base.take().expect("one member for the base"),
        })
        .collect();
    let source = PerSpecies::from_fn(|s| kinds.iter().position(|k| *k == choice[s]).unwrap());
    Box::new(MixedTeam::new(members, source))
}

/// Plays `what.episodes` episodes, `what.batch` at a time, and scores them. `on_state` sees
/// every state of every batch, with the number of the batch's first episode.
pub fn play(what: &Play, mut on_state: impl FnMut(&PlayedState<'_>, u64)) -> Result<Played> {
    let scenario = what.scenario;
    let team = match what.player {
        Player::Bundle(b) => b.team(),
        Player::BuiltIn(_) => scenario.team,
    };
    let batch_size = what.batch.max(1);
    let mut fitness = Vec::with_capacity(what.episodes as usize);
    let mut visited = Vec::with_capacity(what.episodes as usize);
    let mut kinds: [KindTally; PoiKind::COUNT] = Default::default();
    let states = scenario.steps as usize + 1;
    let mut active = vec![PerSpecies::from_fn(|_| 0.0f64); states];
    let mut first = 0u64;
    while first < what.episodes {
        let n = (what.episodes - first).min(batch_size as u64) as usize;
        let seeds: Vec<u64> = (0..n as u64)
            .map(|i| episode_seed(what.seed, first + i))
            .collect();
        let mut batch = EnvBatch::uniform(scenario, team, n)?;
        let random_seed = what.seed.wrapping_add(first);
        let mut policy: Box<dyn TeamPolicy> = match what.player {
            Player::Bundle(b) => Box::new(b.controller(&batch)?),
            Player::BuiltIn(kind) => kind.policy(scenario, random_seed),
        };
        if !what.swaps.is_empty() {
            policy = mixed(policy, what.swaps, scenario, random_seed);
        }
        run_episodes_with(&mut batch, policy.as_mut(), &seeds, |played| {
            let b = played.batch;
            if let Some(a) = active.get_mut(b.t() as usize) {
                for s in Species::ALL {
                    let on = &b.agents(s).active;
                    if !on.is_empty() {
                        let per_team = team.count(s) as f64;
                        a[s] += on.iter().filter(|&&x| x).count() as f64 / per_team;
                    }
                }
            }
            on_state(&played, first)
        })?;
        for e in 0..n {
            let s = batch.episode_score(e);
            fitness.push(s.team_fitness);
            visited.push(s.fraction_visited());
            tally_kinds(&batch, e, &mut kinds);
        }
        first += n as u64;
    }
    let episodes = what.episodes.max(1) as f64;
    for a in &mut active {
        for s in Species::ALL {
            a[s] /= episodes;
        }
    }
    Ok(Played {
        team,
        fitness,
        visited,
        kinds,
        active,
    })
}
