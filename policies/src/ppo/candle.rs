//! The same loss through candle's autograd: [`Backend::Candle`](super::Backend::Candle), the
//! reference the fused gradients are tested against (`update::tests`). Slower at the islands'
//! sizes (an allocation and a dispatch per tensor operation), and the only part of PPO on
//! candle.

use super::rollout::Rollout;
use super::update::Gradients;
use super::{NoiseSpace, PpoConfig, SquashGradient};
use crate::Error;
use crate::candle_net::TrainableMlp;
use crate::policy::{Critic, Policy};
use candle_core::{D, Device, Tensor, Var};
use env_sim::ACTION_DIM;

/// The PPO loss of a rollout's minibatches as candle tensors.
pub(super) struct CandleLoss {
    obs: Tensor,
    time: Option<Tensor>,
    u: Tensor,
    old_logp: Tensor,
    adv: Tensor,
    ret: Tensor,
}

impl CandleLoss {
    pub(super) fn new(roll: &Rollout) -> Result<CandleLoss, Error> {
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

    pub(super) fn gradients(
        &mut self,
        policy: &Policy,
        critic: &Critic,
        mb: &[u32],
        cfg: &PpoConfig,
        anchor: [f32; ACTION_DIM],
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
        let centre = match cfg.noise {
            NoiseSpace::PreSquash => mean.clone(),
            NoiseSpace::Action => match cfg.squash_gradient {
                SquashGradient::Tanh => mean.tanh()?,
                // tanh(m) forward, m's gradient backward: m + (tanh(m) - m), the bracket
                // detached from the graph.
                SquashGradient::Straight => (&mean + (mean.tanh()? - &mean)?.detach())?,
            },
        };
        let z = uu.sub(&centre)?.broadcast_mul(&log_std.neg()?.exp()?)?;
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
        let mut loss = (&policy_loss + (&value_loss * cfg.value_coef as f64)?)?;
        if cfg.mean_penalty > 0.0 {
            let anchor = Tensor::from_slice(&anchor, (1, ACTION_DIM), dev)?;
            let penalty = mean
                .broadcast_sub(&anchor)?
                .sqr()?
                .sum(D::Minus1)?
                .mean_all()?;
            loss = (&loss + (&penalty * cfg.mean_penalty as f64)?)?;
        }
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
