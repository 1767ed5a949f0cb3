//! PPO on an agent reward (`PpoConfig::reward`: the credited increment by default, or eq. 10's
//! dense reward): the islands' gradient step.
//!
//! Rollouts run many copies of the island world at once through `EnvBatch`, with the f32 forward
//! pass; the update (clipped objective, value loss, global gradient-norm clip, normalised
//! advantages, minibatches, epochs, Adam) takes its gradients from the hand-written passes of
//! `backprop`, or from candle's autograd of the same loss (`PpoConfig::backend`).
//!
//! One file per stage, along the seams the algorithm has:
//! - `config.rs`: [`PpoConfig`], its defaults and validation; [`Backend`].
//! - `island.rs`: the island world ([`island_team`], [`island_batch`], frozen [`Partners`]) and
//!   a policy's deterministic score on it ([`evaluate_dense`], [`evaluate_reward`]).
//! - `rollout.rs`: the episodes played, the curiosity bonus, reward scaling, advantages.
//! - `update.rs`: [`gae`], the minibatches, the clipped objective and value loss on the fused
//!   hand-written gradient path, the gradient clip and Adam ([`Gradients`]).
//! - `candle.rs`: the same loss through candle's autograd, the reference.
//!
//! This file holds the trainer itself: [`PpoTrainer`], its constructors and [`PpoTrainer::update`].

mod candle;
mod config;
mod island;
mod rollout;
mod update;

pub use config::{Backend, NoiseSpace, PpoConfig, SlotEncoding, SquashGradient};
pub use island::{
    Partners, evaluate_dense, evaluate_reward, island_batch, island_team, trained_row,
};
pub use update::Gradients;

use crate::Error;
use crate::backprop::Adam;
use crate::mlp::Scratch;
use crate::noise::Noise;
use crate::policy::{Critic, Policy, PolicySpec};
use crate::team::TeamController;
use env_sim::{ACTION_DIM, EnvBatch, Scenario, Species};
use serde::Serialize;
use std::time::Instant;

/// PPO's errors: the crate's [`Error`], by the name it had before there was one error type.
pub type PpoError = Error;

/// What one update did.
#[derive(Clone, Debug, Serialize)]
pub struct UpdateStats {
    pub update: usize,
    /// Mean training reward (`PpoConfig::reward`) per agent and step of the rollout (sampled
    /// actions).
    pub mean_reward_per_step: f64,
    pub policy_loss: f64,
    pub value_loss: f64,
    pub samples: usize,
    pub samples_per_second: f64,
    /// Where the update's time went: simulating and acting, then the optimisation.
    pub rollout_seconds: f64,
    pub optimise_seconds: f64,
}

/// A PPO learner for one species' policy on its island.
pub struct PpoTrainer {
    cfg: PpoConfig,
    species: Species,
    policy: Policy,
    critic: Critic,
    /// One Adam over the actor, its log std and the critic, in `update::params_mut` order.
    adam: Adam,
    noise: Noise,
    batch: EnvBatch,
    /// The island's fixed teammates, if any.
    partners: Option<TeamController>,
    /// The rows of the trained species the policy plays (all but the partners' own in a
    /// respond island); only theirs are samples.
    trained: Vec<bool>,
    episode_seed: u64,
    updates: usize,
    scratch: Scratch,
    /// Where the mean penalty ([`PpoConfig::mean_penalty`]) pulls each pre-squash mean: 0
    /// unless [`PpoTrainer::anchor_means`] sets it.
    mean_anchor: [f32; ACTION_DIM],
}

impl PpoTrainer {
    /// A fresh policy and critic for species `s` of `scenario`, seeded.
    pub fn new(
        scenario: &Scenario,
        s: Species,
        cfg: PpoConfig,
        seed: u64,
    ) -> Result<PpoTrainer, Error> {
        let mut noise = Noise::new(seed);
        let spec = cfg.new_spec(scenario, s)?;
        let policy = Policy::new(spec.clone(), &mut noise);
        let critic = Critic::new(&spec, cfg.critic_time, &mut noise);
        PpoTrainer::with_policy(scenario, policy, Some(critic), cfg, noise.fork())
    }

    /// Retrains an existing policy (islands); a fresh critic unless one is given.
    pub fn with_policy(
        scenario: &Scenario,
        policy: Policy,
        critic: Option<Critic>,
        cfg: PpoConfig,
        noise: Noise,
    ) -> Result<PpoTrainer, Error> {
        PpoTrainer::with_partners(scenario, policy, critic, None, cfg, noise)
    }

    /// As [`PpoTrainer::with_policy`], on an island where `partners` drive the other species.
    pub fn with_partners(
        scenario: &Scenario,
        policy: Policy,
        critic: Option<Critic>,
        partners: Option<&Partners>,
        cfg: PpoConfig,
        mut noise: Noise,
    ) -> Result<PpoTrainer, Error> {
        cfg.validate()
            .map_err(|(field, reason)| Error::Config { field, reason })?;
        let s = policy.spec.species;
        let want = PolicySpec::for_scenario(scenario, s, &policy.spec.hidden)
            .with_features(policy.spec.features)
            .with_slot_input(policy.spec.slot_input)
            .with_slot_cell(policy.spec.slot_cell)
            .with_slot_pack(policy.spec.slot_pack)
            .with_slot_offset(policy.spec.slot_offset)
            .with_memory(crate::Memory::new(&policy.spec.memory.features, scenario));
        if want != policy.spec {
            return Err(Error::IslandSpec {
                policy: Box::new(policy.spec),
                island: Box::new(want),
            });
        }
        // A critic of the other kind (a run resumed under a changed `critic_time`) is
        // replaced: it is a training aid, and the policy it judged carries over unchanged.
        let critic = critic
            .filter(|c| c.time_input == cfg.critic_time)
            .unwrap_or_else(|| Critic::new(&policy.spec, cfg.critic_time, &mut noise));
        let adam = Adam::new(
            cfg.lr,
            Gradients::zeros(&policy, &critic)
                .tensors()
                .map(<[f32]>::len),
        );
        let mut policy = policy;
        policy.cap_log_std(cfg.max_log_std);
        let (batch, controller) = island_batch(
            scenario,
            s,
            policy.spec.slot_input,
            cfg.reward,
            cfg.envs,
            partners,
        )?;
        let trained = (0..batch.agent_count(s))
            .map(|r| island::trained_row(&batch, s, r, partners))
            .collect();
        let partners = controller;
        let episode_seed = (noise.uniform() * 1e9) as u64;
        Ok(PpoTrainer {
            cfg,
            species: s,
            policy,
            critic,
            adam,
            noise,
            batch,
            partners,
            trained,
            episode_seed,
            updates: 0,
            scratch: Scratch::default(),
            mean_anchor: [0.0; ACTION_DIM],
        })
    }

    /// Points the mean penalty at `anchor` (pre-squash, one value per action component)
    /// instead of 0, the squash's middle: an island whose new policies start off the middle
    /// (a rover's sustainable radius, a station's settle bias) keeps that start where the
    /// advantages do not push, rather than being drawn back to the middle of the range.
    pub fn anchor_means(mut self, anchor: [f32; ACTION_DIM]) -> PpoTrainer {
        self.mean_anchor = anchor;
        self
    }

    pub fn policy(&self) -> &Policy {
        &self.policy
    }
    pub fn critic(&self) -> &Critic {
        &self.critic
    }
    pub fn into_parts(self) -> (Policy, Critic) {
        (self.policy, self.critic)
    }

    /// One rollout of `envs` episodes and one optimisation over it.
    pub fn update(&mut self) -> Result<UpdateStats, Error> {
        let start = Instant::now();
        let roll = self.rollout()?;
        let rollout_seconds = start.elapsed().as_secs_f64();
        let (pl, vl) = self.optimise(&roll)?;
        let optimise_seconds = start.elapsed().as_secs_f64() - rollout_seconds;
        self.updates += 1;
        let samples = roll.returns.len();
        Ok(UpdateStats {
            update: self.updates,
            mean_reward_per_step: roll.mean_reward_per_step,
            policy_loss: pl,
            value_loss: vl,
            samples,
            samples_per_second: samples as f64 / start.elapsed().as_secs_f64().max(1e-9),
            rollout_seconds,
            optimise_seconds,
        })
    }
}
