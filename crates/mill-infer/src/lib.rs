//! The gastric mill's inverse problem: which motor patterns and model
//! numbers are compatible with an observed chewing, and how sharply the
//! observations decide them. An inference file names the runs (a pattern,
//! a duration, a solver), the unknowns (config paths with prior ranges and
//! their sources, as a sweep's parameters), the target (cusp trajectories
//! with a stated noise, or a chewing class and metrics within tolerances)
//! and the method (`inference`'s tempered SMC for a trajectory's
//! posterior, ABC-SMC for the set compatible with a chewing target, or
//! CMA-ES for the best point). This crate is the glue: the score of a run
//! against the target, checkpoints, the report.

mod chewing;
mod error;
mod report;
mod shard;
mod spec;
mod target;
mod track;

pub use chewing::METRICS as CHEWING_METRICS;
pub use error::MillInferError;
pub use report::{Report, predictive_chewing, report};
pub use shard::{MAX_SHARDS, Shard};
pub use spec::{InferSpec, MethodSpec};
pub use target::{
    Accumulated, Camera, CameraSpec, Chewing, ChewingSpec, TRACK_COLUMNS, Target, TargetSpec,
    Tolerance, TrackSpec, Trajectory, TrajectorySpec, View, synthetic_target, synthetic_track,
};

use inference::abc::{AbcState, abc_bounded};
use inference::cmaes::{CmaesResult, cmaes};
use inference::smc::{SmcState, smc_bounded};
use mill_model::model::Observation;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicU64, Ordering};

/// What the run at `values` (the unknowns, in the file's order) scores
/// against the target: the log likelihood of a trajectory, the distance
/// from a chewing target ([`Chewing::distance`]). NaN if the run cannot
/// be set up; a run that stops early or leaves the cusp box has zero
/// likelihood (NaN) or an infinite distance.
pub fn score(spec: &InferSpec, values: &[f64]) -> f64 {
    score_bounded(spec, values, f64::NEG_INFINITY, &Effort::default())
}

/// [`score`], told the log likelihood below which the caller rejects the
/// point whatever it is (`-inf`: every value matters): a trajectory's run
/// stops as soon as its running log likelihood ([`Trajectory::accumulate`])
/// falls below `bound`, and that running value (below `bound`, above the
/// full one) is returned: early rejection, exact. A chewing target's
/// distance is known only at the run's end and ignores `bound`. The run
/// is counted in `effort`.
pub fn score_bounded(spec: &InferSpec, values: &[f64], bound: f64, effort: &Effort) -> f64 {
    let (model, nuisance) = spec.split(values);
    match &spec.target {
        Target::Trajectory(t) => {
            let mut acc = t.accumulate(nuisance);
            let (out, rows, below) = simulate_rows_until(spec, values, |rows| {
                bound > f64::NEG_INFINITY && acc.add(rows, false).is_some() && acc.value() < bound
            });
            effort.count(out.as_ref().map_or(0.0, |o| o.t_end), below);
            if below {
                return acc.value();
            }
            match out {
                Ok(out) if out.divergence.is_none() => {
                    acc.add(&rows, true).map_or(f64::NAN, |()| acc.value())
                }
                _ => f64::NAN,
            }
        }
        Target::Chewing(c) => chewing_score(
            c,
            &mill_sweep::sweep::simulate_point(&spec.runs, &spec.base, model, None),
            effort,
        ),
    }
}

/// A chewing target's distance from a run's outcome (NaN if it could not
/// be set up), the run counted in `effort`.
fn chewing_score(
    c: &Chewing,
    out: &Result<mill_sim::simulate::RunOutcome, mill_sweep::SweepError>,
    effort: &Effort,
) -> f64 {
    effort.count(out.as_ref().map_or(0.0, |o| o.t_end), false);
    match out {
        Ok(out) => c.distance(out),
        Err(_) => f64::NAN,
    }
}

/// [`score_bounded`] of the points `which` of `points` (with their
/// `bounds`), in that order, on all cores. A chewing target's runs, which
/// never stop early, go four at a time into SIMD lanes where the solver
/// allows ([`mill_sweep::sweep::simulate_points`]: each the run alone gives,
/// to the bit, so the scores are the same); a trajectory's run one at a
/// time, each stopping at its own bound.
fn score_points(
    spec: &InferSpec,
    points: &[Vec<f64>],
    bounds: &[f64],
    which: &[usize],
    early_rejection: bool,
    effort: &Effort,
) -> Vec<f64> {
    match &spec.target {
        Target::Chewing(c) => {
            let lanes = mill_sweep::sweep::lanes_pay(&spec.runs, &spec.base);
            which
                .par_chunks(mill_sweep::sweep::LANES)
                .flat_map_iter(|group| {
                    let models: Vec<&[f64]> =
                        group.iter().map(|&k| spec.split(&points[k]).0).collect();
                    mill_sweep::sweep::simulate_points(&spec.runs, &spec.base, &models, lanes)
                        .iter()
                        .map(|out| chewing_score(c, out, effort))
                        .collect::<Vec<f64>>()
                })
                .collect()
        }
        Target::Trajectory(_) => which
            .par_iter()
            .map(|&k| {
                let bound = if early_rejection {
                    bounds[k]
                } else {
                    f64::NEG_INFINITY
                };
                score_bounded(spec, &points[k], bound, effort)
            })
            .collect(),
    }
}

/// What an inference's simulations cost, counted as they run (shared by
/// the threads).
#[derive(Debug, Default)]
pub struct Effort {
    runs: AtomicU64,
    stopped_early: AtomicU64,
    /// Model time simulated, in microseconds (an integer, so that the sum
    /// does not depend on the threads' order).
    simulated_us: AtomicU64,
}

/// [`Effort`]'s counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffortCounts {
    /// Simulations started.
    pub runs: u64,
    /// Of them, stopped early because their likelihood already ruled them out.
    pub stopped_early: u64,
    /// Model time simulated over all runs, s.
    pub simulated_s: f64,
}

impl Effort {
    fn count(&self, t_end: f64, stopped_early: bool) {
        self.runs.fetch_add(1, Ordering::Relaxed);
        self.stopped_early
            .fetch_add(u64::from(stopped_early), Ordering::Relaxed);
        let us = (t_end.max(0.0) * 1e6).round();
        self.simulated_us.fetch_add(
            if us.is_finite() { us as u64 } else { 0 },
            Ordering::Relaxed,
        );
    }

    /// The counts so far.
    pub fn counts(&self) -> EffortCounts {
        EffortCounts {
            runs: self.runs.load(Ordering::Relaxed),
            stopped_early: self.stopped_early.load(Ordering::Relaxed),
            simulated_s: self.simulated_us.load(Ordering::Relaxed) as f64 * 1e-6,
        }
    }

    /// One line for a report: runs, how many stopped early, and the model
    /// time simulated against `duration` s per run.
    pub fn summary(&self, duration: f64) -> String {
        let c = self.counts();
        let full = c.runs as f64 * duration;
        format!(
            "{} simulations in this process, {} of them stopped early (their likelihood already below what a move needs: early rejection, the same result); {:.0} s of model time simulated, {:.0} % of {:.0} s for every run to its end\n",
            c.runs,
            c.stopped_early,
            c.simulated_s,
            if full > 0.0 {
                100.0 * c.simulated_s / full
            } else {
                0.0
            },
            full
        )
    }
}

/// The population of a resumable method between stages.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
// Externally tagged: an internally tagged enum buffers its content, which
// cannot hold the generator's u128 counter.
#[serde(rename_all = "lowercase")]
pub enum Population {
    /// Tempered SMC's.
    Smc(SmcState),
    /// ABC-SMC's.
    Abc(AbcState),
}

impl Population {
    /// Stages completed.
    pub fn stage(&self) -> usize {
        match self {
            Self::Smc(s) => s.stage,
            Self::Abc(a) => a.stage,
        }
    }

    /// Simulations used.
    pub fn simulations(&self) -> u64 {
        match self {
            Self::Smc(s) => s.simulations,
            Self::Abc(a) => a.simulations,
        }
    }

    /// How far it is: the temperature (SMC, 1 at the posterior) or the
    /// tolerance (ABC, 1 at the target's; `inf` at the prior).
    pub fn level(&self) -> f64 {
        match self {
            Self::Smc(s) => s.beta,
            Self::Abc(a) => a.tolerance(),
        }
    }

    /// The particles' values.
    pub fn samples(&self) -> Vec<Vec<f64>> {
        match self {
            Self::Smc(s) => s.samples(),
            Self::Abc(a) => a.samples(),
        }
    }
}

/// What an inference found.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The posterior's particles (SMC on a trajectory's likelihood).
    Posterior(Box<SmcState>),
    /// Particles spread over the set compatible with a chewing target (ABC).
    Compatible(Box<AbcState>),
    /// The best point (CMA-ES; its cost is minus the log likelihood, or
    /// the distance from a chewing target).
    Point(CmaesResult),
}

impl Outcome {
    /// The particles' values, for the population methods.
    pub fn samples(&self) -> Option<Vec<Vec<f64>>> {
        match self {
            Self::Posterior(s) => Some(s.samples()),
            Self::Compatible(a) => Some(a.samples()),
            Self::Point(_) => None,
        }
    }
}

/// A checkpoint as written: the population and the fingerprint of what it
/// is a population of.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Checkpoint {
    fingerprint: String,
    state: Population,
}

/// The text of a checkpoint of `state` for `spec`.
pub fn checkpoint_json(spec: &InferSpec, state: &Population) -> String {
    serde_json::to_string(&Checkpoint {
        fingerprint: spec.fingerprint.clone(),
        state: state.clone(),
    })
    .unwrap_or_default()
}

/// The population in checkpoint `file` (text `text`), if it belongs to `spec`.
pub fn read_checkpoint(
    spec: &InferSpec,
    file: &str,
    text: &str,
) -> Result<Population, MillInferError> {
    let c: Checkpoint = serde_json::from_str(text).map_err(|e| MillInferError::Checkpoint {
        file: file.to_owned(),
        rule: format!("not a checkpoint of this version ({e})"),
    })?;
    if c.fingerprint != spec.fingerprint {
        return Err(MillInferError::Checkpoint {
            file: file.to_owned(),
            rule: format!(
                "is a checkpoint of another inference (fingerprint {}, this one {}): the inference file, its target or the configs changed; remove it to start again",
                c.fingerprint, spec.fingerprint
            ),
        });
    }
    Ok(c.state)
}

/// Runs the inference of `spec`: SMC or ABC from `resume` if given, every
/// stage's population to `checkpoint` (`Break` stops it, resumably), the
/// simulations used and the level reached ([`Population::level`], or
/// CMA-ES's best cost) to `progress`.
pub fn infer(
    spec: &InferSpec,
    resume: Option<Population>,
    checkpoint: &mut dyn FnMut(&Population) -> ControlFlow<()>,
    progress: &mut dyn FnMut(u64, f64),
) -> Result<Outcome, MillInferError> {
    let how = Execution {
        early_rejection: true,
        effort: &Effort::default(),
        shard: None,
    };
    infer_with(spec, resume, checkpoint, progress, &how)
}

/// How an inference runs its simulations: [`infer`]'s defaults, or
/// every run to its end, or as one shard of several processes.
#[derive(Debug, Clone, Copy)]
pub struct Execution<'a> {
    /// Stop a run once its likelihood rules it out ([`score_bounded`]);
    /// false runs every simulation to its end (the same result, more
    /// work: for timing and checks).
    pub early_rejection: bool,
    /// Where the runs are counted.
    pub effort: &'a Effort,
    /// This process's part of a sharded inference ([`Shard`]); `None`:
    /// every run here.
    pub shard: Option<&'a Shard>,
}

/// [`infer`] run as `how` says. A sharded inference refuses CMA-ES (its
/// batches are a dozen points: nothing to share).
pub fn infer_with(
    spec: &InferSpec,
    resume: Option<Population>,
    checkpoint: &mut dyn FnMut(&Population) -> ControlFlow<()>,
    progress: &mut dyn FnMut(u64, f64),
    how: &Execution<'_>,
) -> Result<Outcome, MillInferError> {
    // The points `which` of a batch, here, with their bounds.
    let score_at = |b: &[Vec<f64>], bounds: &[f64], which: &[usize]| {
        score_points(spec, b, bounds, which, how.early_rejection, how.effort)
    };
    let mut bounded = |b: &[Vec<f64>], bounds: &[f64]| match how.shard {
        None => Ok(score_at(b, bounds, &(0..b.len()).collect::<Vec<_>>())),
        Some(sh) => sh
            .evaluate(&spec.fingerprint, b, bounds, |which| {
                score_at(b, bounds, which)
            })
            .map_err(|e| inference::InferError::Evaluation { why: e.to_string() }),
    };
    let wrong = || MillInferError::Checkpoint {
        file: String::new(),
        rule: "is a checkpoint of another method".into(),
    };
    match &spec.method {
        MethodSpec::Smc(s) => {
            let resume = match resume {
                None => None,
                Some(Population::Smc(st)) => Some(st),
                Some(_) => return Err(wrong()),
            };
            let mut cp = |st: &SmcState| {
                progress(st.simulations, st.beta);
                checkpoint(&Population::Smc(st.clone()))
            };
            let st = smc_bounded(&spec.priors, s, resume, &mut bounded, &mut cp)?;
            Ok(Outcome::Posterior(Box::new(st)))
        }
        MethodSpec::Abc(a) => {
            let resume = match resume {
                None => None,
                Some(Population::Abc(st)) => Some(st),
                Some(_) => return Err(wrong()),
            };
            let mut cp = |st: &AbcState| {
                progress(st.simulations, st.tolerance());
                checkpoint(&Population::Abc(st.clone()))
            };
            let st = abc_bounded(&spec.priors, a, resume, &mut bounded, &mut cp)?;
            Ok(Outcome::Compatible(Box::new(st)))
        }
        MethodSpec::Cmaes(c) => {
            if how.shard.is_some() {
                return Err(MillInferError::Shard {
                    why: "method `cmaes` runs on one machine (its batches are a dozen points); shard `smc` or `abc`".into(),
                });
            }
            let mut cost = |b: &[Vec<f64>]| {
                let none = vec![f64::NEG_INFINITY; b.len()];
                let s = score_at(b, &none, &(0..b.len()).collect::<Vec<_>>());
                match spec.target {
                    // Minus the log likelihood; a distance as it is.
                    Target::Trajectory(_) => s.into_iter().map(|l| -l).collect(),
                    Target::Chewing(_) => s,
                }
            };
            Ok(Outcome::Point(cmaes(&spec.priors, c, &mut cost, progress)?))
        }
    }
}

/// A run's output row as the likelihood reads it: time, cusps.
type Row = (f64, [f64; 5]);

/// The run at `values` (the model's part of them) and its output rows
/// (time, cusps).
fn simulate_rows(
    spec: &InferSpec,
    values: &[f64],
) -> Result<(mill_sim::simulate::RunOutcome, Vec<Row>), MillInferError> {
    let (out, rows, _) = simulate_rows_until(spec, values, |_| false);
    Ok((out?, rows))
}

/// [`simulate_rows`], the run stopped as soon as `stop` (given the rows so
/// far) says so; whether it did.
fn simulate_rows_until(
    spec: &InferSpec,
    values: &[f64],
    mut stop: impl FnMut(&[Row]) -> bool,
) -> (
    Result<mill_sim::simulate::RunOutcome, mill_sweep::SweepError>,
    Vec<Row>,
    bool,
) {
    let mut rows = Vec::with_capacity(1 + (spec.runs.duration / 0.01) as usize);
    let mut stopped = false;
    let mut sink = |o: &Observation| {
        rows.push(target::row(o));
        if stop(&rows) {
            stopped = true;
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    };
    let model = spec.split(values).0;
    let out = mill_sweep::sweep::simulate_point(&spec.runs, &spec.base, model, Some(&mut sink));
    (out, rows, stopped)
}

/// The posterior predictive of the target: the runs of `samples`
/// (equally weighted draws), the 5 %, 50 % and 95 % quantiles over the
/// draws of the target's columns at every output row (a track's projected
/// with each draw's camera), and each draw's chewing summary (runs that
/// fail or stop early are left out and counted).
#[derive(Debug, Clone, PartialEq)]
pub struct Predictive {
    /// Output times, s.
    pub t: Vec<f64>,
    /// The columns banded: a trajectory's or track's, or every cusp
    /// column for a chewing target.
    pub names: Vec<&'static str>,
    /// Per column, per time: 5 %, median, 95 % (mm, or image units).
    pub bands: Vec<Vec<[f64; 3]>>,
    /// The chewing summary of each draw that ran to its end.
    pub summaries: Vec<::chewing::ChewingSummary>,
    /// Draws run, and of them failed.
    pub draws: (usize, usize),
}

/// [`Predictive`] of `samples` under `spec`, the runs spread over the cores.
pub fn predictive(spec: &InferSpec, samples: &[Vec<f64>]) -> Predictive {
    type Run<'a> = (::chewing::ChewingSummary, Vec<Row>, &'a [f64]);
    let runs: Vec<Option<Run>> = samples
        .par_iter()
        .map(|v| match simulate_rows(spec, v) {
            Ok((out, rows)) if out.divergence.is_none() => {
                Some((out.summary, rows, spec.split(v).1))
            }
            _ => None,
        })
        .collect();
    let ok: Vec<&Run> = runs.iter().flatten().collect();
    let n = ok.iter().map(|r| r.1.len()).min().unwrap_or(0);
    let t: Vec<f64> = ok
        .first()
        .map_or(Vec::new(), |r| r.1[..n].iter().map(|x| x.0).collect());
    let cusps = mill_model::model::CUSP_COLUMNS;
    let names = match &spec.target {
        Target::Trajectory(tr) => tr.column_names(),
        Target::Chewing(_) => cusps.to_vec(),
    };
    let value = |k: usize, c: &[f64; 5], nuisance: &[f64]| match &spec.target {
        Target::Trajectory(tr) => tr.predicted(tr.columns[k], c, nuisance),
        Target::Chewing(_) => c[k],
    };
    let bands = (0..names.len())
        .map(|k| {
            (0..n)
                .map(|i| {
                    let v: Vec<f64> = ok.iter().map(|r| value(k, &r.1[i].1, r.2)).collect();
                    [0.05, 0.5, 0.95].map(|q| inference::stats::quantile(&v, q))
                })
                .collect()
        })
        .collect();
    Predictive {
        t,
        names,
        bands,
        summaries: ok.iter().map(|r| r.0).collect(),
        draws: (runs.len(), runs.len() - ok.len()),
    }
}

/// The cusp trajectory of the run at `values` as CSV text (`t` and the
/// [`CUSP_COLUMNS`](mill_model::model::CUSP_COLUMNS), every output row),
/// which [`synthetic_target`] reads as it reads a run's trajectory.csv: a
/// synthetic target made with the inference's own runs.
pub fn trajectory_text(spec: &InferSpec, values: &[f64]) -> Result<String, MillInferError> {
    let (_, rows) = simulate_rows(spec, values)?;
    let mut header = vec!["t"];
    header.extend(mill_model::model::CUSP_COLUMNS);
    Ok(csv_table::write(
        &header,
        rows.iter()
            .map(|(t, c)| std::iter::once(*t).chain(c.iter().copied())),
    ))
}

/// One neuron type's bursts over the draws.
#[derive(Debug, Clone, PartialEq)]
pub struct NeuronBursts {
    /// The neuron type.
    pub neuron: String,
    /// Each draw's onset and duty (fractions of the period).
    pub bursts: Vec<(f64, f64)>,
    /// The base pattern's onset and duty.
    pub base: (f64, f64),
}

/// The bursts of the runs at `samples`, per neuron type (the inferred
/// raster's data).
#[derive(Debug, Clone, PartialEq)]
pub struct Raster {
    /// Per neuron type of the pattern, in [`NEURONS`](mill_model::model::NEURONS) order.
    pub neurons: Vec<NeuronBursts>,
    /// The draws' shortest and longest periods, s.
    pub periods: (f64, f64),
}

/// [`Raster`] of `samples` under `spec`; `None` when the inference has no
/// unknown of the pattern (nothing inferred to draw) or a network drives
/// the runs.
pub fn raster(spec: &InferSpec, samples: &[Vec<f64>]) -> Result<Option<Raster>, MillInferError> {
    if !spec.priors.iter().any(|p| p.name.starts_with("pattern.")) {
        return Ok(None);
    }
    let pattern = |v: &[f64]| mill_sweep::sweep::point_pattern(&spec.runs, &spec.base, v);
    let Some(base) = pattern(spec.split(&spec.base_values).0)? else {
        return Ok(None);
    };
    let draws: Vec<mill_sim::pattern::BurstPattern> = samples
        .iter()
        .map(|v| pattern(spec.split(v).0))
        .collect::<Result<Vec<_>, _>>()?
        .into_iter()
        .flatten()
        .collect();
    let neurons = mill_model::model::NEURONS
        .iter()
        .filter_map(|n| {
            let b = base.neurons.get(*n)?;
            let bursts = draws
                .iter()
                .filter_map(|p| p.neurons.get(*n).map(|c| (c.onset, c.duty)))
                .collect();
            Some(NeuronBursts {
                neuron: (*n).to_owned(),
                bursts,
                base: (b.onset, b.duty),
            })
        })
        .collect();
    let periods = draws
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.period), hi.max(p.period))
        });
    Ok(Some(Raster { neurons, periods }))
}
