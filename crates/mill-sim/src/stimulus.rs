//! Direct stimulation of muscles, the seed's wire-electrode experiment ("in
//! the resting state, muscles were stimulated by a wire electrode to
//! determine the behavioral effects"): pulse trains that drive named
//! muscles of the mill directly, beside or instead of the motor neurons.
//!
//! A stimulus's drive is eq. 4's `n` of its pulses (the model's drive
//! kernel and `f_ref`), added to the drive the muscle gets from its nerve:
//! both are rates of the same pulses at the muscle, and a muscle both
//! stimulated and innervated by an active neuron sees the sum.

use crate::SimError;
use activation::{Drive, DriveParams, SpikeDrive, SpikeTrain};
use mill_model::config::invalid;
use mill_model::limits::Limits;
use mill_model::model::{MUSCLE_NAMES, MUSCLES, MuscleDrives};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The highest pulse frequency of a stimulus, Hz (as a burst's).
pub const MAX_FREQUENCY_HZ: f64 = 500.0;

/// A stimulus: a regular pulse train, repeated `trains` times every
/// `period` seconds (onset to onset). On the motor nerve in an isometric
/// experiment; on a muscle of the mill by a wire electrode ([`Stimulation`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stimulus {
    /// Pulse frequency, Hz.
    pub frequency_hz: f64,
    /// Train onset, s.
    pub start: f64,
    /// Train end (exclusive), s.
    pub stop: f64,
    /// Number of trains (default 1).
    #[serde(default = "one_train", skip_serializing_if = "is_one_train")]
    pub trains: usize,
    /// Onset-to-onset interval of the trains, s (needed when `trains > 1`).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub period: f64,
}

/// Serde default: one train.
pub fn one_train() -> usize {
    1
}

/// Serde: skip a train count of one.
pub fn is_one_train(n: &usize) -> bool {
    *n == 1
}

/// Serde: skip a zero.
pub fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Stimulus {
    /// One train from `start` to `stop` at `frequency_hz`.
    pub fn single(frequency_hz: f64, start: f64, stop: f64) -> Self {
        Self {
            frequency_hz,
            start,
            stop,
            trains: 1,
            period: 0.0,
        }
    }

    /// The onset of each train, s.
    pub fn onsets(&self) -> Vec<f64> {
        (0..self.trains)
            .map(|k| self.start + k as f64 * self.period)
            .collect()
    }

    /// Checks the train as a stimulus of the mill: a frequency in (0,
    /// [`MAX_FREQUENCY_HZ`]] Hz, finite times from 0 with `stop` after
    /// `start`, and the trains; errors name `file` and `key.FIELD`.
    pub fn check(&self, file: &str, key: &str) -> Result<(), SimError> {
        self.checked_train(file, key).map(|_| ())
    }

    /// The pulses, after [`Stimulus::check`]'s rules.
    pub fn checked_train(&self, file: &str, key: &str) -> Result<SpikeTrain, SimError> {
        let field = |k: &str| format!("{key}.{k}");
        if !(self.frequency_hz > 0.0 && self.frequency_hz <= MAX_FREQUENCY_HZ) {
            return Err(invalid(
                file,
                &field("frequency_hz"),
                self.frequency_hz,
                &format!("must lie in (0, {MAX_FREQUENCY_HZ}] Hz"),
            )
            .into());
        }
        if !(self.start.is_finite() && self.start >= 0.0) {
            return Err(invalid(
                file,
                &field("start"),
                self.start,
                "must be finite and >= 0 s",
            )
            .into());
        }
        if !(self.stop.is_finite() && self.stop > self.start) {
            return Err(invalid(
                file,
                &field("stop"),
                self.stop,
                "must be finite and after `start`",
            )
            .into());
        }
        self.train(file, key)
    }

    /// One train from `FREQ[@START-STOP]` (Hz, s; without `@`, from 0 to
    /// `until`, which must then be known), checked; `origin` names it.
    pub fn parse(origin: &str, spec: &str, until: Option<f64>) -> Result<Self, SimError> {
        let bad = |rule: &str| -> SimError {
            invalid(
                origin,
                spec,
                "",
                &format!("{rule}; write FREQ[@START-STOP], e.g. 20@0-1 (Hz, s)"),
            )
            .into()
        };
        let (freq, span) = match spec.split_once('@') {
            Some((f, s)) => (f, Some(s)),
            None => (spec, None),
        };
        let number = |text: &str, what: &str| -> Result<f64, SimError> {
            text.trim()
                .parse::<f64>()
                .map_err(|_| bad(&format!("the {what} `{}` is not a number", text.trim())))
        };
        let frequency_hz = number(freq, "frequency")?;
        let (start, stop) = match (span, until) {
            (None, Some(until)) => (0.0, until),
            (None, None) => {
                return Err(bad(
                    "a train over the whole run needs the run's duration (--duration), or give \
                     its times",
                ));
            }
            (Some(s), _) => {
                let (a, b) = s
                    .split_once('-')
                    .ok_or_else(|| bad(&format!("the times `{s}` are not START-STOP")))?;
                (number(a, "start")?, number(b, "stop")?)
            }
        };
        Ok(Self::single(frequency_hz, start, stop))
    }

    /// The pulses; errors name `file` and `key` (the stimulus table).
    pub fn train(&self, file: &str, key: &str) -> Result<SpikeTrain, SimError> {
        if self.trains == 0 || self.trains > 10_000 {
            return Err(invalid(
                file,
                &format!("{key}.trains"),
                self.trains,
                "must lie in 1 ..= 10000",
            )
            .into());
        }
        if self.trains > 1 && !(self.period.is_finite() && self.period > self.stop - self.start) {
            return Err(invalid(
                file,
                &format!("{key}.period"),
                self.period,
                "must be longer than one train (stop - start) when trains > 1",
            )
            .into());
        }
        let err = |source| SimError::Input {
            file: format!("{file} [{key}]"),
            source,
        };
        let mut times = Vec::new();
        for on in self.onsets() {
            let t = SpikeTrain::regular(on, on + self.stop - self.start, self.frequency_hz)
                .map_err(err)?;
            times.extend_from_slice(t.times());
        }
        SpikeTrain::new(file, times).map_err(err)
    }

    /// The number of pulses (an upper bound, for the limits).
    pub fn pulses(&self) -> f64 {
        self.trains as f64
            * ((self.stop - self.start) * self.frequency_hz)
                .ceil()
                .max(0.0)
    }

    /// When the last train ends, s.
    pub fn end(&self) -> f64 {
        self.start + self.trains.saturating_sub(1) as f64 * self.period + (self.stop - self.start)
    }
}

/// The muscles stimulated directly, by name (`[stimulate.gm6b]` in a
/// pattern file, `--stimulate gm6b=20@0-1`, `stimulate={"gm6b": ...}`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Stimulation(pub BTreeMap<String, Stimulus>);

impl Stimulation {
    /// No muscle stimulated.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Checks every stimulus: a muscle of the model, a frequency in
    /// (0, [`MAX_FREQUENCY_HZ`]] Hz, finite times from 0 with `stop` after
    /// `start`, and the trains (errors name `file` and `stimulate.MUSCLE`).
    pub fn validate(&self, file: &str) -> Result<(), SimError> {
        for (name, s) in &self.0 {
            MUSCLE_NAMES.index_of(file, "stimulate", name)?;
            s.check(file, &format!("stimulate.{name}"))?;
        }
        Ok(())
    }

    /// Checks that the pulses stay within `limits` (named by `file`).
    pub fn check_limits(&self, file: &str, limits: &Limits) -> Result<(), SimError> {
        let pulses: f64 = self.0.values().map(Stimulus::pulses).sum();
        Ok(limits.check_spikes(&format!("the stimulation of {file}"), pulses)?)
    }

    /// When the last train ends, s (0 without stimulation).
    pub fn end(&self) -> f64 {
        self.0.values().map(Stimulus::end).fold(0.0, f64::max)
    }

    /// Adds `other`'s stimuli; a muscle stimulated by both is an error
    /// naming `what` (e.g. `--stimulate`).
    pub fn merge(&mut self, other: Stimulation, what: &str) -> Result<(), SimError> {
        for (name, s) in other.0 {
            if self.0.contains_key(&name) {
                return Err(invalid(
                    what,
                    &name,
                    "",
                    &format!(
                        "this muscle is already stimulated (by the pattern file or an earlier \
                         {what}); one stimulus per muscle, with `trains` for repeats"
                    ),
                )
                .into());
            }
            self.0.insert(name, s);
        }
        Ok(())
    }

    /// Each muscle's stimulus drive in [`MUSCLES`] order (constant zero for
    /// a muscle not stimulated), with the model's drive parameters;
    /// `None` without stimulation.
    pub fn drives(
        &self,
        file: &str,
        params: &DriveParams,
    ) -> Result<Option<MuscleDrives>, SimError> {
        if self.is_empty() {
            return Ok(None);
        }
        let mut out: MuscleDrives = std::array::from_fn(|_| Drive::Constant(0.0));
        for (name, s) in &self.0 {
            let i = MUSCLE_NAMES.index_of(file, "stimulate", name)?;
            let train = s.checked_train(file, &format!("stimulate.{name}"))?;
            out[i] = Drive::Spikes(
                SpikeDrive::new(&[&train], params).map_err(|e| SimError::input(file, e))?,
            );
        }
        Ok(Some(out))
    }

    /// The stimulation of one `MUSCLE=FREQ[@START-STOP]` (Hz, s; without
    /// `@`, from 0 to `until`, the run's end, which must then be known),
    /// checked; `origin` names it (`--stimulate`).
    pub fn parse_arg(origin: &str, arg: &str, until: Option<f64>) -> Result<Self, SimError> {
        let Some((muscle, train)) = arg.split_once('=') else {
            return Err(invalid(
                origin,
                arg,
                "",
                "no `=`; write MUSCLE=FREQ[@START-STOP], e.g. gm6b=20@0-1 (Hz, s)",
            )
            .into());
        };
        let name = muscle.trim().to_owned();
        MUSCLE_NAMES.index_of(origin, "stimulate", &name)?;
        let s = Self(BTreeMap::from([(
            name.clone(),
            Stimulus::parse(origin, train, until)?,
        )]));
        s.validate(origin)?;
        Ok(s)
    }

    /// The muscles stimulated, in [`MUSCLES`] order (for names and tables).
    pub fn muscles(&self) -> Vec<&'static str> {
        MUSCLES
            .iter()
            .copied()
            .filter(|m| self.0.contains_key(*m))
            .collect()
    }
}
