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

use crate::stats::{ess, log_sum_exp, normalise, systematic};
use crate::walk::{
    BoundedBatch, Counts, Resumable, adapted_scale, initial_scale, prior_draws, random_walk,
    resumable, run_stages,
};
use crate::{InferError, Prior, prior};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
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
        check_population(self.particles, self.max_moves, self.max_simulations)?;
        if !(self.ess_fraction > 0.0 && self.ess_fraction < 1.0) {
            return Err(InferError::settings(
                "ess_fraction",
                self.ess_fraction,
                "must lie strictly between 0 and 1 (0.5 is usual)",
            ));
        }
        Ok(())
    }
}

/// The rules a population method's sizes keep, by key.
pub(crate) fn check_population(
    particles: usize,
    max_moves: usize,
    max_simulations: u64,
) -> Result<(), InferError> {
    if !(10..=1_000_000).contains(&particles) {
        return Err(InferError::settings(
            "particles",
            particles,
            "a population of 10 to 1 000 000 particles is needed",
        ));
    }
    if !(1..=1000).contains(&max_moves) {
        return Err(InferError::settings(
            "max_moves",
            max_moves,
            "must lie in 1..=1000",
        ));
    }
    if max_simulations < particles as u64 || max_simulations > 1_000_000_000 {
        return Err(InferError::settings(
            "max_simulations",
            max_simulations,
            "must cover at least one population and at most 10^9 simulations",
        ));
    }
    Ok(())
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
    #[serde(
        serialize_with = "crate::walk::non_finite_as_null",
        deserialize_with = "crate::walk::null_as_minus_infinity"
    )]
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
pub type BatchLogLikelihood<'a> = crate::walk::Batch<'a>;

/// [`BatchLogLikelihood`] told, for each point, a log likelihood below
/// which the point is rejected whatever its value (`-inf`: every value
/// matters). An evaluator whose log likelihood only falls as its
/// simulation goes on (a sum of squared residuals over time) may stop a
/// run as soon as it is below the bound and return that partial value:
/// the result is the same as with every run to its end (early rejection,
/// Solonen et al. 2012, Bayesian Anal. 7, 715).
pub type BoundedLogLikelihood<'a> = BoundedBatch<'a>;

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
    let mut bounded = |v: &[Vec<f64>], _: &[f64]| Ok(log_likelihood(v));
    smc_bounded(priors, settings, resume, &mut bounded, checkpoint)
}

/// [`smc`] with a likelihood that may stop a run early where the moves'
/// bound allows ([`BoundedLogLikelihood`]): the same particles, fewer
/// simulated seconds.
pub fn smc_bounded(
    priors: &[Prior],
    settings: &SmcSettings,
    resume: Option<SmcState>,
    log_likelihood: &mut BoundedLogLikelihood<'_>,
    checkpoint: &mut dyn FnMut(&SmcState) -> ControlFlow<()>,
) -> Result<SmcState, InferError> {
    prior::check_all(priors)?;
    settings.check()?;
    let resume = resume.map(|s| resumable(s, priors, settings)).transpose()?;
    run_stages(
        resume,
        log_likelihood,
        |b| initial(priors, settings, b),
        next_stage,
        |st| st.stage,
        SmcState::done,
        checkpoint,
    )
}

impl Resumable for SmcState {
    type Settings = SmcSettings;
    fn priors(&self) -> &[Prior] {
        &self.priors
    }
    fn settings_mut(&mut self) -> &mut SmcSettings {
        &mut self.settings
    }
    fn held(&self) -> (usize, usize) {
        (self.unit.len(), self.log_likelihood.len())
    }
    fn size_and_budget(s: &mut SmcSettings) -> (usize, &mut u64) {
        (s.particles, &mut s.max_simulations)
    }
}

/// The prior population, evaluated.
fn initial(
    priors: &[Prior],
    settings: &SmcSettings,
    log_likelihood: &mut BoundedLogLikelihood<'_>,
) -> Result<SmcState, InferError> {
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
    let d = priors.len();
    let unit = prior_draws(&mut rng, settings.particles, d);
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
        scale: initial_scale(d),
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
    log_likelihood: &mut BoundedLogLikelihood<'_>,
) -> Result<Vec<f64>, InferError> {
    let (beta, stage) = (st.beta, st.stage);
    let budget = st.settings.max_simulations;
    let mut counts = Counts {
        simulations: &mut st.simulations,
        failed: &mut st.failed,
        budget,
    };
    let spent = |used| budget_error(budget, used, beta, stage);
    let unbounded = vec![f64::NEG_INFINITY; values.len()];
    let ll = counts.evaluate(
        values,
        &unbounded,
        log_likelihood,
        f64::NEG_INFINITY,
        &spent,
    )?;
    Ok(ll.into_iter().map(|l| l.min(f64::MAX)).collect())
}

fn budget_error(budget: u64, used: u64, beta: f64, stage: usize) -> InferError {
    InferError::Budget {
        budget,
        used,
        reached: format!("temperature {beta:.4} of 1"),
        stage,
    }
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

/// The log likelihood below which a move from a particle at `old` is
/// rejected whatever it is, for the uniform `ln_coin` drawn for it (the
/// move is accepted iff `ln_coin < beta (new - old)`): `old + ln_coin /
/// beta`, moved inwards by 1e-9 of the numbers' size so that rounding
/// cannot turn a decision; `-inf` (every value matters) where the ratio
/// has no such bound.
fn rejection_bound(beta: f64, old: f64, ln_coin: f64) -> f64 {
    if !(beta > 0.0 && old.is_finite()) {
        return f64::NEG_INFINITY;
    }
    let b = old + ln_coin / beta;
    b - 1e-9 * (1.0 + b.abs() + old.abs())
}

/// One stage: reweight to the next temperature, resample, move.
fn next_stage(
    mut st: SmcState,
    log_likelihood: &mut BoundedLogLikelihood<'_>,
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
    let (stage, budget, reached) = (st.stage, st.settings.max_simulations, st.beta);
    let SmcState {
        priors,
        settings,
        simulations,
        failed,
        rng,
        scale,
        ..
    } = &mut st;
    let mut counts = Counts {
        simulations,
        failed,
        budget,
    };
    let spent = |used| budget_error(budget, used, reached, stage);
    let walked = random_walk(
        priors,
        &mut unit,
        &mut ll,
        rng,
        *scale,
        settings.max_moves,
        &mut |v, b| {
            let l = counts.evaluate(v, b, log_likelihood, f64::NEG_INFINITY, &spent)?;
            Ok(l.into_iter().map(|l| l.min(f64::MAX)).collect())
        },
        &|new, old| {
            if new > f64::NEG_INFINITY {
                beta * (new - old)
            } else {
                f64::NEG_INFINITY
            }
        },
        &|old, ln_coin| rejection_bound(beta, old, ln_coin),
    )?;
    st.scale = adapted_scale(st.scale, walked.acceptance);
    st.stage += 1;
    st.beta = beta;
    st.unit = unit;
    st.log_likelihood = ll;
    st.stages.push(Stage {
        beta,
        ess: ess_now,
        acceptance: walked.acceptance,
        moves: walked.moves,
        simulations: st.simulations - used_before,
    });
    Ok(st)
}
