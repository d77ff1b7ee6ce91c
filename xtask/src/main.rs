//! `cargo xtask <command>`: the project's command-line tasks. This binary only
//! parses arguments, reads files, calls the libraries and writes results.

mod actions;
mod compare;
mod fit;
mod fixtures;
mod geometry;
mod infer;
mod isometric;
mod limits;
mod output;
mod robustness;
mod scale;
mod simulate;
mod sweep;
mod test;
mod view;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "cargo xtask",
    bin_name = "cargo xtask",
    about = "gastric-mill tasks: simulate the lobster gastric mill, fit, sweep",
    version
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// From a motor pattern (preset, burst TOML or spike CSV) to the chewing it produces.
    Simulate(simulate::Args),
    /// Compare runs that `simulate` wrote: one figure, one table of every metric and its difference.
    Compare(compare::Args),
    /// Run a parameter sweep (grid or Latin hypercube), or `sweep merge` shard results.
    Sweep(sweep::Args),
    /// How robust a claim is over the plausible ranges of the assumed numbers
    /// (paired runs of two patterns per sample); or `robustness report`.
    Robustness(sweep::Args),
    /// Local sensitivities of the chewing metrics to a sweep's parameters.
    Sensitivity(sweep::SensitivityArgs),
    /// Simulate an isometric experiment on one muscle and write the tension CSV.
    Isometric(isometric::Args),
    /// Draw the skeleton (SVG) and report what each muscle does to the cusps.
    Geometry(geometry::Args),
    /// Stimulate each muscle alone from rest (the seed's wire electrode) and
    /// report what the teeth do, beside the static table of `geometry`.
    Actions(actions::Args),
    /// Fit the muscle model to isometric gm1 tension traces and scale it to every muscle.
    FitGm1(fit::Args),
    /// From an observed cusp trajectory back to the unknown numbers of the
    /// pattern and the model: a posterior (SMC) or a best point (CMA-ES).
    Infer(infer::Args),
    /// A synthetic inference target from a run's trajectory: rows every
    /// interval, chosen cusp columns, seeded Gaussian noise.
    SyntheticTarget(infer::TargetArgs),
    /// Generate the synthetic gm1 isometric data set (fixtures/gm1).
    MakeFixtures(fixtures::Args),
    /// Scale the gm1 parameter set to every muscle by relative length and thickness.
    ScaleMuscles(scale::Args),
    /// The animated 3-D view of runs (view.html; side by side for several), and PNG/GIF pictures of it.
    View(view::Args),
    /// Run every test of the project, installing what the tests need where it can.
    Test(test::Args),
    /// Generated hostile inputs of every kind with a random (or given) seed,
    /// printed so that a failure can be reproduced; not part of `test`.
    Fuzz(test::FuzzArgs),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate(args) => simulate::run_cmd(&args),
        Command::Compare(args) => compare::run(&args),
        Command::Isometric(args) => isometric::run(&args),
        Command::Sweep(args) => sweep::run(&args),
        Command::Robustness(args) => robustness::run(&args),
        Command::Sensitivity(args) => sweep::run_sensitivity(&args),
        Command::Geometry(args) => geometry::run(&args),
        Command::Actions(args) => actions::run(&args),
        Command::ScaleMuscles(args) => scale::run(&args),
        Command::MakeFixtures(args) => fixtures::run(&args),
        Command::FitGm1(args) => fit::run(&args),
        Command::Infer(args) => infer::run(&args),
        Command::SyntheticTarget(args) => infer::synthesize(&args),
        Command::View(args) => view::run(&args),
        Command::Test(args) => test::run(&args),
        Command::Fuzz(args) => test::fuzz(&args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", message(&e));
            std::process::ExitCode::FAILURE
        }
    }
}

/// The error and its causes, each said once: a library error that already
/// contains its source's text is not followed by that text again.
fn message(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.contains(text.as_str()) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}
