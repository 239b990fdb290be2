"""How numba's OpenMP threads wait between parallel passes, and what it costs a run.

A step has ~8 short parallel passes with serial work between them. A worker thread that
sleeps between passes (``OMP_WAIT_POLICY=PASSIVE``) must be woken for each; one that spins
(GNU OpenMP's ``GOMP_SPINCOUNT`` spins, then sleeps) answers at once if the gap was short.

1. For each setting, in a fresh process (the variables are read when numba starts its
   threads): the cost of one tiny parallel region after a serial gap of 0 to ~1.5 ms.
2. With ``--parabola ROUNDS``: the parabola event of ``parabola_vs_avaframe.py`` (2
   threads) in one process per setting, the settings alternated, two runs a process; the
   faster of the two is printed.

    python benchmarks/openmp_wait.py
    python benchmarks/openmp_wait.py --parabola 4
"""
import argparse
import os
import subprocess
import sys

SETTINGS = ("OMP_WAIT_POLICY=PASSIVE", "GOMP_SPINCOUNT=1000", "GOMP_SPINCOUNT=10000",
            "GOMP_SPINCOUNT=100000")

REGION = """
import time
import numpy as np
from numba import njit, prange
import landlab_sphflow  # noqa: F401  (its default, if the setting leaves it any)

@njit(parallel=True)
def tiny(a):
    s = 0.0
    for i in prange(len(a)):
        s += a[i]
    return s

@njit
def serial(us):
    t = 0.0
    for i in range(int(us * 300)):
        t += np.sqrt(i + 1.0)
    return t

a = np.ones(1000)
tiny(a)
serial(1.0)
cells = []
for gap in (0.0, 20.0, 100.0, 300.0, 1000.0, 3000.0):
    start = time.perf_counter()
    for _ in range(300):
        serial(gap)
    alone = (time.perf_counter() - start) / 300
    start = time.perf_counter()
    for _ in range(300):
        serial(gap)
        tiny(a)
    extra = (time.perf_counter() - start) / 300 - alone
    cells.append(f"{alone * 1e6:5.0f} us: {extra * 1e6:5.1f}")
print(" | ".join(cells))
"""

EVENT = """
import sys, time
sys.path.insert(0, {here!r})
from parabola_profile import build
from parabola_vs_avaframe import warm_up
warm_up()
times = []
for _ in range(2):
    sph = build(2)
    start = time.perf_counter()
    sph.run_one_step()
    times.append(time.perf_counter() - start)
print(f"{{min(times):.2f}}")
"""


def child(setting, code):
    env = {k: v for k, v in os.environ.items()
           if k not in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT")}
    name, value = setting.split("=")
    env[name] = value
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True)
    return out.stdout.strip()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--parabola", type=int, default=0, metavar="ROUNDS")
    args = parser.parse_args(argv)
    print("one parallel region's cost after a serial gap (gap: extra us)")
    for setting in SETTINGS:
        print(f"{setting:<24} {child(setting, REGION)}", flush=True)
    if args.parabola:
        here = os.path.dirname(os.path.abspath(__file__))
        print("parabola event, 2 threads, s (the faster of two runs a process)")
        seconds = {setting: [] for setting in SETTINGS}
        for r in range(args.parabola):
            row = []
            for setting in SETTINGS:
                seconds[setting].append(float(child(setting, EVENT.format(here=here))))
                row.append(f"{setting} {seconds[setting][-1]:.2f}")
            print(f"round {r + 1}: " + ", ".join(row), flush=True)
        for setting, values in seconds.items():
            values = sorted(values)
            print(f"{setting:<24} median {values[len(values) // 2]:.2f} s")


if __name__ == "__main__":
    main()
