"""Masses that stop, stay at rest, and dissipate pore pressure, against exact references."""
import math

import numpy as np
import pytest
from landlab import RasterModelGrid

from landlab_sphflow import Frictional, SPHRunout
from landlab_sphflow.analytic import point_mass_stop

from .dam_break_cases import bingham_deposit_case

pytestmark = pytest.mark.slow


def test_bingham_dam_break_deposit():
    """The paper's Bingham dam break (section 5, 10 m x 20 m, 0.25 m grid, default spacing
    and stopping criteria) ends by itself, stays at rest, and its distal deposit on the grid
    field follows eq. 52's h**2 = 2 tau_y (x0 - x) / (rho g) within 10 %.

    "At rest" is the component's criterion: no particle faster than ``rest_speed`` (1
    mm/s); the front, at its critical state, creeps on below it, so 10 s more of stepping
    may move a particle by at most 1 cm.
    """
    sph, report = bingham_deposit_case(max_duration=300.0)
    print(report)
    assert report["ended by itself"], f"still moving at {report['ended at (s)']} s"
    assert report["volume error"] < 1e-10
    assert report["largest move in 10 s more (m)"] < 1e-2
    assert abs(report["coefficient error"]) <= 0.10


def test_pile_below_friction_angle_does_not_move():
    """A cone flatter than the friction angle on a slope flatter than it stays put."""
    slope, cone = math.radians(10.0), math.radians(8.0)
    friction = math.tan(math.radians(30.0))
    grid = RasterModelGrid((40, 40), xy_spacing=1.0)
    x, y = grid.x_of_node, grid.y_of_node
    grid.add_field("topographic__elevation", -x * math.tan(slope), at="node")
    r = np.hypot(x - 20.0, y - 20.0)
    thickness = np.maximum(0.0, (12.0 - r) * math.tan(cone))
    sph = SPHRunout(grid, source_mask=thickness > 0.0, source_thickness=thickness,
                    rheology=Frictional(tan_phi=friction), particle_spacing=0.5)
    start = sph.particles
    sph.run_one_step(dt=10.0)
    end = sph.particles
    moved = float(np.hypot(end.x - start.x, end.y - start.y).max())
    print(f"Pile: {sph.n_steps} steps over {sph.elapsed_time:.1f} s, largest displacement "
          f"{moved:.3e} m")
    assert sph.elapsed_time == pytest.approx(10.0)
    assert sph.n_steps > 10
    assert moved < 1e-3
    assert sph.volume_balance.relative_error < 1e-10


def test_pore_pressure_of_resting_layer_decays_exponentially():
    """dP1/dt = -(B_fact / h_w**2) P1 (eqs. 19, 51) for a layer at rest in a closed box."""
    b_fact, hw_rel, depth = 0.02, 1.0, 1.0
    grid = RasterModelGrid((12, 12), xy_spacing=1.0)
    grid.add_zeros("topographic__elevation", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    rheology = Frictional(tan_phi=0.5, pw_rel=0.6, hw_rel=hw_rel, b_fact=b_fact)
    sph = SPHRunout(grid, source_mask=grid.status_at_node == 0, source_thickness=depth,
                    rheology=rheology, particle_spacing=0.5)
    p0 = sph.particles.basal_pore_pressure.values.copy()
    h = sph.particles.flow_depth.values
    assert np.all(p0 > 0.0)
    worst = 0.0
    for _ in range(4):
        sph.run_one_step(dt=5.0)
        expected = p0 * np.exp(-b_fact * sph.elapsed_time / (hw_rel * h) ** 2)
        error = np.abs(sph.particles.basal_pore_pressure.values / expected - 1.0).max()
        worst = max(worst, float(error))
    speed = np.hypot(sph.particles.vx, sph.particles.vy)
    print(f"Pore pressure: worst relative error {worst:.2e} over {sph.elapsed_time:.0f} s, "
          f"P1 fell to {float(sph.particles.basal_pore_pressure.mean() / p0.mean()):.3f}")
    assert float(speed.max()) == 0.0
    assert worst <= 0.01
    assert sph.volume_balance.relative_error < 1e-10


def test_coulomb_mass_on_concave_slope_stops_like_a_point_mass():
    """Centre of mass stops where a bead with the same friction and centripetal term does."""
    z0, length, friction = 60.0, 200.0, 0.3

    def profile(x):
        return np.where(x < length, z0 * (1.0 - x / length) ** 2, 0.0)

    def slope(x):
        return -2.0 * z0 / length * (1.0 - x / length) if x < length else 0.0

    def curvature(x):
        return 2.0 * z0 / length**2 if x < length else 0.0

    grid = RasterModelGrid((12, 160), xy_spacing=2.0)
    x = grid.x_of_node
    grid.add_field("topographic__elevation", profile(x), at="node")
    grid.set_closed_boundaries_at_grid_edges(False, True, True, True)
    source = (x >= 10.0) & (x <= 20.0) & (grid.status_at_node == 0)
    sph = SPHRunout(grid, source_mask=source, source_thickness=1.0,
                    rheology=Frictional(tan_phi=friction), particle_spacing=1.0,
                    max_duration=200.0)
    p = sph.particles
    start = float((p.x * p.volume).sum() / p.volume.sum())
    sph.run_one_step()
    assert sph.at_rest
    p = sph.particles
    stop = float((p.x * p.volume).sum() / p.volume.sum())
    expected = point_mass_stop(profile, slope, curvature, start, friction)
    print(f"Concave slope: centre of mass {start:.2f} -> {stop:.2f} m, point mass -> "
          f"{expected:.2f} m ({(stop - expected) / (expected - start):+.2%} of the travel)")
    assert abs(stop - expected) <= 0.05 * (expected - start)
    assert sph.volume_balance.relative_error < 1e-10
