//! The Gaussian MLP policy of one species, and its critic.

use crate::mlp::{Mlp, Scratch};
use crate::noise::Noise;
use env_sim::{ACTION_DIM, Scenario, Species};
use serde::{Deserialize, Serialize};

/// What a policy's shape and interface are: everything a bundle must match.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicySpec {
    pub species: Species,
    pub obs_dim: usize,
    pub act_dim: usize,
    /// Hidden layer widths (tanh).
    pub hidden: Vec<usize>,
    /// Action ranges the squashed Gaussian maps into.
    pub low: Vec<f32>,
    pub high: Vec<f32>,
}

/// LEARNER.md: two hidden layers of 64.
pub const DEFAULT_HIDDEN: [usize; 2] = [64, 64];
/// Initial log standard deviation of the pre-squash Gaussian.
pub const INITIAL_LOG_STD: f32 = -0.5;

impl PolicySpec {
    /// The spec of species `s` in `scenario`: sizes and ranges come from the scenario, never
    /// from constants.
    pub fn for_scenario(scenario: &Scenario, s: Species, hidden: &[usize]) -> PolicySpec {
        PolicySpec {
            species: s,
            obs_dim: scenario.obs_dim(s),
            act_dim: ACTION_DIM,
            hidden: hidden.to_vec(),
            low: s.action_low().to_vec(),
            high: s.action_high().to_vec(),
        }
    }

    pub fn actor_sizes(&self) -> Vec<usize> {
        let mut v = vec![self.obs_dim];
        v.extend(&self.hidden);
        v.push(self.act_dim);
        v
    }

    pub fn critic_sizes(&self) -> Vec<usize> {
        let mut v = vec![self.obs_dim];
        v.extend(&self.hidden);
        v.push(1);
        v
    }
}

/// A squashed Gaussian policy: u ~ N(mlp(log(1 + obs)), exp(log_std)), action = low + (high - low)
/// (tanh(u) + 1) / 2. The observation transform is fixed (all observations are >= 0 and the POI
/// densities reach 30), so a frozen policy needs no running statistics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Policy {
    pub spec: PolicySpec,
    pub actor: Mlp,
    /// State-independent log standard deviation, one per action component.
    pub log_std: Vec<f32>,
}

impl Policy {
    pub fn new(spec: PolicySpec, noise: &mut Noise) -> Policy {
        let actor = Mlp::new(&spec.actor_sizes(), 0.01, noise);
        let log_std = vec![INITIAL_LOG_STD; spec.act_dim];
        Policy {
            spec,
            actor,
            log_std,
        }
    }

    /// Maps a pre-squash sample into the action ranges.
    pub fn squash(&self, u: &[f32], action: &mut [f32]) {
        for c in 0..self.spec.act_dim {
            let (lo, hi) = (self.spec.low[c], self.spec.high[c]);
            action[c] = lo + (hi - lo) * 0.5 * (u[c].tanh() + 1.0);
        }
    }

    /// The Gaussian mean (pre-squash) of each row of `obs`.
    pub fn mean_batch(&self, obs: &[f32], means: &mut [f32], scratch: &mut Scratch) {
        let (d, a) = (self.spec.obs_dim, self.spec.act_dim);
        for (row, m) in obs.chunks_exact(d).zip(means.chunks_exact_mut(a)) {
            self.actor.forward_row(row, true, scratch, m);
        }
    }

    /// Deterministic actions (the squashed mean), for evaluation and deployment.
    pub fn act_batch(&self, obs: &[f32], actions: &mut [f32], scratch: &mut Scratch) {
        let (d, a) = (self.spec.obs_dim, self.spec.act_dim);
        let mut u = [0.0f32; 8];
        for (row, act) in obs.chunks_exact(d).zip(actions.chunks_exact_mut(a)) {
            self.actor.forward_row(row, true, scratch, &mut u[..a]);
            self.squash(&u[..a], act);
        }
    }

    /// log N(u; mean, exp(log_std)) summed over the action components.
    pub fn log_prob(&self, mean: &[f32], u: &[f32]) -> f32 {
        let mut lp = 0.0;
        for c in 0..self.spec.act_dim {
            let z = (u[c] - mean[c]) * (-self.log_std[c]).exp();
            lp += -0.5 * z * z - self.log_std[c] - 0.5 * (std::f32::consts::TAU).ln();
        }
        lp
    }
}

/// The value function of PPO: same body, one output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Critic {
    pub net: Mlp,
}

impl Critic {
    pub fn new(spec: &PolicySpec, noise: &mut Noise) -> Critic {
        Critic {
            net: Mlp::new(&spec.critic_sizes(), 1.0, noise),
        }
    }

    pub fn value(&self, obs: &[f32], scratch: &mut Scratch) -> f32 {
        let mut v = [0.0f32];
        self.net.forward_row(obs, true, scratch, &mut v);
        v[0]
    }
}
