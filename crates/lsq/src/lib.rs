//! Nonlinear least squares.
//!
//! *What* is solved is a [`Problem`]: residuals `r(p)` (and optionally their
//! Jacobian; forward differences otherwise). *How*: [`LevenbergMarquardt`],
//! with Marquardt's diagonal scaling and an observer called at every
//! iteration (the library never prints). [`diagnose`] turns the Jacobian at the
//! solution into standard errors, a correlation matrix and the singular
//! values that tell which parameter directions the data identify.

use nalgebra::{DMatrix, DVector};

/// The errors of this crate; `E` is the problem's own error
/// ([`Problem::Error`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LsqError<E: std::error::Error + 'static> {
    /// The residuals could not be evaluated where they had to be (the start,
    /// the Jacobian there): the problem's own error.
    #[error("residual evaluation failed at iteration {iteration}: {source}")]
    Evaluation {
        /// Iteration.
        iteration: usize,
        /// What the problem said.
        #[source]
        source: E,
    },
    /// A residual is NaN or infinite at the starting point.
    #[error("residual {index} is non-finite at the starting point")]
    NonFiniteStart {
        /// Index of the residual.
        index: usize,
    },
    /// The observer or the problem ([`Problem::stop_requested`]) asked to
    /// stop (a cancelled fit): no solution.
    #[error("stopped by the caller at iteration {iteration}")]
    Stopped {
        /// The last iteration made.
        iteration: usize,
    },
    /// Sizes do not fit.
    #[error("{what}: expected {expected}, got {got}")]
    Size {
        /// What.
        what: &'static str,
        /// Expected size.
        expected: usize,
        /// Given size.
        got: usize,
    },
}

/// A least-squares problem: minimise `|r(p)|^2 / 2`.
pub trait Problem {
    /// Why the residuals cannot be evaluated at a point (a model that
    /// fails there). Away from the start such a point is a rejected step.
    type Error: std::error::Error + Send + Sync + 'static;
    /// Number of parameters.
    fn n_params(&self) -> usize;
    /// Number of residuals.
    fn n_residuals(&self) -> usize;
    /// Residuals at `p`, into `r` (length [`Problem::n_residuals`]).
    fn residuals(&self, p: &[f64], r: &mut [f64]) -> Result<(), Self::Error>;
    /// Asked before every evaluation (also before each column of
    /// [`forward_difference`]): `true` stops the minimisation with
    /// [`LsqError::Stopped`] (a caller's cancellation, faster than the
    /// observer, which is called once per iteration). Once it has said
    /// `true` it must keep saying so. Never by default.
    fn stop_requested(&self) -> bool {
        false
    }
    /// Box bounds `(lower, upper)` of parameter `j`; steps are projected onto
    /// the box. Unbounded by default.
    fn bounds(&self, _j: usize) -> (f64, f64) {
        (f64::NEG_INFINITY, f64::INFINITY)
    }
    /// Jacobian `dr/dp` at `p` (with `r = r(p)`); forward differences by default,
    /// with steps `1e-6 (1 + |p_j|)`.
    fn jacobian(&self, p: &[f64], r: &[f64], jac: &mut DMatrix<f64>) -> Result<(), Self::Error> {
        forward_difference(self, p, r, jac)
    }
}

/// Forward-difference Jacobian, column by column. When the problem asks to
/// stop ([`Problem::stop_requested`]) it returns at once, the Jacobian
/// unfinished, and the minimiser stops.
pub fn forward_difference<P: Problem + ?Sized>(
    problem: &P,
    p: &[f64],
    r: &[f64],
    jac: &mut DMatrix<f64>,
) -> Result<(), P::Error> {
    let mut q = p.to_vec();
    let mut rq = vec![0.0; r.len()];
    for j in 0..p.len() {
        if problem.stop_requested() {
            return Ok(());
        }
        let h = 1e-6 * (1.0 + p[j].abs());
        q[j] = p[j] + h;
        problem.residuals(&q, &mut rq)?;
        for i in 0..r.len() {
            jac[(i, j)] = (rq[i] - r[i]) / h;
        }
        q[j] = p[j];
    }
    Ok(())
}

/// Levenberg-Marquardt settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevenbergMarquardt {
    /// Most iterations (accepted or not).
    pub max_iterations: usize,
    /// Stop when the relative decrease of the cost is below this.
    pub ftol: f64,
    /// Stop when the relative step is below this.
    pub xtol: f64,
    /// Initial damping.
    pub lambda: f64,
}

impl Default for LevenbergMarquardt {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            ftol: 1e-10,
            xtol: 1e-10,
            lambda: 1e-3,
        }
    }
}

/// What the observer sees after each iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iteration {
    /// Iteration number (from 1).
    pub iteration: usize,
    /// Cost `|r|^2 / 2` after it.
    pub cost: f64,
    /// Damping after it.
    pub lambda: f64,
    /// Whether the step was accepted.
    pub accepted: bool,
}

/// Why the solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// Relative cost decrease below `ftol`.
    Cost,
    /// Relative step below `xtol`.
    Step,
    /// Gradient zero.
    Gradient,
    /// `max_iterations` reached.
    MaxIterations,
}

/// The result of a minimisation.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// Parameters at the minimum.
    pub params: Vec<f64>,
    /// Residuals there.
    pub residuals: Vec<f64>,
    /// Jacobian there.
    pub jacobian: DMatrix<f64>,
    /// Cost `|r|^2 / 2`.
    pub cost: f64,
    /// Iterations made.
    pub iterations: usize,
    /// Residual evaluations (including those of the Jacobian by differences).
    pub evaluations: usize,
    /// Why it stopped.
    pub stop: Stop,
}

impl LevenbergMarquardt {
    /// Minimises from `p0`; `observer` sees every iteration and may stop the
    /// minimisation (`ControlFlow::Break`: [`LsqError::Stopped`]).
    pub fn minimize<P: Problem + ?Sized>(
        &self,
        problem: &P,
        p0: &[f64],
        mut observer: impl FnMut(&Iteration) -> std::ops::ControlFlow<()>,
    ) -> Result<Solution, LsqError<P::Error>> {
        let (n, m) = (problem.n_params(), problem.n_residuals());
        if p0.len() != n {
            return Err(LsqError::Size {
                what: "starting point",
                expected: n,
                got: p0.len(),
            });
        }
        let halt = |iteration: usize| {
            if problem.stop_requested() {
                Err(LsqError::Stopped { iteration })
            } else {
                Ok(())
            }
        };
        // An evaluation: stopped, failed (the problem's error), or done.
        let eval = |p: &[f64], r: &mut [f64], iteration: usize| {
            halt(iteration)?;
            problem
                .residuals(p, r)
                .map_err(|source| LsqError::Evaluation { iteration, source })
        };
        let mut p = p0.to_vec();
        let mut r = vec![0.0; m];
        eval(&p, &mut r, 0)?;
        if let Some(index) = r.iter().position(|v| !v.is_finite()) {
            return Err(LsqError::NonFiniteStart { index });
        }
        let mut evaluations = 1;
        let mut cost = half_norm2(&r);
        let mut jac = DMatrix::zeros(m, n);
        halt(0)?;
        problem
            .jacobian(&p, &r, &mut jac)
            .map_err(|source| LsqError::Evaluation {
                iteration: 0,
                source,
            })?;
        halt(0)?;
        evaluations += n;
        let mut lambda = self.lambda;
        let mut trial = vec![0.0; m];
        let mut stop = Stop::MaxIterations;
        let mut iterations = 0;
        for it in 1..=self.max_iterations {
            iterations = it;
            let jtj = jac.tr_mul(&jac);
            let g = jac.tr_mul(&DVector::from_column_slice(&r));
            if g.amax() == 0.0 {
                stop = Stop::Gradient;
                break;
            }
            let mut a = jtj.clone();
            for j in 0..n {
                a[(j, j)] += lambda * jtj[(j, j)].max(1e-12);
            }
            let step = match a.clone().cholesky() {
                Some(ch) => ch.solve(&(-&g)),
                None => a
                    .svd(true, true)
                    .solve(&(-&g), 1e-14)
                    .unwrap_or_else(|_| DVector::zeros(n)),
            };
            let q: Vec<f64> = p
                .iter()
                .zip(step.iter())
                .enumerate()
                .map(|(j, (a, b))| {
                    let (lo, hi) = problem.bounds(j);
                    (a + b).clamp(lo, hi)
                })
                .collect();
            let mut accepted = match eval(&q, &mut trial, it) {
                Ok(()) => {
                    evaluations += 1;
                    let c = half_norm2(&trial);
                    c.is_finite() && c < cost
                }
                Err(e @ LsqError::Stopped { .. }) => return Err(e),
                // A point where the model fails is a rejected step.
                Err(_) => false,
            };
            // A point where the Jacobian cannot be formed is rejected too.
            let mut trial_jac = DMatrix::zeros(0, 0);
            if accepted {
                halt(it)?;
                trial_jac = DMatrix::zeros(m, n);
                accepted = problem.jacobian(&q, &trial, &mut trial_jac).is_ok()
                    && trial_jac.iter().all(|v| v.is_finite());
                halt(it)?;
                evaluations += n;
            }
            if accepted {
                let c = half_norm2(&trial);
                let rel_cost = (cost - c) / cost.max(1e-300);
                let rel_step = q
                    .iter()
                    .zip(&p)
                    .fold(0.0f64, |acc, (a, b)| acc.max((a - b).abs()))
                    / (1e-12 + p.iter().fold(0.0f64, |acc, v| acc.max(v.abs())));
                p = q;
                std::mem::swap(&mut r, &mut trial);
                jac = trial_jac;
                cost = c;
                lambda = (lambda / 3.0).max(1e-12);
                if observer(&Iteration {
                    iteration: it,
                    cost,
                    lambda,
                    accepted,
                })
                .is_break()
                {
                    return Err(LsqError::Stopped { iteration: it });
                }
                if rel_cost < self.ftol {
                    stop = Stop::Cost;
                    break;
                }
                if rel_step < self.xtol {
                    stop = Stop::Step;
                    break;
                }
            } else {
                lambda *= 4.0;
                if observer(&Iteration {
                    iteration: it,
                    cost,
                    lambda,
                    accepted,
                })
                .is_break()
                {
                    return Err(LsqError::Stopped { iteration: it });
                }
                if lambda > 1e12 {
                    stop = Stop::Step;
                    break;
                }
            }
        }
        Ok(Solution {
            params: p,
            residuals: r,
            jacobian: jac,
            cost,
            iterations,
            evaluations,
            stop,
        })
    }
}

fn half_norm2(r: &[f64]) -> f64 {
    0.5 * r.iter().map(|v| v * v).sum::<f64>()
}

/// Identifiability and uncertainty at a solution.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostics {
    /// Residual variance `s^2 = |r|^2 / (m - dof_used)`.
    pub sigma2: f64,
    /// Standard errors of the parameters (`s^2 (J^T J)^-1`, pseudo-inverse).
    pub std_errors: Vec<f64>,
    /// Correlation matrix of the estimates, each in [-1, 1]; NaN where a
    /// parameter lies in a direction the data do not determine.
    pub correlation: DMatrix<f64>,
    /// Singular values of `J` with its columns scaled to unit norm, largest first.
    pub singular_values: Vec<f64>,
    /// The right singular vectors (columns), in the same order.
    pub directions: DMatrix<f64>,
}

/// The correlation matrix of the estimates from the SVD of the
/// column-scaled Jacobian (`s`, `v_t`): `V S^-2 V^T` over the directions the
/// data determine (singular values above [`CORRELATION_RTOL`] of the
/// largest), which is positive semi-definite by construction, so every
/// correlation lies in [-1, 1]. A parameter with weight in an undetermined
/// direction has no correlation that can be estimated: its row and column
/// are NaN, never a number beyond +-1 read off a near-singular inverse.
/// (Column scaling does not change correlations.)
fn correlations(s: &nalgebra::DVector<f64>, v_t: &DMatrix<f64>, n: usize) -> DMatrix<f64> {
    let s_max = s.iter().copied().fold(0.0f64, f64::max);
    let kept: Vec<usize> = (0..s.len())
        .filter(|&k| s_max > 0.0 && s[k] > CORRELATION_RTOL * s_max)
        .collect();
    let undetermined: Vec<bool> = (0..n)
        .map(|i| {
            let null: f64 = (0..s.len())
                .filter(|k| !kept.contains(k))
                .map(|k| v_t[(k, i)].powi(2))
                .sum();
            // Fewer singular values than parameters (m < n) leave the rest undetermined.
            null > 1e-6 || s.len() < n
        })
        .collect();
    let cov = DMatrix::from_fn(n, n, |i, j| {
        kept.iter()
            .map(|&k| v_t[(k, i)] * v_t[(k, j)] / (s[k] * s[k]))
            .sum::<f64>()
    });
    DMatrix::from_fn(n, n, |i, j| {
        if undetermined[i] || undetermined[j] {
            return f64::NAN;
        }
        let d = (cov[(i, i)] * cov[(j, j)]).sqrt();
        if d > 0.0 {
            (cov[(i, j)] / d).clamp(-1.0, 1.0)
        } else {
            f64::NAN
        }
    })
}

/// Singular values of the column-scaled Jacobian below this fraction of the
/// largest count as undetermined directions (a condition number of `J^T J`
/// above 10^16, where double precision has no digits left).
pub const CORRELATION_RTOL: f64 = 1e-8;

/// Standard errors, correlations and singular values from the Jacobian at a
/// solution; `extra_dof` counts parameters eliminated outside the problem
/// (e.g. per-trace baselines solved linearly).
pub fn diagnose(sol: &Solution, extra_dof: usize) -> Diagnostics {
    let (m, n) = sol.jacobian.shape();
    let dof = m.saturating_sub(n + extra_dof).max(1);
    let sigma2 = 2.0 * sol.cost / dof as f64;
    let jtj = sol.jacobian.tr_mul(&sol.jacobian);
    let cov = jtj
        .clone()
        .pseudo_inverse(1e-14)
        .unwrap_or_else(|_| DMatrix::zeros(n, n))
        * sigma2;
    let std_errors: Vec<f64> = (0..n).map(|j| cov[(j, j)].max(0.0).sqrt()).collect();
    let mut scaled = sol.jacobian.clone();
    for j in 0..n {
        let norm = scaled.column(j).norm();
        if norm > 0.0 {
            scaled.column_mut(j).scale_mut(1.0 / norm);
        }
    }
    let svd = scaled.svd(false, true);
    let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
    order.sort_by(|a, b| svd.singular_values[*b].total_cmp(&svd.singular_values[*a]));
    let v_t = svd.v_t.unwrap_or_else(|| DMatrix::zeros(n, n));
    let directions = DMatrix::from_fn(n, order.len(), |i, k| v_t[(order[k], i)]);
    let correlation = correlations(&svd.singular_values, &v_t, n);
    Diagnostics {
        sigma2,
        std_errors,
        correlation,
        singular_values: order.iter().map(|&k| svd.singular_values[k]).collect(),
        directions,
    }
}
