//! Many runs of the model: sweeps over its numbers and what they show.
//!
//! * [`sweep`]: grids, Latin hypercubes and paired designs over any number in
//!   the configs, resumable results, global sensitivity ([`gsa`]).
//! * [`robustness`]: how robust a claim is over the plausible ranges of the
//!   assumed numbers.
//!
//! Units: mm, mN, s throughout.

mod error;
pub use error::SweepError;

pub mod robustness;
pub mod sweep;
