//! The forward pass's SIMD kernels, in a file of their own (as candle keeps
//! `cpu/kernels.rs` apart from its tensors): the dense layer in register blocks of
//! [`super::BLOCK`] rows, the wide sparse first layer (the drone camera) walked over its
//! non-zero inputs, the input map and tanh over whole rows. Each public entry checks the CPU at
//! run time (`is_x86_feature_detected!`) and calls an `#[target_feature(enable = "avx2,fma")]`
//! build of the same generic code where it can, the `*_generic` build otherwise. Every product is
//! added by a fused multiply-add, rounded once by IEEE 754's definition, so both builds give the
//! same bits; `mlp.rs`'s tests hold the two to each other and to the one-row reference.

use super::Layer;

/// Inputs wider than this are treated as sparse (the drone camera): each row walks only its
/// non-zero inputs. Both paths perform the same additions in the same order.
const SPARSE_INPUTS: usize = 256;
const LANES: usize = 8;

/// Whether this CPU runs the fused multiply-adds in hardware (AVX2 and FMA, x86-64 since
/// 2013).
#[cfg(target_arch = "x86_64")]
fn has_fma() -> bool {
    std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
}

/// `y = x W + b` for `rows` rows, dispatched to an AVX2 + FMA build of the same code where
/// the CPU has it. Every product is added by a fused multiply-add (`mul_add`), which IEEE 754
/// defines as rounded once: one instruction where the CPU has FMA and the same bits from
/// libm's `fmaf` where it has not, so every machine computes the same actions (only slower
/// without it).
pub fn dense(layer: &Layer, x: &[f32], rows: usize, y: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    {
        if has_fma() {
            // SAFETY: the CPU supports AVX2 and FMA, checked just above.
            return unsafe { dense_avx2(layer, x, rows, y) };
        }
    }
    dense_generic(layer, x, rows, y)
}

/// Every row's network inputs ([`super::InputMap::extend`]) appended to `out`, in an AVX2
/// build where the CPU has it (plain multiplies and adds: the same bits either way).
pub fn map_rows<'a>(
    rows: impl Iterator<Item = &'a [f32]>,
    d: usize,
    map: super::InputMap,
    out: &mut Vec<f32>,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if has_fma() {
            // SAFETY: as above.
            return unsafe { map_rows_avx2(rows, d, map, out) };
        }
    }
    map_rows_generic(rows, d, map, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn map_rows_avx2<'a>(
    rows: impl Iterator<Item = &'a [f32]>,
    d: usize,
    map: super::InputMap,
    out: &mut Vec<f32>,
) {
    map_rows_generic(rows, d, map, out)
}

#[inline(always)]
fn map_rows_generic<'a>(
    rows: impl Iterator<Item = &'a [f32]>,
    d: usize,
    map: super::InputMap,
    out: &mut Vec<f32>,
) {
    for row in rows {
        assert_eq!(row.len(), d, "an input row is not {d} values");
        map.extend(out, row);
    }
}

pub fn tanh_all(y: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    {
        if has_fma() {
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
pub fn sparse_first<'a>(
    layer: &Layer,
    obs: impl Iterator<Item = &'a [f32]>,
    map: super::InputMap,
    y: &mut [f32],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if has_fma() {
            // SAFETY: as above.
            return unsafe { sparse_first_avx2(layer, obs, map, y) };
        }
    }
    sparse_first_generic(layer, obs, map, y)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn sparse_first_avx2<'a>(
    layer: &Layer,
    obs: impl Iterator<Item = &'a [f32]>,
    map: super::InputMap,
    y: &mut [f32],
) {
    sparse_first_generic(layer, obs, map, y)
}

/// Outputs summed together over a row's non-zero inputs: 4 vectors of accumulators that
/// stay in registers while the inputs stream past.
const SPARSE_TILE: usize = 4 * LANES;

#[inline(always)]
pub(super) fn sparse_first_generic<'a>(
    layer: &Layer,
    obs: impl Iterator<Item = &'a [f32]>,
    map: super::InputMap,
    y: &mut [f32],
) {
    let (n_in, n_out) = (layer.inputs, layer.outputs);
    let mut nz: Vec<(usize, f32)> = Vec::with_capacity(64);
    for (row, yr) in obs.zip(y.chunks_exact_mut(n_out)) {
        assert_eq!(row.len(), n_in, "an input row is not {n_in} values");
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
        while c0 + 2 * SPARSE_TILE <= n_out {
            sparse_tile::<{ 2 * SPARSE_TILE }>(layer, &nz, c0, yr);
            c0 += 2 * SPARSE_TILE;
        }
        while c0 + SPARSE_TILE <= n_out {
            sparse_tile::<SPARSE_TILE>(layer, &nz, c0, yr);
            c0 += SPARSE_TILE;
        }
        for (c, y) in yr.iter_mut().enumerate().skip(c0) {
            let mut acc = layer.b[c];
            for &(i, xv) in &nz {
                acc = xv.mul_add(layer.w[i * n_out + c], acc);
            }
            *y = acc;
        }
    }
}

/// Outputs `c0..c0 + W` of one row from its non-zero inputs `nz`: W / 8 accumulator vectors,
/// as many independent chains of multiply-adds (8 for a 64-wide layer).
#[inline(always)]
fn sparse_tile<const W: usize>(layer: &Layer, nz: &[(usize, f32)], c0: usize, yr: &mut [f32]) {
    let n_out = layer.outputs;
    let mut acc = [0.0f32; W];
    acc.copy_from_slice(&layer.b[c0..c0 + W]);
    for &(i, xv) in nz {
        let w = &layer.w[i * n_out + c0..i * n_out + c0 + W];
        for (a, &wv) in acc.iter_mut().zip(w) {
            *a = xv.mul_add(wv, *a);
        }
    }
    yr[c0..c0 + W].copy_from_slice(&acc);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dense_avx2(layer: &Layer, x: &[f32], rows: usize, y: &mut [f32]) {
    dense_generic(layer, x, rows, y)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn tanh_avx2(y: &mut [f32]) {
    tanh_generic(y)
}

#[inline(always)]
pub(super) fn tanh_generic(y: &mut [f32]) {
    for v in y.iter_mut() {
        *v = super::tanh(*v);
    }
}

#[inline(always)]
pub(super) fn dense_generic(layer: &Layer, x: &[f32], rows: usize, y: &mut [f32]) {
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
        block::<{ super::BLOCK }, 2>(
            layer,
            &padded,
            &bias_tail,
            &x[r * n_in..],
            &mut y[r * n_out..],
        );
        r += super::BLOCK;
    }
    // The last rows in one smaller block, wider in outputs the fewer its rows: each
    // accumulator is a chain of dependent multiply-adds, and a lone row with only two of
    // them waits on the latency of each (a robot's batch of one, and a policy's last rows).
    let (x, y) = (&x[r * n_in..], &mut y[r * n_out..]);
    match rows - r {
        3 => block::<3, 2>(layer, &padded, &bias_tail, x, y),
        2 => block::<2, 4>(layer, &padded, &bias_tail, x, y),
        1 => block::<1, 4>(layer, &padded, &bias_tail, x, y),
        _ => {}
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
    if n_in == 0 {
        return acc;
    }
    // Checked once here, so that the loop below indexes without a test per load (bounds
    // checks and the registers they hold were a third of this loop's instructions).
    assert!(x.len() >= R * n_in, "{R} rows of {n_in} inputs");
    assert!(c0 + T * LANES <= stride && w.len() >= (n_in - 1) * stride + c0 + T * LANES);
    for i in 0..n_in {
        // SAFETY: i * stride + c0 + T * LANES <= (n_in - 1) * stride + c0 + T * LANES <=
        // w.len(), and r * n_in + i < R * n_in <= x.len(), both asserted above.
        let wrow = unsafe { w.get_unchecked(i * stride + c0..i * stride + c0 + T * LANES) };
        let wv: [&[f32; LANES]; T] =
            std::array::from_fn(|t| wrow[t * LANES..(t + 1) * LANES].try_into().unwrap());
        for (r, a) in acc.iter_mut().enumerate() {
            let xv = unsafe { *x.get_unchecked(r * n_in + i) };
            for (at, wt) in a.iter_mut().zip(&wv) {
                for j in 0..LANES {
                    at[j] = xv.mul_add(wt[j], at[j]);
                }
            }
        }
    }
    acc
}

/// R rows through a layer, `T` runs of 8 outputs at a time (R x T accumulator vectors).
#[inline(always)]
fn block<const R: usize, const T: usize>(
    layer: &Layer,
    padded: &[f32],
    bias_tail: &[f32; LANES],
    x: &[f32],
    y: &mut [f32],
) {
    let (n_in, n_out) = (layer.inputs, layer.outputs);
    let bias = |c: usize| -> &[f32; LANES] { layer.b[c..c + LANES].try_into().unwrap() };
    let mut c0 = 0;
    while c0 + T * LANES <= n_out {
        let biases: [&[f32; LANES]; T] = std::array::from_fn(|t| bias(c0 + t * LANES));
        let acc = run::<R, T>(&layer.w, n_out, c0, biases, n_in, x);
        for (r, a) in acc.iter().enumerate() {
            let out = &mut y[r * n_out + c0..r * n_out + c0 + T * LANES];
            for (o, at) in out.chunks_exact_mut(LANES).zip(a) {
                o.copy_from_slice(at);
            }
        }
        c0 += T * LANES;
    }
    while c0 + LANES <= n_out {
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
            *d = xv.mul_add(wv, *d);
        }
    });
}

/// `f(i, x[i])` for every non-zero `x[i]`, in order; runs of 32 zeros cost one test.
#[inline(always)]
pub(super) fn for_each_nonzero(x: &[f32], mut f: impl FnMut(usize, f32)) {
    const RUN: usize = 4 * LANES;
    let mut runs = x.chunks_exact(RUN);
    let mut i0 = 0;
    for run in &mut runs {
        if !super::all_zero(run) {
            for (k, c) in run.chunks_exact(LANES).enumerate() {
                if super::all_zero(c) {
                    continue;
                }
                for (j, &v) in c.iter().enumerate() {
                    if v != 0.0 {
                        f(i0 + k * LANES + j, v);
                    }
                }
            }
        }
        i0 += RUN;
    }
    let mut chunks = runs.remainder().chunks_exact(LANES);
    for c in &mut chunks {
        if !super::all_zero(c) {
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
