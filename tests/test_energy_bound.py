"""Energy bound on rough terrain (issue 14, must-show 1), audited by tests/energy.py.

* Frictionless (tan phi 0) on the cliffed reproducer and on fractal noise, a stepped cliff
  band and a narrow gully: the total energy (potential + kinetic with the vertical motion
  along the surface + depth energy + what left through the open edges) never exceeds its
  initial value by more than 2 % of the available energy (E_0 - E_floor, see
  tests/energy.py). It may fall (detachment and landing, artificial viscosity).
* Frictionless on gentle noise the flow can follow (a closed bowl): conserved to 2 %. The
  issue books the artificial viscosity's share; the engine does not book any dissipation
  yet, so this asserts the stricter |E - E_0| <= 2 % with nothing booked.
* With friction (tan phi 0.4) on all five terrains: no particle, at any audit, moves along
  the surface faster than sqrt(2 g (z_top - z)), z_top the top of the released mass.

Every run must also cover its whole window (to ``max_time``, or to the end of the event)
within its wall budget: a bound checked on half a run is not checked. The full-size runs
are ``slow``; the half-size variants (``scale=0.5``, shorter windows) run by default.
"""
import pytest

from .energy import run_frictional
from .rough_terrains import TERRAINS

GAIN_TOLERANCE = 0.02
ROUGH = ["cliffed_parabola", "fractal_parabola", "cliff_band", "narrow_gully"]


def audited(name, tan_phi, scale, max_time, wall_budget):
    case = TERRAINS[name](scale=scale)
    return run_frictional(case.grid, case.source_mask, case.source_thickness,
                          case.release_top, tan_phi, chunk=0.25, max_time=max_time,
                          wall_budget=wall_budget)[1]


def assert_covered(audit, max_time):
    assert audit.ended or audit.stop == "max_time", (
        f"the run stopped at t = {audit.simulated_time:.2f} of {max_time} s after "
        f"{audit.steps} steps and {audit.wall_time:.0f} s: {audit.stop}"
    )


def check_no_gain(name, scale, max_time, wall_budget):
    audit = audited(name, 0.0, scale, max_time, wall_budget)
    assert audit.max_gain <= GAIN_TOLERANCE, (
        f"{name}: the total energy rose by {100 * audit.max_gain:.2f} % of the available "
        f"energy (fastest particle {max(audit.fastest):.1f} m/s along the surface)"
    )
    assert_covered(audit, max_time)


def check_conserved(scale, max_time, wall_budget):
    audit = audited("gentle_bowl", 0.0, scale, max_time, wall_budget)
    assert audit.max_deviation <= GAIN_TOLERANCE, (
        f"gentle_bowl: |E - E0| reached {100 * audit.max_deviation:.2f} % of the available "
        "energy (no dissipation booked: the engine books none)"
    )
    assert_covered(audit, max_time)


def check_free_fall(name, scale, max_time, wall_budget):
    audit = audited(name, 0.4, scale, max_time, wall_budget)
    worst = audit.worst
    assert audit.worst_ratio <= 1.0, (
        f"{name}: a particle reached {audit.worst_ratio:.3f} times the free-fall speed "
        f"({worst['speed']:.1f} m/s after a {worst['drop']:.1f} m drop at t = "
        f"{worst['time']:.2f} s, x = {worst['x']:.0f} m)"
    )
    assert_covered(audit, max_time)


@pytest.mark.parametrize("name", ROUGH)
def test_no_energy_gain_small(name):
    check_no_gain(name, 0.5, max_time=20.0, wall_budget=30.0)


def test_gentle_noise_conserves_energy_small():
    check_conserved(0.5, max_time=20.0, wall_budget=30.0)


@pytest.mark.parametrize("name", [*ROUGH, "gentle_bowl"])
def test_free_fall_bound_small(name):
    check_free_fall(name, 0.5, max_time=60.0, wall_budget=30.0)


@pytest.mark.slow
@pytest.mark.parametrize("name", ROUGH)
def test_no_energy_gain(name):
    check_no_gain(name, 1.0, max_time=60.0, wall_budget=300.0)


@pytest.mark.slow
def test_gentle_noise_conserves_energy():
    check_conserved(1.0, max_time=60.0, wall_budget=300.0)


@pytest.mark.slow
@pytest.mark.parametrize("name", [*ROUGH, "gentle_bowl"])
def test_free_fall_bound(name):
    check_free_fall(name, 1.0, max_time=150.0, wall_budget=300.0)
