//! The view's data: what the page holds is what the model computed, the
//! blend the page draws between frames is trajectory.csv's interpolation,
//! and bad frames are refused with what and when.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use base64::Engine;
use gastric_mill::geometry::shipped_geometry;
use gastric_mill::model::N_MUSCLES;
use gastric_mill::ossicle_kin::{Config, LoadConfig, N_PATHS, Skeleton};
use mill_view::{Frame, PER_FRAME, Run, ViewError, cusp_mismatch, frames_from_csv, page, stride};
use proptest::prelude::*;

fn frame(skel: &Skeleton, t: f64, theta: Config) -> Frame {
    let c = skel.cusps_fast(&theta);
    Frame {
        t,
        theta,
        tension: std::array::from_fn(|i| i as f64),
        activation: [0.5; N_MUSCLES],
        cusps: [c.medial.y, c.medial.z, c.left.x, c.left.y, c.left.z],
    }
}

fn run<'a>(skel: &'a Skeleton, frames: &'a [Frame]) -> Run<'a> {
    Run {
        name: "test",
        info: "synthetic frames",
        skeleton: skel,
        load: LoadConfig::None,
        frames,
        spikes: None,
        rates: None,
        cycles: &[],
        closed_below: 1.0,
    }
}

/// The JSON data of a page.
fn data(html: &str) -> serde_json::Value {
    let start = html.find("id=\"gm-data\">").unwrap() + "id=\"gm-data\">".len();
    let end = start + html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..end]).unwrap()
}

fn floats32(b64: &str) -> Vec<f64> {
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(b64)
        .unwrap();
    bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()) as f64)
        .collect()
}

/// A point of `body` (1..5) by the page's rule: origin + R p, R row by row.
fn page_point(s: &[f64], body: usize, p: [f64; 3]) -> [f64; 3] {
    let o = (body - 1) * 12;
    std::array::from_fn(|k| {
        s[o + k] + s[o + 3 + 3 * k] * p[0] + s[o + 4 + 3 * k] * p[1] + s[o + 5 + 3 * k] * p[2]
    })
}

fn theta_strategy() -> impl Strategy<Value = Config> {
    proptest::collection::vec(-0.3f64..0.3, 10).prop_map(|v| Config::from_column_slice(&v))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Between two frames the page blends the transforms linearly; a point is
    /// linear in its transform, so the cusp it shows is the linear
    /// interpolation of the two frames' cusps (trajectory.csv between rows),
    /// to the f32 rounding of the stored transforms.
    #[test]
    fn the_page_shows_the_interpolated_cusps(a in theta_strategy(), b in theta_strategy(), w in 0.0f64..1.0) {
        let skel = shipped_geometry().unwrap();
        let frames = [frame(&skel, 0.0, a), frame(&skel, 0.01, b)];
        let html = page("t", &[run(&skel, &frames)]).unwrap();
        let d = data(&html);
        let r = &d["runs"][0];
        let v = floats32(r["data"].as_str().unwrap());
        prop_assert_eq!(v.len(), 2 * PER_FRAME);
        let blend: Vec<f64> = (0..PER_FRAME).map(|k| v[k] + (v[PER_FRAME + k] - v[k]) * w).collect();
        let m = &r["cusp_medial"];
        let l = &r["cusp_lateral"];
        let pt = |x: &serde_json::Value| -> [f64; 3] { std::array::from_fn(|k| x[1][k].as_f64().unwrap()) };
        let medial = page_point(&blend, m[0].as_u64().unwrap() as usize, pt(m));
        let left = page_point(&blend, l[0].as_u64().unwrap() as usize, pt(l));
        let got = [medial[1], medial[2], left[0], left[1], left[2]];
        for (k, g) in got.iter().enumerate() {
            let want = frames[0].cusps[k] + (frames[1].cusps[k] - frames[0].cusps[k]) * w;
            prop_assert!((g - want).abs() < 1e-5, "component {}: {} vs {}", k, g, want);
        }
        // Tensions and activations follow the transforms.
        prop_assert!((v[60 + 3] - 3.0).abs() < 1e-6 && (v[60 + N_PATHS] - 0.5).abs() < 1e-6);
    }
}

#[test]
fn frames_read_back_from_csv_are_the_frames_written() {
    let skel = shipped_geometry().unwrap();
    let frames: Vec<Frame> = (0..25)
        .map(|i| {
            let mut q = Config::zeros();
            q[0] = 0.1 * (i as f64).sin();
            q[5] = 0.02 * i as f64;
            frame(&skel, 0.01 * i as f64, q)
        })
        .collect();
    // A trajectory.csv as simulate writes it: Debug formatting, every column.
    let mut csv = gastric_mill::model::Observation::header();
    csv.push('\n');
    for f in &frames {
        let (lengths, cusps) = skel.lengths_and_cusps(&f.theta);
        let o = gastric_mill::model::Observation {
            t: f.t,
            theta: f.theta,
            medial: cusps.medial,
            lateral: cusps.left,
            lengths,
            tensions: f.tension.into(),
            ce: [1.0; N_MUSCLES],
            activation: f.activation,
            drive: [0.0; N_MUSCLES],
        };
        o.write_row(&mut csv);
        csv.push('\n');
    }
    assert_eq!(frames_from_csv("t.csv", &csv, 1).unwrap(), frames);
    // Every 10th row, and the last.
    let thin = frames_from_csv("t.csv", &csv, 10).unwrap();
    let times: Vec<f64> = thin.iter().map(|f| f.t).collect();
    assert_eq!(times, vec![0.0, 0.1, 0.2, frames[24].t]);
    assert_eq!(cusp_mismatch(&skel, &frames).0, 0.0);
    let err = frames_from_csv("t.csv", "t,y0\n0.0,0.0\n", 1).unwrap_err();
    assert!(
        err.to_string()
            .contains("t.csv:1: missing column `z0` in the header `t,y0`"),
        "{err}"
    );
}

#[test]
fn another_geometry_is_caught_by_the_cusps() {
    let skel = shipped_geometry().unwrap();
    let frames = [frame(&skel, 0.0, Config::zeros())];
    let text = gastric_mill::geometry::shipped_file("geometry.toml")
        .unwrap()
        .text;
    let moved = text.replace("cusp = [0.0, 1.0, -2.5]", "cusp = [0.0, 1.0, -2.6]");
    assert_ne!(moved, text);
    let cfg = toml::from_str(&moved).unwrap();
    let other = Skeleton::new(&cfg).unwrap();
    let (off, t) = cusp_mismatch(&other, &frames);
    assert!((off - 0.1).abs() < 1e-9 && t == 0.0, "{off} at {t}");
}

#[test]
fn frames_that_cannot_be_drawn_are_refused_by_name() {
    let skel = shipped_geometry().unwrap();
    let good = frame(&skel, 0.0, Config::zeros());
    let mut nan = frame(&skel, 0.01, Config::zeros());
    nan.theta[6] = f64::NAN;
    let e = page("t", &[run(&skel, &[good, nan])]).unwrap_err();
    assert!(
        matches!(&e, ViewError::NonFinite { what, t, .. } if what == "phi4" && *t == 0.01),
        "{e}"
    );
    let mut bad_force = good;
    bad_force.tension[7] = f64::INFINITY;
    let e = page("t", &[run(&skel, &[bad_force])]).unwrap_err();
    assert!(e.to_string().contains("ct1's tension is not finite"), "{e}");
    let back = frame(&skel, -1.0, Config::zeros());
    let e = page("t", &[run(&skel, &[good, back])]).unwrap_err();
    assert!(matches!(e, ViewError::Order { .. }), "{e}");
    let e = page("t", &[run(&skel, &[])]).unwrap_err();
    assert!(matches!(e, ViewError::NoFrames { .. }), "{e}");
}

#[test]
fn the_page_holds_its_data_and_no_markup_can_escape_it() {
    let skel = shipped_geometry().unwrap();
    let frames = [frame(&skel, 0.0, Config::zeros())];
    let html = page(
        "a </script><script>alert(1)</script> title",
        &[run(&skel, &frames)],
    )
    .unwrap();
    // The data element and the script element: two closing tags, no more.
    assert_eq!(html.matches("</script>").count(), 2);
    assert!(html.contains("&lt;/script&gt;"));
    let d = data(&html);
    assert_eq!(d["runs"][0]["frames"], 1);
    assert_eq!(d["runs"][0]["paths"].as_array().unwrap().len(), N_PATHS);
    assert_eq!(d["runs"][0]["bodies"].as_array().unwrap().len(), 5);
}

#[test]
fn frames_are_rows_up_to_100_per_second_and_30000_in_all() {
    assert_eq!(stride(0.01, 50.0), 1);
    assert_eq!(stride(0.02, 60.0), 1);
    assert_eq!(stride(0.001, 10.0), 10);
    assert_eq!(stride(0.004, 10.0), 3);
    // An hour at 10 ms: 360 001 rows, every 13th.
    assert_eq!(stride(0.01, 3600.0), 13);
    assert!(3600.0 / 0.01 / 13.0 <= mill_view::MAX_FRAMES as f64);
}

#[test]
fn network_rates_are_read_from_network_csv_and_bad_rows_named() {
    let text = "t,rate_GM,rate_LG,v_GM1\n0.0,1.5,0.0,-60\n0.5,2.5,10.0,-55\n";
    let r = mill_view::Rates::from_csv("network.csv", text).unwrap();
    assert_eq!(r.t, vec![0.0, 0.5]);
    assert_eq!(
        r.types,
        vec![
            ("GM".to_owned(), vec![1.5, 2.5]),
            ("LG".to_owned(), vec![0.0, 10.0])
        ]
    );
    let e = mill_view::Rates::from_csv("network.csv", "t,rate_GM\n0.0,NaN\n").unwrap_err();
    assert!(
        e.to_string().contains("network.csv:2: column `rate_GM`"),
        "{e}"
    );
    let e = mill_view::Rates::from_csv("network.csv", "time,rate_GM\n").unwrap_err();
    assert!(e.to_string().contains("first column must be `t`"), "{e}");
}
