//! The gm1 fit and the isometric experiments and protocols.

use super::*;

/// An experiment file (a fit's or an isometric experiment's) with the
/// `experiment.` overrides of `command` applied.
pub(super) fn experiment_file(
    path: &Path,
    set: Option<&Bound<'_, PyAny>>,
    command: &str,
) -> PyResult<gastric_mill::model::Source> {
    let set = overrides(set)?;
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
pub(super) fn fit_gm1<'py>(
    py: Python<'py>,
    data: std::path::PathBuf,
    config: std::path::PathBuf,
    set: Option<Bound<'py, PyAny>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (_, traces) = gastric_mill::fit::read_data(&data).map_err(input_err)?;
    fit_data(py, &traces, config, set, progress)
}

/// The fit of traces given as arrays (s, mN, mm): one dict per trace with
/// `name`, `t`, `tension`, `muscle_length`, `frequency_hz`, `train_start`,
/// `train_stop`, `trains` and `train_period` (the Python layer checks the
/// keys and fills the defaults); `source` names them in messages. The
/// samples cross as numbers: no manifest or CSV text is written.
#[pyfunction]
#[pyo3(signature = (source, traces, config, set = None, progress = None))]
pub(super) fn fit_gm1_traces<'py>(
    py: Python<'py>,
    source: String,
    traces: Vec<Bound<'py, PyDict>>,
    config: std::path::PathBuf,
    set: Option<Bound<'py, PyAny>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let given = traces
        .iter()
        .map(|d| {
            let get = |k: &str| {
                d.get_item(k)?
                    .ok_or_else(|| InputError::new_err(format!("{source}: a trace without `{k}`")))
            };
            Ok(gastric_mill::fit::SampledTrace {
                name: get("name")?.extract()?,
                t: get("t")?.extract()?,
                tension: get("tension")?.extract()?,
                entry: gastric_mill::fit::TraceEntry {
                    file: String::new(),
                    muscle_length: get("muscle_length")?.extract()?,
                    frequency_hz: get("frequency_hz")?.extract()?,
                    train_start: get("train_start")?.extract()?,
                    train_stop: get("train_stop")?.extract()?,
                    trains: get("trains")?.extract()?,
                    train_period: get("train_period")?.extract()?,
                },
            })
        })
        .collect::<PyResult<Vec<_>>>()?;
    let traces = gastric_mill::fit::traces_from_samples(&source, given).map_err(input_err)?;
    fit_data(py, &traces, config, set, progress)
}

/// Fits `traces` under the fit file `config` (with `set`).
pub(super) fn fit_data<'py>(
    py: Python<'py>,
    traces: &[gastric_mill::fit::Trace],
    config: std::path::PathBuf,
    set: Option<Bound<'py, PyAny>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    use gastric_mill::fit::{FitConfig, fit_until, warnings};
    let cfg_src = experiment_file(&config, set.as_ref(), "fit_gm1")?;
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
            traces,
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
    out.set_item("report", to_py(py, &report)?)?;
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
pub(super) fn isometric<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    set: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    use gastric_mill::isometric::{Isometric, IsometricConfig};
    let src = experiment_file(&path, set.as_ref(), "isometric")?;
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
pub(super) fn sample_columns(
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
pub(super) fn isometric_protocol<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    set: Option<Bound<'py, PyAny>>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    use gastric_mill::protocol::{Protocol, ProtocolConfig, check_protocol_size, run_protocol};
    let src = experiment_file(&path, set.as_ref(), "isometric_protocol")?;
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
