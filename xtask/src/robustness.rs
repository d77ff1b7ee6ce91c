//! `cargo xtask robustness <robustness.toml> [--out DIR] [--resume] [--shard I/N] [--threads N]`:
//! runs a paired sweep (every sample with both patterns of `compare`) and
//! writes its robustness report; `cargo xtask robustness report
//! <robustness.toml> [--out DIR]` writes the report of finished (or merged)
//! results. The runs stream, resume and shard exactly as `sweep`'s.

use crate::output::write_atomic;
use crate::sweep::{self, Args};
use anyhow::{Result, bail};
use gastric_mill::robustness::{Robustness, check};
use gastric_mill::sweep::Plan;
use std::path::{Path, PathBuf};

/// Bootstrap resamples of the Sobol intervals.
const BOOTSTRAP: usize = 1000;
/// Parameters listed in the report's table of indices.
const TOP: usize = 12;
/// Parameters drawn in the chart of indices.
const CHART_TOP: usize = 30;

pub fn run(args: &Args) -> Result<()> {
    let mut args = args.clone();
    if args.out.is_none() {
        args.out = Some(PathBuf::from("out/robustness"));
    }
    let (file, report_only) = match (args.inputs[0].to_str(), &args.inputs[..]) {
        (Some("report"), [_, file]) => (file.clone(), true),
        (Some("report"), _) => {
            bail!("report takes the robustness file: `robustness report <file.toml> [--out DIR]`")
        }
        (_, [file]) => (file.clone(), false),
        _ => bail!("give one robustness file (or `report` and the file)"),
    };
    let plan = sweep::load_plan(&file, &args.set, &args.limits.limits())?;
    check(&file.display().to_string(), &plan.spec)?;
    if report_only {
        return report(&args, &file, &plan);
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
    let mut csv = String::from("metric,parameter,index,value,ci_low,ci_high\n");
    for a in &r.indices {
        let svg = gastric_mill::figures::indices_chart(stem, a, CHART_TOP);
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
