"""update_topography: the event written into the terrain (source out, erosion out, deposit
in), mass-conserving, keeping bedrock + soil == surface, and seen by FlowAccumulator."""
import numpy as np
import pytest
from landlab import RasterModelGrid
from landlab.components import FlowAccumulator

from landlab_sphflow import Frictional, SPHRunout

from .helpers import channel_grid

SPACING = 2.0


def incline_to_floor(soil=True):
    """A walled channel: a 25 degree incline onto a flat floor that ends in an open boundary."""
    tan_slope = np.tan(np.radians(25.0))
    grid = channel_grid(0.0, 66.0, 8.0, SPACING, left="wall", right="open",
                        elevation=lambda x: np.maximum(50.0 - x, 0.0) * tan_slope)
    if soil:
        depth = grid.add_full("soil__depth", 1.0, at="node")
        grid.add_field("bedrock__elevation",
                       grid.at_node["topographic__elevation"] - depth, at="node")
    core = grid.status_at_node == grid.BC_NODE_IS_CORE
    source = core & (grid.x_of_node > 2.0) & (grid.x_of_node < 12.0)
    return grid, source


def channel_with_a_tributary_slope():
    """A channel draining to an open outlet, gentle (2 %) below x = 60 m, steep above."""
    grid = RasterModelGrid((25, 60), xy_spacing=SPACING)
    x, y = grid.x_of_node, grid.y_of_node
    floor = np.where(x < 60.0, 0.02 * x, 1.2 + 0.45 * (x - 60.0))
    z = grid.add_field("topographic__elevation", floor + 0.3 * np.abs(y - 24.0), at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, False, True)
    soil = grid.add_full("soil__depth", 2.0, at="node")
    grid.add_field("bedrock__elevation", z - soil, at="node")
    outlet = np.flatnonzero((x == 0.0) & (y == 24.0))[0]
    source = (x > 88.0) & (x < 104.0) & (np.abs(y - 24.0) <= 4.0)
    return grid, source, outlet


def test_terrain_change_is_minus_the_outflow_and_keeps_the_bedrock():
    grid, source = incline_to_floor()
    z_before = grid.at_node["topographic__elevation"].copy()
    bedrock_before = grid.at_node["bedrock__elevation"].copy()
    sph = SPHRunout(grid, source_mask=source, source_thickness=1.0,
                    rheology=Frictional(tan_phi=0.27), particle_spacing=1.0,
                    entrainment_coefficient=0.01, update_topography=True)
    sph.run_one_step()
    assert sph.topography_updated
    balance = sph.volume_balance
    z = grid.at_node["topographic__elevation"]
    change = (z - z_before).sum() * SPACING**2
    error = abs(change + balance.outflow) / (balance.initial + balance.entrained)
    print(f"\nterrain update: {balance}; sum dz * area = {change:.6f} m3, "
          f"relative error {error:.1e}")
    assert balance.entrained > 0.0 and balance.deposited > 0.0 and balance.outflow > 0.0
    assert error < 1e-10
    soil = grid.at_node["soil__depth"]
    identity = np.abs(grid.at_node["bedrock__elevation"] + soil - z).max()
    print(f"bedrock + soil - surface: max |residual| {identity:.1e} m; soil min {soil.min():.3g} m")
    assert identity < 1e-12
    assert np.array_equal(grid.at_node["bedrock__elevation"], bedrock_before)
    assert soil.min() >= -1e-12
    assert np.all(np.isfinite(z))


def test_update_without_soil_fields_changes_the_surface_only():
    grid, source = incline_to_floor(soil=False)
    z = grid.at_node["topographic__elevation"]
    z[grid.status_at_node == grid.BC_NODE_IS_CLOSED] = np.nan  # walls may be NODATA
    z_before = z.copy()
    sph = SPHRunout(grid, source_mask=source, source_thickness=1.0,
                    rheology=Frictional(tan_phi=0.3), particle_spacing=1.0,
                    update_topography=True)
    sph.run_one_step()
    assert sph.topography_updated and "soil__depth" not in grid.at_node
    finite = np.isfinite(z_before)
    assert np.array_equal(np.isfinite(z), finite)
    change = (z[finite] - z_before[finite]).sum() * SPACING**2
    balance = sph.volume_balance
    assert abs(change + balance.outflow) < 1e-10 * balance.initial


def test_topography_is_left_alone_by_default():
    grid, source = incline_to_floor()
    before = {name: grid.at_node[name].copy()
              for name in ("topographic__elevation", "soil__depth", "bedrock__elevation")}
    sph = SPHRunout(grid, source_mask=source, source_thickness=1.0,
                    rheology=Frictional(tan_phi=0.3), particle_spacing=1.0,
                    entrainment_coefficient=0.02)
    sph.run_one_step()
    assert not sph.topography_updated
    for name, values in before.items():
        assert np.array_equal(grid.at_node[name], values), name


def test_update_once_the_mass_is_at_rest_when_stepping_by_dt():
    grid, source = incline_to_floor()
    z = grid.at_node["topographic__elevation"]
    z_before = z.copy()
    sph = SPHRunout(grid, source_mask=source, source_thickness=1.0,
                    rheology=Frictional(tan_phi=0.6), particle_spacing=1.0,
                    update_topography=True)
    sph.run_one_step(dt=0.2)
    assert not sph.at_rest and not sph.topography_updated
    assert np.array_equal(z, z_before)
    while not sph.at_rest:
        sph.run_one_step(dt=2.0)
        assert sph.elapsed_time < 60.0
    assert sph.topography_updated
    z_updated = z.copy()
    sph.run_one_step(dt=1.0)
    assert np.array_equal(z, z_updated)  # applied once
    assert (z - z_before).sum() * SPACING**2 == pytest.approx(0.0, abs=1e-10 * 80.0)


def test_a_deposit_in_a_channel_changes_the_flow_routing():
    """The mass runs down the steep reach and stops on the gentle one: a dam across the
    channel, behind which FlowAccumulator (no depression filling) finds pits. The dam's
    crest lies on the gentle reach; its tail reaches the slope break at x = 60 m, where the
    last of the mass piles up against the deposit (it no longer runs into it)."""
    grid, source, outlet = channel_with_a_tributary_slope()
    router = FlowAccumulator(grid, flow_director="D8")
    router.run_one_step()
    area_before = grid.at_node["drainage_area"][outlet]
    receivers_before = grid.at_node["flow__receiver_node"].copy()
    sph = SPHRunout(grid, source_mask=source, source_thickness=1.5,
                    rheology=Frictional(tan_phi=0.3), particle_spacing=1.0,
                    entrainment_coefficient=0.005, update_topography=True)
    sph.run_one_step()
    deposit = grid.at_node["runout__deposit_thickness"]
    axis = grid.y_of_node == 24.0
    dammed = axis & (deposit > 0.5)
    assert dammed.any() and grid.x_of_node[dammed].max() <= 60.0
    crest = np.flatnonzero(axis)[np.argmax(deposit[axis])]
    assert grid.x_of_node[crest] < 60.0
    router.run_one_step()
    area_after = grid.at_node["drainage_area"][outlet]
    receivers = grid.at_node["flow__receiver_node"]
    # the gentle reach and the slope break at its head, where the pit behind the dam lies
    channel = np.flatnonzero((grid.y_of_node == 24.0) & (grid.x_of_node <= 60.0)
                             & (grid.x_of_node > 0.0))
    pits = channel[receivers[channel] == channel]
    print(f"\nrouting: outlet drainage area {area_before:.0f} -> {area_after:.0f} m2; "
          f"channel pits at x = {grid.x_of_node[pits]}; "
          f"{np.sum(receivers != receivers_before)} receivers changed")
    assert np.all(receivers_before[channel] == channel - 1)  # straight down the channel
    assert pits.size > 0
    assert area_after < 0.75 * area_before
