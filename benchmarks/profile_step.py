"""Where a step's time goes: each stage of one engine step, timed on its own.

Runs the throughput benchmark's plane case (``throughput.case``), steps it a little, then
calls the compiled stages of one step one by one, many times, and prints the mean time of
each. The stages are the functions the engine's ``advance`` loop calls, in its order.
Then the pair counts behind the two pair passes, per real particle: partners within its
own support, reverse entries, and the candidates both passes evaluate (the particles in
the cells of its window, each computed in SIMD lanes and masked), with the rates they give.

    python benchmarks/profile_step.py                 # 1e5 particles, 2 threads
    python benchmarks/profile_step.py 10000 1         # particles, threads
    python benchmarks/profile_step.py --case avaHit --at 20    # a real DEM's state

``--case`` takes the state of one of the real cases (``tests.real_cases``, AvaFrame's
avaGar / avaHit, read from ``../shared``: the data stay out of this repository) run as
``real_terrain.py`` runs it, to ``--at`` simulated seconds, on 2 threads.
"""
import argparse
import pathlib
import sys
import time

import numba
import numpy as np
from numba import njit
from throughput import case

from landlab_sphflow.layout import SELF_DEPTH, Accumulators
from landlab_sphflow.particles import ELL, REMOVED, X, Y
from landlab_sphflow.rheology import FRICTIONAL
from landlab_sphflow.sph import evaluation as ev
from landlab_sphflow.sph import integrator as eng
from landlab_sphflow.sph.boundaries import apply_boundaries, make_ghosts
from landlab_sphflow.sph.deformation import tracks_shape
from landlab_sphflow.sph.depth import depth_and_partners, relist_outgrown
from landlab_sphflow.sph.forces import pair_forces
from landlab_sphflow.sph.kernels import SUPPORT
from landlab_sphflow.sph.mapping import observe
from landlab_sphflow.sph.neighbours import (
    bin_particles,
    copy_rows_by_cell,
    partner_capacity,
    reverse_partners,
    search_window,
)

REPEATS = 20


def bin_by_smallest_support(sim, n_total):
    """The engine's cells (one support of the smallest smoothing length), its first stage."""
    s = sim.state
    live = s.status[:s.n] != REMOVED
    size = SUPPORT * s.fields[ELL, :s.n][live].min()
    return bin_particles(s.fields[X], s.fields[Y], s.status, n_total, size, s.cell_of, s.order)


def stages(sim):
    """(name, callable) for each stage of a step, on the simulation's live state.

    The pair search is split into the calls of
    :func:`~landlab_sphflow.sph.evaluation.find_pairs_and_depth`: bin, the cell-ordered copy
    of the positions, own-support depth with the one-sided lists, reverse lists, the
    reverse half of the depth.
    """
    s = sim.state
    t = sim.terrain
    f, st, n = s.fields, s.status, s.n
    shared = {}
    # copies made once: the observers' stage must not time copying whole rasters
    peaks = [a.copy() for a in (sim.peak_depth, sim.peak_speed, sim.peak_flux, sim.arrival,
                                sim.touched)]

    def ghosts():
        live = st[:n] != REMOVED
        reach = 2.0 * f[ELL, :n][live].max()
        shared["n_total"] = n + make_ghosts(f, st, n, t.kind, t.wall_distance, t.geometry,
                                            reach, s.ghost_source, s.ghost_mirror)

    def bins():
        shared["cells"] = bin_by_smallest_support(sim, shared["n_total"])

    def copy_positions():
        copy_rows_by_cell(f, s.order, shared["cells"][1][-1], s.by_cell, ev.POSITION_ROWS,
                          ev.POSITION_ROWS_BY_CELL)

    def own_search():
        grid, cell_start = shared["cells"]
        n_total = shared["n_total"]
        slots = partner_capacity(s.pair_count, s.pair_start, n, n_total, s.ghost_source)
        if slots > len(s.partners):
            s.partners = np.empty(slots + slots // 4, dtype=np.int32)
        if depth_and_partners(s.arrays, n, n_total, (cell_start, grid), s.pair_lists):
            s.partners = relist_outgrown(n_total, f, s.by_cell, s.order, cell_start, grid,
                                         slots, s.pair_start, s.pair_count, s.partners)
        shared["one_sided"] = s.cell_of[:n_total].copy()

    def reverse():
        s.cell_of[:shared["n_total"]] = shared["one_sided"]  # the counts the search left
        s.reverse = reverse_partners(n, shared["n_total"], s.pair_start, s.pair_count,
                                     s.partners, s.reverse_start, s.reverse, s.cell_of)

    def copy_flow_rows():
        copy_rows_by_cell(f, s.order, shared["cells"][1][-1], s.by_cell, ev.FLOW_ROWS,
                          ev.FLOW_ROWS_BY_CELL)

    def forces():
        grid, cell_start = shared["cells"]
        # a step of 1e-9 s: the shapes' sums are made, F hardly moves
        pair_forces(f, s.by_cell, st, n, (cell_start, grid), (s.reverse_start, s.reverse),
                       (sim.law, 1e-9))

    return [
        ("kick and drift", lambda: eng.kick_and_drift(f, st, n, 0.0, sim.physics,
                                                      sim.rheo_kind, sim.rheo)),
        ("boundaries", lambda: apply_boundaries(f, st, n, t.kind, t.geometry)),
        ("ghosts", ghosts),
        ("bin", bins),
        ("copy x, y, V, ell", copy_positions),
        ("search + depth", own_search),
        ("reverse lists", reverse),
        ("reverse depth + terrain", lambda: ev.reverse_depth_and_terrain(
            f, st, n, s.reverse_start, s.reverse, t.surfaces, t.geometry, sim.physics,
            sim.rheo_kind, sim.law[SELF_DEPTH])),
        ("copy v, c, p, h", copy_flow_rows),
        ("pair forces", forces),
        ("kick, ell, step, status", lambda: eng.finish_step(f, st, n, 0.0, sim.physics,
                                                            sim.rheo_kind, sim.rheo,
                                                            sim.law, t.geometry)),
        ("observers", lambda: observe(f, st, n, t.arrays, 0.0, 0.05, Accumulators(
            sim._scratch_volume, sim._scratch_momentum, *peaks,
            sim.kinetic.copy()))),
    ]


@njit(cache=True)
def candidates_visited(x, y, ell, status, n, grid, cell_start, order):
    """Candidates the first ``n`` particles' passes evaluate (the engine's windows), and
    how many of them lie within the particle's support (its own-support pairs)."""
    total = 0
    inside = 0
    n_cols = int(grid[3])
    for i in range(n):
        if status[i] == REMOVED:
            continue
        reach = SUPPORT * ell[i]
        row_lo, row_hi, col_lo, col_hi = search_window(x[i], y[i], reach, grid)
        for row in range(row_lo, row_hi + 1):
            first = row * n_cols
            for k in range(cell_start[first + col_lo], cell_start[first + col_hi + 1]):
                j = order[k]
                total += 1
                if j != i and (x[i] - x[j]) ** 2 + (y[i] - y[j]) ** 2 < reach * reach:
                    inside += 1
    return total, inside


def shape_tracking(sim):
    """How many live particles may split, those whose shape each step advances."""
    s = sim.state
    return sum(1 for i in range(s.n)
               if s.status[i] != REMOVED and tracks_shape(s.fields, i, sim.law))


def pair_counts(sim):
    """Per live real particle: own-support partners, reverse entries, candidates evaluated."""
    s = sim.state
    n = s.n
    live = int(np.count_nonzero(s.status[:n] != REMOVED))
    f = s.fields
    grid, cell_start = bin_by_smallest_support(sim, n)
    tested, own = candidates_visited(f[X], f[Y], f[ELL], s.status, n, grid, cell_start,
                                     s.order)
    reverse = s.reverse_start[n] / live
    return own / live, reverse, tested / live


def time_stages(named_calls, repeats=REPEATS):
    """[(name, mean ms)] of each call, compiled first, then run ``repeats`` times."""
    timed = []
    for name, call in named_calls:
        call()
        start = time.perf_counter()
        for _ in range(repeats):
            call()
        timed.append((name, 1e3 * (time.perf_counter() - start) / repeats))
    return timed


def real_case_state(name, at):
    """The component of a real case (``tests.real_cases``) stepped to ``at`` s."""
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
    from tests.energy import frictional_component
    from tests.real_cases import TAN_PHI, load_case

    real = load_case(name)
    sph = frictional_component(real.grid, real.source_mask, real.source_thickness, TAN_PHI)
    sph.run_one_step(at)
    print(f"{name} at t = {sph.elapsed_time:g} s after {sph.n_steps} steps")
    return sph


def main(n_particles=100_000, threads=2, real=None, at=20.0):
    numba.set_num_threads(threads)
    sph = case(n_particles) if real is None else real_case_state(real, at)
    sim = sph._sim
    assert sim.rheo_kind == FRICTIONAL
    if real is None:
        sim.run(np.inf, max_steps=20, stop_at_rest=False)
    start = time.perf_counter()
    steps = sim.run(np.inf, max_steps=10, stop_at_rest=False)
    step_ms = 1e3 * (time.perf_counter() - start) / steps
    print(f"{sph.n_particles} particles, {threads} threads: {step_ms:.1f} ms per whole step")
    timed = time_stages(stages(sim))
    for name, ms in timed:
        print(f"  {name:<20} {ms:8.2f} ms")
    print(f"  {'sum of stages':<20} {sum(ms for _, ms in timed):8.2f} ms")
    ms = dict(timed)
    own, reverse, tested = pair_counts(sim)  # the ghosts (if any) are left out here
    n = int(np.count_nonzero(sim.state.status[:sim.state.n] != REMOVED))  # live ones
    print(f"{n} live particles (merged or gone: {sim.state.n - n}), "
          f"{shape_tracking(sim)} of them may split (their shapes are tracked)")
    print(f"per particle: {own:.1f} own-support partners + {reverse:.1f} reverse = "
          f"{own + reverse:.1f} pairs; {tested:.1f} candidates evaluated (own support's cells)")
    for stage in ("search + depth", "pair forces"):
        print(f"  {stage}: {n * tested / ms[stage] / 1e3:.0f}e6 candidates/s, "
              f"{n * (own + reverse) / ms[stage] / 1e3:.0f}e6 pairs/s")

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("counts", nargs="*", type=int, help="particles, threads")
    parser.add_argument("--case", help="a real case (avaGar, avaHit) instead of the plane")
    parser.add_argument("--at", type=float, default=20.0, help="its simulated time (s)")
    args = parser.parse_args()
    main(*args.counts, real=args.case, at=args.at)
