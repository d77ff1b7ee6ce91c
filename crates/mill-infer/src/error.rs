//! The crate's one error type.

/// Why an inference cannot be set up or run.
#[derive(Debug, thiserror::Error)]
pub enum MillInferError {
    /// The inference file breaks a rule.
    #[error("{file}: {}{rule}", if key.is_empty() { String::new() } else { format!("`{key}` ") })]
    File {
        /// The inference file.
        file: String,
        /// The key, if one.
        key: String,
        /// The rule broken.
        rule: String,
    },
    /// The target breaks a rule.
    #[error("{file}: `{key}` = {value}: {rule}")]
    Target {
        /// The target file (or the inference file, for its `[target]` keys).
        file: String,
        /// The key.
        key: String,
        /// Its value.
        value: String,
        /// The rule broken.
        rule: String,
    },
    /// A checkpoint cannot be resumed.
    #[error("{file}: {rule}")]
    Checkpoint {
        /// The checkpoint file.
        file: String,
        /// Why not.
        rule: String,
    },
    /// Sharding over several processes: a bad `--shard`, a result file
    /// that cannot be written, another shard's results that did not come.
    #[error("sharded inference: {why}")]
    Shard {
        /// What went wrong.
        why: String,
    },
    /// A target row (file and line named).
    #[error(transparent)]
    Table(#[from] csv_table::TableError),
    /// The model files.
    #[error(transparent)]
    Model(#[from] mill_model::ModelError),
    /// The runs, as a sweep makes them.
    #[error(transparent)]
    Sweep(#[from] mill_sweep::SweepError),
    /// The method.
    #[error(transparent)]
    Method(#[from] inference::InferError),
}
