"""Generated hostile inputs to every Python entry point, with a fixed seed
(the same cases every run): each call returns, or raises a
gastric_mill.GastricMillError (never a TypeError, KeyError or a panic from
the bindings), and nothing is written outside the folder given to it."""

import os
import random
from pathlib import Path

import numpy as np
import pytest

import gastric_mill as gm

ROOT = Path(__file__).resolve().parents[3]

VALUES = ["0", "-1.0", "nan", "inf", "1e300", "1e-300", '""', '".."', "[1, 2]", "[]", "true",
          '"x"\n[extra]\ny = 1', "0.5", "3", "12.0", "2000000000"]
JUNK = ["\ufeff", "\0", "[[", "é", "\r\n", "\x7f\x1b"]


def mutated(rng: random.Random, text: str) -> str:
    """A key's value replaced, a key renamed, a line dropped, bytes inserted,
    or (one time in three) nothing."""
    lines = text.splitlines()
    k = rng.randrange(len(lines))
    how = rng.randrange(6)
    if how == 0 and "=" in lines[k]:
        lines[k] = lines[k].split("=", 1)[0] + "= " + rng.choice(VALUES)
    elif how == 1:
        lines[k] = lines[k].replace("=", "x =", 1)
    elif how == 2:
        del lines[k]
    elif how == 3:
        lines[k] = rng.choice(JUNK) + lines[k]
    return "\n".join(lines)


def spike_value(rng: random.Random):
    """Spike times of one cell: valid, empty, unsorted, non-finite, complex, text, nested."""
    choice = rng.randrange(9)
    if choice == 0:
        return np.array([])
    if choice == 1:
        return np.array([2.0, 1.0])
    if choice == 2:
        return np.array([np.nan, 1.0])
    if choice == 3:
        return np.array([1.0 + 1j])
    if choice == 4:
        return ["a", "b"]
    if choice == 5:
        return [[0.5, 1.0], [0.7]]
    if choice == 6:
        return {"1": np.array([0.5, 1.5]), 2: [3.0]}
    return np.sort(np.array([rng.uniform(0.0, 10.0) for _ in range(rng.randrange(1, 30))]))


def spike_input(rng: random.Random):
    names = ["GM", "LG", "DG", "MG", "gm", "", "XX", 3]
    return {rng.choice(names): spike_value(rng) for _ in range(rng.randrange(0, 4))}


def run_kwargs(rng: random.Random) -> dict:
    out = {"lag_check": False}
    for key, values in [
        ("duration", [None, 3.0, 0.0, -1.0, float("nan"), 1e12]),
        ("output_step", [None, None, 0.05, 1e-9, -1.0]),
        ("integrator", [None, None, "rosenbrock", "bogus"]),
        ("max_spikes", [None, None, 10, 0]),
        ("max_steps", [None, None, 100, 2.5]),
    ]:
        v = rng.choice(values)
        if v is not None:
            out[key] = v
    if out.get("duration") is None:
        out["duration"] = 3.0
    return out


def case(rng: random.Random, tmp: Path):
    """One call, as a function of nothing."""
    kind = rng.randrange(7)
    if kind == 0:
        spikes = spike_input(rng)
        kw = run_kwargs(rng)
        return "run(spikes)", lambda: gm.Model().run(spikes, **kw)
    if kind == 1:
        kw = run_kwargs(rng)
        preset = rng.choice(["proctolin", "spontaneous", "nope", ""])
        return "run(preset)", lambda: gm.Model().run(preset, **kw)
    if kind == 2:
        path = rng.choice(["muscles.gm1.v0", "model.drive.f_ref_hz", "muscles.gm9.v0", "nowhere.x", "muscles..v0"])
        value = rng.choice(VALUES)
        return "Model(set=)", lambda: gm.Model(set=[f"{path}={value}"])
    if kind == 3:
        p = tmp / "p.toml"
        p.write_text(mutated(rng, (ROOT / "configs/patterns/proctolin.toml").read_text()))
        return "run(pattern file)", lambda: gm.Model().run(p, duration=3.0, lag_check=False)
    if kind == 4:
        p = tmp / "e.toml"
        p.write_text(mutated(rng, (ROOT / "configs/isometric/gm1_20hz.toml").read_text()))
        return "isometric", lambda: gm.isometric(p)
    if kind == 5:
        p = tmp / "s.toml"
        p.write_text(mutated(rng, 'name = "s"\npattern = "proctolin"\nduration = 4.0\ndesign = "lhs"\n'
                                  'samples = 4\nseed = 1\n[[parameter]]\npath = "muscles.gm1.v0"\n'
                                  'factor = [0.8, 1.25]\n'))
        analyse = rng.random() < 0.5
        return "sweep", (lambda: gm.sensitivity(p)) if analyse else (lambda: gm.sweep(p))
    trace = {
        "tension": rng.choice([np.zeros(100), np.full(100, np.nan), np.linspace(0, 50, 100), np.array([])]),
        rng.choice(["dt", "t", "nope"]): rng.choice([0.01, -1.0, np.linspace(0, 1, 100)]),
        "muscle_length": rng.choice([12.0, -1.0, float("nan")]),
        "frequency_hz": rng.choice([20.0, 1e7, 0.0]),
        "train_start": 0.1,
        "train_stop": rng.choice([0.5, 100.0]),
    }
    config = ROOT / "configs/fit/gm1.toml"
    return "fit_gm1(arrays)", lambda: gm.fit_gm1([trace], config, set={"experiment.starts": 1, "experiment.max_iterations": 2})


def listing(d: Path) -> set:
    return {p for p in d.rglob("*")}


@pytest.mark.parametrize("seed", range(60))
def test_generated_calls_return_or_raise_a_named_error(seed, tmp_path, monkeypatch):
    rng = random.Random(1000 + seed)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    name, call = case(rng, tmp_path)
    before = listing(tmp_path)
    try:
        call()
    except gm.GastricMillError as e:
        assert str(e), name
    except BaseException as e:  # noqa: BLE001 - anything else is the defect looked for
        pytest.fail(f"{name}: {type(e).__name__}: {e}")
    # Nothing written beside the inputs (these calls write no files).
    assert listing(tmp_path) == before, name
