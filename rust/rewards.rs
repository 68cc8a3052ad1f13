//! Learner rewards from discriminator logits ℓ (D = σ(ℓ) = P(expert)).

use crate::error::{CoreError, CoreResult};

/// How a logit becomes a reward.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RewardKind {
    /// softplus(ℓ) = −log(1 − D), the GAIL reward.
    Gail,
    /// ℓ = log D − log(1 − D), the AIRL reward.
    Airl,
}

impl RewardKind {
    /// Parses `"gail"` or `"airl"`.
    pub fn parse(s: &str) -> CoreResult<Self> {
        match s {
            "gail" => Ok(RewardKind::Gail),
            "airl" => Ok(RewardKind::Airl),
            _ => Err(CoreError::value(format!(
                "kind must be 'gail' or 'airl', got {s:?}"
            ))),
        }
    }
}

/// Numerically stable softplus: max(x, 0) + log1p(exp(−|x|)).
#[inline]
pub fn softplus(x: f32) -> f32 {
    crate::fastmath::fast_softplus(x)
}

/// Writes the reward of each logit into `out`.
pub fn from_logits(logits: &[f32], kind: RewardKind, out: &mut [f32]) -> CoreResult<()> {
    if logits.len() != out.len() {
        return Err(CoreError::value(format!(
            "out must hold {} values, got {}",
            logits.len(),
            out.len()
        )));
    }
    match kind {
        RewardKind::Gail => logits
            .iter()
            .zip(out.iter_mut())
            .for_each(|(l, o)| *o = softplus(*l)),
        RewardKind::Airl => out.copy_from_slice(logits),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn softplus_is_stable_and_correct() {
        assert!((softplus(0.0) - std::f32::consts::LN_2).abs() < 1e-7);
        assert_eq!(softplus(1e4), 1e4);
        assert!(softplus(-1e4) < 1e-30);
        let x = 1.5f32;
        assert!((softplus(x) - (1.0 + x.exp()).ln()).abs() < 1e-6);
        let mut out = [0.0; 2];
        from_logits(&[1.0, -2.0], RewardKind::Airl, &mut out).unwrap();
        assert_eq!(out, [1.0, -2.0]);
        assert!(RewardKind::parse("wgan").is_err());
    }
}
