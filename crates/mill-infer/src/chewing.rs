//! A chewing target: the class every steady cycle must have and the mean
//! chewing metrics within stated tolerances (the seed's Figure 2 question:
//! which patterns give cut-and-grind, which squeeze). No likelihood
//! exists for it; the runs are scored by a distance scaled so that 1 is
//! "within every tolerance", for ABC.

use crate::MillInferError;
use crate::target::target_error;
use chewing::{AnalysisParams, CycleClass, class_margin, steady};
use mill_sim::simulate::RunOutcome;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The chewing metrics a target may state (means over the steady cycles;
/// docs/simulate.md), with their units.
pub const METRICS: [(&str, &str); 5] = [
    ("forward_excursion", "mm"),
    ("gap_open", "mm"),
    ("gap_closed", "mm"),
    ("closure_phase", "cycles"),
    ("forward_while_closed", "mm"),
];

/// A summary's [`METRICS`], in that order.
pub(crate) fn means(s: &chewing::ChewingSummary) -> [f64; METRICS.len()] {
    [
        s.forward_excursion,
        s.gap_open,
        s.gap_closed,
        s.closure_phase,
        s.forward_while_closed,
    ]
}

/// A stated value and how far from it still counts as met.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tolerance {
    /// The value, in the metric's unit.
    pub value: f64,
    /// The largest difference that meets it (positive), same unit.
    pub tolerance: f64,
}

/// A chewing target's table: `class` and/or `[target.metrics]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChewingSpec {
    /// The class every steady cycle must have: `cut-and-grind` or `squeeze`.
    #[serde(default)]
    pub class: Option<String>,
    /// Metric name to its value and tolerance.
    #[serde(default)]
    pub metrics: BTreeMap<String, Tolerance>,
}

/// A chewing target, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Chewing {
    /// The class wanted, if any.
    pub class: Option<CycleClass>,
    /// Index into [`METRICS`], value and tolerance.
    pub metrics: Vec<(usize, Tolerance)>,
    /// The thresholds the runs' cycles are classed with.
    pub analysis: AnalysisParams,
}

impl Chewing {
    /// Checks `spec` (in file `file`); `analysis`: the runs' classifier.
    pub fn parse(
        file: &str,
        spec: &ChewingSpec,
        analysis: AnalysisParams,
    ) -> Result<Self, MillInferError> {
        let bad = |key: &str, value: String, rule: &str| target_error(file, key, value, rule);
        let class = match spec.class.as_deref() {
            None => None,
            Some("cut-and-grind") => Some(CycleClass::CutAndGrind),
            Some("squeeze") => Some(CycleClass::Squeeze),
            Some(other) => {
                return Err(bad(
                    "target.class",
                    other.into(),
                    "a chewing target's class is `cut-and-grind` or `squeeze` (`other` is no behaviour of its own)",
                ));
            }
        };
        let mut metrics = Vec::new();
        for (name, tol) in &spec.metrics {
            let key = format!("target.metrics.{name}");
            let Some(k) = METRICS.iter().position(|(n, _)| n == name) else {
                let names: Vec<&str> = METRICS.iter().map(|m| m.0).collect();
                return Err(bad(
                    &key,
                    name.clone(),
                    &format!("not a chewing metric; one of {}", names.join(", ")),
                ));
            };
            if !tol.value.is_finite() {
                return Err(bad(&key, tol.value.to_string(), "the value must be finite"));
            }
            if !(tol.tolerance.is_finite() && tol.tolerance > 0.0) {
                return Err(bad(
                    &format!("{key}.tolerance"),
                    tol.tolerance.to_string(),
                    &format!("must be a positive difference, {}", METRICS[k].1),
                ));
            }
            metrics.push((k, *tol));
        }
        if class.is_none() && metrics.is_empty() {
            return Err(bad(
                "target",
                "{}".into(),
                "name a trajectory `file`, or a chewing `class` and/or `[target.metrics]`",
            ));
        }
        Ok(Self {
            class,
            metrics,
            analysis,
        })
    }

    /// The distance of a run from the target: the largest of the steady
    /// cycles' class margins ([`class_margin`]: every steady cycle must
    /// have the class) and of each metric's |mean - value| / tolerance. At
    /// most 1 exactly when the run meets the target; infinite for a run
    /// that stopped early or has no steady cycle.
    pub fn distance(&self, out: &RunOutcome) -> f64 {
        if out.divergence.is_some() || out.summary.cycles == 0 {
            return f64::INFINITY;
        }
        let mut d: f64 = 0.0;
        if let Some(c) = self.class {
            for m in steady(&out.cycles) {
                let margin = class_margin(m, c, out.closed_below, &self.analysis);
                d = d.max(margin.unwrap_or(f64::INFINITY));
            }
        }
        let means = means(&out.summary);
        for (k, t) in &self.metrics {
            d = d.max((means[*k] - t.value).abs() / t.tolerance);
        }
        if d.is_nan() { f64::INFINITY } else { d }
    }

    /// What it asks for, in words.
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if let Some(c) = self.class {
            parts.push(format!("every steady cycle {}", c.name()));
        }
        for (k, t) in &self.metrics {
            let (name, unit) = METRICS[*k];
            parts.push(format!("{name} {} +- {} {unit}", t.value, t.tolerance));
        }
        parts.join(", ")
    }
}
