//! SVG drawing of the skeleton: dorsal view (x-y) and side view (y-z).

use crate::math::{Body, Config, PATH_NAMES, mirror};
use crate::{PathKind, Skeleton};
use nalgebra::Vector3;
use std::fmt::Write;

const PANEL: f64 = 420.0;
const MARGIN: f64 = 30.0;
/// Estimated advance of one character at font size 11 (sans-serif), px;
/// bold text is wider by [`BOLD`].
pub const CHAR_WIDTH: f64 = 6.9;
/// Extra width factor of bold text.
pub const BOLD: f64 = 1.12;
/// Text box above the baseline and below it, px.
pub const ASCENT: f64 = 9.0;
/// Below the baseline, px.
pub const DESCENT: f64 = 3.0;

/// An axis-aligned box on the page.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LabelBox {
    /// Left, px.
    pub x0: f64,
    /// Top, px.
    pub y0: f64,
    /// Right, px.
    pub x1: f64,
    /// Bottom, px.
    pub y1: f64,
}

impl LabelBox {
    /// The estimated box of `text` with its baseline starting at `(x, y)`.
    pub fn of_text(x: f64, y: f64, text: &str, bold: bool) -> Self {
        let w = text.chars().count() as f64 * CHAR_WIDTH * if bold { BOLD } else { 1.0 };
        Self {
            x0: x,
            y0: y - ASCENT,
            x1: x + w,
            y1: y + DESCENT,
        }
    }

    /// Whether the two boxes overlap (touching is not overlapping).
    pub fn overlaps(&self, o: &LabelBox) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    /// The box grown by `d` on every side.
    fn padded(&self, d: f64) -> Self {
        Self {
            x0: self.x0 - d,
            y0: self.y0 - d,
            x1: self.x1 + d,
            y1: self.y1 + d,
        }
    }

    fn inside(&self, o: &LabelBox) -> bool {
        self.x0 >= o.x0 && self.x1 <= o.x1 && self.y0 >= o.y0 && self.y1 <= o.y1
    }
}

/// Greedy label placement in one panel: each label takes the first of its
/// candidate positions whose box stays in the panel and overlaps no label
/// placed before; when none is free, the nearest free spot on rings around
/// its anchor, with a leader line to the anchor.
struct Labels {
    placed: Vec<LabelBox>,
    panel: LabelBox,
}

impl Labels {
    /// Keeps labels off a marker of radius `r` at `(x, y)`.
    fn obstacle(&mut self, x: f64, y: f64, r: f64) {
        self.placed.push(LabelBox {
            x0: x - r,
            y0: y - r,
            x1: x + r,
            y1: y + r,
        });
    }

    /// Places `text` near `anchor`, trying `candidates` (baseline starts) first.
    fn place(
        &mut self,
        out: &mut String,
        anchor: (f64, f64),
        candidates: &[(f64, f64)],
        text: &str,
        attrs: &str,
        bold: bool,
    ) {
        let free = |b: &LabelBox, placed: &[LabelBox]| {
            b.inside(&self.panel) && !placed.iter().any(|p| p.overlaps(&b.padded(1.5)))
        };
        let w = LabelBox::of_text(0.0, 0.0, text, bold).x1;
        let mut chosen = candidates
            .iter()
            .map(|&(x, y)| (x, y, LabelBox::of_text(x, y, text, bold)))
            .find(|(_, _, b)| free(b, &self.placed))
            .map(|(x, y, b)| (x, y, b, false));
        if chosen.is_none() {
            'rings: for ring in 1..40 {
                let r = 6.0 * ring as f64;
                for k in 0..16 {
                    let a = std::f64::consts::TAU * k as f64 / 16.0;
                    // Centre the box on the ring point.
                    let (x, y) = (
                        anchor.0 + r * a.cos() - w / 2.0,
                        anchor.1 + r * a.sin() + 4.0,
                    );
                    let b = LabelBox::of_text(x, y, text, bold);
                    if free(&b, &self.placed) {
                        chosen = Some((x, y, b, true));
                        break 'rings;
                    }
                }
            }
        }
        let Some((x, y, b, leader)) = chosen else {
            return;
        };
        if leader {
            // From the anchor to the nearest point of the box.
            let (lx, ly) = (anchor.0.clamp(b.x0, b.x1), anchor.1.clamp(b.y0, b.y1));
            let _ = writeln!(
                out,
                r##"<line x1="{:.1}" y1="{:.1}" x2="{lx:.1}" y2="{ly:.1}" stroke="#999" stroke-width="0.6"/>"##,
                anchor.0, anchor.1
            );
        }
        let _ = writeln!(
            out,
            // A white halo keeps a label legible where it crosses a line.
            r#"<text x="{x:.1}" y="{y:.1}"{attrs} stroke="white" stroke-width="3" paint-order="stroke">{}</text>"#,
            escape(text)
        );
        self.placed.push(b);
    }
}

/// Candidate baseline starts around a point: right-above first, then the
/// other three corners and the sides.
fn around(a: f64, b: f64, w: f64) -> Vec<(f64, f64)> {
    vec![
        (a + 5.0, b - 5.0),
        (a + 5.0, b + 13.0),
        (a - w - 5.0, b - 5.0),
        (a - w - 5.0, b + 13.0),
        (a + 7.0, b + 4.0),
        (a - w - 7.0, b + 4.0),
        (a - w / 2.0, b - 8.0),
        (a - w / 2.0, b + 16.0),
    ]
}

/// Renders the skeleton at `q` as a standalone SVG with two panels: the dorsal
/// view (anterior up, the animal's left on the viewer's left, both lateral
/// teeth) and the side view from the left (anterior to the left, dorsal up).
/// Pieces are grey polylines, joints circles, muscles red lines, tissues blue
/// dashed lines, cusps black diamonds; every path is labelled.
pub fn svg(skel: &Skeleton, q: &Config, title: &str) -> String {
    let poses = skel.poses(q);
    let mut out = String::new();
    let w = 2.0 * PANEL + 3.0 * MARGIN;
    let h = PANEL + 2.0 * MARGIN + 20.0;
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="11">"#
    );
    let _ = writeln!(out, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        out,
        r#"<text x="{MARGIN}" y="18" font-size="14">{}</text>"#,
        escape(title)
    );
    // (panel x offset, projection to page coordinates, label)
    type Proj = fn(&Vector3<f64>) -> (f64, f64);
    let dorsal: Proj = |p| (-p.x, p.y);
    let side: Proj = |p| (p.y, -p.z);
    let panels: [(f64, Proj, &str, &str); 2] = [
        (
            MARGIN,
            dorsal,
            "dorsal view (anterior up; animal's left on the left)",
            "x",
        ),
        (
            2.0 * MARGIN + PANEL,
            side,
            "side view from the left (anterior left, dorsal up)",
            "y",
        ),
    ];
    // Everything drawn, both sides, to fit each view to its panel.
    let mut all: Vec<Vector3<f64>> = Vec::new();
    for body in [Body::P1, Body::P2, Body::P3, Body::P4, Body::P5] {
        all.extend(skel.outline(body).iter().map(|v| poses.point(body, v)));
    }
    for path in skel.paths() {
        all.push(poses.point(path.from.0, &path.from.1));
        all.push(poses.point(path.to.0, &path.to.1));
    }
    let mirrored: Vec<Vector3<f64>> = all.iter().map(mirror).collect();
    all.extend(mirrored);
    for (x0, proj, label, _) in panels {
        let y0 = MARGIN + 20.0;
        let (mut lo, mut hi) = (
            (f64::INFINITY, f64::INFINITY),
            (f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for p in &all {
            let (u, v) = proj(p);
            lo = (lo.0.min(u), lo.1.min(v));
            hi = (hi.0.max(u), hi.1.max(v));
        }
        let inner = PANEL - 60.0;
        let scale = (inner / (hi.0 - lo.0).max(1e-9)).min(inner / (hi.1 - lo.1).max(1e-9));
        let (cu, cv) = (0.5 * (lo.0 + hi.0), 0.5 * (lo.1 + hi.1));
        let (cx, cy) = (x0 + PANEL / 2.0, y0 + PANEL / 2.0);
        let to_px = |p: &Vector3<f64>| {
            let (u, v) = proj(p);
            (cx + scale * (u - cu), cy + scale * (v - cv))
        };
        let _ = writeln!(
            out,
            r##"<rect x="{x0}" y="{y0}" width="{PANEL}" height="{PANEL}" fill="none" stroke="#ccc"/><text x="{}" y="{}" fill="#555">{label}</text>"##,
            x0 + 4.0,
            y0 + PANEL - 6.0
        );
        let mut labels = Labels {
            placed: vec![
                LabelBox::of_text(x0 + 4.0, y0 + PANEL - 6.0, label, false),
                LabelBox::of_text(x0 + 14.0 + 5.0 * scale, y0 + 18.0, "5 mm", false),
            ],
            panel: LabelBox {
                x0: x0 + 2.0,
                y0: y0 + 2.0,
                x1: x0 + PANEL - 2.0,
                y1: y0 + PANEL - 2.0,
            },
        };
        // Labels are placed after everything is drawn, so that they lie on top.
        let mut pending: Vec<Pending> = Vec::new();
        // Scale bar: 5 mm.
        let _ = writeln!(
            out,
            r#"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="black" stroke-width="2"/><text x="{}" y="{}">5 mm</text>"#,
            x0 + 10.0,
            y0 + 14.0,
            x0 + 10.0 + 5.0 * scale,
            y0 + 14.0,
            x0 + 14.0 + 5.0 * scale,
            y0 + 18.0
        );
        for body in [Body::P1, Body::P2, Body::P3, Body::P4, Body::P5] {
            let world: Vec<Vector3<f64>> = skel
                .outline(body)
                .iter()
                .map(|v| poses.point(body, v))
                .collect();
            let mut copies = vec![world.clone()];
            copies.push(world.iter().map(mirror).collect());
            for pts in copies {
                let d: Vec<String> = pts
                    .iter()
                    .map(|p| {
                        let (a, b) = to_px(p);
                        format!("{a:.1},{b:.1}")
                    })
                    .collect();
                let _ = writeln!(
                    out,
                    r##"<polyline points="{}" fill="none" stroke="#777" stroke-width="5" stroke-linejoin="round" stroke-linecap="round" opacity="0.8"/>"##,
                    d.join(" ")
                );
            }
            if !world.is_empty() {
                let centroid = world.iter().sum::<Vector3<f64>>() / world.len() as f64;
                let (a, b) = to_px(&centroid);
                let w = LabelBox::of_text(0.0, 0.0, body.name(), true).x1;
                pending.push(Pending {
                    anchor: (a, b),
                    candidates: around(a, b, w),
                    text: body.name().to_owned(),
                    attrs: r##" fill="#333" font-weight="bold""##,
                    bold: true,
                });
            }
        }
        for (i, path) in skel.paths().iter().enumerate() {
            let a = poses.point(path.from.0, &path.from.1);
            let b = poses.point(path.to.0, &path.to.1);
            let (color, dash) = match path.kind {
                PathKind::Muscle => ("#c0392b", ""),
                PathKind::Tissue => ("#2471a3", r#" stroke-dasharray="4 3""#),
            };
            for (pa, pb, labelled) in [(a, b, true), (mirror(&a), mirror(&b), false)] {
                let (x1, y1) = to_px(&pa);
                let (x2, y2) = to_px(&pb);
                let _ = writeln!(
                    out,
                    r#"<line x1="{x1:.1}" y1="{y1:.1}" x2="{x2:.1}" y2="{y2:.1}" stroke="{color}" stroke-width="1.6"{dash}/>"#
                );
                if labelled {
                    // Along the path from its middle outward, either side.
                    let w = LabelBox::of_text(0.0, 0.0, PATH_NAMES[i], false).x1;
                    let mut candidates = Vec::new();
                    for t in [0.5, 0.35, 0.65, 0.2, 0.8, 0.1, 0.9] {
                        let (a, b) = (x1 + t * (x2 - x1), y1 + t * (y2 - y1));
                        candidates.push((a + 3.0, b - 3.0));
                        candidates.push((a - w - 3.0, b - 3.0));
                        candidates.push((a + 3.0, b + 12.0));
                        candidates.push((a - w - 3.0, b + 12.0));
                    }
                    pending.push(Pending {
                        anchor: (0.5 * (x1 + x2), 0.5 * (y1 + y2)),
                        candidates,
                        text: PATH_NAMES[i].to_owned(),
                        attrs: if path.kind == PathKind::Muscle {
                            r##" fill="#c0392b""##
                        } else {
                            r##" fill="#2471a3""##
                        },
                        bold: false,
                    });
                }
            }
        }
        for j in skel.joints(q) {
            for p in [j, mirror(&j)] {
                let (a, b) = to_px(&p);
                let _ = writeln!(
                    out,
                    r#"<circle cx="{a:.1}" cy="{b:.1}" r="3.5" fill="white" stroke="black"/>"#
                );
                labels.obstacle(a, b, 4.0);
            }
        }
        let cu = skel.cusps(q);
        for (p, name) in [
            (cu.medial, "medial cusp"),
            (cu.left, "left cusp"),
            (cu.right, ""),
        ] {
            let (a, b) = to_px(&p);
            let _ = writeln!(
                out,
                r#"<path d="M {:.1} {:.1} l 5 5 l -5 5 l -5 -5 z" fill="black"/>"#,
                a,
                b - 5.0,
            );
            labels.obstacle(a, b, 5.0);
            if !name.is_empty() {
                let w = LabelBox::of_text(0.0, 0.0, name, false).x1;
                // Cusps first: they are what a reader looks for.
                pending.insert(
                    0,
                    Pending {
                        anchor: (a, b),
                        candidates: around(a, b, w),
                        text: name.to_owned(),
                        attrs: "",
                        bold: false,
                    },
                );
            }
        }
        for p in pending {
            labels.place(&mut out, p.anchor, &p.candidates, &p.text, p.attrs, p.bold);
        }
    }
    out.push_str("</svg>\n");
    out
}

/// A label waiting to be placed.
struct Pending {
    anchor: (f64, f64),
    candidates: Vec<(f64, f64)>,
    text: String,
    attrs: &'static str,
    bold: bool,
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
