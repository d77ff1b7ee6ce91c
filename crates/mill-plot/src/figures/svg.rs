//! The SVG toolkit of the figures: panels, axes with ticks, polylines,
//! dots, legends that wrap, stacked panels, heat maps, written as text.

use super::*;

pub(super) const COLORS: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf",
];

pub(super) const W: f64 = 900.0;

pub(super) const LEFT: f64 = 70.0;

pub(super) const RIGHT: f64 = 170.0;

/// A rectangle on the page.
#[derive(Clone, Copy)]
pub(super) struct Panel {
    pub(super) x: f64,
    pub(super) y: f64,
    pub(super) w: f64,
    pub(super) h: f64,
}

/// Axis range with "nice" ticks.
#[derive(Clone, Copy)]
pub(super) struct Axis {
    pub(super) lo: f64,
    pub(super) hi: f64,
}

impl Axis {
    /// Two axes widened to the same span about their middles, so that a
    /// square panel draws millimetres equally on both (true shapes).
    pub(super) fn equal(a: Self, b: Self) -> (Self, Self) {
        let span = (a.hi - a.lo).max(b.hi - b.lo);
        let about = |x: Self| {
            let mid = 0.5 * (x.lo + x.hi);
            Self {
                lo: mid - 0.5 * span,
                hi: mid + 0.5 * span,
            }
        };
        (about(a), about(b))
    }

    pub(super) fn of(values: impl Iterator<Item = f64>) -> Self {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in values.filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        if !lo.is_finite() {
            return Self { lo: 0.0, hi: 1.0 };
        }
        if hi - lo < 1e-9 {
            let pad = (lo.abs() * 0.1).max(0.05);
            return Self {
                lo: lo - pad,
                hi: hi + pad,
            };
        }
        let pad = 0.05 * (hi - lo);
        Self {
            lo: lo - pad,
            hi: hi + pad,
        }
    }

    pub(super) fn ticks(&self) -> Vec<f64> {
        let span = self.hi - self.lo;
        let raw = span / 5.0;
        let mag = 10f64.powf(raw.log10().floor());
        let step = [1.0, 2.0, 5.0, 10.0]
            .iter()
            .map(|m| m * mag)
            .find(|s| *s >= raw)
            .unwrap_or(10.0 * mag);
        let mut t = (self.lo / step).ceil() * step;
        let mut out = Vec::new();
        while t <= self.hi + 1e-12 * span {
            out.push(if t.abs() < 1e-12 * span { 0.0 } else { t });
            t += step;
        }
        out
    }
}

pub(super) fn fmt_tick(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

pub(super) fn map(v: f64, a: &Axis, lo: f64, hi: f64) -> f64 {
    lo + (v - a.lo) / (a.hi - a.lo) * (hi - lo)
}

pub(super) fn header(out: &mut String, h: f64, title: &str) {
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{h}" viewBox="0 0 {W} {h}" font-family="sans-serif" font-size="11"><rect width="100%" height="100%" fill="white"/><text x="{LEFT}" y="20" font-size="14">{}</text>"#,
        escape(title)
    );
}

pub(super) fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Axes, ticks and labels of a panel; `x_labels` prints the x tick labels.
pub(super) fn axes(
    out: &mut String,
    p: Panel,
    xa: &Axis,
    ya: &Axis,
    ylabel: &str,
    xlabel: Option<&str>,
) {
    let _ = writeln!(
        out,
        r##"<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#444"/>"##,
        p.x, p.y, p.w, p.h
    );
    for t in ya.ticks() {
        let y = map(t, ya, p.y + p.h, p.y);
        let _ = writeln!(
            out,
            r##"<line x1="{}" y1="{y:.1}" x2="{}" y2="{y:.1}" stroke="#ddd"/><text x="{}" y="{:.1}" text-anchor="end">{}</text>"##,
            p.x,
            p.x + p.w,
            p.x - 4.0,
            y + 4.0,
            fmt_tick(t)
        );
    }
    for t in xa.ticks() {
        let x = map(t, xa, p.x, p.x + p.w);
        let _ = writeln!(
            out,
            r##"<line x1="{x:.1}" y1="{}" x2="{x:.1}" y2="{}" stroke="#eee"/>"##,
            p.y,
            p.y + p.h
        );
        if xlabel.is_some() {
            let _ = writeln!(
                out,
                r#"<text x="{x:.1}" y="{}" text-anchor="middle">{}</text>"#,
                p.y + p.h + 14.0,
                fmt_tick(t)
            );
        }
    }
    let _ = writeln!(
        out,
        r#"<text transform="translate({},{}) rotate(-90)" text-anchor="middle">{}</text>"#,
        p.x - 48.0,
        p.y + p.h / 2.0,
        escape(ylabel)
    );
    if let Some(l) = xlabel {
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
            p.x + p.w / 2.0,
            p.y + p.h + 30.0,
            escape(l)
        );
    }
}

/// A dashed vertical line across panel `p` at page position `x`.
pub(super) fn vline(out: &mut String, p: Panel, x: f64, stroke: &str, dash: &str) {
    let _ = writeln!(
        out,
        r#"<line x1="{x:.1}" y1="{}" x2="{x:.1}" y2="{}" stroke="{stroke}" stroke-dasharray="{dash}"/>"#,
        p.y,
        p.y + p.h
    );
}

/// A panel with its axes.
pub(super) struct Frame<'a> {
    pub(super) p: Panel,
    pub(super) xa: &'a Axis,
    pub(super) ya: &'a Axis,
}

pub(super) fn polyline(
    out: &mut String,
    f: &Frame,
    xs: &[f64],
    ys: &[f64],
    color: &str,
    dash: bool,
) {
    let mut d = String::new();
    for (x, y) in xs.iter().zip(ys) {
        if x.is_finite() && y.is_finite() {
            let _ = write!(
                d,
                "{:.1},{:.1} ",
                map(*x, f.xa, f.p.x, f.p.x + f.p.w),
                map(*y, f.ya, f.p.y + f.p.h, f.p.y)
            );
        }
    }
    let dash = if dash {
        r#" stroke-dasharray="5 3""#
    } else {
        ""
    };
    let _ = writeln!(
        out,
        r#"<polyline points="{d}" fill="none" stroke="{color}" stroke-width="1.3"{dash}/>"#
    );
}

/// The most characters of a legend line in the right margin: its width
/// less the line sample, at about 6.2 px a character of the 11 px font.
pub(super) const LEGEND_CHARS: usize = ((RIGHT - 32.0) / 6.2) as usize;

/// `label` broken into lines of at most `width` characters, at spaces (a
/// word longer than that stands alone).
pub(super) fn wrap(label: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for word in label.split(' ') {
        match lines.last_mut() {
            Some(l) if l.chars().count() + 1 + word.chars().count() <= width => {
                l.push(' ');
                l.push_str(word);
            }
            _ => lines.push(word.to_owned()),
        }
    }
    lines
}

/// The legend in the right margin of panel `p`: a line sample and its label
/// per item, labels wrapped so that none runs past the page.
pub(super) fn legend(out: &mut String, p: Panel, items: &[(String, &str, bool)]) {
    let mut y = p.y + 10.0;
    for (label, color, dash) in items {
        let x = p.x + p.w + 10.0;
        let dash = if *dash {
            r#" stroke-dasharray="5 3""#
        } else {
            ""
        };
        let lines = wrap(label, LEGEND_CHARS);
        let text: String = lines
            .iter()
            .enumerate()
            .map(|(k, l)| {
                format!(
                    r#"<tspan x="{}" dy="{}">{}</tspan>"#,
                    x + 22.0,
                    if k == 0 { 0.0 } else { 13.0 },
                    escape(l)
                )
            })
            .collect();
        let _ = writeln!(
            out,
            r#"<line x1="{x}" y1="{y}" x2="{}" y2="{y}" stroke="{color}" stroke-width="2"{dash}/><text x="{}" y="{}">{text}</text>"#,
            x + 18.0,
            x + 22.0,
            y + 4.0,
        );
        y += 14.0 + 13.0 * (lines.len() - 1) as f64;
    }
}

/// Full-width panels stacked from the top of the page, 20 px apart.
pub(super) fn stacked<const K: usize>(heights: [f64; K]) -> [Panel; K] {
    let mut y = 40.0;
    heights.map(|h| {
        let p = Panel {
            x: LEFT,
            y,
            w: W - LEFT - RIGHT,
            h,
        };
        y += h + 20.0;
        p
    })
}

/// The two lower panels of [`figure5`] and [`network_figure`]: the cusp
/// displacements from rest and the seven activations against time.
/// The framed raster panel with one 16-px row per label, labelled on the
/// left; the top of each row, for the caller to draw into.
pub(super) fn labelled_rows(out: &mut String, raster: Panel, labels: &[&str]) -> Vec<f64> {
    let _ = writeln!(
        out,
        r##"<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#444"/>"##,
        raster.x, raster.y, raster.w, raster.h
    );
    (0..labels.len())
        .map(|row| {
            let y0 = raster.y + 16.0 * row as f64;
            let _ = writeln!(
                out,
                r#"<text x="{}" y="{}" text-anchor="end">{}</text>"#,
                raster.x - 4.0,
                y0 + 12.0,
                labels[row]
            );
            y0
        })
        .collect()
}

pub(super) fn dots(out: &mut String, f: &Frame, xs: &[f64], ys: &[f64], color: &str) {
    for (x, y) in xs.iter().zip(ys) {
        if !(x.is_finite() && y.is_finite()) {
            continue;
        }
        let _ = writeln!(
            out,
            r#"<circle class="point" cx="{:.1}" cy="{:.1}" r="2.5" fill="{color}" fill-opacity="0.7"/>"#,
            map(*x, f.xa, f.p.x, f.p.x + f.p.w),
            map(*y, f.ya, f.p.y + f.p.h, f.p.y),
        );
    }
}

/// A colour from white (0) to dark blue (1).
pub(super) fn shade(u: f64) -> String {
    let u = u.clamp(0.0, 1.0);
    let c = |a: f64, b: f64| (a + (b - a) * u).round() as u8;
    format!(
        "#{:02x}{:02x}{:02x}",
        c(247.0, 8.0),
        c(251.0, 48.0),
        c(255.0, 107.0)
    )
}

/// A two-parameter grid as a heat map, the value written in each cell.
pub(super) fn heat_map(
    out: &mut String,
    title: &str,
    paths: &[&str],
    points: &[(Vec<f64>, f64)],
    metric: &str,
) {
    let uniq = |k: usize| {
        let mut v: Vec<f64> = points.iter().map(|p| p.0[k]).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let (xs, ys) = (uniq(0), uniq(1));
    let [p] = stacked([360.0]);
    header(out, p.y + p.h + 60.0, title);
    let (lo, hi) = points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
    let (cw, ch) = (p.w / xs.len().max(1) as f64, p.h / ys.len().max(1) as f64);
    for (x, y, v) in points.iter().map(|q| (q.0[0], q.0[1], q.1)) {
        let (Some(i), Some(j)) = (
            xs.iter().position(|a| *a == x),
            ys.iter().position(|a| *a == y),
        ) else {
            continue;
        };
        let u = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
        let (x0, y0) = (p.x + i as f64 * cw, p.y + p.h - (j as f64 + 1.0) * ch);
        let _ = writeln!(
            out,
            r#"<rect class="cell" x="{x0:.1}" y="{y0:.1}" width="{cw:.1}" height="{ch:.1}" fill="{}"/><text x="{:.1}" y="{:.1}" text-anchor="middle" fill="{}">{}</text>"#,
            shade(u),
            x0 + cw / 2.0,
            y0 + ch / 2.0 + 4.0,
            if u > 0.55 { "white" } else { "black" },
            fmt_tick(v)
        );
    }
    let _ = writeln!(
        out,
        r##"<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#444"/>"##,
        p.x, p.y, p.w, p.h
    );
    for (i, x) in xs.iter().enumerate() {
        let _ = writeln!(
            out,
            r#"<text x="{:.1}" y="{}" text-anchor="middle">{}</text>"#,
            p.x + (i as f64 + 0.5) * cw,
            p.y + p.h + 14.0,
            fmt_tick(*x)
        );
    }
    for (j, y) in ys.iter().enumerate() {
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{:.1}" text-anchor="end">{}</text>"#,
            p.x - 4.0,
            p.y + p.h - (j as f64 + 0.5) * ch + 4.0,
            fmt_tick(*y)
        );
    }
    let _ = writeln!(
        out,
        r#"<text x="{}" y="{}" text-anchor="middle">{}</text><text transform="translate({},{}) rotate(-90)" text-anchor="middle">{}</text><text x="{}" y="{}">{}: {} (white) to {} (dark)</text>"#,
        p.x + p.w / 2.0,
        p.y + p.h + 32.0,
        escape(paths[0]),
        p.x - 48.0,
        p.y + p.h / 2.0,
        escape(paths[1]),
        p.x + p.w + 8.0,
        p.y + 12.0,
        escape(metric),
        fmt_tick(lo),
        fmt_tick(hi)
    );
}

/// One panel of [`protocol_figure`]: series of (label, x, y), drawn as lines
/// with dots.
pub(super) struct SeriesPanel {
    pub(super) title: String,
    pub(super) xlabel: &'static str,
    pub(super) ylabel: &'static str,
    pub(super) series: Vec<(String, Vec<f64>, Vec<f64>)>,
}

/// Panels of line-and-dot series stacked on one page.
pub(super) fn series_panels(title: &str, panels: &[SeriesPanel]) -> String {
    let ph = 170.0;
    let h = 50.0 + panels.len() as f64 * (ph + 70.0);
    let mut out = String::new();
    header(&mut out, h, title);
    for (k, sp) in panels.iter().enumerate() {
        let p = Panel {
            x: LEFT,
            y: 50.0 + k as f64 * (ph + 70.0),
            w: W - LEFT - RIGHT,
            h: ph,
        };
        let xa = Axis::of(sp.series.iter().flat_map(|s| s.1.iter().copied()));
        let ya = Axis::of(
            sp.series
                .iter()
                .flat_map(|s| s.2.iter().copied())
                .chain([0.0]),
        );
        axes(&mut out, p, &xa, &ya, sp.ylabel, Some(sp.xlabel));
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{}" font-size="12">{}</text>"#,
            p.x,
            p.y - 6.0,
            escape(&sp.title)
        );
        let frame = Frame {
            p,
            xa: &xa,
            ya: &ya,
        };
        let mut items = Vec::new();
        let mut i = 0;
        for (label, xs, ys) in sp.series.iter().take(12) {
            // An interval's bounds: grey and dashed, beside the series they bound.
            let band = label.starts_with("95 %");
            let (color, dash) = if band {
                ("#888", true)
            } else {
                i += 1;
                (COLORS[(i - 1) % COLORS.len()], i > COLORS.len())
            };
            polyline(&mut out, &frame, xs, ys, color, dash);
            if xs.len() <= 60 {
                dots(&mut out, &frame, xs, ys, color);
            }
            items.push((label.clone(), color, dash));
        }
        legend(&mut out, p, &items);
    }
    out.push_str("</svg>\n");
    out
}
