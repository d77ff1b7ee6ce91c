//! The errors of the figures that read their data.

/// The errors of [`crate`]: a figure asked of data that cannot give it.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The data's table is not one (file, line, column, rule).
    #[error(transparent)]
    Table(#[from] csv_table::TableError),
    /// The metric asked for cannot be plotted from these results.
    #[error("--plot: metric `{metric}`: {rule}")]
    Metric {
        /// The metric asked for.
        metric: String,
        /// Why it cannot be plotted.
        rule: String,
    },
}
