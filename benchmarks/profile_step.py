"""Where a step's time goes: each stage of one engine step, timed on its own.

Runs the throughput benchmark's plane case (``throughput.case``), steps it a little, then
calls the compiled stages of one step one by one, many times, and prints the mean time of
each. The stages are the functions the engine's ``advance`` loop calls, in its order.

    python benchmarks/profile_step.py                 # 1e5 particles, 2 threads
    python benchmarks/profile_step.py 10000 1         # particles, threads
"""
import sys
import time

import numba
import numpy as np

from landlab_sphflow.mapping import observe
from landlab_sphflow.particles import ELL, REMOVED
from landlab_sphflow.rheology import FRICTIONAL
from landlab_sphflow.sph import integrator as eng
from landlab_sphflow.sph.boundaries import apply_boundaries, make_ghosts
from landlab_sphflow.sph.neighbours import bin_particles, split_wide
from landlab_sphflow.sph.rates import depth_by_summation

from throughput import case

REPEATS = 20


def stages(sim):
    """(name, callable) for each stage of a step, on the simulation's live state."""
    s = sim.state
    t = sim.terrain
    f, st, n = s.fields, s.status, s.n
    binned = {}

    def ghosts():
        live = st[:n] != REMOVED
        reach = 2.0 * f[ELL, :n][live].max()
        binned["n_total"] = n + make_ghosts(f, st, n, t.kind, t.wall_distance, t.geometry,
                                            reach, s.ghost_source, s.ghost_mirror)

    def bins():
        live = st[:n] != REMOVED
        ell_min = f[ELL, :n][live].min()
        binned_mask, wide = split_wide(f[ELL], st, n, binned["n_total"], ell_min)
        binned["wide"] = wide
        binned["cells"] = bin_particles(f[0], f[1], f[ELL], binned["n_total"], binned_mask,
                                        2.0 * ell_min, s.cell_of, s.order)

    def depth():
        grid, cell_start, cell_ell = binned["cells"]
        depth_by_summation(n, f[0], f[1], f[4], f[ELL], f[5], st, s.order, cell_start, grid,
                           cell_ell, binned["wide"])

    def forces():
        grid, cell_start, cell_ell = binned["cells"]
        eng.pair_forces(f, st, n, s.order, cell_start, grid, cell_ell, binned["wide"],
                        sim.stress, sim.physics[eng.RHO])

    return [
        ("kick and drift", lambda: eng.kick_and_drift(f, st, n, 0.0, sim.physics,
                                                      sim.rheo_kind, sim.rheo)),
        ("boundaries", lambda: apply_boundaries(f, st, n, t.kind, t.geometry)),
        ("ghosts", ghosts),
        ("wide list + bin", bins),
        ("depth summation", depth),
        ("terrain terms", lambda: eng.terrain_terms(f, st, n, t.surfaces, t.geometry,
                                                    sim.physics, sim.rheo_kind)),
        ("pair forces", forces),
        ("kick, ell, time step", lambda: eng.finish_step(f, st, n, 0.0, sim.physics,
                                                         sim.rheo_kind, sim.rheo, sim.stress,
                                                         sim.law, t.geometry)),
        ("status", lambda: eng.update_status(f, st, n)),
        ("observers", lambda: observe(f, st, n, t.kind, t.geometry, 0.0, 0.05,
                                      sim._scratch_volume, sim._scratch_momentum,
                                      sim.peak_depth.copy(),
                                      sim.peak_speed.copy(), sim.peak_flux.copy(),
                                      sim.arrival.copy(), sim.touched.copy())),
    ]


def main(n_particles=100_000, threads=2):
    numba.set_num_threads(threads)
    sph = case(n_particles)
    sim = sph._sim
    assert sim.rheo_kind == FRICTIONAL
    sim.run(np.inf, max_steps=20, stop_at_rest=False)
    start = time.perf_counter()
    steps = sim.run(np.inf, max_steps=10, stop_at_rest=False)
    step_ms = 1e3 * (time.perf_counter() - start) / steps
    print(f"{sph.n_particles} particles, {threads} threads: {step_ms:.1f} ms per whole step")
    total = 0.0
    for name, call in stages(sim):
        call()  # compile
        start = time.perf_counter()
        for _ in range(REPEATS):
            call()
        ms = 1e3 * (time.perf_counter() - start) / REPEATS
        total += ms
        print(f"  {name:<20} {ms:8.2f} ms")
    print(f"  {'sum of stages':<20} {total:8.2f} ms")


if __name__ == "__main__":
    args = [int(a) for a in sys.argv[1:]]
    main(*args)
