"""Output fields are rewritten only over the window of nodes the flow has reached: the grid
must still hold exactly what a write over the whole grid would give."""
import numpy as np
from landlab import RasterModelGrid

from landlab_sphflow import Frictional, SPHRunout

OUTPUTS = ("runout__flow_depth", "runout__flow_speed", "runout__deposit_thickness",
           "runout__peak_flow_depth", "runout__peak_velocity", "runout__peak_momentum_flux",
           "runout__arrival_time", "runout__erosion_depth")


def small_flow_on_a_large_grid():
    grid = RasterModelGrid((90, 120), xy_spacing=2.0)
    x, y = grid.x_of_node, grid.y_of_node
    grid.add_field("topographic__elevation", (x.max() - x) * np.tan(np.radians(20.0)),
                   at="node")
    for name in OUTPUTS:  # stale values from an earlier run on the same grid
        grid.add_full(name, 7.0, at="node")
    source = (x > 10.0) & (x < 24.0) & (y > 20.0) & (y < 34.0)
    return grid, source


def whole_grid_values(sph):
    sim = sph._sim
    _, _, depth, speed, deposit = sim.node_fields(finished=sph.at_rest, whole=True)
    area = sph.grid.dx * sph.grid.dy
    return {
        "runout__flow_depth": depth.ravel(), "runout__flow_speed": speed.ravel(),
        "runout__deposit_thickness": deposit.ravel(),
        "runout__peak_flow_depth": sim.peak_depth, "runout__peak_velocity": sim.peak_speed,
        "runout__peak_momentum_flux": sim.peak_flux, "runout__arrival_time": sim.arrival,
        "runout__erosion_depth": sim.eroded_volume / area,
    }


def test_set_up_overwrites_every_node():
    grid, source = small_flow_on_a_large_grid()
    sph = SPHRunout(grid, source_mask=source, source_thickness=1.0,
                    rheology=Frictional(tan_phi=0.3), particle_spacing=1.0)
    at = grid.at_node
    for name in OUTPUTS:
        assert not (at[name] == 7.0).any(), name
    assert np.isnan(at["runout__arrival_time"]).all()
    for name in ("runout__flow_speed", "runout__peak_flow_depth", "runout__peak_velocity",
                 "runout__peak_momentum_flux", "runout__erosion_depth"):
        assert (at[name] == 0.0).all(), name
    mapped = at["runout__flow_depth"].sum() * grid.dx * grid.dy
    assert abs(mapped - sph.volume_balance.initial) <= 1e-10 * sph.volume_balance.initial


def test_windowed_writes_equal_a_whole_grid_write():
    grid, source = small_flow_on_a_large_grid()
    sph = SPHRunout(grid, source_mask=source, source_thickness=1.0,
                    rheology=Frictional(tan_phi=0.3), particle_spacing=1.0)
    for _ in range(3):
        sph.run_one_step(dt=2.0)
        touched = sph._sim.touched
        n_window = (touched[1] - touched[0] + 1) * (touched[3] - touched[2] + 1)
        assert 0 < n_window < 0.5 * grid.number_of_nodes  # the windowed path is exercised
        expected = whole_grid_values(sph)
        for name in OUTPUTS:
            np.testing.assert_array_equal(grid.at_node[name], expected[name], err_msg=name)
    assert np.nanmax(grid.at_node["runout__peak_flow_depth"]) > 0.0
