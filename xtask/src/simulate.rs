//! `cargo xtask simulate`: from a motor pattern to the chewing it produces.

use crate::output::{AtomicDir, read_text};
use anyhow::{Context, Result, bail};
use gastric_mill::closed_loop::{run_loop, run_loop_multirate};
use gastric_mill::config::parse_toml;
use gastric_mill::geometry::{shipped_model, shipped_pattern};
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

fn load_pattern(spec: &str, duration: Option<f64>) -> Result<Input> {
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

fn load_spikes(path: &Path, duration: Option<f64>) -> Result<Input> {
    let name = path.display().to_string();
    let text = read_text(path)?;
    let table = spikes::parse_csv(&name, &text)?;
    let duration = duration.unwrap_or(table.last_time().unwrap_or(0.0) + 2.0);
    let stem = path
        .file_stem()
        .map_or("spikes".into(), |s| s.to_string_lossy().into_owned());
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

pub fn run_cmd(args: &Args) -> Result<()> {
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
        let suffix = args
            .modulator
            .as_deref()
            .map_or(String::new(), |m| format!("-{m}"));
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
        (Some(p), _) => inputs.push(load_pattern(p, args.duration)?),
        (None, Some(s)) => inputs.push(load_spikes(s, args.duration)?),
        (None, None) => {
            inputs.push(load_pattern("spontaneous", args.duration)?);
            if args.compare.is_none() {
                inputs.push(load_pattern("proctolin", args.duration)?);
            }
        }
    }
    if let Some(c) = &args.compare {
        inputs.push(load_pattern(c, args.duration)?);
    }
    finish(&model, &inputs, args)
}

/// Runs every input, writes the comparison of the first two and the summary.
fn finish(model: &MillModel, inputs: &[Input], args: &Args) -> Result<()> {
    let model = model.clone();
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
        let class = if s.cut_and_grind >= s.squeeze.max(s.other) {
            "cut&grind"
        } else if s.squeeze >= s.other {
            "squeeze"
        } else {
            "other"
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
    println!("(means over the steady cycles: all but the first; classes per docs/simulate.md)");
}
