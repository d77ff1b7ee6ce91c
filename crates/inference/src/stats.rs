//! Population statistics: weights, resampling, quantiles, moments.

use nalgebra::DMatrix;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// `log(sum(exp(x)))`, stable; `-inf` for an empty or all `-inf` input.
pub fn log_sum_exp(x: &[f64]) -> f64 {
    let m = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + x.iter().map(|v| (v - m).exp()).sum::<f64>().ln()
}

/// Normalised weights from log weights (`-inf` is weight 0).
pub fn normalise(log_w: &[f64]) -> Vec<f64> {
    let z = log_sum_exp(log_w);
    log_w.iter().map(|l| (l - z).exp()).collect()
}

/// Kish's effective sample size of normalised weights, `1 / sum(w^2)`.
pub fn ess(w: &[f64]) -> f64 {
    1.0 / w.iter().map(|w| w * w).sum::<f64>()
}

/// Systematic resampling: `n` indices drawn in proportion to the
/// normalised weights `w`, with one uniform number (the lowest variance of
/// the standard schemes; Douc et al. 2005).
pub fn systematic(w: &[f64], n: usize, rng: &mut impl Rng) -> Vec<usize> {
    let u0: f64 = rng.random::<f64>() / n as f64;
    let mut out = Vec::with_capacity(n);
    let (mut cum, mut i) = (w.first().copied().unwrap_or(0.0), 0);
    for k in 0..n {
        let u = u0 + k as f64 / n as f64;
        while u > cum && i + 1 < w.len() {
            i += 1;
            cum += w[i];
        }
        out.push(i);
    }
    out
}

/// The `q` quantile of equally weighted `x` (linear between order
/// statistics, as NumPy's default).
pub fn quantile(x: &[f64], q: f64) -> f64 {
    let mut s: Vec<f64> = x.to_vec();
    s.sort_by(f64::total_cmp);
    if s.is_empty() {
        return f64::NAN;
    }
    let h = q.clamp(0.0, 1.0) * (s.len() - 1) as f64;
    let (lo, frac) = (h.floor() as usize, h - h.floor());
    let hi = (lo + 1).min(s.len() - 1);
    s[lo] + frac * (s[hi] - s[lo])
}

/// The mean and covariance of equally weighted points (rows of `x`).
pub fn mean_and_covariance(x: &[Vec<f64>]) -> (Vec<f64>, DMatrix<f64>) {
    let d = x.first().map_or(0, Vec::len);
    let n = x.len().max(1) as f64;
    let mut mean = vec![0.0; d];
    for p in x {
        for (m, v) in mean.iter_mut().zip(p) {
            *m += v / n;
        }
    }
    let mut c = DMatrix::zeros(d, d);
    for p in x {
        for i in 0..d {
            for j in 0..d {
                c[(i, j)] += (p[i] - mean[i]) * (p[j] - mean[j]) / (n - 1.0).max(1.0);
            }
        }
    }
    (mean, c)
}

/// One unknown's posterior in numbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Marginal {
    /// The unknown.
    pub name: String,
    /// Posterior mean.
    pub mean: f64,
    /// Posterior standard deviation.
    pub sd: f64,
    /// Median.
    pub median: f64,
    /// 5 % quantile: with `q95`, the central 90 % interval.
    pub q05: f64,
    /// 95 % quantile.
    pub q95: f64,
    /// The 90 % interval's width over the prior's 90 % width, both on the
    /// prior's scale: near 1 the data leave the number where the prior had
    /// it, near 0 they decide it.
    pub shrinkage: f64,
}

/// The marginals of equally weighted `samples` (rows: values of the
/// unknowns in `priors` order), and their correlation matrix (on the
/// priors' scales: the logarithm of log-scale unknowns).
pub fn summarise(priors: &[crate::Prior], samples: &[Vec<f64>]) -> (Vec<Marginal>, DMatrix<f64>) {
    let on_scale: Vec<Vec<f64>> = samples
        .iter()
        .map(|s| {
            s.iter()
                .zip(priors)
                .map(|(v, p)| match p.scale {
                    crate::Scale::Linear => *v,
                    crate::Scale::Log => v.ln(),
                })
                .collect()
        })
        .collect();
    let (_, cov) = mean_and_covariance(&on_scale);
    let d = priors.len();
    let corr = DMatrix::from_fn(d, d, |i, j| {
        cov[(i, j)] / (cov[(i, i)] * cov[(j, j)]).sqrt()
    });
    let marginals = priors
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let col: Vec<f64> = samples.iter().map(|s| s[k]).collect();
            let scaled: Vec<f64> = on_scale.iter().map(|s| s[k]).collect();
            let n = col.len().max(1) as f64;
            let mean = col.iter().sum::<f64>() / n;
            let var = col.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
            let width = quantile(&scaled, 0.95) - quantile(&scaled, 0.05);
            Marginal {
                name: p.name.clone(),
                mean,
                sd: var.sqrt(),
                median: quantile(&col, 0.5),
                q05: quantile(&col, 0.05),
                q95: quantile(&col, 0.95),
                shrinkage: width / (0.9 * p.width()),
            }
        })
        .collect();
    (marginals, corr)
}
