//! Reading back the run folders `simulate` writes (run.json,
//! trajectory.csv, spikes.csv), so that any runs can be compared after the
//! fact, and the differences of their chewing metrics.

use crate::SimError;
use crate::simulate::{RunRecord, TRACE_POINTS, Trace};
use chewing::ChewingSummary;
use mill_model::model::MUSCLES;
use serde::Deserialize;

/// The stamp of a trajectory.csv in its run.json: its data rows and the
/// FNV-1a hash of its bytes, so that a reader can tell a file cut, edited or
/// reordered after the run.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, Deserialize)]
pub struct TrajectoryStamp {
    /// Data rows (the header not counted).
    pub rows: u64,
    /// FNV-1a (64 bit) of the file's bytes, 16 hex digits.
    pub fnv1a: String,
}

/// The header an empty trajectory.csv is told it lacks (its start).
const TRAJECTORY_HEADER: &str = "t,<the 10 coordinates>,medial_y,...";

/// The times of a trajectory.csv's rows that a reader needs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RowTimes {
    /// The interval between the first two rows, s (0 with fewer rows).
    pub interval: f64,
    /// The last row's time, s (0 without rows).
    pub last: f64,
}

/// Checks a trajectory.csv text (`file`) against the run.json it came with:
/// times strictly increasing, the last row at the time the run reached, and
/// (records that carry it) the row count and the hash. A file cut at a row
/// boundary, or with rows shuffled, is refused by name. Returns the rows'
/// interval and last time.
pub fn check_trajectory(file: &str, record: &RunRecord, text: &str) -> Result<RowTimes, SimError> {
    let bad = |rule: String| SimError::Folder {
        file: file.to_owned(),
        rule,
    };
    let table = csv_table::Table::parse(file, text, TRAJECTORY_HEADER)?;
    let tc = table.column("t")?;
    let mut last: Option<f64> = None;
    let mut times = RowTimes::default();
    let mut row_error = None;
    for (k, row) in table.rows().enumerate() {
        let Ok(row) = row.map_err(|e| row_error = Some(e)) else {
            break;
        };
        let t = table.number(&row, tc)?;
        if k == 1 {
            times.interval = t - last.unwrap_or(t);
        }
        if let Some(prev) = last {
            if !(t > prev) {
                return Err(SimError::from(table.rule(
                    row.line(),
                    format!(
                        "t = {t} s does not follow the previous row's {prev} s: rows out of \
                         order, not as the run wrote them"
                    ),
                )));
            }
        }
        last = Some(t);
    }
    // The stamp before a bad row: a file cut inside a row is told it was cut.
    if let Some(stamp) = &record.trajectory {
        let rows = text.lines().count().saturating_sub(1) as u64;
        if stamp.rows != rows {
            return Err(bad(format!(
                "has {rows} rows, but its run.json recorded {}: the file was cut or extended \
                 after the run",
                stamp.rows
            )));
        }
        let mut h = mill_model::model::Fnv1aStream::default();
        h.update(text.as_bytes());
        if h.hex() != stamp.fnv1a {
            return Err(bad(format!(
                "its contents are not the ones its run.json recorded (hash {} against {}): the \
                 file was edited after the run",
                h.hex(),
                stamp.fnv1a
            )));
        }
    }
    if let Some(e) = row_error {
        return Err(e.into());
    }
    if let (Some(t_end), Some(t)) = (record.t_end, last) {
        if (t - t_end).abs() > 1e-9 * t_end.abs().max(1.0) {
            return Err(bad(format!(
                "ends at t = {t} s, but the run reached {t_end} s (run.json): the file was cut"
            )));
        }
    }
    times.last = last.unwrap_or(0.0);
    Ok(times)
}

/// Parses a run.json text (`file` names it in errors).
pub fn parse_record(file: &str, text: &str) -> Result<RunRecord, SimError> {
    serde_json::from_str(text).map_err(|e| SimError::Folder {
        file: file.to_owned(),
        rule: format!("not a run record of gastric-mill: {e}"),
    })
}

/// The figure trace of a trajectory.csv text: the columns the figures use,
/// every k-th row so that at most [`TRACE_POINTS`] are kept.
pub fn trace_from_csv(file: &str, text: &str) -> Result<Trace, SimError> {
    let table = csv_table::Table::parse(file, text, TRAJECTORY_HEADER)?;
    let col = |name: &str| table.column(name);
    let (t, my, mz, lx, ly) = (
        col("t")?,
        col("medial_y")?,
        col("medial_z")?,
        col("lateral_x")?,
        col("lateral_y")?,
    );
    let act: Vec<usize> = MUSCLES
        .iter()
        .map(|m| col(&format!("{m}_activation")))
        .collect::<Result<_, _>>()?;
    let rows = text.lines().count().saturating_sub(1);
    let stride = rows.div_ceil(TRACE_POINTS).max(1);
    let mut trace = Trace::default();
    for (k, row) in table.rows().enumerate() {
        let row = row?;
        if k % stride != 0 {
            continue;
        }
        let num = |i: usize| table.number(&row, i);
        trace.t.push(num(t)?);
        trace.medial_y.push(num(my)?);
        trace.medial_z.push(num(mz)?);
        trace.lateral_x.push(num(lx)?);
        trace.lateral_y.push(num(ly)?);
        for (v, &i) in trace.activation.iter_mut().zip(&act) {
            v.push(num(i)?);
        }
    }
    Ok(trace)
}

/// A compared metric: its name, its unit, and how to read it from a summary.
pub type Metric = (&'static str, &'static str, fn(&ChewingSummary) -> f64);

/// The metrics a comparison reports.
pub const COMPARED: [Metric; 8] = [
    ("forward excursion", "mm", |s| s.forward_excursion),
    ("gap open", "mm", |s| s.gap_open),
    ("gap closed", "mm", |s| s.gap_closed),
    ("closure phase", "cycles", |s| s.closure_phase),
    ("forward while closed", "mm", |s| s.forward_while_closed),
    ("cut-and-grind cycles", "", |s| s.cut_and_grind as f64),
    ("squeeze cycles", "", |s| s.squeeze as f64),
    ("steady cycles", "", |s| s.cycles as f64),
];

/// One metric of a comparison: each run's value and its difference from the
/// first run's (absolute and relative); `None` where a run has no steady
/// cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct MetricRow {
    /// The metric.
    pub name: &'static str,
    /// Its unit.
    pub unit: &'static str,
    /// Per run.
    pub values: Vec<Option<f64>>,
    /// Per run, minus the first run's.
    pub diffs: Vec<Option<f64>>,
    /// Per run, relative to the first run's (`None` also where that is 0).
    pub rel: Vec<Option<f64>>,
}

/// Every [`COMPARED`] metric of `summaries` against the first one.
pub fn differences(summaries: &[Option<ChewingSummary>]) -> Vec<MetricRow> {
    COMPARED
        .iter()
        .map(|(name, unit, f)| {
            let values: Vec<Option<f64>> = summaries.iter().map(|s| s.as_ref().map(f)).collect();
            let base = values.first().copied().flatten();
            let diffs = values.iter().map(|v| Some(v.as_ref()? - base?)).collect();
            // A relative change only of a size (mm): a phase is signed, so
            // its ratio to the first run's means nothing, and a count's
            // difference says all.
            let sized = *unit == "mm";
            let rel = values
                .iter()
                .map(|v| {
                    let (b, v) = (base?, (*v)?);
                    (sized && b != 0.0).then(|| (v - b) / b.abs())
                })
                .collect();
            MetricRow {
                name,
                unit,
                values,
                diffs,
                rel,
            }
        })
        .collect()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn differences_are_against_the_first_run_and_absent_stays_absent() {
        let a = ChewingSummary {
            cycles: 3,
            forward_while_closed: 2.0,
            ..Default::default()
        };
        let b = ChewingSummary {
            forward_while_closed: 2.5,
            ..a
        };
        let rows = differences(&[Some(a), Some(b), None]);
        let fwc = rows
            .iter()
            .find(|r| r.name == "forward while closed")
            .unwrap();
        assert_eq!(fwc.values, vec![Some(2.0), Some(2.5), None]);
        assert_eq!(fwc.diffs, vec![Some(0.0), Some(0.5), None]);
        assert_eq!(fwc.rel, vec![Some(0.0), Some(0.25), None]);
        // a zero base has no relative difference
        let gap = rows.iter().find(|r| r.name == "gap open").unwrap();
        assert_eq!(gap.rel, vec![None, None, None]);
        // No percentage of a signed phase or of a count.
        let c = ChewingSummary {
            closure_phase: -0.2,
            ..a
        };
        let d = ChewingSummary {
            closure_phase: 0.1,
            cycles: 4,
            ..a
        };
        let rows = differences(&[Some(c), Some(d)]);
        for name in ["closure phase", "steady cycles", "squeeze cycles"] {
            let r = rows.iter().find(|r| r.name == name).unwrap();
            assert_eq!(r.rel, vec![None, None], "{name}");
        }
    }

    #[test]
    fn a_record_of_an_older_version_reads_and_a_record_reads_back_as_written() {
        let old = r#"{"version": "0.0.9", "model_hash": "00000000000000aa", "input_hash": "00000000000000bb",
            "input": "proctolin", "integrator": "rk4", "complete": true, "summary": null, "future_key": 1}"#;
        let r = parse_record("old/run.json", old).unwrap();
        assert_eq!(
            (r.duration, r.t_end, r.closed_gap_below_mm),
            (None, None, None)
        );
        assert_eq!((r.steps, r.trajectory.as_ref()), (0, None));
        let written = serde_json::to_string_pretty(&r).unwrap();
        assert!(!written.contains("trajectory") && !written.contains("muscle_modulators"));
        assert_eq!(parse_record("new/run.json", &written).unwrap(), r);
        let e = parse_record("bad/run.json", "{}").unwrap_err().to_string();
        assert!(
            e.contains("bad/run.json") && e.contains("not a run record"),
            "{e}"
        );
    }

    #[test]
    fn a_trajectory_reads_back_and_bad_numbers_are_named() {
        let mut text = mill_model::model::Observation::header();
        let cols = text.split(',').count();
        text.push('\n');
        for k in 0..3 {
            let row: Vec<String> = (0..cols).map(|i| format!("{}", k * 100 + i)).collect();
            text.push_str(&row.join(","));
            text.push('\n');
        }
        let tr = trace_from_csv("t.csv", &text).unwrap();
        assert_eq!(tr.t, vec![0.0, 100.0, 200.0]);
        assert_eq!(tr.medial_y.len(), 3);
        let bad = text.replacen("100,", "x,", 1);
        let e = trace_from_csv("t.csv", &bad).unwrap_err().to_string();
        assert!(e.contains("t.csv:3") && e.contains("not a number"), "{e}");
        let short = text.replacen(",1,", ",", 1);
        let e = trace_from_csv("t.csv", &short).unwrap_err().to_string();
        assert!(e.contains("t.csv:2") && e.contains("fields"), "{e}");
    }
}
