//! Running mean and variance (Welford / Chan et al. parallel merge) in float64.

use crate::error::{CoreError, CoreResult};
use crate::limits::{check_dim, try_vec};

/// Mean and population variance of everything seen, per dimension.
#[derive(Debug, Clone, PartialEq)]
pub struct RunningMeanStd {
    mean: Vec<f64>,
    var: Vec<f64>,
    count: f64,
}

impl RunningMeanStd {
    /// Empty statistics over `dim` values per row.
    pub fn new(dim: usize) -> CoreResult<Self> {
        if dim == 0 {
            return Err(CoreError::value("shape must have at least one element"));
        }
        check_dim("dim", dim)?;
        Ok(RunningMeanStd {
            mean: try_vec("dim", dim, 0.0)?,
            var: try_vec("dim", dim, 0.0)?,
            count: 0.0,
        })
    }

    /// Restores statistics from their parts.
    pub fn from_parts(mean: Vec<f64>, var: Vec<f64>, count: f64) -> CoreResult<Self> {
        if mean.len() != var.len() || mean.is_empty() {
            return Err(CoreError::value(format!(
                "mean and var must have the same non-zero length, got {} and {}",
                mean.len(),
                var.len()
            )));
        }
        check_dim("mean", mean.len())?;
        if !count.is_finite() || count < 0.0 {
            return Err(CoreError::value(format!(
                "count must be a finite number >= 0, got {count}"
            )));
        }
        if var.iter().any(|v| v.is_nan() || *v < 0.0) {
            return Err(CoreError::value("var must be >= 0 everywhere"));
        }
        Ok(RunningMeanStd { mean, var, count })
    }

    pub fn dim(&self) -> usize {
        self.mean.len()
    }
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }
    pub fn var(&self) -> &[f64] {
        &self.var
    }
    pub fn count(&self) -> f64 {
        self.count
    }

    /// Adds a batch of `rows` rows (row-major, `dim` values each).
    pub fn update<T: Copy + Into<f64>>(&mut self, batch: &[T], rows: usize) -> CoreResult<()> {
        let d = self.dim();
        if batch.len() != rows * d {
            return Err(CoreError::value(format!(
                "batch must have {rows} rows of {d} values, got {} values",
                batch.len()
            )));
        }
        if rows == 0 {
            return Ok(());
        }
        let n = rows as f64;
        let mut bmean = vec![0.0f64; d];
        for row in batch.chunks_exact(d) {
            for (m, &x) in bmean.iter_mut().zip(row) {
                *m += x.into();
            }
        }
        bmean.iter_mut().for_each(|m| *m /= n);
        let mut bvar = vec![0.0f64; d];
        for row in batch.chunks_exact(d) {
            for ((v, &x), m) in bvar.iter_mut().zip(row).zip(&bmean) {
                let dx = x.into() - m;
                *v += dx * dx;
            }
        }
        bvar.iter_mut().for_each(|v| *v /= n);
        self.merge_parts(&bmean, &bvar, n);
        Ok(())
    }

    /// Merges another set of statistics into this one.
    pub fn merge(&mut self, other: &RunningMeanStd) -> CoreResult<()> {
        if other.dim() != self.dim() {
            return Err(CoreError::value(format!(
                "cannot merge statistics of {} values into statistics of {}",
                other.dim(),
                self.dim()
            )));
        }
        let (m, v, c) = (other.mean.clone(), other.var.clone(), other.count);
        self.merge_parts(&m, &v, c);
        Ok(())
    }

    fn merge_parts(&mut self, bmean: &[f64], bvar: &[f64], bcount: f64) {
        if bcount == 0.0 {
            return;
        }
        let tot = self.count + bcount;
        for j in 0..self.dim() {
            let delta = bmean[j] - self.mean[j];
            let m2 = self.var[j] * self.count
                + bvar[j] * bcount
                + delta * delta * self.count * bcount / tot;
            self.mean[j] += delta * bcount / tot;
            self.var[j] = m2 / tot;
        }
        self.count = tot;
    }

    /// `1 / sqrt(var + eps)` per dimension, as float32.
    pub fn inv_std(&self, eps: f64) -> Vec<f32> {
        self.var
            .iter()
            .map(|v| (1.0 / (v + eps).sqrt()) as f32)
            .collect()
    }

    /// Writes `(x − mean) / sqrt(var + eps)`, clipped to ±clip when given, into `out`.
    pub fn normalize(
        &self,
        x: &[f32],
        out: &mut [f32],
        eps: f64,
        clip: Option<f32>,
    ) -> CoreResult<()> {
        let d = self.dim();
        if !x.len().is_multiple_of(d) || out.len() != x.len() {
            return Err(CoreError::value(format!(
                "x must have rows of {d} values and out the same size, got {} and {}",
                x.len(),
                out.len()
            )));
        }
        if eps.is_nan() || eps < 0.0 {
            return Err(CoreError::value(format!("epsilon must be >= 0, got {eps}")));
        }
        let mean: Vec<f32> = self.mean.iter().map(|m| *m as f32).collect();
        let inv = self.inv_std(eps);
        let c = clip.unwrap_or(f32::INFINITY);
        for (xr, or) in x.chunks_exact(d).zip(out.chunks_exact_mut(d)) {
            for j in 0..d {
                or[j] = ((xr[j] - mean[j]) * inv[j]).clamp(-c, c);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_two_pass_statistics() {
        let data: Vec<f32> = (0..30).map(|i| ((i * 7) % 11) as f32 * 0.5 - 2.0).collect();
        let mut a = RunningMeanStd::new(3).unwrap();
        a.update(&data[..12], 4).unwrap();
        a.update(&data[12..], 6).unwrap();
        let mut b = RunningMeanStd::new(3).unwrap();
        b.update(&data[..18], 6).unwrap();
        let mut c = RunningMeanStd::new(3).unwrap();
        c.update(&data[18..], 4).unwrap();
        b.merge(&c).unwrap();
        for j in 0..3 {
            let col: Vec<f64> = data.iter().skip(j).step_by(3).map(|v| *v as f64).collect();
            let m = col.iter().sum::<f64>() / 10.0;
            let v = col.iter().map(|x| (x - m).powi(2)).sum::<f64>() / 10.0;
            assert!((a.mean()[j] - m).abs() < 1e-12 && (a.var()[j] - v).abs() < 1e-12);
            assert!((b.mean()[j] - m).abs() < 1e-12 && (b.var()[j] - v).abs() < 1e-12);
        }
        assert_eq!(a.count(), 10.0);
        assert!(a.merge(&RunningMeanStd::new(2).unwrap()).is_err());
    }
}
