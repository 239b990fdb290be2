"""Results do not depend on the number of numba threads, bit for bit."""
import numba
import numpy as np
import pytest
from landlab import RasterModelGrid

from landlab_sphflow import Bingham, Frictional, SPHRunout

OUTPUTS = [name for name, meta in SPHRunout._info.items() if meta["intent"] == "out"]

pytestmark = pytest.mark.skipif(
    numba.config.NUMBA_NUM_THREADS < 2, reason="needs at least two numba threads"
)


def bumpy_slope():
    """A 25 degree slope with bumps onto a floor, walls on all four edges; a source by a wall."""
    grid = RasterModelGrid((20, 36), xy_spacing=2.0)
    x, y = grid.x_of_node, grid.y_of_node
    z = np.maximum(45.0 - x, 0.0) * np.tan(np.radians(25.0))
    z += 1.5 * np.exp(-((x - 30.0) ** 2 + (y - 16.0) ** 2) / 12.0)
    z += 1.0 * np.exp(-((x - 22.0) ** 2 + (y - 26.0) ** 2) / 8.0)
    z += 0.3 * np.sin(0.7 * x) * np.cos(0.5 * y)
    grid.add_field("topographic__elevation", z, at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    source = (x >= 6.0) & (x <= 20.0) & (y >= 22.0) & (y <= 34.0)  # next to the top wall
    thickness = 1.5 + 0.1 * (y - 22.0)
    return grid, source, thickness


def run(threads, rheology, dt_steps, growth=1.0):
    previous = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        grid, source, thickness = bumpy_slope()
        sph = SPHRunout(grid, source_mask=source, source_thickness=thickness,
                        rheology=rheology, particle_spacing=1.0, max_duration=30.0,
                        max_particle_growth=growth)
        for dt in dt_steps:
            sph.run_one_step(dt=dt)
        assert numba.get_num_threads() == threads
    finally:
        numba.set_num_threads(previous)
    return grid, sph


@pytest.mark.parametrize(
    "rheology, growth",
    [
        (Frictional(tan_phi=0.35, pw_rel=0.6, hw_rel=0.8, b_fact=0.02), 1.0),
        (Bingham(yield_stress=2000.0, viscosity=300.0), 1.0),
        (Frictional(tan_phi=0.35, pw_rel=0.6, hw_rel=0.8, b_fact=0.02), 2.0),
    ],
    ids=["frictional-pore-pressure", "bingham", "frictional-splitting"],
)
def test_one_and_two_threads_agree_bitwise(rheology, growth):
    steps = [2.0, 2.0, 2.0]
    grid1, sph1 = run(1, rheology, steps, growth)
    grid2, sph2 = run(2, rheology, steps, growth)
    if growth > 1.0:  # the splits happened
        assert int(sph1.particles["split_generation"].max()) >= 1

    # the case is not trivial: many particles, many steps, the mass moved
    assert sph1.n_particles >= 200
    assert sph1.n_steps > 50
    assert float(np.abs(sph1.particles["vx"]).max()) > 0.1
    assert float(sph1.particles["y"].max()) > 35.0  # within reach of the wall face at y = 37
    if isinstance(rheology, Frictional):
        assert float(sph1.particles["basal_pore_pressure"].max()) > 0.0

    assert sph1.n_steps == sph2.n_steps
    assert sph1.elapsed_time == sph2.elapsed_time
    p1, p2 = sph1.particles, sph2.particles
    assert sorted(p1.data_vars) == sorted(p2.data_vars)
    assert np.array_equal(p1["particle"].values, p2["particle"].values)
    for name in p1.data_vars:
        assert np.array_equal(p1[name].values, p2[name].values), name
    for name in OUTPUTS:
        assert np.array_equal(grid1.at_node[name], grid2.at_node[name], equal_nan=True), name
    assert sph1.volume_balance == sph2.volume_balance
