//! The per-step reward a batch writes into [`StepOutput::reward`]: eq. 10's dense reward, or the
//! team-fitness increments credited to the agents that earned them (beyond the paper). Both are
//! here, the dense one written while observing, the increments after scoring; `batch.rs` only
//! holds which one is chosen ([`RewardKind`]).
//!
//! Eq. 10 pays an agent every step for standing near the most valuable POI, so a rover trained on
//! it parks on the first POI it reaches: with ten rovers, at most ten POIs, the 0.4 of POIs
//! visited that learned teams stalled at. The increment reward pays what the team fitness (eq. 8)
//! gains on a step, to the agents eq. 9 credits for it, so a rover's episode return is what its
//! captures add to the team: nothing for parking on a POI already scored, everything for reaching
//! a new one close. A classic difference reward of the rover domain, made dense in time.

use crate::batch::{EnvBatch, NO_AGENT, StepOutput};
use crate::species::Species;
use serde::{Deserialize, Serialize};

/// Which reward a batch writes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RewardKind {
    /// Eq. 10: the best value-over-distance of any POI with value left.
    #[default]
    Dense,
    /// Credited increments: on each state, the rise of every POI's running best score (eq. 8)
    /// goes to each agent eq. 9 credits for it: the rovers that scored it, the closest covering
    /// station, the drone that detected it. Besides:
    /// - drone: a low-power POI's current value, once, to the drone that first detects it (the
    ///   scouting itself, which pays even where no rover follows);
    /// - comms, in an episode without rovers (a comms island alone): the value of the visible
    ///   POIs it covers, each shared among the stations that cover it, on every state, since
    ///   where stations stand when rovers arrive is what counts.
    Increment,
    /// The increment reward with the stations paid their difference reward (beyond the paper):
    /// a POI's gain goes to a station only when it is the one active station covering the POI
    /// on that state, since with two or more covering it, no one of them made the capture
    /// possible (removing it changes nothing). Under `increment` the closest covering station
    /// is paid, so a station that crowds beside another, where the rovers capture, is paid as
    /// if it alone enabled it; here only cover that no other station gives pays, which is what
    /// spreading the stations out buys the team. The comms-alone world shares a covered POI's
    /// value the same way: only a sole cover pays. Rovers and drones are paid as under
    /// `increment`.
    Difference,
}

impl RewardKind {
    /// Whether the reward is the credited increments (`increment` or `difference`).
    pub fn is_increment(self) -> bool {
        matches!(self, RewardKind::Increment | RewardKind::Difference)
    }
}

impl EnvBatch {
    /// Eq. 10: the best value-over-distance of any POI with value left.
    pub(crate) fn dense_reward(&self, s: Species, i: usize, e: usize, poi_d2: &[f32]) -> f32 {
        if !self.agents[s].active[i] {
            return 0.0;
        }
        let pr = self.poi_range(e);
        // Drones count every POI; ground agents only those they can see (`ground_value` is
        // negative for an undetected low-power POI, which `max(0)` drops).
        let values = if s == Species::Drone {
            &self.pois.value[pr.clone()]
        } else {
            &self.pois.ground_value[pr.clone()]
        };
        // Maximised in squared form, v^2 / max(d^2, 1), so that the loop has no square root and
        // no branch and vectorises; one square root at the end.
        let mut best = 0.0f32;
        for (&d2, &v) in poi_d2.iter().zip(values) {
            let v = v.max(0.0);
            best = best.max(v * v / d2.max(1.0));
        }
        best.sqrt()
    }

    /// Overwrites episode `e`'s rewards with the increments of the state just scored.
    /// `prev_best` holds the POIs' running best before this state, `d2` the squared
    /// agent-POI distances of this state.
    pub(crate) fn increment_reward(
        &self,
        e: usize,
        prev_best: &[f32],
        prev_drone: &[u32],
        d2: &crate::species::PerSpecies<Vec<f32>>,
        out: &mut StepOutput,
    ) {
        let n = self.n_pois();
        let mc = self.max_coupling();
        let pois = self.pois();
        let pr = self.poi_range(e);
        for s in Species::ALL {
            out.reward[s][self.range(s, e)].fill(0.0);
        }
        let r0 = self.range(Species::Rover, e).start;
        let d0 = self.range(Species::Drone, e).start;
        let c0 = self.range(Species::Comms, e).start;
        let comms = self.agents(Species::Comms);
        let cr = self.range(Species::Comms, e);
        let covers = |i: usize, kl: usize| {
            let r = comms.radius[i];
            comms.active[i] && d2[Species::Comms][(i - cr.start) * n + kl] <= r * r
        };
        let sole = self.reward_kind() == RewardKind::Difference;
        for (kl, k) in pr.clone().enumerate() {
            let gain = pois.best[k] - prev_best[kl];
            let d = pois.detected_by_drone[k];
            if gain > 0.0 {
                for &j in &pois.credit_rovers[k * mc..(k + 1) * mc] {
                    if j != NO_AGENT {
                        out.reward[Species::Rover][r0 + j as usize] += gain;
                    }
                }
                let c = pois.credit_comms[k];
                if c != NO_AGENT && (!sole || cr.clone().filter(|&i| covers(i, kl)).count() == 1) {
                    out.reward[Species::Comms][c0 + c as usize] += gain;
                }
                if d != NO_AGENT {
                    out.reward[Species::Drone][d0 + d as usize] += gain;
                }
            }
            if d != NO_AGENT && prev_drone[kl] == NO_AGENT {
                out.reward[Species::Drone][d0 + d as usize] += pois.value[k].max(0.0);
            }
        }
        if !self.range(Species::Rover, e).is_empty() {
            return;
        }
        for (kl, k) in pr.enumerate() {
            let v = pois.ground_value[k];
            if v <= 0.0 {
                continue;
            }
            let sharing = cr.clone().filter(|&i| covers(i, kl)).count();
            if sharing == 0 || (sole && sharing > 1) {
                continue;
            }
            let share = v / sharing as f32;
            for i in cr.clone() {
                if covers(i, kl) {
                    out.reward[Species::Comms][i] += share;
                }
            }
        }
    }
}
