//! The inference file: a sweep's keys for the runs (`pattern`, `duration`,
//! `[solver]`, `[[parameter]]` with paths, ranges and sources: the
//! unknowns and their priors), a `[target]` and a `[method]`.

use crate::{Chewing, MillInferError, Target, TargetSpec, Trajectory};
use inference::abc::AbcSettings;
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
    /// The set compatible with a chewing target, by ABC-SMC.
    Abc(AbcSettings),
    /// The best point, by CMA-ES with restarts: the maximum-likelihood one
    /// for a trajectory, the one nearest a chewing target.
    Cmaes(CmaesSettings),
}

impl MethodSpec {
    /// Most simulations it may run.
    pub fn budget(&self) -> u64 {
        match self {
            Self::Smc(s) => s.max_simulations,
            Self::Abc(a) => a.max_simulations,
            Self::Cmaes(c) => c.max_evaluations,
        }
    }

    /// What its progress number is.
    pub fn progress_label(&self) -> &'static str {
        match self {
            Self::Smc(_) => "temperature (1: the posterior)",
            Self::Abc(_) => "tolerance (1: within the target's)",
            Self::Cmaes(_) => "best cost",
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
    /// The unknowns' priors (the parameters' ranges and scales), then a
    /// track's camera unknowns (nuisance: they do not enter the runs).
    pub priors: Vec<Prior>,
    /// The unknowns' values in the base configs (NaN for the camera's).
    pub base_values: Vec<f64>,
    /// The observations.
    pub target: Target,
    /// The target's file, as named (the inference file for a chewing target).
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
        let target = TargetSpec::from_value(take(&mut table, "target")?)
            .map_err(|e| file_err("target", e.to_string()))?;
        let method: MethodSpec = take(&mut table, "method")?
            .try_into()
            .map_err(|e: toml::de::Error| file_err("method", e.to_string()))?;
        match &method {
            MethodSpec::Smc(s) => s.check(),
            MethodSpec::Abc(a) => a.check(),
            MethodSpec::Cmaes(c) => c.check(),
        }
        .map_err(|e| file_err("method", e.to_string()))?;
        match (&target, &method) {
            (TargetSpec::Trajectory(_) | TargetSpec::Track(_), MethodSpec::Abc(_)) => {
                return Err(file_err(
                    "method.kind",
                    "a trajectory with a stated noise has a likelihood: use \"smc\" (ABC is for chewing targets)".into(),
                ));
            }
            (TargetSpec::Chewing(_), MethodSpec::Smc(_)) => {
                return Err(file_err(
                    "method.kind",
                    "a chewing target (class, metrics within tolerances) has no likelihood: use \"abc\"".into(),
                ));
            }
            _ => {}
        }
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
            if matches!(target, TargetSpec::Chewing(_)) && p.path.starts_with("model.analysis.") {
                return Err(file_err(
                    &format!("parameter[{i}].path"),
                    format!(
                        "`{}`: the analysis's thresholds define a chewing target's classes; they cannot be unknowns",
                        p.path
                    ),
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
        let mut base_values = sweep::base_values(&runs, &base)?;
        let mut priors = runs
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
        let (model, cfg) = sweep::base_model(&runs, &base)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let (parsed, target_name, target_text) = match &target {
            TargetSpec::Trajectory(t) => {
                let target_path = dir.join(&t.file);
                let target_name = target_path.display().to_string();
                let target_text = read(&target_path)?;
                let cusp_box = (cfg.limits.cusp_box_min, cfg.limits.cusp_box_max);
                let parsed =
                    Trajectory::parse(&target_name, &target_text, t, runs.duration, cusp_box)?;
                (Target::Trajectory(parsed), target_name, target_text)
            }
            TargetSpec::Track(t) => {
                let target_path = dir.join(&t.file);
                let target_name = target_path.display().to_string();
                let target_text = read(&target_path)?;
                let skeleton = model.skeleton();
                let rest = skeleton.cusps(skeleton.rest());
                let rest = [
                    rest.medial.y,
                    rest.medial.z,
                    rest.left.x,
                    rest.left.y,
                    rest.left.z,
                ];
                let parsed = Trajectory::parse_track(
                    &target_name,
                    &target_text,
                    t,
                    &name,
                    runs.duration,
                    &rest,
                )?;
                // The camera's unknowns follow the model's; no base value.
                if let Some(cam) = &parsed.camera {
                    priors.extend(cam.priors.iter().cloned());
                    base_values.extend([f64::NAN; 3]);
                }
                (Target::Trajectory(parsed), target_name, target_text)
            }
            TargetSpec::Chewing(c) => (
                Target::Chewing(Chewing::parse(&name, c, cfg.analysis)?),
                name.clone(),
                String::new(),
            ),
        };
        // The budget is left out: raising it resumes a run that spent it.
        let mut unbudgeted = method.clone();
        match &mut unbudgeted {
            MethodSpec::Smc(s) => s.max_simulations = 0,
            MethodSpec::Abc(a) => a.max_simulations = 0,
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

impl InferSpec {
    /// A point's values split into the model's unknowns (the runs') and
    /// the nuisance ones (a track's camera).
    pub fn split<'a>(&self, values: &'a [f64]) -> (&'a [f64], &'a [f64]) {
        values.split_at(self.runs.parameters.len().min(values.len()))
    }
}
