//! The gastric mill's inverse problem: which motor patterns and model
//! numbers are compatible with an observed chewing, and how sharply the
//! observations decide them. An inference file names the runs (a pattern,
//! a duration, a solver), the unknowns (config paths with prior ranges and
//! their sources, as a sweep's parameters), the target (cusp trajectories
//! with a stated noise) and the method (`inference`'s tempered SMC for the
//! posterior, or CMA-ES for the best point). This crate is the glue: the
//! likelihood of a run against the target, checkpoints, the report.

mod error;
mod report;
mod spec;
mod target;

pub use error::MillInferError;
pub use report::{Report, report};
pub use spec::{InferSpec, MethodSpec};
pub use target::{Target, TargetSpec, synthetic_target};

use inference::cmaes::{CmaesResult, cmaes};
use inference::smc::{SmcState, smc};
use mill_model::model::Observation;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;

/// The log likelihood of the target under the run at `values` (the
/// unknowns, in the file's order): NaN if the run cannot be set up, stops
/// early or leaves the cusp box.
pub fn log_likelihood(spec: &InferSpec, values: &[f64]) -> f64 {
    let mut rows = Vec::with_capacity(1 + (spec.runs.duration / 0.01) as usize);
    let mut sink = |o: &Observation| {
        rows.push(target::row(o));
        ControlFlow::Continue(())
    };
    match mill_sweep::sweep::simulate_point(&spec.runs, &spec.base, values, Some(&mut sink)) {
        Ok(out) if out.divergence.is_none() => {
            spec.target.log_likelihood(&rows).unwrap_or(f64::NAN)
        }
        _ => f64::NAN,
    }
}

/// [`log_likelihood`] of a batch, the runs spread over the cores.
pub fn log_likelihoods(spec: &InferSpec, batch: &[Vec<f64>]) -> Vec<f64> {
    batch.par_iter().map(|v| log_likelihood(spec, v)).collect()
}

/// What an inference found.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The posterior's particles (SMC).
    Posterior(Box<SmcState>),
    /// The best point (CMA-ES; its cost is minus the log likelihood).
    Point(CmaesResult),
}

/// A checkpoint as written: the state and the fingerprint of what it is a
/// state of.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Checkpoint {
    fingerprint: String,
    state: SmcState,
}

/// The text of a checkpoint of `state` for `spec`.
pub fn checkpoint_json(spec: &InferSpec, state: &SmcState) -> String {
    serde_json::to_string(&Checkpoint {
        fingerprint: spec.fingerprint.clone(),
        state: state.clone(),
    })
    .unwrap_or_default()
}

/// The state in checkpoint `file` (text `text`), if it belongs to `spec`.
pub fn read_checkpoint(
    spec: &InferSpec,
    file: &str,
    text: &str,
) -> Result<SmcState, MillInferError> {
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

/// Runs the inference of `spec`: SMC from `resume` if given, every stage's
/// state to `checkpoint` (`Break` stops it, resumably), the simulations
/// used and the temperature reached (or the best cost) to `progress`.
pub fn infer(
    spec: &InferSpec,
    resume: Option<SmcState>,
    checkpoint: &mut dyn FnMut(&SmcState) -> ControlFlow<()>,
    progress: &mut dyn FnMut(u64, f64),
) -> Result<Outcome, MillInferError> {
    match &spec.method {
        MethodSpec::Smc(s) => {
            let mut ll = |b: &[Vec<f64>]| log_likelihoods(spec, b);
            let mut cp = |st: &SmcState| {
                progress(st.simulations, st.beta);
                checkpoint(st)
            };
            let st = smc(&spec.priors, s, resume, &mut ll, &mut cp)?;
            Ok(Outcome::Posterior(Box::new(st)))
        }
        MethodSpec::Cmaes(c) => {
            let mut cost =
                |b: &[Vec<f64>]| log_likelihoods(spec, b).into_iter().map(|l| -l).collect();
            Ok(Outcome::Point(cmaes(&spec.priors, c, &mut cost, progress)?))
        }
    }
}

/// The posterior predictive band of the target's columns: the runs of
/// `samples` (equally weighted posterior draws), their cusps at every
/// output row, and at each row the 5 %, 50 % and 95 % quantiles over the
/// draws (runs that fail are left out and counted).
#[derive(Debug, Clone, PartialEq)]
pub struct Predictive {
    /// Output times, s.
    pub t: Vec<f64>,
    /// Per target column (the target's order), per time: 5 %, median, 95 %, mm.
    pub bands: Vec<Vec<[f64; 3]>>,
    /// Draws run, and of them failed.
    pub draws: (usize, usize),
}

/// A run's output row as the likelihood reads it: time, cusps.
type Row = (f64, [f64; 5]);

/// [`Predictive`] of `samples` under `spec`, the runs spread over the cores.
pub fn predictive(spec: &InferSpec, samples: &[Vec<f64>]) -> Predictive {
    let runs: Vec<Option<Vec<Row>>> = samples
        .par_iter()
        .map(|v| {
            let mut rows = Vec::new();
            let mut sink = |o: &Observation| {
                rows.push(target::row(o));
                ControlFlow::Continue(())
            };
            match mill_sweep::sweep::simulate_point(&spec.runs, &spec.base, v, Some(&mut sink)) {
                Ok(out) if out.divergence.is_none() => Some(rows),
                _ => None,
            }
        })
        .collect();
    let ok: Vec<&Vec<Row>> = runs.iter().flatten().collect();
    let n = ok.iter().map(|r| r.len()).min().unwrap_or(0);
    let t: Vec<f64> = ok
        .first()
        .map_or(Vec::new(), |r| r[..n].iter().map(|x| x.0).collect());
    let bands = spec
        .target
        .columns
        .iter()
        .map(|&c| {
            (0..n)
                .map(|k| {
                    let v: Vec<f64> = ok.iter().map(|r| r[k].1[c]).collect();
                    [0.05, 0.5, 0.95].map(|q| inference::stats::quantile(&v, q))
                })
                .collect()
        })
        .collect();
    Predictive {
        t,
        bands,
        draws: (runs.len(), runs.len() - ok.len()),
    }
}

/// The cusp trajectory of the run at `values` as CSV text (`t` and the
/// [`CUSP_COLUMNS`](mill_model::model::CUSP_COLUMNS), every output row),
/// which [`synthetic_target`] reads as it reads a run's trajectory.csv: a
/// synthetic target made with the inference's own runs.
pub fn trajectory_text(spec: &InferSpec, values: &[f64]) -> Result<String, MillInferError> {
    let mut rows = format!("t,{}\n", mill_model::model::CUSP_COLUMNS.join(","));
    let mut sink = |o: &Observation| {
        rows.push_str(&format!("{:?}", o.t));
        for c in o.cusps() {
            rows.push_str(&format!(",{c:?}"));
        }
        rows.push('\n');
        ControlFlow::Continue(())
    };
    mill_sweep::sweep::simulate_point(&spec.runs, &spec.base, values, Some(&mut sink))?;
    Ok(rows)
}
