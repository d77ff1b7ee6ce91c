"""Sweeps from Python: the rows of `cargo xtask sweep`, on all cores, as a
structured array; errors and Ctrl-C as for a run."""

import _thread
import os
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import gastric_mill as gm

XTASK = os.environ.get("GM_XTASK", "")

SWEEP = """name = "tiny"
pattern = "proctolin"
duration = {duration}
design = "lhs"
samples = {samples}
seed = 7
[solver]
integrator = "rosenbrock"
dt = 0.001
rtol = 2e-4
atol = 2e-4
h_max = 0.05
output_step = 0.01
[[parameter]]
path = "muscles.gm1.f_max"
range = [150.0, 250.0]
source = "assumed (test)"
[[parameter]]
path = "pattern.neurons.LG.duty"
range = [0.3, 0.6]
source = "assumed (test)"
"""


def write(tmp_path, samples=12, duration=20.0):
    p = tmp_path / "tiny.toml"
    p.write_text(SWEEP.format(samples=samples, duration=duration))
    return p


@pytest.mark.skipif(not Path(XTASK).is_file(), reason="GM_XTASK not set (run by cargo xtask test)")
def test_a_sweep_gives_the_command_lines_rows(tmp_path):
    path = write(tmp_path)
    table = gm.sweep(path, progress=lambda f: None)
    subprocess.run([XTASK, "sweep", str(path), "--out", str(tmp_path / "out")], check=True, capture_output=True)
    lines = (tmp_path / "out" / "tiny.csv").read_text().strip().splitlines()
    header, rows = lines[0], sorted(lines[1:], key=lambda r: int(r.split(",")[0]))
    assert list(table.dtype.names) == header.split(",")
    assert len(table) == 12 and list(table["run"]) == list(range(12))
    assert table["complete"].dtype == bool and table["muscles.gm1.f_max"].dtype == float
    # Types by the column, not by the values: counts are float, NaN where absent.
    assert table["run"].dtype == np.int64 and table["cycles"].dtype == float
    assert table["error"].dtype == object and table["plan"].dtype == object
    # Every cell, as the results file has it (an empty one NaN here).
    for rec, line in zip(table, rows):
        for name, w in zip(header.split(","), line.split(",")):
            v = rec[name]
            kind = table.dtype[name].kind
            number = lambda: (np.isnan(v) if w == "" else float(w) == v)
            got = {"f": number, "i": lambda: int(w) == v, "b": lambda: (w == "true") == v}
            assert got.get(kind, lambda: str(v) == w)(), (name, w, v)
    # One thread gives the same rows as all cores.
    one = gm.sweep(path, threads=1)
    assert np.array_equal(one["forward_while_closed"], table["forward_while_closed"])


def test_runs_without_metrics_leave_the_columns_numbers(tmp_path):
    # 2 s runs have no steady cycle: every chewing metric is absent.
    table = gm.sweep(write(tmp_path, samples=3, duration=2.0))
    for name in ("forward_excursion", "cut_and_grind", "squeeze"):
        assert table[name].dtype == float and np.all(np.isnan(table[name])), name
    assert table["complete"].dtype == bool and table["steps"].dtype == float


def test_sweep_errors_name_the_file(tmp_path):
    with pytest.raises(gm.ConfigError, match="cannot read"):
        gm.sweep(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text(SWEEP.format(samples=4, duration=20.0).replace("gm1.f_max", "gm1.nope"))
    with pytest.raises(gm.ConfigError, match="nope"):
        gm.sweep(bad)


def test_ctrl_c_stops_a_sweep(tmp_path):
    path = write(tmp_path, samples=400, duration=120.0)
    timer = threading.Timer(0.5, _thread.interrupt_main)
    start = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        gm.sweep(path)
    timer.cancel()
    # The runs under way finish (each well under a second here).
    assert time.monotonic() - start < 0.5 + 2.0


def test_ctrl_c_keeps_the_finished_runs_in_e_partial_and_in_the_results_file(tmp_path):
    path = write(tmp_path, samples=400, duration=60.0)
    out = tmp_path / "tiny.csv"
    timer = threading.Timer(2.0, _thread.interrupt_main)
    timer.start()
    with pytest.raises(KeyboardInterrupt) as e:
        gm.sweep(path, out=out)
    timer.cancel()
    partial = e.value.partial
    assert 0 < len(partial) < 400 and partial["complete"].dtype == bool
    lines = out.read_text().splitlines()
    # The file holds the same rows, in run order, ready for a resume.
    assert len(lines) == 1 + len(partial)
    assert [int(r.split(",")[0]) for r in lines[1:]] == list(partial["run"])
    assert list(partial["run"]) == sorted(partial["run"])


def test_a_results_file_is_resumed_not_overwritten(tmp_path):
    path = write(tmp_path, samples=8, duration=12.0)
    out = tmp_path / "r" / "tiny.csv"
    whole = gm.sweep(path, out=out)
    text = out.read_text()
    with pytest.raises(gm.OutputError, match="resume=True"):
        gm.sweep(path, out=out)
    assert out.read_text() == text
    lines = text.splitlines(keepends=True)
    # Three rows lost and a line cut short, as a killed writer leaves it.
    out.write_text("".join(lines[:5]) + lines[5][:10])
    counted = []
    with pytest.warns(UserWarning, match="an unfinished last line dropped"):
        again = gm.sweep(path, out=out, resume=True, progress=counted.append)
    assert out.read_text() == text
    assert again.dtype == whole.dtype and counted[-1] == 1.0
    assert all(repr(again[n].tolist()) == repr(whole[n].tolist()) for n in whole.dtype.names)


def test_a_sweep_bar_counts_runs(tmp_path, capsys):
    pytest.importorskip("tqdm")
    gm.sweep(write(tmp_path, samples=3, duration=5.0), progress=True)
    err = capsys.readouterr().err
    assert "tiny" in err and "3/3" in err and "runs" in err, err


@pytest.mark.skipif(not Path(XTASK).is_file(), reason="GM_XTASK not set (run by cargo xtask test)")
def test_sensitivity_gives_the_indices_of_sweep_analyse(tmp_path):
    path = write(tmp_path, samples=16, duration=12.0)
    results, indices = gm.sensitivity(path, metrics=["forward_while_closed", "gap_closed"])
    out = tmp_path / "out"
    for args in (["sweep", str(path)], ["sweep", "analyse", str(path), "--metric", "forward_while_closed",
                                        "--metric", "gap_closed"]):
        subprocess.run([XTASK, *args, "--out", str(out)], check=True, capture_output=True)
    lines = (out / "tiny-indices.csv").read_text().strip().splitlines()
    assert list(indices.dtype.names) == lines[0].split(",")
    assert len(indices) == len(lines) - 1 > 0
    for rec, line in zip(indices, lines[1:]):
        cells = line.split(",")
        assert list(rec.tolist())[:3] == cells[:3], line
        # Bit for bit; an interval the method does not give (a p-value's) is
        # an empty cell there and NaN here.
        got, want = list(rec.tolist())[3:], [float(c) if c else float("nan") for c in cells[3:]]
        assert all(a == b or (np.isnan(a) and np.isnan(b)) for a, b in zip(got, want)), line
    assert len(results) == 16 and set(indices["parameter"]) == {"muscles.gm1.f_max", "pattern.neurons.LG.duty"}
    with pytest.raises(gm.GastricMillError, match="nope"):
        gm.sensitivity(path, metrics=["nope"])


def test_local_sensitivities_are_the_elasticities_of_each_parameter(tmp_path):
    path = write(tmp_path, samples=2, duration=12.0)
    table = gm.local_sensitivity(path, step=0.02)
    assert list(table["parameter"]) == ["muscles.gm1.f_max", "pattern.neurons.LG.duty"]
    assert list(table.dtype.names)[2:] == ["forward_excursion", "gap_closed", "closure_phase", "forward_while_closed"]
    assert np.all(np.isfinite(table["forward_while_closed"]))
    assert table["base"][1] > 0
    with pytest.raises(gm.GastricMillError, match="step"):
        gm.local_sensitivity(path, step=2.0)


def test_sensitivity_refuses_a_grid_or_a_bad_metric_before_any_run(tmp_path):
    grid = tmp_path / "grid.toml"
    grid.write_text(
        'name = "grid"\npattern = "proctolin"\nduration = 5.0\ndesign = "grid"\n'
        '[[parameter]]\npath = "muscles.gm1.v0"\nvalues = [4.0, 5.0]\n'
    )
    seen = []
    with pytest.raises(gm.ConfigError, match="a grid has none"):
        gm.sensitivity(grid, progress=seen.append)
    with pytest.raises(gm.ConfigError, match="numeric results column"):
        gm.sensitivity(write(tmp_path, samples=4, duration=5.0), metrics=["error"], progress=seen.append)
    assert seen == [], "runs were started before the refusal"
