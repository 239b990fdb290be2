"""Energy audit of SPHRunout on the rough terrains of tests/rough_terrains.py (issue 14).

    python benchmarks/energy_audit.py                      # every terrain, tan phi 0 and 0.4
    python benchmarks/energy_audit.py --terrain cliffed_parabola --tan-phi 0.4
    python benchmarks/energy_audit.py --scale 0.5 --wall-budget 60

Each run: ``Frictional(tan_phi)``, density 200, fluid density 100 (dry: no pore pressure),
the default particle spacing (half the node spacing), stepped by
``tests.energy.run_audited`` in ``--chunk`` s chunks until the event ends by itself,
``--max-time`` simulated seconds, or ``--wall-budget`` seconds of stepping ("did not
end"). numba is warmed up first on the smallest variant of the first terrain.

Columns: the largest energy gain as a fraction of the available energy (E_0 - E_floor,
E_floor = all the mass at rest at the lowest active node: see tests/energy.py), the same
gain against the potential energy released so far, the largest specific energy of any
particle above g z_top in metres of head, the worst ratio over particles and chunks of the
speed along the surface to the free-fall bound sqrt(2 g (z_top - z)) (z_top: top of the
released mass), the fastest speed along the surface, steps, simulated and wall time
(the ``run_one_step`` calls only), and how the run stopped.
"""
import argparse
import os
import pathlib
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from tests.energy import DENSITY, run_frictional  # noqa: E402
from tests.rough_terrains import TERRAINS  # noqa: E402


def audit_terrain(name, tan_phi, scale, chunk, max_time, wall_budget):
    case = TERRAINS[name](scale=scale)
    _, audit = run_frictional(case.grid, case.source_mask, case.source_thickness,
                              case.release_top, tan_phi, chunk=chunk, max_time=max_time,
                              wall_budget=wall_budget)
    return case, audit


HEADER = (f"{'terrain':<17} {'tan':>4} {'parts':>6} {'gain%':>7} {'g/rel%':>7} {'head m':>7} "
          f"{'v/free':>7} {'vmax':>6} {'steps':>7} {'sim s':>6} {'wall s':>7} {'ended':>6}  stop")


def table_row(name, tan_phi, audit):
    gain_released = audit.gain_vs_released
    return (f"{name:<17} {tan_phi:>4.2f} {audit.n_particles:>6d} {100 * audit.max_gain:>7.2f} "
            f"{100 * gain_released:>7.2f} {audit.head_gain:>7.1f} {audit.worst_ratio:>7.3f} "
            f"{max(audit.fastest):>6.1f} {audit.steps:>7d} {audit.simulated_time:>6.1f} "
            f"{audit.wall_time:>7.1f} {'yes' if audit.ended else 'no':>6}  {audit.stop}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--terrain", action="append", choices=sorted(TERRAINS),
                        help="terrain(s) to run (default: all)")
    parser.add_argument("--tan-phi", type=float, action="append",
                        help="friction(s) (default: 0 and 0.4)")
    parser.add_argument("--scale", type=float, default=1.0, help="terrain scale (default 1)")
    parser.add_argument("--chunk", type=float, default=0.25,
                        help="simulated seconds between audits (default 0.25)")
    parser.add_argument("--max-time", type=float, default=120.0,
                        help="simulated seconds at most (default 120)")
    parser.add_argument("--wall-budget", type=float, default=120.0,
                        help="wall seconds of stepping per run (default 120)")
    args = parser.parse_args(argv)
    names = args.terrain or list(TERRAINS)
    frictions = args.tan_phi or [0.0, 0.4]

    start = time.perf_counter()
    audit_terrain(names[0], frictions[0], 0.1, 0.25, 0.5, 60.0)
    print(f"warm-up (numba compile or cache load): {time.perf_counter() - start:.1f} s; "
          f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}", flush=True)
    rows = []
    for name in names:
        for tan_phi in frictions:
            case, audit = audit_terrain(name, tan_phi, args.scale, args.chunk,
                                        args.max_time, args.wall_budget)
            rows.append(table_row(name, tan_phi, audit))
            worst = audit.worst
            print(f"{name} tan phi {tan_phi:g}: {case.grid.shape[0]} x {case.grid.shape[1]} "
                  f"nodes; worst v/free-fall {audit.worst_ratio:.3f} at t = "
                  f"{worst.get('time', 0.0):.2f} s ({worst.get('speed', 0.0):.1f} m/s after a "
                  f"{worst.get('drop', 0.0):.1f} m drop, x = {worst.get('x', 0.0):.0f} m); "
                  f"max |E - E0| {100 * audit.max_deviation:.2f} % of available; "
                  f"audit {audit.audit_time:.1f} s; {audit.stop}", flush=True)
    print()
    print(f"scale {args.scale:g}, chunk {args.chunk:g} s, max time {args.max_time:g} s, wall "
          f"budget {args.wall_budget:g} s per run; density {DENSITY:g}, default spacing")
    print(HEADER)
    for row in rows:
        print(row)
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
