//! The geometry config (TOML): bodies, joints, cusps, suspension and paths.
//!
//! Every point is given in the coordinates of the body it belongs to, in mm,
//! with the body's frame origin at its proximal joint (P1 and P2: the P1-P2
//! joint at `(0, y0, z0)`; P3: the P2-P3 joint; P4: the P3-P4 joint; P5: the
//! P4-P5 joint) and its axes aligned with the world at `Theta = 0`. Carapace
//! points are in world coordinates. Only the left side is written; the right
//! lateral tooth and the right copy of every paired path are mirror images.

use crate::KinError;
use crate::error::invalid;
use crate::math::{Body, DOF, PATH_NAMES};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The whole geometry file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometryConfig {
    /// `Theta_rest`, eq. (5) order: y0, z0 (mm), then eight angles (rad).
    pub rest: [f64; DOF],
    /// The five pieces.
    pub bodies: BTreeMap<String, BodyConfig>,
    /// Stiffness of the stomach wall in which the ossicles are embedded.
    pub suspension: Suspension,
    /// Mobility of the gradient flow (eq. 8), used to map forces to motion.
    pub mobility: Mobility,
    /// The seven muscles and three connective tissues.
    pub paths: BTreeMap<String, PathConfig>,
}

/// One rigid piece.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyConfig {
    /// The joint to the next piece of the chain, in this body's coordinates
    /// (P2: the P2-P3 joint; P3: the P3-P4 joint; P4: the P4-P5 joint).
    #[serde(default)]
    pub distal_joint: Option<[f64; 3]>,
    /// The cusp of this piece (P3: the medial cusp; P4: the left lateral cusp).
    #[serde(default)]
    pub cusp: Option<[f64; 3]>,
    /// A polyline for drawing only.
    #[serde(default)]
    pub outline: Vec<[f64; 3]>,
    /// Free text: which ossicles, and the source of the numbers.
    #[serde(default)]
    pub note: String,
}

/// Linear stiffness of the passive suspension about `Theta_rest`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Suspension {
    /// For y0 and z0, mN/mm.
    pub translation: f64,
    /// For every angle, mN mm/rad.
    pub rotation: f64,
}

/// The gradient-flow mobility `eps` of eq. (8), per kind of coordinate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mobility {
    /// For y0 and z0, mm/(s mN).
    pub translation: f64,
    /// For the angles, rad/(s mN mm).
    pub rotation: f64,
}

/// Muscle (Hill model) or connective tissue (passive spring).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PathKind {
    /// A Hill muscle.
    Muscle,
    /// A connective tissue.
    Tissue,
}

/// What a path is meant to do (the working hypothesis, kept in config so it
/// can be corrected; tests check that the geometry does it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// Medial cusp forward and down (power stroke).
    Protract,
    /// Medial cusp back and up (return stroke).
    Retract,
    /// Lateral cusps toward the midline.
    Close,
    /// Lateral cusps away from the midline.
    Open,
    /// Holds the skeleton; no stated movement.
    Suspend,
}

impl Role {
    /// The role's name as the geometry file writes it (`protract`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Self::Protract => "protract",
            Self::Retract => "retract",
            Self::Close => "close",
            Self::Open => "open",
            Self::Suspend => "suspend",
        }
    }
}

/// One end of a path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Attachment {
    /// `carapace`, `P1` ... `P5`.
    pub body: String,
    /// Point in that body's coordinates, mm.
    pub at: [f64; 3],
}

/// A muscle or tissue: a straight line between two attachments.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathConfig {
    /// Muscle or tissue.
    pub kind: PathKind,
    /// First end.
    pub from: Attachment,
    /// Second end.
    pub to: Attachment,
    /// A left-right pair (default): the right copy is the mirror image, and
    /// both copies act on the medial tooth.
    #[serde(default = "yes")]
    pub paired: bool,
    /// Intended action.
    pub role: Role,
    /// Free text: source of the numbers.
    #[serde(default)]
    pub note: String,
}

fn yes() -> bool {
    true
}

/// A validated path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathGeom {
    /// Body and point of the first end.
    pub from: (Body, nalgebra::Vector3<f64>),
    /// Body and point of the second end.
    pub to: (Body, nalgebra::Vector3<f64>),
    /// 2 for a left-right pair, 1 for a single midline path.
    pub multiplicity: f64,
    /// Muscle or tissue.
    pub kind: PathKind,
    /// Intended action.
    pub role: Role,
}

pub(crate) fn finite3(key: &str, v: &[f64; 3]) -> Result<nalgebra::Vector3<f64>, KinError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(nalgebra::Vector3::new(v[0], v[1], v[2]))
    } else {
        Err(invalid(
            key,
            format!("{v:?} must be three finite numbers (mm)"),
        ))
    }
}

pub(crate) fn positive(key: &str, v: f64) -> Result<(), KinError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(key, format!("{v} must be finite and > 0")))
    }
}

impl PathConfig {
    pub(crate) fn validate(&self, name: &str) -> Result<PathGeom, KinError> {
        let end =
            |which: &str, a: &Attachment| -> Result<(Body, nalgebra::Vector3<f64>), KinError> {
                let key = format!("paths.{name}.{which}");
                let body = Body::from_name(&a.body).ok_or_else(|| {
                    invalid(
                        format!("{key}.body"),
                        format!(
                            "no body `{}` (expected carapace, P1, P2, P3, P4 or P5)",
                            a.body
                        ),
                    )
                })?;
                Ok((body, finite3(&format!("{key}.at"), &a.at)?))
            };
        let from = end("from", &self.from)?;
        let to = end("to", &self.to)?;
        if from.0 == to.0 {
            return Err(invalid(
                format!("paths.{name}"),
                format!(
                    "both ends are on {}: a path on one rigid body never changes length",
                    from.0.name()
                ),
            ));
        }
        let expected = if name.starts_with("gm") {
            PathKind::Muscle
        } else {
            PathKind::Tissue
        };
        if self.kind != expected {
            return Err(invalid(
                format!("paths.{name}.kind"),
                format!("`{name}` must be a {expected:?} (gm* are muscles, ct* tissues)")
                    .to_lowercase(),
            ));
        }
        if !self.paired {
            for (which, (body, p)) in [("from", from), ("to", to)] {
                if body.is_lateral() || p.x != 0.0 {
                    return Err(invalid(
                        format!("paths.{name}.{which}"),
                        "an unpaired (midline) path must lie on the midline: x = 0 and no lateral body",
                    ));
                }
            }
        }
        Ok(PathGeom {
            from,
            to,
            multiplicity: if self.paired { 2.0 } else { 1.0 },
            kind: self.kind,
            role: self.role,
        })
    }
}

/// Checks that the path table holds exactly the seed's ten paths.
pub(crate) fn check_path_names(paths: &BTreeMap<String, PathConfig>) -> Result<(), KinError> {
    if let Some(unknown) = paths.keys().find(|k| !PATH_NAMES.contains(&k.as_str())) {
        return Err(invalid(
            format!("paths.{unknown}"),
            format!("unknown path (expected {})", PATH_NAMES.join(", ")),
        ));
    }
    if let Some(missing) = PATH_NAMES.iter().find(|n| !paths.contains_key(**n)) {
        return Err(invalid(format!("paths.{missing}"), "missing"));
    }
    Ok(())
}
