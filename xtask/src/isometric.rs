//! `cargo xtask isometric <experiment.toml> [--out FILE]`

use crate::output::{csv, read_text, write_atomic};
use anyhow::Result;
use gastric_mill::config::parse_toml;
use gastric_mill::isometric::{Isometric, IsometricConfig, IsometricSample};
use gastric_mill::model::Source;
use gastric_mill::overrides::Overrides;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The experiment TOML (see configs/isometric/).
    experiment: PathBuf,
    /// Output CSV [default: out/isometric/<experiment name>.csv].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Change a value of the experiment: PATH=VALUE, e.g.
    /// experiment.stimulus.frequency_hz=10; repeatable.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<String>,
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
    let cfg: IsometricConfig = parse_toml(&file, &text)?;
    let experiment = Isometric::new(&file, &cfg)?;
    let mut rows = Vec::new();
    let stats = experiment.run(|s| rows.push(s.values()))?;
    let out = args.out.clone().unwrap_or_else(|| {
        let stem = args
            .experiment
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "isometric".into());
        PathBuf::from("out/isometric").join(format!("{stem}.csv"))
    });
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
