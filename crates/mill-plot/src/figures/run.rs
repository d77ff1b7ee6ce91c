//! The figures of one run: the seed's Figure 5, the network run's figure,
//! the cusp paths and the chewing metrics per cycle.

use super::*;

pub(super) fn cusp_and_activation_panels(
    out: &mut String,
    xa: &Axis,
    cusp: Panel,
    act: Panel,
    trace: &Trace,
) {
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
pub(super) fn activation_panel(out: &mut String, xa: &Axis, act: Panel, trace: &Trace) {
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

/// The seed's Figure 5 for one run: raster of the motor neurons (and, in
/// red below them, the pulses of muscles stimulated directly), cusp
/// coordinates and muscle activations, on one time axis.
pub fn figure5(
    name: &str,
    table: &SpikeTable,
    stimulation: &mill_sim::stimulus::Stimulation,
    trace: &Trace,
) -> String {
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
    // The electrode's rows: each stimulated muscle's pulses, in red, by its (lowercase) name.
    let pulses: Vec<(String, Vec<f64>)> = stimulation
        .muscles()
        .into_iter()
        .filter_map(|m| {
            let train = stimulation.0[m].train(m, m).ok()?;
            Some((m.to_owned(), train.times().to_vec()))
        })
        .collect();
    let rows = neurons.len() + pulses.len();
    let [raster, cusp, act] = stacked([16.0 * rows.max(1) as f64, 200.0, 160.0]);
    let h = act.y + act.h + 50.0;
    let mut out = String::new();
    header(
        &mut out,
        h,
        &format!(
            "{name}: motor pattern, predicted cusp motion and muscle activation (cf. the seed's Figure 5)"
        ),
    );
    let mut labels = neurons.clone();
    labels.extend(pulses.iter().map(|(l, _)| l.as_str()));
    let ys = labelled_rows(&mut out, raster, &labels);
    for ((_, times), y0) in pulses.iter().zip(&ys[neurons.len()..]) {
        let mut d = String::new();
        for &t in times.iter().filter(|t| **t <= t_end) {
            let x = map(t, &xa, raster.x, raster.x + raster.w);
            let _ = write!(d, "M{x:.1} {:.1}V{:.1}", y0 + 2.0, y0 + 14.0);
        }
        let _ = writeln!(
            out,
            r#"<path d="{d}" stroke="{}" stroke-width="0.6"/>"#,
            COLORS[1]
        );
    }
    for (n, y0) in neurons.iter().zip(ys) {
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

/// The mill driven by the network: the network's rates (one band per type,
/// darker = faster, the power-stroke types first), the membrane potentials,
/// the cusp displacements and the activations, on one time axis.
pub fn network_figure(name: &str, net: &mill_sim::closed_loop::NetTrace, trace: &Trace) -> String {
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

/// Shades, over the whole height of panel `p`, every run of trace intervals
/// whose two ends have a lateral gap at or below `th` (closed, the
/// analysis's rule at the trace's resolution).
pub(super) fn shade_closed(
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
/// [`mill_sim::simulate::TRACE_POINTS`] points); the numbers printed are the
/// analysis's own, at every output row.
pub fn cycles(
    name: &str,
    trace: &Trace,
    cycles: &[chewing::CycleMetrics],
    analysis: &chewing::AnalysisParams,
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
