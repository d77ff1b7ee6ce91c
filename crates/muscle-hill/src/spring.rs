//! Eq. (3): the exponential spring of the series and parallel elastic elements
//! and of the connective tissues.

use lanes::{F64s, Real, gather};

/// `f(l) = k1 (exp(k2 (l - l0) / l0) - 1)` for `l >= l0`, zero below (eq. 3).
///
/// `l0` in mm, `k1` in mN, `k2` dimensionless. Validated by
/// [`crate::SpringParams::build`].
///
/// Generic over the scalar: `ExpSpring<F64s<L>>` is L springs in lanes
/// ([`ExpSpring::lanes`]), evaluated by the same code.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExpSpring<T = f64> {
    pub(crate) rest_length: T,
    pub(crate) k1: T,
    pub(crate) k2: T,
    /// `k2 / l0`, kept so that the hot path multiplies instead of dividing.
    pub(crate) gain: T,
}

impl<const L: usize> ExpSpring<F64s<L>> {
    /// L springs side by side.
    pub fn lanes(s: &[ExpSpring; L]) -> Self {
        Self {
            rest_length: gather(s, |s| s.rest_length),
            k1: gather(s, |s| s.k1),
            k2: gather(s, |s| s.k2),
            gain: gather(s, |s| s.gain),
        }
    }
}

impl<T: Real> ExpSpring<T> {
    /// Tension at length `l` (mm), mN; never negative.
    #[inline(always)]
    pub fn force(&self, l: T) -> T {
        T::choose(
            l.ge(self.rest_length),
            || self.k1 * (self.gain * (l - self.rest_length)).exp_m1(),
            T::zero,
        )
    }

    /// `df/dl` at length `l`, mN/mm.
    #[inline]
    pub fn stiffness(&self, l: T) -> T {
        self.stiffness_at_force(l, self.force(l))
    }

    /// `df/dl` at length `l` where the force `f = force(l)` is known: eq. (3)
    /// gives `(k2 / l0) (f + k1)` above the rest length, with no exponential.
    #[inline(always)]
    pub(crate) fn stiffness_at_force(&self, l: T, f: T) -> T {
        T::choose(
            l.ge(self.rest_length),
            || self.gain * (f + self.k1),
            T::zero,
        )
    }
}

impl ExpSpring {
    /// Rest (slack) length `l0`, mm.
    pub fn rest_length(&self) -> f64 {
        self.rest_length
    }

    /// Force scale `k1`, mN.
    pub fn k1(&self) -> f64 {
        self.k1
    }

    /// Exponential stiffness `k2`, dimensionless.
    pub fn k2(&self) -> f64 {
        self.k2
    }

    /// Length at which the tension is `f` (mN); the rest length for `f <= 0`.
    pub fn length_at(&self, f: f64) -> f64 {
        if f <= 0.0 {
            self.rest_length
        } else {
            self.rest_length * (1.0 + (f / self.k1).ln_1p() / self.k2)
        }
    }

    /// Elastic energy stored at length `l`, mN mm (the integral of the force from `l0`).
    pub fn energy(&self, l: f64) -> f64 {
        if l >= self.rest_length {
            let x = self.k2 * (l - self.rest_length) / self.rest_length;
            self.k1 * (self.rest_length / self.k2 * x.exp_m1() - (l - self.rest_length))
        } else {
            0.0
        }
    }
}
