//! The errors of single-muscle experiments and fits.

use mill_model::ModelError;
use mill_sim::SimError;

/// The errors of [`crate`]: what the model, its configs and the inputs
/// refuse, and the facts of a fit.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// A config, a limit or the model refused it (file, key, rule).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A spike input (a protocol's replayed file) refused it.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// Work stopped by its caller (a progress callback, Ctrl-C), with no
    /// result.
    #[error("{what}: stopped before it finished ({at}); nothing is reported")]
    Stopped {
        /// What was stopped ("the fit").
        what: String,
        /// Where it was.
        at: String,
    },
    /// The least-squares solver failed (not a start it skipped).
    #[error("fit: the least-squares solver failed: {0}")]
    Solver(Box<lsq::LsqError<FitError>>),
}

impl From<csv_table::TableError> for FitError {
    fn from(e: csv_table::TableError) -> Self {
        Self::Model(e.into())
    }
}
