//! `gm.infer`: the inference of `cargo xtask infer` (docs/inverse.md), its
//! posterior as arrays.

use super::*;
use gastric_mill::MillInferError;
use gastric_mill::inference::InferError;
use gastric_mill::mill_infer::{
    Effort, Execution, InferSpec, Outcome, checkpoint_json, infer_with, read_checkpoint, report,
};

impl Classify for MillInferError {
    fn kind(&self) -> Kind {
        match self {
            Self::Model(e) => e.kind(),
            Self::Sweep(e) => e.kind(),
            Self::Method(e) => e.kind(),
            Self::File { .. } | Self::Target { .. } | Self::Checkpoint { .. } | Self::Table(_) => {
                Kind::Config
            }
            Self::Shard { .. } => Kind::Run,
        }
    }
}

impl Classify for InferError {
    fn kind(&self) -> Kind {
        match self {
            Self::Prior { .. } | Self::Settings { .. } | Self::Resume { .. } => Kind::Config,
            Self::Degenerate { .. }
            | Self::Budget { .. }
            | Self::Stopped { .. }
            | Self::Covariance { .. }
            | Self::Evaluation { .. } => Kind::Run,
        }
    }
}

/// Runs the inference file `path` (with `set` applied to its configs) with
/// the GIL released. `checkpoint`: a file resumed from if it exists and
/// written after every stage; `progress(stage, level, simulations)` is
/// called after every stage (the level: SMC's temperature, 1 at the
/// posterior, or ABC's tolerance, 1 at the target's) (an exception it raises, or Ctrl-C, stops
/// the inference there, resumably).
#[pyfunction]
#[pyo3(name = "infer", signature = (path, set = None, checkpoint = None, progress = None))]
pub(super) fn infer_file<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    set: Option<Bound<'py, PyAny>>,
    checkpoint: Option<std::path::PathBuf>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let spec = InferSpec::load(&path, &overrides(set.as_ref())?).map_err(py_err)?;
    let resume = match &checkpoint {
        Some(p) if p.exists() => {
            let text = read_source(p).map_err(py_err)?.text;
            Some(read_checkpoint(&spec, &p.display().to_string(), &text).map_err(py_err)?)
        }
        _ => None,
    };
    let mut stopped: Option<PyErr> = None;
    let effort = Effort::default();
    let outcome = py.detach(|| {
        infer_with(
            &spec,
            resume,
            &mut |st| {
                if let Some(p) = &checkpoint
                    && let Err(e) =
                        run_folder::write_atomic(p, checkpoint_json(&spec, st).as_bytes())
                {
                    stopped = Some(folder_err(e));
                    return ControlFlow::Break(());
                }
                let r = Python::attach(|py| -> PyResult<()> {
                    py.check_signals()?;
                    if let Some(cb) = &progress {
                        cb.call1(py, (st.stage(), st.level(), st.simulations()))?;
                    }
                    Ok(())
                });
                match r {
                    Ok(()) => ControlFlow::Continue(()),
                    Err(e) => {
                        stopped = Some(e);
                        ControlFlow::Break(())
                    }
                }
            },
            &mut |_, _| {},
            &Execution {
                early_rejection: true,
                effort: &effort,
                shard: None,
            },
        )
    });
    if let Some(e) = stopped {
        return Err(e);
    }
    let outcome = outcome.map_err(py_err)?;
    let rep = report(&spec, &outcome);
    let out = PyDict::new(py);
    let names: Vec<&str> = spec.priors.iter().map(|p| p.name.as_str()).collect();
    out.set_item("names", names)?;
    out.set_item("base", spec.base_values.clone())?;
    out.set_item("report", &rep.text)?;
    out.set_item("fingerprint", &spec.fingerprint)?;
    // This call's runs (a resumed inference's earlier ones are not counted).
    let counts = effort.counts();
    out.set_item("stopped_early", counts.stopped_early)?;
    out.set_item("simulated_s", counts.simulated_s)?;
    out.set_item(
        "target",
        match spec.target {
            gastric_mill::mill_infer::Target::Trajectory(_) => "trajectory",
            gastric_mill::mill_infer::Target::Chewing(_) => "chewing",
        },
    )?;
    match &outcome {
        Outcome::Posterior(st) => {
            out.set_item("method", "smc")?;
            out.set_item("samples", st.samples())?;
            out.set_item("log_likelihood", st.log_likelihood.clone())?;
            out.set_item("log_evidence", st.log_evidence)?;
            out.set_item("simulations", st.simulations)?;
            out.set_item("failed", st.failed)?;
            set_population(py, &out, &rep)?;
        }
        Outcome::Compatible(st) => {
            out.set_item("method", "abc")?;
            out.set_item("samples", st.samples())?;
            out.set_item("distance", st.distance.clone())?;
            out.set_item("tolerance", st.tolerance())?;
            let tolerances: Vec<f64> = st.stages.iter().map(|s| s.epsilon).collect();
            out.set_item("tolerances", tolerances)?;
            out.set_item("compatible_share", st.log_compatible.exp())?;
            out.set_item("simulations", st.simulations)?;
            out.set_item("failed", st.failed)?;
            set_population(py, &out, &rep)?;
        }
        Outcome::Point(r) => {
            out.set_item("method", "cmaes")?;
            out.set_item("best", r.best.clone())?;
            out.set_item("cost", r.cost)?;
            out.set_item("simulations", r.evaluations)?;
            out.set_item("failed", r.failed)?;
        }
    }
    Ok(out)
}

/// The marginals and correlations of a population method's report.
fn set_population(
    py: Python<'_>,
    out: &Bound<'_, PyDict>,
    rep: &gastric_mill::mill_infer::Report,
) -> PyResult<()> {
    out.set_item("correlations", rep.correlations.clone())?;
    let marginals = PyList::empty(py);
    for m in &rep.marginals {
        let d = PyDict::new(py);
        d.set_item("name", &m.name)?;
        d.set_item("mean", m.mean)?;
        d.set_item("sd", m.sd)?;
        d.set_item("median", m.median)?;
        d.set_item("q05", m.q05)?;
        d.set_item("q95", m.q95)?;
        d.set_item("shrinkage", m.shrinkage)?;
        marginals.append(d)?;
    }
    out.set_item("marginals", marginals)
}
