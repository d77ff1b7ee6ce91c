"""A 1 000-run sweep from Python against `cargo xtask sweep`: configs/sweeps/scale.toml
(60 s proctolin runs, Rosenbrock at 2e-4, a Latin hypercube over three
numbers) cut to its first 1 000 samples, both on all cores, alternating,
wall time of each. A benchmark, not a test: run it by hand,

    target/python-venv/bin/python crates/gastric-mill-py/benches/sweep.py [REPEATS]

after `cargo xtask test` has built the package and the release binary."""

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gastric_mill as gm

R = int(sys.argv[1]) if len(sys.argv) > 1 else 2
ROOT = Path(__file__).resolve().parents[3]
XTASK = ROOT / "target" / "release" / "xtask"

with tempfile.TemporaryDirectory() as d:
    text = (ROOT / "configs" / "sweeps" / "scale.toml").read_text().replace("samples = 10000", "samples = 1000")
    sweep = Path(d) / "scale1000.toml"
    sweep.write_text(text)
    py, cli = [], []
    for k in range(R):
        t = time.perf_counter()
        table = gm.sweep(sweep)
        py.append(time.perf_counter() - t)
        out = Path(d) / f"out{k}"
        t = time.perf_counter()
        subprocess.run([str(XTASK), "sweep", str(sweep), "--out", str(out)], check=True, capture_output=True)
        cli.append(time.perf_counter() - t)
    assert len(table) == 1000
p, c = statistics.median(py), statistics.median(cli)
print(f"python gm.sweep:   {', '.join(f'{x:.1f}' for x in py)} s (median {p:.1f})")
print(f"cargo xtask sweep: {', '.join(f'{x:.1f}' for x in cli)} s (median {c:.1f})")
print(f"python / cli: {p / c:.3f} ({100 * (p - c) / c:+.1f} %)")
