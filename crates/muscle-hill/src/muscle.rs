//! The muscle state derivative of section 3.1, and the passive connective tissue.

use crate::{ExpSpring, ForceVelocity, MuscleError, force_length, force_length_slope};
use lanes::{F64s, Real, gather};

/// A validated Hill muscle (build it from [`crate::HillParams`]).
///
/// The state is the CE length `l_c`; the total length `l_m` comes from the
/// skeleton (or is held fixed in an isometric experiment), the activation `a`
/// from the activation dynamics (eq. 4). `HillMuscle<F64s<L>>` is L muscles
/// in lanes ([`HillMuscle::lanes`]), evaluated by the same code.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HillMuscle<T = f64> {
    pub(crate) f_max: T,
    pub(crate) l_c0: T,
    pub(crate) v0: T,
    pub(crate) gamma: T,
    pub(crate) fv: ForceVelocity<T>,
    pub(crate) se: ExpSpring<T>,
    pub(crate) pe: ExpSpring<T>,
    /// Floor on the denominator of `f_c / f_0`, mN.
    pub(crate) f0_floor: T,
}

impl<const L: usize> HillMuscle<F64s<L>> {
    /// L muscles side by side.
    pub fn lanes(m: &[HillMuscle; L]) -> Self {
        Self {
            f_max: gather(m, |m| m.f_max),
            l_c0: gather(m, |m| m.l_c0),
            v0: gather(m, |m| m.v0),
            gamma: gather(m, |m| m.gamma),
            fv: ForceVelocity::lanes(&m.map(|m| m.fv)),
            se: ExpSpring::lanes(&m.map(|m| m.se)),
            pe: ExpSpring::lanes(&m.map(|m| m.pe)),
            f0_floor: gather(m, |m| m.f0_floor),
        }
    }
}

/// Everything about a muscle at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MuscleState<T = f64> {
    /// Output tension `f_m = f_s(l_m - l_c)`, mN.
    pub tension: T,
    /// CE force `f_c = f_s - f_p`, mN.
    pub ce_force: T,
    /// Isometric CE force `f_0(l_c, a)` of eq. (2), mN.
    pub isometric_force: T,
    /// CE shortening speed `v_c = -dl_c/dt`, mm/s.
    pub shortening_speed: T,
}

/// [`HillMuscle::evaluate`]'s state with the values behind it.
struct Parts<T> {
    state: MuscleState<T>,
    /// PE force `f_p(l_c)`, mN.
    f_pe: T,
    /// Normalised force-length factor of eq. (2).
    fl: T,
    /// Force ratio of the regularised eq. (1).
    r: T,
}

/// Partial derivatives of a muscle's outputs in its inputs, for the Jacobian
/// that linearly implicit integrators need.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MusclePartials<T = f64> {
    /// `d tension / d l_m` (the SE stiffness; `d tension / d l_c` is its negative), mN/mm.
    pub tension_dl: T,
    /// `d v_c / d l_m`, 1/s.
    pub speed_dl: T,
    /// `d v_c / d l_c`, 1/s.
    pub speed_dlc: T,
    /// `d v_c / d a`, mm/s.
    pub speed_da: T,
}

impl<T: Real> HillMuscle<T> {
    /// Eq. (2): isometric CE force at CE length `l_c` and activation `a`, mN.
    #[inline]
    pub fn isometric_force(&self, l_c: T, a: T) -> T {
        self.f_max * force_length(l_c / self.l_c0, self.gamma) * a.max(T::zero())
    }

    /// Output tension `f_s(l_m - l_c)`, mN.
    #[inline]
    pub fn tension(&self, l_m: T, l_c: T) -> T {
        self.se.force(l_m - l_c)
    }

    /// The state derivative of section 3.1: `l_s = l_m - l_c`, `f_m = f_s(l_s)`,
    /// `f_c = f_m - f_p(l_c)`, `v_c` from the regularised inverse of eq. (1).
    ///
    /// Regularisation: the force ratio is `r = 1 + (f_c - f_0) / max(f_0, floor)`,
    /// which is `f_c / f_0` whenever `f_0 >= floor` and keeps the isometric
    /// point `f_c = f_0` (so a passive muscle relaxes to `f_c = 0`) with a bounded
    /// slope when activation or force-length vanish.
    #[inline(always)]
    pub fn evaluate(&self, l_m: T, l_c: T, a: T) -> MuscleState<T> {
        self.parts(l_m, l_c, a).state
    }

    /// [`HillMuscle::evaluate`] with the intermediate values its partials need.
    #[inline(always)]
    fn parts(&self, l_m: T, l_c: T, a: T) -> Parts<T> {
        let tension = self.se.force(l_m - l_c);
        let f_pe = self.pe.force(l_c);
        let ce_force = tension - f_pe;
        let fl = force_length(l_c / self.l_c0, self.gamma);
        let f0 = self.f_max * fl * a.max(T::zero());
        let r = (ce_force - f0) / f0.max(self.f0_floor) + 1.0;
        Parts {
            state: MuscleState {
                tension,
                ce_force,
                isometric_force: f0,
                shortening_speed: self.v0 * self.fv.speed(r),
            },
            f_pe,
            fl,
            r,
        }
    }

    /// [`HillMuscle::evaluate`] and its exact partial derivatives in `l_m`, `l_c` and `a`.
    #[inline(always)]
    pub fn evaluate_with_partials(
        &self,
        l_m: T,
        l_c: T,
        a: T,
    ) -> (MuscleState<T>, MusclePartials<T>) {
        let Parts { state, f_pe, fl, r } = self.parts(l_m, l_c, a);
        let k_se = self.se.stiffness_at_force(l_m - l_c, state.tension);
        let k_pe = self.pe.stiffness_at_force(l_c, f_pe);
        let f0 = state.isometric_force;
        let zero = T::zero();
        let a_pos = a.max(zero);
        let df0 = self.f_max * force_length_slope(l_c / self.l_c0, self.gamma) * a_pos / self.l_c0;
        // df0/da: zero where the activation is clipped, the right-hand
        // derivative at a = 0 (activations rise from 0).
        let df0_da = T::select(a.ge(zero), self.f_max * fl, zero);
        let above = f0.gt(self.f0_floor);
        let (d, dd, dd_da) = (
            T::select(above, f0, self.f0_floor),
            T::select(above, df0, zero),
            T::select(above, df0_da, zero),
        );
        let v_r = self.v0 * self.fv.speed_slope(r);
        let dr_dl = k_se / d;
        let dr_dlc = ((-k_se - k_pe - df0) - (r - 1.0) * dd) / d;
        let dr_da = (-df0_da - (r - 1.0) * dd_da) / d;
        (
            state,
            MusclePartials {
                tension_dl: k_se,
                speed_dl: v_r * dr_dl,
                speed_dlc: v_r * dr_dlc,
                speed_da: v_r * dr_da,
            },
        )
    }
}

impl HillMuscle {
    /// Maximal isometric force, mN.
    pub fn f_max(&self) -> f64 {
        self.f_max
    }

    /// CE rest length, mm.
    pub fn l_c0(&self) -> f64 {
        self.l_c0
    }

    /// Maximal shortening speed, mm/s.
    pub fn v0(&self) -> f64 {
        self.v0
    }

    /// The force-velocity curve (eq. 1).
    pub fn force_velocity(&self) -> &ForceVelocity {
        &self.fv
    }

    /// The series elastic element (eq. 3).
    pub fn series(&self) -> &ExpSpring {
        &self.se
    }

    /// The parallel elastic element (eq. 3).
    pub fn parallel(&self) -> &ExpSpring {
        &self.pe
    }

    /// Total length at which CE and SE are both at rest, `l_c0 + l_s0`, mm.
    pub fn rest_length(&self) -> f64 {
        self.l_c0 + self.se.rest_length
    }

    /// `dl_c/dt = -v_c` (section 3.1), mm/s.
    #[inline]
    pub fn ce_length_rate(&self, l_m: f64, l_c: f64, a: f64) -> f64 {
        -self.evaluate(l_m, l_c, a).shortening_speed
    }

    /// `d(dl_c/dt)/dl_c` at fixed `l_m` and `a`, 1/s: the CE's own eigenvalue,
    /// whose size bounds the explicit step (RK4 is stable for `|lambda| dt < 2.78`).
    pub fn ce_eigenvalue(&self, l_m: f64, l_c: f64, a: f64) -> f64 {
        let h = 1e-7 * self.l_c0;
        (self.ce_length_rate(l_m, l_c + h, a) - self.ce_length_rate(l_m, l_c - h, a)) / (2.0 * h)
    }

    /// The CE length at which the muscle is in equilibrium (`f_c = f_0`) at
    /// total length `l_m` and constant activation `a`: bisection on
    /// `g(l_c) = f_s(l_m - l_c) - f_p(l_c) - f_0(l_c, a)` over `[0, l_m - l_s0]`,
    /// then Newton polishing inside the bracket.
    ///
    /// With `a = 0` (the passive equilibrium) `g` is strictly decreasing where
    /// it is non-zero, so the root is unique; if SE and PE are both slack it is
    /// `l_m - l_s0`, the length at which the SE just becomes taut.
    pub fn equilibrium_ce_length(&self, l_m: f64, a: f64) -> Result<f64, MuscleError> {
        let l_s0 = self.se.rest_length;
        if !(l_m.is_finite() && l_m > l_s0) {
            return Err(MuscleError::NoEquilibrium { l_m, l_s0 });
        }
        let g =
            |l_c: f64| self.se.force(l_m - l_c) - self.pe.force(l_c) - self.isometric_force(l_c, a);
        let (mut lo, mut hi) = (0.0, l_m - l_s0);
        if g(hi) >= 0.0 {
            return Ok(hi);
        }
        while hi - lo > 1e-10 * l_m {
            let mid = 0.5 * (lo + hi);
            if g(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        // Newton polishing, kept inside the bracket.
        let mut x = 0.5 * (lo + hi);
        for _ in 0..3 {
            let h = 1e-8 * self.l_c0;
            let slope = (g(x + h) - g(x - h)) / (2.0 * h);
            if slope == 0.0 || !slope.is_finite() {
                break;
            }
            let next = x - g(x) / slope;
            if !(next > lo - 1e-9 * l_m && next < hi + 1e-9 * l_m) {
                break;
            }
            x = next;
        }
        Ok(x)
    }
}

/// A connective tissue: a muscle without contractile element, a passive
/// exponential spring (eq. 3). Build it with [`crate::SpringParams::build_tissue`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConnectiveTissue<T = f64> {
    pub(crate) spring: ExpSpring<T>,
}

impl<const L: usize> ConnectiveTissue<F64s<L>> {
    /// L tissues side by side.
    pub fn lanes(t: &[ConnectiveTissue; L]) -> Self {
        Self {
            spring: ExpSpring::lanes(&t.map(|t| t.spring)),
        }
    }
}

impl<T: Real> ConnectiveTissue<T> {
    /// Tension at length `l`, mN.
    #[inline(always)]
    pub fn tension(&self, l: T) -> T {
        self.spring.force(l)
    }

    /// `d tension / d l` at length `l`, mN/mm.
    #[inline(always)]
    pub fn stiffness(&self, l: T) -> T {
        self.spring.stiffness(l)
    }
}

impl ConnectiveTissue {
    /// The spring.
    pub fn spring(&self) -> &ExpSpring {
        &self.spring
    }
}
