//! Loading the skeleton geometry (see `configs/model/geometry.toml`).

use crate::{ModelError, config::parse_toml};
use ossicle_kin::{GeometryConfig, Skeleton};

/// The shipped geometry, embedded so that it is available from any directory.
pub const SHIPPED_GEOMETRY: &str = include_str!("../../../configs/model/geometry.toml");

/// Parses and validates a geometry TOML; errors name `file`, the table and key.
pub fn load_geometry(file: &str, text: &str) -> Result<Skeleton, ModelError> {
    let cfg: GeometryConfig = parse_toml(file, text)?;
    Skeleton::new(&cfg).map_err(|source| ModelError::Geometry {
        file: file.to_owned(),
        source,
    })
}

/// The shipped geometry, validated.
pub fn shipped_geometry() -> Result<Skeleton, ModelError> {
    load_geometry("configs/model/geometry.toml", SHIPPED_GEOMETRY)
}
