//! gastric-mill: the musculoskeletal model of the lobster gastric mill after
//! Doya, Boyle & Selverston (1993), composed from the library crates
//! [`muscle_hill`] (eqs. 1-3), [`activation`] (eq. 4) and [`integrator`]
//! (section 4's RK4 and an adaptive method).
//!
//! * [`isometric`]: the single-muscle isometric experiment of section 2 (gm1
//!   held at a fixed length, its nerve stimulated, tension recorded).
//! * [`config`]: reading TOML with errors that name the file, line and key.
//!
//! Units: mm, mN, s throughout.

pub mod config;
mod error;
pub mod geometry;
pub mod isometric;

pub use error::ModelError;

// The component crates, for users of the facade.
pub use activation;
pub use integrator;
pub use muscle_hill;
pub use ossicle_kin;
