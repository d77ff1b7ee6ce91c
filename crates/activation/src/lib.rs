//! Activation dynamics (eq. 4 of Doya, Boyle & Selverston 1993) and the neural
//! drive that feeds them.
//!
//! * [`Activation`]: `tau_a da/dt = -a + e`, `tau_e de/dt = -e + n^2` (eq. 4;
//!   the exponent is a parameter, 2 by default);
//!   `e` is the electrical activity of the muscle fibres, `a` the activation,
//!   `n` the normalised firing frequency of the motor nerve. The square stands
//!   for the strong facilitation of the postsynaptic potential (Govind & Lingle 1987).
//! * [`Drive`]: `n(t)`, either from spike times ([`SpikeDrive`]) or a sampled
//!   series ([`SampledDrive`]), or a constant.
//! * [`spikes`]: spike trains and the spike-time CSV format.
//!
//! Units: seconds and hertz; `n`, `e` and `a` are dimensionless.

mod drive;
mod error;
pub mod spikes;

pub use drive::{Drive, DriveParams, SampledDrive, SpikeDrive};
pub use error::ActivationError;
pub use spikes::{SpikeTable, SpikeTrain};

use serde::{Deserialize, Serialize};

/// Time constants of eq. (4), s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActivationParams {
    /// `tau_a`: activation (calcium) time constant, s.
    pub tau_a: f64,
    /// `tau_e`: electrical activity time constant, s.
    pub tau_e: f64,
    /// Exponent of the drive in eq. (4), `n^p` (the seed: 2, for strong
    /// facilitation; 1 is no facilitation). Assumed; swept by the robustness
    /// analysis.
    #[serde(default = "seed_exponent")]
    pub facilitation: f64,
}

fn seed_exponent() -> f64 {
    2.0
}

impl ActivationParams {
    /// Validates into the dynamics.
    pub fn build(&self) -> Result<Activation, ActivationError> {
        positive("activation.tau_a", self.tau_a)?;
        positive("activation.tau_e", self.tau_e)?;
        positive("activation.facilitation", self.facilitation)?;
        Ok(Activation {
            inv_tau_a: 1.0 / self.tau_a,
            inv_tau_e: 1.0 / self.tau_e,
            facilitation: self.facilitation,
        })
    }
}

/// Eq. (4), validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Activation {
    inv_tau_a: f64,
    inv_tau_e: f64,
    facilitation: f64,
}

impl Activation {
    /// `(de/dt, da/dt)` at electrical activity `e`, activation `a` and drive `n` (eq. 4).
    #[inline]
    pub fn derivative(&self, e: f64, a: f64, n: f64) -> (f64, f64) {
        (
            (self.facilitated(n) - e) * self.inv_tau_e,
            (e - a) * self.inv_tau_a,
        )
    }

    /// The facilitated drive `n^p` of eq. (4); `n * n` for the seed's `p = 2`.
    #[inline]
    pub fn facilitated(&self, n: f64) -> f64 {
        if self.facilitation == 2.0 {
            n * n
        } else {
            n.max(0.0).powf(self.facilitation)
        }
    }

    /// The exponent `p` of `n^p`.
    pub fn facilitation(&self) -> f64 {
        self.facilitation
    }

    /// `tau_a`, s.
    pub fn tau_a(&self) -> f64 {
        1.0 / self.inv_tau_a
    }

    /// `tau_e`, s.
    pub fn tau_e(&self) -> f64 {
        1.0 / self.inv_tau_e
    }
}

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
