//! `cargo xtask <command>`: the project's command-line tasks. This binary only
//! parses arguments, reads files, calls the libraries and writes results.

mod geometry;
mod isometric;
mod output;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "cargo xtask", about = "gastric-mill tasks", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate an isometric experiment on one muscle and write the tension CSV.
    Isometric(isometric::Args),
    /// Draw the skeleton (SVG) and report what each muscle does to the cusps.
    Geometry(geometry::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Isometric(args) => isometric::run(&args),
        Command::Geometry(args) => geometry::run(&args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
