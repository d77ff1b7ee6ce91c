//! The Hill-type muscle of the seed (Doya, Boyle & Selverston 1993, section 3.1).
//!
//! A muscle is a contractile element (CE) in parallel with a parallel elastic
//! element (PE), both in series with a series elastic element (SE):
//!
//! * [`force_velocity`]: eq. (1), CE force against shortening speed, and its
//!   regularised inverse;
//! * [`force_length`]: eq. (2), isometric CE force against CE length and activation;
//! * [`ExpSpring`]: eq. (3), the exponential spring used for SE, PE and the
//!   connective tissues;
//! * [`HillMuscle`]: the CE-length state derivative exactly as section 3.1 describes it;
//! * [`ConnectiveTissue`]: a muscle without CE, a passive exponential spring.
//!
//! Units: millimetres, millinewtons, seconds throughout.

mod error;
pub mod force_velocity;
mod muscle;
mod params;
mod spring;

pub use error::MuscleError;
pub use force_velocity::ForceVelocity;
pub use lanes::{F64s, Real};
pub use muscle::{ConnectiveTissue, HillMuscle, MusclePartials, MuscleState};
pub use params::{ForceVelocityParams, HillParams, Regularisation, SpringParams};
pub use spring::ExpSpring;

/// Eq. (2): normalised isometric force `f_0 / (f_max a)` at normalised CE length
/// `x = l_c / l_c0`.
///
/// `x^2 (gamma - x) / (gamma - 1)` on `0 < x < gamma`, zero elsewhere. The seed
/// writes the domain as `0 < l_c < gamma`; it is read as `0 < l_c / l_c0 < gamma`,
/// so that the curve peaks at exactly 1 at `x = 1` when `gamma = 1.5`.
#[inline(always)]
pub fn force_length<T: Real>(x: T, gamma: T) -> T {
    T::choose(
        T::and(x.gt(T::zero()), x.lt(gamma)),
        || x * x * (gamma - x) / (gamma - 1.0),
        T::zero,
    )
}

/// `d force_length / dx`, the slope of eq. (2) in the normalised CE length.
#[inline(always)]
pub fn force_length_slope<T: Real>(x: T, gamma: T) -> T {
    T::choose(
        T::and(x.gt(T::zero()), x.lt(gamma)),
        || x * (gamma * 2.0 - x * 3.0) / (gamma - 1.0),
        T::zero,
    )
}
