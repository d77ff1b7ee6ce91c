//! Invariants of the skeleton kinematics (proptest) and bad-input errors.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod strategies;

use nalgebra::Vector3;
use ossicle_kin::math::{idx, mirror};
use ossicle_kin::{Body, Config, GeometryConfig, KinError, N_PATHS, Skeleton, analysis};
use proptest::prelude::*;
use strategies::{config_in_range, shipped};

/// Every outline point and attachment, grouped by body (local coordinates).
fn body_points(skel: &Skeleton, body: Body) -> Vec<Vector3<f64>> {
    let mut pts: Vec<Vector3<f64>> = skel.outline(body).to_vec();
    for p in skel.paths() {
        for (b, v) in [p.from, p.to] {
            if b == body {
                pts.push(v);
            }
        }
    }
    pts
}

fn central_difference(skel: &Skeleton, q: &Config, h: f64) -> ossicle_kin::Jacobian {
    let mut jac = ossicle_kin::Jacobian::zeros();
    for k in 0..10 {
        let mut qp = *q;
        let mut qm = *q;
        qp[k] += h;
        qm[k] -= h;
        let d = (skel.lengths(&qp) - skel.lengths(&qm)) / (2.0 * h);
        jac.set_column(k, &d);
    }
    jac
}

#[test]
fn shipped_geometry_realises_every_intended_role() {
    let skel = shipped();
    for r in analysis::role_checks(&skel) {
        assert!(r.agrees, "{} does not {:?}: {:?}", r.name, r.role, r);
    }
}

#[test]
fn the_suspension_holds_the_rest_configuration() {
    // Zero at rest, and restoring for any displacement: K (q - rest) . (q - rest) > 0.
    // (That every path is at its rest length there is the model's job: the
    // muscle and tissue rest lengths are taken from this geometry, tested in
    // gastric-mill's rest_state_is_a_fixed_point_without_drive.)
    let skel = shipped();
    let q = *skel.rest();
    assert_eq!(skel.suspension_force(&q), Config::zeros());
    for k in 0..10 {
        let mut d = Config::zeros();
        d[k] = if k % 2 == 0 { 0.1 } else { -0.07 };
        let f = skel.suspension_force(&(q + d));
        assert!(f.dot(&d) > 0.0, "coordinate {} not restored", idx::NAMES[k]);
        // And the flow moves back toward rest.
        assert!(skel.flow(&f).dot(&d) < 0.0);
    }
}

#[test]
fn medial_tooth_is_several_millimetres_long() {
    let skel = shipped();
    let q = *skel.rest();
    let cusp = skel.cusps(&q).medial;
    let joint = skel.joints(&q)[0];
    let len = (cusp - joint).norm();
    assert!((5.0..15.0).contains(&len), "medial tooth {len} mm");
}

proptest! {
    #[test]
    fn rigid_pieces_keep_their_internal_distances(q in config_in_range()) {
        let skel = shipped();
        let (p0, p1) = (skel.poses(skel.rest()), skel.poses(&q));
        for body in [Body::P1, Body::P2, Body::P3, Body::P4, Body::P5] {
            let pts = body_points(&skel, body);
            for a in &pts {
                for b in &pts {
                    let d0 = (p0.point(body, a) - p0.point(body, b)).norm();
                    let d1 = (p1.point(body, a) - p1.point(body, b)).norm();
                    prop_assert!((d0 - d1).abs() < 1e-12 * (1.0 + d0));
                }
            }
        }
    }

    #[test]
    fn connected_pieces_meet_at_their_joints(q in config_in_range()) {
        let skel = shipped();
        let poses = skel.poses(&q);
        let [j12, j23, j34, j45] = skel.joints(&q);
        let origin = Vector3::zeros();
        // Each joint is the origin of the distal piece and a fixed point of the proximal one.
        prop_assert!((poses.point(Body::P1, &origin) - j12).norm() < 1e-12);
        prop_assert!((poses.point(Body::P2, &origin) - j12).norm() < 1e-12);
        prop_assert!((poses.point(Body::P3, &origin) - j23).norm() < 1e-12);
        prop_assert!((poses.point(Body::P4, &origin) - j34).norm() < 1e-12);
        prop_assert!((poses.point(Body::P5, &origin) - j45).norm() < 1e-12);
        let rest = skel.poses(skel.rest());
        // j23 is carried rigidly by P2, j34 by P3, j45 by P4.
        for (body, joint, next) in [(Body::P2, j23, Body::P3), (Body::P3, j34, Body::P4), (Body::P4, j45, Body::P5)] {
            let local = rest.rot[body.index()].transpose() * (rest.origin[next.index()] - rest.origin[body.index()]);
            prop_assert!((poses.point(body, &local) - joint).norm() < 1e-12);
        }
    }

    #[test]
    fn medial_pieces_stay_in_their_planes_and_right_tooth_mirrors_left(q in config_in_range()) {
        let skel = shipped();
        let (rest, poses) = (skel.poses(skel.rest()), skel.poses(&q));
        for body in [Body::P1, Body::P2, Body::P3] {
            for v in body_points(&skel, body) {
                prop_assert!((poses.point(body, &v).x - rest.point(body, &v).x).abs() < 1e-12);
            }
        }
        let cusps = skel.cusps(&q);
        prop_assert_eq!(cusps.medial.x, 0.0);
        prop_assert_eq!(cusps.right, mirror(&cusps.left));
    }

    #[test]
    fn jacobian_matches_central_differences(q in config_in_range()) {
        let skel = shipped();
        let (lengths, jac) = skel.lengths_and_jacobian(&q);
        prop_assert!((lengths - skel.lengths(&q)).amax() < 1e-12);
        let fd = central_difference(&skel, &q, 1e-6);
        for i in 0..N_PATHS {
            for k in 0..10 {
                // Central differences err by O(h^2) ~ 1e-12 plus rounding ~ 1e-16 L / h ~ 1e-9.
                prop_assert!((jac[(i, k)] - fd[(i, k)]).abs() <= 1e-7 * (1.0 + jac[(i, k)].abs()),
                    "J[{},{}] = {} vs {}", i, k, jac[(i, k)], fd[(i, k)]);
            }
        }
    }

    #[test]
    fn analytic_jacobian_equals_the_dual_number_jacobian(q in config_in_range()) {
        let skel = shipped();
        let (l1, j1) = skel.lengths_and_jacobian(&q);
        let (l2, j2) = skel.lengths_and_jacobian_ad(&q);
        prop_assert!((l1 - l2).amax() < 1e-12);
        prop_assert!((j1 - j2).amax() < 1e-12, "max difference {}", (j1 - j2).amax());
    }

    #[test]
    fn fast_sine_and_cosine_match_the_standard_library(x in -1e5..1e5f64, small in -4.0..4.0f64) {
        for v in [x, small] {
            let (s, c) = ossicle_kin::math::fast_sin_cos(v);
            prop_assert!((s - v.sin()).abs() <= 4e-16 * (1.0 + v.abs() * 1e-11) + 2.0 * f64::EPSILON * v.sin().abs(), "sin {}: {} vs {}", v, s, v.sin());
            prop_assert!((c - v.cos()).abs() <= 4e-16 * (1.0 + v.abs() * 1e-11) + 2.0 * f64::EPSILON * v.cos().abs(), "cos {}: {} vs {}", v, c, v.cos());
        }
    }

    #[test]
    fn fast_poses_equal_the_generic_poses(q in config_in_range(), v in proptest::collection::vec(-10.0..10.0f64, 3)) {
        let skel = shipped();
        let (a, b) = (skel.poses(&q), skel.poses_fast(&q));
        for i in 0..6 {
            prop_assert!((a.origin[i] - b.origin[i]).amax() < 1e-14);
            prop_assert!((a.rot[i] - b.rot[i]).amax() < 1e-15);
        }
        let p = Vector3::new(v[0], v[1], v[2]);
        for body in Body::ALL {
            prop_assert!((b.point_fast(body, &p) - a.point(body, &p)).amax() < 1e-13);
        }
    }

    #[test]
    fn fast_lengths_and_cusps_equal_the_generic_ones(q in config_in_range()) {
        let skel = shipped();
        let (l, c) = skel.lengths_and_cusps(&q);
        prop_assert!((l - skel.lengths(&q)).amax() < 1e-13);
        let g = skel.cusps(&q);
        for (a, b) in [(c.medial, g.medial), (c.left, g.left), (c.right, g.right)] {
            prop_assert!((a - b).amax() < 1e-13);
        }
    }

    #[test]
    fn path_lengths_stay_positive(q in config_in_range()) {
        let skel = shipped();
        prop_assert!(skel.lengths(&q).iter().all(|l| *l > 0.1));
    }

    #[test]
    fn generalised_force_of_linear_springs_is_the_gradient_of_their_energy(
        q in config_in_range(),
        k in proptest::collection::vec(1.0..100.0f64, N_PATHS),
        stretch in proptest::collection::vec(0.5..1.0f64, N_PATHS),
    ) {
        // Linear springs with rest lengths below the current ones: E = sum m_i k_i (L_i - l_i)^2 / 2.
        let skel = shipped();
        let lengths0 = skel.lengths(&q);
        let rest: Vec<f64> = (0..N_PATHS).map(|i| stretch[i] * lengths0[i]).collect();
        let energy = |x: &Config| {
            let l = skel.lengths(x);
            (0..N_PATHS).map(|i| skel.paths()[i].multiplicity * 0.5 * k[i] * (l[i] - rest[i]).powi(2)).sum::<f64>()
        };
        let (l, jac) = skel.lengths_and_jacobian(&q);
        let tension = ossicle_kin::Lengths::from_fn(|i, _| k[i] * (l[i] - rest[i]));
        let t = skel.generalized_force(&jac, &tension);
        let h = 1e-6;
        for c in 0..10 {
            let (mut qp, mut qm) = (q, q);
            qp[c] += h;
            qm[c] -= h;
            let grad = (energy(&qp) - energy(&qm)) / (2.0 * h);
            prop_assert!((grad - t[c]).abs() <= 1e-5 * (1.0 + grad.abs()), "coordinate {}: {} vs {}", idx::NAMES[c], grad, t[c]);
        }
    }
}

fn geometry_error(edit: impl Fn(&mut String)) -> String {
    let mut text = gastric_geometry_text();
    edit(&mut text);
    match toml::from_str::<GeometryConfig>(&text) {
        Err(e) => format!("parse: {e}"),
        Ok(cfg) => match Skeleton::new(&cfg) {
            Err(KinError::Invalid { key, rule }) => format!("{key}: {rule}"),
            Ok(_) => panic!("the edited geometry was accepted"),
        },
    }
}

fn gastric_geometry_text() -> String {
    strategies::SHIPPED.to_owned()
}

#[test]
fn a_muscle_declared_a_tissue_and_a_tissue_a_muscle_are_refused() {
    // The mill's per-muscle state takes the first paths as the muscles
    // (gm*), the rest as tissues (ct*): the kinds must agree with the names.
    let e = geometry_error(|t| *t = t.replacen(r#"kind = "muscle""#, r#"kind = "tissue""#, 1));
    assert!(
        e.starts_with("paths.gm1.kind") && e.contains("must be a muscle"),
        "{e}"
    );
    let e = geometry_error(|t| *t = t.replacen(r#"kind = "tissue""#, r#"kind = "muscle""#, 1));
    assert!(
        e.starts_with("paths.ct") && e.contains("must be a tissue"),
        "{e}"
    );
}

#[test]
fn bad_geometry_is_rejected_with_table_and_key() {
    let e = geometry_error(|t| *t = t.replace("[suspension]\n", "[suspension]\nstiff = 3.0\n"));
    assert!(e.contains("stiff") && e.contains("unknown field"), "{e}");
    let e = geometry_error(|t| *t = t.replace("[bodies.P5]", "[bodies.P9]"));
    assert!(e.contains("bodies.P9"), "{e}");
    let e = geometry_error(|t| {
        let start = t.find("[bodies.P5]").unwrap();
        let end = t[start..].find("\n\n").unwrap() + start;
        t.replace_range(start..end, "");
    });
    assert!(e.starts_with("bodies.P5: missing"), "{e}");
    let e = geometry_error(|t| {
        *t = t.replace(
            r#"to = { body = "P1", at = [0.8, -5.0, 1.0] }"#,
            r#"to = { body = "P7", at = [0.8, -5.0, 1.0] }"#,
        )
    });
    assert!(
        e.starts_with("paths.gm1.to.body") && e.contains("P7"),
        "{e}"
    );
    let e = geometry_error(|t| {
        *t = t.replace(
            r#"to = { body = "P1", at = [0.8, -5.0, 1.0] }"#,
            r#"to = { body = "carapace", at = [1.0, -14.0, 0.5] }"#,
        )
    });
    assert!(e.starts_with("paths.gm1"), "{e}");
    let e = geometry_error(|t| {
        *t = t.replace(
            r#"to = { body = "P1", at = [0.8, -5.0, 1.0] }"#,
            r#"to = { body = "P1", at = [0.8, -5.0, nan] }"#,
        )
    });
    assert!(
        e.starts_with("paths.gm1.to.at") && e.contains("finite"),
        "{e}"
    );
    let e = geometry_error(|t| *t = t.replace("translation = 200.0", "translation = -1.0"));
    assert!(e.starts_with("suspension.translation"), "{e}");
    let e = geometry_error(|t| *t = t.replace("[paths.ct3]", "[paths.ct4]"));
    assert!(e.starts_with("paths.ct4: unknown path"), "{e}");
    let e = geometry_error(|t| *t = t.replace("cusp = [0.0, 1.0, -2.5]", ""));
    assert!(e.starts_with("bodies.P3.cusp: missing"), "{e}");
}

#[test]
fn zero_length_path_is_rejected() {
    // Both ends at the same world point at rest: P2's origin is the P1-P2 joint.
    let e = geometry_error(|t| {
        *t = t.replace(
            "from = { body = \"P2\", at = [0.8, 1.5, -3.5] }\nto = { body = \"P3\", at = [0.8, -1.8, 0.5] }",
            "from = { body = \"P2\", at = [0.0, 2.0, -6.0] }\nto = { body = \"P3\", at = [0.0, 0.0, 0.0] }",
        )
    });
    assert!(e.starts_with("paths.gm4") && e.contains("length"), "{e}");
}

#[test]
fn food_between_the_cusps_pushes_them_apart() {
    use ossicle_kin::{ExternalLoad, LoadConfig};
    let skel = shipped();
    let q = *skel.rest();
    let gap = skel.cusp_gap(&q).0;
    let none = ExternalLoad::new(LoadConfig::Food {
        diameter: 0.5 * gap,
        stiffness: 100.0,
    })
    .unwrap();
    assert_eq!(none.generalized_force(&skel, &q), Config::zeros());
    let food = ExternalLoad::new(LoadConfig::Food {
        diameter: 1.5 * gap,
        stiffness: 100.0,
    })
    .unwrap();
    let t = food.generalized_force(&skel, &q);
    // A small step along the flow direction -T_e opens the gap.
    let q2 = q - t * 1e-6;
    assert!(skel.cusp_gap(&q2).0 > gap);
    // T_e is the gradient of the food's energy.
    for c in 0..10 {
        let (mut qp, mut qm) = (q, q);
        qp[c] += 1e-6;
        qm[c] -= 1e-6;
        let grad = (food.energy(&skel, &qp) - food.energy(&skel, &qm)) / 2e-6;
        assert!(
            (grad - t[c]).abs() < 1e-5 * (1.0 + grad.abs()),
            "{c}: {grad} vs {}",
            t[c]
        );
    }
    assert!(
        ExternalLoad::new(LoadConfig::Food {
            diameter: -1.0,
            stiffness: 1.0
        })
        .is_err()
    );
    assert_eq!(
        ExternalLoad::none().generalized_force(&skel, &q),
        Config::zeros()
    );
}

#[test]
fn the_skeleton_drawing_labels_every_path_and_no_two_labels_overlap() {
    use ossicle_kin::draw::{LabelBox, svg};
    let skel = shipped();
    let drawing = svg(&skel, skel.rest(), "test");
    // Every <text x=".." y=".." ...>label</text> after the title, by panel.
    let mut panels: [Vec<(LabelBox, String)>; 2] = [Vec::new(), Vec::new()];
    for piece in drawing.split("<text ").skip(2) {
        let attr = |name: &str| -> f64 {
            let at = piece.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
            piece[at..piece[at..].find('"').unwrap() + at]
                .parse()
                .unwrap()
        };
        let text = &piece[piece.find('>').unwrap() + 1..piece.find("</text>").unwrap()];
        let bold = piece[..piece.find('>').unwrap()].contains("bold");
        let (x, y) = (attr("x"), attr("y"));
        let b = LabelBox::of_text(x, y, text, bold);
        panels[usize::from(x > 480.0)].push((b, text.to_owned()));
    }
    for (k, labels) in panels.iter().enumerate() {
        for name in ossicle_kin::PATH_NAMES {
            assert!(
                labels.iter().any(|l| l.1 == name),
                "panel {k}: no label {name}"
            );
        }
        for (i, (a, ta)) in labels.iter().enumerate() {
            for (b, tb) in &labels[..i] {
                assert!(
                    !a.overlaps(b),
                    "panel {k}: `{ta}` {a:?} overlaps `{tb}` {b:?}"
                );
            }
        }
    }
}
