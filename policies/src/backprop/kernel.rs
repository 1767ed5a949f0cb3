//! The two loops every pass is made of, as axpy updates over contiguous outputs (vectorised,
//! each output's sum in input order), dispatched to an AVX2 build where the CPU has it. Plain
//! multiplies and adds, never fused, so both builds compute the same bits.
//!
//! In a file of its own (as candle keeps `cpu/kernels.rs` apart from its tensors): `backprop.rs`
//! reads as the passes and Adam, this file as their arithmetic. The CPU is checked at run time
//! (`is_x86_feature_detected!`) and an `#[target_feature(enable = "avx2")]` build of the same
//! generic code called where it can.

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
unsafe fn affine_avx2(w: &[f32], b: &[f32], inputs: usize, x: &[f32], rows: usize, y: &mut [f32]) {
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
    assert!(w.len() == inputs * outputs && x.len() == rows * inputs && y.len() == rows * outputs);
    let mut nz: Vec<(usize, f32)> = Vec::with_capacity(inputs);
    let sparse = inputs > SPARSE_INPUTS;
    // Dense rows two at a time, sharing each row of `w` they read, as `outer_generic` pairs its
    // inputs: a row's zero input adds 0 x w to its sums, which changes no bit while w is
    // finite, since adding +-0 leaves every value but -0 as it is, and no sum holds -0 (a
    // bias is never -0: initialised from a non-zero draw or +0, Adam's x - u gives +0 where it
    // gives zero).
    let paired = if sparse || outputs % TILE != 0 {
        0
    } else {
        rows / 2
    };
    for p in 0..paired {
        let (x0, x1) = x[2 * p * inputs..(2 * p + 2) * inputs].split_at(inputs);
        let (y0, y1) = y[2 * p * outputs..(2 * p + 2) * outputs].split_at_mut(outputs);
        y0.copy_from_slice(b);
        y1.copy_from_slice(b);
        for o0 in (0..outputs).step_by(TILE) {
            pair_tile_sum(
                &mut y0[o0..o0 + TILE],
                &mut y1[o0..o0 + TILE],
                x0,
                x1,
                w,
                outputs,
                o0,
            );
        }
    }
    let done = 2 * paired;
    let rest = x[done * inputs..].chunks_exact(inputs);
    for (xr, yr) in rest.zip(y[done * outputs..].chunks_exact_mut(outputs)) {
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
    assert!(x.len() == rows * inputs && d.len() == rows * outputs && g.len() == inputs * outputs);
    if inputs > SPARSE_INPUTS {
        // The camera: most columns are empty. Each column's non-zero rows, in row order, are
        // gathered by one pass over x in memory order (a column-by-column scan would read
        // x with a stride of `inputs`, one cache line a value): counted, then placed.
        let mut start = vec![0usize; inputs + 1];
        for xr in x.chunks_exact(inputs) {
            for (i, &v) in xr.iter().enumerate() {
                start[i + 1] += (v != 0.0) as usize;
            }
        }
        for i in 0..inputs {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut nz = vec![(0usize, 0.0f32); start[inputs]];
        for (r, xr) in x.chunks_exact(inputs).enumerate() {
            for (i, &v) in xr.iter().enumerate() {
                if v != 0.0 {
                    nz[fill[i]] = (r, v);
                    fill[i] += 1;
                }
            }
        }
        for (i, gi) in g.chunks_exact_mut(outputs).enumerate() {
            let col = &nz[start[i]..start[i + 1]];
            if col.is_empty() {
                continue;
            }
            for (o0, acc) in (0..outputs).step_by(TILE).zip(gi.chunks_mut(TILE)) {
                tile_sum(acc, col.iter().copied(), d, outputs, o0);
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
    // Two inputs at a time share each row of `d` they read (half the loads of one at a time).
    // A row where one of the two is zero adds 0 x d to that one's sums, which changes no bit
    // while d is finite:
    // a sum started at +0 never becomes -0, and adding +-0 leaves any other value as it is.
    let mut pairs = xt
        .chunks_exact(2 * rows)
        .zip(g.chunks_exact_mut(2 * outputs));
    for (cols, gi) in &mut pairs {
        let (c0, c1) = cols.split_at(rows);
        let (g0, g1) = gi.split_at_mut(outputs);
        for o0 in (0..outputs).step_by(TILE) {
            let n = TILE.min(outputs - o0);
            let (a0, a1) = (&mut g0[o0..o0 + n], &mut g1[o0..o0 + n]);
            if n == TILE {
                pair_tile_sum(a0, a1, c0, c1, d, outputs, o0);
            } else {
                for (r, (&v0, &v1)) in c0.iter().zip(c1).enumerate() {
                    let row = &d[r * outputs + o0..r * outputs + o0 + n];
                    if v0 != 0.0 {
                        axpy(v0, row, a0);
                    }
                    if v1 != 0.0 {
                        axpy(v1, row, a1);
                    }
                }
            }
        }
    }
    if inputs % 2 == 1 {
        let col = &xt[(inputs - 1) * rows..];
        let gi = &mut g[(inputs - 1) * outputs..];
        for (o0, acc) in (0..outputs).step_by(TILE).zip(gi.chunks_mut(TILE)) {
            let terms = col.iter().copied().enumerate().filter(|p| p.1 != 0.0);
            tile_sum(acc, terms, d, outputs, o0);
        }
    }
}

/// `a0[t] += sum_r c0[r] d[r][o0 + t]` and the same for `a1` and `c1`, one full tile of each
/// in registers, rows in order; a row where both inputs are zero is skipped.
#[inline(always)]
fn pair_tile_sum(
    a0: &mut [f32],
    a1: &mut [f32],
    c0: &[f32],
    c1: &[f32],
    d: &[f32],
    stride: usize,
    o0: usize,
) {
    let mut r0 = [0.0f32; TILE];
    let mut r1 = [0.0f32; TILE];
    r0.copy_from_slice(a0);
    r1.copy_from_slice(a1);
    for (r, (&v0, &v1)) in c0.iter().zip(c1).enumerate() {
        if v0 == 0.0 && v1 == 0.0 {
            continue;
        }
        let row = &d[r * stride + o0..r * stride + o0 + TILE];
        for t in 0..TILE {
            r0[t] += v0 * row[t];
            r1[t] += v1 * row[t];
        }
    }
    a0.copy_from_slice(&r0);
    a1.copy_from_slice(&r1);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` normal draws, about a third of them 0 (the zero inputs the kernels skip).
    fn inputs_with_zeros(noise: &mut crate::Noise, n: usize) -> Vec<f32> {
        (0..n)
            .map(|_| {
                let v = noise.normal();
                if noise.uniform() < 0.33 { 0.0 } else { v }
            })
            .collect()
    }

    /// The weight gradient's kernels give the bits of the plainest loop: for each input and
    /// output, the rows' products added in row order, zero inputs skipped. On widths that
    /// cover the paired full tiles (64 outputs), a part tile (70) and an odd input left over
    /// (33 inputs), with a third of the inputs zero, and on the sparse camera path (300).
    #[test]
    fn outer_products_equal_the_plain_loop_bit_for_bit() {
        let mut noise = crate::Noise::new(9);
        for (rows, inputs, outputs) in [(37, 33, 64), (16, 8, 70), (5, 300, 32), (3, 1, 40)] {
            let x = inputs_with_zeros(&mut noise, rows * inputs);
            let d: Vec<f32> = (0..rows * outputs).map(|_| noise.normal()).collect();
            let start: Vec<f32> = (0..inputs * outputs).map(|_| noise.normal()).collect();
            let mut want = start.clone();
            for i in 0..inputs {
                for o in 0..outputs {
                    for r in 0..rows {
                        let v = x[r * inputs + i];
                        if v != 0.0 {
                            want[i * outputs + o] += v * d[r * outputs + o];
                        }
                    }
                }
            }
            let mut got = start.clone();
            outer_accumulate(&x, &d, rows, inputs, outputs, &mut got);
            let mut generic = start;
            outer_generic(&x, &d, rows, inputs, outputs, &mut generic);
            for (k, ((g, w), e)) in got.iter().zip(&want).zip(&generic).enumerate() {
                assert_eq!(g.to_bits(), w.to_bits(), "{rows}x{inputs}x{outputs} [{k}]");
                assert_eq!(
                    e.to_bits(),
                    w.to_bits(),
                    "generic {rows}x{inputs}x{outputs} [{k}]"
                );
            }
        }
    }

    /// The forward pass's affine map gives the bits of the plainest loop: each row's output
    /// is its bias, then the non-zero inputs' products added in input order; on an odd row
    /// count (the pair path and the one left), a part tile (40 outputs), the sparse path and
    /// the zero-bias entry.
    #[test]
    fn affine_maps_equal_the_plain_loop_bit_for_bit() {
        let mut noise = crate::Noise::new(4);
        for (rows, inputs, outputs) in [(7, 27, 64), (6, 64, 40), (3, 300, 32), (1, 5, 64)] {
            let x = inputs_with_zeros(&mut noise, rows * inputs);
            let w: Vec<f32> = (0..inputs * outputs).map(|_| noise.normal()).collect();
            let b: Vec<f32> = (0..outputs).map(|_| noise.normal()).collect();
            for bias in [b.clone(), vec![0.0; outputs]] {
                let mut want = vec![0.0f32; rows * outputs];
                for r in 0..rows {
                    for o in 0..outputs {
                        let mut acc = bias[o];
                        for i in 0..inputs {
                            let v = x[r * inputs + i];
                            if v != 0.0 {
                                acc += v * w[i * outputs + o];
                            }
                        }
                        want[r * outputs + o] = acc;
                    }
                }
                let mut got = vec![0.0f32; rows * outputs];
                affine(&w, &bias, inputs, &x, rows, &mut got);
                let mut generic = vec![0.0f32; rows * outputs];
                affine_generic(&w, &bias, inputs, &x, rows, &mut generic);
                for (k, ((g, e), t)) in got.iter().zip(&generic).zip(&want).enumerate() {
                    assert_eq!(g.to_bits(), t.to_bits(), "{rows}x{inputs}x{outputs} [{k}]");
                    assert_eq!(e.to_bits(), t.to_bits(), "generic [{k}]");
                }
            }
        }
    }
}
