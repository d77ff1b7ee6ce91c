//! Figures of the gastric mill as SVG text (no plotting dependency): runs
//! (the seed's Figure 5), comparisons, fits, sweeps and robustness.

mod error;
pub use error::PlotError;

pub mod figures;
