//! How robust a claim is over the plausible ranges of the assumed numbers:
//! the report of a finished paired sweep (`compare`, [`crate::sweep::Claim`]),
//! in which every sample ran both patterns with the same parameters.
//!
//! * the fraction of samples in which the claim holds, with its 95 % Wilson
//!   interval, among the samples where both runs chew (decided) and among
//!   all samples (undecided ones counted as not holding);
//! * the distribution of the effect (quartiles, a histogram);
//! * the share of samples in which each chewing class occurs, per pattern;
//! * which parameters decide it: PRCC (LHS design) or Sobol indices (Sobol
//!   design) of the relative effect, by [`crate::sweep::Plan::analyse`].

use crate::SweepError;
use crate::sweep::{Analysis, Claim, Plan};
use mill_model::config::invalid;
use std::collections::BTreeMap;

mod checks;
mod labels;
mod report;

pub use checks::{SolverCheck, ranges_scaled, solver_check};
pub use labels::{label, unit};

/// The chewing classes, in the order of [`Robustness::classes`].
pub const CLASSES: [&str; 3] = ["cut_and_grind", "squeeze", "other"];

/// Relative effects below this size (0.5 %) are "near the threshold": a
/// flip of `holds` between two such samples is within the solver's and the
/// criterion's reach, not a change of the biology.
pub const NEAR: f64 = 0.005;

/// The effect thresholds the report gives the share of samples beyond
/// (relative: 0, +1 %, +5 %; the shipped model's own effect is added).
pub const THRESHOLDS: [f64; 3] = [0.0, 0.01, 0.05];

/// One sample that both runs chewed in.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Run index.
    pub run: usize,
    /// Parameter values.
    pub values: Vec<f64>,
    /// The claim metric's difference, second minus first (its unit).
    pub effect: f64,
    /// `effect` relative to the first pattern's value. When that is 0 (the
    /// reference never counts as closed): `+inf` for a positive effect, and
    /// 0 when neither pattern closes the teeth (both 0).
    pub relative: f64,
    /// Whether the claim holds.
    pub holds: bool,
    /// The solver setting the pair was settled at (`rosenbrock 2e-4`).
    pub solver: String,
    /// At each of the claim's extra criteria: the effect and whether it holds.
    pub at_criteria: Vec<(f64, bool)>,
}

impl Sample {
    /// Neither pattern counts as closed while the medial tooth moves forward.
    pub fn neither_closes(&self) -> bool {
        self.relative == 0.0 && self.effect == 0.0
    }
}

/// `k` of `n` with its 95 % Wilson interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Share {
    /// Count.
    pub k: usize,
    /// Of.
    pub n: usize,
    /// `k / n`.
    pub value: f64,
    /// 95 % Wilson interval.
    pub ci: [f64; 2],
}

impl Share {
    /// `k` of `n`.
    pub fn of(k: usize, n: usize) -> Self {
        let (value, ci) = share(k, n);
        Self { k, n, value, ci }
    }
}

/// The robustness of a claim over a finished paired sweep.
#[derive(Debug, Clone)]
pub struct Robustness {
    /// The sweep's name.
    pub name: String,
    /// The compared patterns, first and second.
    pub labels: [String; 2],
    /// The claim.
    pub claim: Claim,
    /// Parameter paths.
    pub parameters: Vec<String>,
    /// Every sample of the sweep.
    pub samples: usize,
    /// Samples where both runs completed with a steady cycle.
    pub decided: Vec<Sample>,
    /// Samples where a run failed at every solver setting tried: with
    /// [`crate::sweep::SweepSpec::retry`], failures of the model (the
    /// parameters break the mill), not of the solver.
    pub failed: usize,
    /// Whether failed pairs were retried at tighter solver settings.
    pub retried: bool,
    /// The sweep's own solver setting ([`crate::sweep::solver_label`]).
    pub sweep_solver: String,
    /// Samples that failed at the sweep's own setting and were settled at a
    /// tighter one (solver failures): (all, of them decided and holding).
    pub solver_failures: (usize, usize),
    /// Samples where both completed but one has no steady cycle (no chewing).
    pub not_chewing: usize,
    /// Per pattern, the share of decided samples in which each of
    /// [`CLASSES`] occurs in at least one cycle.
    pub classes: [[f64; 3]; 2],
    /// The model's closed criterion (`closed_gap_change`, mm), the one `holds` uses.
    pub criterion: f64,
    /// The shipped model's own pair (every parameter at its base value),
    /// when it chews.
    pub shipped: Option<Sample>,
    /// Sobol design: per parameter, how often `holds` differs between `A`
    /// and `AB_j` (the flips its total index counts), and of them how many
    /// are between two samples with |relative effect| < [`NEAR`].
    pub flips: Vec<(usize, usize)>,
    /// Which parameters decide it: an LHS design gives the PRCC of the
    /// relative effect (over the decided samples, with bootstrap
    /// intervals); a Sobol or Morris design the indices of `holds` (1 or 0
    /// at every sample, so defined everywhere), then those of the absolute
    /// effect over the base rows where both patterns chew at every point.
    pub indices: Vec<Analysis>,
    /// Why an analysis is missing, if one is.
    pub indices_note: Option<String>,
}

/// Quantiles of sorted data by linear interpolation (type 7).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * q;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    let (a, b) = (sorted[lo], sorted[hi]);
    // Equal ends (also two infinities) need no interpolation.
    if a == b {
        a
    } else {
        a + (h - lo as f64) * (b - a)
    }
}

/// The columns of a paired results file the report reads.
struct Columns {
    complete: [usize; 2],
    cycles: [usize; 2],
    classes: [[usize; 3]; 2],
    effect: usize,
    relative: usize,
    holds: usize,
    solver: usize,
    criteria: Vec<[usize; 2]>,
}

impl Columns {
    fn of(file: &str, plan: &Plan, labels: &[String; 2]) -> Result<Self, SweepError> {
        let spec = &plan.spec;
        let names = spec.metric_names();
        let np = spec.parameters.len();
        let need = |name: &str| {
            names
                .iter()
                .position(|n| n == name)
                .map(|k| 1 + np + k)
                .ok_or_else(|| invalid(file, "header", name, "column missing"))
        };
        let [first, second] = labels;
        let mut classes = [[0usize; 3]; 2];
        for (cols, l) in classes.iter_mut().zip([first, second]) {
            for (k, class) in cols.iter_mut().zip(CLASSES) {
                *k = need(&format!("{l}.{class}"))?;
            }
        }
        Ok(Self {
            complete: [
                need(&format!("{first}.complete"))?,
                need(&format!("{second}.complete"))?,
            ],
            cycles: [
                need(&format!("{first}.cycles"))?,
                need(&format!("{second}.cycles"))?,
            ],
            classes,
            effect: need("effect")?,
            relative: need("relative_effect")?,
            holds: need("holds")?,
            solver: need("solver")?,
            criteria: spec
                .claim()
                .criteria
                .iter()
                .map(|c| {
                    Ok([
                        need(&format!("effect@{c:?}"))?,
                        need(&format!("holds@{c:?}"))?,
                    ])
                })
                .collect::<Result<_, SweepError>>()?,
        })
    }

    /// The sample of one row's fields when both runs chew (`Err(true)`: a
    /// run failed; `Err(false)`: one does not chew).
    fn sample(&self, run: usize, values: &[f64], f: &[&str]) -> Result<Sample, bool> {
        let num = |k: usize| f.get(k).and_then(|v| v.parse::<f64>().ok());
        if self.complete.iter().any(|&k| f.get(k) != Some(&"true")) {
            return Err(true);
        }
        if self.cycles.iter().any(|&k| num(k).is_none_or(|c| c < 1.0)) {
            return Err(false);
        }
        let effect = num(self.effect).ok_or(false)?;
        let relative = num(self.relative).unwrap_or(if effect > 0.0 { f64::INFINITY } else { 0.0 });
        Ok(Sample {
            run,
            values: values.to_vec(),
            effect,
            relative,
            holds: f.get(self.holds) == Some(&"true"),
            solver: f.get(self.solver).copied().unwrap_or_default().to_owned(),
            at_criteria: self
                .criteria
                .iter()
                .map(|[e, h]| (num(*e).unwrap_or(f64::NAN), f.get(*h) == Some(&"true")))
                .collect(),
        })
    }
}

impl Robustness {
    /// The report of `plan`'s finished results `rows` (every run, as
    /// [`Plan::check_results`] returns them); `file` (the sweep) names
    /// errors. Runs the shipped model's pair once (two runs) for the
    /// effect it is compared with.
    pub fn new(
        file: &str,
        plan: &Plan,
        rows: &BTreeMap<usize, String>,
        bootstrap: usize,
    ) -> Result<Self, SweepError> {
        let spec = &plan.spec;
        let labels = spec.labels();
        let labels = [0, 1].map(|k| labels.get(k).cloned().unwrap_or_default());
        if spec.compare.is_none() {
            return Err(invalid(
                file,
                "compare",
                "",
                "a robustness analysis needs a sweep that compares two patterns (`compare`)",
            )
            .into());
        }
        if rows.len() != plan.runs.len() {
            return Err(invalid(
                file,
                "runs",
                rows.len(),
                &format!(
                    "the sweep has {} runs; finish it (--resume) or merge its shards first",
                    plan.runs.len()
                ),
            )
            .into());
        }
        let cols = Columns::of(file, plan, &labels)?;
        let (_, base) = plan.base_model()?;
        let sweep_solver = crate::sweep::solver_label(&base.solver);
        let shipped = {
            let values = crate::sweep::base_values(spec, &plan.base)?;
            let row = crate::sweep::run_point(spec, &plan.base, 0, &values);
            cols.sample(0, &values, &fields(&row)).ok()
        };
        let mut out = Self {
            name: spec.name.clone(),
            labels,
            claim: spec.claim(),
            parameters: spec.parameters.iter().map(|p| p.path.clone()).collect(),
            samples: rows.len(),
            decided: Vec::new(),
            failed: 0,
            retried: spec.retry,
            solver_failures: (0, 0),
            sweep_solver,
            not_chewing: 0,
            classes: [[0.0; 3]; 2],
            criterion: base.analysis.closed_gap_change,
            shipped,
            flips: Vec::new(),
            indices: Vec::new(),
            indices_note: None,
        };
        let mut class_counts = [[0usize; 3]; 2];
        for (run, row) in rows {
            let f = fields(row);
            let sample = match cols.sample(*run, &plan.runs[*run], &f) {
                Ok(s) => s,
                Err(true) => {
                    out.failed += 1;
                    continue;
                }
                Err(false) => {
                    out.not_chewing += 1;
                    continue;
                }
            };
            if sample.solver != out.sweep_solver {
                out.solver_failures.0 += 1;
                out.solver_failures.1 += usize::from(sample.holds);
            }
            for (p, cs) in cols.classes.iter().enumerate() {
                for (c, &k) in cs.iter().enumerate() {
                    if f.get(k)
                        .and_then(|v| v.parse::<f64>().ok())
                        .is_some_and(|n| n > 0.0)
                    {
                        class_counts[p][c] += 1;
                    }
                }
            }
            out.decided.push(sample);
        }
        if out.decided.is_empty() {
            return Err(invalid(
                file,
                "runs",
                rows.len(),
                &format!(
                    "no sample decides the claim ({} failed to run, {} do not chew under both \
                     patterns), so there is no fraction to report",
                    out.failed, out.not_chewing
                ),
            )
            .into());
        }
        let d = out.decided.len().max(1) as f64;
        out.classes = class_counts.map(|per| per.map(|c| c as f64 / d));
        let metrics: &[&str] = match spec.design {
            crate::sweep::Design::Lhs => &["relative_effect"],
            _ => &["holds", "effect"],
        };
        for m in metrics {
            match plan.analyse_where_defined(file, rows, m, bootstrap) {
                Ok(a) => out.indices.push(a),
                Err(e) => out.indices_note = Some(e.to_string()),
            }
        }
        if let Some(crate::sweep::UnitDesign::Sobol(d)) = spec.unit_design() {
            out.flips = sobol_flips(&out.decided, d.inputs(), d.base_rows());
        }
        Ok(out)
    }

    /// Samples in which the claim holds.
    pub fn holding(&self) -> usize {
        self.decided.iter().filter(|s| s.holds).count()
    }

    /// The fraction of decided samples in which the claim holds, and its
    /// 95 % Wilson interval.
    pub fn fraction(&self) -> (f64, [f64; 2]) {
        share(self.holding(), self.decided.len())
    }

    /// The same over every sample, undecided ones counted as not holding.
    pub fn fraction_of_all(&self) -> (f64, [f64; 2]) {
        share(self.holding(), self.samples)
    }

    /// The effect thresholds reported: [`THRESHOLDS`] and the shipped
    /// model's relative effect (when it has a finite one above them).
    pub fn thresholds(&self) -> Vec<f64> {
        let mut t = THRESHOLDS.to_vec();
        if let Some(s) = self.shipped.as_ref().filter(|s| s.relative.is_finite()) {
            if s.relative > t[t.len() - 1] {
                t.push(s.relative);
            }
        }
        t
    }

    /// For each threshold of [`Self::thresholds`], the decided samples
    /// whose relative effect exceeds it (a reference of 0 with a positive
    /// effect exceeds every one; two zeros none).
    pub fn exceeding(&self) -> Vec<(f64, Share)> {
        let n = self.decided.len();
        self.thresholds()
            .into_iter()
            .map(|t| {
                let k = self.decided.iter().filter(|s| s.relative > t).count();
                (t, Share::of(k, n))
            })
            .collect()
    }

    /// The fraction holding at each closed criterion (mm): the claim's
    /// extra criteria and the model's own, in increasing order.
    pub fn criterion_curve(&self) -> Vec<(f64, Share)> {
        let n = self.decided.len();
        let mut out: Vec<(f64, Share)> = self
            .claim
            .criteria
            .iter()
            .enumerate()
            .map(|(k, c)| {
                let holds = self
                    .decided
                    .iter()
                    .filter(|s| s.at_criteria.get(k).is_some_and(|a| a.1))
                    .count();
                (*c, Share::of(holds, n))
            })
            .collect();
        if !out.iter().any(|(c, _)| *c == self.criterion) {
            out.push((self.criterion, Share::of(self.holding(), n)));
        }
        out.sort_by(|a, b| a.0.total_cmp(&b.0));
        out
    }

    /// The fraction holding among the decided samples of the first `m` runs
    /// (run order), at about 20 values of `m` up to all: how the estimate
    /// settles as samples are added.
    pub fn convergence(&self) -> Vec<(usize, Share)> {
        let mut by_run: Vec<(usize, bool)> =
            self.decided.iter().map(|s| (s.run, s.holds)).collect();
        by_run.sort_unstable();
        let steps: Vec<usize> = (1..=20)
            .map(|k| (self.samples * k).div_ceil(20))
            .filter(|m| *m > 0)
            .collect();
        let mut out = Vec::new();
        let (mut i, mut n, mut k) = (0, 0, 0);
        for m in steps {
            while i < by_run.len() && by_run[i].0 < m {
                n += 1;
                k += usize::from(by_run[i].1);
                i += 1;
            }
            if n > 0 && out.last().is_none_or(|(last, _)| *last != m) {
                out.push((m, Share::of(k, n)));
            }
        }
        out
    }

    /// The complementary CDF of the relative effect: the sorted finite
    /// effects and the share of decided samples above each.
    pub fn ccdf(&self) -> (Vec<f64>, Vec<f64>) {
        let mut v: Vec<f64> = self.decided.iter().map(|s| s.relative).collect();
        v.sort_by(f64::total_cmp);
        let n = v.len() as f64;
        v.iter()
            .enumerate()
            .filter(|(_, x)| x.is_finite())
            .map(|(i, x)| (*x, (n - 1.0 - i as f64) / n))
            .unzip()
    }

    /// Minimum, quartiles and maximum of the relative effect over the decided samples.
    pub fn quartiles(&self) -> [f64; 5] {
        let mut v: Vec<f64> = self.decided.iter().map(|s| s.relative).collect();
        v.sort_by(f64::total_cmp);
        [0.0, 0.25, 0.5, 0.75, 1.0].map(|q| quantile(&v, q))
    }

    /// Quartiles of the absolute effect (the claim metric's unit), which
    /// unlike the relative one is bounded.
    pub fn effect_quartiles(&self) -> [f64; 5] {
        let mut v: Vec<f64> = self.decided.iter().map(|s| s.effect).collect();
        v.sort_by(f64::total_cmp);
        [0.0, 0.25, 0.5, 0.75, 1.0].map(|q| quantile(&v, q))
    }

    /// Median of the absolute effect (the claim metric's unit).
    pub fn median_effect(&self) -> f64 {
        self.effect_quartiles()[2]
    }

    /// The range of the relative effect the figures show: the quartiles
    /// widened by three interquartile ranges each way, within the finite
    /// data (a sample whose reference barely moves while closed can have
    /// a relative effect of thousands of per cent).
    pub fn display_range(&self) -> [f64; 2] {
        let q = self.quartiles();
        let finite = self
            .decided
            .iter()
            .map(|s| s.relative)
            .filter(|x| x.is_finite());
        let max = finite.fold(f64::NEG_INFINITY, f64::max);
        let iqr = q[3] - q[1];
        let hi = if iqr.is_finite() {
            (q[3] + 3.0 * iqr).min(max)
        } else {
            max
        };
        [(q[1] - 3.0 * iqr).max(q[0]), hi]
    }

    /// Decided samples outside [`Self::display_range`] (the unbounded ones
    /// and those where neither pattern closes are drawn apart, not counted).
    pub fn beyond_display(&self) -> usize {
        let [lo, hi] = self.display_range();
        self.histogrammed()
            .filter(|s| s.relative < lo || s.relative > hi)
            .count()
    }

    /// The decided samples the histogram draws: a finite relative effect,
    /// and some closing in at least one pattern.
    fn histogrammed(&self) -> impl Iterator<Item = &Sample> {
        self.decided
            .iter()
            .filter(|s| s.relative.is_finite() && !s.neither_closes())
    }

    /// `bins` equal bins of the relative effect over [`Self::display_range`]:
    /// (lower edge, width, count); samples beyond it are counted in the end
    /// bins; unbounded effects and samples where neither pattern closes are
    /// left out (the figure gives them apart).
    pub fn histogram(&self, bins: usize) -> Vec<(f64, f64, usize)> {
        let [lo, hi] = self.display_range();
        if !(lo.is_finite() && hi.is_finite()) || bins == 0 {
            return Vec::new();
        }
        let w = if hi > lo {
            (hi - lo) / bins as f64
        } else {
            1e-3
        };
        let mut counts = vec![0usize; bins];
        for s in self.histogrammed() {
            let k = (((s.relative - lo) / w).max(0.0) as usize).min(bins - 1);
            counts[k] += 1;
        }
        counts
            .into_iter()
            .enumerate()
            .map(|(k, c)| (lo + k as f64 * w, w, c))
            .collect()
    }

    /// Decided samples where the reference never closes and the second does
    /// (unbounded relative effect), and where neither closes.
    pub fn unbounded_and_neither(&self) -> (usize, usize) {
        (
            self.decided
                .iter()
                .filter(|s| s.relative.is_infinite())
                .count(),
            self.decided.iter().filter(|s| s.neither_closes()).count(),
        )
    }

    /// The parameters ranked by influence (|PRCC|, Sobol total index,
    /// Morris mu*), most influential first.
    pub fn ranked(&self) -> Vec<usize> {
        self.indices.first().map_or_else(Vec::new, ranking)
    }
}

/// The parameters of one analysis ranked by influence (|PRCC|, Sobol
/// total index, Morris mu*), most influential first.
fn ranking(a: &Analysis) -> Vec<usize> {
    let entries = a.entries();
    let key = |i: usize| match &a.indices {
        crate::sweep::Indices::Sobol(s) => s.total[i],
        _ => entries[0].1[i].0.abs(),
    };
    let mut order: Vec<usize> = (0..a.parameters.len()).collect();
    order.sort_by(|&x, &y| key(y).total_cmp(&key(x)));
    order
}

/// A results row's fields.
fn fields(row: &str) -> Vec<&str> {
    row.split(',').collect()
}

/// The flips of `holds` per parameter of a Saltelli design (`d` inputs,
/// `n` base rows) among the decided `samples`: (all, both near the threshold).
fn sobol_flips(samples: &[Sample], d: usize, n: usize) -> Vec<(usize, usize)> {
    let w = d + 2;
    let by_run: BTreeMap<usize, &Sample> = samples.iter().map(|s| (s.run, s)).collect();
    let near = |s: &Sample| s.relative.abs() < NEAR;
    (0..d)
        .map(|j| {
            let mut out = (0, 0);
            for i in 0..n {
                let (Some(a), Some(ab)) = (by_run.get(&(i * w)), by_run.get(&(i * w + 2 + j)))
                else {
                    continue;
                };
                if a.holds != ab.holds {
                    out.0 += 1;
                    out.1 += usize::from(near(a) && near(ab));
                }
            }
            out
        })
        .collect()
}

/// `k` of `n` as a fraction, with its 95 % Wilson interval.
fn share(k: usize, n: usize) -> (f64, [f64; 2]) {
    (
        k as f64 / n.max(1) as f64,
        gsa::wilson(k, n, 1.959_963_984_540_054),
    )
}

/// Checks that `spec` is a robustness analysis: two patterns compared, and
/// a `source` (citation or "assumed") for every sampled range.
pub fn check(file: &str, spec: &crate::sweep::SweepSpec) -> Result<(), SweepError> {
    if spec.compare.is_none() {
        return Err(invalid(
            file,
            "compare",
            "",
            "a robustness analysis runs two patterns per sample: give \
             compare = [\"spontaneous\", \"proctolin\"] (the first is the reference)",
        )
        .into());
    }
    for (i, p) in spec.parameters.iter().enumerate() {
        if p.path.starts_with("model.analysis.") {
            return Err(invalid(
                file,
                &format!("parameter[{i}].path"),
                &p.path,
                "the analysis's own thresholds are not the animal's: a robustness analysis \
                 does not sample them with the biology; give the closed criteria to measure \
                 the claim at as `[claim] criteria = [0.5, 0.75, ...]` (mm)",
            )
            .into());
        }
        if p.source.as_deref().is_none_or(|s| s.trim().is_empty()) {
            return Err(invalid(
                file,
                &format!("parameter[{i}].source"),
                &p.path,
                "every sampled range says where it comes from: a citation, or \"assumed\" and why",
            )
            .into());
        }
    }
    Ok(())
}
