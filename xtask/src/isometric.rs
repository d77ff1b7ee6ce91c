//! `cargo xtask isometric <experiment.toml> [--out PATH]`: one experiment
//! (a `[stimulus]`), or a protocol of runs (a `[protocol]`, see
//! gastric_mill::protocol) written to a folder.

use crate::output::{csv, lock_folder, read_text, write_atomic};
use anyhow::Result;
use gastric_mill::config::parse_toml;
use gastric_mill::figures;
use gastric_mill::isometric::{Isometric, IsometricConfig, IsometricSample};
use gastric_mill::model::Source;
use gastric_mill::overrides::Overrides;
use gastric_mill::protocol::{Protocol, ProtocolConfig, check_protocol_size};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// The experiment TOML (see configs/isometric/).
    experiment: PathBuf,
    /// Output CSV [default: out/isometric/<experiment name>.csv]; for a
    /// protocol, the output folder [default: out/isometric/<name>/].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Change a value of the experiment: PATH=VALUE, e.g.
    /// experiment.stimulus.frequency_hz=10; repeatable.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<String>,
    #[command(flatten)]
    limits: crate::limits::LimitArgs,
}

pub fn run(args: &Args) -> Result<()> {
    let set = Overrides::parse(&args.set)?;
    set.check_heads("isometric", &["experiment"])?;
    let src = set.apply(
        "experiment",
        &Source {
            name: args.experiment.display().to_string(),
            text: read_text(&args.experiment)?,
        },
    )?;
    let (file, text) = (src.name, src.text);
    let doc: toml::Table = parse_toml(&file, &text)?;
    if doc.contains_key("protocol") {
        return run_protocol(args, &file, &text);
    }
    let cfg: IsometricConfig = parse_toml(&file, &text)?;
    cfg.check_limits(&file, &args.limits.limits())?;
    let experiment = Isometric::new(&file, &cfg)?;
    let mut rows = Vec::new();
    let stats = experiment.run(|s| rows.push(s.values()))?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/isometric").join(format!("{}.csv", stem(args))));
    write_atomic(&out, csv(&IsometricSample::COLUMNS, &rows).as_bytes())?;
    let peak = rows.iter().map(|r| r[5]).fold(0.0f64, f64::max);
    println!(
        "wrote {} ({} rows; peak tension {peak:.2} mN; {} RK4 steps, {} RHS evaluations)",
        out.display(),
        rows.len(),
        stats.steps,
        stats.rhs_evals
    );
    Ok(())
}

/// The stem of the experiment file (names the default output).
fn stem(args: &Args) -> String {
    args.experiment
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "isometric".into())
}

/// A protocol: every run, then traces.csv, peaks.csv and the figure in one folder.
fn run_protocol(args: &Args, file: &str, text: &str) -> Result<()> {
    let cfg: ProtocolConfig = parse_toml(file, text)?;
    let spikes = match &cfg.protocol {
        Protocol::Replay { file: f, .. } => {
            let dir = args.experiment.parent().unwrap_or(Path::new(""));
            Some(read_text(&dir.join(f))?)
        }
        _ => None,
    };
    gastric_mill::protocol::check_protocol_rig(file, &cfg, &args.limits.limits())?;
    check_protocol_size(file, &cfg, spikes.as_deref())?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/isometric").join(stem(args)));
    let mut inputs = vec![args.experiment.as_path()];
    let replay = match &cfg.protocol {
        Protocol::Replay { file: f, .. } => {
            Some(args.experiment.parent().unwrap_or(Path::new("")).join(f))
        }
        _ => None,
    };
    inputs.extend(replay.as_deref());
    run_folder::check_inputs_outside(&out, &inputs)?;
    // Refused before anything is created (the lock file); checked again
    // under the lock.
    run_folder::check_replaceable(&out, run_folder::OutputKind::Protocol)?;
    let lock = lock_folder(run_folder::atomic::parent_of(&out))?;
    let dir = run_folder::AtomicDir::under(&lock, &out, run_folder::OutputKind::Protocol)?;
    let show = std::io::stderr().is_terminal();
    let runs = gastric_mill::protocol::run_protocol(file, &cfg, spikes.as_deref(), |done, all| {
        if show {
            eprint!("\r{done}/{all} runs");
            if done == all {
                eprintln!();
            }
        }
    })?;
    let trace_columns: Vec<&str> = ["variant", "run"]
        .into_iter()
        .chain(IsometricSample::COLUMNS)
        .collect();
    let mut traces: Vec<Vec<String>> = Vec::new();
    let mut peaks: Vec<Vec<String>> = Vec::new();
    for r in &runs {
        for s in &r.samples {
            let mut row = vec![r.variant.clone(), r.label.clone()];
            row.extend(s.values().iter().map(|v| format!("{v:.6}")));
            traces.push(row);
        }
        let active = r.active_peaks();
        for (k, (p, a)) in r.peaks.iter().zip(&active).enumerate() {
            peaks.push(vec![
                r.variant.clone(),
                r.label.clone(),
                r.frequency_hz.to_string(),
                // No interval (a single burst): an empty cell, never "NaN".
                if r.interval.is_finite() {
                    r.interval.to_string()
                } else {
                    String::new()
                },
                r.spikes.to_string(),
                (k + 1).to_string(),
                r.onsets[k].to_string(),
                p.to_string(),
                a.to_string(),
                (a / active[0]).to_string(),
            ]);
        }
    }
    let peak_columns = [
        "variant",
        "run",
        "frequency_hz",
        "interval_s",
        "spikes",
        "train",
        "onset_s",
        "peak_mN",
        "active_mN",
        "active_over_first",
    ];
    dir.write(
        "traces.csv",
        csv_table::write(&trace_columns, &traces).as_bytes(),
    )?;
    dir.write(
        "peaks.csv",
        csv_table::write(&peak_columns, &peaks).as_bytes(),
    )?;
    dir.write(
        "protocol.svg",
        figures::protocol_figure(&stem(args), &cfg.protocol, &runs).as_bytes(),
    )?;
    dir.write("protocol.toml", text.as_bytes())?;
    let done = dir.commit()?;
    println!("wrote {} ({} runs)", done.display(), runs.len());
    for r in &runs {
        let a = r.active_peaks();
        println!(
            "  {:<12} {:<22} active peak {:>8.2} mN first, {:>8.2} mN last (last/first {:.3})",
            r.variant,
            r.label,
            a.first().copied().unwrap_or(f64::NAN),
            a.last().copied().unwrap_or(f64::NAN),
            r.last_over_first()
        );
    }
    Ok(())
}
