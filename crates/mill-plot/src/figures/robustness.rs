//! The figures of a robustness analysis: the effect's histogram and its
//! dependence on the deciding parameters, how sure the fraction is, and the
//! cycle classes' shares.

use super::*;

/// Most points a robustness scatter panel draws (a deterministic subset,
/// by run index; the caption says how many).
const MAX_SCATTER: usize = 1000;

/// The robustness of a claim, drawn: the histogram of the relative effect
/// (samples that hold in blue, the others red, the threshold dashed, the
/// shipped model's effect solid; unbounded effects and samples where
/// neither pattern closes given apart), and the relative effect against
/// each of the two most influential parameters.
pub fn robustness_effect(r: &mill_sweep::robustness::Robustness) -> String {
    let [lo, hi] = r.display_range();
    let thr = 100.0 * r.claim.min_relative;
    // Shown within the display range; beyond it drawn at the edge.
    let clip = |x: f64| 100.0 * x.clamp(lo, hi);
    let top: Vec<usize> = r.ranked().into_iter().take(2).collect();
    let ph = 220.0;
    let panels = 1 + top.len();
    let h = 60.0 + panels as f64 * (ph + 60.0);
    let mut out = String::new();
    let [a, b] = &r.labels;
    header(
        &mut out,
        h,
        &format!(
            "{}: {} of {b} relative to {a}, {} samples that chew",
            r.name,
            r.claim.metric,
            r.decided.len()
        ),
    );
    let panel = |k: usize| Panel {
        x: LEFT,
        y: 45.0 + k as f64 * (ph + 60.0),
        w: W - LEFT - RIGHT,
        h: ph,
    };
    // Histogram.
    let bins = r.histogram(40);
    let p = panel(0);
    let xa = Axis::of(
        bins.iter()
            .flat_map(|b| [100.0 * b.0, 100.0 * (b.0 + b.1)])
            .chain(std::iter::once(thr)),
    );
    let ya = Axis::of(bins.iter().map(|b| b.2 as f64).chain(std::iter::once(0.0)));
    let ya = Axis { lo: 0.0, hi: ya.hi };
    let (unbounded, neither) = r.unbounded_and_neither();
    axes(
        &mut out,
        p,
        &xa,
        &ya,
        "samples",
        Some(&format!(
            "relative effect, % (quartiles +- 3 IQR; {} samples beyond, counted in the end bins; \
             not drawn: {unbounded} unbounded, {neither} where neither pattern closes)",
            r.beyond_display()
        )),
    );
    for (lo, w, c) in &bins {
        let (x0, x1) = (
            map(100.0 * lo, &xa, p.x, p.x + p.w),
            map(100.0 * (lo + w), &xa, p.x, p.x + p.w),
        );
        let y = map(*c as f64, &ya, p.y + p.h, p.y);
        let color = if 100.0 * (lo + w / 2.0) > thr {
            COLORS[0]
        } else {
            COLORS[1]
        };
        let _ = writeln!(
            out,
            r#"<rect class="bin" x="{x0:.1}" y="{y:.1}" width="{:.1}" height="{:.1}" fill="{color}" fill-opacity="0.8"/>"#,
            (x1 - x0 - 0.5).max(0.5),
            p.y + p.h - y
        );
    }
    vline(&mut out, p, map(thr, &xa, p.x, p.x + p.w), "#000", "4 3");
    if let Some(sh) = r.shipped.as_ref().filter(|s| s.relative.is_finite()) {
        let x = map(clip(sh.relative), &xa, p.x, p.x + p.w);
        vline(&mut out, p, x, "#2ca02c", "none");
        let _ = writeln!(
            out,
            r##"<text x="{:.1}" y="{}" fill="#2ca02c">shipped {:+.1} %</text>"##,
            x + 3.0,
            p.y + 12.0,
            100.0 * sh.relative
        );
    }
    let (f, ci) = r.fraction();
    let q = r.quartiles();
    let _ = writeln!(
        out,
        r#"<text x="{}" y="{}">holds: {:.1} % [{:.1}, {:.1}]</text><text x="{}" y="{}">median {:.1} %</text><text x="{}" y="{}">quartiles {:.1}, {:.1} %</text>"#,
        p.x + p.w + 8.0,
        p.y + 14.0,
        100.0 * f,
        100.0 * ci[0],
        100.0 * ci[1],
        p.x + p.w + 8.0,
        p.y + 30.0,
        100.0 * q[2],
        p.x + p.w + 8.0,
        p.y + 46.0,
        100.0 * q[1],
        100.0 * q[3]
    );
    // Scatter against the two most influential parameters.
    let shown: Vec<&mill_sweep::robustness::Sample> = r.decided.iter().take(MAX_SCATTER).collect();
    for (k, &i) in top.iter().enumerate() {
        let p = panel(k + 1);
        let xs: Vec<f64> = shown.iter().map(|s| s.values[i]).collect();
        let ys: Vec<f64> = shown.iter().map(|s| clip(s.relative)).collect();
        let xa = Axis::of(xs.iter().copied());
        let ya = Axis::of(ys.iter().copied().chain(std::iter::once(thr)));
        let label = format!(
            "{}, {} (rank {}{})",
            mill_sweep::robustness::label(&r.parameters[i]),
            mill_sweep::robustness::unit(&r.parameters[i]),
            k + 1,
            if shown.len() < r.decided.len() {
                format!("; {} of {} samples shown", shown.len(), r.decided.len())
            } else {
                String::new()
            }
        );
        axes(&mut out, p, &xa, &ya, "relative effect, %", Some(&label));
        let yt = map(thr, &ya, p.y + p.h, p.y);
        let _ = writeln!(
            out,
            r##"<line x1="{}" y1="{yt:.1}" x2="{}" y2="{yt:.1}" stroke="#000" stroke-dasharray="4 3"/>"##,
            p.x,
            p.x + p.w
        );
        for (s, (x, y)) in shown.iter().zip(xs.iter().zip(&ys)) {
            let _ = writeln!(
                out,
                r#"<circle cx="{:.1}" cy="{:.1}" r="1.6" fill="{}" fill-opacity="0.5"/>"#,
                map(*x, &xa, p.x, p.x + p.w),
                map(*y, &ya, p.y + p.h, p.y),
                if s.holds { COLORS[0] } else { COLORS[1] }
            );
        }
    }
    out.push_str("</svg>\n");
    out
}

/// The uncertainty of a robustness fraction, drawn: the fraction holding
/// against the closed criterion, against the number of samples (each with
/// its 95 % Wilson interval), and the complementary CDF of the relative
/// effect with the thresholds of the report.
pub fn robustness_uncertainty(r: &mill_sweep::robustness::Robustness) -> String {
    let band = |pts: &[(f64, mill_sweep::robustness::Share)], name: &str| {
        let xs: Vec<f64> = pts.iter().map(|p| p.0).collect();
        let pick = |f: &dyn Fn(&mill_sweep::robustness::Share) -> f64| -> Vec<f64> {
            pts.iter().map(|p| 100.0 * f(&p.1)).collect()
        };
        vec![
            (name.to_owned(), xs.clone(), pick(&|s| s.value)),
            (
                "95 % Wilson, low".to_owned(),
                xs.clone(),
                pick(&|s| s.ci[0]),
            ),
            ("95 % Wilson, high".to_owned(), xs, pick(&|s| s.ci[1])),
        ]
    };
    let curve = r.criterion_curve();
    let conv: Vec<(f64, mill_sweep::robustness::Share)> = r
        .convergence()
        .into_iter()
        .map(|(m, s)| (m as f64, s))
        .collect();
    let (cx, cy) = r.ccdf();
    let [lo, hi] = r.display_range();
    let (cx, cy): (Vec<f64>, Vec<f64>) = cx
        .iter()
        .zip(&cy)
        .filter(|(x, _)| (lo..=hi).contains(*x))
        .map(|(x, y)| (100.0 * x, 100.0 * y))
        .unzip();
    let mut panels = Vec::new();
    if curve.len() > 1 {
        panels.push(SeriesPanel {
            title: format!(
                "holds against the closed criterion (the model's: {} mm)",
                r.criterion
            ),
            xlabel: "closed_gap_change, mm",
            ylabel: "holds, % of samples",
            series: band(&curve, "holds"),
        });
    }
    panels.push(SeriesPanel {
        title: "the estimate as samples are added (run order)".into(),
        xlabel: "samples",
        ylabel: "holds, % of samples",
        series: band(&conv, "holds"),
    });
    let mut ccdf = vec![("share above".to_owned(), cx, cy)];
    for t in r.thresholds() {
        ccdf.push((
            format!("{:+.1} %", 100.0 * t),
            vec![100.0 * t, 100.0 * t],
            vec![0.0, 100.0],
        ));
    }
    panels.push(SeriesPanel {
        title: "complementary CDF of the relative effect (within the display range)".into(),
        xlabel: "relative effect, %",
        ylabel: "samples above, %",
        series: ccdf,
    });
    series_panels(
        &format!(
            "{}: how sure the fraction is ({} samples where both patterns chew)",
            r.name,
            r.decided.len()
        ),
        &panels,
    )
}

/// The share of chewing samples in which each cycle class occurs, one bar
/// per pattern and class.
pub fn class_shares(r: &mill_sweep::robustness::Robustness) -> String {
    let left = 230.0;
    let pw = W - left - 120.0;
    let bh = 18.0;
    let rows = mill_sweep::robustness::CLASSES.len() * 3;
    let h = 70.0 + bh * rows as f64 + 30.0;
    let mut out = String::new();
    header(
        &mut out,
        h,
        &format!(
            "{}: share of the {} chewing samples in which each cycle class occurs",
            r.name,
            r.decided.len()
        ),
    );
    for (c, class) in mill_sweep::robustness::CLASSES.iter().enumerate() {
        for (p, label) in r.labels.iter().enumerate() {
            let y = 45.0 + bh * (3 * c + p) as f64;
            let v = r.classes[p][c];
            let _ = writeln!(
                out,
                r#"<rect class="share" x="{left}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{}"/><text x="{}" y="{:.1}" text-anchor="end">{} {}</text><text x="{:.1}" y="{:.1}">{:.1} %</text>"#,
                y + 2.0,
                v * pw,
                bh - 4.0,
                COLORS[p],
                left - 6.0,
                y + 13.0,
                escape(&class.replace('_', " ")),
                escape(label),
                left + v * pw + 4.0,
                y + 13.0,
                100.0 * v
            );
        }
    }
    out.push_str("</svg>\n");
    out
}
