//! The muscles' actions: what each muscle, stimulated alone from rest, does
//! to the teeth ([`mill_sim::actions`]).

use super::*;
use mill_sim::actions::MuscleAction;
use ossicle_kin::Skeleton;

/// One dorsal-view panel per muscle (anterior up, the animal's left on the
/// left), the muscle red: each cusp's peak displacement from rest as an
/// arrow, drawn `gain` times its size; the panel's title gives the sizes and
/// the times of the peaks. `stimulus` says what the train was.
pub fn muscle_actions(
    skel: &Skeleton,
    actions: &[MuscleAction],
    gain: f64,
    stimulus: &str,
) -> String {
    const COLS: usize = 3;
    const SIZE: f64 = 280.0;
    const GAP: f64 = 12.0;
    const TITLE: f64 = 30.0;
    let rows = actions.len().div_ceil(COLS).max(1);
    let h = 40.0 + rows as f64 * (SIZE + TITLE) + 40.0;
    let mut out = String::new();
    header(
        &mut out,
        h,
        &format!("what each muscle does alone: {stimulus}, from rest"),
    );
    let q = *skel.rest();
    let cusps = skel.cusps(&q);
    for (k, a) in actions.iter().enumerate() {
        let (col, row) = (k % COLS, k / COLS);
        let x0 = GAP + col as f64 * (SIZE + GAP);
        let y0 = 40.0 + TITLE + row as f64 * (SIZE + TITLE);
        let path = ossicle_kin::math::PATH_NAMES
            .iter()
            .position(|p| *p == a.muscle);
        let shift = |d: [f64; 3]| nalgebra::Vector3::new(d[0], d[1], d[2]) * gain;
        let (m, l) = (shift(a.medial.displacement), shift(a.lateral.displacement));
        // The right cusp moves as the mirror image of the left one.
        let r = nalgebra::Vector3::new(-l.x, l.y, l.z);
        let arrows = [
            (cusps.medial, cusps.medial + m),
            (cusps.left, cusps.left + l),
            (cusps.right, cusps.right + r),
        ];
        out.push_str(&ossicle_kin::draw::dorsal_panel(
            skel,
            &q,
            (x0, y0, SIZE),
            path,
            &arrows,
        ));
        let role = a.role.name();
        let verdict = if a.agrees() { "" } else { "; NOT as its role" };
        let _ = writeln!(
            out,
            r#"<text x="{x0}" y="{}" font-weight="bold">{} ({role}{verdict})</text><text x="{x0}" y="{}" font-size="10">medial {:.2} mm at {:.2} s, lateral {:.2} mm at {:.2} s</text>"#,
            y0 - 17.0,
            escape(a.muscle),
            y0 - 5.0,
            a.medial.size_mm,
            a.medial.time_s,
            a.lateral.size_mm,
            a.lateral.time_s,
        );
    }
    let _ = writeln!(
        out,
        r##"<text x="{GAP}" y="{}" fill="#555">arrows: each cusp's largest displacement from an unstimulated run, drawn {gain} x its size; dorsal view, anterior up, the animal's left on the left</text>"##,
        h - 16.0
    );
    out.push_str("</svg>\n");
    out
}
