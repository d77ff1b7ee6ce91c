//! The robustness report as Markdown: the claim, every measured source of
//! uncertainty, the effect's size, the deciding parameters and the ranges.

use super::{CLASSES, NEAR, Robustness, Share, THRESHOLDS, label, quantile, ranking, unit};
use crate::sweep::{Plan, Scale};
use std::fmt::Write;

impl Robustness {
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

/// Four significant digits.
fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.digits$}")
}
