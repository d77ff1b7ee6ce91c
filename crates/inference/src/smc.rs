//! A posterior by adaptive tempered sequential Monte Carlo (Del Moral,
//! Doucet & Jasra 2006, 2012; Jasra et al. 2011): a population drawn from
//! the prior is carried through `prior x likelihood^beta` for `beta` from 0
//! to 1, each next `beta` chosen so that the reweighted population keeps a
//! stated effective size, then resampled and moved by Metropolis-Hastings
//! random walks shaped by the population's covariance. The likelihood is the
//! caller's (a Gaussian one where the measurement noise is stated): the
//! result is the Bayesian posterior, not an approximate (ABC) one.
//!
//! Everything runs on the priors' unit cube; the likelihood is asked for a
//! batch of points at a time, so the caller chooses how to parallelise
//! (threads, lanes, a cluster). The state after each stage is
//! serialisable, with its random generator: a run resumed from any
//! checkpoint ends with the same particles as one never stopped.

use crate::stats::{ess, log_sum_exp, mean_and_covariance, normalise, systematic};
use crate::{InferError, Prior, prior};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;

/// The settings of a tempered SMC run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SmcSettings {
    /// Population size (at least 10).
    pub particles: usize,
    /// Seed of the random generator.
    pub seed: u64,
    /// The effective sample size each temperature step keeps, as a
    /// fraction of the population (in (0, 1); 0.5 is usual).
    pub ess_fraction: f64,
    /// Most Metropolis-Hastings sweeps per stage (at least 1): a stage
    /// sweeps until a particle would have moved with probability 0.99 at
    /// the measured acceptance rate, or this many times.
    pub max_moves: usize,
    /// Most likelihood evaluations in all (a simulation each).
    pub max_simulations: u64,
}

impl SmcSettings {
    /// Refuses settings outside their rules, by key.
    pub fn check(&self) -> Result<(), InferError> {
        let bad = |key: &str, value: String, rule: &str| InferError::settings(key, value, rule);
        if !(10..=1_000_000).contains(&self.particles) {
            return Err(bad(
                "particles",
                self.particles.to_string(),
                "a population of 10 to 1 000 000 particles is needed",
            ));
        }
        if !(self.ess_fraction > 0.0 && self.ess_fraction < 1.0) {
            return Err(bad(
                "ess_fraction",
                self.ess_fraction.to_string(),
                "must lie strictly between 0 and 1 (0.5 is usual)",
            ));
        }
        if !(1..=1000).contains(&self.max_moves) {
            return Err(bad(
                "max_moves",
                self.max_moves.to_string(),
                "must lie in 1..=1000",
            ));
        }
        if self.max_simulations < self.particles as u64 || self.max_simulations > 1_000_000_000 {
            return Err(bad(
                "max_simulations",
                self.max_simulations.to_string(),
                "must cover at least one population and at most 10^9 simulations",
            ));
        }
        Ok(())
    }
}

/// What one stage did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stage {
    /// The temperature it reached.
    pub beta: f64,
    /// Effective sample size after the reweighting, before resampling.
    pub ess: f64,
    /// Acceptance rate of its moves.
    pub acceptance: f64,
    /// Metropolis-Hastings sweeps.
    pub moves: usize,
    /// Simulations used by the stage.
    pub simulations: u64,
}

/// The population between stages: everything a resumed run needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SmcState {
    /// The priors it was run with.
    pub priors: Vec<Prior>,
    /// Its settings.
    pub settings: SmcSettings,
    /// Stages completed (0: the prior population).
    pub stage: usize,
    /// Temperature reached; 1 is the posterior.
    pub beta: f64,
    /// Particles on the unit cube (equally weighted).
    pub unit: Vec<Vec<f64>>,
    /// Their log likelihoods (`-inf`: zero likelihood or a failed run;
    /// written as `null`, which JSON has for it).
    #[serde(with = "zero_likelihood_as_null")]
    pub log_likelihood: Vec<f64>,
    /// The running estimate of the log evidence `log p(data)`.
    pub log_evidence: f64,
    /// Likelihood evaluations so far.
    pub simulations: u64,
    /// Of which failed to run (NaN).
    pub failed: u64,
    /// Proposal scale (multiplies the population's covariance's square root).
    pub scale: f64,
    /// One line per stage.
    pub stages: Vec<Stage>,
    /// The random generator, where the next stage starts it.
    rng: ChaCha8Rng,
}

impl SmcState {
    /// Whether it is the posterior (`beta` = 1).
    pub fn done(&self) -> bool {
        self.beta >= 1.0
    }

    /// The particles' values (rows, in priors order).
    pub fn samples(&self) -> Vec<Vec<f64>> {
        self.unit
            .iter()
            .map(|u| prior::values(&self.priors, u))
            .collect()
    }
}

/// The likelihood of a batch of points (values of the unknowns, in priors
/// order): `log p(data | theta)` for each, `-inf` where it is zero and NaN
/// where the simulation failed (counted, and treated as zero).
pub type BatchLogLikelihood<'a> = dyn FnMut(&[Vec<f64>]) -> Vec<f64> + 'a;

/// Runs tempered SMC to the posterior, from `resume` if given (a state an
/// earlier run checkpointed with the same priors, population and seed; the
/// budget may differ). `checkpoint` sees the state after every stage;
/// `Break` stops the run ([`InferError::Stopped`]).
pub fn smc(
    priors: &[Prior],
    settings: &SmcSettings,
    resume: Option<SmcState>,
    log_likelihood: &mut BatchLogLikelihood<'_>,
    checkpoint: &mut dyn FnMut(&SmcState) -> ControlFlow<()>,
) -> Result<SmcState, InferError> {
    prior::check_all(priors)?;
    settings.check()?;
    let mut st = match resume {
        Some(s) => resumable(s, priors, settings)?,
        None => {
            let st = initial(priors, settings, log_likelihood)?;
            if checkpoint(&st).is_break() {
                return Err(InferError::Stopped { stage: 0 });
            }
            st
        }
    };
    while !st.done() {
        st = next_stage(st, log_likelihood)?;
        if checkpoint(&st).is_break() {
            return Err(InferError::Stopped { stage: st.stage });
        }
    }
    Ok(st)
}

fn resumable(
    mut s: SmcState,
    priors: &[Prior],
    settings: &SmcSettings,
) -> Result<SmcState, InferError> {
    let why = if s.priors != priors {
        Some("the unknowns or their priors differ")
    } else if s.settings.particles != settings.particles
        || s.settings.seed != settings.seed
        || s.settings.ess_fraction != settings.ess_fraction
        || s.settings.max_moves != settings.max_moves
    {
        Some("the settings differ (only max_simulations may change)")
    } else if s.unit.len() != settings.particles || s.log_likelihood.len() != settings.particles {
        Some("the checkpoint's population is incomplete")
    } else {
        None
    };
    if let Some(why) = why {
        return Err(InferError::Resume { why: why.into() });
    }
    s.settings.max_simulations = settings.max_simulations;
    Ok(s)
}

/// The prior population, evaluated.
fn initial(
    priors: &[Prior],
    settings: &SmcSettings,
    log_likelihood: &mut BatchLogLikelihood<'_>,
) -> Result<SmcState, InferError> {
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
    let d = priors.len();
    let unit: Vec<Vec<f64>> = (0..settings.particles)
        .map(|_| (0..d).map(|_| rng.random::<f64>()).collect())
        .collect();
    let mut st = SmcState {
        priors: priors.to_vec(),
        settings: settings.clone(),
        stage: 0,
        beta: 0.0,
        log_likelihood: Vec::new(),
        unit,
        log_evidence: 0.0,
        simulations: 0,
        failed: 0,
        scale: 2.38 / (d as f64).sqrt(),
        stages: Vec::new(),
        rng,
    };
    let values = st.samples();
    st.log_likelihood = evaluate(&mut st, &values, log_likelihood)?;
    Ok(st)
}

/// Evaluates a batch within the budget; failures become `-inf`, counted.
fn evaluate(
    st: &mut SmcState,
    values: &[Vec<f64>],
    log_likelihood: &mut BatchLogLikelihood<'_>,
) -> Result<Vec<f64>, InferError> {
    let n = values.len() as u64;
    if st.simulations + n > st.settings.max_simulations {
        return Err(InferError::Budget {
            budget: st.settings.max_simulations,
            used: st.simulations,
            beta: st.beta,
            stage: st.stage,
        });
    }
    let ll = log_likelihood(values);
    st.simulations += n;
    Ok(ll
        .into_iter()
        .map(|l| {
            if l.is_nan() {
                st.failed += 1;
                f64::NEG_INFINITY
            } else {
                l.min(f64::MAX)
            }
        })
        .collect())
}

/// The temperature step `delta` that keeps the effective size at
/// `fraction` of the population (bisection; `ess` falls as `delta` grows).
fn next_delta(ll: &[f64], beta: f64, fraction: f64) -> f64 {
    let target = fraction * ll.len() as f64;
    let ess_at = |delta: f64| {
        let lw: Vec<f64> = ll.iter().map(|l| delta * l).collect();
        ess(&normalise(&lw))
    };
    let max = 1.0 - beta;
    if ess_at(max) >= target {
        return max;
    }
    let (mut lo, mut hi) = (0.0, max);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if ess_at(mid) >= target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo.max(f64::MIN_POSITIVE)
}

/// One stage: reweight to the next temperature, resample, move.
fn next_stage(
    mut st: SmcState,
    log_likelihood: &mut BatchLogLikelihood<'_>,
) -> Result<SmcState, InferError> {
    let n = st.unit.len();
    let used_before = st.simulations;
    let failed_now = st
        .log_likelihood
        .iter()
        .filter(|l| **l == f64::NEG_INFINITY)
        .count();
    if failed_now == n {
        return Err(InferError::Degenerate {
            stage: st.stage,
            particles: n,
            failed: st.failed as usize,
        });
    }
    let delta = next_delta(&st.log_likelihood, st.beta, st.settings.ess_fraction);
    let lw: Vec<f64> = st.log_likelihood.iter().map(|l| delta * l).collect();
    st.log_evidence += log_sum_exp(&lw) - (n as f64).ln();
    let w = normalise(&lw);
    let ess_now = ess(&w);
    let beta = if delta >= 1.0 - st.beta {
        1.0
    } else {
        st.beta + delta
    };
    let idx = systematic(&w, n, &mut st.rng);
    let mut unit: Vec<Vec<f64>> = idx.iter().map(|&i| st.unit[i].clone()).collect();
    let mut ll: Vec<f64> = idx.iter().map(|&i| st.log_likelihood[i]).collect();
    // The random walk's shape: the resampled population's covariance.
    let (_, cov) = mean_and_covariance(&unit);
    let chol = cholesky(&cov)?;
    let d = st.priors.len();
    let (mut accepted, mut proposed, mut moves) = (0usize, 0usize, 0usize);
    let mut sweeps_needed = st.settings.max_moves;
    while moves < sweeps_needed {
        let z: Vec<Vec<f64>> = (0..n)
            .map(|_| (0..d).map(|_| st.rng.sample(StandardNormal)).collect())
            .collect();
        let coin: Vec<f64> = (0..n).map(|_| st.rng.random::<f64>()).collect();
        let proposals: Vec<Vec<f64>> = unit
            .iter()
            .zip(&z)
            .map(|(u, z)| {
                (0..d)
                    .map(|i| u[i] + st.scale * (0..=i).map(|k| chol[(i, k)] * z[k]).sum::<f64>())
                    .collect()
            })
            .collect();
        // Outside the cube the prior is zero: rejected without a simulation.
        let inside: Vec<usize> = (0..n)
            .filter(|&k| proposals[k].iter().all(|u| (0.0..=1.0).contains(u)))
            .collect();
        let values: Vec<Vec<f64>> = inside
            .iter()
            .map(|&k| prior::values(&st.priors, &proposals[k]))
            .collect();
        let new_ll = evaluate(&mut st, &values, log_likelihood)?;
        for (j, &k) in inside.iter().enumerate() {
            let log_ratio = beta * (new_ll[j] - ll[k]);
            if new_ll[j] > f64::NEG_INFINITY && coin[k].ln() < log_ratio {
                unit[k] = proposals[k].clone();
                ll[k] = new_ll[j];
                accepted += 1;
            }
        }
        proposed += n;
        moves += 1;
        if moves == 1 {
            // Sweeps until a particle has moved with probability 0.99.
            let a = accepted as f64 / proposed as f64;
            sweeps_needed = if a <= 0.0 {
                st.settings.max_moves
            } else if a >= 1.0 {
                1
            } else {
                ((0.01f64.ln() / (1.0 - a).ln()).ceil() as usize).clamp(1, st.settings.max_moves)
            };
        }
    }
    let acceptance = accepted as f64 / proposed.max(1) as f64;
    // Keep the acceptance near the random walk's efficient range.
    st.scale = (st.scale
        * if acceptance < 0.15 {
            0.6
        } else if acceptance > 0.5 {
            1.5
        } else {
            1.0
        })
    .clamp(0.01, 3.0);
    st.stage += 1;
    st.beta = beta;
    st.unit = unit;
    st.log_likelihood = ll;
    st.stages.push(Stage {
        beta,
        ess: ess_now,
        acceptance,
        moves,
        simulations: st.simulations - used_before,
    });
    Ok(st)
}

/// The lower Cholesky factor of `cov`, with a growing ridge if needed (a
/// population collapsed in one direction).
fn cholesky(cov: &DMatrix<f64>) -> Result<DMatrix<f64>, InferError> {
    let d = cov.nrows();
    let mut ridge = 1e-12;
    for _ in 0..12 {
        let m = cov + DMatrix::identity(d, d) * ridge;
        if let Some(c) = nalgebra::Cholesky::new(m) {
            return Ok(c.l());
        }
        ridge *= 10.0;
    }
    Err(InferError::Covariance {
        what: "the moves' proposal".into(),
    })
}

/// JSON has no infinity (serde_json writes it as `null`, and refuses `null`
/// for a number when reading back): a checkpoint's `-inf` log likelihoods
/// (failed runs of the prior population) go out and come back as `null`.
mod zero_likelihood_as_null {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        let out: Vec<Option<f64>> = v.iter().map(|l| l.is_finite().then_some(*l)).collect();
        out.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        let v: Vec<Option<f64>> = Vec::deserialize(d)?;
        Ok(v.into_iter()
            .map(|l| l.unwrap_or(f64::NEG_INFINITY))
            .collect())
    }
}
