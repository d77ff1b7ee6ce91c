"""In a notebook a run shows itself: `Run._repr_html_` and `gm.view` embed
the run's 3-D view (the page `view.html` is, byte for byte), and the example
notebook examples/python/gastric-mill.ipynb runs as shipped (nbclient)."""

import html
import re
from pathlib import Path

import pytest

import gastric_mill as gm

ROOT = Path(__file__).resolve().parents[3]
NOTEBOOK = ROOT / "examples/python/gastric-mill.ipynb"


def _page(frame_html: str) -> str:
    """The page inside an iframe's srcdoc."""
    m = re.fullmatch(r'<iframe srcdoc="(.*?)" style=.*</iframe>', frame_html, re.S)
    assert m, frame_html[:200]
    return html.unescape(m.group(1))


def test_a_run_shows_the_page_its_folder_holds(tmp_path):
    run = gm.Model().run("proctolin", duration=12.0, lag_check=False)
    page = run.view_html()
    assert (run.save(tmp_path) / "view.html").read_text() == page
    assert _page(run._repr_html_()) == page


def test_two_runs_side_by_side_and_saved(tmp_path):
    model = gm.Model()
    a = model.run("spontaneous", duration=12.0, lag_check=False)
    b = model.run("proctolin", duration=12.0, lag_check=False)
    pair = gm.view(a, b)
    page = _page(pair._repr_html_())
    assert page == pair.html and "spontaneous vs proctolin" in page
    assert page != a.view_html() and len(page) > len(a.view_html())
    assert pair.save(tmp_path / "pair.html").read_text() == page
    with pytest.raises(gm.InputError, match="one or more runs"):
        gm.view()


def test_the_example_notebook_runs_as_shipped(tmp_path):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    pytest.importorskip("matplotlib")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    # Shipped without outputs (the pages are megabytes).
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code")
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    code = [c for c in nb.cells if c.cell_type == "code"]

    def outputs(cell, kind):
        return [o["data"][kind] for o in cell.outputs if kind in o.get("data", {})]

    shown = [outputs(c, "text/html") for c in code]
    titles = [re.search(r"<title>(.*?)</title>", _page(h)).group(1) for hs in shown for h in hs]
    single, pair = "proctolin" in titles, "spontaneous vs proctolin" in titles
    assert single and pair, "the run and the pair show their 3-D views"
    assert any(outputs(c, "image/png") for c in code), "the matplotlib figure is drawn"
    printed = "".join(o.get("text", "") for c in code for o in c.outputs)
    assert "forward while closed:" in printed and "mm over" in printed
