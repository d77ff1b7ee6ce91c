//! The data of a fit: the manifest, its units, and the tension traces
//! read and checked (docs/fit.md).

use super::*;

/// Units of a data set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Units {
    /// `s` or `ms`.
    pub time: String,
    /// `mN`, `N` or `g` (gram-force).
    pub tension: String,
    /// `mm`.
    pub length: String,
}

/// One recorded trace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TraceEntry {
    /// CSV file, relative to the manifest.
    pub file: String,
    /// Muscle length held, in `units.length`.
    pub muscle_length: f64,
    /// Stimulus frequency, Hz.
    pub frequency_hz: f64,
    /// Train onset, in `units.time`.
    pub train_start: f64,
    /// Train end, in `units.time`.
    pub train_stop: f64,
    /// Number of trains (default 1): repeated every `train_period`.
    #[serde(
        default = "crate::isometric::one_train",
        skip_serializing_if = "crate::isometric::is_one_train"
    )]
    pub trains: usize,
    /// Onset-to-onset interval of repeated trains, in `units.time`.
    #[serde(default, skip_serializing_if = "crate::isometric::is_zero")]
    pub train_period: f64,
}

/// The manifest of a data set (`manifest.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// True for generated data.
    pub synthetic: bool,
    /// Where the data come from.
    pub description: String,
    /// Units of the traces and conditions.
    pub units: Units,
    /// The traces.
    #[serde(rename = "trace")]
    pub traces: Vec<TraceEntry>,
}

/// Scale factors to mm, mN, s, or an error naming the key.
pub(super) fn unit_factors(file: &str, u: &Units) -> Result<(f64, f64, f64), FitError> {
    let time = match u.time.as_str() {
        "s" => 1.0,
        "ms" => 1e-3,
        other => {
            return Err(
                invalid(file, "units.time", other, "unknown unit (expected s or ms)").into(),
            );
        }
    };
    let tension = match u.tension.as_str() {
        "mN" => 1.0,
        "N" => 1e3,
        "g" => 9.806_65,
        other => {
            return Err(invalid(
                file,
                "units.tension",
                other,
                "unknown unit (expected mN, N or g)",
            )
            .into());
        }
    };
    let length = match u.length.as_str() {
        "mm" => 1.0,
        other => {
            return Err(invalid(file, "units.length", other, "unknown unit (expected mm)").into());
        }
    };
    Ok((time, tension, length))
}

/// A trace in model units (s, mN, mm).
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// File it came from.
    pub file: String,
    /// Muscle length, mm.
    pub muscle_length: f64,
    /// The train.
    pub stimulus: Stimulus,
    /// Sampling interval, s (samples start at 0).
    pub step: f64,
    /// Tension samples, mN.
    pub tension: Vec<f64>,
}

impl Trace {
    /// Sample times, s.
    pub fn times(&self) -> impl Iterator<Item = f64> + '_ {
        (0..self.tension.len()).map(|k| k as f64 * self.step)
    }
}

/// Parses one trace CSV (`time,tension`, header required, `#` comments),
/// converting to s and mN. Time must start at 0, be finite and uniformly
/// sampled; tension finite. Errors name the file and the line.
pub fn parse_trace(
    file: &str,
    text: &str,
    time_scale: f64,
    tension_scale: f64,
) -> Result<(f64, Vec<f64>), FitError> {
    let table = csv_table::Table::parse(file, text, "time,tension")?;
    let bad = |line: usize, rule: String| ModelError::Table(table.rule(line, rule));
    let hl = table.header_line();
    let (ti, fi) = (table.column("time")?, table.column("tension")?);
    let mut t = Vec::new();
    let mut f = Vec::new();
    let mut line_of = Vec::new();
    for row in table.rows() {
        let row = &row?;
        let line = row.line();
        let tv = table.finite(row, ti)? * time_scale;
        let fv = table.finite(row, fi)? * tension_scale;
        t.push(tv);
        f.push(fv);
        line_of.push(line);
    }
    let step = sampling_step(&t, |k, rule| bad(k.map_or(hl, |k| line_of[k]), rule))?;
    Ok((step, f))
}

/// The interval of sample times `t` (s): at least three samples, the first
/// at 0, increasing, uniform. `bad(k, rule)` is the error at sample `k`
/// (`None`: the trace as a whole).
fn sampling_step(
    t: &[f64],
    bad: impl Fn(Option<usize>, String) -> ModelError,
) -> Result<f64, FitError> {
    for (k, &tv) in t.iter().enumerate() {
        if k == 0 && tv.abs() > 1e-12 {
            return Err(bad(
                Some(0),
                format!("the first sample must be at time 0, not {tv} s"),
            )
            .into());
        }
        if k > 0 && !(tv > t[k - 1]) {
            return Err(bad(
                Some(k),
                format!("time {tv} s does not increase (previous {} s)", t[k - 1]),
            )
            .into());
        }
    }
    if t.len() < 3 {
        return Err(bad(None, "need at least three samples".into()).into());
    }
    let step = t[1] - t[0];
    for (k, &tv) in t.iter().enumerate() {
        if (tv - k as f64 * step).abs() > 1e-6 * step.max(1e-9) * (1.0 + k as f64).sqrt() + 1e-9 {
            return Err(bad(
                Some(k),
                format!("time {tv} s breaks the uniform sampling of {step} s"),
            )
            .into());
        }
    }
    Ok(step)
}

/// The largest tension a trace may hold, mN: 100 N, some 500 times the
/// largest force of a gastric muscle (biology.md); anything beyond is a
/// units mistake or garbage.
pub const MAX_TENSION_MN: f64 = 1e5;

/// Validates a manifest and reads its traces; `read(file)` returns a trace
/// file's text (relative to the manifest).
pub fn load_data(
    manifest_file: &str,
    manifest_text: &str,
    read: impl Fn(&str) -> Result<(String, String), FitError>,
) -> Result<(Manifest, Vec<Trace>), FitError> {
    let m: Manifest = mill_model::config::parse_toml(manifest_file, manifest_text)?;
    let (ts, fs, _) = unit_factors(manifest_file, &m.units)?;
    let traces = build_traces(manifest_file, &m, |_, e| {
        let (name, text) = read(&e.file)?;
        let (step, tension) = parse_trace(&name, &text, ts, fs)?;
        Ok((name, step, tension))
    })?;
    Ok((m, traces))
}

/// The data folder `dir`: its `manifest.toml` and the trace files it
/// names, each read within the text limit ([`mill_model::geometry::read_source`]);
/// a trace that cannot be read is named by the manifest's `trace.file`.
pub fn read_data(dir: &std::path::Path) -> Result<(Manifest, Vec<Trace>), FitError> {
    use mill_model::geometry::read_source;
    let manifest = read_source(&dir.join("manifest.toml"))?;
    load_data(&manifest.name, &manifest.text, |f| {
        read_source(&dir.join(f))
            .map(|s| (s.name, s.text))
            .map_err(|e| invalid(&manifest.name, "trace.file", f, &e.to_string()).into())
    })
}

/// A trace given as arrays, in s, mN and mm (what the Python package
/// passes: no manifest or CSV text is written for it).
#[derive(Debug, Clone, PartialEq)]
pub struct SampledTrace {
    /// Its name, in messages (`entry.file` is not read).
    pub name: String,
    /// The length held and the stimulus, in s, mm and Hz.
    pub entry: TraceEntry,
    /// Sample times, s: from 0, uniform.
    pub t: Vec<f64>,
    /// Tension samples, mN.
    pub tension: Vec<f64>,
}

/// The traces of `given` (named `source` in errors) under the rules of
/// [`load_data`]: each sample finite, the times from 0 and uniform.
pub fn traces_from_samples(source: &str, given: Vec<SampledTrace>) -> Result<Vec<Trace>, FitError> {
    let m = Manifest {
        synthetic: false,
        description: format!("traces given as arrays ({source})"),
        units: Units {
            time: "s".into(),
            tension: "mN".into(),
            length: "mm".into(),
        },
        traces: given.iter().map(|g| g.entry.clone()).collect(),
    };
    build_traces(source, &m, |i, _| {
        let g = &given[i];
        let name = format!("{source}: trace[{i}] ({})", g.name);
        let bad = |k: Option<usize>, rule: String| {
            invalid(
                &name,
                &k.map_or("t".into(), |k| format!("t[{k}]")),
                "",
                &rule,
            )
        };
        if g.t.len() != g.tension.len() {
            return Err(bad(
                None,
                format!("has {} samples, tension {}", g.t.len(), g.tension.len()),
            )
            .into());
        }
        if let Some(k) = g.t.iter().chain(&g.tension).position(|v| !v.is_finite()) {
            let (what, k) = if k < g.t.len() {
                ("t", k)
            } else {
                ("tension", k - g.t.len())
            };
            return Err(
                invalid(&name, &format!("{what}[{k}]"), "", "is not a finite number").into(),
            );
        }
        let step = sampling_step(&g.t, bad)?;
        Ok((name, step, g.tension.clone()))
    })
}

/// The traces of manifest `m` (named `manifest_file`), each entry checked,
/// its samples from `samples(i, entry)`: (name, step s, tension mN).
fn build_traces(
    manifest_file: &str,
    m: &Manifest,
    samples: impl Fn(usize, &TraceEntry) -> Result<(String, f64, Vec<f64>), FitError>,
) -> Result<Vec<Trace>, FitError> {
    let (ts, _, ls) = unit_factors(manifest_file, &m.units)?;
    if m.traces.is_empty() {
        return Err(invalid(manifest_file, "trace", "[]", "needs at least one [[trace]]").into());
    }
    let mut traces = Vec::new();
    for (i, e) in m.traces.iter().enumerate() {
        let key = |k: &str| format!("trace[{i}].{k}");
        for (k, v) in [
            ("muscle_length", e.muscle_length),
            ("frequency_hz", e.frequency_hz),
        ] {
            mill_model::config::positive(manifest_file, &key(k), v, "")?;
        }
        if !(e.train_start.is_finite()
            && e.train_start >= 0.0
            && e.train_stop.is_finite()
            && e.train_stop > e.train_start)
        {
            return Err(invalid(
                manifest_file,
                &key("train_stop"),
                e.train_stop,
                "the train needs 0 <= train_start < train_stop",
            )
            .into());
        }
        let (name, step, tension) = samples(i, e)?;
        let end = step * tension.len().saturating_sub(1) as f64;
        if e.train_start * ts >= end {
            return Err(invalid(
                manifest_file,
                &key("train_start"),
                e.train_start,
                &format!(
                    "the stimulus train starts at {} s, not before the end of {name} ({end} s): \
                     the train lies outside the trace (check [units] time = \"{}\")",
                    e.train_start * ts,
                    m.units.time
                ),
            )
            .into());
        }
        if let Some(k) = tension.iter().position(|v| v.abs() > MAX_TENSION_MN) {
            return Err(invalid(
                manifest_file,
                &key("file"),
                &e.file,
                &format!(
                    "{name}: sample {} has a tension of {:e} mN, beyond the {MAX_TENSION_MN} mN (100 N) \
                     no gastric muscle comes near (check [units] tension = \"{}\")",
                    k + 1,
                    tension[k],
                    m.units.tension
                ),
            ).into());
        }
        traces.push(Trace {
            file: name,
            muscle_length: e.muscle_length * ls,
            stimulus: Stimulus {
                trains: e.trains,
                period: e.train_period * ts,
                ..Stimulus::single(e.frequency_hz, e.train_start * ts, e.train_stop * ts)
            },
            step,
            tension,
        });
    }
    Ok(traces)
}
