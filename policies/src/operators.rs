//! Weight-space operators of the evolutionary parts (islands' mutation, mainland crossover).

use crate::noise::Noise;
use crate::policy::Policy;

/// Gaussian mutation: each weight (and log-std) gets N(0, sigma^2) noise with probability `prob`
/// (docs/LEARNER.md: sigma 0.1, probability 0.1, after MERL).
pub fn mutate(policy: &mut Policy, prob: f32, sigma: f32, noise: &mut Noise) {
    for w in policy.actor.params_mut().chain(policy.log_std.iter_mut()) {
        if noise.uniform() < prob {
            *w += sigma * noise.normal();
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
