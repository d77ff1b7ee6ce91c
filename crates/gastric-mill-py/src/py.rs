//! The extension module (feature `python`).

use gastric_mill::ModelError;
use gastric_mill::activation::{SpikeTable, spikes::SpikeTrain};
use gastric_mill::geometry::{load_model, read_source, shipped_pattern};
use gastric_mill::input::{SpikeInput, from_pattern, from_spike_csv, from_table};
use gastric_mill::limits::Limits;
use gastric_mill::model::{IntegratorKind, MUSCLES, MillModel, Observation};
use gastric_mill::ossicle_kin::{PATH_NAMES, math::idx};
use gastric_mill::overrides::Overrides;
use gastric_mill::pattern::drives;
use gastric_mill::simulate::{RunOptions, RunRecord, run};
use numpy::IntoPyArray;
use numpy::ndarray::{Array1, Array2};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

create_exception!(
    _core,
    GastricMillError,
    PyValueError,
    "Any error of gastric-mill: the message names the file, the key or line, and the rule broken."
);
create_exception!(
    _core,
    ConfigError,
    GastricMillError,
    "A model, geometry, muscle or pattern file (or an override) that breaks a rule."
);
create_exception!(
    _core,
    InputError,
    GastricMillError,
    "Spike times or a motor input that cannot be run (unknown neuron, times out of order...)."
);
create_exception!(
    _core,
    LimitError,
    GastricMillError,
    "Work refused before it starts: more simulated time, steps or spikes than the limits allow."
);
create_exception!(
    _core,
    RunError,
    GastricMillError,
    "A run that could not be integrated (the solver's settings)."
);

/// The Python exception of a library error: same message, class by kind.
fn py_err(e: ModelError) -> PyErr {
    let msg = e.to_string();
    match e {
        ModelError::Limit { .. } => LimitError::new_err(msg),
        ModelError::Activation { .. } => InputError::new_err(msg),
        ModelError::Integrator { .. } => RunError::new_err(msg),
        ModelError::Parse { .. }
        | ModelError::Invalid { .. }
        | ModelError::Muscle { .. }
        | ModelError::Geometry { .. } => ConfigError::new_err(msg),
    }
}

/// The Python exception of an error in a motor input (its file, its spike
/// times, its neuron names): InputError, or LimitError for work refused.
fn input_err(e: ModelError) -> PyErr {
    match e {
        ModelError::Limit { .. } | ModelError::Integrator { .. } => py_err(e),
        _ => InputError::new_err(e.to_string()),
    }
}

/// The gastric mill model: the shipped one, or a model file with its
/// geometry and muscles, with overrides by the sweeps' config paths.
#[pyclass(name = "Model", module = "gastric_mill._core", frozen)]
struct PyModel {
    model: MillModel,
    overrides: Vec<String>,
}

#[pymethods]
impl PyModel {
    /// `Model(path=None, set=None)`: `set` is a list of `PATH=VALUE` texts.
    #[new]
    #[pyo3(signature = (path = None, set = None))]
    fn new(path: Option<std::path::PathBuf>, set: Option<Vec<String>>) -> PyResult<Self> {
        let texts = set.unwrap_or_default();
        let overrides = Overrides::parse(&texts).map_err(py_err)?;
        overrides
            .check_heads("Model", &["model", "geometry", "muscles"])
            .map_err(py_err)?;
        let model = load_model(path.as_deref(), &overrides).map_err(py_err)?;
        Ok(Self {
            model,
            overrides: texts,
        })
    }

    /// FNV-1a hash of the model's files (with overrides), as in run.json.
    #[getter]
    fn hash(&self) -> String {
        format!("{:016x}", self.model.hash())
    }

    /// The muscles, in the order of the per-muscle arrays.
    #[getter]
    fn muscles(&self) -> Vec<&'static str> {
        MUSCLES.to_vec()
    }

    /// The overrides this model was made with.
    #[getter]
    fn overrides(&self) -> Vec<String> {
        self.overrides.clone()
    }

    /// Runs a burst pattern: a preset name (`spontaneous`, `proctolin`) or a
    /// pattern TOML file; `set` overrides its numbers (`pattern.period=9`).
    #[pyo3(signature = (pattern, duration = None, integrator = None, lag_check = true, set = None, progress = None))]
    #[allow(clippy::too_many_arguments)]
    fn run_pattern<'py>(
        &self,
        py: Python<'py>,
        pattern: &str,
        duration: Option<f64>,
        integrator: Option<&str>,
        lag_check: bool,
        set: Option<Vec<String>>,
        progress: Option<Py<PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let set = Overrides::parse(&set.unwrap_or_default()).map_err(py_err)?;
        set.check_heads("run_pattern", &["pattern"])
            .map_err(py_err)?;
        let src = match shipped_pattern(pattern) {
            Some(s) if !Path::new(pattern).exists() => s,
            _ => read_source(Path::new(pattern)).map_err(input_err)?,
        };
        let src = set.apply("pattern", &src).map_err(py_err)?;
        let input =
            from_pattern(&src, duration, &Limits::default(), "duration=").map_err(input_err)?;
        self.simulate(py, input, integrator, lag_check, progress)
    }

    /// Runs a spike CSV (columns `neuron`, `time_s`, optional `cell`).
    #[pyo3(signature = (path, duration = None, integrator = None, lag_check = true, progress = None))]
    fn run_spike_csv<'py>(
        &self,
        py: Python<'py>,
        path: std::path::PathBuf,
        duration: Option<f64>,
        integrator: Option<&str>,
        lag_check: bool,
        progress: Option<Py<PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let src = read_source(&path).map_err(input_err)?;
        let stem = path
            .file_stem()
            .map_or("spikes".into(), |s| s.to_string_lossy().into_owned());
        let input = from_spike_csv(&src, &stem, duration, &Limits::default(), "duration=")
            .map_err(input_err)?;
        self.simulate(py, input, integrator, lag_check, progress)
    }

    /// Runs spike times given per neuron type and cell: `{"GM": {"1": [..], "2": [..]}, ...}`
    /// (the Python layer builds this from arrays); `name` names the run.
    #[pyo3(signature = (spikes, name = "spikes", duration = None, integrator = None, lag_check = true, progress = None))]
    #[allow(clippy::too_many_arguments)]
    fn run_spike_table<'py>(
        &self,
        py: Python<'py>,
        spikes: BTreeMap<String, BTreeMap<String, Vec<f64>>>,
        name: &str,
        duration: Option<f64>,
        integrator: Option<&str>,
        lag_check: bool,
        progress: Option<Py<PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mut table = SpikeTable::default();
        for (neuron, cells) in spikes {
            let mut trains = BTreeMap::new();
            for (cell, times) in cells {
                let source = format!("spikes[{neuron:?}][{cell:?}]");
                let train = SpikeTrain::new(&source, times).map_err(|e| {
                    input_err(ModelError::Activation {
                        file: "the spike table".into(),
                        source: e,
                    })
                })?;
                trains.insert(cell, train);
            }
            table.neurons.insert(neuron, trains);
        }
        let input = from_table(
            name,
            "the spike table",
            table,
            duration,
            &Limits::default(),
            "duration=",
        )
        .map_err(input_err)?;
        self.simulate(py, input, integrator, lag_check, progress)
    }
}

impl PyModel {
    /// One run with the GIL released: the outputs as arrays, the record as JSON.
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        input: SpikeInput,
        integrator: Option<&str>,
        lag_check: bool,
        progress: Option<Py<PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mut solver = *self.model.solver();
        if let Some(i) = integrator {
            solver.integrator = match i {
                "rk4" => IntegratorKind::Rk4,
                "adaptive" => IntegratorKind::Adaptive,
                "rosenbrock" => IntegratorKind::Rosenbrock,
                other => {
                    return Err(ConfigError::new_err(format!(
                        "integrator={other:?}: expected \"rk4\", \"adaptive\" or \"rosenbrock\""
                    )));
                }
            };
        }
        let limits = Limits::default();
        let model = self
            .model
            .clone()
            .with_solver(solver)
            .with_step_budget(limits.max_steps);
        limits
            .check_run(&model, input.duration, true)
            .map_err(py_err)?;
        let drive =
            drives(&input.table, model.drive_params(), &input.source_name).map_err(input_err)?;
        let opts = RunOptions {
            duration: input.duration,
            lag_every: lag_check.then_some(0.1),
            trace: false,
        };
        let mut rows = Rows::default();
        let mut interrupted: Option<PyErr> = None;
        let mut last_check = Instant::now();
        // The run's progress (f64 bits), written by its callback, read by the sink.
        let fraction = AtomicU64::new(0);
        let started = Instant::now();
        let outcome = py.detach(|| {
            let sink = |o: &Observation| {
                rows.push(o);
                // Every 0.1 s of wall time: Ctrl-C, and the progress callback.
                if last_check.elapsed() >= Duration::from_millis(100) {
                    last_check = Instant::now();
                    let stop = Python::attach(|py| -> PyResult<()> {
                        py.check_signals()?;
                        if let Some(cb) = &progress {
                            cb.call1(py, (f64::from_bits(fraction.load(Ordering::Relaxed)),))?;
                        }
                        Ok(())
                    });
                    if let Err(e) = stop {
                        interrupted = Some(e);
                        return ControlFlow::Break(());
                    }
                }
                ControlFlow::Continue(())
            };
            run(&model, &drive, input.cycles.clone(), &opts, sink, |f| {
                fraction.store(f.to_bits(), Ordering::Relaxed)
            })
        });
        if let Some(e) = interrupted {
            return Err(e);
        }
        let outcome = outcome.map_err(py_err)?;
        if let Some(cb) = &progress {
            cb.call1(py, (1.0,))?;
        }
        let wall = started.elapsed().as_secs_f64();
        let mut record = RunRecord::new(
            &model,
            &input.source_name,
            input.hash,
            input.duration,
            &outcome,
            wall,
        );
        record.overrides = self.overrides.clone();
        let out = PyDict::new(py);
        out.set_item("name", &input.name)?;
        out.set_item(
            "record_json",
            serde_json::to_string(&record).map_err(|e| GastricMillError::new_err(e.to_string()))?,
        )?;
        out.set_item(
            "spikes_csv",
            gastric_mill::activation::spikes::to_csv(&input.table),
        )?;
        rows.into_dict(py, &out)?;
        Ok(out)
    }
}

/// The output rows, column by column.
#[derive(Default)]
struct Rows {
    n: usize,
    t: Vec<f64>,
    theta: Vec<f64>,
    cusps: Vec<f64>,
    length: Vec<f64>,
    force: Vec<f64>,
    ce: Vec<f64>,
    activation: Vec<f64>,
}

impl Rows {
    fn push(&mut self, o: &Observation) {
        self.n += 1;
        self.t.push(o.t);
        self.theta.extend(o.theta.iter());
        self.cusps.extend([
            o.medial.y,
            o.medial.z,
            o.lateral.x,
            o.lateral.y,
            o.lateral.z,
        ]);
        self.length.extend(o.lengths.iter());
        self.force.extend(o.tensions.iter());
        self.ce.extend(o.ce);
        self.activation.extend(o.activation);
    }

    fn into_dict(self, py: Python<'_>, out: &Bound<'_, PyDict>) -> PyResult<()> {
        let n = self.n;
        let shape = |name: &str, data: Vec<f64>, cols: usize| -> PyResult<()> {
            let a = Array2::from_shape_vec((n, cols), data)
                .map_err(|e| GastricMillError::new_err(format!("{name}: {e}")))?;
            out.set_item(name, a.into_pyarray(py))
        };
        out.set_item("t", Array1::from_vec(self.t).into_pyarray(py))?;
        shape("theta", self.theta, idx::NAMES.len())?;
        shape("cusps", self.cusps, 5)?;
        shape("length", self.length, PATH_NAMES.len())?;
        shape("force", self.force, PATH_NAMES.len())?;
        shape("ce_length", self.ce, MUSCLES.len())?;
        shape("activation", self.activation, MUSCLES.len())?;
        Ok(())
    }
}

/// The extension module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyModel>()?;
    let py = m.py();
    m.add("GastricMillError", py.get_type::<GastricMillError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("LimitError", py.get_type::<LimitError>())?;
    m.add("RunError", py.get_type::<RunError>())?;
    m.add("THETA", idx::NAMES.to_vec())?;
    m.add("PATHS", PATH_NAMES.to_vec())?;
    m.add("MUSCLES", MUSCLES.to_vec())?;
    m.add(
        "CUSPS",
        vec![
            "medial_y",
            "medial_z",
            "lateral_x",
            "lateral_y",
            "lateral_z",
        ],
    )?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
