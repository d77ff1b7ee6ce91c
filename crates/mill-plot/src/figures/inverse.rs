//! The figures of an inference (docs/inverse.md): the posterior's pairs
//! plot, the target against the posterior predictive band, and the
//! inferred motor raster.

use super::*;

/// One unknown as the pairs plot draws it.
pub struct Unknown<'a> {
    /// Its config path.
    pub name: &'a str,
    /// Drawn in log10 (a log-scale prior).
    pub log: bool,
    /// The value in the base configs (the truth of a synthetic target);
    /// NaN where there is none (a track's camera), and no line is drawn.
    pub base: f64,
}

/// The pairs plot of posterior `samples` (rows, in `unknowns` order):
/// histograms on the diagonal, scatter below it, the base values as red
/// lines. Axes are zoomed to the posterior and the base value (the prior
/// ranges are in the report).
/// `what` names the particles in the title ("posterior", "compatible set").
pub fn posterior_pairs(unknowns: &[Unknown], samples: &[Vec<f64>], what: &str) -> String {
    let d = unknowns.len().max(1);
    let size = ((W - LEFT - 40.0) / d as f64).clamp(60.0, 180.0);
    let h = 70.0 + d as f64 * size + 40.0;
    let mut out = String::new();
    header(
        &mut out,
        h,
        &format!(
            "{what}: histograms and pairs of the particles (axes zoomed to them; red: the base value)"
        ),
    );
    let scaled = |k: usize, v: f64| if unknowns[k].log { v.log10() } else { v };
    let cols: Vec<Vec<f64>> = (0..unknowns.len())
        .map(|k| samples.iter().map(|s| scaled(k, s[k])).collect())
        .collect();
    // A base value may be unknown (NaN: a track's camera); then no line.
    let base = |k: usize| Some(scaled(k, unknowns[k].base)).filter(|b| b.is_finite());
    let axes_of: Vec<Axis> = (0..unknowns.len())
        .map(|k| Axis::of(cols[k].iter().copied().chain(base(k))))
        .collect();
    let panel = |i: usize, j: usize| Panel {
        x: LEFT + j as f64 * size,
        y: 50.0 + i as f64 * size,
        w: size - 8.0,
        h: size - 8.0,
    };
    for i in 0..unknowns.len() {
        for j in 0..=i {
            let p = panel(i, j);
            let _ = writeln!(
                out,
                r##"<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#444"/>"##,
                p.x, p.y, p.w, p.h
            );
            let xa = &axes_of[j];
            if i == j {
                histogram(&mut out, &p, xa, &cols[j]);
            } else {
                let f = Frame {
                    p,
                    xa,
                    ya: &axes_of[i],
                };
                dots(&mut out, &f, &cols[j], &cols[i], "#1f77b4");
                if let Some(b) = base(i) {
                    let by = map(b, &axes_of[i], p.y + p.h, p.y);
                    let _ = writeln!(
                        out,
                        r##"<line x1="{}" y1="{by:.1}" x2="{}" y2="{by:.1}" stroke="#d62728" stroke-width="0.8"/>"##,
                        p.x,
                        p.x + p.w
                    );
                }
            }
            if let Some(b) = base(j) {
                let bx = map(b, xa, p.x, p.x + p.w);
                let _ = writeln!(
                    out,
                    r##"<line class="base" x1="{bx:.1}" y1="{}" x2="{bx:.1}" y2="{}" stroke="#d62728" stroke-width="0.8"/>"##,
                    p.y,
                    p.y + p.h
                );
            }
            if i == unknowns.len() - 1 {
                let _ = writeln!(
                    out,
                    r#"<text x="{:.1}" y="{:.1}" font-size="9" text-anchor="middle">{} .. {}</text>"#,
                    p.x + p.w / 2.0,
                    p.y + p.h + 12.0,
                    fmt_tick(xa.lo),
                    fmt_tick(xa.hi)
                );
            }
        }
        // The name's last two parts inside the diagonal panel (the whole
        // path on hover): a panel is too narrow for `geometry.suspension...`.
        let p = panel(i, i);
        let u = &unknowns[i];
        let parts: Vec<&str> = u.name.rsplitn(3, '.').collect();
        let short = match parts.as_slice() {
            [last, second, _] => format!("{second}.{last}"),
            _ => u.name.to_owned(),
        };
        let label = if u.log {
            format!("log10 {short}")
        } else {
            short
        };
        let _ = writeln!(
            out,
            r#"<text x="{:.1}" y="{:.1}" font-size="9"><title>{}</title>{}</text>"#,
            p.x + 3.0,
            p.y + 11.0,
            escape(u.name),
            escape(&label)
        );
    }
    out.push_str("</svg>\n");
    out
}

/// A histogram of `v` over `xa` in panel `p` (12 bins, heights relative).
fn histogram(out: &mut String, p: &Panel, xa: &Axis, v: &[f64]) {
    let bins = 12;
    let mut counts = vec![0usize; bins];
    for x in v {
        let u = ((x - xa.lo) / (xa.hi - xa.lo) * bins as f64).floor();
        if u.is_finite() {
            counts[(u.max(0.0) as usize).min(bins - 1)] += 1;
        }
    }
    let top = counts.iter().copied().max().unwrap_or(1).max(1) as f64;
    let w = p.w / bins as f64;
    for (b, &c) in counts.iter().enumerate() {
        let hgt = c as f64 / top * (p.h - 4.0);
        let _ = writeln!(
            out,
            r##"<rect class="bin" x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="#9ecae1" stroke="#fff" stroke-width="0.5"/>"##,
            p.x + b as f64 * w,
            p.y + p.h - hgt,
            w,
            hgt
        );
    }
}

/// One observed column and its predictive band.
pub struct Band<'a> {
    /// The column (`medial_y`, ..., or a track's `medial_u`, ...).
    pub column: &'a str,
    /// Its unit: "mm", or a track's image units.
    pub unit: &'a str,
    /// The target's times and values, s and `unit`.
    pub observed: (&'a [f64], Vec<f64>),
    /// The band's times and, per time, 5 %, median and 95 %, `unit`.
    pub band: (&'a [f64], &'a [[f64; 3]]),
}

/// The target against the posterior predictive band, one panel per
/// column: observations as dots, the band grey, its median red.
pub fn posterior_predictive(bands: &[Band], draws: (usize, usize)) -> String {
    let ph = 130.0;
    let h = 60.0 + bands.len() as f64 * (ph + 40.0);
    let mut out = String::new();
    header(
        &mut out,
        h,
        &format!(
            "{}the predictive 90 % band (grey; red: median) of {} draws{}",
            if bands.iter().any(|b| !b.observed.0.is_empty()) {
                "target (dots) and "
            } else {
                ""
            },
            draws.0 - draws.1,
            if draws.1 > 0 {
                format!(", {} failed", draws.1)
            } else {
                String::new()
            }
        ),
    );
    for (k, b) in bands.iter().enumerate() {
        let p = Panel {
            x: LEFT,
            y: 50.0 + k as f64 * (ph + 40.0),
            w: W - LEFT - RIGHT,
            h: ph,
        };
        let (bt, bv) = b.band;
        let xa = Axis::of(b.observed.0.iter().chain(bt).copied());
        let ya = Axis::of(
            b.observed
                .1
                .iter()
                .copied()
                .chain(bv.iter().flat_map(|q| [q[0], q[2]])),
        );
        axes(
            &mut out,
            p,
            &xa,
            &ya,
            &format!("{} ({})", b.column, b.unit),
            Some(if k + 1 == bands.len() { "t (s)" } else { "" }),
        );
        let f = Frame {
            p,
            xa: &xa,
            ya: &ya,
        };
        let mut d = String::new();
        // The band as one polygon: the 5 % edge forward, the 95 % edge back.
        for (t, q) in bt.iter().zip(bv) {
            let _ = write!(
                d,
                "{:.1},{:.1} ",
                map(*t, &xa, p.x, p.x + p.w),
                map(q[0], &ya, p.y + p.h, p.y)
            );
        }
        for (t, q) in bt.iter().zip(bv).rev() {
            let _ = write!(
                d,
                "{:.1},{:.1} ",
                map(*t, &xa, p.x, p.x + p.w),
                map(q[2], &ya, p.y + p.h, p.y)
            );
        }
        let _ = writeln!(
            out,
            r##"<polygon class="band" points="{d}" fill="#bbb" fill-opacity="0.6" stroke="none"/>"##
        );
        let median: Vec<f64> = bv.iter().map(|q| q[1]).collect();
        polyline(&mut out, &f, bt, &median, "#d62728", false);
        dots(&mut out, &f, b.observed.0, &b.observed.1, "#222");
    }
    out.push_str("</svg>\n");
    out
}

/// One neuron type's bursts in the inferred raster.
pub struct BurstRow<'a> {
    /// The neuron type.
    pub neuron: &'a str,
    /// Each draw's burst: onset and duty, fractions of the period.
    pub bursts: Vec<(f64, f64)>,
    /// The base pattern's burst (the truth of a synthetic target).
    pub base: (f64, f64),
}

/// The inferred motor raster: one cycle (phase 0 to 1), a row per neuron
/// type, in it one line per draw (draw k at the same height in every row,
/// so that a draw's bursts read across the rows), the base pattern's burst
/// outlined in red. Bursts that run past the cycle's end wrap to its start.
pub fn inferred_raster(rows: &[BurstRow], periods: (f64, f64)) -> String {
    let draws = rows.iter().map(|r| r.bursts.len()).max().unwrap_or(0);
    let rh = (draws as f64 * 1.5).clamp(30.0, 90.0);
    let h = 80.0 + rows.len() as f64 * (rh + 12.0);
    let mut out = String::new();
    let period = if (periods.1 - periods.0).abs() < 1e-9 {
        format!("period {} s", fmt_tick(periods.0))
    } else {
        format!(
            "periods {} to {} s",
            fmt_tick(periods.0),
            fmt_tick(periods.1)
        )
    };
    header(
        &mut out,
        h,
        &format!(
            "inferred motor pattern: one cycle, a line per draw ({draws} draws; {period}); red: the base pattern"
        ),
    );
    let x0 = LEFT;
    let x1 = W - RIGHT;
    let x = |phase: f64| x0 + phase * (x1 - x0);
    for (r, row) in rows.iter().enumerate() {
        let y0 = 50.0 + r as f64 * (rh + 12.0);
        let _ = writeln!(
            out,
            r##"<rect x="{x0}" y="{y0:.1}" width="{:.1}" height="{rh:.1}" fill="#f7f7f7" stroke="#444"/>"##,
            x1 - x0
        );
        let _ = writeln!(
            out,
            r#"<text x="{:.1}" y="{:.1}" font-size="11" text-anchor="end">{}</text>"#,
            x0 - 6.0,
            y0 + rh / 2.0 + 4.0,
            escape(row.neuron)
        );
        let dy = rh / draws.max(1) as f64;
        for (k, &(onset, duty)) in row.bursts.iter().enumerate() {
            let y = y0 + (k as f64 + 0.5) * dy;
            for (a, b) in wrapped(onset, duty) {
                let _ = writeln!(
                    out,
                    r##"<line class="burst" x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#1f77b4" stroke-width="{:.2}"/>"##,
                    x(a),
                    x(b),
                    (dy * 0.8).max(0.5)
                );
            }
        }
        for (a, b) in wrapped(row.base.0, row.base.1) {
            let _ = writeln!(
                out,
                r##"<rect class="base" x="{:.1}" y="{y0:.1}" width="{:.1}" height="{rh:.1}" fill="none" stroke="#d62728" stroke-width="1.2"/>"##,
                x(a),
                x(b) - x(a)
            );
        }
    }
    let yb = 50.0 + rows.len() as f64 * (rh + 12.0);
    for t in [0.0, 0.25, 0.5, 0.75, 1.0] {
        let _ = writeln!(
            out,
            r#"<text x="{:.1}" y="{:.1}" font-size="10" text-anchor="middle">{t}</text>"#,
            x(t),
            yb + 4.0
        );
    }
    let _ = writeln!(
        out,
        r#"<text x="{:.1}" y="{:.1}" font-size="11" text-anchor="middle">phase (fraction of the period; 0: the cycle's start)</text>"#,
        (x0 + x1) / 2.0,
        yb + 20.0
    );
    out.push_str("</svg>\n");
    out
}

/// A burst from `onset` for `duty` of the cycle as intervals of [0, 1].
fn wrapped(onset: f64, duty: f64) -> Vec<(f64, f64)> {
    let a = onset.rem_euclid(1.0);
    let b = a + duty.clamp(0.0, 1.0);
    if b <= 1.0 {
        vec![(a, b)]
    } else {
        vec![(a, 1.0), (0.0, b - 1.0)]
    }
}
