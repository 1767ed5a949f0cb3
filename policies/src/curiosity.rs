//! The intrinsic curiosity module (Pathak et al., 2017), the ICM baseline's exploration bonus.
//!
//! An encoder phi maps an observation (as the networks see it) to features; an inverse model
//! predicts the action from (phi(s), phi(s')) and trains phi, so that the features keep what the
//! agent's actions change; a forward model predicts phi(s') from (phi(s), a). A transition's
//! intrinsic reward is eta * 0.5 * ||f(phi(s), a) - phi(s')||^2: the agent is paid for going
//! where its forward model is still wrong. The action is the pre-squash sample, so the inverse
//! model is a regression on continuous actions.

use crate::candle_net::TrainableMlp;
use crate::mlp::Mlp;
use crate::noise::Noise;
use candle_core::{D, Device, Result, Tensor, Var};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use env_sim::ACTION_DIM;
use serde::{Deserialize, Serialize};

/// Width of the features phi.
pub const FEATURES: usize = 32;
const HIDDEN: usize = 64;
/// Weight of the forward loss against the inverse loss (Pathak et al.'s beta).
const BETA: f64 = 0.2;
const LR: f64 = 1e-3;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Curiosity {
    pub encoder: Mlp,
    pub forward: Mlp,
    pub inverse: Mlp,
}

struct Vars {
    encoder: TrainableMlp,
    forward: TrainableMlp,
    inverse: TrainableMlp,
}

impl Curiosity {
    pub fn new(obs_dim: usize, noise: &mut Noise) -> Curiosity {
        Curiosity {
            encoder: Mlp::new(&[obs_dim, HIDDEN, FEATURES], 1.0, noise),
            forward: Mlp::new(&[FEATURES + ACTION_DIM, HIDDEN, FEATURES], 1.0, noise),
            inverse: Mlp::new(&[2 * FEATURES, HIDDEN, ACTION_DIM], 1.0, noise),
        }
    }

    fn vars(&self, dev: &Device) -> Result<Vars> {
        Ok(Vars {
            encoder: TrainableMlp::from_mlp(&self.encoder, dev)?,
            forward: TrainableMlp::from_mlp(&self.forward, dev)?,
            inverse: TrainableMlp::from_mlp(&self.inverse, dev)?,
        })
    }

    /// The forward model's error per transition, 0.5 ||f(phi(s), a) - phi(s')||^2, and the
    /// inverse model's, as tensors of `n` rows.
    fn errors(v: &Vars, s: &Tensor, a: &Tensor, next: &Tensor) -> Result<(Tensor, Tensor)> {
        let phi = v.encoder.forward(s)?;
        let phi_next = v.encoder.forward(next)?;
        // The forward model learns to predict the features; it does not shape them (its
        // error would be easiest to cut by collapsing phi).
        let predicted = v.forward.forward(&Tensor::cat(&[&phi.detach(), a], 1)?)?;
        let fwd = ((predicted - phi_next.detach())?.sqr()?.sum(D::Minus1)? * 0.5)?;
        let guess = v.inverse.forward(&Tensor::cat(&[&phi, &phi_next], 1)?)?;
        let inv = (guess - a)?.sqr()?.sum(D::Minus1)?;
        Ok((fwd, inv))
    }

    /// Intrinsic rewards of `n` transitions (`s`, `a`, `next` row-major: observations as the
    /// networks see them, pre-squash actions), scaled by `eta`, measured before this call's
    /// training; then one epoch of minibatches on them.
    #[allow(clippy::too_many_arguments)]
    pub fn reward_and_train(
        &mut self,
        s: &[f32],
        a: &[f32],
        next: &[f32],
        dim: usize,
        eta: f32,
        minibatch: usize,
        noise: &mut Noise,
    ) -> Result<Vec<f32>> {
        let n = a.len() / ACTION_DIM;
        if n == 0 {
            return Ok(Vec::new());
        }
        let dev = Device::Cpu;
        let v = self.vars(&dev)?;
        let s = Tensor::from_slice(s, (n, dim), &dev)?;
        let a = Tensor::from_slice(a, (n, ACTION_DIM), &dev)?;
        let next = Tensor::from_slice(next, (n, dim), &dev)?;
        let (fwd, _) = Self::errors(&v, &s, &a, &next)?;
        let reward: Vec<f32> = (fwd * eta as f64)?.to_vec1()?;
        let vars: Vec<Var> = [&v.encoder, &v.forward, &v.inverse]
            .iter()
            .flat_map(|m| m.vars())
            .collect();
        let mut opt = AdamW::new(
            vars,
            ParamsAdamW {
                lr: LR,
                weight_decay: 0.0,
                ..Default::default()
            },
        )?;
        let mut order: Vec<u32> = (0..n as u32).collect();
        noise.shuffle(&mut order);
        for mb in order.chunks(minibatch.max(1)) {
            let ix = Tensor::from_slice(mb, mb.len(), &dev)?;
            let (fwd, inv) = Self::errors(
                &v,
                &s.index_select(&ix, 0)?,
                &a.index_select(&ix, 0)?,
                &next.index_select(&ix, 0)?,
            )?;
            let loss = ((fwd.mean_all()? * BETA)? + (inv.mean_all()? * (1.0 - BETA))?)?;
            opt.backward_step(&loss)?;
        }
        v.encoder.write_back(&mut self.encoder)?;
        v.forward.write_back(&mut self.forward)?;
        v.inverse.write_back(&mut self.inverse)?;
        Ok(reward)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same transitions shown again and again: the forward model learns them, so the
    /// curiosity they earn falls; a transition never seen keeps earning more.
    #[test]
    fn curiosity_falls_on_what_the_model_has_learnt() {
        let mut noise = Noise::new(3);
        let dim = 6;
        let n = 64;
        let mut draw = || -> Vec<f32> { (0..n * dim).map(|_| noise.uniform() as f32).collect() };
        let s = draw();
        let next = draw();
        let fresh_next = draw();
        let mut noise = Noise::new(4);
        let a: Vec<f32> = (0..n * ACTION_DIM).map(|_| noise.normal()).collect();
        let mut icm = Curiosity::new(dim, &mut noise);
        let first = icm
            .reward_and_train(&s, &a, &next, dim, 1.0, 16, &mut noise)
            .unwrap();
        let mut last = first.clone();
        for _ in 0..60 {
            last = icm
                .reward_and_train(&s, &a, &next, dim, 1.0, 16, &mut noise)
                .unwrap();
        }
        let mean = |x: &[f32]| x.iter().sum::<f32>() / x.len() as f32;
        assert!(first.iter().all(|r| r.is_finite() && *r >= 0.0));
        assert!(
            mean(&last) < 0.5 * mean(&first),
            "{} -> {}",
            mean(&first),
            mean(&last)
        );
        let mut probe = icm.clone();
        let unseen = probe
            .reward_and_train(&s, &a, &fresh_next, dim, 1.0, 16, &mut noise)
            .unwrap();
        assert!(
            mean(&unseen) > mean(&last),
            "{} vs {}",
            mean(&unseen),
            mean(&last)
        );
        // eta scales the reward and nothing else.
        let mut a1 = icm.clone();
        let mut a2 = icm.clone();
        let r1 = a1
            .reward_and_train(&s, &a, &next, dim, 1.0, 16, &mut Noise::new(9))
            .unwrap();
        let r2 = a2
            .reward_and_train(&s, &a, &next, dim, 0.01, 16, &mut Noise::new(9))
            .unwrap();
        for (x, y) in r1.iter().zip(&r2) {
            assert!((x * 0.01 - y).abs() <= 1e-6 * x.abs().max(1.0), "{x} {y}");
        }
    }
}
