//! What the population methods share: evaluating a batch within a budget,
//! and moving a resampled population by Metropolis-Hastings random walks
//! shaped by its covariance. The tempered SMC ([`crate::smc`]) and the
//! ABC-SMC ([`crate::abc`]) differ only in what a particle's number is (a
//! log likelihood, a distance) and in the acceptance ratio built from it.

use crate::stats::mean_and_covariance;
use crate::{InferError, Prior, prior};
use nalgebra::DMatrix;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::ops::ControlFlow;

/// A batch of points (values of the unknowns, in priors order) to one
/// number each: a log likelihood, or a distance; NaN where the simulation
/// failed.
pub type Batch<'a> = dyn FnMut(&[Vec<f64>]) -> Vec<f64> + 'a;

/// A [`Batch`] told, for each point, a bound on the side where the caller
/// rejects the point whatever its number is (for a log likelihood, below
/// the bound; `-inf` when every value matters): the evaluator may stop a
/// point's simulation as soon as it knows the number lies beyond its
/// bound, and return any number beyond it (early rejection). It may also
/// fail as a whole ([`InferError::Evaluation`]: results spread over
/// machines that did not come), which stops the method with that error
/// and nothing of the batch taken.
pub type BoundedBatch<'a> = dyn FnMut(&[Vec<f64>], &[f64]) -> Result<Vec<f64>, InferError> + 'a;

/// A [`BoundedBatch`] evaluated within the budget (failures already counted).
pub(crate) type Budgeted<'a> = BoundedBatch<'a>;

/// Simulations used and failed, and the most allowed.
pub(crate) struct Counts<'a> {
    pub simulations: &'a mut u64,
    pub failed: &'a mut u64,
    pub budget: u64,
}

impl Counts<'_> {
    /// Evaluates `values` (each with its bound, as [`BoundedBatch`]'s) if
    /// the budget allows (else `spent(used)`'s error); failures (NaN) are
    /// counted and become `failed_as`.
    pub fn evaluate(
        &mut self,
        values: &[Vec<f64>],
        bounds: &[f64],
        f: &mut BoundedBatch<'_>,
        failed_as: f64,
        spent: &dyn Fn(u64) -> InferError,
    ) -> Result<Vec<f64>, InferError> {
        let n = values.len() as u64;
        if *self.simulations + n > self.budget {
            return Err(spent(*self.simulations));
        }
        let out = f(values, bounds)?;
        if out.len() != values.len() {
            return Err(InferError::Evaluation {
                why: format!("{} numbers for {} points", out.len(), values.len()),
            });
        }
        *self.simulations += n;
        Ok(out
            .into_iter()
            .map(|v| {
                if v.is_nan() {
                    *self.failed += 1;
                    failed_as
                } else {
                    v
                }
            })
            .collect())
    }
}

/// The stage loop of both population methods: from `resume` (checked by
/// the caller) or the prior population `initial(batch)` (checkpointed as stage
/// 0), one `next` stage at a time until `done`, each to `checkpoint`
/// (`Break` stops the run, resumably).
pub(crate) fn run_stages<S>(
    resume: Option<S>,
    batch: &mut BoundedBatch<'_>,
    initial: impl FnOnce(&mut BoundedBatch<'_>) -> Result<S, InferError>,
    next: impl Fn(S, &mut BoundedBatch<'_>) -> Result<S, InferError>,
    stage: impl Fn(&S) -> usize,
    done: impl Fn(&S) -> bool,
    checkpoint: &mut dyn FnMut(&S) -> ControlFlow<()>,
) -> Result<S, InferError> {
    let mut st = match resume {
        Some(s) => s,
        None => {
            let st = initial(batch)?;
            if checkpoint(&st).is_break() {
                return Err(InferError::Stopped { stage: 0 });
            }
            st
        }
    };
    while !done(&st) {
        st = next(st, batch)?;
        if checkpoint(&st).is_break() {
            return Err(InferError::Stopped { stage: stage(&st) });
        }
    }
    Ok(st)
}

/// A method's population between stages, as resuming it checks it.
pub(crate) trait Resumable {
    /// The method's settings.
    type Settings: Clone + PartialEq;
    /// The priors it was run with.
    fn priors(&self) -> &[Prior];
    /// Its settings.
    fn settings_mut(&mut self) -> &mut Self::Settings;
    /// Particles held, and scored.
    fn held(&self) -> (usize, usize);
    /// A settings' population size and budget.
    fn size_and_budget(settings: &mut Self::Settings) -> (usize, &mut u64);
}

/// `state` resumed under `priors` and `settings`: the same unknowns, the
/// same settings but for the budget (which `settings` sets), all the
/// particles there.
pub(crate) fn resumable<S: Resumable>(
    mut state: S,
    priors: &[Prior],
    settings: &S::Settings,
) -> Result<S, InferError> {
    let mut given = settings.clone();
    let (particles, budget) = S::size_and_budget(&mut given);
    let budget = *budget;
    let mut budgetless = state.settings_mut().clone();
    *S::size_and_budget(&mut budgetless).1 = budget;
    let why = if state.priors() != priors {
        "the unknowns or their priors differ"
    } else if &budgetless != settings {
        "the settings differ (only max_simulations may change)"
    } else if state.held() != (particles, particles) {
        "the checkpoint's population is incomplete"
    } else {
        *S::size_and_budget(state.settings_mut()).1 = budget;
        return Ok(state);
    };
    Err(InferError::Resume { why: why.into() })
}

/// What a stage's moves did.
pub(crate) struct Walked {
    /// Accepted over proposed.
    pub acceptance: f64,
    /// Sweeps over the population.
    pub moves: usize,
}

/// Moves `unit` (each particle's number in `stat`) by random-walk
/// Metropolis-Hastings on the unit cube, the proposal the population's
/// covariance times `scale`; a proposal is accepted when a uniform's log
/// is below `log_ratio(new, old)` (`-inf` rejects). The uniform is drawn
/// before the proposal is evaluated, so each proposal is evaluated with
/// `bound(old, ln uniform)`, beyond which it is rejected whatever its
/// number (the evaluator may stop there). Sweeps until a
/// particle has moved with probability 0.99 at the first sweep's
/// acceptance, at most `max_moves`. Proposals outside the cube (prior
/// zero) are rejected without a simulation.
#[allow(clippy::too_many_arguments)]
pub(crate) fn random_walk(
    priors: &[Prior],
    unit: &mut [Vec<f64>],
    stat: &mut [f64],
    rng: &mut ChaCha8Rng,
    scale: f64,
    max_moves: usize,
    evaluate: &mut Budgeted<'_>,
    log_ratio: &dyn Fn(f64, f64) -> f64,
    bound: &dyn Fn(f64, f64) -> f64,
) -> Result<Walked, InferError> {
    let n = unit.len();
    let d = priors.len();
    let (_, cov) = mean_and_covariance(unit);
    let chol = cholesky(&cov)?;
    let (mut accepted, mut proposed, mut moves) = (0usize, 0usize, 0usize);
    let mut sweeps_needed = max_moves;
    while moves < sweeps_needed {
        let z: Vec<Vec<f64>> = (0..n)
            .map(|_| (0..d).map(|_| rng.sample(StandardNormal)).collect())
            .collect();
        let coin: Vec<f64> = (0..n).map(|_| rng.random::<f64>()).collect();
        let proposals: Vec<Vec<f64>> = unit
            .iter()
            .zip(&z)
            .map(|(u, z)| {
                (0..d)
                    .map(|i| u[i] + scale * (0..=i).map(|k| chol[(i, k)] * z[k]).sum::<f64>())
                    .collect()
            })
            .collect();
        let inside: Vec<usize> = (0..n)
            .filter(|&k| proposals[k].iter().all(|u| (0.0..=1.0).contains(u)))
            .collect();
        let values: Vec<Vec<f64>> = inside
            .iter()
            .map(|&k| prior::values(priors, &proposals[k]))
            .collect();
        let bounds: Vec<f64> = inside
            .iter()
            .map(|&k| bound(stat[k], coin[k].ln()))
            .collect();
        let new = evaluate(&values, &bounds)?;
        for (j, &k) in inside.iter().enumerate() {
            if coin[k].ln() < log_ratio(new[j], stat[k]) {
                unit[k] = proposals[k].clone();
                stat[k] = new[j];
                accepted += 1;
            }
        }
        proposed += n;
        moves += 1;
        if moves == 1 {
            let a = accepted as f64 / proposed as f64;
            sweeps_needed = if a <= 0.0 {
                max_moves
            } else if a >= 1.0 {
                1
            } else {
                ((0.01f64.ln() / (1.0 - a).ln()).ceil() as usize).clamp(1, max_moves)
            };
        }
    }
    Ok(Walked {
        acceptance: accepted as f64 / proposed.max(1) as f64,
        moves,
    })
}

/// The proposal scale for the next stage: kept near the random walk's
/// efficient acceptance range (0.15 to 0.5).
pub(crate) fn adapted_scale(scale: f64, acceptance: f64) -> f64 {
    (scale
        * if acceptance < 0.15 {
            0.6
        } else if acceptance > 0.5 {
            1.5
        } else {
            1.0
        })
    .clamp(0.01, 3.0)
}

/// The first proposal scale in `d` dimensions (Roberts, Gelman & Gilks 1997).
pub(crate) fn initial_scale(d: usize) -> f64 {
    2.38 / (d as f64).sqrt()
}

/// `particles` uniform points of the `d`-dimensional unit cube.
pub(crate) fn prior_draws(rng: &mut ChaCha8Rng, particles: usize, d: usize) -> Vec<Vec<f64>> {
    (0..particles)
        .map(|_| (0..d).map(|_| rng.random::<f64>()).collect())
        .collect()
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

// JSON has no infinity (serde_json writes it as `null`, and refuses `null`
// for a number when reading back): the populations' infinite numbers (a
// failed run's log likelihood or distance) go out and come back as `null`.

/// Writes non-finite numbers as `null`.
pub(crate) fn non_finite_as_null<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
    let out: Vec<Option<f64>> = v.iter().map(|l| l.is_finite().then_some(*l)).collect();
    out.serialize(s)
}

fn null_as<'de, D: Deserializer<'de>>(d: D, value: f64) -> Result<Vec<f64>, D::Error> {
    let v: Vec<Option<f64>> = Vec::deserialize(d)?;
    Ok(v.into_iter().map(|l| l.unwrap_or(value)).collect())
}

/// Reads `null` as `-inf` (a zero likelihood).
pub(crate) fn null_as_minus_infinity<'de, D: Deserializer<'de>>(
    d: D,
) -> Result<Vec<f64>, D::Error> {
    null_as(d, f64::NEG_INFINITY)
}

/// Reads `null` as `inf` (an incompatible distance).
pub(crate) fn null_as_infinity<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    null_as(d, f64::INFINITY)
}
