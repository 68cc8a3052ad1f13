//! Branch-free float32 approximations of exp, ln(1 + x) and tanh that vectorize, with
//! errors far below the 1e-5 parity tolerance of the kernels that use them, and the CPU
//! feature check that selects the explicit SIMD kernels.

/// Whether this x86-64 CPU has AVX2 and FMA (the explicit SIMD kernels' requirement);
/// `std` caches the detection, so this is cheap on every call.
#[cfg(target_arch = "x86_64")]
#[inline]
pub fn has_avx2_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// exp(x) for x in [−88, 88] through 2^k · p(r), |r| ≤ ln2 / 2, relative error < 2e-7.
/// Branch-free so that loops over it vectorize.
#[inline(always)]
pub fn fast_exp(x: f32) -> f32 {
    let x = x.clamp(-87.0, 87.0);
    let y = x * std::f32::consts::LOG2_E;
    // Round to nearest through the 1.5·2^23 trick: the sum's low mantissa bits hold k.
    let shifted = y + 12_582_912.0;
    let kf = shifted - 12_582_912.0;
    let r = x - kf * std::f32::consts::LN_2;
    // Taylor polynomial of degree 6 on |r| ≤ 0.347
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    let k_biased = shifted
        .to_bits()
        .wrapping_sub(0x4B40_0000)
        .wrapping_add(127);
    let scale = f32::from_bits(k_biased << 23);
    p * scale
}

/// tanh through 1 − 2 / (exp(2x) + 1); absolute error below 1e-6.
#[inline(always)]
pub fn fast_tanh(x: f32) -> f32 {
    let a = x.abs().min(9.0);
    let t = 1.0 - 2.0 / (fast_exp(2.0 * a) + 1.0);
    t.copysign(x)
}

/// ln(1 + e) for e in [0, 1] through 2·atanh(e / (2 + e)); absolute error below 2e-7.
#[inline(always)]
pub fn fast_ln1p_unit(e: f32) -> f32 {
    let s = e / (2.0 + e);
    let s2 = s * s;
    let p = 1.0
        + s2 * (1.0 / 3.0
            + s2 * (1.0 / 5.0 + s2 * (1.0 / 7.0 + s2 * (1.0 / 9.0 + s2 * (1.0 / 11.0)))));
    2.0 * s * p
}

/// Softplus ln(1 + eˣ) = max(x, 0) + ln(1 + e^−|x|), stable for any |x|.
#[inline(always)]
pub fn fast_softplus(x: f32) -> f32 {
    x.max(0.0) + fast_ln1p_unit(fast_exp(-x.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn approximations_are_accurate() {
        let (mut worst_tanh, mut worst_exp, mut worst_sp) = (0.0f32, 0.0f32, 0.0f32);
        let mut x = -12.0f32;
        while x < 12.0 {
            worst_tanh = worst_tanh.max((fast_tanh(x) - x.tanh()).abs());
            worst_exp = worst_exp.max(((fast_exp(x) - x.exp()) / x.exp()).abs());
            let sp = (x as f64).exp().ln_1p() as f32;
            worst_sp = worst_sp.max((fast_softplus(x) - sp).abs());
            x += 0.001;
        }
        assert!(worst_tanh < 1e-6, "tanh {worst_tanh}");
        assert!(worst_exp < 1e-6, "exp {worst_exp}");
        assert!(worst_sp < 1e-6, "softplus {worst_sp}");
        assert_eq!(fast_tanh(0.0), 0.0);
        assert_eq!(fast_softplus(1e4), 1e4);
        assert!(fast_softplus(-1e4) < 1e-30);
        let mut e = 0.0f32;
        while e <= 1.0 {
            assert!((fast_ln1p_unit(e) - e.ln_1p()).abs() < 2e-7);
            e += 0.0001;
        }
    }
}
