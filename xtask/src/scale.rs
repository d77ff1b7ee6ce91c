//! `cargo xtask scale-muscles [--gm1 F] [--table F] [--geometry F] [--out F]`:
//! scales the gm1 set to every muscle (seed, section 2).

use crate::output::{read_text, write_atomic};
use anyhow::Result;
use gastric_mill::config::parse_toml;
use gastric_mill::geometry::load_geometry;
use gastric_mill::model::scaled_muscles;
use gastric_mill::muscle_hill::HillParams;
use gastric_mill::scaling::{ScaleEntry, render_muscles_toml};
use std::collections::BTreeMap;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The gm1 parameter set.
    #[arg(long, default_value = "configs/model/gm1.toml")]
    gm1: PathBuf,
    /// Relative thickness per muscle.
    #[arg(long, default_value = "configs/model/scaling.toml")]
    table: PathBuf,
    /// Geometry (gives each muscle's rest length).
    #[arg(long, default_value = "configs/model/geometry.toml")]
    geometry: PathBuf,
    /// Output file.
    #[arg(long, default_value = "configs/model/muscles.toml")]
    out: PathBuf,
}

pub fn run(args: &Args) -> Result<()> {
    let gm1_file = args.gm1.display().to_string();
    let gm1: HillParams = parse_toml(&gm1_file, &read_text(&args.gm1)?)?;
    // A set that is not a valid muscle (f_max < 0, ...) must not be scaled
    // into a muscles file.
    gm1.build()
        .map_err(|source| gastric_mill::ModelError::Muscle {
            file: gm1_file.clone(),
            source,
        })?;
    let table_file = args.table.display().to_string();
    let table: BTreeMap<String, ScaleEntry> = parse_toml(&table_file, &read_text(&args.table)?)?;
    let skel = load_geometry(
        &args.geometry.display().to_string(),
        &read_text(&args.geometry)?,
    )?;
    let muscles = scaled_muscles(&skel, &gm1, &table, &table_file)?;
    let text = render_muscles_toml(&muscles, &gm1_file)?;
    write_atomic(&args.out, text.as_bytes())?;
    println!("wrote {}", args.out.display());
    println!(
        "{:<6} {:>9} {:>9} {:>9} {:>9}",
        "muscle", "f_max mN", "l_c0 mm", "l_s0 mm", "v0 mm/s"
    );
    for (name, p) in &muscles {
        println!(
            "{name:<6} {:>9.2} {:>9.3} {:>9.3} {:>9.2}",
            p.f_max, p.l_c0, p.series.rest_length, p.v0
        );
    }
    Ok(())
}
