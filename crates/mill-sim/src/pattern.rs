//! Motor input: burst-pattern descriptions that generate spike trains, and
//! spike tables turned into the drives of the model's neuron types.

use crate::SimError;
use crate::stimulus::Stimulation;
use activation::{Drive, DriveParams, SpikeDrive, SpikeTable, SpikeTrain};
use mill_model::config::invalid;
use mill_model::limits::Limits;
use mill_model::model::{NEURON_NAMES, NEURONS};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One neuron type's bursts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BurstConfig {
    /// Phase of burst onset in the cycle, in [0, 1).
    pub onset: f64,
    /// Burst duration over the period, in (0, 1].
    pub duty: f64,
    /// Spike frequency inside a burst, Hz.
    pub frequency_hz: f64,
    /// Number of cells of this type (each fires the burst).
    #[serde(default = "one")]
    pub cells: u32,
}

fn one() -> u32 {
    1
}

/// Random variation of the spike trains.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Jitter {
    /// Coefficient of variation of the inter-spike intervals.
    pub isi_cv: f64,
    /// Seed of the generator (runs are reproducible bit for bit).
    pub seed: u64,
}

/// A rhythm description (`configs/patterns/*.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BurstPattern {
    /// Short name for tables and figures.
    pub name: String,
    /// Cycle period, s.
    pub period: f64,
    /// Bursts per neuron type.
    pub neurons: BTreeMap<String, BurstConfig>,
    /// Optional jitter.
    #[serde(default)]
    pub jitter: Option<Jitter>,
    /// Muscles stimulated directly beside the rhythm (`[stimulate.gm6b]`,
    /// the wire electrode: [`crate::stimulus`]).
    #[serde(default, skip_serializing_if = "Stimulation::is_empty")]
    pub stimulate: Stimulation,
    /// Free text: provenance.
    #[serde(default)]
    pub note: String,
}

/// The shortest cycle period a pattern may have, s.
pub const MIN_PERIOD: f64 = 0.1;

impl BurstPattern {
    /// Checks every value; errors name `file` and the key.
    pub fn validate(&self, file: &str) -> Result<(), SimError> {
        mill_model::config::check_name(file, "name", &self.name)?;
        // A gastric mill cycle lasts seconds (5-20 s, docs/references.md); a
        // period under 0.1 s spans fewer than ten output rows at the default
        // 10 ms, so its "cycles" would be no rhythm the analysis can measure.
        if !(self.period.is_finite() && self.period >= MIN_PERIOD) {
            return Err(invalid(
                file,
                "period",
                self.period,
                &format!("must be at least {MIN_PERIOD} s (a gastric mill cycle lasts seconds)"),
            )
            .into());
        }
        for (name, b) in &self.neurons {
            let key = |k: &str| format!("neurons.{name}.{k}");
            NEURON_NAMES.index_of(file, &format!("neurons.{name}"), name)?;
            if !(b.onset >= 0.0 && b.onset < 1.0) {
                return Err(
                    invalid(file, &key("onset"), b.onset, "must lie in [0, 1) (a phase)").into(),
                );
            }
            if !(b.duty > 0.0 && b.duty <= 1.0) {
                return Err(invalid(file, &key("duty"), b.duty, "must lie in (0, 1]").into());
            }
            if !(b.frequency_hz.is_finite() && b.frequency_hz > 0.0 && b.frequency_hz <= 500.0) {
                return Err(invalid(
                    file,
                    &key("frequency_hz"),
                    b.frequency_hz,
                    "must lie in (0, 500] Hz",
                )
                .into());
            }
            if b.cells == 0 || b.cells > 100 {
                return Err(invalid(file, &key("cells"), b.cells, "must lie in 1 ..= 100").into());
            }
        }
        if let Some(j) = &self.jitter {
            if !(j.isi_cv.is_finite() && (0.0..=0.5).contains(&j.isi_cv)) {
                return Err(
                    invalid(file, "jitter.isi_cv", j.isi_cv, "must lie in [0, 0.5]").into(),
                );
            }
        }
        self.stimulate.validate(file)?;
        Ok(())
    }

    /// An upper bound on the number of spikes [`BurstPattern::generate`]
    /// makes over `duration` (computed, not generated: to refuse a
    /// `period = 1e-9` or a `duration = 1e12` before any memory is used).
    pub fn spike_bound(&self, duration: f64) -> f64 {
        let cycles = (duration / self.period).ceil() + 1.0;
        // Jittered intervals are floored at 0.2 of 1/f.
        let jitter_floor = if self.jitter.is_some_and(|j| j.isi_cv > 0.0) {
            0.2
        } else {
            1.0
        };
        self.neurons
            .values()
            .map(|b| {
                let per_burst = (b.duty * self.period * b.frequency_hz / jitter_floor).ceil() + 1.0;
                f64::from(b.cells) * per_burst * cycles
            })
            .sum()
    }

    /// Checks that generating `duration` seconds stays within `limits`
    /// (spikes and cycles), naming `file`.
    pub fn check_limits(&self, file: &str, duration: f64, limits: &Limits) -> Result<(), SimError> {
        limits.check_spikes(
            &format!("{file} over {duration} s"),
            self.spike_bound(duration),
        )?;
        self.stimulate.check_limits(file, limits)
    }

    /// Generates the spike trains over `[0, duration)`.
    ///
    /// Cycle `k` starts at `k * period`; a type's burst starts at
    /// `(k + onset) * period` and lasts `duty * period`; cell `c` of `n` starts
    /// `c / n` of an interval late (cells are staggered, not synchronous); the
    /// intervals are `1 / frequency` times `1 + isi_cv * z` (z standard normal,
    /// floored at 0.2) with jitter, exactly `1 / frequency` without.
    pub fn generate(&self, duration: f64) -> SpikeTable {
        let mut rng = SplitMix64(self.jitter.map_or(0, |j| j.seed));
        let cv = self.jitter.map_or(0.0, |j| j.isi_cv);
        let mut table = SpikeTable::default();
        for (name, b) in &self.neurons {
            let isi = 1.0 / b.frequency_hz;
            let mut cells = BTreeMap::new();
            for c in 0..b.cells {
                let mut times = Vec::new();
                let mut k = 0u64;
                loop {
                    let start = (k as f64 + b.onset) * self.period;
                    if start >= duration {
                        break;
                    }
                    let end = (start + b.duty * self.period).min(duration);
                    let mut t = start + isi * f64::from(c) / f64::from(b.cells);
                    while t < end {
                        if times.last().is_none_or(|&p| t > p) {
                            times.push(t);
                        }
                        let factor = if cv > 0.0 {
                            (1.0 + cv * rng.normal()).max(0.2)
                        } else {
                            1.0
                        };
                        t += isi * factor;
                    }
                    k += 1;
                }
                cells.insert(
                    (c + 1).to_string(),
                    SpikeTrain::new(name, times).unwrap_or_default(),
                );
            }
            table.neurons.insert(name.clone(), cells);
        }
        table
    }

    /// Cycle start times over `[0, duration)`.
    pub fn cycle_starts(&self, duration: f64) -> Vec<f64> {
        (0..)
            .map(|k| k as f64 * self.period)
            .take_while(|&t| t < duration)
            .collect()
    }
}

/// Cycle starts found in a spike table: onsets of the bursts of the first
/// power-stroke type present (GM, then LG, then MG); a burst starts after a
/// silence of at least `gap` seconds in all cells of that type.
pub fn detect_cycles(table: &SpikeTable, gap: f64) -> Vec<f64> {
    for name in ["GM", "LG", "MG"] {
        if let Some(cells) = table.cells(name) {
            let mut all: Vec<f64> = cells
                .values()
                .flat_map(|c| c.times().iter().copied())
                .collect();
            all.sort_by(f64::total_cmp);
            let mut starts = Vec::new();
            let mut prev = f64::NEG_INFINITY;
            for t in all {
                if t - prev >= gap {
                    starts.push(t);
                }
                prev = t;
            }
            if !starts.is_empty() {
                return starts;
            }
        }
    }
    Vec::new()
}

/// A spike-time CSV of the model's neuron types ([`NEURONS`], case-sensitive):
/// an unknown name is an error naming its line.
pub fn parse_spikes(file: &str, text: &str) -> Result<SpikeTable, SimError> {
    activation::spikes::parse_csv_of(file, text, Some(&NEURONS))
        .map_err(|e| SimError::input(file, e))
}

/// The drive of each neuron type in [`NEURONS`] order (zero where there are no spikes).
/// Unknown neuron names in the table are an error naming `file`.
pub fn drives(
    table: &SpikeTable,
    params: &DriveParams,
    file: &str,
) -> Result<mill_model::model::Drives, SimError> {
    for name in table.neurons.keys() {
        NEURON_NAMES.index_of(file, "neuron", name)?;
    }
    let mut out: mill_model::model::Drives = std::array::from_fn(|_| Drive::Constant(0.0));
    for (k, name) in NEURONS.iter().enumerate() {
        if let Some(cells) = table.cells(name) {
            let trains: Vec<&SpikeTrain> = cells.values().collect();
            out[k] = Drive::Spikes(
                SpikeDrive::new(&trains, params).map_err(|e| SimError::input(file, e))?,
            );
        }
    }
    Ok(out)
}

/// A small, fast, reproducible generator (SplitMix64) with Box-Muller normals.
#[derive(Debug, Clone)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Standard normal.
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}
