"""Dam-break fronts scored on the grid fields users read, at the default particle spacing.

    python benchmarks/fronts.py [ritter|stoker|mangeney|convergence|tip|all] [--cfl C]
                                [--growth G]

Each case runs the component in a walled channel (``tests/helpers.channel_grid``) and
scores ``runout__flow_depth`` averaged across the channel against the exact solution at
the nodes: L1(h) over the disturbed reach, the front where the depth falls below 1 % of
the reservoir depth (interpolated between nodes), and the leading particle.

``tip`` prints Ritter's tip (2 m channel, t = 0.5 s) node by node: the grid field, the exact
depth and the particles' volume per 0.1 m of channel over its width (their own depth, as
the field would be if the particles were evenly spread along x). ``--cfl`` runs everything
with another CFL number (``simulation.CFL_NUMBER``, default 0.3), ``--growth`` with another
``max_particle_growth`` (2 unless given, ``tests.dam_break_cases.SPLITTING``; 1 is the
component's default, splitting off).
"""
import argparse
import pathlib
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

import landlab_sphflow.simulation as simulation  # noqa: E402
from tests.dam_break_cases import (  # noqa: E402
    SPLITTING,
    mangeney_case,
    ritter_case,
    ritter_run,
    stoker_case,
)


def _show(name, score, wall):
    parts = [f"{key} {value:+.4f}" if "error" in key else f"{key} {value:.4f}"
             for key, value in score.items()]
    print(f"{name}: " + ", ".join(parts) + f"  [{wall:.1f} s]", flush=True)


def show_tip(width=2.0, t=0.5, h_left=10.0, reach=(6.5, 9.5), bin_width=0.1,
             growth=SPLITTING):
    """Ritter's tip: field, exact depth and the particles' volume per length of channel."""
    sph, x, depth, exact = ritter_run(width=width, t=t, h_left=h_left, growth=growth)
    near = (x > reach[0]) & (x < reach[1])
    print("node x (m)      " + " ".join(f"{v:6.2f}" for v in x[near]))
    print("field (m)       " + " ".join(f"{v:6.3f}" for v in depth[near]))
    print("exact (m)       " + " ".join(f"{v:6.3f}" for v in exact[near]))
    px, volume = sph.particles["x"].values, sph.particles["volume"].values
    edges = np.arange(reach[0], reach[1] + 1e-9, bin_width)
    count, _ = np.histogram(px, edges)
    summed, _ = np.histogram(px, edges, weights=volume)
    print(f"particles per {bin_width:g} m, from x = {reach[0]:g} m:")
    print("  count         " + " ".join(f"{v:5d}" for v in count))
    print("  V / area (m)  " + " ".join(f"{v / (bin_width * width):5.2f}" for v in summed))


def main(which, growth=SPLITTING):
    if which == "tip":
        show_tip(growth=growth)
    if which in ("ritter", "all"):
        for width in (2.0, 0.75):
            start = time.perf_counter()
            score = ritter_case(width=width, growth=growth)
            _show(f"Ritter width {width}", score, time.perf_counter() - start)
    if which in ("stoker", "all"):
        start = time.perf_counter()
        _show("Stoker", stoker_case(growth=growth), time.perf_counter() - start)
    if which in ("mangeney", "all"):
        for h0 in (2.0, 5.0):
            for width in (2.0, 0.75):
                for travel in (5.0, 15.0):
                    start = time.perf_counter()
                    score = mangeney_case(h0=h0, width=width, travel=travel, growth=growth)
                    _show(f"Mangeney h0 {h0} width {width} travel {travel} h0", score,
                          time.perf_counter() - start)
    if which in ("convergence", "all"):
        previous = None
        for ratio in (0.5, 0.25, 0.125):
            start = time.perf_counter()
            score = ritter_case(width=2.0, spacing_ratio=ratio, growth=growth)
            _show(f"Ritter spacing {ratio} dx", score, time.perf_counter() - start)
            if previous is not None:
                print(f"  L1 improvement {previous / score['L1']:.2f}x")
            previous = score["L1"]


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("which", nargs="?", default="all",
                        choices=("ritter", "stoker", "mangeney", "convergence", "tip", "all"))
    parser.add_argument("--cfl", type=float, help="CFL number (default the engine's 0.3)")
    parser.add_argument("--growth", type=float, default=SPLITTING,
                        help=f"max_particle_growth (default {SPLITTING:g}; the component's "
                             f"own is 1)")
    args = parser.parse_args()
    if args.cfl is not None:
        simulation.CFL_NUMBER = args.cfl
    main(args.which, args.growth)
