"""What numpy's threaded BLAS between `run_one_step` calls costs the engine.

OpenBLAS runs a dot product of more than 10,000 elements on its own threads, which then spin
for about 0.1 s before they sleep; on a 2-core machine they take the cores from numba's
threads during the next call. The throughput benchmark's plane (``throughput.case``, 3e4
particles) is stepped in calls of ``--steps`` steps, with three 30,000-element dot products
between calls, as ``np.dot`` (BLAS) or as ``np.sum`` of the products (no BLAS), alternated
round by round; prints the stepping wall time (the calls alone) of each.

    python benchmarks/blas_spin.py                  # 3 rounds, 40 calls of 6 steps
    OPENBLAS_NUM_THREADS=1 python benchmarks/blas_spin.py   # BLAS on one thread: no spin
"""
import argparse
import time

import numpy as np
from throughput import case

VECTOR = 30_000


def stepped(dots, calls, steps):
    """Wall time (s) of ``calls`` calls of ``steps`` steps, with three dot products of
    ``VECTOR`` elements between calls (``dots`` "blas": np.dot, "sum": np.sum of products)."""
    sph = case(30_000)
    sim = sph._sim
    sim.run(np.inf, max_steps=steps, stop_at_rest=False)  # compiled and warm
    rng = np.random.default_rng(0)
    a, b = rng.random(VECTOR), rng.random(VECTOR)
    wall = 0.0
    total = 0.0
    for _ in range(calls):
        for _ in range(3):
            total += float(np.dot(a, b)) if dots == "blas" else float(np.sum(a * b))
        start = time.perf_counter()
        sim.run(np.inf, max_steps=steps, stop_at_rest=False)
        wall += time.perf_counter() - start
    return wall


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--calls", type=int, default=40)
    parser.add_argument("--steps", type=int, default=6, help="steps per call")
    args = parser.parse_args()
    for r in range(args.rounds):
        for dots in ("blas", "sum"):
            wall = stepped(dots, args.calls, args.steps)
            print(f"round {r + 1}: dots by {dots:<4} {wall:6.2f} s stepping "
                  f"({1e3 * wall / (args.calls * args.steps):.1f} ms a step)", flush=True)


if __name__ == "__main__":
    main()
