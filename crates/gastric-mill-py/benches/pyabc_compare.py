"""gastric-mill's ABC-SMC (`gm.infer`, kind = "abc") against pyabc's
(Klinger, Rickert & Hasenauer 2018) on one problem of the mill: which LG
duty and closer (gm6b) strength give the shipped proctolin run's chewing,
its steady cycles' mean forward excursion and smallest gap each within a
tolerance (40 s runs, Rosenbrock at 1e-4). Both carry PARTICLES particles
(default 200) down the same tolerances (gastric-mill's adaptive ones,
handed to pyabc as a list) to 1, on the same simulator (the package's
runs), with pyabc given gastric-mill's simulation count as its budget;
the script prints each method's mean and standard deviation per unknown
(pyabc's importance-weighted), the differences in Monte Carlo standard
errors, the simulations and the wall times. The compatible set is the
same region for both, so the means and widths must agree within Monte
Carlo error. A benchmark, not a test (pyabc brings some 70 packages, a
few minutes of install that CI does not pay):

    python3 -m venv target/pyabc-venv
    target/pyabc-venv/bin/pip install -r crates/gastric-mill-py/benches/requirements-pyabc.txt target/wheels/gastric_mill-*.whl
    target/pyabc-venv/bin/python crates/gastric-mill-py/benches/pyabc_compare.py [PARTICLES]

after `cargo xtask test` has built the wheel. Last result in docs/inverse.md."""

import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import gastric_mill as gm

N = int(sys.argv[1]) if len(sys.argv) > 1 else 200
DURATION = 40.0
SOLVER = dict(integrator="rosenbrock", rtol=1e-4, atol=1e-4)
TOL = {"forward_excursion": 0.2, "gap_closed": 0.1}  # mm
DUTY = (0.3, 0.7)  # LG's duty, uniform
FACTOR = (0.5, 2.0)  # gm6b's strength about the shipped value, log-uniform

base = gm.Model().run("proctolin", duration=DURATION, lag_check=False, **SOLVER).summary
target = {k: float(base[k]) for k in TOL}

SPEC = f"""name = "pyabc-compare"
pattern = "proctolin"
duration = {DURATION}

[target.metrics]
forward_excursion = {{ value = {target['forward_excursion']!r}, tolerance = {TOL['forward_excursion']} }}
gap_closed = {{ value = {target['gap_closed']!r}, tolerance = {TOL['gap_closed']} }}

[method]
kind = "abc"
particles = {N}
seed = 1
keep_fraction = 0.5
max_moves = 10
max_simulations = 200000

[solver]
integrator = "rosenbrock"
dt = 0.001
rtol = 1e-4
atol = 1e-4
h_max = 0.05
output_step = 0.01

[[parameter]]
path = "pattern.neurons.LG.duty"
range = [{DUTY[0]}, {DUTY[1]}]
source = "assumed (benchmark)"

[[parameter]]
path = "muscles.gm6b.f_max"
factor = [{FACTOR[0]}, {FACTOR[1]}]
source = "assumed (benchmark)"
"""


def ours(d: Path):
    cfg = d / "abc.toml"
    cfg.write_text(SPEC)
    t = time.perf_counter()
    res = gm.infer(cfg)
    wall = time.perf_counter() - t
    s = res.samples
    global F0
    F0 = res.raw["base"][1]  # mN: gm6b's shipped f_max, the factor's centre
    x = np.column_stack([s["pattern.neurons.LG.duty"], np.log(s["muscles.gm6b.f_max"] / F0)])
    eps = list(res.raw["tolerances"])
    return x, np.full(len(x), 1.0 / len(x)), res.raw["simulations"], wall, eps


def simulate(p):
    run = gm.Model(set={"muscles.gm6b.f_max": F0 * math.exp(p["log_factor"])}).run(
        "proctolin", duration=DURATION, lag_check=False, set={"pattern.neurons.LG.duty": p["duty"]}, **SOLVER
    )
    s = run.summary
    if s is None or s["cycles"] == 0 or run.record.get("divergence"):
        return {k: math.nan for k in TOL}
    return {k: float(s[k]) for k in TOL}


def distance(x, x0):
    d = max(abs(x[k] - x0[k]) / TOL[k] for k in TOL)
    return math.inf if math.isnan(d) else d


def theirs(d: Path, eps, budget):
    import pyabc

    prior = pyabc.Distribution(
        duty=pyabc.RV("uniform", DUTY[0], DUTY[1] - DUTY[0]),
        log_factor=pyabc.RV("uniform", math.log(FACTOR[0]), math.log(FACTOR[1] / FACTOR[0])),
    )
    abc = pyabc.ABCSMC(
        simulate, prior, distance, population_size=N,
        eps=pyabc.ListEpsilon(eps),
        sampler=pyabc.sampler.MulticoreEvalParallelSampler(n_procs=2),
    )
    abc.new("sqlite:///" + str(d / "pyabc.db"), target)
    t = time.perf_counter()
    h = abc.run(minimum_epsilon=1.0, max_total_nr_simulations=budget, max_nr_populations=len(eps))
    wall = time.perf_counter() - t
    df, w = h.get_distribution()
    final = h.get_all_populations()["epsilon"].iloc[-1]
    return np.column_stack([df["duty"], df["log_factor"]]), np.asarray(w), int(h.total_nr_simulations), wall, final


def moments(x, w):
    w = w / w.sum()
    m = (w[:, None] * x).sum(0)
    sd = np.sqrt((w[:, None] * (x - m) ** 2).sum(0))
    ess = 1.0 / (w**2).sum()
    return m, sd, ess


with tempfile.TemporaryDirectory() as d:
    d = Path(d)
    xa, wa, sims_a, wall_a, eps = ours(d)
    xb, wb, sims_b, wall_b, final = theirs(d, eps, sims_a)
print(f"target: {target} +- {TOL}; {N} particles; tolerances {[round(e, 3) for e in eps]}")
print(f"gastric-mill: {sims_a} simulations, {wall_a:.0f} s; pyabc: {sims_b} simulations, {wall_b:.0f} s, "
      f"final tolerance {final:.3f}; wall ratio pyabc / gastric-mill {wall_b / wall_a:.2f}")
(ma, sa, ea), (mb, sb, eb) = moments(xa, wa), moments(xb, wb)
for k, name in enumerate(["LG.duty", "log(gm6b factor)"]):
    se_m = math.sqrt(sa[k] ** 2 / ea + sb[k] ** 2 / eb)
    se_sd = math.sqrt(sa[k] ** 2 / (2 * ea) + sb[k] ** 2 / (2 * eb))
    print(f"{name:18} mean {ma[k]:.4f} vs {mb[k]:.4f} ({(ma[k] - mb[k]) / se_m:+.1f} se); "
          f"sd {sa[k]:.4f} vs {sb[k]:.4f} ({(sa[k] - sb[k]) / se_sd:+.1f} se); ESS {ea:.0f} vs {eb:.0f}")
