//! Parameter sets as read from TOML, validated into the model types.
//!
//! Units: mm, mN, s. Unknown keys are rejected.

use crate::{ConnectiveTissue, ExpSpring, ForceVelocity, HillMuscle, MuscleError};
use serde::{Deserialize, Serialize};

/// An exponential spring, eq. (3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpringParams {
    /// Rest (slack) length `l0`, mm.
    pub rest_length: f64,
    /// Force scale `k1`, mN.
    pub k1: f64,
    /// Exponential stiffness `k2`, dimensionless.
    pub k2: f64,
}

impl SpringParams {
    /// Validates into a spring; `prefix` names the TOML table in errors.
    pub fn build(&self, prefix: &str) -> Result<ExpSpring, MuscleError> {
        positive(&format!("{prefix}.rest_length"), self.rest_length)?;
        positive(&format!("{prefix}.k1"), self.k1)?;
        positive(&format!("{prefix}.k2"), self.k2)?;
        Ok(ExpSpring {
            rest_length: self.rest_length,
            k1: self.k1,
            k2: self.k2,
            gain: self.k2 / self.rest_length,
        })
    }

    /// Validates into a connective tissue (a passive spring, no CE).
    pub fn build_tissue(&self, prefix: &str) -> Result<ConnectiveTissue, MuscleError> {
        Ok(ConnectiveTissue {
            spring: self.build(prefix)?,
        })
    }
}

/// The shape constants of eq. (1); the seed's values by default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceVelocityParams {
    /// alpha of eq. (1) (seed: 0.25).
    pub alpha: f64,
    /// beta of eq. (1) (seed: 0.3).
    pub beta: f64,
}

impl Default for ForceVelocityParams {
    fn default() -> Self {
        Self {
            alpha: 0.25,
            beta: 0.3,
        }
    }
}

/// How the singular inverse of eq. (1) is regularised (see docs/model.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Regularisation {
    /// Floor on the isometric force used as the denominator of `f_c / f_0`,
    /// as a fraction of `f_max` (assumed: 0.02).
    pub f0_floor: f64,
    /// Lengthening speed, in units of `v0`, up to which eq. (1) is exact
    /// (assumed: 0.5); beyond it the inverse continues linearly.
    pub lengthening_limit: f64,
}

impl Default for Regularisation {
    fn default() -> Self {
        Self {
            f0_floor: 0.02,
            lengthening_limit: 0.5,
        }
    }
}

fn default_gamma() -> f64 {
    1.5
}

fn one() -> f64 {
    1.0
}

/// A Hill muscle's parameters (eqs. 1-3). Units: mm, mN, s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HillParams {
    /// Maximal isometric force at `l_c = l_c0` and `a = 1`, mN.
    pub f_max: f64,
    /// CE rest length `l_c0`, mm.
    pub l_c0: f64,
    /// Maximal shortening speed `v0`, mm/s.
    pub v0: f64,
    /// Width of the force-length curve, eq. (2) (seed: 1.5).
    #[serde(default = "default_gamma")]
    pub gamma: f64,
    /// CE length at the skeleton's rest as a fraction of `l_c0` (seed: 1,
    /// the CE at its optimum; slow crustacean muscle rests at 0.77-1.0 of
    /// it, Chapple 1983). The path length at rest is
    /// `rest_fraction * l_c0 + series.rest_length`.
    #[serde(default = "one")]
    pub rest_fraction: f64,
    /// Series elasticity, eq. (3).
    pub series: SpringParams,
    /// Parallel elasticity, eq. (3) in CE length.
    pub parallel: SpringParams,
    /// Shape of eq. (1).
    #[serde(default)]
    pub force_velocity: ForceVelocityParams,
    /// Regularisation of the inverse of eq. (1).
    #[serde(default)]
    pub regularisation: Regularisation,
}

impl HillParams {
    /// Validates into a muscle. Errors name the offending key.
    pub fn build(&self) -> Result<HillMuscle, MuscleError> {
        positive("f_max", self.f_max)?;
        positive("l_c0", self.l_c0)?;
        positive("v0", self.v0)?;
        if !(self.gamma.is_finite() && self.gamma > 1.0) {
            return Err(MuscleError::InvalidParameter {
                name: "gamma".into(),
                value: self.gamma,
                rule: "must be finite and > 1",
            });
        }
        if !(self.rest_fraction > 0.0 && self.rest_fraction < self.gamma) {
            return Err(MuscleError::InvalidParameter {
                name: "rest_fraction".into(),
                value: self.rest_fraction,
                rule: "must lie in (0, gamma): the CE must be able to pull at rest",
            });
        }
        let floor = self.regularisation.f0_floor;
        if !(floor > 0.0 && floor < 1.0) {
            return Err(MuscleError::InvalidParameter {
                name: "regularisation.f0_floor".into(),
                value: floor,
                rule: "must lie in (0, 1)",
            });
        }
        let fv = ForceVelocity::new(
            self.force_velocity.alpha,
            self.force_velocity.beta,
            self.regularisation.lengthening_limit,
        )?;
        Ok(HillMuscle {
            f_max: self.f_max,
            l_c0: self.l_c0,
            v0: self.v0,
            gamma: self.gamma,
            fv,
            se: self.series.build("series")?,
            pe: self.parallel.build("parallel")?,
            f0_floor: floor * self.f_max,
        })
    }
}

pub(crate) fn positive(name: &str, value: f64) -> Result<(), MuscleError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(MuscleError::InvalidParameter {
            name: name.to_owned(),
            value,
            rule: "must be finite and > 0",
        })
    }
}
