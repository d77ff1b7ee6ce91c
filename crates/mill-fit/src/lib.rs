//! Experiments on single muscles, and fits (the seed's section 2).
//!
//! * [`isometric`]: one muscle held at a length and stimulated.
//! * [`protocol`]: protocols of repeated trains and burst grids.
//! * [`fit`]: gm1's parameters fitted to isometric tension recordings.
//!
//! Units: mm, mN, s throughout.

mod error;
pub use error::FitError;

pub mod fit;
pub mod isometric;
pub mod protocol;
