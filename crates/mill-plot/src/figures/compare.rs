//! Runs compared: overlaid, phase-aligned, and the conditions of
//! `--on-muscles`.

use super::*;

/// One run in a [`compare`] figure.
#[derive(Clone, Copy)]
pub struct CompareRun<'a> {
    /// Its name (the legend).
    pub name: &'a str,
    /// Its trace.
    pub trace: &'a Trace,
    /// Its motor pattern, when it has spike trains (a network run has none).
    pub spikes: Option<&'a SpikeTable>,
    /// The lateral gap below which its teeth count as closed, mm.
    pub closed_below: Option<f64>,
    /// Its analysed cycles: the steady ones (all but the first of two or
    /// more) are averaged against the cycle's phase.
    pub cycles: &'a [chewing::CycleMetrics],
}

/// Points of the phase-aligned panels.
pub(super) const PHASE_POINTS: usize = 61;

/// A run's steady cycles of `y` (over the trace's `t`) against the cycle's
/// phase: the phases, the mean and the least and largest value at each.
pub(super) fn phase_aligned(
    t: &[f64],
    y: &[f64],
    cycles: &[chewing::CycleMetrics],
) -> Option<[Vec<f64>; 4]> {
    let steady = if cycles.len() >= 2 {
        &cycles[1..]
    } else {
        cycles
    };
    let at = |x: f64| -> Option<f64> {
        let k = t.partition_point(|v| *v < x);
        match (k.checked_sub(1), t.get(k)) {
            (_, Some(&b)) if b == x => Some(y[k]),
            (Some(i), Some(&b)) => {
                let a = t[i];
                Some(y[i] + (y[k] - y[i]) * (x - a) / (b - a))
            }
            _ => None,
        }
    };
    let phases: Vec<f64> = (0..PHASE_POINTS)
        .map(|j| j as f64 / (PHASE_POINTS - 1) as f64)
        .collect();
    let curves: Vec<Vec<f64>> = steady
        .iter()
        .filter_map(|c| {
            phases
                .iter()
                .map(|p| at(c.start + p * (c.end - c.start)))
                .collect()
        })
        .collect();
    if curves.is_empty() {
        return None;
    }
    let n = curves.len() as f64;
    let col = |j: usize| curves.iter().map(move |c| c[j]);
    let mean = (0..PHASE_POINTS).map(|j| col(j).sum::<f64>() / n).collect();
    let lo = (0..PHASE_POINTS)
        .map(|j| col(j).fold(f64::INFINITY, f64::min))
        .collect();
    let hi = (0..PHASE_POINTS)
        .map(|j| col(j).fold(f64::NEG_INFINITY, f64::max))
        .collect();
    Some([phases, mean, lo, hi])
}

/// Positions relative to the first (rest) value.
pub(super) fn displacement(v: &[f64]) -> Vec<f64> {
    let v0 = v.first().copied().unwrap_or(0.0);
    v.iter().map(|x| x - v0).collect()
}

/// Two or more runs overlaid: the motor patterns (one raster row per
/// neuron and run, in the run's colour), the cusp displacements from rest,
/// and the lateral gap with each run's closed intervals shaded and its
/// threshold dashed, against time.
pub fn compare(runs: &[CompareRun]) -> String {
    let t_end = runs
        .iter()
        .filter_map(|r| r.trace.t.last().copied())
        .fold(1e-9, f64::max);
    let xa = Axis { lo: 0.0, hi: t_end };
    let names = runs.iter().map(|r| r.name).collect::<Vec<_>>().join(" vs ");
    let neurons: Vec<&str> = NEURONS
        .iter()
        .copied()
        .filter(|n| {
            runs.iter()
                .any(|r| r.spikes.is_some_and(|t| t.cells(n).is_some()))
        })
        .collect();
    let per = runs.len().max(1) as f64;
    let raster_h = 16.0 * neurons.len() as f64;
    let mut panels = stacked([raster_h.max(1.0), 130.0, 110.0, 110.0, 130.0, 130.0, 130.0]);
    // The runs' legend: one line each under the title, whatever their names' length.
    let legend_h = 14.0 * (runs.len() + 1) as f64 + 6.0;
    for (k, p) in panels.iter_mut().enumerate() {
        // Room for the time axis's label above the phase panels.
        p.y += legend_h + if k >= 5 { 30.0 } else { 0.0 };
    }
    let [raster, my, mz, lx, gap, py, pg] = panels;
    let h = pg.y + pg.h + 50.0;
    let mut out = String::new();
    header(&mut out, h, &format!("comparison: {names}"));
    for (k, r) in runs.iter().enumerate() {
        let y = 36.0 + 14.0 * k as f64;
        let _ = writeln!(
            out,
            r#"<line x1="{LEFT}" y1="{y}" x2="{}" y2="{y}" stroke="{}" stroke-width="2"/><text x="{}" y="{}">{}</text>"#,
            LEFT + 18.0,
            COLORS[k % COLORS.len()],
            LEFT + 24.0,
            y + 4.0,
            escape(r.name)
        );
    }
    let _ = writeln!(
        out,
        r#"<text x="{LEFT}" y="{}" font-size="10">displacements from rest: y back +, z up +, x out + (mm); shaded and dashed: each run's closed intervals and threshold</text>"#,
        40.0 + 14.0 * runs.len() as f64,
    );
    if !neurons.is_empty() {
        for (n, y0) in neurons
            .iter()
            .zip(labelled_rows(&mut out, raster, &neurons))
        {
            for (k, r) in runs.iter().enumerate() {
                let Some(cells) = r.spikes.and_then(|t| t.cells(n)) else {
                    continue;
                };
                let (a, b) = (
                    y0 + 2.0 + 12.0 * k as f64 / per,
                    y0 + 2.0 + 12.0 * (k as f64 + 1.0) / per,
                );
                let mut d = String::new();
                for train in cells.values() {
                    for &t in train.times().iter().filter(|t| **t <= t_end) {
                        let x = map(t, &xa, raster.x, raster.x + raster.w);
                        let _ = write!(d, "M{x:.1} {a:.1}V{b:.1}");
                    }
                }
                let _ = writeln!(
                    out,
                    r#"<path d="{d}" stroke="{}" stroke-width="0.6"/>"#,
                    COLORS[k % COLORS.len()]
                );
            }
        }
    }
    let gaps: Vec<Vec<f64>> = runs
        .iter()
        .map(|r| r.trace.lateral_x.iter().map(|x| 2.0 * x).collect())
        .collect();
    let series: [(Panel, &str, Vec<Vec<f64>>); 4] = [
        (
            my,
            "medial y (mm)",
            runs.iter()
                .map(|r| displacement(&r.trace.medial_y))
                .collect(),
        ),
        (
            mz,
            "medial z (mm)",
            runs.iter()
                .map(|r| displacement(&r.trace.medial_z))
                .collect(),
        ),
        (
            lx,
            "lateral x (mm)",
            runs.iter()
                .map(|r| displacement(&r.trace.lateral_x))
                .collect(),
        ),
        (gap, "lateral gap (mm)", gaps),
    ];
    for (k, (p, label, ys)) in series.iter().enumerate() {
        let thresholds = runs.iter().filter_map(|r| r.closed_below);
        let ya = if k == 3 {
            Axis::of(ys.iter().flatten().copied().chain(thresholds))
        } else {
            Axis::of(ys.iter().flatten().copied())
        };
        axes(
            &mut out,
            *p,
            &xa,
            &ya,
            label,
            (k == 3).then_some("time (s)"),
        );
        let frame = Frame {
            p: *p,
            xa: &xa,
            ya: &ya,
        };
        if k == 3 {
            for (i, (r, g)) in runs.iter().zip(ys).enumerate() {
                if let Some(th) = r.closed_below {
                    let c = COLORS[i % COLORS.len()];
                    shade_closed(&mut out, &frame, &r.trace.t, g, th, c, 0.12);
                }
            }
        }
        for (i, (r, y)) in runs.iter().zip(ys).enumerate() {
            let c = COLORS[i % COLORS.len()];
            polyline(&mut out, &frame, &r.trace.t, y, c, false);
            if k == 3 {
                if let Some(th) = r.closed_below {
                    polyline(&mut out, &frame, &[0.0, t_end], &[th, th], c, true);
                }
            }
        }
    }
    // Runs of different periods compared cycle by cycle: each run's steady
    // cycles against their phase, the mean drawn, the range shaded.
    let aligned: [(Panel, &str, &Vec<Vec<f64>>); 2] = [
        (py, "medial y (mm), by phase", &series[0].2),
        (pg, "lateral gap (mm), by phase", &series[3].2),
    ];
    for (k, (p, label, ys)) in aligned.into_iter().enumerate() {
        let curves: Vec<Option<[Vec<f64>; 4]>> = runs
            .iter()
            .zip(ys.iter())
            .map(|(r, y)| phase_aligned(&r.trace.t, y, r.cycles))
            .collect();
        let ya = Axis::of(
            curves
                .iter()
                .flatten()
                .flat_map(|c| c[2].iter().chain(&c[3]).copied()),
        );
        let pa = Axis { lo: 0.0, hi: 1.0 };
        axes(
            &mut out,
            p,
            &pa,
            &ya,
            label,
            (k == 1)
                .then_some("phase of the cycle (0: its start; the steady cycles, mean and range)"),
        );
        let frame = Frame {
            p,
            xa: &pa,
            ya: &ya,
        };
        for (i, c) in curves.iter().enumerate() {
            let Some([ph, mean, lo, hi]) = c else {
                continue;
            };
            let color = COLORS[i % COLORS.len()];
            let mut d = String::new();
            for (x, y) in ph.iter().zip(hi).chain(ph.iter().zip(lo).rev()) {
                let (px, py) = (map(*x, &pa, p.x, p.x + p.w), map(*y, &ya, p.y + p.h, p.y));
                let _ = write!(d, "{}{px:.1} {py:.1}", if d.is_empty() { "M" } else { "L" });
            }
            let _ = writeln!(
                out,
                r#"<path class="phase-range" d="{d}Z" fill="{color}" fill-opacity="0.15" stroke="none"/>"#
            );
            polyline(&mut out, &frame, ph, mean, color, false);
        }
    }
    out.push_str("</svg>\n");
    out
}

/// The label of the `k`-th condition of an experiment (A, B, ...), as the
/// figure and the table name them.
pub fn letter(k: usize) -> char {
    char::from(b'A' + (k % 26) as u8)
}

/// Several conditions' per-cycle forward movement while closed (mm), one
/// series per run against the cycle number; the steady cycles (all but the
/// first) are the ones the summaries average.
pub fn conditions(runs: &[(&str, &[chewing::CycleMetrics])]) -> String {
    let series = runs
        .iter()
        .enumerate()
        .map(|(k, (_, cycles))| {
            let xs = (1..=cycles.len()).map(|c| c as f64).collect();
            let ys = cycles.iter().map(|c| c.forward_while_closed).collect();
            (letter(k).to_string(), xs, ys)
        })
        .collect();
    // The legend has room for letters; the panel's title names the runs.
    let names: Vec<String> = runs
        .iter()
        .enumerate()
        .map(|(k, (name, _))| format!("{} {name}", letter(k)))
        .collect();
    series_panels(
        "forward movement while closed per cycle, by condition (cycle 1 is not averaged)",
        &[SeriesPanel {
            title: names.join(", "),
            xlabel: "cycle",
            ylabel: "forward while closed, mm",
            series,
        }],
    )
}
