"""Cost of a step per particle, early and late in the saturated demo (Table I Case 9).

    python benchmarks/late_steps.py [max_particle_growth]

Steps the demo's saturated case (``sphflow demo``'s set-up, 5880 particles) in chunks of
``CHUNK_STEPS`` engine steps until the mass is at rest and prints the engine's wall time per
particle-step over the first and the last quarter of its steps, and their ratio
(late / early). Chunks of a fixed number of steps, not of simulated time: the first
seconds take only a few steps each, and a chunk's fixed costs would then weigh on the early
figure. The flow thins into a sheet as it spreads over the fan: a smoothing length that grew
with V/h made its late steps cost about three times the early ones.
"""
import sys

import numpy as np

from landlab_sphflow import Frictional, SPHRunout
from landlab_sphflow.examples import tuostolo_basin

CHUNK_STEPS = 25


def main(growth):
    grid, mask, thickness = tuostolo_basin()
    sph = SPHRunout(grid, source_mask=mask, source_thickness=thickness,
                    rheology=Frictional(tan_phi=0.4, b_fact=1.1e-2, hw_rel=0.25, pw_rel=1.0),
                    particle_spacing=2.5, max_particle_growth=growth)
    sph.run_one_step(dt=1e-3)  # compile (or load) outside the timing
    chunks = []  # (steps, particles, wall)
    sim = sph._sim  # the engine's own stepping (the grid fields are written by calls)
    while not sim.at_rest and sim.time < 300.0:
        steps, n, wall = sim.n_steps, sim.state.n, sim.wall_time
        sim.run(300.0, max_steps=CHUNK_STEPS, stop_at_rest=False)
        chunks.append((sim.n_steps - steps, 0.5 * (n + sim.state.n), sim.wall_time - wall))
    steps = np.array([c[0] for c in chunks], dtype=float)
    cost = np.array([c[2] / max(c[0] * c[1], 1.0) for c in chunks])
    cumulative = np.cumsum(steps) / steps.sum()
    early = cost[cumulative <= 0.25]
    late = cost[cumulative > 0.75]
    weights_early = steps[cumulative <= 0.25]
    weights_late = steps[cumulative > 0.75]
    e = float(np.average(early, weights=weights_early)) if early.size else float("nan")
    lt = float(np.average(late, weights=weights_late)) if late.size else float("nan")
    print(f"max_particle_growth {growth}: {sph.n_steps} steps to t = {sph.elapsed_time:.1f} s, "
          f"{sim.state.n} particles at the end ({sph.n_particles} seeded or split off)")
    print(f"  early quarter {1e9 * e:.0f} ns per particle-step, late quarter {1e9 * lt:.0f}: "
          f"late / early = {lt / e:.2f}")
    # the median chunk of each quarter: the shared VM's slow spells move the means
    print(f"  median chunk: early {1e9 * np.median(early):.0f} ns, late "
          f"{1e9 * np.median(late):.0f}: late / early = {np.median(late) / np.median(early):.2f}")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 1.0)
