//! `cargo xtask simulate`: from a motor pattern to the chewing it produces.

use crate::limits::LimitArgs;
use crate::output::{AtomicDir, OutLock, read_text};
use anyhow::{Context, Result, bail};
use gastric_mill::closed_loop::{run_loop, run_loop_multirate};
use gastric_mill::config::{check_name, parse_toml};
use gastric_mill::geometry::{shipped_model, shipped_pattern};
use gastric_mill::limits::Limits;
use gastric_mill::model::{IntegratorKind, MillModel, Observation, Source, fnv1a};
use gastric_mill::pattern::{BurstPattern, detect_cycles, drives};
use gastric_mill::simulate::{RunOptions, RunOutcome, RunRecord, run};
use gastric_mill::stg_network::{Network, NetworkConfig};
use gastric_mill::{activation::SpikeTable, activation::spikes, figures};
use std::io::{IsTerminal, Write};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    /// Model TOML [default: the shipped configs/model/default.toml].
    #[arg(long)]
    model: Option<PathBuf>,
    /// Burst-pattern TOML, or a preset name (spontaneous, proctolin).
    #[arg(long, conflicts_with = "spikes")]
    pattern: Option<String>,
    /// Spike-time CSV (columns neuron, time_s, optional cell).
    #[arg(long)]
    spikes: Option<PathBuf>,
    /// Simulated time, s [default: 5 periods of a pattern; last spike + 2 s for spikes].
    #[arg(long)]
    duration: Option<f64>,
    /// Output folder.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Integrator [default: the model's].
    #[arg(long, value_enum)]
    integrator: Option<IntegratorArg>,
    /// RK4 step, s [default: the model's].
    #[arg(long)]
    dt: Option<f64>,
    /// Adaptive integrators: relative tolerance [default: the model's].
    #[arg(long)]
    rtol: Option<f64>,
    /// Adaptive integrators: absolute tolerance [default: the model's].
    #[arg(long)]
    atol: Option<f64>,
    /// Interval between CSV rows, s [default: the model's].
    #[arg(long)]
    output_step: Option<f64>,
    /// A second pattern (file or preset) to run and overlay.
    #[arg(long)]
    compare: Option<String>,
    /// Skip the quasi-static lag check (faster).
    #[arg(long)]
    no_lag_check: bool,
    /// Drive the mill by a network model (TOML, e.g. configs/network/gastric.toml)
    /// instead of a pattern; runs the loop open and closed unless one is chosen.
    #[arg(long, conflicts_with_all = ["pattern", "spikes"])]
    network: Option<PathBuf>,
    /// With --network: the isolated ganglion only (no sensory feedback).
    #[arg(long, requires = "network", conflicts_with = "closed_loop")]
    open_loop: bool,
    /// With --network: the intact animal only (sensory feedback on).
    #[arg(long, requires = "network")]
    closed_loop: bool,
    /// With --network: a neuromodulator preset of the network file (e.g. proctolin).
    #[arg(long, requires = "network")]
    modulator: Option<String>,
    /// With --network: integrate network and mill as one system by the mill's
    /// method, instead of multirate (the network by one RK4 step per output
    /// interval); slower, the reference (docs/network.md).
    #[arg(long, requires = "network")]
    monolithic: bool,
    #[command(flatten)]
    limits: LimitArgs,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum IntegratorArg {
    /// Classical RK4 at a fixed step (the seed's).
    Rk4,
    /// Dormand-Prince 5(4), explicit, adaptive.
    Adaptive,
    /// ROS34PW2, linearly implicit (stiff), adaptive.
    Rosenbrock,
}

/// A motor input, resolved.
struct Input {
    name: String,
    source_name: String,
    hash: u64,
    drive: DriveSource,
    duration: f64,
}

/// Where the motor pattern comes from.
enum DriveSource {
    /// Spike trains (a pattern or a recording) with their cycle starts.
    Spikes { table: SpikeTable, cycles: Vec<f64> },
    /// A network model integrated with the mill.
    Network {
        net: Box<Network>,
        closed: bool,
        monolithic: bool,
    },
}

fn load_model(args: &Args) -> Result<MillModel> {
    let model = match &args.model {
        None => shipped_model()?,
        Some(path) => {
            let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
            let src = Source {
                name: path.display().to_string(),
                text: read_text(path)?,
            };
            MillModel::load(&src, |rel| {
                let p = dir.join(rel);
                match read_text(&p) {
                    Ok(text) => Ok(Source {
                        name: p.display().to_string(),
                        text,
                    }),
                    Err(_) => Err(gastric_mill::ModelError::Invalid {
                        file: src.name.clone(),
                        key: "geometry/muscles".into(),
                        value: rel.into(),
                        rule: format!("cannot read {}", p.display()),
                    }),
                }
            })?
        }
    };
    let mut solver = *model.solver();
    if let Some(i) = args.integrator {
        solver.integrator = match i {
            IntegratorArg::Rk4 => IntegratorKind::Rk4,
            IntegratorArg::Adaptive => IntegratorKind::Adaptive,
            IntegratorArg::Rosenbrock => IntegratorKind::Rosenbrock,
        };
    }
    if let Some(dt) = args.dt {
        solver.dt = dt;
    }
    if let Some(s) = args.output_step {
        solver.output_step = s;
    }
    if let Some(v) = args.rtol {
        solver.rtol = v;
    }
    if let Some(v) = args.atol {
        solver.atol = v;
    }
    for (name, v) in [
        ("--dt", solver.dt),
        ("--output-step", solver.output_step),
        ("--rtol", solver.rtol),
        ("--atol", solver.atol),
    ] {
        if !(v.is_finite() && v > 0.0) {
            bail!("{name} must be a positive number of seconds, not {v}");
        }
    }
    Ok(model.with_solver(solver))
}

fn load_pattern(spec: &str, duration: Option<f64>, limits: &Limits) -> Result<Input> {
    let src = match shipped_pattern(spec) {
        Some(s) if !Path::new(spec).exists() => s,
        _ => Source {
            name: spec.to_owned(),
            text: read_text(Path::new(spec))?,
        },
    };
    let pattern: BurstPattern = parse_toml(&src.name, &src.text)?;
    pattern.validate(&src.name)?;
    let duration = duration.unwrap_or(5.0 * pattern.period);
    check_duration(duration, limits, &format!("5 periods of {}", src.name))?;
    // Before generating anything: a period of 1e-9 s or a duration of 1e12 s
    // must not fill the memory with spikes.
    pattern.check_limits(&src.name, duration, limits)?;
    Ok(Input {
        name: pattern.name.clone(),
        source_name: src.name.clone(),
        hash: fnv1a(&[&src.text, &duration.to_string()]),
        drive: DriveSource::Spikes {
            table: pattern.generate(duration),
            cycles: pattern.cycle_starts(duration),
        },
        duration,
    })
}

/// The simulated time must be finite, positive and within the limit; the
/// message says where a default came from (`default_from`).
fn check_duration(duration: f64, limits: &Limits, default_from: &str) -> Result<()> {
    Ok(limits.check_duration(
        duration,
        &format!("--duration, or by default {default_from}"),
    )?)
}

fn load_spikes(path: &Path, duration: Option<f64>, limits: &Limits) -> Result<Input> {
    let name = path.display().to_string();
    // Refuse a file too large to be within the spike limit before reading it.
    if let Ok(meta) = std::fs::metadata(path) {
        limits.check_spike_file(&name, meta.len())?;
    }
    let text = read_text(path)?;
    limits.check_spikes(&name, text.lines().count().saturating_sub(1) as f64)?;
    let table = spikes::parse_csv(&name, &text)?;
    let stem = path
        .file_stem()
        .map_or("spikes".into(), |s| s.to_string_lossy().into_owned());
    check_name(
        &name,
        "(the file name, which names the output folder)",
        &stem,
    )?;
    let last = table.last_time().unwrap_or(0.0);
    let duration = duration.unwrap_or(last + 2.0);
    check_duration(
        duration,
        limits,
        &format!("the last spike of {name} (t = {last} s) + 2 s"),
    )?;
    Ok(Input {
        name: stem,
        source_name: name,
        hash: fnv1a(&[&text]),
        drive: DriveSource::Spikes {
            cycles: detect_cycles(&table, 1.0),
            table,
        },
        duration,
    })
}

/// A motor input given as `--pattern`, `--compare` or a preset: a spike CSV
/// (by its `.csv` extension) or a burst pattern (file or preset).
fn load_input(spec: &str, duration: Option<f64>, limits: &Limits) -> Result<Input> {
    if spec.to_ascii_lowercase().ends_with(".csv") {
        load_spikes(Path::new(spec), duration, limits)
    } else {
        load_pattern(spec, duration, limits)
    }
}

pub fn run_cmd(args: &Args) -> Result<()> {
    let limits = args.limits.limits();
    let model = load_model(args)?;
    let mut inputs = Vec::new();
    if let Some(path) = &args.network {
        let name = path.display().to_string();
        let text = read_text(path)?;
        let cfg: NetworkConfig = parse_toml(&name, &text)?;
        let net = Network::new(&cfg, args.modulator.as_deref()).with_context(|| name.clone())?;
        // Receptors name muscles of the model: check them before any run.
        gastric_mill::closed_loop::LoopSystem::new(&model, &net, true)
            .with_context(|| name.clone())?;
        let duration = args.duration.unwrap_or(60.0);
        check_duration(duration, &limits, "60 s for a network")?;
        let suffix = args
            .modulator
            .as_deref()
            .map_or(String::new(), |m| format!("-{m}"));
        check_name("--modulator", "modulator", &format!("network{suffix}"))?;
        for closed in [false, true] {
            if (closed && args.open_loop) || (!closed && args.closed_loop) {
                continue;
            }
            inputs.push(Input {
                name: format!("network{suffix}-{}", if closed { "closed" } else { "open" }),
                source_name: format!(
                    "{name}{}",
                    if closed {
                        " (closed loop)"
                    } else {
                        " (open loop)"
                    }
                ),
                hash: fnv1a(&[
                    &text,
                    &duration.to_string(),
                    &suffix,
                    if closed { "closed" } else { "open" },
                ]),
                drive: DriveSource::Network {
                    net: Box::new(net.clone()),
                    closed,
                    monolithic: args.monolithic,
                },
                duration,
            });
        }
        return finish(&model, &inputs, args);
    }
    match (&args.pattern, &args.spikes) {
        (Some(p), _) => inputs.push(load_input(p, args.duration, &limits)?),
        (None, Some(s)) => inputs.push(load_spikes(s, args.duration, &limits)?),
        (None, None) => {
            inputs.push(load_pattern("spontaneous", args.duration, &limits)?);
            if args.compare.is_none() {
                inputs.push(load_pattern("proctolin", args.duration, &limits)?);
            }
        }
    }
    if let Some(c) = &args.compare {
        inputs.push(load_input(c, args.duration, &limits)?);
    }
    finish(&model, &inputs, args)
}

/// Runs every input, writes the comparison of the first two and the summary.
/// Every limit is checked, and the output folder locked, before the first run.
fn finish(model: &MillModel, inputs: &[Input], args: &Args) -> Result<()> {
    let limits = args.limits.limits();
    let mut names = std::collections::BTreeSet::new();
    let mut bytes = 0u64;
    for input in inputs {
        let est = limits.check_run(model, input.duration, true)?;
        bytes += est.bytes;
        if !names.insert(input.name.as_str()) {
            bail!(
                "two inputs are both named `{}` and would write the same folder {}; \
                 rename one (its `name`, or the file)",
                input.name,
                args.out.join(&input.name).display()
            );
        }
    }
    if bytes > limits.max_output_bytes {
        bail!(
            "refused before starting (output): these runs would write {} of trajectory together; \
             raise --max-output or coarsen --output-step",
            gastric_mill::limits::human_bytes(bytes as f64)
        );
    }
    let model = model.clone().with_step_budget(limits.max_steps);
    let _lock = OutLock::folder(&args.out)?;
    let mut results = Vec::new();
    let mut failed = None;
    for input in inputs {
        match simulate_one(&model, input, args) {
            Ok(outcome) => {
                if let Some(d) = &outcome.divergence {
                    failed.get_or_insert(format!(
                        "{}: stopped at t = {} s: {}",
                        input.name, d.t, d.what
                    ));
                }
                results.push((input, outcome));
            }
            Err(e) => return Err(e),
        }
    }
    if results.len() >= 2 {
        let (a, b) = (&results[0], &results[1]);
        let path = args
            .out
            .join(format!("compare-{}-{}.svg", a.0.name, b.0.name));
        let svg = figures::compare(&[(&a.0.name, &a.1.trace), (&b.0.name, &b.1.trace)]);
        crate::output::write_atomic(&path, svg.as_bytes())?;
        println!("wrote {}", path.display());
    }
    print_summary(&results);
    if let Some(f) = failed {
        bail!("{f} (the output written so far is kept, marked incomplete in run.json)");
    }
    Ok(())
}

fn simulate_one(model: &MillModel, input: &Input, args: &Args) -> Result<RunOutcome> {
    let dir = AtomicDir::new(&args.out.join(&input.name))?;
    let csv_path = dir.path().join("trajectory.csv");
    let file = std::fs::File::create(&csv_path)
        .with_context(|| format!("cannot create {}", csv_path.display()))?;
    let mut csv = std::io::BufWriter::new(file);
    let mut row = Observation::header();
    row.push('\n');
    csv.write_all(row.as_bytes())?;
    let mut io_error = None;
    let show = std::io::stderr().is_terminal();
    let started = Instant::now();
    let opts = RunOptions {
        duration: input.duration,
        lag_every: if args.no_lag_check { None } else { Some(0.1) },
        trace: true,
    };
    let sink = |o: &Observation| {
        row.clear();
        o.write_row(&mut row);
        row.push('\n');
        match csv.write_all(row.as_bytes()) {
            Ok(()) => ControlFlow::Continue(()),
            Err(e) => {
                io_error = Some(e);
                ControlFlow::Break(())
            }
        }
    };
    let progress = |f: f64| {
        if show {
            let width = 40;
            let done = (f * width as f64).round() as usize;
            eprint!(
                "\r{:<12} [{}{}] {:>5.1}%",
                input.name,
                "#".repeat(done),
                " ".repeat(width - done.min(width)),
                100.0 * f
            );
            if f >= 1.0 {
                eprintln!();
            }
        }
    };
    let (outcome, figure, spikes_csv) = match &input.drive {
        DriveSource::Spikes { table, cycles } => {
            let drives = drives(table, model.drive_params(), &input.source_name)?;
            let outcome = run(model, &drives, cycles.clone(), &opts, sink, progress)?;
            let fig = figures::figure5(&input.name, table, &outcome.trace);
            (outcome, fig, Some(spikes::to_csv(table)))
        }
        DriveSource::Network {
            net,
            closed,
            monolithic,
        } => {
            let (outcome, net_trace) = if *monolithic {
                run_loop(model, net, *closed, &opts, sink, progress)?
            } else {
                run_loop_multirate(model, net, *closed, &opts, sink, progress)?
            };
            let fig = figures::network_figure(&input.name, &net_trace, &outcome.trace);
            (outcome, fig, None)
        }
    };
    let wall = started.elapsed().as_secs_f64();
    if let Some(e) = io_error {
        return Err(e).with_context(|| format!("cannot write {}", csv_path.display()));
    }
    csv.flush()?;
    drop(csv);
    let record = RunRecord::new(
        model,
        &input.source_name,
        input.hash,
        input.duration,
        &outcome,
        wall,
    );
    dir.write(
        "run.json",
        serde_json::to_string_pretty(&record)?.as_bytes(),
    )?;
    if let Some(text) = spikes_csv {
        dir.write("spikes.csv", text.as_bytes())?;
    }
    dir.write("figure5.svg", figure.as_bytes())?;
    dir.write(
        "cusp-paths.svg",
        figures::cusp_paths(&[(&input.name, &outcome.trace)]).as_bytes(),
    )?;
    let final_dir = dir.commit()?;
    println!(
        "wrote {} ({} steps, {} RHS evaluations, {:.3} s wall{})",
        final_dir.display(),
        outcome.stats.steps,
        outcome.stats.rhs_evals,
        wall,
        if outcome.divergence.is_some() {
            ", INCOMPLETE"
        } else {
            ""
        }
    );
    Ok(outcome)
}

fn print_summary(results: &[(&Input, RunOutcome)]) {
    println!();
    println!(
        "{:<24} {:>6} {:>10} {:>9} {:>9} {:>9} {:>11} {:>8} {:>10}",
        "input",
        "cycles",
        "excursion",
        "gap open",
        "gap shut",
        "phase",
        "fwd closed",
        "lag max",
        "class"
    );
    println!(
        "{:<24} {:>6} {:>10} {:>9} {:>9} {:>9} {:>11} {:>8} {:>10}",
        "", "", "mm", "mm", "mm", "cycles", "mm", "mm", "(steady)"
    );
    for (input, o) in results {
        let s = &o.summary;
        let Some(class) = s.class() else {
            println!(
                "{:<24} {:>6} {:>10} {:>9} {:>9} {:>9} {:>11} {:>8} {:>10}",
                input.name, 0, "-", "-", "-", "-", "-", "-", "none"
            );
            continue;
        };
        println!(
            "{:<24} {:>6} {:>10.3} {:>9.3} {:>9.3} {:>9.3} {:>11.3} {:>8.4} {:>10}",
            input.name,
            s.cycles,
            s.forward_excursion,
            s.gap_open,
            s.gap_closed,
            s.closure_phase,
            s.forward_while_closed,
            o.lag.max_mm,
            class
        );
    }
    println!("(means over the steady cycles: all but the first; classes per docs/simulate.md;");
    println!(" a run with no steady cycle has no metrics: `-`, class `none`)");
}
