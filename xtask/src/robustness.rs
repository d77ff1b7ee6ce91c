//! `cargo xtask robustness <robustness.toml> [--out DIR] [--resume] [--shard I/N] [--threads N]`:
//! runs a paired sweep (every sample with both patterns of `compare`) and
//! writes its robustness report; `cargo xtask robustness report
//! <robustness.toml> [--out DIR]` writes the report of finished (or merged)
//! results; `cargo xtask robustness check <robustness.toml> [--out DIR]
//! [--resume]` measures the uncertainty beyond sampling of finished results:
//! the solver's (samples near the threshold run again at a tight
//! tolerance) and the ranges' (the analysis again with every range at half
//! and 1.5 times its width). The runs stream, resume and shard exactly as
//! `sweep`'s.

use crate::output::write_atomic;
use crate::sweep::{self, Args};
use anyhow::{Result, bail};
use gastric_mill::robustness::{Robustness, check, solver_check};
use gastric_mill::sweep::Plan;
use std::path::{Path, PathBuf};

/// Bootstrap resamples of the Sobol intervals.
const BOOTSTRAP: usize = 1000;
/// Parameters listed in the report's table of indices.
const TOP: usize = 12;
/// Parameters drawn in the chart of indices.
const CHART_TOP: usize = 30;
/// `check`: samples with |relative effect| below this are run again at a
/// tight tolerance.
const CHECK_BAND: f64 = 0.02;
/// `check`: the widths the ranges are scaled to, and the samples of each.
const RANGE_SCALES: [f64; 2] = [0.5, 1.5];
const RANGE_SAMPLES: usize = 2000;

pub fn run(args: &Args) -> Result<()> {
    let mut args = args.clone();
    if args.out.is_none() {
        args.out = Some(PathBuf::from("out/robustness"));
    }
    let (file, mode) = match (args.inputs[0].to_str(), &args.inputs[..]) {
        (Some(m @ ("report" | "check")), [_, file]) => (file.clone(), m),
        (Some(m @ ("report" | "check")), _) => {
            bail!("{m} takes the robustness file: `robustness {m} <file.toml> [--out DIR]`")
        }
        (_, [file]) => (file.clone(), "run"),
        _ => bail!("give one robustness file (or `report` or `check` and the file)"),
    };
    let plan = sweep::load_plan(&file, &args.set, &args.limits.limits())?;
    check(&file.display().to_string(), &plan.spec)?;
    match mode {
        "report" => return report(&args, &file, &plan),
        "check" => return uncertainty(&args, &file, &plan),
        _ => {}
    }
    sweep::run_plan(&args, &plan)?;
    if args.shard.is_some() {
        println!(
            "shard done; when every shard is, merge them (`cargo xtask sweep merge ... --sweep {}`) \
             or run `cargo xtask robustness report {}` on their folder",
            file.display(),
            file.display()
        );
        return Ok(());
    }
    report(&args, &file, &plan)
}

/// Reads the finished results of `plan` (the robustness file `file`, checked)
/// and writes the report, its indices and figures.
fn report(args: &Args, file: &Path, plan: &Plan) -> Result<()> {
    let name = file.display().to_string();
    let dir = sweep::sweep_dir(args);
    let rows = sweep::finished_rows(plan, &dir)?;
    sweep::all_failed(plan, &dir, rows.values())?;
    let r = Robustness::new(&name, plan, &rows, BOOTSTRAP)?;
    let stem = &plan.spec.name;
    let md = r.markdown(plan, TOP);
    let mut written = Vec::new();
    let mut write = |suffix: &str, text: &str| -> Result<()> {
        let path = dir.join(format!("{stem}-{suffix}"));
        write_atomic(&path, text.as_bytes())?;
        written.push(path);
        Ok(())
    };
    write("report.md", &md)?;
    write("effect.svg", &gastric_mill::figures::robustness_effect(&r))?;
    write("classes.svg", &gastric_mill::figures::class_shares(&r))?;
    write(
        "uncertainty.svg",
        &gastric_mill::figures::robustness_uncertainty(&r),
    )?;
    let mut csv = gastric_mill::sweep::INDEX_COLUMNS.join(",") + "\n";
    for a in &r.indices {
        // The chart names parameters as a reader does; the CSV by path.
        let mut readable = a.clone();
        readable.parameters = a
            .parameters
            .iter()
            .map(|p| gastric_mill::robustness::label(p))
            .collect();
        let svg = gastric_mill::figures::indices_chart(stem, &readable, CHART_TOP, "samples");
        write(&format!("{}-indices.svg", a.metric), &svg)?;
        for line in a.csv_rows() {
            csv.push_str(&line);
            csv.push('\n');
        }
    }
    if !r.indices.is_empty() {
        write("indices.csv", &csv)?;
    }
    // The ranges table is in the report file; the terminal gets the findings.
    print!("{}", md.split("Ranges sampled").next().unwrap_or(&md));
    for p in written {
        println!("wrote {}", p.display());
    }
    Ok(())
}

/// `robustness check`: the solver's and the ranges' share of the
/// uncertainty of a finished analysis, as `<name>-checks.md`.
fn uncertainty(args: &Args, file: &Path, plan: &Plan) -> Result<()> {
    let name = file.display().to_string();
    let dir = sweep::sweep_dir(args);
    let rows = sweep::finished_rows(plan, &dir)?;
    let r = Robustness::new(&name, plan, &rows, 0)?;
    let pct = |x: f64| format!("{:.1} %", 100.0 * x);
    let mut md = format!("# Robustness checks: {}\n\n", plan.spec.name);
    let (f, ci) = r.fraction();
    md.push_str(&format!(
        "The analysis: holds in {} of {} samples where both patterns chew, {} (95 % Wilson {} to {}).\n\n",
        r.holding(),
        r.decided.len(),
        pct(f),
        pct(ci[0]),
        pct(ci[1])
    ));
    println!(
        "solver: running the samples with |relative effect| < {} again",
        pct(CHECK_BAND)
    );
    let last = std::sync::atomic::AtomicUsize::new(0);
    let sc = solver_check(plan, &r, CHECK_BAND, |done, total| {
        let step = (total / 20).max(1);
        if done % step == 0 || done == total {
            let prev = last.swap(done, std::sync::atomic::Ordering::Relaxed);
            if prev != done {
                eprintln!("  {done}/{total} samples");
            }
        }
    })?;
    md.push_str(&format!(
        "**Solver.** The {} samples with |relative effect| < {} (the only ones a solver error of \
         0.3 % could flip) run again at {} (the sweep's: {}): `holds` changes in {} of them \
         ({} hold before, {} after; {} failed at the tight setting). Over all {} samples that is \
         {} of the fraction.\n\n",
        sc.checked,
        pct(sc.band),
        sc.solver,
        r.sweep_solver,
        sc.changed,
        sc.held[0],
        sc.held[1],
        sc.failed,
        r.decided.len(),
        pct(sc.changed as f64 / r.decided.len().max(1) as f64)
    ));
    md.push_str(
        "**Ranges.** The analysis again with every range scaled about its middle on its own scale \
         (a log range's log-width):\n\n| ranges | samples | decided | holds | failed |\n|---|---|---|---|---|\n",
    );
    // One row per analysis: its samples, decided ones, fraction, failures.
    let row = |label: &str, r: &Robustness| {
        let (f, ci) = r.fraction();
        format!(
            "| {label} | {} | {} | {} ({} to {}) | {} |\n",
            r.samples,
            r.decided.len(),
            pct(f),
            pct(ci[0]),
            pct(ci[1]),
            r.failed
        )
    };
    md.push_str(&row("as shipped", &r));
    for k in RANGE_SCALES {
        let spec = gastric_mill::robustness::ranges_scaled(&plan.spec, k, RANGE_SAMPLES)?;
        let variant = Plan::new(&name, spec, plan.base.clone(), &args.limits.limits())?;
        println!("ranges x{k}: {} samples", RANGE_SAMPLES);
        sweep::run_plan(args, &variant)?;
        let vrows = sweep::finished_rows(&variant, &dir)?;
        let v = Robustness::new(&name, &variant, &vrows, 0)?;
        md.push_str(&row(&format!("x{k}"), &v));
    }
    let path = dir.join(format!("{}-checks.md", plan.spec.name));
    write_atomic(&path, md.as_bytes())?;
    print!("{md}");
    println!("wrote {}", path.display());
    Ok(())
}
