//! Motor inputs resolved to spike trains, checked against the limits before
//! anything is generated: a burst pattern (TOML), a spike table read from a
//! CSV text, or a table built by a caller (the Python package's dict of
//! neuron -> spike times). One place for the command line and the Python
//! package, so that both run the same input the same way.

use crate::SimError;
use crate::pattern::{BurstPattern, detect_cycles, parse_spikes};
use crate::stimulus::Stimulation;
use activation::SpikeTable;
use mill_model::config::{check_name, parse_toml};
use mill_model::limits::Limits;
use mill_model::model::{Source, fnv1a};

/// A motor input as spike trains, ready to run.
#[derive(Debug, Clone, PartialEq)]
pub struct SpikeInput {
    /// The run's name (it names the output folder).
    pub name: String,
    /// Where it came from (a file, or a preset), for messages and run.json.
    pub source_name: String,
    /// Hash of the input's text and duration.
    pub hash: u64,
    /// The spike trains.
    pub table: SpikeTable,
    /// Cycle starts for the analysis, s.
    pub cycles: Vec<f64>,
    /// Simulated time, s.
    pub duration: f64,
    /// Muscles stimulated directly (a pattern file's `[stimulate]`, or
    /// [`SpikeInput::stimulated`]).
    pub stimulation: Stimulation,
}

impl SpikeInput {
    /// This input with `extra` muscles stimulated as well (named by `origin`
    /// in errors, e.g. `--stimulate`): the run's name gains
    /// `+stimulate-MUSCLE-...` and its hash the stimulation.
    pub fn stimulated(
        mut self,
        extra: Stimulation,
        origin: &str,
        limits: &Limits,
    ) -> Result<Self, SimError> {
        if extra.is_empty() {
            return Ok(self);
        }
        let names = extra.muscles().join("-");
        self.stimulation.merge(extra, origin)?;
        self.stimulation.check_limits(origin, limits)?;
        self.name = format!("{}+stimulate-{names}", self.name);
        self.hash = fnv1a(&[
            &format!("{:016x}", self.hash),
            &stimulation_text(&self.stimulation),
        ]);
        Ok(self)
    }
}

/// A stimulation as text, for hashes (one line per muscle, in name order).
fn stimulation_text(s: &Stimulation) -> String {
    s.0.iter()
        .map(|(m, s)| {
            format!(
                "{m} {:?} {:?} {:?} {} {:?}\n",
                s.frequency_hz, s.start, s.stop, s.trains, s.period
            )
        })
        .collect()
}

/// A run of direct stimulation alone, from rest, with no motor neuron
/// active: until 2 s after the last train ends unless `duration` is given.
/// Named `stimulate-MUSCLE-...`.
pub fn from_stimulation(
    stimulation: Stimulation,
    origin: &str,
    duration: Option<f64>,
    limits: &Limits,
    duration_name: &str,
) -> Result<SpikeInput, SimError> {
    if stimulation.is_empty() {
        return Err(
            mill_model::config::invalid(origin, "stimulate", "", "no muscle to stimulate").into(),
        );
    }
    stimulation.validate(origin)?;
    stimulation.check_limits(origin, limits)?;
    let end = stimulation.end();
    let duration = duration.unwrap_or(end + 2.0);
    check(
        duration,
        limits,
        duration_name,
        &format!("the end of the last train (t = {end} s) + 2 s"),
    )?;
    let text = stimulation_text(&stimulation);
    Ok(SpikeInput {
        name: format!("stimulate-{}", stimulation.muscles().join("-")),
        source_name: origin.to_owned(),
        hash: fnv1a(&[&text, &duration.to_string()]),
        table: SpikeTable::default(),
        cycles: Vec::new(),
        duration,
        stimulation,
    })
}

/// Checks a duration; `duration_name` is how the caller spells the
/// argument (`--duration`, `duration=`), `default_from` what the default was.
fn check(
    duration: f64,
    limits: &Limits,
    duration_name: &str,
    default_from: &str,
) -> Result<(), SimError> {
    limits
        .check_duration(
            duration,
            &format!("{duration_name}, or by default {default_from}"),
        )
        .map_err(SimError::from)
}

/// A burst pattern's input: 5 periods unless `duration` is given; the
/// pattern's limits are checked before its spikes are generated.
pub fn from_pattern(
    src: &Source,
    duration: Option<f64>,
    limits: &Limits,
    duration_name: &str,
) -> Result<SpikeInput, SimError> {
    let pattern: BurstPattern = parse_toml(&src.name, &src.text)?;
    pattern.validate(&src.name)?;
    let duration = duration.unwrap_or(5.0 * pattern.period);
    check(
        duration,
        limits,
        duration_name,
        &format!("5 periods of {}", src.name),
    )?;
    // Before generating anything: a period of 1e-9 s or a duration of 1e12 s
    // must not fill the memory with spikes.
    pattern.check_limits(&src.name, duration, limits)?;
    Ok(SpikeInput {
        name: pattern.name.clone(),
        source_name: src.name.clone(),
        hash: fnv1a(&[&src.text, &duration.to_string()]),
        table: pattern.generate(duration),
        cycles: pattern.cycle_starts(duration),
        duration,
        stimulation: pattern.stimulate.clone(),
    })
}

/// A spike CSV's input (`src.name` names the file, `stem` the run): until
/// the last spike + 2 s unless `duration` is given.
pub fn from_spike_csv(
    src: &Source,
    stem: &str,
    duration: Option<f64>,
    limits: &Limits,
    duration_name: &str,
) -> Result<SpikeInput, SimError> {
    let name = &src.name;
    limits.check_spikes(name, src.text.lines().count().saturating_sub(1) as f64)?;
    let table = parse_spikes(name, &src.text)?;
    check_name(name, "(the file name, which names the output folder)", stem)?;
    table_input(
        stem,
        name,
        table,
        fnv1a(&[&src.text]),
        duration,
        limits,
        duration_name,
    )
}

/// A spike table built by the caller, named `name` (from `source_name`):
/// until the last spike + 2 s unless `duration` is given; cycles are the
/// burst onsets of the first power-stroke type present (docs/simulate.md).
pub fn from_table(
    name: &str,
    source_name: &str,
    table: SpikeTable,
    duration: Option<f64>,
    limits: &Limits,
    duration_name: &str,
) -> Result<SpikeInput, SimError> {
    let hash = fnv1a(&[&activation::spikes::to_csv(&table)]);
    table_input(
        name,
        source_name,
        table,
        hash,
        duration,
        limits,
        duration_name,
    )
}

/// [`from_table`] with the input's hash given (a file's: its text's).
fn table_input(
    name: &str,
    source_name: &str,
    table: SpikeTable,
    hash: u64,
    duration: Option<f64>,
    limits: &Limits,
    duration_name: &str,
) -> Result<SpikeInput, SimError> {
    let spikes: usize = table
        .neurons
        .values()
        .flat_map(|cells| cells.values())
        .map(|t| t.len())
        .sum();
    if spikes == 0 {
        return Err(mill_model::config::invalid(
            source_name,
            "spikes",
            0,
            "no spike times: a run needs at least one spike of a neuron type",
        )
        .into());
    }
    limits.check_spikes(source_name, spikes as f64)?;
    let last = table.last_time().unwrap_or(0.0);
    let duration = duration.unwrap_or(last + 2.0);
    check(
        duration,
        limits,
        duration_name,
        &format!("the last spike of {source_name} (t = {last} s) + 2 s"),
    )?;
    Ok(SpikeInput {
        name: name.to_owned(),
        source_name: source_name.to_owned(),
        hash,
        cycles: detect_cycles(&table, 1.0),
        table,
        duration,
        stimulation: Stimulation::default(),
    })
}
