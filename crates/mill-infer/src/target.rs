//! What an inference is fitted to: observed cusp positions over time, in
//! the columns of a run's trajectory.csv, with a stated measurement noise.

use crate::MillInferError;
use csv_table::Table;
use mill_model::model::{CUSP_COLUMNS, Observation};
use serde::{Deserialize, Serialize};

/// The `[target]` table of an inference file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// A CSV with a `t` column (s) and cusp columns (mm) named as in
    /// trajectory.csv; relative to the inference file.
    pub file: String,
    /// The cusp columns compared (any of [`CUSP_COLUMNS`]); the file may
    /// have others, which are ignored.
    pub columns: Vec<String>,
    /// The measurement noise: the standard deviation of each observed
    /// coordinate about the truth, mm (independent Gaussian errors).
    pub noise_mm: f64,
}

/// An observed trajectory, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// Observation times, s, strictly increasing.
    pub t: Vec<f64>,
    /// Which cusp coordinates (indices into [`CUSP_COLUMNS`]).
    pub columns: Vec<usize>,
    /// Observed values, one row per time, one value per column, mm.
    pub values: Vec<Vec<f64>>,
    /// Measurement noise, mm.
    pub noise_mm: f64,
}

impl Target {
    /// Reads and checks the file `name` (text `text`) for `spec`; `duration`
    /// and the cusp box bound what a run can be compared with.
    pub fn parse(
        name: &str,
        text: &str,
        spec: &TargetSpec,
        duration: f64,
        cusp_box: ([f64; 3], [f64; 3]),
    ) -> Result<Self, MillInferError> {
        let bad = |key: &str, value: String, rule: &str| target_error(name, key, value, rule);
        if !(spec.noise_mm.is_finite() && spec.noise_mm > 0.0 && spec.noise_mm <= 10.0) {
            return Err(bad(
                "target.noise_mm",
                spec.noise_mm.to_string(),
                "the measurement noise must be a standard deviation in (0, 10] mm",
            ));
        }
        if spec.columns.is_empty() {
            return Err(bad(
                "target.columns",
                "[]".into(),
                "name at least one cusp column",
            ));
        }
        let mut columns = Vec::new();
        for c in &spec.columns {
            let Some(k) = CUSP_COLUMNS.iter().position(|n| n == c) else {
                return Err(bad(
                    "target.columns",
                    c.clone(),
                    &format!("not a cusp column; one of {}", CUSP_COLUMNS.join(", ")),
                ));
            };
            if columns.contains(&k) {
                return Err(bad("target.columns", c.clone(), "named twice"));
            }
            columns.push(k);
        }
        let table = Table::parse(name, text, &format!("t,{}", spec.columns.join(",")))?;
        let kt = table.column("t")?;
        let ks: Vec<usize> = spec
            .columns
            .iter()
            .map(|c| table.column(c))
            .collect::<Result<_, _>>()?;
        let (mut t, mut values) = (Vec::new(), Vec::new());
        for row in table.rows() {
            let row = row?;
            let ti = table.finite(&row, kt)?;
            if let Some(&last) = t.last()
                && ti <= last
            {
                return Err(table
                    .rule(
                        row.line(),
                        format!("t = {ti} s after t = {last} s: times must increase strictly (sorted, no repeats)"),
                    )
                    .into());
            }
            if !(0.0..=duration).contains(&ti) {
                return Err(table
                    .rule(
                        row.line(),
                        format!(
                            "t = {ti} s lies outside the runs' 0 to {duration} s (`duration`; times in s)"
                        ),
                    )
                    .into());
            }
            let mut v = Vec::with_capacity(ks.len());
            for (&k, &c) in ks.iter().zip(&columns) {
                let x = table.finite(&row, k)?;
                // The cusp box is world mm in x, y, z; the medial cusp's
                // columns are y and z.
                let axis = [1, 2, 0, 1, 2][c];
                if !(cusp_box.0[axis]..=cusp_box.1[axis]).contains(&x) {
                    return Err(table
                        .rule(
                            row.line(),
                            format!(
                                "{} = {x} lies outside the model's cusp box [{}, {}] mm: are the positions in mm, in the model's frame?",
                                CUSP_COLUMNS[c], cusp_box.0[axis], cusp_box.1[axis]
                            ),
                        )
                        .into());
                }
                v.push(x);
            }
            t.push(ti);
            values.push(v);
        }
        if t.is_empty() {
            return Err(bad(
                "target.file",
                name.into(),
                "the file has no observation rows",
            ));
        }
        Ok(Self {
            t,
            columns,
            values,
            noise_mm: spec.noise_mm,
        })
    }

    /// Number of observed coordinates.
    pub fn len(&self) -> usize {
        self.t.len() * self.columns.len()
    }

    /// Whether it observes nothing (never, once parsed).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The Gaussian log likelihood of a run's output rows (in time order):
    /// the run's cusps, linearly interpolated between rows to the target's
    /// times, against the observations. `None` if the rows do not cover the
    /// target's times (a run that stopped early).
    pub fn log_likelihood(&self, rows: &[(f64, [f64; 5])]) -> Option<f64> {
        let s = self.noise_mm;
        let norm = -(self.len() as f64) * (s * (2.0 * std::f64::consts::PI).sqrt()).ln();
        let mut sum = 0.0;
        let mut j = 0;
        for (ti, obs) in self.t.iter().zip(&self.values) {
            while j + 1 < rows.len() && rows[j + 1].0 < *ti {
                j += 1;
            }
            let (a, b) = (rows.get(j)?, rows.get(j + 1).unwrap_or(rows.get(j)?));
            if *ti < a.0 - 1e-9 || *ti > b.0 + 1e-9 {
                return None;
            }
            let f = if b.0 > a.0 {
                (ti - a.0) / (b.0 - a.0)
            } else {
                0.0
            };
            for (&c, o) in self.columns.iter().zip(obs) {
                let sim = a.1[c] + f * (b.1[c] - a.1[c]);
                sum += ((o - sim) / s).powi(2);
            }
        }
        Some(norm - 0.5 * sum)
    }
}

/// A run's output row as the likelihood reads it.
pub fn row(o: &Observation) -> (f64, [f64; 5]) {
    (o.t, o.cusps())
}

/// A synthetic target from a run's trajectory.csv (file `name`, text
/// `text`): the rows every `every` s (on the trajectory's grid), the
/// `columns`, each value plus Gaussian noise of `noise_mm` (seeded). The
/// text starts with comment lines saying it is synthetic and how it was
/// made; it reads back with [`Target::parse`].
pub fn synthetic_target(
    name: &str,
    text: &str,
    columns: &[String],
    every: f64,
    noise_mm: f64,
    seed: u64,
) -> Result<String, MillInferError> {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let bad = |key: &str, value: String, rule: &str| target_error(name, key, value, rule);
    if !(every.is_finite() && every > 0.0) {
        return Err(bad(
            "--every",
            every.to_string(),
            "must be a positive interval, s",
        ));
    }
    if !(0.0..=10.0).contains(&noise_mm) {
        return Err(bad(
            "--noise",
            noise_mm.to_string(),
            "must lie in [0, 10] mm",
        ));
    }
    let table = Table::parse(name, text, "trajectory.csv's header")?;
    let kt = table.column("t")?;
    let mut ks = Vec::new();
    for c in columns {
        if !CUSP_COLUMNS.contains(&c.as_str()) {
            return Err(bad(
                "--columns",
                c.clone(),
                &format!("not a cusp column; one of {}", CUSP_COLUMNS.join(", ")),
            ));
        }
        ks.push(table.column(c)?);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for row in table.rows() {
        let row = row?;
        let t = table.finite(&row, kt)?;
        // Rows at multiples of `every` (to a microsecond).
        if (t - (t / every).round() * every).abs() > 1e-6 {
            continue;
        }
        let mut r = vec![t];
        for &k in &ks {
            let e: f64 = StandardNormal.sample(&mut rng);
            r.push(table.finite(&row, k)? + noise_mm * e);
        }
        rows.push(r);
    }
    let mut header = vec!["t"];
    header.extend(columns.iter().map(String::as_str));
    let body = csv_table::write(&header, rows.iter().map(|r| r.iter().copied()));
    Ok(format!(
        "# SYNTHETIC: model output with added noise, not an observation.\n\
         # from {name}: every {every} s, Gaussian noise sd {noise_mm} mm (seed {seed}); units s, mm.\n{body}"
    ))
}

fn target_error(file: &str, key: &str, value: String, rule: &str) -> MillInferError {
    MillInferError::Target {
        file: file.to_owned(),
        key: key.to_owned(),
        value,
        rule: rule.to_owned(),
    }
}
