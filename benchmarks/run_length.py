"""Cost of one run of the SIMD pair loops against its length: why runs are whole blocks.

The pair loops (``sph/depth.py``, ``sph/rates.py``, ``sph/evaluation.py``) sum over
contiguous runs of cell-ordered candidates. LLVM's loop vectoriser handles a fixed number
of candidates per iteration of its SIMD code (vector width times interleave) and leaves the
remainder of each run to scalar code, which costs several times as much per candidate.
This script times each run function alone on random data (one thread, warm caches) for
run lengths 1 to 40 and prints ns per run and per candidate: the steps down in the cost
per candidate sit at the block sizes (``simd.DEPTH_BLOCK``, ``simd.FORCE_BLOCK``). The
last column is the depth loop of a run whose candidates share I's smoothing length (one
kernel: ``depth.own_depth_run`` without the candidates' kernel rows).

    python benchmarks/run_length.py
"""
import time

import numba
import numpy as np
from numba import njit

from landlab_sphflow.particles import N_FIELDS
from landlab_sphflow.sph.depth import own_depth_run
from landlab_sphflow.sph.forces import own_forces_run
from landlab_sphflow.sph.simd import (
    DEPTH_BLOCK,
    FORCE_BLOCK,
    PAIR_ERROR_MODEL,
    PAIR_FASTMATH,
)
from landlab_sphflow.sph.viscous import own_gradient_run

STRIDE = 37  # run starts, so that runs do not line up with cache lines the same way
REPEATS = 200


@njit(fastmath=PAIR_FASTMATH, error_model=PAIR_ERROR_MODEL)
def time_runs(kind, x, y, a_row, b_row, fields, run, repeats):
    """Sum of the run function's results over many runs (so none is optimised away)."""
    acc = 0.0
    for _ in range(repeats):
        for a in range(0, len(x) - run, STRIDE):
            b = a + run
            if kind == 0:
                h, one_sided = own_depth_run(x[a:b], y[a:b], a_row[a:b], a_row[a:b],
                                             b_row[a:b], a_row[a:b], 0.5, 0.5, 0.5, 0.3,
                                             0.25)
                acc += h + one_sided
            elif kind == 3:
                h, _ = own_depth_run(x[a:b], y[a:b], a_row[a:b], None, None, None, 0.5, 0.5,
                                     0.5, 0.3, 0.25)
                acc += h
            elif kind == 1:
                g = own_gradient_run((x[a:b], y[a:b], a_row[a:b], a_row[a:b], a_row[a:b],
                                      b_row[a:b], a_row[a:b]), (0.5, 0.5, 0.1, 0.1),
                                     (0.5, 0.3), 0.25)
                acc += g[0] + g[3]
            else:
                px, py, _, _, s, _ = own_forces_run(
                    (x[a:b], y[a:b], a_row[a:b], a_row[a:b], a_row[a:b], b_row[a:b],
                     a_row[a:b], a_row[a:b]),
                    (b_row[a:b], b_row[a:b], a_row[a:b]), fields, 0, 0.25, None)
                acc += px + s
    return acc


def main():
    numba.set_num_threads(1)
    rng = np.random.default_rng(1)
    n = 4000
    x, y, a_row = rng.random(n), rng.random(n), rng.random(n)
    b_row = 1.0 + rng.random(n)
    fields = np.full((N_FIELDS, 4), 0.5)
    names = ("depth", "velocity gradient", "forces", "depth, one kernel")
    print(f"ns per run (per candidate); blocks: depth and velocity gradient {DEPTH_BLOCK}, "
          f"forces {FORCE_BLOCK}")
    print(f"{'run':>4} " + " ".join(f"{name:>22}" for name in names))
    for run in range(1, 41):
        calls = len(range(0, n - run, STRIDE)) * REPEATS
        cells = []
        for kind in range(4):
            time_runs(kind, x, y, a_row, b_row, fields, run, 1)
            start = time.perf_counter()
            time_runs(kind, x, y, a_row, b_row, fields, run, REPEATS)
            ns = (time.perf_counter() - start) / calls * 1e9
            cells.append(f"{ns:8.1f} ({ns / run:5.2f})")
        print(f"{run:4d} " + " ".join(f"{c:>22}" for c in cells), flush=True)


if __name__ == "__main__":
    main()
