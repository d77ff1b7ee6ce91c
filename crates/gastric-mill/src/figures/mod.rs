//! SVG figures, written as text (no plotting dependency):
//! * [`figure5`]: the motor pattern as a raster with, aligned below it, the
//!   cusp coordinates and the muscle activations (the seed's Figure 5);
//! * [`cusp_paths`]: cusp paths in the plane (medial: side view y-z; lateral:
//!   dorsal view x-y);
//! * [`compare`]: two or more runs overlaid, with their motor patterns;
//! * [`cycles`]: the chewing metrics per cycle, drawn;
//! * [`sweep_plot`]: a sweep's metric against its swept values.

use crate::model::{MUSCLES, NEURONS};
use crate::simulate::Trace;
use activation::SpikeTable;
use std::fmt::Write;

mod robustness;

pub use robustness::{class_shares, robustness_effect, robustness_uncertainty};

const COLORS: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf",
];
const W: f64 = 900.0;
const LEFT: f64 = 70.0;
const RIGHT: f64 = 170.0;

/// A rectangle on the page.
#[derive(Clone, Copy)]
struct Panel {
    x: f64,
    y: f64,
    w: f64,
    h: f64,
}

/// Axis range with "nice" ticks.
#[derive(Clone, Copy)]
struct Axis {
    lo: f64,
    hi: f64,
}

impl Axis {
    /// Two axes widened to the same span about their middles, so that a
    /// square panel draws millimetres equally on both (true shapes).
    fn equal(a: Self, b: Self) -> (Self, Self) {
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

    fn of(values: impl Iterator<Item = f64>) -> Self {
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

    fn ticks(&self) -> Vec<f64> {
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

fn fmt_tick(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

fn map(v: f64, a: &Axis, lo: f64, hi: f64) -> f64 {
    lo + (v - a.lo) / (a.hi - a.lo) * (hi - lo)
}

fn header(out: &mut String, h: f64, title: &str) {
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{h}" viewBox="0 0 {W} {h}" font-family="sans-serif" font-size="11"><rect width="100%" height="100%" fill="white"/><text x="{LEFT}" y="20" font-size="14">{}</text>"#,
        escape(title)
    );
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Axes, ticks and labels of a panel; `x_labels` prints the x tick labels.
fn axes(out: &mut String, p: Panel, xa: &Axis, ya: &Axis, ylabel: &str, xlabel: Option<&str>) {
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
fn vline(out: &mut String, p: Panel, x: f64, stroke: &str, dash: &str) {
    let _ = writeln!(
        out,
        r#"<line x1="{x:.1}" y1="{}" x2="{x:.1}" y2="{}" stroke="{stroke}" stroke-dasharray="{dash}"/>"#,
        p.y,
        p.y + p.h
    );
}

/// A panel with its axes.
struct Frame<'a> {
    p: Panel,
    xa: &'a Axis,
    ya: &'a Axis,
}

fn polyline(out: &mut String, f: &Frame, xs: &[f64], ys: &[f64], color: &str, dash: bool) {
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
const LEGEND_CHARS: usize = ((RIGHT - 32.0) / 6.2) as usize;

/// `label` broken into lines of at most `width` characters, at spaces (a
/// word longer than that stands alone).
fn wrap(label: &str, width: usize) -> Vec<String> {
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
fn legend(out: &mut String, p: Panel, items: &[(String, &str, bool)]) {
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
fn stacked<const K: usize>(heights: [f64; K]) -> [Panel; K] {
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
fn labelled_rows(out: &mut String, raster: Panel, labels: &[&str]) -> Vec<f64> {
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

fn cusp_and_activation_panels(out: &mut String, xa: &Axis, cusp: Panel, act: Panel, trace: &Trace) {
    // Cusp coordinates relative to their values at t = 0 (rest).
    let rel = |v: &[f64]| -> Vec<f64> {
        v.iter()
            .map(|x| x - v.first().copied().unwrap_or(0.0))
            .collect()
    };
    let series = [
        ("medial y (back +)", rel(&trace.medial_y), COLORS[0]),
        ("medial z (up +)", rel(&trace.medial_z), COLORS[1]),
        ("lateral x (out +)", rel(&trace.lateral_x), COLORS[2]),
    ];
    let ya = Axis::of(series.iter().flat_map(|s| s.1.iter().copied()));
    axes(out, cusp, xa, &ya, "cusp displacement (mm)", None);
    for (_, ys, c) in &series {
        polyline(
            out,
            &Frame {
                p: cusp,
                xa,
                ya: &ya,
            },
            &trace.t,
            ys,
            c,
            false,
        );
    }
    legend(
        out,
        cusp,
        &series
            .iter()
            .map(|s| (s.0.to_owned(), s.2, false))
            .collect::<Vec<_>>(),
    );
    activation_panel(out, xa, act, trace);
}

/// Muscles whose activations are identical (the same drive and the same
/// activation parameters: GM drives gm1, gm2, gm3a and gm3c alike) as one
/// group each, in muscle order: the indices of each group.
pub fn activation_groups(trace: &Trace) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for i in 0..MUSCLES.len() {
        match groups
            .iter_mut()
            .find(|g| trace.activation[g[0]] == trace.activation[i])
        {
            Some(g) => g.push(i),
            None => groups.push(vec![i]),
        }
    }
    groups
}

/// The activations against time, one line per group of identical ones,
/// with the meaning of a = 1 on the axis.
fn activation_panel(out: &mut String, xa: &Axis, act: Panel, trace: &Trace) {
    let aa = Axis::of(
        trace
            .activation
            .iter()
            .flat_map(|v| v.iter().copied())
            .chain([0.0]),
    );
    axes(
        out,
        act,
        xa,
        &aa,
        "activation a (1: steady firing at f_ref)",
        Some("time (s)"),
    );
    let groups = activation_groups(trace);
    let mut items = Vec::new();
    for (k, g) in groups.iter().enumerate() {
        polyline(
            out,
            &Frame {
                p: act,
                xa,
                ya: &aa,
            },
            &trace.t,
            &trace.activation[g[0]],
            COLORS[k % COLORS.len()],
            false,
        );
        let names: Vec<&str> = g.iter().map(|&i| MUSCLES[i]).collect();
        let label = match trace.drivers[g[0]] {
            Some(d) if g.iter().all(|&i| trace.drivers[i] == Some(d)) => {
                format!("{d}: {}", names.join(", "))
            }
            _ => names.join(", "),
        };
        items.push((label, COLORS[k % COLORS.len()], false));
    }
    legend(out, act, &items);
}

/// The seed's Figure 5 for one run: raster of the motor neurons, cusp
/// coordinates and muscle activations, on one time axis.
pub fn figure5(name: &str, table: &SpikeTable, trace: &Trace) -> String {
    let t_end = trace.t.last().copied().unwrap_or(1.0);
    let xa = Axis {
        lo: 0.0,
        hi: t_end.max(1e-9),
    };
    let neurons: Vec<&str> = NEURONS
        .iter()
        .copied()
        .filter(|n| table.cells(n).is_some())
        .collect();
    let [raster, cusp, act] = stacked([16.0 * neurons.len().max(1) as f64, 200.0, 160.0]);
    let h = act.y + act.h + 50.0;
    let mut out = String::new();
    header(
        &mut out,
        h,
        &format!(
            "{name}: motor pattern, predicted cusp motion and muscle activation (cf. the seed's Figure 5)"
        ),
    );
    for (n, y0) in neurons
        .iter()
        .zip(labelled_rows(&mut out, raster, &neurons))
    {
        if let Some(cells) = table.cells(n) {
            let count = cells.len().max(1) as f64;
            let mut d = String::new();
            for (c, train) in cells.values().enumerate() {
                let (a, b) = (
                    y0 + 2.0 + 12.0 * c as f64 / count,
                    y0 + 2.0 + 12.0 * (c as f64 + 1.0) / count,
                );
                for &t in train.times().iter().filter(|t| **t <= t_end) {
                    let x = map(t, &xa, raster.x, raster.x + raster.w);
                    let _ = write!(d, "M{x:.1} {a:.1}V{b:.1}");
                }
            }
            let _ = writeln!(out, r#"<path d="{d}" stroke="black" stroke-width="0.6"/>"#);
        }
    }
    cusp_and_activation_panels(&mut out, &xa, cusp, act, trace);
    out.push_str("</svg>\n");
    out
}

/// Cusp paths in the plane for one or more runs: the medial cusp in the side
/// view (y-z), the left lateral cusp in the dorsal view (x-y).
pub fn cusp_paths(runs: &[(&str, &Trace)]) -> String {
    let pw = (W - 2.0 * LEFT - RIGHT) / 2.0;
    let a = Panel {
        x: LEFT,
        y: 50.0,
        w: pw,
        h: pw,
    };
    let b = Panel {
        x: 2.0 * LEFT + pw,
        y: 50.0,
        w: pw,
        h: pw,
    };
    let h = a.y + a.h + 50.0;
    let mut out = String::new();
    header(
        &mut out,
        h,
        "cusp paths: medial cusp, side view (left); left lateral cusp, dorsal view (right); both axes to scale",
    );
    // Square panels with equal spans: the paths' true shapes, to scale.
    let (my, mz) = Axis::equal(
        Axis::of(runs.iter().flat_map(|r| r.1.medial_y.iter().copied())),
        Axis::of(runs.iter().flat_map(|r| r.1.medial_z.iter().copied())),
    );
    let (lx, ly) = Axis::equal(
        Axis::of(runs.iter().flat_map(|r| r.1.lateral_x.iter().copied())),
        Axis::of(runs.iter().flat_map(|r| r.1.lateral_y.iter().copied())),
    );
    axes(
        &mut out,
        a,
        &my,
        &mz,
        "medial z (mm, up +)",
        Some("medial y (mm, back +)"),
    );
    axes(
        &mut out,
        b,
        &lx,
        &ly,
        "lateral y (mm, back +)",
        Some("lateral x (mm, out +)"),
    );
    let mut items = Vec::new();
    for (i, (name, tr)) in runs.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        polyline(
            &mut out,
            &Frame {
                p: a,
                xa: &my,
                ya: &mz,
            },
            &tr.medial_y,
            &tr.medial_z,
            c,
            false,
        );
        polyline(
            &mut out,
            &Frame {
                p: b,
                xa: &lx,
                ya: &ly,
            },
            &tr.lateral_x,
            &tr.lateral_y,
            c,
            false,
        );
        items.push((name.to_string(), c, false));
    }
    legend(&mut out, b, &items);
    out.push_str("</svg>\n");
    out
}

/// Data against fit for every trace of an isometric fit, one small panel each
/// (data grey, fit plus the trace's fitted baseline red).
pub fn fit_traces(
    traces: &[crate::fit::Trace],
    fits: &[Vec<f64>],
    baselines: &[[f64; 2]],
) -> String {
    // As many columns as traces, up to four: the panels fill the width.
    let cols = traces.len().clamp(1, 4);
    let rows = traces.len().div_ceil(cols).max(1);
    let gap = 60.0;
    let (pw, ph) = ((W - LEFT - 20.0) / cols as f64 - gap, 120.0);
    let h = 60.0 + rows as f64 * (ph + 56.0);
    let mut out = String::new();
    header(
        &mut out,
        h,
        "isometric fit: data (grey) and model + baseline (red), tension (mN) against time (s)",
    );
    for (i, tr) in traces.iter().enumerate() {
        let (c, r) = (i % cols, i / cols);
        let p = Panel {
            x: LEFT + c as f64 * (pw + gap),
            y: 50.0 + r as f64 * (ph + 56.0),
            w: pw,
            h: ph,
        };
        let t: Vec<f64> = tr.times().collect();
        let b = baselines.get(i).copied().unwrap_or([0.0, 0.0]);
        let model: Vec<f64> = fits.get(i).map_or(vec![], |f| {
            f.iter().zip(&t).map(|(m, t)| m + b[0] + b[1] * t).collect()
        });
        let xa = Axis {
            lo: 0.0,
            hi: t.last().copied().unwrap_or(1.0),
        };
        let ya = Axis::of(tr.tension.iter().chain(model.iter()).copied());
        axes(&mut out, p, &xa, &ya, "", Some(""));
        let frame = Frame {
            p,
            xa: &xa,
            ya: &ya,
        };
        polyline(&mut out, &frame, &t, &tr.tension, "#999", false);
        polyline(&mut out, &frame, &t, &model, "#d62728", false);
        let name = std::path::Path::new(&tr.file)
            .file_name()
            .map_or(tr.file.clone(), |n| n.to_string_lossy().into_owned());
        // Short titles (the panel may be narrow); the file name in full on hover.
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{}" font-size="10"><title>{}</title>{} mm, {} Hz</text>"#,
            p.x,
            p.y - 5.0,
            escape(&name),
            tr.muscle_length,
            tr.stimulus.frequency_hz
        );
    }
    out.push_str("</svg>\n");
    out
}

/// A horizontal bar chart of labelled values (e.g. ranked sensitivities).
pub fn bars(title: &str, items: &[(String, f64)]) -> String {
    let left = 260.0;
    let pw = W - left - 60.0;
    let bh = 18.0;
    let h = 70.0 + bh * items.len() as f64 + 30.0;
    let mut out = String::new();
    header(&mut out, h, title);
    let max = items.iter().map(|i| i.1.abs()).fold(1e-12, f64::max);
    let zero = left + pw / 2.0;
    let _ = writeln!(
        out,
        r##"<line x1="{zero}" y1="40" x2="{zero}" y2="{}" stroke="#444"/>"##,
        45.0 + bh * items.len() as f64
    );
    for (k, (label, v)) in items.iter().enumerate() {
        let y = 45.0 + bh * k as f64;
        let w = (v.abs() / max) * (pw / 2.0 - 10.0);
        let x = if *v >= 0.0 { zero } else { zero - w };
        let color = if *v >= 0.0 { COLORS[0] } else { COLORS[1] };
        let _ = writeln!(
            out,
            r#"<rect x="{x:.1}" y="{:.1}" width="{w:.1}" height="{:.1}" fill="{color}"/><text x="{}" y="{:.1}" text-anchor="end">{}</text><text x="{:.1}" y="{:.1}">{v:.3}</text>"#,
            y + 2.0,
            bh - 4.0,
            left - 6.0,
            y + 13.0,
            escape(label),
            if *v >= 0.0 {
                zero + w + 4.0
            } else {
                zero + 4.0
            },
            y + 13.0
        );
    }
    out.push_str("</svg>\n");
    out
}

/// The mill driven by the network: the network's rates (one band per type,
/// darker = faster, the power-stroke types first), the membrane potentials,
/// the cusp displacements and the activations, on one time axis.
pub fn network_figure(name: &str, net: &crate::closed_loop::NetTrace, trace: &Trace) -> String {
    let t_end = trace
        .t
        .last()
        .copied()
        .unwrap_or(1.0)
        .max(net.t.last().copied().unwrap_or(1.0));
    let xa = Axis {
        lo: 0.0,
        hi: t_end.max(1e-9),
    };
    let order = ["LG", "MG", "GM", "Int1", "DG", "AM", "LPG"];
    let [raster, vp, cusp, act] = stacked([16.0 * order.len() as f64, 140.0, 160.0, 140.0]);
    let h = act.y + act.h + 50.0;
    let mut out = String::new();
    header(
        &mut out,
        h,
        &format!("{name}: network rates (bands), membrane potentials, cusp motion and activation"),
    );
    let rmax = net
        .rates
        .iter()
        .flat_map(|v| v.iter().copied())
        .fold(1e-9, f64::max);
    for (tname, y0) in order.iter().zip(labelled_rows(&mut out, raster, &order)) {
        let Some(k) = stg_network::TYPES.iter().position(|(t, _)| t == tname) else {
            continue;
        };
        let mut d = String::new();
        for (i, (&t, &r)) in net.t.iter().zip(&net.rates[k]).enumerate() {
            if r / rmax < 0.05 || i + 1 >= net.t.len() {
                continue;
            }
            let x0 = map(t, &xa, raster.x, raster.x + raster.w);
            let x1 = map(net.t[i + 1], &xa, raster.x, raster.x + raster.w);
            let _ = write!(
                d,
                r#"<rect x="{x0:.1}" y="{:.1}" width="{:.2}" height="12" fill-opacity="{:.2}"/>"#,
                y0 + 2.0,
                (x1 - x0).max(0.3),
                (r / rmax).min(1.0)
            );
        }
        out.push_str(&d);
        out.push('\n');
    }
    let va = Axis::of(net.v.iter().flat_map(|v| v.iter().copied()));
    axes(&mut out, vp, &xa, &va, "V (model units)", None);
    let cells = stg_network::CELLS;
    let frame = Frame {
        p: vp,
        xa: &xa,
        ya: &va,
    };
    let shown = ["LG", "Int1", "DG", "GM1", "LPG1"];
    for (k, c) in shown.iter().enumerate() {
        if let Some(i) = cells.iter().position(|x| x == c) {
            polyline(&mut out, &frame, &net.t, &net.v[i], COLORS[k], false);
        }
    }
    legend(
        &mut out,
        vp,
        &shown
            .iter()
            .enumerate()
            .map(|(k, c)| (c.to_string(), COLORS[k], false))
            .collect::<Vec<_>>(),
    );
    cusp_and_activation_panels(&mut out, &xa, cusp, act, trace);
    out.push_str("</svg>\n");
    out
}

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
    pub cycles: &'a [crate::chewing::CycleMetrics],
}

/// Points of the phase-aligned panels.
const PHASE_POINTS: usize = 61;

/// A run's steady cycles of `y` (over the trace's `t`) against the cycle's
/// phase: the phases, the mean and the least and largest value at each.
fn phase_aligned(
    t: &[f64],
    y: &[f64],
    cycles: &[crate::chewing::CycleMetrics],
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
fn displacement(v: &[f64]) -> Vec<f64> {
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

/// Shades, over the whole height of panel `p`, every run of trace intervals
/// whose two ends have a lateral gap at or below `th` (closed, the
/// analysis's rule at the trace's resolution).
fn shade_closed(
    out: &mut String,
    f: &Frame,
    t: &[f64],
    gap: &[f64],
    th: f64,
    color: &str,
    opacity: f64,
) {
    let closed = |k: usize| gap[k] <= th && gap.get(k + 1).is_some_and(|g| *g <= th);
    let mut k = 0;
    while k + 1 < gap.len() {
        if !closed(k) {
            k += 1;
            continue;
        }
        let start = k;
        while k + 1 < gap.len() && closed(k) {
            k += 1;
        }
        let p = f.p;
        let x0 = map(t[start], f.xa, p.x, p.x + p.w);
        let x1 = map(t[k], f.xa, p.x, p.x + p.w);
        let _ = writeln!(
            out,
            r#"<rect class="closed" x="{x0:.1}" y="{}" width="{:.1}" height="{}" fill="{color}" fill-opacity="{opacity}"/>"#,
            p.y,
            (x1 - x0).max(0.5),
            p.h
        );
    }
}

/// The chewing metric per cycle, drawn: the lateral gap with the intervals
/// counted as closed shaded and the cycles' bounds and classes; the medial
/// cusp's forward position with the forward movement counted while closed
/// drawn thick; per cycle, the forward excursion and the forward movement
/// while closed as bars. From the figure trace (decimated to at most
/// [`crate::simulate::TRACE_POINTS`] points); the numbers printed are the
/// analysis's own, at every output row.
pub fn cycles(
    name: &str,
    trace: &Trace,
    cycles: &[crate::chewing::CycleMetrics],
    analysis: &crate::chewing::AnalysisParams,
) -> String {
    let t_end = trace.t.last().copied().unwrap_or(1.0).max(1e-9);
    let xa = Axis { lo: 0.0, hi: t_end };
    let [gp, fp, mut bp] = stacked([170.0, 150.0, 150.0]);
    // Room for the time axis labels of the middle panel.
    bp.y += 25.0;
    let h = bp.y + bp.h + 50.0;
    let mut out = String::new();
    header(
        &mut out,
        h,
        &format!(
            "{name}: per cycle, the lateral teeth closed (shaded) and the medial tooth's forward movement while closed (red)"
        ),
    );
    let gap: Vec<f64> = trace.lateral_x.iter().map(|x| 2.0 * x).collect();
    let rest = gap.first().copied().unwrap_or(0.0);
    let th = rest - analysis.closed_gap_change;
    let closed = |k: usize| gap[k] <= th && gap.get(k + 1).is_some_and(|g| *g <= th);
    let ga = Axis::of(gap.iter().copied().chain([th, rest]));
    axes(&mut out, gp, &xa, &ga, "lateral gap (mm)", None);
    let gframe = Frame {
        p: gp,
        xa: &xa,
        ya: &ga,
    };
    shade_closed(&mut out, &gframe, &trace.t, &gap, th, "#2ca02c", 0.18);
    polyline(&mut out, &gframe, &trace.t, &gap, COLORS[2], false);
    polyline(&mut out, &gframe, &[0.0, t_end], &[th, th], "#444", true);
    legend(
        &mut out,
        gp,
        &[
            ("lateral gap".into(), COLORS[2], false),
            (format!("closed below {} mm", fmt_tick(th)), "#444", true),
        ],
    );
    // Cycle bounds and classes, on both time panels.
    for (i, c) in cycles.iter().enumerate() {
        for p in [gp, fp] {
            for t in [c.start, c.end] {
                vline(&mut out, p, map(t, &xa, p.x, p.x + p.w), "#888", "2 2");
            }
        }
        let xm = map(0.5 * (c.start + c.end), &xa, gp.x, gp.x + gp.w);
        let label = if i == 0 && cycles.len() >= 2 {
            "(first: not averaged)".to_owned()
        } else {
            c.class.name().to_owned()
        };
        let _ = writeln!(
            out,
            r#"<text class="cycle-class" x="{xm:.1}" y="{}" text-anchor="middle" font-size="10">{}</text>"#,
            gp.y + 12.0,
            escape(&label)
        );
    }
    // Forward position (forward +: -y from rest), counted steps thick red.
    let fwd: Vec<f64> = trace
        .medial_y
        .iter()
        .map(|y| -(y - trace.medial_y.first().copied().unwrap_or(0.0)))
        .collect();
    let fa = Axis::of(fwd.iter().copied());
    axes(
        &mut out,
        fp,
        &xa,
        &fa,
        "medial forward (mm, from rest)",
        Some("time (s)"),
    );
    let fframe = Frame {
        p: fp,
        xa: &xa,
        ya: &fa,
    };
    polyline(&mut out, &fframe, &trace.t, &fwd, COLORS[0], false);
    let mut d = String::new();
    for k in 0..fwd.len().saturating_sub(1) {
        if closed(k) && fwd[k + 1] > fwd[k] {
            let _ = write!(
                d,
                "M{:.1} {:.1}L{:.1} {:.1}",
                map(trace.t[k], &xa, fp.x, fp.x + fp.w),
                map(fwd[k], &fa, fp.y + fp.h, fp.y),
                map(trace.t[k + 1], &xa, fp.x, fp.x + fp.w),
                map(fwd[k + 1], &fa, fp.y + fp.h, fp.y)
            );
        }
    }
    let _ = writeln!(
        out,
        r##"<path d="{d}" fill="none" stroke="{}" stroke-width="3"/>"##,
        COLORS[1]
    );
    legend(
        &mut out,
        fp,
        &[
            ("medial forward".into(), COLORS[0], false),
            ("counted: closed".into(), COLORS[1], false),
        ],
    );
    // Bars per cycle.
    let ba = Axis::of(
        cycles
            .iter()
            .flat_map(|c| [c.forward_excursion, c.forward_while_closed])
            .chain([0.0]),
    );
    let n = cycles.len().max(1) as f64;
    let cx = Axis { lo: 0.0, hi: n };
    axes(
        &mut out,
        bp,
        &Axis { lo: 0.0, hi: 1.0 },
        &ba,
        "per cycle (mm)",
        None,
    );
    let slot = bp.w / n;
    let y_of = |v: f64| map(v, &ba, bp.y + bp.h, bp.y);
    for (i, c) in cycles.iter().enumerate() {
        let x = map(i as f64, &cx, bp.x, bp.x + bp.w);
        let bw = (slot * 0.35).min(40.0);
        for (j, (v, color)) in [
            (c.forward_excursion, "#999"),
            (c.forward_while_closed, COLORS[1]),
        ]
        .iter()
        .enumerate()
        {
            let x0 = x + slot * 0.5 - bw + j as f64 * bw;
            let _ = writeln!(
                out,
                r#"<rect x="{x0:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{color}"/>"#,
                y_of(*v),
                bw - 1.0,
                (y_of(0.0) - y_of(*v)).max(0.0)
            );
        }
        let _ = writeln!(
            out,
            r#"<text x="{:.1}" y="{}" text-anchor="middle" font-size="10">{}: {} / {} mm</text>"#,
            x + slot * 0.5,
            bp.y + bp.h + 14.0,
            i + 1,
            fmt_tick(c.forward_while_closed),
            fmt_tick(c.forward_excursion)
        );
    }
    legend(
        &mut out,
        bp,
        &[
            ("forward excursion".into(), "#999", false),
            ("forward while closed".into(), COLORS[1], false),
        ],
    );
    let _ = writeln!(
        out,
        r#"<text x="{}" y="{}" font-size="10">cycle: forward while closed / excursion; closed: the gap (linear between the integrator's steps) at or below the threshold, counted for the share of each step it is (docs/simulate.md)</text>"#,
        bp.x,
        bp.y + bp.h + 30.0
    );
    out.push_str("</svg>\n");
    out
}

/// The columns of a sweep's results a plot can show: the metrics but the
/// first (`complete`) and the last (`error`).
pub const PLOTTABLE: &[&str] = crate::sweep::METRICS
    .split_at(1)
    .1
    .split_at(crate::sweep::METRICS.len() - 2)
    .0;

/// A metric of a sweep's results (`text`, the CSV) against the swept values:
/// a line for one parameter on a grid, a heat map for two, and for Latin
/// hypercubes or more parameters one scatter panel per parameter. Runs
/// without the metric (no steady cycle, failed) are left out, and counted
/// in the title.
pub fn sweep_plot(
    spec: &crate::sweep::SweepSpec,
    text: &str,
    metric: &str,
) -> Result<String, crate::ModelError> {
    let bad = |rule: String| crate::ModelError::Invalid {
        file: "--plot".into(),
        key: "metric".into(),
        value: metric.into(),
        rule,
    };
    if !PLOTTABLE.contains(&metric) {
        return Err(bad(format!("must be one of {}", PLOTTABLE.join(", "))));
    }
    let mut lines = text.lines();
    let columns: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = columns
        .iter()
        .position(|h| *h == metric)
        .ok_or_else(|| bad("is not a column of these results".into()))?;
    let np = spec.parameters.len();
    let mut points: Vec<(Vec<f64>, f64)> = Vec::new();
    let mut missing = 0usize;
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let params: Option<Vec<f64>> = (1..=np)
            .map(|k| f.get(k).and_then(|v| v.parse().ok()))
            .collect();
        match (params, f.get(col).and_then(|v| v.parse::<f64>().ok())) {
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
    let grid = spec.design == crate::sweep::Design::Grid;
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

fn dots(out: &mut String, f: &Frame, xs: &[f64], ys: &[f64], color: &str) {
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
fn shade(u: f64) -> String {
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
fn heat_map(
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

/// A sweep's indices of one metric as horizontal bars with their 95 %
/// intervals as whiskers: for Sobol the total (dark) and first-order (light)
/// index of each parameter, for Morris mu*, for an LHS the PRCC; parameters
/// ranked as in [`crate::sweep::Analysis::table`]; at most `most` of them
/// (the most influential; the title says so when some are left out);
/// `points` names what the sweep's points are ("runs", or "samples" of a
/// robustness analysis, each a pair of runs).
pub fn indices_chart(sweep: &str, a: &crate::sweep::Analysis, most: usize, points: &str) -> String {
    let entries = a.entries();
    let (series, title): (Vec<usize>, &str) = match &a.indices {
        crate::sweep::Indices::Sobol(_) => (
            vec![1, 0],
            "Sobol indices: total (dark) and first order (light), 95 % intervals",
        ),
        crate::sweep::Indices::Morris(_) => (
            vec![0],
            "Morris mu* (mean absolute elementary effect per unit range), 95 % intervals",
        ),
        crate::sweep::Indices::Prcc(_) => (vec![0], "partial rank correlation coefficients"),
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

/// The label of the `k`-th condition of an experiment (A, B, ...), as the
/// figure and the table name them.
pub fn letter(k: usize) -> char {
    char::from(b'A' + (k % 26) as u8)
}

/// Several conditions' per-cycle forward movement while closed (mm), one
/// series per run against the cycle number; the steady cycles (all but the
/// first) are the ones the summaries average.
pub fn conditions(runs: &[(&str, &[crate::chewing::CycleMetrics])]) -> String {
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

/// One panel of [`protocol_figure`]: series of (label, x, y), drawn as lines
/// with dots.
struct SeriesPanel {
    title: String,
    xlabel: &'static str,
    ylabel: &'static str,
    series: Vec<(String, Vec<f64>, Vec<f64>)>,
}

/// Panels of line-and-dot series stacked on one page.
fn series_panels(title: &str, panels: &[SeriesPanel]) -> String {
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

/// One series per variant and distinct value of `key` (sorted), of the
/// points `point(run)` of the runs that have both.
fn curves_by(
    runs: &[crate::protocol::ProtocolRun],
    variants: &[&str],
    key: impl Fn(&crate::protocol::ProtocolRun) -> f64,
    label: impl Fn(&str, f64) -> String,
    point: impl Fn(&crate::protocol::ProtocolRun) -> (f64, f64),
) -> Vec<(String, Vec<f64>, Vec<f64>)> {
    let mut keys: Vec<f64> = runs.iter().map(&key).collect();
    keys.sort_by(f64::total_cmp);
    keys.dedup();
    let mut out = Vec::new();
    for v in variants {
        for &k in &keys {
            let (xs, ys) = runs
                .iter()
                .filter(|r| r.variant == *v && key(r) == k)
                .map(&point)
                .unzip();
            out.push((label(v, k), xs, ys));
        }
    }
    out
}

/// The figure of a neuromuscular-transform protocol (`cargo xtask
/// isometric` with a `[protocol]`): force traces, peak force per train, and
/// the protocol's summary curve (repeated trains: last over first train
/// against interval; burst grid: peak against spike number).
pub fn protocol_figure(
    name: &str,
    protocol: &crate::protocol::Protocol,
    runs: &[crate::protocol::ProtocolRun],
) -> String {
    use crate::protocol::Protocol;
    let trace = |r: &crate::protocol::ProtocolRun| {
        (
            format!("{}: {}", r.variant, r.label),
            r.samples.iter().map(|s| s.t).collect::<Vec<f64>>(),
            r.samples.iter().map(|s| s.tension).collect::<Vec<f64>>(),
        )
    };
    let variants: Vec<&str> = {
        let mut v: Vec<&str> = runs.iter().map(|r| r.variant.as_str()).collect();
        v.dedup();
        v
    };
    let mut panels = Vec::new();
    match protocol {
        Protocol::RepeatedTrains { trains: 1, .. } => {
            // A frequency series: the traces at the middle frequency, and the
            // frequency response of every variant.
            let mut freqs: Vec<f64> = runs.iter().map(|r| r.frequency_hz).collect();
            freqs.sort_by(f64::total_cmp);
            freqs.dedup();
            let mid = freqs
                .get(freqs.len().saturating_sub(1) / 2)
                .copied()
                .unwrap_or(f64::NAN);
            panels.push(SeriesPanel {
                title: format!("force at {mid} Hz"),
                xlabel: "time (s)",
                ylabel: "tension (mN)",
                series: runs
                    .iter()
                    .filter(|r| r.frequency_hz == mid)
                    .map(trace)
                    .collect(),
            });
            panels.push(SeriesPanel {
                title: "active peak force against train frequency".into(),
                xlabel: "frequency (Hz)",
                ylabel: "active peak (mN)",
                series: curves_by(
                    runs,
                    &variants,
                    |_| 0.0,
                    |v, _| v.to_owned(),
                    |r| (r.frequency_hz, r.active_peaks()[0]),
                ),
            });
        }
        Protocol::RepeatedTrains { intervals, .. } => {
            // Traces at the shortest interval and the first frequency, each variant.
            let shortest = intervals.iter().copied().fold(f64::INFINITY, f64::min);
            let f0 = runs.first().map_or(f64::NAN, |r| r.frequency_hz);
            panels.push(SeriesPanel {
                title: format!("force at {f0} Hz, trains {shortest} s apart"),
                xlabel: "time (s)",
                ylabel: "tension (mN)",
                series: runs
                    .iter()
                    .filter(|r| r.interval == shortest && r.frequency_hz == f0)
                    .map(trace)
                    .collect(),
            });
            for v in &variants {
                panels.push(SeriesPanel {
                    title: format!("{v}: active peak of each train / the first's, at {f0} Hz"),
                    xlabel: "train",
                    ylabel: "peak / first peak",
                    series: runs
                        .iter()
                        .filter(|r| r.variant == *v && r.frequency_hz == f0)
                        .map(|r| {
                            let a = r.active_peaks();
                            let first = a.first().copied().unwrap_or(f64::NAN);
                            (
                                format!("{} s", r.interval),
                                (1..=a.len()).map(|k| k as f64).collect(),
                                a.iter().map(|p| p / first).collect(),
                            )
                        })
                        .collect(),
                });
            }
            let curves = curves_by(
                runs,
                &variants,
                |r| r.frequency_hz,
                |v, f| format!("{v}, {f} Hz"),
                |r| (r.interval, r.last_over_first()),
            );
            panels.push(SeriesPanel {
                title: "augmentation: last train's active peak / the first's".into(),
                xlabel: "inter-train interval (s)",
                ylabel: "last / first",
                series: curves,
            });
        }
        Protocol::BurstGrid { .. } => {
            let first = |r: &crate::protocol::ProtocolRun| r.active_peaks()[0];
            let curves = curves_by(
                runs,
                &variants,
                |r| r.frequency_hz,
                |v, f| format!("{v}, {f} Hz"),
                |r| (r.spikes as f64, first(r)),
            );
            let by_f = curves_by(
                runs,
                &variants,
                |r| r.spikes as f64,
                |v, k| format!("{v}, {k} spikes"),
                |r| (r.frequency_hz, first(r)),
            );
            panels.push(SeriesPanel {
                title: "active peak force against spike number, one line per frequency".into(),
                xlabel: "spikes in the burst",
                ylabel: "active peak (mN)",
                series: curves,
            });
            panels.push(SeriesPanel {
                title: "active peak force against frequency, one line per spike number".into(),
                xlabel: "frequency (Hz)",
                ylabel: "active peak (mN)",
                series: by_f,
            });
        }
        Protocol::Replay { .. } => {
            panels.push(SeriesPanel {
                title: "force under the replayed spike train".into(),
                xlabel: "time (s)",
                ylabel: "tension (mN)",
                series: runs.iter().map(trace).collect(),
            });
            panels.push(SeriesPanel {
                title: "peak tension of each burst".into(),
                xlabel: "burst onset (s)",
                ylabel: "peak (mN)",
                series: runs
                    .iter()
                    .map(|r| (r.variant.clone(), r.onsets.clone(), r.peaks.clone()))
                    .collect(),
            });
        }
    }
    series_panels(&format!("{name}: isometric protocol"), &panels)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The widest legend label of the shipped figures ("GM: gm1, gm2, gm3a,
    /// gm3c", once clipped at the page's right edge) stays on the page.
    #[test]
    fn legend_labels_are_wrapped_inside_the_page() {
        let p = Panel {
            x: LEFT,
            y: 40.0,
            w: W - LEFT - RIGHT,
            h: 100.0,
        };
        let mut out = String::new();
        let label = "GM: gm1, gm2, gm3a, gm3c".to_owned();
        legend(
            &mut out,
            p,
            &[
                (label.clone(), "red", false),
                ("DG: gm4".into(), "blue", false),
            ],
        );
        let lines: Vec<&str> = out
            .split("<tspan")
            .skip(1)
            .map(|t| {
                t.split('>')
                    .nth(1)
                    .unwrap_or("")
                    .trim_end_matches("</tspan")
            })
            .collect();
        assert_eq!(
            lines.concat().replace(' ', ""),
            format!("{label}DG: gm4").replace(' ', "")
        );
        for l in &lines {
            let right = p.x + p.w + 10.0 + 22.0 + 6.2 * l.chars().count() as f64;
            assert!(right <= W, "`{l}` ends at {right} px, past the page's {W}");
        }
        assert!(
            lines.len() >= 3,
            "the long label was not wrapped: {lines:?}"
        );
        assert_eq!(wrap("a b c", 3), ["a b", "c"]);
    }

    #[test]
    fn cusp_path_axes_have_equal_spans_about_their_middles() {
        let (a, b) = Axis::equal(Axis { lo: 0.0, hi: 4.0 }, Axis { lo: -1.0, hi: 0.0 });
        assert_eq!((a.lo, a.hi), (0.0, 4.0));
        assert_eq!((b.lo, b.hi), (-2.5, 1.5));
    }
}
