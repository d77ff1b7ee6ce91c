//! The parameters a fit may free, their bounds, and a full parameter set.

use super::*;

/// A fitted (or fixed) parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Param {
    /// `f_max`, mN.
    #[serde(rename = "f_max")]
    FMax,
    /// `l_c0`, mm (the PE rest length is tied to it).
    #[serde(rename = "l_c0")]
    LC0,
    /// `v0`, mm/s.
    #[serde(rename = "v0")]
    V0,
    /// `series.rest_length`, mm.
    #[serde(rename = "series.rest_length")]
    LS0,
    /// `series.k1`, mN.
    #[serde(rename = "series.k1")]
    SeriesK1,
    /// `series.k2`.
    #[serde(rename = "series.k2")]
    SeriesK2,
    /// `parallel.k1`, mN.
    #[serde(rename = "parallel.k1")]
    ParallelK1,
    /// `parallel.k2`.
    #[serde(rename = "parallel.k2")]
    ParallelK2,
    /// `tau_a`, s.
    #[serde(rename = "activation.tau_a")]
    TauA,
    /// `tau_e`, s.
    #[serde(rename = "activation.tau_e")]
    TauE,
    /// `f_ref_hz`, Hz: a convention, confounded with `f_max` (only `f_max / f_ref^2`
    /// enters); kept in the identifiability analysis to show it.
    #[serde(rename = "drive.f_ref_hz")]
    FRef,
    /// The exponent `p` of the drive `n^p`.
    #[serde(rename = "activation.facilitation")]
    Exponent,
    /// `k_f`: gain of the facilitation state.
    #[serde(rename = "activation.facilitation_state.gain")]
    FacGain,
    /// `tau_f`, s.
    #[serde(rename = "activation.facilitation_state.tau")]
    FacTau,
    /// `k_x`: gain of the augmentation state.
    #[serde(rename = "activation.augmentation.gain")]
    AugGain,
    /// `tau_x`, s.
    #[serde(rename = "activation.augmentation.tau")]
    AugTau,
}

impl Param {
    /// Every parameter.
    pub const ALL: [Param; 11] = [
        Param::FMax,
        Param::LC0,
        Param::V0,
        Param::LS0,
        Param::SeriesK1,
        Param::SeriesK2,
        Param::ParallelK1,
        Param::ParallelK2,
        Param::TauA,
        Param::TauE,
        Param::FRef,
    ];

    /// The parameters of the transform beyond eq. (4): fitted when listed
    /// in `free` (the start must have their table), else left as they are.
    pub const TRANSFORM: [Param; 5] = [
        Param::Exponent,
        Param::FacGain,
        Param::FacTau,
        Param::AugGain,
        Param::AugTau,
    ];

    /// Name as in the parameter files.
    pub fn name(self) -> &'static str {
        match self {
            Param::FMax => "f_max",
            Param::LC0 => "l_c0",
            Param::V0 => "v0",
            Param::LS0 => "series.rest_length",
            Param::SeriesK1 => "series.k1",
            Param::SeriesK2 => "series.k2",
            Param::ParallelK1 => "parallel.k1",
            Param::ParallelK2 => "parallel.k2",
            Param::TauA => "activation.tau_a",
            Param::TauE => "activation.tau_e",
            Param::FRef => "drive.f_ref_hz",
            Param::Exponent => "activation.facilitation",
            Param::FacGain => "activation.facilitation_state.gain",
            Param::FacTau => "activation.facilitation_state.tau",
            Param::AugGain => "activation.augmentation.gain",
            Param::AugTau => "activation.augmentation.tau",
        }
    }

    /// Its value in a parameter set.
    pub fn get(self, s: &ParamSet) -> f64 {
        match self {
            Param::FMax => s.muscle.f_max,
            Param::LC0 => s.muscle.l_c0,
            Param::V0 => s.muscle.v0,
            Param::LS0 => s.muscle.series.rest_length,
            Param::SeriesK1 => s.muscle.series.k1,
            Param::SeriesK2 => s.muscle.series.k2,
            Param::ParallelK1 => s.muscle.parallel.k1,
            Param::ParallelK2 => s.muscle.parallel.k2,
            Param::TauA => s.activation.tau_a,
            Param::TauE => s.activation.tau_e,
            Param::FRef => s.drive.f_ref_hz,
            Param::Exponent => s.activation.facilitation,
            // NaN when the set has no such state: not a number one can fit.
            Param::FacGain => s.activation.facilitation_state.map_or(f64::NAN, |f| f.gain),
            Param::FacTau => s.activation.facilitation_state.map_or(f64::NAN, |f| f.tau),
            Param::AugGain => s.activation.augmentation.map_or(f64::NAN, |a| a.gain),
            Param::AugTau => s.activation.augmentation.map_or(f64::NAN, |a| a.tau),
        }
    }

    /// Physiological bounds `(lower, upper)` the fit keeps to (in model units):
    /// wide, but they keep the forward model inside RK4's stability region.
    pub fn bounds(self) -> (f64, f64) {
        match self {
            Param::FMax => (1.0, 1e5),
            Param::LC0 => (0.5, 100.0),
            Param::V0 => (0.1, 1000.0),
            Param::LS0 => (0.05, 50.0),
            Param::SeriesK1 | Param::ParallelK1 => (1e-3, 1e4),
            Param::SeriesK2 | Param::ParallelK2 => (0.5, 60.0),
            Param::TauA => (0.01, 10.0),
            Param::TauE => (0.005, 10.0),
            Param::FRef => (0.1, 1000.0),
            Param::Exponent => (0.2, 5.0),
            Param::FacGain | Param::AugGain => (1e-4, 100.0),
            Param::FacTau | Param::AugTau => (0.01, 100.0),
        }
    }

    /// Sets it (the PE rest length follows `l_c0`).
    pub fn set(self, s: &mut ParamSet, v: f64) {
        match self {
            Param::FMax => s.muscle.f_max = v,
            Param::LC0 => {
                s.muscle.l_c0 = v;
                s.muscle.parallel.rest_length = v;
            }
            Param::V0 => s.muscle.v0 = v,
            Param::LS0 => s.muscle.series.rest_length = v,
            Param::SeriesK1 => s.muscle.series.k1 = v,
            Param::SeriesK2 => s.muscle.series.k2 = v,
            Param::ParallelK1 => s.muscle.parallel.k1 = v,
            Param::ParallelK2 => s.muscle.parallel.k2 = v,
            Param::TauA => s.activation.tau_a = v,
            Param::TauE => s.activation.tau_e = v,
            Param::FRef => s.drive.f_ref_hz = v,
            Param::Exponent => s.activation.facilitation = v,
            Param::FacGain => {
                if let Some(f) = s.activation.facilitation_state.as_mut() {
                    f.gain = v;
                }
            }
            Param::FacTau => {
                if let Some(f) = s.activation.facilitation_state.as_mut() {
                    f.tau = v;
                }
            }
            Param::AugGain => {
                if let Some(a) = s.activation.augmentation.as_mut() {
                    a.gain = v;
                }
            }
            Param::AugTau => {
                if let Some(a) = s.activation.augmentation.as_mut() {
                    a.tau = v;
                }
            }
        }
    }
}

/// Everything the isometric forward model needs besides the protocol.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamSet {
    /// Eqs. (1)-(3).
    pub muscle: HillParams,
    /// Eq. (4).
    pub activation: ActivationParams,
    /// Spikes to drive (fixed: `f_ref` is a convention, confounded with `f_max`).
    pub drive: DriveParams,
}

/// Where the parameters that are not fitted take their values from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum FixedFrom {
    /// The shipped gm1 set (configs/model/gm1.toml, and the activation and
    /// drive of configs/model/default.toml): a parameter one stops fitting
    /// keeps its fitted value, not a starting guess.
    #[default]
    Shipped,
    /// The `start` values of the fit config (priors of one's own).
    Start,
}

impl ParamSet {
    /// The shipped gm1 set: configs/model/gm1.toml with the activation and
    /// drive of configs/model/default.toml.
    pub fn shipped() -> Result<Self, FitError> {
        let gm1 = mill_model::geometry::shipped_file("gm1.toml")?;
        let model = mill_model::geometry::shipped_file("default.toml")?;
        let cfg: mill_model::model::ModelConfig =
            mill_model::config::parse_toml(&model.name, &model.text)?;
        Ok(Self {
            muscle: mill_model::config::parse_toml(&gm1.name, &gm1.text)?,
            activation: cfg.activation,
            drive: cfg.drive,
        })
    }
}
