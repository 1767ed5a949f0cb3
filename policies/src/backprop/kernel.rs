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
    assert!(x.len() == rows * inputs && d.len() == rows * outputs && g.len() == inputs * outputs);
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
