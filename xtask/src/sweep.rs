//! `cargo xtask sweep <sweep.toml> [--out DIR] [--resume] [--shard I/N] [--threads N]`,
//! `cargo xtask sweep merge <shard.csv>... --out FILE`,
//! `cargo xtask sensitivity <sweep.toml> [--out DIR]`.

use crate::output::{read_text, write_atomic};
use anyhow::{Context, Result, bail};
use gastric_mill::config::parse_toml;
use gastric_mill::geometry::shipped_pattern;
use gastric_mill::model::Source;
use gastric_mill::sweep::{BaseConfigs, SENSITIVITY_METRICS, SweepSpec, run_point, sensitivity};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::fs::OpenOptions;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    /// The sweep TOML, or `merge` followed by shard result files.
    #[arg(required = true, num_args = 1..)]
    inputs: Vec<PathBuf>,
    /// Output folder (sweep) or file (merge).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Run only the runs missing from an existing results file.
    #[arg(long)]
    resume: bool,
    /// Run the deterministic slice I of N (runs with index % N == I).
    #[arg(long)]
    shard: Option<String>,
    /// Worker threads [default: all cores].
    #[arg(long)]
    threads: Option<usize>,
}

#[derive(clap::Args)]
pub struct SensitivityArgs {
    /// The sweep TOML (its parameters, at the base configs' values).
    sweep: PathBuf,
    /// Relative step of the central differences.
    #[arg(long, default_value_t = 0.01)]
    step: f64,
    /// Output folder.
    #[arg(long, default_value = "out/sensitivity")]
    out: PathBuf,
}

fn load(sweep: &Path) -> Result<(SweepSpec, BaseConfigs)> {
    let name = sweep.display().to_string();
    let spec: SweepSpec = parse_toml(&name, &read_text(sweep)?)?;
    spec.validate(&name)?;
    let pattern = match shipped_pattern(&spec.pattern) {
        Some(p) => p,
        None => {
            let p = sweep.parent().unwrap_or(Path::new(".")).join(&spec.pattern);
            Source {
                name: p.display().to_string(),
                text: read_text(&p)?,
            }
        }
    };
    Ok((spec, BaseConfigs::shipped(pattern)?))
}

fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let (i, n) = s.split_once('/').context("--shard takes I/N, e.g. 0/4")?;
    let (i, n): (usize, usize) = (i.trim().parse()?, n.trim().parse()?);
    if n == 0 || i >= n {
        bail!("--shard {s}: need 0 <= I < N");
    }
    Ok((i, n))
}

/// Complete rows of an existing results file by run index; a trailing partial
/// line (a run killed while writing) is dropped and the file truncated to it.
fn existing_rows(path: &Path, header: &str) -> Result<BTreeMap<usize, String>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let complete_len = text.rfind('\n').map_or(0, |i| i + 1);
    if complete_len < text.len() {
        let f = OpenOptions::new().write(true).open(path)?;
        f.set_len(complete_len as u64)?;
    }
    let mut lines = text[..complete_len].lines();
    match lines.next() {
        Some(h) if h == header => {}
        Some(h) => bail!(
            "{}: its header `{h}` is not this sweep's `{header}`",
            path.display()
        ),
        None => return Ok(BTreeMap::new()),
    }
    let mut rows = BTreeMap::new();
    for (k, line) in lines.enumerate() {
        let idx: usize = line
            .split(',')
            .next()
            .and_then(|v| v.parse().ok())
            .with_context(|| format!("{}:{}: no run index", path.display(), k + 2))?;
        rows.insert(idx, line.to_owned());
    }
    Ok(rows)
}

pub fn run(args: &Args) -> Result<()> {
    if args.inputs[0].as_os_str() == "merge" {
        return merge(&args.inputs[1..], args.out.as_deref());
    }
    if args.inputs.len() != 1 {
        bail!("give one sweep file (or `merge` and shard files)");
    }
    let (spec, base) = load(&args.inputs[0])?;
    let runs = spec.runs();
    let header = spec.header();
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/sweeps"));
    std::fs::create_dir_all(&dir)?;
    let (shard_i, shard_n) = args
        .shard
        .as_deref()
        .map(parse_shard)
        .transpose()?
        .unwrap_or((0, 1));
    let file = if shard_n > 1 {
        dir.join(format!("{}.shard-{shard_i}-of-{shard_n}.csv", spec.name))
    } else {
        dir.join(format!("{}.csv", spec.name))
    };
    let done = if file.exists() {
        if !args.resume {
            bail!(
                "{} exists: use --resume to finish it, or remove it",
                file.display()
            );
        }
        existing_rows(&file, &header)?
    } else {
        std::fs::write(&file, format!("{header}\n"))?;
        BTreeMap::new()
    };
    let pending: Vec<(usize, &Vec<f64>)> = runs
        .iter()
        .enumerate()
        .filter(|(i, _)| i % shard_n == shard_i && !done.contains_key(i))
        .collect();
    let total = pending.len();
    let mut out = OpenOptions::new().append(true).open(&file)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()?;
    let show = std::io::stderr().is_terminal();
    let started = Instant::now();
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    let mut written = 0usize;
    std::thread::scope(|s| -> Result<()> {
        s.spawn(|| {
            pool.install(|| {
                pending.par_iter().for_each_with(tx, |tx, (i, v)| {
                    let _ = tx.send(run_point(&spec, &base, *i, v));
                });
            });
        });
        for row in rx {
            out.write_all(row.as_bytes())?;
            out.write_all(b"\n")?;
            out.flush()?;
            written += 1;
            if show {
                let el = started.elapsed().as_secs_f64();
                let rate = written as f64 / el.max(1e-9);
                let eta = (total - written) as f64 / rate.max(1e-9);
                eprint!(
                    "\r{}: {written}/{total} runs, {rate:.1} runs/s, {eta:.0} s left   ",
                    spec.name
                );
            }
        }
        Ok(())
    })?;
    if show {
        eprintln!();
    }
    let wall = started.elapsed().as_secs_f64();
    // Finished: rewrite the file in run order (atomically), so that a sweep's
    // results do not depend on the thread count or on interruptions.
    drop(out);
    let rows = existing_rows(&file, &header)?;
    let mut text = format!("{header}\n");
    for row in rows.values() {
        text.push_str(row);
        text.push('\n');
    }
    write_atomic(&file, text.as_bytes())?;
    println!(
        "{}: {written} runs in {wall:.2} s ({} done before); results in {}",
        spec.name,
        done.len(),
        file.display()
    );
    Ok(())
}

fn merge(files: &[PathBuf], out: Option<&Path>) -> Result<()> {
    let out = out.context("merge needs --out FILE")?;
    let mut header: Option<String> = None;
    let mut rows: BTreeMap<usize, String> = BTreeMap::new();
    for f in files {
        let text = read_text(f)?;
        let h = text.lines().next().unwrap_or("").to_owned();
        if let Some(prev) = &header {
            if *prev != h {
                bail!("{}: header differs from the first shard's", f.display());
            }
        }
        header = Some(h.clone());
        for (idx, row) in existing_rows(f, &h)? {
            if let Some(prev) = rows.get(&idx) {
                if *prev != row {
                    bail!("run {idx} differs between shards ({})", f.display());
                }
            }
            rows.insert(idx, row);
        }
    }
    let mut text = header.context("no files to merge")?;
    text.push('\n');
    for row in rows.values() {
        text.push_str(row);
        text.push('\n');
    }
    write_atomic(out, text.as_bytes())?;
    println!(
        "merged {} runs from {} files into {}",
        rows.len(),
        files.len(),
        out.display()
    );
    Ok(())
}

pub fn run_sensitivity(args: &SensitivityArgs) -> Result<()> {
    let (spec, base) = load(&args.sweep)?;
    let rows = sensitivity(&spec, &base, args.step)?;
    let mut ranked = rows.clone();
    ranked.sort_by(|a, b| b.values[3].abs().total_cmp(&a.values[3].abs()));
    let mut table = format!(
        "{:<36} {:>12}",
        "parameter (ranked by |S| of forward_while_closed)", "base"
    );
    for m in SENSITIVITY_METRICS {
        table.push_str(&format!(" {m:>21}"));
    }
    table.push('\n');
    for r in &ranked {
        table.push_str(&format!("{:<36} {:>12.5}", r.path, r.base));
        for v in &r.values {
            table.push_str(&format!(" {v:>21.4}"));
        }
        table.push('\n');
    }
    table.push_str(&format!(
        "(normalised sensitivities (dm/m)/(dp/p), central differences at +-{} %)\n",
        100.0 * args.step
    ));
    std::fs::create_dir_all(&args.out)?;
    write_atomic(&args.out.join("sensitivity.txt"), table.as_bytes())?;
    let bars: Vec<(String, f64)> = ranked
        .iter()
        .map(|r| (r.path.clone(), r.values[3]))
        .collect();
    write_atomic(
        &args.out.join("sensitivity.svg"),
        gastric_mill::figures::bars(
            "sensitivity of the forward movement while closed, (dm/m)/(dp/p)",
            &bars,
        )
        .as_bytes(),
    )?;
    print!("{table}");
    println!(
        "wrote {}/sensitivity.txt and sensitivity.svg",
        args.out.display()
    );
    Ok(())
}
