/// The errors of the activation crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ActivationError {
    /// A parameter is out of its valid range.
    #[error("parameter `{name}` = {value} is invalid: {rule}")]
    InvalidParameter {
        /// Dotted key of the parameter.
        name: String,
        /// The value given.
        value: f64,
        /// The rule it broke.
        rule: &'static str,
    },
    /// A spike-time table is not one (a missing column, a row too short, a
    /// field not a number) or breaks a rule of spike times (named by line).
    #[error(transparent)]
    Table(#[from] csv_table::TableError),
    /// A spike time or sample breaks a rule.
    #[error("{source_name}:{line}: {rule}")]
    BadRow {
        /// File (or other source) the row came from.
        source_name: String,
        /// 1-based line number in the file (the header is line 1), or the
        /// 1-based position in an in-memory list.
        line: usize,
        /// What is wrong with it.
        rule: String,
    },
}
