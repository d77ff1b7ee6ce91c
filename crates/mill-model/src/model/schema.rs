//! The model file's schema: what a model TOML may say, and the solver's
//! settings.

use super::*;

/// Parameters of one connective tissue; its rest length is the path length at
/// `Theta_rest` (geometry).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TissueConfig {
    /// Force scale, mN.
    pub k1: f64,
    /// Exponential stiffness, dimensionless.
    pub k2: f64,
}

/// Which integrator to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IntegratorKind {
    /// Fixed-step RK4 (the seed).
    Rk4,
    /// Dormand-Prince 5(4), explicit and adaptive (`rtol`, `atol`, `h_max`).
    Adaptive,
    /// Rosenbrock-W ROS34PW2, linearly implicit and adaptive (`rtol`, `atol`,
    /// `h_max`): steps set by accuracy, not by the stiff CE dynamics.
    Rosenbrock,
}

impl IntegratorKind {
    /// Every integrator, in the order of [`IntegratorKind::NAMES`].
    pub const ALL: [IntegratorKind; 3] = [Self::Rk4, Self::Adaptive, Self::Rosenbrock];
    /// Their names, as model files (serde), the command line (`--integrator`)
    /// and Python (`integrator=`) write them: one list for the three.
    pub const NAMES: [&'static str; 3] = ["rk4", "adaptive", "rosenbrock"];

    /// Its name.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// The integrator called `name`, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::NAMES
            .iter()
            .position(|n| *n == name)
            .map(|i| Self::ALL[i])
    }
}

/// Solver settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverConfig {
    /// `rk4`, `adaptive` or `rosenbrock`.
    pub integrator: IntegratorKind,
    /// RK4's fixed step, s (the adaptive methods choose their own).
    pub dt: f64,
    /// Adaptive: relative tolerance.
    pub rtol: f64,
    /// Adaptive: absolute tolerance (mm, rad and dimensionless states alike).
    pub atol: f64,
    /// Adaptive: largest step, s.
    pub h_max: f64,
    /// Interval between output rows, s.
    pub output_step: f64,
}

impl SolverConfig {
    /// Checks every setting is finite and positive; errors name `file` and
    /// `table.key`.
    pub fn validate(&self, file: &str, table: &str) -> Result<(), ModelError> {
        for (key, v) in [
            ("dt", self.dt),
            ("rtol", self.rtol),
            ("atol", self.atol),
            ("h_max", self.h_max),
            ("output_step", self.output_step),
        ] {
            crate::config::positive(file, &format!("{table}.{key}"), v, "")?;
        }
        Ok(())
    }

    /// Why a setting the user gave would be ignored by this integrator, if
    /// it would: `dt` by the adaptive methods (they choose their steps
    /// within `rtol` and `atol`), the tolerances by RK4 (fixed steps). The
    /// command line and Python refuse such a setting rather than run
    /// something else than was asked.
    fn ignores(&self, setting: SolverSetting) -> Option<String> {
        let name = self.integrator.name();
        match (self.integrator, setting) {
            (IntegratorKind::Rk4, SolverSetting::Tolerance) => Some(format!(
                "is a tolerance of the adaptive integrators; {name} takes fixed steps of dt \
                 (choose the integrator \"rosenbrock\" or \"adaptive\" for tolerances)"
            )),
            (IntegratorKind::Adaptive | IntegratorKind::Rosenbrock, SolverSetting::Step) => {
                Some(format!(
                    "is RK4's fixed step; {name} chooses its own steps within rtol and atol \
                     (choose the integrator \"rk4\" for a fixed step)"
                ))
            }
            _ => None,
        }
    }
}

impl SolverConfig {
    /// The refusal of the first setting the user gave that this integrator
    /// would ignore: each argument is the setting's name as the caller's
    /// user wrote it (`--dt`, `dt=`) when given, `None` when not.
    pub fn ignored_setting(
        &self,
        dt: Option<&str>,
        rtol: Option<&str>,
        atol: Option<&str>,
    ) -> Option<String> {
        [
            (dt, SolverSetting::Step),
            (rtol, SolverSetting::Tolerance),
            (atol, SolverSetting::Tolerance),
        ]
        .into_iter()
        .find_map(|(name, setting)| Some(format!("{} {}", name?, self.ignores(setting)?)))
    }
}

/// A solver setting a user can give a run (see [`SolverConfig::ignored_setting`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum SolverSetting {
    /// `dt`.
    Step,
    /// `rtol` or `atol`.
    Tolerance,
}

/// Divergence limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Lower corner of the box every cusp must stay in (world, mm).
    pub cusp_box_min: [f64; 3],
    /// Upper corner.
    pub cusp_box_max: [f64; 3],
}

/// The model file (`configs/model/default.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// Geometry file, relative to the model file.
    pub geometry: String,
    /// Muscle parameter file, relative to the model file.
    pub muscles: String,
    /// Spike trains to drive.
    pub drive: DriveParams,
    /// Eq. (4): the common parameters of every muscle.
    pub activation: ActivationParams,
    /// Per-muscle changes of `activation` (default none: the seed's one set).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub muscle_activation: BTreeMap<String, ActivationPatch>,
    /// The connective tissues.
    pub tissues: BTreeMap<String, TissueConfig>,
    /// Neuron type -> the muscles it drives.
    pub innervation: BTreeMap<String, Vec<String>>,
    /// External load (default none).
    #[serde(default)]
    pub load: LoadConfig,
    /// Solver settings.
    pub solver: SolverConfig,
    /// Divergence limits.
    pub limits: Limits,
    /// Chewing-analysis thresholds.
    #[serde(default)]
    pub analysis: chewing::AnalysisParams,
}

/// A file name and its text, as handed to the loader.
#[derive(Debug, Clone)]
pub struct Source {
    /// Name used in errors.
    pub name: String,
    /// Contents.
    pub text: String,
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// The names of the command line and Python are the model files' names.
    #[test]
    fn the_integrator_names_are_serdes() {
        for k in IntegratorKind::ALL {
            assert_eq!(
                serde_json::to_string(&k).unwrap(),
                format!("\"{}\"", k.name())
            );
            assert_eq!(IntegratorKind::from_name(k.name()), Some(k));
        }
        assert_eq!(IntegratorKind::from_name("euler"), None);
    }
}
