//! The global sensitivity analysis of a sweep's results: Sobol, Morris,
//! PRCC with their intervals.

use super::*;

/// Most bootstrap resamples of a PRCC interval (each re-ranks the samples
/// and multiplies an `n x (d + 1)` matrix: 200 take seconds at 10 000
/// samples of 135 numbers).
pub const PRCC_RESAMPLES: usize = 200;

/// What a sweep's design says about one metric.
#[derive(Debug, Clone, PartialEq)]
pub enum Indices {
    /// Sobol first-order and total indices (Sobol design).
    Sobol(gsa::SobolIndices),
    /// Morris screening measures (Morris design).
    Morris(gsa::MorrisEffects),
    /// Partial rank correlations (LHS design).
    Prcc(gsa::Prcc),
}

/// The indices of one metric over a finished sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    /// The metric (a results column).
    pub metric: String,
    /// The parameters, in order.
    pub parameters: Vec<String>,
    /// Runs whose metric entered the estimate.
    pub runs_used: usize,
    /// Runs without a value of the metric (no steady cycle, failed): left
    /// out of a PRCC; a Sobol or Morris analysis refuses them.
    pub runs_missing: usize,
    /// The indices.
    pub indices: Indices,
}

impl Plan {
    /// Checks, before any run, that `metric` can be analysed for this
    /// plan's design (an lhs, sobol or morris design; a numeric results
    /// column); its column among the metrics.
    pub fn analysable(&self, file: &str, metric: &str) -> Result<usize, SweepError> {
        if !matches!(
            self.spec.design,
            Design::Lhs | Design::Sobol | Design::Morris
        ) {
            return Err(invalid(
                file,
                "design",
                format!("{:?}", self.spec.design),
                "indices come from lhs (PRCC), sobol or morris designs; a grid has none",
            )
            .into());
        }
        let names = self.spec.metric_names();
        let numeric: Vec<&str> = names
            .iter()
            .map(String::as_str)
            .filter(|n| !matches!(bare_name(n), "complete" | "error" | "solver"))
            .collect();
        names
            .iter()
            .position(|m| m == metric)
            .filter(|_| numeric.contains(&metric))
            .ok_or_else(|| {
                invalid(
                    file,
                    "metric",
                    metric,
                    &format!("must be a numeric results column: {}", numeric.join(", ")),
                )
            })
            .map_err(SweepError::from)
    }

    /// The indices of `metric` from `rows` (every run of the plan, as
    /// [`Plan::check_results`] returns them); `bootstrap` resamples for the
    /// intervals (seeded by the sweep's seed). Errors name `file`, the sweep.
    pub fn analyse(
        &self,
        file: &str,
        rows: &std::collections::BTreeMap<usize, String>,
        metric: &str,
        bootstrap: usize,
    ) -> Result<Analysis, SweepError> {
        self.analyse_with(file, rows, metric, bootstrap, false)
    }

    /// [`Plan::analyse`] of a metric defined at some runs only (the effect
    /// of a pair, where both patterns chew): a Sobol design is estimated
    /// over its complete base rows, and `runs_missing` counts the runs of
    /// the base rows left out.
    pub fn analyse_where_defined(
        &self,
        file: &str,
        rows: &std::collections::BTreeMap<usize, String>,
        metric: &str,
        bootstrap: usize,
    ) -> Result<Analysis, SweepError> {
        self.analyse_with(file, rows, metric, bootstrap, true)
    }

    pub(super) fn analyse_with(
        &self,
        file: &str,
        rows: &std::collections::BTreeMap<usize, String>,
        metric: &str,
        bootstrap: usize,
        complete_rows: bool,
    ) -> Result<Analysis, SweepError> {
        let spec = &self.spec;
        let np = spec.parameters.len();
        let col = self.analysable(file, metric)?;
        let total = self.runs.len();
        if rows.len() != total {
            return Err(invalid(
                file,
                "runs",
                rows.len(),
                &format!(
                    "the sweep has {total} runs; finish it (--resume) or merge its shards first"
                ),
            )
            .into());
        }
        let values: Vec<Option<f64>> = rows
            .values()
            .map(|row| {
                row.split(',')
                    .nth(1 + np + col)
                    .and_then(|v| match v {
                        "true" => Some(1.0),
                        "false" => Some(0.0),
                        v => v.parse::<f64>().ok(),
                    })
                    .filter(|v| v.is_finite())
            })
            .collect();
        let missing: Vec<usize> = values
            .iter()
            .enumerate()
            .filter(|(_, v)| v.is_none())
            .map(|(i, _)| i)
            .collect();
        let gsa_err = |source| SweepError::Analysis {
            file: file.to_owned(),
            metric: metric.to_owned(),
            source,
        };
        let need_all = || -> Result<Vec<f64>, SweepError> {
            if let Some(first) = missing.first() {
                let shown: Vec<String> = missing.iter().take(8).map(|i| i.to_string()).collect();
                return Err(invalid(
                    file,
                    metric,
                    "",
                    &format!(
                        "{} of {total} runs have no value (no steady cycle, or failed; first: run {first}; runs {}{}); \
                         a {:?} analysis needs every point: narrow the ranges, or analyse another metric",
                        missing.len(),
                        shown.join(", "),
                        if missing.len() > 8 { ", ..." } else { "" },
                        spec.design
                    ),
                ).into());
            }
            Ok(values.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
        };
        let mut left_out = missing.len();
        let indices = match (spec.design, spec.unit_design()) {
            (Design::Sobol, Some(UnitDesign::Sobol(d))) if complete_rows => {
                let y: Vec<f64> = values.iter().map(|v| v.unwrap_or(f64::NAN)).collect();
                let (s, used) =
                    gsa::sobol_indices_complete(&d, &y, bootstrap, spec.seed).map_err(gsa_err)?;
                left_out = (d.base_rows() - used) * (d.inputs() + 2);
                Indices::Sobol(s)
            }
            (Design::Sobol, Some(UnitDesign::Sobol(d))) => Indices::Sobol(
                gsa::sobol_indices(&d, &need_all()?, bootstrap, spec.seed).map_err(gsa_err)?,
            ),
            (Design::Morris, Some(UnitDesign::Morris(d))) => Indices::Morris(
                gsa::morris_effects(&d, &need_all()?, bootstrap, spec.seed).map_err(gsa_err)?,
            ),
            (Design::Lhs, _) => {
                let (x, y): (Vec<Vec<f64>>, Vec<f64>) = self
                    .runs
                    .iter()
                    .zip(&values)
                    .filter_map(|(r, v)| v.map(|v| (r.clone(), v)))
                    .unzip();
                Indices::Prcc(
                    gsa::prcc_bootstrap(&x, &y, bootstrap.min(PRCC_RESAMPLES), spec.seed)
                        .map_err(gsa_err)?,
                )
            }
            _ => {
                return Err(invalid(
                    file,
                    "design",
                    format!("{:?}", spec.design),
                    "indices come from lhs (PRCC), sobol or morris designs; a grid has none",
                )
                .into());
            }
        };
        Ok(Analysis {
            metric: metric.to_owned(),
            parameters: spec.parameters.iter().map(|p| p.path.clone()).collect(),
            runs_used: total - left_out,
            runs_missing: left_out,
            indices,
        })
    }
}

/// The rows of [`Analysis::csv_rows`] of every analysis, one after the
/// other, as typed columns ([`INDEX_COLUMNS`]; the interval absent where
/// the method gives none).
pub fn index_columns<'a>(analyses: impl IntoIterator<Item = &'a Analysis>) -> Columns {
    let (mut metric, mut parameter, mut index) = (Vec::new(), Vec::new(), Vec::new());
    let (mut value, mut low, mut high) = (Vec::new(), Vec::new(), Vec::new());
    for a in analyses {
        for (name, vals) in a.entries() {
            for (p, (v, ci)) in a.parameters.iter().zip(vals) {
                metric.push(a.metric.clone());
                parameter.push(p.clone());
                index.push(name.to_string());
                value.push(Some(v));
                low.push(ci.map(|c| c[0]));
                high.push(ci.map(|c| c[1]));
            }
        }
    }
    Columns {
        names: INDEX_COLUMNS.iter().map(|c| c.to_string()).collect(),
        columns: vec![
            Column::Text(metric),
            Column::Text(parameter),
            Column::Text(index),
            Column::Number(value),
            Column::Number(low),
            Column::Number(high),
        ],
    }
}

/// The columns of indices.csv (and of [`index_columns`]).
pub const INDEX_COLUMNS: [&str; 6] = ["metric", "parameter", "index", "value", "ci_low", "ci_high"];

/// One kind of index of every parameter: its name, and per parameter the
/// value with its 95 % interval (`None` where the method gives none).
pub type IndexColumn = (&'static str, Vec<(f64, Option<[f64; 2]>)>);

impl Analysis {
    /// Per parameter, the named indices with their 95 % intervals (`None`
    /// where the method gives none: never a copy of the value).
    pub fn entries(&self) -> Vec<IndexColumn> {
        // An interval collapsed onto its value (no resamples) is no interval.
        let with = |v: &[f64], ci: &[[f64; 2]]| -> Vec<(f64, Option<[f64; 2]>)> {
            v.iter()
                .enumerate()
                .map(|(i, x)| (*x, ci.get(i).copied().filter(|c| c[0] != c[1])))
                .collect()
        };
        let bare = |v: &[f64]| with(v, &[]);
        match &self.indices {
            Indices::Sobol(s) => vec![
                ("S1", with(&s.first, &s.first_ci)),
                ("ST", with(&s.total, &s.total_ci)),
            ],
            Indices::Morris(m) => vec![
                ("mu*", with(&m.mu_star, &m.mu_star_ci)),
                ("mu", bare(&m.mu)),
                ("sigma", bare(&m.sigma)),
            ],
            Indices::Prcc(p) => vec![("PRCC", with(&p.r, &p.ci)), ("p", bare(&p.p))],
        }
    }

    /// The indices as rows of [`INDEX_COLUMNS`]
    /// (the interval's cells empty where the method gives none).
    pub fn csv_rows(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (name, vals) in self.entries() {
            for (p, (v, ci)) in self.parameters.iter().zip(vals) {
                let ci = ci.map_or(",".to_owned(), |c| format!("{:?},{:?}", c[0], c[1]));
                out.push(format!("{},{p},{name},{v:?},{ci}", self.metric));
            }
        }
        out
    }

    /// A text table, parameters ranked by the first index's size.
    pub fn table(&self) -> String {
        let entries = self.entries();
        let mut order: Vec<usize> = (0..self.parameters.len()).collect();
        let key = |i: usize| match &self.indices {
            Indices::Sobol(s) => s.total[i].abs(),
            _ => entries[0].1[i].0.abs(),
        };
        order.sort_by(|&a, &b| key(b).total_cmp(&key(a)));
        let method = match &self.indices {
            Indices::Sobol(_) => "Sobol indices (95 % bootstrap intervals), ranked by ST",
            Indices::Morris(_) => {
                "Morris screening (mu* with its 95 % bootstrap interval), ranked by mu*"
            }
            Indices::Prcc(_) => "partial rank correlation and its p-value, ranked by |PRCC|",
        };
        let mut out = format!(
            "{}: {method}; {} runs{}\n{:<36}",
            self.metric,
            self.runs_used,
            if self.runs_missing > 0 {
                format!(" ({} without a value left out)", self.runs_missing)
            } else {
                String::new()
            },
            "parameter"
        );
        for (name, _) in &entries {
            out.push_str(&format!(" {name:>24}"));
        }
        out.push('\n');
        for i in order {
            out.push_str(&format!("{:<36}", self.parameters[i]));
            for (_, vals) in &entries {
                let (v, ci) = vals[i];
                let cell = match ci {
                    None => format!("{v:.4}"),
                    Some(c) => format!("{v:.3} [{:.3}, {:.3}]", c[0], c[1]),
                };
                out.push_str(&format!(" {cell:>24}"));
            }
            out.push('\n');
        }
        out
    }
}
