//! Inference-only forward pass of a small multilayer perceptron whose weights live in
//! someone else's memory (a torch module's parameters): `y = act(x Wᵀ + b)` per layer,
//! with `W` stored `(out, in)` row-major as torch stores it.

use crate::error::{CoreError, CoreResult};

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

#[inline]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut s = (acc[0] + acc[4]) + (acc[1] + acc[5]) + (acc[2] + acc[6]) + (acc[3] + acc[7]);
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// exp(x) for x in [−88, 88] through 2^k · p(r), |r| ≤ ln2 / 2, relative error < 2e-7.
/// Branch-free so that loops over it vectorize.
#[inline]
fn fast_exp(x: f32) -> f32 {
    let x = x.clamp(-87.0, 87.0);
    let y = x * std::f32::consts::LOG2_E;
    // round to nearest through the 1.5·2^23 trick (no SSE4.1 needed)
    let kf = (y + 12_582_912.0) - 12_582_912.0;
    let r = x - kf * std::f32::consts::LN_2;
    // Taylor polynomial of degree 6 on |r| ≤ 0.347
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    let scale = f32::from_bits(((kf as i32 + 127) as u32) << 23);
    p * scale
}

/// tanh through 1 − 2 / (exp(2x) + 1); absolute error below 1e-6.
#[inline]
pub fn fast_tanh(x: f32) -> f32 {
    let a = x.abs().min(9.0);
    let t = 1.0 - 2.0 / (fast_exp(2.0 * a) + 1.0);
    t.copysign(x)
}

fn apply(activation: Activation, v: &mut [f32]) {
    match activation {
        Activation::Identity => {}
        Activation::Tanh => v.iter_mut().for_each(|x| *x = fast_tanh(*x)),
        Activation::Relu => v.iter_mut().for_each(|x| *x = x.max(0.0)),
    }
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
    // Layer by layer over the whole batch: each weight row is reused by every input row.
    let mut current: Vec<f32> = x.to_vec();
    for l in layers {
        let mut next = vec![0.0f32; rows * l.n_out];
        for (src, dst) in current.chunks_exact(l.n_in).zip(next.chunks_exact_mut(l.n_out)) {
            for (o, d) in dst.iter_mut().enumerate() {
                *d = dot(src, &l.weight[o * l.n_in..(o + 1) * l.n_in]);
            }
            if let Some(bias) = l.bias {
                dst.iter_mut().zip(bias).for_each(|(d, b)| *d += b);
            }
        }
        apply(l.activation, &mut next);
        current = next;
    }
    out.copy_from_slice(&current);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_tanh_is_accurate() {
        let mut worst = 0.0f32;
        let mut x = -12.0f32;
        while x < 12.0 {
            worst = worst.max((fast_tanh(x) - x.tanh()).abs());
            x += 0.001;
        }
        assert!(worst < 1e-6, "{worst}");
        assert_eq!(fast_tanh(0.0), 0.0);
    }

    #[test]
    fn two_layer_forward_by_hand() {
        // 2 → 2 (relu) → 1
        let w1 = [1.0, -1.0, 0.5, 0.5];
        let b1 = [0.0, 1.0];
        let w2 = [2.0, 1.0];
        let layers = [
            Dense { weight: &w1, bias: Some(&b1), n_in: 2, n_out: 2, activation: Activation::Relu },
            Dense { weight: &w2, bias: None, n_in: 2, n_out: 1, activation: Activation::Identity },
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
