//! The fit file's schema ([`FitConfig`]) and its checks.

use super::*;

/// The fit settings (`configs/fit/gm1.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitConfig {
    /// The starting point of the free parameters (and, with `fixed_from =
    /// "start"`, the values of the fixed ones).
    pub start: ParamSet,
    /// Parameters fitted; the others are fixed at the values `fixed_from` says.
    pub free: Vec<Param>,
    /// Where the fixed parameters' values come from (default: the shipped set).
    #[serde(default)]
    pub fixed_from: FixedFrom,
    /// Number of starts: the first at `start`, the others scattered around it.
    pub starts: usize,
    /// Scatter of the other starts, in log units (uniform in +-).
    pub spread: f64,
    /// Seed of the scatter.
    pub seed: u64,
    /// RK4 step of the forward model, s.
    pub dt: f64,
    /// Most Levenberg-Marquardt iterations per start.
    pub max_iterations: usize,
}

impl FitConfig {
    /// Reads a fit config from its text (`file` names it): parsed, every
    /// starting value given in `[start.*]` a finite number (a `nan` given is
    /// refused as given, not taken for a missing start), then validated.
    pub fn parse(file: &str, text: &str) -> Result<Self, FitError> {
        let doc: toml::Table = parse_toml(file, text)?;
        if let Some(start) = doc.get("start") {
            non_finite(file, "start", start)?;
        }
        let cfg: Self = parse_toml(file, text)?;
        cfg.validate(file)?;
        Ok(cfg)
    }

    /// The first start: the free parameters at `start`, the fixed ones from
    /// where `fixed_from` says.
    pub fn base(&self) -> Result<ParamSet, FitError> {
        let mut base = match self.fixed_from {
            FixedFrom::Start => return Ok(self.start),
            FixedFrom::Shipped => ParamSet::shipped()?,
        };
        for p in &self.free {
            p.set(&mut base, p.get(&self.start));
        }
        // The PE rest length is tied to l_c0 (either one's).
        base.muscle.parallel.rest_length = base.muscle.l_c0;
        Ok(base)
    }

    /// Checks the settings; errors name `file` and the key.
    pub fn validate(&self, file: &str) -> Result<(), FitError> {
        if self.free.is_empty() {
            return Err(invalid(
                file,
                "free",
                "[]",
                "needs at least one parameter to fit (e.g. free = [\"f_max\", \"v0\"])",
            )
            .into());
        }
        for (i, p) in self.free.iter().enumerate() {
            if self.free[..i].contains(p) {
                return Err(
                    invalid(file, &format!("free[{i}]"), p.name(), "is listed twice").into(),
                );
            }
        }
        if self.starts == 0 || self.starts > 1000 {
            return Err(invalid(file, "starts", self.starts, "must lie in 1 ..= 1000").into());
        }
        if !(self.spread.is_finite() && self.spread >= 0.0 && self.spread <= 5.0) {
            return Err(invalid(
                file,
                "spread",
                self.spread,
                "must lie in [0, 5] (log units)",
            )
            .into());
        }
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 0.01) {
            return Err(invalid(file, "dt", self.dt, "must lie in (0, 0.01] s").into());
        }
        if self.max_iterations == 0 {
            return Err(invalid(file, "max_iterations", 0, "must be at least 1").into());
        }
        for p in &self.free {
            if !p.get(&self.start).is_finite() {
                let table = match p.name().split_once('.') {
                    Some((t @ ("activation" | "drive"), _)) => t,
                    _ => "muscle",
                };
                return Err(invalid(
                    file,
                    &format!("free ({})", p.name()),
                    p.name(),
                    &format!("is fitted, so [start.{table}] must give it a starting value"),
                )
                .into());
            }
        }
        self.start
            .muscle
            .build()
            .map_err(|source| ModelError::Muscle {
                file: format!("{file} [start.muscle]"),
                source,
            })?;
        Ok(())
    }
}

/// Refuses a non-finite number anywhere under `value` (at `path`).
pub(super) fn non_finite(file: &str, path: &str, value: &toml::Value) -> Result<(), FitError> {
    match value {
        toml::Value::Float(v) if !v.is_finite() => {
            Err(invalid(file, path, v, "must be a finite number (a starting value)").into())
        }
        toml::Value::Table(t) => t
            .iter()
            .try_for_each(|(k, v)| non_finite(file, &format!("{path}.{k}"), v)),
        toml::Value::Array(a) => a
            .iter()
            .enumerate()
            .try_for_each(|(i, v)| non_finite(file, &format!("{path}[{i}]"), v)),
        _ => Ok(()),
    }
}
