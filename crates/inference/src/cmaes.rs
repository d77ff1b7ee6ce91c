//! A point estimate by CMA-ES (Hansen 2016, "The CMA Evolution Strategy: A
//! Tutorial", the (mu/mu_w, lambda) strategy with rank-one and rank-mu
//! updates), restarted with a doubled population (IPOP; Auger & Hansen
//! 2005) until the budget is spent. It searches the priors' unit cube:
//! a sample outside is evaluated at its projection onto the cube, with a
//! penalty growing with its distance (a simple form of Hansen's boundary
//! handling), so every evaluated point lies in the prior ranges.

use crate::{InferError, Prior, prior};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// The settings of a CMA-ES search.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CmaesSettings {
    /// Seed of the random generator.
    pub seed: u64,
    /// Most cost evaluations in all restarts.
    pub max_evaluations: u64,
    /// Most restarts after the first search.
    pub max_restarts: usize,
    /// Initial step on the unit cube (0.3: a third of every range).
    pub sigma0: f64,
    /// A search ends when the best costs of its last generations differ by
    /// less than this.
    pub tol_fun: f64,
}

impl CmaesSettings {
    /// Refuses settings outside their rules, by key.
    pub fn check(&self) -> Result<(), InferError> {
        let bad = |key: &str, value: String, rule: &str| InferError::settings(key, value, rule);
        if !(self.sigma0 > 0.0 && self.sigma0 <= 1.0) {
            return Err(bad("sigma0", self.sigma0.to_string(), "must lie in (0, 1]"));
        }
        if !(self.tol_fun >= 0.0 && self.tol_fun.is_finite()) {
            return Err(bad(
                "tol_fun",
                self.tol_fun.to_string(),
                "must be finite and not negative",
            ));
        }
        if !(10..=1_000_000_000).contains(&self.max_evaluations) {
            return Err(bad(
                "max_evaluations",
                self.max_evaluations.to_string(),
                "must lie in 10..=10^9",
            ));
        }
        if self.max_restarts > 20 {
            return Err(bad(
                "max_restarts",
                self.max_restarts.to_string(),
                "at most 20 (each doubles the population)",
            ));
        }
        Ok(())
    }
}

/// What a search found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CmaesResult {
    /// The best point's values (priors order).
    pub best: Vec<f64>,
    /// Its cost.
    pub cost: f64,
    /// Evaluations used.
    pub evaluations: u64,
    /// Of which failed (NaN).
    pub failed: u64,
    /// Each search's best cost and population size, first to last.
    pub searches: Vec<(f64, usize)>,
}

/// The cost of a batch of points (values in priors order); NaN where it
/// could not be computed (counted, and ranked last).
pub type BatchCost<'a> = dyn FnMut(&[Vec<f64>]) -> Vec<f64> + 'a;

/// Minimises `cost` over the priors' ranges. `progress` sees the
/// evaluations used and the best cost after every generation.
pub fn cmaes(
    priors: &[Prior],
    settings: &CmaesSettings,
    cost: &mut BatchCost<'_>,
    progress: &mut dyn FnMut(u64, f64),
) -> Result<CmaesResult, InferError> {
    prior::check_all(priors)?;
    settings.check()?;
    let n = priors.len();
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
    let mut best = CmaesResult {
        best: prior::values(priors, &vec![0.5; n]),
        cost: f64::INFINITY,
        evaluations: 0,
        failed: 0,
        searches: Vec::new(),
    };
    let lambda0 = 4 + (3.0 * (n as f64).ln()).floor() as usize;
    for restart in 0..=settings.max_restarts {
        let lambda = lambda0 << restart;
        // The first search starts at the ranges' centre, restarts anywhere.
        let m0: Vec<f64> = if restart == 0 {
            vec![0.5; n]
        } else {
            (0..n).map(|_| rng.random::<f64>()).collect()
        };
        let found = search(
            priors, settings, lambda, &m0, &mut rng, cost, &mut best, progress,
        );
        best.searches.push((found, lambda));
        if best.evaluations + lambda as u64 > settings.max_evaluations {
            break;
        }
    }
    Ok(best)
}

/// One CMA-ES search from `m0`; returns its best cost, updating `best`.
#[allow(clippy::too_many_arguments)]
fn search(
    priors: &[Prior],
    settings: &CmaesSettings,
    lambda: usize,
    m0: &[f64],
    rng: &mut ChaCha8Rng,
    cost: &mut BatchCost<'_>,
    best: &mut CmaesResult,
    progress: &mut dyn FnMut(u64, f64),
) -> f64 {
    let n = priors.len();
    let nf = n as f64;
    let mu = lambda / 2;
    let raw: Vec<f64> = (0..mu)
        .map(|i| ((mu as f64) + 0.5).ln() - ((i + 1) as f64).ln())
        .collect();
    let sw: f64 = raw.iter().sum();
    let w: Vec<f64> = raw.iter().map(|x| x / sw).collect();
    let mu_eff = 1.0 / w.iter().map(|x| x * x).sum::<f64>();
    let c_sigma = (mu_eff + 2.0) / (nf + mu_eff + 5.0);
    let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
    let c_c = (4.0 + mu_eff / nf) / (nf + 4.0 + 2.0 * mu_eff / nf);
    let c_1 = 2.0 / ((nf + 1.3).powi(2) + mu_eff);
    let c_mu = (1.0 - c_1).min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((nf + 2.0).powi(2) + mu_eff));
    let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
    let mut m = DVector::from_column_slice(m0);
    let mut sigma = settings.sigma0;
    let mut c = DMatrix::<f64>::identity(n, n);
    let (mut p_sigma, mut p_c) = (DVector::zeros(n), DVector::zeros(n));
    let mut history: Vec<f64> = Vec::new();
    let window = 10 + (30.0 * nf / lambda as f64).ceil() as usize;
    let mut search_best = f64::INFINITY;
    for g in 0.. {
        if best.evaluations + lambda as u64 > settings.max_evaluations {
            break;
        }
        let Some(eig) = c.clone().try_symmetric_eigen(1e-14, 10_000) else {
            break;
        };
        let d: DVector<f64> = eig.eigenvalues.map(|v| v.max(1e-300).sqrt());
        let b = eig.eigenvectors;
        let zs: Vec<DVector<f64>> = (0..lambda)
            .map(|_| DVector::from_fn(n, |_, _| rng.sample(StandardNormal)))
            .collect();
        let ys: Vec<DVector<f64>> = zs.iter().map(|z| &b * d.component_mul(z)).collect();
        let xs: Vec<DVector<f64>> = ys.iter().map(|y| &m + y * sigma).collect();
        let clamped: Vec<Vec<f64>> = xs
            .iter()
            .map(|x| x.iter().map(|v| v.clamp(0.0, 1.0)).collect())
            .collect();
        let values: Vec<Vec<f64>> = clamped.iter().map(|u| prior::values(priors, u)).collect();
        let f = cost(&values);
        best.evaluations += lambda as u64;
        let scored: Vec<f64> = f
            .iter()
            .zip(xs.iter().zip(&clamped))
            .map(|(f, (x, u))| {
                if f.is_nan() {
                    best.failed += 1;
                    return f64::INFINITY;
                }
                let dist2: f64 = x.iter().zip(u).map(|(a, b)| (a - b).powi(2)).sum();
                f + (1.0 + f.abs()) * 100.0 * dist2
            })
            .collect();
        let mut order: Vec<usize> = (0..lambda).collect();
        order.sort_by(|&i, &j| scored[i].total_cmp(&scored[j]));
        let k = order[0];
        if f[k] < best.cost && scored[k] == f[k] {
            best.cost = f[k];
            best.best = values[k].clone();
        }
        search_best = search_best.min(f[k]);
        progress(best.evaluations, best.cost);
        let y_w: DVector<f64> = order[..mu]
            .iter()
            .zip(&w)
            .map(|(&k, wi)| &ys[k] * *wi)
            .fold(DVector::zeros(n), |a, b| a + b);
        m += &y_w * sigma;
        // C^(-1/2) y_w = B D^-1 B^T y_w.
        let c_inv_sqrt_y = &b * (b.transpose() * &y_w).component_div(&d);
        p_sigma =
            &p_sigma * (1.0 - c_sigma) + c_inv_sqrt_y * (c_sigma * (2.0 - c_sigma) * mu_eff).sqrt();
        let h_sigma = p_sigma.norm() / (1.0 - (1.0 - c_sigma).powi(2 * (g + 1))).sqrt()
            < (1.4 + 2.0 / (nf + 1.0)) * chi_n;
        let hs = if h_sigma { 1.0 } else { 0.0 };
        p_c = &p_c * (1.0 - c_c) + &y_w * (hs * (c_c * (2.0 - c_c) * mu_eff).sqrt());
        let rank_mu = order[..mu]
            .iter()
            .zip(&w)
            .map(|(&k, wi)| &ys[k] * ys[k].transpose() * *wi)
            .fold(DMatrix::zeros(n, n), |a, b| a + b);
        c = &c * (1.0 - c_1 - c_mu)
            + (&p_c * p_c.transpose() + &c * ((1.0 - hs) * c_c * (2.0 - c_c))) * c_1
            + rank_mu * c_mu;
        sigma *= ((c_sigma / d_sigma) * (p_sigma.norm() / chi_n - 1.0)).exp();
        history.push(scored[order[0]]);
        // Ends: the last generations' best costs agree, the steps are
        // below any resolution, or the covariance is degenerate.
        if history.len() >= window {
            let last = &history[history.len() - window..];
            let (lo, hi) = last
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(*v), b.max(*v))
                });
            if hi - lo <= settings.tol_fun {
                break;
            }
        }
        let dmax = d.max();
        if sigma * dmax < 1e-12 || dmax / d.min().max(1e-300) > 1e7 || !sigma.is_finite() {
            break;
        }
    }
    search_best
}
