//! Eq. (1): the CE force-velocity relation and its regularised inverse.
//!
//! Speeds are normalised by the maximal shortening speed, `u = v_c / v0`
//! (positive = shortening), forces by the isometric force, `r = f_c / f_0`.
//!
//! The inverse `u(r)` is what the simulation needs (section 3.1). It is
//! singular: the shortening branch has a pole at `r = -alpha`, the lengthening
//! branch an asymptote at `r = 1 + beta (1 + alpha)` (1.375 for the seed's
//! values). The regularised curve used here equals eq. (1) **exactly** for
//! `u_len <= u <= 1` (that is `0 <= r <= r_hi`), where `u_len = -lengthening_limit`
//! is a stated lengthening speed, and continues it by straight lines of the
//! matching slope outside that range. It is therefore C1, strictly decreasing
//! and finite for every finite input, and [`ForceVelocity::ratio`] and
//! [`ForceVelocity::speed`] are exact inverses of each other everywhere.

use crate::MuscleError;
use crate::params::positive;
use lanes::{F64s, Real, gather};

/// The seed's force-velocity constants and the regularisation limits
/// (generic over the scalar, as [`crate::ExpSpring`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceVelocity<T = f64> {
    alpha: T,
    beta: T,
    /// Normalised lengthening speed (negative) where the exact curve ends.
    u_len: T,
    /// Force ratio at `u_len`.
    r_hi: T,
    /// `du/dr` beyond `r_hi` (negative).
    slope_hi: T,
    /// `du/dr` below `r = 0` (negative): `-(1 + 1/alpha)`.
    slope_lo: T,
}

impl<const L: usize> ForceVelocity<F64s<L>> {
    /// L curves side by side.
    pub fn lanes(c: &[ForceVelocity; L]) -> Self {
        Self {
            alpha: gather(c, |c| c.alpha),
            beta: gather(c, |c| c.beta),
            u_len: gather(c, |c| c.u_len),
            r_hi: gather(c, |c| c.r_hi),
            slope_hi: gather(c, |c| c.slope_hi),
            slope_lo: gather(c, |c| c.slope_lo),
        }
    }
}

impl<T: Real> ForceVelocity<T> {
    /// The regularised inverse `u(r)`: normalised shortening speed at force ratio `r`.
    #[inline(always)]
    pub fn speed(&self, r: T) -> T {
        let a = self.alpha;
        let one = T::one();
        T::choose(
            r.le(one),
            || {
                T::choose(
                    r.ge(T::zero()),
                    || (one - r) / (one + r / a),
                    || one + self.slope_lo * r,
                )
            },
            || {
                T::choose(
                    r.le(self.r_hi),
                    || {
                        let s = (r - 1.0) / self.beta;
                        -s * self.beta * a / (a + 1.0 - s)
                    },
                    || self.u_len + self.slope_hi * (r - self.r_hi),
                )
            },
        )
    }

    /// `du/dr` of the regularised inverse (negative everywhere).
    #[inline(always)]
    pub fn speed_slope(&self, r: T) -> T {
        let a = self.alpha;
        let one = T::one();
        T::choose(
            r.lt(T::zero()),
            || self.slope_lo,
            || {
                T::choose(
                    r.le(one),
                    || -(one + one / a) / (one + r / a).powi(2),
                    || {
                        T::choose(
                            r.le(self.r_hi),
                            || {
                                let s = (r - 1.0) / self.beta;
                                -a * (a + 1.0) / (a + 1.0 - s).powi(2)
                            },
                            || self.slope_hi,
                        )
                    },
                )
            },
        )
    }
}

impl ForceVelocity {
    /// Builds the curve; `lengthening_limit` is the normalised lengthening
    /// speed `|u|` up to which eq. (1) is followed exactly.
    pub fn new(alpha: f64, beta: f64, lengthening_limit: f64) -> Result<Self, MuscleError> {
        positive("force_velocity.alpha", alpha)?;
        positive("force_velocity.beta", beta)?;
        positive("regularisation.lengthening_limit", lengthening_limit)?;
        Ok(Self::build(alpha, beta, lengthening_limit))
    }

    /// The seed's values: alpha = 0.25, beta = 0.3, exact up to lengthening at `v0 / 2`.
    pub fn seed() -> Self {
        Self::build(0.25, 0.3, 0.5)
    }

    fn build(alpha: f64, beta: f64, lengthening_limit: f64) -> Self {
        let u_len = -lengthening_limit;
        let r_hi = seed_ratio(u_len, alpha, beta);
        // du/dr on the lengthening branch, via s = (r - 1)/beta:
        // u = -s beta alpha / (alpha + 1 - s),  du/dr = -alpha (alpha + 1) / (alpha + 1 - s)^2.
        let s = (r_hi - 1.0) / beta;
        Self {
            alpha,
            beta,
            u_len,
            r_hi,
            slope_hi: -alpha * (alpha + 1.0) / (alpha + 1.0 - s).powi(2),
            slope_lo: -(1.0 + 1.0 / alpha),
        }
    }

    /// alpha of eq. (1).
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// beta of eq. (1).
    pub fn beta(&self) -> f64 {
        self.beta
    }

    /// The lengthening asymptote of eq. (1), `1 + beta (1 + alpha)`.
    pub fn lengthening_asymptote(&self) -> f64 {
        1.0 + self.beta * (1.0 + self.alpha)
    }

    /// The range of force ratios `[0, r_hi]` on which the inverse is exact.
    pub fn exact_ratio_range(&self) -> (f64, f64) {
        (0.0, self.r_hi)
    }

    /// The range of normalised speeds `[u_len, 1]` on which the curve is exact.
    pub fn exact_speed_range(&self) -> (f64, f64) {
        (self.u_len, 1.0)
    }

    /// Largest `|du/dr|` of the regularised inverse (bounds the CE stiffness).
    pub fn max_inverse_slope(&self) -> f64 {
        self.slope_hi.abs().max(self.slope_lo.abs())
    }

    /// Eq. (1) exactly as the seed writes it: `f_c / f_0` at `u = v_c / v0`.
    #[inline]
    pub fn seed_ratio(&self, u: f64) -> f64 {
        seed_ratio(u, self.alpha, self.beta)
    }

    /// The regularised force ratio `r(u)`: eq. (1) on `[u_len, 1]`, linear outside.
    #[inline]
    pub fn ratio(&self, u: f64) -> f64 {
        if u > 1.0 {
            (u - 1.0) / self.slope_lo
        } else if u < self.u_len {
            self.r_hi + (u - self.u_len) / self.slope_hi
        } else {
            self.seed_ratio(u)
        }
    }
}

#[inline]
fn seed_ratio(u: f64, alpha: f64, beta: f64) -> f64 {
    if u >= 0.0 {
        (1.0 - u) / (1.0 + u / alpha)
    } else {
        1.0 + beta * (1.0 - (beta + u) / (beta - u / alpha))
    }
}
