//! The fit itself (several starts of Levenberg-Marquardt) and its report:
//! estimates, identifiability, warnings.

use super::*;

/// One fitted parameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// Which.
    pub param: Param,
    /// Value.
    pub value: f64,
    /// 95 % confidence interval (from the log-parameter standard error).
    pub ci95: [f64; 2],
    /// Relative standard error (the log-parameter standard error).
    pub rel_std_error: f64,
}

/// Identifiability of every parameter (free and fixed, and `f_ref`) at the fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Identifiability {
    /// Parameter names, in column order.
    pub params: Vec<&'static str>,
    /// Singular values of the column-scaled Jacobian in log-parameters, largest first.
    pub singular_values: Vec<f64>,
    /// For each singular value, the parameter with the largest weight in its direction.
    pub dominant: Vec<&'static str>,
    /// Relative standard error each parameter would have if all eleven were
    /// fitted (a diagnostic of the design; the fit's uncertainties are
    /// [`Estimate::rel_std_error`], with the fixed parameters fixed).
    pub rel_std_errors: Vec<f64>,
    /// Largest |correlation| of each parameter with another, and with which.
    pub worst_correlation: Vec<(f64, &'static str)>,
}

/// The outcome of a fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitReport {
    /// The fitted set (fixed parameters at their priors).
    pub params: ParamSet,
    /// The free parameters with intervals.
    pub estimates: Vec<Estimate>,
    /// Fixed parameters and their values.
    pub fixed: Vec<(Param, f64)>,
    /// Residual RMS per trace, mN.
    pub rms_per_trace: Vec<(String, f64)>,
    /// Residual standard deviation, mN.
    pub sigma: f64,
    /// Cost at each start's end.
    pub start_costs: Vec<f64>,
    /// Starts at which the model could not be evaluated (skipped).
    pub skipped_starts: usize,
    /// Iterations and residual evaluations of the best start.
    pub iterations: usize,
    /// Residual evaluations over all starts.
    pub evaluations: usize,
    /// All-parameter identifiability at the fit.
    pub identifiability: Identifiability,
    /// Whether the best start converged (false: it ran out of iterations).
    pub converged: bool,
    /// Where the fixed parameters' values came from.
    pub fixed_from: FixedFrom,
    /// Model comparison at the fit (Gaussian errors of unknown variance).
    pub information: Information,
}

/// Information criteria of a least-squares fit with `n` residuals and `k`
/// fitted numbers (the free parameters and two baseline numbers per trace):
/// `AIC = n ln(RSS/n) + 2k`, `BIC = n ln(RSS/n) + k ln n` (Akaike 1974,
/// Schwarz 1978; up to a constant shared by every model of the same data).
/// The smaller wins; a difference over about 10 is decisive (Burnham &
/// Anderson 2002; Kass & Raftery 1995).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Information {
    /// Residuals.
    pub n: usize,
    /// Fitted numbers.
    pub k: usize,
    /// Residual sum of squares, mN^2.
    pub rss: f64,
    /// Akaike's information criterion.
    pub aic: f64,
    /// The Bayesian (Schwarz) information criterion.
    pub bic: f64,
}

impl Information {
    /// The criteria of `rss` over `n` residuals with `k` fitted numbers.
    pub fn new(n: usize, k: usize, rss: f64) -> Self {
        let nf = n as f64;
        let fit = nf * (rss / nf).ln();
        Self {
            n,
            k,
            rss,
            aic: fit + 2.0 * k as f64,
            bic: fit + k as f64 * nf.ln(),
        }
    }
}

impl FitReport {
    /// Why this fit must not be used as a parameter set: not converged,
    /// uncertainties that are not finite numbers. Empty: usable.
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        if !self.converged {
            out.push(format!(
                "the best start did not converge within max_iterations ({} iterations)",
                self.iterations
            ));
        }
        for e in &self.estimates {
            if !(e.rel_std_error.is_finite() && e.ci95.iter().all(|v| v.is_finite() && *v > 0.0)) {
                out.push(format!(
                    "{}: its uncertainty is not a finite number (relative se {}, interval {:?}): \
                     the data do not determine it; fix it (remove it from `free`) or add data",
                    e.param.name(),
                    e.rel_std_error,
                    e.ci95
                ));
            }
        }
        if !self.sigma.is_finite() {
            out.push(format!("the residual sd is {}", self.sigma));
        }
        out
    }
}

/// Warnings about fitted values the data hardly determine, each naming the
/// parameter: a relative standard error over 100 %, a 95 % interval that
/// spans more than a factor of 10, a value at (within 0.1 % of) a bound of
/// [`Param::bounds`]. The uncertainty is the one of the free parameters
/// fitted with the others fixed (the first table of the report).
pub fn warnings(estimates: &[Estimate]) -> Vec<String> {
    let mut out = Vec::new();
    for e in estimates {
        let name = e.param.name();
        if e.rel_std_error.is_finite() && e.rel_std_error > 1.0 {
            out.push(format!(
                "{name}: relative standard error {:.0} % (over 100 %): the data hardly determine it",
                100.0 * e.rel_std_error
            ));
        }
        let [lo, hi] = e.ci95;
        if lo.is_finite() && hi.is_finite() && lo > 0.0 && hi / lo > 10.0 {
            out.push(format!(
                "{name}: its 95 % interval {lo:.3e} .. {hi:.3e} spans a factor of {:.1e}",
                hi / lo
            ));
        }
        let (blo, bhi) = e.param.bounds();
        for (b, which) in [(blo, "lower"), (bhi, "upper")] {
            if (e.value / b - 1.0).abs() < 1e-3 {
                out.push(format!(
                    "{name} = {:.4e} sits on its {which} bound {b:e}: the fit pushed it as far as \
                     allowed; its interval means nothing, fix it or add data",
                    e.value
                ));
            }
        }
    }
    out
}

/// Fits `traces` with the settings `cfg`; `progress(start, iteration, cost)`
/// after every iteration, which may stop the fit ([`FitError::Stopped`]).
pub fn fit(
    traces: &[Trace],
    cfg: &FitConfig,
    progress: impl FnMut(usize, usize, f64) -> ControlFlow<()>,
) -> Result<FitReport, FitError> {
    fit_until(traces, cfg, progress, &|| false)
}

/// [`fit`], also stopped ([`FitError::Stopped`]) as soon as `stop()` is
/// true, which is asked before every evaluation of the residuals (for
/// Ctrl-C: an iteration evaluates them once per free parameter and more).
pub fn fit_until(
    traces: &[Trace],
    cfg: &FitConfig,
    mut progress: impl FnMut(usize, usize, f64) -> ControlFlow<()>,
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<FitReport, FitError> {
    let err = |e| FitError::Solver(Box::new(e));
    // Callers that did not validate (with the file name) get the same checks.
    cfg.validate("fit config")?;
    let base = cfg.base()?;
    let problem = Gm1Fit::new(traces, base, cfg.free.clone(), cfg.dt).with_stop(stop);
    let p0 = problem.log_params(&base);
    let mut rng = SplitMix64(cfg.seed);
    let solver = lsq::LevenbergMarquardt {
        max_iterations: cfg.max_iterations,
        ..Default::default()
    };
    let mut best: Option<lsq::Solution> = None;
    let mut start_costs = Vec::new();
    let mut evaluations = 0;
    let mut skipped_starts = 0;
    for s in 0..cfg.starts.max(1) {
        let start: Vec<f64> = if s == 0 {
            p0.clone()
        } else {
            p0.iter()
                .map(|v| v + cfg.spread * (2.0 * rng.uniform() - 1.0))
                .collect()
        };
        let stopped = |iteration: usize| FitError::Stopped {
            what: "the fit".into(),
            at: format!("start {}, iteration {iteration}", s + 1),
        };
        let sol = match solver.minimize(&problem, &start, |it| progress(s, it.iteration, it.cost)) {
            Ok(sol) => sol,
            // A start from which the model cannot even be evaluated is skipped.
            Err(lsq::LsqError::NonFiniteStart { .. })
            | Err(lsq::LsqError::Evaluation { iteration: 0, .. }) => {
                skipped_starts += 1;
                continue;
            }
            Err(lsq::LsqError::Stopped { iteration }) => return Err(stopped(iteration)),
            Err(e) => return Err(err(e)),
        };
        evaluations += sol.evaluations;
        start_costs.push(sol.cost);
        if best.as_ref().is_none_or(|b| sol.cost < b.cost) {
            best = Some(sol);
        }
    }
    let best =
        best.ok_or_else(|| invalid("fit", "starts", cfg.starts, "no start could be evaluated"))?;
    let extra = 2 * traces.len();
    let diag = lsq::diagnose(&best, extra);
    let params = problem.params_at(&best.params);
    let estimates = problem
        .free()
        .iter()
        .enumerate()
        .map(|(j, &param)| {
            let se = diag.std_errors[j];
            let v = best.params[j];
            Estimate {
                param,
                value: v.exp(),
                ci95: [(v - 1.96 * se).exp(), (v + 1.96 * se).exp()],
                rel_std_error: se,
            }
        })
        .collect();
    let fixed = Param::ALL
        .iter()
        .filter(|p| !cfg.free.contains(p))
        .map(|&p| (p, p.get(&params)))
        .collect();
    let rms = problem.rms_per_trace(&best.params)?;
    let information = Information::new(
        best.residuals.len(),
        cfg.free.len() + extra,
        2.0 * best.cost,
    );
    // Identifiability of all eleven parameters (and any free transform
    // parameter) at the fitted point.
    let mut listed = Param::ALL.to_vec();
    listed.extend(cfg.free.iter().filter(|p| !Param::ALL.contains(p)));
    let all = Gm1Fit::new(traces, params, listed.clone(), cfg.dt);
    let pa = all.log_params(&params);
    let mut r = vec![0.0; lsq::Problem::n_residuals(&all)];
    // The model's own error (it names the file and the rule) if it fails here.
    lsq::Problem::residuals(&all, &pa, &mut r)?;
    let mut jac = nalgebra::DMatrix::zeros(r.len(), pa.len());
    lsq::Problem::jacobian(&all, &pa, &r, &mut jac)?;
    let cost = 0.5 * r.iter().map(|v| v * v).sum::<f64>();
    let full = lsq::Solution {
        params: pa,
        residuals: r,
        jacobian: jac,
        cost,
        iterations: 0,
        evaluations: 0,
        stop: lsq::Stop::Gradient,
    };
    let fd = lsq::diagnose(&full, extra);
    let names: Vec<&'static str> = listed.iter().map(|p| p.name()).collect();
    let dominant = (0..fd.singular_values.len())
        .map(|k| {
            let col = fd.directions.column(k);
            let (i, _) = col.iter().enumerate().fold((0, 0.0), |acc, (i, v)| {
                if v.abs() > acc.1 { (i, v.abs()) } else { acc }
            });
            names[i]
        })
        .collect();
    let worst_correlation = (0..names.len())
        .map(|i| {
            if fd.correlation[(i, i)].is_nan() {
                return (f64::NAN, "(cannot be estimated: undetermined)");
            }
            let (j, c) = (0..names.len())
                .filter(|j| *j != i)
                .map(|j| (j, fd.correlation[(i, j)]))
                .fold(
                    (0, 0.0f64),
                    |acc, x| if x.1.abs() > acc.1.abs() { x } else { acc },
                );
            (c, names[j])
        })
        .collect();
    Ok(FitReport {
        params,
        estimates,
        fixed,
        rms_per_trace: traces.iter().map(|t| t.file.clone()).zip(rms).collect(),
        sigma: diag.sigma2.sqrt(),
        start_costs,
        skipped_starts,
        iterations: best.iterations,
        converged: best.stop != lsq::Stop::MaxIterations,
        fixed_from: cfg.fixed_from,
        information,
        evaluations,
        identifiability: Identifiability {
            params: names,
            singular_values: fd.singular_values,
            dominant,
            rel_std_errors: fd.std_errors,
            worst_correlation,
        },
    })
}
