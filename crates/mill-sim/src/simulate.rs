//! One simulation: a model, a motor input, a duration; observations streamed
//! to a sink, divergence detected, cycles analysed, a decimated trace kept for
//! figures. Memory does not grow with the run length beyond the decimated
//! trace (at most [`TRACE_POINTS`] points) and one row per cycle.

use crate::SimError;
use chewing::{ChewingSummary, CuspSample, CycleAnalyser, CycleMetrics, summarise};
use integrator::{IntegratorError, Method, OutputGrid, State, Stats};
use mill_model::model::IntegratorKind;
use mill_model::model::{
    Drives, MillModel, MillState, MuscleDrives, MuscleRates, N_MUSCLES, Neuron, NeuronRates,
    Observation,
};
use mill_model::quasistatic;
use mill_model::run_config::RunConfig;
use mill_model::stability::Stiffness;
use ossicle_kin::Config;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;

/// Most points kept for figures.
pub const TRACE_POINTS: usize = 4000;

/// A decimated time series for figures.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    /// Time, s.
    pub t: Vec<f64>,
    /// Medial cusp y, mm.
    pub medial_y: Vec<f64>,
    /// Medial cusp z, mm.
    pub medial_z: Vec<f64>,
    /// Left lateral cusp x, mm.
    pub lateral_x: Vec<f64>,
    /// Left lateral cusp y, mm.
    pub lateral_y: Vec<f64>,
    /// Activations, per muscle.
    pub activation: [Vec<f64>; N_MUSCLES],
    /// The neuron type driving each muscle (the model's innervation; `None`:
    /// none, or not known, e.g. a trace read back from a file).
    pub drivers: [Option<&'static str>; N_MUSCLES],
}

impl Trace {
    fn push(&mut self, o: &Observation) {
        self.t.push(o.t);
        self.medial_y.push(o.medial.y);
        self.medial_z.push(o.medial.z);
        self.lateral_x.push(o.lateral.x);
        self.lateral_y.push(o.lateral.y);
        for (v, a) in self.activation.iter_mut().zip(o.activation) {
            v.push(a);
        }
    }
}

/// How far the flow lagged the equilibrium (see [`mill_model::quasistatic`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct LagStats {
    /// Checks made.
    pub samples: usize,
    /// Largest cusp lag, mm.
    pub max_mm: f64,
    /// Mean cusp lag, mm.
    pub mean_mm: f64,
}

/// Options of one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    /// Simulated time, s.
    pub duration: f64,
    /// Check the quasi-static lag every this many seconds (`None`: never).
    pub lag_every: Option<f64>,
    /// Keep the decimated [`Trace`] for figures (a sweep does not need it,
    /// and writing it costs a run about 8 %, mostly in cache traffic).
    pub trace: bool,
}

/// Where and why a run stopped early: one variant per check, carrying the
/// facts (its message, [`Divergence::what`], names the quantity). In
/// run.json it is `{"t": .., "what": ".."}`; read back from a file it is
/// [`Divergence::Recorded`].
#[derive(Debug, Clone, PartialEq)]
pub enum Divergence {
    /// A component of Theta is NaN or infinite.
    ThetaNonFinite {
        /// Time, s.
        t: f64,
        /// The component (index into `idx::NAMES`).
        index: usize,
    },
    /// A path's length is not positive.
    PathLength {
        /// Time, s.
        t: f64,
        /// The path (index into `PATH_NAMES`).
        path: usize,
        /// Its length, mm.
        length: f64,
    },
    /// A path's tension is NaN or infinite.
    PathTension {
        /// Time, s.
        t: f64,
        /// The path (index into `PATH_NAMES`).
        path: usize,
    },
    /// A muscle's CE length is not positive.
    CeLength {
        /// Time, s.
        t: f64,
        /// The muscle (index into `MUSCLES`).
        muscle: usize,
        /// Its CE length, mm.
        length: f64,
    },
    /// A cusp left the model's box (`limits.cusp_box_*`).
    CuspOutOfBox {
        /// Time, s.
        t: f64,
        /// "medial cusp" or "left lateral cusp".
        cusp: &'static str,
        /// Where it was, mm.
        at: [f64; 3],
        /// The box, mm.
        min: [f64; 3],
        /// The box, mm.
        max: [f64; 3],
    },
    /// A neuron type's drive is NaN or infinite (the motor input's fault).
    DriveNonFinite {
        /// Time, s.
        t: f64,
        /// The neuron type.
        neuron: mill_model::model::Neuron,
    },
    /// A state component became NaN or infinite inside a step.
    StateNonFinite {
        /// Time, s.
        t: f64,
        /// The component.
        index: usize,
    },
    /// The integrator gave up (its own message).
    Integrator {
        /// Time, s.
        t: f64,
        /// What it said.
        message: String,
    },
    /// A divergence read back from a run.json: its time and message.
    Recorded {
        /// Time, s.
        t: f64,
        /// The message.
        what: String,
    },
}

impl Divergence {
    /// When the run stopped, s.
    pub fn t(&self) -> f64 {
        match self {
            Self::ThetaNonFinite { t, .. }
            | Self::PathLength { t, .. }
            | Self::PathTension { t, .. }
            | Self::CeLength { t, .. }
            | Self::CuspOutOfBox { t, .. }
            | Self::DriveNonFinite { t, .. }
            | Self::StateNonFinite { t, .. }
            | Self::Integrator { t, .. }
            | Self::Recorded { t, .. } => *t,
        }
    }

    /// What went wrong, naming the quantity (run.json's `what`).
    pub fn what(&self) -> String {
        match self {
            Self::ThetaNonFinite { index, .. } => format!(
                "Theta component {} ({}) is non-finite",
                index,
                ossicle_kin::math::idx::NAMES[*index]
            ),
            Self::PathLength { path, length, .. } => format!(
                "path {} has length {} mm",
                ossicle_kin::PATH_NAMES[*path],
                length
            ),
            Self::PathTension { path, .. } => format!(
                "path {} has non-finite tension",
                ossicle_kin::PATH_NAMES[*path]
            ),
            Self::CeLength { muscle, length, .. } => format!(
                "CE length of {} is {} mm",
                mill_model::model::MUSCLES[*muscle],
                length
            ),
            Self::CuspOutOfBox {
                cusp, at, min, max, ..
            } => format!(
                "{cusp} at ({:.3}, {:.3}, {:.3}) mm left the box {:?} .. {:?} (limits.cusp_box_*)",
                at[0], at[1], at[2], min, max
            ),
            Self::DriveNonFinite { neuron, .. } => format!(
                "the neural drive of {} is non-finite (the motor input, not the model: \
                 too many spikes too close together?)",
                neuron.name()
            ),
            Self::StateNonFinite { index, .. } => {
                format!("state component {index} became non-finite")
            }
            Self::Integrator { message, .. } => message.clone(),
            Self::Recorded { what, .. } => what.clone(),
        }
    }
}

/// run.json's shape of a divergence.
#[derive(Serialize, Deserialize)]
struct DivergenceRecord {
    t: f64,
    what: String,
}

impl Serialize for Divergence {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        DivergenceRecord {
            t: self.t(),
            what: self.what(),
        }
        .serialize(s)
    }
}

impl<'de> Deserialize<'de> for Divergence {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let r = DivergenceRecord::deserialize(d)?;
        Ok(Self::Recorded {
            t: r.t,
            what: r.what,
        })
    }
}

/// The result of a run (complete or not).
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// Integrator statistics.
    pub stats: Stats,
    /// Per-cycle metrics.
    pub cycles: Vec<CycleMetrics>,
    /// Means over the steady cycles.
    pub summary: ChewingSummary,
    /// Decimated trace for figures.
    pub trace: Trace,
    /// Quasi-static lag.
    pub lag: LagStats,
    /// Largest cusp excursion from rest over the run, mm (the scale of the motion).
    pub motion_mm: f64,
    /// `Some` if the run stopped early.
    pub divergence: Option<Divergence>,
    /// Last time reached, s.
    pub t_end: f64,
    /// The mean forward movement while closed over the steady cycles at each
    /// of the run's extra closed criteria ([`RunConfig::criteria`]), mm.
    pub at_criteria: Vec<f64>,
    /// The stiffest point met (the largest CE self-rate over the output
    /// rows), and whether a fixed RK4 step was stable there.
    pub stiffness: Option<Stiffness>,
    /// The lateral gap at or below which the analysis counted the teeth
    /// closed, mm (the rest gap less `analysis.closed_gap_change`).
    pub closed_below: f64,
}

/// Runs `model` under `drives` (one per neuron type) from the rest state.
/// `cycle_starts` cut the run into cycles for the analysis; `sink` receives
/// every observation (return `Break` to stop, e.g. on a write error);
/// `progress` receives the fraction done.
pub fn run(
    model: &MillModel,
    cfg: &RunConfig,
    drives: &Drives,
    cycle_starts: Vec<f64>,
    opts: &RunOptions,
    sink: impl FnMut(&Observation) -> ControlFlow<()>,
    progress: impl FnMut(f64),
) -> Result<RunOutcome, SimError> {
    run_stimulated(model, cfg, drives, None, cycle_starts, opts, sink, progress)
}

/// [`run`] with muscles also stimulated directly (`stimuli`, in
/// [`mill_model::model::MUSCLES`] order; [`crate::stimulus::Stimulation::drives`]):
/// each stimulus's drive adds to its muscle's nerve drive, in the equations
/// and in the observations' `drive`.
#[allow(clippy::too_many_arguments)]
pub fn run_stimulated(
    model: &MillModel,
    cfg: &RunConfig,
    drives: &Drives,
    stimuli: Option<&MuscleDrives>,
    cycle_starts: Vec<f64>,
    opts: &RunOptions,
    mut sink: impl FnMut(&Observation) -> ControlFlow<()>,
    mut progress: impl FnMut(f64),
) -> Result<RunOutcome, SimError> {
    run_stimulated_dyn(
        model,
        cfg,
        drives,
        stimuli,
        cycle_starts,
        opts,
        &mut sink,
        &mut progress,
    )
}

/// [`run_stimulated`]'s body, not generic: the integrators and the model are
/// compiled for it once, here, instead of in every crate that runs the
/// mill with closures of its own (a call through `dyn` per output row
/// costs nothing beside a row's work).
#[allow(clippy::too_many_arguments)]
fn run_stimulated_dyn(
    model: &MillModel,
    cfg: &RunConfig,
    drives: &Drives,
    stimuli: Option<&MuscleDrives>,
    cycle_starts: Vec<f64>,
    opts: &RunOptions,
    sink: &mut dyn FnMut(&Observation) -> ControlFlow<()>,
    progress: &mut dyn FnMut(f64),
) -> Result<RunOutcome, SimError> {
    let system = model.stimulated_system(drives, stimuli);
    let y0 = model.rest_state()?;
    run_system(
        model,
        cfg,
        &system,
        y0,
        |t, y| (*y, system.drive_at(t), system.stimulus_at(t)),
        Cycles::Starts(cycle_starts),
        opts,
        sink,
        progress,
    )
}

/// Where the cycles of the analysis begin.
#[derive(Debug, Clone, PartialEq)]
pub enum Cycles {
    /// At these times (from the pattern or the spike input).
    Starts(Vec<f64>),
    /// Where the drive of this neuron type rises through this value (a
    /// network's own rhythm).
    Onsets {
        /// The neuron type.
        neuron: Neuron,
        /// Drive level.
        level: f64,
    },
}

/// Everything a run does at its output times, apart from integrating:
/// divergence checks, the chewing analysis, the decimated trace, the
/// quasi-static check, progress and the caller's sink. Shared by every way
/// of integrating a run ([`run_system`], multirate loops).
pub struct Recorder<'m> {
    model: &'m MillModel,
    cfg: &'m RunConfig,
    duration: f64,
    rest_cusps: ossicle_kin::Cusps,
    /// Every how many outputs the trace takes a point (`None`: no trace).
    stride: Option<usize>,
    lag_stride: Option<u64>,
    onset: Option<(Neuron, f64)>,
    analyser: CycleAnalyser,
    prev_drive: f64,
    trace: Trace,
    lag: LagStats,
    lag_error: Option<SimError>,
    /// The largest CE self-rate met, its time and state.
    stiffest: Option<(f64, f64, MillState)>,
    divergence: Option<Divergence>,
    motion: f64,
    k: u64,
    t_end: f64,
    last_progress: f64,
    /// Time of the last analysis sample.
    last_sample: f64,
}

impl<'m> Recorder<'m> {
    /// A recorder for a run of `opts.duration` seconds with outputs every
    /// `cfg.solver.output_step`.
    pub fn new(
        model: &'m MillModel,
        cfg: &'m RunConfig,
        cycles: Cycles,
        opts: &RunOptions,
    ) -> Result<Self, SimError> {
        mill_model::config::positive("run", "duration", opts.duration, "s")?;
        let step = cfg.solver.output_step;
        let outputs = output_grid(cfg, opts)?.len() as usize;
        let rest_cusps = model.skeleton().cusps(model.skeleton().rest());
        let (starts, onset) = match cycles {
            Cycles::Starts(s) => (s, None),
            Cycles::Onsets { neuron, level } => (Vec::new(), Some((neuron, level))),
        };
        Ok(Self {
            model,
            cfg,
            duration: opts.duration,
            rest_cusps,
            stride: opts.trace.then(|| outputs.div_ceil(TRACE_POINTS).max(1)),
            lag_stride: opts.lag_every.map(|e| ((e / step).round() as u64).max(1)),
            onset,
            analyser: CycleAnalyser::new(starts, model.rest_gap(), cfg.analysis)
                .with_criteria(cfg.criteria.clone()),
            prev_drive: f64::INFINITY,
            trace: Trace {
                drivers: model.innervation().map(|n| n.map(Neuron::name)),
                ..Trace::default()
            },
            lag: LagStats::default(),
            lag_error: None,
            stiffest: None,
            divergence: None,
            motion: 0.0,
            k: 0,
            t_end: 0.0,
            last_progress: 0.0,
            last_sample: f64::NEG_INFINITY,
        })
    }

    /// Whether the `k`-th output (0 at `t = 0`) goes into the decimated trace,
    /// for traces kept alongside (the network's in a closed loop).
    pub fn traces(&self, k: usize) -> bool {
        self.stride.is_some_and(|stride| k % stride == 0)
    }

    /// Records the mill state `y` at output time `t` under drives `n`;
    /// `Break` when the run must stop (divergence, or the sink says so).
    pub fn observe(
        &mut self,
        t: f64,
        y: &MillState,
        n: &NeuronRates,
        sink: &mut impl FnMut(&Observation) -> ControlFlow<()>,
        progress: &mut impl FnMut(f64),
    ) -> ControlFlow<()> {
        self.observe_stimulated(t, y, n, None, sink, progress)
    }

    /// [`Recorder::observe`] with the muscles' direct stimuli `s` at `t`
    /// (added to the observation's per-muscle `drive`).
    pub fn observe_stimulated(
        &mut self,
        t: f64,
        y: &MillState,
        n: &NeuronRates,
        s: Option<&MuscleRates>,
        sink: &mut impl FnMut(&Observation) -> ControlFlow<()>,
        progress: &mut impl FnMut(f64),
    ) -> ControlFlow<()> {
        let model = self.model;
        if let Some(k) = n.iter().position(|v| !v.is_finite()) {
            self.divergence = Some(Divergence::DriveNonFinite {
                t,
                neuron: mill_model::model::Neuron::ALL[k],
            });
            return ControlFlow::Break(());
        }
        let mut o = model.observe(t, y, n);
        if let Some(s) = s {
            for (d, s) in o.drive.iter_mut().zip(s) {
                *d += s;
            }
        }
        if let Some(d) = check(t, &o, &self.cfg.limits) {
            self.divergence = Some(d);
            return ControlFlow::Break(());
        }
        self.t_end = t;
        let rate = mill_model::stability::ce_rates(model, y, &o.lengths)
            .iter()
            .fold(0.0, |m: f64, r| m.max(r.abs()));
        if self.stiffest.is_none_or(|(r, _, _)| rate > r) {
            self.stiffest = Some((rate, t, *y));
        }
        self.motion = self
            .motion
            .max((o.medial - self.rest_cusps.medial).norm())
            .max((o.lateral - self.rest_cusps.left).norm());
        if self.k == 0 {
            // The state the run starts from; later samples come from the steps.
            self.push_sample(t, o.medial.y, o.lateral_gap());
        }
        if self.traces(self.k as usize) {
            self.trace.push(&o);
        }
        if let Some(ls) = self.lag_stride {
            if self.k % ls == 0 && self.lag_error.is_none() {
                match quasistatic::lag(model, y) {
                    Ok(l) => {
                        self.lag.samples += 1;
                        self.lag.max_mm = self.lag.max_mm.max(l);
                        self.lag.mean_mm += l;
                    }
                    Err(e) => self.lag_error = Some(e.into()),
                }
            }
        }
        self.k += 1;
        if t - self.last_progress >= 0.01 * self.duration {
            self.last_progress = t;
            progress(t / self.duration);
        }
        sink(&o)
    }

    /// Feeds the chewing analysis from one accepted integrator step `(t0,
    /// t1]`: its end `theta1`, and when the step is longer than the
    /// analysis's `sample_step`, evenly spaced points inside it from the
    /// method's solution `within` (the configuration's 10 leading
    /// components). The analysis so sees the same samples whatever the
    /// output grid (docs/simulate.md).
    ///
    /// `drives`: the neuron-type drives at `t1`, for cycles that start at a
    /// drive's onsets ([`Cycles::Onsets`]): with the drive at the previous
    /// step's end, the onset is found within the step (the drive taken
    /// linear across it), so the cycle boundaries, like the metrics, do not
    /// depend on the output grid.
    pub fn sample_step(
        &mut self,
        t0: f64,
        t1: f64,
        theta1: &Config,
        within: &dyn Fn(f64) -> Config,
        drives: Option<&NeuronRates>,
    ) {
        let h = t1 - t0;
        let m = (h / self.cfg.analysis.sample_step * (1.0 - 1e-9))
            .ceil()
            .max(1.0) as usize;
        let mut onset = match (self.onset, drives) {
            (Some((neuron, level)), Some(n1)) => {
                let (a, b) = (self.prev_drive, n1[neuron.index()]);
                self.prev_drive = b;
                (a < level && b >= level).then(|| t0 + h * ((level - a) / (b - a)).clamp(0.0, 1.0))
            }
            _ => None,
        };
        let skel = self.model.skeleton();
        for k in 1..=m {
            let t = if k == m {
                t1
            } else {
                t0 + h * k as f64 / m as f64
            };
            if let Some(to) = onset.filter(|to| t >= *to) {
                self.analyser.begin_cycle(to);
                onset = None;
            }
            let c = if k == m {
                skel.cusps_fast(theta1)
            } else {
                skel.cusps_fast(&within(t))
            };
            self.push_sample(t, c.medial.y, 2.0 * c.left.x);
        }
    }

    /// One analysis sample, in time order (a repeated time, as at the start
    /// of a multirate interval, is the same sample and is skipped).
    fn push_sample(&mut self, t: f64, medial_y: f64, gap: f64) {
        if t <= self.last_sample {
            return;
        }
        self.last_sample = t;
        self.analyser.push(CuspSample { t, medial_y, gap });
    }

    /// The outcome, given how the integration ended and the work it did
    /// (counted also when it stopped early).
    pub fn finish(
        mut self,
        result: Result<(), IntegratorError>,
        stats: Stats,
        progress: &mut impl FnMut(f64),
    ) -> Result<RunOutcome, SimError> {
        if let Some(e) = self.lag_error {
            return Err(e);
        }
        match result {
            Ok(()) | Err(IntegratorError::Stopped { .. }) => {}
            Err(IntegratorError::NonFinite { t, index }) => {
                self.divergence = Some(Divergence::StateNonFinite { t, index });
            }
            Err(source) => {
                self.divergence = Some(Divergence::Integrator {
                    t: self.t_end,
                    message: source.to_string(),
                });
            }
        }
        if self.lag.samples > 0 {
            self.lag.mean_mm /= self.lag.samples as f64;
        }
        progress(1.0);
        let (cycles, at_criteria) = self.analyser.finish_with_criteria();
        let rk4_step =
            (self.cfg.solver.integrator == IntegratorKind::Rk4).then_some(self.cfg.solver.dt);
        let stiffness = self
            .stiffest
            .map(|(_, t, y)| Stiffness::at(self.model, t, &y, rk4_step));
        Ok(RunOutcome {
            at_criteria,
            stats,
            summary: summarise(&cycles),
            cycles,
            trace: self.trace,
            lag: self.lag,
            motion_mm: self.motion,
            divergence: self.divergence,
            t_end: self.t_end,
            stiffness,
            closed_below: self.cfg.closed_gap_below(self.model),
        })
    }
}

/// The run loop for any system whose state contains the mill's: `split(t, y)`
/// gives the mill state, the neuron-type drives and the muscles' direct
/// stimuli (if any) at `t`.
#[allow(clippy::too_many_arguments)]
pub fn run_system<const N: usize, S: integrator::Linearize<N>>(
    model: &MillModel,
    cfg: &RunConfig,
    system: &S,
    y0: State<N>,
    split: impl Fn(f64, &State<N>) -> (MillState, NeuronRates, Option<MuscleRates>),
    cycles: Cycles,
    opts: &RunOptions,
    mut sink: impl FnMut(&Observation) -> ControlFlow<()>,
    mut progress: impl FnMut(f64),
) -> Result<RunOutcome, SimError> {
    let rec = std::cell::RefCell::new(Recorder::new(model, cfg, cycles, opts)?);
    let grid = output_grid(cfg, opts)?;
    let method = cfg.method()?;
    let mut stats = Stats::default();
    let mut on_step = |t0: f64, t1: f64, y1: &State<N>, within: &dyn Fn(f64) -> State<N>| {
        rec.borrow_mut()
            .sample_step(t0, t1, &theta_of(y1), &|s| theta_of(&within(s)), None);
    };
    let run = integrator::Run::new(system, &grid, y0).with_step_observer(&mut on_step);
    let result = method.integrate_run(
        run,
        |t, yy: &State<N>| {
            let (y, n, s) = split(t, yy);
            rec.borrow_mut()
                .observe_stimulated(t, &y, &n, s.as_ref(), &mut sink, &mut progress)
        },
        &mut stats,
    );
    rec.into_inner().finish(result, stats, &mut progress)
}

/// The configuration `Theta`: the leading 10 components of a state that
/// contains the mill's.
pub(crate) fn theta_of<const N: usize>(y: &State<N>) -> Config {
    Config::from_fn(|i, _| y[i])
}

/// The output times of a run: every `output_step` of the solver from 0 to
/// the run's duration.
pub(crate) fn output_grid(cfg: &RunConfig, opts: &RunOptions) -> Result<OutputGrid, SimError> {
    OutputGrid::new(0.0, opts.duration, cfg.solver.output_step).map_err(|source| SimError::Grid {
        context: "output grid".into(),
        source,
    })
}

/// The divergence checks on one observation.
fn check(t: f64, o: &Observation, limits: &mill_model::model::Limits) -> Option<Divergence> {
    if let Some(index) = o.theta.iter().position(|v| !v.is_finite()) {
        return Some(Divergence::ThetaNonFinite { t, index });
    }
    for path in 0..ossicle_kin::N_PATHS {
        if !(o.lengths[path] > 0.0) {
            return Some(Divergence::PathLength {
                t,
                path,
                length: o.lengths[path],
            });
        }
        if !o.tensions[path].is_finite() {
            return Some(Divergence::PathTension { t, path });
        }
    }
    for (muscle, lc) in o.ce.iter().enumerate() {
        if !(*lc > 0.0) {
            return Some(Divergence::CeLength {
                t,
                muscle,
                length: *lc,
            });
        }
    }
    for (cusp, p) in [("medial cusp", o.medial), ("left lateral cusp", o.lateral)] {
        for k in 0..3 {
            if !(p[k] >= limits.cusp_box_min[k] && p[k] <= limits.cusp_box_max[k]) {
                return Some(Divergence::CuspOutOfBox {
                    t,
                    cusp,
                    at: [p.x, p.y, p.z],
                    min: limits.cusp_box_min,
                    max: limits.cusp_box_max,
                });
            }
        }
    }
    None
}

/// The record of one run: what run.json holds, written by a run and read
/// back by `compare` and `view` (one type both ways). Keys that records of
/// older versions lack read as absent (`None`, empty, 0); other keys are
/// ignored, so that those records still read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// Version of the program that wrote it.
    #[serde(default)]
    pub version: String,
    /// Model (with geometry and muscles) hash, FNV-1a, hex.
    pub model_hash: String,
    /// Motor input hash, FNV-1a, hex.
    pub input_hash: String,
    /// Input name (pattern or spike file).
    pub input: String,
    /// `rk4`, `adaptive` or `rosenbrock`.
    pub integrator: String,
    /// Simulated time asked for, s (absent in records of older versions).
    #[serde(default)]
    pub duration: Option<f64>,
    /// Time reached, s (absent in records of older versions).
    #[serde(default)]
    pub t_end: Option<f64>,
    /// False when the run stopped early.
    pub complete: bool,
    /// Why it stopped early.
    #[serde(default)]
    pub divergence: Option<Divergence>,
    /// Accepted steps.
    #[serde(default)]
    pub steps: u64,
    /// Rejected steps.
    #[serde(default)]
    pub rejected: u64,
    /// Right-hand-side evaluations.
    #[serde(default)]
    pub rhs_evals: u64,
    /// Wall time of the integration, s.
    #[serde(default)]
    pub wall_time_s: f64,
    /// Quasi-static lag.
    #[serde(default)]
    pub quasi_static_lag: LagStats,
    /// Largest cusp excursion from rest, mm.
    #[serde(default)]
    pub motion_mm: f64,
    /// Means over steady cycles; absent (null) when the run has no
    /// complete cycle, rather than zeros that would read as a result.
    pub summary: Option<ChewingSummary>,
    /// Every cycle.
    #[serde(default)]
    pub cycles: Vec<CycleMetrics>,
    /// The lateral gap below which the teeth count as closed, mm (the rest
    /// gap minus `analysis.closed_gap_change`; absent in records of older
    /// versions).
    #[serde(default)]
    pub closed_gap_below_mm: Option<f64>,
    /// Every `--set PATH=VALUE` the model and input were changed by.
    #[serde(default)]
    pub overrides: Vec<String>,
    /// The modulator presets acting on the muscles (`--on-muscles`), by file.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub muscle_modulators: Vec<String>,
    /// What trajectory.csv held when it was written (set by the run
    /// folder's writer; absent in records of older versions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory: Option<crate::runs::TrajectoryStamp>,
    /// The stiffest point of the run and, for a fixed RK4 step, whether
    /// the step was inside the stability region there (absent in records
    /// of older versions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<Stiffness>,
    /// The muscles stimulated directly (the wire electrode), if any.
    #[serde(
        default,
        skip_serializing_if = "crate::stimulus::Stimulation::is_empty"
    )]
    pub stimulate: crate::stimulus::Stimulation,
}

impl RunRecord {
    /// The record of an outcome of `model` run under `cfg`.
    pub fn new(
        model: &MillModel,
        cfg: &RunConfig,
        input: &str,
        input_hash: u64,
        duration: f64,
        outcome: &RunOutcome,
        wall_time_s: f64,
    ) -> Self {
        Self {
            version: env!("CARGO_PKG_VERSION").to_owned(),
            model_hash: format!("{:016x}", model.hash()),
            input_hash: format!("{input_hash:016x}"),
            input: input.to_owned(),
            integrator: cfg.solver.integrator.name().to_owned(),
            duration: Some(duration),
            t_end: Some(outcome.t_end),
            complete: outcome.divergence.is_none(),
            divergence: outcome.divergence.clone(),
            steps: outcome.stats.steps,
            rejected: outcome.stats.rejected,
            rhs_evals: outcome.stats.rhs_evals,
            wall_time_s,
            quasi_static_lag: outcome.lag,
            motion_mm: outcome.motion_mm,
            summary: (outcome.summary.cycles > 0).then_some(outcome.summary),
            cycles: outcome.cycles.clone(),
            closed_gap_below_mm: Some(cfg.closed_gap_below(model)),
            overrides: Vec::new(),
            muscle_modulators: model.modulators().to_vec(),
            trajectory: None,
            stiffness: outcome.stiffness.clone(),
            stimulate: crate::stimulus::Stimulation::default(),
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod divergence_tests {
    use super::Divergence;

    /// run.json keeps its `{"t", "what"}` shape; read back, the message is
    /// the same.
    #[test]
    fn a_divergence_is_written_as_time_and_message_and_read_back() {
        let d = Divergence::CuspOutOfBox {
            t: 1.25,
            cusp: "medial cusp",
            at: [0.0, 1.0, 9.5],
            min: [-30.0; 3],
            max: [30.0, 30.0, 9.0],
        };
        let json = serde_json::to_string(&d).unwrap();
        assert_eq!(
            json,
            format!(
                "{{\"t\":1.25,\"what\":{}}}",
                serde_json::to_string(&d.what()).unwrap()
            )
        );
        assert!(
            d.what()
                .starts_with("medial cusp at (0.000, 1.000, 9.500) mm left the box")
        );
        let back: Divergence = serde_json::from_str(&json).unwrap();
        assert_eq!(
            back,
            Divergence::Recorded {
                t: 1.25,
                what: d.what()
            }
        );
    }
}
