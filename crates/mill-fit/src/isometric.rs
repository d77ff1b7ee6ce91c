//! The single-muscle isometric experiment (section 2): the muscle is held at a
//! fixed total length, its nerve is stimulated by a regular pulse train, and
//! the tension time course is recorded. It is the forward model of the gm1
//! experiments to which the muscle parameters are fitted.
//!
//! State `y = (e, a, f, x, l_c)`: the neuromuscular transform (eq. 4 and
//! its extensions, `activation` crate) and the CE length of section 3.1.

use crate::FitError;
use activation::{Activation, ActivationParams, DriveParams, SpikeDrive, SpikeTrain};
use integrator::{Method, OdeSystem, OutputGrid, Rk4, State, Stats};
use mill_model::{ModelError, config::invalid};
use muscle_hill::{HillMuscle, HillParams};
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;

/// Dimension of the isometric state: the transform's states, then `l_c`.
pub const N_ISO: usize = activation::N_ACT + 1;
/// Index of the CE length.
const LC: usize = activation::N_ACT;

pub use mill_sim::stimulus::{Stimulus, is_one_train, is_zero, one_train};

/// An isometric experiment as read from TOML (units mm, mN, s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IsometricConfig {
    /// Total muscle length held fixed, mm.
    pub muscle_length: f64,
    /// Simulated time, s.
    pub duration: f64,
    /// Interval between output rows, s.
    pub output_step: f64,
    /// RK4 step, s (the seed: 1 ms).
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// The pulse train.
    pub stimulus: Stimulus,
    /// Spikes to normalised firing frequency.
    pub drive: DriveParams,
    /// Eq. (4).
    pub activation: ActivationParams,
    /// Eqs. (1)-(3).
    pub muscle: HillParams,
}

fn default_dt() -> f64 {
    1e-3
}

/// One output row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IsometricSample {
    /// Time, s.
    pub t: f64,
    /// Normalised firing frequency.
    pub n: f64,
    /// Electrical activity (eq. 4).
    pub e: f64,
    /// Activation (eq. 4).
    pub a: f64,
    /// CE length, mm.
    pub l_c: f64,
    /// Tension, mN.
    pub tension: f64,
}

impl IsometricSample {
    /// Column names, in the order of [`IsometricSample::values`].
    pub const COLUMNS: [&'static str; 6] = ["t", "n", "e", "a", "l_c", "tension"];

    /// The row's values.
    pub fn values(&self) -> [f64; 6] {
        [self.t, self.n, self.e, self.a, self.l_c, self.tension]
    }
}

/// The isometric experiment as an ODE system, validated and ready to run.
#[derive(Debug, Clone)]
pub struct Isometric {
    muscle: HillMuscle,
    activation: Activation,
    drive: SpikeDrive,
    l_m: f64,
    grid: OutputGrid,
    method: Rk4,
}

impl IsometricConfig {
    /// Checks the experiment against `limits` before any run (`file` names
    /// it): the rig ([`mill_model::limits::Limits::check_rig`]), the duration and
    /// the bytes of its output rows.
    pub fn check_limits(
        &self,
        file: &str,
        limits: &mill_model::limits::Limits,
    ) -> Result<(), FitError> {
        limits.check_rig(
            file,
            &[self.stimulus.frequency_hz],
            self.muscle.f_max,
            self.dt,
            self.output_step,
        )?;
        limits.check_duration(self.duration, &format!("`duration` of {file}"))?;
        let rows = self.duration / self.output_step;
        let bytes = rows * (IsometricSample::COLUMNS.len() * 24) as f64;
        if !(bytes <= limits.max_output_bytes as f64) {
            return Err(ModelError::Limit {
                what: "output".into(),
                rule: format!(
                    "{file} would write {} ({rows:.3e} rows every {} s); raise {} or coarsen \
                     output_step",
                    mill_model::limits::human_bytes(bytes),
                    self.output_step,
                    limits.setting("max_output")
                ),
            }
            .into());
        }
        Ok(())
    }
}

impl Isometric {
    /// Validates a config read from `file` (named in errors).
    pub fn new(file: &str, cfg: &IsometricConfig) -> Result<Self, FitError> {
        let act_err = |source| ModelError::Activation {
            file: file.to_owned(),
            source,
        };
        let train = if cfg.stimulus.trains == 1 {
            let s = &cfg.stimulus;
            SpikeTrain::regular(s.start, s.stop, s.frequency_hz).map_err(act_err)?
        } else {
            cfg.stimulus.train(file, "stimulus")?
        };
        Self::with_train(file, cfg, &train)
    }

    /// The experiment of `cfg` driven by `train` instead of its stimulus (a
    /// protocol's trains, a recorded spike train).
    pub fn with_train(
        file: &str,
        cfg: &IsometricConfig,
        train: &SpikeTrain,
    ) -> Result<Self, FitError> {
        let muscle = cfg.muscle.build().map_err(|source| ModelError::Muscle {
            file: file.to_owned(),
            source,
        })?;
        let act_err = |source| ModelError::Activation {
            file: file.to_owned(),
            source,
        };
        let activation = cfg.activation.build().map_err(act_err)?;
        let drive = SpikeDrive::new(&[train], &cfg.drive).map_err(act_err)?;
        if !(cfg.muscle_length.is_finite() && cfg.muscle_length > muscle.series().rest_length()) {
            return Err(invalid(
                file,
                "muscle_length",
                cfg.muscle_length,
                "must be finite and longer than the series-elastic rest length (muscle.series.rest_length)",
            ).into());
        }
        let int_err = |source| ModelError::Integrator {
            context: file.to_owned(),
            source,
        };
        let grid = OutputGrid::new(0.0, cfg.duration, cfg.output_step).map_err(int_err)?;
        let method = Rk4::new(cfg.dt).map_err(int_err)?;
        Ok(Self {
            muscle,
            activation,
            drive,
            l_m: cfg.muscle_length,
            grid,
            method,
        })
    }

    /// The muscle.
    pub fn muscle(&self) -> &HillMuscle {
        &self.muscle
    }

    /// The initial state: no drive (`e = a = 0`) and the passive equilibrium
    /// CE length (bisection, then Newton; see
    /// [`HillMuscle::equilibrium_ce_length`]).
    pub fn initial_state(&self) -> Result<State<N_ISO>, FitError> {
        let l_c = self
            .muscle
            .equilibrium_ce_length(self.l_m, 0.0)
            .map_err(|source| ModelError::Muscle {
                file: "isometric experiment".into(),
                source,
            })?;
        let mut y = State::<N_ISO>::zeros();
        y[LC] = l_c;
        Ok(y)
    }

    /// The output row at state `y`.
    pub fn sample(&self, t: f64, y: &State<N_ISO>) -> IsometricSample {
        IsometricSample {
            t,
            n: self.drive.n(t),
            e: y[activation::E],
            a: y[activation::A],
            l_c: y[LC],
            tension: self.muscle.tension(self.l_m, y[LC]),
        }
    }

    /// Runs the experiment with RK4, calling `observer` at every output time.
    pub fn run(&self, mut observer: impl FnMut(&IsometricSample)) -> Result<Stats, FitError> {
        let y0 = self.initial_state()?;
        self.method
            .integrate(self, &self.grid, y0, |t, y| {
                observer(&self.sample(t, y));
                ControlFlow::Continue(())
            })
            .map_err(|source| ModelError::Integrator {
                context: "isometric run".into(),
                source,
            })
            .map_err(FitError::from)
    }
}

impl OdeSystem<N_ISO> for Isometric {
    #[inline]
    fn rhs_into(&self, t: f64, y: &State<N_ISO>, dy: &mut State<N_ISO>) {
        let n = self.drive.n(t);
        let s = [y[0], y[1], y[2], y[3]];
        let d = self.activation.derivative(&s, n);
        let rate = self
            .muscle
            .ce_length_rate(self.l_m, y[LC], y[activation::A]);
        *dy = State::<N_ISO>::new(d[0], d[1], d[2], d[3], rate);
    }
}
