//! `cargo xtask simulate`: from a motor pattern to the chewing it produces.

use crate::limits::LimitArgs;
use crate::output::read_text;
use anyhow::{Result, bail};
use gastric_mill::closed_loop::{run_loop, run_loop_multirate};
use gastric_mill::config::check_name;
use gastric_mill::figures::CompareRun;
use gastric_mill::geometry::shipped_pattern;
use gastric_mill::limits::Limits;
use gastric_mill::model::{IntegratorKind, MillModel, Observation, Source, fnv1a};
use gastric_mill::overrides::Overrides;
use gastric_mill::pattern::drives;
use gastric_mill::run_config::RunConfig;
use gastric_mill::simulate::{RunOptions, RunOutcome, RunRecord, run_stimulated};
use gastric_mill::stg_network::Network;
use gastric_mill::stimulus::Stimulation;
use gastric_mill::{activation::SpikeTable, figures};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args, Clone)]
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
    #[arg(long, value_parser = integrator_arg())]
    integrator: Option<IntegratorKind>,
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
    /// Also run this and compare: a preset, a burst-pattern TOML, a spike CSV,
    /// or `default` (the same input on the shipped model, without --set).
    #[arg(long)]
    compare: Option<String>,
    /// Change one number (or switch, or name) of the model, geometry, muscles,
    /// pattern or network for this run: PATH=VALUE with the sweeps' config
    /// paths, e.g. muscles.gm1.v0=5.06; repeatable; recorded in run.json.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<String>,
    /// Stimulate a muscle directly, as the seed's wire electrode does,
    /// bypassing its nerve: MUSCLE=FREQ[@START-STOP] (Hz, s; without `@`
    /// the whole run), e.g. gm6b=20@0-1; repeatable. With --pattern or
    /// --spikes it adds to that input; alone it runs from rest with no motor
    /// neuron active, until 2 s after the last train (docs/simulate.md).
    #[arg(
        long,
        value_name = "MUSCLE=FREQ[@START-STOP]",
        conflicts_with = "network"
    )]
    stimulate: Vec<String>,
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
    /// A modulator acting on the muscles too (a preset of configs/modulators/,
    /// e.g. proctolin, or a file). Without --pattern, --spikes or --network:
    /// runs spontaneous, the modulator's pattern alone (the seed), its muscle
    /// action alone, and both, and compares them.
    #[arg(long, value_name = "MODULATOR")]
    on_muscles: Option<String>,
    /// With --network: integrate network and mill as one system by the mill's
    /// method, instead of multirate (the network by one RK4 step per output
    /// interval); slower, the reference (docs/network.md).
    #[arg(long, requires = "network")]
    monolithic: bool,
    #[command(flatten)]
    limits: LimitArgs,
}

/// `--integrator`: one of the model's integrator names
/// ([`IntegratorKind::NAMES`], the names model files and Python use).
fn integrator_arg() -> impl clap::builder::TypedValueParser<Value = IntegratorKind> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(IntegratorKind::NAMES).try_map(|name: String| {
        IntegratorKind::from_name(&name).ok_or_else(|| format!("unknown integrator `{name}`"))
    })
}

/// A motor input, resolved.
struct Input {
    /// The run folder's name.
    name: String,
    source_name: String,
    hash: u64,
    drive: DriveSource,
    duration: f64,
    /// What it was loaded from (a preset, a pattern or spike file, a
    /// network file), to load it again unchanged for `--compare default`.
    spec: String,
}

/// Where the motor pattern comes from.
enum DriveSource {
    /// Spike trains (a pattern or a recording) with their cycle starts, and
    /// the muscles stimulated directly.
    Spikes {
        table: SpikeTable,
        cycles: Vec<f64>,
        stimulation: Stimulation,
    },
    /// A network model integrated with the mill.
    Network {
        net: Box<Network>,
        closed: bool,
        monolithic: bool,
    },
}

/// One run: an input on one of the models.
struct Job {
    input: Input,
    /// 0: the model as given (with --set); 1: the shipped model, for `--compare default`.
    model: usize,
    /// Every override of this run (model and input).
    overrides: Vec<String>,
}

/// The model of `--model` (or the shipped one) with `set` applied, and its
/// run settings with the command's solver options.
fn load_model(args: &Args, set: &Overrides) -> Result<Setup> {
    let (model, cfg) = gastric_mill::geometry::load_model(args.model.as_deref(), set)?;
    let mut solver = cfg.solver;
    if let Some(i) = args.integrator {
        solver.integrator = i;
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
    if let Some(refused) = solver.ignored_setting(
        args.dt.map(|_| "--dt"),
        args.rtol.map(|_| "--rtol"),
        args.atol.map(|_| "--atol"),
    ) {
        bail!("{refused}");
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
    Ok((model, cfg.with_solver(solver)))
}

/// A model and the settings it is run with.
type Setup = (MillModel, RunConfig);

fn load_pattern(
    spec: &str,
    duration: Option<f64>,
    limits: &Limits,
    set: &Overrides,
    stimulate: &[String],
) -> Result<Input> {
    let src = match shipped_pattern(spec) {
        Some(s) if !Path::new(spec).exists() => s,
        _ => Source {
            name: spec.to_owned(),
            text: read_text(Path::new(spec))?,
        },
    };
    let src = set.apply("pattern", &src)?;
    let input = gastric_mill::input::from_pattern(&src, duration, limits, "--duration")?;
    Ok(spike_input(stimulated(input, stimulate, limits)?, spec))
}

/// `input` with the muscles of `--stimulate` stimulated as well (a train
/// without times lasts the whole run).
fn stimulated(
    input: gastric_mill::input::SpikeInput,
    stimulate: &[String],
    limits: &Limits,
) -> Result<gastric_mill::input::SpikeInput> {
    let extra = cli_stimulation(stimulate, Some(input.duration))?;
    Ok(input.stimulated(extra, "--stimulate", limits)?)
}

/// The muscles of `--stimulate` (`until`: the run's end, if known).
fn cli_stimulation(stimulate: &[String], until: Option<f64>) -> Result<Stimulation> {
    let mut all = Stimulation::default();
    for arg in stimulate {
        all.merge(
            Stimulation::parse_arg("--stimulate", arg, until)?,
            "--stimulate",
        )?;
    }
    Ok(all)
}

/// A resolved spike input as a run's input (`spec`: what it was loaded from).
fn spike_input(i: gastric_mill::input::SpikeInput, spec: &str) -> Input {
    Input {
        name: i.name,
        source_name: i.source_name,
        hash: i.hash,
        drive: DriveSource::Spikes {
            table: i.table,
            cycles: i.cycles,
            stimulation: i.stimulation,
        },
        duration: i.duration,
        spec: spec.to_owned(),
    }
}

/// The simulated time must be finite, positive and within the limit; the
/// message says where a default came from (`default_from`).
fn check_duration(duration: f64, limits: &Limits, default_from: &str) -> Result<()> {
    Ok(limits.check_duration(
        duration,
        &format!("--duration, or by default {default_from}"),
    )?)
}

fn load_spikes(
    path: &Path,
    duration: Option<f64>,
    limits: &Limits,
    stimulate: &[String],
) -> Result<Input> {
    let name = path.display().to_string();
    // Refuse a file too large to be within the spike limit while reading it.
    let src = limits.read_spike_file(path)?;
    let stem = path
        .file_stem()
        .map_or("spikes".into(), |s| s.to_string_lossy().into_owned());
    let input = gastric_mill::input::from_spike_csv(&src, &stem, duration, limits, "--duration")?;
    Ok(spike_input(stimulated(input, stimulate, limits)?, &name))
}

/// A motor input given as `--pattern`, `--compare` or a preset: a spike CSV
/// (by its `.csv` extension) or a burst pattern (file or preset); `set`
/// applies to a pattern (a spike file has no numbers to set); the muscles
/// of `stimulate` (`--stimulate`) are stimulated as well. `--stimulate`
/// alone (`spec` = [`STIMULATION_ONLY`]) is a run of the stimulation from rest.
fn load_input(
    spec: &str,
    duration: Option<f64>,
    limits: &Limits,
    set: &Overrides,
    stimulate: &[String],
) -> Result<Input> {
    if spec == STIMULATION_ONLY {
        let s = cli_stimulation(stimulate, duration)?;
        let input = gastric_mill::input::from_stimulation(
            s,
            "--stimulate",
            duration,
            limits,
            "--duration",
        )?;
        return Ok(spike_input(input, spec));
    }
    if spec.to_ascii_lowercase().ends_with(".csv") {
        if let Some(o) = set.0.iter().find(|o| o.split().0 == "pattern") {
            bail!(
                "--set {}: {spec} is a spike file, which has no pattern numbers to set",
                o.text()
            );
        }
        load_spikes(Path::new(spec), duration, limits, stimulate)
    } else {
        load_pattern(spec, duration, limits, set, stimulate)
    }
}

/// The input spec of a run of `--stimulate` alone.
const STIMULATION_ONLY: &str = "--stimulate";

/// The network input(s) of `--network`, open and/or closed loop.
fn network_inputs(
    path: &Path,
    args: &Args,
    set: &Overrides,
    limits: &Limits,
    model: &MillModel,
) -> Result<Vec<Input>> {
    let src = set.apply(
        "network",
        &Source {
            name: path.display().to_string(),
            text: read_text(path)?,
        },
    )?;
    let net = gastric_mill::closed_loop::load_network(&src, args.modulator.as_deref())?;
    // Receptors name muscles of the model: check them before any run.
    gastric_mill::closed_loop::LoopSystem::new(model, &net, true)?;
    let duration = args.duration.unwrap_or(60.0);
    check_duration(duration, limits, "60 s for a network")?;
    // The folder says which network and modulator ran: gastric-proctolin-closed.
    let stem = path
        .file_stem()
        .map_or("network".into(), |s| s.to_string_lossy().into_owned());
    let suffix = args
        .modulator
        .as_deref()
        .map_or(String::new(), |m| format!("-{m}"));
    check_name(
        "--network/--modulator",
        "the run folder name",
        &format!("{stem}{suffix}-closed"),
    )?;
    let mut inputs = Vec::new();
    for closed in [false, true] {
        if (closed && args.open_loop) || (!closed && args.closed_loop) {
            continue;
        }
        let which = if closed { "closed" } else { "open" };
        inputs.push(Input {
            name: format!("{stem}{suffix}-{which}"),
            source_name: format!("{} ({which} loop)", src.name),
            hash: fnv1a(&[&src.text, &duration.to_string(), &suffix, which]),
            drive: DriveSource::Network {
                net: Box::new(net.clone()),
                closed,
                monolithic: args.monolithic,
            },
            duration,
            spec: path.display().to_string(),
        });
    }
    Ok(inputs)
}

/// The run folder suffix of a run changed by `--set`: `+PATH=VALUE+...`,
/// or `+set-HASH` when that would be too long for a folder name.
fn set_suffix(set: &Overrides) -> String {
    if set.is_empty() {
        return String::new();
    }
    let all = set
        .texts()
        .iter()
        .map(|t| format!("+{t}"))
        .collect::<String>();
    if all.len() <= 60 && !all.contains(['/', '\\']) && !all.chars().any(char::is_control) {
        all
    } else {
        format!("+set-{:08x}", fnv1a(&[&set.texts().join("\n")]) as u32)
    }
}

pub fn run_cmd(args: &Args) -> Result<()> {
    crate::output::catch_ctrl_c();
    let limits = args.limits.limits();
    let set = Overrides::parse(&args.set)?;
    let input_head = if args.network.is_some() {
        "network"
    } else {
        "pattern"
    };
    set.check_heads("simulate", &["model", "geometry", "muscles", input_head])?;
    let (model, cfg) = load_model(args, &set)?;
    let modulator = match &args.on_muscles {
        None => None,
        Some(spec) => Some(gastric_mill::modulator::Modulator::resolve(spec, |p| {
            read_text(Path::new(p)).map_err(|e| gastric_mill::ModelError::Invalid {
                file: p.to_owned(),
                key: "--on-muscles".into(),
                value: p.to_owned(),
                rule: format!("{e:#}"),
            })
        })?),
    };
    if let Some(m) = &modulator {
        let given = args.pattern.is_some()
            || args.spikes.is_some()
            || args.network.is_some()
            || !args.stimulate.is_empty();
        if !given {
            if args.compare.is_some() {
                bail!(
                    "--on-muscles without an input compares its own variants; \
                     give --pattern, --spikes or --network to use --compare"
                );
            }
            return modulator_variants(args, &set, (&model, &cfg), m, &limits);
        }
        let suffix = format!("+{}-on-muscles", m.config.name);
        return run_inputs(args, &set, (m.apply(&model)?, cfg), &suffix, &limits);
    }
    run_inputs(args, &set, (model, cfg), "", &limits)
}

/// The seed's comparison with a modulator on the muscles: spontaneous, the
/// modulator's pattern alone (as in the seed), the muscle action alone on
/// the spontaneous pattern, and both; one table of all four.
fn modulator_variants(
    args: &Args,
    set: &Overrides,
    (model, cfg): (&MillModel, &RunConfig),
    m: &gastric_mill::modulator::Modulator,
    limits: &Limits,
) -> Result<()> {
    let pattern = m.config.pattern.as_deref().ok_or_else(|| {
        anyhow::anyhow!(
            "{}: has no `pattern`, so there is no pattern-only variant to compare; \
             give --pattern to run it on one",
            m.file
        )
    })?;
    let suffix = set_suffix(set);
    let on = format!("+{}-on-muscles", m.config.name);
    let mut jobs = Vec::new();
    for (spec, modulated, extra) in [
        ("spontaneous", 0, ""),
        (pattern, 0, ""),
        ("spontaneous", 1, on.as_str()),
        (pattern, 1, on.as_str()),
    ] {
        let mut input = load_input(spec, args.duration, limits, set, &args.stimulate)?;
        input.name = format!("{}{extra}{suffix}", input.name);
        jobs.push(Job {
            input,
            model: modulated,
            overrides: set.texts(),
        });
    }
    let models = vec![(model.clone(), cfg.clone()), (m.apply(model)?, cfg.clone())];
    finish(&models, &jobs, &[(0, 1), (0, 2), (0, 3)], args, true)
}

/// The runs of the given inputs on `model`; `name_suffix` marks every run folder.
fn run_inputs(
    args: &Args,
    set: &Overrides,
    (model, cfg): Setup,
    name_suffix: &str,
    limits: &Limits,
) -> Result<()> {
    let limits = *limits;
    let compare_default = args.compare.as_deref() == Some("default");
    if compare_default && set.is_empty() && args.model.is_none() {
        bail!(
            "--compare default: this run already is the default (the shipped model, no --set); \
             change it with --set or --model, or compare with another input"
        );
    }
    let mut main: Vec<Input> = Vec::new();
    if let Some(path) = &args.network {
        main = network_inputs(path, args, set, &limits, &model)?;
    } else {
        match (&args.pattern, &args.spikes) {
            (Some(p), _) => main.push(load_input(p, args.duration, &limits, set, &args.stimulate)?),
            (None, Some(s)) => main.push(load_input(
                &s.display().to_string(),
                args.duration,
                &limits,
                set,
                &args.stimulate,
            )?),
            (None, None) if !args.stimulate.is_empty() => main.push(load_input(
                STIMULATION_ONLY,
                args.duration,
                &limits,
                set,
                &args.stimulate,
            )?),
            (None, None) => {
                main.push(load_pattern(
                    "spontaneous",
                    args.duration,
                    &limits,
                    set,
                    &[],
                )?);
                if args.compare.is_none() || compare_default {
                    main.push(load_pattern("proctolin", args.duration, &limits, set, &[])?);
                }
            }
        }
    }
    let suffix = format!("{name_suffix}{}", set_suffix(set));
    let mut jobs: Vec<Job> = Vec::new();
    let mut pairs: Vec<(usize, usize)> = Vec::new();
    let none = Overrides::default();
    for mut input in main {
        let default_twin = if compare_default {
            // The same input, unchanged, on the shipped model.
            let twin = match &args.network {
                Some(path) => network_inputs(path, args, &none, &limits, &model)?
                    .into_iter()
                    .find(|i| i.name == input.name),
                None => Some(load_input(
                    &input.spec,
                    args.duration,
                    &limits,
                    &none,
                    &args.stimulate,
                )?),
            };
            twin.map(|mut t| {
                if suffix.is_empty() {
                    t.name.push_str("+shipped-model");
                }
                t
            })
        } else {
            None
        };
        input.name.push_str(&suffix);
        jobs.push(Job {
            overrides: set.texts(),
            input,
            model: 0,
        });
        if let Some(twin) = default_twin {
            // The default first: differences are the change's.
            pairs.push((jobs.len(), jobs.len() - 1));
            jobs.push(Job {
                input: twin,
                model: 1,
                overrides: Vec::new(),
            });
        }
    }
    if let (Some(c), false) = (&args.compare, compare_default) {
        let input = load_input(c, args.duration, &limits, &none, &args.stimulate)?;
        pairs.push((0, jobs.len()));
        jobs.push(Job {
            overrides: model_overrides(set),
            input,
            model: 0,
        });
    } else if args.compare.is_none() && jobs.len() == 2 {
        pairs.push((0, 1));
    }
    let models = if compare_default {
        vec![(model, cfg), load_model_plain(args)?]
    } else {
        vec![(model, cfg)]
    };
    finish(&models, &jobs, &pairs, args, false)
}

/// The overrides that changed the model (not an input), as texts.
fn model_overrides(set: &Overrides) -> Vec<String> {
    set.0
        .iter()
        .filter(|o| !matches!(o.split().0, "pattern" | "network"))
        .map(|o| o.text())
        .collect()
}

/// The shipped model (with the command's solver options), for `--compare default`.
fn load_model_plain(args: &Args) -> Result<Setup> {
    let plain = Args {
        model: None,
        ..args.clone()
    };
    load_model(&plain, &Overrides::default())
}

/// Runs every job, writes the comparison of each pair and the summary.
/// Every limit is checked, and the output folder locked, before the first run.
/// `all_table`: the runs are conditions of one experiment: one compact
/// table of all of them and a figure of their cycles, instead of a table
/// per pair.
fn finish(
    models: &[Setup],
    jobs: &[Job],
    pairs: &[(usize, usize)],
    args: &Args,
    all_table: bool,
) -> Result<()> {
    let limits = args.limits.limits();
    let mut names = std::collections::BTreeSet::new();
    let mut bytes = 0u64;
    for job in jobs {
        let (model, cfg) = &models[job.model];
        let est = limits.check_run(model, &cfg.solver, job.input.duration, true)?;
        bytes += est.bytes;
        check_name("the run", "folder name", &job.input.name)?;
        if !names.insert(job.input.name.as_str()) {
            bail!(
                "two inputs are both named `{}` and would write the same folder {}; \
                 rename one (its `name`, or the file)",
                job.input.name,
                args.out.join(&job.input.name).display()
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
    let models: Vec<Setup> = models
        .iter()
        .map(|(m, c)| (m.clone(), c.clone().with_step_budget(limits.max_steps)))
        .collect();
    let lock = crate::output::lock_folder(&args.out)?;
    // Every folder this command would replace is checked before the first
    // run: only run folders are replaced, and no input lies inside one.
    let model_input = args.model.as_deref();
    for job in jobs {
        let target = args.out.join(&job.input.name);
        run_folder::check_replaceable(&target, run_folder::OutputKind::Run)?;
        let spec = Path::new(&job.input.spec);
        let inputs: Vec<&Path> = [Some(spec), model_input].into_iter().flatten().collect();
        run_folder::check_inputs_outside(&target, &inputs)?;
    }
    let mut results = Vec::new();
    let mut failed = None;
    let mut records = Vec::new();
    for job in jobs {
        let (model, cfg) = &models[job.model];
        let done = simulate_one(model, cfg, job, args, &lock)?;
        let outcome = done.outcome;
        records.push(done.folder);
        if let Some(d) = &outcome.divergence {
            failed.get_or_insert(format!(
                "{}: stopped at t = {} s: {}",
                job.input.name,
                d.t(),
                d.what()
            ));
        }
        results.push((job, outcome));
    }
    for &(a, b) in pairs {
        let (ja, oa) = &results[a];
        let (jb, ob) = &results[b];
        let (ra, rb) = (compare_run(ja, oa, &models), compare_run(jb, ob, &models));
        let svg = figures::compare(&[ra, rb]);
        let path = args
            .out
            .join(format!("compare-{}-{}.svg", ra.name, rb.name));
        crate::output::write_atomic(&path, svg.as_bytes())?;
        println!("wrote {}", path.display());
        let view_of = |k: usize| {
            let (j, o) = &results[k];
            let (model, cfg) = &models[j.model];
            records[k].view(model, cfg, &j.input.name, o, spikes_of(&j.input))
        };
        let page = mill_view::page(
            &format!("{} and {}", ra.name, rb.name),
            &[view_of(a), view_of(b)],
        )?;
        let path = args
            .out
            .join(format!("compare-{}-{}.html", ra.name, rb.name));
        crate::output::write_atomic(&path, page.as_bytes())?;
        println!("wrote {}", path.display());
    }
    let rows: Vec<(&str, &RunOutcome)> = results
        .iter()
        .map(|(j, o)| (j.input.name.as_str(), o))
        .collect();
    print_summary(&rows);
    if all_table {
        // The conditions side by side in one table, and their cycles drawn.
        println!();
        let names: Vec<&str> = rows.iter().map(|r| r.0).collect();
        let summaries: Vec<_> = rows.iter().map(|r| summary_of(r.1)).collect();
        print!("{}", crate::compare::condition_table(&names, &summaries));
        let cycles: Vec<(&str, &[gastric_mill::chewing::CycleMetrics])> =
            rows.iter().map(|r| (r.0, r.1.cycles.as_slice())).collect();
        let path = args.out.join(format!(
            "conditions-{}-{}.svg",
            names[0],
            names[names.len() - 1]
        ));
        crate::output::write_atomic(&path, figures::conditions(&cycles).as_bytes())?;
        println!("wrote {}", path.display());
    } else {
        for &(a, b) in pairs {
            println!();
            print!(
                "{}",
                crate::compare::difference_table(
                    &[rows[a].0, rows[b].0],
                    &[summary_of(rows[a].1), summary_of(rows[b].1)]
                )
            );
        }
    }
    if let Some(f) = failed {
        bail!("{f} (the output written so far is kept, marked incomplete in run.json)");
    }
    Ok(())
}

/// A finished job as a run of a comparison figure.
fn compare_run<'a>(j: &'a Job, o: &'a RunOutcome, models: &[Setup]) -> CompareRun<'a> {
    let (model, cfg) = &models[j.model];
    CompareRun {
        name: &j.input.name,
        trace: &o.trace,
        spikes: spikes_of(&j.input),
        closed_below: Some(cfg.closed_gap_below(model)),
        cycles: &o.cycles,
    }
}

/// The summary of a run, `None` without a steady cycle.
fn summary_of(o: &RunOutcome) -> Option<gastric_mill::chewing::ChewingSummary> {
    (o.summary.cycles > 0).then_some(o.summary)
}

/// The spike table of an input with spike trains.
fn spikes_of(input: &Input) -> Option<&SpikeTable> {
    match &input.drive {
        DriveSource::Spikes { table, .. } => Some(table),
        DriveSource::Network { .. } => None,
    }
}

/// A finished run: its outcome and its written folder.
struct Finished {
    outcome: RunOutcome,
    folder: run_folder::Finished,
}

fn simulate_one(
    model: &MillModel,
    cfg: &RunConfig,
    job: &Job,
    args: &Args,
    lock: &run_folder::OutLock,
) -> Result<Finished> {
    let input = &job.input;
    let mut writer = run_folder::RunWriter::create_under(
        lock,
        &args.out.join(&input.name),
        cfg.solver.output_step,
        input.duration,
    )?;
    let show = std::io::stderr().is_terminal();
    let started = Instant::now();
    let opts = RunOptions {
        duration: input.duration,
        lag_every: if args.no_lag_check { None } else { Some(0.1) },
        trace: true,
    };
    // Ctrl-C stops the run at its next output row; the unfinished folder is
    // then removed (the writer is dropped) and the previous result stays.
    let sink = |o: &Observation| {
        if crate::output::interrupted() {
            return std::ops::ControlFlow::Break(());
        }
        writer.push(o)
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
    let mut net_trace = gastric_mill::closed_loop::NetTrace::default();
    let outcome = match &input.drive {
        DriveSource::Spikes {
            table,
            cycles,
            stimulation,
        } => {
            let drives = drives(table, model.drive_params(), &input.source_name)?;
            let stimuli = stimulation.drives(&input.source_name, model.drive_params())?;
            run_stimulated(
                model,
                cfg,
                &drives,
                stimuli.as_ref(),
                cycles.clone(),
                &opts,
                sink,
                progress,
            )?
        }
        DriveSource::Network {
            net,
            closed,
            monolithic,
        } => {
            let (outcome, trace) = if *monolithic {
                run_loop(model, cfg, net, *closed, &opts, sink, progress)?
            } else {
                run_loop_multirate(model, cfg, net, *closed, &opts, sink, progress)?
            };
            net_trace = trace;
            outcome
        }
    };
    if crate::output::interrupted() {
        bail!(
            "interrupted (Ctrl-C): nothing was written for {}; a previous result there is kept",
            input.name
        );
    }
    let wall = started.elapsed().as_secs_f64();
    let mut record = RunRecord::new(
        model,
        cfg,
        &input.source_name,
        input.hash,
        input.duration,
        &outcome,
        wall,
    );
    record.overrides = job.overrides.clone();
    if let DriveSource::Spikes { stimulation, .. } = &input.drive {
        record.stimulate = stimulation.clone();
    }
    let drive = match &input.drive {
        DriveSource::Spikes { table, .. } => run_folder::Drive::Spikes(table),
        DriveSource::Network { .. } => run_folder::Drive::Network(&net_trace),
    };
    let folder = writer.finish(model, cfg, &input.name, &record, &outcome, drive)?;
    let warning = outcome
        .stiffness
        .as_ref()
        .and_then(|s| s.warning(&input.name, "--integrator rosenbrock", "--dt"));
    if let Some(w) = warning {
        eprintln!("warning: {w}");
    }
    println!(
        "wrote {} ({} steps, {} RHS evaluations, {:.3} s wall{})",
        folder.path.display(),
        outcome.stats.steps,
        outcome.stats.rhs_evals,
        wall,
        if outcome.divergence.is_some() {
            ", INCOMPLETE"
        } else {
            ""
        }
    );
    Ok(Finished { outcome, folder })
}

fn print_summary(results: &[(&str, &RunOutcome)]) {
    let width = results.iter().map(|r| r.0.len()).max().unwrap_or(0).max(24);
    println!();
    // One header line, each unit in its column's name (a table a reader
    // copies needs no second line to be understood).
    println!(
        "{:<width$} {:>6} {:>12} {:>11} {:>13} {:>14} {:>13} {:>10} {:>14}",
        "input",
        "cycles",
        "excursion mm",
        "gap open mm",
        "gap closed mm",
        "phase (cycles)",
        "fwd closed mm",
        "lag max mm",
        "class (steady)"
    );
    for (name, o) in results {
        let s = &o.summary;
        // A run without the lag check has no lag: a dash, not 0.
        let lag = if o.lag.samples > 0 {
            format!("{:.4}", o.lag.max_mm)
        } else {
            "-".into()
        };
        let Some(class) = s.class() else {
            println!(
                "{:<width$} {:>6} {:>12} {:>11} {:>13} {:>14} {:>13} {:>10} {:>14}",
                name, 0, "-", "-", "-", "-", "-", lag, "none"
            );
            continue;
        };
        println!(
            "{:<width$} {:>6} {:>12.3} {:>11.3} {:>13.3} {:>14.3} {:>13.3} {:>10} {:>14}",
            name,
            s.cycles,
            s.forward_excursion,
            s.gap_open,
            s.gap_closed,
            s.closure_phase,
            s.forward_while_closed,
            lag,
            class
        );
    }
    println!("(means over the steady cycles: all but the first; classes per docs/simulate.md;");
    println!(
        " a run with no steady cycle has no metrics: `-`, class `none`; lag max: how far the cusps of"
    );
    println!(
        " eq. 8's flow trail the equilibrium of eq. 6 at their CE lengths, docs/simulate.md; `-`: not checked)"
    );
}
