//! Judging a state, step (d) of a step: each POI's capture score (eq. 8), its running best and
//! the agents credited for it (eq. 9), and what they add up to: team, individual and species
//! fitness (eq. 1).
//!
//! Split from `batch.rs` so that the scoring rules sit together, and with them
//! `capture_score`, which [`EnvState::poi_scores`] shares to recompute a recorded state's
//! scores with the same bits.
//!
//! [`EnvState::poi_scores`]: crate::EnvState::poi_scores

use crate::batch::{EnvBatch, NO_AGENT};
use crate::species::*;

/// The per-episode result of scoring.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeScore {
    /// phi = sum over POIs of the best score (eq. 8).
    pub team_fitness: f64,
    pub pois_visited: usize,
    pub pois_total: usize,
}

impl EpisodeScore {
    pub fn fraction_visited(&self) -> f64 {
        self.pois_visited as f64 / self.pois_total.max(1) as f64
    }
}

impl EnvBatch {
    /// Eq. 8 on the current state of episode `e`: each POI's score, and the running best with
    /// its credit.
    pub(crate) fn score_episode(&mut self, e: usize, d2: &PerSpecies<Vec<f32>>) {
        let n = self.n_pois;
        let mc = self.max_coupling;
        let require_comms = self.p.require_comms;
        let rr = self.range(Species::Rover, e);
        let cr = self.range(Species::Comms, e);
        let rover_radius = &self.agents[Species::Rover].radius[rr.clone()];
        let rover_active = &self.agents[Species::Rover].active[rr];
        let comms_radius = &self.agents[Species::Comms].radius[cr.clone()];
        // Stations never run dry, but one lost to the simulator (`deactivate`) covers nothing.
        let comms_active = &self.agents[Species::Comms].active[cr];
        let (rd2, cd2) = (&d2[Species::Rover], &d2[Species::Comms]);
        let pois = &mut self.pois;
        let scratch = &mut self.scratch;
        for kl in 0..n {
            let k = e * n + kl;
            let spec = pois.spec[kl];
            let v = pois.value[k];
            if !spec.capturable(v, pois.detected[k]) {
                continue;
            }
            let c = spec.coupling as usize;
            scratch.clear();
            for (j, (&o, &on)) in rover_radius.iter().zip(rover_active).enumerate() {
                let dd = rd2[j * n + kl];
                if dd <= o * o && on {
                    scratch.push((dd.sqrt(), j as u32));
                }
            }
            if scratch.len() < c {
                continue;
            }
            let mut station = NO_AGENT;
            if require_comms {
                let mut best_d2 = f32::INFINITY;
                for (j, (&r, &on)) in comms_radius.iter().zip(comms_active).enumerate() {
                    let dd = cd2[j * n + kl];
                    if on && dd <= r * r && dd < best_d2 {
                        best_d2 = dd;
                        station = j as u32;
                    }
                }
                if station == NO_AGENT {
                    continue;
                }
            }
            let score = capture_score(v, c, scratch);
            if score > pois.best[k] {
                pois.best[k] = score;
                pois.best_step[k] = self.t;
                pois.credit_comms[k] = station;
                let slots = &mut pois.credit_rovers[k * mc..(k + 1) * mc];
                slots.fill(NO_AGENT);
                for (slot, (_, j)) in slots.iter_mut().zip(&scratch[..c]) {
                    *slot = *j;
                }
            }
        }
    }

    /// Team fitness (eq. 8) and POIs visited of episode `e` so far.
    pub fn episode_score(&self, e: usize) -> EpisodeScore {
        let best = &self.pois.best[self.poi_range(e)];
        EpisodeScore {
            team_fitness: best.iter().map(|&b| b as f64).sum(),
            pois_visited: best.iter().filter(|&&b| b > 0.0).count(),
            pois_total: self.n_pois,
        }
    }

    /// Individual fitness (eq. 9 credit) of every agent of episode `e`, species by species in
    /// agent order.
    pub fn individual_fitness(&self, e: usize) -> PerSpecies<Vec<f64>> {
        let mut f = PerSpecies::from_fn(|s| vec![0.0f64; self.teams[e].count(s)]);
        let mc = self.max_coupling;
        for k in self.poi_range(e) {
            let b = self.pois.best[k] as f64;
            if b <= 0.0 {
                continue;
            }
            for &j in &self.pois.credit_rovers[k * mc..(k + 1) * mc] {
                if j != NO_AGENT {
                    f[Species::Rover][j as usize] += b;
                }
            }
            let c = self.pois.credit_comms[k];
            if c != NO_AGENT {
                f[Species::Comms][c as usize] += b;
            }
            let d = self.pois.detected_by_drone[k];
            if d != NO_AGENT {
                f[Species::Drone][d as usize] += b;
            }
        }
        f
    }

    /// Species fitness in episode `e`: the sum of its members' credit (eq. 1).
    pub fn species_fitness(&self, e: usize) -> PerSpecies<f64> {
        let f = self.individual_fitness(e);
        PerSpecies::from_fn(|s| f[s].iter().sum())
    }
}

/// Eq. 8's score of a POI of current value `v` and coupling `c` (at least 1), given the active
/// rovers within their radius of it as (distance, index), at least `c` of them: `v c` over the
/// summed `max(d, 1)` of the `c` closest. Leaves those `c` first in `in_range`, closest first,
/// ties to the lower index, for the credit. The batch and [`EnvState::poi_scores`]
/// (recomputing from a recorded state) share it, so both give the same bits.
///
/// [`EnvState::poi_scores`]: crate::EnvState::poi_scores
pub(crate) fn capture_score(v: f32, c: usize, in_range: &mut [(f32, u32)]) -> f32 {
    if c == 1 {
        let m = in_range
            .iter()
            .copied()
            .reduce(|a, b| if b.0 < a.0 { b } else { a })
            .unwrap();
        in_range[0] = m;
    } else {
        in_range.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    }
    let sum: f32 = in_range[..c].iter().map(|(d, _)| d.max(1.0)).sum();
    v * c as f32 / sum
}
