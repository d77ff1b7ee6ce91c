//! Fitting the muscle model to isometric tension recordings (seed, section 2):
//! gm1 held at several lengths, its nerve stimulated at several frequencies,
//! the tension recorded; all traces fitted jointly.
//!
//! * Data: a manifest TOML ([`Manifest`]) beside one CSV per trace
//!   (`time,tension`), see docs/fit.md.
//! * The problem ([`Gm1Fit`], an [`lsq::Problem`]): log-parameters of the
//!   free muscle and activation parameters; residuals = data - model - a
//!   linear baseline per trace (offset and slope, solved exactly for every
//!   parameter vector: the drift of a transducer); traces evaluated in
//!   parallel (rayon).
//! * The solver: [`lsq::LevenbergMarquardt`], from several starts.
//! * Synthetic fixtures: [`make_fixtures`].

use crate::FitError;
use crate::isometric::{Isometric, IsometricConfig, Stimulus};
use activation::{ActivationParams, DriveParams};
use mill_model::ModelError;
use mill_model::config::{invalid, parse_toml};
use mill_sim::pattern::SplitMix64;
use muscle_hill::HillParams;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;

mod config;
mod data;
mod fixtures;
mod params;
mod problem;
mod report;

pub use config::*;
pub use data::*;
pub use fixtures::*;
pub use params::*;
pub use problem::*;
pub use report::*;
