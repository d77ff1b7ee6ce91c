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

use crate::ModelError;
use crate::config::invalid;
use crate::sweep::{Analysis, Claim, Plan, Scale, SweepSpec};
use std::collections::BTreeMap;
use std::fmt::Write;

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
    /// Decided samples whose reference value is 0, so that the relative
    /// effect is unbounded or (neither closes) 0; they enter the fractions,
    /// not the PRCC.
    pub zero_reference: usize,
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
    fn of(file: &str, plan: &Plan, labels: &[String; 2]) -> Result<Self, ModelError> {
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
                .collect::<Result<_, ModelError>>()?,
        })
    }

    /// The sample of one row when both runs chew (`Err(true)`: a run failed;
    /// `Err(false)`: one does not chew).
    fn sample(&self, run: usize, values: &[f64], row: &str) -> Result<Sample, bool> {
        let f: Vec<&str> = row.split(',').collect();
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
    ) -> Result<Self, ModelError> {
        let spec = &plan.spec;
        let labels = spec.labels();
        let labels = [0, 1].map(|k| labels.get(k).cloned().unwrap_or_default());
        if spec.compare.is_none() {
            return Err(invalid(
                file,
                "compare",
                "",
                "a robustness analysis needs a sweep that compares two patterns (`compare`)",
            ));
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
            ));
        }
        let cols = Columns::of(file, plan, &labels)?;
        let sweep_solver = crate::sweep::solver_label(&plan.solver()?);
        let shipped = {
            let values = crate::sweep::base_values(spec, &plan.base)?;
            let row = crate::sweep::run_point(spec, &plan.base, 0, &values);
            cols.sample(0, &values, &row).ok()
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
            zero_reference: 0,
            classes: [[0.0; 3]; 2],
            criterion: plan.analysis()?.closed_gap_change,
            shipped,
            flips: Vec::new(),
            indices: Vec::new(),
            indices_note: None,
        };
        let mut class_counts = [[0usize; 3]; 2];
        for (run, row) in rows {
            let f: Vec<&str> = row.split(',').collect();
            let tighter = f
                .get(cols.solver)
                .is_some_and(|s| !s.is_empty() && *s != out.sweep_solver);
            let sample = match cols.sample(*run, &plan.runs[*run], row) {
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
            if tighter {
                out.solver_failures.0 += 1;
                out.solver_failures.1 += usize::from(sample.holds);
            }
            if !sample.relative.is_finite() || sample.neither_closes() {
                out.zero_reference += 1;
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
            ));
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

    /// The report as Markdown: the claim, the fractions with every source
    /// of uncertainty the sweep measures, the effect, the classes, the
    /// deciding parameters (`top` of them) and the ranges sampled with
    /// their units, scales and sources.
    pub fn markdown(&self, plan: &Plan, top: usize) -> String {
        let pct = |x: f64| format!("{:.1} %", 100.0 * x);
        let signed = |x: f64| format!("{:+.1} %", 100.0 * x);
        let ci = |s: &Share| format!("{} ({} to {})", pct(s.value), pct(s.ci[0]), pct(s.ci[1]));
        let [a, b] = &self.labels;
        let metric = &self.claim.metric;
        let (fa, cia) = self.fraction_of_all();
        let decided = Share::of(self.holding(), self.decided.len());
        let q = self.quartiles();
        let mut s = String::new();
        let _ = writeln!(s, "# Robustness: {}\n", self.name);
        let _ = writeln!(
            s,
            "Claim: `{metric}` is larger for {b} than for {a} by more than {} of {a}'s, \
             the lateral teeth counting as closed {} mm narrower than at rest. {} samples \
             of {} parameters ({:?} design), each run with both patterns; solver {}.\n",
            pct(self.claim.min_relative),
            self.criterion,
            self.samples,
            self.parameters.len(),
            plan.spec.design,
            self.sweep_solver
        );
        let _ = writeln!(
            s,
            "- **The claim holds in {} of {} samples where both patterns chew: {} (95 % Wilson interval {} to {}).**",
            decided.k,
            decided.n,
            pct(decided.value),
            pct(decided.ci[0]),
            pct(decided.ci[1])
        );
        let _ = writeln!(
            s,
            "- Over all {} samples, counting the {} where a run failed and the {} where a pattern does not chew as not holding: {} ({} to {}).",
            self.samples,
            self.failed,
            self.not_chewing,
            pct(fa),
            pct(cia[0]),
            pct(cia[1])
        );
        if self.retried {
            let _ = writeln!(
                s,
                "- Failures, by cause (rule: a pair in which a run fails is run again at a quarter \
                 and a twentieth of the tolerances, then with RK4 at a small step; a failure at every \
                 setting is the model's): {} samples failed with the solver at {} and were settled \
                 at a tighter setting ({} of them hold; counted as any other sample); {} failed at \
                 every setting (model failures).",
                self.solver_failures.0, self.sweep_solver, self.solver_failures.1, self.failed
            );
        } else {
            let _ = writeln!(
                s,
                "- {} samples failed at the sweep's solver setting; they were not retried \
                 (`retry = false`), so solver and model failures are not told apart.",
                self.failed
            );
        }
        let (unbounded, neither) = self.unbounded_and_neither();
        if unbounded + neither > 0 {
            let _ = writeln!(
                s,
                "- In {unbounded} of the samples where both chew, {a}'s `{metric}` is 0 and {b}'s \
                 is not: the claim holds with an unbounded relative effect (counted at +infinity). \
                 In {neither}, neither pattern's lateral teeth count as closed (both 0): the claim \
                 fails; they count at 0, at or below the lower quartile. Neither enters the \
                 indices of the relative effect."
            );
        }
        let _ = writeln!(
            s,
            "- Relative effect ({b} - {a}) / {a}: median {}, quartiles {} and {}, range {} to {}. \
             Absolute effect ({}): median {:.3}, quartiles {:.3} and {:.3}.",
            signed(q[2]),
            signed(q[1]),
            signed(q[3]),
            signed(q[0]),
            if q[4].is_finite() {
                signed(q[4])
            } else {
                "+infinity".into()
            },
            metric_unit(metric),
            self.median_effect(),
            self.effect_quartiles()[1],
            self.effect_quartiles()[3]
        );
        if let Some(sh) = &self.shipped {
            let _ = writeln!(
                s,
                "- The shipped model (every parameter at its shipped value): effect {:.3} {}, {}.",
                sh.effect,
                metric_unit(metric),
                signed(sh.relative)
            );
        }
        let _ = writeln!(
            s,
            "\nHow large the effect is (share of the {} samples where both chew whose relative effect exceeds each threshold, 95 % Wilson intervals):\n",
            self.decided.len()
        );
        let _ = writeln!(s, "| relative effect above | samples | share |");
        let _ = writeln!(s, "|---|---|---|");
        for (t, sh) in self.exceeding() {
            let shipped = self
                .shipped
                .as_ref()
                .is_some_and(|x| x.relative == t && !THRESHOLDS.contains(&t));
            let _ = writeln!(
                s,
                "| {}{} | {} | {} |",
                signed(t),
                if shipped {
                    " (the shipped model's)"
                } else {
                    ""
                },
                sh.k,
                ci(&sh)
            );
        }
        let curve = self.criterion_curve();
        if curve.len() > 1 {
            let _ = writeln!(
                s,
                "\nThe claim against the analysis's criterion of \"closed\" (`closed_gap_change`, mm; \
                 the same runs measured at each; not sampled with the biology):\n"
            );
            let _ = writeln!(s, "| closed criterion, mm | holds |");
            let _ = writeln!(s, "|---|---|");
            for (c, sh) in &curve {
                let own = if *c == self.criterion {
                    " (the model's)"
                } else {
                    ""
                };
                let _ = writeln!(s, "| {c}{own} | {} |", ci(sh));
            }
        }
        let _ = writeln!(
            s,
            "\nShare of chewing samples in which each cycle class occurs:\n"
        );
        let _ = writeln!(s, "| pattern | {} |", CLASSES.join(" | "));
        let _ = writeln!(s, "|---|---|---|---|");
        for (l, c) in self.labels.iter().zip(&self.classes) {
            let _ = writeln!(s, "| {l} | {} | {} | {} |", pct(c[0]), pct(c[1]), pct(c[2]));
        }
        s.push('\n');
        self.indices_markdown(&mut s, top);
        if let Some(note) = &self.indices_note {
            let _ = writeln!(s, "Not analysed: {note}\n");
        }
        if let Some(f) = force_span(plan) {
            let _ = writeln!(
                s,
                "Drive: the force of `{}` at the reference rate of {} Hz (f_max (f / f_ref)^p, eq. 4 \
                 at steady firing) spans {:.1}-fold across the samples (2.5-97.5 %: {:.1}-fold); \
                 the literature's range of muscle stress is 4.2-fold.\n",
                f.muscle, f.rate, f.full, f.central
            );
        }
        let _ = writeln!(s, "Ranges sampled:\n");
        let _ = writeln!(s, "| parameter | path | range | unit | scale | source |");
        let _ = writeln!(s, "|---|---|---|---|---|---|");
        for p in &plan.spec.parameters {
            let r = p.range.unwrap_or([f64::NAN; 2]);
            let _ = writeln!(
                s,
                "| {} | `{}` | {} to {} | {} | {} | {} |",
                label(&p.path),
                p.path,
                sig(r[0]),
                sig(r[1]),
                unit(&p.path),
                match p.scale() {
                    Scale::Log => "log",
                    Scale::Linear => "linear",
                },
                p.source.as_deref().unwrap_or("")
            );
        }
        s
    }

    /// The tables of indices, with the near-threshold flips beside a
    /// Sobol total index.
    fn indices_markdown(&self, s: &mut String, top: usize) {
        for an in &self.indices {
            let order = ranking(an);
            let what = match an.metric.as_str() {
                "holds" => "whether the claim holds (1 or 0)".to_owned(),
                "effect" => format!(
                    "the absolute effect ({}; over the {} samples of the base rows where both \
                     patterns chew at every point)",
                    metric_unit(&self.claim.metric),
                    an.runs_used
                ),
                _ => "the relative effect".to_owned(),
            };
            let _ = writeln!(
                s,
                "What decides {what}: {} samples, the {top} most influential parameters:\n",
                an.runs_used
            );
            let entries = an.entries();
            let flips = an.metric == "holds" && !self.flips.is_empty();
            let _ = write!(s, "| parameter |");
            for (name, _) in &entries {
                let _ = write!(s, " {name} |");
            }
            if flips {
                s.push_str(" flips (near the threshold) |");
            }
            let _ = write!(s, "\n|---|");
            for _ in 0..entries.len() + usize::from(flips) {
                s.push_str("---|");
            }
            s.push('\n');
            for &i in order.iter().take(top) {
                let _ = write!(s, "| {} |", label(&self.parameters[i]));
                for (name, vals) in &entries {
                    let (v, c) = vals[i];
                    let _ = match (c, *name) {
                        (_, "p") => write!(s, " {} |", p_value(v)),
                        (None, _) => write!(s, " {v:.3} |"),
                        (Some(c), _) => write!(s, " {v:.3} [{:.3}, {:.3}] |", c[0], c[1]),
                    };
                }
                if flips {
                    let (all, near) = self.flips[i];
                    let _ = write!(s, " {all} ({near}) |");
                }
                s.push('\n');
            }
            if let crate::sweep::Indices::Prcc(p) = &an.indices {
                let _ = writeln!(
                    s,
                    "\n{}",
                    if p.ci.is_empty() {
                        "No interval: too few samples for the number of parameters (fewer than half \
                         of the bootstrap resamples have more distinct samples than parameters + 2)."
                            .to_owned()
                    } else {
                        format!(
                            "Intervals: 95 % bootstrap percentile intervals ({} resamples, ranks recomputed in each).",
                            crate::sweep::PRCC_RESAMPLES
                        )
                    }
                );
            }
            if flips {
                let _ = writeln!(
                    s,
                    "\nflips: base rows in which `holds` differs between A and AB_j, the changes \
                     ST counts; in brackets, those between two samples with |relative effect| < \
                     {} %: a parameter whose flips are mostly near the threshold changes whether \
                     the claim holds, not how much it holds by.",
                    100.0 * NEAR
                );
            }
            s.push('\n');
        }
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

/// A p-value as a paper prints it.
fn p_value(p: f64) -> String {
    if p < 0.001 {
        "< 0.001".into()
    } else {
        format!("{p:.3}")
    }
}

/// The unit of a claim metric.
fn metric_unit(metric: &str) -> &'static str {
    match metric {
        "closure_phase" => "cycles",
        _ => "mm per cycle",
    }
}

/// The implied force of one muscle at the reference rate across the samples.
struct ForceSpan {
    muscle: String,
    rate: f64,
    /// max / min.
    full: f64,
    /// 97.5th / 2.5th percentile.
    central: f64,
}

/// How widely the force at the shipped reference rate varies across the
/// samples of `plan`, for the first muscle whose `f_max` is sampled: at
/// steady firing at `f`, eq. 4 gives `a = (f / f_ref)^p`, so the force is
/// `f_max (f / f_ref)^p`; sampled `f_ref` and `p` multiply the spread of
/// `f_max`.
fn force_span(plan: &Plan) -> Option<ForceSpan> {
    let spec = &plan.spec;
    let base = crate::sweep::base_values(spec, &plan.base).ok()?;
    let k = spec
        .parameters
        .iter()
        .position(|p| p.path.starts_with("muscles.") && p.path.ends_with(".f_max"))?;
    let muscle = spec.parameters[k].path.split('.').nth(1)?.to_owned();
    let get = |path: &str| -> Option<f64> {
        crate::sweep::get_value(&plan.base.model.name, &plan.base.model.text, path).ok()
    };
    let rate = get("drive.f_ref_hz")?;
    let p_base = get("activation.facilitation")?;
    let at = |path: &str| spec.parameters.iter().position(|p| p.path == path);
    let (fr, fp) = (
        at("model.drive.f_ref_hz"),
        at("model.activation.facilitation"),
    );
    let _ = &base;
    let mut forces: Vec<f64> = plan
        .runs
        .iter()
        .map(|v| {
            let f_ref = fr.map_or(rate, |i| v[i]);
            let p = fp.map_or(p_base, |i| v[i]);
            v[k] * (rate / f_ref).powf(p)
        })
        .collect();
    forces.sort_by(f64::total_cmp);
    let lo = forces.first()?;
    let hi = forces.last()?;
    Some(ForceSpan {
        muscle,
        rate,
        full: hi / lo,
        central: quantile(&forces, 0.975) / quantile(&forces, 0.025),
    })
}

/// A parameter as a reader reads it: `gm9a origin, x` for
/// `geometry.paths.gm9a.from.at.0`.
pub fn label(path: &str) -> String {
    let parts: Vec<&str> = path.split('.').collect();
    let coord = |k: &str| match k {
        "0" => "x",
        "1" => "y",
        _ => "z",
    };
    match parts.as_slice() {
        ["muscles", m, "v0"] => format!("{m} v0"),
        ["muscles", m, "f_max"] => format!("{m} f_max"),
        ["muscles", m, "rest_fraction"] => format!("{m} resting CE length"),
        ["muscles", m, "force_velocity", "alpha"] => format!("{m} eq. 1 alpha"),
        ["muscles", m, "series", k] => format!("{m} SE {k}"),
        ["muscles", m, "parallel", k] => format!("{m} PE {k}"),
        ["model", "activation", "tau_a"] => "tau_a (eq. 4)".into(),
        ["model", "activation", "tau_e"] => "tau_e (eq. 4)".into(),
        ["model", "activation", "facilitation"] => "facilitation exponent p (eq. 4)".into(),
        ["model", "drive", "kernel_tau"] => "spike kernel tau".into(),
        ["model", "drive", "f_ref_hz"] => "reference rate f_ref".into(),
        ["model", "tissues", t, k] => format!("{t} {k}"),
        ["geometry", "suspension", k] => format!("suspension, {k}"),
        ["geometry", "mobility", k] => format!("eps of eq. 8, {k}"),
        ["geometry", "paths", m, "from", "at", k] => format!("{m} origin, {}", coord(k)),
        ["geometry", "paths", m, "to", "at", k] => format!("{m} insertion, {}", coord(k)),
        _ => path.to_owned(),
    }
}

/// The unit of a parameter (the configs' units: mm, mN, s).
pub fn unit(path: &str) -> &'static str {
    let parts: Vec<&str> = path.split('.').collect();
    match parts.as_slice() {
        ["muscles", _, "v0"] => "mm/s",
        ["muscles", _, "f_max"] | [_, _, "series" | "parallel", "k1"] => "mN",
        ["muscles", _, "rest_fraction"] => "l_c0",
        ["model", "activation", "tau_a" | "tau_e"] | ["model", "drive", "kernel_tau"] => "s",
        ["model", "drive", "f_ref_hz"] => "Hz",
        ["model", "tissues", _, "k1"] => "mN",
        ["geometry", "suspension", "translation"] => "mN/mm",
        ["geometry", "suspension", "rotation"] => "mN mm/rad",
        ["geometry", "mobility", "translation"] => "mm/(s mN)",
        ["geometry", "mobility", "rotation"] => "rad/(s mN mm)",
        ["geometry", "paths", ..] => "mm",
        ["model", "analysis", "closed_gap_change" | "min_motion"] => "mm",
        _ => "1",
    }
}

/// `k` of `n` as a fraction, with its 95 % Wilson interval.
fn share(k: usize, n: usize) -> (f64, [f64; 2]) {
    (
        k as f64 / n.max(1) as f64,
        gsa::wilson(k, n, 1.959_963_984_540_054),
    )
}

/// Four significant digits.
fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.digits$}")
}

/// Checks that `spec` is a robustness analysis: two patterns compared, and
/// a `source` (citation or "assumed") for every sampled range.
pub fn check(file: &str, spec: &crate::sweep::SweepSpec) -> Result<(), ModelError> {
    if spec.compare.is_none() {
        return Err(invalid(
            file,
            "compare",
            "",
            "a robustness analysis runs two patterns per sample: give \
             compare = [\"spontaneous\", \"proctolin\"] (the first is the reference)",
        ));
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
            ));
        }
        if p.source.as_deref().is_none_or(|s| s.trim().is_empty()) {
            return Err(invalid(
                file,
                &format!("parameter[{i}].source"),
                &p.path,
                "every sampled range says where it comes from: a citation, or \"assumed\" and why",
            ));
        }
    }
    Ok(())
}

/// The same analysis with every range scaled by `k` about its middle on its
/// own scale (a log range's log-width, a linear one's width), with
/// `samples` samples, named `<name>-ranges-x<k>`: how much the fraction
/// owes to the ranges chosen. `spec` is a resolved one ([`Plan::spec`]).
pub fn ranges_scaled(spec: &SweepSpec, k: f64, samples: usize) -> Result<SweepSpec, ModelError> {
    if !(k.is_finite() && k > 0.0) {
        return Err(invalid("ranges", "scale", k, "must be finite and > 0"));
    }
    let mut out = spec.clone();
    out.name = format!("{}-ranges-x{k}", spec.name);
    out.samples = Some(samples);
    for p in &mut out.parameters {
        let Some([lo, hi]) = p.range else {
            continue;
        };
        p.range = Some(match p.scale() {
            Scale::Log => {
                let (mid, half) = ((lo * hi).sqrt(), (hi / lo).sqrt().powf(k));
                [mid / half, mid * half]
            }
            Scale::Linear => {
                let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo) * k);
                [mid - half, mid + half]
            }
        });
    }
    Ok(out)
}

/// How many decided samples near the threshold change `holds` when their
/// pair is run again at a tight solver setting.
#[derive(Debug, Clone, PartialEq)]
pub struct SolverCheck {
    /// Samples with |relative effect| below this were checked.
    pub band: f64,
    /// The tight setting ([`crate::sweep::solver_label`]).
    pub solver: String,
    /// Samples checked.
    pub checked: usize,
    /// Of them, holding at the sweep's setting and at the tight one.
    pub held: [usize; 2],
    /// Of them, those whose `holds` differs between the two.
    pub changed: usize,
    /// Of them, those that failed at the tight setting (at every rung of its
    /// own retry ladder).
    pub failed: usize,
}

/// Runs every decided sample of `r` whose |relative effect| is below
/// `band` again at a twentieth of the sweep's tolerances (the third rung of
/// [`crate::sweep::retry_ladder`]) and counts how many change `holds`: the
/// solver's share of the uncertainty, where it can matter. `progress`
/// receives (done, total).
pub fn solver_check(
    plan: &Plan,
    r: &Robustness,
    band: f64,
    progress: impl Fn(usize, usize) + Sync,
) -> Result<SolverCheck, ModelError> {
    use rayon::prelude::*;
    let ladder = crate::sweep::retry_ladder(plan.solver()?);
    let tight = ladder.get(2).copied().unwrap_or(ladder[ladder.len() - 1]);
    let mut spec = plan.spec.clone();
    spec.solver = Some(tight);
    let cols = Columns::of(&plan.spec.name, plan, &r.labels)?;
    let near: Vec<&Sample> = r
        .decided
        .iter()
        .filter(|s| s.relative.abs() < band)
        .collect();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let again: Vec<Option<bool>> = near
        .par_iter()
        .map(|s| {
            let row = crate::sweep::run_point(&spec, &plan.base, s.run, &s.values);
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(n, near.len());
            cols.sample(s.run, &s.values, &row).ok().map(|t| t.holds)
        })
        .collect();
    let mut out = SolverCheck {
        band,
        solver: crate::sweep::solver_label(&tight),
        checked: near.len(),
        held: [0, 0],
        changed: 0,
        failed: 0,
    };
    for (s, a) in near.iter().zip(&again) {
        out.held[0] += usize::from(s.holds);
        match a {
            Some(h) => {
                out.held[1] += usize::from(*h);
                out.changed += usize::from(*h != s.holds);
            }
            None => {
                out.failed += 1;
                out.changed += usize::from(s.holds);
            }
        }
    }
    Ok(out)
}
