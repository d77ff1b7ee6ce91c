//! The set of unknowns compatible with a target stated by tolerances, by
//! adaptive ABC-SMC (Del Moral, Doucet & Jasra 2012; Beaumont et al. 2009
//! for ABC-SMC): where no likelihood exists (a class, chewing metrics
//! within tolerances), the target is `prior x 1{rho(theta) <= eps}` with
//! the caller's distance `rho`, scaled so that `rho <= 1` means "within
//! every tolerance". A population drawn from the prior is carried through
//! decreasing tolerances `eps`, each the distance that keeps a stated
//! fraction of the particles alive, down to `eps = 1`; after each step the
//! survivors are resampled and moved by Metropolis-Hastings random walks
//! that stay within the tolerance. The product of the surviving fractions
//! estimates the prior's share that is compatible with the target.
//!
//! As [`crate::smc`]: on the priors' unit cube, batches evaluated by the
//! caller, the state after each stage serialisable with its generator, so
//! a resumed run ends with the same particles as one never stopped.

use crate::walk::{
    Batch, BoundedBatch, Counts, Resumable, adapted_scale, initial_scale, prior_draws, random_walk,
    resumable, run_stages,
};
use crate::{InferError, Prior, prior};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;

/// The settings of an ABC-SMC run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AbcSettings {
    /// Population size (at least 10).
    pub particles: usize,
    /// Seed of the random generator.
    pub seed: u64,
    /// The fraction of the particles each tolerance step keeps alive (in
    /// (0, 1); 0.5 is usual, Del Moral et al. 2012).
    pub keep_fraction: f64,
    /// Most Metropolis-Hastings sweeps per stage (at least 1).
    pub max_moves: usize,
    /// Most distance evaluations in all (a simulation each).
    pub max_simulations: u64,
}

impl AbcSettings {
    /// Refuses settings outside their rules, by key.
    pub fn check(&self) -> Result<(), InferError> {
        crate::smc::check_population(self.particles, self.max_moves, self.max_simulations)?;
        if !(self.keep_fraction > 0.0 && self.keep_fraction < 1.0) {
            return Err(InferError::settings(
                "keep_fraction",
                self.keep_fraction,
                "must lie strictly between 0 and 1 (0.5 is usual)",
            ));
        }
        Ok(())
    }
}

/// What one stage did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AbcStage {
    /// The tolerance it reached (1: every tolerance of the target).
    pub epsilon: f64,
    /// The fraction of the population within it before resampling.
    pub alive: f64,
    /// Acceptance rate of its moves.
    pub acceptance: f64,
    /// Metropolis-Hastings sweeps.
    pub moves: usize,
    /// Simulations used by the stage.
    pub simulations: u64,
}

/// The population between stages: everything a resumed run needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AbcState {
    /// The priors it was run with.
    pub priors: Vec<Prior>,
    /// Its settings.
    pub settings: AbcSettings,
    /// Stages completed (0: the prior population).
    pub stage: usize,
    /// Tolerance reached (`None` before the first stage: the prior).
    pub epsilon: Option<f64>,
    /// Particles on the unit cube (equally weighted).
    pub unit: Vec<Vec<f64>>,
    /// Their distances (`inf`: incompatible at any tolerance, or a failed
    /// run; written as `null`).
    #[serde(
        serialize_with = "crate::walk::non_finite_as_null",
        deserialize_with = "crate::walk::null_as_infinity"
    )]
    pub distance: Vec<f64>,
    /// The running estimate of `log P(rho <= eps)` under the prior.
    pub log_compatible: f64,
    /// Distance evaluations so far.
    pub simulations: u64,
    /// Of which failed to run (NaN).
    pub failed: u64,
    /// Proposal scale (multiplies the population's covariance's square root).
    pub scale: f64,
    /// One line per stage.
    pub stages: Vec<AbcStage>,
    /// The random generator, where the next stage starts it.
    rng: ChaCha8Rng,
}

impl AbcState {
    /// Whether every particle is within the target's tolerances (`eps` = 1).
    pub fn done(&self) -> bool {
        self.epsilon.is_some_and(|e| e <= 1.0)
    }

    /// The particles' values (rows, in priors order).
    pub fn samples(&self) -> Vec<Vec<f64>> {
        self.unit
            .iter()
            .map(|u| prior::values(&self.priors, u))
            .collect()
    }

    /// The tolerance reached (`inf` before the first stage).
    pub fn tolerance(&self) -> f64 {
        self.epsilon.unwrap_or(f64::INFINITY)
    }
}

/// Runs ABC-SMC down to `eps = 1` with the caller's `distance` (a batch of
/// points to their distances from the target, scaled so that 1 is the
/// tolerance; `inf` where no tolerance would admit the point, NaN where
/// the simulation failed: counted, and taken as `inf`), from `resume` if
/// given. `checkpoint` sees the state after every stage; `Break` stops the
/// run ([`InferError::Stopped`]).
pub fn abc(
    priors: &[Prior],
    settings: &AbcSettings,
    resume: Option<AbcState>,
    distance: &mut Batch<'_>,
    checkpoint: &mut dyn FnMut(&AbcState) -> ControlFlow<()>,
) -> Result<AbcState, InferError> {
    let mut distance = |v: &[Vec<f64>], _: &[f64]| Ok(distance(v));
    abc_bounded(priors, settings, resume, &mut distance, checkpoint)
}

/// [`abc`] with an evaluator of [`BoundedBatch`]'s form, which may fail
/// as a whole; its bounds are all `inf` (a distance from chewing metrics
/// is known only at a run's end: nothing to stop at).
pub fn abc_bounded(
    priors: &[Prior],
    settings: &AbcSettings,
    resume: Option<AbcState>,
    distance: &mut BoundedBatch<'_>,
    checkpoint: &mut dyn FnMut(&AbcState) -> ControlFlow<()>,
) -> Result<AbcState, InferError> {
    prior::check_all(priors)?;
    settings.check()?;
    let resume = resume.map(|s| resumable(s, priors, settings)).transpose()?;
    run_stages(
        resume,
        distance,
        |b| initial(priors, settings, b),
        next_stage,
        |st| st.stage,
        AbcState::done,
        checkpoint,
    )
}

impl Resumable for AbcState {
    type Settings = AbcSettings;
    fn priors(&self) -> &[Prior] {
        &self.priors
    }
    fn settings_mut(&mut self) -> &mut AbcSettings {
        &mut self.settings
    }
    fn held(&self) -> (usize, usize) {
        (self.unit.len(), self.distance.len())
    }
    fn size_and_budget(s: &mut AbcSettings) -> (usize, &mut u64) {
        (s.particles, &mut s.max_simulations)
    }
}

fn initial(
    priors: &[Prior],
    settings: &AbcSettings,
    distance: &mut BoundedBatch<'_>,
) -> Result<AbcState, InferError> {
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
    let d = priors.len();
    let unit = prior_draws(&mut rng, settings.particles, d);
    let mut st = AbcState {
        priors: priors.to_vec(),
        settings: settings.clone(),
        stage: 0,
        epsilon: None,
        unit,
        distance: Vec::new(),
        log_compatible: 0.0,
        simulations: 0,
        failed: 0,
        scale: initial_scale(d),
        stages: Vec::new(),
        rng,
    };
    let values = st.samples();
    let budget = settings.max_simulations;
    let mut counts = Counts {
        simulations: &mut st.simulations,
        failed: &mut st.failed,
        budget,
    };
    let unbounded = vec![f64::INFINITY; values.len()];
    st.distance = counts.evaluate(&values, &unbounded, distance, f64::INFINITY, &|used| {
        budget_error(budget, used, f64::INFINITY, 0)
    })?;
    Ok(st)
}

fn budget_error(budget: u64, used: u64, epsilon: f64, stage: usize) -> InferError {
    InferError::Budget {
        budget,
        used,
        reached: format!(
            "tolerance {epsilon:.4} of 1 (if it no longer falls, the target may lie outside the priors' box)"
        ),
        stage,
    }
}

/// The next tolerance: the distance that keeps `keep` of the particles,
/// not below 1. Distances of discrete outputs tie (a spike more or less,
/// a class); where fewer than `keep` lie strictly below the current
/// tolerance, the largest distance below it is taken if a tenth of the
/// population (at least two) lies there, else the tolerance stays and the
/// stage only moves the particles (a population resampled from one or two
/// survivors would lose its spread, and the random walk its scale).
fn next_epsilon(distance: &[f64], current: f64, keep: f64) -> f64 {
    let mut below: Vec<f64> = distance
        .iter()
        .copied()
        .filter(|d| d.is_finite() && *d < current)
        .collect();
    below.sort_by(f64::total_cmp);
    let n = distance.len();
    let k = ((keep * n as f64).ceil() as usize).max(1);
    let min_alive = n.div_ceil(10).max(2);
    let eps = if let Some(&at_k) = below.get(k - 1) {
        at_k
    } else if below.len() >= min_alive {
        below[below.len() - 1]
    } else {
        current
    };
    eps.max(1.0)
}

/// One stage: lower the tolerance, resample the survivors, move them.
fn next_stage(mut st: AbcState, distance: &mut BoundedBatch<'_>) -> Result<AbcState, InferError> {
    let n = st.unit.len();
    let used_before = st.simulations;
    let current = st.tolerance();
    let eps = next_epsilon(&st.distance, current, st.settings.keep_fraction);
    // An infinite distance is never alive (not even at the prior's `inf`).
    let within = |d: f64| d.is_finite() && d <= eps;
    let alive: Vec<usize> = (0..n).filter(|&i| within(st.distance[i])).collect();
    if alive.is_empty() {
        return Err(InferError::Degenerate {
            stage: st.stage,
            particles: n,
            failed: st.failed as usize,
        });
    }
    let share = alive.len() as f64 / n as f64;
    st.log_compatible += share.ln();
    let w: Vec<f64> = (0..n)
        .map(|i| {
            if within(st.distance[i]) {
                1.0 / alive.len() as f64
            } else {
                0.0
            }
        })
        .collect();
    let idx = crate::stats::systematic(&w, n, &mut st.rng);
    let mut unit: Vec<Vec<f64>> = idx.iter().map(|&i| st.unit[i].clone()).collect();
    let mut dist: Vec<f64> = idx.iter().map(|&i| st.distance[i]).collect();
    let (stage, budget) = (st.stage, st.settings.max_simulations);
    let AbcState {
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
    let spent = |used| budget_error(budget, used, current, stage);
    let walked = random_walk(
        priors,
        &mut unit,
        &mut dist,
        rng,
        *scale,
        settings.max_moves,
        &mut |v, b| counts.evaluate(v, b, distance, f64::INFINITY, &spent),
        // Uniform prior on the cube, symmetric proposal: accept whatever
        // stays within the tolerance.
        &|new, _| if new <= eps { 0.0 } else { f64::NEG_INFINITY },
        &|_, _| f64::INFINITY,
    )?;
    st.scale = adapted_scale(st.scale, walked.acceptance);
    st.stage += 1;
    st.epsilon = Some(eps);
    st.unit = unit;
    st.distance = dist;
    st.stages.push(AbcStage {
        epsilon: eps,
        alive: share,
        acceptance: walked.acceptance,
        moves: walked.moves,
        simulations: st.simulations - used_before,
    });
    Ok(st)
}
