"""The paper's Bingham dam break (section 5) at the default particle spacing.

    python benchmarks/bingham_dam_break.py [stop_kinetic_fraction [max_duration]]

(the component's defaults: Bingham's stop_kinetic_fraction, 0, and 300 s)

rho 1000 kg/m3, tau_y 10 kPa, mu 3000 Pa s; a 10 m deep reservoir 20 m long against a wall
in a 2 m wide channel on a 0.25 m grid, run as a whole event with the component's stopping
criteria. Prints when and how the event ended, the steps per simulated second, its wall
time, how far a particle moves in 10 s more, and the distal deposit against eq. (52),
h**2 = 2 tau_y (x0 - x) / (rho g), fitted on the grid field ``runout__deposit_thickness``.
"""
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from tests.dam_break_cases import bingham_deposit_case  # noqa: E402


def main(stop_kinetic_fraction, max_duration):
    _, report = bingham_deposit_case(max_duration=max_duration,
                                     stop_kinetic_fraction=stop_kinetic_fraction)
    print(f"stop_kinetic_fraction {stop_kinetic_fraction}, max_duration {max_duration} s")
    for key, value in report.items():
        print(f"  {key}: {value:.4g}" if isinstance(value, float) else f"  {key}: {value}")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else None,
         float(sys.argv[2]) if len(sys.argv) > 2 else 300.0)
