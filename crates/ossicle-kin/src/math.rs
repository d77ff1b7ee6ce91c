//! Types, coordinate indices and rotations.
//!
//! Frame (seed, section 3.2): x to the animal's left, y backward, z up.
//! `theta`, `phi`, `psi` rotate about x, y, z. A three-angle orientation is
//! `R = Rx(theta) Ry(phi) Rz(psi)` (rotate about z first, then y, then x, all
//! about the fixed world axes). All angles are absolute (world-frame), as in
//! eq. (5); at `Theta = 0` every body frame is aligned with the world.

use nalgebra::{Matrix3, RealField, SVector, Vector3};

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
    pub const NAMES: [&str; 10] = [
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
    pub const ALL: [Body; 6] = [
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

/// Rotation about x by `a`.
#[inline]
pub fn rot_x<T: RealField + Copy>(a: T) -> Matrix3<T> {
    let (s, co) = a.sin_cos();
    let (o, l) = (T::zero(), T::one());
    Matrix3::new(l, o, o, o, co, -s, o, s, co)
}

/// Rotation about y by `a`.
#[inline]
pub fn rot_y<T: RealField + Copy>(a: T) -> Matrix3<T> {
    let (s, co) = a.sin_cos();
    let (o, l) = (T::zero(), T::one());
    Matrix3::new(co, o, s, o, l, o, -s, o, co)
}

/// Rotation about z by `a`.
#[inline]
pub fn rot_z<T: RealField + Copy>(a: T) -> Matrix3<T> {
    let (s, co) = a.sin_cos();
    let (o, l) = (T::zero(), T::one());
    Matrix3::new(co, -s, o, s, co, o, o, o, l)
}

/// The mirror image through the midline (x -> -x).
#[inline]
pub fn mirror<T: RealField + Copy>(p: &Vector3<T>) -> Vector3<T> {
    Vector3::new(-p.x, p.y, p.z)
}
