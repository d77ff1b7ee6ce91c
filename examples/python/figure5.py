"""The seed's Figure 5 from a lab's spike file: read it through neo, run the
gastric mill model, plot the motor pattern, the cusp displacements and the
muscle activations on one time axis.

    python examples/python/figure5.py recording.smr --map LG=LG --map "GM 1=GM" --map PD= --out fig5.png

`--map UNIT=TYPE` maps each spike train (by its neo name) to a neuron type of
the model (GM, DG, LG, MG, LPG, AM, Int1); `UNIT=` leaves it out. Needs
`pip install "./crates/gastric-mill-py[io,plot]"`."""

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import gastric_mill as gm  # noqa: E402
from gastric_mill import io as gio  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("file", help="a spike file neo reads (.smr, .abf, .pkl, ...)")
    ap.add_argument("--map", action="append", default=[], metavar="UNIT=TYPE", help="map a unit to a neuron type")
    ap.add_argument("--duration", type=float, default=None, help="simulated time, s (default: last spike + 2 s)")
    ap.add_argument("--out", default="figure5.png", help="the figure (PNG, SVG or PDF by extension)")
    args = ap.parse_args()
    mapping = {}
    for m in args.map:
        unit, sep, neuron = m.partition("=")
        if not sep:
            ap.error(f"--map {m!r}: expected UNIT=TYPE (or UNIT= to leave it out)")
        mapping[unit] = neuron or None

    spikes = gio.read_neo(args.file, mapping)
    run = gm.Model().run(spikes, duration=args.duration)

    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(8, 7), height_ratios=[1.2, 2, 1.5])
    rows = [(n, c, t) for n in gio.NEURONS if n in spikes for c, t in sorted(spikes[n].items())]
    for k, (neuron, cell, times) in enumerate(rows):
        ax[0].vlines(times, k + 0.1, k + 0.9, color="k", lw=0.6)
    labels = [c if c.startswith(n) else f"{n} {c}" for n, c, _ in rows]
    ax[0].set_yticks([k + 0.5 for k in range(len(rows))], labels, fontsize=7)
    ax[0].set_title(f"{args.file}: motor pattern (a), cusps (b), activations (c)")
    rest = run.cusps[0]
    ax[1].plot(run.t, run.cusps[:, 0] - rest[0], label="medial cusp y (back +)")
    ax[1].plot(run.t, run.cusps[:, 1] - rest[1], label="medial cusp z (up +)")
    ax[1].plot(run.t, 2 * (run.cusps[:, 2] - rest[2]), label="lateral gap")
    ax[1].set_ylabel("mm from rest")
    ax[1].legend(fontsize=7, loc="upper right")
    for i, m in enumerate(gm.MUSCLES):
        ax[2].plot(run.t, run.activation[:, i], lw=0.9, label=m)
    ax[2].set_ylabel("activation")
    ax[2].set_xlabel("t (s)")
    ax[2].legend(fontsize=6, ncol=4, loc="upper right")
    s = run.summary
    if s:
        fig.text(0.01, 0.005, f"forward while closed {s['forward_while_closed']:.3f} mm over {s['cycles']} steady cycles", fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out} ({run})")


if __name__ == "__main__":
    main()
