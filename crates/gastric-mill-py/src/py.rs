//! The extension module (feature `python`).

use gastric_mill::ModelError;
use gastric_mill::activation::{SpikeTable, spikes::SpikeTrain};
use gastric_mill::closed_loop::{LoopSystem, NetTrace, load_network, run_loop_multirate};
use gastric_mill::config::check_name;
use gastric_mill::geometry::{load_model, read_source, shipped_network_file, shipped_pattern};
use gastric_mill::input::{SpikeInput, from_pattern, from_spike_csv, from_table};
use gastric_mill::limits::Limits;
use gastric_mill::model::{IntegratorKind, MUSCLES, MillModel, Observation, fnv1a};
use gastric_mill::ossicle_kin::{PATH_NAMES, math::idx};
use gastric_mill::overrides::Overrides;
use gastric_mill::pattern::drives;
use gastric_mill::simulate::{RunOptions, RunOutcome, RunRecord, run};
use gastric_mill::sweep::{Plan, SENSITIVITY_METRICS, load_sweep};
use numpy::IntoPyArray;
use numpy::ndarray::{Array1, Array2};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use run_folder::ResultsFile;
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

create_exception!(
    _core,
    OutputError,
    GastricMillError,
    "An output folder that cannot be written (another writer holds it, no permission, disk full); what was there before is unchanged."
);

/// The Python exception of an output error.
fn folder_err(e: run_folder::FolderError) -> PyErr {
    match e {
        run_folder::FolderError::Model(e) => py_err(e),
        e => OutputError::new_err(e.to_string()),
    }
}

/// The Python exception of a library error: same message, class by kind.
fn py_err(e: ModelError) -> PyErr {
    let msg = e.to_string();
    match e {
        ModelError::Limit { .. } => LimitError::new_err(msg),
        ModelError::Activation { .. } => InputError::new_err(msg),
        ModelError::Integrator { .. } | ModelError::Stopped { .. } => RunError::new_err(msg),
        // A file that cannot be read: a config unless the caller says it
        // is a motor input (input_err).
        ModelError::Parse { .. }
        | ModelError::Read { .. }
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

/// The run settings `Model.run` takes beside the input (`output_step=`, the
/// limits `max_duration=`, `max_steps=`, `max_output=`, `max_spikes=`), with
/// the limits' messages naming these arguments.
struct Settings {
    limits: Limits,
    output_step: Option<f64>,
    /// `dt=`, `rtol=`, `atol=`: the solver's step and tolerances.
    dt: Option<f64>,
    rtol: Option<f64>,
    atol: Option<f64>,
}

impl Settings {
    fn from_py(map: Option<BTreeMap<String, f64>>) -> PyResult<Self> {
        let mut limits = Limits {
            names: gastric_mill::limits::Names::Python,
            ..Limits::default()
        };
        let mut output_step = None;
        let (mut dt, mut rtol, mut atol) = (None, None, None);
        for (key, v) in map.unwrap_or_default() {
            let whole = || -> PyResult<u64> {
                if v.is_finite() && v >= 1.0 && v.fract() == 0.0 && v < 1.8e19 {
                    Ok(v as u64)
                } else {
                    Err(ConfigError::new_err(format!(
                        "{key}={v}: must be a whole number of at least 1"
                    )))
                }
            };
            match key.as_str() {
                "output_step" | "max_duration" | "dt" if !(v.is_finite() && v > 0.0) => {
                    return Err(ConfigError::new_err(format!(
                        "{key}={v}: must be a positive number of seconds"
                    )));
                }
                "rtol" | "atol" if !(v.is_finite() && v > 0.0) => {
                    return Err(ConfigError::new_err(format!(
                        "{key}={v}: must be a positive tolerance"
                    )));
                }
                "output_step" => output_step = Some(v),
                "dt" => dt = Some(v),
                "rtol" => rtol = Some(v),
                "atol" => atol = Some(v),
                "max_duration" => limits.max_duration = v,
                "max_steps" => limits.max_steps = whole()?,
                "max_output" => limits.max_output_bytes = whole()?,
                "max_spikes" => limits.max_spikes = whole()?,
                other => {
                    return Err(ConfigError::new_err(format!(
                        "{other}=: not a run setting (output_step, dt, rtol, atol, max_duration, \
                         max_steps, max_output, max_spikes)"
                    )));
                }
            }
        }
        Ok(Self {
            limits,
            output_step,
            dt,
            rtol,
            atol,
        })
    }
}

/// The default limits, as Python's `max_*=` arguments name them.
#[pyfunction]
fn default_limits() -> BTreeMap<&'static str, f64> {
    let l = Limits::default();
    BTreeMap::from([
        ("max_duration", l.max_duration),
        ("max_steps", l.max_steps as f64),
        ("max_output", l.max_output_bytes as f64),
        ("max_spikes", l.max_spikes as f64),
    ])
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
    #[pyo3(signature = (pattern, duration = None, integrator = None, lag_check = true, set = None, progress = None, settings = None))]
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
        settings: Option<BTreeMap<String, f64>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let settings = Settings::from_py(settings)?;
        let texts = set.unwrap_or_default();
        let set = Overrides::parse(&texts).map_err(py_err)?;
        set.check_heads("run_pattern", &["pattern"])
            .map_err(py_err)?;
        let src = match shipped_pattern(pattern) {
            Some(s) if !Path::new(pattern).exists() => s,
            _ => read_source(Path::new(pattern)).map_err(input_err)?,
        };
        let src = set.apply("pattern", &src).map_err(py_err)?;
        let input =
            from_pattern(&src, duration, &settings.limits, "duration=").map_err(input_err)?;
        self.simulate(py, input, texts, integrator, lag_check, progress, &settings)
    }

    /// Runs a spike CSV (columns `neuron`, `time_s`, optional `cell`).
    #[pyo3(signature = (path, duration = None, integrator = None, lag_check = true, progress = None, settings = None))]
    #[allow(clippy::too_many_arguments)]
    fn run_spike_csv<'py>(
        &self,
        py: Python<'py>,
        path: std::path::PathBuf,
        duration: Option<f64>,
        integrator: Option<&str>,
        lag_check: bool,
        progress: Option<Py<PyAny>>,
        settings: Option<BTreeMap<String, f64>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let settings = Settings::from_py(settings)?;
        let src = read_source(&path).map_err(input_err)?;
        let stem = path
            .file_stem()
            .map_or("spikes".into(), |s| s.to_string_lossy().into_owned());
        let input = from_spike_csv(&src, &stem, duration, &settings.limits, "duration=")
            .map_err(input_err)?;
        self.simulate(
            py,
            input,
            Vec::new(),
            integrator,
            lag_check,
            progress,
            &settings,
        )
    }

    /// Runs spike times given per neuron type and cell: `{"GM": {"1": [..], "2": [..]}, ...}`
    /// (the Python layer builds this from arrays); `name` names the run,
    /// `source` where the times came from (run.json's `input`).
    #[pyo3(signature = (spikes, name = "spikes", duration = None, integrator = None, lag_check = true, progress = None, settings = None, source = "the spike table"))]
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
        settings: Option<BTreeMap<String, f64>>,
        source: &str,
    ) -> PyResult<Bound<'py, PyDict>> {
        let settings = Settings::from_py(settings)?;
        let mut table = SpikeTable::default();
        for (neuron, cells) in spikes {
            let mut trains = BTreeMap::new();
            for (cell, times) in cells {
                let train_name = format!("spikes[{neuron:?}][{cell:?}]");
                let train = SpikeTrain::new(&train_name, times).map_err(|e| {
                    input_err(ModelError::Activation {
                        file: source.into(),
                        source: e,
                    })
                })?;
                trains.insert(cell, train);
            }
            table.neurons.insert(neuron, trains);
        }
        let input = from_table(name, source, table, duration, &settings.limits, "duration=")
            .map_err(input_err)?;
        self.simulate(
            py,
            input,
            Vec::new(),
            integrator,
            lag_check,
            progress,
            &settings,
        )
    }

    /// Runs the mill driven by the network model of the gastric circuit
    /// (`network`: a network TOML, default the shipped
    /// configs/network/gastric.toml), open loop (the isolated ganglion) or
    /// closed (sensory feedback on), with a network modulator preset; 60 s by
    /// default. Returns the run and the network's rates.
    #[pyo3(signature = (network = None, closed = true, modulator = None, duration = None, integrator = None, lag_check = true, progress = None, settings = None))]
    #[allow(clippy::too_many_arguments)]
    fn run_network<'py>(
        &self,
        py: Python<'py>,
        network: Option<std::path::PathBuf>,
        closed: bool,
        modulator: Option<&str>,
        duration: Option<f64>,
        integrator: Option<&str>,
        lag_check: bool,
        progress: Option<Py<PyAny>>,
        settings: Option<BTreeMap<String, f64>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let settings = Settings::from_py(settings)?;
        let (src, stem) = match &network {
            None => (shipped_network_file(), "gastric".to_owned()),
            Some(p) => (
                read_source(p).map_err(input_err)?,
                p.file_stem()
                    .map_or("network".into(), |s| s.to_string_lossy().into_owned()),
            ),
        };
        let net = load_network(&src, modulator).map_err(input_err)?;
        LoopSystem::new(&self.model, &net, true).map_err(input_err)?;
        let duration = duration.unwrap_or(60.0);
        settings
            .limits
            .check_duration(duration, "duration=, or by default 60 s for a network")
            .map_err(py_err)?;
        let model = self.prepared(integrator, duration, &settings)?;
        let suffix = modulator.map_or(String::new(), |m| format!("-{m}"));
        let which = if closed { "closed" } else { "open" };
        // With the figure trace: the network's rates are kept at its points.
        let opts = options(duration, lag_check);
        let ((outcome, trace), rows, wall) =
            detached(py, progress.as_ref(), duration, |sink, prog| {
                run_loop_multirate(&model, &net, closed, &opts, sink, prog)
            })?;
        self.results(
            py,
            model,
            Run {
                name: format!("{stem}{suffix}-{which}"),
                source_name: format!("{} ({which} loop)", src.name),
                hash: fnv1a(&[&src.text, &duration.to_string(), &suffix, which]),
                duration,
                outcome,
                drive: Driven::Network(Box::new(trace)),
                overrides: Vec::new(),
            },
            rows,
            wall,
        )
    }
}

impl PyModel {
    /// The model with the chosen integrator and the step budget, and the
    /// run's cost checked against the limits.
    fn prepared(
        &self,
        integrator: Option<&str>,
        duration: f64,
        settings: &Settings,
    ) -> PyResult<MillModel> {
        let mut solver = *self.model.solver();
        if let Some(step) = settings.output_step {
            solver.output_step = step;
        }
        for (v, field) in [
            (settings.dt, &mut solver.dt),
            (settings.rtol, &mut solver.rtol),
            (settings.atol, &mut solver.atol),
        ] {
            if let Some(v) = v {
                *field = v;
            }
        }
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
        let limits = settings.limits;
        let model = self
            .model
            .clone()
            .with_solver(solver)
            .with_step_budget(limits.max_steps);
        limits.check_run(&model, duration, true).map_err(py_err)?;
        Ok(model)
    }

    /// One run of a spike input with the GIL released.
    #[allow(clippy::too_many_arguments)]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        input: SpikeInput,
        overrides: Vec<String>,
        integrator: Option<&str>,
        lag_check: bool,
        progress: Option<Py<PyAny>>,
        settings: &Settings,
    ) -> PyResult<Bound<'py, PyDict>> {
        let model = self.prepared(integrator, input.duration, settings)?;
        let drive =
            drives(&input.table, model.drive_params(), &input.source_name).map_err(input_err)?;
        let opts = options(input.duration, lag_check);
        let (outcome, rows, wall) =
            detached(py, progress.as_ref(), input.duration, |sink, prog| {
                run(&model, &drive, input.cycles.clone(), &opts, sink, prog)
            })?;
        self.results(
            py,
            model,
            Run {
                name: input.name,
                source_name: input.source_name,
                hash: input.hash,
                duration: input.duration,
                outcome,
                drive: Driven::Spikes(input.table),
                overrides,
            },
            rows,
            wall,
        )
    }

    /// The arrays and the record of a finished run, as a dict; `data`
    /// keeps what saving its folder needs.
    fn results<'py>(
        &self,
        py: Python<'py>,
        model: MillModel,
        mut run: Run,
        rows: Rows,
        wall: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mut record = RunRecord::new(
            &model,
            &run.source_name,
            run.hash,
            run.duration,
            &run.outcome,
            wall,
        );
        record.overrides = self.overrides.clone();
        record.overrides.append(&mut run.overrides);
        let out = PyDict::new(py);
        out.set_item("name", &run.name)?;
        out.set_item(
            "record_json",
            serde_json::to_string(&record).map_err(|e| GastricMillError::new_err(e.to_string()))?,
        )?;
        rows.to_dict(py, &out)?;
        out.set_item(
            "data",
            RunData {
                model,
                record,
                run,
                rows: rows.0,
            },
        )?;
        Ok(out)
    }
}

/// A finished run before it becomes a dict.
struct Run {
    name: String,
    source_name: String,
    hash: u64,
    duration: f64,
    outcome: RunOutcome,
    drive: Driven,
    /// The input's overrides (a pattern's `set`), recorded after the model's.
    overrides: Vec<String>,
}

/// What drove a run.
enum Driven {
    Spikes(SpikeTable),
    Network(Box<NetTrace>),
}

/// A run as saving its folder needs it: the model it ran on, its record,
/// outcome (with the figures' trace), every output row and its drive.
#[pyclass(name = "RunData", module = "gastric_mill._core", frozen)]
struct RunData {
    model: MillModel,
    record: RunRecord,
    run: Run,
    rows: Vec<Observation>,
}

#[pymethods]
impl RunData {
    /// The spike trains that drove the run, by neuron type and cell
    /// (`{"GM": {"1": times}}`, s); empty for a network-driven run.
    fn spikes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        if let Driven::Spikes(table) = &self.run.drive {
            for (neuron, cells) in &table.neurons {
                let d = PyDict::new(py);
                for (cell, train) in cells {
                    d.set_item(
                        cell,
                        Array1::from_vec(train.times().to_vec()).into_pyarray(py),
                    )?;
                }
                out.set_item(neuron, d)?;
            }
        }
        Ok(out)
    }

    /// A network-driven run's network.csv columns by name (`t`, `rate_LG`...
    /// Hz, `v_LG`...) as arrays; None for a spike-driven run.
    fn rates<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Driven::Network(net) = &self.run.drive else {
            return Ok(None);
        };
        let out = PyDict::new(py);
        for (name, v) in net.columns() {
            out.set_item(name, Array1::from_vec(v.to_vec()).into_pyarray(py))?;
        }
        Ok(Some(out))
    }

    /// Writes the run folder `out/NAME` as `cargo xtask simulate --out
    /// out` does (trajectory.csv, run.json, spikes.csv or network.csv, the
    /// figures, view.html), whole or not at all; the folder and what taking
    /// its lock repaired.
    fn save(
        &self,
        py: Python<'_>,
        out: std::path::PathBuf,
    ) -> PyResult<(std::path::PathBuf, Vec<String>)> {
        check_name("the run", "folder name", &self.run.name).map_err(py_err)?;
        py.detach(|| {
            let mut w = run_folder::RunWriter::create(
                &out.join(&self.run.name),
                "Python gastric_mill (Run.save)",
                self.model.solver().output_step,
                self.run.duration,
            )?;
            let notes = w.notes().to_vec();
            for o in &self.rows {
                if w.push(o).is_break() {
                    break;
                }
            }
            let drive = self.drive();
            w.finish(
                &self.model,
                &self.run.name,
                &self.record,
                &self.run.outcome,
                drive,
            )
            .map(|f| (f.path, notes))
        })
        .map_err(folder_err)
    }
}

impl RunData {
    fn drive(&self) -> run_folder::Drive<'_> {
        match &self.run.drive {
            Driven::Spikes(t) => run_folder::Drive::Spikes(t),
            Driven::Network(n) => run_folder::Drive::Network(n),
        }
    }
}

/// The self-contained 3-D view page of `runs` side by side (the page
/// `view.html` is for one run, `cargo xtask view A B` for several), built
/// in memory: what a notebook shows.
#[pyfunction]
fn view_page(title: &str, runs: Vec<Bound<'_, RunData>>) -> PyResult<String> {
    let runs: Vec<&RunData> = runs.iter().map(|r| r.get()).collect();
    let finished: Vec<run_folder::Finished> = runs
        .iter()
        .map(|r| {
            run_folder::Finished::in_memory(
                &r.rows,
                r.model.solver().output_step,
                r.run.duration,
                &r.record,
                r.drive(),
            )
        })
        .collect();
    let views: Vec<_> = runs
        .iter()
        .zip(&finished)
        .map(|(r, f)| f.view(&r.model, &r.run.name, &r.run.outcome, r.drive().spikes()))
        .collect();
    mill_view::page(title, &views).map_err(|e| OutputError::new_err(e.to_string()))
}

/// The run options: `duration`, the lag check every 0.1 s or none, and the
/// figures' trace (for saving the run's folder).
fn options(duration: f64, lag_check: bool) -> RunOptions {
    RunOptions {
        duration,
        lag_every: lag_check.then_some(0.1),
        trace: true,
    }
}

/// The sink and progress closures a run needs.
type Sink<'a> = &'a mut (dyn FnMut(&Observation) -> ControlFlow<()> + Send);
type Progress<'a> = &'a mut (dyn FnMut(f64) + Send);

/// Runs `f` with the GIL released, giving it a sink that keeps every output
/// row and, every 0.1 s of wall time, checks for Ctrl-C and calls
/// `progress(done, total)` in simulated seconds (`total` the run's
/// `duration`); the result, the rows and the wall time. KeyboardInterrupt
/// (or the callback's exception) stops the run and is raised.
fn detached<T: Send>(
    py: Python<'_>,
    progress: Option<&Py<PyAny>>,
    duration: f64,
    f: impl FnOnce(Sink<'_>, Progress<'_>) -> Result<T, ModelError> + Send,
) -> PyResult<(T, Rows, f64)> {
    let mut rows = Rows::default();
    let mut interrupted: Option<PyErr> = None;
    let mut last_check = Instant::now();
    // The run's progress (f64 bits), written by its callback, read by the sink.
    let fraction = AtomicU64::new(0);
    let started = Instant::now();
    let outcome = py.detach(|| {
        let mut sink = |o: &Observation| {
            rows.push(o);
            if last_check.elapsed() >= Duration::from_millis(100) {
                last_check = Instant::now();
                let stop = Python::attach(|py| -> PyResult<()> {
                    py.check_signals()?;
                    if let Some(cb) = progress {
                        let f = f64::from_bits(fraction.load(Ordering::Relaxed));
                        cb.call1(py, (f * duration, duration))?;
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
        let mut prog = |f: f64| fraction.store(f.to_bits(), Ordering::Relaxed);
        f(&mut sink, &mut prog)
    });
    if let Some(e) = interrupted {
        return Err(e);
    }
    let outcome = outcome.map_err(py_err)?;
    if let Some(cb) = progress {
        cb.call1(py, (duration, duration))?;
    }
    Ok((outcome, rows, started.elapsed().as_secs_f64()))
}

/// The output rows.
#[derive(Default)]
struct Rows(Vec<Observation>);

impl Rows {
    fn push(&mut self, o: &Observation) {
        self.0.push(*o);
    }

    /// The rows as arrays, column by column.
    fn to_dict(&self, py: Python<'_>, out: &Bound<'_, PyDict>) -> PyResult<()> {
        let n = self.0.len();
        let shape = |name: &str, cols: usize, f: &dyn Fn(&Observation, &mut Vec<f64>)| {
            let mut data = Vec::with_capacity(n * cols);
            for o in &self.0 {
                f(o, &mut data);
            }
            let a = Array2::from_shape_vec((n, cols), data)
                .map_err(|e| GastricMillError::new_err(format!("{name}: {e}")))?;
            out.set_item(name, a.into_pyarray(py))
        };
        let t: Vec<f64> = self.0.iter().map(|o| o.t).collect();
        out.set_item("t", Array1::from_vec(t).into_pyarray(py))?;
        shape("theta", idx::NAMES.len(), &|o, d| d.extend(o.theta.iter()))?;
        shape("cusps", 5, &|o, d| {
            d.extend([
                o.medial.y,
                o.medial.z,
                o.lateral.x,
                o.lateral.y,
                o.lateral.z,
            ])
        })?;
        shape("length", PATH_NAMES.len(), &|o, d| {
            d.extend(o.lengths.iter())
        })?;
        shape("force", PATH_NAMES.len(), &|o, d| {
            d.extend(o.tensions.iter())
        })?;
        shape("ce_length", MUSCLES.len(), &|o, d| d.extend(o.ce))?;
        shape("activation", MUSCLES.len(), &|o, d| d.extend(o.activation))?;
        Ok(())
    }
}

/// Runs every run of a sweep file (`cargo xtask sweep`'s rows, in run
/// order) on all cores with the GIL released; with `out`, each finished row
/// is appended to that results file as the command line writes it (and
/// `resume` keeps the valid rows of an existing one). Ctrl-C stops it (runs
/// under way finish, no new one starts) and raises KeyboardInterrupt whose
/// `partial` holds the finished rows (`header`, `rows`); the file keeps them
/// too. `progress(done, total)` counts runs. With `analyse` (metric names;
/// empty: the four chewing metrics), also the indices of `cargo xtask sweep
/// analyse` (Sobol, Morris or PRCC by the design; `bootstrap` resamples for
/// the intervals) as its CSV's rows.
#[pyfunction]
#[pyo3(signature = (path, set = None, threads = None, progress = None, analyse = None, bootstrap = 1000, out = None, resume = false))]
#[allow(clippy::too_many_arguments)]
fn sweep<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    set: Option<Vec<String>>,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
    analyse: Option<Vec<String>>,
    bootstrap: usize,
    out: Option<std::path::PathBuf>,
    resume: bool,
) -> PyResult<Bound<'py, PyDict>> {
    use rayon::prelude::*;
    use std::sync::atomic::AtomicBool;
    use std::sync::mpsc::RecvTimeoutError;
    let (spec, base) = load_sweep(&path, &set.unwrap_or_default()).map_err(py_err)?;
    let plan =
        Plan::new(&path.display().to_string(), spec, base, &Limits::default()).map_err(py_err)?;
    let metrics: Option<Vec<String>> = analyse.map(|m| {
        if m.is_empty() {
            SENSITIVITY_METRICS.iter().map(|m| m.to_string()).collect()
        } else {
            m
        }
    });
    // A design or metric that cannot be analysed is refused before any run.
    for m in metrics.iter().flatten() {
        plan.analysable(&path.display().to_string(), m)
            .map_err(py_err)?;
    }
    let n = plan.runs.len();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| RunError::new_err(format!("cannot start the threads: {e}")))?;
    let mut file = out
        .as_deref()
        .map(|f| ResultsFile::open(&plan, f, (0, 1), resume, "gastric_mill.sweep (Python)"))
        .transpose()
        .map_err(folder_err)?;
    let warnings = PyList::empty(py);
    let mut rows: BTreeMap<usize, String> = BTreeMap::new();
    let pending: Vec<usize> = match &file {
        Some(f) => {
            for note in f.notes() {
                warnings.append(note)?;
            }
            rows.extend(f.done().iter().map(|(i, r)| (*i, r.clone())));
            f.pending()
        }
        None => (0..n).collect(),
    };
    let cancel = AtomicBool::new(false);
    let mut interrupted: Option<PyErr> = None;
    let mut write_error: Option<run_folder::FolderError> = None;
    let started = Instant::now();
    let joined = py.detach(|| {
        std::thread::scope(|s| {
            let (tx, rx) = std::sync::mpsc::channel::<(usize, String)>();
            let worker = s.spawn(|| {
                pool.install(|| {
                    pending.par_iter().for_each_with(tx, |tx, &i| {
                        if !cancel.load(Ordering::Relaxed) {
                            let _ = tx.send((i, plan.row(i)));
                        }
                    })
                })
            });
            // This thread keeps the rows (and appends them to the file),
            // and checks Ctrl-C and calls `progress` every 0.1 s.
            let mut last_check = Instant::now();
            loop {
                match rx.recv_timeout(Duration::from_millis(100)) {
                    Ok((i, row)) => {
                        if let Some(f) = file.as_mut()
                            && write_error.is_none()
                            && let Err(e) = f.append(&row)
                        {
                            write_error = Some(e);
                            cancel.store(true, Ordering::Relaxed);
                        }
                        rows.insert(i, row);
                    }
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => break,
                }
                if interrupted.is_some() || last_check.elapsed() < Duration::from_millis(100) {
                    continue;
                }
                last_check = Instant::now();
                let r = Python::attach(|py| -> PyResult<()> {
                    py.check_signals()?;
                    if let Some(cb) = &progress {
                        cb.call1(py, (rows.len(), n))?;
                    }
                    Ok(())
                });
                if let Err(e) = r {
                    cancel.store(true, Ordering::Relaxed);
                    interrupted = Some(e);
                }
            }
            worker.join()
        })
    });
    joined.map_err(|_| RunError::new_err("a sweep run panicked (a bug: please report it)"))?;
    if let Some(e) = write_error {
        return Err(folder_err(e));
    }
    // The file, whole or interrupted, is rewritten in run order.
    if let Some(f) = file.take() {
        f.finish().map_err(folder_err)?;
    }
    let header = plan.header();
    if let Some(e) = interrupted {
        let partial = PyDict::new(py);
        partial.set_item("header", &header)?;
        partial.set_item("rows", rows.into_values().collect::<Vec<_>>())?;
        e.value(py).setattr("partial", partial)?;
        return Err(e);
    }
    if let Some(cb) = &progress {
        cb.call1(py, (n, n))?;
    }
    let result = PyDict::new(py);
    if let Some(metrics) = metrics {
        let file = path.display().to_string();
        let lines = py
            .detach(|| -> Result<Vec<String>, ModelError> {
                let mut lines = Vec::new();
                for m in &metrics {
                    lines.extend(plan.analyse(&file, &rows, m, bootstrap)?.csv_rows());
                }
                Ok(lines)
            })
            .map_err(py_err)?;
        result.set_item(
            "indices_header",
            "metric,parameter,index,value,ci_low,ci_high",
        )?;
        result.set_item("indices", lines)?;
    }
    result.set_item("name", &plan.spec.name)?;
    result.set_item("header", header)?;
    result.set_item("rows", rows.into_values().collect::<Vec<_>>())?;
    result.set_item("warnings", warnings)?;
    result.set_item("fingerprint", &plan.fingerprint)?;
    result.set_item("wall_time_s", started.elapsed().as_secs_f64())?;
    Ok(result)
}

/// Local sensitivities at a sweep file's base point, as `cargo xtask
/// sensitivity`: for each of its parameters, central differences at
/// `p (1 +- step)` of the four chewing metrics, normalised as
/// `(dm/m)/(dp/p)`; the runs go in parallel with the GIL released.
#[pyfunction]
#[pyo3(signature = (path, set = None, step = 0.01))]
fn local_sensitivity<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    set: Option<Vec<String>>,
    step: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let (spec, base) = load_sweep(&path, &set.unwrap_or_default()).map_err(py_err)?;
    gastric_mill::sweep::check_run_cost(&spec, &base, &Limits::default()).map_err(py_err)?;
    let rows = py
        .detach(|| gastric_mill::sweep::sensitivity(&spec, &base, step))
        .map_err(py_err)?;
    let out = PyDict::new(py);
    out.set_item("metrics", SENSITIVITY_METRICS.to_vec())?;
    out.set_item(
        "parameter",
        rows.iter().map(|r| r.path.clone()).collect::<Vec<_>>(),
    )?;
    out.set_item("base", rows.iter().map(|r| r.base).collect::<Vec<_>>())?;
    out.set_item(
        "values",
        rows.into_iter().map(|r| r.values).collect::<Vec<_>>(),
    )?;
    Ok(out)
}

/// An experiment file (a fit's or an isometric experiment's) with the
/// `experiment.` overrides of `command` applied.
fn experiment_file(
    path: &Path,
    set: Option<Vec<String>>,
    command: &str,
) -> PyResult<gastric_mill::model::Source> {
    let set = Overrides::parse(&set.unwrap_or_default()).map_err(py_err)?;
    set.check_heads(command, &["experiment"]).map_err(py_err)?;
    set.apply("experiment", &read_source(path).map_err(py_err)?)
        .map_err(py_err)
}

/// Fits the muscle model to isometric gm1 tension traces, as `cargo xtask
/// fit-gm1`: `data` the folder with manifest.toml and its traces, `config`
/// the fit file (configs/fit/gm1.toml); `set` changes the experiment's
/// numbers. The report as fit.json has it, with the warnings and the
/// problems that make a fit not usable. The GIL is released; `progress` is
/// called with (start, iteration, cost); Ctrl-C stops the fit.
#[pyfunction]
#[pyo3(signature = (data, config, set = None, progress = None))]
fn fit_gm1<'py>(
    py: Python<'py>,
    data: std::path::PathBuf,
    config: std::path::PathBuf,
    set: Option<Vec<String>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let manifest = read_source(&data.join("manifest.toml")).map_err(input_err)?;
    fit_data(py, &manifest, config, set, progress, |f| {
        read_source(&data.join(f)).map(|s| (s.name, s.text))
    })
}

/// The fit of traces given in memory: a manifest text (`[units]`, one
/// `[[trace]]` per trace, as manifest.toml) and each trace's CSV text by its
/// `file` name; `name` names the data in messages. The Python layer builds
/// both from arrays.
#[pyfunction]
#[pyo3(signature = (name, manifest, files, config, set = None, progress = None))]
fn fit_gm1_traces<'py>(
    py: Python<'py>,
    name: String,
    manifest: String,
    files: BTreeMap<String, String>,
    config: std::path::PathBuf,
    set: Option<Vec<String>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let manifest = gastric_mill::model::Source {
        name: name.clone(),
        text: manifest,
    };
    fit_data(py, &manifest, config, set, progress, |f| {
        files
            .get(f)
            .map(|t| (format!("{name}: {f}"), t.clone()))
            .ok_or_else(|| ModelError::Invalid {
                file: name.clone(),
                key: "file".into(),
                value: f.into(),
                rule: "no such trace".into(),
            })
    })
}

/// Reads the traces of `manifest` through `read` and fits them.
fn fit_data<'py>(
    py: Python<'py>,
    manifest: &gastric_mill::model::Source,
    config: std::path::PathBuf,
    set: Option<Vec<String>>,
    progress: Option<Py<PyAny>>,
    read: impl Fn(&str) -> Result<(String, String), ModelError>,
) -> PyResult<Bound<'py, PyDict>> {
    use gastric_mill::fit::{FitConfig, fit_until, load_data, warnings};
    let (_, traces) = load_data(&manifest.name, &manifest.text, |f| {
        read(f).map_err(|e| ModelError::Invalid {
            file: manifest.name.clone(),
            key: "trace.file".into(),
            value: f.into(),
            rule: e.to_string(),
        })
    })
    .map_err(input_err)?;
    let cfg_src = experiment_file(&config, set, "fit_gm1")?;
    let cfg = FitConfig::parse(&cfg_src.name, &cfg_src.text).map_err(py_err)?;
    // Ctrl-C is looked for before every evaluation of the residuals (some
    // 40 ms of work here), at most every 50 ms; progress after iterations.
    let interrupted: std::sync::Mutex<Option<PyErr>> = std::sync::Mutex::new(None);
    let last_check = std::sync::Mutex::new(Instant::now());
    let stop_with = |e: PyErr| {
        if let Ok(mut slot) = interrupted.lock() {
            slot.get_or_insert(e);
        }
    };
    let stopped = || interrupted.lock().map_or(true, |slot| slot.is_some());
    let stop = || {
        if stopped() {
            return true;
        }
        let due = last_check.lock().is_ok_and(|mut t| {
            let due = t.elapsed() >= Duration::from_millis(50);
            if due {
                *t = Instant::now();
            }
            due
        });
        if due && let Err(e) = Python::attach(|py| py.check_signals()) {
            stop_with(e);
        }
        stopped()
    };
    let mut last = Instant::now();
    let report = py.detach(|| {
        fit_until(
            &traces,
            &cfg,
            |start, it, cost| {
                if let Some(cb) = &progress
                    && last.elapsed() >= Duration::from_millis(100)
                {
                    last = Instant::now();
                    if let Err(e) = Python::attach(|py| cb.call1(py, (start, it, cost))) {
                        stop_with(e);
                        return ControlFlow::Break(());
                    }
                }
                ControlFlow::Continue(())
            },
            &stop,
        )
    });
    if let Some(e) = interrupted.into_inner().ok().flatten() {
        return Err(e);
    }
    let report = report.map_err(py_err)?;
    let out = PyDict::new(py);
    out.set_item(
        "report_json",
        serde_json::to_string(&report).map_err(|e| GastricMillError::new_err(e.to_string()))?,
    )?;
    out.set_item("warnings", warnings(&report.estimates))?;
    out.set_item("problems", report.problems())?;
    Ok(out)
}

/// One isometric experiment on one muscle (a file with a `[stimulus]`, as
/// `cargo xtask isometric FILE`): the columns of its tension CSV (`t`, `n`,
/// `e`, `a`, `l_c`, `tension`) as arrays. Protocols (`[protocol]`) are
/// [`isometric_protocol`]'s.
#[pyfunction]
#[pyo3(signature = (path, set = None))]
fn isometric<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    set: Option<Vec<String>>,
) -> PyResult<Bound<'py, PyDict>> {
    use gastric_mill::isometric::{Isometric, IsometricConfig};
    let src = experiment_file(&path, set, "isometric")?;
    let doc: toml::Table =
        gastric_mill::config::parse_toml(&src.name, &src.text).map_err(py_err)?;
    if doc.contains_key("protocol") {
        return Err(ConfigError::new_err(format!(
            "{}: a protocol (`[protocol]`): run it with gastric_mill.isometric_protocol; \
             gastric_mill.isometric runs single experiments (a `[stimulus]`)",
            src.name
        )));
    }
    let cfg: IsometricConfig =
        gastric_mill::config::parse_toml(&src.name, &src.text).map_err(py_err)?;
    cfg.check_limits(
        &src.name,
        &Limits {
            names: gastric_mill::limits::Names::Python,
            ..Limits::default()
        },
    )
    .map_err(py_err)?;
    let experiment = Isometric::new(&src.name, &cfg).map_err(py_err)?;
    let mut samples = Vec::new();
    py.detach(|| experiment.run(|s| samples.push(*s)))
        .map_err(py_err)?;
    let out = PyDict::new(py);
    sample_columns(py, &out, &samples)?;
    Ok(out)
}

/// The columns of isometric rows (`t`, `n`, `e`, `a`, `l_c`, `tension`) as
/// arrays in `out`.
fn sample_columns(
    py: Python<'_>,
    out: &Bound<'_, PyDict>,
    samples: &[gastric_mill::isometric::IsometricSample],
) -> PyResult<()> {
    use gastric_mill::isometric::IsometricSample;
    let mut cols: [Vec<f64>; 6] = Default::default();
    for s in samples {
        for (c, v) in cols.iter_mut().zip(s.values()) {
            c.push(v);
        }
    }
    for (name, c) in IsometricSample::COLUMNS.iter().zip(cols) {
        out.set_item(*name, Array1::from_vec(c).into_pyarray(py))?;
    }
    Ok(())
}

/// A protocol of isometric runs (a file with a `[protocol]`, as `cargo
/// xtask isometric FILE`: repeated trains, a burst grid or a replayed spike
/// train, once per model variant), in parallel with the GIL released; one
/// dict per run: its variant, label, stimulus numbers, the peak of each
/// train, and its rows as arrays.
#[pyfunction]
#[pyo3(signature = (path, set = None))]
fn isometric_protocol<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    set: Option<Vec<String>>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    use gastric_mill::protocol::{Protocol, ProtocolConfig, check_protocol_size, run_protocol};
    let src = experiment_file(&path, set, "isometric_protocol")?;
    let cfg: ProtocolConfig =
        gastric_mill::config::parse_toml(&src.name, &src.text).map_err(py_err)?;
    let spikes = match &cfg.protocol {
        Protocol::Replay { file, .. } => Some(
            read_source(&path.parent().unwrap_or(Path::new("")).join(file))
                .map_err(input_err)?
                .text,
        ),
        _ => None,
    };
    gastric_mill::protocol::check_protocol_rig(&src.name, &cfg, &Limits::default())
        .map_err(py_err)?;
    check_protocol_size(&src.name, &cfg, spikes.as_deref()).map_err(py_err)?;
    let runs = py
        .detach(|| run_protocol(&src.name, &cfg, spikes.as_deref(), |_, _| {}))
        .map_err(py_err)?;
    let mut out = Vec::with_capacity(runs.len());
    for r in runs {
        let d = PyDict::new(py);
        d.set_item("variant", &r.variant)?;
        d.set_item("label", &r.label)?;
        d.set_item("frequency_hz", r.frequency_hz)?;
        d.set_item("interval_s", r.interval)?;
        d.set_item("spikes", r.spikes)?;
        d.set_item("passive_mN", r.passive)?;
        d.set_item("last_over_first", r.last_over_first())?;
        d.set_item(
            "onsets_s",
            Array1::from_vec(r.onsets.clone()).into_pyarray(py),
        )?;
        d.set_item(
            "peaks_mN",
            Array1::from_vec(r.peaks.clone()).into_pyarray(py),
        )?;
        d.set_item(
            "active_mN",
            Array1::from_vec(r.active_peaks()).into_pyarray(py),
        )?;
        sample_columns(py, &d, &r.samples)?;
        out.push(d);
    }
    Ok(out)
}

/// The extension module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyModel>()?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(view_page, m)?)?;
    m.add_function(wrap_pyfunction!(default_limits, m)?)?;
    m.add_function(wrap_pyfunction!(local_sensitivity, m)?)?;
    m.add_function(wrap_pyfunction!(fit_gm1, m)?)?;
    m.add_function(wrap_pyfunction!(fit_gm1_traces, m)?)?;
    m.add_function(wrap_pyfunction!(isometric, m)?)?;
    m.add_function(wrap_pyfunction!(isometric_protocol, m)?)?;
    let py = m.py();
    m.add("GastricMillError", py.get_type::<GastricMillError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("LimitError", py.get_type::<LimitError>())?;
    m.add("RunError", py.get_type::<RunError>())?;
    m.add("OutputError", py.get_type::<OutputError>())?;
    m.add_class::<RunData>()?;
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
