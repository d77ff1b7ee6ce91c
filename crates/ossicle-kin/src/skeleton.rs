//! The validated skeleton: poses, points, path lengths, the Jacobian of eq. (7),
//! generalised forces, cusps and the passive suspension.

use crate::KinError;
use crate::error::invalid;
use crate::geometry::{
    GeometryConfig, Mobility, PathGeom, Suspension, check_path_names, finite3, positive,
};
use crate::kinematics::{Kinematics, poses_from_trig};
use crate::math::{Body, Config, DOF, N_BODIES, N_PATHS, PATH_NAMES, c, idx, mirror};
use nalgebra::{Matrix3, RealField, SMatrix, SVector, Scalar, Vector3};
use num_dual::{DualSVec64, jacobian};

/// Lengths of the ten paths, mm (rows in [`PATH_NAMES`] order).
pub type Lengths<T = f64> = SVector<T, N_PATHS>;
/// `J = dL_m / dTheta`, one row per path, ten columns (eq. 7).
pub type Jacobian<T = f64> = SMatrix<T, N_PATHS, DOF>;

/// World pose of every body.
#[derive(Debug, Clone, Copy)]
pub struct Poses<T: Scalar> {
    /// Frame origins, indexed by [`Body::index`].
    pub origin: [Vector3<T>; N_BODIES],
    /// Orientations, indexed by [`Body::index`].
    pub rot: [Matrix3<T>; N_BODIES],
}

impl<T: RealField + Copy> Poses<T> {
    /// World position of a point given in `body`'s coordinates.
    #[inline(always)]
    pub fn point(&self, body: Body, local: &Vector3<f64>) -> Vector3<T> {
        let i = body.index();
        self.origin[i] + self.rot[i] * local.map(c::<T>)
    }
}

/// The three cusps, world coordinates, mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cusps<T: Scalar = f64> {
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
    paths: [PathGeom; N_PATHS],
    suspension: Suspension,
    mobility: Mobility,
    outlines: [Vec<Vector3<f64>>; N_BODIES],
    /// The rest configuration, joints, path ends, cusps, suspension and
    /// mobility in the form the hot path runs on (their one copy).
    kin: Kinematics,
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
        let mut outlines: [Vec<Vector3<f64>>; N_BODIES] = Default::default();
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
        let kin = Kinematics {
            rest: Config::from_column_slice(&cfg.rest),
            joints: [
                joint(Body::P2, true)?.unwrap_or(zero),
                joint(Body::P3, true)?.unwrap_or(zero),
                joint(Body::P4, true)?.unwrap_or(zero),
            ],
            ends: paths.map(|p| [p.from, p.to]),
            multiplicity: Lengths::from_fn(|i, _| paths[i].multiplicity),
            cusp_medial: cusp(Body::P3, true)?.unwrap_or(zero),
            cusp_lateral: cusp(Body::P4, true)?.unwrap_or(zero),
            suspension: (cfg.suspension.translation, cfg.suspension.rotation),
            mobility: (cfg.mobility.translation, cfg.mobility.rotation),
        };
        let skeleton = Self {
            paths,
            suspension: cfg.suspension,
            mobility: cfg.mobility,
            outlines,
            kin,
        };
        let rest_lengths = skeleton.lengths(skeleton.rest());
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
        &self.kin.rest
    }

    /// The paths, in [`PATH_NAMES`] order.
    pub fn paths(&self) -> &[PathGeom; N_PATHS] {
        &self.paths
    }

    /// The gradient-flow mobility (eq. 8).
    pub fn mobility(&self) -> Mobility {
        self.mobility
    }

    /// The cusp tips in their bodies' coordinates: the medial (on P3) and
    /// the left lateral (on P4).
    pub fn cusp_points(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.kin.cusp_medial, self.kin.cusp_lateral)
    }

    /// Drawing outline of a body, in its own coordinates.
    pub fn outline(&self, body: Body) -> &[Vector3<f64>] {
        &self.outlines[body.index()]
    }

    /// Poses of all bodies at configuration `q` (generic over the scalar so
    /// that dual numbers give exact derivatives).
    pub fn poses<T: RealField + Copy>(&self, q: &Config<T>) -> Poses<T> {
        let joints = self.kin.joints.map(|j| j.map(c::<T>));
        poses_from_trig(q, std::array::from_fn(|i| q[2 + i].sin_cos()), &joints)
    }

    /// [`Skeleton::poses`] for `f64` with the fast sine and cosine.
    #[inline]
    pub fn poses_fast(&self, q: &Config) -> Poses<f64> {
        self.kin.poses(q)
    }

    /// The hot path's numbers ([`Kinematics`]).
    pub fn kinematics(&self) -> &Kinematics {
        &self.kin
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
    #[inline]
    pub fn lengths_and_jacobian(&self, q: &Config) -> (Lengths, Jacobian) {
        self.kin.lengths_and_jacobian(q)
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
        self.kin.cusp_gap(q)
    }

    /// Cusp positions at `q`.
    pub fn cusps<T: RealField + Copy>(&self, q: &Config<T>) -> Cusps<T> {
        self.cusps_of(&self.poses(q))
    }

    /// The cusps of a set of poses.
    fn cusps_of<T: RealField + Copy>(&self, poses: &Poses<T>) -> Cusps<T> {
        let left = poses.point(Body::P4, &self.kin.cusp_lateral);
        Cusps {
            medial: poses.point(Body::P3, &self.kin.cusp_medial),
            left,
            right: mirror(&left),
        }
    }

    /// [`Skeleton::cusps`] with the fast sine and cosine of the hot path
    /// (what the chewing analysis samples at every step).
    pub fn cusps_fast(&self, q: &Config) -> Cusps<f64> {
        self.kin.cusps_of(&self.kin.poses(q))
    }

    /// The path lengths and the cusps at `q` from one set of fast poses (the
    /// hot path's trigonometry): what a simulation reports at every output.
    pub fn lengths_and_cusps(&self, q: &Config) -> (Lengths, Cusps<f64>) {
        let poses = self.kin.poses(q);
        (self.kin.lengths_of(&poses), self.kin.cusps_of(&poses))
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
        self.kin.generalized_force(jac, tension)
    }

    /// Restoring generalised force of the passive suspension,
    /// `K (Theta - Theta_rest)` (diagonal `K`), to be added to `T_m`.
    #[inline]
    pub fn suspension_force(&self, q: &Config) -> Config {
        self.kin.suspension_force(q)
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
        self.kin.flow(total_force)
    }
}
