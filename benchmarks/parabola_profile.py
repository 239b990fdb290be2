"""Why a step costs what it does on AvaFrame's parabola: pairs, candidates, smoothing lengths.

Runs the side-by-side case of ``parabola_vs_avaframe.py`` (the same DEM, made here from the
parabola formula, so AvaFrame is not needed; the same release and particle spacing) in
chunks of simulated time and prints, per chunk, the wall time per step and, at its end:

- the smoothing lengths over their starting value (percentiles);
- neighbours per particle: partners within the support of either particle (the pairs the
  engine evaluates), and within the particle's own support only;
- candidates per particle: the particles in the cells the engine's search visits (those
  within its own support), each tested on r**2;
- the median depth over its starting value.

    python benchmarks/parabola_profile.py               # 2 threads, 5 s chunks
    python benchmarks/parabola_profile.py --threads 1 --chunk 10
    python benchmarks/parabola_profile.py --stages     # also each stage's ms (profile_step)
"""
import argparse
import math
import time

import numba
import numpy as np
from landlab import RasterModelGrid
from numba import njit
from parabola_vs_avaframe import (
    RELEASE_X,
    RELEASE_Y,
    TAN_DELTA,
    parabola,
    release_thickness,
    warm_up,
)
from profile_step import stages, time_stages

from landlab_sphflow import Frictional, SPHRunout
from landlab_sphflow.particles import ELL, REMOVED, VX, VY, H, X, Y
from landlab_sphflow.sph.neighbours import bin_particles, search_window

AVAFRAME_PARTICLES = 16547


@njit(cache=True)
def pair_counts(fields, status, n):
    """Per particle: partners within either support, within its own, and candidates visited."""
    live = status[:n] != REMOVED
    ell_min = np.inf
    for i in range(n):
        if live[i]:
            ell_min = min(ell_min, fields[ELL, i])
    cell_of = np.empty(n, np.int32)
    order = np.empty(n, np.int32)
    grid, cell_start = bin_particles(fields[X], fields[Y], status, n, 2.0 * ell_min, cell_of,
                                     order)
    n_cols = int(grid[3])
    either = np.zeros(n, np.int64)
    own = np.zeros(n, np.int64)
    candidates = np.zeros(n, np.int64)
    for i in range(n):
        if not live[i]:
            continue
        row_lo, row_hi, col_lo, col_hi = search_window(fields[X, i], fields[Y, i],
                                                       2.0 * fields[ELL, i], grid)
        for row in range(row_lo, row_hi + 1):
            first = row * n_cols
            candidates[i] += cell_start[first + col_hi + 1] - cell_start[first + col_lo]
        for j in range(n):  # exact counts, all pairs (a diagnostic, not the engine)
            if not live[j]:
                continue
            d2 = (fields[X, i] - fields[X, j]) ** 2 + (fields[Y, i] - fields[Y, j]) ** 2
            reach = 2.0 * max(fields[ELL, i], fields[ELL, j])
            if d2 < reach * reach:
                either[i] += 1
            if d2 < 4.0 * fields[ELL, i] ** 2:
                own[i] += 1
    return either, own, candidates


def build(threads):
    numba.set_num_threads(threads)
    dx = 5.0
    x = 1000.0 + dx * np.arange(1001)
    y = -5000.0 + dx * np.arange(401)
    dem = np.repeat(parabola(x)[None, :], len(y), axis=0)
    grid = RasterModelGrid(dem.shape, xy_spacing=dx, xy_of_lower_left=(x[0], y[0]))
    grid.add_field("topographic__elevation", dem.ravel().copy(), at="node")
    mask, thickness = release_thickness(grid, dem, "normal")
    area = ((np.abs(x - 0.5 * sum(RELEASE_X)) <= 0.5 * np.ptp(RELEASE_X) + 1e-9).sum()
            * (np.abs(y - 0.5 * sum(RELEASE_Y)) <= 0.5 * np.ptp(RELEASE_Y) + 1e-9).sum()
            * dx**2)  # as parabola_vs_avaframe.py sets its spacing
    return SPHRunout(grid, source_mask=mask, source_thickness=thickness,
                     rheology=Frictional(tan_phi=TAN_DELTA),
                     particle_spacing=math.sqrt(area / AVAFRAME_PARTICLES), max_duration=1000)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--chunk", type=float, default=5.0, help="simulated s per row")
    parser.add_argument("--stages", action="store_true",
                        help="after each row, the ms of each stage of a step there")
    args = parser.parse_args(argv)
    warm_up()  # compile (or load from numba's cache) on a tiny case first
    sph = build(args.threads)
    sim = sph._sim
    s = sim.state
    ell0 = sim.law[0]
    h0 = float(np.median(s.row(H)))
    print(f"{s.n} particles, ell0 {ell0:.2f} m, {args.threads} thread(s)")
    print(f"{'t s':>6} {'steps':>5} {'ms/step':>7} | {'ell/ell0 p50 p90 p99 max':>24} | "
          f"{'pairs mean p99':>14} {'own':>5} | {'cand. mean p90':>14} "
          f"{'h/h0':>5} {'v max':>5}")
    wall = 0.0
    t_end = 0.0
    while not sim.at_rest and sim.time < 1000.0:
        t_end += args.chunk
        steps_before = sim.n_steps
        start = time.perf_counter()
        sim.run(t_end)
        elapsed = time.perf_counter() - start
        wall += elapsed
        steps = sim.n_steps - steps_before
        f = s.fields
        live = s.live
        either, own, candidates = pair_counts(f, s.status, s.n)
        ratio = f[ELL, : s.n][live] / ell0
        p = np.percentile(ratio, [50, 90, 99])
        print(f"{sim.time:6.1f} {steps:5d} {1e3 * elapsed / max(steps, 1):7.1f} | "
              f"{p[0]:5.2f} {p[1]:5.2f} {p[2]:5.2f} {ratio.max():5.1f} | "
              f"{either[live].mean():6.1f} {np.percentile(either[live], 99):6.0f} "
              f"{own[live].mean():5.1f} | {candidates[live].mean():6.0f} "
              f"{np.percentile(candidates[live], 90):6.0f} "
              f"{np.median(f[H, : s.n][live]) / h0:5.2f} "
              f"{np.hypot(f[VX, : s.n][live], f[VY, : s.n][live]).max():5.1f}", flush=True)
        if args.stages:
            timed = time_stages(stages(sim))
            print("       stages ms: " + ", ".join(f"{name} {ms:.2f}" for name, ms in timed)
                  + f"; sum {sum(ms for _, ms in timed):.1f}", flush=True)
    print(f"whole event: {sim.n_steps} steps, {sim.time:.1f} s simulated, {wall:.1f} s wall "
          "(the counts between chunks excluded)")


if __name__ == "__main__":
    main()
