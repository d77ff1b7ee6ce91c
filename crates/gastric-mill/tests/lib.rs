//! Tests of the facade: the isometric experiment and the full mill model.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod closed_loop;
mod fit;
mod isometric;
mod mill;
mod stability;
mod stimulation;
mod sweep;
