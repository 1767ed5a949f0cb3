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
    /// Rows go through in blocks of [`BLOCK`], and within a block each weight is loaded once for
    /// every row: the register-blocked kernel below. Each output of each row is still
    /// `b + x_0 w_0 + x_1 w_1 + ...` summed in increasing input order (a zero input adds +-0 in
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
        let o = self.output_dim();
        assert_eq!(input.len() % d, 0, "input is not whole rows of {d}");
        let rows = input.len() / d;
        assert_eq!(out.len(), rows * o, "output is not {rows} rows of {o}");
        let Scratch { a, b, .. } = scratch;
        let last = self.layers.len() - 1;
        let first = &self.layers[0];
        let skip = if kernel::is_sparse(first) {
            // A wide, mostly-zero input (a drone's camera) goes straight from the observation
            // into the first layer: only its non-zero values are mapped and added.
            b.clear();
            b.resize(rows * first.outputs, 0.0);
            kernel::sparse_first(first, input, map, b);
            if last != 0 {
                kernel::tanh_all(b);
            }
            std::mem::swap(a, b);
            1
        } else {
            a.clear();
            for row in input.chunks_exact(d) {
                map.extend(a, row);
            }
            0
        };
        for (l, layer) in self.layers.iter().enumerate().skip(skip) {
            b.clear();
            b.resize(rows * layer.outputs, 0.0);
            kernel::dense(layer, a, rows, b);
            if l != last {
                kernel::tanh_all(b);
            }
            std::mem::swap(a, b);
        }
        out.copy_from_slice(a);
    }
}

impl Mlp {
    /// The previous kernel, one row at a time with an axpy per non-zero input: kept as the
    /// reference the blocked kernel is tested and benchmarked against.
    pub fn forward_row_axpy(
        &self,
        input: &[f32],
        map: InputMap,
        scratch: &mut Scratch,
        out: &mut [f32],
    ) {
        let Scratch { a, b, .. } = scratch;
        a.clear();
        a.extend(input.iter().enumerate().map(|(i, &v)| map.apply(i, v)));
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
    pub fn extend(self, out: &mut Vec<f32>, row: &[f32]) {
        let sensors = self.sensors.min(row.len());
        let (head, state) = row.split_at(sensors);
        let mut chunks = head.chunks_exact(8);
        let mut i = 0;
        for c in &mut chunks {
            if c.iter().all(|&v| v == 0.0) {
                out.extend_from_slice(&[0.0; 8]);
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
            // ln_1p(0) = 0: zeros (most of a drone's camera) skip the libm call.
            v.ln_1p()
        } else {
            v
        }
    }
}

/// Rows per register block: 4 rows x 8 outputs of accumulators fit the 16 vector registers of
/// x86-64 with room for the weights.
pub const BLOCK: usize = 4;

mod kernel {
    use super::Layer;

    /// Inputs wider than this are treated as sparse (the drone camera): each row walks only its
    /// non-zero inputs. Both paths perform the same additions in the same order.
    const SPARSE_INPUTS: usize = 256;
    const LANES: usize = 8;

    /// `y = x W + b` for `rows` rows, dispatched to an AVX2 build of the same code where the CPU
    /// has it. No FMA: a fused multiply-add rounds once where mul + add rounds twice, which would
    /// make results depend on the CPU; plain mul and add give the same bits on every x86-64.
    pub fn dense(layer: &Layer, x: &[f32], rows: usize, y: &mut [f32]) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, checked just above.
                return unsafe { dense_avx2(layer, x, rows, y) };
            }
        }
        dense_generic(layer, x, rows, y)
    }

    pub fn tanh_all(y: &mut [f32]) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: as above.
                return unsafe { tanh_avx2(y) };
            }
        }
        tanh_generic(y)
    }

    /// Whether a layer's input is treated as sparse.
    pub fn is_sparse(layer: &Layer) -> bool {
        layer.inputs > SPARSE_INPUTS
    }

    /// The first layer of raw observation rows `obs`, mapped by `map` on the fly; the same sums
    /// as mapping every value and then [`sparse_row`], value for value.
    pub fn sparse_first(layer: &Layer, obs: &[f32], map: super::InputMap, y: &mut [f32]) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: as above.
                return unsafe { sparse_first_avx2(layer, obs, map, y) };
            }
        }
        sparse_first_generic(layer, obs, map, y)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn sparse_first_avx2(layer: &Layer, obs: &[f32], map: super::InputMap, y: &mut [f32]) {
        sparse_first_generic(layer, obs, map, y)
    }

    /// Outputs summed together over a row's non-zero inputs: 4 vectors of accumulators that
    /// stay in registers while the inputs stream past.
    const SPARSE_TILE: usize = 4 * LANES;

    #[inline(always)]
    fn sparse_first_generic(layer: &Layer, obs: &[f32], map: super::InputMap, y: &mut [f32]) {
        let (n_in, n_out) = (layer.inputs, layer.outputs);
        let mut nz: Vec<(usize, f32)> = Vec::with_capacity(64);
        for (row, yr) in obs.chunks_exact(n_in).zip(y.chunks_exact_mut(n_out)) {
            // The row's non-zero network inputs, in input order.
            nz.clear();
            let mut keep = |i: usize, v: f32| {
                let xv = map.apply(i, v);
                if xv != 0.0 {
                    nz.push((i, xv));
                }
            };
            let sensors = map.sensors.min(n_in);
            for_each_nonzero(&row[..sensors], &mut keep);
            // Energy and position: mapped first (2x - 1 is zero at 0.5, not at 0).
            for (i, &v) in row.iter().enumerate().skip(sensors) {
                keep(i, v);
            }
            // Each output: its bias, then every kept input's product in input order.
            let mut c0 = 0;
            while c0 + SPARSE_TILE <= n_out {
                let mut acc = [0.0f32; SPARSE_TILE];
                acc.copy_from_slice(&layer.b[c0..c0 + SPARSE_TILE]);
                for &(i, xv) in &nz {
                    let w = &layer.w[i * n_out + c0..i * n_out + c0 + SPARSE_TILE];
                    for (a, &wv) in acc.iter_mut().zip(w) {
                        *a += xv * wv;
                    }
                }
                yr[c0..c0 + SPARSE_TILE].copy_from_slice(&acc);
                c0 += SPARSE_TILE;
            }
            for (c, y) in yr.iter_mut().enumerate().skip(c0) {
                let mut acc = layer.b[c];
                for &(i, xv) in &nz {
                    acc += xv * layer.w[i * n_out + c];
                }
                *y = acc;
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn dense_avx2(layer: &Layer, x: &[f32], rows: usize, y: &mut [f32]) {
        dense_generic(layer, x, rows, y)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn tanh_avx2(y: &mut [f32]) {
        tanh_generic(y)
    }

    #[inline(always)]
    fn tanh_generic(y: &mut [f32]) {
        for v in y.iter_mut() {
            *v = super::tanh(*v);
        }
    }

    #[inline(always)]
    fn dense_generic(layer: &Layer, x: &[f32], rows: usize, y: &mut [f32]) {
        let (n_in, n_out) = (layer.inputs, layer.outputs);
        if n_in > SPARSE_INPUTS {
            for (xr, yr) in x
                .chunks_exact(n_in)
                .zip(y.chunks_exact_mut(n_out))
                .take(rows)
            {
                sparse_row(layer, xr, yr);
            }
            return;
        }
        // The outputs past the last full run of 8 (an action head of 3, a value of 1) as one
        // more run, its weights padded with zeros: vector code for them too, and the padded
        // lanes are simply not stored.
        let tail = n_out % LANES;
        let padded: Vec<f32> = if tail == 0 {
            Vec::new()
        } else {
            let c0 = n_out - tail;
            let mut p = vec![0.0f32; n_in * LANES];
            for i in 0..n_in {
                p[i * LANES..i * LANES + tail]
                    .copy_from_slice(&layer.w[i * n_out + c0..i * n_out + n_out]);
            }
            p
        };
        let mut bias_tail = [0.0f32; LANES];
        bias_tail[..tail].copy_from_slice(&layer.b[n_out - tail..]);
        let full = rows / super::BLOCK * super::BLOCK;
        let mut r = 0;
        while r < full {
            block::<{ super::BLOCK }>(
                layer,
                &padded,
                &bias_tail,
                &x[r * n_in..],
                &mut y[r * n_out..],
            );
            r += super::BLOCK;
        }
        while r < rows {
            block::<1>(
                layer,
                &padded,
                &bias_tail,
                &x[r * n_in..],
                &mut y[r * n_out..],
            );
            r += 1;
        }
    }

    /// Runs of 8 outputs for R rows, `T` runs side by side (`T = 2`: 16 outputs): R x T x 8
    /// accumulators stay in registers while the inputs stream past, each weight vector loaded
    /// once for all R rows and each input broadcast once for all T runs. Every input is added,
    /// zero or not: a zero adds +-0, which changes no sum (the biases are never exactly zero),
    /// and a branch on it, unpredictable on sparse sensor densities, cost more than the work it
    /// saved.
    #[inline(always)]
    fn run<const R: usize, const T: usize>(
        w: &[f32],
        stride: usize,
        c0: usize,
        bias: [&[f32; LANES]; T],
        n_in: usize,
        x: &[f32],
    ) -> [[[f32; LANES]; T]; R] {
        let mut acc = [[[0.0f32; LANES]; T]; R];
        for a in acc.iter_mut() {
            for (t, at) in a.iter_mut().enumerate() {
                *at = *bias[t];
            }
        }
        let xs: [&[f32]; R] = std::array::from_fn(|r| &x[r * n_in..(r + 1) * n_in]);
        for i in 0..n_in {
            let wrow = &w[i * stride + c0..i * stride + c0 + T * LANES];
            let wv: [&[f32; LANES]; T] =
                std::array::from_fn(|t| wrow[t * LANES..(t + 1) * LANES].try_into().unwrap());
            for (a, xr) in acc.iter_mut().zip(&xs) {
                let xv = xr[i];
                for (at, wt) in a.iter_mut().zip(&wv) {
                    for j in 0..LANES {
                        at[j] += xv * wt[j];
                    }
                }
            }
        }
        acc
    }

    #[inline(always)]
    fn block<const R: usize>(
        layer: &Layer,
        padded: &[f32],
        bias_tail: &[f32; LANES],
        x: &[f32],
        y: &mut [f32],
    ) {
        let (n_in, n_out) = (layer.inputs, layer.outputs);
        let bias = |c: usize| -> &[f32; LANES] { layer.b[c..c + LANES].try_into().unwrap() };
        let mut c0 = 0;
        while c0 + 2 * LANES <= n_out {
            let acc = run::<R, 2>(&layer.w, n_out, c0, [bias(c0), bias(c0 + LANES)], n_in, x);
            for (r, a) in acc.iter().enumerate() {
                let out = &mut y[r * n_out + c0..r * n_out + c0 + 2 * LANES];
                out[..LANES].copy_from_slice(&a[0]);
                out[LANES..].copy_from_slice(&a[1]);
            }
            c0 += 2 * LANES;
        }
        if c0 + LANES <= n_out {
            let acc = run::<R, 1>(&layer.w, n_out, c0, [bias(c0)], n_in, x);
            for (r, a) in acc.iter().enumerate() {
                y[r * n_out + c0..r * n_out + c0 + LANES].copy_from_slice(&a[0]);
            }
            c0 += LANES;
        }
        let tail = n_out - c0;
        if tail > 0 {
            let acc = run::<R, 1>(padded, LANES, 0, [bias_tail], n_in, x);
            for (r, a) in acc.iter().enumerate() {
                y[r * n_out + c0..r * n_out + n_out].copy_from_slice(&a[0][..tail]);
            }
        }
    }

    /// A wide, mostly-zero row (a drone's camera): only its non-zero inputs, in input order;
    /// runs of eight zeros are passed over with one test.
    #[inline(always)]
    fn sparse_row(layer: &Layer, x: &[f32], y: &mut [f32]) {
        y.copy_from_slice(&layer.b);
        let n_out = layer.outputs;
        for_each_nonzero(x, |i, xv| {
            for (d, &wv) in y.iter_mut().zip(&layer.w[i * n_out..(i + 1) * n_out]) {
                *d += xv * wv;
            }
        });
    }

    /// `f(i, x[i])` for every non-zero `x[i]`, in order; runs of eight zeros cost one test.
    #[inline(always)]
    pub(super) fn for_each_nonzero(x: &[f32], mut f: impl FnMut(usize, f32)) {
        let mut chunks = x.chunks_exact(LANES);
        let mut i0 = 0;
        for c in &mut chunks {
            if !c.iter().all(|&v| v == 0.0) {
                for (k, &v) in c.iter().enumerate() {
                    if v != 0.0 {
                        f(i0 + k, v);
                    }
                }
            }
            i0 += LANES;
        }
        for (k, &v) in chunks.remainder().iter().enumerate() {
            if v != 0.0 {
                f(i0 + k, v);
            }
        }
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
    pub(crate) means: Vec<f32>,
    /// Input rows gathered from observations (and slot codes).
    pub(crate) input: Vec<f32>,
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
