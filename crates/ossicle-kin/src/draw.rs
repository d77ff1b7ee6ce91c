//! SVG drawing of the skeleton: dorsal view (x-y) and side view (y-z).

use crate::math::{Body, Config, PATH_NAMES, mirror};
use crate::{PathKind, Skeleton};
use nalgebra::Vector3;
use std::fmt::Write;

const PANEL: f64 = 420.0;
const MARGIN: f64 = 30.0;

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
                let _ = writeln!(
                    out,
                    r##"<text x="{:.1}" y="{:.1}" fill="#333" font-weight="bold">{}</text>"##,
                    a + 4.0,
                    b - 6.0,
                    body.name()
                );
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
                    let _ = writeln!(
                        out,
                        r#"<text x="{:.1}" y="{:.1}" fill="{color}">{}</text>"#,
                        0.5 * (x1 + x2) + 3.0,
                        0.5 * (y1 + y2) - 3.0,
                        PATH_NAMES[i]
                    );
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
                r#"<path d="M {:.1} {:.1} l 5 5 l -5 5 l -5 -5 z" fill="black"/><text x="{:.1}" y="{:.1}">{name}</text>"#,
                a,
                b - 5.0,
                a + 7.0,
                b + 12.0
            );
        }
    }
    out.push_str("</svg>\n");
    out
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
