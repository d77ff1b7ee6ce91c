//! Simulating the gastric mill of [`mill_model`]: from a motor input to the
//! chewing it produces.
//!
//! * [`pattern`]: burst patterns and spike tables; [`input`]: an input
//!   resolved to spike trains within the limits.
//! * [`simulate`]: one run: streaming output, divergence detection, analysis
//!   by [`chewing`].
//! * [`closed_loop`]: the mill driven by the gastric network, with sensory
//!   feedback.
//! * [`runs`]: run folders read back.
//! * [`stimulus`]: muscles stimulated directly (the wire electrode);
//!   [`actions`]: what each muscle alone does to the teeth.
//!
//! Units: mm, mN, s throughout.

mod error;
pub use error::SimError;

pub mod actions;
pub mod closed_loop;
pub mod ensemble;
pub mod input;
pub mod pattern;
pub mod runs;
pub mod simulate;
pub mod stimulus;
