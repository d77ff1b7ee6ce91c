//! The figures of the fit and of the isometric protocols.

use super::*;

/// Data against fit for every trace of an isometric fit, one small panel each
/// (data grey, fit plus the trace's fitted baseline red).
pub fn fit_traces(
    traces: &[mill_fit::fit::Trace],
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

/// One series per variant and distinct value of `key` (sorted), of the
/// points `point(run)` of the runs that have both.
pub(super) fn curves_by(
    runs: &[mill_fit::protocol::ProtocolRun],
    variants: &[&str],
    key: impl Fn(&mill_fit::protocol::ProtocolRun) -> f64,
    label: impl Fn(&str, f64) -> String,
    point: impl Fn(&mill_fit::protocol::ProtocolRun) -> (f64, f64),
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
    protocol: &mill_fit::protocol::Protocol,
    runs: &[mill_fit::protocol::ProtocolRun],
) -> String {
    use mill_fit::protocol::Protocol;
    let trace = |r: &mill_fit::protocol::ProtocolRun| {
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
            let first = |r: &mill_fit::protocol::ProtocolRun| r.active_peaks()[0];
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
