//! Spike trains and the spike-time CSV format.
//!
//! CSV: a header row naming the columns `neuron` and `time_s`, and optionally
//! `cell`; one spike a row; `#` starts a comment line. `neuron` is the neuron
//! type (GM, DG, LG, MG, LPG, ...), `cell` tells cells of one type apart
//! (default `1`). Within each cell, times must be finite, non-negative and
//! strictly increasing in file order.

use crate::ActivationError;
use std::collections::BTreeMap;

/// The spike times of one cell, s: finite, non-negative, strictly increasing.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SpikeTrain {
    times: Vec<f64>,
}

impl SpikeTrain {
    /// Validates a list of spike times; errors name `source_name` and the
    /// 1-based position of the offending time.
    pub fn new(source_name: &str, times: Vec<f64>) -> Result<Self, ActivationError> {
        let mut prev: Option<f64> = None;
        for (i, &t) in times.iter().enumerate() {
            check_time(source_name, i + 1, t, prev)?;
            prev = Some(t);
        }
        Ok(Self { times })
    }

    /// A regular train at `frequency_hz` from `start` (inclusive) to `stop`
    /// (exclusive), s: the pulse train of an isometric experiment.
    pub fn regular(start: f64, stop: f64, frequency_hz: f64) -> Result<Self, ActivationError> {
        crate::positive("stimulus.frequency_hz", frequency_hz)?;
        if !(start.is_finite() && start >= 0.0) {
            return Err(ActivationError::InvalidParameter {
                name: "stimulus.start".into(),
                value: start,
                rule: "must be finite and >= 0",
            });
        }
        if !(stop.is_finite() && stop >= start) {
            return Err(ActivationError::InvalidParameter {
                name: "stimulus.stop".into(),
                value: stop,
                rule: "must be finite and >= start",
            });
        }
        let count = ((stop - start) * frequency_hz - 1e-9).ceil().max(0.0) as usize;
        let times = (0..count)
            .map(|k| start + k as f64 / frequency_hz)
            .collect();
        Ok(Self { times })
    }

    /// The spike times, s.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Number of spikes.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// True when there are no spikes.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }
}

fn check_time(
    source_name: &str,
    line: usize,
    t: f64,
    prev: Option<f64>,
) -> Result<(), ActivationError> {
    let bad = |rule: String| ActivationError::BadRow {
        source_name: source_name.to_owned(),
        line,
        rule,
    };
    if !t.is_finite() {
        return Err(bad(format!("spike time {t} is not a finite number")));
    }
    if t < 0.0 {
        return Err(bad(format!("spike time {t} s is negative")));
    }
    match prev {
        Some(p) if t == p => Err(bad(format!("duplicate spike time {t} s in the same cell"))),
        Some(p) if t < p => Err(bad(format!(
            "spike time {t} s is earlier than the previous spike of the same cell ({p} s): times must be sorted"
        ))),
        _ => Ok(()),
    }
}

/// Spike trains by neuron type, then by cell.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SpikeTable {
    /// neuron type -> cell id -> train
    pub neurons: BTreeMap<String, BTreeMap<String, SpikeTrain>>,
}

impl SpikeTable {
    /// The cells of one neuron type, if any.
    pub fn cells(&self, neuron: &str) -> Option<&BTreeMap<String, SpikeTrain>> {
        self.neurons.get(neuron)
    }

    /// Latest spike time over all cells, s.
    pub fn last_time(&self) -> Option<f64> {
        self.neurons
            .values()
            .flat_map(|cells| cells.values())
            .filter_map(|train| train.times().last().copied())
            .reduce(f64::max)
    }
}

/// Parses the spike-time CSV (see the module docs). `source_name` (the file
/// name) and the line number appear in every error.
pub fn parse_csv(source_name: &str, text: &str) -> Result<SpikeTable, ActivationError> {
    parse_csv_of(source_name, text, None)
}

/// [`parse_csv`], with every row's neuron name checked against `known`
/// (case-sensitive): an unknown one is an error naming its line, and the
/// known name it differs from only by case, if there is one.
pub fn parse_csv_of(
    source_name: &str,
    text: &str,
    known: Option<&[&str]>,
) -> Result<SpikeTable, ActivationError> {
    let table = csv_table::Table::parse(source_name, text, "neuron,time_s")?;
    let bad = |line: usize, rule: String| ActivationError::from(table.rule(line, rule));
    let header_line = table.header_line();
    let neuron_col = table.column("neuron")?;
    let time_col = table.column("time_s")?;
    let cell_col = table.find("cell");
    table.only_columns(&["neuron", "time_s", "cell"])?;

    let mut raw: BTreeMap<String, BTreeMap<String, Vec<f64>>> = BTreeMap::new();
    for row in table.rows() {
        let row = &row?;
        let line = row.line();
        let neuron = row.get(neuron_col);
        if neuron.is_empty() {
            return Err(bad(line, "empty neuron name".into()));
        }
        if let Some(known) = known.filter(|k| !k.contains(&neuron)) {
            let hint = known
                .iter()
                .find(|k| k.eq_ignore_ascii_case(neuron))
                .map_or(String::new(), |k| {
                    format!("names are case-sensitive: did you mean `{k}`? ")
                });
            return Err(bad(
                line,
                format!(
                    "unknown neuron `{neuron}` ({hint}expected one of {})",
                    known.join(", ")
                ),
            ));
        }
        let cell = cell_col.map_or("1", |c| row.get(c));
        if cell.is_empty() {
            return Err(bad(
                line,
                "empty cell id (give every row of a `cell` column an id, e.g. 1)".into(),
            ));
        }
        let time = table.number(row, time_col)?;
        let times = raw
            .entry(neuron.to_owned())
            .or_default()
            .entry(cell.to_owned())
            .or_default();
        check_time(source_name, line, time, times.last().copied())?;
        times.push(time);
    }
    if raw.is_empty() {
        return Err(bad(
            header_line,
            "no spikes: the file has a header but no rows (a run would have no input at all)"
                .into(),
        ));
    }
    Ok(SpikeTable {
        neurons: raw
            .into_iter()
            .map(|(neuron, cells)| {
                let cells = cells
                    .into_iter()
                    .map(|(cell, times)| (cell, SpikeTrain { times }))
                    .collect();
                (neuron, cells)
            })
            .collect(),
    })
}

/// Writes a spike table as CSV (`neuron,cell,time_s`), sorted by time.
pub fn to_csv(table: &SpikeTable) -> String {
    let mut rows: Vec<(f64, &str, &str)> = table
        .neurons
        .iter()
        .flat_map(|(n, cells)| {
            cells.iter().flat_map(move |(c, train)| {
                train
                    .times()
                    .iter()
                    .map(move |&t| (t, n.as_str(), c.as_str()))
            })
        })
        .collect();
    rows.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(b.1)).then(a.2.cmp(b.2)));
    // Times as `{t}` prints them (the format of the run folders' spikes.csv).
    let rows = rows
        .into_iter()
        .map(|(t, n, c)| [n.to_owned(), c.to_owned(), t.to_string()]);
    csv_table::write(
        &["neuron", "cell", "time_s"],
        rows.collect::<Vec<_>>().iter(),
    )
}
