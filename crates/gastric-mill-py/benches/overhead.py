"""The Python package's overhead against the command line's in-process time,
for the shipped 50 s proctolin run (RK4, no lag check): the median of N runs
of `Model().run("proctolin")` against the median `wall_time_s` that
`cargo xtask simulate` records in run.json (the run alone, without process
start or file writing). A benchmark, not a test: run it by hand,

    target/python-venv/bin/python crates/gastric-mill-py/benches/overhead.py [N]

after `cargo xtask test` has built the package and the release binary."""

import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gastric_mill as gm

N = int(sys.argv[1]) if len(sys.argv) > 1 else 10
ROOT = Path(__file__).resolve().parents[3]
XTASK = ROOT / "target" / "release" / "xtask"

model = gm.Model()
py = []
for _ in range(N):
    t = time.perf_counter()
    model.run("proctolin", lag_check=False)
    py.append(time.perf_counter() - t)

cli = []
with tempfile.TemporaryDirectory() as d:
    for _ in range(N):
        subprocess.run(
            [str(XTASK), "simulate", "--pattern", "proctolin", "--no-lag-check", "--out", d],
            check=True,
            capture_output=True,
        )
        cli.append(json.loads((Path(d) / "proctolin" / "run.json").read_text())["wall_time_s"])

p, c = statistics.median(py), statistics.median(cli)
print(f"python Model().run: median {p * 1e3:.1f} ms (min {min(py) * 1e3:.1f}) over {N}")
print(f"cli in-process:     median {c * 1e3:.1f} ms (min {min(cli) * 1e3:.1f}) over {N}")
print(f"overhead: {100 * (p - c) / c:+.1f} % of the command line's in-process time")
