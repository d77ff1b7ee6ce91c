//! A sweep's plan: every run's values, fingerprinted, sharded.

use super::*;

/// The last column of a results file: the fingerprint of the sweep plan
/// that wrote the row.
pub const PLAN_COLUMN: &str = "plan";

/// A sweep ready to run: the spec, the base configs, every run's parameter
/// values, and the plan's fingerprint, which every results row carries so
/// that resume and merge can prove a row belongs to this plan.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The sweep file, parsed and validated.
    pub spec: SweepSpec,
    /// The configs it edits.
    pub base: BaseConfigs,
    /// Parameter values of every run, in run order.
    pub runs: Vec<Vec<f64>>,
    /// FNV-1a (64 bit, hex) of the program version, the parsed spec and the
    /// base config texts: any change to what a row means changes it.
    pub fingerprint: String,
}

/// Why a results row is not a valid row of a plan.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) enum RowError {
    /// Written by another plan: its fingerprint (the whole file is refused).
    OtherPlan(String),
    /// Not a row of this plan, and why (the row is dropped, and rerun).
    Broken(String),
}

/// A sweep file and the configs it edits: the shipped model, geometry and
/// muscles, and its input (a preset, or a pattern or network file beside
/// it; `network = "gastric"` is the shipped network), with `set` applied to
/// the model files and the input.
pub fn load_sweep(
    sweep: &std::path::Path,
    set: &Overrides,
) -> Result<(SweepSpec, BaseConfigs), SweepError> {
    use mill_model::geometry::read_source;
    let name = sweep.display().to_string();
    let spec: SweepSpec = parse_toml(&name, &read_source(sweep)?.text)?;
    spec.validate(&name)?;
    let base = base_configs(&spec, sweep, set)?;
    Ok((spec, base))
}

/// The configs a sweep (or an inference, which runs like one) edits: the
/// shipped model files and the input `spec` names, a preset or a file
/// beside `sweep` (the file), with `set` applied; a `set` on a swept path is refused.
pub fn base_configs(
    spec: &SweepSpec,
    sweep: &std::path::Path,
    set: &Overrides,
) -> Result<BaseConfigs, SweepError> {
    use mill_model::geometry::{read_source, shipped_network_file, shipped_pattern};
    let name = sweep.display().to_string();
    let beside = |file: &str| {
        read_source(
            &sweep
                .parent()
                .unwrap_or(std::path::Path::new("."))
                .join(file),
        )
    };
    let pattern = |p: &str| match shipped_pattern(p) {
        Some(s) => Ok(s),
        None => beside(p),
    };
    let input = match (&spec.pattern, &spec.network, &spec.compare) {
        (Some(p), _, _) => InputConfig::Pattern(pattern(p)?),
        (None, Some(n), _) if n == "gastric" => InputConfig::Network(shipped_network_file()),
        (None, Some(n), _) => InputConfig::Network(beside(n)?),
        (None, None, Some(pair)) => InputConfig::Paired(pattern(&pair[0])?, pattern(&pair[1])?),
        (None, None, None) => {
            return Err(SweepError::Spec {
                file: name,
                rule: "a sweep needs `pattern`, `network` or `compare`".into(),
            });
        }
    };
    let mut base = BaseConfigs::shipped_with(input)?;
    // A --set on a swept or tied path would be overwritten in every run.
    let covers = |a: &str, b: &str| {
        a == b || b.starts_with(&format!("{a}.")) || a.starts_with(&format!("{b}."))
    };
    for o in &set.0 {
        let swept = spec.parameters.iter().map(|p| (p.path.as_str(), "swept"));
        let tied = spec.tie.keys().map(|k| (k.as_str(), "tied"));
        if let Some((p, how)) = swept.chain(tied).find(|(p, _)| covers(&o.path, p)) {
            return Err(mill_model::config::invalid(
                "--set",
                &o.path,
                o.typed.clone().unwrap_or_default(),
                &format!(
                    "{name} sweeps this value ({p} is {how}), so --set would be ignored in every \
                     run; change the sweep file's range instead"
                ),
            )
            .into());
        }
    }
    let mut heads = vec!["model", "geometry", "muscles"];
    if !matches!(base.input, InputConfig::Paired(..)) {
        heads.push(base.input.head());
    }
    set.check_heads("this sweep", &heads)?;
    base.model = set.apply("model", &base.model)?;
    base.geometry = set.apply("geometry", &base.geometry)?;
    base.muscles = set.apply("muscles", &base.muscles)?;
    base.input = match &base.input {
        InputConfig::Pattern(s) => InputConfig::Pattern(set.apply("pattern", s)?),
        InputConfig::Network(s) => InputConfig::Network(set.apply("network", s)?),
        InputConfig::Paired(a, b) => InputConfig::Paired(a.clone(), b.clone()),
    };
    Ok(base)
}

/// Refuses, before the first run, a range whose bounds make the model or
/// the pattern invalid (a `factor = [-2, -1]` of a speed, a `factor = [0,
/// x]` of a strength): every parameter is set to its lowest and its highest
/// value, the others at their base values, and the configs are built and
/// validated as a run would. (Combinations inside the ranges are not tried:
/// a run that fails there is reported in its row.)
pub fn check_bounds(file: &str, spec: &SweepSpec, base: &BaseConfigs) -> Result<(), SweepError> {
    let at_base = base_values(spec, base)?;
    for (k, p) in spec.parameters.iter().enumerate() {
        let (lo, hi) = match (&p.values, p.range) {
            (Some(v), _) if !v.is_empty() => (
                v.iter().copied().fold(f64::INFINITY, f64::min),
                v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            ),
            (_, Some([a, b])) => (a, b),
            _ => continue,
        };
        for (bound, v) in [("lowest", lo), ("highest", hi)] {
            let mut values = at_base.clone();
            values[k] = v;
            let set = spec.overrides(&values);
            let checked = point_model(spec, base, &set).and_then(|_| match &base.input {
                InputConfig::Pattern(src) | InputConfig::Paired(src, _) => {
                    let input = set.apply("pattern", src)?;
                    let pattern: BurstPattern = parse_toml(&input.name, &input.text)?;
                    pattern.validate(&input.name).map_err(SweepError::from)
                }
                InputConfig::Network(_) => Ok(()),
            });
            if let Err(e) = checked {
                return Err(invalid(
                    file,
                    &format!("parameter {}", p.path),
                    v,
                    &format!(
                        "is the {bound} value of this range, and no run can be made there \
                         (the others at their base values): {e}; narrow the range"
                    ),
                )
                .into());
            }
        }
    }
    Ok(())
}

impl Plan {
    /// Checks the sweep's size against `limits` before materialising any
    /// run, then builds the plan; errors name `file`.
    pub fn new(
        file: &str,
        spec: SweepSpec,
        base: BaseConfigs,
        limits: &mill_model::limits::Limits,
    ) -> Result<Self, SweepError> {
        spec.validate(file)?;
        let spec = spec.resolved(file, &base)?;
        let row_bytes = 24.0 * (spec.parameters.len() + spec.metric_names().len()) as f64 + 20.0;
        limits.check_sweep(spec.run_count(), spec.duration, row_bytes)?;
        limits.check_duration(spec.duration, &format!("`duration` of each run in {file}"))?;
        check_run_cost(&spec, &base, limits)?;
        check_bounds(file, &spec, &base)?;
        let runs = spec.runs();
        let spec_text =
            toml::to_string(&spec).map_err(|e| invalid(file, "", "", &e.to_string()))?;
        let mut parts = vec![
            env!("CARGO_PKG_VERSION"),
            &spec_text,
            &base.model.text,
            &base.geometry.text,
            &base.muscles.text,
        ];
        parts.extend(base.input.texts());
        let fingerprint = format!("{:016x}", mill_model::model::fnv1a(&parts));
        Ok(Self {
            spec,
            base,
            runs,
            fingerprint,
        })
    }

    /// The header of the results file.
    pub fn header(&self) -> String {
        format!("{},{PLAN_COLUMN}", self.spec.header())
    }

    /// The kind of each column of [`Plan::header`].
    pub fn column_kinds(&self) -> Vec<CellKind> {
        let mut kinds = vec![CellKind::Index];
        kinds.extend(self.spec.parameters.iter().map(|_| CellKind::Number));
        kinds.extend(
            self.spec
                .metric_names()
                .iter()
                .map(|n| CellKind::of_metric(bare_name(n))),
        );
        kinds.push(CellKind::Text);
        kinds
    }

    /// Rows of this plan's results (as [`Plan::row`] writes them, or as
    /// [`Plan::check_results`] kept them) as typed columns.
    pub fn columns<'r>(&self, rows: impl IntoIterator<Item = &'r str>) -> Columns {
        let names = self.header().split(',').map(str::to_owned).collect();
        Columns::from_rows(names, &self.column_kinds(), rows)
    }

    /// Runs run `index` and formats its row (no newline).
    pub fn row(&self, index: usize) -> String {
        self.row_with(index, None)
    }

    /// [`Plan::row`], every observation also given to `sink`.
    pub fn row_with(&self, index: usize, sink: Sink<'_>) -> String {
        let mut row = run_point_with(&self.spec, &self.base, index, &self.runs[index], sink);
        row.push(',');
        row.push_str(&self.fingerprint);
        row
    }

    /// [`Plan::row`] of several runs, the rows in their order and each
    /// [`Plan::row`]'s own; `lanes` ([`Plan::lanes_pay`]): groups of runs
    /// that can share SIMD lanes run together ([`super::simulate_points`]).
    pub fn rows(&self, indices: &[usize], lanes: bool) -> Vec<String> {
        let points: Vec<(usize, &[f64])> = indices
            .iter()
            .map(|&i| (i, self.runs[i].as_slice()))
            .collect();
        run_points(&self.spec, &self.base, &points, lanes)
            .into_iter()
            .map(|mut row| {
                row.push(',');
                row.push_str(&self.fingerprint);
                row
            })
            .collect()
    }

    /// Whether this sweep's runs go into lanes ([`super::lanes_pay`]).
    pub fn lanes_pay(&self) -> bool {
        lanes_pay(&self.spec, &self.base)
    }

    /// The base model (every parameter at its base value) and its run
    /// settings with the sweep's solver.
    pub fn base_model(&self) -> Result<(MillModel, RunConfig), SweepError> {
        base_model(&self.spec, &self.base)
    }

    /// The solver setting every run starts at.
    pub fn solver(&self) -> Result<SolverConfig, SweepError> {
        Ok(self.base_model()?.1.solver)
    }

    /// Checks one row of a results file: the run index it is a valid row
    /// of, or why it is not one. `shard`: `(i, n)`, rows must have
    /// `index % n == i`.
    pub(super) fn check_row(
        &self,
        row: &csv_table::Row,
        shard: (usize, usize),
    ) -> Result<usize, RowError> {
        let fields: Vec<&str> = row.fields().collect();
        let np = self.spec.parameters.len();
        let names = self.spec.metric_names();
        let expected = 1 + np + names.len() + 1;
        if fields.len() != expected {
            return Err(RowError::Broken(format!(
                "{} fields, expected {expected}",
                fields.len()
            )));
        }
        let plan = fields[expected - 1];
        if plan != self.fingerprint {
            if is_fingerprint(plan) {
                return Err(RowError::OtherPlan(plan.to_owned()));
            }
            return Err(RowError::Broken(format!(
                "`{plan}` is not a plan fingerprint"
            )));
        }
        let index: usize = fields[0]
            .parse()
            .map_err(|_| RowError::Broken(format!("`{}` is not a run index", fields[0])))?;
        if index >= self.runs.len() {
            return Err(RowError::Broken(format!(
                "run index {index} is out of range (the plan has {} runs)",
                self.runs.len()
            )));
        }
        if index % shard.1 != shard.0 {
            return Err(RowError::Broken(format!(
                "run {index} does not belong to shard {}/{}",
                shard.0, shard.1
            )));
        }
        for (k, v) in self.runs[index].iter().enumerate() {
            if fields[1 + k] != format!("{v:?}") {
                return Err(RowError::Broken(format!(
                    "{} = {} is not the plan's value {v:?} for run {index}",
                    self.spec.parameters[k].path,
                    fields[1 + k]
                )));
            }
        }
        for (name, v) in names.iter().zip(&fields[1 + np..]) {
            let bare = bare_name(name);
            check_cell(bare, v)
                .map_err(|kind| RowError::Broken(format!("{name} = `{v}` is not {kind}")))?;
        }
        // `complete` and the metrics agree: a run that did not complete has
        // no metrics and says why; one that did has no error.
        for group in fields[1 + np..]
            .chunks(METRICS.len())
            .take(self.spec.labels().len().max(1))
        {
            if group.len() < METRICS.len() {
                break;
            }
            let (complete, error) = (group[0], group[METRICS.len() - 1]);
            let metrics = &group[2..METRICS.len() - 3];
            if complete == "false" && metrics.iter().any(|m| !m.is_empty()) {
                return Err(RowError::Broken(
                    "says complete = false but carries metrics (a run that did not complete has none)"
                        .into(),
                ));
            }
            if complete == "false" && error.is_empty() {
                return Err(RowError::Broken(
                    "says complete = false but gives no error".into(),
                ));
            }
            if complete == "true" && !error.is_empty() {
                return Err(RowError::Broken(
                    "says complete = true but carries an error".into(),
                ));
            }
        }
        Ok(index)
    }

    /// Of the valid rows `rows` of this plan, how many record a run that
    /// failed (did not complete, for either pattern of a pair), and the
    /// first failure's reason.
    pub fn failures<'r>(&self, rows: impl IntoIterator<Item = &'r str>) -> (usize, Option<String>) {
        let np = self.spec.parameters.len();
        let groups = self.spec.labels().len().max(1);
        let mut count = 0;
        let mut first = None;
        for row in rows {
            let fields: Vec<&str> = row.split(',').collect();
            let Some(cells) = fields.get(1 + np..) else {
                continue;
            };
            let failed = cells
                .chunks(METRICS.len())
                .take(groups)
                .find(|g| g.len() == METRICS.len() && g[0] == "false");
            if let Some(g) = failed {
                count += 1;
                first.get_or_insert_with(|| g[METRICS.len() - 1].to_owned());
            }
        }
        (count, first)
    }

    /// Reads a results file's text (named `file`) for shard `(i, n)`
    /// (`(0, 1)`: the whole sweep). Refuses a file with another header or
    /// rows of another plan; collects every other bad row; never changes
    /// the file (the caller decides what to write).
    pub fn check_results(
        &self,
        file: &str,
        text: &str,
        shard: (usize, usize),
    ) -> Result<CheckedResults, SweepError> {
        let header = self.header();
        let (table, partial_tail) = results_table(file, text, &header)?;
        let mut out = CheckedResults {
            partial_tail,
            ..CheckedResults::default()
        };
        let Some(table) = table else {
            return Ok(out);
        };
        let h = table.columns().join(",");
        if h != header {
            return Err(invalid(
                file,
                "header",
                h,
                &format!(
                    "is not this sweep's header `{header}` (another sweep's results, or a file of an older version)"
                ),
            ).into());
        }
        let mut seen: std::collections::BTreeMap<usize, usize> = std::collections::BTreeMap::new();
        let rows = &mut out.rows;
        visit_rows(&table, &mut out.invalid, |row, line, bad_rows| {
            let line_no = row.line();
            match self.check_row(row, shard) {
                Ok(index) => match rows.get(&index) {
                    Some(prev) if prev == line => {}
                    Some(_) => {
                        bad_rows.push((
                            line_no,
                            format!(
                                "run {index} appears again with other values (first on line {})",
                                seen.get(&index).copied().unwrap_or(0)
                            ),
                        ));
                        rows.remove(&index);
                    }
                    None => {
                        seen.insert(index, line_no);
                        rows.insert(index, line.to_owned());
                    }
                },
                Err(RowError::OtherPlan(other)) => {
                    return Err(invalid(
                        &format!("{file}:{line_no}"),
                        PLAN_COLUMN,
                        other,
                        &format!(
                            "this row was written by another sweep plan than this one ({}): the sweep file, \
                             the model files or the program version changed since; move the file away or \
                             write to another --out",
                            self.fingerprint
                        ),
                    ).into());
                }
                Err(RowError::Broken(reason)) => bad_rows.push((line_no, reason)),
            }
            Ok(())
        })?;
        Ok(out)
    }

    /// The runs of shard `(i, n)`.
    pub fn shard_runs(&self, shard: (usize, usize)) -> impl Iterator<Item = usize> + '_ {
        (0..self.runs.len()).filter(move |i| i % shard.1 == shard.0)
    }
}
