//! Parameter sweeps: a grid or a seeded Latin hypercube over any number in
//! the model, geometry, muscle or pattern configs, addressed by its config
//! path; one row of chewing metrics per run. Runs are independent and
//! deterministic, so a sweep can be split into shards, interrupted and
//! resumed, and its rows do not depend on the order or the thread count.
//!
//! A parameter path is `<file>.<key>.<key>...`, with `<file>` one of `model`
//! (configs/model/default.toml), `geometry`, `muscles`, `pattern`; e.g.
//! `muscles.gm1.f_max`, `geometry.suspension.translation`, `pattern.period`,
//! `pattern.neurons.LG.duty`, `model.activation.tau_a`.

use crate::ModelError;
use crate::config::{invalid, parse_toml};
use crate::model::{MillModel, SolverConfig, Source};
use crate::pattern::{BurstPattern, SplitMix64, drives};
use crate::simulate::{RunOptions, run};
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;

/// How the runs are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Design {
    /// Every combination of the parameters' `values` (or `steps` evenly spaced over `range`).
    Grid,
    /// A Latin hypercube of `samples` points over the parameters' `range`s, seeded.
    Lhs,
}

/// One swept parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweptParam {
    /// Config path, e.g. `muscles.gm1.f_max`.
    pub path: String,
    /// Grid values (grid design).
    #[serde(default)]
    pub values: Option<Vec<f64>>,
    /// Lower and upper bound (LHS; grid with `steps`).
    #[serde(default)]
    pub range: Option<[f64; 2]>,
    /// Number of evenly spaced grid values over `range`.
    #[serde(default)]
    pub steps: Option<usize>,
}

/// A sweep file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Name (the results file is `<name>.csv`).
    pub name: String,
    /// Burst pattern: a preset name or a file (relative to the sweep file).
    pub pattern: String,
    /// Simulated time per run, s.
    pub duration: f64,
    /// Grid or LHS.
    pub design: Design,
    /// LHS: number of runs.
    #[serde(default)]
    pub samples: Option<usize>,
    /// LHS: seed.
    #[serde(default)]
    pub seed: u64,
    /// The swept parameters.
    #[serde(rename = "parameter")]
    pub parameters: Vec<SweptParam>,
    /// Solver settings for every run, replacing the model's `[solver]`
    /// (same keys); absent: the model's.
    #[serde(default)]
    pub solver: Option<SolverConfig>,
}

/// The base configuration texts a sweep edits.
#[derive(Debug, Clone)]
pub struct BaseConfigs {
    /// The model file.
    pub model: Source,
    /// Geometry.
    pub geometry: Source,
    /// Muscles.
    pub muscles: Source,
    /// Pattern.
    pub pattern: Source,
}

impl BaseConfigs {
    /// The shipped model, geometry and muscle files with `pattern`.
    pub fn shipped(pattern: Source) -> Result<Self, ModelError> {
        use crate::geometry::shipped_file;
        Ok(Self {
            model: shipped_file("default.toml")?,
            geometry: shipped_file("geometry.toml")?,
            muscles: shipped_file("muscles.toml")?,
            pattern,
        })
    }
}

/// The metrics columns of a row, after the run index and the parameters.
pub const METRICS: [&str; 13] = [
    "complete",
    "cycles",
    "forward_excursion",
    "gap_open",
    "gap_closed",
    "closure_phase",
    "forward_while_closed",
    "cut_and_grind",
    "squeeze",
    "other",
    "steps",
    "rhs_evals",
    "error",
];

impl SweepSpec {
    /// Checks the spec; errors name `file` and the key.
    pub fn validate(&self, file: &str) -> Result<(), ModelError> {
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(invalid(
                file,
                "duration",
                self.duration,
                "must be finite and > 0 (s)",
            ));
        }
        if self.parameters.is_empty() {
            return Err(invalid(
                file,
                "parameter",
                "[]",
                "needs at least one [[parameter]]",
            ));
        }
        for (i, p) in self.parameters.iter().enumerate() {
            let key = |k: &str| format!("parameter[{i}].{k}");
            let head = p.path.split('.').next().unwrap_or("");
            if !matches!(head, "model" | "geometry" | "muscles" | "pattern")
                || !p.path.contains('.')
            {
                return Err(invalid(
                    file,
                    &key("path"),
                    &p.path,
                    "must start with model., geometry., muscles. or pattern.",
                ));
            }
            if let Some(r) = p.range {
                if !(r[0].is_finite() && r[1].is_finite() && r[0] < r[1]) {
                    return Err(invalid(
                        file,
                        &key("range"),
                        format!("{r:?}"),
                        "needs finite lower < upper",
                    ));
                }
            }
            match self.design {
                Design::Grid => {
                    let ok = p
                        .values
                        .as_ref()
                        .is_some_and(|v| !v.is_empty() && v.iter().all(|x| x.is_finite()))
                        || (p.range.is_some() && p.steps.is_some_and(|s| s >= 2));
                    if !ok {
                        return Err(invalid(
                            file,
                            &key("values"),
                            "",
                            "a grid parameter needs finite `values`, or `range` and `steps` >= 2",
                        ));
                    }
                }
                Design::Lhs => {
                    if p.range.is_none() {
                        return Err(invalid(
                            file,
                            &key("range"),
                            "",
                            "an LHS parameter needs a `range`",
                        ));
                    }
                }
            }
        }
        if let Some(solver) = &self.solver {
            solver.validate(file, "solver")?;
        }
        if self.design == Design::Lhs && self.samples.is_none_or(|s| s == 0) {
            return Err(invalid(
                file,
                "samples",
                "",
                "an LHS design needs `samples` > 0",
            ));
        }
        Ok(())
    }

    /// The parameter values of every run, in run order (deterministic).
    pub fn runs(&self) -> Vec<Vec<f64>> {
        match self.design {
            Design::Grid => {
                let axes: Vec<Vec<f64>> = self
                    .parameters
                    .iter()
                    .map(|p| match (&p.values, p.range, p.steps) {
                        (Some(v), _, _) => v.clone(),
                        (None, Some(r), Some(n)) => (0..n)
                            .map(|k| r[0] + (r[1] - r[0]) * k as f64 / (n - 1) as f64)
                            .collect(),
                        _ => vec![],
                    })
                    .collect();
                let total: usize = axes.iter().map(Vec::len).product();
                (0..total)
                    .map(|mut idx| {
                        // The last parameter varies fastest.
                        let mut row = vec![0.0; axes.len()];
                        for (k, axis) in axes.iter().enumerate().rev() {
                            row[k] = axis[idx % axis.len()];
                            idx /= axis.len();
                        }
                        row
                    })
                    .collect()
            }
            Design::Lhs => {
                let n = self.samples.unwrap_or(0);
                let mut rng = SplitMix64(self.seed);
                let mut cols: Vec<Vec<f64>> = Vec::new();
                for p in &self.parameters {
                    let r = p.range.unwrap_or([0.0, 1.0]);
                    // One point in each of n strata, then shuffled (Fisher-Yates).
                    let mut col: Vec<f64> = (0..n)
                        .map(|k| r[0] + (r[1] - r[0]) * (k as f64 + rng.uniform()) / n as f64)
                        .collect();
                    for i in (1..n).rev() {
                        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
                        col.swap(i, j);
                    }
                    cols.push(col);
                }
                (0..n)
                    .map(|i| cols.iter().map(|c| c[i]).collect())
                    .collect()
            }
        }
    }

    /// CSV header of the results.
    pub fn header(&self) -> String {
        let mut cols = vec!["run".to_owned()];
        cols.extend(self.parameters.iter().map(|p| p.path.clone()));
        cols.extend(METRICS.iter().map(|s| s.to_string()));
        cols.join(",")
    }
}

/// Sets the number at a dotted `path` in a TOML text; errors name `file` and the path.
pub fn set_value(file: &str, text: &str, path: &str, value: f64) -> Result<String, ModelError> {
    let mut doc: toml::Table = parse_toml(file, text)?;
    let keys: Vec<&str> = path.split('.').collect();
    let (last, parents) = keys
        .split_last()
        .ok_or_else(|| invalid(file, path, "", "empty path"))?;
    let mut table = &mut doc;
    for k in parents {
        table = table
            .get_mut(*k)
            .and_then(toml::Value::as_table_mut)
            .ok_or_else(|| invalid(file, path, "", &format!("no table `{k}` on the way")))?;
    }
    match table.get_mut(*last) {
        Some(v @ (toml::Value::Float(_) | toml::Value::Integer(_))) => {
            *v = toml::Value::Float(value)
        }
        Some(_) => return Err(invalid(file, path, "", "is not a number")),
        None => return Err(invalid(file, path, "", "no such key")),
    }
    toml::to_string(&doc).map_err(|e| invalid(file, path, "", &e.to_string()))
}

/// Which config a parameter path addresses (0 model, 1 geometry, 2 muscles,
/// 3 pattern; validated by [`SweepSpec::validate`]) and the key path within it.
fn file_of(path: &str) -> (usize, &str) {
    let (head, rest) = path.split_once('.').unwrap_or(("", ""));
    let k = match head {
        "model" => 0,
        "geometry" => 1,
        "muscles" => 2,
        _ => 3,
    };
    (k, rest)
}

/// Runs one point of a sweep and formats its CSV row (no newline).
pub fn run_point(spec: &SweepSpec, base: &BaseConfigs, index: usize, values: &[f64]) -> String {
    let mut row = format!("{index}");
    for v in values {
        row.push_str(&format!(",{v:?}"));
    }
    match simulate_point(spec, base, values) {
        Ok(cols) => {
            for c in cols {
                row.push(',');
                row.push_str(&c);
            }
            row.push(',');
        }
        Err(e) => {
            // A run that cannot be set up is a row too: complete = false, the
            // metrics empty, the reason in the last column.
            row.push_str(",false");
            for _ in 2..METRICS.len() {
                row.push(',');
            }
            row.push(',');
            row.push_str(&e.to_string().replace([',', '\n', '\r'], ";"));
        }
    }
    row
}

fn simulate_point(
    spec: &SweepSpec,
    base: &BaseConfigs,
    values: &[f64],
) -> Result<Vec<String>, ModelError> {
    let mut texts = [
        base.model.clone(),
        base.geometry.clone(),
        base.muscles.clone(),
        base.pattern.clone(),
    ];
    for (p, v) in spec.parameters.iter().zip(values) {
        let (k, rest) = file_of(&p.path);
        texts[k].text = set_value(&texts[k].name, &texts[k].text, rest, *v)?;
    }
    let [model_src, geo, mus, pat] = texts;
    let mut model = MillModel::load(&model_src, |name| match name {
        n if n == "geometry.toml" || n.ends_with("geometry.toml") => Ok(geo.clone()),
        _ => Ok(mus.clone()),
    })?;
    if let Some(solver) = spec.solver {
        model = model.with_solver(solver);
    }
    let pattern: BurstPattern = parse_toml(&pat.name, &pat.text)?;
    pattern.validate(&pat.name)?;
    let d = drives(
        &pattern.generate(spec.duration),
        model.drive_params(),
        &pat.name,
    )?;
    let opts = RunOptions {
        duration: spec.duration,
        lag_every: None,
        trace: false,
    };
    let out = run(
        &model,
        &d,
        pattern.cycle_starts(spec.duration),
        &opts,
        |_| ControlFlow::Continue(()),
        |_| {},
    )?;
    let s = &out.summary;
    Ok(vec![
        (out.divergence.is_none()).to_string(),
        s.cycles.to_string(),
        format!("{:?}", s.forward_excursion),
        format!("{:?}", s.gap_open),
        format!("{:?}", s.gap_closed),
        format!("{:?}", s.closure_phase),
        format!("{:?}", s.forward_while_closed),
        s.cut_and_grind.to_string(),
        s.squeeze.to_string(),
        s.other.to_string(),
        out.stats.steps.to_string(),
        out.stats.rhs_evals.to_string(),
    ])
}

/// The value at a dotted `path` in a TOML text.
pub fn get_value(file: &str, text: &str, path: &str) -> Result<f64, ModelError> {
    let doc: toml::Table = parse_toml(file, text)?;
    let mut v: Option<&toml::Value> = None;
    let mut table = &doc;
    let keys: Vec<&str> = path.split('.').collect();
    for (i, k) in keys.iter().enumerate() {
        let next = table
            .get(*k)
            .ok_or_else(|| invalid(file, path, "", "no such key"))?;
        if i + 1 == keys.len() {
            v = Some(next);
        } else {
            table = next
                .as_table()
                .ok_or_else(|| invalid(file, path, "", &format!("`{k}` is not a table")))?;
        }
    }
    match v {
        Some(toml::Value::Float(f)) => Ok(*f),
        Some(toml::Value::Integer(i)) => Ok(*i as f64),
        _ => Err(invalid(file, path, "", "is not a number")),
    }
}

/// The base configs' value of each swept parameter.
pub fn base_values(spec: &SweepSpec, base: &BaseConfigs) -> Result<Vec<f64>, ModelError> {
    spec.parameters
        .iter()
        .map(|p| {
            let (k, rest) = file_of(&p.path);
            let src = [&base.model, &base.geometry, &base.muscles, &base.pattern][k];
            get_value(&src.name, &src.text, rest)
        })
        .collect()
}

/// The metrics whose sensitivities are reported.
pub const SENSITIVITY_METRICS: [&str; 4] = [
    "forward_excursion",
    "gap_closed",
    "closure_phase",
    "forward_while_closed",
];

/// One parameter's sensitivities.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensitivity {
    /// Config path.
    pub path: String,
    /// Base value.
    pub base: f64,
    /// `(dm/m)/(dp/p)` for each of [`SENSITIVITY_METRICS`].
    pub values: Vec<f64>,
}

/// Local sensitivities at the base point: for each parameter `p`, central
/// differences at `p (1 +- rel_step)`, normalised as `(dm / m) / (dp / p)`
/// (an elasticity: 1 means a 1 % change of the parameter changes the metric
/// by 1 %). Rows in parameter order: (path, base value, one value per
/// [`SENSITIVITY_METRICS`]). Points are run in parallel.
pub fn sensitivity(
    spec: &SweepSpec,
    base: &BaseConfigs,
    rel_step: f64,
) -> Result<Vec<Sensitivity>, ModelError> {
    use rayon::prelude::*;
    let b = base_values(spec, base)?;
    let metric = |values: &[f64]| -> Result<Vec<f64>, ModelError> {
        let cols = simulate_point(spec, base, values)?;
        // cols follow METRICS: forward_excursion 2, gap_closed 4, closure_phase 5, forward_while_closed 6
        Ok([2usize, 4, 5, 6]
            .iter()
            .map(|&k| cols[k].parse::<f64>().unwrap_or(f64::NAN))
            .collect())
    };
    let m0 = metric(&b)?;
    let rows: Vec<Result<Sensitivity, ModelError>> = spec
        .parameters
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let mut up = b.clone();
            let mut down = b.clone();
            up[i] = b[i] * (1.0 + rel_step);
            down[i] = b[i] * (1.0 - rel_step);
            let (mu, md) = (metric(&up)?, metric(&down)?);
            let s = (0..m0.len())
                .map(|k| {
                    let dm = (mu[k] - md[k]) / (2.0 * rel_step);
                    if m0[k].abs() > 1e-12 { dm / m0[k] } else { dm }
                })
                .collect();
            Ok(Sensitivity {
                path: p.path.clone(),
                base: b[i],
                values: s,
            })
        })
        .collect();
    rows.into_iter().collect()
}
