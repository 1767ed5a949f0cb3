//! The update: GAE ([`gae`]), then epochs of shuffled minibatches, each one's clipped surrogate
//! and value loss differentiated by the hand-written passes of [`crate::backprop`] (the fused
//! path, [`fused_gradients`]) or by candle (`super::candle`), the global gradient-norm clip and
//! one Adam step over every trained tensor ([`Gradients`], [`params_mut`]).

use super::candle::CandleLoss;
use super::rollout::Rollout;
use super::{Backend, NoiseSpace, PpoConfig, PpoTrainer, SquashGradient};
use crate::Error;
use crate::backprop::{self, MlpGrad, Tape};
use crate::mlp::Mlp;
use crate::policy::{Critic, Policy};
use env_sim::ACTION_DIM;

impl PpoTrainer {
    pub(super) fn optimise(&mut self, roll: &Rollout) -> Result<(f64, f64), Error> {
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
                            self.mean_anchor,
                            &mut passes,
                            &mut grads,
                        )
                    }
                    Some(c) => c.gradients(
                        &self.policy,
                        &self.critic,
                        mb,
                        &self.cfg,
                        self.mean_anchor,
                        &mut grads,
                    )?,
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
                self.policy.cap_log_std(self.cfg.max_log_std);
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

    /// In the order of `params_mut` (every trained tensor).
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
    anchor: [f32; ACTION_DIM],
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
    let on_action = cfg.noise == NoiseSpace::Action;
    let straight = cfg.squash_gradient == SquashGradient::Straight;
    for r in 0..rows {
        let mut lp = 0.0f32;
        let mut z = [0.0f32; ACTION_DIM];
        // The Gaussian's centre, and its slope in the network's output m: m itself, or under
        // `noise = "action"` tanh(m), whose slope 1 - tanh(m)^2 the gradient passes through
        // (taken as 1 under `squash_gradient = "straight"`).
        let mut slope = [1.0f32; ACTION_DIM];
        for c in 0..a {
            let m = mean[r * a + c];
            let centre = if on_action {
                let t = crate::mlp::tanh(m);
                slope[c] = if straight { 1.0 } else { 1.0 - t * t };
                t
            } else {
                m
            };
            z[c] = (mb.u[r * a + c] - centre) * inv_std[c];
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
        let k = 2.0 * cfg.mean_penalty * inv;
        for c in 0..a {
            w.d_mean[r * a + c] =
                g_lp * z[c] * inv_std[c] * slope[c] + k * (mean[r * a + c] - anchor[c]);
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

#[cfg(test)]
mod tests {
    use super::*;
    use env_sim::{Scenario, Species};

    /// The hand-written gradients equal candle's autograd of the same loss, tensor by tensor,
    /// for a rover (dense inputs), a drone (the sparse camera) and a critic that reads the
    /// time, with the noise before the squash and on the action, on a rollout's minibatch
    /// after some training has moved the ratios off 1 (so that clipped samples occur).
    #[test]
    fn fused_gradients_equal_candles() {
        let scenario = Scenario::load("loose").unwrap();
        let (tanh, straight) = (SquashGradient::Tanh, SquashGradient::Straight);
        for (species, critic_time, noise, squash_gradient) in [
            (Species::Rover, false, NoiseSpace::PreSquash, tanh),
            (Species::Drone, false, NoiseSpace::PreSquash, tanh),
            (Species::Comms, true, NoiseSpace::PreSquash, tanh),
            // The noise on the action: the centre tanh(m), its slope in the chain.
            (Species::Rover, false, NoiseSpace::Action, tanh),
            (Species::Comms, true, NoiseSpace::Action, tanh),
            // The slope taken as 1 (candle: m + (tanh(m) - m) detached).
            (Species::Rover, false, NoiseSpace::Action, straight),
            (Species::Comms, true, NoiseSpace::Action, straight),
        ] {
            let cfg = PpoConfig {
                envs: 1,
                critic_time,
                lr: 3e-3,
                // The comms cases also carry the mean penalty, anchored off 0, in both passes.
                mean_penalty: if critic_time { 0.5 } else { 0.0 },
                noise,
                squash_gradient,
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
            // The penalty's anchor off 0 on every component, so both passes must subtract it.
            let anchor = [0.3, -0.2, -0.75];
            let (pl, vl) = fused_gradients(
                &ppo.policy,
                &ppo.critic,
                &minibatch,
                &cfg,
                anchor,
                &mut Passes::default(),
                &mut fused,
            );
            let (cpl, cvl) = CandleLoss::new(&roll)
                .unwrap()
                .gradients(&ppo.policy, &ppo.critic, &mb, &cfg, anchor, &mut candle)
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

    /// A rover's trainer on `loose` (seed 5, one environment copy) under the mean penalty
    /// `mean_penalty`, and its config.
    fn rover_trainer(mean_penalty: f32) -> (PpoConfig, PpoTrainer) {
        let scenario = Scenario::load("loose").unwrap();
        let cfg = PpoConfig {
            envs: 1,
            mean_penalty,
            ..PpoConfig::default()
        };
        let ppo = PpoTrainer::new(&scenario, Species::Rover, cfg.clone(), 5).unwrap();
        (cfg, ppo)
    }

    /// The fused passes' gradient of the loss on `minibatch` with respect to the action head's
    /// biases, one per action component.
    fn head_bias_gradient(
        ppo: &PpoTrainer,
        minibatch: &Minibatch,
        cfg: &PpoConfig,
        anchor: [f32; ACTION_DIM],
    ) -> Vec<f32> {
        let mut grads = Gradients::zeros(&ppo.policy, &ppo.critic);
        fused_gradients(
            &ppo.policy,
            &ppo.critic,
            minibatch,
            cfg,
            anchor,
            &mut Passes::default(),
            &mut grads,
        );
        grads.actor.b.last().unwrap().clone()
    }

    /// A rover whose move outputs sit deep in the squash's tail (head biases 6, the move
    /// columns' weights 0: m = 6 on every row): the exact gradient reaches each move's bias
    /// scaled by tanh's slope there, 1 - tanh(6)^2 = 2.46e-5; the straight-through one
    /// unscaled. The radius output is the same under both.
    #[test]
    fn straight_through_gradient_reaches_a_saturated_move() {
        let (cfg, mut ppo) = rover_trainer(0.0);
        let head = ppo.policy.actor.layers.len() - 1;
        let layer = &mut ppo.policy.actor.layers[head];
        for o in 0..2 {
            layer.b[o] = 6.0;
            for i in 0..layer.inputs {
                layer.w[i * layer.outputs + o] = 0.0;
            }
        }
        let roll = ppo.rollout().unwrap();
        let mb: Vec<u32> = (0..roll.returns.len() as u32).collect();
        let mut minibatch = Minibatch::default();
        minibatch.gather(&roll, &mb);
        let grads = |squash_gradient| {
            let cfg = PpoConfig {
                squash_gradient,
                ..cfg.clone()
            };
            head_bias_gradient(&ppo, &minibatch, &cfg, [0.0; ACTION_DIM])
        };
        let (exact, st) = (grads(SquashGradient::Tanh), grads(SquashGradient::Straight));
        let t = 6.0f32.tanh();
        let slope = 1.0 - t * t;
        for c in 0..2 {
            assert!(st[c].abs() > 1e-3, "move {c}: {}", st[c]);
            let ratio = exact[c] / st[c];
            assert!(
                (ratio / slope - 1.0).abs() < 1e-3,
                "move {c}: exact / straight {ratio}, slope {slope}"
            );
        }
        let r = (exact[2] - st[2]).abs();
        assert!(
            r <= 1e-6 * exact[2].abs().max(1e-6),
            "radius: {} {}",
            exact[2],
            st[2]
        );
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

    /// With every advantage 0 the policy term has no gradient, so the actor's output biases
    /// carry the mean penalty's alone: 2 w (mean over rows of mean - anchor) on each component,
    /// by hand from the forward pass's means. It vanishes with the anchor at the rows' mean.
    #[test]
    fn the_mean_penalty_pulls_to_its_anchor() {
        let (cfg, mut ppo) = rover_trainer(0.5);
        let roll = ppo.rollout().unwrap();
        let mb: Vec<u32> = (0..64).collect();
        let mut minibatch = Minibatch::default();
        minibatch.gather(&roll, &mb);
        minibatch.adv.fill(0.0);
        let mut means = [0.0f32; ACTION_DIM];
        {
            let mut tape = Tape::default();
            backprop::forward(&ppo.policy.actor, &minibatch.obs, 64, &mut tape);
            for row in tape.output().chunks_exact(ACTION_DIM) {
                for c in 0..ACTION_DIM {
                    means[c] += row[c] / 64.0;
                }
            }
        }
        for anchor in [[0.0; ACTION_DIM], [1.0, -0.5, -1.55], means] {
            let bias = head_bias_gradient(&ppo, &minibatch, &cfg, anchor);
            for c in 0..ACTION_DIM {
                let want = 2.0 * 0.5 * (means[c] - anchor[c]);
                assert!((bias[c] - want).abs() < 1e-5, "{c}: {} {want}", bias[c]);
            }
        }
    }
}
