//! `cargo xtask isometric <experiment.toml> [--out FILE]`

use crate::output::{csv, read_text, write_atomic};
use anyhow::Result;
use gastric_mill::config::parse_toml;
use gastric_mill::isometric::{Isometric, IsometricConfig, IsometricSample};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The experiment TOML (see configs/isometric/).
    experiment: PathBuf,
    /// Output CSV [default: out/isometric/<experiment name>.csv].
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn run(args: &Args) -> Result<()> {
    let file = args.experiment.display().to_string();
    let text = read_text(&args.experiment)?;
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
