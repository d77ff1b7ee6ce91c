//! Tests of the facade: the isometric experiment.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod isometric;
