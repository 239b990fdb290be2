"""Cold-cache compilation of two (or more) source trees, alternated: which compiles faster.

The VM's speed drifts by 30-50 % within minutes, so one ``jit.py`` run per engine says
little; this runs ``jit.py``'s first-run child (import, a tiny case, a few steps) for each
tree in turn, each time in a fresh process with an empty ``NUMBA_CACHE_DIR`` and the tree
first on ``PYTHONPATH``, and prints the child's CPU time (compilation is single-threaded,
so CPU time is wall time less the waits) round by round, then the medians.

    git archive HEAD~1 landlab_sphflow | tar -x -C /tmp/before     # an earlier engine
    git archive HEAD landlab_sphflow | tar -x -C /tmp/after
    python benchmarks/compile_ab.py --rounds 3 /tmp/before /tmp/after
"""
import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time

from jit import CHILD

WHICH = "import landlab_sphflow, sys; print(landlab_sphflow.__file__, file=sys.stderr)\n"


def cold_run(tree):
    """(CPU s, wall s) of one first run of the package found in ``tree``, cold cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=tree)
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", WHICH + CHILD], env=env, cwd=cache,
                             capture_output=True, text=True, check=True)
        wall = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    imported_from = out.stderr.strip().splitlines()[0]
    if not imported_from.startswith(os.path.abspath(tree)):
        raise RuntimeError(f"{tree}: the child imported {imported_from}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, wall


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trees", nargs="+", help="folders that hold a landlab_sphflow package")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    cpu = {tree: [] for tree in args.trees}
    for r in range(args.rounds):
        for tree in args.trees:
            spent, wall = cold_run(tree)
            cpu[tree].append(spent)
            print(f"round {r + 1}: {tree}: {spent:.1f} s CPU, {wall:.1f} s wall", flush=True)
    for tree, values in cpu.items():
        values = sorted(values)
        print(f"{tree}: median {values[len(values) // 2]:.1f} s CPU "
              f"(all {', '.join(f'{v:.1f}' for v in values)})")


if __name__ == "__main__":
    main()
