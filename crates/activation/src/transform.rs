//! The neuromuscular transform: from the normalised firing frequency `n` to
//! the activation `a` of a muscle.
//!
//! One parameterised system of four states per muscle, `(e, a, f, x)`:
//!
//! ```text
//! tau_e de/dt = -e + D,   D = g n^p (1 + k_f f) (1 + k_x x)      (eq. 4, generalised)
//! tau_a da/dt = -a + e                                          (eq. 4)
//! tau_f df/dt = -f + n                                          (facilitation)
//! tau_x dx/dt = -x + n / (n + n_x)                              (augmentation)
//! ```
//!
//! The seed's eq. (4) is the default: `p = 2` (computed as `n * n`), `g = 1`,
//! `k_f = k_x = 0`, and the facilitation and augmentation states frozen at 0
//! (their rates are multiplied by `1 / tau = 0` when absent), so the seed's
//! numbers come out bit for bit. A variant is a choice of parameters, not a
//! branch in the model: the per-muscle exponent (Jorge-Rivera et al. 1998:
//! gm4 facilitates little, gm6 strongly), a facilitation state with its own
//! time constant (under 1 s: Stein et al. 2006), an augmentation state that
//! carries over from one burst to the next (seconds: Stein et al. 2006) and
//! whose drive saturates in `n` so that it hardly depends on the train
//! frequency (as observed), and a gain `g`. Modulators act on the muscle by
//! scaling these ([`Modulation`]).

use crate::{ActivationError, positive};
use lanes::{F64s, Real, gather};
use serde::{Deserialize, Serialize};

/// Number of activation states per muscle.
pub const N_ACT: usize = 4;
/// Index of the electrical activity `e` in an [`ActivationState`].
pub const E: usize = 0;
/// Index of the activation `a`.
pub const A: usize = 1;
/// Index of the facilitation state `f`.
pub const F: usize = 2;
/// Index of the augmentation state `x`.
pub const X: usize = 3;

/// `(e, a, f, x)`, all dimensionless; zero at rest.
pub type ActivationState<T = f64> = [T; N_ACT];

/// A facilitation state: `tau df/dt = -f + n`, multiplying the drive by `1 + gain f`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Facilitation {
    /// `k_f`, dimensionless (per unit of `n`).
    pub gain: f64,
    /// `tau_f`, s.
    pub tau: f64,
}

/// An augmentation state: `tau dx/dt = -x + n / (n + half_drive)`,
/// multiplying the drive by `1 + gain x`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Augmentation {
    /// `k_x`, dimensionless.
    pub gain: f64,
    /// `tau_x`, s.
    pub tau: f64,
    /// `n_x`: the drive at which the augmentation's input is half its
    /// maximum (small: nearly independent of the train frequency).
    pub half_drive: f64,
}

/// Parameters of the transform of one muscle (units s; the rest dimensionless).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActivationParams {
    /// `tau_a`: activation (calcium) time constant, s.
    pub tau_a: f64,
    /// `tau_e`: electrical activity time constant, s.
    pub tau_e: f64,
    /// Exponent `p` of the drive, `n^p` (the seed: 2, for strong
    /// facilitation; 1 is no facilitation). Assumed.
    #[serde(default = "seed_exponent")]
    pub facilitation: f64,
    /// Gain `g` on the drive (default 1; modulators change it).
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub gain: f64,
    /// A facilitation state (default none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub facilitation_state: Option<Facilitation>,
    /// An augmentation state (default none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub augmentation: Option<Augmentation>,
}

fn seed_exponent() -> f64 {
    2.0
}

fn one() -> f64 {
    1.0
}

fn is_one(v: &f64) -> bool {
    *v == 1.0
}

impl ActivationParams {
    /// The seed's eq. (4) with time constants `tau_a`, `tau_e` (s).
    pub fn seed(tau_a: f64, tau_e: f64) -> Self {
        Self {
            tau_a,
            tau_e,
            facilitation: 2.0,
            gain: 1.0,
            facilitation_state: None,
            augmentation: None,
        }
    }

    /// Validates into the dynamics; errors name `activation.<key>`.
    pub fn build(&self) -> Result<Activation, ActivationError> {
        positive("activation.tau_a", self.tau_a)?;
        positive("activation.tau_e", self.tau_e)?;
        positive("activation.facilitation", self.facilitation)?;
        positive("activation.gain", self.gain)?;
        let (fac_gain, inv_tau_f) = match self.facilitation_state {
            None => (0.0, 0.0),
            Some(s) => {
                non_negative("activation.facilitation_state.gain", s.gain)?;
                positive("activation.facilitation_state.tau", s.tau)?;
                (s.gain, 1.0 / s.tau)
            }
        };
        let (aug_gain, inv_tau_x, aug_half) = match self.augmentation {
            None => (0.0, 0.0, 1.0),
            Some(s) => {
                non_negative("activation.augmentation.gain", s.gain)?;
                positive("activation.augmentation.tau", s.tau)?;
                positive("activation.augmentation.half_drive", s.half_drive)?;
                (s.gain, 1.0 / s.tau, s.half_drive)
            }
        };
        Ok(Activation {
            inv_tau_a: 1.0 / self.tau_a,
            inv_tau_e: 1.0 / self.tau_e,
            facilitation: self.facilitation,
            gain: self.gain,
            fac_gain,
            inv_tau_f,
            aug_gain,
            inv_tau_x,
            aug_half,
        })
    }

    /// These parameters with `patch`'s values where it has them.
    pub fn patched(&self, patch: &ActivationPatch) -> Self {
        Self {
            tau_a: patch.tau_a.unwrap_or(self.tau_a),
            tau_e: patch.tau_e.unwrap_or(self.tau_e),
            facilitation: patch.facilitation.unwrap_or(self.facilitation),
            gain: patch.gain.unwrap_or(self.gain),
            facilitation_state: patch.facilitation_state.or(self.facilitation_state),
            augmentation: patch.augmentation.or(self.augmentation),
        }
    }

    /// These parameters under a modulator's action on the muscle.
    pub fn modulated(&self, m: &Modulation) -> Self {
        Self {
            tau_a: self.tau_a * m.tau_a,
            tau_e: self.tau_e * m.tau_e,
            facilitation: self.facilitation * m.facilitation,
            gain: self.gain * m.gain,
            ..*self
        }
    }
}

/// Per-muscle changes of [`ActivationParams`]: each key that is given
/// replaces the common value (`[muscle_activation.gm4]` in a model file).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActivationPatch {
    /// `tau_a`, s.
    pub tau_a: Option<f64>,
    /// `tau_e`, s.
    pub tau_e: Option<f64>,
    /// The exponent `p`.
    pub facilitation: Option<f64>,
    /// The gain `g`.
    pub gain: Option<f64>,
    /// A facilitation state.
    pub facilitation_state: Option<Facilitation>,
    /// An augmentation state.
    pub augmentation: Option<Augmentation>,
}

/// What a modulator does to a muscle: factors on the gain, the exponent and
/// the time constants (1: no change). A gain with a smaller exponent acts
/// more strongly at low than at high frequency (proctolin on gm4,
/// Jorge-Rivera et al. 1998); a larger exponent the reverse (dopamine,
/// serotonin); `tau_a < 1` shortens relaxation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Modulation {
    /// Factor on the gain `g`.
    #[serde(default = "one")]
    pub gain: f64,
    /// Factor on the exponent `p`.
    #[serde(default = "one")]
    pub facilitation: f64,
    /// Factor on `tau_a`.
    #[serde(default = "one")]
    pub tau_a: f64,
    /// Factor on `tau_e`.
    #[serde(default = "one")]
    pub tau_e: f64,
}

impl Default for Modulation {
    fn default() -> Self {
        Self {
            gain: 1.0,
            facilitation: 1.0,
            tau_a: 1.0,
            tau_e: 1.0,
        }
    }
}

impl Modulation {
    /// Both modulations at once: the factors multiplied.
    pub fn and(&self, o: &Modulation) -> Modulation {
        Modulation {
            gain: self.gain * o.gain,
            facilitation: self.facilitation * o.facilitation,
            tau_a: self.tau_a * o.tau_a,
            tau_e: self.tau_e * o.tau_e,
        }
    }

    /// Checks every factor is finite and positive; errors name `prefix.<key>`.
    pub fn validate(&self, prefix: &str) -> Result<(), ActivationError> {
        for (k, v) in [
            ("gain", self.gain),
            ("facilitation", self.facilitation),
            ("tau_a", self.tau_a),
            ("tau_e", self.tau_e),
        ] {
            positive(&format!("{prefix}.{k}"), v)?;
        }
        Ok(())
    }
}

/// The transform of one muscle, validated; `Activation<F64s<L>>` is L of
/// them in lanes ([`Activation::lanes`]), evaluated by the same code.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Activation<T = f64> {
    inv_tau_a: T,
    inv_tau_e: T,
    facilitation: T,
    gain: T,
    fac_gain: T,
    inv_tau_f: T,
    aug_gain: T,
    inv_tau_x: T,
    aug_half: T,
}

impl<const L: usize> Activation<F64s<L>> {
    /// L transforms side by side.
    pub fn lanes(a: &[Activation; L]) -> Self {
        Self {
            inv_tau_a: gather(a, |a| a.inv_tau_a),
            inv_tau_e: gather(a, |a| a.inv_tau_e),
            facilitation: gather(a, |a| a.facilitation),
            gain: gather(a, |a| a.gain),
            fac_gain: gather(a, |a| a.fac_gain),
            inv_tau_f: gather(a, |a| a.inv_tau_f),
            aug_gain: gather(a, |a| a.aug_gain),
            inv_tau_x: gather(a, |a| a.inv_tau_x),
            aug_half: gather(a, |a| a.aug_half),
        }
    }
}

impl<T: Real> Activation<T> {
    /// `d(e, a, f, x)/dt` at state `s` and drive `n` (module docs).
    #[inline(always)]
    pub fn derivative(&self, s: &ActivationState<T>, n: T) -> ActivationState<T> {
        [
            (self.drive(s, n) - s[E]) * self.inv_tau_e,
            (s[E] - s[A]) * self.inv_tau_a,
            (n - s[F]) * self.inv_tau_f,
            (n / (n + self.aug_half) - s[X]) * self.inv_tau_x,
        ]
    }

    /// The drive `D = g n^p (1 + k_f f) (1 + k_x x)` of the electrical
    /// stage; exactly `n * n` for the seed.
    #[inline(always)]
    pub fn drive(&self, s: &ActivationState<T>, n: T) -> T {
        self.gain
            * self.facilitated(n)
            * (self.fac_gain * s[F] + 1.0)
            * (self.aug_gain * s[X] + 1.0)
    }

    /// `n^p`; `n * n` for the seed's `p = 2`.
    #[inline(always)]
    pub fn facilitated(&self, n: T) -> T {
        T::choose(
            self.facilitation.eq(T::splat(2.0)),
            || n * n,
            || n.max(T::zero()).powf(self.facilitation),
        )
    }

    /// `1 / tau_a`, 1/s.
    #[inline(always)]
    pub fn inv_tau_a(&self) -> T {
        self.inv_tau_a
    }
}

impl Activation {
    /// The Jacobian `d(ds/dt)/ds` (row: rate, column: state), exact.
    pub fn partials(&self, s: &ActivationState, n: f64) -> [[f64; N_ACT]; N_ACT] {
        let base = self.gain * self.facilitated(n);
        let d_f = base * self.fac_gain * (1.0 + self.aug_gain * s[X]);
        let d_x = base * (1.0 + self.fac_gain * s[F]) * self.aug_gain;
        [
            [
                -self.inv_tau_e,
                0.0,
                d_f * self.inv_tau_e,
                d_x * self.inv_tau_e,
            ],
            [self.inv_tau_a, -self.inv_tau_a, 0.0, 0.0],
            [0.0, 0.0, -self.inv_tau_f, 0.0],
            [0.0, 0.0, 0.0, -self.inv_tau_x],
        ]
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

fn non_negative(name: &str, value: f64) -> Result<(), ActivationError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ActivationError::InvalidParameter {
            name: name.to_owned(),
            value,
            rule: "must be finite and >= 0",
        })
    }
}
