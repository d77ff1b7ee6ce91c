//! The hot path of the skeleton, generic over the scalar ([`lanes::Real`]):
//! poses with the fast trigonometry, path lengths and their analytic
//! Jacobian (eq. 7), the generalised force, the suspension and the gradient
//! flow (eq. 8). [`crate::Skeleton`] runs it with `f64`; L geometries side
//! by side run it with [`lanes::F64s`] ([`Kinematics::lanes`]).

use crate::KinError;
use crate::error::invalid;
use crate::math::{
    Body, Config, DOF, N_PATHS, PATH_NAMES, Ring, fast_sin_cos, idx, mirror, rot_xyz,
};
use crate::skeleton::{Cusps, Jacobian, Lengths, Poses, Skeleton};
use lanes::{F64s, Real, gather};
use nalgebra::{Matrix3, Vector3};

/// A body point: the body it is fixed to and its coordinates there, mm.
pub type Point<T> = (Body, Vector3<T>);

/// The numbers of the hot path: the rest configuration, the joints, the
/// paths' ends and multiplicities, the cusps, the suspension and the
/// mobility.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics<T: nalgebra::Scalar = f64> {
    pub(crate) rest: Config<T>,
    /// P2-P3, P3-P4 and P4-P5 joints, each in the coordinates of the body
    /// before it.
    pub(crate) joints: [Vector3<T>; 3],
    /// Each path's two ends (from, to).
    pub(crate) ends: [[Point<T>; 2]; N_PATHS],
    pub(crate) multiplicity: Lengths<T>,
    pub(crate) cusp_medial: Vector3<T>,
    pub(crate) cusp_lateral: Vector3<T>,
    /// Suspension stiffness (translation, rotation).
    pub(crate) suspension: (T, T),
    /// Gradient-flow mobility (translation, rotation).
    pub(crate) mobility: (T, T),
}

impl<const L: usize> Kinematics<F64s<L>> {
    /// L skeletons side by side. Their paths must join the same bodies
    /// (only the numbers may differ between lanes).
    pub fn lanes(s: &[&Skeleton; L]) -> Result<Self, KinError> {
        let k: [&Kinematics; L] = std::array::from_fn(|i| s[i].kinematics());
        for (i, name) in PATH_NAMES.iter().enumerate() {
            for end in 0..2 {
                if k.iter().any(|l| l.ends[i][end].0 != k[0].ends[i][end].0) {
                    return Err(invalid(
                        format!("paths.{name}"),
                        "joins different bodies in different lanes (lanes share the topology)",
                    ));
                }
            }
        }
        let v = |f: &dyn Fn(&Kinematics) -> Vector3<f64>| {
            Vector3::new(
                gather(&k, |k| f(k).x),
                gather(&k, |k| f(k).y),
                gather(&k, |k| f(k).z),
            )
        };
        Ok(Self {
            rest: Config::from_fn(|r, _| gather(&k, |k| k.rest[r])),
            joints: std::array::from_fn(|j| v(&|k| k.joints[j])),
            ends: std::array::from_fn(|i| {
                std::array::from_fn(|e| (k[0].ends[i][e].0, v(&|k| k.ends[i][e].1)))
            }),
            multiplicity: Lengths::from_fn(|i, _| gather(&k, |k| k.multiplicity[i])),
            cusp_medial: v(&|k| k.cusp_medial),
            cusp_lateral: v(&|k| k.cusp_lateral),
            suspension: (
                gather(&k, |k| k.suspension.0),
                gather(&k, |k| k.suspension.1),
            ),
            mobility: (gather(&k, |k| k.mobility.0), gather(&k, |k| k.mobility.1)),
        })
    }
}

/// Poses from the translations in `q` and `(sin, cos)` of its eight angles,
/// with the joints given in the scalar of the poses. One function for the
/// dual numbers and the lanes.
#[inline(always)]
pub(crate) fn poses_from_trig<T: Ring>(
    q: &Config<T>,
    sc: [(T, T); 8],
    joints: &[Vector3<T>; 3],
) -> Poses<T> {
    let a = |i: usize| sc[i - 2];
    let one = (T::zero(), T::one());
    let o1 = Vector3::new(T::zero(), q[idx::Y0], q[idx::Z0]);
    let r1 = rot_xyz(a(idx::THETA1), one, one);
    let r2 = rot_xyz(a(idx::THETA2), one, one);
    let r3 = rot_xyz(a(idx::THETA3), one, one);
    let r4 = rot_xyz(a(idx::THETA4), a(idx::PHI4), a(idx::PSI4));
    let r5 = rot_xyz(a(idx::THETA5), a(idx::PHI5), one);
    let o3 = o1 + r2 * joints[0];
    let o4 = o3 + r3 * joints[1];
    let o5 = o4 + r4 * joints[2];
    Poses {
        origin: [Vector3::zeros(), o1, o1, o3, o4, o5],
        rot: [Matrix3::identity(), r1, r2, r3, r4, r5],
    }
}

impl<T: Real> Poses<T> {
    /// World position of a point given in `body`'s coordinates, using the
    /// structure of each body's pose: carapace points are fixed, the medial
    /// pieces turn about x only.
    #[inline(always)]
    pub fn point_fast(&self, body: Body, v: &Vector3<T>) -> Vector3<T> {
        let i = body.index();
        match body {
            Body::Carapace => *v,
            Body::P1 | Body::P2 | Body::P3 => {
                let (o, r) = (&self.origin[i], &self.rot[i]);
                let (c, s) = (r[(1, 1)], r[(2, 1)]);
                Vector3::new(o.x + v.x, o.y + c * v.y - s * v.z, o.z + s * v.y + c * v.z)
            }
            Body::P4 | Body::P5 => self.origin[i] + self.rot[i] * v,
        }
    }
}

impl<T: Real> Kinematics<T> {
    /// Poses at `q` with the fast sine and cosine.
    #[inline(always)]
    pub fn poses(&self, q: &Config<T>) -> Poses<T> {
        self.poses_and_trig(q).0
    }

    #[inline(always)]
    fn poses_and_trig(&self, q: &Config<T>) -> (Poses<T>, [(T, T); 8]) {
        // Loops rather than `from_fn` on the hot path: for lanes the
        // optimiser then keeps the values in registers instead of copying.
        let mut sc = [(T::zero(), T::zero()); 8];
        for (i, v) in sc.iter_mut().enumerate() {
            *v = fast_sin_cos(q[2 + i]);
        }
        (poses_from_trig(q, sc, &self.joints), sc)
    }

    /// The world rotation axis of each coordinate (zero for the translations):
    /// e_x for every theta, `Rx(theta4) e_y` for phi4, `Rx(theta4) Ry(phi4) e_z`
    /// (the third column of R4) for psi4, `Rx(theta5) e_y` for phi5.
    #[inline(always)]
    fn axes(poses: &Poses<T>, sc: &[(T, T); 8]) -> [Vector3<T>; DOF] {
        let (s4, c4) = sc[idx::THETA4 - 2];
        let (s5, c5) = sc[idx::THETA5 - 2];
        let (zero, one) = (T::zero(), T::one());
        let mut axes = [Vector3::new(one, zero, zero); DOF];
        axes[idx::Y0] = Vector3::zeros();
        axes[idx::Z0] = Vector3::zeros();
        axes[idx::PHI4] = Vector3::new(zero, c4, s4);
        axes[idx::PSI4] = poses.rot[Body::P4.index()].column(2).into_owned();
        axes[idx::PHI5] = Vector3::new(zero, c5, s5);
        axes
    }

    /// Lengths and the exact Jacobian `J = dL_m/dTheta` (eq. 7), analytic and
    /// allocation-free. For a path with unit direction `u` from end `a` to
    /// end `b`, `dL/dq_k = u . (dp_b/dq_k - dp_a/dq_k)`; a point moves with
    /// `e_y`, `e_z` under y0, z0 and by `axis_k x lever_k` under an angle,
    /// where the lever runs from the pivot of the piece that angle turns to
    /// the point (or to the next joint of the chain, for pieces further out).
    #[inline(always)]
    pub fn lengths_and_jacobian(&self, q: &Config<T>) -> (Lengths<T>, Jacobian<T>) {
        let (poses, sc) = self.poses_and_trig(q);
        let axes = Self::axes(&poses, &sc);
        let mut lengths = Lengths::<T>::zeros();
        let mut jac = Jacobian::<T>::zeros();
        for (i, [from, to]) in self.ends.iter().enumerate() {
            let mut row = [T::zero(); DOF];
            lengths[i] = distance_gradient(&poses, &axes, from, to, &mut row);
            for (k, v) in row.iter().enumerate() {
                jac[(i, k)] = *v;
            }
        }
        (lengths, jac)
    }

    /// Path lengths from poses made by [`Kinematics::poses`].
    #[inline]
    pub fn lengths_of(&self, poses: &Poses<T>) -> Lengths<T> {
        let mut l = Lengths::<T>::zeros();
        for (i, [from, to]) in self.ends.iter().enumerate() {
            l[i] = norm(&(poses.point_fast(to.0, &to.1) - poses.point_fast(from.0, &from.1)));
        }
        l
    }

    /// The cusps of poses made by [`Kinematics::poses`].
    #[inline]
    pub fn cusps_of(&self, poses: &Poses<T>) -> Cusps<T> {
        let left = poses.point_fast(Body::P4, &self.cusp_lateral);
        Cusps {
            medial: poses.point_fast(Body::P3, &self.cusp_medial),
            left,
            right: mirror(&left),
        }
    }

    /// Distance between the medial and the left lateral cusp, mm, and its
    /// gradient in `Theta`.
    pub fn cusp_gap(&self, q: &Config<T>) -> (T, [T; DOF]) {
        let (poses, sc) = self.poses_and_trig(q);
        let axes = Self::axes(&poses, &sc);
        let mut row = [T::zero(); DOF];
        let gap = distance_gradient(
            &poses,
            &axes,
            &(Body::P3, self.cusp_medial),
            &(Body::P4, self.cusp_lateral),
            &mut row,
        );
        (gap, row)
    }

    /// Eq. (7)'s generalised force of the path tensions `f` (mN):
    /// `T_m = sum_i m_i J_i^T f_i` ([`Skeleton::generalized_force`]).
    #[inline(always)]
    pub fn generalized_force(&self, jac: &Jacobian<T>, tension: &Lengths<T>) -> Config<T> {
        let mut weighted = Lengths::<T>::zeros();
        for i in 0..N_PATHS {
            weighted[i] = self.multiplicity[i] * tension[i];
        }
        jac.tr_mul(&weighted)
    }

    /// The suspension's `K (Theta - Theta_rest)` (diagonal `K`).
    #[inline(always)]
    pub fn suspension_force(&self, q: &Config<T>) -> Config<T> {
        let mut f = Config::<T>::zeros();
        for i in 0..DOF {
            f[i] = self.stiffness(i) * (q[i] - self.rest[i]);
        }
        f
    }

    /// How many copies of path `i` act (2 for a paired muscle).
    #[inline(always)]
    pub fn multiplicity(&self, i: usize) -> T {
        self.multiplicity[i]
    }

    /// The suspension stiffness of coordinate `i`.
    #[inline(always)]
    pub fn stiffness(&self, i: usize) -> T {
        if idx::is_translation(i) {
            self.suspension.0
        } else {
            self.suspension.1
        }
    }

    /// Eq. (8)'s `dTheta/dt = -eps T` for a generalised force `T`, `eps`
    /// halved for the lateral coordinates ([`Skeleton::flow`]).
    #[inline(always)]
    pub fn flow(&self, total_force: &Config<T>) -> Config<T> {
        let mut rate = Config::<T>::zeros();
        for i in 0..DOF {
            let eps = if idx::is_translation(i) {
                self.mobility.0
            } else {
                self.mobility.1
            };
            let share = if idx::is_medial(i) { 1.0 } else { 0.5 };
            rate[i] = -eps * share * total_force[i];
        }
        rate
    }

    /// `Theta_rest`.
    pub fn rest(&self) -> &Config<T> {
        &self.rest
    }
}

/// `|d|`, as `nalgebra`'s `norm` computes it for `f64`.
#[inline(always)]
fn norm<T: Real>(d: &Vector3<T>) -> T {
    d.dot(d).sqrt()
}

/// Distance between two body points and its gradient in `Theta` (into `row`).
#[inline(always)]
fn distance_gradient<T: Real>(
    poses: &Poses<T>,
    axes: &[Vector3<T>; DOF],
    a: &Point<T>,
    b: &Point<T>,
    row: &mut [T; DOF],
) -> T {
    let pa = poses.point_fast(a.0, &a.1);
    let pb = poses.point_fast(b.0, &b.1);
    let d = pb - pa;
    let l = norm(&d);
    let u = d * (T::one() / l);
    add_end(row, poses, axes, b.0, &pb, &u, 1.0);
    add_end(row, poses, axes, a.0, &pa, &u, -1.0);
    l
}

/// Adds `sign * u . dp/dq` for a point `p` on `body` to a Jacobian row.
///
/// `u . (axis x lever) = axis . (lever x u)`; for the x axis (every theta)
/// that is one component of `lever x u`, and P4's three angles (P5's two)
/// share one lever, so each cross product is formed once.
#[inline(always)]
fn add_end<T: Real>(
    row: &mut [T; DOF],
    poses: &Poses<T>,
    axes: &[Vector3<T>; DOF],
    body: Body,
    p: &Vector3<T>,
    u: &Vector3<T>,
    sign: f64,
) {
    if body == Body::Carapace {
        return;
    }
    let o = &poses.origin;
    let (o1, o3, o4, o5) = (o[1], o[3], o[4], o[5]);
    let su = u * T::splat(sign);
    // e_x . (lever x su)
    let ex = |l: Vector3<T>| l.y * su.z - l.z * su.y;
    row[idx::Y0] += su.y;
    row[idx::Z0] += su.z;
    match body {
        Body::Carapace => {}
        Body::P1 => row[idx::THETA1] += ex(p - o1),
        Body::P2 => row[idx::THETA2] += ex(p - o1),
        Body::P3 => {
            row[idx::THETA2] += ex(o3 - o1);
            row[idx::THETA3] += ex(p - o3);
        }
        Body::P4 | Body::P5 => {
            row[idx::THETA2] += ex(o3 - o1);
            row[idx::THETA3] += ex(o4 - o3);
            let lever4 = if body == Body::P4 { p - o4 } else { o5 - o4 };
            let m4 = lever4.cross(&su);
            row[idx::THETA4] += m4.x;
            row[idx::PHI4] += axes[idx::PHI4].dot(&m4);
            row[idx::PSI4] += axes[idx::PSI4].dot(&m4);
            if body == Body::P5 {
                let m5 = (p - o5).cross(&su);
                row[idx::THETA5] += m5.x;
                row[idx::PHI5] += axes[idx::PHI5].dot(&m5);
            }
        }
    }
}
