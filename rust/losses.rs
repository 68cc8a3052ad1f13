//! Loss kernels with their gradients, for batches of row vectors.
//!
//! Each function returns the batch-mean loss and writes the gradient of that loss (for an
//! upstream gradient of 1) into every value of the caller's buffer, which may therefore be
//! uninitialized memory; the autograd wrappers scale it.

use crate::error::{check_len, CoreError, CoreResult};
use crate::fastmath::{fast_exp, fast_ln1p_unit};

#[inline]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    let ((ca, ra), (cb, rb)) = (a.as_chunks::<8>(), b.as_chunks::<8>());
    for (x, y) in ca.iter().zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut s = acc.iter().sum::<f32>();
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// Cosine-similarity contrastive loss: per pair −cos(z, z_other) where `same_task` is set
/// and +cos where not, averaged over the batch. Norms are clamped below at `eps` (as torch's
/// `cosine_similarity`). The gradient flows into `z` only (`z_other` is stop-gradient).
pub fn contrastive_cosine(
    z: &[f32],
    z_other: &[f32],
    same_task: &[bool],
    dim: usize,
    eps: f32,
    grad_z: &mut [f32],
) -> CoreResult<f32> {
    let b = same_task.len();
    if b == 0 {
        return Err(CoreError::value("z must hold at least one row"));
    }
    check_len("z", z.len(), b, dim)?;
    check_len("z_other", z_other.len(), b, dim)?;
    check_len("grad_z", grad_z.len(), b, dim)?;
    if dim == 0 {
        return Err(CoreError::value("z must have at least one column"));
    }
    #[cfg(target_arch = "x86_64")]
    {
        if crate::fastmath::has_avx2_fma() {
            // SAFETY: the CPU supports the features the function is compiled for.
            return Ok(unsafe { contrastive_avx2(z, z_other, same_task, dim, eps, grad_z) });
        }
    }
    Ok(contrastive_rows(z, z_other, same_task, dim, eps, grad_z))
}

/// The AVX2 + FMA kernel: [`contrastive_rows`]' arithmetic, fused over blocks of 8 rows
/// so that every row is read twice from L1 rather than from L2 and no scratch vectors
/// are allocated. Per block: the three dot products of each row in 8-lane FMA
/// accumulators (a masked load takes a tail of `dim % 8` values), one transposing
/// reduction that puts row r's sums in lane r, the per-row scalars for all 8 rows in one
/// set of vector operations, then the gradient rows.
///
/// SAFETY: the CPU has AVX2 and FMA; the lengths have been checked (`z`, `z_other` and
/// `grad_z` hold `same_task.len() * dim` values, `dim > 0`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn contrastive_avx2(
    z: &[f32],
    z_other: &[f32],
    same_task: &[bool],
    dim: usize,
    eps: f32,
    grad_z: &mut [f32],
) -> f32 {
    use std::arch::x86_64::*;
    /// Lane r of the result is the sum of the 8 lanes of `v[r]`.
    #[inline(always)]
    unsafe fn transpose_sum(v: &[__m256; 8]) -> __m256 {
        let h01 = _mm256_hadd_ps(v[0], v[1]);
        let h23 = _mm256_hadd_ps(v[2], v[3]);
        let h45 = _mm256_hadd_ps(v[4], v[5]);
        let h67 = _mm256_hadd_ps(v[6], v[7]);
        let lo = _mm256_hadd_ps(h01, h23); // rows 0–3: low halves | high halves
        let hi = _mm256_hadd_ps(h45, h67); // rows 4–7
        _mm256_add_ps(
            _mm256_permute2f128_ps(lo, hi, 0x20),
            _mm256_permute2f128_ps(lo, hi, 0x31),
        )
    }
    let b = same_task.len();
    let inv_b = _mm256_set1_ps(1.0 / b as f32);
    let full = dim - dim % 8;
    let tail = _mm256_cmpgt_epi32(
        _mm256_set1_epi32((dim % 8) as i32),
        _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
    );
    let (zp, op, gp) = (z.as_ptr(), z_other.as_ptr(), grad_z.as_mut_ptr());
    let (vone, veps) = (_mm256_set1_ps(1.0), _mm256_set1_ps(eps));
    let mut total = _mm256_setzero_ps();
    let mut i0 = 0;
    while i0 < b {
        let rows = (b - i0).min(8);
        // Rows past the end get ⟨z,z⟩ = ⟨o,o⟩ = 1, ⟨z,o⟩ = 0 and sign 0: finite, no loss.
        let (mut zz, mut oo, mut zo) = ([vone; 8], [vone; 8], [_mm256_setzero_ps(); 8]);
        let mut sign = [0.0f32; 8];
        for r in 0..rows {
            let (zr, or) = (zp.add((i0 + r) * dim), op.add((i0 + r) * dim));
            let (mut a, mut c, mut e) = (
                _mm256_setzero_ps(),
                _mm256_setzero_ps(),
                _mm256_setzero_ps(),
            );
            let mut k = 0;
            while k < full {
                let (x, y) = (_mm256_loadu_ps(zr.add(k)), _mm256_loadu_ps(or.add(k)));
                a = _mm256_fmadd_ps(x, x, a);
                c = _mm256_fmadd_ps(y, y, c);
                e = _mm256_fmadd_ps(x, y, e);
                k += 8;
            }
            if k < dim {
                let x = _mm256_maskload_ps(zr.add(k), tail);
                let y = _mm256_maskload_ps(or.add(k), tail);
                a = _mm256_fmadd_ps(x, x, a);
                c = _mm256_fmadd_ps(y, y, c);
                e = _mm256_fmadd_ps(x, y, e);
            }
            (zz[r], oo[r], zo[r]) = (a, c, e);
            sign[r] = if same_task[i0 + r] { -1.0 } else { 1.0 };
        }
        let vsign = _mm256_loadu_ps(sign.as_ptr());
        let nz_raw = _mm256_sqrt_ps(transpose_sum(&zz));
        let nz = _mm256_max_ps(nz_raw, veps);
        let norms = _mm256_mul_ps(nz, _mm256_max_ps(_mm256_sqrt_ps(transpose_sum(&oo)), veps));
        let cos = _mm256_div_ps(transpose_sum(&zo), norms);
        total = _mm256_add_ps(total, _mm256_mul_ps(vsign, cos));
        // the gradient coefficients of o and z, as in `contrastive_rows`
        let s = _mm256_mul_ps(vsign, inv_b);
        let (mut coef_o, mut coef_z) = ([0.0f32; 8], [0.0f32; 8]);
        _mm256_storeu_ps(coef_o.as_mut_ptr(), _mm256_div_ps(s, norms));
        let cz = _mm256_div_ps(_mm256_mul_ps(s, cos), _mm256_mul_ps(nz, nz));
        let active = _mm256_cmp_ps::<_CMP_GT_OQ>(nz_raw, veps);
        _mm256_storeu_ps(coef_z.as_mut_ptr(), _mm256_and_ps(cz, active));
        for r in 0..rows {
            let off = (i0 + r) * dim;
            let (zr, or, gr) = (zp.add(off), op.add(off), gp.add(off));
            let (a, c) = (_mm256_set1_ps(coef_o[r]), _mm256_set1_ps(coef_z[r]));
            let mut k = 0;
            while k < full {
                let (x, y) = (_mm256_loadu_ps(zr.add(k)), _mm256_loadu_ps(or.add(k)));
                let g = _mm256_sub_ps(_mm256_mul_ps(a, y), _mm256_mul_ps(c, x));
                _mm256_storeu_ps(gr.add(k), g);
                k += 8;
            }
            if k < dim {
                let x = _mm256_maskload_ps(zr.add(k), tail);
                let y = _mm256_maskload_ps(or.add(k), tail);
                let g = _mm256_sub_ps(_mm256_mul_ps(a, y), _mm256_mul_ps(c, x));
                _mm256_maskstore_ps(gr.add(k), tail, g);
            }
        }
        i0 += 8;
    }
    let mut lanes = [0.0f32; 8];
    _mm256_storeu_ps(lanes.as_mut_ptr(), total);
    lanes.iter().sum::<f32>() * (1.0 / b as f32)
}

/// ⟨z, z⟩, ⟨o, o⟩ and ⟨z, o⟩ in one pass with 8 partial sums each.
#[inline(always)]
fn dot3(z: &[f32], o: &[f32]) -> (f32, f32, f32) {
    let (mut zz, mut oo, mut zo) = ([0.0f32; 8], [0.0f32; 8], [0.0f32; 8]);
    let ((cz, rz), (co, ro)) = (z.as_chunks::<8>(), o.as_chunks::<8>());
    for (x, y) in cz.iter().zip(co) {
        for k in 0..8 {
            zz[k] += x[k] * x[k];
            oo[k] += y[k] * y[k];
            zo[k] += x[k] * y[k];
        }
    }
    let (mut a, mut b, mut c) = (
        zz.iter().sum::<f32>(),
        oo.iter().sum::<f32>(),
        zo.iter().sum::<f32>(),
    );
    for (x, y) in rz.iter().zip(ro) {
        a += x * x;
        b += y * y;
        c += x * y;
    }
    (a, b, c)
}

/// The loss and its gradient over all rows (lengths already checked), in three passes so
/// that each vectorizes: the three dot products of every row, then the per-row scalars
/// (norms, cosines, gradient coefficients) across rows, then the gradient rows. The
/// portable kernel, and the reference of the AVX2 one.
fn contrastive_rows(
    z: &[f32],
    z_other: &[f32],
    same_task: &[bool],
    dim: usize,
    eps: f32,
    grad_z: &mut [f32],
) -> f32 {
    let b = same_task.len();
    let inv_b = 1.0 / b as f32;
    let (mut zz, mut oo, mut zo) = (vec![0.0f32; b], vec![0.0f32; b], vec![0.0f32; b]);
    for (i, (zi, oi)) in z
        .chunks_exact(dim)
        .zip(z_other.chunks_exact(dim))
        .enumerate()
    {
        (zz[i], oo[i], zo[i]) = dot3(zi, oi);
    }
    // Per row: coefficient a of o and c of z in the gradient; zz and zo are reused for them.
    let mut total = 0.0f32;
    for (((zz, oo), zo), &same) in zz.iter_mut().zip(&oo).zip(zo.iter_mut()).zip(same_task) {
        let nz_raw = zz.sqrt();
        let nz = nz_raw.max(eps);
        let norms = nz * oo.sqrt().max(eps);
        let cos = *zo / norms;
        let sign = if same { -1.0 } else { 1.0 };
        total += sign * cos;
        // d cos / d z = o / (|z| |o|) − cos z / |z|²  (the clamp, when active, is constant);
        // divisions rather than reciprocals: the two terms cancel exactly when d = 1
        *zo = sign * inv_b / norms;
        *zz = if nz_raw > eps {
            sign * inv_b * cos / (nz * nz)
        } else {
            0.0
        };
    }
    let rows = z
        .chunks_exact(dim)
        .zip(z_other.chunks_exact(dim))
        .zip(grad_z.chunks_exact_mut(dim))
        .zip(zo.iter().zip(&zz));
    for (((zi, oi), gi), (&a, &c)) in rows {
        for ((g, &o), &x) in gi.iter_mut().zip(oi).zip(zi) {
            *g = a * o - c * x;
        }
    }
    total * inv_b
}

/// Batch mean of the p-norm of `f_a − f_b` (p ≥ 1, or infinity). Writes d loss / d f_a
/// (d loss / d f_b is its negative). The subgradient at a zero difference is 0.
pub fn feature_distance(
    f_a: &[f32],
    f_b: &[f32],
    rows: usize,
    dim: usize,
    p: f64,
    grad_a: &mut [f32],
) -> CoreResult<f32> {
    if p.is_nan() || p < 1.0 {
        return Err(CoreError::value(format!(
            "p must be >= 1 (or inf), got {p}"
        )));
    }
    if rows == 0 {
        return Err(CoreError::value("f_a must hold at least one row"));
    }
    if dim == 0 {
        // also keeps a (2**40, 0) array, which holds no memory, from looping 2**40 times
        return Err(CoreError::value("f_a must have at least one column"));
    }
    check_len("f_a", f_a.len(), rows, dim)?;
    check_len("f_b", f_b.len(), rows, dim)?;
    check_len("grad_a", grad_a.len(), rows, dim)?;
    let inv_n = 1.0 / rows as f32;
    let mut total = 0.0f32;
    let mut diff = vec![0.0f32; dim];
    for i in 0..rows {
        let (a, bb) = (&f_a[i * dim..(i + 1) * dim], &f_b[i * dim..(i + 1) * dim]);
        for k in 0..dim {
            diff[k] = a[k] - bb[k];
        }
        let g = &mut grad_a[i * dim..(i + 1) * dim];
        if p == 2.0 {
            let norm = dot(&diff, &diff).sqrt();
            total += norm;
            let s = if norm > 0.0 { inv_n / norm } else { 0.0 };
            for k in 0..dim {
                g[k] = diff[k] * s;
            }
        } else if p == 1.0 {
            total += diff.iter().map(|d| d.abs()).sum::<f32>();
            for k in 0..dim {
                g[k] = if diff[k] > 0.0 {
                    inv_n
                } else if diff[k] < 0.0 {
                    -inv_n
                } else {
                    0.0
                };
            }
        } else if p.is_infinite() {
            let norm = diff.iter().fold(0.0f32, |m, d| m.max(d.abs()));
            total += norm;
            let ties = diff.iter().filter(|d| d.abs() == norm).count() as f32;
            for k in 0..dim {
                g[k] = if norm > 0.0 && diff[k].abs() == norm {
                    diff[k].signum() * inv_n / ties
                } else {
                    0.0
                };
            }
        } else {
            let pf = p as f32;
            let sum: f32 = diff.iter().map(|d| d.abs().powf(pf)).sum();
            let norm = sum.powf(1.0 / pf);
            total += norm;
            for k in 0..dim {
                g[k] = if norm > 0.0 {
                    diff[k].signum() * (diff[k].abs() / norm).powf(pf - 1.0) * inv_n
                } else {
                    0.0
                };
            }
        }
    }
    Ok(total * inv_n)
}

/// Mean binary cross-entropy with logits, stable for large |logit|. Writes the gradient
/// with respect to the logits; the one with respect to the targets, −logits / n, needs no
/// kernel (the autograd wrapper computes it only when the targets require a gradient).
pub fn bce_with_logits(
    logits: &[f32],
    targets: &[f32],
    grad_logits: &mut [f32],
) -> CoreResult<f32> {
    let n = logits.len();
    if n == 0 {
        return Err(CoreError::value("logits must hold at least one value"));
    }
    check_len("targets", targets.len(), n, 1)?;
    check_len("grad_logits", grad_logits.len(), n, 1)?;
    #[cfg(target_arch = "x86_64")]
    {
        if crate::fastmath::has_avx2_fma() {
            // SAFETY: the CPU supports the features the function is compiled for.
            return Ok(unsafe { bce_avx2(logits, targets, grad_logits) });
        }
    }
    Ok(bce_values(logits, targets, grad_logits))
}

/// [`bce_values`] compiled for AVX2 + FMA.
///
/// SAFETY: the CPU has AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn bce_avx2(logits: &[f32], targets: &[f32], gx: &mut [f32]) -> f32 {
    bce_values(logits, targets, gx)
}

/// The loss and its gradient (lengths already checked), in one pass: ln(1 + e^−|x|) and
/// the sigmoid share e^−|x|, and the loss goes into 8 partial sums so that it vectorizes.
#[inline(always)]
fn bce_values(logits: &[f32], targets: &[f32], grad_logits: &mut [f32]) -> f32 {
    let n = logits.len();
    let inv_n = 1.0 / n as f32;
    let mut acc = [0.0f32; 8];
    let term = |x: f32, y: f32, gx: &mut f32| -> f32 {
        let e = fast_exp(-x.abs());
        let inv = 1.0 / (1.0 + e);
        let sig = if x >= 0.0 { inv } else { e * inv };
        *gx = (sig - y) * inv_n;
        x.max(0.0) - x * y + fast_ln1p_unit(e)
    };
    let (xs, x_tail) = logits.as_chunks::<8>();
    let (ys, y_tail) = targets.as_chunks::<8>();
    let (gs, g_tail) = grad_logits.as_chunks_mut::<8>();
    for ((x, y), g) in xs.iter().zip(ys).zip(gs.iter_mut()) {
        for k in 0..8 {
            acc[k] += term(x[k], y[k], &mut g[k]);
        }
    }
    let mut total: f32 = acc.iter().sum();
    for ((x, y), g) in x_tail.iter().zip(y_tail).zip(g_tail.iter_mut()) {
        total += term(*x, *y, g);
    }
    total * inv_n
}

#[cfg(test)]
mod tests {
    use super::*;

    fn numeric_grad(f: impl Fn(&[f32]) -> f32, x: &[f32]) -> Vec<f32> {
        let h = 1e-3f32;
        (0..x.len())
            .map(|i| {
                let (mut a, mut b) = (x.to_vec(), x.to_vec());
                a[i] += h;
                b[i] -= h;
                (f(&a) - f(&b)) / (2.0 * h)
            })
            .collect()
    }

    #[test]
    fn contrastive_values_and_gradient() {
        let z = [1.0, 0.0, 0.5, 0.5, -0.3, 0.2];
        let o = [1.0, 0.0, -0.5, -0.5, 0.4, 0.9];
        let same = [true, false, true];
        let mut g = [0.0; 6];
        let loss = contrastive_cosine(&z, &o, &same, 2, 1e-8, &mut g).unwrap();
        // pair 0: cos 1 → −1; pair 1: cos −1 → −1
        let c2 = (-0.3 * 0.4 + 0.2 * 0.9) / ((0.13f32).sqrt() * (0.97f32).sqrt());
        assert!((loss - (-1.0 - 1.0 - c2) / 3.0).abs() < 1e-6);
        let num = numeric_grad(
            |zz| {
                let mut gg = [0.0; 6];
                contrastive_cosine(zz, &o, &same, 2, 1e-8, &mut gg).unwrap()
            },
            &z,
        );
        for (a, b) in g.iter().zip(&num) {
            assert!((a - b).abs() < 1e-3, "{g:?} {num:?}");
        }
    }

    /// The AVX2 kernel against the portable one over batch sizes around its 8-row blocks,
    /// dims with and without a tail, a zero row and an active norm clamp.
    #[test]
    fn contrastive_avx2_matches_portable() {
        #[cfg(target_arch = "x86_64")]
        {
            if !crate::fastmath::has_avx2_fma() {
                return;
            }
            let mut state = 0x2545_f491_4f6c_dd1du64;
            let mut next = || {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
            };
            for (b, dim) in [
                (1, 1),
                (3, 5),
                (7, 8),
                (8, 16),
                (9, 7),
                (17, 64),
                (256, 64),
                (33, 70),
            ] {
                let mut z: Vec<f32> = (0..b * dim).map(|_| next()).collect();
                let o: Vec<f32> = (0..b * dim).map(|_| next()).collect();
                let same: Vec<bool> = (0..b).map(|_| next() > 0.0).collect();
                z[..dim].fill(0.0); // a zero row: the clamp is active, the gradient finite
                for eps in [1e-8f32, 0.5] {
                    let (mut g1, mut g2) = (vec![0.0; b * dim], vec![f32::NAN; b * dim]);
                    let l1 = contrastive_rows(&z, &o, &same, dim, eps, &mut g1);
                    // SAFETY: checked above that the CPU has AVX2 and FMA; lengths match.
                    let l2 = unsafe { contrastive_avx2(&z, &o, &same, dim, eps, &mut g2) };
                    assert!((l1 - l2).abs() < 1e-6, "b {b} dim {dim}: {l1} vs {l2}");
                    for (x, y) in g1.iter().zip(&g2) {
                        assert!(
                            (x - y).abs() < 1e-6,
                            "b {b} dim {dim} eps {eps}: {x} vs {y}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn feature_distance_norms() {
        let a = [3.0, 4.0, 1.0, 1.0];
        let b = [0.0, 0.0, 1.0, 1.0];
        let mut g = [0.0; 4];
        let l2 = feature_distance(&a, &b, 2, 2, 2.0, &mut g).unwrap();
        assert!((l2 - 2.5).abs() < 1e-6);
        assert_eq!(&g[2..], &[0.0, 0.0]);
        assert!((g[0] - 0.3).abs() < 1e-6);
        let l1 = feature_distance(&a, &b, 2, 2, 1.0, &mut g).unwrap();
        assert!((l1 - 3.5).abs() < 1e-6);
        let linf = feature_distance(&a, &b, 2, 2, f64::INFINITY, &mut g).unwrap();
        assert!((linf - 2.0).abs() < 1e-6);
        let l3 = feature_distance(&a, &b, 2, 2, 3.0, &mut g).unwrap();
        assert!((l3 - (91f32).powf(1.0 / 3.0) / 2.0).abs() < 1e-5);
        assert!(feature_distance(&a, &b, 2, 2, 0.5, &mut g).is_err());
    }

    #[test]
    fn bce_matches_formula_and_is_stable() {
        let x = [0.0, 2.0, -1e4, 1e4];
        let y = [1.0, 0.0, 0.0, 1.0];
        let mut gx = [0.0; 4];
        let loss = bce_with_logits(&x, &y, &mut gx).unwrap();
        let expect = (std::f32::consts::LN_2 + (1.0 + 2f32.exp()).ln()) / 4.0;
        assert!((loss - expect).abs() < 1e-6, "{loss} {expect}");
        assert!((gx[0] - (-0.125)).abs() < 1e-7);
        assert!(gx.iter().all(|g| g.is_finite()));
    }
}
