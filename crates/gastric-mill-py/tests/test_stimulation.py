"""Muscles stimulated directly (the seed's wire electrode) from Python: the
same runs as `cargo xtask simulate --stimulate`, and what each muscle alone
does to the teeth, as `cargo xtask actions`."""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import gastric_mill as gm

XTASK = os.environ.get("GM_XTASK", "")


@pytest.mark.skipif(not Path(XTASK).is_file(), reason="GM_XTASK not set (run by cargo xtask test)")
def test_the_same_stimulation_is_the_command_lines_folder(tmp_path):
    subprocess.run(
        [XTASK, "simulate", "--pattern", "spontaneous", "--duration", "5", "--stimulate", "gm6b=20@1-2",
         "--no-lag-check", "--out", str(tmp_path / "cli")],
        check=True, capture_output=True,
    )
    run = gm.Model().run("spontaneous", duration=5.0, stimulate={"gm6b": (20, 1, 2)}, lag_check=False)
    saved = run.save(tmp_path / "py")
    want = tmp_path / "cli" / "spontaneous+stimulate-gm6b"
    assert saved.name == want.name
    for name in ("trajectory.csv", "spikes.csv", "figure5.svg", "cycles.svg", "cusp-paths.svg", "view.html"):
        assert (saved / name).read_bytes() == (want / name).read_bytes(), name
    a, b = json.loads((saved / "run.json").read_text()), json.loads((want / "run.json").read_text())
    a.pop("wall_time_s"), b.pop("wall_time_s")
    assert a == b


def test_a_stimulated_muscle_runs_alone_from_rest_and_is_recorded(tmp_path):
    run = gm.Model().run(stimulate={"gm6b": (20, 0, 1)}, lag_check=False)
    assert run.name == "stimulate-gm6b"
    assert run.record["duration"] == 3.0
    assert run.record["stimulate"]["gm6b"]["frequency_hz"] == 20.0
    # gm6b closes the lateral teeth: the left cusp moves toward the midline.
    x = run.cusps[:, gm.CUSPS.index("lateral_x")]
    assert x.min() < x[0] - 0.3
    folder = run.save(tmp_path)
    assert json.loads((folder / "run.json").read_text())["stimulate"]["gm6b"]["stop"] == 1.0


def test_the_forms_of_a_stimulus_are_one_train_and_add_to_an_input():
    m = gm.Model()
    a = m.run(stimulate={"gm4": (10, 0.5, 1.5)}, lag_check=False)
    b = m.run(stimulate={"gm4": {"frequency_hz": 10, "start": 0.5, "stop": 1.5}}, lag_check=False)
    assert np.array_equal(a.theta, b.theta)
    both = m.run("spontaneous", duration=4.0, stimulate={"gm4": 10}, lag_check=False)
    assert both.name == "spontaneous+stimulate-gm4"
    assert both.record["stimulate"]["gm4"]["stop"] == 4.0
    plain = m.run("spontaneous", duration=4.0, lag_check=False)
    assert not np.array_equal(both.theta, plain.theta)
    assert "stimulate" not in plain.record


@pytest.mark.parametrize(
    "stimulate, says",
    [
        ({"gm5": (20, 0, 1)}, "gm5"),
        ({"gm6b": (0, 0, 1)}, "frequency_hz"),
        ({"gm6b": (20, 1, 0.5)}, "stop"),
        ({"gm6b": 20}, "duration"),
        ({"gm6b": (20, 0)}, "(frequency Hz, start s, stop s)"),
        ({"gm6b": {"hz": 20}}, "frequency_hz"),
        ({"gm6b": "fast"}, "a frequency"),
        (["gm6b"], "dict"),
    ],
)
def test_bad_stimuli_raise_input_error_by_name(stimulate, says):
    with pytest.raises(gm.InputError) as e:
        gm.Model().run(stimulate=stimulate, lag_check=False)
    assert says in str(e.value)
    assert "--" not in str(e.value), str(e.value)


def test_no_input_at_all_is_refused():
    with pytest.raises(gm.InputError, match="stimulate="):
        gm.Model().run()


def test_each_muscle_moves_the_teeth_as_its_role_says():
    acts = gm.Model().muscle_actions()
    assert list(acts["muscle"]) == list(gm.MUSCLES)
    assert acts["as_role"].all()
    closers = acts[np.isin(acts["muscle"], ["gm6b", "gm9a"])]
    assert (closers["lateral_x_mm"] < -0.1).all()
    protractors = acts[np.isin(acts["muscle"], ["gm1", "gm2", "gm3a", "gm3c"])]
    assert (protractors["medial_y_mm"] < -0.1).all()
    with pytest.raises(gm.InputError, match="frequency_hz"):
        gm.Model().muscle_actions(frequency_hz=-1)

