//! gastric-mill: the musculoskeletal model of the lobster gastric mill after
//! Doya, Boyle & Selverston (1993), composed from the library crates
//! [`muscle_hill`] (eqs. 1-3), [`activation`] (eq. 4), [`ossicle_kin`]
//! (eqs. 5-7) and [`integrator`] (section 4's RK4 and an adaptive method).
//!
//! * [`model`]: the full model, its TOML config and the ODE system (eq. 8).
//! * [`pattern`]: motor input: burst patterns and spike tables; [`input`]:
//!   an input resolved to spike trains within the limits.
//! * [`simulate`]: one run: streaming output, divergence detection, analysis.
//! * [`chewing`]: per-cycle chewing metrics and the cycle classifier.
//! * [`quasistatic`]: the direct equilibrium solve that measures the flow's lag.
//! * [`figures`]: SVG figures (the seed's Figure 5 and more).
//! * [`isometric`]: the single-muscle isometric experiment of section 2, and
//!   protocols of repeated trains and burst grids.
//! * [`modulator`]: neuromodulators acting on the muscles.
//! * [`limits`]: the work a command may start, checked before it starts.
//! * [`scaling`]: gm1's parameters applied to the other muscles.
//! * [`config`], [`geometry`]: reading TOML with errors that name the file,
//!   line and key; the shipped model, embedded.
//!
//! Units: mm, mN, s throughout.

pub mod chewing;
pub mod closed_loop;
pub mod config;
mod error;
pub mod figures;
pub mod fit;
pub mod geometry;
pub mod input;
pub mod isometric;
pub mod limits;
pub mod model;
pub mod modulator;
pub mod overrides;
pub mod pattern;
pub mod protocol;
pub mod quasistatic;
pub mod robustness;
pub mod runs;
pub mod scaling;
pub mod simulate;
pub mod sweep;

pub use error::ModelError;

// The component crates, for users of the facade.
pub use activation;
pub use integrator;
pub use muscle_hill;
pub use ossicle_kin;
pub use stg_network;
