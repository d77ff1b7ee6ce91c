//! Sweeps (with their resumable results file) and local sensitivities.

use super::*;
use gastric_mill::sweep::{Column, Columns};

/// Typed columns as a dict of NumPy arrays in header order: bools as
/// `bool`, numbers and counts as `float64` with NaN where a run has none
/// (the run index, never absent, as `int64`), text as a list of str.
fn columns_to_py<'py>(py: Python<'py>, c: &Columns) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    for (name, col) in c.names.iter().zip(&c.columns) {
        match col {
            Column::Bool(v) => out.set_item(name, Array1::from_vec(v.clone()).into_pyarray(py))?,
            Column::Index(v) => out.set_item(
                name,
                Array1::from_iter(v.iter().map(|&i| i as i64)).into_pyarray(py),
            )?,
            Column::Count(v) => out.set_item(
                name,
                Array1::from_iter(v.iter().map(|x| x.map_or(f64::NAN, |n| n as f64)))
                    .into_pyarray(py),
            )?,
            Column::Number(v) => out.set_item(
                name,
                Array1::from_iter(v.iter().map(|x| x.unwrap_or(f64::NAN))).into_pyarray(py),
            )?,
            Column::Text(v) => out.set_item(name, PyList::new(py, v)?)?,
        }
    }
    Ok(out)
}

/// Runs every run of a sweep file (`cargo xtask sweep`'s rows, in run
/// order) on all cores with the GIL released; with `out`, each finished row
/// is appended to that results file as the command line writes it (and
/// `resume` keeps the valid rows of an existing one). Ctrl-C stops it (runs
/// under way finish, no new one starts) and raises KeyboardInterrupt whose
/// `partial` holds the finished rows (typed columns); the file keeps them
/// too. `progress(done, total)` counts runs. With `analyse` (metric names;
/// empty: the four chewing metrics), also the indices of `cargo xtask sweep
/// analyse` (Sobol, Morris or PRCC by the design; `bootstrap` resamples for
/// the intervals) as its CSV's rows.
#[pyfunction]
#[pyo3(signature = (path, set = None, threads = None, progress = None, analyse = None, bootstrap = 1000, out = None, resume = false))]
#[allow(clippy::too_many_arguments)]
pub(super) fn sweep<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    set: Option<Bound<'py, PyAny>>,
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
    let (spec, base) = load_sweep(&path, &overrides(set.as_ref())?).map_err(py_err)?;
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
    // RK4 sweeps run their runs in SIMD lanes, rows identical (docs/sweep.md).
    let lanes = plan.lanes_pay();
    let mut interrupted: Option<PyErr> = None;
    let mut write_error: Option<run_folder::FolderError> = None;
    let started = Instant::now();
    let joined = py.detach(|| {
        std::thread::scope(|s| {
            let (tx, rx) = std::sync::mpsc::channel::<(usize, String)>();
            let worker = s.spawn(|| {
                pool.install(|| {
                    let group = gastric_mill::sweep::LANES;
                    pending.par_chunks(group).for_each_with(tx, |tx, runs| {
                        if !cancel.load(Ordering::Relaxed) {
                            for (i, row) in runs.iter().zip(plan.rows(runs, lanes)) {
                                let _ = tx.send((*i, row));
                            }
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
    let columns = plan.columns(rows.values().map(String::as_str));
    if let Some(e) = interrupted {
        e.value(py)
            .setattr("partial", columns_to_py(py, &columns)?)?;
        return Err(e);
    }
    if let Some(cb) = &progress {
        cb.call1(py, (n, n))?;
    }
    let result = PyDict::new(py);
    if let Some(metrics) = metrics {
        let file = path.display().to_string();
        let analyses = py
            .detach(|| -> Result<Vec<_>, SweepError> {
                metrics
                    .iter()
                    .map(|m| plan.analyse(&file, &rows, m, bootstrap))
                    .collect()
            })
            .map_err(py_err)?;
        let indices = gastric_mill::sweep::index_columns(&analyses);
        result.set_item("indices", columns_to_py(py, &indices)?)?;
    }
    result.set_item("name", &plan.spec.name)?;
    result.set_item("columns", columns_to_py(py, &columns)?)?;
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
pub(super) fn local_sensitivity<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    set: Option<Bound<'py, PyAny>>,
    step: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let (spec, base) = load_sweep(&path, &overrides(set.as_ref())?).map_err(py_err)?;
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
