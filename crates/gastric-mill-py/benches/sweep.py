"""A sweep from Python against `cargo xtask sweep`: configs/sweeps/scale.toml
(60 s proctolin runs, Rosenbrock at 2e-4, a Latin hypercube over three
numbers) cut to its first SAMPLES samples (default 1 000), both on all cores,
alternating, REPEATS times (default 2): the wall time of each, and the CPU
time (user + system, of this process for Python and of the child for the
command line), which this VM's stolen time disturbs less than the wall
time. A benchmark, not a test: run it by hand,

    target/python-venv/bin/python crates/gastric-mill-py/benches/sweep.py [REPEATS] [SAMPLES]

after `cargo xtask test` has built the package and the release binary."""

import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gastric_mill as gm

R = int(sys.argv[1]) if len(sys.argv) > 1 else 2
N = int(sys.argv[2]) if len(sys.argv) > 2 else 1000
ROOT = Path(__file__).resolve().parents[3]
XTASK = ROOT / "target" / "release" / "xtask"


def cpu(who: int) -> float:
    r = resource.getrusage(who)
    return r.ru_utime + r.ru_stime


with tempfile.TemporaryDirectory() as d:
    text = (ROOT / "configs" / "sweeps" / "scale.toml").read_text().replace("samples = 10000", f"samples = {N}")
    sweep = Path(d) / f"scale{N}.toml"
    sweep.write_text(text)
    py, cli, py_cpu, cli_cpu = [], [], [], []
    for k in range(R):
        t, c = time.perf_counter(), cpu(resource.RUSAGE_SELF)
        table = gm.sweep(sweep)
        py.append(time.perf_counter() - t)
        py_cpu.append(cpu(resource.RUSAGE_SELF) - c)
        out = Path(d) / f"out{k}"
        t, c = time.perf_counter(), cpu(resource.RUSAGE_CHILDREN)
        subprocess.run([str(XTASK), "sweep", str(sweep), "--out", str(out)], check=True, capture_output=True)
        cli.append(time.perf_counter() - t)
        cli_cpu.append(cpu(resource.RUSAGE_CHILDREN) - c)
    assert len(table) == N


def show(what: str, xs: list) -> float:
    m = statistics.median(xs)
    print(f"{what}: {', '.join(f'{x:.1f}' for x in xs)} s (median {m:.1f})")
    return m


p, c = show("python gm.sweep, wall  ", py), show("cargo xtask sweep, wall", cli)
print(f"wall: python / cli {p / c:.3f} ({100 * (p - c) / c:+.1f} %)")
p, c = show("python gm.sweep, CPU   ", py_cpu), show("cargo xtask sweep, CPU ", cli_cpu)
print(f"CPU:  python / cli {p / c:.3f} ({100 * (p - c) / c:+.1f} %)")
