//! `cargo xtask compare RUN_DIR RUN_DIR... [--out FILE.svg]`: any runs that
//! `simulate` wrote (patterns, spike files, models, network runs) in one
//! figure and one table of every chewing metric and its difference from the
//! first run's.

use crate::output::{read_text, write_atomic};
use anyhow::{Result, bail};
use gastric_mill::activation::SpikeTable;
use gastric_mill::chewing::ChewingSummary;
use gastric_mill::figures::{self, CompareRun};
use gastric_mill::runs::{differences, parse_record, trace_from_csv};
use gastric_mill::simulate::RunRecord;
use gastric_mill::simulate::Trace;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// Run folders written by `cargo xtask simulate` (two or more; the first is the reference).
    #[arg(required = true, num_args = 2..)]
    runs: Vec<PathBuf>,
    /// The figure [default: compare-<names>.svg beside the first run folder];
    /// the table is written beside it as .csv.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// One run folder, read back.
struct Folder {
    name: String,
    record: RunRecord,
    trace: Trace,
    spikes: Option<SpikeTable>,
}

/// The parts of a run folder every reader needs: its name, its run.json and
/// its spikes.csv (if the run had spike trains).
pub struct RunFiles {
    /// The folder's name.
    pub name: String,
    /// run.json.
    pub record: RunRecord,
    /// spikes.csv.
    pub spikes: Option<SpikeTable>,
}

/// Reads a run folder's run.json and spikes.csv; a folder without run.json
/// is named as not a run folder.
pub fn read_run_files(dir: &Path) -> Result<RunFiles> {
    let json = dir.join("run.json");
    if !json.exists() {
        bail!(
            "{}: not a run folder of `cargo xtask simulate` (it has no run.json)",
            dir.display()
        );
    }
    let record = parse_record(&json.display().to_string(), &read_text(&json)?)?;
    let spikes_file = dir.join("spikes.csv");
    let spikes = if spikes_file.exists() {
        let name = spikes_file.display().to_string();
        Some(gastric_mill::pattern::parse_spikes(
            &name,
            &read_text(&spikes_file)?,
        )?)
    } else {
        None
    };
    let name = dir.file_name().map_or(dir.display().to_string(), |n| {
        n.to_string_lossy().into_owned()
    });
    Ok(RunFiles {
        name,
        record,
        spikes,
    })
}

fn read_folder(dir: &Path) -> Result<Folder> {
    let RunFiles {
        name,
        record,
        spikes,
    } = read_run_files(dir)?;
    let csv = dir.join("trajectory.csv");
    let text = crate::output::read_output(&csv, &Default::default())?;
    gastric_mill::runs::check_trajectory(&csv.display().to_string(), &record, &text)?;
    let trace = trace_from_csv(&csv.display().to_string(), &text)?;
    Ok(Folder {
        name,
        record,
        trace,
        spikes,
    })
}

/// The table of every compared metric: each run's value and, after the
/// first, its difference from the first run's (and in per cent).
pub fn difference_table(names: &[&str], summaries: &[Option<ChewingSummary>]) -> String {
    let rows = differences(summaries);
    let w = names
        .iter()
        .map(|n| n.len())
        .max()
        .unwrap_or(0)
        .clamp(12, 40);
    let mut out = format!("{:<28}", "metric");
    for (k, n) in names.iter().enumerate() {
        out.push_str(&format!(" {n:>w$}"));
        if k > 0 {
            out.push_str(&format!(" {:>10} {:>8}", "difference", "%"));
        }
    }
    out.push('\n');
    for r in &rows {
        // Counts print as counts.
        let num = |v: Option<f64>| {
            v.map_or("-".to_owned(), |v| {
                if r.unit.is_empty() {
                    format!("{v:.0}")
                } else {
                    format!("{v:.3}")
                }
            })
        };
        out.push_str(&format!("{:<28}", row_label(r)));
        for k in 0..names.len() {
            out.push_str(&format!(" {:>w$}", num(r.values[k])));
            if k > 0 {
                out.push_str(&format!(
                    " {:>10} {:>8}",
                    num(r.diffs[k]).replace("-0.000", "0.000"),
                    r.rel[k].map_or("-".to_owned(), |v| format!("{:+.1}", 100.0 * v))
                ));
            }
        }
        out.push('\n');
    }
    out.push_str(
        "(means over the steady cycles; differences against the first run; `-`: no steady cycle)\n",
    );
    out
}

/// A metric's row label: its name, and its unit in parentheses.
fn row_label(r: &gastric_mill::runs::MetricRow) -> String {
    if r.unit.is_empty() {
        r.name.to_owned()
    } else {
        format!("{} ({})", r.name, r.unit)
    }
}

/// Several conditions in one compact table: metrics by rows, one column
/// per condition (labelled A, B, ...; the legend below names the runs),
/// each value with its change against the first in parentheses (% for
/// sizes, the difference for phases and counts).
pub fn condition_table(names: &[&str], summaries: &[Option<ChewingSummary>]) -> String {
    let rows = differences(summaries);
    let labels: Vec<String> = (0..names.len())
        .map(|k| gastric_mill::figures::letter(k).to_string())
        .collect();
    let cell = |r: &gastric_mill::runs::MetricRow, k: usize| -> String {
        let num = |v: f64| {
            if r.unit.is_empty() {
                format!("{v:.0}")
            } else {
                format!("{v:.3}")
            }
        };
        let Some(v) = r.values[k] else {
            return "-".into();
        };
        if k == 0 {
            return num(v);
        }
        match (r.rel[k], r.diffs[k]) {
            (Some(rel), _) => format!("{} ({:+.1} %)", num(v), 100.0 * rel),
            (None, Some(d)) if r.unit.is_empty() => format!("{} ({d:+.0})", num(v)),
            (None, Some(d)) => format!("{} ({:+.3})", num(v), d + 0.0),
            _ => num(v),
        }
    };
    let mut out = format!("{:<28}", "metric");
    for l in &labels {
        out.push_str(&format!(" {l:>17}"));
    }
    out.push('\n');
    for r in &rows {
        out.push_str(&format!("{:<28}", row_label(r)));
        for k in 0..names.len() {
            out.push_str(&format!(" {:>17}", cell(r, k)));
        }
        out.push('\n');
    }
    for (l, n) in labels.iter().zip(names) {
        out.push_str(&format!("{l}: {n}\n"));
    }
    out.push_str(
        "(means over the steady cycles; in parentheses the change against A; `-`: no steady cycle)\n",
    );
    out
}

/// The table as CSV: metric, unit, then per run its value, difference and relative difference.
fn difference_csv(names: &[&str], summaries: &[Option<ChewingSummary>]) -> String {
    let mut out = String::from("metric,unit");
    for n in names {
        out.push_str(&format!(",{n},{n} - first,{n} relative"));
    }
    out.push('\n');
    let num = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:?}"));
    for r in differences(summaries) {
        out.push_str(&format!("{},{}", r.name, r.unit));
        for k in 0..names.len() {
            out.push_str(&format!(
                ",{},{},{}",
                num(r.values[k]),
                num(r.diffs[k]),
                num(r.rel[k])
            ));
        }
        out.push('\n');
    }
    out
}

pub fn run(args: &Args) -> Result<()> {
    let folders: Vec<Folder> = args
        .runs
        .iter()
        .map(|d| read_folder(d))
        .collect::<Result<_>>()?;
    let names: Vec<&str> = folders.iter().map(|f| f.name.as_str()).collect();
    let svg = figures::compare(
        &folders
            .iter()
            .map(|f| CompareRun {
                name: &f.name,
                trace: &f.trace,
                spikes: f.spikes.as_ref(),
                closed_below: f.record.closed_gap_below_mm,
                cycles: &f.record.cycles,
            })
            .collect::<Vec<_>>(),
    );
    let out = match &args.out {
        Some(p) => p.clone(),
        None => args.runs[0]
            .parent()
            .unwrap_or(Path::new("."))
            .join(format!("compare-{}.svg", names.join("-"))),
    };
    let summaries: Vec<Option<ChewingSummary>> = folders.iter().map(|f| f.record.summary).collect();
    write_atomic(&out, svg.as_bytes())?;
    let table = out.with_extension("csv");
    write_atomic(&table, difference_csv(&names, &summaries).as_bytes())?;
    for f in &folders {
        let mut notes = Vec::new();
        if !f.record.complete {
            notes.push("INCOMPLETE".to_owned());
        }
        if !f.record.overrides.is_empty() {
            notes.push(format!("--set {}", f.record.overrides.join(" --set ")));
        }
        println!(
            "{}: {} (model {}, {}){}",
            f.name,
            f.record.input,
            f.record.model_hash,
            f.record.integrator,
            if notes.is_empty() {
                String::new()
            } else {
                format!("; {}", notes.join("; "))
            }
        );
    }
    println!();
    print!("{}", difference_table(&names, &summaries));
    println!("wrote {} and {}", out.display(), table.display());
    Ok(())
}
