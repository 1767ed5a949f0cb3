//! Island rollouts: a policy's agent reward and its trajectory descriptor.
//!
//! Descriptor per step (docs/LEARNER.md), averaged over the island's agents and the episodes:
//! rovers (o_t, v_t, distance to the closest rover, distance to the closest POI), drones (v_t,
//! distance to the closest drone, distance to the closest POI, dz_t); comms, when they search
//! like the others (beyond the paper), (v_t, distance to the closest station, distance to the
//! closest POI, settled_t), or with `comms_descriptor = "place"` (x_t / W, y_t / H, distance to
//! the closest station, settled_t); concatenated over the
//! episode (60 x 4 values). Each feature is divided by its range (o by 10, v by 2 sqrt 2, distances
//! by the world's diagonal, dz by 3) so that no unit dominates the PCA.

use crate::TrainConfig;
use crate::config::CommsDescriptor;
use env_sim::{ACTION_DIM, Scenario, Species};
use policies::{Partners, Policy, Scratch};

pub const FEATURES: usize = 4;

#[derive(Clone, Debug, PartialEq)]
pub struct IslandEval {
    /// Mean dense reward per agent and step (deterministic actions).
    pub reward: f64,
    pub descriptor: Vec<f32>,
}

/// Plays `episodes` island episodes of `policy` from `seed`, deterministic actions; its agent
/// reward is measured in `cfg.ppo.reward`, the reward the island trains on, and a comms
/// descriptor records what `cfg.islands.comms_descriptor` names.
pub fn island_rollout(
    scenario: &Scenario,
    policy: &Policy,
    cfg: &TrainConfig,
    partners: Option<&Partners>,
    episodes: usize,
    seed: u64,
) -> IslandEval {
    let (reward, comms) = (cfg.ppo.reward, cfg.islands.comms_descriptor);
    let s = policy.spec.species;
    let partners_given = partners;
    let (mut batch, mut partners) = policies::island_batch(
        scenario,
        s,
        policy.spec.slot_input,
        reward,
        episodes,
        partners,
    )
    .expect("a resolved scenario");
    let mut out = batch.new_output();
    let mut actions = batch.new_actions();
    let seeds: Vec<u64> = (0..episodes as u64).map(|i| seed.wrapping_add(i)).collect();
    batch.reset(&seeds, &mut out).expect("seed count");
    let steps = scenario.steps as usize;
    let mut desc = vec![0.0f32; steps * FEATURES];
    let diag = (scenario.world.width.powi(2) + scenario.world.height.powi(2)).sqrt();
    let vmax = 2.0 * std::f32::consts::SQRT_2;
    let rows = batch.agent_count(s);
    // A respond island scores the trained slot alone; the species' other slots are partners.
    let trained: Vec<bool> = (0..rows)
        .map(|r| policies::trained_row(&batch, s, r, partners_given))
        .collect();
    let trained_rows = trained.iter().filter(|&&t| t).count().max(1);
    let mut scratch = Scratch::default();
    let mut reward = 0.0f64;
    let mut prev_x = batch.agents(s).x.clone();
    let mut prev_y = batch.agents(s).y.clone();
    let mut memory = Vec::new();
    for t in 0..steps {
        policy.act_all(&batch, &out, &mut memory, &mut actions[s], &mut scratch);
        for r in 0..rows {
            if !batch.agents(s).active[r] {
                actions[s][r * ACTION_DIM..(r + 1) * ACTION_DIM].fill(0.0);
            }
        }
        if let Some(p) = &mut partners {
            p.act(&batch, &out, &mut actions);
        }
        batch.step(&actions, &mut out);
        reward += (0..rows)
            .filter(|&r| trained[r])
            .map(|r| out.reward[s][r] as f64)
            .sum::<f64>();
        let a = batch.agents(s);
        let pois = batch.pois();
        let f = &mut desc[t * FEATURES..(t + 1) * FEATURES];
        for e in 0..episodes {
            let range = batch.range(s, e);
            for i in range.clone().filter(|&i| trained[i]) {
                let v = ((a.x[i] - prev_x[i]).powi(2) + (a.y[i] - prev_y[i]).powi(2)).sqrt() / vmax;
                let mate = range
                    .clone()
                    .filter(|&j| j != i)
                    .map(|j| ((a.x[j] - a.x[i]).powi(2) + (a.y[j] - a.y[i]).powi(2)).sqrt())
                    .fold(diag, f32::min)
                    / diag;
                let poi = batch
                    .poi_range(e)
                    .map(|k| ((pois.x[k] - a.x[i]).powi(2) + (pois.y[k] - a.y[i]).powi(2)).sqrt())
                    .fold(diag, f32::min)
                    / diag;
                let w = 1.0 / trained_rows as f32;
                let values = match s {
                    Species::Rover => [a.radius[i] / 10.0, v, mate, poi],
                    Species::Drone => [v, mate, poi, a.z[i] / 3.0],
                    Species::Comms => match comms {
                        CommsDescriptor::Motion => [v, mate, poi, a.settled[i] as u8 as f32],
                        CommsDescriptor::Place => [
                            a.x[i] / scenario.world.width,
                            a.y[i] / scenario.world.height,
                            mate,
                            a.settled[i] as u8 as f32,
                        ],
                    },
                };
                for (d, x) in f.iter_mut().zip(values) {
                    *d += w * x;
                }
            }
        }
        prev_x.copy_from_slice(&a.x);
        prev_y.copy_from_slice(&a.y);
    }
    IslandEval {
        reward: reward / (trained_rows * steps) as f64,
        descriptor: desc,
    }
}
