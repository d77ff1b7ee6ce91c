//! `cargo xtask infer CONFIG`: from an observed (or synthetic) cusp
//! trajectory back to the unknown numbers of the motor pattern and the
//! model (docs/inverse.md); `cargo xtask synthetic-target RUN` makes a
//! target from a run. Checkpoints after every SMC stage, beside the output
//! folder, so that a killed inference resumes where it was.

use crate::output::{atomic_dir, csv};
use anyhow::{Result, bail};
use gastric_mill::mill_infer::{
    InferSpec, Outcome, checkpoint_json, infer, read_checkpoint, report, synthetic_target,
};
use gastric_mill::overrides::Overrides;
use std::io::IsTerminal;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// The inference file (TOML: runs, unknowns, target, method; docs/inverse.md).
    config: PathBuf,
    /// Output folder (posterior.csv, report.txt, posterior-pairs.svg, predictive.svg, state.json) [default: out/infer-NAME].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Change a value of the model, geometry, muscles or pattern: PATH=VALUE; repeatable.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<String>,
    /// Start again, discarding the checkpoint of an earlier, unfinished run.
    #[arg(long)]
    fresh: bool,
}

pub fn run(args: &Args) -> Result<()> {
    let set = Overrides::parse(&args.set)?;
    let spec = InferSpec::load(&args.config, &set)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("out/infer-{}", spec.runs.name)));
    let target_file = PathBuf::from(&spec.target_file);
    let dir = atomic_dir(
        &out,
        run_folder::OutputKind::Inference,
        &[args.config.as_path(), target_file.as_path()],
    )?;
    let cp_path = checkpoint_path(&out)?;
    let resume = if args.fresh || !cp_path.exists() {
        None
    } else {
        let text = crate::output::read_text(&cp_path)?;
        let st = read_checkpoint(&spec, &cp_path.display().to_string(), &text)?;
        eprintln!(
            "infer: resuming from {} (stage {}, {} simulations)",
            cp_path.display(),
            st.stage,
            st.simulations
        );
        Some(st)
    };
    crate::output::catch_ctrl_c();
    let show = std::io::stderr().is_terminal();
    let mut write_error = None;
    let mut checkpoint = |st: &_| {
        if let Err(e) = run_folder::write_atomic(&cp_path, checkpoint_json(&spec, st).as_bytes()) {
            write_error = Some(e);
            return ControlFlow::Break(());
        }
        if crate::output::interrupted() {
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    };
    let budget = spec.method.budget();
    let what = match spec.method {
        gastric_mill::mill_infer::MethodSpec::Smc(_) => "temperature (1: the posterior)",
        gastric_mill::mill_infer::MethodSpec::Cmaes(_) => "best minus log likelihood",
    };
    let mut progress = |used: u64, at: f64| {
        if show {
            eprint!("\rinfer: {used}/{budget} simulations, {what} {at:.4}   ");
        }
    };
    let outcome = infer(&spec, resume, &mut checkpoint, &mut progress);
    if show {
        eprintln!();
    }
    if let Some(e) = write_error {
        bail!("the checkpoint could not be written: {e}");
    }
    let outcome = outcome?;
    let rep = report(&spec, &outcome);
    print!("{}", rep.text);
    dir.write("report.txt", rep.text.as_bytes())?;
    let mut cols: Vec<&str> = spec.priors.iter().map(|p| p.name.as_str()).collect();
    match &outcome {
        Outcome::Posterior(st) => {
            cols.push("log_likelihood");
            let samples = st.samples();
            let rows = samples
                .iter()
                .cloned()
                .zip(&st.log_likelihood)
                .map(|(mut s, l)| {
                    s.push(*l);
                    s
                });
            dir.write("posterior.csv", csv(&cols, rows).as_bytes())?;
            dir.write("state.json", checkpoint_json(&spec, st).as_bytes())?;
            let (pairs, predicted) = figures(&spec, &samples);
            dir.write("posterior-pairs.svg", pairs.as_bytes())?;
            dir.write("predictive.svg", predicted.as_bytes())?;
        }
        Outcome::Point(r) => {
            cols.push("minus_log_likelihood");
            let mut row = r.best.clone();
            row.push(r.cost);
            dir.write("best.csv", csv(&cols, [row]).as_bytes())?;
        }
    }
    let written = dir.commit()?;
    std::fs::remove_file(&cp_path).ok();
    eprintln!("wrote {}", written.display());
    Ok(())
}

/// Posterior draws the predictive band is made of (the first particles:
/// they are equally weighted).
const PREDICTIVE_DRAWS: usize = 50;

/// The pairs plot and the target against the predictive band.
fn figures(spec: &InferSpec, samples: &[Vec<f64>]) -> (String, String) {
    use gastric_mill::figures::{Band, Unknown, posterior_pairs, posterior_predictive};
    use gastric_mill::inference::Scale;
    let unknowns: Vec<Unknown> = spec
        .priors
        .iter()
        .zip(&spec.base_values)
        .map(|(p, &base)| Unknown {
            name: &p.name,
            log: p.scale == Scale::Log,
            base,
        })
        .collect();
    let pairs = posterior_pairs(&unknowns, samples);
    let draws = &samples[..samples.len().min(PREDICTIVE_DRAWS)];
    let pred = gastric_mill::mill_infer::predictive(spec, draws);
    let bands: Vec<Band> = spec
        .target
        .columns
        .iter()
        .enumerate()
        .map(|(k, &c)| Band {
            column: gastric_mill::model::CUSP_COLUMNS[c],
            observed: (
                &spec.target.t,
                spec.target.values.iter().map(|v| v[k]).collect(),
            ),
            band: (&pred.t, &pred.bands[k]),
        })
        .collect();
    (pairs, posterior_predictive(&bands, pred.draws))
}

/// The checkpoint of the inference writing `out`: beside it, hidden.
fn checkpoint_path(out: &Path) -> Result<PathBuf> {
    let Some(name) = out.file_name() else {
        bail!("--out {} names no folder", out.display());
    };
    Ok(run_folder::parent_of(out).join(format!(".{}.checkpoint.json", name.to_string_lossy())))
}

#[derive(clap::Args)]
pub struct TargetArgs {
    /// A run folder of `simulate` (its trajectory.csv is read).
    run: PathBuf,
    /// The cusp columns kept, comma-separated.
    #[arg(long, default_value = "medial_y,lateral_x", value_delimiter = ',')]
    columns: Vec<String>,
    /// One row every this many seconds (a multiple of the run's output step).
    #[arg(long, default_value_t = 0.1)]
    every: f64,
    /// Standard deviation of the added Gaussian noise, mm.
    #[arg(long, default_value_t = 0.05)]
    noise: f64,
    /// Seed of the noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The target CSV written (refused if it exists).
    #[arg(long)]
    out: PathBuf,
}

pub fn synthesize(args: &TargetArgs) -> Result<()> {
    let traj = args.run.join("trajectory.csv");
    let text = crate::output::read_text(&traj)?;
    let csv = synthetic_target(
        &traj.display().to_string(),
        &text,
        &args.columns,
        args.every,
        args.noise,
        args.seed,
    )?;
    if args.out.exists() {
        bail!(
            "{} exists; remove it or name another --out",
            args.out.display()
        );
    }
    run_folder::write_atomic(&args.out, csv.as_bytes())?;
    eprintln!("wrote {} (synthetic)", args.out.display());
    Ok(())
}
