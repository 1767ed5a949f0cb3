//! Weight-space operators of the evolutionary parts (islands' mutation, mainland crossover).

use crate::noise::Noise;
use crate::policy::Policy;
use serde::{Deserialize, Serialize};

/// Gaussian mutation: each weight (and log-std) gets N(0, sigma^2) noise with probability `prob`
/// (docs/LEARNER.md: sigma 0.1, probability 0.1, after MERL).
pub fn mutate(policy: &mut Policy, prob: f32, sigma: f32, noise: &mut Noise) {
    Mutation {
        prob,
        sigma,
        ..Mutation::default()
    }
    .apply(policy, noise);
}

/// Which of a policy's parameters a mutation perturbs, and on what scale ([`Mutation`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MutationScope {
    /// Every weight, bias and log-std, sigma in absolute units (MERL's operator). Its noise
    /// adds up along a lineage: a new network's action head starts near 0.003 (root mean
    /// square) and sigma 0.1 on a tenth of the weights adds 0.03 at every mutation.
    #[default]
    All,
    /// The hidden layers only: the action head and the log-std are left to PPO, so the
    /// pre-squash outputs keep the scale the gradient gave them.
    Hidden,
    /// Every layer, each weight's and bias's noise sigma times the root mean square of its
    /// layer's weights (the log-std's sigma itself): a perturbation of the same relative size
    /// on a head of 0.003 as on a hidden layer of 0.1.
    Relative,
}

/// A Gaussian mutation: each parameter in `scope` gets N(0, s^2) noise with probability
/// `prob`, s = `sigma` (under [`MutationScope::Relative`], `sigma` times its layer's weight
/// scale), after every weight and bias in scope is shrunk by the factor 1 - `decay` (the
/// log-stds never are). With a decay the noise no longer adds up without bound: a weight's
/// mean square settles where the shrink takes off what the noise adds, prob sigma^2 / (2
/// decay) (an Ornstein-Uhlenbeck walk), at a root mean square of 0.2 for prob and sigma 0.1
/// and decay 0.0125. Parameters outside the scope draw nothing from the noise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mutation {
    pub prob: f32,
    pub sigma: f32,
    pub scope: MutationScope,
    pub decay: f32,
}

impl Default for Mutation {
    /// docs/LEARNER.md's: sigma 0.1 on a tenth of every parameter, no decay.
    fn default() -> Self {
        Mutation {
            prob: 0.1,
            sigma: 0.1,
            scope: MutationScope::All,
            decay: 0.0,
        }
    }
}

impl Mutation {
    pub fn apply(&self, policy: &mut Policy, noise: &mut Noise) {
        let (prob, sigma) = (self.prob, self.sigma);
        let keep = 1.0 - self.decay;
        let layers = policy.actor.layers.len();
        for (l, layer) in policy.actor.layers.iter_mut().enumerate() {
            let s = match self.scope {
                MutationScope::All => sigma,
                MutationScope::Hidden if l + 1 == layers => continue,
                MutationScope::Hidden => sigma,
                MutationScope::Relative => {
                    let sq: f64 = layer.w.iter().map(|&w| (w as f64) * (w as f64)).sum();
                    sigma * (sq / layer.w.len().max(1) as f64).sqrt() as f32
                }
            };
            for w in layer.w.iter_mut().chain(layer.b.iter_mut()) {
                if self.decay != 0.0 {
                    *w *= keep;
                }
                if noise.uniform() < prob {
                    *w += s * noise.normal();
                }
            }
        }
        if self.scope != MutationScope::Hidden {
            for w in policy.log_std.iter_mut() {
                if noise.uniform() < prob {
                    *w += sigma * noise.normal();
                }
            }
        }
    }
}

/// A child of two policies of the same species: each output neuron of each layer (its column of
/// weights and its bias) comes whole from one parent or the other, so that the features a neuron
/// computes survive crossover. The log-std comes per component from either parent.
///
/// # Panics
/// If the parents differ in species or shape: only same-species policies cross.
pub fn crossover(a: &Policy, b: &Policy, noise: &mut Noise) -> Policy {
    assert_eq!(
        a.spec, b.spec,
        "crossover needs two policies of the same species and shape"
    );
    let mut child = a.clone();
    for (l, layer) in child.actor.layers.iter_mut().enumerate() {
        let other = &b.actor.layers[l];
        for o in 0..layer.outputs {
            if noise.uniform() < 0.5 {
                layer.b[o] = other.b[o];
                for i in 0..layer.inputs {
                    layer.w[i * layer.outputs + o] = other.w[i * layer.outputs + o];
                }
            }
        }
    }
    for (c, ls) in child.log_std.iter_mut().enumerate() {
        if noise.uniform() < 0.5 {
            *ls = b.log_std[c];
        }
    }
    child
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::{DEFAULT_HIDDEN, PolicySpec};
    use env_sim::{Scenario, Species};

    fn policy(seed: u64) -> Policy {
        let s = Scenario::load("loose").unwrap();
        Policy::new(
            PolicySpec::for_scenario(&s, Species::Rover, &DEFAULT_HIDDEN),
            &mut Noise::new(seed),
        )
    }

    #[test]
    fn mutation_touches_about_prob_of_the_weights() {
        let p = policy(1);
        let mut m = p.clone();
        mutate(&mut m, 0.1, 0.1, &mut Noise::new(2));
        let changed = p
            .actor
            .params()
            .zip(m.actor.params())
            .filter(|(a, b)| a != b)
            .count();
        let n = p.actor.param_count() as f64;
        assert!((changed as f64 / n - 0.1).abs() < 0.02, "{changed} of {n}");
        let mut same = p.clone();
        mutate(&mut same, 0.0, 0.1, &mut Noise::new(2));
        assert_eq!(same, p);
    }

    fn scoped(prob: f32, sigma: f32, scope: MutationScope) -> Mutation {
        Mutation {
            prob,
            sigma,
            scope,
            decay: 0.0,
        }
    }

    /// How many of `a`'s values `b` changed, and the root mean square of the changes.
    fn changes(a: &[f32], b: &[f32]) -> (usize, f64) {
        let d: Vec<f64> = a
            .iter()
            .zip(b)
            .map(|(x, y)| (*y as f64) - (*x as f64))
            .collect();
        let changed = d.iter().filter(|v| **v != 0.0).count();
        let rms = (d.iter().map(|v| v * v).sum::<f64>() / d.len() as f64).sqrt();
        (changed, rms)
    }

    #[test]
    fn mutation_all_is_the_merl_operator_over_every_parameter() {
        // The scoped operator's `all` draws what `mutate` always drew, in the same order.
        let p = policy(1);
        let (mut a, mut b) = (p.clone(), p.clone());
        mutate(&mut a, 0.1, 0.1, &mut Noise::new(7));
        scoped(0.1, 0.1, MutationScope::All).apply(&mut b, &mut Noise::new(7));
        assert_eq!(a, b);
        // With probability 1 every parameter moves, each by sigma on average: the head's
        // 192 weights (64 x 3) change by a root mean square near 0.1, log-stds too.
        let mut m = p.clone();
        scoped(1.0, 0.1, MutationScope::All).apply(&mut m, &mut Noise::new(3));
        let head = p.actor.layers.len() - 1;
        let (n, rms) = changes(&p.actor.layers[head].w, &m.actor.layers[head].w);
        assert_eq!(n, p.actor.layers[head].w.len());
        assert!((rms - 0.1).abs() < 0.015, "{rms}");
        assert!(p.log_std.iter().zip(&m.log_std).all(|(x, y)| x != y));
    }

    #[test]
    fn mutation_hidden_leaves_the_head_and_the_noise_to_ppo() {
        let p = policy(1);
        let mut m = p.clone();
        scoped(1.0, 0.1, MutationScope::Hidden).apply(&mut m, &mut Noise::new(3));
        let head = p.actor.layers.len() - 1;
        assert_eq!(m.actor.layers[head], p.actor.layers[head]);
        assert_eq!(m.log_std, p.log_std);
        for l in 0..head {
            let (n, rms) = changes(&p.actor.layers[l].w, &m.actor.layers[l].w);
            assert_eq!(n, p.actor.layers[l].w.len(), "layer {l}");
            assert!((rms - 0.1).abs() < 0.015, "layer {l}: {rms}");
            let (nb, _) = changes(&p.actor.layers[l].b, &m.actor.layers[l].b);
            assert_eq!(nb, p.actor.layers[l].b.len(), "layer {l}'s biases");
        }
    }

    #[test]
    fn mutation_relative_scales_with_each_layers_weights() {
        // A head of weights all 0.02 and a first layer of all 0.5 (root mean squares 0.02 and
        // 0.5): sigma 0.1 relative moves them by 0.002 and 0.05, the log-stds by 0.1.
        let mut p = policy(1);
        let head = p.actor.layers.len() - 1;
        p.actor.layers[head].w.iter_mut().for_each(|w| *w = 0.02);
        p.actor.layers[0].w.iter_mut().for_each(|w| *w = -0.5);
        let mut m = p.clone();
        scoped(1.0, 0.1, MutationScope::Relative).apply(&mut m, &mut Noise::new(3));
        let (_, rh) = changes(&p.actor.layers[head].w, &m.actor.layers[head].w);
        assert!((rh - 0.002).abs() < 0.0003, "head: {rh}");
        let (_, rb) = changes(&p.actor.layers[head].b, &m.actor.layers[head].b);
        assert!(rb < 0.005, "head biases on the head's scale: {rb}");
        let (_, r0) = changes(&p.actor.layers[0].w, &m.actor.layers[0].w);
        assert!((r0 - 0.05).abs() < 0.005, "first layer: {r0}");
        let (_, rs) = changes(&p.log_std, &m.log_std);
        assert!(rs > 0.02 && rs < 0.3, "log-stds by sigma itself: {rs}");
    }

    #[test]
    fn mutation_decay_bounds_the_walk_where_the_noise_meets_the_shrink() {
        // Without noise a decay of 0.25 takes a quarter off every weight and bias, never the
        // log-stds.
        let p = policy(1);
        let mut m = p.clone();
        let shrink = Mutation {
            prob: 0.0,
            decay: 0.25,
            ..Mutation::default()
        };
        shrink.apply(&mut m, &mut Noise::new(4));
        for (a, b) in p.actor.params().zip(m.actor.params()) {
            assert_eq!(*b, *a * 0.75);
        }
        assert_eq!(m.log_std, p.log_std);
        // prob 1, sigma 0.1, decay 0.02: the stationary mean square 0.01 / (2 x 0.02 - 0.02^2)
        // = 0.2525, a root mean square of 0.5025; without the decay 400 mutations walk to
        // sqrt(400 x 0.01) = 2.
        let rms = |p: &Policy| {
            let v: Vec<f64> = p.actor.params().map(|&x| x as f64).collect();
            (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
        };
        let (mut walk, mut ou) = (p.clone(), p.clone());
        let free = scoped(1.0, 0.1, MutationScope::All);
        let bounded = Mutation {
            decay: 0.02,
            ..free
        };
        let mut noise = Noise::new(5);
        for _ in 0..400 {
            free.apply(&mut walk, &mut noise);
            bounded.apply(&mut ou, &mut noise);
        }
        assert!((rms(&walk) - 2.0).abs() < 0.1, "{}", rms(&walk));
        assert!((rms(&ou) - 0.5025).abs() < 0.03, "{}", rms(&ou));
    }

    #[test]
    fn crossover_keeps_neurons_whole() {
        let (a, b) = (policy(1), policy(2));
        let c = crossover(&a, &b, &mut Noise::new(3));
        let mut from_a = 0;
        for (l, layer) in c.actor.layers.iter().enumerate() {
            for o in 0..layer.outputs {
                let col = |p: &Policy| -> Vec<f32> {
                    let pl = &p.actor.layers[l];
                    (0..pl.inputs)
                        .map(|i| pl.w[i * pl.outputs + o])
                        .chain([pl.b[o]])
                        .collect()
                };
                let (cc, ca, cb) = (col(&c), col(&a), col(&b));
                assert!(cc == ca || cc == cb, "layer {l} neuron {o} is mixed");
                from_a += (cc == ca) as usize;
            }
        }
        let neurons: usize = c.actor.layers.iter().map(|l| l.outputs).sum();
        assert!(
            from_a > neurons / 4 && from_a < 3 * neurons / 4,
            "{from_a} of {neurons} from a"
        );
    }

    #[test]
    #[should_panic(expected = "same species")]
    fn crossover_refuses_other_species() {
        let s = Scenario::load("loose").unwrap();
        let d = Policy::new(
            PolicySpec::for_scenario(&s, Species::Comms, &DEFAULT_HIDDEN),
            &mut Noise::new(1),
        );
        crossover(&policy(1), &d, &mut Noise::new(1));
    }
}
