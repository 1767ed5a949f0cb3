//! Hand-written gradients of an [`Mlp`] and the Adam step: the islands' PPO optimisation without
//! a tensor library.
//!
//! At the islands' sizes (minibatches of 256 rows, 64-wide layers) candle's per-operation cost
//! (an allocation and a dispatch per tensor op, about a hundred ops per minibatch) was most of an
//! update, and it multiplied every drone camera's 900 mostly-zero inputs in full. Here a
//! minibatch's forward pass keeps its activations on a [`Tape`], the backward pass walks it back,
//! and both skip zero inputs, which is exact: they add +0. Every sum runs in a fixed order on one
//! thread, so an update is a pure function of its inputs. `ppo::update::tests` checks these
//! gradients against candle's autograd of the same loss.

use crate::mlp::{Mlp, tanh_slice};

/// The activations of one minibatch's forward pass: `acts[0]` is the input, `acts[l + 1]` the
/// output of layer l (tanh applied on hidden layers; the last is linear).
#[derive(Default)]
pub struct Tape {
    pub rows: usize,
    pub acts: Vec<Vec<f32>>,
}

impl Tape {
    /// The network's outputs, `rows x outputs`.
    pub fn output(&self) -> &[f32] {
        self.acts.last().map(Vec::as_slice).unwrap_or(&[])
    }
}

/// One gradient per parameter tensor, in [`Mlp::params`] order per layer: weights, then bias.
#[derive(Clone, Debug, PartialEq)]
pub struct MlpGrad {
    pub w: Vec<Vec<f32>>,
    pub b: Vec<Vec<f32>>,
}

impl MlpGrad {
    pub fn zeros(mlp: &Mlp) -> MlpGrad {
        MlpGrad {
            w: mlp.layers.iter().map(|l| vec![0.0; l.w.len()]).collect(),
            b: mlp.layers.iter().map(|l| vec![0.0; l.b.len()]).collect(),
        }
    }

    pub fn clear(&mut self) {
        for g in self.w.iter_mut().chain(self.b.iter_mut()) {
            g.fill(0.0);
        }
    }

    /// Sum of squares of every entry.
    pub fn square_norm(&self) -> f64 {
        self.w
            .iter()
            .chain(&self.b)
            .flatten()
            .map(|&g| (g as f64) * (g as f64))
            .sum()
    }

    pub fn scale(&mut self, k: f32) {
        for g in self.w.iter_mut().chain(self.b.iter_mut()).flatten() {
            *g *= k;
        }
    }
}

/// `mlp` on `rows` input rows `x` (already mapped to network inputs), its activations kept on
/// `tape` for [`backward`].
pub fn forward(mlp: &Mlp, x: &[f32], rows: usize, tape: &mut Tape) {
    assert_eq!(x.len(), rows * mlp.input_dim(), "input is not {rows} rows");
    tape.rows = rows;
    tape.acts.resize_with(mlp.layers.len() + 1, Vec::new);
    tape.acts[0].clear();
    tape.acts[0].extend_from_slice(x);
    let last = mlp.layers.len() - 1;
    for (l, layer) in mlp.layers.iter().enumerate() {
        let (inp, out) = tape.acts.split_at_mut(l + 1);
        let (x, y) = (&inp[l], &mut out[0]);
        y.resize(rows * layer.outputs, 0.0);
        kernel::affine(&layer.w, &layer.b, layer.inputs, x, rows, y);
        if l != last {
            tanh_slice(y);
        }
    }
}

/// Adds to `grad` the gradient of a loss whose derivative by the outputs of the pass on `tape`
/// is `d_out` (`rows x outputs`, consumed as scratch).
pub fn backward(mlp: &Mlp, tape: &Tape, d_out: &mut Vec<f32>, grad: &mut MlpGrad) {
    let rows = tape.rows;
    let mut delta = std::mem::take(d_out);
    let mut prev = Vec::new();
    let mut wt = Vec::new();
    for l in (0..mlp.layers.len()).rev() {
        let layer = &mlp.layers[l];
        let x = &tape.acts[l];
        debug_assert_eq!(delta.len(), rows * layer.outputs);
        kernel::outer_accumulate(x, &delta, rows, layer.inputs, layer.outputs, &mut grad.w[l]);
        for r in 0..rows {
            for (g, &d) in grad.b[l]
                .iter_mut()
                .zip(&delta[r * layer.outputs..(r + 1) * layer.outputs])
            {
                *g += d;
            }
        }
        if l == 0 {
            break;
        }
        // delta_prev = (delta W^T) * (1 - a^2), a the tanh output that fed this layer.
        wt.resize(layer.w.len(), 0.0);
        for i in 0..layer.inputs {
            for o in 0..layer.outputs {
                wt[o * layer.inputs + i] = layer.w[i * layer.outputs + o];
            }
        }
        prev.clear();
        prev.resize(rows * layer.inputs, 0.0);
        kernel::affine_zero_bias(&wt, layer.outputs, &delta, rows, &mut prev);
        for (p, &a) in prev.iter_mut().zip(x) {
            *p *= 1.0 - a * a;
        }
        std::mem::swap(&mut delta, &mut prev);
    }
    *d_out = delta;
}

/// Adam (Kingma and Ba, 2015) on a fixed list of parameter tensors, with candle's `AdamW`
/// arithmetic at zero weight decay: bias-corrected moments, `theta -= lr m^ / (sqrt(v^) + eps)`.
pub struct Adam {
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    step: i32,
    m: Vec<Vec<f32>>,
    v: Vec<Vec<f32>>,
}

impl Adam {
    /// For tensors of the given lengths.
    pub fn new(lr: f64, lengths: impl IntoIterator<Item = usize>) -> Adam {
        let m: Vec<Vec<f32>> = lengths.into_iter().map(|n| vec![0.0; n]).collect();
        Adam {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            step: 0,
            v: m.clone(),
            m,
        }
    }

    /// One step: `params[k]` moves against `grads[k]`, tensor by tensor in the order given at
    /// construction.
    pub fn step<'a>(
        &mut self,
        params: impl IntoIterator<Item = &'a mut [f32]>,
        grads: impl IntoIterator<Item = &'a [f32]>,
    ) {
        self.step += 1;
        let (b1, b2) = (self.beta1 as f32, self.beta2 as f32);
        let scale_m = (1.0 / (1.0 - self.beta1.powi(self.step))) as f32;
        let scale_v = (1.0 / (1.0 - self.beta2.powi(self.step))) as f32;
        let (lr, eps) = (self.lr as f32, self.eps as f32);
        let mut k = 0;
        for (p, g) in params.into_iter().zip(grads) {
            let (m, v) = (&mut self.m[k], &mut self.v[k]);
            assert!(
                p.len() == g.len() && m.len() == g.len(),
                "tensor {k} changed size"
            );
            kernel::adam(p, g, m, v, [b1, b2, scale_m, scale_v, lr, eps]);
            k += 1;
        }
        assert_eq!(k, self.m.len(), "Adam got {k} tensors of {}", self.m.len());
    }
}

mod kernel;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Noise;

    /// The gradient of sum(outputs * c) for a fixed c, by central differences in f64 terms of
    /// the f32 forward pass: every weight and bias of a two-layer net, including an input that
    /// is zero in some rows (skipped by the passes, yet its weights have a gradient elsewhere).
    #[test]
    fn gradients_match_finite_differences() {
        let mut noise = Noise::new(3);
        let mlp = Mlp::new(&[5, 7, 3], 1.0, &mut noise);
        let rows = 4;
        let mut x: Vec<f32> = (0..rows * 5).map(|_| noise.normal()).collect();
        x[2] = 0.0;
        x[5 + 2] = 0.0;
        let c: Vec<f32> = (0..rows * 3).map(|_| noise.normal()).collect();
        let loss = |m: &Mlp| {
            let mut t = Tape::default();
            forward(m, &x, rows, &mut t);
            t.output()
                .iter()
                .zip(&c)
                .map(|(&o, &k)| (o * k) as f64)
                .sum::<f64>()
        };
        let mut tape = Tape::default();
        forward(&mlp, &x, rows, &mut tape);
        let mut grad = MlpGrad::zeros(&mlp);
        let mut d = c.clone();
        backward(&mlp, &tape, &mut d, &mut grad);
        let h = 1e-2f32;
        for l in 0..2 {
            for (j, &g) in grad.w[l].iter().enumerate().chain(
                grad.b[l]
                    .iter()
                    .enumerate()
                    .map(|(j, g)| (j + 1_000_000, g)),
            ) {
                let probe = |delta: f32| {
                    let mut m = mlp.clone();
                    if j >= 1_000_000 {
                        m.layers[l].b[j - 1_000_000] += delta;
                    } else {
                        m.layers[l].w[j] += delta;
                    }
                    loss(&m)
                };
                let numeric = (probe(h) - probe(-h)) / (2.0 * h as f64);
                assert!(
                    (numeric - g as f64).abs() < 2e-3 * (1.0 + numeric.abs()),
                    "layer {l} parameter {j}: backprop {g}, finite differences {numeric}"
                );
            }
        }
    }

    /// Adam's first step moves every parameter by lr against its gradient's sign (m^ = g, v^ =
    /// g^2); a zero gradient leaves it where it is.
    #[test]
    fn adam_first_step_by_hand() {
        let mut adam = Adam::new(0.1, [3]);
        let mut p = vec![1.0f32, 2.0, 3.0];
        adam.step([p.as_mut_slice()], [[0.5f32, -4.0, 0.0].as_slice()]);
        for (got, want) in p.iter().zip([0.9f32, 2.1, 3.0]) {
            assert!((got - want).abs() < 1e-6, "{p:?}");
        }
    }
}
