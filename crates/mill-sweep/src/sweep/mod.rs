//! Parameter sweeps: a grid or a seeded Latin hypercube over any number in
//! the model, geometry, muscle or pattern configs, addressed by its config
//! path; one row of chewing metrics per run. Runs are independent and
//! deterministic, so a sweep can be split into shards, interrupted and
//! resumed, and its rows do not depend on the order or the thread count.
//!
//! A parameter path is a config path of [`mill_model::overrides`]
//! (`<file>.<key>.<key>...`, the same as `--set`); e.g. `muscles.gm1.f_max`,
//! `geometry.suspension.translation`, `pattern.period`,
//! `pattern.neurons.LG.duty`, `model.activation.tau_a`, and in a sweep driven
//! by the network, `network.cells.LG.tau_s`. A tie sets a path to the value
//! of a swept one in every run (`tie = { "pattern.neurons.MG.duty" =
//! "pattern.neurons.LG.duty" }`).
//!
//! Files: `spec.rs` the sweep file's schema; `plan.rs` the plan (every
//! run's values, fingerprinted, sharded); `point.rs` one run and its row;
//! `paired.rs` the paired runs of a comparison; `results.rs` a results file
//! read back and checked; `analysis.rs` the global sensitivity analysis;
//! `sensitivity.rs` the local one.

use crate::SweepError;
use mill_model::config::{invalid, parse_toml};
use mill_model::model::{IntegratorKind, MillModel, Observation, SolverConfig, Source};
use mill_model::overrides::{Override, Overrides, check_path, split};
use mill_model::run_config::RunConfig;
use mill_sim::pattern::{BurstPattern, SplitMix64, drives};
use mill_sim::simulate::{RunOptions, RunOutcome, run};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::ops::ControlFlow;

mod analysis;
mod paired;
mod plan;
mod point;
mod results;
mod sensitivity;
mod spec;

pub use analysis::*;
pub use plan::*;
pub use point::*;
pub use results::*;
pub use sensitivity::*;
pub use spec::*;

use paired::paired_columns;
pub use paired::{MAX_CRITERIA, PAIR_METRICS, retry_ladder, solver_label};
