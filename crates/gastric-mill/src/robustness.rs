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
use crate::sweep::{Analysis, Claim, Plan};
use std::collections::BTreeMap;
use std::fmt::Write;

/// The chewing classes, in the order of [`Robustness::classes`].
pub const CLASSES: [&str; 3] = ["cut_and_grind", "squeeze", "other"];

/// One sample that both runs chewed in.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Run index.
    pub run: usize,
    /// Parameter values.
    pub values: Vec<f64>,
    /// The claim metric's difference, second minus first (its unit).
    pub effect: f64,
    /// `effect` relative to the first pattern's value; when that is 0 (the
    /// reference never counts as closed, say), `+inf` for a positive effect
    /// and 0 for none.
    pub relative: f64,
    /// Whether the claim holds.
    pub holds: bool,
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
    /// Samples where a run failed (diverged or could not be set up).
    pub failed: usize,
    /// Samples where both completed but one has no steady cycle (no chewing).
    pub not_chewing: usize,
    /// Decided samples whose reference value is 0, so that the relative
    /// effect is unbounded (they enter the fractions, not the PRCC).
    pub zero_reference: usize,
    /// Per pattern, the share of decided samples in which each of
    /// [`CLASSES`] occurs in at least one cycle.
    pub classes: [[f64; 3]; 2],
    /// Which parameters decide it: an LHS design gives the PRCC of the
    /// relative effect (over the decided samples); a Sobol or Morris design
    /// the indices of `holds` (1 or 0 at every sample, so defined
    /// everywhere), then those of the relative effect if every sample has one.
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

impl Robustness {
    /// The report of `plan`'s finished results `rows` (every run, as
    /// [`Plan::check_results`] returns them); `file` (the sweep) names errors.
    pub fn new(
        file: &str,
        plan: &Plan,
        rows: &BTreeMap<usize, String>,
        bootstrap: usize,
    ) -> Result<Self, ModelError> {
        let spec = &plan.spec;
        let labels = spec.labels();
        let [first, second] = [0, 1].map(|k| labels.get(k).cloned().unwrap_or_default());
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
        let names = spec.metric_names();
        let np = spec.parameters.len();
        let col = |name: &str| names.iter().position(|n| n == name).map(|k| 1 + np + k);
        let need =
            |name: &str| col(name).ok_or_else(|| invalid(file, "header", name, "column missing"));
        let complete = [
            need(&format!("{first}.complete"))?,
            need(&format!("{second}.complete"))?,
        ];
        let cycles = [
            need(&format!("{first}.cycles"))?,
            need(&format!("{second}.cycles"))?,
        ];
        let mut class_cols = [[0usize; 3]; 2];
        for (cols, l) in class_cols.iter_mut().zip([&first, &second]) {
            for (k, class) in cols.iter_mut().zip(CLASSES) {
                *k = need(&format!("{l}.{class}"))?;
            }
        }
        let (effect, relative, holds) = (need("effect")?, need("relative_effect")?, need("holds")?);
        let mut out = Self {
            name: spec.name.clone(),
            labels: [first, second],
            claim: spec.claim(),
            parameters: spec.parameters.iter().map(|p| p.path.clone()).collect(),
            samples: rows.len(),
            decided: Vec::new(),
            failed: 0,
            not_chewing: 0,
            zero_reference: 0,
            classes: [[0.0; 3]; 2],
            indices: Vec::new(),
            indices_note: None,
        };
        let mut class_counts = [[0usize; 3]; 2];
        for (run, row) in rows {
            let f: Vec<&str> = row.split(',').collect();
            let num = |k: usize| f.get(k).and_then(|v| v.parse::<f64>().ok());
            if complete.iter().any(|&k| f.get(k) != Some(&"true")) {
                out.failed += 1;
                continue;
            }
            if cycles.iter().any(|&k| num(k).is_none_or(|c| c < 1.0)) {
                out.not_chewing += 1;
                continue;
            }
            let Some(e) = num(effect) else {
                out.not_chewing += 1;
                continue;
            };
            let r = num(relative).unwrap_or_else(|| {
                out.zero_reference += 1;
                if e > 0.0 { f64::INFINITY } else { 0.0 }
            });
            for (p, cols) in class_cols.iter().enumerate() {
                for (c, &k) in cols.iter().enumerate() {
                    if num(k).is_some_and(|n| n > 0.0) {
                        class_counts[p][c] += 1;
                    }
                }
            }
            out.decided.push(Sample {
                run: *run,
                values: plan.runs[*run].clone(),
                effect: e,
                relative: r,
                holds: f.get(holds) == Some(&"true"),
            });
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
            _ => &["holds", "relative_effect"],
        };
        for m in metrics {
            match plan.analyse(file, rows, m, bootstrap) {
                Ok(a) => out.indices.push(a),
                Err(e) => out.indices_note = Some(e.to_string()),
            }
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

    /// Minimum, quartiles and maximum of the relative effect over the decided samples.
    pub fn quartiles(&self) -> [f64; 5] {
        let mut v: Vec<f64> = self.decided.iter().map(|s| s.relative).collect();
        v.sort_by(f64::total_cmp);
        [0.0, 0.25, 0.5, 0.75, 1.0].map(|q| quantile(&v, q))
    }

    /// Median of the absolute effect (the claim metric's unit).
    pub fn median_effect(&self) -> f64 {
        let mut v: Vec<f64> = self.decided.iter().map(|s| s.effect).collect();
        v.sort_by(f64::total_cmp);
        quantile(&v, 0.5)
    }

    /// The range of the relative effect the figures show: the quartiles
    /// widened by three interquartile ranges each way, within the data (a
    /// sample whose reference barely moves while closed can have a relative
    /// effect of thousands of per cent).
    pub fn display_range(&self) -> [f64; 2] {
        let q = self.quartiles();
        let iqr = q[3] - q[1];
        [(q[1] - 3.0 * iqr).max(q[0]), (q[3] + 3.0 * iqr).min(q[4])]
    }

    /// Decided samples outside [`Self::display_range`].
    pub fn beyond_display(&self) -> usize {
        let [lo, hi] = self.display_range();
        self.decided
            .iter()
            .filter(|s| s.relative < lo || s.relative > hi)
            .count()
    }

    /// `bins` equal bins of the relative effect over [`Self::display_range`]:
    /// (lower edge, width, count); samples beyond it are counted in the end bins.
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
        for s in &self.decided {
            let k = (((s.relative - lo) / w).max(0.0) as usize).min(bins - 1);
            counts[k] += 1;
        }
        counts
            .into_iter()
            .enumerate()
            .map(|(k, c)| (lo + k as f64 * w, w, c))
            .collect()
    }

    /// The parameters ranked by influence on the relative effect (|PRCC|,
    /// Sobol total index, Morris mu*), most influential first.
    pub fn ranked(&self) -> Vec<usize> {
        let Some(a) = self.indices.first() else {
            return Vec::new();
        };
        let entries = a.entries();
        let key = |i: usize| match &a.indices {
            crate::sweep::Indices::Sobol(s) => s.total[i],
            _ => entries[0].1[i].0.abs(),
        };
        let mut order: Vec<usize> = (0..self.parameters.len()).collect();
        order.sort_by(|&x, &y| key(y).total_cmp(&key(x)));
        order
    }

    /// The report as Markdown: the claim, the fractions, the effect, the
    /// classes, the deciding parameters (`top` of them) and the ranges
    /// sampled with their sources.
    pub fn markdown(&self, plan: &Plan, top: usize) -> String {
        let pct = |x: f64| format!("{:.1} %", 100.0 * x);
        let [a, b] = &self.labels;
        let metric = &self.claim.metric;
        let (f, ci) = self.fraction();
        let (fa, cia) = self.fraction_of_all();
        let q = self.quartiles();
        let mut s = String::new();
        let _ = writeln!(s, "# Robustness: {}\n", self.name);
        let _ = writeln!(
            s,
            "Claim: `{metric}` is larger for {b} than for {a} by more than {} \
             (relative). {} samples of {} parameters ({:?} design), each run with both patterns.\n",
            pct(self.claim.min_relative),
            self.samples,
            self.parameters.len(),
            plan.spec.design
        );
        let _ = writeln!(
            s,
            "- **The claim holds in {} of {} samples where both patterns chew: {} (95 % Wilson interval {} to {}).**",
            self.holding(),
            self.decided.len(),
            pct(f),
            pct(ci[0]),
            pct(ci[1])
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
        if self.zero_reference > 0 {
            let holds0 = self
                .decided
                .iter()
                .filter(|x| x.relative.is_infinite() && x.holds)
                .count();
            let _ = writeln!(
                s,
                "- In {} of the samples where both chew, {a}'s `{metric}` is 0, so the relative effect is unbounded; the claim holds in {holds0} of them. They count in the fractions and quartiles (as +infinity), not in the indices of the relative effect.",
                self.zero_reference
            );
        }
        let _ = writeln!(
            s,
            "- Relative effect ({b} - {a}) / {a}: median {}, quartiles {} and {}, range {} to {}; median absolute effect {:.4} (the metric's unit).\n",
            pct(q[2]),
            pct(q[1]),
            pct(q[3]),
            pct(q[0]),
            pct(q[4]),
            self.median_effect()
        );
        let _ = writeln!(
            s,
            "Share of chewing samples in which each cycle class occurs:\n"
        );
        let _ = writeln!(s, "| pattern | {} |", CLASSES.join(" | "));
        let _ = writeln!(s, "|---|---|---|---|");
        for (l, c) in self.labels.iter().zip(&self.classes) {
            let _ = writeln!(s, "| {l} | {} | {} | {} |", pct(c[0]), pct(c[1]), pct(c[2]));
        }
        s.push('\n');
        let order = self.ranked();
        for an in &self.indices {
            let what = match an.metric.as_str() {
                "holds" => "whether the claim holds (1 or 0)",
                _ => "the relative effect",
            };
            let _ = writeln!(
                s,
                "What decides {what}: {} runs, the {top} most influential parameters:\n",
                an.runs_used
            );
            let entries = an.entries();
            let _ = write!(s, "| parameter |");
            for (name, _) in &entries {
                let _ = write!(s, " {name} |");
            }
            let _ = write!(s, "\n|---|");
            for _ in &entries {
                s.push_str("---|");
            }
            s.push('\n');
            for &i in order.iter().take(top) {
                let _ = write!(s, "| `{}` |", self.parameters[i]);
                for (_, vals) in &entries {
                    let (v, c) = vals[i];
                    if c[0] == c[1] {
                        let _ = write!(s, " {v:.3} |");
                    } else {
                        let _ = write!(s, " {v:.3} [{:.3}, {:.3}] |", c[0], c[1]);
                    }
                }
                s.push('\n');
            }
            s.push('\n');
        }
        if let Some(note) = &self.indices_note {
            let _ = writeln!(s, "Not analysed: {note}\n");
        }
        let _ = writeln!(s, "Ranges sampled:\n");
        let _ = writeln!(s, "| parameter | range | source |");
        let _ = writeln!(s, "|---|---|---|");
        for p in &plan.spec.parameters {
            let r = p.range.unwrap_or([f64::NAN; 2]);
            let _ = writeln!(
                s,
                "| `{}` | {} to {} | {} |",
                p.path,
                sig(r[0]),
                sig(r[1]),
                p.source.as_deref().unwrap_or("")
            );
        }
        s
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
