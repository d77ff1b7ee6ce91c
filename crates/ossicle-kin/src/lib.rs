//! Kinematics of the gastric mill skeleton (Doya, Boyle & Selverston 1993, section 3.2).
//!
//! Five rigid ossicle pieces: P1 (ossicles I and II, base of the medial tooth),
//! P2 (VII, main body of the medial tooth), P3 (VI, cusp and V-shaped dorsal
//! lever), P4 (III, IV and V, the L-shaped lateral plate with the lateral cusp)
//! and P5 (XIV, a rod). Their configuration is the 10-vector of eq. (5),
//! `Theta = (y0, z0, theta1, theta2, theta3, theta4, phi4, psi4, theta5, phi5)`
//! ([`math`]). Seven muscles and three connective tissues are straight paths
//! between attachment points ([`geometry`]); [`Skeleton`] gives their lengths
//! `L_m(Theta)`, the Jacobian `J = dL_m/dTheta` of eq. (7) (exact, by
//! forward-mode dual numbers through the same generic code), the generalised
//! forces `J^T F` of eq. (7), the cusp positions, the passive suspension and the
//! external load. [`draw`] renders the skeleton as SVG.
//!
//! Units: mm and radians; forces mN, torques mN mm.

pub mod analysis;
pub mod draw;
mod error;
pub mod geometry;
pub mod kinematics;
pub mod load;
pub mod math;
pub(crate) mod skeleton;

pub use error::KinError;
pub use geometry::{GeometryConfig, PathKind, Role};
pub use kinematics::Kinematics;
pub use load::{ExternalLoad, LoadConfig};
pub use math::{Body, Config, DOF, N_BODIES, N_PATHS, PATH_NAMES};
pub use skeleton::{Cusps, Jacobian, Lengths, Poses, Skeleton};
