//! SVG figures, written as text (no plotting dependency):
//! * [`figure5`]: the motor pattern as a raster with, aligned below it, the
//!   cusp coordinates and the muscle activations (the seed's Figure 5);
//! * [`cusp_paths`]: cusp paths in the plane (medial: side view y-z; lateral:
//!   dorsal view x-y);
//! * [`compare`]: two or more runs overlaid.

use crate::model::{MUSCLES, NEURONS};
use crate::simulate::Trace;
use activation::SpikeTable;
use std::fmt::Write;

const COLORS: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf",
];
const W: f64 = 900.0;
const LEFT: f64 = 70.0;
const RIGHT: f64 = 150.0;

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

fn legend(out: &mut String, p: Panel, items: &[(String, &str, bool)]) {
    for (i, (label, color, dash)) in items.iter().enumerate() {
        let y = p.y + 10.0 + 14.0 * i as f64;
        let x = p.x + p.w + 10.0;
        let dash = if *dash {
            r#" stroke-dasharray="5 3""#
        } else {
            ""
        };
        let _ = writeln!(
            out,
            r#"<line x1="{x}" y1="{y}" x2="{}" y2="{y}" stroke="{color}" stroke-width="2"{dash}/><text x="{}" y="{}">{}</text>"#,
            x + 18.0,
            x + 22.0,
            y + 4.0,
            escape(label)
        );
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
    let aa = Axis::of(
        trace
            .activation
            .iter()
            .flat_map(|v| v.iter().copied())
            .chain([0.0]),
    );
    axes(out, act, xa, &aa, "activation a", Some("time (s)"));
    for (i, v) in trace.activation.iter().enumerate() {
        polyline(
            out,
            &Frame {
                p: act,
                xa,
                ya: &aa,
            },
            &trace.t,
            v,
            COLORS[i],
            false,
        );
    }
    legend(
        out,
        act,
        &MUSCLES
            .iter()
            .enumerate()
            .map(|(i, m)| (m.to_string(), COLORS[i], false))
            .collect::<Vec<_>>(),
    );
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
        "cusp paths: medial cusp, side view (left); left lateral cusp, dorsal view (right)",
    );
    let my = Axis::of(runs.iter().flat_map(|r| r.1.medial_y.iter().copied()));
    let mz = Axis::of(runs.iter().flat_map(|r| r.1.medial_z.iter().copied()));
    let lx = Axis::of(runs.iter().flat_map(|r| r.1.lateral_x.iter().copied()));
    let ly = Axis::of(runs.iter().flat_map(|r| r.1.lateral_y.iter().copied()));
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

/// Two or more runs overlaid: cusp coordinates against time, then the paths.
pub fn compare(runs: &[(&str, &Trace)]) -> String {
    let t_end = runs
        .iter()
        .filter_map(|r| r.1.t.last().copied())
        .fold(1e-9, f64::max);
    let xa = Axis { lo: 0.0, hi: t_end };
    let pw = W - LEFT - RIGHT;
    let names = runs.iter().map(|r| r.0).collect::<Vec<_>>().join(" vs ");
    let mut out = String::new();
    let panels = [
        ("medial y (mm, back +)", 0usize),
        ("medial z (mm, up +)", 1),
        ("lateral x (mm, out +)", 2),
    ];
    let ph = 150.0;
    let h = 50.0 + panels.len() as f64 * (ph + 20.0) + 40.0;
    header(&mut out, h, &format!("comparison: {names}"));
    for (k, (label, which)) in panels.iter().enumerate() {
        let p = Panel {
            x: LEFT,
            y: 40.0 + k as f64 * (ph + 20.0),
            w: pw,
            h: ph,
        };
        let get = |tr: &Trace| -> Vec<f64> {
            match which {
                0 => tr.medial_y.clone(),
                1 => tr.medial_z.clone(),
                _ => tr.lateral_x.clone(),
            }
        };
        let ya = Axis::of(runs.iter().flat_map(|r| get(r.1)));
        axes(
            &mut out,
            p,
            &xa,
            &ya,
            label,
            if k + 1 == panels.len() {
                Some("time (s)")
            } else {
                None
            },
        );
        let mut items = Vec::new();
        for (i, (name, tr)) in runs.iter().enumerate() {
            let c = COLORS[i % COLORS.len()];
            polyline(
                &mut out,
                &Frame {
                    p,
                    xa: &xa,
                    ya: &ya,
                },
                &tr.t,
                &get(tr),
                c,
                i > 0,
            );
            items.push((name.to_string(), c, i > 0));
        }
        legend(&mut out, p, &items);
    }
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
    let cols = 4usize;
    let rows = traces.len().div_ceil(cols).max(1);
    let (pw, ph) = ((W - LEFT - 40.0) / cols as f64 - 50.0, 120.0);
    let h = 50.0 + rows as f64 * (ph + 50.0);
    let mut out = String::new();
    header(
        &mut out,
        h,
        "isometric fit: data (grey) and model + baseline (red), tension (mN) against time (s)",
    );
    for (i, tr) in traces.iter().enumerate() {
        let (c, r) = (i % cols, i / cols);
        let p = Panel {
            x: LEFT + c as f64 * (pw + 50.0),
            y: 45.0 + r as f64 * (ph + 50.0),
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
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{}">{}</text>"#,
            p.x + 4.0,
            p.y - 4.0,
            escape(&format!(
                "{name}: {} mm, {} Hz",
                tr.muscle_length, tr.stimulus.frequency_hz
            ))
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
