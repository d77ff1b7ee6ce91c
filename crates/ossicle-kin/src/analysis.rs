//! What each path does to the cusps: the check of the working hypothesis.

use crate::math::{Config, N_PATHS, PATH_NAMES};
use crate::{Role, Skeleton};

/// The cusp motion when one path alone pulls with a unit tension (1 mN) at
/// `Theta_rest`: the first step of the gradient flow (eq. 8),
/// `dTheta/dt = -eps m_i J_i^T`, mapped through the cusp Jacobian.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoleCheck {
    /// Path name.
    pub name: &'static str,
    /// Intended action (config).
    pub role: Role,
    /// Medial cusp velocity (y, z), mm/s per mN.
    pub medial: (f64, f64),
    /// Left lateral cusp velocity (x, y, z), mm/s per mN.
    pub lateral: (f64, f64, f64),
    /// Whether the motion is the intended one.
    pub agrees: bool,
}

/// Smallest cusp speed (mm/s per mN) that counts as moving in a direction.
pub const MIN_SPEED: f64 = 1e-4;

/// Whether a cusp motion `v` = (medial y, medial z, left x, left y, left z)
/// (a velocity, or a displacement) is the one `role` intends, each
/// component counting beyond `e`: protraction moves the medial cusp
/// forward and down (y < 0, z < 0), retraction back and up, closing moves
/// the lateral cusp toward the midline (x < 0), opening away from it.
pub fn realises(role: Role, v: [f64; 5], e: f64) -> bool {
    match role {
        Role::Protract => v[0] < -e && v[1] < -e,
        Role::Retract => v[0] > e && v[1] > e,
        Role::Close => v[2] < -e,
        Role::Open => v[2] > e,
        Role::Suspend => true,
    }
}

/// Velocity of (medial y, medial z, left x, left y, left z) for unit tension on path `i`.
pub fn unit_pull(skel: &Skeleton, q: &Config, i: usize) -> [f64; 5] {
    let (_, jac) = skel.lengths_and_jacobian(q);
    let mut unit = crate::skeleton::Lengths::zeros();
    unit[i] = 1.0;
    let rate = skel.flow(&skel.generalized_force(&jac, &unit));
    let v = skel.cusp_jacobian(q) * rate;
    [v[0], v[1], v[2], v[3], v[4]]
}

/// Checks every path's intended action at the rest configuration.
pub fn role_checks(skel: &Skeleton) -> [RoleCheck; N_PATHS] {
    let q = *skel.rest();
    std::array::from_fn(|i| {
        let v = unit_pull(skel, &q, i);
        let role = skel.paths()[i].role;
        let agrees = realises(role, v, MIN_SPEED);
        RoleCheck {
            name: PATH_NAMES[i],
            role,
            medial: (v[0], v[1]),
            lateral: (v[2], v[3], v[4]),
            agrees,
        }
    })
}
