"""Path analysis: the thalweg follows the flow, and the profile's numbers along it."""
import math

import numpy as np
import pytest
from landlab import RasterModelGrid

from landlab_sphflow.analysis import flow_path, path_profile, runout_metrics


def l_shaped_flow():
    """A flow that ran east along row 2, then north up column 12 (an L), on a plane
    falling to the east and north-east, with a deposit at the L's far end."""
    grid = RasterModelGrid((15, 20), xy_spacing=5.0)
    rows, cols = np.divmod(np.arange(grid.number_of_nodes), 20)
    depth = np.zeros(grid.number_of_nodes)
    depth[(rows == 2) & (cols >= 2) & (cols <= 12)] = 2.0
    depth[(cols == 12) & (rows >= 2) & (rows <= 12)] = 1.0
    depth[(rows == 2) & (cols == 7)] = 0.5  # a thin stretch does not make it detour
    grid.add_field("runout__peak_flow_depth", depth, at="node")
    grid.add_field("runout__peak_velocity", 2.0 * depth, at="node")
    deposit = grid.add_zeros("runout__deposit_thickness", at="node")
    deposit[(cols == 12) & (rows >= 10) & (rows <= 12)] = 0.5
    z = 200.0 - grid.x_of_node * 0.5 - grid.y_of_node * 0.2
    source = (rows == 2) & (cols <= 3) & (cols >= 2)
    return grid, z, source, rows, cols


def test_thalweg_follows_the_flow_round_its_bend():
    grid, z, source, rows, cols = l_shaped_flow()
    metrics = runout_metrics(grid, z, source)
    assert metrics["top_node"] == 2 * 20 + 2  # the source node highest on the plane
    far = metrics["far_node"]
    assert (rows[far], cols[far]) == (12, 12)
    path = flow_path(grid, metrics["top_node"], far)
    assert path[0] == metrics["top_node"] and path[-1] == far
    assert (grid.at_node["runout__peak_flow_depth"][path] > 0).all()  # never off the flow
    # the straight line from the top to the far node would cut the corner
    assert (rows[path] == 2).sum() >= 10 and (cols[path] == 12).sum() >= 10


def test_profile_numbers_along_the_path():
    grid, z, source, _, _ = l_shaped_flow()
    profile = path_profile(grid, z, source)
    s = profile["s"].values
    assert s[0] == 0.0 and np.all(np.diff(s) > 0)
    steps = np.hypot(np.diff(profile["x"].values), np.diff(profile["y"].values))
    assert s[-1] == pytest.approx(steps.sum())
    drop = z[profile["node"].values[0]] - z[profile["node"].values[-1]]
    assert profile.attrs["drop"] == pytest.approx(drop)
    alpha = math.degrees(math.atan(drop / s[-1]))
    assert profile.attrs["travel_angle"] == pytest.approx(alpha)
    # along the bend the path is longer than the straight line: a lower angle
    assert profile.attrs["travel_angle"] < profile.attrs["runout_angle"]
    line = profile["energy_line"].values
    assert line[0] == pytest.approx(profile["elevation"].values[0])
    assert line[-1] == pytest.approx(profile["elevation"].values[-1])
    v = profile["peak_velocity"].values
    np.testing.assert_allclose(profile["velocity_head"].values,
                               profile["elevation"].values + v**2 / (2 * 9.81))
    assert (profile.attrs["runout_x"], profile.attrs["runout_y"]) == (60.0, 60.0)


def test_no_deposit_no_runout_point():
    grid, z, source, _, _ = l_shaped_flow()
    grid.at_node["runout__deposit_thickness"][:] = 0.0
    assert runout_metrics(grid, z, source)["far_node"] == -1
    with pytest.raises(ValueError, match="no runout point"):
        path_profile(grid, z, source)


def test_path_through_closed_nodes_is_refused():
    grid, _, _, rows, cols = l_shaped_flow()
    grid.status_at_node[cols == 10] = grid.BC_NODE_IS_CLOSED  # a wall across the grid
    with pytest.raises(ValueError, match="no path over open nodes"):
        flow_path(grid, 2 * 20 + 2, 12 * 20 + 12)


def test_cli_keeps_runout_metrics_importable():
    from landlab_sphflow import analysis, cli
    from landlab_sphflow.hazard import members

    assert cli.runout_metrics is runout_metrics is members.runout_metrics
    assert cli.DEPOSIT_THRESHOLD is analysis.DEPOSIT_THRESHOLD is members.DEPOSIT_THRESHOLD
