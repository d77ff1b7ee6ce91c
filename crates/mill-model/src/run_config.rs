//! How a model is run, apart from the model: the solver, the divergence
//! box, the chewing analysis and the step budget. The model file's
//! `[solver]`, `[limits]` and `[analysis]` tables (the file format is
//! unchanged); [`crate::model::MillModel`] holds the physics only.

use crate::ModelError;
use crate::model::{IntegratorKind, Limits, MillModel, ModelConfig, SolverConfig};
use integrator::{AnyMethod, DormandPrince54, Rk4, Rosenbrock, RosenbrockScheme};

/// The settings a run of a model takes from its file, and what a command
/// changes of them (`--integrator`, the step budget, extra criteria).
#[derive(Debug, Clone, PartialEq)]
pub struct RunConfig {
    /// The integrator and its settings, the output interval.
    pub solver: SolverConfig,
    /// The box every cusp must stay in (a run leaving it diverged).
    pub limits: Limits,
    /// The chewing analysis's thresholds.
    pub analysis: chewing::AnalysisParams,
    /// Extra closed criteria (`closed_gap_change` values, mm) the analysis
    /// also measures the forward movement while closed at (robustness
    /// analyses; none by default).
    pub criteria: Vec<f64>,
    /// Most accepted plus rejected steps of an adaptive run.
    pub step_budget: u64,
}

impl RunConfig {
    /// The run settings of a parsed model file (`file` names it in errors):
    /// every analysis threshold positive, the cusp box finite with min < max.
    pub fn from_config(cfg: &ModelConfig, file: &str) -> Result<Self, ModelError> {
        cfg.solver.validate(file, "solver")?;
        let an = &cfg.analysis;
        for (key, v) in [
            ("analysis.closed_gap_change", an.closed_gap_change),
            ("analysis.min_motion", an.min_motion),
            ("analysis.grind_fraction", an.grind_fraction),
            ("analysis.squeeze_phase", an.squeeze_phase),
            ("analysis.sample_step", an.sample_step),
        ] {
            crate::config::positive(file, key, v, "")?;
        }
        let l = &cfg.limits;
        for k in 0..3 {
            if !(l.cusp_box_min[k].is_finite()
                && l.cusp_box_max[k].is_finite()
                && l.cusp_box_min[k] < l.cusp_box_max[k])
            {
                return Err(crate::config::invalid(
                    file,
                    "limits",
                    format!("{:?} .. {:?}", l.cusp_box_min, l.cusp_box_max),
                    "the box needs finite corners with min < max",
                ));
            }
        }
        Ok(Self {
            solver: cfg.solver,
            limits: cfg.limits,
            analysis: cfg.analysis,
            criteria: Vec::new(),
            step_budget: 100_000_000,
        })
    }

    /// These settings with other solver settings (`--integrator`, a sweep's
    /// `[solver]`).
    pub fn with_solver(mut self, solver: SolverConfig) -> Self {
        self.solver = solver;
        self
    }

    /// Caps the steps (accepted plus rejected) of an adaptive run: a run
    /// that needs more stops, marked incomplete, instead of running on
    /// (default 10^8; see [`crate::limits::Limits::max_steps`]).
    pub fn with_step_budget(mut self, steps: u64) -> Self {
        self.step_budget = steps;
        self
    }

    /// These settings, runs also measuring the forward movement while
    /// closed at each of `criteria` (`closed_gap_change` values, mm): the
    /// claim as a function of its criterion, without rerunning.
    pub fn with_criteria(mut self, criteria: Vec<f64>) -> Self {
        self.criteria = criteria;
        self
    }

    /// The lateral gap below which `model`'s teeth count as closed, mm.
    pub fn closed_gap_below(&self, model: &MillModel) -> f64 {
        model.rest_gap() - self.analysis.closed_gap_change
    }

    /// The integrator the solver settings choose.
    pub fn method(&self) -> Result<AnyMethod, ModelError> {
        let s = &self.solver;
        let err = |source| ModelError::Integrator {
            context: "solver".into(),
            source,
        };
        Ok(match s.integrator {
            IntegratorKind::Rk4 => AnyMethod::Rk4(Rk4::new(s.dt).map_err(err)?),
            IntegratorKind::Rosenbrock => AnyMethod::Rosenbrock(
                Rosenbrock::adaptive(RosenbrockScheme::Ros34pw2, s.rtol, s.atol)
                    .map_err(err)?
                    .with_step_limits(1e-9, s.h_max)
                    .map_err(err)?
                    .with_max_steps(self.step_budget),
            ),
            IntegratorKind::Adaptive => AnyMethod::DormandPrince54(
                DormandPrince54::new(s.rtol, s.atol)
                    .map_err(err)?
                    .with_step_limits(1e-9, s.h_max)
                    .map_err(err)?
                    .with_max_steps(self.step_budget),
            ),
        })
    }
}
