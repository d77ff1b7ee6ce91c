use activation::ActivationError;
use integrator::IntegratorError;
use muscle_hill::MuscleError;
use ossicle_kin::KinError;

/// The errors of the model and its configuration: a file that is not
/// read, parsed or valid (named by file, key and rule), a limit, and what
/// the leaf crates say about the values they are given.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// A config file could not be parsed (syntax, unknown key, wrong type).
    #[error("{file}: {message}")]
    Parse {
        /// The file.
        file: String,
        /// The parser's message, with line, column and key.
        message: String,
    },
    /// A table (CSV) is not one, or a row breaks a rule: file, line, column.
    #[error(transparent)]
    Table(#[from] csv_table::TableError),
    /// A config value breaks a rule of the model.
    #[error("{file}: {source}")]
    Muscle {
        /// The file.
        file: String,
        /// What the muscle crate said.
        source: MuscleError,
    },
    /// A drive or activation value breaks a rule.
    #[error("{file}: {source}")]
    Activation {
        /// The file.
        file: String,
        /// What the activation crate said.
        source: ActivationError,
    },
    /// An integrator setting is invalid, or the integration failed.
    #[error("{context}: {source}")]
    Integrator {
        /// Where: a file for settings, "simulation" for a run.
        context: String,
        /// What the integrator said.
        source: IntegratorError,
    },
    /// A geometry value breaks a rule of the skeleton.
    #[error("{file}: {source}")]
    Geometry {
        /// The file.
        file: String,
        /// What the kinematics crate said.
        source: KinError,
    },
    /// A config value breaks a rule stated here.
    #[error("{file}: key `{key}` = {value}: {rule}")]
    Invalid {
        /// The file.
        file: String,
        /// Dotted key.
        key: String,
        /// The value, as text.
        value: String,
        /// The rule it broke.
        rule: String,
    },
    /// An input file could not be read: not a regular file (a FIFO, a
    /// device, a folder), unreadable, or not UTF-8 text.
    #[error("{file}: {rule}")]
    Read {
        /// The file.
        file: String,
        /// Why it was not read.
        rule: String,
    },
    /// A run or sweep was refused before it started: it would exceed a
    /// limit (docs/guarantees.md), or its size is not a finite number.
    #[error("refused before starting ({what}): {rule}")]
    Limit {
        /// The limited quantity: duration, steps, output, spikes, runs.
        what: String,
        /// The estimate, the limit and how to change the outcome.
        rule: String,
    },
}
