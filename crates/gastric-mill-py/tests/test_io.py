"""The readers of the lab's files, on small files the tests make themselves:
a neo Segment in memory, an NWB file written with pynwb, a v7.3 .mat file
written with h5py; and an NWB file of the proctolin run's own spikes drives
the command line's trajectory bit for bit."""

import csv
import os
from pathlib import Path

import numpy as np
import pytest

import gastric_mill as gm
from gastric_mill import io as gio

RUNS = Path(os.environ.get("GM_RUNS", ""))


def proctolin_spikes():
    """The proctolin run's spikes as unit name -> times (GM1..GM4, LG1...)."""
    units = {}
    with open(RUNS / "proctolin" / "spikes.csv", newline="") as f:
        for row in csv.DictReader(line for line in f if not line.startswith("#")):
            units.setdefault(f"{row['neuron']}{row['cell']}", []).append(float(row["time_s"]))
    return units


def test_neo_spiketrains_map_to_neuron_types_in_seconds():
    neo = pytest.importorskip("neo")
    import quantities as pq

    seg = neo.Segment()
    seg.spiketrains.append(neo.SpikeTrain(np.arange(500, 3000, 50) * pq.ms, t_stop=5 * pq.s, name="LG1"))
    seg.spiketrains.append(neo.SpikeTrain(np.arange(0.5, 3.0, 0.05) * pq.s, t_stop=5 * pq.s, name="GM_a"))
    seg.spiketrains.append(neo.SpikeTrain(np.arange(0.52, 3.0, 0.05) * pq.s, t_stop=5 * pq.s, name="GM_b"))
    seg.spiketrains.append(neo.SpikeTrain([1.0] * pq.s, t_stop=5 * pq.s, name="noise"))
    table = gio.from_neo(seg, {"LG1": "LG", "GM_a": "GM", "GM_b": "GM", "noise": None})
    assert set(table) == {"LG", "GM"} and set(table["GM"]) == {"GM_a", "GM_b"}
    assert table["LG"]["LG1"][0] == pytest.approx(0.5)
    run = gm.Model().run(table, duration=4.0, lag_check=False)
    assert run.activation[:, 0].max() > 0.1
    with pytest.raises(gm.InputError, match=r"units \['noise'\] are not in the mapping"):
        gio.from_neo(seg, {"LG1": "LG", "GM_a": "GM", "GM_b": "GM"})
    with pytest.raises(gm.InputError, match="did you mean LG"):
        gio.from_neo(seg, {"LG1": "lg", "GM_a": "GM", "GM_b": "GM", "noise": None})
    with pytest.raises(gm.InputError, match=r"names units \['PD'\]"):
        gio.from_neo(seg, {"LG1": "LG", "GM_a": "GM", "GM_b": "GM", "noise": None, "PD": "GM"})


def _write_nwb(path, units):
    pynwb = pytest.importorskip("pynwb")
    from datetime import datetime, timezone

    nwb = pynwb.NWBFile(
        session_description="synthetic spike times for a gastric-mill test",
        identifier="gastric-mill-test",
        session_start_time=datetime(2026, 12, 17, tzinfo=timezone.utc),
    )
    nwb.add_unit_column(name="unit_name", description="the unit's name in the lab's sorting")
    for name, times in units.items():
        nwb.add_unit(spike_times=np.asarray(times), unit_name=name)
    with pynwb.NWBHDF5IO(str(path), "w") as io:
        io.write(nwb)


@pytest.mark.skipif(not (RUNS / "proctolin" / "spikes.csv").exists(), reason="GM_RUNS not set (run by cargo xtask test)")
def test_an_nwb_file_of_the_proctolin_spikes_runs_the_proctolin_trajectory(tmp_path):
    units = proctolin_spikes()
    path = tmp_path / "proctolin.nwb"
    _write_nwb(path, units)
    # The five lines a user writes:
    mapping = {u: u.rstrip("0123456789") for u in units}
    spikes = gio.read_nwb(path, mapping)
    run = gm.Model().run(spikes, duration=50.0, lag_check=False)
    with open(RUNS / "proctolin" / "trajectory.csv", newline="") as f:
        rows = list(csv.reader(f))
    want = np.array([[float(x) for x in r] for r in rows[1:]])
    assert np.array_equal(run.cusps, want[:, 11:16])
    with pytest.raises(gm.InputError, match="not in the mapping"):
        gio.read_nwb(path, {u: n for u, n in list(mapping.items())[1:]})


def test_a_v73_mat_file_of_spike_lists(tmp_path):
    h5py = pytest.importorskip("h5py")
    path = tmp_path / "spikes.mat"
    with h5py.File(path, "w") as f:
        f["LG"] = np.arange(0.5, 3.0, 0.05)[None, :]  # MATLAB's row vector
        f["GM"] = np.arange(0.5, 3.0, 0.05)[:, None]  # and column vector
    table = gio.read_mat(path, {"LG": "LG", "GM": "GM"})
    assert table["LG"]["LG"].shape == (50,) and table["GM"]["GM"].shape == (50,)
    gm.Model().run(table, duration=4.0, lag_check=False)
    with h5py.File(path, "a") as f:
        f.create_group("sorting")["label"] = np.bytes_("lab notes")
    with pytest.raises(gm.InputError, match=r"field sorting.label is not a numeric vector.*layouts read"):
        gio.read_mat(path, {"LG": "LG", "GM": "GM", "label": None})
    bad = tmp_path / "old.mat"
    bad.write_bytes(b"MATLAB 5.0 MAT-file, not HDF5")
    with pytest.raises(gm.InputError, match="save it with `save -v7.3`"):
        gio.read_mat(bad, {})


def test_a_run_written_to_nwb_passes_nwbinspector_and_reads_back(tmp_path):
    pytest.importorskip("pynwb")
    inspector = pytest.importorskip("nwbinspector")
    from datetime import datetime, timezone

    from pynwb.file import Subject

    run = gm.Model().run("proctolin", duration=20.0, lag_check=False)
    start = datetime(2026, 12, 17, tzinfo=timezone.utc)
    # The animal of the (here SYNTHETIC) recording that drove the run.
    animal = Subject(subject_id="lobster-1", species="Panulirus interruptus", sex="F", age="P2Y",
                     description="SYNTHETIC test subject")
    path = gio.write_nwb(run, tmp_path / "run.nwb", session_start_time=start, subject=animal)
    levels = [(m.importance.name, m.check_function_name) for m in inspector.inspect_nwbfile(nwbfile_path=str(path))]
    bad = [m for m in levels if m[0] in ("ERROR", "PYNWB_VALIDATION", "CRITICAL")]
    assert bad == [], bad
    assert not [p for p in tmp_path.iterdir() if ".tmp-" in p.name]
    # Without a subject: only the model's missing age is reported.
    plain = gio.write_nwb(run, tmp_path / "plain.nwb", session_start_time=start)
    crit = [m.check_function_name for m in inspector.inspect_nwbfile(nwbfile_path=str(plain))
            if m.importance.name in ("ERROR", "PYNWB_VALIDATION", "CRITICAL")]
    assert crit == ["check_subject_age"], crit
    # The units drive the same run again; the series hold the arrays.
    names = ["GM1", "GM2", "GM3", "GM4", "LG1", "MG1", "DG1", "LPG1", "LPG2"]
    again = gm.Model().run(gio.read_nwb(path, {n: n.rstrip("0123456789") for n in names}), duration=20.0, lag_check=False)
    assert np.array_equal(again.theta, run.theta)
    from pynwb import NWBHDF5IO

    with NWBHDF5IO(str(path), "r") as io:
        nwb = io.read()
        cusps = nwb.processing["behavior"]["cusps"]
        both = np.hstack([cusps["medial"].data[:], cusps["lateral"].data[:]])
        assert np.array_equal(both, run.cusps)
        assert nwb.processing["behavior"]["activation"].data.shape == run.activation.shape
        assert "SYNTHETIC" in nwb.session_description and run.record["model_hash"] in nwb.notes


def test_the_example_script_reads_a_neo_file_and_plots_figure5(tmp_path):
    neo = pytest.importorskip("neo")
    pytest.importorskip("matplotlib")
    import subprocess
    import sys

    import quantities as pq

    block = neo.Block()
    seg = neo.Segment()
    block.segments.append(seg)
    for name, phase in [("LG", 0.0), ("GM 1", 0.0), ("DG", 4.5), ("PD", 2.0)]:
        times = [k * 9.0 + phase + j * 0.05 for k in range(3) for j in range(40)]
        seg.spiketrains.append(neo.SpikeTrain(times * pq.s, t_stop=30 * pq.s, name=name))
    path = tmp_path / "recording.pkl"
    neo.io.PickleIO(str(path)).write_block(block)
    out = tmp_path / "fig5.png"
    script = Path(__file__).resolve().parents[3] / "examples" / "python" / "figure5.py"
    done = subprocess.run(
        [sys.executable, str(script), str(path), "--map", "LG=LG", "--map", "GM 1=GM", "--map", "DG=DG",
         "--map", "PD=", "--out", str(out)],
        capture_output=True, text=True, timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert out.stat().st_size > 20_000 and "wrote" in done.stdout
    bad = subprocess.run([sys.executable, str(script), str(path), "--map", "LG=LG"], capture_output=True, text=True)
    assert bad.returncode != 0 and "not in the mapping" in bad.stderr


def test_the_readers_name_the_file_and_refuse_what_is_not_a_regular_file(tmp_path):
    units = {"GM1": [1.0, 2.0]}
    good = tmp_path / "ok.nwb"
    _write_nwb(good, units)
    cut = tmp_path / "cut.nwb"
    cut.write_bytes(good.read_bytes()[:2000])
    text = tmp_path / "notes.nwb"
    text.write_text("not HDF5 at all\n")
    for bad in (cut, text):
        with pytest.raises(gm.InputError, match=f"{bad.name}: not a readable NWB file"):
            gio.read_nwb(bad, {"GM1": "GM"})
    # neo given an NWB file: named, no KeyError from inside neo.
    with pytest.raises(gm.InputError, match="ok.nwb: neo could not read it"):
        gio.read_neo(good, {"GM1": "GM"})
    fifo = tmp_path / "pipe.nwb"
    os.mkfifo(fifo)
    for reader in (gio.read_nwb, gio.read_neo, gio.read_mat):
        with pytest.raises(gm.InputError, match="is a FIFO"):
            reader(fifo, {"GM1": "GM"})
        with pytest.raises(gm.InputError, match="is a folder"):
            reader(tmp_path, {"GM1": "GM"})


def test_nwb_export_keeps_the_labs_unit_names(tmp_path):
    pytest.importorskip("pynwb")
    from datetime import datetime, timezone

    from pynwb import NWBHDF5IO

    # A run driven by the lab's units GM1, GM2 and lg_a, written back: the
    # same names (it once wrote GMGM1).
    t = np.arange(0.5, 12.0, 0.05)
    session = tmp_path / "session.nwb"
    _write_nwb(session, {"GM1": t, "GM2": t + 0.01, "lg_a": t[::2]})
    run = gm.Model().run(gio.read_nwb(session, {"GM1": "GM", "GM2": "GM", "lg_a": "LG"}), lag_check=False)
    out = gio.write_nwb(run, tmp_path / "run.nwb", session_start_time=datetime(2026, 12, 17, tzinfo=timezone.utc))
    with NWBHDF5IO(str(out), "r") as io:
        names = sorted(io.read().units["unit_name"][:])
    assert names == ["GM1", "GM2", "lg_a"], names
    # The record names the recording, not "the spike table".
    assert run.record["input"] == str(session)
    # With the user's umask, as any file they write (not mkstemp's 0600).
    import stat

    old = os.umask(0o027)
    try:
        out = gio.write_nwb(run, tmp_path / "masked.nwb", session_start_time=datetime(2026, 12, 17, tzinfo=timezone.utc))
    finally:
        os.umask(old)
    assert stat.S_IMODE(out.stat().st_mode) == 0o640


def test_a_run_knows_its_gap_displacements_and_steady_cycles():
    run = gm.Model().run("proctolin", duration=40.0, lag_check=False)
    assert np.array_equal(run.gap, 2.0 * run.cusps[:, gm.CUSPS.index("lateral_x")])
    d = run.displacement()
    assert d.shape == run.cusps.shape and np.all(d[0] == 0.0)
    cycles = run.cycles
    assert len(cycles) >= 2 and not cycles[0]["steady"] and all(c["steady"] for c in cycles[1:])
    # The summary is the mean over the steady ones.
    steady = [c["forward_while_closed"] for c in cycles if c["steady"]]
    assert abs(np.mean(steady) - run.summary["forward_while_closed"]) < 1e-12


def test_an_nwb_table_without_the_name_column_is_refused_by_name(tmp_path):
    pynwb = pytest.importorskip("pynwb")
    from datetime import datetime, timezone

    nwb = pynwb.NWBFile(
        session_description="synthetic spike times for a gastric-mill test",
        identifier="gastric-mill-test",
        session_start_time=datetime(2026, 12, 17, tzinfo=timezone.utc),
    )
    nwb.add_unit(spike_times=np.arange(0.5, 3.0, 0.05))
    path = tmp_path / "ids.nwb"
    with pynwb.NWBHDF5IO(str(path), "w") as io:
        io.write(nwb)
    # Not silently named by ids: the error names the column and those there are.
    with pytest.raises(gm.InputError, match=r"no column 'unit_name'.*spike_times.*name_column=None"):
        gio.read_nwb(path, {"0": "LG"})
    # Asked for, ids name the units.
    table = gio.read_nwb(path, {"0": "LG"}, name_column=None)
    assert table["LG"]["0"][0] == pytest.approx(0.5)


def test_spike_times_that_look_like_milliseconds_warn():
    neo = pytest.importorskip("neo")
    import quantities as pq

    # 40 Hz bursts for a minute, given in ms but labelled seconds.
    times = np.concatenate([np.arange(b, b + 2.0, 0.025) for b in np.arange(0.0, 60.0, 6.0)]) * 1000.0
    seg = neo.Segment()
    seg.spiketrains.append(neo.SpikeTrain(times * pq.s, t_stop=61000 * pq.s, name="LG1"))
    with pytest.warns(UserWarning, match=r"'LG1'.*look like milliseconds"):
        gio.from_neo(seg, {"LG1": "LG"})
    # In seconds: no warning.
    seg = neo.Segment()
    seg.spiketrains.append(neo.SpikeTrain(times / 1000.0 * pq.s, t_stop=61 * pq.s, name="LG1"))
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gio.from_neo(seg, {"LG1": "LG"})


def _matlab(item, cls):
    item.attrs["MATLAB_class"] = np.bytes_(cls)
    return item


def test_a_mat_file_of_a_struct_or_of_cell_arrays_reads_as_the_lab_saved_it(tmp_path):
    # As MATLAB's `save -v7.3` writes them: a struct is a group of fields; a
    # cell array a dataset of references into #refs#; a char array uint16.
    h5py = pytest.importorskip("h5py")
    lg, gm1 = np.arange(0.5, 3.0, 0.05), np.arange(0.52, 3.0, 0.05)
    path = tmp_path / "struct.mat"
    with h5py.File(path, "w") as f:
        s = _matlab(f.create_group("s"), "struct")
        _matlab(s.create_dataset("LG", data=lg[None, :]), "double")
        _matlab(s.create_dataset("GM1", data=gm1[None, :]), "double")
    table = gio.read_mat(path, {"LG": "LG", "GM1": "GM"})
    assert np.array_equal(table["LG"]["LG"], lg) and np.array_equal(table["GM"]["GM1"], gm1)

    def cells(f, name, values):
        refs = f.require_group("#refs#")
        out = []
        for k, v in enumerate(values):
            if isinstance(v, str):
                d = _matlab(refs.create_dataset(f"{name}{k}", data=np.array([[ord(c)] for c in v], dtype=np.uint16)), "char")
            else:
                d = _matlab(refs.create_dataset(f"{name}{k}", data=np.asarray(v)[:, None]), "double")
            out.append(d.ref)
        return _matlab(f.create_dataset(name, data=np.array([out], dtype=h5py.ref_dtype)), "cell")

    path = tmp_path / "cells.mat"
    with h5py.File(path, "w") as f:
        cells(f, "names", ["LG", "GM1"])
        cells(f, "times", [lg, gm1])
    table = gio.read_mat(path, {"LG": "LG", "GM1": "GM"})
    assert np.array_equal(table["LG"]["LG"], lg) and np.array_equal(table["GM"]["GM1"], gm1)
    # Times alone are named as MATLAB indexes them.
    path = tmp_path / "times.mat"
    with h5py.File(path, "w") as f:
        cells(f, "times", [lg, gm1])
    table = gio.read_mat(path, {"times{1}": "LG", "times{2}": "GM"})
    assert set(table) == {"LG", "GM"}
    # Names and times of different lengths are refused by name.
    path = tmp_path / "bad.mat"
    with h5py.File(path, "w") as f:
        cells(f, "names", ["LG"])
        cells(f, "times", [lg, gm1])
    with pytest.raises(gm.InputError, match=r"'names' \(1 names\) and 'times' \(2 vectors\)"):
        gio.read_mat(path, {})


def test_the_nwb_export_has_spatial_cusps_and_the_labs_fields(tmp_path):
    pytest.importorskip("pynwb")
    from datetime import datetime, timezone

    from pynwb import NWBHDF5IO
    from pynwb.behavior import Position

    run = gm.Model().run("proctolin", duration=12.0, lag_check=False)
    out = gio.write_nwb(run, tmp_path / "run.nwb", session_start_time=datetime(2026, 12, 17, tzinfo=timezone.utc),
                        experimenter=["Doe, Jane"], institution="Somewhere University", lab="STG lab",
                        session_id="s42")
    with NWBHDF5IO(str(out), "r") as io:
        nwb = io.read()
        assert list(nwb.experimenter) == ["Doe, Jane"] and nwb.institution == "Somewhere University"
        assert nwb.lab == "STG lab" and nwb.session_id == "s42"
        assert "proctolin" in nwb.session_description
        cusps = nwb.processing["behavior"]["cusps"]
        assert isinstance(cusps, Position)
        medial, lateral = cusps["medial"], cusps["lateral"]
        assert medial.unit == "meters" and medial.conversion == 1e-3 and "x to the animal's left" in medial.reference_frame
        assert np.array_equal(medial.data[:], run.cusps[:, :2]) and np.array_equal(lateral.data[:], run.cusps[:, 2:])


def test_an_nwb_tracking_becomes_an_inference_target(tmp_path):
    pytest.importorskip("pynwb")
    from datetime import datetime, timezone

    from pynwb import NWBHDF5IO, NWBFile
    from pynwb.behavior import Position, SpatialSeries

    # The model's own cusps, written to NWB (metres), back as a trajectory target in mm.
    run = gm.Model().run("proctolin", duration=4.0, lag_check=False)
    start = datetime(2026, 12, 18, tzinfo=timezone.utc)
    nwb = gio.write_nwb(run, tmp_path / "run.nwb", session_start_time=start)
    out = gio.nwb_target(nwb, tmp_path / "target.csv",
                         {"medial": ["medial_y", "medial_z"], "behavior/cusps/lateral": ["lateral_x", None, "lateral_z"]})
    text = out.read_text()
    assert text.startswith("# SYNTHETIC: the NWB file says")
    rows = np.array([[float(x) for x in l.split(",")] for l in text.splitlines() if not l.startswith(("#", "t,"))])
    assert "t,medial_y,medial_z,lateral_x,lateral_z\n" in text
    idx = [gm.CUSPS.index(c) for c in ("medial_y", "medial_z", "lateral_x", "lateral_z")]
    assert np.allclose(rows[:, 0], run.t) and np.allclose(rows[:, 1:], run.cusps[:, idx], rtol=1e-12, atol=1e-12)
    # ... which an inference reads: its report names the target and says it is synthetic.
    cfg = tmp_path / "i.toml"
    cfg.write_text(
        'name = "nwb"\npattern = "proctolin"\nduration = 4.0\n\n'
        '[target]\nfile = "target.csv"\ncolumns = ["medial_y", "lateral_x"]\nnoise_mm = 0.05\n\n'
        '[method]\nkind = "cmaes"\nseed = 1\nmax_evaluations = 30\nmax_restarts = 0\nsigma0 = 0.3\ntol_fun = 1e-6\n\n'
        '[solver]\nintegrator = "rosenbrock"\ndt = 0.001\nrtol = 1e-4\natol = 1e-4\nh_max = 0.05\noutput_step = 0.01\n\n'
        '[[parameter]]\npath = "muscles.gm6b.f_max"\nfactor = [0.5, 2.0]\nsource = "assumed (test)"\n'
    )
    res = gm.infer(cfg)
    assert "target.csv (401 times" in res.report and "SYNTHETIC, its comments say" in res.report
    # A film's track in pixels, from a time other than 0, with a lost frame.
    f = NWBFile(session_description="a tracked film (test)", identifier="film", session_start_time=start)
    px = np.column_stack([np.linspace(10, 20, 6), np.linspace(-3, 3, 6)])
    px[2, 1] = np.nan
    pos = Position(name="teeth")
    pos.add_spatial_series(SpatialSeries(name="medial_tooth", data=px, unit="pixels", reference_frame="image",
                                         timestamps=100.0 + 0.5 * np.arange(6)))
    f.create_processing_module(name="behavior", description="tracking").add(pos)
    film = tmp_path / "film.nwb"
    with NWBHDF5IO(str(film), "w") as io:
        io.write(f)
    track = gio.nwb_target(film, tmp_path / "track.csv", {"medial_tooth": ["medial_u", "medial_v"]}).read_text()
    assert "SYNTHETIC" not in track and "1 of 6 rows left out for NaN" in track and "pixels" in track
    body = [l for l in track.splitlines() if not l.startswith(("#", "t,"))]
    assert body[0] == "0.0,10.0,-3.0" and len(body) == 5 and body[2].startswith("1.5,")
    # Refused by name, nothing written: unknown series, mixed or unknown columns, a count
    # that does not match, cusp columns from pixels, an existing file.
    for series, says in [
        ({"tail": ["medial_u", "medial_v"]}, "no SpatialSeries 'tail' \\(the file's: behavior/teeth/medial_tooth\\)"),
        ({"medial_tooth": ["medial_u", "medial_y"]}, "mixed"),
        ({"medial_tooth": ["medial_u", "medial_w"]}, "\\['medial_w'\\] are not target columns"),
        ({"medial_tooth": ["medial_u"]}, "has 2 data columns, and the mapping names 1"),
        ({"medial_tooth": ["medial_y", "medial_z"]}, "is in 'pixels'; cusp columns need a series in metres"),
    ]:
        with pytest.raises(gm.InputError, match=says):
            gio.nwb_target(film, tmp_path / "bad.csv", series)
        assert not (tmp_path / "bad.csv").exists()
    with pytest.raises(gm.InputError, match="exists"):
        gio.nwb_target(film, tmp_path / "track.csv", {"medial_tooth": ["medial_u", None]})
    assert (tmp_path / "track.csv").read_text() == track
