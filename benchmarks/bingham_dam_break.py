"""The paper's Bingham dam break (section 5) at the default particle spacing.

    python benchmarks/bingham_dam_break.py [max_wall_seconds]

rho 1000 kg/m3, tau_y 10 kPa, mu 3000 Pa s; a 10 m deep reservoir 20 m long against a wall
in a 2 m wide channel on a 0.25 m grid. Prints the steps per simulated second, the largest
speed as the slump slows, when the event ends and the wall time, then the distal deposit
against eq. (52), h**2 = 2 tau_y (x0 - x) / (rho g), on the grid field
``runout__deposit_thickness``.
"""
import pathlib
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from tests.dam_break_cases import bingham_deposit_case  # noqa: E402


def main(max_wall):
    start = time.perf_counter()
    sph, report = bingham_deposit_case(max_wall=max_wall, progress=True)
    wall = time.perf_counter() - start
    for key, value in report.items():
        print(f"{key}: {value}")
    print(f"wall time {wall:.1f} s (compilation included)")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 600.0)
