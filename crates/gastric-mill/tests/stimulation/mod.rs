//! Direct stimulation of muscles (the seed's wire electrode): the input, and
//! what each muscle alone does to the teeth against the model's anatomy.

use gastric_mill::actions::{MuscleAction, muscle_actions};
use gastric_mill::activation::Drive;
use gastric_mill::config::parse_toml;
use gastric_mill::geometry::{load_geometry, shipped_file, shipped_model};
use gastric_mill::model::{Drives, MUSCLES, MillModel, Source};
use gastric_mill::muscle_hill::HillParams;
use gastric_mill::ossicle_kin::Role;
use gastric_mill::run_config::RunConfig;
use gastric_mill::simulate::{RunOptions, run, run_stimulated};
use gastric_mill::stimulus::{Stimulation, Stimulus};
use std::collections::BTreeMap;
use std::ops::ControlFlow;

/// The train of docs/geometry.md's table: 1 s at 20 Hz from rest, 3 s runs.
fn actions(model: &MillModel, cfg: &RunConfig) -> Vec<MuscleAction> {
    muscle_actions(
        model,
        cfg,
        &Stimulus::single(20.0, 0.0, 1.0),
        3.0,
        |_, _| {},
    )
    .unwrap()
}

/// The shipped geometry with `edit` applied to its text, and the shipped
/// muscles rescaled to span its paths at rest (as a sweep's
/// `lengths_follow_paths`), so that any attachment may move.
fn edited_model(edit: impl Fn(&str) -> String) -> (MillModel, RunConfig) {
    let geo = shipped_file("geometry.toml").unwrap();
    let geo = Source {
        name: geo.name.clone(),
        text: edit(&geo.text),
    };
    assert_ne!(geo.text, shipped_file("geometry.toml").unwrap().text);
    let skeleton = load_geometry(&geo.name, &geo.text).unwrap();
    let rest = skeleton.lengths(skeleton.rest());
    let mus = shipped_file("muscles.toml").unwrap();
    let mut set: BTreeMap<String, HillParams> = parse_toml(&mus.name, &mus.text).unwrap();
    for (i, name) in MUSCLES.iter().enumerate() {
        let p = set.get_mut(*name).unwrap();
        *p = gastric_mill::scaling::scale(p, rest[i], 1.0);
    }
    let muscles = Source {
        name: "muscles spanning the edited paths".into(),
        text: toml::to_string(&set).unwrap(),
    };
    MillModel::load(&shipped_file("default.toml").unwrap(), |key, name| {
        Ok(match key {
            "geometry" => geo.clone(),
            "muscles" => muscles.clone(),
            _ => shipped_file(name)?,
        })
    })
    .unwrap()
}

/// The roles docs/model.md and docs/geometry.md give (the geometry's `role`
/// keys, checked here against the literature's list so that relabelling a
/// role cannot make the test pass): GM's gm1, gm2, gm3a, gm3c protract the
/// medial tooth, DG's gm4 retracts it, LG's gm6b and MG's gm9a close the
/// lateral teeth; each, stimulated alone, moves the teeth that way.
#[test]
fn each_muscle_stimulated_alone_moves_the_teeth_as_its_anatomical_role_says() {
    let (model, cfg) = shipped_model().unwrap();
    let expected = [
        ("gm1", Role::Protract),
        ("gm2", Role::Protract),
        ("gm3a", Role::Protract),
        ("gm3c", Role::Protract),
        ("gm4", Role::Retract),
        ("gm6b", Role::Close),
        ("gm9a", Role::Close),
    ];
    let acts = actions(&model, &cfg);
    for (a, (muscle, role)) in acts.iter().zip(expected) {
        assert_eq!((a.muscle, a.role), (muscle, role));
        assert!(a.agrees(), "{a:?}");
        // Moved by tenths of a millimetre, at the train's end or after it.
        assert!(a.medial.size_mm.max(a.lateral.size_mm) > 0.1, "{a:?}");
        let peak = a.medial.time_s.max(a.lateral.time_s);
        assert!((1.0..3.0).contains(&peak), "{a:?}");
    }
    // The lateral closers leave the medial tooth (almost) alone, by the
    // bilateral symmetry of their pulls.
    for a in &acts[5..] {
        assert!(a.medial.size_mm < 0.02 * a.lateral.size_mm, "{a:?}");
    }
}

/// A geometry edit that reverses a role fails the check: gm6b's end on P3
/// moved from near the midline (x = 0.8 mm) to beyond its P4 end (x = 8 mm)
/// makes it pull the lateral plate outward, so it opens the teeth instead
/// of closing them.
#[test]
fn a_geometry_edit_that_reverses_a_role_is_caught() {
    let to = "to = { body = \"P3\", at = [0.8, 2.0, -1.0] }";
    let (model, cfg) = edited_model(|t| {
        assert_eq!(t.matches(to).count(), 1);
        t.replace(to, "to = { body = \"P3\", at = [8.0, 2.0, -1.0] }")
    });
    let acts = actions(&model, &cfg);
    let gm6b = acts.iter().find(|a| a.muscle == "gm6b").unwrap();
    assert!(!gm6b.agrees(), "{gm6b:?}");
    assert!(gm6b.lateral.displacement[0] > 0.0, "{gm6b:?}");
    // The others are untouched by the edit, and still agree.
    assert!(
        acts.iter()
            .filter(|a| a.muscle != "gm6b")
            .all(MuscleAction::agrees)
    );
}

/// Without stimulation, a stimulated run is the plain run to the bit; a
/// stimulus at zero muscles is refused by name; a stimulus adds to the
/// muscle's observed drive.
#[test]
fn stimulation_adds_a_drive_and_nothing_else() {
    let (model, cfg) = shipped_model().unwrap();
    let silent: Drives = std::array::from_fn(|_| Drive::Constant(0.0));
    let opts = RunOptions {
        duration: 1.0,
        lag_every: None,
        trace: false,
    };
    let rows = |stimuli: Option<&gastric_mill::model::MuscleDrives>, plain: bool| {
        let mut rows = Vec::new();
        let sink = |o: &gastric_mill::model::Observation| {
            rows.push(*o);
            ControlFlow::Continue(())
        };
        if plain {
            run(&model, &cfg, &silent, vec![], &opts, sink, |_| {}).unwrap();
        } else {
            run_stimulated(&model, &cfg, &silent, stimuli, vec![], &opts, sink, |_| {}).unwrap();
        }
        rows
    };
    let plain = rows(None, true);
    assert_eq!(plain, rows(None, false));
    let s = Stimulation::parse_arg("--stimulate", "gm4=20@0.2-0.6", None).unwrap();
    let stimuli = s.drives("--stimulate", model.drive_params()).unwrap();
    let driven = rows(stimuli.as_ref(), false);
    let gm4 = MUSCLES.iter().position(|m| *m == "gm4").unwrap();
    let at = |rows: &[gastric_mill::model::Observation], t: f64| {
        *rows.iter().find(|o| (o.t - t).abs() < 1e-9).unwrap()
    };
    assert_eq!(
        at(&driven, 0.1),
        at(&plain, 0.1),
        "nothing before the train"
    );
    let mid = at(&driven, 0.5);
    assert!(mid.drive[gm4] > 0.5, "{:?}", mid.drive);
    assert!(
        mid.drive
            .iter()
            .enumerate()
            .all(|(i, d)| i == gm4 || *d == 0.0)
    );
    assert!(mid.activation[gm4] > at(&plain, 0.5).activation[gm4]);
}

#[test]
fn bad_stimuli_are_refused_by_name() {
    for (arg, needle) in [
        ("gm7=20@0-1", "gm7"),
        ("gm6b", "MUSCLE=FREQ"),
        ("gm6b=fast@0-1", "`fast` is not a number"),
        ("gm6b=0@0-1", "stimulate.gm6b.frequency_hz"),
        ("gm6b=900@0-1", "stimulate.gm6b.frequency_hz"),
        ("gm6b=20@1-0.5", "stimulate.gm6b.stop"),
        ("gm6b=20@-1-2", "START-STOP"),
        ("gm6b=20@nan-1", "stimulate.gm6b.start"),
        ("gm6b=20", "--duration"),
    ] {
        let e = Stimulation::parse_arg("--stimulate", arg, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains(needle), "{arg}: {e}");
    }
    // A train over the whole run, when its length is known.
    let s = Stimulation::parse_arg("--stimulate", "gm6b=20", Some(4.0)).unwrap();
    assert_eq!(s.0["gm6b"], Stimulus::single(20.0, 0.0, 4.0));
    // One stimulus per muscle.
    let mut a = Stimulation::parse_arg("--stimulate", "gm6b=20@0-1", None).unwrap();
    let e = a.merge(s, "--stimulate").unwrap_err().to_string();
    assert!(
        e.contains("gm6b") && e.contains("already stimulated"),
        "{e}"
    );
    // In a pattern file, by key.
    let pattern =
        "name = \"p\"\nperiod = 5.0\n[neurons.LG]\nonset = 0.0\nduty = 0.3\nfrequency_hz = 20.0\n\
         [stimulate.gm9a]\nfrequency_hz = 20.0\nstart = 2.0\nstop = 1.0\n"
            .to_string();
    let p: gastric_mill::pattern::BurstPattern = parse_toml("p.toml", &pattern).unwrap();
    let e = p.validate("p.toml").unwrap_err().to_string();
    assert!(
        e.contains("p.toml") && e.contains("stimulate.gm9a.stop"),
        "{e}"
    );
}
