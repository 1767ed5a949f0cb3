//! The rollout: `envs` episodes of the island world played by the policy (every live row of a
//! step through the actor and the critic at once, Gaussian samples drawn row by row in agent
//! order), the partners acting beside it, the optional curiosity bonus and reward scaling, then
//! GAE's advantages ([`super::gae`]), normalised over the rollout, and the returns: a
//! [`Rollout`], the optimisation's input.

use super::update::{Trajectories, gae};
use super::{NoiseSpace, PpoTrainer};
use crate::Error;
use crate::memory::AgentMemory;
use crate::policy::SlotIndex;
use env_sim::ACTION_DIM;

impl PpoTrainer {
    pub(super) fn rollout(&mut self) -> Result<Rollout, Error> {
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

        // Per step and row: transformed obs, the noise's sample (pre-squash, or in the squash's
        // units under `noise = "action"`), log-prob, value, reward, valid.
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
        // Each row's own memory, for a policy that reads one; it records the sampled action, the
        // one the agent sent.
        let mut memory = vec![AgentMemory::default(); rows];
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
                if !self.trained[r] {
                    // A partner's row in a respond island: its policy acts below.
                    continue;
                }
                if self.batch.agents(s).active[r] {
                    live.push(r);
                    self.policy.spec.push_input(
                        &out.obs[s][r * obs_dim..(r + 1) * obs_dim],
                        SlotIndex::of_row(&self.batch, s, r),
                        t as u32,
                        &mut memory[r],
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
                let action = &mut actions[s][r * a..(r + 1) * a];
                match self.cfg.noise {
                    NoiseSpace::PreSquash => {
                        for c in 0..a {
                            u[c] = mean[c] + std[c] * self.noise.normal();
                        }
                        logp[k] = self.policy.log_prob(mean, u);
                        self.policy.squash(u, action);
                    }
                    NoiseSpace::Action => {
                        let mut centre = [0.0f32; ACTION_DIM];
                        for c in 0..a {
                            centre[c] = crate::mlp::tanh(mean[c]);
                            u[c] = centre[c] + std[c] * self.noise.normal();
                        }
                        logp[k] = self.policy.log_prob(&centre, u);
                        self.policy.clamp_onto_ranges(u, action);
                    }
                }
                memory[r].record(
                    &self.policy.spec,
                    &out.obs[s][r * obs_dim..(r + 1) * obs_dim],
                    &mut actions[s][r * a..(r + 1) * a],
                );
                valid[k] = true;
            }
            if let Some(p) = &mut self.partners {
                p.act(&self.batch, &out, &mut actions);
            }
            self.batch.step(&actions, &mut out);
            for r in (0..rows).filter(|&r| self.trained[r]) {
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
            mean_reward_per_step: reward_sum
                / (steps * self.trained.iter().filter(|&&t| t).count().max(1)) as f64,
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
}

/// One rollout's samples, valid rows only, in step-major order: what the update trains on.
pub(super) struct Rollout {
    pub(super) obs: Vec<f32>,
    /// The network input of each sample's t / T, for a critic that reads the time; else empty.
    pub(super) time: Vec<f32>,
    pub(super) u: Vec<f32>,
    pub(super) logp: Vec<f32>,
    pub(super) adv: Vec<f32>,
    pub(super) returns: Vec<f32>,
    pub(super) dim: usize,
    pub(super) mean_reward_per_step: f64,
}

#[cfg(test)]
mod tests {
    use crate::{MemoryFeature, NoiseSpace, PpoConfig, PpoTrainer};
    use env_sim::{ACTION_DIM, Scenario, Species};

    /// Under `noise = "action"` every sample is drawn around the squashed mean in the squash's
    /// units: its log-probability is the Gaussian's at tanh(m), m the actor's output on the
    /// sample's own inputs (by hand); (x - tanh(m)) / s over the rollout has mean 0 and
    /// deviation 1; and the agents sent the samples clamped into [-1, 1] (the last action the
    /// next state remembers), some of them beyond it.
    #[test]
    fn an_action_noise_rollout_samples_around_the_squashed_mean() {
        let scenario = Scenario::load("loose").unwrap();
        let cfg = PpoConfig {
            envs: 2,
            memory: vec![MemoryFeature::LastAction],
            noise: NoiseSpace::Action,
            ..PpoConfig::default()
        };
        let mut ppo = PpoTrainer::new(&scenario, Species::Rover, cfg, 7).unwrap();
        // Saturate the radius: its mean at tanh(3), where a pre-squash sample never comes back.
        let last = ppo.policy.actor.layers.len() - 1;
        ppo.policy.actor.layers[last].b[2] = 3.0;
        let roll = ppo.rollout().unwrap();
        let (dim, obs_dim, a) = (roll.dim, ppo.policy.spec.obs_dim, ACTION_DIM);
        let n = roll.logp.len();
        let std: Vec<f32> = ppo.policy.log_std.iter().map(|l| l.exp()).collect();
        let mut tape = crate::backprop::Tape::default();
        crate::backprop::forward(&ppo.policy.actor, &roll.obs, n, &mut tape);
        let means = tape.output();
        let (mut sum, mut sq, mut beyond) = (0.0f64, 0.0f64, 0);
        for k in 0..n {
            let mut lp = 0.0f64;
            for c in 0..a {
                let centre = (means[k * a + c] as f64).tanh();
                let z = (roll.u[k * a + c] as f64 - centre) / std[c] as f64;
                lp += -0.5 * z * z - (std[c] as f64).ln() - 0.5 * std::f64::consts::TAU.ln();
                sum += z;
                sq += z * z;
                beyond += usize::from(roll.u[k * a + c].abs() > 1.0);
            }
            assert!(
                (lp - roll.logp[k] as f64).abs() < 1e-4,
                "sample {k}: {lp} {}",
                roll.logp[k]
            );
        }
        let m = (n * a) as f64;
        assert!((sum / m).abs() < 0.05, "mean z {}", sum / m);
        assert!(
            ((sq / m).sqrt() - 1.0).abs() < 0.05,
            "sd z {}",
            (sq / m).sqrt()
        );
        assert!(
            beyond > n / 10,
            "{beyond} of {} components beyond [-1, 1]",
            n * a
        );
        // A sample beyond [-1, 1] is sent at its range's bound, by hand for a rover's ranges
        // ([-2, 2], [-2, 2], [3, 10]).
        let mut sent = [0.0f32; ACTION_DIM];
        ppo.policy.clamp_onto_ranges(&[-1.5, 0.5, 2.0], &mut sent);
        assert_eq!(sent, [-2.0, 1.0, 10.0]);
        // Every rover lives through the first ten states, so samples run rows within steps
        // there: the next state's last-action inputs are the sample clamped, on [0, 1].
        let rows = ppo.batch.agent_count(Species::Rover);
        let map = ppo.policy.spec.input_map();
        for t in 1..10 {
            for r in 0..rows {
                let (k, prev) = (t * rows + r, (t - 1) * rows + r);
                for c in 0..a {
                    let x = roll.u[prev * a + c].clamp(-1.0, 1.0);
                    let want = map.apply(obs_dim + c, (0.5 * (x + 1.0)).clamp(0.0, 1.0));
                    let got = roll.obs[k * dim + obs_dim + c];
                    assert!(
                        (got - want).abs() < 1e-5,
                        "t {t} row {r} c {c}: {got} {want}"
                    );
                }
            }
        }
    }

    /// A remembering policy's rollout reads, on each state, the action it sampled on the one
    /// before (what the agent sent), not its mean: sample by sample, the last-action inputs
    /// are the previous sample's squashed action on the input map (the noise before the
    /// squash; the test below has it on the action).
    #[test]
    fn a_rollout_remembers_the_sampled_action() {
        let scenario = Scenario::load("loose").unwrap();
        let cfg = PpoConfig {
            envs: 1,
            memory: vec![MemoryFeature::LastAction],
            noise: NoiseSpace::PreSquash,
            ..PpoConfig::default()
        };
        let mut ppo = PpoTrainer::new(&scenario, Species::Rover, cfg, 3).unwrap();
        let roll = ppo.rollout().unwrap();
        let (dim, obs_dim) = (roll.dim, ppo.policy.spec.obs_dim);
        assert_eq!(dim, obs_dim + ACTION_DIM);
        let rows = ppo.batch.agent_count(Species::Rover);
        let map = ppo.policy.spec.input_map();
        let (low, high) = (&ppo.policy.spec.low, &ppo.policy.spec.high);
        // Every rover lives through the first ten states of an episode, so samples run rows
        // within steps there.
        let mut action = [0.0f32; ACTION_DIM];
        for t in 1..10 {
            for r in 0..rows {
                let (k, prev) = (t * rows + r, (t - 1) * rows + r);
                ppo.policy.squash(
                    &roll.u[prev * ACTION_DIM..(prev + 1) * ACTION_DIM],
                    &mut action,
                );
                for c in 0..ACTION_DIM {
                    let v = ((action[c] - low[c]) / (high[c] - low[c])).clamp(0.0, 1.0);
                    let got = roll.obs[k * dim + obs_dim + c];
                    assert_eq!(
                        got.to_bits(),
                        map.apply(obs_dim + c, v).to_bits(),
                        "t {t} row {r}"
                    );
                }
            }
        }
    }
}
