//! Fitting the muscle model to isometric tension recordings (seed, section 2):
//! gm1 held at several lengths, its nerve stimulated at several frequencies,
//! the tension recorded; all traces fitted jointly.
//!
//! * Data: a manifest TOML ([`Manifest`]) beside one CSV per trace
//!   (`time,tension`), see docs/fit.md.
//! * The problem ([`Gm1Fit`], an [`lsq::Problem`]): log-parameters of the
//!   free muscle and activation parameters; residuals = data - model - a
//!   linear baseline per trace (offset and slope, solved exactly for every
//!   parameter vector: the drift of a transducer); traces evaluated in
//!   parallel (rayon).
//! * The solver: [`lsq::LevenbergMarquardt`], from several starts.
//! * Synthetic fixtures: [`make_fixtures`].

use crate::ModelError;
use crate::config::{invalid, parse_toml};
use crate::isometric::{Isometric, IsometricConfig, Stimulus};
use crate::pattern::SplitMix64;
use activation::{ActivationParams, DriveParams};
use muscle_hill::HillParams;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;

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
fn unit_factors(file: &str, u: &Units) -> Result<(f64, f64, f64), ModelError> {
    let time = match u.time.as_str() {
        "s" => 1.0,
        "ms" => 1e-3,
        other => {
            return Err(invalid(
                file,
                "units.time",
                other,
                "unknown unit (expected s or ms)",
            ));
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
            ));
        }
    };
    let length = match u.length.as_str() {
        "mm" => 1.0,
        other => {
            return Err(invalid(
                file,
                "units.length",
                other,
                "unknown unit (expected mm)",
            ));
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
) -> Result<(f64, Vec<f64>), ModelError> {
    let bad = |line: usize, rule: String| invalid(&format!("{file}:{line}"), "row", "", &rule);
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (hl, header) = lines
        .next()
        .ok_or_else(|| bad(1, "empty file: expected the header `time,tension`".into()))?;
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let (Some(ti), Some(fi)) = (
        cols.iter().position(|c| *c == "time"),
        cols.iter().position(|c| *c == "tension"),
    ) else {
        return Err(bad(
            hl,
            format!("missing column: the header `{header}` needs `time` and `tension`"),
        ));
    };
    let mut t = Vec::new();
    let mut f = Vec::new();
    let mut line_of = Vec::new();
    for (line, row) in lines {
        let fields: Vec<&str> = row.split(',').map(str::trim).collect();
        if fields.len() != cols.len() {
            return Err(bad(
                line,
                format!("expected {} fields, found {}", cols.len(), fields.len()),
            ));
        }
        let num = |k: usize, name: &str| -> Result<f64, ModelError> {
            let v: f64 = fields[k]
                .parse()
                .map_err(|_| bad(line, format!("{name} `{}` is not a number", fields[k])))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(bad(line, format!("{name} is {v}, not a finite number")))
            }
        };
        let tv = num(ti, "time")? * time_scale;
        let fv = num(fi, "tension")? * tension_scale;
        if let Some(&prev) = t.last() {
            if !(tv > prev) {
                return Err(bad(
                    line,
                    format!("time {tv} s does not increase (previous {prev} s)"),
                ));
            }
        } else if tv.abs() > 1e-12 {
            return Err(bad(
                line,
                format!("the first sample must be at time 0, not {tv} s"),
            ));
        }
        t.push(tv);
        f.push(fv);
        line_of.push(line);
    }
    if t.len() < 3 {
        return Err(bad(hl, "need at least three samples".into()));
    }
    let step = t[1] - t[0];
    for (k, &tv) in t.iter().enumerate() {
        if (tv - k as f64 * step).abs() > 1e-6 * step.max(1e-9) * (1.0 + k as f64).sqrt() + 1e-9 {
            return Err(bad(
                line_of[k],
                format!("time {tv} s breaks the uniform sampling of {step} s"),
            ));
        }
    }
    Ok((step, f))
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
    read: impl Fn(&str) -> Result<(String, String), ModelError>,
) -> Result<(Manifest, Vec<Trace>), ModelError> {
    let m: Manifest = crate::config::parse_toml(manifest_file, manifest_text)?;
    let (ts, fs, ls) = unit_factors(manifest_file, &m.units)?;
    if m.traces.is_empty() {
        return Err(invalid(
            manifest_file,
            "trace",
            "[]",
            "needs at least one [[trace]]",
        ));
    }
    let mut traces = Vec::new();
    for (i, e) in m.traces.iter().enumerate() {
        let key = |k: &str| format!("trace[{i}].{k}");
        for (k, v) in [
            ("muscle_length", e.muscle_length),
            ("frequency_hz", e.frequency_hz),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(manifest_file, &key(k), v, "must be finite and > 0"));
            }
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
            ));
        }
        let (name, text) = read(&e.file)?;
        let (step, tension) = parse_trace(&name, &text, ts, fs)?;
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
            ));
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
            ));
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
    Ok((m, traces))
}

/// A fitted (or fixed) parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Param {
    /// `f_max`, mN.
    #[serde(rename = "f_max")]
    FMax,
    /// `l_c0`, mm (the PE rest length is tied to it).
    #[serde(rename = "l_c0")]
    LC0,
    /// `v0`, mm/s.
    #[serde(rename = "v0")]
    V0,
    /// `series.rest_length`, mm.
    #[serde(rename = "series.rest_length")]
    LS0,
    /// `series.k1`, mN.
    #[serde(rename = "series.k1")]
    SeriesK1,
    /// `series.k2`.
    #[serde(rename = "series.k2")]
    SeriesK2,
    /// `parallel.k1`, mN.
    #[serde(rename = "parallel.k1")]
    ParallelK1,
    /// `parallel.k2`.
    #[serde(rename = "parallel.k2")]
    ParallelK2,
    /// `tau_a`, s.
    #[serde(rename = "activation.tau_a")]
    TauA,
    /// `tau_e`, s.
    #[serde(rename = "activation.tau_e")]
    TauE,
    /// `f_ref_hz`, Hz: a convention, confounded with `f_max` (only `f_max / f_ref^2`
    /// enters); kept in the identifiability analysis to show it.
    #[serde(rename = "drive.f_ref_hz")]
    FRef,
    /// The exponent `p` of the drive `n^p`.
    #[serde(rename = "activation.facilitation")]
    Exponent,
    /// `k_f`: gain of the facilitation state.
    #[serde(rename = "activation.facilitation_state.gain")]
    FacGain,
    /// `tau_f`, s.
    #[serde(rename = "activation.facilitation_state.tau")]
    FacTau,
    /// `k_x`: gain of the augmentation state.
    #[serde(rename = "activation.augmentation.gain")]
    AugGain,
    /// `tau_x`, s.
    #[serde(rename = "activation.augmentation.tau")]
    AugTau,
}

impl Param {
    /// Every parameter.
    pub const ALL: [Param; 11] = [
        Param::FMax,
        Param::LC0,
        Param::V0,
        Param::LS0,
        Param::SeriesK1,
        Param::SeriesK2,
        Param::ParallelK1,
        Param::ParallelK2,
        Param::TauA,
        Param::TauE,
        Param::FRef,
    ];

    /// The parameters of the transform beyond eq. (4): fitted when listed
    /// in `free` (the start must have their table), else left as they are.
    pub const TRANSFORM: [Param; 5] = [
        Param::Exponent,
        Param::FacGain,
        Param::FacTau,
        Param::AugGain,
        Param::AugTau,
    ];

    /// Name as in the parameter files.
    pub fn name(self) -> &'static str {
        match self {
            Param::FMax => "f_max",
            Param::LC0 => "l_c0",
            Param::V0 => "v0",
            Param::LS0 => "series.rest_length",
            Param::SeriesK1 => "series.k1",
            Param::SeriesK2 => "series.k2",
            Param::ParallelK1 => "parallel.k1",
            Param::ParallelK2 => "parallel.k2",
            Param::TauA => "activation.tau_a",
            Param::TauE => "activation.tau_e",
            Param::FRef => "drive.f_ref_hz",
            Param::Exponent => "activation.facilitation",
            Param::FacGain => "activation.facilitation_state.gain",
            Param::FacTau => "activation.facilitation_state.tau",
            Param::AugGain => "activation.augmentation.gain",
            Param::AugTau => "activation.augmentation.tau",
        }
    }

    /// Its value in a parameter set.
    pub fn get(self, s: &ParamSet) -> f64 {
        match self {
            Param::FMax => s.muscle.f_max,
            Param::LC0 => s.muscle.l_c0,
            Param::V0 => s.muscle.v0,
            Param::LS0 => s.muscle.series.rest_length,
            Param::SeriesK1 => s.muscle.series.k1,
            Param::SeriesK2 => s.muscle.series.k2,
            Param::ParallelK1 => s.muscle.parallel.k1,
            Param::ParallelK2 => s.muscle.parallel.k2,
            Param::TauA => s.activation.tau_a,
            Param::TauE => s.activation.tau_e,
            Param::FRef => s.drive.f_ref_hz,
            Param::Exponent => s.activation.facilitation,
            // NaN when the set has no such state: not a number one can fit.
            Param::FacGain => s.activation.facilitation_state.map_or(f64::NAN, |f| f.gain),
            Param::FacTau => s.activation.facilitation_state.map_or(f64::NAN, |f| f.tau),
            Param::AugGain => s.activation.augmentation.map_or(f64::NAN, |a| a.gain),
            Param::AugTau => s.activation.augmentation.map_or(f64::NAN, |a| a.tau),
        }
    }

    /// Physiological bounds `(lower, upper)` the fit keeps to (in model units):
    /// wide, but they keep the forward model inside RK4's stability region.
    pub fn bounds(self) -> (f64, f64) {
        match self {
            Param::FMax => (1.0, 1e5),
            Param::LC0 => (0.5, 100.0),
            Param::V0 => (0.1, 1000.0),
            Param::LS0 => (0.05, 50.0),
            Param::SeriesK1 | Param::ParallelK1 => (1e-3, 1e4),
            Param::SeriesK2 | Param::ParallelK2 => (0.5, 60.0),
            Param::TauA => (0.01, 10.0),
            Param::TauE => (0.005, 10.0),
            Param::FRef => (0.1, 1000.0),
            Param::Exponent => (0.2, 5.0),
            Param::FacGain | Param::AugGain => (1e-4, 100.0),
            Param::FacTau | Param::AugTau => (0.01, 100.0),
        }
    }

    /// Sets it (the PE rest length follows `l_c0`).
    pub fn set(self, s: &mut ParamSet, v: f64) {
        match self {
            Param::FMax => s.muscle.f_max = v,
            Param::LC0 => {
                s.muscle.l_c0 = v;
                s.muscle.parallel.rest_length = v;
            }
            Param::V0 => s.muscle.v0 = v,
            Param::LS0 => s.muscle.series.rest_length = v,
            Param::SeriesK1 => s.muscle.series.k1 = v,
            Param::SeriesK2 => s.muscle.series.k2 = v,
            Param::ParallelK1 => s.muscle.parallel.k1 = v,
            Param::ParallelK2 => s.muscle.parallel.k2 = v,
            Param::TauA => s.activation.tau_a = v,
            Param::TauE => s.activation.tau_e = v,
            Param::FRef => s.drive.f_ref_hz = v,
            Param::Exponent => s.activation.facilitation = v,
            Param::FacGain => {
                if let Some(f) = s.activation.facilitation_state.as_mut() {
                    f.gain = v;
                }
            }
            Param::FacTau => {
                if let Some(f) = s.activation.facilitation_state.as_mut() {
                    f.tau = v;
                }
            }
            Param::AugGain => {
                if let Some(a) = s.activation.augmentation.as_mut() {
                    a.gain = v;
                }
            }
            Param::AugTau => {
                if let Some(a) = s.activation.augmentation.as_mut() {
                    a.tau = v;
                }
            }
        }
    }
}

/// Everything the isometric forward model needs besides the protocol.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamSet {
    /// Eqs. (1)-(3).
    pub muscle: HillParams,
    /// Eq. (4).
    pub activation: ActivationParams,
    /// Spikes to drive (fixed: `f_ref` is a convention, confounded with `f_max`).
    pub drive: DriveParams,
}

/// The joint fit of all traces, as an [`lsq::Problem`] in log-parameters.
pub struct Gm1Fit<'a> {
    traces: &'a [Trace],
    base: ParamSet,
    free: Vec<Param>,
    dt: f64,
    /// Asked before every evaluation of the residuals: true stops the fit.
    stop: Option<&'a (dyn Fn() -> bool + Sync)>,
    /// Whether `stop` has said so.
    stopped: std::sync::atomic::AtomicBool,
}

impl<'a> Gm1Fit<'a> {
    /// `free` parameters are fitted; the others stay at their values in `base`.
    pub fn new(traces: &'a [Trace], base: ParamSet, free: Vec<Param>, dt: f64) -> Self {
        Self {
            traces,
            base,
            free,
            dt,
            stop: None,
            stopped: std::sync::atomic::AtomicBool::new(false),
        }
    }

    /// This fit, stopped at its next evaluation of the residuals once
    /// `stop()` is true (a finer grain than an iteration: one evaluation
    /// simulates every trace once).
    pub fn with_stop(self, stop: &'a (dyn Fn() -> bool + Sync)) -> Self {
        Self {
            stop: Some(stop),
            ..self
        }
    }

    /// The free parameters.
    pub fn free(&self) -> &[Param] {
        &self.free
    }

    /// The parameter set at log-parameters `p`.
    pub fn params_at(&self, p: &[f64]) -> ParamSet {
        let mut s = self.base;
        for (par, v) in self.free.iter().zip(p) {
            par.set(&mut s, v.exp());
        }
        s
    }

    /// Log-parameters of a set.
    pub fn log_params(&self, s: &ParamSet) -> Vec<f64> {
        self.free.iter().map(|p| p.get(s).ln()).collect()
    }

    /// The model's tension for one trace at the sample times.
    pub fn model_trace(&self, s: &ParamSet, tr: &Trace) -> Result<Vec<f64>, ModelError> {
        let duration = (tr.tension.len() - 1) as f64 * tr.step;
        let cfg = IsometricConfig {
            muscle_length: tr.muscle_length,
            duration,
            output_step: tr.step,
            dt: self.dt,
            stimulus: tr.stimulus,
            drive: s.drive,
            activation: s.activation,
            muscle: s.muscle,
        };
        let exp = Isometric::new(&tr.file, &cfg)?;
        let mut out = Vec::with_capacity(tr.tension.len());
        exp.run(|row| out.push(row.tension))?;
        out.truncate(tr.tension.len());
        Ok(out)
    }

    /// Residuals of one trace after removing the best linear baseline.
    fn trace_residuals(
        &self,
        s: &ParamSet,
        tr: &Trace,
    ) -> Result<(Vec<f64>, [f64; 2]), ModelError> {
        let m = self.model_trace(s, tr)?;
        let d: Vec<f64> = tr.tension.iter().zip(&m).map(|(y, m)| y - m).collect();
        let b = baseline(&d, tr.step);
        let r = d
            .iter()
            .enumerate()
            .map(|(k, v)| v - b[0] - b[1] * k as f64 * tr.step)
            .collect();
        Ok((r, b))
    }

    /// Per-trace baselines (offset mN, slope mN/s) at log-parameters `p`.
    pub fn baselines(&self, p: &[f64]) -> Result<Vec<[f64; 2]>, ModelError> {
        let s = self.params_at(p);
        self.traces
            .iter()
            .map(|tr| Ok(self.trace_residuals(&s, tr)?.1))
            .collect()
    }

    /// Residual RMS per trace, mN.
    pub fn rms_per_trace(&self, p: &[f64]) -> Result<Vec<f64>, ModelError> {
        let s = self.params_at(p);
        self.traces
            .iter()
            .map(|tr| {
                let (r, _) = self.trace_residuals(&s, tr)?;
                Ok((r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64).sqrt())
            })
            .collect()
    }
}

/// Least-squares offset and slope of `d` sampled every `step`.
fn baseline(d: &[f64], step: f64) -> [f64; 2] {
    let n = d.len() as f64;
    let tm = (n - 1.0) * step / 2.0;
    let mut sxx = 0.0;
    let mut sxy = 0.0;
    let mean = d.iter().sum::<f64>() / n;
    for (k, v) in d.iter().enumerate() {
        let x = k as f64 * step - tm;
        sxx += x * x;
        sxy += x * (v - mean);
    }
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    [mean - slope * tm, slope]
}

impl lsq::Problem for Gm1Fit<'_> {
    fn n_params(&self) -> usize {
        self.free.len()
    }

    fn n_residuals(&self) -> usize {
        self.traces.iter().map(|t| t.tension.len()).sum()
    }

    fn bounds(&self, j: usize) -> (f64, f64) {
        let (lo, hi) = self.free[j].bounds();
        (lo.ln(), hi.ln())
    }

    type Error = ModelError;

    fn stop_requested(&self) -> bool {
        // Latched: the caller's flag is asked until it says stop, not after.
        if self.stopped.load(std::sync::atomic::Ordering::Relaxed) {
            return true;
        }
        let stop = self.stop.is_some_and(|stop| stop());
        if stop {
            self.stopped
                .store(true, std::sync::atomic::Ordering::Relaxed);
        }
        stop
    }

    fn residuals(&self, p: &[f64], r: &mut [f64]) -> Result<(), ModelError> {
        let s = self.params_at(p);
        let parts: Vec<Result<Vec<f64>, ModelError>> = self
            .traces
            .par_iter()
            .map(|tr| self.trace_residuals(&s, tr).map(|x| x.0))
            .collect();
        let mut k = 0;
        for part in parts {
            let part = part?;
            r[k..k + part.len()].copy_from_slice(&part);
            k += part.len();
        }
        Ok(())
    }
}

/// Settings of the synthetic data set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixtureSpec {
    /// Muscle lengths, mm.
    pub lengths: Vec<f64>,
    /// Stimulus frequencies, Hz.
    pub frequencies: Vec<f64>,
    /// Train onset and end, s.
    pub train: [f64; 2],
    /// Trace duration, s.
    pub duration: f64,
    /// Sampling interval, s.
    pub step: f64,
    /// Standard deviation of the white measurement noise, mN.
    pub noise_mn: f64,
    /// Largest baseline offset (uniform in +-), mN.
    pub drift_offset_mn: f64,
    /// Largest baseline slope (uniform in +-), mN/s.
    pub drift_slope_mn_per_s: f64,
    /// Generator seed.
    pub seed: u64,
}

/// Generates the synthetic data set: one trace per length and frequency from
/// the ground truth `truth`, plus white noise and a linear baseline drift,
/// with a fixed seed (bit-reproducible). Returns (entry, CSV text) pairs.
pub fn make_fixtures(
    truth: &ParamSet,
    spec: &FixtureSpec,
    dt: f64,
) -> Result<Vec<(TraceEntry, String)>, ModelError> {
    let mut rng = SplitMix64(spec.seed);
    let mut out = Vec::new();
    for &l in &spec.lengths {
        for &f in &spec.frequencies {
            let n = (spec.duration / spec.step).round() as usize + 1;
            let tr = Trace {
                file: format!("L{l}_F{f}.csv"),
                muscle_length: l,
                stimulus: Stimulus::single(f, spec.train[0], spec.train[1]),
                step: spec.step,
                tension: vec![0.0; n],
            };
            let fit = Gm1Fit::new(std::slice::from_ref(&tr), *truth, vec![], dt);
            let clean = fit.model_trace(truth, &tr)?;
            let offset = spec.drift_offset_mn * (2.0 * rng.uniform() - 1.0);
            let slope = spec.drift_slope_mn_per_s * (2.0 * rng.uniform() - 1.0);
            let mut csv = format!(
                "# SYNTHETIC gm1 isometric trace: muscle length {l} mm, {f} Hz train {} to {} s.\n# Generated by `cargo xtask make-fixtures` from fixtures/gm1/truth.toml (noise sd {} mN, drift offset {offset:.4} mN, slope {slope:.4} mN/s).\ntime,tension\n",
                spec.train[0], spec.train[1], spec.noise_mn
            );
            for (k, c) in clean.iter().enumerate() {
                let t = k as f64 * spec.step;
                let y = c + offset + slope * t + spec.noise_mn * rng.normal();
                csv.push_str(&format!("{t:.4},{y:.6}\n"));
            }
            out.push((
                TraceEntry {
                    file: tr.file.clone(),
                    muscle_length: l,
                    frequency_hz: f,
                    train_start: spec.train[0],
                    train_stop: spec.train[1],
                    trains: 1,
                    train_period: 0.0,
                },
                csv,
            ));
        }
    }
    Ok(out)
}

/// Where the parameters that are not fitted take their values from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum FixedFrom {
    /// The shipped gm1 set (configs/model/gm1.toml, and the activation and
    /// drive of configs/model/default.toml): a parameter one stops fitting
    /// keeps its fitted value, not a starting guess.
    #[default]
    Shipped,
    /// The `start` values of the fit config (priors of one's own).
    Start,
}

impl ParamSet {
    /// The shipped gm1 set: configs/model/gm1.toml with the activation and
    /// drive of configs/model/default.toml.
    pub fn shipped() -> Result<Self, ModelError> {
        let gm1 = crate::geometry::shipped_file("gm1.toml")?;
        let model = crate::geometry::shipped_file("default.toml")?;
        let cfg: crate::model::ModelConfig = crate::config::parse_toml(&model.name, &model.text)?;
        Ok(Self {
            muscle: crate::config::parse_toml(&gm1.name, &gm1.text)?,
            activation: cfg.activation,
            drive: cfg.drive,
        })
    }
}

/// The fit settings (`configs/fit/gm1.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitConfig {
    /// The starting point of the free parameters (and, with `fixed_from =
    /// "start"`, the values of the fixed ones).
    pub start: ParamSet,
    /// Parameters fitted; the others are fixed at the values `fixed_from` says.
    pub free: Vec<Param>,
    /// Where the fixed parameters' values come from (default: the shipped set).
    #[serde(default)]
    pub fixed_from: FixedFrom,
    /// Number of starts: the first at `start`, the others scattered around it.
    pub starts: usize,
    /// Scatter of the other starts, in log units (uniform in +-).
    pub spread: f64,
    /// Seed of the scatter.
    pub seed: u64,
    /// RK4 step of the forward model, s.
    pub dt: f64,
    /// Most Levenberg-Marquardt iterations per start.
    pub max_iterations: usize,
}

impl FitConfig {
    /// Reads a fit config from its text (`file` names it): parsed, every
    /// starting value given in `[start.*]` a finite number (a `nan` given is
    /// refused as given, not taken for a missing start), then validated.
    pub fn parse(file: &str, text: &str) -> Result<Self, ModelError> {
        let doc: toml::Table = parse_toml(file, text)?;
        if let Some(start) = doc.get("start") {
            non_finite(file, "start", start)?;
        }
        let cfg: Self = parse_toml(file, text)?;
        cfg.validate(file)?;
        Ok(cfg)
    }

    /// The first start: the free parameters at `start`, the fixed ones from
    /// where `fixed_from` says.
    pub fn base(&self) -> Result<ParamSet, ModelError> {
        let mut base = match self.fixed_from {
            FixedFrom::Start => return Ok(self.start),
            FixedFrom::Shipped => ParamSet::shipped()?,
        };
        for p in &self.free {
            p.set(&mut base, p.get(&self.start));
        }
        // The PE rest length is tied to l_c0 (either one's).
        base.muscle.parallel.rest_length = base.muscle.l_c0;
        Ok(base)
    }

    /// Checks the settings; errors name `file` and the key.
    pub fn validate(&self, file: &str) -> Result<(), ModelError> {
        if self.free.is_empty() {
            return Err(invalid(
                file,
                "free",
                "[]",
                "needs at least one parameter to fit (e.g. free = [\"f_max\", \"v0\"])",
            ));
        }
        for (i, p) in self.free.iter().enumerate() {
            if self.free[..i].contains(p) {
                return Err(invalid(
                    file,
                    &format!("free[{i}]"),
                    p.name(),
                    "is listed twice",
                ));
            }
        }
        if self.starts == 0 || self.starts > 1000 {
            return Err(invalid(
                file,
                "starts",
                self.starts,
                "must lie in 1 ..= 1000",
            ));
        }
        if !(self.spread.is_finite() && self.spread >= 0.0 && self.spread <= 5.0) {
            return Err(invalid(
                file,
                "spread",
                self.spread,
                "must lie in [0, 5] (log units)",
            ));
        }
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 0.01) {
            return Err(invalid(file, "dt", self.dt, "must lie in (0, 0.01] s"));
        }
        if self.max_iterations == 0 {
            return Err(invalid(file, "max_iterations", 0, "must be at least 1"));
        }
        for p in &self.free {
            if !p.get(&self.start).is_finite() {
                let table = match p.name().split_once('.') {
                    Some((t @ ("activation" | "drive"), _)) => t,
                    _ => "muscle",
                };
                return Err(invalid(
                    file,
                    &format!("free ({})", p.name()),
                    p.name(),
                    &format!("is fitted, so [start.{table}] must give it a starting value"),
                ));
            }
        }
        self.start
            .muscle
            .build()
            .map_err(|source| ModelError::Muscle {
                file: format!("{file} [start.muscle]"),
                source,
            })?;
        Ok(())
    }
}

/// One fitted parameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// Which.
    pub param: Param,
    /// Value.
    pub value: f64,
    /// 95 % confidence interval (from the log-parameter standard error).
    pub ci95: [f64; 2],
    /// Relative standard error (the log-parameter standard error).
    pub rel_std_error: f64,
}

/// Identifiability of every parameter (free and fixed, and `f_ref`) at the fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Identifiability {
    /// Parameter names, in column order.
    pub params: Vec<&'static str>,
    /// Singular values of the column-scaled Jacobian in log-parameters, largest first.
    pub singular_values: Vec<f64>,
    /// For each singular value, the parameter with the largest weight in its direction.
    pub dominant: Vec<&'static str>,
    /// Relative standard error each parameter would have if all eleven were
    /// fitted (a diagnostic of the design; the fit's uncertainties are
    /// [`Estimate::rel_std_error`], with the fixed parameters fixed).
    pub rel_std_errors: Vec<f64>,
    /// Largest |correlation| of each parameter with another, and with which.
    pub worst_correlation: Vec<(f64, &'static str)>,
}

/// The outcome of a fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitReport {
    /// The fitted set (fixed parameters at their priors).
    pub params: ParamSet,
    /// The free parameters with intervals.
    pub estimates: Vec<Estimate>,
    /// Fixed parameters and their values.
    pub fixed: Vec<(Param, f64)>,
    /// Residual RMS per trace, mN.
    pub rms_per_trace: Vec<(String, f64)>,
    /// Residual standard deviation, mN.
    pub sigma: f64,
    /// Cost at each start's end.
    pub start_costs: Vec<f64>,
    /// Starts at which the model could not be evaluated (skipped).
    pub skipped_starts: usize,
    /// Iterations and residual evaluations of the best start.
    pub iterations: usize,
    /// Residual evaluations over all starts.
    pub evaluations: usize,
    /// All-parameter identifiability at the fit.
    pub identifiability: Identifiability,
    /// Whether the best start converged (false: it ran out of iterations).
    pub converged: bool,
    /// Where the fixed parameters' values came from.
    pub fixed_from: FixedFrom,
    /// Model comparison at the fit (Gaussian errors of unknown variance).
    pub information: Information,
}

/// Information criteria of a least-squares fit with `n` residuals and `k`
/// fitted numbers (the free parameters and two baseline numbers per trace):
/// `AIC = n ln(RSS/n) + 2k`, `BIC = n ln(RSS/n) + k ln n` (Akaike 1974,
/// Schwarz 1978; up to a constant shared by every model of the same data).
/// The smaller wins; a difference over about 10 is decisive (Burnham &
/// Anderson 2002; Kass & Raftery 1995).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Information {
    /// Residuals.
    pub n: usize,
    /// Fitted numbers.
    pub k: usize,
    /// Residual sum of squares, mN^2.
    pub rss: f64,
    /// Akaike's information criterion.
    pub aic: f64,
    /// The Bayesian (Schwarz) information criterion.
    pub bic: f64,
}

impl Information {
    /// The criteria of `rss` over `n` residuals with `k` fitted numbers.
    pub fn new(n: usize, k: usize, rss: f64) -> Self {
        let nf = n as f64;
        let fit = nf * (rss / nf).ln();
        Self {
            n,
            k,
            rss,
            aic: fit + 2.0 * k as f64,
            bic: fit + k as f64 * nf.ln(),
        }
    }
}

impl FitReport {
    /// Why this fit must not be used as a parameter set: not converged,
    /// uncertainties that are not finite numbers. Empty: usable.
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        if !self.converged {
            out.push(format!(
                "the best start did not converge within max_iterations ({} iterations)",
                self.iterations
            ));
        }
        for e in &self.estimates {
            if !(e.rel_std_error.is_finite() && e.ci95.iter().all(|v| v.is_finite() && *v > 0.0)) {
                out.push(format!(
                    "{}: its uncertainty is not a finite number (relative se {}, interval {:?}): \
                     the data do not determine it; fix it (remove it from `free`) or add data",
                    e.param.name(),
                    e.rel_std_error,
                    e.ci95
                ));
            }
        }
        if !self.sigma.is_finite() {
            out.push(format!("the residual sd is {}", self.sigma));
        }
        out
    }
}

/// Warnings about fitted values the data hardly determine, each naming the
/// parameter: a relative standard error over 100 %, a 95 % interval that
/// spans more than a factor of 10, a value at (within 0.1 % of) a bound of
/// [`Param::bounds`]. The uncertainty is the one of the free parameters
/// fitted with the others fixed (the first table of the report).
pub fn warnings(estimates: &[Estimate]) -> Vec<String> {
    let mut out = Vec::new();
    for e in estimates {
        let name = e.param.name();
        if e.rel_std_error.is_finite() && e.rel_std_error > 1.0 {
            out.push(format!(
                "{name}: relative standard error {:.0} % (over 100 %): the data hardly determine it",
                100.0 * e.rel_std_error
            ));
        }
        let [lo, hi] = e.ci95;
        if lo.is_finite() && hi.is_finite() && lo > 0.0 && hi / lo > 10.0 {
            out.push(format!(
                "{name}: its 95 % interval {lo:.3e} .. {hi:.3e} spans a factor of {:.1e}",
                hi / lo
            ));
        }
        let (blo, bhi) = e.param.bounds();
        for (b, which) in [(blo, "lower"), (bhi, "upper")] {
            if (e.value / b - 1.0).abs() < 1e-3 {
                out.push(format!(
                    "{name} = {:.4e} sits on its {which} bound {b:e}: the fit pushed it as far as \
                     allowed; its interval means nothing, fix it or add data",
                    e.value
                ));
            }
        }
    }
    out
}

/// Fits `traces` with the settings `cfg`; `progress(start, iteration, cost)`
/// after every iteration, which may stop the fit ([`ModelError::Stopped`]).
pub fn fit(
    traces: &[Trace],
    cfg: &FitConfig,
    progress: impl FnMut(usize, usize, f64) -> ControlFlow<()>,
) -> Result<FitReport, ModelError> {
    fit_until(traces, cfg, progress, &|| false)
}

/// [`fit`], also stopped ([`ModelError::Stopped`]) as soon as `stop()` is
/// true, which is asked before every evaluation of the residuals (for
/// Ctrl-C: an iteration evaluates them once per free parameter and more).
pub fn fit_until(
    traces: &[Trace],
    cfg: &FitConfig,
    mut progress: impl FnMut(usize, usize, f64) -> ControlFlow<()>,
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<FitReport, ModelError> {
    let err = |e: lsq::LsqError<ModelError>| invalid("fit", "lsq", "", &e.to_string());
    // Callers that did not validate (with the file name) get the same checks.
    cfg.validate("fit config")?;
    let base = cfg.base()?;
    let problem = Gm1Fit::new(traces, base, cfg.free.clone(), cfg.dt).with_stop(stop);
    let p0 = problem.log_params(&base);
    let mut rng = SplitMix64(cfg.seed);
    let solver = lsq::LevenbergMarquardt {
        max_iterations: cfg.max_iterations,
        ..Default::default()
    };
    let mut best: Option<lsq::Solution> = None;
    let mut start_costs = Vec::new();
    let mut evaluations = 0;
    let mut skipped_starts = 0;
    for s in 0..cfg.starts.max(1) {
        let start: Vec<f64> = if s == 0 {
            p0.clone()
        } else {
            p0.iter()
                .map(|v| v + cfg.spread * (2.0 * rng.uniform() - 1.0))
                .collect()
        };
        let stopped = |iteration: usize| ModelError::Stopped {
            what: "the fit".into(),
            at: format!("start {}, iteration {iteration}", s + 1),
        };
        let sol = match solver.minimize(&problem, &start, |it| progress(s, it.iteration, it.cost)) {
            Ok(sol) => sol,
            // A start from which the model cannot even be evaluated is skipped.
            Err(lsq::LsqError::NonFiniteStart { .. })
            | Err(lsq::LsqError::Evaluation { iteration: 0, .. }) => {
                skipped_starts += 1;
                continue;
            }
            Err(lsq::LsqError::Stopped { iteration }) => return Err(stopped(iteration)),
            Err(e) => return Err(err(e)),
        };
        evaluations += sol.evaluations;
        start_costs.push(sol.cost);
        if best.as_ref().is_none_or(|b| sol.cost < b.cost) {
            best = Some(sol);
        }
    }
    let best =
        best.ok_or_else(|| invalid("fit", "starts", cfg.starts, "no start could be evaluated"))?;
    let extra = 2 * traces.len();
    let diag = lsq::diagnose(&best, extra);
    let params = problem.params_at(&best.params);
    let estimates = problem
        .free()
        .iter()
        .enumerate()
        .map(|(j, &param)| {
            let se = diag.std_errors[j];
            let v = best.params[j];
            Estimate {
                param,
                value: v.exp(),
                ci95: [(v - 1.96 * se).exp(), (v + 1.96 * se).exp()],
                rel_std_error: se,
            }
        })
        .collect();
    let fixed = Param::ALL
        .iter()
        .filter(|p| !cfg.free.contains(p))
        .map(|&p| (p, p.get(&params)))
        .collect();
    let rms = problem.rms_per_trace(&best.params)?;
    let information = Information::new(
        best.residuals.len(),
        cfg.free.len() + extra,
        2.0 * best.cost,
    );
    // Identifiability of all eleven parameters (and any free transform
    // parameter) at the fitted point.
    let mut listed = Param::ALL.to_vec();
    listed.extend(cfg.free.iter().filter(|p| !Param::ALL.contains(p)));
    let all = Gm1Fit::new(traces, params, listed.clone(), cfg.dt);
    let pa = all.log_params(&params);
    let mut r = vec![0.0; lsq::Problem::n_residuals(&all)];
    // The model's own error (it names the file and the rule) if it fails here.
    lsq::Problem::residuals(&all, &pa, &mut r)?;
    let mut jac = nalgebra::DMatrix::zeros(r.len(), pa.len());
    lsq::Problem::jacobian(&all, &pa, &r, &mut jac)?;
    let cost = 0.5 * r.iter().map(|v| v * v).sum::<f64>();
    let full = lsq::Solution {
        params: pa,
        residuals: r,
        jacobian: jac,
        cost,
        iterations: 0,
        evaluations: 0,
        stop: lsq::Stop::Gradient,
    };
    let fd = lsq::diagnose(&full, extra);
    let names: Vec<&'static str> = listed.iter().map(|p| p.name()).collect();
    let dominant = (0..fd.singular_values.len())
        .map(|k| {
            let col = fd.directions.column(k);
            let (i, _) = col.iter().enumerate().fold((0, 0.0), |acc, (i, v)| {
                if v.abs() > acc.1 { (i, v.abs()) } else { acc }
            });
            names[i]
        })
        .collect();
    let worst_correlation = (0..names.len())
        .map(|i| {
            if fd.correlation[(i, i)].is_nan() {
                return (f64::NAN, "(cannot be estimated: undetermined)");
            }
            let (j, c) = (0..names.len())
                .filter(|j| *j != i)
                .map(|j| (j, fd.correlation[(i, j)]))
                .fold(
                    (0, 0.0f64),
                    |acc, x| if x.1.abs() > acc.1.abs() { x } else { acc },
                );
            (c, names[j])
        })
        .collect();
    Ok(FitReport {
        params,
        estimates,
        fixed,
        rms_per_trace: traces.iter().map(|t| t.file.clone()).zip(rms).collect(),
        sigma: diag.sigma2.sqrt(),
        start_costs,
        skipped_starts,
        iterations: best.iterations,
        converged: best.stop != lsq::Stop::MaxIterations,
        fixed_from: cfg.fixed_from,
        information,
        evaluations,
        identifiability: Identifiability {
            params: names,
            singular_values: fd.singular_values,
            dominant,
            rel_std_errors: fd.std_errors,
            worst_correlation,
        },
    })
}

/// Refuses a non-finite number anywhere under `value` (at `path`).
fn non_finite(file: &str, path: &str, value: &toml::Value) -> Result<(), ModelError> {
    match value {
        toml::Value::Float(v) if !v.is_finite() => Err(invalid(
            file,
            path,
            v,
            "must be a finite number (a starting value)",
        )),
        toml::Value::Table(t) => t
            .iter()
            .try_for_each(|(k, v)| non_finite(file, &format!("{path}.{k}"), v)),
        toml::Value::Array(a) => a
            .iter()
            .enumerate()
            .try_for_each(|(i, v)| non_finite(file, &format!("{path}[{i}]"), v)),
        _ => Ok(()),
    }
}
