"""The gm1 fit from Python: the report `cargo xtask fit-gm1` writes as fit.json."""

import json
import os
import subprocess
from pathlib import Path

import pytest

import gastric_mill as gm

ROOT = Path(__file__).resolve().parents[3]
XTASK = os.environ.get("GM_XTASK", "")


@pytest.mark.skipif(not Path(XTASK).is_file(), reason="GM_XTASK not set (run by cargo xtask test)")
def test_the_fit_is_the_command_lines(tmp_path):
    data, config = ROOT / "fixtures" / "gm1", ROOT / "configs" / "fit" / "gm1.toml"
    calls = []
    report = gm.fit_gm1(data, config, progress=lambda *a: calls.append(a))
    subprocess.run([XTASK, "fit-gm1", "--data", str(data), "--config", str(config), "--out", str(tmp_path / "fit")],
                   check=True, capture_output=True, cwd=ROOT)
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
    subprocess.run([XTASK, "isometric", str(path), "--out", str(out)], check=True, capture_output=True, cwd=ROOT)
    lines = out.read_text().strip().splitlines()
    assert lines[0].split(",") == list(cols)
    want = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    for i, name in enumerate(cols):
        assert np.array_equal(cols[name], want[:, i]), name
    with pytest.raises(gm.ConfigError, match="protocol"):
        gm.isometric(ROOT / "configs" / "isometric" / "stein2006.toml")
