"""Readers of the lab's spike files: neo SpikeTrains (so .smr, .abf and all
neo reads), NWB units tables (pynwb) and MATLAB v7.3 .mat spike lists
(h5py), into the model's input `{neuron type: {cell: times}}`.

Every reader takes an explicit `mapping` from the file's unit names to the
model's neuron types (GM, DG, LG, MG, LPG, AM, Int1); `None` leaves a unit
out. A unit of the file that the mapping does not name, a mapping entry the
file does not have, and a type the model does not know are errors
(`gastric_mill.InputError`) that name them. Several units mapped to one type
are that type's cells, named by their unit names. Times are in seconds.

These need the optional packages of `pip install "gastric-mill[io]"`
(neo, pynwb, h5py); each reader imports only its own."""

from __future__ import annotations

from pathlib import Path
from typing import Dict, Iterable, List, Mapping, Optional, Set, Tuple, Union

import stat
import warnings

import numpy as np

from ._core import InputError

NEURONS = ("GM", "DG", "LG", "MG", "LPG", "AM", "Int1")

Table = Dict[str, Dict[str, np.ndarray]]


class Recording(Dict[str, Dict[str, np.ndarray]]):
    """A spike table read from a file: the model's input `{neuron type: {cell:
    times}}`, and `source`, the file it came from, which a run records as its
    input (run.json's `input`, the NWB export's description)."""

    source: str

    def __init__(self, table: Table, source: str):
        super().__init__(table)
        self.source = source


def _map(units: Iterable[Tuple[str, np.ndarray]], mapping: Mapping[str, Optional[str]], source: str) -> Recording:
    """Units (name, times in s) through `mapping` into a spike table."""
    units = list(units)
    names = [n for n, _ in units]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"{source}: unit names {dup} appear more than once; rename them in the file")
    unmapped = [n for n in names if n not in mapping]
    if unmapped:
        raise InputError(
            f"{source}: units {unmapped} are not in the mapping; map each to one of "
            f"{', '.join(NEURONS)}, or to None to leave it out"
        )
    missing = [n for n in mapping if n not in names]
    if missing:
        raise InputError(f"{source}: the mapping names units {missing}, which the file does not have (it has {names})")
    table: Table = {}
    for name, times in units:
        neuron = mapping[name]
        if neuron is None:
            continue
        if neuron not in NEURONS:
            hint = next((n for n in NEURONS if n.lower() == str(neuron).lower()), None)
            extra = f" (did you mean {hint}?)" if hint else ""
            raise InputError(
                f"{source}: unit {name!r} is mapped to {neuron!r}, which is not a neuron type of the model "
                f"({', '.join(NEURONS)}){extra}"
            )
        t = np.asarray(times, dtype=float).ravel()
        if t.size and (not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0) or t[0] < 0):
            raise InputError(
                f"{source}: unit {name!r}: spike times must be finite, >= 0 and strictly increasing (seconds)"
            )
        _warn_if_milliseconds(t, name, source)
        table.setdefault(neuron, {})[name] = t
    if not table:
        raise InputError(f"{source}: the mapping leaves no unit to run")
    return Recording(table, source)


def _warn_if_milliseconds(t: np.ndarray, name: str, source: str) -> None:
    """Warns when spike times look like milliseconds: a unit spanning more
    than 1 000 "seconds" at under one spike per second on average (a motor
    neuron's bursts fire at 10-40 Hz over minutes; the same train in ms
    spans thousands of units at a thousandth of the rate)."""
    if t.size < 20:
        return
    span = float(t[-1] - t[0])
    if span > 1000.0 and t.size / span < 1.0:
        warnings.warn(
            f"{source}: unit {name!r}: {t.size} spikes over {span:.0f} s ({t.size / span:.3f} per s); "
            "do its times look like milliseconds? gastric-mill reads seconds (divide by 1000)",
            UserWarning,
            stacklevel=3,
        )


def from_neo(spiketrains, mapping: Mapping[str, Optional[str]], source: str = "the neo data") -> Recording:
    """neo SpikeTrains (a list, a Segment, or a Block's first segment),
    named by their `name`, times rescaled to seconds."""
    if hasattr(spiketrains, "segments"):
        if not spiketrains.segments:
            raise InputError(f"{source}: the Block has no segments")
        spiketrains = spiketrains.segments[0]
    if hasattr(spiketrains, "spiketrains"):
        spiketrains = spiketrains.spiketrains
    units = []
    for i, st in enumerate(spiketrains):
        name = st.name if st.name else f"spiketrain {i}"
        units.append((str(name), st.times.rescale("s").magnitude))
    return _map(units, mapping, source)


def _regular_file(path: Union[str, Path]) -> str:
    """`path` as text if it is a regular file; a folder, a FIFO (which would
    block), a device (which never ends) or a missing file is refused by name,
    as the command line refuses them."""
    p = Path(path)
    try:
        mode = p.stat().st_mode
    except OSError as e:
        raise InputError(f"{p}: cannot read it: {e.strerror or e}") from e
    if not stat.S_ISREG(mode):
        kind = (
            "a folder"
            if stat.S_ISDIR(mode)
            else "a FIFO (named pipe)"
            if stat.S_ISFIFO(mode)
            else "a device"
            if stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
            else "not a regular file"
        )
        raise InputError(f"{p}: is {kind}; only regular files are read")
    return str(p)


def read_neo(path: Union[str, Path], mapping: Mapping[str, Optional[str]]) -> Recording:
    """Any file neo reads (.smr, .abf, ...): its first block's first segment."""
    import neo

    name = _regular_file(path)
    try:
        reader = neo.io.get_io(name)
        block = reader.read_block()
    except InputError:
        raise
    except Exception as e:  # neo raises what its readers raise (KeyError, OSError, ...)
        raise InputError(
            f"{name}: neo could not read it ({type(e).__name__}: {e}); is it a file of the "
            "kind its extension says? (NWB files: gastric_mill.io.read_nwb)"
        ) from e
    return from_neo(block, mapping, name)


def read_nwb(
    path: Union[str, Path], mapping: Mapping[str, Optional[str]], name_column: Optional[str] = "unit_name"
) -> Recording:
    """The units table of an NWB file: each unit's `spike_times`, named by
    its column `name_column`; `name_column=None` names units by their ids
    (`"0"`, `"1"`, ...). A table without the column is refused, naming the
    columns it has, rather than silently named by ids."""
    from pynwb import NWBHDF5IO

    name = _regular_file(path)
    try:
        with NWBHDF5IO(name, "r") as io:
            nwb = io.read()
            if nwb.units is None:
                raise InputError(f"{name}: the file has no units table")
            units = nwb.units
            cols = units.colnames
            if name_column is None:
                names = [str(i) for i in units.id[:]]
            elif name_column in cols:
                names = list(units[name_column][:])
            else:
                raise InputError(
                    f"{name}: the units table has no column {name_column!r} to name the units by "
                    f"(its columns: {', '.join(cols)}); pass name_column= one of them, or "
                    "name_column=None to name units by their ids"
                )
            rows = [(str(n), np.asarray(units["spike_times"][i], dtype=float)) for i, n in enumerate(names)]
    except InputError:
        raise
    except Exception as e:  # h5py's OSError for a file that is not HDF5 or is cut short, ...
        raise InputError(
            f"{name}: not a readable NWB file ({type(e).__name__}: {e}); a file cut short by a "
            "copy, or one that is not NWB (HDF5)?"
        ) from e
    return _map(rows, mapping, name)


def read_mat(path: Union[str, Path], mapping: Mapping[str, Optional[str]]) -> Recording:
    """A MATLAB v7.3 .mat file (HDF5) of spike times in seconds, in any of the
    common lab layouts:

    * one numeric vector per unit (`save('s.mat', 'LG', 'GM1', '-v7.3')`);
    * a struct with one field per unit (`s.LG = ...; save(..., 's', '-v7.3')`),
      the units named by the fields;
    * a cell array of names beside a cell array of time vectors of the same
      length (`names = {'LG', 'GM1'}; times = {lg, gm1}`); a cell array of
      vectors alone names its units `times{1}`, `times{2}`, ...
    """
    import h5py

    path = _regular_file(path)
    try:
        f = h5py.File(str(path), "r")
    except OSError as e:
        raise InputError(f"{path}: not a MATLAB v7.3 (HDF5) file ({e}); save it with `save -v7.3`") from e

    def matlab_class(item) -> str:
        c = item.attrs.get("MATLAB_class", b"")
        return c.decode() if isinstance(c, bytes) else str(c)

    def numeric(item) -> bool:
        return isinstance(item, h5py.Dataset) and item.dtype.kind in "fiu" and matlab_class(item) != "char"

    def cell(item):
        """The elements of a cell array: strings (char arrays) or vectors."""
        out = []
        for ref in np.asarray(item[()]).ravel():
            el = f[ref]
            if matlab_class(el) == "char":
                out.append("".join(chr(c) for c in np.asarray(el[()]).ravel()))
            elif numeric(el):
                out.append(np.asarray(el[()], dtype=float).ravel())
            else:
                out.append(None)
        return out

    layouts = (
        "one numeric vector per unit, a struct with one field per unit, or a cell array "
        "of names beside a cell array of time vectors"
    )
    with f:
        units = []
        names_cells, time_cells = [], []
        for name, item in f.items():
            if name.startswith("#"):
                continue
            if numeric(item):
                units.append((name, np.asarray(item[()], dtype=float).ravel()))
            elif isinstance(item, h5py.Group):
                for field, sub in item.items():
                    if not numeric(sub):
                        raise InputError(
                            f"{path}: field {name}.{field} is not a numeric vector of spike times; "
                            f"the layouts read: {layouts}"
                        )
                    units.append((field, np.asarray(sub[()], dtype=float).ravel()))
            elif isinstance(item, h5py.Dataset) and matlab_class(item) == "cell":
                els = cell(item)
                if els and all(isinstance(e, str) for e in els):
                    names_cells.append((name, els))
                elif els and all(isinstance(e, np.ndarray) for e in els):
                    time_cells.append((name, els))
                else:
                    raise InputError(
                        f"{path}: cell array {name!r} mixes names and numbers; the layouts read: {layouts}"
                    )
            else:
                raise InputError(
                    f"{path}: variable {name!r} is not a numeric vector of spike times; the layouts read: {layouts}"
                )
        if len(names_cells) > 1 or len(time_cells) > 1 or (names_cells and not time_cells):
            raise InputError(
                f"{path}: cell arrays {[n for n, _ in names_cells + time_cells]}: expected one cell array "
                "of names beside one of time vectors"
            )
        if time_cells:
            tname, times = time_cells[0]
            if names_cells:
                nname, labels = names_cells[0]
                if len(labels) != len(times):
                    raise InputError(
                        f"{path}: cell arrays {nname!r} ({len(labels)} names) and {tname!r} "
                        f"({len(times)} vectors) differ in length"
                    )
            else:
                labels = [f"{tname}{{{k + 1}}}" for k in range(len(times))]
            units.extend(zip(labels, times))
    return _map(units, mapping, str(path))


def _unit_name(neuron: str, cell: str) -> str:
    """A unit's name as the lab gave it: a cell read from a lab file keeps its
    unit name (`GM1`, `lg_a`); a numbered cell of a pattern or a spike CSV is
    named by its type (`GM` and 1: `GM1`)."""
    return f"{neuron}{cell}" if cell.isdigit() else cell


def _spike_units(run):
    """(neuron, cell, times) of a run's spike trains, by neuron then cell."""
    return [(n, c, t) for n, cells in sorted(run.spikes.items()) for c, t in sorted(cells.items())]


def write_nwb(
    run,
    path: Union[str, Path],
    session_start_time=None,
    identifier: Optional[str] = None,
    subject=None,
    experimenter=None,
    institution: Optional[str] = None,
    lab: Optional[str] = None,
    **nwbfile_fields,
) -> Path:
    """Writes a run as an NWB file: the motor input's spike trains as units
    (named NEURON + cell, with their neuron type), and, in a processing
    module `behavior`, the cusp trajectories as a `Position` of two
    `SpatialSeries` (`medial`: y, z; `lateral`: the left lateral cusp's x,
    y, z; mm, stored with NWB's conversion to metres) in the model's
    carapace frame, the muscle activations and forces (mN) and Theta as time
    series at the run's output rate; the input that drove the run (the
    recording's file, for a table a reader of this module returned) in the
    session description; the
    model's and input's hashes, the integrator and the overrides in the file's
    notes (the whole run.json record, as JSON). SYNTHETIC data: the session
    description says so. `subject`: a `pynwb.file.Subject`, the animal whose
    recording drove the run; without one the file names the model as its
    subject, which has no age (nwbinspector then reports that, and nothing
    else above a suggestion). `experimenter`, `institution`, `lab` and any
    other `pynwb.NWBFile` field (`session_id=`, `related_publications=`...)
    are passed through. Written whole or not at all (a temporary file
    renamed over `path`), with the user's umask."""
    import json
    from datetime import datetime, timezone

    from pynwb import NWBHDF5IO, NWBFile, TimeSeries
    from pynwb.behavior import Position, SpatialSeries
    from pynwb.file import Subject
    from pynwb.misc import Units

    from ._files import write_whole

    rec = run.record
    start = session_start_time or datetime.now(timezone.utc)
    nwb = NWBFile(
        session_description=(
            f"SYNTHETIC: a gastric-mill simulation of the lobster gastric mill (Doya, Boyle & Selverston 1993), "
            f"input {rec['input']}, integrator {rec['integrator']}, model hash {rec['model_hash']}"
        ),
        identifier=identifier or f"gastric-mill-{run.name}-{rec['model_hash']}-{rec['input_hash']}",
        session_start_time=start,
        source_script="gastric-mill " + rec.get("version", ""),
        source_script_file_name="gastric_mill (Python package)",
        notes=json.dumps(rec),
        experiment_description="Model output, not a recording: the motor input and the predicted chewing.",
        keywords=["gastric mill", "stomatogastric", "simulation", "gastric-mill"],
        subject=subject
        or Subject(
            subject_id="gastric-mill-model",
            species="Panulirus interruptus",
            sex="U",
            description="SYNTHETIC: no animal; the model's lobster gastric mill (it has no age)",
        ),
        experimenter=experimenter,
        institution=institution,
        lab=lab,
        **nwbfile_fields,
    )
    # The model's input times are exact numbers (generated or read), so
    # their resolution is that of their storage.
    nwb.units = Units(name="units", description="the model's motor input", resolution=1e-9)
    units = _spike_units(run)
    if units:
        nwb.add_unit_column(name="unit_name", description="neuron type and cell of the model's motor input")
        nwb.add_unit_column(name="neuron_type", description="the gastric motor neuron type (GM, DG, LG, MG, LPG, AM, Int1)")
        for neuron, cell, times in units:
            nwb.add_unit(spike_times=times, unit_name=_unit_name(neuron, cell), neuron_type=neuron)
    t = run.t
    dt = float(t[1] - t[0]) if len(t) > 1 else 1.0
    regular = len(t) < 3 or np.allclose(np.diff(t), dt, rtol=1e-9, atol=1e-12)
    mod = nwb.create_processing_module(name="behavior", description="gastric-mill: the model's predicted chewing")
    from ._core import CUSPS, MUSCLES, PATHS, THETA

    timing = {"rate": 1.0 / dt, "starting_time": float(t[0])} if regular else {"timestamps": t}
    frame = ("the model's carapace frame (Doya, Boyle & Selverston 1993, section 3.2): x to the "
             "animal's left, y backward, z up; the right lateral cusp is the left one mirrored in x = 0")
    cusps = Position(name="cusps")
    for name, cols in [("medial", ["medial_y", "medial_z"]), ("lateral", ["lateral_x", "lateral_y", "lateral_z"])]:
        cusps.add_spatial_series(
            SpatialSeries(
                name=name,
                data=np.asarray(run.cusps[:, [CUSPS.index(c) for c in cols]]),
                reference_frame=frame,
                unit="meters",
                conversion=1e-3,
                description=f"the {name} cusp, mm (conversion to metres 1e-3); columns: {', '.join(cols)}",
                comments="SYNTHETIC (model output)",
                **timing,
            )
        )
    mod.add(cusps)
    for name, data, unit, cols in [
        ("activation", run.activation, "n.a.", MUSCLES),
        ("force", run.force, "mN", PATHS),
        ("theta", run.theta, "mm or rad", THETA),
    ]:
        mod.add(
            TimeSeries(
                name=name,
                data=np.asarray(data),
                unit=unit,
                description=f"{name} per row; columns: {', '.join(cols)}",
                comments="SYNTHETIC (model output)",
                **timing,
            )
        )

    def write(tmp: str) -> None:
        with NWBHDF5IO(tmp, "w") as io:
            io.write(nwb)

    return write_whole(Path(path), write, suffix=".nwb")


CUSP_COLUMNS = ("medial_y", "medial_z", "lateral_x", "lateral_y", "lateral_z")
TRACK_COLUMNS = ("medial_u", "medial_v", "lateral_u", "lateral_v")


def _spatial_series(nwb, wanted: str, source: str):
    """The SpatialSeries of `nwb` named `wanted`, or whose path (its
    processing module, interface and name, `behavior/cusps/medial`) ends
    with it; none or several are refused, listing what the file has."""
    from pynwb.behavior import SpatialSeries

    found = []
    for obj in nwb.objects.values():
        if isinstance(obj, SpatialSeries):
            parts, o = [], obj
            while o is not None and o is not nwb:
                parts.append(o.name)
                o = o.parent
            found.append(("/".join(reversed(parts)), obj))
    hits = [(p, s) for p, s in found if p == wanted or p.endswith("/" + wanted)]
    have = ", ".join(sorted(p for p, _ in found)) or "none"
    if not hits:
        raise InputError(f"{source}: no SpatialSeries {wanted!r} (the file's: {have})")
    if len(hits) > 1:
        raise InputError(f"{source}: {wanted!r} names several SpatialSeries ({', '.join(p for p, _ in hits)}); give its path")
    return hits[0]


def nwb_target(
    path: Union[str, Path],
    out: Union[str, Path],
    series: Mapping[str, Iterable[Optional[str]]],
    t0: Optional[float] = None,
    overwrite: bool = False,
) -> Path:
    """An inference target (docs/inverse.md) from an NWB file's
    SpatialSeries: the cusps a lab tracked, as the CSV `[target] file`
    reads. `series` maps each series (its name, or its path such as
    `behavior/cusps/medial`) to the target column of each of its data
    columns, `None` to leave one out. Either every column is a cusp column
    (medial_y, medial_z, lateral_x, lateral_y, lateral_z: a trajectory
    target; the series must be in metres, and NWB's `conversion` takes the
    values to mm) or every one a track column (medial_u, medial_v,
    lateral_u, lateral_v: a 2-D track, in the series' own unit times its
    `conversion`, e.g. pixels). The series must share their times
    (timestamps, or starting time and rate); times are written from `t0`
    (by default the first one), as the runs start at 0. Rows where a kept
    value is NaN (the tracker lost a cusp) are left out, and the file's
    comment lines say how many, from which file and series. `out` is
    written whole or not at all, and an existing one is refused unless
    `overwrite`. Returns `out`."""
    from pynwb import NWBHDF5IO

    from ._files import write_whole

    name = _regular_file(path)
    chosen: Dict[str, List[Optional[str]]] = {k: list(v) for k, v in series.items()}
    out = Path(out)
    if out.exists() and not overwrite:
        raise InputError(f"{out}: exists; remove it, name another, or pass overwrite=True")
    columns = [c for cols in chosen.values() for c in cols if c is not None]
    if not columns:
        raise InputError(f"{name}: the series mapping names no target column")
    dup = sorted({c for c in columns if columns.count(c) > 1})
    if dup:
        raise InputError(f"{name}: target columns {dup} are named more than once")
    cusp = all(c in CUSP_COLUMNS for c in columns)
    if not cusp and not all(c in TRACK_COLUMNS for c in columns):
        bad = [c for c in columns if c not in CUSP_COLUMNS + TRACK_COLUMNS]
        raise InputError(
            f"{name}: " + (f"{bad} are not target columns" if bad else "cusp and track columns mixed")
            + f"; name either cusp columns ({', '.join(CUSP_COLUMNS)}, mm) or track columns "
            f"({', '.join(TRACK_COLUMNS)}, image units)"
        )
    try:
        with NWBHDF5IO(name, "r") as io:
            nwb = io.read()
            times: Optional[np.ndarray] = None
            first = ""
            values: Dict[str, np.ndarray] = {}
            described: List[str] = []
            units: Set[str] = set()
            synthetic = "SYNTHETIC" in (nwb.session_description or "")
            for wanted, cols in chosen.items():
                where, s = _spatial_series(nwb, wanted, name)
                data = np.asarray(s.data[:], dtype=float)
                data = data.reshape(len(data), -1)
                if data.shape[1] != len(cols):
                    raise InputError(
                        f"{name}: {where} has {data.shape[1]} data columns, and the mapping names "
                        f"{len(cols)}; give a target column or None for each"
                    )
                if cusp:
                    if s.unit not in ("meters", "metres", "m"):
                        raise InputError(
                            f"{name}: {where} is in {s.unit!r}; cusp columns need a series in metres "
                            "(a track in image units takes track columns)"
                        )
                    scale = s.conversion * 1e3
                else:
                    scale = s.conversion
                    units.add(s.unit)
                t = (
                    np.asarray(s.timestamps[:], dtype=float)
                    if s.timestamps is not None
                    else s.starting_time + np.arange(len(data)) / s.rate
                )
                if len(t) != len(data):
                    raise InputError(f"{name}: {where} has {len(t)} times for {len(data)} rows")
                if times is None:
                    times, first = t, where
                elif len(t) != len(times) or not np.allclose(t, times, rtol=0.0, atol=1e-9):
                    raise InputError(f"{name}: {where} is not sampled at the times of {first}; give series of one tracking")
                for k, c in enumerate(cols):
                    if c is not None:
                        values[c] = data[:, k] * scale
                described.append(f"{where} ({s.unit}, conversion {s.conversion})")
                synthetic = synthetic or "SYNTHETIC" in (s.comments or "")
    except InputError:
        raise
    except Exception as e:  # h5py's OSError for a file that is not HDF5, pynwb's for a malformed one
        raise InputError(f"{name}: not a readable NWB file ({type(e).__name__}: {e})") from e
    if times is None:
        raise InputError(f"{name}: the series mapping names no series")
    if len(units) > 1:
        raise InputError(f"{name}: the series are in different units ({', '.join(sorted(units))}); one track has one")
    start = float(times[0]) if t0 is None else float(t0)
    table = np.column_stack([times - start] + [values[c] for c in columns])
    keep = ~np.isnan(table).any(axis=1)
    unit = "mm" if cusp else f"{units.pop()} (the series' unit times its conversion)"
    head = (
        ("# SYNTHETIC: the NWB file says its data are.\n" if synthetic else "")
        + f"# from NWB {name}: {'; '.join(described)}\n"
        f"# times from t0 = {start} s of the file; {int((~keep).sum())} of {len(table)} rows left out for NaN; "
        f"values in {unit}.\n"
        "t," + ",".join(columns) + "\n"
    )
    body = "".join(",".join(repr(float(x)) for x in row) + "\n" for row in table[keep])

    def write(tmp: str) -> None:
        with open(tmp, "w") as f:
            f.write(head + body)

    return write_whole(out, write, suffix=".csv")
