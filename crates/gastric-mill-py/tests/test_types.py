"""The package's types are true: the extension's stubs match the module
(mypy.stubtest), the package type-checks (mypy), and the typed results are
the records of run.json."""

import subprocess
import sys

import pytest

import gastric_mill as gm

def _mypy(cwd, *args):
    """mypy on the installed package, from an empty folder (so that nothing
    beside it shadows a module)."""
    pytest.importorskip("mypy")
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=600)


def test_the_extension_stubs_match_the_module(tmp_path):
    r = _mypy(tmp_path, "mypy.stubtest", "gastric_mill._core")
    assert r.returncode == 0, r.stdout + r.stderr


def test_the_package_type_checks(tmp_path):
    r = _mypy(tmp_path, "mypy", "--ignore-missing-imports", "--cache-dir", str(tmp_path / ".mypy"), "-p", "gastric_mill")
    assert r.returncode == 0, r.stdout + r.stderr


def test_summary_and_cycles_are_typed_and_are_run_json():
    run = gm.Model().run("proctolin", duration=30.0, lag_check=False)
    s, rec = run.summary, run.record
    assert isinstance(s, gm.Summary) and s == rec["summary"] and s.to_dict() == rec["summary"]
    assert s.forward_while_closed == rec["summary"]["forward_while_closed"] == s["forward_while_closed"]
    assert isinstance(s.cycles, int) and len(s) == len(rec["summary"])
    cycles = run.cycles
    assert all(isinstance(c, gm.Cycle) for c in cycles) and len(cycles) == len(rec["cycles"])
    for k, (c, want) in enumerate(zip(cycles, rec["cycles"])):
        d = c.to_dict()
        assert d.pop("steady") == (k > 0) == c.steady and d == want
        assert c.kind == want["class"] == c["class"]
    with pytest.raises(AttributeError):
        s.gap_open = 0.0  # results are read only
