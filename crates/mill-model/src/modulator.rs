//! Modulators acting on the muscles (`configs/modulators/*.toml`): a
//! neuromodulator changes the motor pattern (or the network) and, beyond the
//! seed, the muscles' neuromuscular transform (Jorge-Rivera et al. 1998). A
//! preset names the pattern it evokes and scales each muscle's transform by
//! an [`activation::Modulation`].

use crate::ModelError;
use crate::config::parse_toml;
use crate::model::{MUSCLES, MillModel, N_MUSCLES, Source};
use activation::Modulation;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The shipped modulator presets: (name, text).
pub const SHIPPED_MODULATORS: [(&str, &str); 2] = [
    (
        "proctolin",
        include_str!("../../../configs/modulators/proctolin.toml"),
    ),
    (
        "dopamine",
        include_str!("../../../configs/modulators/dopamine.toml"),
    ),
];

/// A modulator preset as read from TOML.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModulatorConfig {
    /// Name (run folders say it).
    pub name: String,
    /// Where the numbers come from.
    pub note: String,
    /// The motor pattern it evokes (a preset or pattern file), if any.
    #[serde(default)]
    pub pattern: Option<String>,
    /// Per muscle (or `all`): its action on the transform.
    pub muscles: BTreeMap<String, Modulation>,
}

/// A validated modulator preset.
#[derive(Debug, Clone, PartialEq)]
pub struct Modulator {
    /// The preset.
    pub config: ModulatorConfig,
    /// The file it came from.
    pub file: String,
    /// Its action on each muscle, in [`MUSCLES`] order.
    pub action: [Modulation; N_MUSCLES],
}

impl Modulator {
    /// Parses and validates a preset; errors name `src`'s file and the key.
    pub fn load(src: &Source) -> Result<Self, ModelError> {
        let config: ModulatorConfig = parse_toml(&src.name, &src.text)?;
        crate::config::check_name(&src.name, "name", &config.name)?;
        for (key, m) in &config.muscles {
            crate::model::MODULATOR_TARGET_NAMES
                .check_keys(&src.name, [key], |k| format!("muscles.{k}"))?;
            m.validate(&format!("muscles.{key}"))
                .map_err(|source| ModelError::Activation {
                    file: src.name.clone(),
                    source,
                })?;
        }
        let all = config.muscles.get("all").copied().unwrap_or_default();
        let action =
            std::array::from_fn(|i| config.muscles.get(MUSCLES[i]).copied().unwrap_or(all));
        Ok(Self {
            config,
            file: src.name.clone(),
            action,
        })
    }

    /// A shipped preset by name, or a preset file by path (read by `read`).
    pub fn resolve(
        spec: &str,
        read: impl Fn(&str) -> Result<String, ModelError>,
    ) -> Result<Self, ModelError> {
        let src = match SHIPPED_MODULATORS.iter().find(|(n, _)| *n == spec) {
            Some((n, t)) if !std::path::Path::new(spec).exists() => Source {
                name: format!("configs/modulators/{n}.toml (shipped)"),
                text: (*t).to_owned(),
            },
            _ => Source {
                name: spec.to_owned(),
                text: read(spec)?,
            },
        };
        Self::load(&src)
    }

    /// `model` with this modulator acting on its muscles.
    pub fn apply(&self, model: &MillModel) -> Result<MillModel, ModelError> {
        model.modulated(&self.file, &self.action)
    }
}
