//! `cargo xtask actions [--model FILE] [--train FREQ@START-STOP] [--out DIR]`:
//! the seed's wire-electrode experiment on the model: each muscle
//! stimulated alone from rest, the cusps' peak displacements, beside the
//! static table of `geometry` (docs/geometry.md).

use crate::output::atomic_dir;
use anyhow::Result;
use csv_table::{Field, write as write_csv};
use gastric_mill::actions::{COLUMNS, MuscleAction, against_static, muscle_actions};
use gastric_mill::ossicle_kin::analysis::role_checks;
use gastric_mill::overrides::Overrides;
use gastric_mill::stimulus::Stimulus;
use std::fmt::Write;
use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Model TOML [default: the shipped configs/model/default.toml].
    #[arg(long)]
    model: Option<PathBuf>,
    /// The train each muscle gets: FREQ@START-STOP (Hz, s).
    #[arg(long, default_value = "20@0-1")]
    train: String,
    /// Simulated time of each run, s [default: 2 s after the train ends].
    #[arg(long)]
    duration: Option<f64>,
    /// The figure's arrows are drawn this many times their size.
    #[arg(long, default_value_t = 4.0)]
    gain: f64,
    /// Output folder (actions.csv, actions.svg, report.txt).
    #[arg(long, default_value = "out/actions")]
    out: PathBuf,
    /// Change a value of the model, geometry or muscles: PATH=VALUE;
    /// repeatable.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<String>,
}

pub fn run(args: &Args) -> Result<()> {
    let mut inputs = Vec::new();
    if let Some(m) = &args.model {
        inputs.push(m.as_path());
    }
    let dir = atomic_dir(&args.out, run_folder::OutputKind::Actions, &inputs)?;
    let set = Overrides::parse(&args.set)?;
    set.check_heads("actions", &["model", "geometry", "muscles"])?;
    let (model, cfg) = gastric_mill::geometry::load_model(args.model.as_deref(), &set)?;
    let train = Stimulus::parse("--train", &args.train, None)?;
    train.check("--train", "train")?;
    let duration = args.duration.unwrap_or(train.end() + 2.0);
    if !(args.gain.is_finite() && args.gain > 0.0) {
        anyhow::bail!("--gain must be a positive number, not {}", args.gain);
    }
    gastric_mill::limits::Limits::default().check_duration(duration, "--duration")?;
    let show = std::io::stderr().is_terminal();
    let acts = muscle_actions(&model, &cfg, &train, duration, |done, total| {
        if show {
            eprint!("\ractions: run {done}/{total}");
            if done == total {
                eprintln!();
            }
        }
    })?;
    let stimulus = format!(
        "{} Hz from {} to {} s",
        train.frequency_hz, train.start, train.stop
    );
    let text = report(
        &acts,
        &role_checks(model.skeleton()),
        &stimulus,
        duration,
        &cfg,
    );
    print!("{text}");
    dir.write("report.txt", text.as_bytes())?;
    dir.write("actions.csv", table(&acts).as_bytes())?;
    let svg = gastric_mill::figures::muscle_actions(model.skeleton(), &acts, args.gain, &stimulus);
    dir.write("actions.svg", svg.as_bytes())?;
    let out = dir.commit()?;
    println!("wrote {}", out.display());
    Ok(())
}

/// The printed table: dynamic peaks, whether they realise the role, and
/// how they compare with the static unit pull.
fn report(
    acts: &[MuscleAction],
    unit: &[gastric_mill::ossicle_kin::analysis::RoleCheck],
    stimulus: &str,
    duration: f64,
    cfg: &gastric_mill::run_config::RunConfig,
) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Each muscle stimulated alone from rest, {stimulus} ({duration} s runs, {}): the cusps'\n\
         largest displacement from an unstimulated run (mm), when (s), and the static pull of\n\
         `cargo xtask geometry` compared (cos: of the angle between the two motions).",
        cfg.solver.integrator.name()
    );
    let _ = writeln!(
        s,
        "{:<6} {:<9} {:>9} {:>9} {:>6} {:>10} {:>10} {:>10} {:>6} {:>7} {:>6}",
        "muscle",
        "role",
        "medial y",
        "medial z",
        "t",
        "lateral x",
        "lateral y",
        "lateral z",
        "t",
        "as role",
        "cos"
    );
    let mut notes = Vec::new();
    for (a, u) in acts.iter().zip(unit) {
        let d = a.components();
        let static_pull = [
            u.medial.0,
            u.medial.1,
            u.lateral.0,
            u.lateral.1,
            u.lateral.2,
        ];
        let (cos, differ) = against_static(d, static_pull);
        let _ = writeln!(
            s,
            "{:<6} {:<9} {:>9.3} {:>9.3} {:>6.2} {:>10.3} {:>10.3} {:>10.3} {:>6.2} {:>7} {:>6.3}",
            a.muscle,
            a.role.name(),
            d[0],
            d[1],
            a.medial.time_s,
            d[2],
            d[3],
            d[4],
            a.lateral.time_s,
            if a.agrees() { "yes" } else { "NO" },
            cos
        );
        if let Some(div) = &a.divergence {
            notes.push(format!("{}: the run stopped early ({div})", a.muscle));
        }
        notes.extend(differ.into_iter().map(|d| format!("{}: {d}", a.muscle)));
    }
    let _ = writeln!(
        s,
        "(y backward, z up, x to the left: protraction = medial y < 0 and z < 0; closing = lateral x < 0)"
    );
    if !notes.is_empty() {
        let _ = writeln!(
            s,
            "\nWhere the dynamic action differs from the static pull (the other muscles', the\n\
             tissues' and the suspension's passive forces, and the pull changing as the ossicles move):"
        );
        for n in notes {
            let _ = writeln!(s, "  {n}");
        }
    }
    s
}

/// actions.csv: one row per muscle.
fn table(acts: &[MuscleAction]) -> String {
    let rows = acts.iter().map(|a| {
        let mut row: Vec<Field<'_>> = vec![
            Field::Text(a.muscle),
            Field::Text(a.role.name()),
            Field::Text(if a.agrees() { "true" } else { "false" }),
        ];
        row.extend(a.numbers().map(Field::Num));
        row
    });
    write_csv(&COLUMNS, rows)
}
