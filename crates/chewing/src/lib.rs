//! Chewing analysis per gastric cycle and a classifier of the cycle after
//! Heinzel (1988a, b): *cut and grind* (the lateral teeth close first, then
//! grind along the medial tooth while it moves forward) and *squeeze* (the
//! three cusps move together).
//!
//! Per cycle, from the cusp trajectories (mm, s):
//! * forward excursion: range of the medial cusp's y (forward is -y);
//! * lateral gap open / closed: largest and smallest distance between the two
//!   lateral cusps;
//! * closed: the gap is at least `closed_gap_change` mm smaller than at rest
//!   (the same criterion for every cycle and every input, so that runs compare);
//! * forward movement while closed: the medial cusp's forward travel (sum of
//!   its forward steps) while the lateral teeth are closed, each sample
//!   interval weighted by the share of it spent closed ([`closed_share`]);
//! * closure phase: (time of the smallest gap - time of the most forward
//!   medial position) / period, wrapped to [-0.5, 0.5): negative when the
//!   lateral teeth close before the medial tooth is fully protracted.
//!
//! Classifier (thresholds in [`AnalysisParams`], all assumed):
//! * `other` if the medial excursion or the gap range is below `min_motion` mm,
//!   or the lateral teeth never close;
//! * `cut-and-grind` if the forward movement while closed is at least
//!   `grind_fraction` of the excursion (the teeth grind while the medial tooth
//!   moves forward, Heinzel 1988a);
//! * `squeeze` if the closure phase is within `squeeze_phase` of 0 (the three
//!   cusps meet together, Heinzel 1988b);
//! * `other` otherwise.

use serde::{Deserialize, Serialize};

/// Thresholds of the analysis (model config `[analysis]`), all assumed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnalysisParams {
    /// Narrowing of the lateral gap from rest (mm) from which the teeth count as closed.
    pub closed_gap_change: f64,
    /// Smallest motion (mm) that counts as chewing.
    pub min_motion: f64,
    /// Share of the forward excursion made while closed for cut-and-grind.
    pub grind_fraction: f64,
    /// Largest |closure phase| (cycles) of a squeeze.
    pub squeeze_phase: f64,
    /// The analysis samples the cusps at every integrator step and at least
    /// this often (s), whatever the output rows: the metrics do not depend
    /// on `output_step`.
    #[serde(default = "default_sample_step")]
    pub sample_step: f64,
}

fn default_sample_step() -> f64 {
    0.01
}

impl Default for AnalysisParams {
    fn default() -> Self {
        Self {
            closed_gap_change: 1.0,
            min_motion: 0.1,
            grind_fraction: 0.5,
            squeeze_phase: 0.15,
            sample_step: default_sample_step(),
        }
    }
}

/// A cycle's class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CycleClass {
    /// Lateral teeth close, then grind while the medial tooth moves forward.
    CutAndGrind,
    /// The three cusps move together.
    Squeeze,
    /// Neither (or no chewing).
    Other,
}

impl CycleClass {
    /// Name as printed.
    pub fn name(self) -> &'static str {
        match self {
            CycleClass::CutAndGrind => "cut-and-grind",
            CycleClass::Squeeze => "squeeze",
            CycleClass::Other => "other",
        }
    }
}

/// The metrics of one cycle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CycleMetrics {
    /// Start, s.
    pub start: f64,
    /// End, s.
    pub end: f64,
    /// Range of the medial cusp's y, mm.
    pub forward_excursion: f64,
    /// Largest lateral gap, mm.
    pub gap_open: f64,
    /// Smallest lateral gap, mm.
    pub gap_closed: f64,
    /// Closure phase, cycles.
    pub closure_phase: f64,
    /// Forward travel of the medial cusp while the lateral teeth are closed, mm.
    pub forward_while_closed: f64,
    /// The class.
    pub class: CycleClass,
}

/// One sample the analysis needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CuspSample {
    /// Time, s.
    pub t: f64,
    /// Medial cusp y, mm.
    pub medial_y: f64,
    /// Lateral gap, mm.
    pub gap: f64,
}

/// Analyses one cycle's samples (at least two); `rest_gap` is the lateral gap at rest.
pub fn analyse(
    samples: &[CuspSample],
    start: f64,
    end: f64,
    rest_gap: f64,
    p: &AnalysisParams,
) -> Option<CycleMetrics> {
    if samples.len() < 2 {
        return None;
    }
    let (mut y_min, mut y_max, mut t_forward) = (f64::INFINITY, f64::NEG_INFINITY, start);
    let (mut g_min, mut g_max, mut t_closed) = (f64::INFINITY, f64::NEG_INFINITY, start);
    for s in samples {
        if s.medial_y < y_min {
            y_min = s.medial_y;
            t_forward = s.t;
        }
        y_max = y_max.max(s.medial_y);
        if s.gap < g_min {
            g_min = s.gap;
            t_closed = s.t;
        }
        g_max = g_max.max(s.gap);
    }
    let threshold = rest_gap - p.closed_gap_change;
    let forward_while_closed = forward_while_closed(samples, threshold);
    let period = end - start;
    let mut phase = (t_closed - t_forward) / period;
    phase -= (phase + 0.5).floor();
    let mut m = CycleMetrics {
        start,
        end,
        forward_excursion: y_max - y_min,
        gap_open: g_max,
        gap_closed: g_min,
        closure_phase: phase,
        forward_while_closed,
        class: CycleClass::Other,
    };
    m.class = classify(&m, threshold, p);
    Some(m)
}

/// The class of a cycle's metrics (the rules of the crate's header);
/// `closed_below`: the gap (mm) at or below which the teeth count as
/// closed (the rest gap less `closed_gap_change`).
pub fn classify(m: &CycleMetrics, closed_below: f64, p: &AnalysisParams) -> CycleClass {
    let excursion = m.forward_excursion;
    if excursion < p.min_motion
        || m.gap_open - m.gap_closed < p.min_motion
        || m.gap_closed > closed_below
    {
        CycleClass::Other
    } else if m.forward_while_closed >= p.grind_fraction * excursion {
        CycleClass::CutAndGrind
    } else if m.closure_phase.abs() <= p.squeeze_phase {
        CycleClass::Squeeze
    } else {
        CycleClass::Other
    }
}

/// How far a cycle is from being classed `class` ([`classify`]), in units
/// of the classifier's own thresholds: the largest of the ratios that each
/// of the class's conditions needs at most 1 (motion over `min_motion`,
/// the gap's range over it, the closest gap against `closed_below` in
/// units of `closed_gap_change`; for cut-and-grind the grind share over
/// `grind_fraction`, for squeeze its inverse and the closure phase over
/// `squeeze_phase`). At most 1 exactly when the cycle is of the class,
/// but on the boundary of the squeeze's strict "less than `grind_fraction`",
/// where it is 1 and the cycle cut-and-grind. A graded distance for
/// inferring which inputs give a class. `None` for [`CycleClass::Other`],
/// which is no behaviour of its own.
pub fn class_margin(
    m: &CycleMetrics,
    class: CycleClass,
    closed_below: f64,
    p: &AnalysisParams,
) -> Option<f64> {
    // a / b with 0 / 0 = 0 and a / 0 = inf for a > 0.
    let ratio = |a: f64, b: f64| {
        if b > 0.0 {
            a / b
        } else if a > 0.0 {
            f64::INFINITY
        } else {
            0.0
        }
    };
    let chewing = ratio(p.min_motion, m.forward_excursion)
        .max(ratio(p.min_motion, m.gap_open - m.gap_closed))
        .max(1.0 + ratio(m.gap_closed - closed_below, p.closed_gap_change));
    let grind = p.grind_fraction * m.forward_excursion;
    let own = match class {
        CycleClass::CutAndGrind => ratio(grind, m.forward_while_closed),
        CycleClass::Squeeze => {
            ratio(m.forward_while_closed, grind).max(ratio(m.closure_phase.abs(), p.squeeze_phase))
        }
        CycleClass::Other => return None,
    };
    let d = chewing.max(own);
    Some(if d.is_nan() { f64::INFINITY } else { d })
}

/// The medial cusp's forward travel (mm) while the lateral gap is at or
/// below `threshold` (mm), over one cycle's samples.
pub fn forward_while_closed(samples: &[CuspSample], threshold: f64) -> f64 {
    samples
        .windows(2)
        .map(|w| {
            closed_share(w[0].gap, w[1].gap, threshold) * (w[0].medial_y - w[1].medial_y).max(0.0)
        })
        .sum()
}

/// The share of a sample interval in which the lateral teeth are closed
/// (gap at or below `threshold`), the gap taken linear across it: 1 or 0
/// when both ends are on one side, the fraction up to the crossing
/// otherwise. So the forward movement while closed changes continuously
/// when a parameter moves a crossing across a sample.
pub fn closed_share(g0: f64, g1: f64, threshold: f64) -> f64 {
    match (g0 <= threshold, g1 <= threshold) {
        (true, true) => 1.0,
        (false, false) => 0.0,
        // Closing within the interval: closed from the crossing to the end.
        (false, true) => (threshold - g1) / (g0 - g1),
        // Opening: closed from the start to the crossing.
        (true, false) => (threshold - g0) / (g1 - g0),
    }
}

/// Streams samples and cuts them into cycles at given start times; memory is
/// one cycle's samples, whatever the run length.
#[derive(Debug, Clone)]
pub struct CycleAnalyser {
    rest_gap: f64,
    params: AnalysisParams,
    starts: Vec<f64>,
    next: usize,
    current: Vec<CuspSample>,
    cycles: Vec<CycleMetrics>,
    /// Other closed criteria (`closed_gap_change`, mm) at which the forward
    /// movement while closed is also measured, and its value per cycle.
    criteria: Vec<f64>,
    at_criteria: Vec<Vec<f64>>,
}

impl CycleAnalyser {
    /// Cycles start at `starts` (sorted); the last one ends at the next start
    /// or is dropped if the run ends first. `rest_gap`: the lateral gap at rest, mm.
    pub fn new(starts: Vec<f64>, rest_gap: f64, params: AnalysisParams) -> Self {
        Self {
            rest_gap,
            params,
            starts,
            next: 0,
            current: Vec::new(),
            cycles: Vec::new(),
            criteria: Vec::new(),
            at_criteria: Vec::new(),
        }
    }

    /// Also measures the forward movement while closed at each of these
    /// closed criteria (`closed_gap_change`, mm) in every cycle: the claim
    /// of a robustness analysis as a function of its criterion, from one run.
    pub fn with_criteria(mut self, criteria: Vec<f64>) -> Self {
        self.criteria = criteria;
        self
    }

    /// Analyses the current samples as the cycle `[a, b)`.
    fn close_cycle(&mut self, a: f64, b: f64) {
        if let Some(m) = analyse(&self.current, a, b, self.rest_gap, &self.params) {
            self.cycles.push(m);
            let at = self
                .criteria
                .iter()
                .map(|c| forward_while_closed(&self.current, self.rest_gap - c))
                .collect();
            self.at_criteria.push(at);
        }
    }

    /// Starts a new cycle at `t` (cycles found while running): the samples
    /// since the previous start form a cycle.
    pub fn begin_cycle(&mut self, t: f64) {
        if let Some(&prev) = self.starts.last() {
            self.close_cycle(prev, t);
        }
        self.starts.push(t);
        self.current.clear();
        self.next = self.starts.len();
    }

    /// Adds the sample at time `s.t`.
    pub fn push(&mut self, s: CuspSample) {
        while self.next < self.starts.len() && s.t >= self.starts[self.next] - 1e-12 {
            if self.next > 0 {
                let (a, b) = (self.starts[self.next - 1], self.starts[self.next]);
                // The boundary sample belongs to both cycles.
                self.current.push(s);
                self.close_cycle(a, b);
            }
            self.current.clear();
            self.next += 1;
        }
        if self.next > 0 {
            self.current.push(s);
        }
    }

    /// The complete cycles.
    pub fn finish(self) -> Vec<CycleMetrics> {
        self.cycles
    }

    /// The complete cycles, and the mean forward movement while closed over
    /// the steady cycles (as [`summarise`] takes them) at each criterion of
    /// [`Self::with_criteria`] (`NaN` without a cycle).
    pub fn finish_with_criteria(self) -> (Vec<CycleMetrics>, Vec<f64>) {
        let steady = steady(&self.at_criteria);
        let means = (0..self.criteria.len())
            .map(|k| steady.iter().map(|c| c[k]).sum::<f64>() / steady.len() as f64)
            .collect();
        (self.cycles, means)
    }
}

/// Means over the steady cycles (all but the first, when there are two or more).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct ChewingSummary {
    /// Cycles averaged.
    pub cycles: usize,
    /// Mean forward excursion, mm.
    pub forward_excursion: f64,
    /// Mean open gap, mm.
    pub gap_open: f64,
    /// Mean closed gap, mm.
    pub gap_closed: f64,
    /// Mean closure phase, cycles.
    pub closure_phase: f64,
    /// Mean forward movement while closed, mm.
    pub forward_while_closed: f64,
    /// Cycles classed cut-and-grind.
    pub cut_and_grind: usize,
    /// Cycles classed squeeze.
    pub squeeze: usize,
    /// Other cycles.
    pub other: usize,
}

impl ChewingSummary {
    /// The class most of the steady cycles have (ties: cut-and-grind, then
    /// squeeze), `None` when there is no steady cycle to classify.
    pub fn class(&self) -> Option<&'static str> {
        if self.cycles == 0 {
            None
        } else if self.cut_and_grind >= self.squeeze.max(self.other) {
            Some("cut&grind")
        } else if self.squeeze >= self.other {
            Some("squeeze")
        } else {
            Some("other")
        }
    }
}

/// The steady cycles: all but the first, when there are two or more.
pub fn steady<T>(cycles: &[T]) -> &[T] {
    if cycles.len() >= 2 {
        &cycles[1..]
    } else {
        cycles
    }
}

/// Summarises cycles.
pub fn summarise(cycles: &[CycleMetrics]) -> ChewingSummary {
    let steady = steady(cycles);
    let n = steady.len();
    if n == 0 {
        return ChewingSummary::default();
    }
    let mean = |f: fn(&CycleMetrics) -> f64| steady.iter().map(f).sum::<f64>() / n as f64;
    let count = |c: CycleClass| steady.iter().filter(|m| m.class == c).count();
    ChewingSummary {
        cycles: n,
        forward_excursion: mean(|m| m.forward_excursion),
        gap_open: mean(|m| m.gap_open),
        gap_closed: mean(|m| m.gap_closed),
        closure_phase: mean(|m| m.closure_phase),
        forward_while_closed: mean(|m| m.forward_while_closed),
        cut_and_grind: count(CycleClass::CutAndGrind),
        squeeze: count(CycleClass::Squeeze),
        other: count(CycleClass::Other),
    }
}
