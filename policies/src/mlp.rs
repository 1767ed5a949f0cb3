//! A plain f32 multilayer perceptron and its hand-written forward pass.
//!
//! Weights are stored input-major (`w[i * out + o]`), so a forward pass is a sequence of axpy
//! updates over the outputs, one per non-zero input. Drone observations are mostly zeros (a
//! sparse camera image), so skipping zero inputs is exact (they add +0) and cuts the first layer
//! to the few cells that see something. Every row is computed alone, in a fixed order: an agent's
//! action never depends on how many rows share the batch.

use serde::{Deserialize, Serialize};

/// A dense layer: `y = x W + b`, W stored input-major.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Layer {
    pub inputs: usize,
    pub outputs: usize,
    /// `inputs x outputs`, input-major.
    pub w: Vec<f32>,
    pub b: Vec<f32>,
}

/// Hidden layers use tanh; the last layer is linear.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mlp {
    pub layers: Vec<Layer>,
}

impl Mlp {
    /// Layer sizes `[in, h1, ..., out]`, initialised like PyTorch's `nn.Linear` (uniform in
    /// +-1/sqrt(in)), the last layer scaled by `last_scale` (small initial actions).
    pub fn new(sizes: &[usize], last_scale: f32, noise: &mut crate::Noise) -> Mlp {
        let n = sizes.len() - 1;
        let layers = (0..n)
            .map(|l| {
                let (i, o) = (sizes[l], sizes[l + 1]);
                let bound = 1.0 / (i as f32).sqrt() * if l == n - 1 { last_scale } else { 1.0 };
                let mut u = || (2.0 * noise.uniform() - 1.0) * bound;
                Layer {
                    inputs: i,
                    outputs: o,
                    w: (0..i * o).map(|_| u()).collect(),
                    b: (0..o).map(|_| u()).collect(),
                }
            })
            .collect();
        Mlp { layers }
    }

    pub fn input_dim(&self) -> usize {
        self.layers[0].inputs
    }

    pub fn output_dim(&self) -> usize {
        self.layers.last().unwrap().outputs
    }

    /// `[in, h1, ..., out]`.
    pub fn sizes(&self) -> Vec<usize> {
        let mut s = vec![self.input_dim()];
        s.extend(self.layers.iter().map(|l| l.outputs));
        s
    }

    pub fn param_count(&self) -> usize {
        self.layers.iter().map(|l| l.w.len() + l.b.len()).sum()
    }

    /// Every weight, layer by layer (w then b).
    pub fn params_mut(&mut self) -> impl Iterator<Item = &mut f32> {
        self.layers
            .iter_mut()
            .flat_map(|l| l.w.iter_mut().chain(l.b.iter_mut()))
    }

    pub fn params(&self) -> impl Iterator<Item = &f32> {
        self.layers
            .iter()
            .flat_map(|l| l.w.iter().chain(l.b.iter()))
    }

    /// The forward pass of one row; `input` goes through `log(1 + x)` first when `log1p`.
    pub fn forward_row(&self, input: &[f32], log1p: bool, scratch: &mut Scratch, out: &mut [f32]) {
        let Scratch { a, b } = scratch;
        a.clear();
        // ln_1p(0) = 0: zeros (most of a drone's camera) skip the libm call.
        a.extend(
            input
                .iter()
                .map(|&v| if log1p && v != 0.0 { v.ln_1p() } else { v }),
        );
        let last = self.layers.len() - 1;
        for (l, layer) in self.layers.iter().enumerate() {
            b.clear();
            b.extend_from_slice(&layer.b);
            for (&x, row) in a.iter().zip(layer.w.chunks_exact(layer.outputs)) {
                if x != 0.0 {
                    for (d, &w) in b.iter_mut().zip(row) {
                        *d += x * w;
                    }
                }
            }
            if l != last {
                for d in b.iter_mut() {
                    *d = tanh(*d);
                }
            }
            std::mem::swap(a, b);
        }
        out.copy_from_slice(a);
    }
}

/// tanh as a rational function (the minimax approximation Eigen uses for f32, accurate to a few
/// ulp), branch-free so that it vectorises: libm's tanh was most of a forward pass. Every build
/// computes the same bits, since it uses only +, *, / and min/max.
#[inline]
pub fn tanh(x: f32) -> f32 {
    const CLAMP: f32 = 7.905_311;
    const A1: f32 = 4.893_524_6e-3;
    const A3: f32 = 6.372_619_3e-4;
    const A5: f32 = 1.485_722_4e-5;
    const A7: f32 = 5.122_297e-8;
    const A9: f32 = -8.604_672e-11;
    const A11: f32 = 2.000_188e-13;
    const A13: f32 = -2.760_768_5e-16;
    const B0: f32 = 4.893_525e-3;
    const B2: f32 = 2.268_434_6e-3;
    const B4: f32 = 1.185_347_1e-4;
    const B6: f32 = 1.198_258_4e-6;
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    let mut p = x2 * A13 + A11;
    p = x2 * p + A9;
    p = x2 * p + A7;
    p = x2 * p + A5;
    p = x2 * p + A3;
    p = x2 * p + A1;
    p *= x;
    let mut q = x2 * B6 + B4;
    q = x2 * q + B2;
    q = x2 * q + B0;
    p / q
}

/// Reusable buffers of a forward pass.
#[derive(Clone, Debug, Default)]
pub struct Scratch {
    a: Vec<f32>,
    b: Vec<f32>,
}

#[cfg(test)]
mod tests {
    #[test]
    fn rational_tanh_matches_libm() {
        let mut worst = 0.0f32;
        for i in -20_000..=20_000 {
            let x = i as f32 * 1e-3;
            worst = worst.max((super::tanh(x) - x.tanh()).abs());
        }
        assert!(worst < 5e-7, "worst error {worst}");
        assert_eq!(super::tanh(100.0), super::tanh(7.905_311));
        assert!((super::tanh(100.0) - 1.0).abs() < 1e-6);
    }
}
