//! The figures of sweeps: a metric against the swept values, and the
//! sensitivity indices.

use super::*;

/// The columns of a sweep's results a plot can show: the metrics but the
/// first (`complete`) and the last (`error`).
pub const PLOTTABLE: &[&str] = mill_sweep::sweep::METRICS
    .split_at(1)
    .1
    .split_at(mill_sweep::sweep::METRICS.len() - 2)
    .0;

/// A metric of a sweep's results (`text`, the CSV) against the swept values:
/// a line for one parameter on a grid, a heat map for two, and for Latin
/// hypercubes or more parameters one scatter panel per parameter. Runs
/// without the metric (no steady cycle, failed) are left out, and counted
/// in the title.
pub fn sweep_plot(
    spec: &mill_sweep::sweep::SweepSpec,
    text: &str,
    metric: &str,
) -> Result<String, crate::PlotError> {
    let bad = |rule: String| crate::PlotError::Metric {
        metric: metric.into(),
        rule,
    };
    if !PLOTTABLE.contains(&metric) {
        return Err(bad(format!("must be one of {}", PLOTTABLE.join(", "))));
    }
    let table = csv_table::Table::parse("the sweep's results", text, "run,...")?;
    let col = table
        .find(metric)
        .ok_or_else(|| bad("is not a column of these results".into()))?;
    let np = spec.parameters.len();
    let mut points: Vec<(Vec<f64>, f64)> = Vec::new();
    let mut missing = 0usize;
    for row in table.rows() {
        let row = row?;
        let params: Option<Vec<f64>> = (1..=np).map(|k| row.get(k).parse().ok()).collect();
        match (params, row.get(col).parse::<f64>().ok()) {
            (Some(p), Some(v)) if v.is_finite() => points.push((p, v)),
            _ => missing += 1,
        }
    }
    let paths: Vec<&str> = spec.parameters.iter().map(|p| p.path.as_str()).collect();
    let note = if missing > 0 {
        format!(" ({missing} runs without it left out)")
    } else {
        String::new()
    };
    let title = format!("sweep {}: {metric}{note}", spec.name);
    let mut out = String::new();
    let grid = spec.design == mill_sweep::sweep::Design::Grid;
    if grid && np == 2 {
        heat_map(&mut out, &title, &paths, &points, metric);
    } else if grid && np == 1 {
        let [p] = stacked([300.0]);
        header(&mut out, p.y + p.h + 50.0, &title);
        let mut pts = points.clone();
        pts.sort_by(|a, b| a.0[0].total_cmp(&b.0[0]));
        let xs: Vec<f64> = pts.iter().map(|p| p.0[0]).collect();
        let ys: Vec<f64> = pts.iter().map(|p| p.1).collect();
        let (xa, ya) = (Axis::of(xs.iter().copied()), Axis::of(ys.iter().copied()));
        axes(&mut out, p, &xa, &ya, metric, Some(paths[0]));
        let frame = Frame {
            p,
            xa: &xa,
            ya: &ya,
        };
        polyline(&mut out, &frame, &xs, &ys, COLORS[0], false);
        dots(&mut out, &frame, &xs, &ys, COLORS[0]);
    } else {
        let ph = 200.0;
        let h = 50.0 + np as f64 * (ph + 50.0);
        header(&mut out, h, &title);
        for (k, path) in paths.iter().enumerate() {
            let p = Panel {
                x: LEFT,
                y: 45.0 + k as f64 * (ph + 50.0),
                w: W - LEFT - RIGHT,
                h: ph,
            };
            let xs: Vec<f64> = points.iter().map(|p| p.0[k]).collect();
            let ys: Vec<f64> = points.iter().map(|p| p.1).collect();
            let (xa, ya) = (Axis::of(xs.iter().copied()), Axis::of(ys.iter().copied()));
            axes(&mut out, p, &xa, &ya, metric, Some(path));
            dots(
                &mut out,
                &Frame {
                    p,
                    xa: &xa,
                    ya: &ya,
                },
                &xs,
                &ys,
                COLORS[0],
            );
        }
    }
    out.push_str("</svg>\n");
    Ok(out)
}

/// A sweep's indices of one metric as horizontal bars with their 95 %
/// intervals as whiskers: for Sobol the total (dark) and first-order (light)
/// index of each parameter, for Morris mu*, for an LHS the PRCC; parameters
/// ranked as in [`mill_sweep::sweep::Analysis::table`]; at most `most` of them
/// (the most influential; the title says so when some are left out);
/// `points` names what the sweep's points are ("runs", or "samples" of a
/// robustness analysis, each a pair of runs).
pub fn indices_chart(
    sweep: &str,
    a: &mill_sweep::sweep::Analysis,
    most: usize,
    points: &str,
) -> String {
    let entries = a.entries();
    let (series, title): (Vec<usize>, &str) = match &a.indices {
        mill_sweep::sweep::Indices::Sobol(_) => (
            vec![1, 0],
            "Sobol indices: total (dark) and first order (light), 95 % intervals",
        ),
        mill_sweep::sweep::Indices::Morris(_) => (
            vec![0],
            "Morris mu* (mean absolute elementary effect per unit range), 95 % intervals",
        ),
        mill_sweep::sweep::Indices::Prcc(_) => (vec![0], "partial rank correlation coefficients"),
    };
    let n = a.parameters.len();
    let mut order: Vec<usize> = (0..n).collect();
    let main = series[0];
    order.sort_by(|&x, &y| {
        entries[main].1[y]
            .0
            .abs()
            .total_cmp(&entries[main].1[x].0.abs())
    });
    let left = 280.0;
    let pw = W - left - 60.0;
    let bh = 22.0;
    let total = n;
    order.truncate(most.max(1));
    let n = order.len();
    let h = 80.0 + bh * n as f64 + 40.0;
    let mut out = String::new();
    let shown = if n < total {
        format!(" ({n} most influential of {total})")
    } else {
        String::new()
    };
    header(
        &mut out,
        h,
        &format!("{sweep}: {} — {title}{shown}", a.metric),
    );
    let lo = entries
        .iter()
        .enumerate()
        .filter(|(k, _)| series.contains(k))
        .flat_map(|(_, (_, v))| v.iter().map(|(x, ci)| x.min(ci.map_or(*x, |c| c[0]))))
        .fold(0.0f64, f64::min);
    let hi = entries
        .iter()
        .enumerate()
        .filter(|(k, _)| series.contains(k))
        .flat_map(|(_, (_, v))| v.iter().map(|(x, ci)| x.max(ci.map_or(*x, |c| c[1]))))
        .fold(0.0f64, f64::max);
    let xa = Axis::of([lo, hi].into_iter());
    let p = Panel {
        x: left,
        y: 45.0,
        w: pw,
        h: bh * n as f64,
    };
    // The frame and the x axis only (the rows are labelled by parameter).
    let _ = writeln!(
        out,
        r##"<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#444"/>"##,
        p.x, p.y, p.w, p.h
    );
    for t in xa.ticks() {
        let x = map(t, &xa, p.x, p.x + p.w);
        let _ = writeln!(
            out,
            r##"<line x1="{x:.1}" y1="{}" x2="{x:.1}" y2="{}" stroke="#eee"/><text x="{x:.1}" y="{}" text-anchor="middle">{}</text>"##,
            p.y,
            p.y + p.h,
            p.y + p.h + 14.0,
            fmt_tick(t)
        );
    }
    let x0 = map(0.0, &xa, p.x, p.x + p.w);
    for (row, &i) in order.iter().enumerate() {
        let y = p.y + bh * row as f64;
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{:.1}" text-anchor="end">{}</text>"#,
            left - 6.0,
            y + 15.0,
            escape(&a.parameters[i])
        );
        for (k, &s) in series.iter().enumerate() {
            let (v, ci) = entries[s].1[i];
            let (bw, yb) = (
                if series.len() > 1 { 8.0 } else { 14.0 },
                y + 4.0 + 9.0 * k as f64,
            );
            let xv = map(v, &xa, p.x, p.x + p.w);
            let color = if k == 0 { COLORS[0] } else { "#9ecae1" };
            let _ = writeln!(
                out,
                r#"<rect class="index" x="{:.1}" y="{yb:.1}" width="{:.1}" height="{bw}" fill="{color}"/>"#,
                xv.min(x0),
                (xv - x0).abs()
            );
            if let Some(ci) = ci {
                let (c0, c1) = (
                    map(ci[0], &xa, p.x, p.x + p.w),
                    map(ci[1], &xa, p.x, p.x + p.w),
                );
                let ym = yb + bw / 2.0;
                let _ = writeln!(
                    out,
                    r##"<path d="M{c0:.1} {ym:.1}H{c1:.1}M{c0:.1} {:.1}V{:.1}M{c1:.1} {:.1}V{:.1}" stroke="#333" fill="none"/>"##,
                    ym - 3.0,
                    ym + 3.0,
                    ym - 3.0,
                    ym + 3.0
                );
            }
        }
    }
    let _ = writeln!(
        out,
        r#"<text x="{left}" y="{}" font-size="10">{} {points}{}</text>"#,
        p.y + p.h + 36.0,
        a.runs_used,
        if a.runs_missing > 0 {
            format!(", {} without a value left out", a.runs_missing)
        } else {
            String::new()
        }
    );
    out.push_str("</svg>\n");
    out
}
