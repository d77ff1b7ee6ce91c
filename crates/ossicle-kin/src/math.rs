//! Types, coordinate indices and rotations.
//!
//! Frame (seed, section 3.2): x to the animal's left, y backward, z up.
//! `theta`, `phi`, `psi` rotate about x, y, z. A three-angle orientation is
//! `R = Rx(theta) Ry(phi) Rz(psi)` (rotate about z first, then y, then x, all
//! about the fixed world axes). All angles are absolute (world-frame), as in
//! eq. (5); at `Theta = 0` every body frame is aligned with the world.

use lanes::Real;
use nalgebra::{
    ClosedAddAssign, ClosedMulAssign, ClosedSubAssign, Matrix3, RealField, SVector, Vector3,
};
use num_traits::{One, Zero};
use std::ops::Neg;

/// What both the dual numbers (exact Jacobians) and the lanes
/// ([`lanes::Real`]) provide: enough to build poses ([`rot_xyz`]) once for
/// both.
pub trait Ring:
    nalgebra::Scalar
    + Copy
    + Zero
    + One
    + ClosedAddAssign
    + ClosedSubAssign
    + ClosedMulAssign
    + Neg<Output = Self>
{
}

impl<T> Ring for T where
    T: nalgebra::Scalar
        + Copy
        + Zero
        + One
        + ClosedAddAssign
        + ClosedSubAssign
        + ClosedMulAssign
        + Neg<Output = Self>
{
}

/// Dimension of the configuration, eq. (5).
pub const DOF: usize = 10;

/// The configuration `Theta` of eq. (5) (mm and rad).
pub type Config<T = f64> = SVector<T, DOF>;

/// Number of paths: seven muscles and three connective tissues.
pub const N_PATHS: usize = 10;

/// The paths, in the row order of `L_m` and `J`.
pub const PATH_NAMES: [&str; N_PATHS] = [
    "gm1", "gm2", "gm3a", "gm3c", "gm4", "gm6b", "gm9a", "ct1", "ct2", "ct3",
];

/// Index of each coordinate in `Theta`.
pub mod idx {
    /// Position of the P1-P2 joint, y, mm.
    pub const Y0: usize = 0;
    /// Position of the P1-P2 joint, z, mm.
    pub const Z0: usize = 1;
    /// P1 rotation about x.
    pub const THETA1: usize = 2;
    /// P2 rotation about x.
    pub const THETA2: usize = 3;
    /// P3 rotation about x.
    pub const THETA3: usize = 4;
    /// P4 rotation about x.
    pub const THETA4: usize = 5;
    /// P4 rotation about y.
    pub const PHI4: usize = 6;
    /// P4 rotation about z.
    pub const PSI4: usize = 7;
    /// P5 rotation about x.
    pub const THETA5: usize = 8;
    /// P5 rotation about y.
    pub const PHI5: usize = 9;
    /// Coordinate names, for tables and CSV headers.
    pub const NAMES: [&str; super::DOF] = [
        "y0", "z0", "theta1", "theta2", "theta3", "theta4", "phi4", "psi4", "theta5", "phi5",
    ];
    /// True for the two translations.
    pub fn is_translation(i: usize) -> bool {
        i < 2
    }
    /// True for the coordinates of the medial tooth (P1-P3), which the left
    /// and right muscles of a pair both act on.
    pub fn is_medial(i: usize) -> bool {
        i < 5
    }
}

/// Number of bodies: the carapace and the five moving pieces P1-P5.
pub const N_BODIES: usize = 6;

/// A rigid piece, or the carapace (fixed in space).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Body {
    /// The carapace: fixed.
    Carapace,
    /// Base of the medial tooth (ossicles I, II).
    P1,
    /// Main body of the medial tooth (VII).
    P2,
    /// Medial cusp and V-shaped dorsal lever (VI).
    P3,
    /// L-shaped lateral plate with the lateral cusp (III, IV, V).
    P4,
    /// Rod (XIV).
    P5,
}

impl Body {
    /// All bodies, in index order.
    pub const ALL: [Body; N_BODIES] = [
        Body::Carapace,
        Body::P1,
        Body::P2,
        Body::P3,
        Body::P4,
        Body::P5,
    ];

    /// Index into pose arrays.
    pub fn index(self) -> usize {
        self as usize
    }

    /// Name as written in configs.
    pub fn name(self) -> &'static str {
        match self {
            Body::Carapace => "carapace",
            Body::P1 => "P1",
            Body::P2 => "P2",
            Body::P3 => "P3",
            Body::P4 => "P4",
            Body::P5 => "P5",
        }
    }

    /// Parses a config name.
    pub fn from_name(name: &str) -> Option<Body> {
        Body::ALL.into_iter().find(|b| b.name() == name)
    }

    /// True for the medial pieces, which move in the y-z plane.
    pub fn is_medial(self) -> bool {
        matches!(self, Body::P1 | Body::P2 | Body::P3)
    }

    /// True for the lateral pieces (left side modelled, right side mirrored).
    pub fn is_lateral(self) -> bool {
        matches!(self, Body::P4 | Body::P5)
    }
}

/// `f64` constant into any real scalar.
#[inline]
pub fn c<T: RealField>(x: f64) -> T {
    T::from_subset(&x)
}

/// The mirror image through the midline (x -> -x).
#[inline]
pub fn mirror<T: Ring>(p: &Vector3<T>) -> Vector3<T> {
    Vector3::new(-p.x, p.y, p.z)
}

/// fdlibm's constants of [`fast_sin_cos`], digit for digit: pi/2 split for
/// Cody-Waite reduction, and the sine and cosine kernels' coefficients.
#[allow(clippy::excessive_precision, missing_docs)]
pub mod fdlibm {
    pub const PIO2_1: f64 = 1.570_796_326_734_125_614_17e0;
    pub const PIO2_1T: f64 = 6.077_100_506_506_192_249_32e-11;
    pub const S: [f64; 6] = [
        -1.666_666_666_666_663_243_48e-1,
        8.333_333_333_322_489_461_24e-3,
        -1.984_126_982_985_794_931_34e-4,
        2.755_731_370_707_006_767_89e-6,
        -2.505_076_025_340_686_341_95e-8,
        1.589_690_995_211_550_102_21e-10,
    ];
    pub const C: [f64; 6] = [
        4.166_666_666_666_660_190_37e-2,
        -1.388_888_888_887_410_957_49e-3,
        2.480_158_728_947_672_941_78e-5,
        -2.755_731_435_139_066_330_35e-7,
        2.087_572_321_298_174_827_90e-9,
        -1.135_964_755_778_819_482_65e-11,
    ];
}

/// `(sin x, cos x)` without libm calls, for `f64` or lanes of it (the same
/// operations lane by lane, the quadrant chosen by selects): Cody-Waite reduction to
/// `[-pi/4, pi/4]` (fdlibm's split of pi/2, exact for the multiples used) and
/// fdlibm's minimax kernels there (degree 13 for sin, 14 for cos; within a
/// few ulp of the correctly rounded value, see the property test).
/// Arguments beyond `|x| > 1e5` fall back to the standard library. Used on
/// the hot path ([`crate::Skeleton::lengths_and_jacobian`]).
#[allow(clippy::excessive_precision)]
#[inline(always)]
pub fn fast_sin_cos<T: Real>(x: T) -> (T, T) {
    let small = x.abs().lt(T::splat(1e5));
    if T::LANES == 1 && !T::any(small) {
        return library_sin_cos(x);
    }
    use fdlibm::{C, PIO2_1, PIO2_1T, S};
    let t = x * std::f64::consts::FRAC_2_PI;
    // The nearest multiple k of pi/2, rounded half away from zero, and its
    // quadrant `k mod 4` in 0..4 (exact in floating point for |k| < 2^52).
    let kf = (t + T::select(t.ge(T::zero()), T::splat(0.5), T::splat(-0.5))).trunc_int();
    let rem = kf - (kf * 0.25).trunc_int() * 4.0;
    let quadrant = T::select(rem.lt(T::zero()), rem + 4.0, rem);
    let r = (x - kf * PIO2_1) - kf * PIO2_1T;
    let z = r * r;
    let s =
        r + r * z * ((z * ((z * ((z * ((z * ((z * S[5]) + S[4])) + S[3])) + S[2])) + S[1])) + S[0]);
    let c = (-(z * 0.5) + 1.0)
        + z * z * ((z * ((z * ((z * ((z * ((z * C[5]) + C[4])) + C[3])) + C[2])) + C[1])) + C[0]);
    let q = |k: f64| quadrant.eq(T::splat(k));
    let sin = T::select(q(0.0), s, T::select(q(1.0), c, T::select(q(2.0), -s, -c)));
    let cos = T::select(q(0.0), c, T::select(q(1.0), -s, T::select(q(2.0), -c, s)));
    if T::any(T::not(small)) {
        let (ls, lc) = library_sin_cos(x);
        return (T::select(small, sin, ls), T::select(small, cos, lc));
    }
    (sin, cos)
}

/// The standard library's sine and cosine, for arguments out of the fast
/// range: out of line, so that the optimiser cannot hoist the (speculatable)
/// library calls out of the rare branch into every lane evaluation, which it
/// did (callgrind: 13 % of four lanes' time in `sincos`).
#[cold]
#[inline(never)]
fn library_sin_cos<T: Real>(x: T) -> (T, T) {
    x.sin_cos()
}

/// `Rx(a) Ry(b) Rz(c)` from the sines and cosines of the three angles.
#[inline(always)]
pub fn rot_xyz<T: Ring>((sx, cx): (T, T), (sy, cy): (T, T), (sz, cz): (T, T)) -> Matrix3<T> {
    Matrix3::new(
        cy * cz,
        -cy * sz,
        sy,
        sx * sy * cz + cx * sz,
        cx * cz - sx * sy * sz,
        -sx * cy,
        sx * sz - cx * sy * cz,
        cx * sy * sz + sx * cz,
        cx * cy,
    )
}
