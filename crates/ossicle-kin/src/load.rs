//! External loads `T_e` of eqs. (6) and (8): zero by default.

use crate::error::invalid;
use crate::math::{Config, DOF};
use crate::{KinError, Skeleton};
use serde::{Deserialize, Serialize};

/// An external load as written in the model config (`[load]`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum LoadConfig {
    /// No load: `T_e = 0`.
    #[default]
    None,
    /// A constant generalised force (mN for y0, z0; mN mm for the angles).
    Constant {
        /// `T_e` in eq. (5) order.
        force: [f64; DOF],
    },
    /// A piece of food held between the medial and each lateral cusp: an
    /// elastic ball of the given diameter that pushes the cusps apart when
    /// their gap is smaller, `U = k (d - gap)^2 / 2` per side for `gap < d`.
    Food {
        /// Diameter `d`, mm.
        diameter: f64,
        /// Stiffness `k`, mN/mm.
        stiffness: f64,
    },
}

/// A validated external load.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExternalLoad(LoadConfig);

impl ExternalLoad {
    /// Validates a load config.
    pub fn new(cfg: LoadConfig) -> Result<Self, KinError> {
        match cfg {
            LoadConfig::None => {}
            LoadConfig::Constant { force } => {
                if let Some(i) = force.iter().position(|f| !f.is_finite()) {
                    return Err(invalid(format!("load.force[{i}]"), "must be finite"));
                }
            }
            LoadConfig::Food {
                diameter,
                stiffness,
            } => {
                crate::geometry::positive("load.diameter", diameter)?;
                crate::geometry::positive("load.stiffness", stiffness)?;
            }
        }
        Ok(Self(cfg))
    }

    /// No load.
    pub fn none() -> Self {
        Self(LoadConfig::None)
    }

    /// The config it came from.
    pub fn config(&self) -> LoadConfig {
        self.0
    }

    /// `T_e(Theta)`: the gradient of the load's potential (both sides), so that
    /// the flow `-eps (T_m + T_e)` of eq. (8) moves against it.
    pub fn generalized_force(&self, skel: &Skeleton, q: &Config) -> Config {
        match self.0 {
            LoadConfig::None => Config::zeros(),
            LoadConfig::Constant { force } => Config::from_column_slice(&force),
            LoadConfig::Food {
                diameter,
                stiffness,
            } => {
                let (gap, grad) = skel.cusp_gap(q);
                let squeeze = diameter - gap;
                if squeeze <= 0.0 {
                    Config::zeros()
                } else {
                    // d/dq [2 * k (d - gap)^2 / 2] = -2 k (d - gap) dgap/dq
                    Config::from_fn(|i, _| -2.0 * stiffness * squeeze * grad[i])
                }
            }
        }
    }

    /// `d T_e / d Theta` without the curvature of the gap (Gauss-Newton), for
    /// linearly implicit integrators: `2 k grad(gap) grad(gap)^T` while food is
    /// squeezed, zero otherwise.
    pub fn stiffness(&self, skel: &Skeleton, q: &Config) -> nalgebra::SMatrix<f64, DOF, DOF> {
        match self.0 {
            LoadConfig::Food {
                diameter,
                stiffness,
            } => {
                let (gap, grad) = skel.cusp_gap(q);
                if diameter - gap <= 0.0 {
                    nalgebra::SMatrix::zeros()
                } else {
                    let g = Config::from_column_slice(&grad);
                    g * g.transpose() * (2.0 * stiffness)
                }
            }
            _ => nalgebra::SMatrix::zeros(),
        }
    }

    /// The load's potential energy, mN mm (zero for a constant force).
    pub fn energy(&self, skel: &Skeleton, q: &Config) -> f64 {
        match self.0 {
            LoadConfig::Food {
                diameter,
                stiffness,
            } => {
                let squeeze = (diameter - skel.cusp_gap(q).0).max(0.0);
                stiffness * squeeze * squeeze
            }
            _ => 0.0,
        }
    }
}
