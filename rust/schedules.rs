//! Repetition schedules: each iteration of adaptation they decide whether to review the
//! source task (`true`) or learn the target task (`false`).

use crate::error::{CoreError, CoreResult};
use crate::rng::Rng;

/// Checks restored counters: neither the reviews nor the steps since the last review can
/// outnumber the steps.
fn check_counts(steps: u64, reviews: u64, since_review: u64) -> CoreResult<()> {
    if reviews > steps || since_review > steps {
        return Err(CoreError::value(format!(
            "inconsistent schedule state: steps {steps}, reviews {reviews}, since_review {since_review} (neither may exceed steps)"
        )));
    }
    Ok(())
}

/// Review with probability λ at every iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct Bernoulli {
    lam: f64,
    rng: Rng,
    steps: u64,
    reviews: u64,
}

impl Bernoulli {
    pub fn new(lam: f64, seed: u64) -> CoreResult<Self> {
        if !(0.0..=1.0).contains(&lam) {
            return Err(CoreError::value(format!(
                "lam must lie in [0, 1], got {lam}"
            )));
        }
        Ok(Bernoulli {
            lam,
            rng: Rng::seed_from_u64(seed),
            steps: 0,
            reviews: 0,
        })
    }

    /// Restores a schedule from its parts (see the accessors).
    pub fn from_parts(lam: f64, rng_state: [u64; 4], steps: u64, reviews: u64) -> CoreResult<Self> {
        let mut s = Bernoulli::new(lam, 0)?;
        check_counts(steps, reviews, 0)?;
        s.rng = Rng::from_state(rng_state)?;
        s.steps = steps;
        s.reviews = reviews;
        Ok(s)
    }

    pub fn step(&mut self) -> bool {
        self.steps = self.steps.saturating_add(1);
        let review = self.rng.next_f64() < self.lam;
        self.reviews = self.reviews.saturating_add(review as u64);
        review
    }

    pub fn lam(&self) -> f64 {
        self.lam
    }
    pub fn rng_state(&self) -> [u64; 4] {
        self.rng.state()
    }
    pub fn steps(&self) -> u64 {
        self.steps
    }
    pub fn reviews(&self) -> u64 {
        self.reviews
    }
}

/// Spaced repetition: retention R = exp(−t / S) decays with the iterations t since the last
/// review; a review happens when R falls below `threshold`, and each review multiplies the
/// memory strength S by `growth`, so review intervals grow geometrically.
#[derive(Debug, Clone, PartialEq)]
pub struct ForgettingCurve {
    initial_strength: f64,
    growth: f64,
    threshold: f64,
    strength: f64,
    since_review: u64,
    steps: u64,
    reviews: u64,
}

impl ForgettingCurve {
    pub fn new(initial_strength: f64, growth: f64, threshold: f64) -> CoreResult<Self> {
        if !initial_strength.is_finite() || initial_strength <= 0.0 {
            return Err(CoreError::value(format!(
                "initial_strength must be a finite number > 0, got {initial_strength}"
            )));
        }
        if !growth.is_finite() || growth < 1.0 {
            return Err(CoreError::value(format!(
                "growth must be a finite number >= 1, got {growth}"
            )));
        }
        if threshold.is_nan() || threshold <= 0.0 || threshold >= 1.0 {
            return Err(CoreError::value(format!(
                "threshold must lie in (0, 1), got {threshold}"
            )));
        }
        Ok(ForgettingCurve {
            initial_strength,
            growth,
            threshold,
            strength: initial_strength,
            since_review: 0,
            steps: 0,
            reviews: 0,
        })
    }

    /// Restores a schedule from its parts (see the accessors).
    pub fn from_parts(
        initial_strength: f64,
        growth: f64,
        threshold: f64,
        strength: f64,
        since_review: u64,
        steps: u64,
        reviews: u64,
    ) -> CoreResult<Self> {
        let mut s = ForgettingCurve::new(initial_strength, growth, threshold)?;
        if !strength.is_finite() || strength <= 0.0 {
            return Err(CoreError::value(format!(
                "strength must be a finite number > 0, got {strength}"
            )));
        }
        check_counts(steps, reviews, since_review)?;
        s.strength = strength;
        s.since_review = since_review;
        s.steps = steps;
        s.reviews = reviews;
        Ok(s)
    }

    /// Current retention exp(−t / S).
    pub fn retention(&self) -> f64 {
        (-(self.since_review as f64) / self.strength).exp()
    }

    pub fn step(&mut self) -> bool {
        self.steps = self.steps.saturating_add(1);
        self.since_review = self.since_review.saturating_add(1);
        if self.retention() < self.threshold {
            self.since_review = 0;
            self.strength *= self.growth;
            self.reviews = self.reviews.saturating_add(1);
            true
        } else {
            false
        }
    }

    pub fn initial_strength(&self) -> f64 {
        self.initial_strength
    }
    pub fn growth(&self) -> f64 {
        self.growth
    }
    pub fn threshold(&self) -> f64 {
        self.threshold
    }
    pub fn strength(&self) -> f64 {
        self.strength
    }
    pub fn since_review(&self) -> u64 {
        self.since_review
    }
    pub fn steps(&self) -> u64 {
        self.steps
    }
    pub fn reviews(&self) -> u64 {
        self.reviews
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bernoulli_rate_and_restore() {
        let mut s = Bernoulli::new(0.1, 42).unwrap();
        let n = 20_000;
        let reviews = (0..n).filter(|_| s.step()).count();
        assert!((reviews as f64 / n as f64 - 0.1).abs() < 0.01);
        let mut r = Bernoulli::from_parts(s.lam(), s.rng_state(), s.steps(), s.reviews()).unwrap();
        for _ in 0..100 {
            assert_eq!(s.step(), r.step());
        }
        assert!(Bernoulli::new(1.5, 0).is_err());
        assert!(Bernoulli::new(f64::NAN, 0).is_err());
    }

    #[test]
    fn forgetting_curve_intervals_grow_geometrically() {
        let mut s = ForgettingCurve::new(2.0, 2.0, 0.5).unwrap();
        let mut review_steps = vec![];
        for i in 1..=200u64 {
            if s.step() {
                review_steps.push(i);
            }
        }
        let intervals: Vec<u64> = review_steps.windows(2).map(|w| w[1] - w[0]).collect();
        // interval k is floor(S_k ln 2) + 1 with S_k = 2 * 2^k
        let expect: Vec<u64> = (1..=intervals.len() as i32)
            .map(|k| (2.0 * 2f64.powi(k) * std::f64::consts::LN_2).floor() as u64 + 1)
            .collect();
        assert_eq!(intervals, expect);
        assert_eq!(review_steps[0], 2);
        assert!(ForgettingCurve::new(0.0, 2.0, 0.5).is_err());
        assert!(ForgettingCurve::new(1.0, 0.5, 0.5).is_err());
        assert!(ForgettingCurve::new(1.0, 2.0, 1.0).is_err());
    }
}
