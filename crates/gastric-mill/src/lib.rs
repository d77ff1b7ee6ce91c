//! gastric-mill: the musculoskeletal model of the lobster gastric mill after
//! Doya, Boyle & Selverston (1993), in one dependency. This crate only
//! re-exports; each piece lives in the crate whose job it is:
//!
//! * [`muscle_hill`] (eqs. 1-3), [`activation`] (eq. 4), [`ossicle_kin`]
//!   (eqs. 5-7), [`integrator`] (section 4's RK4 and better methods),
//!   [`stg_network`] (the gastric circuit): the leaves.
//! * the model, its config and shipped files, in [`mill_model`]: [`model`]
//!   (eq. 8), [`config`], [`geometry`], [`overrides`], [`scaling`],
//!   [`modulator`], [`quasistatic`], [`limits`], [`stability`];
//! * per-cycle chewing metrics and the cycle classifier, in [`chewing`];
//! * runs, in [`mill_sim`]: [`pattern`], [`input`], [`stimulus`], [`simulate`], [`actions`],
//!   [`closed_loop`], [`runs`];
//! * experiments and fits, in [`mill_fit`]: [`isometric`], [`protocol`],
//!   [`fit`];
//! * many runs, in [`mill_sweep`]: [`sweep`], [`robustness`];
//! * the SVG figures, in [`mill_plot`]: [`figures`].
//!
//! Units: mm, mN, s throughout.

pub use mill_fit::{FitError, fit, isometric, protocol};
pub use mill_infer::MillInferError;
pub use mill_model::{
    ModelError, config, geometry, limits, model, modulator, overrides, quasistatic, run_config,
    scaling, stability,
};
pub use mill_plot::{PlotError, figures};
pub use mill_sim::{SimError, actions, closed_loop, input, pattern, runs, simulate, stimulus};
pub use mill_sweep::{SweepError, robustness, sweep};

// The crates, for users of the facade.
pub use activation;
pub use chewing;
pub use inference;
pub use integrator;
pub use mill_fit;
pub use mill_infer;
pub use mill_model;
pub use mill_plot;
pub use mill_sim;
pub use mill_sweep;
pub use muscle_hill;
pub use ossicle_kin;
pub use stg_network;
