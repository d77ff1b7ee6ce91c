//! The extension module (feature `python`).

use gastric_mill::activation::{SpikeTable, spikes::SpikeTrain};
use gastric_mill::closed_loop::{LoopSystem, NetTrace, load_network, run_loop_multirate};
use gastric_mill::config::check_name;
use gastric_mill::geometry::{load_model, read_source, shipped_network_file, shipped_pattern};
use gastric_mill::input::{SpikeInput, from_pattern, from_spike_csv, from_stimulation, from_table};
use gastric_mill::limits::Limits;
use gastric_mill::model::{IntegratorKind, MUSCLES, MillModel, Observation, fnv1a};
use gastric_mill::ossicle_kin::{PATH_NAMES, math::idx};
use gastric_mill::overrides::Overrides;
use gastric_mill::pattern::drives;
use gastric_mill::run_config::RunConfig;
use gastric_mill::simulate::{RunOptions, RunOutcome, RunRecord, run_stimulated};
use gastric_mill::stimulus::Stimulation;
use gastric_mill::sweep::{Plan, SENSITIVITY_METRICS, load_sweep};
use gastric_mill::{FitError, ModelError, PlotError, SimError, SweepError};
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

mod experiments;
mod infer;
mod runs;
mod sweeps;

use experiments::*;
use infer::*;
use runs::*;
use sweeps::*;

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

/// The overrides of a `set=` argument: a dict `{"muscles.gm1.v0": 5.06}`
/// whose values cross typed (numbers, bools, str, lists of them), or
/// `PATH=VALUE` texts as on the command line (one str or a list).
pub(super) fn overrides(set: Option<&Bound<'_, PyAny>>) -> PyResult<Overrides> {
    let Some(set) = set.filter(|s| !s.is_none()) else {
        return Ok(Overrides::default());
    };
    if let Ok(d) = set.cast::<PyDict>() {
        let mut list = Vec::new();
        for (k, v) in d.iter() {
            let path: String = k.extract()?;
            let value = toml_value(&path, &v)?;
            list.push(
                gastric_mill::overrides::Override::value("set", &path, value).map_err(py_err)?,
            );
        }
        return Overrides::new(list).map_err(py_err);
    }
    let texts: Vec<String> = match set.extract::<String>() {
        Ok(one) => vec![one],
        Err(_) => set.extract().map_err(|_| {
            ConfigError::new_err(
                "set: expected a dict {path: value} or PATH=VALUE texts (a str or a list of str)",
            )
        })?,
    };
    Overrides::parse(&texts).map_err(py_err)
}

/// A Python value of a `set=` dict as the config value it sets.
fn toml_value(path: &str, v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    use pyo3::types::{PyBool, PyFloat, PyString};
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if let Ok(i) = v.extract::<i64>() {
        return Ok(toml::Value::Integer(i));
    }
    if let Ok(x) = v.extract::<f64>() {
        return Ok(toml::Value::Float(x));
    }
    // A list or tuple only: a dict or bytes iterate too, as keys or bytes.
    if v.is_instance_of::<pyo3::types::PyList>() || v.is_instance_of::<pyo3::types::PyTuple>() {
        return v
            .try_iter()?
            .map(|x| toml_value(path, &x?))
            .collect::<PyResult<Vec<_>>>()
            .map(toml::Value::Array);
    }
    Err(ConfigError::new_err(format!(
        "set: {path} = {v}: expected a number, a string, a bool or a list"
    )))
}

/// A record or report as Python objects (dicts, lists, floats, ints, str,
/// None): the data run.json and fit.json hold, in serde's JSON data model
/// (a pair a list, a NaN None, keys sorted), and no JSON text crosses.
fn to_py<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let value = serde_json::to_value(v).map_err(|e| GastricMillError::new_err(e.to_string()))?;
    json_to_py(py, &value)
}

fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let list = PyList::empty(py);
            for x in a {
                list.append(json_to_py(py, x)?)?;
            }
            list.into_any()
        }
        Value::Object(m) => {
            let dict = PyDict::new(py);
            for (k, x) in m {
                dict.set_item(k, json_to_py(py, x)?)?;
            }
            dict.into_any()
        }
    })
}

/// The kind of a library error, which picks its Python exception class.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// A config, a file or a value refused: ConfigError.
    Config,
    /// A motor input refused: InputError.
    Input,
    /// A run or a fit that failed or was stopped: RunError.
    Run,
    /// Work refused before it started: LimitError.
    Limit,
}

/// The errors the bindings turn into Python exceptions, each by its kind.
trait Classify: std::fmt::Display {
    fn kind(&self) -> Kind;
}

impl Classify for ModelError {
    fn kind(&self) -> Kind {
        match self {
            Self::Limit { .. } => Kind::Limit,
            Self::Activation { .. } => Kind::Input,
            Self::Integrator { .. } => Kind::Run,
            // A file that cannot be read: a config unless the caller says it
            // is a motor input (input_err).
            Self::Parse { .. }
            | Self::Read { .. }
            | Self::Table(_)
            | Self::Invalid { .. }
            | Self::Muscle { .. }
            | Self::Geometry { .. } => Kind::Config,
        }
    }
}

impl Classify for SimError {
    fn kind(&self) -> Kind {
        match self {
            Self::Model(e) => e.kind(),
            Self::Input { .. } | Self::Spikes(_) => Kind::Input,
            Self::Grid { .. } => Kind::Run,
            Self::Network { .. } | Self::Folder { .. } => Kind::Config,
        }
    }
}

impl Classify for FitError {
    fn kind(&self) -> Kind {
        match self {
            Self::Model(e) => e.kind(),
            Self::Sim(e) => e.kind(),
            Self::Stopped { .. } | Self::Solver(_) => Kind::Run,
        }
    }
}

impl Classify for SweepError {
    fn kind(&self) -> Kind {
        match self {
            Self::Model(e) => e.kind(),
            Self::Sim(e) => e.kind(),
            Self::Spec { .. } | Self::Sensitivity { .. } | Self::Analysis { .. } => Kind::Config,
        }
    }
}

impl Classify for PlotError {
    fn kind(&self) -> Kind {
        Kind::Config
    }
}

/// The Python exception of a library error: same message, class by kind.
fn py_err(e: impl Classify) -> PyErr {
    let msg = e.to_string();
    match e.kind() {
        Kind::Limit => LimitError::new_err(msg),
        Kind::Input => InputError::new_err(msg),
        Kind::Run => RunError::new_err(msg),
        Kind::Config => ConfigError::new_err(msg),
    }
}

/// The Python exception of an error in a motor input (its file, its spike
/// times, its neuron names): InputError, or LimitError for work refused.
fn input_err(e: impl Classify) -> PyErr {
    match e.kind() {
        Kind::Limit | Kind::Run => py_err(e),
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

/// The extension module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyModel>()?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(view_page, m)?)?;
    m.add_function(wrap_pyfunction!(default_limits, m)?)?;
    m.add_function(wrap_pyfunction!(local_sensitivity, m)?)?;
    m.add_function(wrap_pyfunction!(infer_file, m)?)?;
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
