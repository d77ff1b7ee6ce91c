//! Neuromuscular-transform experiments: protocols of isometric runs
//! (`cargo xtask isometric` with a `[protocol]` table).
//!
//! * `repeated_trains`: trains of given frequency and duration repeated after
//!   given inter-train intervals (Stein et al. 2006: 5/10/20 Hz at 2-32 s);
//!   the peak force of each train shows augmentation.
//! * `burst_grid`: single bursts over a grid of frequency x spike number (the
//!   duration follows; Morris & Hooper 1997).
//! * `replay`: a recorded spike train (a spike CSV), bursts found by gaps.
//!
//! Each protocol runs once per model variant (`[variants.NAME]`: changes of
//! the transform and a modulator's action), so that the seed's eq. 4 and
//! its extensions can be put side by side.

use crate::FitError;
use crate::isometric::{Isometric, IsometricConfig, IsometricSample, Stimulus};
use activation::{ActivationParams, ActivationPatch, DriveParams, Modulation, SpikeTrain};
use mill_model::ModelError;
use mill_model::config::invalid;
use mill_sim::SimError;
use muscle_hill::HillParams;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A protocol file (units mm, mN, s, Hz).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProtocolConfig {
    /// Where the numbers come from.
    pub note: String,
    /// Total muscle length held fixed, mm.
    pub muscle_length: f64,
    /// Interval between output rows, s.
    pub output_step: f64,
    /// RK4 step, s.
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Time recorded after the last train ends, s.
    pub rest: f64,
    /// Spikes to drive.
    pub drive: DriveParams,
    /// The transform (eq. 4 and its extensions), common to the variants.
    pub activation: ActivationParams,
    /// Eqs. (1)-(3).
    pub muscle: HillParams,
    /// What is done to the muscle.
    pub protocol: Protocol,
    /// Which of the mill's muscles this is (`gm4`): selects a modulator
    /// preset's action for the variants that name one.
    #[serde(default)]
    pub muscle_name: Option<String>,
    /// Model variants run side by side (default: one, `model`).
    #[serde(default)]
    pub variants: BTreeMap<String, VariantConfig>,
}

fn default_dt() -> f64 {
    1e-3
}

/// A model variant of a protocol as read from TOML.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariantConfig {
    /// Changed parameters of the transform.
    #[serde(default)]
    pub activation: ActivationPatch,
    /// A modulator's action on the muscle given as factors (default none).
    #[serde(default)]
    pub modulation: Modulation,
    /// A shipped modulator preset (configs/modulators) acting on the muscle
    /// (its action for `muscle_name`), on top of `modulation`.
    #[serde(default)]
    pub modulator: Option<String>,
}

/// A model variant, resolved: the common transform with these changes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Variant {
    /// Changed parameters of the transform.
    pub activation: ActivationPatch,
    /// The modulation: `modulation` times the preset's action.
    pub modulation: Modulation,
}

/// The stimulation protocol.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Protocol {
    /// Trains repeated after inter-train intervals.
    RepeatedTrains {
        /// Pulse frequencies, Hz.
        frequencies_hz: Vec<f64>,
        /// Duration of one train, s.
        train_duration: f64,
        /// Pauses from the end of one train to the start of the next, s
        /// (not needed for one train).
        #[serde(default = "no_interval")]
        intervals: Vec<f64>,
        /// Trains per run (default 1: a frequency series).
        #[serde(default = "crate::isometric::one_train")]
        trains: usize,
        /// Onset of the first train, s.
        #[serde(default = "default_start")]
        start: f64,
    },
    /// Single bursts over frequency x spike number.
    BurstGrid {
        /// Pulse frequencies, Hz.
        frequencies_hz: Vec<f64>,
        /// Spikes per burst.
        spikes: Vec<usize>,
        /// Burst onset, s.
        #[serde(default = "default_start")]
        start: f64,
    },
    /// A recorded spike train replayed.
    Replay {
        /// Spike CSV (columns neuron, time_s, optional cell), relative to the protocol file.
        file: String,
        /// The neuron type whose spikes drive the muscle (all its cells).
        neuron: String,
        /// A pause longer than this starts a new burst, s.
        #[serde(default = "default_gap")]
        burst_gap: f64,
    },
}

fn no_interval() -> Vec<f64> {
    vec![0.0]
}

fn default_start() -> f64 {
    1.0
}

fn default_gap() -> f64 {
    1.0
}

/// One isometric run of a protocol.
#[derive(Debug, Clone, PartialEq)]
pub struct ProtocolRun {
    /// The model variant.
    pub variant: String,
    /// A label for the run (`10 Hz, 4 s`).
    pub label: String,
    /// Pulse frequency, Hz (NaN for a replay).
    pub frequency_hz: f64,
    /// Inter-train interval, s (NaN unless repeated trains).
    pub interval: f64,
    /// Spikes per burst (0 unless a burst grid).
    pub spikes: usize,
    /// Onset of each train or burst, s.
    pub onsets: Vec<f64>,
    /// The recorded rows.
    pub samples: Vec<IsometricSample>,
    /// Passive tension before the first train, mN.
    pub passive: f64,
    /// Peak tension of each train (from its onset to the next onset), mN.
    pub peaks: Vec<f64>,
}

impl ProtocolRun {
    /// Active peak force of each train: peak minus the passive tension, mN.
    pub fn active_peaks(&self) -> Vec<f64> {
        self.peaks.iter().map(|p| p - self.passive).collect()
    }

    /// The last train's active peak over the first's (augmentation when > 1).
    pub fn last_over_first(&self) -> f64 {
        let a = self.active_peaks();
        match (a.first(), a.last()) {
            (Some(f), Some(l)) if *f > 0.0 => l / f,
            _ => f64::NAN,
        }
    }
}

/// One planned run: variant, label, frequency, interval, spikes, train, duration.
struct Plan {
    variant: String,
    label: String,
    frequency_hz: f64,
    interval: f64,
    spikes: usize,
    train: SpikeTrain,
    onsets: Vec<f64>,
    duration: f64,
}

impl ProtocolConfig {
    /// The variants, resolved (`model` alone when none are given); errors
    /// name `file` and the variant's key.
    pub fn variant_list(&self, file: &str) -> Result<Vec<(String, Variant)>, FitError> {
        if self.variants.is_empty() {
            return Ok(vec![("model".to_owned(), Variant::default())]);
        }
        self.variants
            .iter()
            .map(|(k, v)| {
                let mut m = v.modulation;
                if let Some(name) = &v.modulator {
                    let key = format!("variants.{k}.modulator");
                    let preset = mill_model::modulator::Modulator::resolve(name, |_| {
                        Err(invalid(file, &key, name, "no such shipped modulator preset"))
                    })?;
                    let muscle = self.muscle_name.as_deref().ok_or_else(|| {
                        invalid(
                            file,
                            &key,
                            name,
                            "needs `muscle_name` (which muscle this is) to pick the preset's action",
                        )
                    })?;
                    let i = mill_model::model::MUSCLE_NAMES.index_of(file, "muscle_name", muscle)?;
                    m = m.and(&preset.action[i]);
                }
                Ok((
                    k.clone(),
                    Variant {
                        activation: v.activation,
                        modulation: m,
                    },
                ))
            })
            .collect()
    }

    /// The single-run experiment of a variant for a given stimulus and duration.
    fn experiment(&self, v: &Variant, duration: f64) -> IsometricConfig {
        IsometricConfig {
            muscle_length: self.muscle_length,
            duration,
            output_step: self.output_step,
            dt: self.dt,
            stimulus: Stimulus::single(1.0, 0.0, 0.0),
            drive: self.drive,
            activation: self
                .activation
                .patched(&v.activation)
                .modulated(&v.modulation),
            muscle: self.muscle,
        }
    }

    /// Checks the protocol and lists its runs; `spikes` is the replay file's
    /// text (read by the caller). Errors name `file` and the key.
    fn plan(&self, file: &str, spikes: Option<&str>) -> Result<Vec<Plan>, FitError> {
        let list = |key: &str, v: &[f64], rule_min: f64| -> Result<(), FitError> {
            if v.is_empty() || v.len() > 100 {
                return Err(invalid(file, key, v.len(), "needs 1 to 100 values").into());
            }
            for (i, x) in v.iter().enumerate() {
                if !(x.is_finite() && *x > rule_min) {
                    return Err(invalid(
                        file,
                        &format!("{key}[{i}]"),
                        x,
                        &format!("must be finite and > {rule_min}"),
                    )
                    .into());
                }
            }
            Ok(())
        };
        if !(self.rest.is_finite() && self.rest >= 0.0 && self.rest <= 1e4) {
            return Err(invalid(file, "rest", self.rest, "must lie in [0, 10000] s").into());
        }
        let mut out = Vec::new();
        let variants = self.variant_list(file)?;
        match &self.protocol {
            Protocol::RepeatedTrains {
                frequencies_hz,
                train_duration,
                intervals,
                trains,
                start,
            } => {
                list("protocol.frequencies_hz", frequencies_hz, 0.0)?;
                if *trains > 1 {
                    list("protocol.intervals", intervals, 0.0)?;
                }
                list("protocol.train_duration", &[*train_duration], 0.0)?;
                starts_at(file, *start)?;
                if *trains == 0 || *trains > 1000 {
                    return Err(
                        invalid(file, "protocol.trains", trains, "must lie in 1 ..= 1000").into(),
                    );
                }
                for (name, _) in &variants {
                    for &f in frequencies_hz {
                        for &gap in intervals {
                            let stim = Stimulus {
                                trains: *trains,
                                period: train_duration + gap,
                                ..Stimulus::single(f, *start, start + train_duration)
                            };
                            let train = stim.train(file, "protocol")?;
                            out.push(Plan {
                                variant: name.clone(),
                                label: if *trains > 1 {
                                    format!("{f} Hz, {gap} s")
                                } else {
                                    format!("{f} Hz")
                                },
                                frequency_hz: f,
                                interval: gap,
                                spikes: 0,
                                onsets: stim.onsets(),
                                duration: stim.start
                                    + (*trains as f64 - 1.0) * stim.period
                                    + train_duration
                                    + self.rest,
                                train,
                            });
                        }
                    }
                }
            }
            Protocol::BurstGrid {
                frequencies_hz,
                spikes,
                start,
            } => {
                list("protocol.frequencies_hz", frequencies_hz, 0.0)?;
                let counts: Vec<f64> = spikes.iter().map(|&k| k as f64).collect();
                list("protocol.spikes", &counts, 0.0)?;
                if let Some(k) = spikes.iter().find(|&&k| k > 100_000) {
                    return Err(
                        invalid(file, "protocol.spikes", k, "must be at most 100000").into(),
                    );
                }
                starts_at(file, *start)?;
                for (name, _) in &variants {
                    for &f in frequencies_hz {
                        for &k in spikes {
                            let times: Vec<f64> = (0..k).map(|i| start + i as f64 / f).collect();
                            let train = SpikeTrain::new(file, times)
                                .map_err(|e| SimError::input(file, e))?;
                            out.push(Plan {
                                variant: name.clone(),
                                label: format!("{f} Hz, {k} spikes"),
                                frequency_hz: f,
                                interval: f64::NAN,
                                spikes: k,
                                onsets: vec![*start],
                                duration: start + k as f64 / f + self.rest,
                                train,
                            });
                        }
                    }
                }
            }
            Protocol::Replay {
                file: spike_file,
                neuron,
                burst_gap,
            } => {
                let text = spikes.ok_or_else(|| {
                    invalid(
                        file,
                        "protocol.file",
                        spike_file,
                        "the spike file was not read",
                    )
                })?;
                let table = activation::spikes::parse_csv(spike_file, text)
                    .map_err(|e| SimError::input(spike_file, e))?;
                let cells = table.cells(neuron).ok_or_else(|| {
                    invalid(
                        file,
                        "protocol.neuron",
                        neuron,
                        &format!("{spike_file} has no spikes of this neuron"),
                    )
                })?;
                let mut times: Vec<f64> = cells
                    .values()
                    .flat_map(|c| c.times().iter().copied())
                    .collect();
                times.sort_by(f64::total_cmp);
                list("protocol.burst_gap", &[*burst_gap], 0.0)?;
                let mut onsets = Vec::new();
                for (i, &t) in times.iter().enumerate() {
                    if i == 0 || t - times[i - 1] > *burst_gap {
                        onsets.push(t);
                    }
                }
                let last = times.last().copied().unwrap_or(0.0);
                let train = SpikeTrain::new(spike_file, times)
                    .map_err(|e| SimError::input(spike_file, e))?;
                for (name, _) in &variants {
                    out.push(Plan {
                        variant: name.clone(),
                        label: format!("{neuron} of {spike_file}"),
                        frequency_hz: f64::NAN,
                        interval: f64::NAN,
                        spikes: 0,
                        onsets: onsets.clone(),
                        duration: last + self.rest.max(self.output_step),
                        train: train.clone(),
                    });
                }
            }
        }
        Ok(out)
    }
}

/// The first onset must be finite and not negative.
fn starts_at(file: &str, start: f64) -> Result<(), FitError> {
    if start.is_finite() && start >= 0.0 {
        Ok(())
    } else {
        Err(invalid(file, "protocol.start", start, "must be finite and >= 0 s").into())
    }
}

/// The number of runs a protocol file asks for, and their total simulated time, s.
pub fn protocol_size(
    file: &str,
    cfg: &ProtocolConfig,
    spikes: Option<&str>,
) -> Result<(usize, f64), FitError> {
    let plan = cfg.plan(file, spikes)?;
    Ok((plan.len(), plan.iter().map(|p| p.duration).sum()))
}

/// The most simulated time one protocol may ask for, s (docs/guarantees.md).
pub const MAX_PROTOCOL_SECONDS: f64 = 1e6;

/// [`protocol_size`], refused before any run beyond [`MAX_PROTOCOL_SECONDS`].
pub fn check_protocol_size(
    file: &str,
    cfg: &ProtocolConfig,
    spikes: Option<&str>,
) -> Result<(usize, f64), FitError> {
    let (count, seconds) = protocol_size(file, cfg, spikes)?;
    if seconds > MAX_PROTOCOL_SECONDS {
        return Err(ModelError::Limit {
            what: "protocol".into(),
            rule: format!(
                "{file} asks for {count} runs of {seconds:.0} s simulated in all \
                 (more than 10^6 s); fewer frequencies, intervals or trains"
            ),
        }
        .into());
    }
    Ok((count, seconds))
}

/// Checks the rig of a protocol against `limits` before any train is made
/// (see [`mill_model::limits::Limits::check_rig`]).
pub fn check_protocol_rig(
    file: &str,
    cfg: &ProtocolConfig,
    limits: &mill_model::limits::Limits,
) -> Result<(), FitError> {
    let frequencies: &[f64] = match &cfg.protocol {
        Protocol::RepeatedTrains { frequencies_hz, .. }
        | Protocol::BurstGrid { frequencies_hz, .. } => frequencies_hz,
        _ => &[],
    };
    limits
        .check_rig(file, frequencies, cfg.muscle.f_max, cfg.dt, cfg.output_step)
        .map_err(FitError::from)
}

/// Runs every run of the protocol (in parallel); `spikes` is the replay
/// file's text; `progress(done, total)` after each run.
pub fn run_protocol(
    file: &str,
    cfg: &ProtocolConfig,
    spikes: Option<&str>,
    progress: impl Fn(usize, usize) + Sync,
) -> Result<Vec<ProtocolRun>, FitError> {
    let plan = cfg.plan(file, spikes)?;
    let variants: BTreeMap<String, Variant> = cfg.variant_list(file)?.into_iter().collect();
    let done = std::sync::atomic::AtomicUsize::new(0);
    plan.par_iter()
        .map(|p| {
            let v = variants.get(&p.variant).copied().unwrap_or_default();
            let key = format!("{file} [variants.{}]", p.variant);
            let exp = Isometric::with_train(&key, &cfg.experiment(&v, p.duration), &p.train)?;
            let mut samples = Vec::new();
            exp.run(|s| samples.push(*s))?;
            let passive = samples.first().map_or(0.0, |s| s.tension);
            let peaks = p
                .onsets
                .iter()
                .enumerate()
                .map(|(k, &on)| {
                    let end = p.onsets.get(k + 1).copied().unwrap_or(f64::INFINITY);
                    samples
                        .iter()
                        .filter(|s| s.t >= on && s.t < end)
                        .map(|s| s.tension)
                        .fold(f64::NEG_INFINITY, f64::max)
                })
                .collect();
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(n, plan.len());
            Ok(ProtocolRun {
                variant: p.variant.clone(),
                label: p.label.clone(),
                frequency_hz: p.frequency_hz,
                interval: p.interval,
                spikes: p.spikes,
                onsets: p.onsets.clone(),
                samples,
                passive,
                peaks,
            })
        })
        .collect()
}
