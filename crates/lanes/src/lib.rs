//! The scalar the model's hot path is written over.
//!
//! [`Real`] is `f64` for one run, or [`F64s<L>`]: L parameter sets side by
//! side, integrated in lockstep (the ensemble solvers' idea: DiffEqGPU.jl,
//! diffrax's `vmap`). The right-hand side is written once, generic over it;
//! the scalar model is its one-lane case.
//!
//! Every lane of an [`F64s`] does exactly the arithmetic of `f64` (the same
//! operations in the same order, the same `exp_m1`), so a lane equals its
//! one-at-a-time run to the bit, and the piecewise parts of the model
//! (the regularised eq. 1, springs at slack, eq. 2's domain) are lane
//! selects: [`Real::choose`] evaluates both sides for lanes and one side
//! for `f64`. The lanes are plain arrays the compiler vectorises; no
//! `unsafe`, no nightly (docs/decisions.md, "SIMD lanes").

use nalgebra::Scalar;
use num_traits::{One, Zero};
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real scalar, or several side by side: what the hot path computes with.
///
/// The arithmetic traits make `nalgebra`'s vectors and matrices of it work
/// (`Vector3<T>`, `Matrix3<T> * Vector3<T>`, `tr_mul`); the mixed operators
/// with `f64` take a constant shared by every lane.
pub trait Real:
    Scalar
    + Copy
    + Default
    + Zero
    + One
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// Per-lane truth values of a comparison.
    type Mask: Copy;
    /// Number of lanes (1 for `f64`).
    const LANES: usize;

    /// Every lane `x`.
    fn splat(x: f64) -> Self;
    /// Lane `i`'s value.
    fn lane(self, i: usize) -> f64;
    /// Lanes from a function of the lane index.
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    /// Sets lane `i` to `x`.
    fn set_lane(&mut self, i: usize, x: f64);
    /// `f` applied to each lane (for what has no lane form, such as the
    /// trigonometry of an angle out of the fast range).
    #[inline(always)]
    fn map(self, mut f: impl FnMut(f64) -> f64) -> Self {
        Self::from_fn(|i| f(self.lane(i)))
    }

    /// `self < o`, lane by lane.
    fn lt(self, o: Self) -> Self::Mask;
    /// `self <= o`.
    fn le(self, o: Self) -> Self::Mask;
    /// `self > o`.
    fn gt(self, o: Self) -> Self::Mask;
    /// `self >= o`.
    fn ge(self, o: Self) -> Self::Mask;
    /// `self == o`.
    fn eq(self, o: Self) -> Self::Mask;
    /// Both masks.
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// The negation of a mask.
    fn not(m: Self::Mask) -> Self::Mask;
    /// Whether any lane of `m` is set.
    fn any(m: Self::Mask) -> bool;
    /// Whether lane `i` of `m` is set.
    fn mask_lane(m: Self::Mask, i: usize) -> bool;
    /// A mask from a function of the lane index.
    fn mask_from_fn(f: impl FnMut(usize) -> bool) -> Self::Mask;

    /// `a` where `m` holds, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// [`Real::select`] of two computed values: for `f64` only the side taken
    /// is computed (a branch, as a scalar code path writes it); lanes compute
    /// a side only if some lane takes it.
    #[inline(always)]
    fn choose(m: Self::Mask, a: impl FnOnce() -> Self, b: impl FnOnce() -> Self) -> Self {
        Self::select(m, a(), b())
    }

    /// `exp(x) - 1`, as `f64::exp_m1`.
    fn exp_m1(self) -> Self;
    /// `ln(1 + x)`, as `f64::ln_1p`.
    fn ln_1p(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// `f64::max` lane by lane (the other operand where one is NaN).
    fn max(self, o: Self) -> Self;
    /// `f64::min` lane by lane.
    fn min(self, o: Self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// `self^p`, as `f64::powf`.
    fn powf(self, p: Self) -> Self;
    /// `self^n`, as `f64::powi`.
    fn powi(self, n: i32) -> Self;
    /// Rounds toward zero, as `f64::trunc`.
    fn trunc(self) -> Self;
    /// Rounds toward zero through an integer, `x as i64 as f64`: `trunc`
    /// for `|x| < 2^63` (but +0 for -1 < x < 0), one instruction on every
    /// x86-64 where `trunc` is a library call without SSE4.1.
    fn trunc_int(self) -> Self;
    /// The largest integer not above, as `f64::floor`.
    fn floor(self) -> Self;
    /// `(sin x, cos x)` by the standard library.
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        (self.map(f64::sin), self.map(f64::cos))
    }
}

impl Real for f64 {
    type Mask = bool;
    const LANES: usize = 1;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn lane(self, _i: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        f(0)
    }
    #[inline(always)]
    fn set_lane(&mut self, _i: usize, x: f64) {
        *self = x;
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self <= o
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn ge(self, o: Self) -> bool {
        self >= o
    }
    #[inline(always)]
    fn eq(self, o: Self) -> bool {
        self == o
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a && b
    }
    #[inline(always)]
    fn not(m: bool) -> bool {
        !m
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn mask_lane(m: bool, _i: usize) -> bool {
        m
    }
    #[inline(always)]
    fn mask_from_fn(mut f: impl FnMut(usize) -> bool) -> bool {
        f(0)
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
    #[inline(always)]
    fn choose(m: bool, a: impl FnOnce() -> Self, b: impl FnOnce() -> Self) -> Self {
        if m { a() } else { b() }
    }
    #[inline(always)]
    fn exp_m1(self) -> Self {
        f64::exp_m1(self)
    }
    #[inline(always)]
    fn ln_1p(self) -> Self {
        f64::ln_1p(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        f64::max(self, o)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        f64::min(self, o)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn powf(self, p: Self) -> Self {
        f64::powf(self, p)
    }
    #[inline(always)]
    fn powi(self, n: i32) -> Self {
        f64::powi(self, n)
    }
    #[inline(always)]
    fn trunc(self) -> Self {
        f64::trunc(self)
    }
    #[inline(always)]
    fn trunc_int(self) -> Self {
        self as i64 as f64
    }
    #[inline(always)]
    fn floor(self) -> Self {
        f64::floor(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
}

/// `L` values of `f64`, one per parameter set, operated on together.
#[derive(Clone, Copy, PartialEq)]
pub struct F64s<const L: usize>(pub [f64; L]);

impl<const L: usize> Debug for F64s<L> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl<const L: usize> Default for F64s<L> {
    #[inline(always)]
    fn default() -> Self {
        Self([0.0; L])
    }
}

// Lane loops are written out (not `array::from_fn` or `map`, whose
// generic machinery the optimiser does not always see through): plain
// loops over fixed-size arrays are what the compiler vectorises.
impl<const L: usize> F64s<L> {
    #[inline(always)]
    fn each(self, f: impl Fn(f64) -> f64) -> Self {
        let mut out = self.0;
        for x in &mut out {
            *x = f(*x);
        }
        Self(out)
    }
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let mut out = self.0;
        for (x, y) in out.iter_mut().zip(o.0) {
            *x = f(*x, y);
        }
        Self(out)
    }
    #[inline(always)]
    fn test(self, o: Self, f: impl Fn(f64, f64) -> bool) -> [bool; L] {
        let mut out = [false; L];
        for (m, (a, b)) in out.iter_mut().zip(self.0.iter().zip(o.0)) {
            *m = f(*a, b);
        }
        out
    }
}

macro_rules! lane_ops {
    ($($tr:ident $f:ident $atr:ident $af:ident $op:tt;)*) => {$(
        impl<const L: usize> $tr for F64s<L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                self.zip(o, |a, b| a $op b)
            }
        }
        impl<const L: usize> $tr<f64> for F64s<L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: f64) -> Self {
                self.each(|a| a $op o)
            }
        }
        impl<const L: usize> $atr for F64s<L> {
            #[inline(always)]
            fn $af(&mut self, o: Self) {
                *self = *self $op o;
            }
        }
    )*};
}

lane_ops! {
    Add add AddAssign add_assign +;
    Sub sub SubAssign sub_assign -;
    Mul mul MulAssign mul_assign *;
    Div div DivAssign div_assign /;
}

impl<const L: usize> Neg for F64s<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.each(|a| -a)
    }
}

impl<const L: usize> Zero for F64s<L> {
    #[inline(always)]
    fn zero() -> Self {
        Self([0.0; L])
    }
    fn is_zero(&self) -> bool {
        self.0.iter().all(|x| *x == 0.0)
    }
}

impl<const L: usize> One for F64s<L> {
    #[inline(always)]
    fn one() -> Self {
        Self([1.0; L])
    }
}

impl<const L: usize> Real for F64s<L> {
    type Mask = [bool; L];
    const LANES: usize = L;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        Self([x; L])
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.0[i]
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        let mut out = [0.0; L];
        for (i, x) in out.iter_mut().enumerate() {
            *x = f(i);
        }
        Self(out)
    }
    #[inline(always)]
    fn set_lane(&mut self, i: usize, x: f64) {
        self.0[i] = x;
    }
    #[inline(always)]
    fn lt(self, o: Self) -> [bool; L] {
        self.test(o, |a, b| a < b)
    }
    #[inline(always)]
    fn le(self, o: Self) -> [bool; L] {
        self.test(o, |a, b| a <= b)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> [bool; L] {
        self.test(o, |a, b| a > b)
    }
    #[inline(always)]
    fn ge(self, o: Self) -> [bool; L] {
        self.test(o, |a, b| a >= b)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> [bool; L] {
        self.test(o, |a, b| a == b)
    }
    #[inline(always)]
    fn and(mut a: [bool; L], b: [bool; L]) -> [bool; L] {
        for i in 0..L {
            a[i] &= b[i];
        }
        a
    }
    #[inline(always)]
    fn not(mut m: [bool; L]) -> [bool; L] {
        for x in &mut m {
            *x = !*x;
        }
        m
    }
    #[inline(always)]
    fn any(m: [bool; L]) -> bool {
        m.iter().any(|x| *x)
    }
    #[inline(always)]
    fn mask_lane(m: [bool; L], i: usize) -> bool {
        m[i]
    }
    #[inline(always)]
    fn mask_from_fn(f: impl FnMut(usize) -> bool) -> [bool; L] {
        std::array::from_fn(f)
    }
    #[inline(always)]
    fn select(m: [bool; L], a: Self, mut b: Self) -> Self {
        for ((x, y), m) in b.0.iter_mut().zip(a.0).zip(m) {
            if m {
                *x = y;
            }
        }
        b
    }
    /// Only the side some lane takes is computed: both only where the
    /// lanes disagree (a spring taut in one lane, slack in another).
    #[inline(always)]
    fn choose(m: [bool; L], a: impl FnOnce() -> Self, b: impl FnOnce() -> Self) -> Self {
        if m.iter().all(|x| *x) {
            a()
        } else if m.iter().any(|x| *x) {
            Self::select(m, a(), b())
        } else {
            b()
        }
    }
    #[inline(always)]
    fn exp_m1(self) -> Self {
        self.each(f64::exp_m1)
    }
    #[inline(always)]
    fn ln_1p(self) -> Self {
        self.each(f64::ln_1p)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.each(f64::sqrt)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        self.zip(o, f64::max)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        self.zip(o, f64::min)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.each(f64::abs)
    }
    #[inline(always)]
    fn powf(self, p: Self) -> Self {
        self.zip(p, f64::powf)
    }
    #[inline(always)]
    fn powi(self, n: i32) -> Self {
        self.each(|a| a.powi(n))
    }
    #[inline(always)]
    fn trunc(self) -> Self {
        self.each(f64::trunc)
    }
    #[inline(always)]
    fn trunc_int(self) -> Self {
        self.each(|x| x as i64 as f64)
    }
    #[inline(always)]
    fn floor(self) -> Self {
        self.each(f64::floor)
    }
}

/// Lanes of a value given per lane: `[x_0, ..., x_{L-1}]` from `L` scalar
/// owners and a getter (how the lane structs gather their parameter sets).
#[inline]
pub fn gather<const L: usize, S>(items: &[S; L], f: impl Fn(&S) -> f64) -> F64s<L> {
    F64s(std::array::from_fn(|i| f(&items[i])))
}
