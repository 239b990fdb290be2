"""Cost of a step per particle, early and late in the saturated demo (Table I Case 9).

    python benchmarks/late_steps.py [max_particle_growth] [rounds] [--creep]

Steps the demo's saturated case (``sphflow demo``'s set-up, 5880 particles) in chunks of
``CHUNK_STEPS`` engine steps until the event ends as the demo's does (the engine's stop
at rest: t = 44.0 s, 1,534 steps in these chunks), keeping a copy of the engine's state at
the start of every chunk; with ``--creep`` on until the friction has stopped every
particle (t = 58.7 s, 1,726 steps: the last ones creep in a mass the demo would have
frozen). Then it times the chunks of the first and of the last
quarter of the steps again from those copies, an early chunk and a late one in turn,
``rounds`` times (default 3), and prints the engine's wall time per particle-step of each
quarter (each chunk's median over the rounds, weighted by its steps) and their ratio
(late / early). Timing the two quarters in turn, not minutes apart, keeps the shared VM's
slow spells out of the ratio: they fall on both alike. Chunks of a fixed number of steps,
not of simulated time: the first seconds take only a few steps each, and a chunk's fixed
costs would then weigh on the early figure. The flow thins into a sheet as it spreads
over the fan: a smoothing length that grew with V/h made its late steps cost about three
times the early ones.
"""
import copy
import sys

import numpy as np

from landlab_sphflow import Frictional, SPHRunout
from landlab_sphflow.examples import tuostolo_basin

CHUNK_STEPS = 25


def chunk_cost(start, creep):
    """Engine wall time per particle-step of one chunk stepped from a copy of ``start``,
    and its steps."""
    sim = copy.deepcopy(start)
    steps, n, wall = sim.n_steps, sim.state.n, sim.wall_time
    sim.run(300.0, max_steps=CHUNK_STEPS, stop_at_rest=not creep)
    taken = sim.n_steps - steps
    return (sim.wall_time - wall) / max(taken * 0.5 * (n + sim.state.n), 1.0), taken


def main(growth, rounds, creep):
    grid, mask, thickness = tuostolo_basin()
    sph = SPHRunout(grid, source_mask=mask, source_thickness=thickness,
                    rheology=Frictional(tan_phi=0.4, b_fact=1.1e-2, hw_rel=0.25, pw_rel=1.0),
                    particle_spacing=2.5, max_particle_growth=growth)
    sph.run_one_step(dt=1e-3)  # compile (or load) outside the timing
    sim = sph._sim  # the engine's own stepping (the grid fields are written by calls)
    starts = []  # (state at the chunk's start, steps done before it)
    while not sim.at_rest and sim.time < 300.0:
        starts.append((copy.deepcopy(sim), sim.n_steps))
        sim.run(300.0, max_steps=CHUNK_STEPS, stop_at_rest=not creep)
    total = sim.n_steps
    early = [s for s, done in starts if done + CHUNK_STEPS <= 0.25 * total]
    late = [s for s, done in starts if done >= 0.75 * total]
    print(f"max_particle_growth {growth}{', creeping on' if creep else ''}: {total} steps to "
          f"t = {sim.time:.1f} s, "
          f"{sim.state.n} particles at the end ({sim.state.next_id} seeded or split off); "
          f"{len(early)} early and {len(late)} late chunks, {rounds} rounds")
    costs = {"early": np.empty((rounds, len(early))), "late": np.empty((rounds, len(late)))}
    steps = {"early": np.empty(len(early)), "late": np.empty(len(late))}
    for r in range(rounds):
        for k in range(max(len(early), len(late))):
            for name, chunks in (("early", early), ("late", late)):
                if k < len(chunks):
                    costs[name][r, k], steps[name][k] = chunk_cost(chunks[k], creep)
    per_quarter = {name: float(np.average(np.median(costs[name], axis=0),
                                          weights=steps[name])) for name in costs}
    rounds_ratio = [float(np.average(costs["late"][r], weights=steps["late"])
                          / np.average(costs["early"][r], weights=steps["early"]))
                    for r in range(rounds)]
    print(f"  early quarter {1e9 * per_quarter['early']:.0f} ns per particle-step, late "
          f"quarter {1e9 * per_quarter['late']:.0f}: late / early = "
          f"{per_quarter['late'] / per_quarter['early']:.2f}")
    print("  each round's late / early: " + ", ".join(f"{x:.2f}" for x in rounds_ratio))


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--creep"]
    main(float(args[0]) if args else 1.0, int(args[1]) if len(args) > 1 else 3,
         "--creep" in sys.argv[1:])
