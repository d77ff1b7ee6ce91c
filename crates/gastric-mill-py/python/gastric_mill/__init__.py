"""gastric-mill from Python: the lobster gastric mill model of Doya, Boyle &
Selverston (1993), from a motor pattern to the chewing it produces.

    import gastric_mill as gm
    run = gm.Model().run("proctolin")          # a preset, a pattern TOML, a spike CSV,
    run.t, run.cusps                            # or {"GM": times, "LG": [cell1, cell2]}
    run.summary["forward_while_closed"]

Results are NumPy arrays (time, Theta, cusps, path lengths and forces, CE
lengths, activations), the summary and cycles plain dicts, the same numbers
as `cargo xtask simulate` writes (bit for bit, for the same input). Units:
mm, s, mN. Errors are ValueError subclasses carrying the library's
file/key/rule messages. The GIL is released during a run; Ctrl-C stops it.
"""

from __future__ import annotations

import warnings
from collections import namedtuple
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Callable, Dict, Iterator, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _core
from ._core import (
    CUSPS,
    MUSCLES,
    PATHS,
    THETA,
    ConfigError,
    GastricMillError,
    InputError,
    LimitError,
    OutputError,
    RunError,
)

__version__ = _core.__version__
__all__ = [
    "Model",
    "Run",
    "Summary",
    "Cycle",
    "View",
    "view",
    "sweep",
    "sensitivity",
    "Sensitivity",
    "local_sensitivity",
    "infer",
    "Inference",
    "fit_gm1",
    "isometric",
    "isometric_protocol",
    "GastricMillError",
    "ConfigError",
    "InputError",
    "LimitError",
    "OutputError",
    "RunError",
    "StabilityWarning",
    "THETA",
    "PATHS",
    "MUSCLES",
    "CUSPS",
]

SpikeTimes = Union[Sequence[float], np.ndarray]
SpikeInput = Mapping[str, Union[SpikeTimes, Sequence[SpikeTimes], Mapping[str, SpikeTimes]]]


def _overrides(set: Union[None, Mapping[str, Any], Sequence[str]]) -> Union[None, Dict[str, Any], List[str]]:
    """`{"muscles.gm1.v0": 5.06}` (the values cross typed; the core checks
    them) or `["muscles.gm1.v0=5.06"]` (PATH=VALUE texts, as `--set`)."""
    if set is None:
        return None
    if isinstance(set, Mapping):
        return {str(k): (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in set.items()}
    if isinstance(set, str):
        return [set]
    return [str(s) for s in set]


def _progress(progress: Union[None, bool, Callable[[float], Any]], label: str, unit: str):
    """The core's `(done, total)` callback (simulated s of a run, runs of a
    sweep): the given callable of the fraction done, a tqdm bar in `unit`
    labelled `label` as given for `True` (when tqdm is installed), or none."""
    if progress is None or progress is False:
        return None, None
    if progress is True:
        try:
            from tqdm.auto import tqdm
        except ImportError:
            return None, None
        bar = tqdm(total=None, desc=label, unit=unit)

        def update(done: float, total: float) -> None:
            bar.total = total
            bar.n = done if unit == "runs" else round(done, 2)
            bar.refresh()

        return update, bar
    if not callable(progress):
        raise ConfigError("progress: expected a callable of the fraction done, True or None")

    def fraction(done: float, total: float) -> None:
        progress(done / total if total > 0 else 1.0)

    return fraction, None


def _spike_table(spikes: SpikeInput, max_spikes: int) -> Dict[str, Dict[str, list]]:
    """Neuron type -> cell -> times, from an array (one cell), a list of
    arrays (cells 1, 2, ...) or a dict of cells. Checked before anything is
    converted: real numbers only, at least one spike, at most `max_spikes`."""
    cells_of: Dict[str, Dict[str, np.ndarray]] = {}
    total = 0
    for neuron, v in spikes.items():
        cells: Dict[str, Any]
        if isinstance(v, Mapping):
            cells = {str(c): t for c, t in v.items()}
        else:
            arr = v if isinstance(v, np.ndarray) else None
            nested = arr is None and len(v) > 0 and not np.isscalar(v[0])
            if arr is not None and arr.ndim == 2:
                nested, v = True, list(arr)
            cells = {str(i + 1): t for i, t in enumerate(v)} if nested else {"1": v}
        arrays = {}
        for c, t in cells.items():
            a = np.asarray(t)
            if np.iscomplexobj(a) or a.dtype.kind not in "iuf":
                raise InputError(
                    f"spikes[{str(neuron)!r}][{c!r}]: spike times must be real numbers (s), "
                    f"not {a.dtype}"
                )
            total += a.size
            if total > max_spikes:
                raise LimitError(
                    f"refused before starting (spikes): the spike table has more than {max_spikes} "
                    "spikes, the limit; raise max_spikes= if that is meant"
                )
            arrays[c] = a
        cells_of[str(neuron)] = arrays
    if total == 0:
        raise InputError("the spike table has no spike times: give at least one spike of a neuron type")
    return {n: {c: a.astype(float).ravel().tolist() for c, a in cells.items()} for n, cells in cells_of.items()}


def _settings(
    output_step, max_duration, max_steps, max_output, max_spikes, dt=None, rtol=None, atol=None
) -> Optional[Dict[str, float]]:
    """The run settings given (None: the model's solver, the default limits)."""
    given = {
        "output_step": output_step,
        "dt": dt,
        "rtol": rtol,
        "atol": atol,
        "max_duration": max_duration,
        "max_steps": max_steps,
        "max_output": max_output,
        "max_spikes": max_spikes,
    }
    out = {}
    for k, v in given.items():
        if v is None:
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise ConfigError(f"{k}={v!r}: must be a number")
        out[k] = float(v)
    return out or None


class _Record(Mapping[str, Any]):
    """A typed result that still reads as the dict of run.json: `r.gap_open`
    and `r["gap_open"]` alike, equal to that dict; `to_dict()` gives
    run.json's entry."""

    _renamed: Dict[str, str] = {}

    def to_dict(self) -> Dict[str, Any]:
        """run.json's keys and values."""
        return {k: self[k] for k in self}

    def __getitem__(self, key: str) -> Any:
        back = {v: k for k, v in self._renamed.items()}
        attr = back.get(key, key)
        if attr not in {f.name for f in fields(self)}:  # type: ignore[arg-type]
            raise KeyError(key)
        return getattr(self, attr)

    def __iter__(self) -> Iterator[str]:
        return (self._renamed.get(f.name, f.name) for f in fields(self))  # type: ignore[arg-type]

    def __len__(self) -> int:
        return len(fields(self))  # type: ignore[arg-type]

    @classmethod
    def _from(cls, d: Mapping[str, Any], **extra: Any):
        back = {v: k for k, v in cls._renamed.items()}
        return cls(**{back.get(k, k): v for k, v in d.items()}, **extra)


@dataclass(frozen=True, eq=False)
class Summary(_Record):
    """The chewing metrics averaged over the steady cycles (docs/simulate.md);
    lengths in mm, the closure phase in cycles."""

    cycles: int
    """Steady cycles averaged."""
    forward_excursion: float
    """Range of the medial cusp's forward position (y), mm."""
    gap_open: float
    """Largest lateral gap, mm."""
    gap_closed: float
    """Smallest lateral gap, mm."""
    closure_phase: float
    """Phase at which the lateral teeth close, cycles (0-1)."""
    forward_while_closed: float
    """Forward travel of the medial cusp while the lateral teeth are closed,
    mm: the seed's comparison."""
    cut_and_grind: int
    """Steady cycles classed cut-and-grind."""
    squeeze: int
    """Steady cycles classed squeeze."""
    other: int
    """Other steady cycles."""


@dataclass(frozen=True, eq=False)
class Cycle(_Record):
    """One cycle's chewing metrics (docs/simulate.md); times in s, lengths in
    mm, the closure phase in cycles. `kind` is run.json's `class`."""

    _renamed = {"kind": "class"}

    start: float
    """Start, s."""
    end: float
    """End, s."""
    forward_excursion: float
    """Range of the medial cusp's y, mm."""
    gap_open: float
    """Largest lateral gap, mm."""
    gap_closed: float
    """Smallest lateral gap, mm."""
    closure_phase: float
    """Closure phase, cycles."""
    forward_while_closed: float
    """Forward travel of the medial cusp while closed, mm."""
    kind: str
    """"cut-and-grind", "squeeze" or "other"."""
    steady: bool
    """Whether the summary averages it (all cycles but the first when there
    are two or more)."""


class StabilityWarning(UserWarning):
    """A fixed step outside its method's stability region somewhere along a
    run (run.record["stiffness"]; docs/model.md)."""


class Run:
    """One run: arrays row by row (one row per output step), the summary
    and cycles of the chewing analysis, and the record `simulate` writes as
    run.json."""

    def __init__(self, raw: dict):
        self.name: str = raw["name"]
        self.t: np.ndarray = raw["t"]
        self.theta: np.ndarray = raw["theta"]
        self.cusps: np.ndarray = raw["cusps"]
        self.length: np.ndarray = raw["length"]
        self.force: np.ndarray = raw["force"]
        self.ce_length: np.ndarray = raw["ce_length"]
        self.activation: np.ndarray = raw["activation"]
        self.record: dict = raw["record"]
        self._data = raw["data"]
        if raw.get("stability_warning"):
            warnings.warn(raw["stability_warning"], StabilityWarning, stacklevel=3)

    def save(self, out: Union[str, Path] = "out") -> Path:
        """Writes the run's folder `out/NAME` as `cargo xtask simulate --out
        out` does: trajectory.csv, run.json, spikes.csv (or network.csv),
        figure5.svg, cycles.svg, cusp-paths.svg and view.html, the same bytes
        (run.json's wall time aside). The folder is written whole or not at
        all: a previous one of that name is replaced only when the new one is
        complete; another writer at work on it raises OutputError. Returns the
        folder."""
        path, notes = self._data.save(str(out))
        for note in notes:
            warnings.warn(note, stacklevel=2)
        return Path(path)

    @property
    def spikes(self) -> Dict[str, Dict[str, np.ndarray]]:
        """The spike trains that drove the run, by neuron type and cell
        (`{"GM": {"1": times}}`, s; spikes.csv's); empty for a network run."""
        return {n: dict(cells) for n, cells in self._data.spikes().items()}

    @property
    def rates(self) -> Optional[Dict[str, np.ndarray]]:
        """A network-driven run's network.csv columns (`t`, `rate_LG`... Hz,
        `v_LG`... cell potentials) as arrays; None for a spike-driven run."""
        rates = self._data.rates()
        return None if rates is None else dict(rates)

    @property
    def summary(self) -> Optional[Summary]:
        """Means over the steady cycles (None: no steady cycle, no metrics)."""
        s = self.record.get("summary")
        return None if s is None else Summary._from(s)

    @property
    def cycles(self) -> List[Cycle]:
        """Every cycle's metrics and class, each with `steady`: whether it is
        one of the cycles the summary averages (all but the first when there
        are two or more, as docs/simulate.md says)."""
        cycles = self.record.get("cycles", [])
        return [Cycle._from(c, steady=k > 0 or len(cycles) == 1) for k, c in enumerate(cycles)]

    @property
    def gap(self) -> np.ndarray:
        """The lateral gap, mm: the distance between the two lateral cusps,
        the quantity the chewing metrics' `closed` rule reads. The model is
        left-right symmetric: the right lateral cusp is the left one
        mirrored in the midline, so the gap is twice the left cusp's x."""
        return 2.0 * self.cusps[:, CUSPS.index("lateral_x")]

    def displacement(self) -> np.ndarray:
        """The cusps' displacements from rest (their positions at t = 0), mm,
        n x 5 in `gm.CUSPS` order: what every figure of the project shows
        (`cusps` are absolute positions in the carapace frame)."""
        return self.cusps - self.cusps[0]

    def columns(self) -> Dict[str, np.ndarray]:
        """The columns of trajectory.csv, by the same names."""
        cols: Dict[str, np.ndarray] = {"t": self.t}
        cols.update({n: self.theta[:, i] for i, n in enumerate(THETA)})
        cols.update({n: self.cusps[:, i] for i, n in enumerate(CUSPS)})
        for i, m in enumerate(MUSCLES):
            cols[f"{m}_length"] = self.length[:, i]
            cols[f"{m}_ce_length"] = self.ce_length[:, i]
            cols[f"{m}_force"] = self.force[:, i]
            cols[f"{m}_activation"] = self.activation[:, i]
        for j, p in enumerate(PATHS[len(MUSCLES):]):
            k = len(MUSCLES) + j
            cols[f"{p}_length"] = self.length[:, k]
            cols[f"{p}_force"] = self.force[:, k]
        return cols

    def to_pandas(self):
        """The trajectory as a pandas DataFrame (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(self.columns())

    def view_html(self) -> str:
        """The run's 3-D view, the self-contained page `view.html` is (the
        ossicles, muscles and teeth in motion, with the trace strip)."""
        return view(self).html

    def _repr_html_(self) -> str:
        """In a notebook a run shows its 3-D view (`gm.view(a, b)` for two
        side by side)."""
        return view(self)._repr_html_()

    def __repr__(self) -> str:
        s = self.summary
        tail = f", forward while closed {s.forward_while_closed:.3f} mm" if s else ", no steady cycle"
        return f"<Run {self.name}: {len(self.t)} rows to t = {self.t[-1]:.3f} s{tail}>"


class View:
    """The 3-D view of one or more runs side by side (the page of `cargo
    xtask view A B`), in memory: shown inline by a notebook, `html` the
    self-contained page, `save(path)` writes it."""

    def __init__(self, html: str, height: int = 640):
        self.html = html
        self.height = height

    def _repr_html_(self) -> str:
        import html as _html

        # The page in a sandboxed frame of its own, as folium and plotly do:
        # its script and style cannot touch the notebook's.
        return (f'<iframe srcdoc="{_html.escape(self.html, quote=True)}" '
                f'style="width:100%;height:{int(self.height)}px;border:0" '
                'sandbox="allow-scripts allow-downloads" loading="lazy"></iframe>')

    def save(self, path: Union[str, Path]) -> Path:
        """Writes the page (whole or not at all, with the user's umask)."""
        from ._files import write_whole

        data = self.html.encode()

        def write(tmp: str) -> None:
            Path(tmp).write_bytes(data)

        return write_whole(Path(path), write)


def view(*runs: "Run", title: Optional[str] = None, height: int = 640) -> View:
    """The 3-D view of `runs` side by side: `gm.view(spontaneous, proctolin)`
    in a notebook shows the pair, on one colour scale of force. `title`
    defaults to the runs' names."""
    if not runs or not all(isinstance(r, Run) for r in runs):
        raise InputError("view: give one or more runs (gm.Run)")
    name = title if title is not None else " vs ".join(r.name for r in runs)
    return View(_core.view_page(name, [r._data for r in runs]), height)


class Model:
    """The gastric mill model: `Model()` is the shipped one; `Model(path)` a
    model file with its geometry and muscles; `set` changes numbers by the
    sweeps' config paths, e.g. `{"muscles.gm1.v0": 5.06}`."""

    def __init__(self, path: Union[None, str, Path] = None, set=None):
        self._m = _core.Model(None if path is None else str(path), _overrides(set))

    @property
    def hash(self) -> str:
        """The model's hash, as in run.json."""
        return self._m.hash

    @property
    def overrides(self) -> list:
        return list(self._m.overrides)

    def run(
        self,
        input: Union[None, str, Path, SpikeInput] = None,
        *,
        stimulate: Optional[Mapping[str, Any]] = None,
        duration: Optional[float] = None,
        integrator: Optional[str] = None,
        lag_check: bool = True,
        set=None,
        name: str = "spikes",
        source: Optional[str] = None,
        progress: Union[None, bool, Callable[[float], Any]] = None,
        output_step: Optional[float] = None,
        dt: Optional[float] = None,
        rtol: Optional[float] = None,
        atol: Optional[float] = None,
        max_duration: Optional[float] = None,
        max_steps: Optional[int] = None,
        max_output: Optional[int] = None,
        max_spikes: Optional[int] = None,
    ) -> Run:
        """Runs a motor input: a preset name (`"spontaneous"`, `"proctolin"`), a
        burst-pattern TOML file, a spike CSV (`.csv`), or spike times per neuron
        type (`{"GM": times}`, `{"GM": [cell1, cell2]}`, `{"GM": {"a": times}}`).
        `duration` in s (default: 5 periods of a pattern, the last spike + 2 s);
        `integrator` "rk4", "adaptive" or "rosenbrock" (default: the model's);
        `set` changes a pattern's numbers (`{"pattern.period": 9}`); `source`
        names where spike times given as a table came from (run.json's
        `input`; default the file a `gastric_mill.io` reader read, else "the
        spike table"); `progress` a
        callable of the fraction done, or True for a tqdm bar. `output_step`
        (s) sets the interval between rows (default: the model's, 0.01 s);
        `dt` (s, RK4's step), `rtol` and `atol` (the adaptive integrators'
        tolerances) the solver, as `--dt`, `--rtol`, `--atol` (default: the
        model's); `max_duration` (s), `max_steps`, `max_output` (bytes) and
        `max_spikes` raise the limits that refuse absurd work before it
        starts, as the command line's `--max-*` flags (docs/guarantees.md).

        `stimulate` stimulates muscles directly, as the seed's wire electrode
        (docs/simulate.md), bypassing their nerves: `{"gm6b": (20, 0, 1)}`
        (Hz from start to stop, s), `{"gm6b": 20}` (the whole run), or
        `{"gm6b": {"frequency_hz": 20, "start": 0, "stop": 1, "trains": 3,
        "period": 2}}`; with an input it adds to it, alone (`input=None`) it
        runs from rest with no motor neuron active, until 2 s after the last
        train unless `duration` is given."""
        settings = _settings(output_step, max_duration, max_steps, max_output, max_spikes, dt, rtol, atol)
        stim = None if stimulate is None else _stimulation(stimulate)
        if input is None:
            if stim is None:
                raise InputError("run: give an input (a preset, a file or spike times), or stimulate=")
            if set:
                raise ConfigError("set: a run of stimulate= alone has no pattern numbers to set")
            cb, bar = _progress(progress, "stimulate", "s")
            try:
                raw = self._m.run_stimulation(stim, duration, integrator, lag_check, cb, settings)
            finally:
                if bar is not None:
                    bar.close()
            return Run(raw)
        label = name if isinstance(input, Mapping) else Path(str(input)).stem
        if isinstance(input, Mapping):
            limit = max_spikes if max_spikes is not None else _core.default_limits()["max_spikes"]
            table = _spike_table(input, int(limit))
        cb, bar = _progress(progress, label, "s")
        try:
            if isinstance(input, Mapping):
                origin = source if source is not None else getattr(input, "source", None)
                raw = self._m.run_spike_table(
                    table, name, duration, integrator, lag_check, cb, settings,
                    "the spike table" if origin is None else str(origin), stim,
                )
            elif str(input).lower().endswith(".csv"):
                if set:
                    raise ConfigError(f"set: {input} is a spike file, which has no pattern numbers to set")
                raw = self._m.run_spike_csv(str(input), duration, integrator, lag_check, cb, settings, stim)
            else:
                raw = self._m.run_pattern(
                    str(input), duration, integrator, lag_check, _overrides(set), cb, settings, stim
                )
        finally:
            if bar is not None:
                bar.close()
        return Run(raw)

    def muscle_actions(
        self,
        frequency_hz: float = 20.0,
        start: float = 0.0,
        stop: float = 1.0,
        *,
        duration: Optional[float] = None,
        as_frame: bool = False,
    ):
        """What each muscle does to the teeth alone: each stimulated from rest
        with one train (`frequency_hz` from `start` to `stop`, s), runs of
        `duration` s (default 2 s after the train), as `cargo xtask actions`.
        One row per muscle: its `role`, `as_role` (whether the teeth moved as
        the role says), and each cusp's peak displacement from an unstimulated
        run (`medial_x_mm` ... `lateral_z_mm`), its size (`*_peak_mm`) and
        time (`*_peak_s`); a structured array, or a DataFrame."""
        rows = self._m.muscle_actions(float(frequency_hz), float(start), float(stop), duration)
        cols: Dict[str, np.ndarray] = {}
        for key in rows[0]:
            values = [r[key] for r in rows]
            if key in ("muscle", "role", "divergence"):
                cols[key] = np.array(values, dtype=object)
            elif key == "as_role":
                cols[key] = np.array(values, dtype=bool)
            else:
                cols[key] = np.array(values, dtype=np.float64)
        return _records(cols, as_frame)

    def run_network(
        self,
        network: Union[None, str, Path] = None,
        *,
        closed: bool = True,
        modulator: Optional[str] = None,
        duration: Optional[float] = None,
        integrator: Optional[str] = None,
        lag_check: bool = True,
        progress: Union[None, bool, Callable[[float], Any]] = None,
        output_step: Optional[float] = None,
        dt: Optional[float] = None,
        rtol: Optional[float] = None,
        atol: Optional[float] = None,
        max_duration: Optional[float] = None,
        max_steps: Optional[int] = None,
        max_output: Optional[int] = None,
    ) -> Run:
        """The closed loop: the mill driven by the network model of the gastric
        circuit (`network`: a network TOML; default the shipped
        configs/network/gastric.toml), with sensory feedback (`closed=True`, the
        intact animal) or without (the isolated ganglion), under a network
        modulator preset (`modulator="proctolin"`); 60 s by default. The
        network's rates are in `run.rates`. Same run as `cargo xtask simulate
        --network FILE [--closed-loop|--open-loop] [--modulator M]`."""
        settings = _settings(output_step, max_duration, max_steps, max_output, None, dt, rtol, atol)
        which = "closed" if closed else "open"
        cb, bar = _progress(progress, f"network-{which}", "s")
        try:
            raw = self._m.run_network(
                None if network is None else str(network), closed, modulator, duration, integrator, lag_check, cb, settings
            )
        finally:
            if bar is not None:
                bar.close()
        return Run(raw)


def _stimulation(stimulate: Mapping[str, Any]) -> List[tuple]:
    """`stimulate=` as the core takes it: per muscle (frequency Hz, start s or
    None, stop s or None, trains, period s)."""
    if not isinstance(stimulate, Mapping):
        raise InputError(f"stimulate: a dict of muscle -> train, not {type(stimulate).__name__}")
    out = []
    for muscle, spec in stimulate.items():
        where = f"stimulate[{muscle!r}]"
        if isinstance(spec, Mapping):
            unknown = set(spec) - {"frequency_hz", "start", "stop", "trains", "period"}
            if unknown or "frequency_hz" not in spec:
                raise InputError(
                    f"{where}: keys frequency_hz (needed), start, stop, trains, period; "
                    f"got {sorted(spec)}"
                )
            train = (spec["frequency_hz"], spec.get("start"), spec.get("stop"),
                     spec.get("trains", 1), spec.get("period", 0.0))
        elif isinstance(spec, (list, tuple)):
            if len(spec) != 3:
                raise InputError(f"{where}: (frequency Hz, start s, stop s), not {spec!r}")
            train = (spec[0], spec[1], spec[2], 1, 0.0)
        elif isinstance(spec, (int, float, np.number)) and not isinstance(spec, bool):
            train = (spec, None, None, 1, 0.0)
        else:
            raise InputError(f"{where}: a frequency (Hz), (frequency, start, stop) or a dict, not {spec!r}")
        try:
            f, a, b, n, p = train
            out.append((str(muscle), float(f), None if a is None else float(a),
                        None if b is None else float(b), int(n), float(p)))
        except (TypeError, ValueError) as e:
            raise InputError(f"{where}: {e}") from None
    return out


def _table(columns: Mapping[str, Any], as_frame: bool):
    """Typed columns from the core (NumPy arrays; text as lists of str) as a
    structured array (or a DataFrame)."""
    return _records({k: v if isinstance(v, np.ndarray) else np.array(v, dtype=object)
                     for k, v in columns.items()}, as_frame)


def _records(cols: Dict[str, np.ndarray], as_frame: bool):
    """Columns of equal length as a structured array (or a DataFrame)."""
    if as_frame:
        import pandas as pd

        return pd.DataFrame(cols)
    n = len(next(iter(cols.values()))) if cols else 0
    out = np.empty(n, dtype=[(k, c.dtype) for k, c in cols.items()])
    for k, c in cols.items():
        out[k] = c
    return out


def _run_sweep(path, set, threads, progress, analyse=None, bootstrap=1000, out=None, resume=False,
               as_frame=False):
    cb, bar = _progress(progress, Path(str(path)).stem, "runs")
    try:
        raw = _core.sweep(str(path), _overrides(set), threads, cb, analyse, bootstrap,
                          None if out is None else str(out), bool(resume))
    except KeyboardInterrupt as e:
        partial = getattr(e, "partial", None)
        if isinstance(partial, dict):
            e.partial = _table(partial, as_frame)
        raise
    finally:
        if bar is not None:
            bar.close()
    for note in raw["warnings"]:
        warnings.warn(note, stacklevel=3)
    return raw


def sweep(
    path: Union[str, Path],
    *,
    set=None,
    threads: Optional[int] = None,
    progress: Union[None, bool, Callable[[float], Any]] = None,
    as_frame: bool = False,
    out: Union[None, str, Path] = None,
    resume: bool = False,
):
    """Runs a sweep file (grid, Latin hypercube, Sobol or Morris design;
    docs/sweep.md) on all cores with the GIL released, and returns its results
    as a NumPy structured array, one record per run in run order, with the
    columns of `cargo xtask sweep`'s results file (the same values, typed
    by the core, no text parsed here); a pandas DataFrame with
    `as_frame=True`. Every column has its
    type whatever the runs did: `run` int, `complete` (and `holds`) bool,
    parameters and metrics float, counts too (`cycles`, `steps`, ...), NaN
    where a run has no value (no steady cycle, not set up); `error` and
    `plan` text. `set` changes the base
    configs (`{"muscles.gm1.v0": 5.06}`); `threads` the number of threads
    (default: all cores). `out` a results file written as the runs finish,
    the command line's (`cargo xtask sweep` and `sweep status`, `merge`,
    `analyse` read it); an existing one is refused unless `resume=True`,
    which keeps its valid rows and runs only the missing ones. Ctrl-C stops
    the sweep (the runs under way finish) and raises KeyboardInterrupt with
    the finished records in `e.partial`; `out` keeps them too, for a resume.
    `progress=True` counts runs (`7/12 runs`)."""
    raw = _run_sweep(path, set, threads, progress, out=out, resume=resume, as_frame=as_frame)
    return _table(raw["columns"], as_frame)


Sensitivity = namedtuple("Sensitivity", ["results", "indices"])
Sensitivity.__doc__ = """A sweep's results (one record per run) and its indices (one per
metric, parameter and index: Sobol S1/ST, Morris mu*/sigma, or PRCC, with
their intervals)."""


def sensitivity(
    path: Union[str, Path],
    *,
    metrics: Optional[Sequence[str]] = None,
    bootstrap: int = 1000,
    set=None,
    threads: Optional[int] = None,
    progress: Union[None, bool, Callable[[float], Any]] = None,
    as_frame: bool = False,
) -> Sensitivity:
    """Global sensitivity: runs a Sobol, Morris or Latin-hypercube sweep file
    as `sweep` does and analyses it as `cargo xtask sweep analyse` (Sobol
    first-order and total indices with bootstrap intervals, Morris mu* and
    sigma, or partial rank correlations, by the design; docs/sweep.md).
    `metrics` are results columns (default: forward_excursion, gap_closed,
    closure_phase, forward_while_closed). Returns `(results, indices)`;
    `indices` has the columns of indices.csv: metric, parameter, index,
    value, ci_low, ci_high (NaN where the method gives no interval: a
    p-value, Morris's mu and sigma)."""
    raw = _run_sweep(path, set, threads, progress, list(metrics or []), int(bootstrap), as_frame=as_frame)
    return Sensitivity(
        _table(raw["columns"], as_frame),
        _table(raw["indices"], as_frame),
    )


def local_sensitivity(path: Union[str, Path], *, step: float = 0.01, set=None, as_frame: bool = False):
    """Local sensitivities at a sweep file's base point, as `cargo xtask
    sensitivity`: for each of its parameters the elasticity (dm/m)/(dp/p) of
    each chewing metric by central differences at p(1 +- step). One record
    per parameter: `parameter`, `base`, and one column per metric."""
    raw = _core.local_sensitivity(str(path), _overrides(set), float(step))
    cols: Dict[str, Any] = {"parameter": np.array(raw["parameter"], dtype=object),
                            "base": np.array(raw["base"], dtype=float)}
    values = np.array(raw["values"], dtype=float).reshape(len(raw["parameter"]), len(raw["metrics"]))
    for j, m in enumerate(raw["metrics"]):
        cols[m] = values[:, j]
    return _records(cols, as_frame)


Inference = namedtuple("Inference", ["samples", "marginals", "correlations", "report", "raw"])
Inference.__doc__ = """An inference's result: `samples` (one record per particle: each
unknown by its config path, and `log_likelihood` for a trajectory's
posterior, `distance` for an ABC file's compatible set), `marginals` (one
record per unknown: mean, sd, median, q05, q95, and `shrinkage`, the 90 %
interval over the prior's), `correlations` (unknowns x unknowns, on the
priors' scales), `report` (the text of report.txt) and `raw` (everything,
as the core returned it). For a CMA-ES file `samples` holds the best point
alone and `marginals`, `correlations` are empty."""


def infer(path: Union[str, Path], *, set=None, checkpoint: Union[None, str, Path] = None,
          progress: Optional[Callable[[int, float, int], Any]] = None, as_frame: bool = False) -> Inference:
    """From an observed cusp trajectory (or a chewing stated by class and
    metrics) back to the unknown numbers, as `cargo xtask infer`
    (docs/inverse.md): the inference file's unknowns (config paths with
    prior ranges), target and method. `checkpoint`: a file the population
    is written to after every stage and resumed from when it exists (a
    killed or interrupted inference goes on where it was, to the same
    particles). `progress(stage, level, simulations)` after every stage
    (the level: SMC's temperature, 1 at the posterior; ABC's tolerance, 1
    at the target's); an exception it raises, or Ctrl-C, stops the
    inference there."""
    raw = _core.infer(str(path), _overrides(set), None if checkpoint is None else str(checkpoint), progress)
    names = list(raw["names"])
    if raw["method"] in ("smc", "abc"):
        samples = np.array(raw["samples"], dtype=float).reshape(-1, len(names))
        cols: Dict[str, Any] = {n: samples[:, j] for j, n in enumerate(names)}
        score = "log_likelihood" if raw["method"] == "smc" else "distance"
        cols[score] = np.array(raw[score], dtype=float)
        keys = ["mean", "sd", "median", "q05", "q95", "shrinkage"]
        marg: Dict[str, Any] = {"name": np.array(names, dtype=object)}
        for k in keys:
            marg[k] = np.array([m[k] for m in raw["marginals"]], dtype=float)
        corr = np.array(raw["correlations"], dtype=float).reshape(len(names), len(names))
        return Inference(_records(cols, as_frame), _records(marg, as_frame), corr, raw["report"], raw)
    best = {n: np.array([v], dtype=float) for n, v in zip(names, raw["best"])}
    cost = "minus_log_likelihood" if raw["target"] == "trajectory" else "distance"
    best[cost] = np.array([raw["cost"]], dtype=float)
    empty = {"name": np.array([], dtype=object)}
    return Inference(_records(best, as_frame), _records(empty, as_frame), np.zeros((0, 0)), raw["report"], raw)


_TRACE_KEYS = {"tension", "dt", "t", "muscle_length", "frequency_hz", "train_start", "train_stop",
               "trains", "train_period", "name"}


def _traces_arrays(traces: Sequence[Mapping[str, Any]]) -> List[Dict[str, Any]]:
    """Traces given as arrays (s, mN, mm), their keys checked and defaults
    filled, as the core takes them (numbers, no text)."""
    if isinstance(traces, Mapping) or not isinstance(traces, Sequence) or not traces:
        raise InputError("traces: expected a non-empty list of dicts, one per trace")
    out: List[Dict[str, Any]] = []
    for i, tr in enumerate(traces):
        where = f"trace[{i}]"
        if not isinstance(tr, Mapping):
            raise InputError(f"{where}: expected a dict with tension, dt (or t), muscle_length, "
                             "frequency_hz, train_start, train_stop")
        unknown = sorted(set(tr) - _TRACE_KEYS)
        if unknown:
            raise InputError(f"{where}: unknown key {unknown[0]!r} (expected {', '.join(sorted(_TRACE_KEYS))})")
        for k in ("tension", "muscle_length", "frequency_hz", "train_start", "train_stop"):
            if k not in tr:
                raise InputError(f"{where}: missing {k!r}")
        tension = np.asarray(tr["tension"], dtype=float).ravel()
        if "t" in tr and "dt" in tr:
            raise InputError(f"{where}: give either 't' (sample times) or 'dt' (the interval), not both")
        if "t" in tr:
            t = np.asarray(tr["t"], dtype=float).ravel()
            if t.shape != tension.shape:
                raise InputError(f"{where}: 't' has {t.size} samples, 'tension' {tension.size}")
        elif "dt" in tr:
            t = np.arange(tension.size) * float(tr["dt"])
        else:
            raise InputError(f"{where}: missing 'dt' (the sampling interval, s) or 't' (sample times, s)")
        out.append({
            "name": str(tr.get("name", f"trace{i}")),
            "t": t.tolist(),
            "tension": tension.tolist(),
            **{k: float(tr[k]) for k in ("muscle_length", "frequency_hz", "train_start", "train_stop")},
            "trains": int(tr.get("trains", 1)),
            "train_period": float(tr.get("train_period", 0.0)),
        })
    return out


def fit_gm1(
    data: Union[str, Path, Sequence[Mapping[str, Any]]],
    config: Union[str, Path],
    *,
    set=None,
    progress: Optional[Callable[[int, int, float], Any]] = None,
) -> dict:
    """Fits the muscle model to isometric gm1 tension traces (docs/fit.md), as
    `cargo xtask fit-gm1 --data DATA --config CONFIG`: `data` a folder with
    manifest.toml and its trace CSVs, or the traces as arrays: a list of dicts
    with `tension` (mN), `dt` (s) or `t` (s, from 0, uniform), `muscle_length`
    (mm), `frequency_hz`, `train_start` and `train_stop` (s), optionally
    `trains`, `train_period` (s) and `name`. `config` the fit file
    (configs/fit/gm1.toml). Returns fit.json's report as a dict, with
    `warnings` and `problems` (a fit with problems is not usable as it is).
    `progress` is called with (start, iteration, cost); Ctrl-C stops the fit
    (KeyboardInterrupt, no report)."""
    if isinstance(data, (str, Path)):
        raw = _core.fit_gm1(str(data), str(config), _overrides(set), progress)
    else:
        raw = _core.fit_gm1_traces("the traces given to fit_gm1", _traces_arrays(data), str(config),
                                   _overrides(set), progress)
    report = raw["report"]
    report["warnings"] = list(raw["warnings"])
    report["problems"] = list(raw["problems"])
    return report


def isometric(path: Union[str, Path], *, set=None) -> Dict[str, np.ndarray]:
    """One isometric experiment on one muscle (a file with a `[stimulus]`,
    docs/fit.md; e.g. configs/isometric/gm1_20hz.toml), as `cargo xtask
    isometric FILE`: its tension CSV's columns `t` (s), `n`, `e`, `a`, `l_c`
    (mm), `tension` (mN) as arrays. `set` changes the file's numbers
    (`{"experiment.stimulus.frequency_hz": 10}`)."""
    return dict(_core.isometric(str(path), _overrides(set)))


def isometric_protocol(path: Union[str, Path], *, set=None) -> list:
    """A protocol of isometric runs (a file with a `[protocol]`,
    docs/activation.md; e.g. configs/isometric/stein2006.toml), as `cargo
    xtask isometric FILE`: repeated trains, a burst grid or a replayed spike
    train, once per model variant, in parallel. One dict per run: `variant`,
    `label`, `frequency_hz`, `interval_s`, `spikes`, `passive_mN`,
    `onsets_s`, `peaks_mN` and `active_mN` (per train, arrays),
    `last_over_first` (augmentation when > 1), and its rows `t`, `n`, `e`,
    `a`, `l_c`, `tension` as arrays; the numbers of traces.csv and peaks.csv."""
    return [dict(r) for r in _core.isometric_protocol(str(path), _overrides(set))]
