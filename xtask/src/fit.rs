//! `cargo xtask fit-gm1 [--data DIR] [--config F] [--out DIR]`: fit the muscle
//! model to isometric gm1 tension traces, then scale it to every muscle.

use crate::output::{atomic_dir, read_text};
use anyhow::{Result, bail};
use gastric_mill::config::parse_toml;
use gastric_mill::figures;
use gastric_mill::fit::{FitConfig, FitReport, Gm1Fit};
use gastric_mill::geometry::{load_geometry, shipped_file};
use gastric_mill::model::scaled_muscles;
use gastric_mill::scaling::{ScaleEntry, render_muscles_toml};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    /// Folder with manifest.toml and the trace CSVs.
    #[arg(long, default_value = "fixtures/gm1")]
    data: PathBuf,
    /// Fit settings.
    #[arg(long, default_value = "configs/fit/gm1.toml")]
    config: PathBuf,
    /// Output folder.
    #[arg(long, default_value = "out/fit-gm1")]
    out: PathBuf,
    /// Write the output, parameter files included, even if the fit did not
    /// converge or left parameters undetermined (they are marked so).
    #[arg(long)]
    accept_problems: bool,
    /// Change a value of the fit config: PATH=VALUE, e.g.
    /// experiment.start.muscle.v0=12 or experiment.starts=5; repeatable.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<String>,
}

pub fn run(args: &Args) -> Result<()> {
    let started = Instant::now();
    // The output is claimed (locked, checked) before any work: a second fit
    // into it is refused at once, and so is a folder this command did not
    // write, or one that holds the data or the config.
    let dir = atomic_dir(
        &args.out,
        run_folder::OutputKind::Fit,
        &[&args.data, &args.config],
    )?;
    let (manifest, traces) = gastric_mill::fit::read_data(&args.data)?;
    let set = gastric_mill::overrides::Overrides::parse(&args.set)?;
    set.check_heads("fit-gm1", &["experiment"])?;
    let cfg_src = set.apply(
        "experiment",
        &gastric_mill::model::Source {
            name: args.config.display().to_string(),
            text: read_text(&args.config)?,
        },
    )?;
    let cfg_name = cfg_src.name.clone();
    let cfg = FitConfig::parse(&cfg_name, &cfg_src.text)?;
    let show = std::io::stderr().is_terminal();
    let report = gastric_mill::fit::fit(&traces, &cfg, |s, it, cost| {
        if show {
            eprint!(
                "\rfit-gm1: start {}/{} iteration {it:>3} cost {cost:.6e}   ",
                s + 1,
                cfg.starts
            );
        }
        std::ops::ControlFlow::Continue(())
    })?;
    if show {
        eprintln!();
    }
    let problem = Gm1Fit::new(&traces, report.params, vec![], cfg.dt);
    let warnings = gastric_mill::fit::warnings(&report.estimates);
    let curves: Vec<Vec<f64>> = traces
        .iter()
        .map(|t| problem.model_trace(&report.params, t))
        .collect::<Result<_, _>>()?;
    let baselines = Gm1Fit::new(&traces, report.params, vec![], cfg.dt).baselines(&[])?;

    // The scaled parameter sets for every muscle, from the shipped geometry and table.
    let geo = shipped_file("geometry.toml")?;
    let skel = load_geometry(&geo.name, &geo.text)?;
    let table_src = shipped_file("scaling.toml")?;
    let table: BTreeMap<String, ScaleEntry> = parse_toml(&table_src.name, &table_src.text)?;
    let muscles = scaled_muscles(&skel, &report.params.muscle, &table, &table_src.name)?;

    let mut text = render_report(
        &report,
        &manifest.description,
        manifest.synthetic,
        started.elapsed().as_secs_f64(),
    );
    if !warnings.is_empty() {
        text.push_str(&format!(
            "\nWARNINGS (the values are written; read them with these in mind):\n  {}\n",
            warnings.join("\n  ")
        ));
    }
    let problems = report.problems();
    if !problems.is_empty() {
        let list = problems.join("\n  ");
        if !args.accept_problems {
            print!("{text}");
            bail!(
                "this fit is not usable, so nothing was written to {} (a previous fit there is kept):\n  {list}\n\
                 (--accept-problems writes it anyway, marked)",
                args.out.display()
            );
        }
        text.push_str(&format!(
            "\nNOT USABLE AS IS (written on --accept-problems):\n  {list}\n"
        ));
    }
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    dir.write("report.txt", text.as_bytes())?;
    dir.write(
        "fit.json",
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )?;
    dir.write(
        "fit.svg",
        figures::fit_traces(&traces, &curves, &baselines).as_bytes(),
    )?;
    let mark = if problems.is_empty() {
        String::new()
    } else {
        format!("# WARNING: NOT USABLE AS IS: {}\n", problems.join("; "))
    };
    let gm1 = format!(
        "{mark}# gm1 parameter set FITTED by `cargo xtask fit-gm1` to {} ({}).\n# Fixed (priors): {}. Units: mm, mN, s.\n{}",
        args.data.display(),
        if manifest.synthetic {
            "SYNTHETIC data"
        } else {
            "recorded data"
        },
        report
            .fixed
            .iter()
            .map(|(p, v)| format!("{} = {v}", p.name()))
            .collect::<Vec<_>>()
            .join(", "),
        toml::to_string(&report.params.muscle)?
    );
    dir.write("gm1.toml", gm1.as_bytes())?;
    let act = format!(
        "# The activation transform FITTED with gm1 (eq. 4 and any extension in the fit; docs/activation.md). Units: s; the rest dimensionless.\n{}",
        toml::to_string(&report.params.activation)?
    );
    dir.write("activation.toml", act.as_bytes())?;
    dir.write(
        "muscles.toml",
        render_muscles_toml(&muscles, &format!("{}/gm1.toml (fit)", args.out.display()))?
            .as_bytes(),
    )?;
    let out = dir.commit()?;
    print!("{text}");
    println!(
        "wrote {}/{{report.txt, fit.json, fit.svg, gm1.toml, activation.toml, muscles.toml}}",
        out.display()
    );
    Ok(())
}

fn render_report(r: &FitReport, description: &str, synthetic: bool, wall: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "gm1 isometric fit ({}): {description}",
        if synthetic { "SYNTHETIC data" } else { "data" }
    );
    let _ = writeln!(
        s,
        "\nthe free parameters fitted, the others fixed (these are the uncertainties of the fit):"
    );
    let _ = writeln!(
        s,
        "{:<20} {:>12} {:>26} {:>9}",
        "parameter", "value", "95% interval", "rel. se"
    );
    for e in &r.estimates {
        let _ = writeln!(
            s,
            "{:<20} {:>12.5} {:>12.5} .. {:<12.5} {:>8.2}%",
            e.param.name(),
            e.value,
            e.ci95[0],
            e.ci95[1],
            100.0 * e.rel_std_error
        );
    }
    for (p, v) in &r.fixed {
        let _ = writeln!(
            s,
            "{:<20} {:>12.5} {:>26} {:>9}",
            p.name(),
            v,
            match r.fixed_from {
                gastric_mill::fit::FixedFrom::Shipped => "(fixed: shipped set)",
                gastric_mill::fit::FixedFrom::Start => "(fixed: config start)",
            },
            ""
        );
    }
    let ic = &r.information;
    let _ = writeln!(
        s,
        "\nmodel comparison: AIC {:.2}, BIC {:.2} ({} residuals, {} fitted numbers with the \
         baselines, RSS {:.4e} mN^2); compare with a fit of another activation model to the \
         same data: the smaller wins, by over 10 decisively",
        ic.aic, ic.bic, ic.n, ic.k, ic.rss
    );
    let _ = writeln!(s, "\nresidual sd {:.4} mN; per trace RMS (mN):", r.sigma);
    for (f, v) in &r.rms_per_trace {
        let name = std::path::Path::new(f)
            .file_name()
            .map_or(f.clone(), |n| n.to_string_lossy().into_owned());
        let _ = writeln!(s, "  {name:<18} {v:.4}");
    }
    let id = &r.identifiability;
    let _ = writeln!(
        s,
        "\nidentifiability, a diagnostic: what the data could determine were all eleven parameters \
         free (log scale, columns normalised); the singular values and correlations say which \
         combinations are undetermined (uncertainties: the table above)"
    );
    let _ = writeln!(
        s,
        "  singular values: {}",
        id.singular_values
            .iter()
            .zip(&id.dominant)
            .map(|(v, d)| format!("{v:.3e} ({d})"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(s, "  {:<20} {:>28}", "parameter", "worst correlation");
    for (i, p) in id.params.iter().enumerate() {
        let (c, with) = id.worst_correlation[i];
        if c.is_nan() {
            let _ = writeln!(
                s,
                "  {p:<20} cannot be estimated (it lies in a direction the data do not determine)"
            );
        } else {
            let _ = writeln!(s, "  {p:<20} {c:>+13.4} with {with}");
        }
    }
    let _ = writeln!(
        s,
        "\nstarts: {} evaluated, {} skipped (the model could not be run there); final costs {}; best: {} iterations; {} residual evaluations; {wall:.2} s",
        r.start_costs.len(),
        r.skipped_starts,
        r.start_costs
            .iter()
            .map(|c| format!("{c:.4e}"))
            .collect::<Vec<_>>()
            .join(", "),
        r.iterations,
        r.evaluations
    );
    s
}
