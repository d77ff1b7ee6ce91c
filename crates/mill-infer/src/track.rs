//! A 2-D track of the cusps from an image (an endoscope's, Heinzel 1988;
//! Boyle et al. 1990): each cusp's image coordinates over time, in the
//! image's units, with the image's scale and offset unknown. The model's
//! cusps are projected onto the view's two axes about a fixed reference
//! point, `u = scale * (a - a_ref) + offset_u` and likewise `v`; the
//! scale and the offsets (the image position of the reference) are
//! nuisance unknowns with their own priors, inferred beside the model's.
//! The reference is the midpoint of the medial and the left lateral cusp
//! at rest: offsets about the origin, some 10 mm away, would trade almost
//! one for one against the scale (correlation 1.00 seen in a test).

use crate::MillInferError;
use crate::target::{
    TRACK_COLUMNS, Trajectory, column_indices, read_rows, says_synthetic, target_error,
};
use inference::{Prior, Scale};
use serde::{Deserialize, Serialize};

/// The plane an image sees, as the model's axes its `u` and `v` grow along
/// (x to the animal's left, y backward, z up; docs/geometry.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum View {
    /// From above: u along x, v along y.
    Dorsal,
    /// From the front (the oesophagus, as an endoscope): u along x, v along z.
    Frontal,
    /// From the side: u along y, v along z.
    Lateral,
}

impl std::fmt::Display for View {
    /// The name as in a track's `view` key.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Dorsal => "dorsal",
            Self::Frontal => "frontal",
            Self::Lateral => "lateral",
        })
    }
}

impl View {
    /// The world axes (0 x, 1 y, 2 z) of `u` and `v`.
    pub fn axes(self) -> [usize; 2] {
        match self {
            Self::Dorsal => [0, 1],
            Self::Frontal => [0, 2],
            Self::Lateral => [1, 2],
        }
    }

    /// Column `c` of [`TRACK_COLUMNS`] from a run's cusps and the camera's
    /// values (scale, offset_u, offset_v) about `reference` (world mm).
    pub fn project(self, c: usize, cusps: &[f64; 5], camera: &[f64], reference: &[f64; 3]) -> f64 {
        let world = world(cusps, c >= 2);
        let axis = self.axes()[c % 2];
        camera[0] * (world[axis] - reference[axis]) + camera[1 + c % 2]
    }
}

/// A cusp's world position (mm) from the [`CUSP_COLUMNS`](mill_model::model::CUSP_COLUMNS)
/// values: the medial cusp on the midline (x = 0), or the left lateral one.
fn world(cusps: &[f64; 5], lateral: bool) -> [f64; 3] {
    if lateral {
        [cusps[2], cusps[3], cusps[4]]
    } else {
        [0.0, cusps[0], cusps[1]]
    }
}

/// The projection's reference point: the midpoint of the medial and the
/// left lateral cusp at `rest` (cusp columns, mm).
pub fn reference(rest: &[f64; 5]) -> [f64; 3] {
    let (m, l) = (world(rest, false), world(rest, true));
    std::array::from_fn(|k| 0.5 * (m[k] + l[k]))
}

/// The priors of a track's camera: ranges, and where they come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    /// Image units per mm (uniform on a log scale).
    pub scale: [f64; 2],
    /// Image position along u of the reference point (the midpoint of the
    /// medial and the lateral cusp at rest), image units.
    pub offset_u: [f64; 2],
    /// ... along v.
    pub offset_v: [f64; 2],
    /// Where the ranges come from.
    pub source: String,
}

/// A track target's table: `file`, `view`, `columns`, `noise`, `[target.camera]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackSpec {
    /// A CSV with `t` (s) and any of [`TRACK_COLUMNS`]; relative to the
    /// inference file.
    pub file: String,
    /// The plane the image sees.
    pub view: View,
    /// The columns compared.
    pub columns: Vec<String>,
    /// The sd of each observed image coordinate, image units.
    pub noise: f64,
    /// The camera's unknowns.
    pub camera: CameraSpec,
}

/// A track's view and the priors of its nuisance unknowns.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// The plane seen.
    pub view: View,
    /// `camera.scale`, `camera.offset_u`, `camera.offset_v`.
    pub priors: [Prior; 3],
    /// The world point (mm) the offsets place: [`reference`] of the base
    /// model's rest.
    pub reference: [f64; 3],
}

impl Trajectory {
    /// Reads and checks a track file `name` (text `text`) for `spec` (in
    /// `spec_file`); `rest`: the base model's cusps at rest.
    pub fn parse_track(
        name: &str,
        text: &str,
        spec: &TrackSpec,
        spec_file: &str,
        duration: f64,
        rest: &[f64; 5],
    ) -> Result<Self, MillInferError> {
        let bad = |key: &str, value: String, rule: &str| target_error(spec_file, key, value, rule);
        if !(spec.noise.is_finite() && spec.noise > 0.0) {
            return Err(bad(
                "target.noise",
                spec.noise.to_string(),
                "the measurement noise must be a positive standard deviation, in the image's units",
            ));
        }
        let columns = column_indices(
            spec_file,
            "target.columns",
            &spec.columns,
            &TRACK_COLUMNS,
            "track",
        )?;
        if spec.camera.source.trim().is_empty() {
            return Err(bad(
                "target.camera.source",
                "\"\"".into(),
                "say where the camera's ranges come from (a calibration, or \"assumed\" and why)",
            ));
        }
        let prior = |key: &str, r: [f64; 2], scale| {
            Prior::new(&format!("camera.{key}"), r[0], r[1], scale).map_err(|e| {
                bad(
                    &format!("target.camera.{key}"),
                    format!("[{}, {}]", r[0], r[1]),
                    &e.to_string(),
                )
            })
        };
        let c = &spec.camera;
        let priors = [
            prior("scale", c.scale, Scale::Log)?,
            prior("offset_u", c.offset_u, Scale::Linear)?,
            prior("offset_v", c.offset_v, Scale::Linear)?,
        ];
        let (t, values) = read_rows(name, text, &spec.columns, duration, |_, _| None)?;
        Ok(Self {
            t,
            columns,
            values,
            noise: spec.noise,
            camera: Some(Camera {
                view: spec.view,
                priors,
                reference: reference(rest),
            }),
            synthetic: says_synthetic(text),
        })
    }
}
