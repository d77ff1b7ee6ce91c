//! `cargo xtask sweep <sweep.toml> [--out DIR] [--resume] [--shard I/N] [--threads N]`,
//! `cargo xtask sweep merge <shard.csv>... (--sweep F | --expect N) --out FILE [--allow-partial]`,
//! `cargo xtask sweep status <sweep.toml> [--out DIR]`,
//! `cargo xtask sensitivity <sweep.toml> [--out DIR]`.

use crate::limits::LimitArgs;
use crate::output::{holder, lock_folder, warn, write_atomic};
use anyhow::{Context, Result, bail};
use gastric_mill::limits::Limits;
use gastric_mill::overrides::Overrides;
use gastric_mill::sweep::{
    CheckedResults, PLAN_COLUMN, Plan, SENSITIVITY_METRICS, load_sweep, results_text, sensitivity,
};
use rayon::prelude::*;
use run_folder::ResultsFile;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args, Clone)]
pub struct Args {
    /// The sweep TOML; or `merge` followed by result files; or `status` or
    /// `analyse` and the sweep TOML.
    #[arg(required = true, num_args = 1..)]
    pub(crate) inputs: Vec<PathBuf>,
    /// Output folder (sweep, status) or file (merge).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Run only the runs missing from an existing results file (its rows are
    /// checked against the plan; invalid ones are rerun).
    #[arg(long)]
    resume: bool,
    /// Run the deterministic slice I of N (runs with index % N == I).
    #[arg(long)]
    pub(crate) shard: Option<String>,
    /// Worker threads [default: all cores].
    #[arg(long)]
    threads: Option<usize>,
    /// Run every run alone, not four at a time in SIMD lanes (the rows are
    /// the same either way; for comparing speed).
    #[arg(long)]
    no_lanes: bool,
    /// merge: the sweep file the results belong to (checks the plan and
    /// knows which runs make it complete).
    #[arg(long)]
    sweep: Option<PathBuf>,
    /// merge without the sweep file: the number of runs that make it complete.
    #[arg(long, conflicts_with = "sweep")]
    expect: Option<usize>,
    /// merge: write what exists even if runs are missing (they are named).
    #[arg(long)]
    allow_partial: bool,
    /// Change a number of the base configs for every run (PATH=VALUE, the
    /// sweep's config paths, e.g. muscles.gm4.v0=5); repeatable.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub(crate) set: Vec<String>,
    /// Also keep every run's trajectory, as <out>/<name>-runs/run-<index>.csv.
    #[arg(long)]
    trajectories: bool,
    /// analyse: the metrics whose indices are computed [default: the four
    /// chewing metrics of `sensitivity`]; repeatable.
    #[arg(long, value_name = "METRIC")]
    metric: Vec<String>,
    /// After the sweep: plot METRIC (a results column, e.g. forward_while_closed)
    /// against the swept values, as <out>/<name>-<METRIC>.svg.
    #[arg(long, value_name = "METRIC")]
    plot: Option<String>,
    #[command(flatten)]
    pub(crate) limits: LimitArgs,
}

#[derive(clap::Args)]
pub struct SensitivityArgs {
    /// The sweep TOML (its parameters, at the base configs' values).
    sweep: PathBuf,
    /// Relative step of the central differences, in (0, 0.5].
    #[arg(long, default_value_t = 0.01)]
    step: f64,
    /// Output folder.
    #[arg(long, default_value = "out/sensitivity")]
    out: PathBuf,
    /// Change a number of the base configs (PATH=VALUE); repeatable.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<String>,
}

pub(crate) fn load_plan(sweep: &Path, set: &[String], limits: &Limits) -> Result<Plan> {
    let (spec, base) = load_sweep(sweep, &Overrides::parse(set)?)?;
    Ok(Plan::new(&sweep.display().to_string(), spec, base, limits)?)
}

pub(crate) fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let rule = || {
        format!(
            "--shard takes I/N with whole numbers 0 <= I < N (e.g. 0/4 for the first of four), not `{s}`"
        )
    };
    let (i, n) = s.split_once('/').with_context(rule)?;
    let (Ok(i), Ok(n)) = (i.trim().parse::<usize>(), n.trim().parse::<usize>()) else {
        bail!(rule());
    };
    if n == 0 || i >= n {
        bail!(rule());
    }
    Ok((i, n))
}

/// The folder of a sweep's results: `--out`, or out/sweeps.
pub(crate) fn sweep_dir(args: &Args) -> PathBuf {
    args.out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/sweeps"))
}

/// The results file of a sweep (or of one shard) in `dir`.
fn results_file(dir: &Path, name: &str, (i, n): (usize, usize)) -> PathBuf {
    if n > 1 {
        dir.join(format!("{name}.shard-{i}-of-{n}.csv"))
    } else {
        dir.join(format!("{name}.csv"))
    }
}

/// The sweep name and shard of a results file name ([`results_file`]'s
/// inverse): `NAME.csv` is `(NAME, (0, 1))`, `NAME.shard-I-of-N.csv` `(NAME, (I, N))`.
fn shard_of(file_name: &str) -> Option<(&str, (usize, usize))> {
    let stem = file_name.strip_suffix(".csv")?;
    match stem.rsplit_once(".shard-") {
        Some((name, rest)) => {
            let (i, n) = rest.split_once("-of-")?;
            Some((name, (i.parse().ok()?, n.parse().ok()?)))
        }
        None => Some((stem, (0, 1))),
    }
}

/// Reads and checks an existing results file (read only).
fn read_checked(plan: &Plan, path: &Path, shard: (usize, usize)) -> Result<CheckedResults> {
    Ok(run_folder::read_checked(plan, path, shard)?)
}

pub fn run(args: &Args) -> Result<()> {
    match args.inputs[0].as_os_str().to_str() {
        Some("merge") => return merge(args),
        Some("status") => return status(args),
        Some("analyse") | Some("analyze") => return analyse(args),
        _ => {}
    }
    if args.inputs.len() != 1 {
        bail!("give one sweep file (or `merge` and result files, or `status` and a sweep file)");
    }
    // The flags are checked before the sweep file is read.
    checked_shard(args)?;
    let plan = load_plan(&args.inputs[0], &args.set, &args.limits.limits())?;
    run_plan(args, &plan)
}

/// The `--shard` slice, after checking it and `--plot`.
fn checked_shard(args: &Args) -> Result<(usize, usize)> {
    let shard = args
        .shard
        .as_deref()
        .map(parse_shard)
        .transpose()?
        .unwrap_or((0, 1));
    if let Some(m) = &args.plot {
        if !gastric_mill::figures::PLOTTABLE.contains(&m.as_str()) {
            bail!(
                "--plot {m}: must be one of {}",
                gastric_mill::figures::PLOTTABLE.join(", ")
            );
        }
    }
    Ok(shard)
}

/// Runs (or resumes, or shards) the sweep `plan`, loaded from `args`' file.
pub(crate) fn run_plan(args: &Args, plan: &Plan) -> Result<()> {
    let shard = checked_shard(args)?;
    let limits = args.limits.limits();
    if args.trajectories && plan.spec.compare.is_some() {
        bail!(
            "--trajectories keeps one trajectory per run; a sweep that compares two patterns \
             (`compare`) has two: simulate a sample of interest with --set instead"
        );
    }
    let header = plan.header();
    let dir = sweep_dir(args);
    let file = results_file(&dir, &plan.spec.name, shard);
    // One writer per results file (shards of one sweep may share a folder).
    let mut results = ResultsFile::open(plan, &file, shard, args.resume, &holder())?;
    warn(results.notes());
    let done = results.done().len();
    let pending = results.pending();
    let total = pending.len();
    let runs_dir = dir.join(format!("{}-runs", plan.spec.name));
    if args.trajectories {
        let est = gastric_mill::sweep::check_run_cost(&plan.spec, &plan.base, &limits)?;
        let bytes = est.bytes as f64 * total as f64;
        if bytes > limits.max_output_bytes as f64 {
            bail!(
                "refused before starting (output): --trajectories would write {} ({total} runs of {}); \
                 raise --max-output, coarsen the sweep's solver.output_step, or drop --trajectories",
                gastric_mill::limits::human_bytes(bytes),
                gastric_mill::limits::human_bytes(est.bytes as f64)
            );
        }
        crate::output::create_dir(&runs_dir)?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()?;
    let show = std::io::stderr().is_terminal();
    let started = Instant::now();
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    let lost_trajectories = std::sync::atomic::AtomicUsize::new(0);
    let mut written = 0usize;
    // Runs go four at a time into SIMD lanes, rows identical (docs/sweep.md).
    let lanes = plan.lanes_pay() && !args.no_lanes;
    std::thread::scope(|s| -> Result<()> {
        s.spawn(|| {
            pool.install(|| {
                if args.trajectories {
                    pending.par_iter().for_each_with(tx, |tx, i| {
                        let _ =
                            tx.send(run_with_trajectory(plan, *i, &runs_dir, &lost_trajectories));
                    });
                } else {
                    let group = gastric_mill::sweep::LANES;
                    pending.par_chunks(group).for_each_with(tx, |tx, runs| {
                        for row in plan.rows(runs, lanes) {
                            let _ = tx.send(row);
                        }
                    });
                }
            });
        });
        for row in rx {
            results.append(&row)?;
            written += 1;
            if show {
                let el = started.elapsed().as_secs_f64();
                let rate = written as f64 / el.max(1e-9);
                let eta = (total - written) as f64 / rate.max(1e-9);
                eprint!(
                    "\r{}: {written}/{total} runs, {rate:.1} runs/s, {eta:.0} s left   ",
                    plan.spec.name
                );
            }
        }
        Ok(())
    })?;
    if show {
        eprintln!();
    }
    let wall = started.elapsed().as_secs_f64();
    let rows = results.finish()?;
    println!(
        "{}: {written} runs in {wall:.2} s ({} done before); results in {}",
        plan.spec.name,
        done,
        file.display()
    );
    if args.trajectories {
        println!("trajectories in {}", runs_dir.display());
    }
    let lost = lost_trajectories.into_inner();
    if lost > 0 {
        bail!(
            "{lost} of the {written} trajectories could not be written to {} (see the warnings); \
             the results file is whole",
            runs_dir.display()
        );
    }
    all_failed(plan, &file, rows.values())?;
    if let Some(metric) = &args.plot {
        let text = results_text(&header, &rows);
        let svg = gastric_mill::figures::sweep_plot(&plan.spec, &text, metric)
            .with_context(|| format!("--plot {metric}"))?;
        let path = dir.join(format!("{}-{metric}.svg", plan.spec.name));
        write_atomic(&path, svg.as_bytes())?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// One run's row, its trajectory written to `dir/run-<index>.csv` (whole or
/// not at all; a trajectory that cannot be written is warned about, and the
/// row, whose metrics do not depend on it, stands).
fn run_with_trajectory(
    plan: &Plan,
    index: usize,
    dir: &Path,
    lost: &std::sync::atomic::AtomicUsize,
) -> String {
    let mut text = gastric_mill::model::Observation::header();
    text.push('\n');
    let mut sink = |o: &gastric_mill::model::Observation| {
        o.write_row(&mut text);
        text.push('\n');
        std::ops::ControlFlow::Continue(())
    };
    let row = plan.row_with(index, Some(&mut sink));
    let path = dir.join(format!("run-{index:06}.csv"));
    match write_atomic(&path, text.as_bytes()) {
        Ok(()) => row,
        Err(e) => {
            eprintln!("warning: run {index}: {e:#}");
            lost.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            row
        }
    }
}

/// Fails, naming the first reason, when every row of `rows` (the valid rows
/// of `plan`, kept in `file`) records a failed run: a sweep in which nothing
/// ran has no result to report.
pub(crate) fn all_failed<'r>(
    plan: &Plan,
    file: &Path,
    rows: impl IntoIterator<Item = &'r String> + Clone,
) -> Result<()> {
    let n = rows.clone().into_iter().count();
    let (failed, first) = plan.failures(rows.into_iter().map(String::as_str));
    if n > 0 && failed == n {
        bail!(
            "every one of the {n} runs failed, so there is no result (the rows are kept in {}); \
             the first: {}",
            file.display(),
            first.unwrap_or_default()
        );
    }
    Ok(())
}

/// The run indices in `0..total` missing from `rows`, as ranges for messages.
fn missing_ranges(total: usize, rows: &BTreeMap<usize, String>) -> (usize, String) {
    let mut ranges: Vec<String> = Vec::new();
    let mut count = 0;
    let mut i = 0;
    while i < total {
        if rows.contains_key(&i) {
            i += 1;
            continue;
        }
        let start = i;
        while i < total && !rows.contains_key(&i) {
            i += 1;
        }
        count += i - start;
        ranges.push(if i - start == 1 {
            start.to_string()
        } else {
            format!("{start}-{}", i - 1)
        });
    }
    let shown: Vec<String> = ranges.iter().take(12).cloned().collect();
    let more = if ranges.len() > 12 {
        format!(" and {} more ranges", ranges.len() - 12)
    } else {
        String::new()
    };
    (count, format!("{}{more}", shown.join(", ")))
}

fn merge(args: &Args) -> Result<()> {
    let files = &args.inputs[1..];
    let out = args.out.as_deref().context("merge needs --out FILE")?;
    if files.is_empty() {
        bail!("merge needs the result files to merge");
    }
    let canonical = |p: &Path| std::fs::canonicalize(p).ok();
    if let Some(f) = files
        .iter()
        .find(|f| canonical(f).is_some() && canonical(f) == canonical(out))
    {
        bail!(
            "--out {} is one of the inputs ({}): merge never writes its inputs",
            out.display(),
            f.display()
        );
    }
    let plan = match &args.sweep {
        Some(s) => Some(load_plan(s, &args.set, &args.limits.limits())?),
        None => None,
    };
    let total = match (&plan, args.expect) {
        (Some(p), _) => p.runs.len(),
        (None, Some(n)) => n,
        (None, None) => bail!(
            "merge needs --sweep FILE (the sweep the results belong to) or --expect N \
             (the number of runs), to know when the results are complete"
        ),
    };
    let mut header: Option<String> = None;
    let mut fingerprint: Option<(String, PathBuf)> = None;
    let mut rows: BTreeMap<usize, String> = BTreeMap::new();
    let mut from: BTreeMap<usize, PathBuf> = BTreeMap::new();
    let mut problems: Vec<String> = Vec::new();
    for f in files {
        let text = crate::output::read_output(f, &Limits::default())?;
        let h = text.lines().next().unwrap_or("").to_owned();
        if !h.ends_with(&format!(",{PLAN_COLUMN}")) {
            bail!(
                "{}: its header has no `{PLAN_COLUMN}` column: not a results file of this version \
                 (rerun it, or merge it with the version that wrote it)",
                f.display()
            );
        }
        match &header {
            Some(prev) if *prev != h => bail!(
                "{}: its header differs from {}'s: results of different sweeps",
                f.display(),
                files[0].display()
            ),
            _ => header = Some(h.clone()),
        }
        let checked = match &plan {
            Some(p) => p.check_results(&f.display().to_string(), &text, (0, 1))?,
            None => CheckedResults::without_plan(&f.display().to_string(), &text, total)?,
        };
        for (i, row) in &checked.rows {
            let fp = row.rsplit(',').next().unwrap_or("").to_owned();
            match &fingerprint {
                Some((prev, where_)) if *prev != fp => bail!(
                    "{}: run {i} belongs to sweep plan {fp}, {} to plan {prev}: \
                     results of different plans cannot be merged",
                    f.display(),
                    where_.display()
                ),
                Some(_) => {}
                None => fingerprint = Some((fp, f.clone())),
            }
            if let Some(prev) = from.get(i) {
                if rows.get(i) != Some(row) {
                    bail!(
                        "run {i} differs between {} and {}",
                        prev.display(),
                        f.display()
                    );
                }
                problems.push(format!(
                    "run {i} is in both {} and {} (overlapping shards)",
                    prev.display(),
                    f.display()
                ));
                continue;
            }
            rows.insert(*i, row.clone());
            from.insert(*i, f.clone());
        }
        if !checked.invalid.is_empty() {
            problems.push(format!(
                "{}: {} invalid rows ({})",
                f.display(),
                checked.invalid.len(),
                checked.describe_invalid()
            ));
        }
        if checked.partial_tail {
            problems.push(format!(
                "{}: its last line is unfinished (a run still writing, or killed): left out",
                f.display()
            ));
        }
    }
    let (missing, ranges) = missing_ranges(total, &rows);
    if missing > 0 {
        problems.push(format!("{missing} of {total} runs are missing: {ranges}"));
        if let Some(absent) = absent_shards(files) {
            problems.push(absent);
        }
    }
    if !problems.is_empty() && !args.allow_partial {
        bail!(
            "not merged, the results are not complete and clean:\n  {}\n\
             (finish the missing runs with `sweep --resume --shard I/N`, or merge what exists with --allow-partial)",
            problems.join("\n  ")
        );
    }
    let header = header.context("no files to merge")?;
    write_atomic(out, results_text(&header, &rows).as_bytes())?;
    for p in &problems {
        eprintln!("warning: {p}");
    }
    println!(
        "merged {} of {total} runs from {} files into {}{}",
        rows.len(),
        files.len(),
        out.display(),
        if missing > 0 { " (PARTIAL)" } else { "" }
    );
    Ok(())
}

/// The shards of an `I-of-N` set that no input file is named after, when the
/// inputs are shard files of one N: "shards not given: 2, 3 (of 4)".
fn absent_shards(files: &[PathBuf]) -> Option<String> {
    let mut n_all = None;
    let mut given = std::collections::BTreeSet::new();
    for f in files {
        let name = f.file_name()?.to_string_lossy().into_owned();
        let (_, (i, n)) = shard_of(&name)?;
        if n == 1 || *n_all.get_or_insert(n) != n {
            return None;
        }
        given.insert(i);
    }
    let n = n_all?;
    let absent: Vec<String> = (0..n)
        .filter(|i| !given.contains(i))
        .map(|i| i.to_string())
        .collect();
    (!absent.is_empty()).then(|| format!("shards not given: {} (of {n})", absent.join(", ")))
}

/// `sweep status`: per results file of the sweep in `--out`, how many of its
/// runs are done; read only.
fn status(args: &Args) -> Result<()> {
    let [_, sweep] = &args.inputs[..] else {
        bail!("status takes the sweep file: `sweep status <sweep.toml> [--out DIR]`");
    };
    let plan = load_plan(sweep, &args.set, &args.limits.limits())?;
    let dir = sweep_dir(args);
    let name = &plan.spec.name;
    let found = results_files(&dir, name)?;
    if found.is_empty() {
        println!(
            "no results of sweep `{name}` yet in {}: 0 of {} runs done",
            dir.display(),
            plan.runs.len()
        );
        return Ok(());
    }
    let mut all: BTreeMap<usize, String> = BTreeMap::new();
    println!(
        "{:<48} {:>8} {:>8} {:>8}",
        "results file", "done", "of", "invalid"
    );
    for (path, shard) in &found {
        let c = read_checked(&plan, path, *shard)?;
        let expected = plan.shard_runs(*shard).count();
        println!(
            "{:<48} {:>8} {:>8} {:>8}{}",
            path.display(),
            c.rows.len(),
            expected,
            c.invalid.len(),
            if c.partial_tail {
                "  (last line unfinished)"
            } else {
                ""
            }
        );
        all.extend(c.rows);
    }
    let (missing, ranges) = missing_ranges(plan.runs.len(), &all);
    if missing == 0 {
        println!("complete: all {} runs done", plan.runs.len());
    } else {
        println!(
            "{} of {} runs done; missing: {ranges}",
            plan.runs.len() - missing,
            plan.runs.len()
        );
    }
    Ok(())
}

/// The results files of sweep `name` in `dir` (whole or shards), sorted;
/// read only: a folder that does not exist yet holds none.
fn results_files(dir: &Path, name: &str) -> Result<Vec<(PathBuf, (usize, usize))>> {
    let mut found: Vec<(PathBuf, (usize, usize))> = match std::fs::read_dir(dir) {
        Ok(entries) => entries
            .flatten()
            .filter_map(|e| {
                let f = e.file_name().to_string_lossy().into_owned();
                let (of, shard) = shard_of(&f)?;
                (of == name).then(|| (e.path(), shard))
            })
            .collect(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", dir.display())),
    };
    found.sort();
    Ok(found)
}

/// Every row of a finished sweep from its results in `dir` (the whole file
/// or its shards), checked against the plan; an error names the runs missing.
pub(crate) fn finished_rows(plan: &Plan, dir: &Path) -> Result<BTreeMap<usize, String>> {
    let name = &plan.spec.name;
    let mut rows: BTreeMap<usize, String> = BTreeMap::new();
    for (path, shard) in results_files(dir, name)? {
        rows.extend(read_checked(plan, &path, shard)?.rows);
    }
    let (missing, ranges) = missing_ranges(plan.runs.len(), &rows);
    if missing > 0 {
        bail!(
            "sweep `{name}` in {}: {missing} of {} runs are not done ({ranges}); \
             finish it with --resume (or its shards) first",
            dir.display(),
            plan.runs.len()
        );
    }
    Ok(rows)
}

/// `sweep analyse`: the indices of a finished Sobol, Morris or LHS sweep
/// from its results in `--out` (whole or shards); read only, except the
/// indices table and figures it writes there.
fn analyse(args: &Args) -> Result<()> {
    let [_, sweep] = &args.inputs[..] else {
        bail!(
            "analyse takes the sweep file: `sweep analyse <sweep.toml> [--out DIR] [--metric M]...`"
        );
    };
    let plan = load_plan(sweep, &args.set, &args.limits.limits())?;
    let dir = sweep_dir(args);
    let name = &plan.spec.name;
    let rows = finished_rows(&plan, &dir)?;
    let metrics: Vec<String> = if args.metric.is_empty() {
        SENSITIVITY_METRICS.iter().map(|m| m.to_string()).collect()
    } else {
        args.metric.clone()
    };
    let mut csv = gastric_mill::sweep::INDEX_COLUMNS.join(",") + "\n";
    for m in &metrics {
        let a = plan.analyse(&sweep.display().to_string(), &rows, m, 1000)?;
        print!("{}", a.table());
        for line in a.csv_rows() {
            csv.push_str(&line);
            csv.push('\n');
        }
        let svg = gastric_mill::figures::indices_chart(&plan.spec.name, &a, usize::MAX, "runs");
        let path = dir.join(format!("{name}-{m}-indices.svg"));
        write_atomic(&path, svg.as_bytes())?;
        println!("wrote {}\n", path.display());
    }
    let path = dir.join(format!("{name}-indices.csv"));
    write_atomic(&path, csv.as_bytes())?;
    println!("wrote {}", path.display());
    Ok(())
}

pub fn run_sensitivity(args: &SensitivityArgs) -> Result<()> {
    if !(args.step.is_finite() && args.step > 0.0 && args.step <= 0.5) {
        bail!(
            "--step {}: the relative step of the central differences must lie in (0, 0.5] (e.g. 0.01)",
            args.step
        );
    }
    let (spec, base) = load_sweep(&args.sweep, &Overrides::parse(&args.set)?)?;
    // The size of each run (the sweep's own design is not run here, only its
    // parameters at the base values and their neighbours).
    gastric_mill::sweep::check_run_cost(&spec, &base, &Limits::default())?;
    let _lock = lock_folder(&args.out)?;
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
