//! Eq. (3): the exponential spring of the series and parallel elastic elements
//! and of the connective tissues.

/// `f(l) = k1 (exp(k2 (l - l0) / l0) - 1)` for `l >= l0`, zero below (eq. 3).
///
/// `l0` in mm, `k1` in mN, `k2` dimensionless. Validated by
/// [`crate::SpringParams::build`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExpSpring {
    pub(crate) rest_length: f64,
    pub(crate) k1: f64,
    pub(crate) k2: f64,
    /// `k2 / l0`, kept so that the hot path multiplies instead of dividing.
    pub(crate) gain: f64,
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

    /// Tension at length `l` (mm), mN; never negative.
    #[inline]
    pub fn force(&self, l: f64) -> f64 {
        if l >= self.rest_length {
            self.k1 * (self.gain * (l - self.rest_length)).exp_m1()
        } else {
            0.0
        }
    }

    /// `df/dl` at length `l`, mN/mm.
    #[inline]
    pub fn stiffness(&self, l: f64) -> f64 {
        self.stiffness_at_force(l, self.force(l))
    }

    /// `df/dl` at length `l` where the force `f = force(l)` is known: eq. (3)
    /// gives `(k2 / l0) (f + k1)` above the rest length, with no exponential.
    #[inline]
    pub(crate) fn stiffness_at_force(&self, l: f64, f: f64) -> f64 {
        if l >= self.rest_length {
            self.gain * (f + self.k1)
        } else {
            0.0
        }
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
