"""Cost per particle-step and memory per particle from 1e3 to 1e6 particles.

Each count runs in its own process (so its peak memory is its own): the throughput
benchmark's plane case (``throughput.case``), warmed up, then a fixed number of timed
steps. Memory per particle is the growth of the peak resident set from just before the
component is built (grid and fields already made) to the end of the run, over the
particle count: the engine's arrays and every temporary they need.

    python benchmarks/scaling.py                   # 1e3 ... 1e6 particles, 2 threads
    python benchmarks/scaling.py --threads 1 1000 100000
"""
import argparse
import json
import os
import resource
import subprocess
import sys
import time

STEPS = 30


def peak_rss_bytes():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def measure(n_particles, threads):
    """One case in this process; prints a JSON line."""
    import numba
    import numpy as np
    from throughput import case

    numba.set_num_threads(threads)
    warm = case(1000)
    warm._sim.run(np.inf, max_steps=3, stop_at_rest=False)  # compile outside the measurement
    del warm
    grid_case = case(n_particles, build_component=False)
    before = peak_rss_bytes()
    sph = grid_case()
    sim = sph._sim
    sim.run(np.inf, max_steps=3, stop_at_rest=False)
    start = time.perf_counter()
    steps = sim.run(np.inf, max_steps=STEPS, stop_at_rest=False)
    wall = time.perf_counter() - start
    after = peak_rss_bytes()
    print(json.dumps({
        "particles": sph.n_particles, "threads": threads, "steps": steps,
        "ms_per_step": 1e3 * wall / steps,
        "ns_per_particle_step": 1e9 * wall / (steps * sph.n_particles),
        "bytes_per_particle": (after - before) / sph.n_particles,
    }))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("counts", nargs="*", type=int,
                        default=[1_000, 10_000, 100_000, 1_000_000])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--one", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        measure(args.counts[0], args.threads)
        return
    here = os.path.dirname(os.path.abspath(__file__))
    rows = []
    for count in args.counts:
        out = subprocess.run(
            [sys.executable, os.path.join(here, "scaling.py"), "--one", "--threads",
             str(args.threads), str(count)],
            capture_output=True, text=True, check=True, cwd=here,
        )
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    reference = next((r for r in rows if r["particles"] >= 10_000), rows[0])
    print(f"{'particles':>10} {'threads':>7} {'ms/step':>9} {'particle-steps/s':>17} "
          f"{'ns/particle-step':>17} {'vs 1e4':>7} {'bytes/particle':>15}")
    for r in rows:
        print(f"{r['particles']:>10d} {r['threads']:>7d} {r['ms_per_step']:>9.2f} "
              f"{1e9 / r['ns_per_particle_step']:>17.3g} {r['ns_per_particle_step']:>17.1f} "
              f"{r['ns_per_particle_step'] / reference['ns_per_particle_step']:>7.2f} "
              f"{r['bytes_per_particle']:>15.0f}")


if __name__ == "__main__":
    main()
