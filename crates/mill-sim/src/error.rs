//! The errors of a run and of reading one back.

use activation::ActivationError;
use integrator::IntegratorError;
use mill_model::ModelError;
use stg_network::NetError;

/// The errors of [`crate`]: what the model and its configs refuse
/// ([`SimError::Model`]), and the facts of the inputs, the network, the run
/// and the run folders.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A config, a limit or the model refused it (file, key, rule).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A motor input (burst pattern, spike table, stimulus) breaks a rule of
    /// spike trains or drives.
    #[error("{file}: {source}")]
    Input {
        /// The input file, or the caller's name for it.
        file: String,
        /// What the activation crate said.
        source: ActivationError,
    },
    /// A spike table's row breaks a rule; the error names its file and line.
    #[error(transparent)]
    Spikes(ActivationError),
    /// The network file breaks a rule of the network.
    #[error("{file}: {source}")]
    Network {
        /// The network file.
        file: String,
        /// What the network crate said.
        source: NetError,
    },
    /// A run's output times are not a grid (duration, output step).
    #[error("{context}: {source}")]
    Grid {
        /// Which grid: "output grid", "interval".
        context: String,
        /// What the integrator said.
        source: IntegratorError,
    },
    /// A file of a run folder is not the one its run wrote (cut, edited,
    /// shuffled), or a run.json is not a run record.
    #[error("{file}: {rule}")]
    Folder {
        /// The file.
        file: String,
        /// What is wrong with it.
        rule: String,
    },
}

impl SimError {
    /// An activation error of the input `file`: one that names its own file
    /// and line is kept as it is, any other is named by `file`.
    pub fn input(file: &str, e: ActivationError) -> Self {
        match e {
            ActivationError::Table(_) | ActivationError::BadRow { .. } => Self::Spikes(e),
            source => Self::Input {
                file: file.to_owned(),
                source,
            },
        }
    }
}

impl From<csv_table::TableError> for SimError {
    fn from(e: csv_table::TableError) -> Self {
        Self::Model(e.into())
    }
}
