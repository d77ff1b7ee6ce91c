//! Parameter inference apart from any model: the unknowns' priors
//! ([`prior`]), a posterior by adaptive tempered SMC on a stated likelihood
//! ([`smc`]), the set compatible with a target stated by tolerances by
//! ABC-SMC ([`abc`]), a point estimate by CMA-ES with restarts ([`cmaes`]), and the
//! statistics a report needs ([`stats`]). The model enters as a closure
//! that evaluates a batch of points, so the methods know nothing of the
//! mill and the caller chooses how to parallelise. The gastric mill's use
//! of them is the `mill-infer` crate.

pub mod abc;
pub mod cmaes;
mod error;
pub mod prior;
pub mod smc;
pub mod stats;
mod walk;

pub use error::InferError;
pub use prior::{Prior, Scale};
pub use walk::{Batch, BoundedBatch};
