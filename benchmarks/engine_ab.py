"""Two (or more) engines side by side: cold compilation and the parabola event, alternated.

    git archive HEAD~1 landlab_sphflow | tar -x -C /tmp/before     # an earlier engine
    git archive HEAD landlab_sphflow | tar -x -C /tmp/after
    python benchmarks/engine_ab.py --avaframe-results DIR /tmp/before /tmp/after

Each round runs, for each tree in turn and each in a fresh process with the tree first on
``PYTHONPATH``: ``compile_ab``'s cold first run (CPU time: compilation is single-threaded)
and the whole parabola event of ``parabola_vs_avaframe.py`` on 2 threads with a warm cache
(wall time), on the DEM and particle count of an earlier AvaFrame run (``DIR`` as written
by ``parabola_vs_avaframe.py --out``). Prints every round, then the medians and their
ratios to the first tree. The VM drifts by 30-50 % within minutes: alternating the trees
round by round is what makes the ratios mean something.
"""
import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys

from compile_ab import cold_run

HERE = pathlib.Path(__file__).resolve().parent

EVENT = """
import json, math, sys
sys.path.insert(0, {here!r})
import numpy as np
import landlab_sphflow
from parabola_vs_avaframe import (RELEASE_X, RELEASE_Y, load_avaframe, run_ours, runout,
                                  warm_up)
info, ava = load_avaframe(__import__("pathlib").Path({results!r}))
dem, x, y = ava["dem"], ava["x"], ava["y"]
area = ((np.abs(x - 0.5 * sum(RELEASE_X)) <= 0.5 * np.ptp(RELEASE_X) + 1e-9).sum()
        * (np.abs(y - 0.5 * sum(RELEASE_Y)) <= 0.5 * np.ptp(RELEASE_Y) + 1e-9).sum()
        * (x[1] - x[0]) ** 2)
warm_up()
result, peak = run_ours(dem, x, y, math.sqrt(area / info["particles"]), 2, 1000.0, "normal")
result["angle"] = runout(peak, x, 0.1)[2]
result["package"] = landlab_sphflow.__file__
print(json.dumps(result))
"""


def event_run(tree, results):
    """The parabola event's result dict in a fresh process on ``tree`` (warm cache)."""
    env = dict(os.environ, PYTHONPATH=tree)
    code = EVENT.format(here=str(HERE), results=str(results))
    # from the tree itself: ``python -c`` puts the working folder first on sys.path
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True, cwd=tree)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    if not result["package"].startswith(os.path.abspath(tree)):
        raise RuntimeError(f"{tree}: the child imported {result['package']}")
    return result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trees", nargs="+", help="folders that hold a landlab_sphflow package")
    parser.add_argument("--avaframe-results", type=pathlib.Path, required=True,
                        help="folder of a parabola_vs_avaframe.py run (its --out)")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    compile_cpu = {tree: [] for tree in args.trees}
    event_wall = {tree: [] for tree in args.trees}
    for r in range(args.rounds):
        for tree in args.trees:
            cpu, _ = cold_run(tree)
            event = event_run(tree, args.avaframe_results)
            compile_cpu[tree].append(cpu)
            event_wall[tree].append(event["wall_s"])
            print(f"round {r + 1}: {tree}: cold compile {cpu:.1f} s CPU; parabola "
                  f"{event['steps']} steps, {event['wall_s']:.2f} s wall, angle "
                  f"{event['angle']:.2f} deg", flush=True)
    first = args.trees[0]
    base_compile = statistics.median(compile_cpu[first])
    base_event = statistics.median(event_wall[first])
    for tree in args.trees:
        c = statistics.median(compile_cpu[tree])
        e = statistics.median(event_wall[tree])
        print(f"{tree}: median cold compile {c:.1f} s CPU ({c / base_compile:.3f} of the "
              f"first), parabola {e:.2f} s wall ({e / base_event:.3f} of the first)")


if __name__ == "__main__":
    main()
