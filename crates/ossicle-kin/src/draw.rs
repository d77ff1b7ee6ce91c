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
    let all = drawn_points(skel, &poses);
    for (x0, proj, label, _) in panels {
        let y0 = MARGIN + 20.0;
        let fit = Fit::new(&all, proj, (x0, y0, PANEL));
        let scale = fit.scale;
        let to_px = |p: &Vector3<f64>| fit.px(p);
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
            let world = outline(skel, &poses, body);
            let mut copies = vec![world.clone()];
            copies.push(world.iter().map(mirror).collect());
            for pts in copies {
                let _ = writeln!(
                    out,
                    r##"<polyline points="{}" fill="none" stroke="#777" stroke-width="5" stroke-linejoin="round" stroke-linecap="round" opacity="0.8"/>"##,
                    points(&pts, to_px)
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

/// Every point drawn of the skeleton (outlines and path ends, both sides),
/// to fit a view to its panel.
fn drawn_points(skel: &Skeleton, poses: &crate::skeleton::Poses<f64>) -> Vec<Vector3<f64>> {
    let mut all: Vec<Vector3<f64>> = Vec::new();
    for body in [Body::P1, Body::P2, Body::P3, Body::P4, Body::P5] {
        all.extend(outline(skel, poses, body));
    }
    for path in skel.paths() {
        all.push(poses.point(path.from.0, &path.from.1));
        all.push(poses.point(path.to.0, &path.to.1));
    }
    let mirrored: Vec<Vector3<f64>> = all.iter().map(mirror).collect();
    all.extend(mirrored);
    all
}

/// A projection fitted into a square panel (30 px of room on each side).
struct Fit {
    proj: fn(&Vector3<f64>) -> (f64, f64),
    scale: f64,
    centre: (f64, f64),
    page: (f64, f64),
}

impl Fit {
    /// `proj` of `points` fitted into the square at `(x0, y0)` of side `size`.
    fn new(
        points: &[Vector3<f64>],
        proj: fn(&Vector3<f64>) -> (f64, f64),
        (x0, y0, size): (f64, f64, f64),
    ) -> Self {
        let (mut lo, mut hi) = (
            (f64::INFINITY, f64::INFINITY),
            (f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for p in points {
            let (u, v) = proj(p);
            lo = (lo.0.min(u), lo.1.min(v));
            hi = (hi.0.max(u), hi.1.max(v));
        }
        let inner = size - 60.0;
        let scale = (inner / (hi.0 - lo.0).max(1e-9)).min(inner / (hi.1 - lo.1).max(1e-9));
        Self {
            proj,
            scale,
            centre: (0.5 * (lo.0 + hi.0), 0.5 * (lo.1 + hi.1)),
            page: (x0 + size / 2.0, y0 + size / 2.0),
        }
    }

    /// The page position of a world point, px.
    fn px(&self, p: &Vector3<f64>) -> (f64, f64) {
        let (u, v) = (self.proj)(p);
        (
            self.page.0 + self.scale * (u - self.centre.0),
            self.page.1 + self.scale * (v - self.centre.1),
        )
    }
}

/// A dorsal view of the ossicles at `q` in the square at `(x0, y0)` of side
/// `size` (anterior up, the animal's left on the left, both sides; fitted
/// to the ossicles, the paths clipped at the panel's edge): the pieces
/// grey, path `highlight` red and thick, the other paths faint, the cusps
/// black diamonds, and `arrows` (from, to; world points, mm) black with
/// heads. An SVG fragment, for figures of several panels.
pub fn dorsal_panel(
    skel: &Skeleton,
    q: &Config,
    (x0, y0, size): (f64, f64, f64),
    highlight: Option<usize>,
    arrows: &[(Vector3<f64>, Vector3<f64>)],
) -> String {
    let poses = skel.poses(q);
    let mut ossicles: Vec<Vector3<f64>> = [Body::P1, Body::P2, Body::P3, Body::P4, Body::P5]
        .iter()
        .flat_map(|b| outline(skel, &poses, *b))
        .collect();
    let mirrored: Vec<Vector3<f64>> = ossicles.iter().map(mirror).collect();
    ossicles.extend(mirrored);
    let fit = Fit::new(&ossicles, |p| (-p.x, p.y), (x0, y0, size));
    let mut out = String::new();
    let clip = format!("panel-{x0:.0}-{y0:.0}");
    let _ = writeln!(
        out,
        r##"<clipPath id="{clip}"><rect x="{x0}" y="{y0}" width="{size}" height="{size}"/></clipPath><rect x="{x0}" y="{y0}" width="{size}" height="{size}" fill="none" stroke="#ccc"/><g clip-path="url(#{clip})">"##
    );
    for body in [Body::P1, Body::P2, Body::P3, Body::P4, Body::P5] {
        let world = outline(skel, &poses, body);
        for pts in [world.clone(), world.iter().map(mirror).collect()] {
            let _ = writeln!(
                out,
                r##"<polyline points="{}" fill="none" stroke="#999" stroke-width="4" stroke-linejoin="round" stroke-linecap="round" opacity="0.6"/>"##,
                points(&pts, |p| fit.px(p))
            );
        }
    }
    for (i, path) in skel.paths().iter().enumerate() {
        let a = poses.point(path.from.0, &path.from.1);
        let b = poses.point(path.to.0, &path.to.1);
        let (color, width) = if Some(i) == highlight {
            ("#c0392b", 2.5)
        } else {
            ("#d5b8b4", 1.0)
        };
        for (pa, pb) in [(a, b), (mirror(&a), mirror(&b))] {
            let ((x1, y1), (x2, y2)) = (fit.px(&pa), fit.px(&pb));
            let _ = writeln!(
                out,
                r#"<line x1="{x1:.1}" y1="{y1:.1}" x2="{x2:.1}" y2="{y2:.1}" stroke="{color}" stroke-width="{width}"/>"#
            );
        }
    }
    let cu = skel.cusps(q);
    for p in [cu.medial, cu.left, cu.right] {
        let (a, b) = fit.px(&p);
        let _ = writeln!(
            out,
            r#"<path d="M {:.1} {:.1} l 4 4 l -4 4 l -4 -4 z" fill="black"/>"#,
            a,
            b - 4.0,
        );
    }
    for (from, to) in arrows {
        let ((x1, y1), (x2, y2)) = (fit.px(from), fit.px(to));
        let (dx, dy) = (x2 - x1, y2 - y1);
        let len = dx.hypot(dy);
        if len < 1.0 {
            continue;
        }
        // A head of 6 px, at 25 degrees either side of the shaft.
        let (ux, uy) = (dx / len, dy / len);
        let head = |s: f64| {
            let (c, n) = (25f64.to_radians().cos(), s * 25f64.to_radians().sin());
            (x2 - 6.0 * (c * ux - n * uy), y2 - 6.0 * (n * ux + c * uy))
        };
        let ((hx1, hy1), (hx2, hy2)) = (head(1.0), head(-1.0));
        let _ = writeln!(
            out,
            r#"<path d="M {x1:.1} {y1:.1} L {x2:.1} {y2:.1} M {hx1:.1} {hy1:.1} L {x2:.1} {y2:.1} L {hx2:.1} {hy2:.1}" fill="none" stroke="black" stroke-width="1.8"/>"#
        );
    }
    out.push_str("</g>\n");
    out
}

/// A piece's outline at the poses, in world coordinates, mm.
fn outline(skel: &Skeleton, poses: &crate::skeleton::Poses<f64>, body: Body) -> Vec<Vector3<f64>> {
    skel.outline(body)
        .iter()
        .map(|v| poses.point(body, v))
        .collect()
}

/// A polyline's `points` attribute: `pts` on the page, to 0.1 px.
fn points(pts: &[Vector3<f64>], px: impl Fn(&Vector3<f64>) -> (f64, f64)) -> String {
    let d: Vec<String> = pts
        .iter()
        .map(|p| {
            let (a, b) = px(p);
            format!("{a:.1},{b:.1}")
        })
        .collect();
    d.join(" ")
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
