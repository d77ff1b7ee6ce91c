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
from typing import Dict, Iterable, Mapping, Optional, Tuple, Union

import numpy as np

from ._core import InputError

NEURONS = ("GM", "DG", "LG", "MG", "LPG", "AM", "Int1")

Table = Dict[str, Dict[str, np.ndarray]]


def _map(units: Iterable[Tuple[str, np.ndarray]], mapping: Mapping[str, Optional[str]], source: str) -> Table:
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
        table.setdefault(neuron, {})[name] = t
    if not table:
        raise InputError(f"{source}: the mapping leaves no unit to run")
    return table


def from_neo(spiketrains, mapping: Mapping[str, Optional[str]], source: str = "the neo data") -> Table:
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


def read_neo(path: Union[str, Path], mapping: Mapping[str, Optional[str]]) -> Table:
    """Any file neo reads (.smr, .abf, ...): its first block's first segment."""
    import neo

    reader = neo.io.get_io(str(path))
    block = reader.read_block()
    return from_neo(block, mapping, str(path))


def read_nwb(path: Union[str, Path], mapping: Mapping[str, Optional[str]], name_column: str = "unit_name") -> Table:
    """The units table of an NWB file: each unit's `spike_times`, named by
    `name_column` (the unit's id when the table has no such column)."""
    from pynwb import NWBHDF5IO

    with NWBHDF5IO(str(path), "r") as io:
        nwb = io.read()
        if nwb.units is None:
            raise InputError(f"{path}: the file has no units table")
        units = nwb.units
        cols = units.colnames
        names = list(units[name_column][:]) if name_column in cols else [str(i) for i in units.id[:]]
        rows = [(str(n), np.asarray(units["spike_times"][i], dtype=float)) for i, n in enumerate(names)]
    return _map(rows, mapping, str(path))


def read_mat(path: Union[str, Path], mapping: Mapping[str, Optional[str]]) -> Table:
    """A MATLAB v7.3 .mat file (HDF5) of spike lists: one numeric variable per
    unit, its spike times in seconds (row or column vector)."""
    import h5py

    try:
        f = h5py.File(str(path), "r")
    except OSError as e:
        raise InputError(f"{path}: not a MATLAB v7.3 (HDF5) file ({e}); save it with `save -v7.3`") from e
    with f:
        units = []
        for name, item in f.items():
            if name.startswith("#"):
                continue
            if not isinstance(item, h5py.Dataset) or item.dtype.kind not in "fiu":
                raise InputError(
                    f"{path}: variable {name!r} is not a numeric vector of spike times (a struct or cell array?)"
                )
            units.append((name, np.asarray(item[()], dtype=float).ravel()))
    return _map(units, mapping, str(path))
