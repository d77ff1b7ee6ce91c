//! The animated 3-D view of gastric-mill runs.
//!
//! [`page`] turns one or more runs into one self-contained HTML file (no
//! network, no server, no library): the scene's geometry from the model's
//! skeleton, and per frame the world transform of each ossicle piece computed
//! from `Theta` by the model's own kinematics
//! ([`Skeleton::poses_fast`], the transform behind every cusp position in
//! trajectory.csv), the path tensions and the activations. The page's renderer
//! (`viewer.js`, written here) draws the pieces as solids, the paths coloured
//! by activation or force, the cusps with trails, food when the run has a
//! load, a timeline, the motor raster and the cusp traces; several runs share
//! one clock and one camera.
//!
//! Faithful by construction: the page interpolates the 3x4 transforms
//! linearly between frames, and a point is linear in its transform, so a cusp
//! shown at time `t` is trajectory.csv's cusp interpolated linearly between
//! the two rows around `t` (exactly at the rows; frames are rows, at most
//! [`MAX_FPS`] per second and [`MAX_FRAMES`] in all).
//!
//! [`render`] reads the frames a headless browser captured from the page and
//! writes them as PNG stills or an animated GIF.
//!
//! Units: mm, s, mN.

pub mod render;

use base64::Engine;
use gastric_mill::activation::SpikeTable;
use gastric_mill::chewing::CycleMetrics;
use gastric_mill::model::{MUSCLES, N_MUSCLES, Observation};
use gastric_mill::ossicle_kin::math::idx;
use gastric_mill::ossicle_kin::{
    Body, Config, LoadConfig, N_BODIES, N_PATHS, PATH_NAMES, PathKind, Skeleton,
};
use serde::Serialize;

/// Most frames per simulated second kept for the page.
pub const MAX_FPS: f64 = 100.0;
/// Most frames in one run's page (longer runs are thinned evenly).
pub const MAX_FRAMES: usize = 30_000;
/// Numbers stored per frame: five 3x4 transforms (origin, then the rotation
/// row by row), the ten path tensions, the seven activations.
pub const PER_FRAME: usize = (N_BODIES - 1) * 12 + N_PATHS + N_MUSCLES;

/// Errors of the view.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// A run without frames.
    #[error("{run}: has no rows to show")]
    NoFrames {
        /// The run.
        run: String,
    },
    /// A value the page cannot draw.
    #[error("{run}: {what} is not finite at t = {t} s")]
    NonFinite {
        /// The run.
        run: String,
        /// The quantity.
        what: String,
        /// Its time.
        t: f64,
    },
    /// Frames out of order.
    #[error("{run}: time goes back at t = {t} s (frames must be in time order)")]
    Order {
        /// The run.
        run: String,
        /// The first out-of-order time.
        t: f64,
    },
    /// A trajectory.csv or network.csv that cannot be read: file, line, column.
    #[error(transparent)]
    Csv(#[from] csv_table::TableError),
    /// A capture asked for cannot be taken (times, rate, size, frames).
    #[error("{rule}")]
    Capture {
        /// The rule the request broke.
        rule: String,
    },
    /// The browser's capture could not be read.
    #[error("the browser's capture: {0}")]
    Captured(String),
    /// Encoding an image failed.
    #[error("cannot encode the {kind}: {message}")]
    Encode {
        /// PNG or GIF.
        kind: &'static str,
        /// The encoder's message.
        message: String,
    },
}

/// What the view needs of one output row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Time, s.
    pub t: f64,
    /// Configuration (eq. 5).
    pub theta: Config,
    /// Path tensions, mN, in [`PATH_NAMES`] order.
    pub tension: [f64; N_PATHS],
    /// Muscle activations.
    pub activation: [f64; N_MUSCLES],
    /// The cusps the run recorded: medial y, z, lateral x, y, z (mm).
    pub cusps: [f64; 5],
}

impl Frame {
    /// The frame of one observation of a run.
    pub fn of(o: &Observation) -> Self {
        Self {
            t: o.t,
            theta: o.theta,
            tension: o.tensions.into(),
            activation: o.activation,
            cusps: [
                o.medial.y,
                o.medial.z,
                o.lateral.x,
                o.lateral.y,
                o.lateral.z,
            ],
        }
    }
}

/// The largest distance, mm, between the cusps the frames recorded and
/// those `skeleton` puts at the frames' `Theta`, with its time: about 1e-15
/// for the skeleton the run used, so a view drawn from another geometry is
/// caught before it is drawn.
pub fn cusp_mismatch(skeleton: &Skeleton, frames: &[Frame]) -> (f64, f64) {
    let mut worst = (0.0, frames.first().map_or(0.0, |f| f.t));
    for f in frames {
        let c = skeleton.cusps_fast(&f.theta);
        let got = [c.medial.y, c.medial.z, c.left.x, c.left.y, c.left.z];
        let d = got
            .iter()
            .zip(&f.cusps)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        if !(d <= worst.0) {
            worst = (d, f.t);
        }
    }
    worst
}

/// Every how many output rows a frame is kept, for a run of `duration` s
/// written every `output_step` s: at most [`MAX_FPS`] frames per second and
/// [`MAX_FRAMES`] in all.
pub fn stride(output_step: f64, duration: f64) -> usize {
    if !(output_step > 0.0) || !duration.is_finite() {
        return 1;
    }
    let rows = (duration / output_step).ceil().max(0.0) as usize + 1;
    let by_rate = (1.0 / (MAX_FPS * output_step) - 1e-9).ceil().max(1.0) as usize;
    by_rate.max(rows.div_ceil(MAX_FRAMES)).max(1)
}

/// The frames of a trajectory.csv text (every `stride`-th row, and the last):
/// `t`, `Theta` and each path's `_force` and muscle's `_activation` column;
/// errors name the file, the line and the column.
pub fn frames_from_csv(file: &str, text: &str, stride: usize) -> Result<Vec<Frame>, ViewError> {
    let table = csv_table::Table::parse(file, text, "t,<the 10 coordinates>,...")?;
    let col = |name: &str| table.column(name);
    let t = col("t")?;
    let theta: Vec<usize> = idx::NAMES
        .iter()
        .map(|n| col(n))
        .collect::<Result<_, _>>()?;
    let force: Vec<usize> = PATH_NAMES
        .iter()
        .map(|p| col(&format!("{p}_force")))
        .collect::<Result<_, _>>()?;
    let act: Vec<usize> = MUSCLES
        .iter()
        .map(|m| col(&format!("{m}_activation")))
        .collect::<Result<_, _>>()?;
    let cusp: Vec<usize> = [
        "medial_y",
        "medial_z",
        "lateral_x",
        "lateral_y",
        "lateral_z",
    ]
    .iter()
    .map(|n| col(n))
    .collect::<Result<_, _>>()?;
    let mut frames = Vec::new();
    let mut rows = table.rows().enumerate().peekable();
    while let Some((k, row)) = rows.next() {
        let row = row?;
        if k % stride.max(1) != 0 && rows.peek().is_some() {
            continue;
        }
        let num = |i: usize| table.finite(&row, i);
        let mut frame = Frame {
            t: num(t)?,
            theta: Config::zeros(),
            tension: [0.0; N_PATHS],
            activation: [0.0; N_MUSCLES],
            cusps: [0.0; 5],
        };
        for (v, &i) in frame.theta.iter_mut().zip(&theta) {
            *v = num(i)?;
        }
        for (v, &i) in frame.tension.iter_mut().zip(&force) {
            *v = num(i)?;
        }
        for (v, &i) in frame.activation.iter_mut().zip(&act) {
            *v = num(i)?;
        }
        for (v, &i) in frame.cusps.iter_mut().zip(&cusp) {
            *v = num(i)?;
        }
        frames.push(frame);
    }
    Ok(frames)
}

/// The firing rates of a network-driven run (network.csv's `rate_` columns):
/// drawn in place of the raster, which such a run does not have.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Rates {
    /// Time, s.
    pub t: Vec<f64>,
    /// Each neuron type and its mean rate, Hz, at those times.
    pub types: Vec<(String, Vec<f64>)>,
}

impl Rates {
    /// The `t` and `rate_X` columns of a network.csv text; errors name the
    /// file and line.
    pub fn from_csv(file: &str, text: &str) -> Result<Self, ViewError> {
        let table = csv_table::Table::parse(file, text, "t,rate_<neuron>,...")?;
        if table.columns().first().map(String::as_str) != Some("t") {
            return Err(table
                .rule(table.header_line(), "the first column must be `t`")
                .into());
        }
        let cols: Vec<(usize, &str)> = table
            .columns()
            .iter()
            .enumerate()
            .filter_map(|(i, c)| c.strip_prefix("rate_").map(|n| (i, n)))
            .collect();
        let mut out = Rates {
            t: Vec::new(),
            types: cols
                .iter()
                .map(|(_, n)| (n.to_string(), Vec::new()))
                .collect(),
        };
        for row in table.rows() {
            let row = row?;
            let num = |i: usize| table.finite(&row, i);
            out.t.push(num(0)?);
            for (k, (i, _)) in cols.iter().enumerate() {
                out.types[k].1.push(num(*i)?);
            }
        }
        Ok(out)
    }
}

/// One run of a page.
#[derive(Debug, Clone, Copy)]
pub struct Run<'a> {
    /// Its name (the run folder's).
    pub name: &'a str,
    /// One line on what it is (input, integrator, model hash).
    pub info: &'a str,
    /// The skeleton it ran on.
    pub skeleton: &'a Skeleton,
    /// Its external load (food is drawn).
    pub load: LoadConfig,
    /// Its frames, in time order.
    pub frames: &'a [Frame],
    /// Its motor input, when it has spike trains.
    pub spikes: Option<&'a SpikeTable>,
    /// Its network's firing rates, when a network drove it.
    pub rates: Option<&'a Rates>,
    /// Its cycles and their classes.
    pub cycles: &'a [CycleMetrics],
    /// The gap below which the teeth count as closed, mm.
    pub closed_below: f64,
}

#[derive(Serialize)]
struct BodyData {
    name: &'static str,
    outline: Vec<[f64; 3]>,
    closed: bool,
}

#[derive(Serialize)]
struct PathData {
    name: &'static str,
    muscle: bool,
    /// Body index (0: carapace) and point.
    from: (usize, [f64; 3]),
    to: (usize, [f64; 3]),
    paired: bool,
}

#[derive(Serialize)]
struct TrainData<'a> {
    neuron: &'a str,
    cell: &'a str,
    t: Vec<f64>,
}

#[derive(Serialize)]
struct RatesData<'a> {
    t: Vec<f64>,
    types: Vec<(&'a str, Vec<f64>)>,
}

#[derive(Serialize)]
struct CycleData {
    start: f64,
    end: f64,
    class: &'static str,
}

#[derive(Serialize)]
struct RunData<'a> {
    name: &'a str,
    info: &'a str,
    frames: usize,
    per_frame: usize,
    /// Frame times, little-endian f64, base64.
    t: String,
    /// Frame data, little-endian f32, base64 ([`PER_FRAME`] per frame).
    data: String,
    bodies: Vec<BodyData>,
    paths: Vec<PathData>,
    muscles: Vec<&'static str>,
    cusp_medial: (usize, [f64; 3]),
    cusp_lateral: (usize, [f64; 3]),
    food_diameter: Option<f64>,
    max_tension: f64,
    spikes: Vec<TrainData<'a>>,
    rates: Option<RatesData<'a>>,
    cycles: Vec<CycleData>,
    closed_below: f64,
}

fn v3(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn run_data<'a>(run: &Run<'a>) -> Result<RunData<'a>, ViewError> {
    let name = run.name.to_owned();
    if run.frames.is_empty() {
        return Err(ViewError::NoFrames { run: name });
    }
    let skel = run.skeleton;
    let mut times = Vec::with_capacity(run.frames.len() * 8);
    let mut data = Vec::with_capacity(run.frames.len() * PER_FRAME * 4);
    let mut max_tension = 0.0f64;
    let mut prev = f64::NEG_INFINITY;
    for f in run.frames {
        let bad = |what: &str| ViewError::NonFinite {
            run: name.clone(),
            what: what.to_owned(),
            t: f.t,
        };
        if !f.t.is_finite() {
            return Err(bad("the time"));
        }
        if f.t < prev {
            return Err(ViewError::Order {
                run: name.clone(),
                t: f.t,
            });
        }
        prev = f.t;
        if let Some(i) = f.theta.iter().position(|v| !v.is_finite()) {
            return Err(bad(idx::NAMES[i]));
        }
        times.extend_from_slice(&f.t.to_le_bytes());
        let poses = skel.poses_fast(&f.theta);
        let mut push = |v: f64| data.extend_from_slice(&(v as f32).to_le_bytes());
        for b in 1..6 {
            let (o, r) = (poses.origin[b], poses.rot[b]);
            for k in 0..3 {
                push(o[k]);
            }
            for i in 0..3 {
                for j in 0..3 {
                    push(r[(i, j)]);
                }
            }
        }
        for (i, &v) in f.tension.iter().enumerate() {
            if !v.is_finite() {
                return Err(bad(&format!("{}'s tension", PATH_NAMES[i])));
            }
            max_tension = max_tension.max(v);
            push(v);
        }
        for (i, &v) in f.activation.iter().enumerate() {
            if !v.is_finite() {
                return Err(bad(&format!("{}'s activation", MUSCLES[i])));
            }
            push(v);
        }
    }
    let b64 = base64::engine::general_purpose::STANDARD;
    let bodies = [Body::P1, Body::P2, Body::P3, Body::P4, Body::P5]
        .iter()
        .map(|&b| {
            let pts: Vec<[f64; 3]> = skel.outline(b).iter().map(v3).collect();
            let closed = pts.len() >= 4 && pts.first() == pts.last();
            BodyData {
                name: b.name(),
                outline: pts,
                closed,
            }
        })
        .collect();
    let paths = skel
        .paths()
        .iter()
        .zip(PATH_NAMES)
        .map(|(p, name)| PathData {
            name,
            muscle: p.kind == PathKind::Muscle,
            from: (p.from.0.index(), v3(&p.from.1)),
            to: (p.to.0.index(), v3(&p.to.1)),
            paired: p.multiplicity > 1.5,
        })
        .collect();
    let round = |t: f64| (t * 1e5).round() / 1e5;
    let spikes =
        run.spikes
            .map(|table| {
                table
                    .neurons
                    .iter()
                    .flat_map(|(neuron, cells)| {
                        // A cell without spikes draws nothing, and spikes.csv
                        // cannot list it: left out, so that a page redrawn from
                        // the folder is the same.
                        cells.iter().filter(|(_, train)| !train.is_empty()).map(
                            move |(cell, train)| TrainData {
                                neuron,
                                cell,
                                t: train.times().iter().map(|&t| round(t)).collect(),
                            },
                        )
                    })
                    .collect()
            })
            .unwrap_or_default();
    let food_diameter = match run.load {
        LoadConfig::Food { diameter, .. } => Some(diameter),
        _ => None,
    };
    Ok(RunData {
        name: run.name,
        info: run.info,
        frames: run.frames.len(),
        per_frame: PER_FRAME,
        t: b64.encode(&times),
        data: b64.encode(&data),
        bodies,
        paths,
        muscles: MUSCLES.to_vec(),
        cusp_medial: (Body::P3.index(), v3(&skel.cusp_points().0)),
        cusp_lateral: (Body::P4.index(), v3(&skel.cusp_points().1)),
        food_diameter,
        max_tension,
        spikes,
        rates: run.rates.map(|r| RatesData {
            t: r.t.iter().map(|&t| round(t)).collect(),
            types: r
                .types
                .iter()
                .map(|(n, v)| {
                    (
                        n.as_str(),
                        v.iter().map(|&x| (x * 100.0).round() / 100.0).collect(),
                    )
                })
                .collect(),
        }),
        cycles: run
            .cycles
            .iter()
            .map(|c| CycleData {
                start: round(c.start),
                end: round(c.end),
                class: c.class.name(),
            })
            .collect(),
        closed_below: run.closed_below,
    })
}

const TEMPLATE: &str = include_str!("viewer.html");
const SCRIPT: &str = include_str!("viewer.js");
const STYLE: &str = include_str!("viewer.css");

/// The self-contained page of `runs` (one, or several side by side in
/// lockstep), titled `title`.
pub fn page(title: &str, runs: &[Run]) -> Result<String, ViewError> {
    let data: Vec<RunData> = runs.iter().map(run_data).collect::<Result<_, _>>()?;
    #[derive(Serialize)]
    struct PageData<'a> {
        title: &'a str,
        version: &'static str,
        runs: Vec<RunData<'a>>,
    }
    let json = serde_json::to_string(&PageData {
        title,
        version: env!("CARGO_PKG_VERSION"),
        runs: data,
    })
    .map_err(|e| ViewError::Encode {
        kind: "page data",
        message: e.to_string(),
    })?;
    // Inside <script>, `</` could end the element: JSON allows `<\/`.
    let json = json.replace("</", "<\\/");
    Ok(TEMPLATE
        .replace("{{TITLE}}", &escape_html(title))
        .replace("/*{{STYLE}}*/", STYLE)
        .replace("{{DATA}}", &json)
        .replace("/*{{SCRIPT}}*/", SCRIPT))
}

fn escape_html(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}
