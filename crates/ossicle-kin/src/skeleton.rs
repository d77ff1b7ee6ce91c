//! The validated skeleton: poses, points, path lengths, the Jacobian of eq. (7),
//! generalised forces, cusps and the passive suspension.

use crate::KinError;
use crate::error::invalid;
use crate::geometry::{
    GeometryConfig, Mobility, PathGeom, Suspension, check_path_names, finite3, positive,
};
use crate::math::{Body, Config, DOF, N_PATHS, PATH_NAMES, c, idx, mirror, rot_x, rot_y, rot_z};
use nalgebra::{Matrix3, RealField, SMatrix, SVector, Vector3};
use num_dual::{DualSVec64, jacobian};

/// Lengths of the ten paths, mm (rows in [`PATH_NAMES`] order).
pub type Lengths<T = f64> = SVector<T, N_PATHS>;
/// `J = dL_m / dTheta`, one row per path, ten columns (eq. 7).
pub type Jacobian = SMatrix<f64, N_PATHS, DOF>;

/// World pose of every body.
#[derive(Debug, Clone, Copy)]
pub struct Poses<T: RealField + Copy> {
    /// Frame origins, indexed by [`Body::index`].
    pub origin: [Vector3<T>; 6],
    /// Orientations, indexed by [`Body::index`].
    pub rot: [Matrix3<T>; 6],
}

impl<T: RealField + Copy> Poses<T> {
    /// World position of a point given in `body`'s coordinates.
    #[inline]
    pub fn point(&self, body: Body, local: &Vector3<f64>) -> Vector3<T> {
        let i = body.index();
        self.origin[i] + self.rot[i] * local.map(c::<T>)
    }
}

/// The three cusps, world coordinates, mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cusps<T: RealField + Copy = f64> {
    /// Medial tooth cusp (on P3), in the midline plane.
    pub medial: Vector3<T>,
    /// Left lateral cusp (on P4).
    pub left: Vector3<T>,
    /// Right lateral cusp: the mirror image of the left one.
    pub right: Vector3<T>,
}

/// The gastric mill skeleton, validated from a [`GeometryConfig`].
#[derive(Debug, Clone)]
pub struct Skeleton {
    rest: Config,
    j23: Vector3<f64>,
    j34: Vector3<f64>,
    j45: Vector3<f64>,
    cusp_medial: Vector3<f64>,
    cusp_lateral: Vector3<f64>,
    paths: [PathGeom; N_PATHS],
    suspension: Suspension,
    mobility: Mobility,
    outlines: [Vec<Vector3<f64>>; 6],
}

impl Skeleton {
    /// Validates a geometry; errors name the table and key.
    pub fn new(cfg: &GeometryConfig) -> Result<Self, KinError> {
        if let Some(i) = cfg.rest.iter().position(|v| !v.is_finite()) {
            return Err(invalid(
                format!("rest[{i}] ({})", idx::NAMES[i]),
                "must be finite",
            ));
        }
        if let Some(unknown) = cfg
            .bodies
            .keys()
            .find(|k| !matches!(Body::from_name(k), Some(b) if b != Body::Carapace))
        {
            return Err(invalid(
                format!("bodies.{unknown}"),
                "unknown body (expected P1 ... P5)",
            ));
        }
        let body = |b: Body| {
            cfg.bodies
                .get(b.name())
                .ok_or_else(|| invalid(format!("bodies.{}", b.name()), "missing"))
        };
        let joint = |b: Body, needed: bool| -> Result<Option<Vector3<f64>>, KinError> {
            let key = format!("bodies.{}.distal_joint", b.name());
            match (&body(b)?.distal_joint, needed) {
                (Some(v), true) => Ok(Some(finite3(&key, v)?)),
                (None, true) => Err(invalid(key, "missing")),
                (Some(_), false) => Err(invalid(key, "this body has no distal joint")),
                (None, false) => Ok(None),
            }
        };
        let cusp = |b: Body, needed: bool| -> Result<Option<Vector3<f64>>, KinError> {
            let key = format!("bodies.{}.cusp", b.name());
            match (&body(b)?.cusp, needed) {
                (Some(v), true) => Ok(Some(finite3(&key, v)?)),
                (None, true) => Err(invalid(key, "missing")),
                (Some(_), false) => Err(invalid(
                    key,
                    "only P3 (medial) and P4 (lateral) carry a cusp",
                )),
                (None, false) => Ok(None),
            }
        };
        let zero = Vector3::zeros();
        let mut outlines: [Vec<Vector3<f64>>; 6] = Default::default();
        for b in [Body::P1, Body::P2, Body::P3, Body::P4, Body::P5] {
            joint(b, matches!(b, Body::P2 | Body::P3 | Body::P4))?;
            cusp(b, matches!(b, Body::P3 | Body::P4))?;
            outlines[b.index()] = body(b)?
                .outline
                .iter()
                .enumerate()
                .map(|(i, p)| finite3(&format!("bodies.{}.outline[{i}]", b.name()), p))
                .collect::<Result<_, _>>()?;
        }
        for (b, pts) in outlines.iter().enumerate().take(4).skip(1) {
            if pts.iter().any(|p| p.x < 0.0) {
                return Err(invalid(
                    format!("bodies.{}.outline", Body::ALL[b].name()),
                    "medial pieces are drawn on their left half (x >= 0)",
                ));
            }
        }
        positive("suspension.translation", cfg.suspension.translation)?;
        positive("suspension.rotation", cfg.suspension.rotation)?;
        positive("mobility.translation", cfg.mobility.translation)?;
        positive("mobility.rotation", cfg.mobility.rotation)?;
        check_path_names(&cfg.paths)?;
        let mut paths = [PathGeom {
            from: (Body::Carapace, zero),
            to: (Body::P1, zero),
            multiplicity: 1.0,
            kind: crate::PathKind::Tissue,
            role: crate::Role::Suspend,
        }; N_PATHS];
        for (i, name) in PATH_NAMES.iter().enumerate() {
            paths[i] = cfg.paths[*name].validate(name)?;
        }
        let skeleton = Self {
            rest: Config::from_column_slice(&cfg.rest),
            j23: joint(Body::P2, true)?.unwrap_or(zero),
            j34: joint(Body::P3, true)?.unwrap_or(zero),
            j45: joint(Body::P4, true)?.unwrap_or(zero),
            cusp_medial: cusp(Body::P3, true)?.unwrap_or(zero),
            cusp_lateral: cusp(Body::P4, true)?.unwrap_or(zero),
            paths,
            suspension: cfg.suspension,
            mobility: cfg.mobility,
            outlines,
        };
        let rest_lengths = skeleton.lengths(&skeleton.rest);
        for (i, l) in rest_lengths.iter().enumerate() {
            if !(*l > 1e-6) {
                return Err(invalid(
                    format!("paths.{}", PATH_NAMES[i]),
                    format!(
                        "has length {l} mm at the rest configuration: a path needs two distinct ends"
                    ),
                ));
            }
        }
        Ok(skeleton)
    }

    /// `Theta_rest`.
    pub fn rest(&self) -> &Config {
        &self.rest
    }

    /// The paths, in [`PATH_NAMES`] order.
    pub fn paths(&self) -> &[PathGeom; N_PATHS] {
        &self.paths
    }

    /// The gradient-flow mobility (eq. 8).
    pub fn mobility(&self) -> Mobility {
        self.mobility
    }

    /// Drawing outline of a body, in its own coordinates.
    pub fn outline(&self, body: Body) -> &[Vector3<f64>] {
        &self.outlines[body.index()]
    }

    /// Poses of all bodies at configuration `q` (generic over the scalar so
    /// that dual numbers give exact derivatives).
    pub fn poses<T: RealField + Copy>(&self, q: &Config<T>) -> Poses<T> {
        let o1 = Vector3::new(T::zero(), q[idx::Y0], q[idx::Z0]);
        let r1 = rot_x(q[idx::THETA1]);
        let r2 = rot_x(q[idx::THETA2]);
        let r3 = rot_x(q[idx::THETA3]);
        let r4 = rot_x(q[idx::THETA4]) * rot_y(q[idx::PHI4]) * rot_z(q[idx::PSI4]);
        let r5 = rot_x(q[idx::THETA5]) * rot_y(q[idx::PHI5]);
        let o3 = o1 + r2 * self.j23.map(c::<T>);
        let o4 = o3 + r3 * self.j34.map(c::<T>);
        let o5 = o4 + r4 * self.j45.map(c::<T>);
        Poses {
            origin: [Vector3::zeros(), o1, o1, o3, o4, o5],
            rot: [Matrix3::identity(), r1, r2, r3, r4, r5],
        }
    }

    /// Joint positions in world coordinates: P1-P2, P2-P3, P3-P4, P4-P5.
    pub fn joints<T: RealField + Copy>(&self, q: &Config<T>) -> [Vector3<T>; 4] {
        let p = self.poses(q);
        [p.origin[1], p.origin[3], p.origin[4], p.origin[5]]
    }

    /// Path lengths `L_m(Theta)`, mm.
    pub fn lengths<T: RealField + Copy>(&self, q: &Config<T>) -> Lengths<T> {
        let poses = self.poses(q);
        Lengths::<T>::from_fn(|i, _| {
            let p = &self.paths[i];
            (poses.point(p.to.0, &p.to.1) - poses.point(p.from.0, &p.from.1)).norm()
        })
    }

    /// Lengths and the exact Jacobian `J = dL_m/dTheta` (eq. 7), analytic and
    /// allocation-free: the hot path. For a path with unit direction `u` from
    /// end `a` to end `b`, `dL/dq_k = u . (dp_b/dq_k - dp_a/dq_k)`; a point moves
    /// with `e_y`, `e_z` under y0, z0 and by `axis_k x lever_k` under an angle,
    /// where the lever runs from the pivot of the piece that angle turns to the
    /// point (or to the next joint of the chain, for pieces further out).
    /// [`Skeleton::lengths_and_jacobian_ad`] is the dual-number reference.
    pub fn lengths_and_jacobian(&self, q: &Config) -> (Lengths, Jacobian) {
        let poses = self.poses(q);
        let axes = Self::axes(q);
        let mut lengths = Lengths::zeros();
        let mut jac = Jacobian::zeros();
        for (i, path) in self.paths.iter().enumerate() {
            let (l, row) = distance_gradient(&poses, &axes, path.from, path.to);
            lengths[i] = l;
            for (k, v) in row.iter().enumerate() {
                jac[(i, k)] = *v;
            }
        }
        (lengths, jac)
    }

    /// The same as [`Skeleton::lengths_and_jacobian`] by forward-mode dual numbers
    /// through the generic [`Skeleton::lengths`]: exact, slower; the reference
    /// against which the analytic Jacobian is tested.
    pub fn lengths_and_jacobian_ad(&self, q: &Config) -> (Lengths, Jacobian) {
        jacobian(|x: SVector<DualSVec64<DOF>, DOF>| self.lengths(&x), q)
    }

    /// Distance between the medial and the left lateral cusp, mm, and its
    /// gradient in `Theta`.
    pub fn cusp_gap(&self, q: &Config) -> (f64, [f64; DOF]) {
        distance_gradient(
            &self.poses(q),
            &Self::axes(q),
            (Body::P3, self.cusp_medial),
            (Body::P4, self.cusp_lateral),
        )
    }

    /// The world rotation axis of each coordinate (zero for the translations).
    fn axes(q: &Config) -> [Vector3<f64>; DOF] {
        let ex = Vector3::x();
        let rx4 = rot_x(q[idx::THETA4]);
        let mut axes = [ex; DOF];
        axes[idx::Y0] = Vector3::zeros();
        axes[idx::Z0] = Vector3::zeros();
        axes[idx::PHI4] = rx4 * Vector3::y();
        axes[idx::PSI4] = rx4 * rot_y(q[idx::PHI4]) * Vector3::z();
        axes[idx::PHI5] = rot_x(q[idx::THETA5]) * Vector3::y();
        axes
    }

    /// Cusp positions at `q`.
    pub fn cusps<T: RealField + Copy>(&self, q: &Config<T>) -> Cusps<T> {
        let poses = self.poses(q);
        let left = poses.point(Body::P4, &self.cusp_lateral);
        Cusps {
            medial: poses.point(Body::P3, &self.cusp_medial),
            left,
            right: mirror(&left),
        }
    }

    /// `d(medial y, medial z, left x, left y, left z) / dTheta` at `q`.
    pub fn cusp_jacobian(&self, q: &Config) -> SMatrix<f64, 5, DOF> {
        jacobian(
            |x: SVector<DualSVec64<DOF>, DOF>| {
                let cu = self.cusps(&x);
                SVector::<_, 5>::new(cu.medial.y, cu.medial.z, cu.left.x, cu.left.y, cu.left.z)
            },
            q,
        )
        .1
    }

    /// Generalised force of the path tensions `f` (mN) on `Theta`, eq. (7):
    /// `T_m = sum_i m_i J_i^T f_i`, where `m_i = 2` for a left-right pair (the
    /// right copy pulls the medial tooth as the left one does and the right
    /// lateral tooth as the left one pulls the left) and 1 for a midline path.
    /// Units: mN for y0, z0; mN mm for the angles.
    #[inline]
    pub fn generalized_force(&self, jac: &Jacobian, tension: &Lengths) -> Config {
        let weighted = Lengths::from_fn(|i, _| self.paths[i].multiplicity * tension[i]);
        jac.tr_mul(&weighted)
    }

    /// Restoring generalised force of the passive suspension,
    /// `K (Theta - Theta_rest)` (diagonal `K`), to be added to `T_m`.
    #[inline]
    pub fn suspension_force(&self, q: &Config) -> Config {
        let k = &self.suspension;
        Config::from_fn(|i, _| {
            let stiff = if idx::is_translation(i) {
                k.translation
            } else {
                k.rotation
            };
            stiff * (q[i] - self.rest[i])
        })
    }

    /// Suspension stiffness as a diagonal, for linear analysis.
    pub fn suspension_stiffness(&self) -> Config {
        Config::from_fn(|i, _| {
            if idx::is_translation(i) {
                self.suspension.translation
            } else {
                self.suspension.rotation
            }
        })
    }

    /// The gradient-flow rate `dTheta/dt = -eps (T)` for a generalised force `T`
    /// (eq. 8): `eps` per coordinate kind, halved for the lateral coordinates,
    /// which move both lateral teeth (the mirror images share one coordinate).
    #[inline]
    pub fn flow(&self, total_force: &Config) -> Config {
        Config::from_fn(|i, _| {
            let eps = if idx::is_translation(i) {
                self.mobility.translation
            } else {
                self.mobility.rotation
            };
            let share = if idx::is_medial(i) { 1.0 } else { 0.5 };
            -eps * share * total_force[i]
        })
    }
}

/// Distance between two body points and its gradient in `Theta`.
#[inline]
fn distance_gradient(
    poses: &Poses<f64>,
    axes: &[Vector3<f64>; DOF],
    a: (Body, Vector3<f64>),
    b: (Body, Vector3<f64>),
) -> (f64, [f64; DOF]) {
    let pa = poses.point(a.0, &a.1);
    let pb = poses.point(b.0, &b.1);
    let d = pb - pa;
    let l = d.norm();
    let u = d / l;
    let mut row = [0.0; DOF];
    add_end(&mut row, poses, axes, b.0, &pb, &u, 1.0);
    add_end(&mut row, poses, axes, a.0, &pa, &u, -1.0);
    (l, row)
}

/// Adds `sign * u . dp/dq` for a point `p` on `body` to a Jacobian row.
#[inline]
fn add_end(
    row: &mut [f64; DOF],
    poses: &Poses<f64>,
    axes: &[Vector3<f64>; DOF],
    body: Body,
    p: &Vector3<f64>,
    u: &Vector3<f64>,
    sign: f64,
) {
    if body == Body::Carapace {
        return;
    }
    let o = &poses.origin;
    let (o1, o3, o4, o5) = (o[1], o[3], o[4], o[5]);
    row[idx::Y0] += sign * u.y;
    row[idx::Z0] += sign * u.z;
    let mut turn = |k: usize, lever: Vector3<f64>| row[k] += sign * axes[k].dot(&lever.cross(u));
    match body {
        Body::Carapace => {}
        Body::P1 => turn(idx::THETA1, p - o1),
        Body::P2 => turn(idx::THETA2, p - o1),
        Body::P3 => {
            turn(idx::THETA2, o3 - o1);
            turn(idx::THETA3, p - o3);
        }
        Body::P4 | Body::P5 => {
            turn(idx::THETA2, o3 - o1);
            turn(idx::THETA3, o4 - o3);
            let lever4 = if body == Body::P4 { p - o4 } else { o5 - o4 };
            for k in [idx::THETA4, idx::PHI4, idx::PSI4] {
                turn(k, lever4);
            }
            if body == Body::P5 {
                turn(idx::THETA5, p - o5);
                turn(idx::PHI5, p - o5);
            }
        }
    }
}
