//! The gastric mill model of Doya, Boyle & Selverston (1993), composed from
//! [`muscle_hill`] (eqs. 1-3), [`activation`] (eq. 4) and [`ossicle_kin`]
//! (eqs. 5-7), with its configuration.
//!
//! * [`model`]: the state layout, the ODE system of eq. (8) with one copy of
//!   eq. (6), its analytic linearisation and the observations.
//! * [`config`], [`geometry`]: reading TOML with errors that name the file,
//!   line and key; the shipped files, embedded.
//! * [`overrides`]: single numbers of the configs changed by path.
//! * [`scaling`]: gm1's parameters applied to the other muscles.
//! * [`modulator`]: neuromodulators acting on the muscles.
//! * [`quasistatic`]: the direct equilibrium solve that measures the flow's lag.
//! * [`limits`]: the work a command may start, checked before it starts.
//!
//! Units: mm, mN, s throughout.

pub mod config;
mod error;
pub mod geometry;
pub mod limits;
pub mod model;
pub mod modulator;
pub mod overrides;
pub mod quasistatic;
pub mod run_config;
pub mod scaling;
pub mod stability;

pub use error::ModelError;
