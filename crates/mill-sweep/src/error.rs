//! The errors of sweeps, sensitivities and robustness analyses.

use mill_model::ModelError;
use mill_sim::SimError;

/// The errors of [`crate`]: what the model and the runs refuse, and the
/// facts of a sweep's spec and of its analyses.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A config, a limit or the model refused it (file, key, rule).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A run's input or a run folder refused it.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A sweep file breaks a rule of sweeps as a whole.
    #[error("{file}: {rule}")]
    Spec {
        /// The sweep file.
        file: String,
        /// The rule it broke.
        rule: String,
    },
    /// A sensitivity run cannot be set up or has no value of its metric.
    #[error("sensitivity: `{path}` = {value}: {rule}")]
    Sensitivity {
        /// The moved parameter's path, or `base`.
        path: String,
        /// Its value in that run (empty for the base run).
        value: String,
        /// Which run, and why.
        rule: String,
    },
    /// An analysis of the results (Sobol, Morris, PRCC) cannot be computed.
    #[error("{file}: metric `{metric}`: {source}")]
    Analysis {
        /// The sweep file.
        file: String,
        /// The metric analysed.
        metric: String,
        /// What the estimator said.
        source: gsa::GsaError,
    },
}

impl From<csv_table::TableError> for SweepError {
    fn from(e: csv_table::TableError) -> Self {
        Self::Model(e.into())
    }
}
