//! One point of a sweep: its configs with the point's values, its run (or
//! the paired runs), and its row of metrics.

use super::*;

/// `x` to 12 significant digits: grid values computed from a range print
/// as the numbers meant (0.45, not 0.45000000000000007).
pub(super) fn round12(x: f64) -> f64 {
    format!("{x:.11e}").parse().unwrap_or(x)
}

/// Where a run's observations go besides the analysis (a per-run trajectory).
pub type Sink<'a> = Option<&'a mut dyn FnMut(&Observation) -> ControlFlow<()>>;

/// Runs one point of a sweep and formats its CSV row (no newline).
pub fn run_point(spec: &SweepSpec, base: &BaseConfigs, index: usize, values: &[f64]) -> String {
    run_point_with(spec, base, index, values, None)
}

/// [`run_point`], with every observation of the run also given to `sink`
/// (a per-run trajectory; `Break` stops the run, e.g. on a write error).
pub fn run_point_with(
    spec: &SweepSpec,
    base: &BaseConfigs,
    index: usize,
    values: &[f64],
    sink: Sink<'_>,
) -> String {
    let cols = match &base.input {
        InputConfig::Paired(first, second) => paired_columns(spec, base, values, [first, second]),
        _ => outcome_columns(&simulate_point(spec, base, values, sink)),
    };
    format_row(index, values, cols)
}

/// A results row: the run's index, its values and its columns.
fn format_row(index: usize, values: &[f64], cols: Vec<String>) -> String {
    let mut row = format!("{index}");
    for v in values {
        row.push_str(&format!(",{v:?}"));
    }
    for c in cols {
        row.push(',');
        row.push_str(&c.replace([',', '\n', '\r'], ";"));
    }
    row
}

/// How many runs share SIMD lanes ([`simulate_points`]): mill-sim's width.
pub use mill_sim::ensemble::LANES;

/// [`run_point`] of several points (index and values), the rows in their
/// order, identical to [`run_point`]'s: through [`simulate_points`] when
/// `lanes` (the sweep's solver allows them: [`lanes_pay`]), else one at a time.
pub fn run_points(
    spec: &SweepSpec,
    base: &BaseConfigs,
    points: &[(usize, &[f64])],
    lanes: bool,
) -> Vec<String> {
    if !lanes || !matches!(base.input, InputConfig::Pattern(_)) {
        return points
            .iter()
            .map(|(i, v)| run_point(spec, base, *i, v))
            .collect();
    }
    let values: Vec<&[f64]> = points.iter().map(|(_, v)| *v).collect();
    simulate_points(spec, base, &values, true)
        .iter()
        .zip(points)
        .map(|(out, (i, v))| format_row(*i, v, outcome_columns(out)))
        .collect()
}

/// Whether a sweep's runs go into lanes: its solver is RK4 (lanes step in
/// lockstep at one step) or the adaptive Rosenbrock method (each lane with
/// steps of its own; Dormand-Prince runs one at a time), and its input a
/// burst pattern. Decided once per sweep, from its base model. (Paired
/// runs, a robustness analysis's, measured no faster in lanes: its samples
/// differ so much in their work that a group waits a quarter of its time
/// for its slowest lane; docs/performance.md.)
pub fn lanes_pay(spec: &SweepSpec, base: &BaseConfigs) -> bool {
    matches!(base.input, InputConfig::Pattern(_))
        && base_model(spec, base).is_ok_and(|(_, cfg)| {
            matches!(
                cfg.solver.integrator,
                IntegratorKind::Rk4 | IntegratorKind::Rosenbrock
            )
        })
}

/// [`simulate_point`] of several points, the outcomes in their order and
/// each the one [`simulate_point`] gives, to the bit: groups of [`LANES`]
/// points whose runs can share SIMD lanes (each its burst pattern after its
/// values, one solver setting, models of one structure:
/// [`mill_sim::ensemble::run_lanes`]) run together when `lanes`
/// ([`lanes_pay`]); any other group, and a last incomplete one, run one at
/// a time.
pub fn simulate_points(
    spec: &SweepSpec,
    base: &BaseConfigs,
    points: &[&[f64]],
    lanes: bool,
) -> Vec<Result<RunOutcome, SweepError>> {
    let alone = |v: &&[f64]| simulate_point(spec, base, v, None);
    if !lanes {
        return points.iter().map(alone).collect();
    }
    let mut out = Vec::with_capacity(points.len());
    let mut groups = points.chunks_exact(LANES);
    for group in &mut groups {
        match in_lanes(spec, base, group) {
            Some(outs) => out.extend(outs),
            None => out.extend(group.iter().map(alone)),
        }
    }
    out.extend(groups.remainder().iter().map(alone));
    out
}

/// The runs of [`LANES`] points in lanes, or `None` when they cannot share
/// them (then [`simulate_points`] runs each alone, which also reports any
/// error in full).
pub fn in_lanes(
    spec: &SweepSpec,
    base: &BaseConfigs,
    group: &[&[f64]],
) -> Option<Vec<Result<RunOutcome, SweepError>>> {
    if group.len() != LANES || !matches!(base.input, InputConfig::Pattern(_)) {
        return None;
    }
    let mut inputs = Vec::with_capacity(LANES);
    let mut models = Vec::with_capacity(LANES);
    let mut cfgs = Vec::with_capacity(LANES);
    for v in group {
        let set = spec.overrides(v);
        inputs.push(set.apply(base.input.head(), base.input.source()).ok()?);
        let (model, cfg) = point_model(spec, base, &set).ok()?;
        models.push(model);
        cfgs.push(cfg);
    }
    run_group(spec, &models, &cfgs, &inputs)
}

/// The runs of [`LANES`] models (with their run settings), each under its
/// pattern `inputs[i]`, in lanes; `None` when they cannot share them.
/// Lanes whose pattern and drive parameters agree share one motor input.
pub(super) fn run_group(
    spec: &SweepSpec,
    models: &[MillModel],
    cfgs: &[RunConfig],
    inputs: &[Source],
) -> Option<Vec<Result<RunOutcome, SweepError>>> {
    if models.len() != LANES || cfgs.len() != LANES || inputs.len() != LANES {
        return None;
    }
    let mut motor = Vec::with_capacity(LANES);
    let mut which = Vec::with_capacity(LANES);
    let mut starts = Vec::with_capacity(LANES);
    for (k, input) in inputs.iter().enumerate() {
        let pattern: BurstPattern = parse_toml(&input.name, &input.text).ok()?;
        pattern.validate(&input.name).ok()?;
        starts.push(pattern.cycle_starts(spec.duration));
        let same = (0..k).find(|&j| {
            inputs[j].text == input.text
                && inputs[j].name == input.name
                && models[j].drive_params() == models[k].drive_params()
        });
        match same {
            Some(j) => which.push(which[j]),
            None => {
                motor.push(
                    drives(
                        &pattern.generate(spec.duration),
                        models[k].drive_params(),
                        &input.name,
                    )
                    .ok()?,
                );
                which.push(motor.len() - 1);
            }
        }
    }
    let d: [&mill_model::model::Drives; LANES] = std::array::from_fn(|i| &motor[which[i]]);
    let st: [&[f64]; LANES] = std::array::from_fn(|i| starts[i].as_slice());
    let m: [&MillModel; LANES] = std::array::from_fn(|i| &models[i]);
    let c: [&RunConfig; LANES] = std::array::from_fn(|i| &cfgs[i]);
    let outs = mill_sim::ensemble::run_four(&m, &c, &d, &st, &run_options(spec)).ok()?;
    Some(
        outs.into_iter()
            .map(|o| o.map_err(SweepError::from))
            .collect(),
    )
}

/// The [`METRICS`] columns of a run, or of a run that could not be set up:
/// complete = false, the metrics empty, the reason in the last column.
pub(super) fn outcome_columns(out: &Result<RunOutcome, SweepError>) -> Vec<String> {
    match out {
        Ok(out) => metric_columns(out),
        Err(e) => {
            let mut cols = vec![String::new(); METRICS.len()];
            cols[0] = "false".into();
            cols[METRICS.len() - 1] = e.to_string();
            cols
        }
    }
}

/// The model of one point of a sweep (`set`: its values and ties).
pub(super) fn point_model(
    spec: &SweepSpec,
    base: &BaseConfigs,
    set: &Overrides,
) -> Result<(MillModel, RunConfig), SweepError> {
    let geometry = set.apply("geometry", &base.geometry)?;
    let mut muscles = set.apply("muscles", &base.muscles)?;
    if spec.lengths_follow_paths {
        muscles = span_paths(&geometry, &muscles)?;
    }
    load_model(spec, &set.apply("model", &base.model)?, &geometry, &muscles)
}

/// `muscles` with every muscle scaled to span its path at rest in
/// `geometry` ([`SweepSpec::lengths_follow_paths`]).
pub(super) fn span_paths(geometry: &Source, muscles: &Source) -> Result<Source, SweepError> {
    let skeleton = mill_model::geometry::load_geometry(&geometry.name, &geometry.text)?;
    let rest = skeleton.lengths(skeleton.rest());
    let mut set: BTreeMap<String, muscle_hill::HillParams> =
        parse_toml(&muscles.name, &muscles.text)?;
    for (i, name) in mill_model::model::MUSCLES.iter().enumerate() {
        if let Some(p) = set.get_mut(*name) {
            *p = mill_model::scaling::scale(p, rest[i], 1.0);
        }
    }
    let text = toml::to_string(&set).map_err(|e| invalid(&muscles.name, "", "", &e.to_string()))?;
    Ok(Source {
        name: format!("{} (lengths fitted to the paths at rest)", muscles.name),
        text,
    })
}

pub(super) fn run_options(spec: &SweepSpec) -> RunOptions {
    RunOptions {
        duration: spec.duration,
        lag_every: None,
        trace: false,
    }
}

/// One run of `model` (under `cfg`) and the burst pattern `input`.
pub(super) fn run_pattern(
    spec: &SweepSpec,
    model: &MillModel,
    cfg: &RunConfig,
    input: &Source,
    sink: Sink<'_>,
) -> Result<RunOutcome, SweepError> {
    let mut ignore = |_: &Observation| ControlFlow::Continue(());
    let sink = sink.unwrap_or(&mut ignore);
    let pattern: BurstPattern = parse_toml(&input.name, &input.text)?;
    pattern.validate(&input.name)?;
    let d = drives(
        &pattern.generate(spec.duration),
        model.drive_params(),
        &input.name,
    )?;
    run(
        model,
        cfg,
        &d,
        pattern.cycle_starts(spec.duration),
        &run_options(spec),
        sink,
        |_| {},
    )
    .map_err(SweepError::from)
}

/// One run of a sweep at `values` (with its ties), every observation also
/// given to `sink`: the run an inference compares with its target.
pub fn simulate_point(
    spec: &SweepSpec,
    base: &BaseConfigs,
    values: &[f64],
    sink: Sink<'_>,
) -> Result<RunOutcome, SweepError> {
    let set = spec.overrides(values);
    let (model, cfg) = point_model(spec, base, &set)?;
    let input = set.apply(base.input.head(), base.input.source())?;
    match &base.input {
        InputConfig::Pattern(_) | InputConfig::Paired(..) => {
            run_pattern(spec, &model, &cfg, &input, sink)
        }
        InputConfig::Network(_) => {
            let mut ignore = |_: &Observation| ControlFlow::Continue(());
            let sink = sink.unwrap_or(&mut ignore);
            let opts = run_options(spec);
            let net = mill_sim::closed_loop::load_network(&input, spec.modulator.as_deref())?;
            mill_sim::closed_loop::run_loop_multirate(
                &model,
                &cfg,
                &net,
                spec.closed_loop,
                &opts,
                sink,
                |_| {},
            )
            .map(|(out, _)| out)
            .map_err(SweepError::from)
        }
    }
}

/// The burst pattern the run at `values` is driven by (its pattern file
/// with the point's values); `None` for runs a network drives.
pub fn point_pattern(
    spec: &SweepSpec,
    base: &BaseConfigs,
    values: &[f64],
) -> Result<Option<BurstPattern>, SweepError> {
    match &base.input {
        InputConfig::Network(_) => Ok(None),
        InputConfig::Pattern(_) | InputConfig::Paired(..) => {
            let input = spec
                .overrides(values)
                .apply(base.input.head(), base.input.source())?;
            let pattern: BurstPattern = parse_toml(&input.name, &input.text)?;
            pattern.validate(&input.name)?;
            Ok(Some(pattern))
        }
    }
}

/// The [`METRICS`] columns of an outcome: the chewing metrics empty when the
/// run has no steady cycle (absent, not zero), the reason in `error` when it
/// stopped early, the steps actually taken in either case.
pub(super) fn metric_columns(out: &RunOutcome) -> Vec<String> {
    let s = &out.summary;
    // A run that stopped early has no metrics (docs/guarantees.md): its
    // cycles before the stop are not a steady rhythm.
    let have = s.cycles > 0 && out.divergence.is_none();
    let num = |v: f64| {
        if have {
            format!("{v:?}")
        } else {
            String::new()
        }
    };
    let count = |v: usize| if have { v.to_string() } else { String::new() };
    vec![
        (out.divergence.is_none()).to_string(),
        s.cycles.to_string(),
        num(s.forward_excursion),
        num(s.gap_open),
        num(s.gap_closed),
        num(s.closure_phase),
        num(s.forward_while_closed),
        count(s.cut_and_grind),
        count(s.squeeze),
        count(s.other),
        out.stats.steps.to_string(),
        out.stats.rhs_evals.to_string(),
        out.divergence.as_ref().map_or(String::new(), |d| {
            format!("stopped at t = {} s: {}", d.t(), d.what())
        }),
    ]
}

/// Checks the cost of one run of `spec` (at the base values, no trajectory
/// written) against `limits`; returns its estimate (the bytes are those of
/// its trajectory, were it kept).
pub fn check_run_cost(
    spec: &SweepSpec,
    base: &BaseConfigs,
    limits: &mill_model::limits::Limits,
) -> Result<mill_model::limits::RunEstimate, SweepError> {
    let (model, cfg) = load_model(spec, &base.model, &base.geometry, &base.muscles)?;
    limits
        .check_run(&model, &cfg.solver, spec.duration, false)
        .map_err(SweepError::from)
}

/// The model of `spec` at the base values, and its run settings with the
/// sweep's solver.
pub fn base_model(
    spec: &SweepSpec,
    base: &BaseConfigs,
) -> Result<(MillModel, RunConfig), SweepError> {
    load_model(spec, &base.model, &base.geometry, &base.muscles)
}

/// The model of a sweep run from its (edited) texts, and its run settings
/// with the sweep's solver.
pub(super) fn load_model(
    spec: &SweepSpec,
    model: &Source,
    geometry: &Source,
    muscles: &Source,
) -> Result<(MillModel, RunConfig), SweepError> {
    let (model, mut cfg) = MillModel::load(model, |key, _| match key {
        "geometry" => Ok(geometry.clone()),
        _ => Ok(muscles.clone()),
    })?;
    if let Some(solver) = spec.solver {
        cfg = cfg.with_solver(solver);
    }
    Ok((model, cfg))
}

/// The number at a dotted `path` in a TOML text (lists of tables by
/// position, as [`mill_model::overrides`] addresses them).
pub fn get_value(file: &str, text: &str, path: &str) -> Result<f64, SweepError> {
    let doc: toml::Value = toml::Value::Table(parse_toml(file, text)?);
    let mut node = &doc;
    for k in path.split('.') {
        node = match node {
            toml::Value::Table(t) => t.get(k),
            toml::Value::Array(a) => k.parse::<usize>().ok().and_then(|i| a.get(i)),
            _ => None,
        }
        .ok_or_else(|| invalid(file, path, "", &format!("no key `{k}`")))?;
    }
    match node {
        toml::Value::Float(f) => Ok(*f),
        toml::Value::Integer(i) => Ok(*i as f64),
        _ => Err(invalid(file, path, "", "is not a number").into()),
    }
}

/// The base configs' value of each swept parameter.
pub fn base_values(spec: &SweepSpec, base: &BaseConfigs) -> Result<Vec<f64>, SweepError> {
    spec.parameters
        .iter()
        .map(|p| {
            let (head, rest) = split(&p.path);
            let src = base.file(head).ok_or_else(|| {
                invalid("sweep", &p.path, "", "no such config file in this sweep")
            })?;
            get_value(&src.name, &src.text, rest)
        })
        .collect()
}
