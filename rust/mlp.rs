//! Inference-only forward pass of a small multilayer perceptron whose weights live in
//! someone else's memory (a torch module's parameters): `y = act(x Wᵀ + b)` per layer,
//! with `W` stored `(out, in)` row-major as torch stores it.

use crate::error::{CoreError, CoreResult};
use crate::fastmath::fast_tanh;

/// Elementwise activation after a layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Activation {
    Identity,
    Tanh,
    Relu,
}

impl Activation {
    pub fn parse(s: &str) -> CoreResult<Self> {
        match s {
            "identity" => Ok(Activation::Identity),
            "tanh" => Ok(Activation::Tanh),
            "relu" => Ok(Activation::Relu),
            _ => Err(CoreError::value(format!(
                "activation must be 'identity', 'tanh' or 'relu', got {s:?}"
            ))),
        }
    }
}

/// A borrowed dense layer.
#[derive(Debug, Clone, Copy)]
pub struct Dense<'a> {
    pub weight: &'a [f32],
    pub bias: Option<&'a [f32]>,
    pub n_in: usize,
    pub n_out: usize,
    pub activation: Activation,
}

/// Checks that consecutive layers fit together and that every slice has its size.
pub fn check_layers(layers: &[Dense<'_>]) -> CoreResult<()> {
    if layers.is_empty() {
        return Err(CoreError::value("the MLP has no Linear layer"));
    }
    for (k, l) in layers.iter().enumerate() {
        if l.weight.len() != l.n_in * l.n_out {
            return Err(CoreError::value(format!(
                "layer {k}: weight must have shape ({}, {}), got {} values",
                l.n_out,
                l.n_in,
                l.weight.len()
            )));
        }
        if let Some(b) = l.bias {
            if b.len() != l.n_out {
                return Err(CoreError::value(format!(
                    "layer {k}: bias must have {} values, got {}",
                    l.n_out,
                    b.len()
                )));
            }
        }
        if k > 0 && layers[k - 1].n_out != l.n_in {
            return Err(CoreError::value(format!(
                "layer {k} takes {} inputs but layer {} gives {}",
                l.n_in,
                k - 1,
                layers[k - 1].n_out
            )));
        }
    }
    Ok(())
}

/// `a·b + c`, fused when the caller is compiled with FMA.
#[inline(always)]
fn madd<const FMA: bool>(a: f32, b: f32, c: f32) -> f32 {
    if FMA {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

#[inline(always)]
fn hsum(a: [f32; 8]) -> f32 {
    ((a[0] + a[4]) + (a[1] + a[5])) + ((a[2] + a[6]) + (a[3] + a[7]))
}

/// `y = x Wᵀ + b` for `rows` rows, four input rows per pass over each weight row so that
/// every weight load feeds four multiply-adds.
#[inline(always)]
fn dense<const FMA: bool>(l: &Dense<'_>, x: &[f32], rows: usize, y: &mut [f32]) {
    let (n_in, n_out) = (l.n_in, l.n_out);
    let split = n_in - n_in % 8;
    let mut i = 0;
    while i + 4 <= rows {
        let x0 = &x[i * n_in..(i + 1) * n_in];
        let x1 = &x[(i + 1) * n_in..(i + 2) * n_in];
        let x2 = &x[(i + 2) * n_in..(i + 3) * n_in];
        let x3 = &x[(i + 3) * n_in..(i + 4) * n_in];
        for o in 0..n_out {
            let wr = &l.weight[o * n_in..(o + 1) * n_in];
            let (mut a0, mut a1, mut a2, mut a3) =
                ([0.0f32; 8], [0.0f32; 8], [0.0f32; 8], [0.0f32; 8]);
            for ((((wv, v0), v1), v2), v3) in wr[..split]
                .chunks_exact(8)
                .zip(x0[..split].chunks_exact(8))
                .zip(x1[..split].chunks_exact(8))
                .zip(x2[..split].chunks_exact(8))
                .zip(x3[..split].chunks_exact(8))
            {
                for k in 0..8 {
                    a0[k] = madd::<FMA>(v0[k], wv[k], a0[k]);
                    a1[k] = madd::<FMA>(v1[k], wv[k], a1[k]);
                    a2[k] = madd::<FMA>(v2[k], wv[k], a2[k]);
                    a3[k] = madd::<FMA>(v3[k], wv[k], a3[k]);
                }
            }
            let mut s = [hsum(a0), hsum(a1), hsum(a2), hsum(a3)];
            for k in split..n_in {
                s[0] = madd::<FMA>(x0[k], wr[k], s[0]);
                s[1] = madd::<FMA>(x1[k], wr[k], s[1]);
                s[2] = madd::<FMA>(x2[k], wr[k], s[2]);
                s[3] = madd::<FMA>(x3[k], wr[k], s[3]);
            }
            let bias = l.bias.map_or(0.0, |b| b[o]);
            for (r, v) in s.iter().enumerate() {
                y[(i + r) * n_out + o] = v + bias;
            }
        }
        i += 4;
    }
    for i in i..rows {
        let xr = &x[i * n_in..(i + 1) * n_in];
        for o in 0..n_out {
            let wr = &l.weight[o * n_in..(o + 1) * n_in];
            let mut a = [0.0f32; 8];
            for (wv, v) in wr[..split].chunks_exact(8).zip(xr[..split].chunks_exact(8)) {
                for k in 0..8 {
                    a[k] = madd::<FMA>(v[k], wv[k], a[k]);
                }
            }
            let mut s = hsum(a);
            for k in split..n_in {
                s = madd::<FMA>(xr[k], wr[k], s);
            }
            y[i * n_out + o] = s + l.bias.map_or(0.0, |b| b[o]);
        }
    }
}

#[inline(always)]
fn apply(activation: Activation, v: &mut [f32]) {
    match activation {
        Activation::Identity => {}
        Activation::Tanh => v.iter_mut().for_each(|x| *x = fast_tanh(*x)),
        Activation::Relu => v.iter_mut().for_each(|x| *x = x.max(0.0)),
    }
}

/// The kernel [`forward`] runs on this CPU: `"avx2+fma"` (row-tiled from 16 rows) or
/// `"generic"`.
pub fn kernel() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if crate::fastmath::has_avx2_fma() {
            return "avx2+fma";
        }
    }
    "generic"
}

/// Runs `rows` inputs `x` (`rows × n_in` of the first layer) through `layers` into `out`
/// (`rows × n_out` of the last layer).
pub fn forward(layers: &[Dense<'_>], x: &[f32], rows: usize, out: &mut [f32]) -> CoreResult<()> {
    check_layers(layers)?;
    let n_in = layers[0].n_in;
    let n_out = layers[layers.len() - 1].n_out;
    if x.len() != rows * n_in {
        return Err(CoreError::value(format!(
            "x must have shape ({rows}, {n_in}), got {} values",
            x.len()
        )));
    }
    if out.len() != rows * n_out {
        return Err(CoreError::value(format!(
            "out must have shape ({rows}, {n_out}), got {} values",
            out.len()
        )));
    }
    #[cfg(target_arch = "x86_64")]
    {
        if crate::fastmath::has_avx2_fma() {
            // SAFETY: the CPU supports the features the functions are compiled for.
            if rows >= avx2::TILE {
                unsafe { avx2::forward_tiled(layers, x, rows, out) };
            } else {
                unsafe { forward_avx2_fma(layers, x, rows, out) };
            }
            return Ok(());
        }
    }
    forward_impl::<false>(layers, x, rows, out);
    Ok(())
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn forward_avx2_fma(layers: &[Dense<'_>], x: &[f32], rows: usize, out: &mut [f32]) {
    let last = layers.len() - 1;
    let mut current: Vec<f32> = Vec::new();
    for (k, l) in layers.iter().enumerate() {
        let input: &[f32] = if k == 0 { x } else { &current };
        if k == last {
            avx2::dense(l, input, rows, out);
            avx2::activate(l.activation, out);
        } else {
            let mut next = vec![0.0f32; rows * l.n_out];
            avx2::dense(l, input, rows, &mut next);
            avx2::activate(l.activation, &mut next);
            current = next;
        }
    }
}

/// Explicit AVX2 + FMA kernels (selected at run time when the CPU has them).
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{Activation, Dense};
    use crate::fastmath::fast_tanh;
    use std::arch::x86_64::*;

    /// Lane masks for loading the last `n % 8` values of a row.
    const TAIL: [i32; 16] = [-1, -1, -1, -1, -1, -1, -1, -1, 0, 0, 0, 0, 0, 0, 0, 0];

    /// Sums of four 8-lane accumulators, as the four lanes of one 4-lane vector.
    #[inline(always)]
    unsafe fn hsum4(a0: __m256, a1: __m256, a2: __m256, a3: __m256) -> __m128 {
        let t0 = _mm256_hadd_ps(a0, a1);
        let t1 = _mm256_hadd_ps(a2, a3);
        let t2 = _mm256_hadd_ps(t0, t1);
        _mm_add_ps(_mm256_castps256_ps128(t2), _mm256_extractf128_ps(t2, 1))
    }

    /// `y = x Wᵀ + b`, four rows of `x` per pass over each weight row.
    ///
    /// SAFETY: the caller checked the shapes (`x` rows × n_in, `y` rows × n_out) and that
    /// the CPU has AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn dense(l: &Dense<'_>, x: &[f32], rows: usize, y: &mut [f32]) {
        let (n_in, n_out) = (l.n_in, l.n_out);
        let full = n_in / 8 * 8;
        let rem = n_in - full;
        let mask = _mm256_loadu_si256(TAIL.as_ptr().add(8 - rem) as *const __m256i);
        let w = l.weight.as_ptr();
        let xp = x.as_ptr();
        let yp = y.as_mut_ptr();
        let mut i = 0;
        while i + 4 <= rows {
            let (x0, x1, x2, x3) = (
                xp.add(i * n_in),
                xp.add((i + 1) * n_in),
                xp.add((i + 2) * n_in),
                xp.add((i + 3) * n_in),
            );
            for o in 0..n_out {
                let wr = w.add(o * n_in);
                let (mut a0, mut a1, mut a2, mut a3) = (
                    _mm256_setzero_ps(),
                    _mm256_setzero_ps(),
                    _mm256_setzero_ps(),
                    _mm256_setzero_ps(),
                );
                let mut k = 0;
                while k < full {
                    let wv = _mm256_loadu_ps(wr.add(k));
                    a0 = _mm256_fmadd_ps(_mm256_loadu_ps(x0.add(k)), wv, a0);
                    a1 = _mm256_fmadd_ps(_mm256_loadu_ps(x1.add(k)), wv, a1);
                    a2 = _mm256_fmadd_ps(_mm256_loadu_ps(x2.add(k)), wv, a2);
                    a3 = _mm256_fmadd_ps(_mm256_loadu_ps(x3.add(k)), wv, a3);
                    k += 8;
                }
                if rem > 0 {
                    let wv = _mm256_maskload_ps(wr.add(k), mask);
                    a0 = _mm256_fmadd_ps(_mm256_maskload_ps(x0.add(k), mask), wv, a0);
                    a1 = _mm256_fmadd_ps(_mm256_maskload_ps(x1.add(k), mask), wv, a1);
                    a2 = _mm256_fmadd_ps(_mm256_maskload_ps(x2.add(k), mask), wv, a2);
                    a3 = _mm256_fmadd_ps(_mm256_maskload_ps(x3.add(k), mask), wv, a3);
                }
                let mut s = [0.0f32; 4];
                _mm_storeu_ps(s.as_mut_ptr(), hsum4(a0, a1, a2, a3));
                let bias = l.bias.map_or(0.0, |b| b[o]);
                for (r, v) in s.iter().enumerate() {
                    *yp.add((i + r) * n_out + o) = v + bias;
                }
            }
            i += 4;
        }
        while i < rows {
            let xr = xp.add(i * n_in);
            for o in 0..n_out {
                let wr = w.add(o * n_in);
                let mut a = _mm256_setzero_ps();
                let mut k = 0;
                while k < full {
                    a = _mm256_fmadd_ps(_mm256_loadu_ps(xr.add(k)), _mm256_loadu_ps(wr.add(k)), a);
                    k += 8;
                }
                if rem > 0 {
                    a = _mm256_fmadd_ps(
                        _mm256_maskload_ps(xr.add(k), mask),
                        _mm256_maskload_ps(wr.add(k), mask),
                        a,
                    );
                }
                let z = _mm256_setzero_ps();
                let s = _mm_cvtss_f32(hsum4(a, z, z, z));
                *yp.add(i * n_out + o) = s + l.bias.map_or(0.0, |b| b[o]);
            }
            i += 1;
        }
    }

    /// Rows per tile of the tiled kernel (two 8-lane vectors).
    pub const TILE: usize = 16;

    /// Forward pass over tiles of `TILE` rows held feature-major (`tile[k * TILE + r]` is
    /// feature k of row r), so that each weight is broadcast once per tile and every
    /// multiply-add is a full vector without horizontal sums.
    ///
    /// SAFETY: the caller checked the shapes and that the CPU has AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn forward_tiled(layers: &[Dense<'_>], x: &[f32], rows: usize, out: &mut [f32]) {
        let width = layers
            .iter()
            .map(|l| l.n_in.max(l.n_out))
            .max()
            .unwrap_or(0);
        let (mut a, mut b) = (vec![0.0f32; width * TILE], vec![0.0f32; width * TILE]);
        let n_in = layers[0].n_in;
        let n_out = layers[layers.len() - 1].n_out;
        let mut r0 = 0;
        while r0 < rows {
            let nr = (rows - r0).min(TILE);
            for (r, row) in x[r0 * n_in..(r0 + nr) * n_in]
                .chunks_exact(n_in)
                .enumerate()
            {
                for (k, v) in row.iter().enumerate() {
                    a[k * TILE + r] = *v;
                }
            }
            if nr < TILE {
                for k in 0..n_in {
                    a[k * TILE + nr..(k + 1) * TILE].fill(0.0);
                }
            }
            for l in layers {
                dense_tile(l, &a, &mut b);
                activate(l.activation, &mut b[..l.n_out * TILE]);
                std::mem::swap(&mut a, &mut b);
            }
            for (r, row) in out[r0 * n_out..(r0 + nr) * n_out]
                .chunks_exact_mut(n_out)
                .enumerate()
            {
                for (o, v) in row.iter_mut().enumerate() {
                    *v = a[o * TILE + r];
                }
            }
            r0 += TILE;
        }
    }

    /// One layer on a feature-major tile: `y[o] = b[o] + Σ_k W[o, k] x[k]`, four outputs at
    /// a time (eight accumulators).
    ///
    /// SAFETY: `x` holds `n_in × TILE` and `y` `n_out × TILE` values; AVX2 + FMA.
    #[target_feature(enable = "avx2,fma")]
    unsafe fn dense_tile(l: &Dense<'_>, x: &[f32], y: &mut [f32]) {
        let (n_in, n_out) = (l.n_in, l.n_out);
        let (w, xp, yp) = (l.weight.as_ptr(), x.as_ptr(), y.as_mut_ptr());
        let bias = |o: usize| _mm256_set1_ps(l.bias.map_or(0.0, |b| b[o]));
        let mut o = 0;
        while o + 4 <= n_out {
            let mut acc = [_mm256_setzero_ps(); 8];
            for j in 0..4 {
                acc[2 * j] = bias(o + j);
                acc[2 * j + 1] = acc[2 * j];
            }
            for k in 0..n_in {
                let x0 = _mm256_loadu_ps(xp.add(k * TILE));
                let x1 = _mm256_loadu_ps(xp.add(k * TILE + 8));
                for j in 0..4 {
                    let wv = _mm256_broadcast_ss(&*w.add((o + j) * n_in + k));
                    acc[2 * j] = _mm256_fmadd_ps(wv, x0, acc[2 * j]);
                    acc[2 * j + 1] = _mm256_fmadd_ps(wv, x1, acc[2 * j + 1]);
                }
            }
            for j in 0..4 {
                _mm256_storeu_ps(yp.add((o + j) * TILE), acc[2 * j]);
                _mm256_storeu_ps(yp.add((o + j) * TILE + 8), acc[2 * j + 1]);
            }
            o += 4;
        }
        while o < n_out {
            let (mut a0, mut a1) = (bias(o), bias(o));
            for k in 0..n_in {
                let wv = _mm256_broadcast_ss(&*w.add(o * n_in + k));
                a0 = _mm256_fmadd_ps(wv, _mm256_loadu_ps(xp.add(k * TILE)), a0);
                a1 = _mm256_fmadd_ps(wv, _mm256_loadu_ps(xp.add(k * TILE + 8)), a1);
            }
            _mm256_storeu_ps(yp.add(o * TILE), a0);
            _mm256_storeu_ps(yp.add(o * TILE + 8), a1);
            o += 1;
        }
    }

    /// tanh of 8 lanes, the same formula as [`fast_tanh`].
    #[inline(always)]
    unsafe fn tanh8(x: __m256) -> __m256 {
        let sign = _mm256_set1_ps(-0.0);
        let a = _mm256_min_ps(_mm256_andnot_ps(sign, x), _mm256_set1_ps(9.0));
        let two_a = _mm256_add_ps(a, a);
        let y = _mm256_mul_ps(two_a, _mm256_set1_ps(std::f32::consts::LOG2_E));
        let magic = _mm256_set1_ps(12_582_912.0);
        let shifted = _mm256_add_ps(y, magic);
        let kf = _mm256_sub_ps(shifted, magic);
        let r = _mm256_fnmadd_ps(kf, _mm256_set1_ps(std::f32::consts::LN_2), two_a);
        let mut p = _mm256_set1_ps(1.0 / 720.0);
        for c in [1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0] {
            p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(c));
        }
        let k = _mm256_add_epi32(
            _mm256_sub_epi32(_mm256_castps_si256(shifted), _mm256_set1_epi32(0x4B40_0000)),
            _mm256_set1_epi32(127),
        );
        let e = _mm256_mul_ps(p, _mm256_castsi256_ps(_mm256_slli_epi32(k, 23)));
        let one = _mm256_set1_ps(1.0);
        let t = _mm256_sub_ps(
            one,
            _mm256_div_ps(_mm256_set1_ps(2.0), _mm256_add_ps(e, one)),
        );
        _mm256_or_ps(t, _mm256_and_ps(x, sign))
    }

    /// Applies `activation` in place.
    ///
    /// SAFETY: the CPU has AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn activate(activation: Activation, v: &mut [f32]) {
        match activation {
            Activation::Identity => {}
            Activation::Relu => v.iter_mut().for_each(|x| *x = x.max(0.0)),
            Activation::Tanh => {
                let mut chunks = v.chunks_exact_mut(8);
                for c in &mut chunks {
                    _mm256_storeu_ps(c.as_mut_ptr(), tanh8(_mm256_loadu_ps(c.as_ptr())));
                }
                chunks
                    .into_remainder()
                    .iter_mut()
                    .for_each(|x| *x = fast_tanh(*x));
            }
        }
    }
}

/// Layer by layer over the whole batch (shapes already checked).
#[inline(always)]
fn forward_impl<const FMA: bool>(layers: &[Dense<'_>], x: &[f32], rows: usize, out: &mut [f32]) {
    let last = layers.len() - 1;
    let mut current: Vec<f32> = Vec::new();
    for (k, l) in layers.iter().enumerate() {
        let input: &[f32] = if k == 0 { x } else { &current };
        if k == last {
            dense::<FMA>(l, input, rows, out);
            apply(l.activation, out);
        } else {
            let mut next = vec![0.0f32; rows * l.n_out];
            dense::<FMA>(l, input, rows, &mut next);
            apply(l.activation, &mut next);
            current = next;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[ignore = "timing probe: cargo test --release -- --ignored --nocapture"]
    fn timing_probe() {
        let (n_in, h, rows) = (
            39usize,
            64usize,
            std::env::var("PROBE_ROWS").map_or(64, |v| v.parse().unwrap_or(64)),
        );
        let w1: Vec<f32> = (0..n_in * h)
            .map(|i| ((i * 37 % 101) as f32 - 50.0) / 500.0)
            .collect();
        let w2: Vec<f32> = (0..h * h)
            .map(|i| ((i * 41 % 103) as f32 - 51.0) / 500.0)
            .collect();
        let w3: Vec<f32> = (0..h * 4)
            .map(|i| ((i * 43 % 107) as f32 - 53.0) / 500.0)
            .collect();
        let b = vec![0.1f32; h];
        let layers = [
            Dense {
                weight: &w1,
                bias: Some(&b),
                n_in,
                n_out: h,
                activation: Activation::Tanh,
            },
            Dense {
                weight: &w2,
                bias: Some(&b),
                n_in: h,
                n_out: h,
                activation: Activation::Tanh,
            },
            Dense {
                weight: &w3,
                bias: None,
                n_in: h,
                n_out: 4,
                activation: Activation::Identity,
            },
        ];
        let x: Vec<f32> = (0..rows * n_in).map(|i| (i % 13) as f32 / 13.0).collect();
        let mut out = vec![0.0f32; rows * 4];
        let t0 = std::time::Instant::now();
        for _ in 0..1000 {
            forward(&layers, &x, rows, &mut out).unwrap();
        }
        println!("forward {rows} rows: {:?}", t0.elapsed() / 1000);
        let mut v: Vec<f32> = (0..rows * 128)
            .map(|i| (i % 17) as f32 / 4.0 - 2.0)
            .collect();
        let t0 = std::time::Instant::now();
        for _ in 0..1000 {
            apply(Activation::Tanh, &mut v);
        }
        println!("tanh x{}: {:?}", rows * 128, t0.elapsed() / 1000);
        #[cfg(target_arch = "x86_64")]
        {
            let t0 = std::time::Instant::now();
            for _ in 0..1000 {
                // SAFETY: probe on a machine with AVX2 + FMA
                unsafe { avx2::activate(Activation::Tanh, &mut v) };
            }
            println!("tanh8 x{}: {:?}", rows * 128, t0.elapsed() / 1000);
        }
        let mut y = vec![0.0f32; rows * h];
        let t0 = std::time::Instant::now();
        for _ in 0..1000 {
            dense::<false>(&layers[1], &v[..rows * h], rows, &mut y);
        }
        println!("dense 64x64 generic: {:?}", t0.elapsed() / 1000);
    }

    #[test]
    fn dispatched_kernel_matches_generic_on_odd_sizes() {
        for (n_in, n_out, rows) in [
            (39usize, 13usize, 7usize),
            (8, 8, 4),
            (3, 5, 1),
            (17, 64, 9),
            (39, 13, 16),
            (5, 6, 37),
            (39, 64, 1100),
        ] {
            let w: Vec<f32> = (0..n_in * n_out)
                .map(|i| ((i * 37 % 101) as f32 - 50.0) / 50.0)
                .collect();
            let b: Vec<f32> = (0..n_out).map(|i| i as f32 / 10.0).collect();
            let layers = [Dense {
                weight: &w,
                bias: Some(&b),
                n_in,
                n_out,
                activation: Activation::Tanh,
            }];
            let x: Vec<f32> = (0..rows * n_in)
                .map(|i| ((i * 7 % 23) as f32 - 11.0) / 7.0)
                .collect();
            let mut fast = vec![0.0f32; rows * n_out];
            forward(&layers, &x, rows, &mut fast).unwrap();
            let mut slow = vec![0.0f32; rows * n_out];
            forward_impl::<false>(&layers, &x, rows, &mut slow);
            for i in 0..rows {
                for o in 0..n_out {
                    let naive: f32 = (0..n_in)
                        .map(|k| x[i * n_in + k] * w[o * n_in + k])
                        .sum::<f32>()
                        + b[o];
                    assert!((slow[i * n_out + o] - naive.tanh()).abs() < 1e-5);
                    assert!(
                        (fast[i * n_out + o] - naive.tanh()).abs() < 1e-5,
                        "{n_in} {n_out} {rows}"
                    );
                }
            }
        }
    }

    #[test]
    fn tiled_and_threaded_paths_match_generic_on_deep_nets() {
        // widths that grow and shrink (the tile buffers swap), no bias on the last layer, and
        // row counts below, at and above a tile, with partial last tiles
        let sizes = [39usize, 64, 7, 64, 4];
        let ws: Vec<Vec<f32>> = sizes
            .windows(2)
            .enumerate()
            .map(|(j, p)| {
                (0..p[0] * p[1])
                    .map(|i| (((i + j) * 37 % 101) as f32 - 50.0) / 200.0)
                    .collect()
            })
            .collect();
        let bs: Vec<Vec<f32>> = sizes[1..]
            .iter()
            .map(|&n| (0..n).map(|i| i as f32 / 20.0 - 0.5).collect())
            .collect();
        let acts = [
            Activation::Tanh,
            Activation::Relu,
            Activation::Tanh,
            Activation::Identity,
        ];
        let layers: Vec<Dense<'_>> = (0..4)
            .map(|j| Dense {
                weight: &ws[j],
                bias: if j == 3 { None } else { Some(&bs[j]) },
                n_in: sizes[j],
                n_out: sizes[j + 1],
                activation: acts[j],
            })
            .collect();
        for rows in [15usize, 16, 33, 1024, 2051] {
            let x: Vec<f32> = (0..rows * 39)
                .map(|i| ((i * 7 % 23) as f32 - 11.0) / 7.0)
                .collect();
            let mut fast = vec![0.0f32; rows * 4];
            forward(&layers, &x, rows, &mut fast).unwrap();
            let mut slow = vec![0.0f32; rows * 4];
            forward_impl::<false>(&layers, &x, rows, &mut slow);
            for (a, b) in fast.iter().zip(&slow) {
                assert!((a - b).abs() < 1e-5, "rows {rows}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn two_layer_forward_by_hand() {
        // 2 → 2 (relu) → 1
        let w1 = [1.0, -1.0, 0.5, 0.5];
        let b1 = [0.0, 1.0];
        let w2 = [2.0, 1.0];
        let layers = [
            Dense {
                weight: &w1,
                bias: Some(&b1),
                n_in: 2,
                n_out: 2,
                activation: Activation::Relu,
            },
            Dense {
                weight: &w2,
                bias: None,
                n_in: 2,
                n_out: 1,
                activation: Activation::Identity,
            },
        ];
        let x = [1.0, 3.0, 2.0, 0.0];
        let mut out = [0.0; 2];
        forward(&layers, &x, 2, &mut out).unwrap();
        // row 0: h = relu([-2, 3]) = [0, 3] → 3; row 1: h = [2, 2] → 6
        assert_eq!(out, [3.0, 6.0]);
        let bad = [layers[1], layers[0]];
        assert!(forward(&bad, &x, 2, &mut out).is_err());
    }
}
