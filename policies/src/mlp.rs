//! A plain f32 multilayer perceptron and its hand-written forward pass.
//!
//! Weights are stored input-major (`w[i * out + o]`), so a forward pass is a sequence of axpy
//! updates over the outputs, one per non-zero input. Drone observations are mostly zeros (a
//! sparse camera image), so skipping zero inputs is exact (they add +0) and cuts the first layer
//! to the few cells that see something. Rows go through a register-blocked kernel, but every
//! output of every row is summed in the same fixed order as a row alone: an agent's action never
//! depends on how many rows share the batch, nor on the thread that computed it.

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

    /// The forward pass of many rows (`input` row-major, `out` likewise).
    ///
    /// Rows go through in blocks of `BLOCK`, and within a block each weight is loaded once for
    /// every row: the register-blocked kernel below. Each output of each row is still
    /// `b + x_0 w_0 + x_1 w_1 + ...` summed in increasing input order, each product fused into
    /// the running sum by one correctly rounded multiply-add (a zero input adds +-0 in
    /// the dense layers and is skipped in the sparse one: the same sum either way), the same
    /// operations on the same values whatever the block or batch, so a row's result is
    /// bit-identical to running it alone (batch size 1 on a robot, any size in the mainland).
    pub fn forward_rows(
        &self,
        input: &[f32],
        map: InputMap,
        scratch: &mut Scratch,
        out: &mut [f32],
    ) {
        let d = self.input_dim();
        assert_eq!(input.len() % d, 0, "input is not whole rows of {d}");
        self.forward_picked(input.chunks_exact(d), map, scratch, out)
    }

    /// [`Mlp::forward_rows`] of input rows taken where they lie (each [`Mlp::input_dim`] long):
    /// a policy's agent rows straight from a batch's observations, without gathering them.
    pub fn forward_picked<'a>(
        &self,
        rows: impl ExactSizeIterator<Item = &'a [f32]>,
        map: InputMap,
        scratch: &mut Scratch,
        out: &mut [f32],
    ) {
        let d = self.input_dim();
        let o = self.output_dim();
        let n = rows.len();
        assert_eq!(out.len(), n * o, "output is not {n} rows of {o}");
        let Scratch { a, b, .. } = scratch;
        let last = self.layers.len() - 1;
        let first = &self.layers[0];
        // The kernels write every value of their output, so a buffer is only resized, never
        // cleared first.
        let skip = if kernel::is_sparse(first) {
            // A wide, mostly-zero input (a drone's camera) goes straight from the observation
            // into the first layer: only its non-zero values are mapped and added.
            b.resize(n * first.outputs, 0.0);
            kernel::sparse_first(first, rows, map, &mut b[..n * first.outputs]);
            if last != 0 {
                kernel::tanh_all(&mut b[..n * first.outputs]);
            }
            std::mem::swap(a, b);
            a.truncate(n * first.outputs);
            1
        } else {
            a.clear();
            kernel::map_rows(rows, d, map, a);
            0
        };
        for (l, layer) in self.layers.iter().enumerate().skip(skip) {
            b.resize(n * layer.outputs, 0.0);
            kernel::dense(layer, a, n, &mut b[..n * layer.outputs]);
            if l != last {
                kernel::tanh_all(&mut b[..n * layer.outputs]);
            }
            std::mem::swap(a, b);
            a.truncate(n * layer.outputs);
        }
        out.copy_from_slice(a);
    }
}

impl Mlp {
    /// The first kernel, one row at a time with an axpy (a multiply, then an add) per non-zero
    /// input, libm's log1p and the unfused tanh: kept as the baseline the blocked kernel is
    /// benchmarked against.
    pub fn forward_row_axpy(
        &self,
        input: &[f32],
        map: InputMap,
        scratch: &mut Scratch,
        out: &mut [f32],
    ) {
        // The first kernel's input map called libm's log1pf.
        let first_map = |i: usize, v: f32| {
            if i >= map.sensors && map.features == Features::Log1pSensors {
                2.0 * v - 1.0
            } else if v != 0.0 {
                v.ln_1p()
            } else {
                v
            }
        };
        self.forward_row_with(
            input,
            first_map,
            scratch,
            out,
            |d, x, w| *d += x * w,
            tanh_unfused,
        )
    }

    /// The plainest statement of what [`Mlp::forward_rows`] computes, one row at a time: each
    /// output is its bias, then `fma(x_i, w_i, sum)` for every non-zero input in increasing
    /// order. The reference the blocked kernel is tested against, bit for bit.
    pub fn forward_row_reference(
        &self,
        input: &[f32],
        map: InputMap,
        scratch: &mut Scratch,
        out: &mut [f32],
    ) {
        let map = |i: usize, v: f32| map.apply(i, v);
        self.forward_row_with(
            input,
            map,
            scratch,
            out,
            |d, x, w| *d = x.mul_add(w, *d),
            tanh,
        )
    }

    fn forward_row_with(
        &self,
        input: &[f32],
        map: impl Fn(usize, f32) -> f32,
        scratch: &mut Scratch,
        out: &mut [f32],
        add_product: impl Fn(&mut f32, f32, f32),
        activation: impl Fn(f32) -> f32,
    ) {
        let Scratch { a, b, .. } = scratch;
        a.clear();
        a.extend(input.iter().enumerate().map(|(i, &v)| map(i, v)));
        let last = self.layers.len() - 1;
        for (l, layer) in self.layers.iter().enumerate() {
            b.clear();
            b.extend_from_slice(&layer.b);
            for (&x, row) in a.iter().zip(layer.w.chunks_exact(layer.outputs)) {
                if x != 0.0 {
                    for (d, &w) in b.iter_mut().zip(row) {
                        add_product(d, x, w);
                    }
                }
            }
            if l != last {
                for d in b.iter_mut() {
                    *d = activation(*d);
                }
            }
            std::mem::swap(a, b);
        }
        out.copy_from_slice(a);
    }
}

/// How raw observations become network inputs (a fixed map, part of a policy's interface: a
/// bundle names it, and a frozen policy needs no running statistics).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Features {
    /// `log(1 + x)` on every value, the first version. The energy fraction and the own position
    /// (both in [0, 1]) then span only 0.69 against sensor densities up to ~3.4 after the log, so
    /// a fresh network barely sees where it is or how much energy it has left.
    #[default]
    Log1p,
    /// `log(1 + x)` on the sensor channels (densities and camera counts, heavy-tailed), and
    /// `2x - 1` on the energy fraction and own position: state the network can read on the same
    /// span as its sensors.
    Log1pSensors,
}

impl Features {
    /// The name a bundle records.
    pub fn name(self) -> &'static str {
        match self {
            Features::Log1p => "log1p",
            Features::Log1pSensors => "log1p-sensors",
        }
    }

    pub fn from_name(name: &str) -> Option<Features> {
        [Features::Log1p, Features::Log1pSensors]
            .into_iter()
            .find(|f| f.name() == name)
    }
}

/// [`Features`] resolved for one observation layout: values before `sensors` are sensor
/// channels, the rest (energy, then position) is state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InputMap {
    pub sensors: usize,
    pub features: Features,
}

impl InputMap {
    /// Appends the network inputs of one observation row to `out`: [`InputMap::apply`] on each
    /// value, with runs of eight zero sensor values (most of a drone's camera) copied as zeros
    /// without looking at each.
    #[inline(always)]
    pub fn extend(self, out: &mut Vec<f32>, row: &[f32]) {
        let sensors = self.sensors.min(row.len());
        let (head, state) = row.split_at(sensors);
        let mut chunks = head.chunks_exact(8);
        let mut i = 0;
        for c in &mut chunks {
            if all_zero(c) {
                out.extend_from_slice(&[0.0; 8]);
            } else if c.iter().all(|v| (0.0..f32::INFINITY).contains(v)) {
                // Sensor values (log1p under every feature map), finite and >= 0 as densities
                // always are: eight at once, the same values as `apply` one by one (log1p(+-0)
                // is +-0).
                let mut v = [0.0f32; 8];
                for (o, &x) in v.iter_mut().zip(c) {
                    *o = log1p_finite(x);
                }
                out.extend_from_slice(&v);
            } else {
                out.extend(c.iter().enumerate().map(|(k, &v)| self.apply(i + k, v)));
            }
            i += 8;
        }
        let rest = chunks.remainder();
        out.extend(rest.iter().enumerate().map(|(k, &v)| self.apply(i + k, v)));
        out.extend(
            state
                .iter()
                .enumerate()
                .map(|(k, &v)| self.apply(sensors + k, v)),
        );
    }

    /// The network input of observation value `v` at index `i`.
    #[inline]
    pub fn apply(self, i: usize, v: f32) -> f32 {
        if i >= self.sensors && self.features == Features::Log1pSensors {
            2.0 * v - 1.0
        } else if v != 0.0 {
            // log1p(0) = 0: zeros (most of a drone's camera) skip the work.
            log1p(v)
        } else {
            v
        }
    }
}

/// Whether every value is +-0: an OR of the magnitude bits, without a branch per value, so that
/// the compiler makes it a few vector instructions.
#[inline(always)]
fn all_zero(v: &[f32]) -> bool {
    v.iter()
        .fold(0u32, |acc, x| acc | (x.to_bits() & 0x7fff_ffff))
        == 0
}

/// Rows per register block: 4 rows x 8 outputs of accumulators fit the 16 vector registers of
/// x86-64 with room for the weights.
pub const BLOCK: usize = 4;

mod kernel;

/// log(1 + x), within 3 f32 epsilons (relative) of libm's `log1pf` for x >= 0 (sensor densities
/// and camera counts) in a few multiplies and adds, where libm's call was 9 % of mainland
/// inference; libm's for x < 0. Plain multiplies and adds, so every build computes the same bits.
#[inline]
pub fn log1p(x: f32) -> f32 {
    if x.is_nan() || x < 0.0 || x == f32::INFINITY {
        return x.ln_1p();
    }
    log1p_finite(x)
}

/// [`log1p`] of a finite x >= 0, without a branch (selects only), so that a loop over a run of
/// values becomes vector code.
#[inline(always)]
fn log1p_finite(x: f32) -> f32 {
    // u = 1 + x rounded; log1p(x) = log(u) * x / (u - 1) corrects that rounding (Goldberg's
    // "What every computer scientist should know", theorem 4), and is x itself when u = 1.
    let u = 1.0 + x;
    // u = m * 2^e with m in [sqrt(1/2), sqrt(2)); log(m) by Cephes' `logf` polynomial.
    let bits = u.to_bits();
    let e = ((bits >> 23) as i32) - 127;
    let m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    let high = m > std::f32::consts::SQRT_2;
    let m = if high { m * 0.5 } else { m };
    let e = if high { e + 1 } else { e };
    let f = m - 1.0;
    let z = f * f;
    let mut p = 7.037_683_6e-2 * f - 1.151_461e-1;
    p = p * f + 1.167_699_9e-1;
    p = p * f - 1.242_014_1e-1;
    p = p * f + 1.424_932_3e-1;
    p = p * f - 1.666_805_8e-1;
    p = p * f + 2.000_071_4e-1;
    p = p * f - 2.499_999_4e-1;
    p = p * f + 3.333_333_1e-1;
    let fe = e as f32;
    let y = p * f * z + (-2.121_944_4e-4 * fe) - 0.5 * z;
    let log_u = f + y + 0.693_359_4 * fe;
    if u == 1.0 { x } else { log_u * (x / (u - 1.0)) }
}

/// [`tanh`] of every value, in the vector kernel where the CPU has one.
pub fn tanh_slice(y: &mut [f32]) {
    kernel::tanh_all(y)
}

/// The range past which f32 tanh is +-1, and the odd numerator and even denominator of the
/// rational approximation below.
const TANH_CLAMP: f32 = 7.905_311;
const TANH_P: [f32; 7] = [
    4.893_524_6e-3,
    6.372_619_3e-4,
    1.485_722_4e-5,
    5.122_297e-8,
    -8.604_672e-11,
    2.000_188e-13,
    -2.760_768_5e-16,
];
const TANH_Q: [f32; 4] = [4.893_525e-3, 2.268_434_6e-3, 1.185_347_1e-4, 1.198_258_4e-6];

/// tanh as a rational function (the minimax approximation Eigen uses for f32, accurate to a few
/// ulp), branch-free so that it vectorises: libm's tanh was most of a forward pass. Horner's rule
/// by fused multiply-adds, correctly rounded by definition, so every build computes the same
/// bits (one instruction each on a CPU with FMA).
#[inline]
pub fn tanh(x: f32) -> f32 {
    let x = x.clamp(-TANH_CLAMP, TANH_CLAMP);
    let x2 = x * x;
    let [a1, a3, a5, a7, a9, a11, a13] = TANH_P;
    let [b0, b2, b4, b6] = TANH_Q;
    let mut p = x2.mul_add(a13, a11);
    p = x2.mul_add(p, a9);
    p = x2.mul_add(p, a7);
    p = x2.mul_add(p, a5);
    p = x2.mul_add(p, a3);
    p = x2.mul_add(p, a1);
    p *= x;
    let mut q = x2.mul_add(b6, b4);
    q = x2.mul_add(q, b2);
    q = x2.mul_add(q, b0);
    p / q
}

/// [`tanh`] as the first kernel computed it, a multiply and an add per term: the benchmark
/// baseline's activation (within an ulp or two of [`tanh`]).
fn tanh_unfused(x: f32) -> f32 {
    let x = x.clamp(-TANH_CLAMP, TANH_CLAMP);
    let x2 = x * x;
    let [a1, a3, a5, a7, a9, a11, a13] = TANH_P;
    let [b0, b2, b4, b6] = TANH_Q;
    let mut p = x2 * a13 + a11;
    p = x2 * p + a9;
    p = x2 * p + a7;
    p = x2 * p + a5;
    p = x2 * p + a3;
    p = x2 * p + a1;
    p *= x;
    let mut q = x2 * b6 + b4;
    q = x2 * q + b2;
    q = x2 * q + b0;
    p / q
}

/// Reusable buffers of a forward pass.
#[derive(Clone, Debug, Default)]
pub struct Scratch {
    a: Vec<f32>,
    b: Vec<f32>,
    pub(crate) means: Vec<f32>,
    /// Input rows gathered from observations (and slot codes).
    pub(crate) input: Vec<f32>,
}

#[cfg(test)]
mod tests {
    use super::{InputMap, Layer, kernel};

    fn layer(inputs: usize, outputs: usize, seed: u32) -> Layer {
        // A fixed pseudo-random fill with every sign and a spread of magnitudes.
        let mut state = seed;
        let mut next = move || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0
        };
        Layer {
            inputs,
            outputs,
            w: (0..inputs * outputs).map(|_| next() * 0.3).collect(),
            b: (0..outputs).map(|_| next() * 0.1).collect(),
        }
    }

    /// The build chosen at run time (FMA instructions on this CPU) and the portable build (libm's
    /// `fmaf` on a CPU without them) give the same bits: an action does not depend on the machine.
    #[test]
    fn hardware_and_portable_builds_compute_the_same_bits() {
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (n_in, n_out, rows) in [(27, 64, 7), (64, 64, 9), (64, 3, 5), (903, 64, 3)] {
            let l = layer(n_in, n_out, (n_in * n_out) as u32);
            let probe = layer(rows, n_in, 99);
            // Inputs with zeros among them, as sensor densities and camera cells have.
            let x: Vec<f32> = probe
                .w
                .iter()
                .map(|&v| if v < 0.0 { 0.0 } else { v * 3.0 })
                .collect();
            let mut fast = vec![0.0f32; rows * n_out];
            let mut portable = fast.clone();
            kernel::dense(&l, &x, rows, &mut fast);
            kernel::dense_generic(&l, &x, rows, &mut portable);
            assert_eq!(bits(&fast), bits(&portable), "dense {n_in} -> {n_out}");
            if kernel::is_sparse(&l) {
                let map = InputMap {
                    features: super::Features::Log1pSensors,
                    sensors: n_in,
                };
                kernel::sparse_first(&l, x.chunks_exact(n_in), map, &mut fast);
                kernel::sparse_first_generic(&l, x.chunks_exact(n_in), map, &mut portable);
                assert_eq!(bits(&fast), bits(&portable), "sparse {n_in} -> {n_out}");
            }
            let mut t = fast.iter().map(|v| v * 4.0).collect::<Vec<_>>();
            let mut u = t.clone();
            kernel::tanh_all(&mut t);
            kernel::tanh_generic(&mut u);
            assert_eq!(bits(&t), bits(&u), "tanh");
        }
    }

    #[test]
    fn log1p_matches_libm() {
        let mut worst = 0.0f32;
        let mut x = 1e-30f32;
        while x < 1e6 {
            let (got, want) = (super::log1p(x), x.ln_1p());
            worst = worst.max((got - want).abs() / want);
            x *= 1.0001;
        }
        assert!(worst < 3.0 * f32::EPSILON, "worst relative error {worst}");
        assert_eq!(super::log1p(0.0), 0.0);
        assert_eq!(super::log1p(-0.5), (-0.5f32).ln_1p());
        assert!(super::log1p(f32::NAN).is_nan());
        assert_eq!(super::log1p(f32::INFINITY), f32::INFINITY);
    }

    /// `squash` row by row and the batched actions apply the same tanh.
    #[test]
    fn tanh_slice_equals_tanh() {
        let mut v: Vec<f32> = (-4000..4000).map(|i| i as f32 * 3e-3).collect();
        let want: Vec<u32> = v.iter().map(|&x| super::tanh(x).to_bits()).collect();
        super::tanh_slice(&mut v);
        assert_eq!(v.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), want);
    }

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
