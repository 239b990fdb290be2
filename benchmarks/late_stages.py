"""Where the saturated demo's step goes, early and late: each stage of a step on its state.

    python benchmarks/late_stages.py [TIMES...]          # default: 3 and 40 s

Steps the demo's saturated case (``sphflow demo``'s set-up, Table I Case 9, 5880
particles) to each of the given simulated times, then times a whole step (5 steps) and
each compiled stage of a step on its own (``profile_step.stages``, 10 calls each), and
prints the particles wider than a cell (those the kernel scatter maps) and at rest, and
the pair counts a particle (own-support partners, reverse entries, candidates). The
observers' stage maps every particle each call, as a step does.
"""
import sys
import time

import numpy as np
from profile_step import pair_counts, stages, time_stages

from landlab_sphflow import Frictional, SPHRunout
from landlab_sphflow.examples import tuostolo_basin
from landlab_sphflow.particles import REMOVED, RESTING, VOL, H


def main(times):
    grid, mask, thickness = tuostolo_basin()
    sph = SPHRunout(grid, source_mask=mask, source_thickness=thickness,
                    rheology=Frictional(tan_phi=0.4, b_fact=1.1e-2, hw_rel=0.25, pw_rel=1.0),
                    particle_spacing=2.5)
    sph.run_one_step(dt=1e-3)  # compile (or load) outside the timing
    sim = sph._sim
    for t in times:
        sph.run_one_step(dt=t - sph.elapsed_time)
        steps, start = sim.n_steps, time.perf_counter()
        sim.run(np.inf, max_steps=5, stop_at_rest=False)
        step_ms = 1e3 * (time.perf_counter() - start) / max(sim.n_steps - steps, 1)
        s = sim.state
        live = s.status[:s.n] != REMOVED
        wide = live & (s.row(VOL) > s.row(H) * grid.dx * grid.dy)
        resting = s.status[:s.n] == RESTING
        own, reverse, tested = pair_counts(sim)
        print(f"t = {sim.time:.1f} s: {live.sum()} particles, {wide.sum()} wider than a cell "
              f"({(wide & resting).sum()} of them at rest), {resting.sum()} at rest; "
              f"{step_ms:.2f} ms a step; a particle: {own:.1f} own-support partners, "
              f"{reverse:.1f} reverse, {tested:.1f} candidates")
        for name, ms in time_stages(stages(sim), repeats=10):
            print(f"  {name:<24} {ms:7.3f} ms")


if __name__ == "__main__":
    main([float(a) for a in sys.argv[1:]] or [3.0, 40.0])
