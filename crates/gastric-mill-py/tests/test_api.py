"""The Python package against the command line: the same runs bit for bit,
inputs of every kind, errors of every class, Ctrl-C, the GIL released.

`cargo xtask test` builds the wheel into target/python-venv, writes the
command line's default runs (`cargo xtask simulate --no-lag-check`) and sets
GM_RUNS to their folder."""

import _thread
import csv
import os
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import gastric_mill as gm

RUNS = Path(os.environ.get("GM_RUNS", ""))
needs_runs = pytest.mark.skipif(not (RUNS / "proctolin" / "run.json").exists(), reason="GM_RUNS not set (run by cargo xtask test)")


def cli_columns(run: str) -> dict:
    with open(RUNS / run / "trajectory.csv", newline="") as f:
        rows = list(csv.reader(f))
    data = np.array([[float(x) for x in r] for r in rows[1:]])
    return {name: data[:, i] for i, name in enumerate(rows[0])}


def cli_record(run: str) -> dict:
    import json

    return json.loads((RUNS / run / "run.json").read_text())


@needs_runs
@pytest.mark.parametrize("preset", ["spontaneous", "proctolin"])
def test_presets_are_bit_identical_to_the_command_line(preset):
    run = gm.Model().run(preset, lag_check=False)
    want = cli_columns(preset)
    got = run.columns()
    assert set(got) == set(want)
    for name, column in want.items():
        assert np.array_equal(got[name], column), name
    rec = cli_record(preset)
    assert run.record["model_hash"] == rec["model_hash"] == gm.Model().hash
    assert run.record["input_hash"] == rec["input_hash"]
    assert run.summary == rec["summary"]
    # run.cycles are run.json's, each marked steady or not.
    assert [{k: v for k, v in c.items() if k != "steady"} for c in run.cycles] == rec["cycles"]


@needs_runs
def test_spike_times_as_arrays_drive_the_same_trajectory():
    # The proctolin run's own spikes, as a dict of arrays per cell.
    cells: dict = {}
    with open(RUNS / "proctolin" / "spikes.csv", newline="") as f:
        for row in csv.DictReader(line for line in f if not line.startswith("#")):
            cells.setdefault(row["neuron"], {}).setdefault(row["cell"], []).append(float(row["time_s"]))
    spikes = {n: {c: np.array(t) for c, t in cs.items()} for n, cs in cells.items()}
    run = gm.Model().run(spikes, duration=50.0, lag_check=False, name="proctolin-spikes")
    want = cli_columns("proctolin")
    assert run.name == "proctolin-spikes"
    assert np.array_equal(run.cusps[:, 0], want["medial_y"])
    assert np.array_equal(run.activation[:, 0], want["gm1_activation"])
    # The spike CSV itself, through the file path.
    again = gm.Model().run(RUNS / "proctolin" / "spikes.csv", duration=50.0, lag_check=False)
    assert np.array_equal(again.theta, run.theta)


def test_one_cell_a_list_of_cells_and_named_cells_are_the_same_table():
    t = np.arange(0.5, 3.0, 0.05)
    m = gm.Model()
    a = m.run({"GM": t, "LG": t}, duration=4.0, lag_check=False)
    b = m.run({"GM": [t], "LG": {"1": list(t)}}, duration=4.0, lag_check=False)
    assert np.array_equal(a.theta, b.theta)
    assert a.theta.shape == (401, 10) and a.cusps.shape == (401, 5)
    assert a.activation.shape == (401, len(gm.MUSCLES)) and a.force.shape == (401, len(gm.PATHS))
    assert a.activation[:, 0].max() > 0.1


def test_overrides_change_the_model_and_are_recorded():
    base = gm.Model()
    slow = gm.Model(set={"muscles.gm1.v0": 2.5})
    assert slow.hash != base.hash and slow.overrides == ["muscles.gm1.v0=2.5"]
    a = base.run("proctolin", duration=12.0, lag_check=False)
    b = slow.run("proctolin", duration=12.0, lag_check=False)
    assert not np.array_equal(a.theta, b.theta)
    assert b.record["overrides"] == ["muscles.gm1.v0=2.5"]
    # A pattern's numbers, by the same paths.
    c = base.run("proctolin", duration=12.0, lag_check=False, set={"pattern.period": 6.0})
    assert not np.array_equal(a.theta, c.theta)


def test_a_set_dict_crosses_typed_and_means_what_its_text_means():
    typed = gm.Model(set={"muscles.gm1.v0": np.float32(2.5), "muscles.gm1.f_max": np.int64(3)})
    text = gm.Model(set=["muscles.gm1.v0=2.5", "muscles.gm1.f_max=3"])
    assert typed.hash == text.hash
    for bad, says in [(float("nan"), "finite"), (float("inf"), "finite"), (object(), "expected a number"),
                      ([1.0, float("nan")], "finite"), ({"a": 1.0}, "expected a number"),
                      (b"ab", "expected a number")]:
        with pytest.raises(gm.ConfigError, match=says):
            gm.Model(set={"muscles.gm1.v0": bad})


def test_integrators_can_be_chosen():
    ros = gm.Model().run("proctolin", duration=12.0, lag_check=False)
    assert ros.record["integrator"] == "rosenbrock"  # the shipped default
    with pytest.warns(gm.StabilityWarning):  # the seed's 1 ms step (docs/model.md)
        rk4 = gm.Model().run("proctolin", duration=12.0, lag_check=False, integrator="rk4")
    assert rk4.record["integrator"] == "rk4"
    assert np.abs(ros.cusps - rk4.cusps).max() < 0.05


def test_a_setting_the_integrator_would_ignore_is_refused():
    with pytest.raises(gm.ConfigError, match="dt= is RK4's fixed step"):
        gm.Model().run("proctolin", duration=2.0, dt=5e-4)
    with pytest.raises(gm.ConfigError, match="rtol= is a tolerance"):
        gm.Model().run("proctolin", duration=2.0, integrator="rk4", rtol=1e-7)


@pytest.mark.parametrize(
    "make, cls, says",
    [
        (lambda: gm.Model(set={"muscles.gm1.v00": 5}), gm.ConfigError, "no key `v00`"),
        (lambda: gm.Model(set=["nonsense"]), gm.ConfigError, "PATH=VALUE"),
        (lambda: gm.Model("no/such/model.toml"), gm.ConfigError, "cannot read"),
        (lambda: gm.Model().run({"XX": [1.0]}), gm.InputError, "unknown neuron type"),
        (lambda: gm.Model().run({"GM": [2.0, 1.0]}), gm.InputError, "GM"),
        (lambda: gm.Model().run("no-such-pattern.toml"), gm.InputError, "cannot read"),
        (lambda: gm.Model().run("proctolin", duration=-1.0), gm.LimitError, "duration="),
        (lambda: gm.Model().run("proctolin", duration=1e9), gm.LimitError, "more than the limit"),
        (lambda: gm.Model().run("proctolin", integrator="euler"), gm.ConfigError, "rk4"),
        (lambda: gm.Model().run("proctolin", set={"pattern.nope": 1}), gm.ConfigError, "nope"),
        # As strict as the command line, in Python's own words.
        (lambda: gm.Model().run({}), gm.InputError, "no spike times"),
        (lambda: gm.Model().run({"GM": np.array([])}), gm.InputError, "no spike times"),
        (lambda: gm.Model().run({"GM": np.array([1.0 + 2.0j])}), gm.InputError, "real numbers"),
        (lambda: gm.Model().run("proctolin", output_step=1e-7), gm.LimitError, "output_step="),
        (lambda: gm.Model().run("proctolin", output_step=1e-7), gm.LimitError, "raise max_output="),
        (lambda: gm.Model().run("proctolin", duration=1e9), gm.LimitError, "raise max_duration="),
        (lambda: gm.Model().run("proctolin", max_spikes=10), gm.LimitError, "raise max_spikes="),
        (lambda: gm.Model().run("proctolin", output_step=-1), gm.ConfigError, "output_step=-1"),
        (lambda: gm.Model().run("proctolin", max_steps=0.5), gm.ConfigError, "max_steps="),
    ],
)
def test_every_bad_input_class_raises_its_exception_with_the_rule(make, cls, says):
    with pytest.raises(cls) as e:
        make()
    assert isinstance(e.value, ValueError) and isinstance(e.value, gm.GastricMillError)
    assert says in str(e.value), str(e.value)


def test_progress_is_reported_and_ends_at_one():
    seen = []
    gm.Model().run("proctolin", duration=50.0, progress=seen.append)
    assert seen and seen[-1] == 1.0
    assert all(0.0 <= a <= b <= 1.0 for a, b in zip(seen, seen[1:]))


def test_ctrl_c_stops_a_long_run_within_a_second():
    timer = threading.Timer(0.5, _thread.interrupt_main)
    start = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        gm.Model().run("proctolin", duration=10_000.0, lag_check=False)
    stopped = time.monotonic() - start
    timer.cancel()
    assert stopped < 0.5 + 1.0, f"stopped after {stopped:.2f} s"


def test_the_gil_is_released_during_a_run():
    ticks = [0]
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks[0] += 1

    th = threading.Thread(target=count)
    th.start()
    try:
        before = ticks[0]
        gm.Model().run("proctolin", duration=50.0, lag_check=False)
        during = ticks[0] - before
    finally:
        done.set()
        th.join()
    # A thread holding no GIL-free time would barely move (switch interval 5 ms).
    assert during > 100_000, during


XTASK = os.environ.get("GM_XTASK", "")


@pytest.mark.skipif(not Path(XTASK).is_file(), reason="GM_XTASK not set (run by cargo xtask test)")
def test_the_closed_loop_is_the_command_lines_bit_for_bit(tmp_path):
    import subprocess

    network = str(Path(__file__).resolve().parents[3] / "configs/network/gastric.toml")
    subprocess.run(
        [XTASK, "simulate", "--network", network,
         "--modulator", "proctolin", "--duration", "20", "--no-lag-check", "--out", str(tmp_path)],
        check=True, capture_output=True,
    )
    for closed in (False, True):
        which = "closed" if closed else "open"
        run = gm.Model().run_network(network, closed=closed, modulator="proctolin", duration=20.0, lag_check=False)
        assert run.name == f"gastric-proctolin-{which}"
        with open(tmp_path / run.name / "trajectory.csv", newline="") as f:
            rows = list(csv.reader(f))
        want = np.array([[float(x) for x in r] for r in rows[1:]])
        assert np.array_equal(run.theta, want[:, 1:11]), which
        rates = run.rates
        assert rates["rate_LG"].max() > 1.0 and rates["t"][0] == 0.0
        # Saved, the folder is the command line's (network.csv, figures, view).
        saved = run.save(tmp_path / "py")
        for name in ("trajectory.csv", "network.csv", "figure5.svg", "cycles.svg", "cusp-paths.svg", "view.html"):
            assert (saved / name).read_bytes() == (tmp_path / run.name / name).read_bytes(), (which, name)
    open_ = gm.Model().run_network(closed=False, duration=20.0, lag_check=False)
    assert run.rates is not None and open_.summary != run.summary
    with pytest.raises(gm.InputError, match="modulator"):
        gm.Model().run_network(modulator="caffeine", duration=5.0)


def test_dataframes_and_tqdm_when_installed():
    pd = pytest.importorskip("pandas")
    run = gm.Model().run("proctolin", duration=12.0, lag_check=False)
    df = run.to_pandas()
    assert isinstance(df, pd.DataFrame) and len(df) == len(run.t)
    assert list(df.columns[:3]) == ["t", "y0", "z0"] and np.array_equal(df["medial_y"].to_numpy(), run.cusps[:, 0])
    pytest.importorskip("tqdm")
    again = gm.Model().run("proctolin", duration=12.0, lag_check=False, progress=True)
    assert np.array_equal(again.theta, run.theta)


def test_a_progress_bar_counts_simulated_seconds_under_the_label_as_given(capsys):
    pytest.importorskip("tqdm")
    gm.Model().run({"LG": [0.5, 0.6, 0.7]}, name="lgOnly", duration=3.0, lag_check=False, progress=True)
    err = capsys.readouterr().err
    # tqdm's final state: 3 of 3 simulated seconds, in s, labelled as given.
    assert "lgOnly" in err and "3.0/3.0" in err and "s/s" in err, err


@needs_runs
@pytest.mark.parametrize("preset", ["spontaneous", "proctolin"])
def test_a_saved_run_is_the_folder_the_command_line_writes(preset, tmp_path):
    import json

    folder = gm.Model().run(preset, lag_check=False).save(tmp_path)
    assert folder == tmp_path / preset
    want = RUNS / preset
    names = sorted(p.name for p in want.iterdir())
    assert sorted(p.name for p in folder.iterdir()) == names
    for name in names:
        if name == "run.json":
            a, b = json.loads((folder / name).read_text()), json.loads((want / name).read_text())
            a.pop("wall_time_s"), b.pop("wall_time_s")
            assert a == b
        else:
            assert (folder / name).read_bytes() == (want / name).read_bytes(), name
    # Saved again over itself: replaced whole, nothing left beside it.
    gm.Model().run(preset, duration=3.0, lag_check=False).save(tmp_path)
    assert json.loads((folder / "run.json").read_text())["duration"] == 3.0
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith(".")) == [preset]
    assert not [p for p in tmp_path.iterdir() if ".tmp-" in p.name or ".old-" in p.name]


def test_saving_where_nothing_can_be_written_raises_output_error(tmp_path):
    run = gm.Model().run("proctolin", duration=2.0, lag_check=False)
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    with pytest.raises(gm.OutputError, match="a-file"):
        run.save(blocker / "out")
    assert blocker.read_text() == "not a folder"
    # A name that is not a folder name is refused before anything is written.
    bad = gm.Model().run({"GM": [0.5, 0.6, 0.7]}, name="../escape", duration=1.0)
    with pytest.raises(gm.ConfigError, match="folder name"):
        bad.save(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]


def test_no_message_names_a_command_line_flag():
    for make in [
        lambda: gm.Model().run("proctolin", output_step=1e-7),
        lambda: gm.Model().run("proctolin", duration=1e9),
        lambda: gm.Model().run("proctolin", max_spikes=10),
        lambda: gm.Model().run({"GM": np.arange(20.0)}, max_spikes=10),
    ]:
        with pytest.raises(gm.GastricMillError) as e:
            make()
        assert "--" not in str(e.value), str(e.value)


def test_a_huge_spike_table_is_refused_before_it_is_converted():
    # Counted from the arrays' sizes before any is converted to a list.
    times = np.arange(10_000_001, dtype=float) * 1e-4
    with pytest.raises(gm.LimitError, match="more than 5000000 spikes.*max_spikes="):
        gm.Model().run({"GM": times})


def test_output_step_sets_the_rows():
    run = gm.Model().run("proctolin", duration=2.0, lag_check=False, output_step=0.05)
    assert len(run.t) == 41 and abs(run.t[1] - 0.05) < 1e-12


def test_the_solver_settings_are_the_command_lines():
    # RK4's step, as --dt: 2 s at 0.5 ms are 4000 steps.
    run = gm.Model().run("proctolin", duration=2.0, lag_check=False, integrator="rk4", dt=5e-4)
    assert run.record["steps"] == 4000
    # The tolerances, as --rtol and --atol: a tighter one takes more steps.
    loose, tight = (
        gm.Model().run("proctolin", duration=10.0, lag_check=False, integrator="rosenbrock", rtol=r, atol=r)
        for r in (1e-3, 1e-6)
    )
    assert tight.record["steps"] > 2 * loose.record["steps"]
    for bad, says in [({"rtol": -1.0}, "rtol=-1"), ({"dt": 0.0, "integrator": "rk4"}, "dt=0"), ({"atol": float("nan")}, "atol=NaN")]:
        with pytest.raises(gm.ConfigError, match=says):
            gm.Model().run("proctolin", duration=1.0, lag_check=False, **bad)


def test_save_never_replaces_a_folder_it_did_not_write(tmp_path):
    run = gm.Model().run("proctolin", duration=2.0, lag_check=False)
    mine = tmp_path / "proctolin"
    (mine / "sub").mkdir(parents=True)
    (mine / "sub" / "notes.txt").write_text("mine")
    with pytest.raises(gm.OutputError, match="did not write"):
        run.save(tmp_path)
    assert (mine / "sub" / "notes.txt").read_text() == "mine"
    # Its own folder it replaces, marked as a run folder.
    out = run.save(tmp_path / "runs")
    run.save(tmp_path / "runs")
    assert (out / ".gastric-mill-output").read_text().count('kind = "run"') == 1
