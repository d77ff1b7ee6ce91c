//! The inference file: a sweep's keys for the runs (`pattern`, `duration`,
//! `[solver]`, `[[parameter]]` with paths, ranges and sources: the
//! unknowns and their priors), a `[target]` and a `[method]`.

use crate::{MillInferError, Target, TargetSpec};
use inference::cmaes::CmaesSettings;
use inference::smc::SmcSettings;
use inference::{Prior, Scale};
use mill_model::overrides::Overrides;
use mill_sweep::sweep::{self, BaseConfigs, SweepSpec};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// How the unknowns are inferred.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum MethodSpec {
    /// The posterior, by tempered SMC on the Gaussian likelihood.
    Smc(SmcSettings),
    /// The maximum-likelihood point, by CMA-ES with restarts.
    Cmaes(CmaesSettings),
}

impl MethodSpec {
    /// Most simulations it may run.
    pub fn budget(&self) -> u64 {
        match self {
            Self::Smc(s) => s.max_simulations,
            Self::Cmaes(c) => c.max_evaluations,
        }
    }
}

/// An inference file, parsed and checked against the configs it edits.
#[derive(Debug, Clone)]
pub struct InferSpec {
    /// The runs, as a sweep would make them: its parameters are the unknowns.
    pub runs: SweepSpec,
    /// The configs the runs edit.
    pub base: BaseConfigs,
    /// The unknowns' priors (the parameters' ranges and scales).
    pub priors: Vec<Prior>,
    /// The unknowns' values in the base configs.
    pub base_values: Vec<f64>,
    /// The observations.
    pub target: Target,
    /// The target's file, as named.
    pub target_file: String,
    /// The method.
    pub method: MethodSpec,
    /// A fingerprint of everything the result depends on (the runs, the
    /// unknowns, the method but for its budget, the target's text, the
    /// configs): a checkpoint resumes only the same.
    pub fingerprint: String,
}

/// Keys of a sweep file that mean nothing to an inference.
const NOT_HERE: [&str; 6] = ["design", "samples", "levels", "compare", "network", "claim"];

impl InferSpec {
    /// Reads and checks the inference file `path` (and the target file and
    /// configs it names; `set` applied to the configs), before any run:
    /// every rule broken is named with its file and key.
    pub fn load(path: &Path, set: &Overrides) -> Result<Self, MillInferError> {
        let name = path.display().to_string();
        let text = read(path)?;
        let mut table: toml::Table = toml::from_str(&text).map_err(|e| MillInferError::File {
            file: name.clone(),
            key: String::new(),
            rule: e.to_string(),
        })?;
        let file_err = |key: &str, rule: String| MillInferError::File {
            file: name.clone(),
            key: key.to_owned(),
            rule,
        };
        for k in NOT_HERE {
            if table.contains_key(k) {
                return Err(file_err(
                    k,
                    "is a sweep's key; an inference runs one pattern and draws its own points"
                        .into(),
                ));
            }
        }
        let take = |table: &mut toml::Table, key: &str| {
            table
                .remove(key)
                .ok_or_else(|| file_err(key, format!("the `[{key}]` table is missing")))
        };
        let target: TargetSpec = take(&mut table, "target")?
            .try_into()
            .map_err(|e: toml::de::Error| file_err("target", e.to_string()))?;
        let method: MethodSpec = take(&mut table, "method")?
            .try_into()
            .map_err(|e: toml::de::Error| file_err("method", e.to_string()))?;
        match &method {
            MethodSpec::Smc(s) => s.check(),
            MethodSpec::Cmaes(c) => c.check(),
        }
        .map_err(|e| file_err("method", e.to_string()))?;
        table.insert("design".into(), "lhs".into());
        table.insert("samples".into(), 1.into());
        let runs: SweepSpec = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| file_err("", e.to_string()))?;
        runs.validate(&name)?;
        if runs.pattern.is_none() {
            return Err(file_err(
                "pattern",
                "an inference needs the pattern its runs start from".into(),
            ));
        }
        for (i, p) in runs.parameters.iter().enumerate() {
            if p.values.is_some() || p.steps.is_some() {
                return Err(file_err(
                    &format!("parameter[{i}]"),
                    "an unknown has a prior range (`range`, `factor` or `shift`), not grid values"
                        .into(),
                ));
            }
            if p.source.as_deref().is_none_or(|s| s.trim().is_empty()) {
                return Err(file_err(
                    &format!("parameter[{i}].source"),
                    format!(
                        "say where the prior range of `{}` comes from (a citation, or \"assumed\" and why)",
                        p.path
                    ),
                ));
            }
        }
        let base = sweep::base_configs(&runs, path, set)?;
        let runs = runs.resolved(&name, &base)?;
        sweep::check_bounds(&name, &runs, &base)?;
        let base_values = sweep::base_values(&runs, &base)?;
        let priors = runs
            .parameters
            .iter()
            .map(|p| {
                let [lo, hi] = p.range.unwrap_or([f64::NAN; 2]);
                let scale = match p.scale() {
                    sweep::Scale::Log => Scale::Log,
                    sweep::Scale::Linear => Scale::Linear,
                };
                Prior::new(&p.path, lo, hi, scale).map_err(|e| file_err("parameter", e.to_string()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let target_path = path.parent().unwrap_or(Path::new(".")).join(&target.file);
        let target_name = target_path.display().to_string();
        let target_text = read(&target_path)?;
        let (_, cfg) = sweep::base_model(&runs, &base)?;
        let cusp_box = (cfg.limits.cusp_box_min, cfg.limits.cusp_box_max);
        let parsed = Target::parse(&target_name, &target_text, &target, runs.duration, cusp_box)?;
        // The budget is left out: raising it resumes a run that spent it.
        let mut unbudgeted = method.clone();
        match &mut unbudgeted {
            MethodSpec::Smc(s) => s.max_simulations = 0,
            MethodSpec::Cmaes(c) => c.max_evaluations = 0,
        }
        let json = |r: serde_json::Result<String>| r.unwrap_or_default();
        let fingerprint = mill_model::model::fnv1a(&[
            &json(serde_json::to_string(&runs)),
            &json(serde_json::to_string(&target)),
            &json(serde_json::to_string(&unbudgeted)),
            &target_text,
            &base.model.text,
            &base.geometry.text,
            &base.muscles.text,
            &base.input.source().text,
        ]);
        Ok(Self {
            runs,
            base,
            priors,
            base_values,
            target: parsed,
            target_file: target_name,
            method,
            fingerprint: format!("{fingerprint:016x}"),
        })
    }
}

fn read(path: &Path) -> Result<String, MillInferError> {
    mill_model::geometry::read_source(path)
        .map(|s| s.text)
        .map_err(MillInferError::from)
}
