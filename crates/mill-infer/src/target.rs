//! What an inference is fitted to: observed cusp positions over time, in
//! the columns of a run's trajectory.csv, with a stated measurement noise
//! ([`Trajectory`]); or a chewing stated by class and metrics within
//! tolerances ([`Chewing`]).

use crate::MillInferError;
use csv_table::Table;
use mill_model::model::{CUSP_COLUMNS, Observation};
use serde::{Deserialize, Serialize};

pub use crate::chewing::{Chewing, ChewingSpec, Tolerance};
pub use crate::track::{Camera, CameraSpec, TrackSpec, View};

/// The `[target]` table of an inference file: a trajectory (it has a
/// `file`), a 2-D track from an image (a `file` and a `view`) or a chewing
/// (`class` and/or `[target.metrics]`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum TargetSpec {
    /// Observed cusp positions with a stated noise: a likelihood.
    Trajectory(TrajectorySpec),
    /// Observed image positions of the cusps, scale and offset unknown.
    Track(TrackSpec),
    /// A class and metrics within tolerances: a distance (ABC).
    Chewing(ChewingSpec),
}

impl TargetSpec {
    /// Reads the `[target]` table (errors as TOML's, naming the key).
    pub(crate) fn from_value(v: toml::Value) -> Result<Self, toml::de::Error> {
        if v.get("view").is_some() {
            v.try_into().map(Self::Track)
        } else if v.get("file").is_some() {
            v.try_into().map(Self::Trajectory)
        } else {
            v.try_into().map(Self::Chewing)
        }
    }
}

/// What an inference's runs are compared with, checked.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// Observed cusp positions, or their image positions (a track).
    Trajectory(Trajectory),
    /// A class and metrics within tolerances.
    Chewing(Chewing),
}

impl Target {
    /// The trajectory, if it is one.
    pub fn trajectory(&self) -> Option<&Trajectory> {
        match self {
            Self::Trajectory(t) => Some(t),
            Self::Chewing(_) => None,
        }
    }
}

/// A trajectory target's table: `file`, `columns`, `noise_mm`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectorySpec {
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

/// An observed trajectory, checked: cusp positions (mm), or a track's
/// image positions (with its [`Camera`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Observation times, s, strictly increasing.
    pub t: Vec<f64>,
    /// Which coordinates: indices into [`CUSP_COLUMNS`], or into
    /// [`TRACK_COLUMNS`] for a track.
    pub columns: Vec<usize>,
    /// Observed values, one row per time, one value per column (mm, or the
    /// image's units).
    pub values: Vec<Vec<f64>>,
    /// Measurement noise (sd), in the values' unit.
    pub noise: f64,
    /// For a track: the view and the priors of its scale and offsets.
    pub camera: Option<Camera>,
    /// Whether the file's comment lines say SYNTHETIC (as every target
    /// made by [`synthetic_target`] does).
    pub synthetic: bool,
}

/// A track's columns: each cusp's two image coordinates.
pub const TRACK_COLUMNS: [&str; 4] = ["medial_u", "medial_v", "lateral_u", "lateral_v"];

impl Trajectory {
    /// Reads and checks the file `name` (text `text`) for `spec`; `duration`
    /// and the cusp box bound what a run can be compared with.
    pub fn parse(
        name: &str,
        text: &str,
        spec: &TrajectorySpec,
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
        let columns = column_indices(name, "target.columns", &spec.columns, &CUSP_COLUMNS, "cusp")?;
        let (t, values) = read_rows(name, text, &spec.columns, duration, |k, x| {
            // The cusp box is world mm in x, y, z; the medial cusp's
            // columns are y and z.
            let c = columns[k];
            let axis = [1, 2, 0, 1, 2][c];
            (!(cusp_box.0[axis]..=cusp_box.1[axis]).contains(&x)).then(|| {
                format!(
                    "{} = {x} lies outside the model's cusp box [{}, {}] mm: are the positions in mm, in the model's frame?",
                    CUSP_COLUMNS[c], cusp_box.0[axis], cusp_box.1[axis]
                )
            })
        })?;
        Ok(Self {
            t,
            columns,
            values,
            noise: spec.noise_mm,
            camera: None,
            synthetic: says_synthetic(text),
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

    /// The column names, as in the file.
    pub fn column_names(&self) -> Vec<&'static str> {
        let names: &[&'static str] = if self.camera.is_some() {
            &TRACK_COLUMNS
        } else {
            &CUSP_COLUMNS
        };
        self.columns.iter().map(|&c| names[c]).collect()
    }

    /// Column `c`'s value predicted from a run's cusps and, for a track,
    /// the camera's `nuisance` values (scale, offset_u, offset_v).
    pub fn predicted(&self, c: usize, cusps: &[f64; 5], nuisance: &[f64]) -> f64 {
        match &self.camera {
            None => cusps[c],
            Some(cam) => cam.view.project(c, cusps, nuisance, &cam.reference),
        }
    }

    /// The Gaussian log likelihood of a run's output rows (in time order):
    /// the run's cusps, linearly interpolated between rows to the target's
    /// times (and, for a track, projected with the camera's `nuisance`
    /// values), against the observations. `None` if the rows do not cover
    /// the target's times (a run that stopped early).
    pub fn log_likelihood(&self, rows: &[(f64, [f64; 5])], nuisance: &[f64]) -> Option<f64> {
        let mut acc = self.accumulate(nuisance);
        acc.add(rows, true)?;
        Some(acc.value())
    }

    /// [`Trajectory::log_likelihood`] summed as a run's rows come: the
    /// running value only falls as rows are added, and ends at the full
    /// one to the bit (the same terms in the same order), so a run whose
    /// running value is below what the caller needs may stop there.
    pub fn accumulate<'a>(&'a self, nuisance: &'a [f64]) -> Accumulated<'a> {
        let s = self.noise;
        Accumulated {
            target: self,
            nuisance,
            norm: -(self.len() as f64) * (s * (2.0 * std::f64::consts::PI).sqrt()).ln(),
            sum: 0.0,
            next: 0,
            j: 0,
        }
    }
}

/// A Gaussian log likelihood being summed over a run's rows
/// ([`Trajectory::accumulate`]).
#[derive(Debug, Clone)]
pub struct Accumulated<'a> {
    target: &'a Trajectory,
    nuisance: &'a [f64],
    norm: f64,
    /// Squared standardised residuals so far.
    sum: f64,
    /// The next target time to add.
    next: usize,
    /// The row at or before it.
    j: usize,
}

impl Accumulated<'_> {
    /// Adds the target times that `rows` (all the run's rows so far, in
    /// time order) bracket; with `complete`, every remaining one (`None`
    /// if the rows do not cover them).
    pub fn add(&mut self, rows: &[(f64, [f64; 5])], complete: bool) -> Option<()> {
        let tr = self.target;
        let s = tr.noise;
        while let Some(ti) = tr.t.get(self.next) {
            // A later row may still come and bracket ti more closely.
            if !complete && rows.last().is_none_or(|r| r.0 < *ti) {
                break;
            }
            let j = &mut self.j;
            while *j + 1 < rows.len() && rows[*j + 1].0 < *ti {
                *j += 1;
            }
            let (a, b) = (rows.get(*j)?, rows.get(*j + 1).unwrap_or(rows.get(*j)?));
            if *ti < a.0 - 1e-9 || *ti > b.0 + 1e-9 {
                return None;
            }
            let f = if b.0 > a.0 {
                (ti - a.0) / (b.0 - a.0)
            } else {
                0.0
            };
            let cusps: [f64; 5] = std::array::from_fn(|k| a.1[k] + f * (b.1[k] - a.1[k]));
            for (&c, o) in tr.columns.iter().zip(&tr.values[self.next]) {
                self.sum += ((o - tr.predicted(c, &cusps, self.nuisance)) / s).powi(2);
            }
            self.next += 1;
        }
        Some(())
    }

    /// The log likelihood of the times added so far (with the whole
    /// target's normalisation): an upper bound of the full one.
    pub fn value(&self) -> f64 {
        self.norm - 0.5 * self.sum
    }
}

/// The rows of a target file (`name`, text `text`): `t` (s, strictly
/// increasing, within the runs' `duration`) and `columns` (finite, and
/// passing `check(column index, value)`, which says what is wrong).
pub(crate) fn read_rows(
    name: &str,
    text: &str,
    columns: &[String],
    duration: f64,
    check: impl Fn(usize, f64) -> Option<String>,
) -> Result<(Vec<f64>, Vec<Vec<f64>>), MillInferError> {
    let table = Table::parse(name, text, &format!("t,{}", columns.join(",")))?;
    let kt = table.column("t")?;
    let ks: Vec<usize> = columns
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
        for (j, &k) in ks.iter().enumerate() {
            let x = table.finite(&row, k)?;
            if let Some(rule) = check(j, x) {
                return Err(table.rule(row.line(), rule).into());
            }
            v.push(x);
        }
        t.push(ti);
        values.push(v);
    }
    if t.is_empty() {
        return Err(target_error(
            name,
            "target.file",
            name.into(),
            "the file has no observation rows",
        ));
    }
    Ok((t, values))
}

/// A run's output row as the likelihood reads it.
pub fn row(o: &Observation) -> (f64, [f64; 5]) {
    (o.t, o.cusps())
}

/// A synthetic target from a run's trajectory.csv (file `name`, text
/// `text`): the rows every `every` s (on the trajectory's grid), the
/// `columns`, each value plus Gaussian noise of `noise_mm` (seeded). The
/// text starts with comment lines saying it is synthetic and how it was
/// made; it reads back with [`Trajectory::parse`].
pub fn synthetic_target(
    name: &str,
    text: &str,
    columns: &[String],
    every: f64,
    noise_mm: f64,
    seed: u64,
) -> Result<String, MillInferError> {
    let bad = |key: &str, value: String, rule: &str| target_error(name, key, value, rule);
    if !(0.0..=10.0).contains(&noise_mm) {
        return Err(bad(
            "--noise",
            noise_mm.to_string(),
            "must lie in [0, 10] mm",
        ));
    }
    let ks = column_indices(name, "--columns", columns, &CUSP_COLUMNS, "cusp")?;
    let body = synthesize(name, text, columns, every, noise_mm, seed, |j, c, _| {
        c[ks[j]]
    })?;
    Ok(format!(
        "# SYNTHETIC: model output with added noise, not an observation.\n\
         # from {name}: every {every} s, Gaussian noise sd {noise_mm} mm (seed {seed}); units s, mm.\n{body}"
    ))
}

/// A synthetic 2-D track (a [`TrackSpec`](crate::TrackSpec)'s file) from
/// a run's trajectory.csv: the cusps seen in `view` with `camera` = (scale,
/// offset_u, offset_v) about the reference of its first row (the rest a
/// run starts from), image units, plus Gaussian noise of `noise` image
/// units (seeded); otherwise as [`synthetic_target`].
#[allow(clippy::too_many_arguments)]
pub fn synthetic_track(
    name: &str,
    text: &str,
    columns: &[String],
    every: f64,
    noise: f64,
    seed: u64,
    view: crate::View,
    camera: [f64; 3],
) -> Result<String, MillInferError> {
    let bad = |key: &str, value: String, rule: &str| target_error(name, key, value, rule);
    if !(noise.is_finite() && noise >= 0.0) {
        return Err(bad(
            "--noise",
            noise.to_string(),
            "must be a standard deviation of at least 0, image units",
        ));
    }
    if !(camera.iter().all(|v| v.is_finite()) && camera[0] > 0.0) {
        return Err(bad(
            "--camera",
            format!("{camera:?}"),
            "scale (image units per mm, positive), offset_u, offset_v: finite numbers",
        ));
    }
    let ks = column_indices(name, "--columns", columns, &TRACK_COLUMNS, "track")?;
    let body = synthesize(name, text, columns, every, noise, seed, |j, c, rest| {
        view.project(ks[j], c, &camera, &crate::track::reference(rest))
    })?;
    Ok(format!(
        "# SYNTHETIC: model output seen in a {view} view (scale {} per mm, offsets {}, {}) with added noise, not an observation.\n\
         # from {name}: every {every} s, Gaussian noise sd {noise} image units (seed {seed}); units s and image units.\n{body}",
        camera[0], camera[1], camera[2]
    ))
}

/// The rows of a trajectory.csv (`name`, text `text`) every `every` s (on
/// its grid), each of `columns` as `value(column index, cusps, the first
/// row's cusps)` plus seeded Gaussian noise of sd `noise`, as CSV text.
fn synthesize(
    name: &str,
    text: &str,
    columns: &[String],
    every: f64,
    noise: f64,
    seed: u64,
    value: impl Fn(usize, &[f64; 5], &[f64; 5]) -> f64,
) -> Result<String, MillInferError> {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    if !(every.is_finite() && every > 0.0) {
        return Err(target_error(
            name,
            "--every",
            every.to_string(),
            "must be a positive interval, s",
        ));
    }
    let table = Table::parse(name, text, "trajectory.csv's header")?;
    let kt = table.column("t")?;
    let kc: Vec<usize> = CUSP_COLUMNS
        .iter()
        .map(|c| table.column(c))
        .collect::<Result<_, _>>()?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut first = None;
    for row in table.rows() {
        let row = row?;
        let t = table.finite(&row, kt)?;
        let mut cusps = [0.0; 5];
        for (c, &k) in cusps.iter_mut().zip(&kc) {
            *c = table.finite(&row, k)?;
        }
        let first = *first.get_or_insert(cusps);
        // Rows at multiples of `every` (to a microsecond).
        if (t - (t / every).round() * every).abs() > 1e-6 {
            continue;
        }
        let mut r = vec![t];
        for j in 0..columns.len() {
            let e: f64 = StandardNormal.sample(&mut rng);
            r.push(value(j, &cusps, &first) + noise * e);
        }
        rows.push(r);
    }
    let mut header = vec!["t"];
    header.extend(columns.iter().map(String::as_str));
    Ok(csv_table::write(
        &header,
        rows.iter().map(|r| r.iter().copied()),
    ))
}

/// The indices in `known` of `columns` (key `key` of `file`): at least
/// one, each a `what` column (cusp, track), none twice.
pub(crate) fn column_indices(
    file: &str,
    key: &str,
    columns: &[String],
    known: &[&str],
    what: &str,
) -> Result<Vec<usize>, MillInferError> {
    let bad = |value: String, rule: &str| target_error(file, key, value, rule);
    if columns.is_empty() {
        return Err(bad(
            "[]".into(),
            &format!("name at least one {what} column"),
        ));
    }
    let mut ks = Vec::new();
    for c in columns {
        let Some(k) = known.iter().position(|n| n == c) else {
            return Err(bad(
                c.clone(),
                &format!("not a {what} column; one of {}", known.join(", ")),
            ));
        };
        if ks.contains(&k) {
            return Err(bad(c.clone(), "named twice"));
        }
        ks.push(k);
    }
    Ok(ks)
}

/// Whether a target file's `#` comment lines say SYNTHETIC.
pub(crate) fn says_synthetic(text: &str) -> bool {
    text.lines()
        .take_while(|l| l.starts_with('#'))
        .any(|l| l.contains("SYNTHETIC"))
}

pub(crate) fn target_error(file: &str, key: &str, value: String, rule: &str) -> MillInferError {
    MillInferError::Target {
        file: file.to_owned(),
        key: key.to_owned(),
        value,
        rule: rule.to_owned(),
    }
}
