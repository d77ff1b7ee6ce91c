//! Priors: each unknown uniform on a bounded range, in its own units or in
//! their logarithm. The methods work on the unit cube, where every such
//! prior is the uniform density; [`Prior::value`] maps back.

use crate::InferError;
use serde::{Deserialize, Serialize};

/// How a prior spreads its mass over its range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    /// Uniform in the value.
    #[default]
    Linear,
    /// Uniform in the logarithm of the value (for factors and rates, whose
    /// range spans orders of magnitude); the range must be positive.
    Log,
}

/// One unknown's prior: uniform on `[lower, upper]` on its [`Scale`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Prior {
    /// What it is called in messages and outputs.
    pub name: String,
    /// Lower end of the range.
    pub lower: f64,
    /// Upper end of the range.
    pub upper: f64,
    /// Linear or logarithmic.
    pub scale: Scale,
}

impl Prior {
    /// A prior, checked ([`Prior::check`]).
    pub fn new(name: &str, lower: f64, upper: f64, scale: Scale) -> Result<Self, InferError> {
        let p = Self {
            name: name.to_owned(),
            lower,
            upper,
            scale,
        };
        p.check()?;
        Ok(p)
    }

    /// Refuses a range that is not finite, has no width, or (log scale)
    /// is not positive.
    pub fn check(&self) -> Result<(), InferError> {
        let bad = |rule: &str| InferError::Prior {
            name: self.name.clone(),
            lower: self.lower,
            upper: self.upper,
            rule: rule.to_owned(),
        };
        if !(self.lower.is_finite() && self.upper.is_finite()) {
            return Err(bad("the range must be finite"));
        }
        if !(self.lower < self.upper) {
            return Err(bad(
                "the range must have lower < upper (a width above zero)",
            ));
        }
        if self.scale == Scale::Log && !(self.lower > 0.0) {
            return Err(bad("a log-scale range must be positive"));
        }
        Ok(())
    }

    /// The value at unit coordinate `u` in `[0, 1]`.
    pub fn value(&self, u: f64) -> f64 {
        match self.scale {
            Scale::Linear => self.lower + u * (self.upper - self.lower),
            Scale::Log => (self.lower.ln() + u * (self.upper.ln() - self.lower.ln())).exp(),
        }
    }

    /// The unit coordinate of `x` (the inverse of [`Prior::value`]; outside
    /// `[0, 1]` when `x` is outside the range).
    pub fn unit(&self, x: f64) -> f64 {
        match self.scale {
            Scale::Linear => (x - self.lower) / (self.upper - self.lower),
            Scale::Log => (x.ln() - self.lower.ln()) / (self.upper.ln() - self.lower.ln()),
        }
    }

    /// The prior's width on its own scale (`upper - lower`, or the log of
    /// their ratio): what a posterior interval is compared with, so that
    /// "the data decide it" reads the same on both scales.
    pub fn width(&self) -> f64 {
        match self.scale {
            Scale::Linear => self.upper - self.lower,
            Scale::Log => (self.upper / self.lower).ln(),
        }
    }
}

/// The values of unit coordinates `u` under `priors`.
pub fn values(priors: &[Prior], u: &[f64]) -> Vec<f64> {
    priors.iter().zip(u).map(|(p, &u)| p.value(u)).collect()
}

/// Checks every prior and that their names are distinct; at least one.
pub fn check_all(priors: &[Prior]) -> Result<(), InferError> {
    if priors.is_empty() {
        return Err(InferError::settings(
            "priors",
            0,
            "at least one unknown is needed",
        ));
    }
    for (i, p) in priors.iter().enumerate() {
        p.check()?;
        if priors[..i].iter().any(|q| q.name == p.name) {
            return Err(InferError::settings(
                "priors",
                &p.name,
                "each unknown may be named once",
            ));
        }
    }
    Ok(())
}
