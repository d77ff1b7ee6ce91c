//! `Model` and its runs (a pattern, a spike CSV or table, the network),
//! `RunData` (what saving a run needs), the view page in memory, and the
//! GIL-free run loop with Ctrl-C and progress.

use super::*;

/// The gastric mill model: the shipped one, or a model file with its
/// geometry and muscles, with overrides by the sweeps' config paths.
#[pyclass(name = "Model", module = "gastric_mill._core", frozen)]
pub(super) struct PyModel {
    pub(super) model: MillModel,
    /// The settings its runs take from its file.
    pub(super) cfg: RunConfig,
    pub(super) overrides: Vec<String>,
}

#[pymethods]
impl PyModel {
    /// `Model(path=None, set=None)`: `set` a dict `{path: value}` or
    /// `PATH=VALUE` texts.
    #[new]
    #[pyo3(signature = (path = None, set = None))]
    pub(super) fn new(
        path: Option<std::path::PathBuf>,
        set: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let overrides = overrides(set)?;
        let texts = overrides.texts();
        overrides
            .check_heads("Model", &["model", "geometry", "muscles"])
            .map_err(py_err)?;
        let (model, cfg) = load_model(path.as_deref(), &overrides).map_err(py_err)?;
        Ok(Self {
            model,
            cfg,
            overrides: texts,
        })
    }

    /// FNV-1a hash of the model's files (with overrides), as in run.json.
    #[getter]
    pub(super) fn hash(&self) -> String {
        format!("{:016x}", self.model.hash())
    }

    /// The muscles, in the order of the per-muscle arrays.
    #[getter]
    pub(super) fn muscles(&self) -> Vec<&'static str> {
        MUSCLES.to_vec()
    }

    /// The overrides this model was made with.
    #[getter]
    pub(super) fn overrides(&self) -> Vec<String> {
        self.overrides.clone()
    }

    /// Runs a burst pattern: a preset name (`spontaneous`, `proctolin`) or a
    /// pattern TOML file; `set` overrides its numbers (`pattern.period=9`).
    #[pyo3(signature = (pattern, duration = None, integrator = None, lag_check = true, set = None, progress = None, settings = None, stimulate = None))]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn run_pattern<'py>(
        &self,
        py: Python<'py>,
        pattern: &str,
        duration: Option<f64>,
        integrator: Option<&str>,
        lag_check: bool,
        set: Option<Bound<'py, PyAny>>,
        progress: Option<Py<PyAny>>,
        settings: Option<BTreeMap<String, f64>>,
        stimulate: Option<Vec<StimulusArg>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let settings = Settings::from_py(settings)?;
        let set = overrides(set.as_ref())?;
        let texts = set.texts();
        set.check_heads("run_pattern", &["pattern"])
            .map_err(py_err)?;
        let src = match shipped_pattern(pattern) {
            Some(s) if !Path::new(pattern).exists() => s,
            _ => read_source(Path::new(pattern)).map_err(input_err)?,
        };
        let src = set.apply("pattern", &src).map_err(py_err)?;
        let input =
            from_pattern(&src, duration, &settings.limits, "duration=").map_err(input_err)?;
        let input = stimulated(input, stimulate, &settings.limits)?;
        self.simulate(py, input, texts, integrator, lag_check, progress, &settings)
    }

    /// Runs a spike CSV (columns `neuron`, `time_s`, optional `cell`).
    #[pyo3(signature = (path, duration = None, integrator = None, lag_check = true, progress = None, settings = None, stimulate = None))]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn run_spike_csv<'py>(
        &self,
        py: Python<'py>,
        path: std::path::PathBuf,
        duration: Option<f64>,
        integrator: Option<&str>,
        lag_check: bool,
        progress: Option<Py<PyAny>>,
        settings: Option<BTreeMap<String, f64>>,
        stimulate: Option<Vec<StimulusArg>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let settings = Settings::from_py(settings)?;
        let src = read_source(&path).map_err(input_err)?;
        let stem = path
            .file_stem()
            .map_or("spikes".into(), |s| s.to_string_lossy().into_owned());
        let input = from_spike_csv(&src, &stem, duration, &settings.limits, "duration=")
            .map_err(input_err)?;
        let input = stimulated(input, stimulate, &settings.limits)?;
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
    #[pyo3(signature = (spikes, name = "spikes", duration = None, integrator = None, lag_check = true, progress = None, settings = None, source = "the spike table", stimulate = None))]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn run_spike_table<'py>(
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
        stimulate: Option<Vec<StimulusArg>>,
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
        let input = stimulated(input, stimulate, &settings.limits)?;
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

    /// Runs muscles stimulated directly, alone, from rest with no motor
    /// neuron active (the seed's wire electrode): until 2 s after the last
    /// train unless `duration` is given.
    #[pyo3(signature = (stimulate, duration = None, integrator = None, lag_check = true, progress = None, settings = None))]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn run_stimulation<'py>(
        &self,
        py: Python<'py>,
        stimulate: Vec<StimulusArg>,
        duration: Option<f64>,
        integrator: Option<&str>,
        lag_check: bool,
        progress: Option<Py<PyAny>>,
        settings: Option<BTreeMap<String, f64>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let settings = Settings::from_py(settings)?;
        let s = stimulation(stimulate, duration)?;
        let input = from_stimulation(s, "stimulate=", duration, &settings.limits, "duration=")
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

    /// Each muscle stimulated alone from rest with one train (Hz, s), runs
    /// of `duration` s (default: 2 s after the train): per muscle a dict of
    /// its role, whether the teeth moved as it says, and each cusp's peak
    /// displacement from an unstimulated run (mm) and its time (s).
    #[pyo3(signature = (frequency_hz = 20.0, start = 0.0, stop = 1.0, duration = None))]
    pub(super) fn muscle_actions<'py>(
        &self,
        py: Python<'py>,
        frequency_hz: f64,
        start: f64,
        stop: f64,
        duration: Option<f64>,
    ) -> PyResult<Bound<'py, PyList>> {
        let train = gastric_mill::stimulus::Stimulus::single(frequency_hz, start, stop);
        train.check("muscle_actions", "train").map_err(input_err)?;
        let duration = duration.unwrap_or(train.end() + 2.0);
        Limits::default()
            .check_duration(duration, "duration=")
            .map_err(py_err)?;
        let (model, cfg) = (&self.model, &self.cfg);
        let acts = py
            .detach(|| {
                gastric_mill::actions::muscle_actions(model, cfg, &train, duration, |_, _| {})
            })
            .map_err(py_err)?;
        let out = PyList::empty(py);
        for a in &acts {
            let row = PyDict::new(py);
            let [muscle, role, as_role, numbers @ ..] = gastric_mill::actions::COLUMNS;
            row.set_item(muscle, a.muscle)?;
            row.set_item(role, a.role.name())?;
            row.set_item(as_role, a.agrees())?;
            for (c, v) in numbers.iter().zip(a.numbers()) {
                row.set_item(c, v)?;
            }
            row.set_item("divergence", a.divergence.as_deref())?;
            out.append(row)?;
        }
        Ok(out)
    }

    /// Runs the mill driven by the network model of the gastric circuit
    /// (`network`: a network TOML, default the shipped
    /// configs/network/gastric.toml), open loop (the isolated ganglion) or
    /// closed (sensory feedback on), with a network modulator preset; 60 s by
    /// default. Returns the run and the network's rates.
    #[pyo3(signature = (network = None, closed = true, modulator = None, duration = None, integrator = None, lag_check = true, progress = None, settings = None))]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn run_network<'py>(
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
        let cfg = self.prepared(integrator, duration, &settings)?;
        let model = &self.model;
        let suffix = modulator.map_or(String::new(), |m| format!("-{m}"));
        let which = if closed { "closed" } else { "open" };
        // With the figure trace: the network's rates are kept at its points.
        let opts = options(duration, lag_check);
        let ((outcome, trace), rows, wall) =
            detached(py, progress.as_ref(), duration, |sink, prog| {
                run_loop_multirate(model, &cfg, &net, closed, &opts, sink, prog)
            })?;
        self.results(
            py,
            cfg,
            Run {
                name: format!("{stem}{suffix}-{which}"),
                source_name: format!("{} ({which} loop)", src.name),
                hash: fnv1a(&[&src.text, &duration.to_string(), &suffix, which]),
                duration,
                outcome,
                drive: Driven::Network(Box::new(trace)),
                overrides: Vec::new(),
                stimulation: Stimulation::default(),
            },
            rows,
            wall,
        )
    }
}

impl PyModel {
    /// The model's run settings with the chosen integrator and the step
    /// budget, and the run's cost checked against the limits.
    pub(super) fn prepared(
        &self,
        integrator: Option<&str>,
        duration: f64,
        settings: &Settings,
    ) -> PyResult<RunConfig> {
        let mut solver = self.cfg.solver;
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
            solver.integrator = IntegratorKind::from_name(i).ok_or_else(|| {
                let names: Vec<String> = IntegratorKind::NAMES
                    .iter()
                    .map(|n| format!("{n:?}"))
                    .collect();
                ConfigError::new_err(format!("integrator={i:?}: expected {}", names.join(", ")))
            })?;
        }
        if let Some(refused) = solver.ignored_setting(
            settings.dt.map(|_| "dt="),
            settings.rtol.map(|_| "rtol="),
            settings.atol.map(|_| "atol="),
        ) {
            return Err(ConfigError::new_err(refused));
        }
        let limits = settings.limits;
        let cfg = self
            .cfg
            .clone()
            .with_solver(solver)
            .with_step_budget(limits.max_steps);
        limits
            .check_run(&self.model, &cfg.solver, duration, true)
            .map_err(py_err)?;
        Ok(cfg)
    }

    /// One run of a spike input with the GIL released.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn simulate<'py>(
        &self,
        py: Python<'py>,
        input: SpikeInput,
        overrides: Vec<String>,
        integrator: Option<&str>,
        lag_check: bool,
        progress: Option<Py<PyAny>>,
        settings: &Settings,
    ) -> PyResult<Bound<'py, PyDict>> {
        let cfg = self.prepared(integrator, input.duration, settings)?;
        let model = &self.model;
        let drive =
            drives(&input.table, model.drive_params(), &input.source_name).map_err(input_err)?;
        let stimuli = input
            .stimulation
            .drives(&input.source_name, model.drive_params())
            .map_err(input_err)?;
        let opts = options(input.duration, lag_check);
        let (outcome, rows, wall) =
            detached(py, progress.as_ref(), input.duration, |sink, prog| {
                run_stimulated(
                    model,
                    &cfg,
                    &drive,
                    stimuli.as_ref(),
                    input.cycles.clone(),
                    &opts,
                    sink,
                    prog,
                )
            })?;
        self.results(
            py,
            cfg,
            Run {
                name: input.name,
                source_name: input.source_name,
                hash: input.hash,
                duration: input.duration,
                outcome,
                drive: Driven::Spikes(input.table),
                overrides,
                stimulation: input.stimulation,
            },
            rows,
            wall,
        )
    }

    /// The arrays and the record of a finished run, as a dict; `data`
    /// keeps what saving its folder needs.
    pub(super) fn results<'py>(
        &self,
        py: Python<'py>,
        cfg: RunConfig,
        mut run: Run,
        rows: Rows,
        wall: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let model = self.model.clone();
        let mut record = RunRecord::new(
            &model,
            &cfg,
            &run.source_name,
            run.hash,
            run.duration,
            &run.outcome,
            wall,
        );
        record.overrides = self.overrides.clone();
        record.overrides.append(&mut run.overrides);
        record.stimulate = run.stimulation.clone();
        let out = PyDict::new(py);
        out.set_item("name", &run.name)?;
        out.set_item("record", to_py(py, &record)?)?;
        let warning = record
            .stiffness
            .as_ref()
            .and_then(|s| s.warning(&run.name, "integrator=\"rosenbrock\"", "dt="));
        out.set_item("stability_warning", warning)?;
        rows.to_dict(py, &out)?;
        out.set_item(
            "data",
            RunData {
                model,
                cfg,
                record,
                run,
                rows: rows.0,
            },
        )?;
        Ok(out)
    }
}

/// A finished run before it becomes a dict.
pub(super) struct Run {
    pub(super) name: String,
    pub(super) source_name: String,
    pub(super) hash: u64,
    pub(super) duration: f64,
    pub(super) outcome: RunOutcome,
    pub(super) drive: Driven,
    /// The input's overrides (a pattern's `set`), recorded after the model's.
    pub(super) overrides: Vec<String>,
    /// The muscles stimulated directly.
    pub(super) stimulation: Stimulation,
}

/// One muscle's stimulus as Python gives it: muscle, frequency (Hz), start
/// and stop (s; both `None`: the whole run), trains and their period (s).
pub(super) type StimulusArg = (String, f64, Option<f64>, Option<f64>, usize, f64);

/// The stimulation of `given` (`until`: the run's end, for trains over the
/// whole run), checked, named `stimulate=` in errors.
fn stimulation(given: Vec<StimulusArg>, until: Option<f64>) -> PyResult<Stimulation> {
    let origin = "stimulate=";
    let mut all = Stimulation::default();
    for (muscle, frequency_hz, start, stop, trains, period) in given {
        let (start, stop) = match (start, stop, until) {
            (Some(a), Some(b), _) => (a, b),
            (None, None, Some(end)) => (0.0, end),
            _ => {
                return Err(InputError::new_err(format!(
                    "{origin} {muscle}: give both start and stop (s), or neither for a train over \
                     the whole run, which needs the run's duration"
                )));
            }
        };
        let one = Stimulation(BTreeMap::from([(
            muscle,
            gastric_mill::stimulus::Stimulus {
                frequency_hz,
                start,
                stop,
                trains,
                period,
            },
        )]));
        one.validate(origin).map_err(input_err)?;
        all.merge(one, origin).map_err(input_err)?;
    }
    Ok(all)
}

/// `input` with the muscles of `stimulate` stimulated as well.
fn stimulated(
    input: SpikeInput,
    stimulate: Option<Vec<StimulusArg>>,
    limits: &Limits,
) -> PyResult<SpikeInput> {
    let Some(given) = stimulate else {
        return Ok(input);
    };
    let extra = stimulation(given, Some(input.duration))?;
    input
        .stimulated(extra, "stimulate=", limits)
        .map_err(input_err)
}

/// What drove a run.
pub(super) enum Driven {
    Spikes(SpikeTable),
    Network(Box<NetTrace>),
}

/// A run as saving its folder needs it: the model it ran on, its record,
/// outcome (with the figures' trace), every output row and its drive.
#[pyclass(name = "RunData", module = "gastric_mill._core", frozen)]
pub(super) struct RunData {
    pub(super) model: MillModel,
    pub(super) cfg: RunConfig,
    pub(super) record: RunRecord,
    pub(super) run: Run,
    pub(super) rows: Vec<Observation>,
}

#[pymethods]
impl RunData {
    /// The spike trains that drove the run, by neuron type and cell
    /// (`{"GM": {"1": times}}`, s); empty for a network-driven run.
    pub(super) fn spikes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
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
    pub(super) fn rates<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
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
    pub(super) fn save(
        &self,
        py: Python<'_>,
        out: std::path::PathBuf,
    ) -> PyResult<(std::path::PathBuf, Vec<String>)> {
        check_name("the run", "folder name", &self.run.name).map_err(py_err)?;
        py.detach(|| {
            let mut w = run_folder::RunWriter::create(
                &out.join(&self.run.name),
                "Python gastric_mill (Run.save)",
                self.cfg.solver.output_step,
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
                &self.cfg,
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
    pub(super) fn drive(&self) -> run_folder::Drive<'_> {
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
pub(super) fn view_page(title: &str, runs: Vec<Bound<'_, RunData>>) -> PyResult<String> {
    let runs: Vec<&RunData> = runs.iter().map(|r| r.get()).collect();
    let finished: Vec<run_folder::Finished> = runs
        .iter()
        .map(|r| {
            run_folder::Finished::in_memory(
                &r.rows,
                r.cfg.solver.output_step,
                r.run.duration,
                &r.record,
                r.drive(),
            )
        })
        .collect();
    let views: Vec<_> = runs
        .iter()
        .zip(&finished)
        .map(|(r, f)| {
            f.view(
                &r.model,
                &r.cfg,
                &r.run.name,
                &r.run.outcome,
                r.drive().spikes(),
            )
        })
        .collect();
    mill_view::page(title, &views).map_err(|e| OutputError::new_err(e.to_string()))
}

/// The run options: `duration`, the lag check every 0.1 s or none, and the
/// figures' trace (for saving the run's folder).
pub(super) fn options(duration: f64, lag_check: bool) -> RunOptions {
    RunOptions {
        duration,
        lag_every: lag_check.then_some(0.1),
        trace: true,
    }
}

/// The sink and progress closures a run needs.
pub(super) type Sink<'a> = &'a mut (dyn FnMut(&Observation) -> ControlFlow<()> + Send);

pub(super) type Progress<'a> = &'a mut (dyn FnMut(f64) + Send);

/// Runs `f` with the GIL released, giving it a sink that keeps every output
/// row and, every 0.1 s of wall time, checks for Ctrl-C and calls
/// `progress(done, total)` in simulated seconds (`total` the run's
/// `duration`); the result, the rows and the wall time. KeyboardInterrupt
/// (or the callback's exception) stops the run and is raised.
pub(super) fn detached<T: Send>(
    py: Python<'_>,
    progress: Option<&Py<PyAny>>,
    duration: f64,
    f: impl FnOnce(Sink<'_>, Progress<'_>) -> Result<T, SimError> + Send,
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
pub(super) struct Rows(Vec<Observation>);

impl Rows {
    pub(super) fn push(&mut self, o: &Observation) {
        self.0.push(*o);
    }

    /// The rows as arrays, column by column.
    pub(super) fn to_dict(&self, py: Python<'_>, out: &Bound<'_, PyDict>) -> PyResult<()> {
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
