"""`gm.infer`: the inference of `cargo xtask infer` as arrays, resumable
from its checkpoint file, errors by class (docs/inverse.md)."""

import re
from pathlib import Path

import numpy as np
import pytest

import gastric_mill as gm

ROOT = Path(__file__).resolve().parents[3]


def _config(tmp_path: Path, budget: int = 100000) -> Path:
    """The shipped example, shrunk: 4 s runs, 10 particles, its first 4 s of target."""
    lines = (ROOT / "fixtures/inverse/proctolin-target.csv").read_text().splitlines()
    keep = [l for l in lines if l.startswith("#") or l.startswith("t,") or float(l.split(",")[0]) <= 4.0]
    (tmp_path / "short.csv").write_text("\n".join(keep) + "\n")
    text = (ROOT / "configs/inverse/proctolin.toml").read_text()
    out = []
    for line in text.splitlines():
        if line.startswith("file = "):
            line = 'file = "short.csv"'
        elif line.startswith("duration = "):
            line = "duration = 4.0"
        elif line.startswith("particles = "):
            line = "particles = 10"
        elif line.startswith("max_simulations = "):
            line = f"max_simulations = {budget}"
        out.append(line)
    p = tmp_path / "i.toml"
    p.write_text("\n".join(out) + "\n")
    return p


def test_a_posterior_comes_back_as_arrays_and_resumes_from_its_checkpoint(tmp_path):
    cfg = _config(tmp_path)
    whole = gm.infer(cfg)
    names = [m for m in whole.marginals["name"]]
    assert names[0] == "pattern.period" and len(names) == 6
    assert whole.samples.shape == (10,) and "log_likelihood" in whole.samples.dtype.names
    assert whole.correlations.shape == (6, 6)
    assert np.allclose(np.diag(whole.correlations), 1.0)
    assert "| pattern.period |" in whole.report
    # This call's runs: some stopped early (the same particles), and less
    # model time than every run to its end.
    duration = float(re.search(r"^duration = ([0-9.]+)", cfg.read_text(), re.M).group(1))
    assert 0 < whole.raw["stopped_early"] < whole.raw["simulations"]
    assert 0 < whole.raw["simulated_s"] < whole.raw["simulations"] * duration
    # Stopped by the progress callback after stage 2, then resumed from the file.
    cp = tmp_path / "cp.json"

    class Stop(Exception):
        pass

    def stop(stage, beta, sims):
        if stage == 2:
            raise Stop()

    with pytest.raises(Stop):
        gm.infer(cfg, checkpoint=cp, progress=stop)
    assert cp.is_file()
    seen = []
    resumed = gm.infer(cfg, checkpoint=cp, progress=lambda *a: seen.append(a))
    assert seen[0][0] == 3  # the first stage after the checkpoint
    for n in names:
        assert np.array_equal(resumed.samples[n], whole.samples[n])


def test_bad_inference_files_raise_config_errors_by_name(tmp_path):
    cfg = _config(tmp_path)
    cfg.write_text(cfg.read_text().replace("noise_mm = 0.05", "noise_mm = -1"))
    with pytest.raises(gm.ConfigError, match="noise_mm"):
        gm.infer(cfg)
    cfg = _config(tmp_path, budget=30)
    with pytest.raises(gm.RunError, match="budget of 30 simulations"):
        gm.infer(cfg)


def test_an_abc_file_gives_the_compatible_set_with_its_distances(tmp_path):
    """Example 2 shrunk: which lateral closer bursts give squeeze."""
    text = (ROOT / "configs/inverse/squeeze.toml").read_text()
    text = text.split("[[parameter]]")[0]
    text = text.replace("particles = 200", "particles = 16").replace("max_moves = 10", "max_moves = 3")
    text += (
        '[[parameter]]\npath = "pattern.neurons.LG.onset"\nrange = [0.0, 0.9]\nsource = "assumed (test)"\n\n'
        '[[parameter]]\npath = "pattern.neurons.LG.duty"\nrange = [0.15, 0.7]\nsource = "assumed (test)"\n'
    )
    cfg = tmp_path / "squeeze.toml"
    cfg.write_text(text)
    levels = []
    res = gm.infer(cfg, progress=lambda stage, level, sims: levels.append(level))
    assert res.raw["method"] == "abc" and res.raw["target"] == "chewing"
    assert res.samples.shape == (16,) and np.all(res.samples["distance"] <= 1.0)
    assert levels[0] == float("inf") and levels[-1] == 1.0
    assert list(res.raw["tolerances"]) == levels[1:]  # each stage's, as its progress said
    assert 0.0 < res.raw["compatible_share"] < 0.5
    assert "Compatible set by ABC-SMC" in res.report
    assert list(res.marginals["name"]) == ["pattern.neurons.LG.onset", "pattern.neurons.LG.duty"]
