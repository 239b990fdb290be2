"""Dam-break fronts scored on the grid fields users read, at the default particle spacing.

    python benchmarks/fronts.py [ritter|stoker|mangeney|convergence|all]

Each case runs the component in a walled channel (``tests/helpers.channel_grid``) and
scores ``runout__flow_depth`` averaged across the channel against the exact solution at
the nodes: L1(h) over the disturbed reach, the front where the depth falls below 1 % of
the reservoir depth (interpolated between nodes), and the leading particle.
"""
import pathlib
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from tests.dam_break_cases import (  # noqa: E402
    mangeney_case,
    ritter_case,
    stoker_case,
)


def _show(name, score, wall):
    parts = [f"{key} {value:+.4f}" if "error" in key else f"{key} {value:.4f}"
             for key, value in score.items()]
    print(f"{name}: " + ", ".join(parts) + f"  [{wall:.1f} s]", flush=True)


def main(which):
    if which in ("ritter", "all"):
        for width in (2.0, 0.75):
            start = time.perf_counter()
            _show(f"Ritter width {width}", ritter_case(width=width), time.perf_counter() - start)
    if which in ("stoker", "all"):
        start = time.perf_counter()
        _show("Stoker", stoker_case(), time.perf_counter() - start)
    if which in ("mangeney", "all"):
        for h0 in (2.0, 5.0):
            for width in (2.0, 0.75):
                for travel in (5.0, 15.0):
                    start = time.perf_counter()
                    score = mangeney_case(h0=h0, width=width, travel=travel)
                    _show(f"Mangeney h0 {h0} width {width} travel {travel} h0", score,
                          time.perf_counter() - start)
    if which in ("convergence", "all"):
        previous = None
        for ratio in (0.5, 0.25, 0.125):
            start = time.perf_counter()
            score = ritter_case(width=2.0, spacing_ratio=ratio)
            _show(f"Ritter spacing {ratio} dx", score, time.perf_counter() - start)
            if previous is not None:
                print(f"  L1 improvement {previous / score['L1']:.2f}x")
            previous = score["L1"]


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "all")
