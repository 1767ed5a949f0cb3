//! PPO on the dense agent reward (eq. 10): the islands' gradient step.
//!
//! Rollouts run many copies of the island world at once through `EnvBatch`, with the f32 forward
//! pass; the update (clipped objective, value loss, global gradient-norm clip, normalised
//! advantages, minibatches, epochs, Adam) takes its gradients from the hand-written passes of
//! `backprop`, or from candle's autograd of the same loss (`PpoConfig::backend`).

use crate::Error;
use crate::backprop::{self, Adam, MlpGrad, Tape};
use crate::candle_net::TrainableMlp;
use crate::mlp::{Mlp, Scratch};
use crate::noise::Noise;
use crate::policy::{Critic, Policy, PolicySpec, SlotIndex};
use crate::team::TeamController;
use candle_core::{D, Device, Tensor, Var};
use env_sim::{ACTION_DIM, EnvBatch, PerSpecies, RewardKind, Scenario, Species, TeamSpec};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// PPO hyperparameters; defaults are docs/LEARNER.md's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    pub gamma: f32,
    pub gae_lambda: f32,
    pub clip: f32,
    pub lr: f64,
    pub epochs: usize,
    pub minibatch: usize,
    pub max_grad_norm: f32,
    pub value_coef: f32,
    /// How observations become network inputs (new policies; a retrained one keeps its own).
    pub features: crate::mlp::Features,
    /// The species whose new policies also read their [`SlotIndex`] code (agent k of the n of its
    /// species in the team, as (k + 1/2) / n): one policy can then send each of n stations
    /// that start together to a place of its own. Empty, the default, is the paper's
    /// networks, which see the observation alone. Not in the paper.
    pub slot_input: Vec<Species>,
    /// Rewards divided by a running estimate of the standard deviation of the discounted
    /// return before GAE, so that the value loss and the learning rate mean the same on every
    /// species and scenario (dense rewards reach 30 per step on timed POIs). Not in the paper.
    pub scale_rewards: bool,
    /// The reward trained on: `dense` (eq. 10, the paper's) or `increment` (the team-fitness
    /// gains credited to the agents that earned them; see `env_sim::RewardKind`). Under
    /// `increment` the island world captures without comms (rovers are alone there).
    pub reward: RewardKind,
    /// Environment copies rolled out together per update (one episode each).
    pub envs: usize,
    /// eta of the intrinsic curiosity module (the ICM baseline): each transition's reward gains
    /// eta * 0.5 * ||f(phi(s), a) - phi(s')||^2 (see `curiosity`). 0, the default, is no module.
    pub curiosity: f32,
    /// The critic also reads the fraction of the episode gone, t / T (the actor does not: it
    /// acts on the observation alone, as the rules give it). Episodes end at a fixed T, so the
    /// return still to come depends on the time left, which no observation holds; a critic
    /// without it averages over every time an observation can occur, and a rover that burns
    /// its energy early is judged against rovers that reach the same energy late (Pardo et
    /// al. 2018, "Time limits in reinforcement learning"). Training-only: bundles and the
    /// agent nodes are unchanged. `false` is the paper's critic.
    pub critic_time: bool,
    /// What computes the update's gradients: `fused`, the hand-written passes of
    /// [`crate::backprop`] (the default, several times faster at these sizes), or `candle`'s
    /// autograd of the same loss (the reference they are tested against). Both feed the same
    /// gradient clip and Adam step.
    pub backend: Backend,
    pub hidden: Vec<usize>,
}

/// The source of PPO's gradients ([`PpoConfig::backend`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    #[default]
    Fused,
    Candle,
}

impl Default for PpoConfig {
    fn default() -> Self {
        PpoConfig {
            gamma: 0.99,
            gae_lambda: 0.95,
            clip: 0.2,
            lr: 3e-4,
            epochs: 4,
            minibatch: 256,
            max_grad_norm: 0.5,
            value_coef: 0.5,
            features: crate::mlp::Features::Log1pSensors,
            slot_input: Vec::new(),
            scale_rewards: true,
            reward: RewardKind::Increment,
            // docs/LEARNER.md's islands: 4 copies per update. One default for every reader: a
            // training config's `[ppo]` table takes its missing fields from here.
            envs: 4,
            curiosity: 0.0,
            critic_time: false,
            backend: Backend::Fused,
            hidden: crate::policy::DEFAULT_HIDDEN.to_vec(),
        }
    }
}

impl PpoConfig {
    /// (field, reason) of the first bad value.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let unit = |f: &str, v: f32| {
            if (0.0..=1.0).contains(&v) {
                Ok(())
            } else {
                Err((f.to_string(), format!("{v} is not in [0, 1]")))
            }
        };
        unit("gamma", self.gamma)?;
        unit("gae_lambda", self.gae_lambda)?;
        if !(self.clip > 0.0 && self.clip < 1.0) {
            return Err(("clip".into(), format!("{} is not in (0, 1)", self.clip)));
        }
        if !(self.lr > 0.0 && self.lr.is_finite()) {
            return Err(("lr".into(), format!("{} must be positive", self.lr)));
        }
        for (f, v) in [
            ("epochs", self.epochs),
            ("minibatch", self.minibatch),
            ("envs", self.envs),
        ] {
            if v == 0 {
                return Err((f.into(), "must be at least 1".into()));
            }
        }
        // Written so that NaN is refused too.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(self.max_grad_norm > 0.0) {
            return Err(("max_grad_norm".into(), "must be positive".into()));
        }
        if !(self.curiosity.is_finite() && self.curiosity >= 0.0) {
            return Err((
                "curiosity".into(),
                format!("{} must be a non-negative number", self.curiosity),
            ));
        }
        if self.hidden.is_empty() || self.hidden.contains(&0) {
            return Err((
                "hidden".into(),
                format!("{:?}: needs at least one layer, none empty", self.hidden),
            ));
        }
        Ok(())
    }
}

/// The island world of a species: the scenario's POIs, that species alone, as many agents as it
/// has in the default team (at least 4).
pub fn island_team(scenario: &Scenario, s: Species) -> TeamSpec {
    TeamSpec::only(s, scenario.team.count(s).max(4))
}

/// What one update did.
#[derive(Clone, Debug, Serialize)]
pub struct UpdateStats {
    pub update: usize,
    /// Mean dense reward per agent and step of the rollout (sampled actions).
    pub mean_reward_per_step: f64,
    pub policy_loss: f64,
    pub value_loss: f64,
    pub samples: usize,
    pub samples_per_second: f64,
    /// Where the update's time went: simulating and acting, then the optimisation.
    pub rollout_seconds: f64,
    pub optimise_seconds: f64,
}

/// PPO's errors: the crate's [`Error`], by the name it had before there was one error type.
pub type PpoError = Error;

/// Fixed teammates on an island: the other species of a team, driven by frozen policies, so a
/// species can learn in the world its team will make (beyond the paper, whose islands hold one
/// species alone).
#[derive(Clone, Debug, PartialEq)]
pub struct Partners {
    pub policies: Vec<Policy>,
    /// For each species, the policy index of each slot, in agent order. The trained species'
    /// own slots are not used.
    pub slots: PerSpecies<Vec<usize>>,
}

/// `episodes` copies of species `s`'s island world (the scenario's first stage) writing
/// `reward`: the species alone, as many as the scenario's default team has (at least 4), with
/// `partners`' other species beside it when given. A species whose policy reads its slot
/// (`slot_input`) plays as many agents as the partners' team has of it, if any, so that it
/// trains on the slot codes it will see in that team. Under the increment reward a world without
/// comms captures without them: a rover island alone has none, and what a rover's capture is
/// worth to a team is then the mainland's question.
pub fn island_batch(
    scenario: &Scenario,
    s: Species,
    slot_input: bool,
    reward: RewardKind,
    episodes: usize,
    partners: Option<&Partners>,
) -> Result<(EnvBatch, Option<TeamController>), Error> {
    let mut world = scenario.stage(0).map_err(Error::IslandStage)?;
    let own = match partners {
        Some(p) if slot_input && !p.slots[s].is_empty() => p.slots[s].len(),
        _ => island_team(&world, s).count(s),
    };
    let count = |x: Species| match partners {
        _ if x == s => own,
        Some(p) => p.slots[x].len(),
        None => 0,
    };
    let team = TeamSpec::new(
        count(Species::Rover),
        count(Species::Drone),
        count(Species::Comms),
    );
    if reward == RewardKind::Increment && team.comms == 0 {
        world.require_comms = false;
    }
    let mut batch = EnvBatch::uniform(&world, team, episodes)?;
    batch.set_reward(reward);
    let controller = partners.map(|p| {
        let assignment = PerSpecies::from_fn(|x| {
            if x == s {
                Vec::new()
            } else {
                (0..episodes)
                    .flat_map(|_| p.slots[x].iter().copied())
                    .collect()
            }
        });
        TeamController::new(p.policies.clone(), assignment)
    });
    Ok((batch, controller))
}

/// A PPO learner for one species' policy on its island.
pub struct PpoTrainer {
    cfg: PpoConfig,
    species: Species,
    policy: Policy,
    critic: Critic,
    /// One Adam over the actor, its log std and the critic, in [`params_mut`] order.
    adam: Adam,
    noise: Noise,
    batch: EnvBatch,
    /// The island's fixed teammates, if any.
    partners: Option<TeamController>,
    episode_seed: u64,
    updates: usize,
    scratch: Scratch,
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
        let spec = PolicySpec::for_scenario(scenario, s, &cfg.hidden)
            .with_features(cfg.features)
            .with_slot_input(cfg.slot_input.contains(&s));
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
            .with_slot_input(policy.spec.slot_input);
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
        let (batch, partners) = island_batch(
            scenario,
            s,
            policy.spec.slot_input,
            cfg.reward,
            cfg.envs,
            partners,
        )?;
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
            episode_seed,
            updates: 0,
            scratch: Scratch::default(),
        })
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

    fn rollout(&mut self) -> Result<Rollout, Error> {
        let s = self.species;
        // Input rows: the observation, and the slot code if the policy reads it.
        let obs_dim = self.batch.obs_dim(s);
        let dim = self.policy.spec.input_dim();
        let rows = self.batch.agent_count(s);
        let steps = self.batch.scenario().steps as usize;
        let a = ACTION_DIM;
        let mut out = self.batch.new_output();
        let mut actions = self.batch.new_actions();
        let seeds: Vec<u64> = (0..self.cfg.envs as u64)
            .map(|i| self.episode_seed + i)
            .collect();
        self.episode_seed += self.cfg.envs as u64;
        self.batch.reset(&seeds, &mut out)?;

        // Per step and row: transformed obs, pre-squash sample, log-prob, value, reward, valid.
        let mut obs_buf = vec![0.0f32; steps * rows * dim];
        let mut u_buf = vec![0.0f32; steps * rows * a];
        let mut logp = vec![0.0f32; steps * rows];
        let mut value = vec![0.0f32; steps * rows];
        let mut reward = vec![0.0f32; steps * rows];
        let mut valid = vec![false; steps * rows];
        let mut done = vec![false; steps * rows];
        let std: Vec<f32> = self.policy.log_std.iter().map(|l| l.exp()).collect();
        let map = self.policy.spec.input_map();
        let mut live: Vec<usize> = Vec::with_capacity(rows);
        let mut live_obs: Vec<f32> = Vec::with_capacity(rows * dim);
        let mut means: Vec<f32> = Vec::with_capacity(rows * a);
        let mut values: Vec<f32> = Vec::with_capacity(rows);
        // With `critic_time`: the critic's rows (the inputs, then t / T) and, per sample, the
        // time's network input for the optimiser.
        let timed = self.critic.time_input;
        let mut critic_obs: Vec<f32> = Vec::new();
        let mut time_buf = vec![0.0f32; if timed { steps * rows } else { 0 }];
        let mut reward_sum = 0.0f64;
        for t in 0..steps {
            let time = t as f32 / steps as f32;
            let time_input = map.apply(dim, time);
            live.clear();
            live_obs.clear();
            for r in 0..rows {
                if self.batch.agents(s).active[r] {
                    live.push(r);
                    self.policy.spec.push_input(
                        &out.obs[s][r * obs_dim..(r + 1) * obs_dim],
                        SlotIndex::of_row(&self.batch, s, r),
                        &mut live_obs,
                    );
                } else {
                    actions[s][r * a..(r + 1) * a].fill(0.0);
                }
            }
            // Every live row through the actor and the critic at once; the noise is drawn row
            // by row in agent order, as before.
            means.resize(live.len() * a, 0.0);
            values.resize(live.len(), 0.0);
            self.policy
                .actor
                .forward_rows(&live_obs, map, &mut self.scratch, &mut means);
            if timed {
                critic_obs.clear();
                for row in live_obs.chunks_exact(dim) {
                    critic_obs.extend_from_slice(row);
                    critic_obs.push(time);
                }
                self.critic
                    .values(&critic_obs, map, &mut self.scratch, &mut values);
            } else {
                self.critic
                    .values(&live_obs, map, &mut self.scratch, &mut values);
            }
            for (j, &r) in live.iter().enumerate() {
                let k = t * rows + r;
                let o = &live_obs[j * dim..(j + 1) * dim];
                for (i, (dst, &v)) in obs_buf[k * dim..(k + 1) * dim]
                    .iter_mut()
                    .zip(o)
                    .enumerate()
                {
                    *dst = map.apply(i, v);
                }
                value[k] = values[j];
                if timed {
                    time_buf[k] = time_input;
                }
                let mean = &means[j * a..(j + 1) * a];
                let u = &mut u_buf[k * a..(k + 1) * a];
                for c in 0..a {
                    u[c] = mean[c] + std[c] * self.noise.normal();
                }
                logp[k] = self.policy.log_prob(mean, u);
                self.policy.squash(u, &mut actions[s][r * a..(r + 1) * a]);
                valid[k] = true;
            }
            if let Some(p) = &mut self.partners {
                p.act(&self.batch, &out, &mut actions);
            }
            self.batch.step(&actions, &mut out);
            for r in 0..rows {
                let k = t * rows + r;
                reward[k] = out.reward[s][r];
                reward_sum += reward[k] as f64;
                done[k] = t + 1 == steps || !self.batch.agents(s).active[r];
            }
        }
        if self.cfg.curiosity > 0.0 {
            // Every transition whose next state the same agent lived to see.
            let mut ks = Vec::new();
            let (mut cs, mut ca, mut cn) = (Vec::new(), Vec::new(), Vec::new());
            for k in 0..steps.saturating_sub(1) * rows {
                if valid[k] && valid[k + rows] {
                    ks.push(k);
                    cs.extend_from_slice(&obs_buf[k * dim..(k + 1) * dim]);
                    ca.extend_from_slice(&u_buf[k * a..(k + 1) * a]);
                    cn.extend_from_slice(&obs_buf[(k + rows) * dim..(k + rows + 1) * dim]);
                }
            }
            let noise = &mut self.noise;
            let icm = self
                .critic
                .curiosity
                .get_or_insert_with(|| crate::curiosity::Curiosity::new(dim, noise));
            let bonus = icm.reward_and_train(
                &cs,
                &ca,
                &cn,
                dim,
                self.cfg.curiosity,
                self.cfg.minibatch,
                noise,
            )?;
            for (k, b) in ks.into_iter().zip(bonus) {
                reward[k] += b;
            }
        }
        if self.cfg.scale_rewards {
            let scale = self
                .critic
                .update_reward_scale(&reward, &valid, rows, self.cfg.gamma);
            for x in reward.iter_mut() {
                *x /= scale;
            }
        }

        let adv = gae(
            &Trajectories {
                reward: &reward,
                value: &value,
                valid: &valid,
                done: &done,
                rows,
            },
            self.cfg.gamma,
            self.cfg.gae_lambda,
        );
        let idx: Vec<usize> = (0..steps * rows).filter(|&k| valid[k]).collect();
        let mut roll = Rollout {
            obs: Vec::with_capacity(idx.len() * dim),
            time: Vec::with_capacity(if timed { idx.len() } else { 0 }),
            u: Vec::with_capacity(idx.len() * a),
            logp: Vec::with_capacity(idx.len()),
            adv: Vec::with_capacity(idx.len()),
            returns: Vec::with_capacity(idx.len()),
            dim,
            mean_reward_per_step: reward_sum / (steps * rows) as f64,
        };
        for &k in &idx {
            roll.obs.extend_from_slice(&obs_buf[k * dim..(k + 1) * dim]);
            if timed {
                roll.time.push(time_buf[k]);
            }
            roll.u.extend_from_slice(&u_buf[k * a..(k + 1) * a]);
            roll.logp.push(logp[k]);
            roll.adv.push(adv[k]);
            roll.returns.push(adv[k] + value[k]);
        }
        // Advantages normalised over the whole rollout.
        let n = roll.adv.len().max(1) as f32;
        let m = roll.adv.iter().sum::<f32>() / n;
        let sd = (roll.adv.iter().map(|x| (x - m).powi(2)).sum::<f32>() / n).sqrt();
        for x in roll.adv.iter_mut() {
            *x = (*x - m) / (sd + 1e-8);
        }
        Ok(roll)
    }

    fn optimise(&mut self, roll: &Rollout) -> Result<(f64, f64), Error> {
        let n = roll.returns.len();
        if n == 0 {
            return Ok((0.0, 0.0));
        }
        let mut order: Vec<u32> = (0..n as u32).collect();
        let (mut pl_sum, mut vl_sum, mut count) = (0.0f64, 0.0f64, 0usize);
        let mut minibatch = Minibatch::default();
        let mut passes = Passes::default();
        let mut grads = Gradients::zeros(&self.policy, &self.critic);
        let mut candle = match self.cfg.backend {
            Backend::Fused => None,
            Backend::Candle => Some(CandleLoss::new(roll)?),
        };
        for _ in 0..self.cfg.epochs {
            self.noise.shuffle(&mut order);
            for mb in order.chunks(self.cfg.minibatch) {
                let (pl, vl) = match &mut candle {
                    None => {
                        minibatch.gather(roll, mb);
                        fused_gradients(
                            &self.policy,
                            &self.critic,
                            &minibatch,
                            &self.cfg,
                            &mut passes,
                            &mut grads,
                        )
                    }
                    Some(c) => {
                        c.gradients(&self.policy, &self.critic, mb, &self.cfg, &mut grads)?
                    }
                };
                // Global gradient-norm clip.
                let norm = grads.square_norm().sqrt();
                let max = self.cfg.max_grad_norm as f64;
                if norm > max {
                    grads.scale((max / (norm + 1e-6)) as f32);
                }
                self.adam.step(
                    params_mut(&mut self.policy, &mut self.critic),
                    grads.tensors(),
                );
                pl_sum += pl;
                vl_sum += vl;
                count += 1;
            }
        }
        Ok((pl_sum / count as f64, vl_sum / count as f64))
    }
}

/// Every trained tensor, in the order of [`Gradients::tensors`]: the actor's layers (weights,
/// then bias), its log std, the critic's layers.
fn params_mut<'a>(
    policy: &'a mut Policy,
    critic: &'a mut Critic,
) -> impl Iterator<Item = &'a mut [f32]> {
    let layers = |m: &'a mut Mlp| {
        m.layers
            .iter_mut()
            .flat_map(|l| [l.w.as_mut_slice(), l.b.as_mut_slice()])
    };
    layers(&mut policy.actor)
        .chain(std::iter::once(policy.log_std.as_mut_slice()))
        .chain(layers(&mut critic.net))
}

/// The gradient of one minibatch's PPO loss by every trained tensor.
#[derive(Clone, Debug, PartialEq)]
pub struct Gradients {
    pub actor: MlpGrad,
    pub log_std: Vec<f32>,
    pub critic: MlpGrad,
}

impl Gradients {
    pub fn zeros(policy: &Policy, critic: &Critic) -> Gradients {
        Gradients {
            actor: MlpGrad::zeros(&policy.actor),
            log_std: vec![0.0; policy.log_std.len()],
            critic: MlpGrad::zeros(&critic.net),
        }
    }

    fn clear(&mut self) {
        self.actor.clear();
        self.log_std.fill(0.0);
        self.critic.clear();
    }

    fn square_norm(&self) -> f64 {
        self.actor.square_norm()
            + self
                .log_std
                .iter()
                .map(|&g| (g as f64).powi(2))
                .sum::<f64>()
            + self.critic.square_norm()
    }

    fn scale(&mut self, k: f32) {
        self.actor.scale(k);
        self.log_std.iter_mut().for_each(|g| *g *= k);
        self.critic.scale(k);
    }

    /// In [`params_mut`] order.
    pub fn tensors(&self) -> impl Iterator<Item = &[f32]> {
        fn layers(g: &MlpGrad) -> impl Iterator<Item = &[f32]> {
            g.w.iter()
                .zip(&g.b)
                .flat_map(|(w, b)| [w.as_slice(), b.as_slice()])
        }
        layers(&self.actor)
            .chain(std::iter::once(self.log_std.as_slice()))
            .chain(layers(&self.critic))
    }
}

/// One minibatch gathered from a rollout.
#[derive(Default)]
struct Minibatch {
    obs: Vec<f32>,
    /// The critic's rows when it reads the time (the inputs, then t / T); else empty.
    critic_in: Vec<f32>,
    u: Vec<f32>,
    old_logp: Vec<f32>,
    adv: Vec<f32>,
    ret: Vec<f32>,
    rows: usize,
}

/// The hand-written passes' scratch, kept across minibatches.
#[derive(Default)]
struct Passes {
    actor_tape: Tape,
    critic_tape: Tape,
    d_mean: Vec<f32>,
    d_value: Vec<f32>,
}

impl Minibatch {
    fn gather(&mut self, roll: &Rollout, mb: &[u32]) {
        let (d, a) = (roll.dim, ACTION_DIM);
        self.rows = mb.len();
        for v in [
            &mut self.obs,
            &mut self.critic_in,
            &mut self.u,
            &mut self.old_logp,
            &mut self.adv,
            &mut self.ret,
        ] {
            v.clear();
        }
        for &i in mb {
            let i = i as usize;
            let o = &roll.obs[i * d..(i + 1) * d];
            self.obs.extend_from_slice(o);
            if !roll.time.is_empty() {
                self.critic_in.extend_from_slice(o);
                self.critic_in.push(roll.time[i]);
            }
            self.u.extend_from_slice(&roll.u[i * a..(i + 1) * a]);
            self.old_logp.push(roll.logp[i]);
            self.adv.push(roll.adv[i]);
            self.ret.push(roll.returns[i]);
        }
    }
}

/// The clipped surrogate plus `value_coef` times the value loss on minibatch `mb`, its
/// gradients written to `grads` by the hand-written passes; returns (policy loss, value loss).
fn fused_gradients(
    policy: &Policy,
    critic: &Critic,
    mb: &Minibatch,
    cfg: &PpoConfig,
    w: &mut Passes,
    grads: &mut Gradients,
) -> (f64, f64) {
    let rows = mb.rows;
    let a = ACTION_DIM;
    let inv = 1.0 / rows as f32;
    let half_log_tau = 0.5 * std::f32::consts::TAU.ln();
    grads.clear();
    backprop::forward(&policy.actor, &mb.obs, rows, &mut w.actor_tape);
    let inv_std: Vec<f32> = policy.log_std.iter().map(|l| (-l).exp()).collect();
    w.d_mean.clear();
    w.d_mean.resize(rows * a, 0.0);
    let clip = cfg.clip;
    let mut pl = 0.0f64;
    let mean = w.actor_tape.output();
    for r in 0..rows {
        let mut lp = 0.0f32;
        let mut z = [0.0f32; ACTION_DIM];
        for c in 0..a {
            z[c] = (mb.u[r * a + c] - mean[r * a + c]) * inv_std[c];
            lp += -0.5 * z[c] * z[c] - policy.log_std[c] - half_log_tau;
        }
        let ratio = (lp - mb.old_logp[r]).exp();
        let adv = mb.adv[r];
        let s1 = ratio * adv;
        let s2 = ratio.clamp(1.0 - clip, 1.0 + clip) * adv;
        pl += s1.min(s2) as f64;
        // d(-min(s1, s2)) / d lp: the unclipped branch's, unless the clipped one is lower and
        // the clamp holds the ratio at a bound (a zero derivative).
        let inside = (1.0 - clip..=1.0 + clip).contains(&ratio);
        let g_lp = if s1 <= s2 || inside {
            -ratio * adv * inv
        } else {
            0.0
        };
        for c in 0..a {
            w.d_mean[r * a + c] = g_lp * z[c] * inv_std[c];
            grads.log_std[c] += g_lp * (z[c] * z[c] - 1.0);
        }
    }
    let critic_in = if critic.time_input {
        &mb.critic_in
    } else {
        &mb.obs
    };
    backprop::forward(&critic.net, critic_in, rows, &mut w.critic_tape);
    let mut vl = 0.0f64;
    w.d_value.clear();
    for (&v, &ret) in w.critic_tape.output().iter().zip(&mb.ret) {
        let e = v - ret;
        vl += (e * e) as f64;
        w.d_value.push(cfg.value_coef * 2.0 * e * inv);
    }
    backprop::backward(
        &policy.actor,
        &w.actor_tape,
        &mut w.d_mean,
        &mut grads.actor,
    );
    backprop::backward(
        &critic.net,
        &w.critic_tape,
        &mut w.d_value,
        &mut grads.critic,
    );
    (-pl / rows as f64, vl / rows as f64)
}

/// The same loss through candle's autograd: [`Backend::Candle`], the reference.
struct CandleLoss {
    obs: Tensor,
    time: Option<Tensor>,
    u: Tensor,
    old_logp: Tensor,
    adv: Tensor,
    ret: Tensor,
}

impl CandleLoss {
    fn new(roll: &Rollout) -> Result<CandleLoss, Error> {
        let dev = &Device::Cpu;
        let n = roll.returns.len();
        Ok(CandleLoss {
            obs: Tensor::from_slice(&roll.obs, (n, roll.dim), dev)?,
            time: if roll.time.is_empty() {
                None
            } else {
                Some(Tensor::from_slice(&roll.time, (n, 1), dev)?)
            },
            u: Tensor::from_slice(&roll.u, (n, ACTION_DIM), dev)?,
            old_logp: Tensor::from_slice(&roll.logp, n, dev)?,
            adv: Tensor::from_slice(&roll.adv, n, dev)?,
            ret: Tensor::from_slice(&roll.returns, n, dev)?,
        })
    }

    fn gradients(
        &mut self,
        policy: &Policy,
        critic: &Critic,
        mb: &[u32],
        cfg: &PpoConfig,
        grads: &mut Gradients,
    ) -> Result<(f64, f64), Error> {
        let dev = &Device::Cpu;
        let actor = TrainableMlp::from_mlp(&policy.actor, dev)?;
        let critic_net = TrainableMlp::from_mlp(&critic.net, dev)?;
        let log_std_var = Var::from_tensor(&Tensor::from_slice(
            &policy.log_std,
            policy.log_std.len(),
            dev,
        )?)?;
        let half_log_tau = 0.5 * std::f64::consts::TAU.ln();
        let ix = Tensor::from_slice(mb, mb.len(), dev)?;
        let o = self.obs.index_select(&ix, 0)?;
        let uu = self.u.index_select(&ix, 0)?;
        let olp = self.old_logp.index_select(&ix, 0)?;
        let ad = self.adv.index_select(&ix, 0)?;
        let rt = self.ret.index_select(&ix, 0)?;
        let mean = actor.forward(&o)?;
        let log_std = log_std_var.as_tensor().unsqueeze(0)?;
        let z = uu.sub(&mean)?.broadcast_mul(&log_std.neg()?.exp()?)?;
        let lp = (z.sqr()? * -0.5)?
            .broadcast_sub(&log_std)?
            .affine(1.0, -half_log_tau)?
            .sum(D::Minus1)?;
        let ratio = lp.sub(&olp)?.exp()?;
        let clip = cfg.clip as f64;
        let s1 = ratio.mul(&ad)?;
        let s2 = ratio.clamp(1.0 - clip, 1.0 + clip)?.mul(&ad)?;
        let policy_loss = s1.minimum(&s2)?.mean_all()?.neg()?;
        let v = match &self.time {
            Some(time) => {
                let co = Tensor::cat(&[&o, &time.index_select(&ix, 0)?], 1)?;
                critic_net.forward(&co)?
            }
            None => critic_net.forward(&o)?,
        }
        .squeeze(1)?;
        let value_loss = v.sub(&rt)?.sqr()?.mean_all()?;
        let loss = (&policy_loss + (&value_loss * cfg.value_coef as f64)?)?;
        let store = loss.backward()?;
        let read = |var: &Var, out: &mut Vec<f32>| -> Result<(), Error> {
            *out = match store.get(var) {
                Some(g) => g.flatten_all()?.to_vec1()?,
                None => vec![0.0; out.len()],
            };
            Ok(())
        };
        for (net, g) in [(&actor, &mut grads.actor), (&critic_net, &mut grads.critic)] {
            for l in 0..net.ws.len() {
                read(&net.ws[l], &mut g.w[l])?;
                read(&net.bs[l], &mut g.b[l])?;
            }
        }
        read(&log_std_var, &mut grads.log_std)?;
        Ok((
            policy_loss.to_scalar::<f32>()? as f64,
            value_loss.to_scalar::<f32>()? as f64,
        ))
    }
}

/// Per-step, per-row rollout arrays, step-major (`k = t * rows + r`).
pub struct Trajectories<'a> {
    pub reward: &'a [f32],
    pub value: &'a [f32],
    /// The row acted on this step (it was active).
    pub valid: &'a [bool],
    /// The row's trajectory ends after this step (the episode's last step, or it ran dry).
    pub done: &'a [bool],
    pub rows: usize,
}

/// Generalised advantage estimates over each row's trajectory: delta_t = r_t + gamma V_(t+1)
/// - V_t (no bootstrap past `done`), A_t = delta_t + gamma lambda A_(t+1); 0 where not valid.
pub fn gae(tr: &Trajectories<'_>, gamma: f32, lambda: f32) -> Vec<f32> {
    let rows = tr.rows;
    let n = tr.reward.len();
    assert!(
        tr.value.len() == n && tr.valid.len() == n && tr.done.len() == n && n % rows.max(1) == 0,
        "trajectory arrays of unequal length"
    );
    let steps = n / rows.max(1);
    let mut adv = vec![0.0f32; n];
    for r in 0..rows {
        let mut running = 0.0f32;
        for t in (0..steps).rev() {
            let k = t * rows + r;
            if !tr.valid[k] {
                running = 0.0;
                continue;
            }
            let next_v = if tr.done[k] { 0.0 } else { tr.value[k + rows] };
            let delta = tr.reward[k] + gamma * next_v - tr.value[k];
            running = delta
                + if tr.done[k] {
                    0.0
                } else {
                    gamma * lambda * running
                };
            adv[k] = running;
        }
    }
    adv
}

struct Rollout {
    obs: Vec<f32>,
    /// The network input of each sample's t / T, for a critic that reads the time; else empty.
    time: Vec<f32>,
    u: Vec<f32>,
    logp: Vec<f32>,
    adv: Vec<f32>,
    returns: Vec<f32>,
    dim: usize,
    mean_reward_per_step: f64,
}

/// Mean reward (`reward`) per agent and step of `policy` on its island, with deterministic
/// actions, over `episodes` episodes from `seed`: the island's "agent reward" of a policy.
pub fn evaluate_dense(
    scenario: &Scenario,
    policy: &Policy,
    episodes: usize,
    seed: u64,
) -> Result<f64, Error> {
    evaluate_reward(scenario, policy, RewardKind::Dense, episodes, seed)
}

pub fn evaluate_reward(
    scenario: &Scenario,
    policy: &Policy,
    reward: RewardKind,
    episodes: usize,
    seed: u64,
) -> Result<f64, Error> {
    let s = policy.spec.species;
    let (mut batch, _) = island_batch(scenario, s, policy.spec.slot_input, reward, episodes, None)?;
    let mut out = batch.new_output();
    let mut actions = batch.new_actions();
    let seeds: Vec<u64> = (0..episodes as u64).map(|i| seed + i).collect();
    batch.reset(&seeds, &mut out)?;
    let mut scratch = Scratch::default();
    let rows = batch.agent_count(s);
    let mut sum = 0.0f64;
    while !batch.is_done() {
        policy.act_all(&batch, &out, &mut actions[s], &mut scratch);
        for r in 0..rows {
            if !batch.agents(s).active[r] {
                actions[s][r * ACTION_DIM..(r + 1) * ACTION_DIM].fill(0.0);
            }
        }
        batch.step(&actions, &mut out);
        sum += out.reward[s].iter().map(|&r| r as f64).sum::<f64>();
    }
    Ok(sum / (rows * batch.scenario().steps as usize) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hand-written gradients equal candle's autograd of the same loss, tensor by tensor,
    /// for a rover (dense inputs), a drone (the sparse camera) and a critic that reads the
    /// time, on a rollout's minibatch after some training has moved the ratios off 1 (so that
    /// clipped samples occur).
    #[test]
    fn fused_gradients_equal_candles() {
        let scenario = Scenario::load("loose").unwrap();
        for (species, critic_time) in [
            (Species::Rover, false),
            (Species::Drone, false),
            (Species::Comms, true),
        ] {
            let cfg = PpoConfig {
                envs: 1,
                critic_time,
                lr: 3e-3,
                ..PpoConfig::default()
            };
            let mut ppo = PpoTrainer::new(&scenario, species, cfg.clone(), 11).unwrap();
            let roll = ppo.rollout().unwrap();
            ppo.optimise(&roll).unwrap();
            let mb: Vec<u32> = (0..roll.returns.len() as u32).step_by(3).collect();
            let mut fused = Gradients::zeros(&ppo.policy, &ppo.critic);
            let mut candle = fused.clone();
            let mut minibatch = Minibatch::default();
            minibatch.gather(&roll, &mb);
            let (pl, vl) = fused_gradients(
                &ppo.policy,
                &ppo.critic,
                &minibatch,
                &cfg,
                &mut Passes::default(),
                &mut fused,
            );
            let (cpl, cvl) = CandleLoss::new(&roll)
                .unwrap()
                .gradients(&ppo.policy, &ppo.critic, &mb, &cfg, &mut candle)
                .unwrap();
            assert!(
                (pl - cpl).abs() < 1e-5 * (1.0 + cpl.abs()),
                "{species:?}: {pl} {cpl}"
            );
            assert!(
                (vl - cvl).abs() < 1e-5 * (1.0 + cvl.abs()),
                "{species:?}: {vl} {cvl}"
            );
            let mut tensors = 0;
            for (k, (f, c)) in fused.tensors().zip(candle.tensors()).enumerate() {
                assert_eq!(f.len(), c.len());
                let norm = c.iter().map(|x| x * x).sum::<f32>().sqrt();
                let diff = f
                    .iter()
                    .zip(c)
                    .map(|(a, b)| (a - b).powi(2))
                    .sum::<f32>()
                    .sqrt();
                assert!(
                    diff <= 1e-4 * norm + 1e-7,
                    "{species:?} tensor {k}: |fused - candle| {diff}, |candle| {norm}"
                );
                tensors += 1;
            }
            assert_eq!(tensors, 2 * 3 + 1 + 2 * 3, "{species:?}");
            assert!(fused.square_norm() > 0.0);
        }
    }

    /// By hand, gamma 0.9, lambda 0.5. Row 0 plays three steps: deltas 1.7 (last, no
    /// bootstrap), 0 + 0.9 x 0.3 - 0.4 = -0.13 and 1 + 0.9 x 0.4 - 0.5 = 0.86, so A = 1.7,
    /// -0.13 + 0.45 x 1.7 = 0.635 and 0.86 + 0.45 x 0.635 = 1.14575. Row 1 runs dry after its
    /// first step: A = 3 - 1 = 2, then nothing (its later values, 9, are never read).
    #[test]
    fn gae_by_hand() {
        let adv = gae(
            &Trajectories {
                reward: &[1.0, 3.0, 0.0, 0.0, 2.0, 0.0],
                value: &[0.5, 1.0, 0.4, 9.0, 0.3, 9.0],
                valid: &[true, true, true, false, true, false],
                done: &[false, true, false, false, true, false],
                rows: 2,
            },
            0.9,
            0.5,
        );
        let want = [1.14575, 2.0, 0.635, 0.0, 1.7, 0.0];
        for (a, w) in adv.iter().zip(want) {
            assert!((a - w).abs() < 1e-6, "{adv:?}");
        }
    }
}
