//! Activation dynamics (eq. 4 of Doya, Boyle & Selverston 1993) and the neural
//! drive that feeds them.
//!
//! * [`Activation`]: `tau_a da/dt = -a + e`, `tau_e de/dt = -e + n^2` (eq. 4);
//!   `e` is the electrical activity of the muscle fibres, `a` the activation,
//!   `n` the normalised firing frequency of the motor nerve. The square stands
//!   for the strong facilitation of the postsynaptic potential (Govind & Lingle 1987).
//!   Beyond the seed, one parameterised transform (the seed is its default):
//!   the exponent per muscle, a gain, a facilitation state (under 1 s) and an
//!   augmentation state (seconds) multiplying the drive, and modulators that
//!   scale these ([`Modulation`]); see the [`transform`] module and docs/activation.md.
//! * [`Drive`]: `n(t)`, either from spike times ([`SpikeDrive`]) or a sampled
//!   series ([`SampledDrive`]), or a constant.
//! * [`spikes`]: spike trains and the spike-time CSV format.
//!
//! Units: seconds and hertz; `n`, `e` and `a` are dimensionless.

mod drive;
mod error;
pub mod spikes;
pub mod transform;

pub use drive::{Drive, DriveParams, SampledDrive, SpikeDrive};
pub use error::ActivationError;
pub use spikes::{SpikeTable, SpikeTrain};
pub use transform::{
    A, Activation, ActivationParams, ActivationPatch, ActivationState, Augmentation, E, F,
    Facilitation, Modulation, N_ACT, X,
};

pub(crate) fn positive(name: &str, value: f64) -> Result<(), ActivationError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ActivationError::InvalidParameter {
            name: name.to_owned(),
            value,
            rule: "must be finite and > 0",
        })
    }
}
