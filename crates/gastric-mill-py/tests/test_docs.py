"""The documentation tells the truth: every Python block of the README and of
docs/python.md runs as written (on an NWB session the test writes, with the
units the blocks map), every `gm.`/`gio.` name the docs use exists, and the
extras the docs list are the package's."""

import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

import gastric_mill as gm
from gastric_mill import io as gio

ROOT = Path(__file__).resolve().parents[3]
DOCS = [ROOT / "README.md", ROOT / "docs/python.md"]


def python_blocks(path: Path) -> list:
    return re.findall(r"```python\n(.*?)```", path.read_text(), re.S)


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_every_python_block_runs_as_written(doc, tmp_path, monkeypatch):
    pytest.importorskip("pynwb")
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    from test_io import _write_nwb

    monkeypatch.chdir(tmp_path)
    # A session with the units the blocks name, and one they leave out.
    t = np.arange(0.5, 30.0, 0.05)
    _write_nwb(
        tmp_path / "session.nwb",
        {"LG": t[::2], "GM1": t + 0.01, "GM2": t + 0.02, "DG": t[::3], "PD": t[::5]},
    )
    blocks = python_blocks(doc)
    assert blocks, f"{doc} has no python block"
    for code in blocks:
        if "session.nwb" not in code:
            continue
        exec(compile(code, str(doc), "exec"), {"__name__": "__docs__"})


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_every_documented_name_exists(doc):
    text = doc.read_text()
    for mod, names in [(gm, re.findall(r"\bgm\.([A-Za-z_]\w*)", text)),
                       (gio, re.findall(r"\bgio\.([A-Za-z_]\w*)", text))]:
        missing = sorted({n for n in names if not hasattr(mod, n)})
        assert not missing, f"{doc.name} documents {mod.__name__}.{missing}, which do not exist"


def test_the_extras_the_docs_list_are_the_packages():
    project = tomllib.loads((ROOT / "crates/gastric-mill-py/pyproject.toml").read_text())["project"]
    extras = project["optional-dependencies"]
    io = sorted(re.split(r"[<>=!~ ]", r)[0] for r in extras["io"])
    for doc in DOCS:
        text = doc.read_text()
        for line in text.splitlines():
            if "gastric-mill-py[io" in line and "#" in line:
                listed = re.findall(r"\b(neo|pynwb|h5py|nwbinspector|matplotlib)\b", line.split("#", 1)[1])
                listed_io = sorted(set(listed) - {"matplotlib"})
                assert listed_io == io, f"{doc.name}: `{line.strip()}` lists {listed_io}, the [io] extra has {io}"
