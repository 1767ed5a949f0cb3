//! Hand-written gradients of an [`Mlp`] and the Adam step: the islands' PPO optimisation without
//! a tensor library.
//!
//! At the islands' sizes (minibatches of 256 rows, 64-wide layers) candle's per-operation cost
//! (an allocation and a dispatch per tensor op, about a hundred ops per minibatch) was most of an
//! update, and it multiplied every drone camera's 900 mostly-zero inputs in full. Here a
//! minibatch's forward pass keeps its activations on a [`Tape`], the backward pass walks it back,
//! and both skip zero inputs, which is exact: they add +0. Every sum runs in a fixed order on one
//! thread, so an update is a pure function of its inputs. `ppo::tests` checks these gradients
//! against candle's autograd of the same loss.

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

/// The two loops every pass is made of, as axpy updates over contiguous outputs (vectorised,
/// each output's sum in input order), dispatched to an AVX2 build where the CPU has it. Plain
/// multiplies and adds, never fused, so both builds compute the same bits.
mod kernel {
    #[cfg(target_arch = "x86_64")]
    fn has_avx2() -> bool {
        std::is_x86_feature_detected!("avx2")
    }

    /// `y[r] = b + sum_i x[r][i] w[i]`, `w` input-major with `y.len() / rows` outputs.
    pub fn affine(w: &[f32], b: &[f32], inputs: usize, x: &[f32], rows: usize, y: &mut [f32]) {
        #[cfg(target_arch = "x86_64")]
        {
            if has_avx2() {
                // SAFETY: the CPU supports AVX2, checked just above.
                return unsafe { affine_avx2(w, b, inputs, x, rows, y) };
            }
        }
        affine_generic(w, b, inputs, x, rows, y)
    }

    /// [`affine`] without a bias.
    pub fn affine_zero_bias(w: &[f32], inputs: usize, x: &[f32], rows: usize, y: &mut [f32]) {
        let outputs = y.len() / rows.max(1);
        let zeros = vec![0.0; outputs];
        affine(w, &zeros, inputs, x, rows, y)
    }

    /// `g[i] += sum_r x[r][i] d[r]`: a weight gradient, rows in order.
    pub fn outer_accumulate(
        x: &[f32],
        d: &[f32],
        rows: usize,
        inputs: usize,
        outputs: usize,
        g: &mut [f32],
    ) {
        #[cfg(target_arch = "x86_64")]
        {
            if has_avx2() {
                // SAFETY: the CPU supports AVX2, checked just above.
                return unsafe { outer_avx2(x, d, rows, inputs, outputs, g) };
            }
        }
        outer_generic(x, d, rows, inputs, outputs, g)
    }

    /// One Adam update of a tensor; `k` is (beta1, beta2, the two bias corrections, lr, eps).
    pub fn adam(p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], k: [f32; 6]) {
        #[cfg(target_arch = "x86_64")]
        {
            if has_avx2() {
                // SAFETY: the CPU supports AVX2, checked just above.
                return unsafe { adam_avx2(p, g, m, v, k) };
            }
        }
        adam_generic(p, g, m, v, k)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn adam_avx2(p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], k: [f32; 6]) {
        adam_generic(p, g, m, v, k)
    }

    #[inline(always)]
    fn adam_generic(p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], k: [f32; 6]) {
        let [b1, b2, scale_m, scale_v, lr, eps] = k;
        for (((p, &g), m), v) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
            *m = *m * b1 + g * (1.0 - b1);
            *v = *v * b2 + g * g * (1.0 - b2);
            let m_hat = *m * scale_m;
            let v_hat = *v * scale_v;
            *p -= lr * (m_hat / (v_hat.sqrt() + eps));
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn affine_avx2(
        w: &[f32],
        b: &[f32],
        inputs: usize,
        x: &[f32],
        rows: usize,
        y: &mut [f32],
    ) {
        affine_generic(w, b, inputs, x, rows, y)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn outer_avx2(
        x: &[f32],
        d: &[f32],
        rows: usize,
        inputs: usize,
        outputs: usize,
        g: &mut [f32],
    ) {
        outer_generic(x, d, rows, inputs, outputs, g)
    }

    #[inline(always)]
    fn axpy(a: f32, x: &[f32], y: &mut [f32]) {
        for (y, &x) in y.iter_mut().zip(x) {
            *y += a * x;
        }
    }

    /// Outputs summed in registers at a time: four AVX2 vectors.
    const TILE: usize = 32;
    /// Wider inputs are the drone camera, mostly zeros: walk only the non-zero ones.
    const SPARSE_INPUTS: usize = 256;

    /// `acc[t] += sum over (k, v) in terms of v * m[k * stride + t]`, in order: a tile of
    /// outputs accumulated in registers.
    #[inline(always)]
    fn tile_sum(
        acc: &mut [f32],
        terms: impl Iterator<Item = (usize, f32)>,
        m: &[f32],
        stride: usize,
        o0: usize,
    ) {
        if acc.len() == TILE {
            let mut r = [0.0f32; TILE];
            r.copy_from_slice(acc);
            for (k, v) in terms {
                let row = &m[k * stride + o0..k * stride + o0 + TILE];
                for t in 0..TILE {
                    r[t] += v * row[t];
                }
            }
            acc.copy_from_slice(&r);
        } else {
            let n = acc.len();
            for (k, v) in terms {
                axpy(v, &m[k * stride + o0..k * stride + o0 + n], acc);
            }
        }
    }

    /// `y[r] = b + sum_i x[r][i] w[i]`, each tile of outputs accumulated in registers over the
    /// row's non-zero inputs, in input order.
    #[inline(always)]
    pub(super) fn affine_generic(
        w: &[f32],
        b: &[f32],
        inputs: usize,
        x: &[f32],
        rows: usize,
        y: &mut [f32],
    ) {
        let outputs = b.len();
        assert!(
            w.len() == inputs * outputs && x.len() == rows * inputs && y.len() == rows * outputs
        );
        let mut nz: Vec<(usize, f32)> = Vec::with_capacity(inputs);
        for (xr, yr) in x.chunks_exact(inputs).zip(y.chunks_exact_mut(outputs)) {
            let sparse = inputs > SPARSE_INPUTS;
            if sparse {
                nz.clear();
                nz.extend(xr.iter().copied().enumerate().filter(|p| p.1 != 0.0));
            }
            yr.copy_from_slice(b);
            for (o0, acc) in (0..outputs).step_by(TILE).zip(yr.chunks_mut(TILE)) {
                if sparse {
                    tile_sum(acc, nz.iter().copied(), w, outputs, o0);
                } else {
                    let terms = xr.iter().copied().enumerate().filter(|p| p.1 != 0.0);
                    tile_sum(acc, terms, w, outputs, o0);
                }
            }
        }
    }

    /// `g[i] += sum_r x[r][i] d[r]`, each tile of `g[i]` accumulated in registers over the
    /// rows, in row order, skipping rows where the input is zero.
    #[inline(always)]
    pub(super) fn outer_generic(
        x: &[f32],
        d: &[f32],
        rows: usize,
        inputs: usize,
        outputs: usize,
        g: &mut [f32],
    ) {
        assert!(
            x.len() == rows * inputs && d.len() == rows * outputs && g.len() == inputs * outputs
        );
        if inputs > SPARSE_INPUTS {
            // The camera: most columns are empty; gather each one's non-zero rows.
            let mut nz: Vec<(usize, f32)> = Vec::with_capacity(rows);
            for (i, gi) in g.chunks_exact_mut(outputs).enumerate() {
                nz.clear();
                nz.extend(
                    (0..rows)
                        .map(|r| (r, x[r * inputs + i]))
                        .filter(|p| p.1 != 0.0),
                );
                if nz.is_empty() {
                    continue;
                }
                for (o0, acc) in (0..outputs).step_by(TILE).zip(gi.chunks_mut(TILE)) {
                    tile_sum(acc, nz.iter().copied(), d, outputs, o0);
                }
            }
            return;
        }
        // x transposed, so that each input's column is read in row order from one place.
        let mut xt = vec![0.0f32; rows * inputs];
        for (r, xr) in x.chunks_exact(inputs).enumerate() {
            for (i, &v) in xr.iter().enumerate() {
                xt[i * rows + r] = v;
            }
        }
        for (col, gi) in xt.chunks_exact(rows).zip(g.chunks_exact_mut(outputs)) {
            for (o0, acc) in (0..outputs).step_by(TILE).zip(gi.chunks_mut(TILE)) {
                let terms = col.iter().copied().enumerate().filter(|p| p.1 != 0.0);
                tile_sum(acc, terms, d, outputs, o0);
            }
        }
    }
}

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
