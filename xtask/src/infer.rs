//! `cargo xtask infer CONFIG`: from an observed (or synthetic) cusp
//! trajectory back to the unknown numbers of the motor pattern and the
//! model (docs/inverse.md); `cargo xtask synthetic-target RUN` makes a
//! target from a run. Checkpoints after every SMC or ABC stage, beside the output
//! folder, so that a killed inference resumes where it was.

use crate::output::{atomic_dir, csv};
use anyhow::{Result, bail};
use gastric_mill::mill_infer::{
    Effort, Execution, InferSpec, Outcome, Population, Predictive, Shard, Target, View,
    checkpoint_json, infer_with, predictive_chewing, read_checkpoint, report, synthetic_target,
    synthetic_track,
};
use gastric_mill::overrides::Overrides;
use std::io::IsTerminal;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// The inference file (TOML: runs, unknowns, target, method; docs/inverse.md).
    config: PathBuf,
    /// Output folder (posterior.csv, report.txt, posterior-pairs.svg, predictive.svg, raster.svg, state.json) [default: out/infer-NAME].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Change a value of the model, geometry, muscles or pattern: PATH=VALUE; repeatable.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<String>,
    /// Start again, discarding the checkpoint of an earlier, unfinished run.
    #[arg(long)]
    fresh: bool,
    /// Run every simulation to its end, even once its likelihood rules it
    /// out (the same result, more work: for timing and checks).
    #[arg(long)]
    no_early_rejection: bool,
    /// This process's share of an inference run by N processes at once
    /// (a cluster job's tasks): I/N, 0 <= I < N. Each runs the same
    /// method and simulates every N-th point of each batch; shard 0 writes
    /// the checkpoints and the results (docs/inverse.md, "On a cluster").
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// The folder the shards exchange results in, seen by all of them
    /// [default: beside --out, .NAME.shards].
    #[arg(long, value_name = "DIR")]
    shard_dir: Option<PathBuf>,
    /// How long a shard waits for another's results before it stops, s.
    #[arg(long, value_name = "S", default_value_t = 3600)]
    shard_timeout: u64,
}

pub fn run(args: &Args) -> Result<()> {
    let set = Overrides::parse(&args.set)?;
    let spec = InferSpec::load(&args.config, &set)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("out/infer-{}", spec.runs.name)));
    let shard = match &args.shard {
        None => None,
        Some(s) => {
            let (i, n) = crate::sweep::parse_shard(s)?;
            let dir = match &args.shard_dir {
                Some(d) => d.clone(),
                None => hidden_beside(&out, "shards")?,
            };
            let timeout = std::time::Duration::from_secs(args.shard_timeout);
            Some(Shard::new(i, n, dir, timeout)?)
        }
    };
    let leads = shard.as_ref().is_none_or(Shard::leads);
    let target_file = PathBuf::from(&spec.target_file);
    // Only the leading shard writes (the others' results go to the exchange).
    let dir = if leads {
        Some(atomic_dir(
            &out,
            run_folder::OutputKind::Inference,
            &[args.config.as_path(), target_file.as_path()],
        )?)
    } else {
        None
    };
    let cp_path = checkpoint_path(&out)?;
    let resume = if args.fresh || !cp_path.exists() {
        None
    } else {
        let text = crate::output::read_text(&cp_path)?;
        let st = read_checkpoint(&spec, &cp_path.display().to_string(), &text)?;
        eprintln!(
            "infer: resuming from {} (stage {}, {} simulations)",
            cp_path.display(),
            st.stage(),
            st.simulations()
        );
        Some(st)
    };
    crate::output::catch_ctrl_c();
    let show = std::io::stderr().is_terminal();
    let mut write_error = None;
    let mut checkpoint = |st: &_| {
        if !leads {
            return if crate::output::interrupted() {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            };
        }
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
    let what = spec.method.progress_label();
    let mut progress = |used: u64, at: f64| {
        if show {
            eprint!("\rinfer: {used}/{budget} simulations, {what} {at:.4}   ");
        }
    };
    let effort = Effort::default();
    let how = Execution {
        early_rejection: !args.no_early_rejection,
        effort: &effort,
        shard: shard.as_ref(),
    };
    let outcome = infer_with(&spec, resume, &mut checkpoint, &mut progress, &how);
    if show {
        eprintln!();
    }
    if let Some(e) = write_error {
        bail!("the checkpoint could not be written: {e}");
    }
    let outcome = outcome?;
    let Some(dir) = dir else {
        if let Some(sh) = &shard {
            sh.finish()?;
        }
        eprintln!(
            "infer: shard {} done; {}",
            args.shard.as_deref().unwrap_or_default(),
            effort.summary(spec.runs.duration).trim_end()
        );
        return Ok(());
    };
    let mut rep = report(&spec, &outcome);
    rep.text.push_str(&effort.summary(spec.runs.duration));
    let mut cols: Vec<&str> = spec.priors.iter().map(|p| p.name.as_str()).collect();
    let population = match &outcome {
        Outcome::Posterior(st) => {
            cols.push("log_likelihood");
            Some((Population::Smc((**st).clone()), &st.log_likelihood))
        }
        Outcome::Compatible(st) => {
            cols.push("distance");
            Some((Population::Abc((**st).clone()), &st.distance))
        }
        Outcome::Point(r) => {
            cols.push(match spec.target {
                Target::Trajectory(_) => "minus_log_likelihood",
                Target::Chewing(_) => "distance",
            });
            let mut row = r.best.clone();
            row.push(r.cost);
            dir.write("best.csv", csv(&cols, [row]).as_bytes())?;
            None
        }
    };
    if let Some((pop, score)) = population {
        let samples = pop.samples();
        let rows = samples.iter().cloned().zip(score).map(|(mut s, l)| {
            s.push(*l);
            s
        });
        dir.write("posterior.csv", csv(&cols, rows).as_bytes())?;
        dir.write("state.json", checkpoint_json(&spec, &pop).as_bytes())?;
        let draws = &samples[..samples.len().min(PREDICTIVE_DRAWS)];
        let pred = gastric_mill::mill_infer::predictive(&spec, draws);
        if matches!(spec.target, Target::Chewing(_)) {
            rep.text.push_str(&predictive_chewing(&pred));
        }
        let (pairs, predicted) = figures(&spec, &samples, &pred);
        dir.write("posterior-pairs.svg", pairs.as_bytes())?;
        dir.write("predictive.svg", predicted.as_bytes())?;
        if let Some(r) = gastric_mill::mill_infer::raster(&spec, draws)? {
            use gastric_mill::figures::{BurstRow, inferred_raster};
            let rows: Vec<BurstRow> = r
                .neurons
                .iter()
                .map(|n| BurstRow {
                    neuron: &n.neuron,
                    bursts: n.bursts.clone(),
                    base: n.base,
                })
                .collect();
            dir.write("raster.svg", inferred_raster(&rows, r.periods).as_bytes())?;
        }
    }
    print!("{}", rep.text);
    dir.write("report.txt", rep.text.as_bytes())?;
    let written = dir.commit()?;
    std::fs::remove_file(&cp_path).ok();
    // The results are written: the exchange folder's removal may fail
    // (a shard that never finished) without failing the inference.
    if let Some(sh) = &shard
        && let Err(e) = sh.finish()
    {
        eprintln!("infer: warning: {e}");
    }
    eprintln!("wrote {}", written.display());
    Ok(())
}

/// Posterior draws the predictive band is made of (the first particles:
/// they are equally weighted).
const PREDICTIVE_DRAWS: usize = 50;

/// The pairs plot, and the target (if a trajectory) against the
/// predictive band of `pred`.
fn figures(spec: &InferSpec, samples: &[Vec<f64>], pred: &Predictive) -> (String, String) {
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
    let what = match spec.target {
        Target::Trajectory(_) => "posterior",
        Target::Chewing(_) => "compatible set (ABC)",
    };
    let pairs = posterior_pairs(&unknowns, samples, what);
    let observed = spec.target.trajectory();
    let unit = match observed {
        Some(o) if o.camera.is_some() => "image units",
        _ => "mm",
    };
    let bands: Vec<Band> = pred
        .names
        .iter()
        .enumerate()
        .map(|(k, name)| Band {
            column: name,
            unit,
            observed: observed.map_or((&[][..], Vec::new()), |o| {
                (&o.t[..], o.values.iter().map(|v| v[k]).collect())
            }),
            band: (&pred.t, &pred.bands[k]),
        })
        .collect();
    (pairs, posterior_predictive(&bands, pred.draws))
}

/// The checkpoint of the inference writing `out`: beside it, hidden.
fn checkpoint_path(out: &Path) -> Result<PathBuf> {
    hidden_beside(out, "checkpoint.json")
}

/// `.NAME.WHAT` beside the folder `out` (named NAME).
fn hidden_beside(out: &Path, what: &str) -> Result<PathBuf> {
    let Some(name) = out.file_name() else {
        bail!("--out {} names no folder", out.display());
    };
    Ok(run_folder::parent_of(out).join(format!(".{}.{what}", name.to_string_lossy())))
}

#[derive(clap::Args)]
pub struct TargetArgs {
    /// A run folder of `simulate` (its trajectory.csv is read).
    run: PathBuf,
    /// The columns kept, comma-separated: cusp columns (mm), or with --view
    /// track columns (medial_u, medial_v, lateral_u, lateral_v).
    #[arg(long, default_value = "medial_y,lateral_x", value_delimiter = ',')]
    columns: Vec<String>,
    /// A 2-D track as an image in this view sees the cusps: dorsal, frontal or lateral.
    #[arg(long, value_parser = ["dorsal", "frontal", "lateral"])]
    view: Option<String>,
    /// With --view: the image's scale (units per mm) and offsets, SCALE,OFFSET_U,OFFSET_V.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "20,0,0",
        value_name = "SCALE,OFFSET_U,OFFSET_V",
        allow_negative_numbers = true
    )]
    camera: Vec<f64>,
    /// One row every this many seconds (a multiple of the run's output step).
    #[arg(long, default_value_t = 0.1)]
    every: f64,
    /// Standard deviation of the added Gaussian noise, mm (image units with --view).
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
    if args.out.exists() {
        bail!(
            "{} exists; remove it or name another --out",
            args.out.display()
        );
    }
    let traj = args.run.join("trajectory.csv");
    let text = crate::output::read_text(&traj)?;
    let name = traj.display().to_string();
    let csv = match args.view.as_deref() {
        None => synthetic_target(
            &name,
            &text,
            &args.columns,
            args.every,
            args.noise,
            args.seed,
        )?,
        Some(v) => {
            let view = match v {
                "dorsal" => View::Dorsal,
                "frontal" => View::Frontal,
                _ => View::Lateral,
            };
            let [scale, ou, ov] = args.camera[..] else {
                bail!("--camera takes SCALE,OFFSET_U,OFFSET_V");
            };
            synthetic_track(
                &name,
                &text,
                &args.columns,
                args.every,
                args.noise,
                args.seed,
                view,
                [scale, ou, ov],
            )?
        }
    };
    run_folder::write_atomic(&args.out, csv.as_bytes())?;
    eprintln!("wrote {} (synthetic)", args.out.display());
    Ok(())
}
