"""The gm1 fit from Python: the report `cargo xtask fit-gm1` writes as fit.json."""

import json
import os
import subprocess
from pathlib import Path

import pytest

import gastric_mill as gm

ROOT = Path(__file__).resolve().parents[3]
XTASK = os.environ.get("GM_XTASK", "")


def xtask(*args) -> None:
    """Runs the command line (`cargo xtask ARGS`) in the repository."""
    subprocess.run([XTASK, *map(str, args)], check=True, capture_output=True, cwd=ROOT)


@pytest.mark.skipif(not Path(XTASK).is_file(), reason="GM_XTASK not set (run by cargo xtask test)")
def test_the_fit_is_the_command_lines(tmp_path):
    data, config = ROOT / "fixtures" / "gm1", ROOT / "configs" / "fit" / "gm1.toml"
    calls = []
    report = gm.fit_gm1(data, config, progress=lambda *a: calls.append(a))
    xtask("fit-gm1", "--data", data, "--config", config, "--out", tmp_path / "fit")
    want = json.loads((tmp_path / "fit" / "fit.json").read_text())
    assert {k: v for k, v in report.items() if k not in ("warnings", "problems")} == want
    assert report["problems"] == [] and report["converged"]
    assert all(len(c) == 3 for c in calls)


def test_fit_errors_name_the_file(tmp_path):
    with pytest.raises(gm.InputError, match="manifest.toml"):
        gm.fit_gm1(tmp_path, ROOT / "configs" / "fit" / "gm1.toml")
    with pytest.raises(gm.ConfigError, match="nope"):
        gm.fit_gm1(ROOT / "fixtures" / "gm1", ROOT / "configs" / "fit" / "gm1.toml", set={"experiment.nope": 1})


@pytest.mark.skipif(not Path(XTASK).is_file(), reason="GM_XTASK not set (run by cargo xtask test)")
def test_an_isometric_experiment_is_the_command_lines_csv(tmp_path):
    import numpy as np

    path = ROOT / "configs" / "isometric" / "gm1_20hz.toml"
    cols = gm.isometric(path)
    out = tmp_path / "iso.csv"
    xtask("isometric", path, "--out", out)
    lines = out.read_text().strip().splitlines()
    assert lines[0].split(",") == list(cols)
    want = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    for i, name in enumerate(cols):
        assert np.array_equal(cols[name], want[:, i]), name
    with pytest.raises(gm.ConfigError, match="isometric_protocol"):
        gm.isometric(ROOT / "configs" / "isometric" / "stein2006.toml")


@pytest.mark.skipif(not Path(XTASK).is_file(), reason="GM_XTASK not set (run by cargo xtask test)")
def test_a_protocol_is_the_command_lines_peaks_and_traces(tmp_path):
    import csv

    import numpy as np

    path = ROOT / "configs" / "isometric" / "morris_hooper1997.toml"
    runs = gm.isometric_protocol(path)
    out = tmp_path / "p"
    xtask("isometric", path, "--out", out)
    with open(out / "peaks.csv", newline="") as f:
        peaks = list(csv.DictReader(f))
    got = [(r["variant"], r["label"], k, p, a) for r in runs for k, (p, a) in enumerate(zip(r["peaks_mN"], r["active_mN"]))]
    assert len(got) == len(peaks) > 0
    for (variant, label, k, p, a), row in zip(got, peaks):
        assert (variant, label, str(k + 1)) == (row["variant"], row["run"], row["train"])
        assert p == float(row["peak_mN"]) and a == float(row["active_mN"])  # bit for bit
    with open(out / "traces.csv", newline="") as f:
        first = [row for row in csv.DictReader(f) if row["variant"] == runs[0]["variant"] and row["run"] == runs[0]["label"]]
    assert np.allclose(runs[0]["tension"], [float(r["tension"]) for r in first], atol=5e-7)  # the CSV's 6 decimals
    with pytest.raises(gm.LimitError, match="10\\^6"):
        gm.isometric_protocol(path, set={"experiment.rest": 1e4, "experiment.protocol.spikes": list(range(1, 51))})


def _fixture_traces():
    """The synthetic gm1 fixtures as arrays, read with the csv module."""
    import csv

    import tomllib

    root = ROOT / "fixtures" / "gm1"
    manifest = tomllib.loads((root / "manifest.toml").read_text())
    traces = []
    for e in manifest["trace"]:
        with open(root / e["file"], newline="") as f:
            rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))]
        head, rows = rows[0], rows[1:]
        t = [float(r[head.index("time")]) for r in rows]
        tension = [float(r[head.index("tension")]) for r in rows]
        traces.append({"t": t, "tension": tension, "name": e["file"][:-4],
                       **{k: e[k] for k in ("muscle_length", "frequency_hz", "train_start", "train_stop")}})
    return traces


QUICK = {"experiment.starts": 1, "experiment.max_iterations": 2}


def test_the_fit_on_arrays_is_the_fit_on_the_folder():
    config = ROOT / "configs" / "fit" / "gm1.toml"
    folder = gm.fit_gm1(ROOT / "fixtures" / "gm1", config, set=QUICK)
    arrays = gm.fit_gm1(_fixture_traces(), config, set=QUICK)
    assert arrays["estimates"] == folder["estimates"]
    assert arrays["sigma"] == folder["sigma"]
    # dt instead of t: the same samples.
    one = _fixture_traces()[:3]
    for tr in one:
        tr["dt"] = tr["t"][1] - tr["t"][0]
        del tr["t"]
    gm.fit_gm1(one, config, set=QUICK)


@pytest.mark.parametrize("change, says", [
    (lambda tr: tr.update(frequency_hz=-5.0), "trace[0].frequency_hz"),
    (lambda tr: tr.update(tension=tr["tension"][:-1]), "'t' has"),
    (lambda tr: tr.update(colour="red"), "unknown key 'colour'"),
    (lambda tr: tr.pop("train_stop"), "missing 'train_stop'"),
    (lambda tr: tr["tension"].__setitem__(5, float("nan")), "not a finite number"),
])
def test_bad_arrays_are_refused_naming_the_trace_and_the_rule(change, says):
    import numpy as np

    traces = _fixture_traces()
    for tr in traces:
        tr["tension"] = list(np.asarray(tr["tension"]))
    change(traces[0])
    with pytest.raises(gm.InputError, match=says.replace("(", r"\(").replace("[", r"\[").replace(".", r"\.")):
        gm.fit_gm1(traces, ROOT / "configs" / "fit" / "gm1.toml", set=QUICK)


def test_ctrl_c_stops_a_fit_within_a_second():
    import _thread
    import threading
    import time

    timer = threading.Timer(0.5, _thread.interrupt_main)
    start = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        gm.fit_gm1(ROOT / "fixtures" / "gm1", ROOT / "configs" / "fit" / "gm1.toml")
    stopped = time.monotonic() - start
    timer.cancel()
    assert stopped < 0.5 + 1.0, f"stopped after {stopped:.2f} s"
