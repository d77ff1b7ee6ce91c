//! Loading the skeleton geometry (see `configs/model/geometry.toml`), and the
//! shipped model and patterns, embedded so that they work from any directory.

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

/// The shipped model files, embedded: (name relative to configs/model/, text).
pub const SHIPPED_MODEL_FILES: [(&str, &str); 5] = [
    (
        "default.toml",
        include_str!("../../../configs/model/default.toml"),
    ),
    ("geometry.toml", SHIPPED_GEOMETRY),
    (
        "muscles.toml",
        include_str!("../../../configs/model/muscles.toml"),
    ),
    ("gm1.toml", include_str!("../../../configs/model/gm1.toml")),
    (
        "scaling.toml",
        include_str!("../../../configs/model/scaling.toml"),
    ),
];

/// A shipped model file by name.
pub fn shipped_file(name: &str) -> Result<crate::model::Source, ModelError> {
    SHIPPED_MODEL_FILES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(n, t)| crate::model::Source {
            name: format!("configs/model/{n} (shipped)"),
            text: (*t).to_owned(),
        })
        .ok_or_else(|| {
            crate::config::invalid(
                "configs/model/default.toml (shipped)",
                name,
                name,
                "no such shipped file",
            )
        })
}

/// The shipped model, validated, and the settings its runs take from its file.
pub fn shipped_model() -> Result<(crate::model::MillModel, crate::run_config::RunConfig), ModelError>
{
    crate::model::MillModel::load(&shipped_file("default.toml")?, |_, name| shipped_file(name))
}

/// A config, pattern or trace file's text as a [`crate::model::Source`]
/// named by its path, read bounded ([`crate::limits::read_bounded`], at
/// most [`crate::limits::MAX_TEXT_BYTES`]); an error names the file and why
/// it cannot be read.
pub fn read_source(path: &std::path::Path) -> Result<crate::model::Source, ModelError> {
    crate::limits::read_bounded(
        path,
        crate::limits::MAX_TEXT_BYTES,
        "a config or trace file is never that large: is it the right file?",
    )
}

/// The model of the file `path` (its geometry and muscles files relative to
/// it), or the shipped model when `None`, with `set` applied to the model,
/// geometry and muscles files.
pub fn load_model(
    path: Option<&std::path::Path>,
    set: &crate::overrides::Overrides,
) -> Result<(crate::model::MillModel, crate::run_config::RunConfig), ModelError> {
    use crate::model::MillModel;
    match path {
        None => MillModel::load(
            &set.apply("model", &shipped_file("default.toml")?)?,
            |key, name| set.apply(key, &shipped_file(name)?),
        ),
        Some(path) => {
            let dir = path
                .parent()
                .map(std::path::Path::to_path_buf)
                .unwrap_or_default();
            let src = set.apply("model", &read_source(path)?)?;
            MillModel::load(&src, |key, rel| {
                let p = dir.join(rel);
                let file = read_source(&p).map_err(|_| ModelError::Invalid {
                    file: src.name.clone(),
                    key: key.into(),
                    value: rel.into(),
                    rule: format!("cannot read {}", p.display()),
                })?;
                set.apply(key, &file)
            })
        }
    }
}

/// The shipped geometry, validated.
pub fn shipped_geometry() -> Result<Skeleton, ModelError> {
    load_geometry("configs/model/geometry.toml", SHIPPED_GEOMETRY)
}

/// The shipped rhythm presets: (name, text).
pub const SHIPPED_PATTERNS: [(&str, &str); 2] = [
    (
        "spontaneous",
        include_str!("../../../configs/patterns/spontaneous.toml"),
    ),
    (
        "proctolin",
        include_str!("../../../configs/patterns/proctolin.toml"),
    ),
];

/// A shipped pattern by preset name.
pub fn shipped_pattern(name: &str) -> Option<crate::model::Source> {
    SHIPPED_PATTERNS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(n, t)| crate::model::Source {
            name: format!("configs/patterns/{n}.toml (shipped)"),
            text: (*t).to_owned(),
        })
}

/// The shipped network of the gastric circuit (`configs/network/gastric.toml`), embedded.
pub const SHIPPED_NETWORK: &str = include_str!("../../../configs/network/gastric.toml");

/// The shipped network file.
pub fn shipped_network_file() -> crate::model::Source {
    crate::model::Source {
        name: "configs/network/gastric.toml (shipped)".into(),
        text: SHIPPED_NETWORK.to_owned(),
    }
}
