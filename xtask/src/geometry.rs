//! `cargo xtask geometry [--geometry FILE] [--theta V,V,...] [--out FILE]`:
//! draws the skeleton and prints what each path does to the cusps.

use crate::output::{read_text, write_atomic};
use anyhow::{Result, bail};
use gastric_mill::geometry::{SHIPPED_GEOMETRY, load_geometry};
use gastric_mill::ossicle_kin::{Config, DOF, analysis, draw, math::idx};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Geometry TOML [default: the shipped configs/model/geometry.toml].
    #[arg(long)]
    geometry: Option<PathBuf>,
    /// Configuration Theta (10 comma-separated values: y0, z0 in mm, then
    /// theta1, theta2, theta3, theta4, phi4, psi4, theta5, phi5 in rad)
    /// [default: the rest configuration].
    #[arg(long, allow_hyphen_values = true)]
    theta: Option<String>,
    /// Output SVG [default: out/geometry.svg].
    #[arg(long, default_value = "out/geometry.svg")]
    out: PathBuf,
    /// Change a value of the geometry: PATH=VALUE, e.g.
    /// geometry.suspension.translation=150; repeatable.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<String>,
}

/// `--theta`: ten numbers separated by commas and/or spaces, in the order of
/// [`idx::NAMES`].
fn parse_theta(text: &str) -> Result<Config> {
    let parts: Vec<&str> = text
        .split(|c: char| c == ',' || c.is_whitespace())
        .filter(|p| !p.is_empty())
        .collect();
    if parts.len() != DOF {
        bail!(
            "--theta needs {DOF} values ({}), {} given in `{text}`",
            idx::NAMES.join(", "),
            parts.len()
        );
    }
    let mut v = [0.0; DOF];
    for (k, p) in parts.iter().enumerate() {
        v[k] = match p.parse::<f64>() {
            Ok(x) if x.is_finite() => x,
            _ => bail!("--theta: {} = `{p}` is not a finite number", idx::NAMES[k]),
        };
    }
    Ok(Config::from_column_slice(&v))
}

pub fn run(args: &Args) -> Result<()> {
    let (file, text) = match &args.geometry {
        Some(p) => (p.display().to_string(), read_text(p)?),
        None => (
            "configs/model/geometry.toml (shipped)".to_owned(),
            SHIPPED_GEOMETRY.to_owned(),
        ),
    };
    let set = gastric_mill::overrides::Overrides::parse(&args.set)?;
    set.check_heads("geometry", &["geometry"])?;
    let src = set.apply(
        "geometry",
        &gastric_mill::model::Source { name: file, text },
    )?;
    let skel = load_geometry(&src.name, &src.text)?;
    let q = match &args.theta {
        None => *skel.rest(),
        Some(text) => parse_theta(text)?,
    };
    let title = if args.theta.is_some() {
        let parts: Vec<String> = idx::NAMES
            .iter()
            .zip(q.iter())
            .map(|(n, v)| format!("{n}={v}"))
            .collect();
        format!("gastric mill skeleton at {}", parts.join(" "))
    } else {
        "gastric mill skeleton at rest (Theta_rest)".to_owned()
    };
    write_atomic(&args.out, draw::svg(&skel, &q, &title).as_bytes())?;
    println!("wrote {}", args.out.display());
    println!();
    println!("Cusp velocity when one path alone pulls with 1 mN at Theta_rest (mm/s per mN):");
    println!(
        "{:<6} {:<9} {:>10} {:>10} {:>10} {:>10} {:>10}  as intended",
        "path", "role", "medial y", "medial z", "lateral x", "lateral y", "lateral z"
    );
    for r in analysis::role_checks(&skel) {
        println!(
            "{:<6} {:<9} {:>10.4} {:>10.4} {:>10.4} {:>10.4} {:>10.4}  {}",
            r.name,
            r.role.name(),
            r.medial.0,
            r.medial.1,
            r.lateral.0,
            r.lateral.1,
            r.lateral.2,
            if r.agrees { "yes" } else { "NO" }
        );
    }
    println!(
        "(y backward, z up, x to the left: protraction = medial y < 0 and z < 0; closing = lateral x < 0)"
    );
    Ok(())
}
