//! The methods against problems whose answers are known in closed form.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use inference::cmaes::{CmaesSettings, cmaes};
use inference::smc::{SmcSettings, SmcState, smc, smc_bounded};
use inference::stats::{mean_and_covariance, quantile};
use inference::{InferError, Prior, Scale};
use nalgebra::{DMatrix, DVector};
use std::ops::ControlFlow;

fn settings(particles: usize, seed: u64) -> SmcSettings {
    SmcSettings {
        particles,
        seed,
        ess_fraction: 0.5,
        max_moves: 20,
        max_simulations: 10_000_000,
    }
}

/// A straight line `y = a + b x` through noisy points: with priors far
/// wider than the posterior, the posterior is Gaussian with the least-
/// squares mean and covariance `sigma^2 (X^T X)^-1`, and the evidence is
/// that Gaussian's integral over the prior's area.
struct Line {
    x: Vec<f64>,
    y: Vec<f64>,
    sigma: f64,
}

impl Line {
    fn new() -> Self {
        let x: Vec<f64> = (0..12).map(|i| i as f64 / 2.0).collect();
        // Fixed "noise" (a seeded draw would do as well; these are plain numbers).
        let noise = [
            0.3, -0.5, 0.1, 0.8, -0.2, -0.9, 0.4, 0.0, -0.3, 0.6, -0.1, 0.2,
        ];
        let y = x
            .iter()
            .zip(noise)
            .map(|(x, e)| 1.5 + 0.7 * x + e)
            .collect();
        Self { x, y, sigma: 0.5 }
    }
    fn log_likelihood(&self, t: &[f64]) -> f64 {
        let n = self.x.len() as f64;
        -0.5 * self
            .x
            .iter()
            .zip(&self.y)
            .map(|(x, y)| ((y - t[0] - t[1] * x) / self.sigma).powi(2))
            .sum::<f64>()
            - n * (self.sigma * (2.0 * std::f64::consts::PI).sqrt()).ln()
    }
    /// Posterior mean and covariance.
    fn exact(&self) -> (DVector<f64>, DMatrix<f64>) {
        let x = DMatrix::from_fn(self.x.len(), 2, |i, j| if j == 0 { 1.0 } else { self.x[i] });
        let y = DVector::from_column_slice(&self.y);
        let xtx_inv = (x.transpose() * &x).try_inverse().unwrap();
        let mean = &xtx_inv * x.transpose() * y;
        (mean, xtx_inv * self.sigma.powi(2))
    }
}

fn line_priors() -> Vec<Prior> {
    vec![
        Prior::new("a", -10.0, 10.0, Scale::Linear).unwrap(),
        Prior::new("b", -5.0, 5.0, Scale::Linear).unwrap(),
    ]
}

fn run_line(
    st: &SmcSettings,
    resume: Option<SmcState>,
    stop_at: Option<usize>,
) -> Result<SmcState, InferError> {
    let line = Line::new();
    let mut ll = |b: &[Vec<f64>]| b.iter().map(|t| line.log_likelihood(t)).collect();
    let mut cp = |s: &SmcState| {
        if Some(s.stage) == stop_at {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    };
    smc(&line_priors(), st, resume, &mut ll, &mut cp)
}

#[test]
fn smc_finds_the_gaussian_posterior_of_a_line_and_its_evidence() {
    let line = Line::new();
    let out = run_line(&settings(2000, 1), None, None).unwrap();
    assert!(out.done() && out.stage >= 3, "{:?}", out.stages);
    let (mean, cov) = mean_and_covariance(&out.samples());
    let (m, c) = line.exact();
    for i in 0..2 {
        let sd = c[(i, i)].sqrt();
        // Monte Carlo error of the mean: sd / sqrt(N_eff), N_eff some hundreds.
        assert!(
            (mean[i] - m[i]).abs() < 0.15 * sd,
            "mean {i}: {} vs {}",
            mean[i],
            m[i]
        );
        let r = (cov[(i, i)] / c[(i, i)]).sqrt();
        assert!((0.85..1.15).contains(&r), "sd {i}: ratio {r}");
    }
    let corr = cov[(0, 1)] / (cov[(0, 0)] * cov[(1, 1)]).sqrt();
    let exact = c[(0, 1)] / (c[(0, 0)] * c[(1, 1)]).sqrt();
    assert!((corr - exact).abs() < 0.05, "{corr} vs {exact}");
    // log Z = log(1 / area) + log L(mean) + log(2 pi) + 0.5 log det C.
    let log_z = -(20.0f64 * 10.0).ln()
        + line.log_likelihood(m.as_slice())
        + (2.0 * std::f64::consts::PI).ln()
        + 0.5 * c.determinant().ln();
    assert!(
        (out.log_evidence - log_z).abs() < 0.15,
        "{} vs {log_z}",
        out.log_evidence
    );
    // 90 % intervals hold the posterior's own quantiles.
    let a: Vec<f64> = out.samples().iter().map(|s| s[0]).collect();
    let (lo, hi) = (quantile(&a, 0.05), quantile(&a, 0.95));
    let z = 1.6448536269514722 * c[(0, 0)].sqrt();
    assert!((lo - (m[0] - z)).abs() < 0.1 * z && (hi - (m[0] + z)).abs() < 0.1 * z);
}

/// Early rejection changes nothing but the work: the line's likelihood
/// summed point by point, each sum stopped as soon as it falls below the
/// point's bound, gives the very particles (to the bit) that full sums
/// give, and stops a good share of the moves' sums early.
#[test]
fn early_rejection_gives_the_same_posterior_with_less_work() {
    let line = Line::new();
    let n = line.x.len() as f64;
    let norm = -n * (line.sigma * (2.0 * std::f64::consts::PI).sqrt()).ln();
    // The sum in the order the full one takes, so that a partial sum is
    // bounded by the full one exactly; (terms summed, terms in all).
    let (mut summed, mut all) = (0usize, 0usize);
    let mut bounded = |b: &[Vec<f64>], bound: &[f64]| {
        assert_eq!(b.len(), bound.len());
        Ok(b.iter()
            .zip(bound)
            .map(|(t, &lo)| {
                let mut sum = 0.0;
                all += line.x.len();
                for (x, y) in line.x.iter().zip(&line.y) {
                    sum += ((y - t[0] - t[1] * x) / line.sigma).powi(2);
                    summed += 1;
                    if -0.5 * sum + norm < lo {
                        break;
                    }
                }
                -0.5 * sum + norm
            })
            .collect())
    };
    let go = &mut |_: &SmcState| ControlFlow::Continue(());
    let st = settings(400, 7);
    let early = smc_bounded(&line_priors(), &st, None, &mut bounded, go).unwrap();
    let full = run_line(&st, None, None).unwrap();
    assert_eq!(early, full);
    assert!(early.done());
    // Rejected moves are most of the moves at these acceptance rates, and
    // most of them are far off after a few points.
    let share = summed as f64 / all as f64;
    assert!(share < 0.8, "{summed} of {all} terms summed");
}

#[test]
fn a_log_scale_prior_is_flat_in_the_logarithm() {
    // Likelihood Gaussian in ln x: the posterior of ln x is N(0.4, 0.3^2).
    let priors = vec![Prior::new("k", 0.05, 20.0, Scale::Log).unwrap()];
    let mut ll = |b: &[Vec<f64>]| {
        b.iter()
            .map(|t| -0.5 * ((t[0].ln() - 0.4) / 0.3).powi(2))
            .collect()
    };
    let out = smc(&priors, &settings(2000, 3), None, &mut ll, &mut |_| {
        ControlFlow::Continue(())
    })
    .unwrap();
    let logs: Vec<f64> = out.samples().iter().map(|s| s[0].ln()).collect();
    let n = logs.len() as f64;
    let mean = logs.iter().sum::<f64>() / n;
    let sd = (logs.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    assert!(
        (mean - 0.4).abs() < 0.05 && (sd / 0.3 - 1.0).abs() < 0.15,
        "{mean} {sd}"
    );
}

#[test]
fn a_stopped_run_resumed_from_its_checkpoint_ends_where_an_unbroken_one_does() {
    let st = settings(200, 9);
    let unbroken = run_line(&st, None, None).unwrap();
    // Stopped after stage 2; the checkpoint goes through its file format.
    let mut saved = None;
    {
        let line = Line::new();
        let mut ll = |b: &[Vec<f64>]| b.iter().map(|t| line.log_likelihood(t)).collect();
        let e = smc(&line_priors(), &st, None, &mut ll, &mut |s: &SmcState| {
            saved = Some(serde_json::to_string(s).unwrap());
            if s.stage == 2 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .unwrap_err();
        assert!(matches!(e, InferError::Stopped { stage: 2 }), "{e}");
    }
    let state: SmcState = serde_json::from_str(&saved.unwrap()).unwrap();
    let resumed = run_line(&st, Some(state), None).unwrap();
    assert_eq!(resumed, unbroken);
    // A budget that runs out mid-stage: resumed with a larger one, the same end.
    let mut small = st.clone();
    small.max_simulations = unbroken.simulations / 2;
    let mut last = None;
    let line = Line::new();
    let mut ll = |b: &[Vec<f64>]| b.iter().map(|t| line.log_likelihood(t)).collect();
    let e = smc(
        &line_priors(),
        &small,
        None,
        &mut ll,
        &mut |s: &SmcState| {
            last = Some(s.clone());
            ControlFlow::Continue(())
        },
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("budget") && e.to_string().contains("resume"),
        "{e}"
    );
    let resumed = run_line(&st, last, None).unwrap();
    assert_eq!(resumed, unbroken);
    // Other priors cannot resume it.
    let mut other = line_priors();
    other[1].upper = 6.0;
    let mut ll = |b: &[Vec<f64>]| b.iter().map(|_| 0.0).collect();
    let e = smc(&other, &st, Some(unbroken.clone()), &mut ll, &mut |_| {
        ControlFlow::Continue(())
    })
    .unwrap_err();
    assert!(e.to_string().contains("priors differ"), "{e}");
    // Nor other settings than the budget, nor a population cut short.
    let mut reseeded = st.clone();
    reseeded.seed += 1;
    let e = smc(
        &line_priors(),
        &reseeded,
        Some(unbroken.clone()),
        &mut ll,
        &mut |_| ControlFlow::Continue(()),
    )
    .unwrap_err();
    assert!(e.to_string().contains("settings differ"), "{e}");
    let mut cut = unbroken;
    cut.unit.pop();
    let e = smc(&line_priors(), &st, Some(cut), &mut ll, &mut |_| {
        ControlFlow::Continue(())
    })
    .unwrap_err();
    assert!(e.to_string().contains("incomplete"), "{e}");
}

#[test]
fn failures_are_counted_and_a_population_that_never_runs_is_refused() {
    let priors = line_priors();
    // Half the prior fails to run: the posterior lives in the other half.
    let mut ll = |b: &[Vec<f64>]| {
        b.iter()
            .map(|t| {
                if t[0] < 0.0 {
                    f64::NAN
                } else {
                    -0.5 * ((t[0] - 3.0) / 0.5).powi(2)
                }
            })
            .collect()
    };
    let out = smc(&priors, &settings(500, 2), None, &mut ll, &mut |_| {
        ControlFlow::Continue(())
    })
    .unwrap();
    assert!(out.failed > 100, "{}", out.failed);
    assert!(out.samples().iter().all(|s| s[0] >= 0.0));
    // The prior population's failed particles (-inf) survive a checkpoint's
    // JSON, and the run resumed from it ends where the unbroken one did.
    let mut stage0 = None;
    let _ = smc(
        &priors,
        &settings(500, 2),
        None,
        &mut ll,
        &mut |s: &SmcState| {
            stage0 = Some(serde_json::to_string(s).unwrap());
            ControlFlow::Break(())
        },
    );
    let stage0: SmcState = serde_json::from_str(&stage0.unwrap()).unwrap();
    assert!(stage0.log_likelihood.contains(&f64::NEG_INFINITY));
    let resumed = smc(
        &priors,
        &settings(500, 2),
        Some(stage0),
        &mut ll,
        &mut |_| ControlFlow::Continue(()),
    )
    .unwrap();
    assert_eq!(resumed, out);
    let mut never = |b: &[Vec<f64>]| vec![f64::NAN; b.len()];
    let e = smc(&priors, &settings(50, 2), None, &mut never, &mut |_| {
        ControlFlow::Continue(())
    })
    .unwrap_err();
    assert!(
        e.to_string().contains("every one of the 50 particles"),
        "{e}"
    );
}

#[test]
fn bad_priors_and_settings_are_refused_by_name() {
    for (p, says) in [
        (Prior::new("w", 1.0, 1.0, Scale::Linear), "lower < upper"),
        (Prior::new("w", 2.0, 1.0, Scale::Linear), "lower < upper"),
        (Prior::new("w", -1.0, 1.0, Scale::Log), "positive"),
        (Prior::new("w", 0.0, f64::INFINITY, Scale::Linear), "finite"),
        (Prior::new("w", f64::NAN, 1.0, Scale::Linear), "finite"),
    ] {
        let e = p.unwrap_err().to_string();
        assert!(e.contains("prior `w`") && e.contains(says), "{e}");
    }
    let mut ll = |b: &[Vec<f64>]| vec![0.0; b.len()];
    let mut go = |s: SmcSettings| {
        smc(&line_priors(), &s, None, &mut ll, &mut |_| {
            ControlFlow::Continue(())
        })
        .unwrap_err()
        .to_string()
    };
    let base = settings(100, 1);
    for (s, says) in [
        (
            SmcSettings {
                particles: 0,
                ..base.clone()
            },
            "`particles` = 0",
        ),
        (
            SmcSettings {
                max_simulations: 0,
                ..base.clone()
            },
            "`max_simulations` = 0",
        ),
        (
            SmcSettings {
                max_simulations: 1_000_000_000_000,
                ..base.clone()
            },
            "at most 10^9",
        ),
        (
            SmcSettings {
                ess_fraction: 1.0,
                ..base.clone()
            },
            "`ess_fraction` = 1",
        ),
        (
            SmcSettings {
                max_moves: 0,
                ..base.clone()
            },
            "`max_moves` = 0",
        ),
    ] {
        let e = go(s);
        assert!(e.contains(says), "{e}");
    }
    let twice = vec![line_priors()[0].clone(), line_priors()[0].clone()];
    let e = smc(&twice, &base, None, &mut ll, &mut |_| {
        ControlFlow::Continue(())
    })
    .unwrap_err();
    assert!(e.to_string().contains("named once"), "{e}");
}

fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2)
        .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
        .sum()
}

fn cma(seed: u64) -> CmaesSettings {
    CmaesSettings {
        seed,
        max_evaluations: 200_000,
        max_restarts: 4,
        sigma0: 0.3,
        tol_fun: 1e-14,
    }
}

#[test]
fn cmaes_finds_the_rosenbrock_functions_minimum() {
    for n in [2, 5] {
        let priors: Vec<Prior> = (0..n)
            .map(|i| Prior::new(&format!("x{i}"), -2.0, 3.0, Scale::Linear).unwrap())
            .collect();
        let mut f = |b: &[Vec<f64>]| b.iter().map(|x| rosenbrock(x)).collect();
        let r = cmaes(&priors, &cma(5), &mut f, &mut |_, _| {}).unwrap();
        assert!(r.cost < 1e-10, "n = {n}: {r:?}");
        assert!(
            r.best.iter().all(|x| (x - 1.0).abs() < 1e-4),
            "n = {n}: {r:?}"
        );
        assert!(r.evaluations <= 200_000);
    }
}

#[test]
fn cmaes_stops_on_a_bound_and_ranks_failures_last() {
    // The unconstrained minimum (x = 3) lies outside [-2, 2]: the bound.
    let priors = vec![Prior::new("x", -2.0, 2.0, Scale::Linear).unwrap()];
    let mut f = |b: &[Vec<f64>]| {
        b.iter()
            .map(|x| {
                if x[0] < -1.0 {
                    f64::NAN
                } else {
                    (x[0] - 3.0).powi(2)
                }
            })
            .collect()
    };
    let r = cmaes(&priors, &cma(1), &mut f, &mut |_, _| {}).unwrap();
    assert!(
        (r.best[0] - 2.0).abs() < 1e-6 && (r.cost - 1.0).abs() < 1e-5,
        "{r:?}"
    );
    let e = cmaes(
        &priors,
        &CmaesSettings {
            max_evaluations: 0,
            ..cma(1)
        },
        &mut f,
        &mut |_, _| {},
    )
    .unwrap_err();
    assert!(e.to_string().contains("`max_evaluations` = 0"), "{e}");
}

/// Simulation-based calibration (Talts et al. 2018) of the SMC posterior on
/// the line: 200 problems, each with its truth drawn from the prior and its
/// data simulated; the truth's rank among 99 posterior draws must be
/// uniform (a chi-square test on 10 bins, p > 0.01, for each unknown), and
/// the 90 % intervals must hold the truth at the nominal rate for 99
/// particles, 0.882 (within three binomial standard errors).
#[test]
fn smc_posteriors_are_calibrated_over_problems_drawn_from_the_prior() {
    use rand::{Rng, SeedableRng};
    use statrs::distribution::{ChiSquared, ContinuousCDF};
    let priors = vec![
        Prior::new("a", 0.0, 3.0, Scale::Linear).unwrap(),
        Prior::new("b", 0.1, 2.0, Scale::Log).unwrap(),
    ];
    let problems = 200;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2018);
    let normal = rand_distr::StandardNormal;
    let (mut ranks, mut covered) = (vec![[0usize; 10]; 2], [0usize; 2]);
    for p in 0..problems {
        let truth: Vec<f64> = priors.iter().map(|q| q.value(rng.random())).collect();
        let x: Vec<f64> = (0..8).map(|i| i as f64 / 4.0).collect();
        let sigma = 0.4;
        let y: Vec<f64> = x
            .iter()
            .map(|x| truth[0] + truth[1] * x + sigma * rng.sample::<f64, _>(normal))
            .collect();
        let mut ll = |b: &[Vec<f64>]| {
            b.iter()
                .map(|t| {
                    -0.5 * x
                        .iter()
                        .zip(&y)
                        .map(|(x, y)| ((y - t[0] - t[1] * x) / sigma).powi(2))
                        .sum::<f64>()
                })
                .collect()
        };
        let out = smc(&priors, &settings(99, p), None, &mut ll, &mut |_| {
            ControlFlow::Continue(())
        })
        .unwrap();
        let s = out.samples();
        for k in 0..2 {
            let rank = s.iter().filter(|v| v[k] < truth[k]).count();
            ranks[k][rank * 10 / 100] += 1;
            let col: Vec<f64> = s.iter().map(|v| v[k]).collect();
            if (quantile(&col, 0.05)..=quantile(&col, 0.95)).contains(&truth[k]) {
                covered[k] += 1;
            }
        }
    }
    let chi2 = ChiSquared::new(9.0).unwrap();
    for k in 0..2 {
        let e = problems as f64 / 10.0;
        let stat: f64 = ranks[k].iter().map(|&o| (o as f64 - e).powi(2) / e).sum();
        let p = 1.0 - chi2.cdf(stat);
        assert!(
            p > 0.01,
            "unknown {k}: ranks {:?}, chi2 {stat:.1}, p {p:.4}",
            ranks[k]
        );
        // 99 particles' 5 % and 95 % sample quantiles hold a draw of the
        // same posterior with probability 0.9 (99 - 1) / (99 + 1).
        let rate = covered[k] as f64 / problems as f64;
        let nominal = 0.9 * 98.0 / 100.0;
        let se = (nominal * (1.0 - nominal) / problems as f64).sqrt();
        assert!(
            (rate - nominal).abs() < 3.0 * se,
            "unknown {k}: 90 % intervals hold {rate}, nominal {nominal}"
        );
    }
}
