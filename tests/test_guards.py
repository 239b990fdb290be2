"""No input makes a run loop forever or come out non-finite: the limits of
:mod:`landlab_sphflow.guards`, a mass at rest that skips its steps, spacings the engine
cannot take, and the range of scales it runs at."""
import math
import re
import time

import numpy as np
import pytest
from landlab import RasterModelGrid

import landlab_sphflow.inputs as inputs
from landlab_sphflow import Bingham, Frictional, SPHRunout
from landlab_sphflow.guards import SimulationError
from landlab_sphflow.interrupts import WallClockLimit, wall_clock_limit
from landlab_sphflow.particles import P1

FLOAT32_NODATA = float(np.float32(-3.4028235e38))


def plane(shape=(12, 40), spacing=2.0):
    """The component docstring's case: a 20 degree plane onto a flat floor, a 10 m source."""
    grid = RasterModelGrid(shape, xy_spacing=spacing)
    x, y = grid.x_of_node, grid.y_of_node
    grid.add_field("topographic__elevation",
                   np.maximum(50.0 - x, 0.0) * np.tan(np.radians(20.0)), at="node")
    source = (x > 4.0) & (x < 14.0) & (y > 6.0) & (y < 16.0)
    return grid, source


def outputs(grid):
    return {name: grid.at_node[name].copy() for name in grid.at_node
            if name.startswith("runout__")}


def test_unclosed_float32_nodata_on_the_path_raises():
    grid, source = plane((10, 30))
    z = grid.at_node["topographic__elevation"]
    pit = int(np.flatnonzero((grid.x_of_node == 44.0) & (grid.y_of_node == 10.0))[0])
    z[pit] = FLOAT32_NODATA  # a GeoTIFF's nodata, not closed
    sph = SPHRunout(grid, source_mask=source, source_thickness=2.0,
                    rheology=Frictional(tan_phi=0.2), particle_spacing=1.0)
    start = time.perf_counter()
    # the speed bound or the time-step floor, whichever the blow-up meets first
    with pytest.raises(SimulationError, match=r"at t = [0-9.]+ s \(step \d+\)") as info:
        sph.run_one_step()
    assert time.perf_counter() - start < 30.0
    message = str(info.value)
    assert re.search(r"(particle at|at) node \d+", message)
    assert f"lowest node {pit} at -3.40282e+38 m" in message
    assert "NODATA" in message
    assert 0.0 < sph.elapsed_time < 60.0
    assert sph.volume_balance.relative_error < 1e-10


def test_a_viscosity_too_high_for_the_spacing_is_refused_at_the_release():
    """A viscosity so high that the in-plane stress would need ~1000 stages a step."""
    grid, source = plane()
    with pytest.raises(SimulationError, match="stages per step at the release") as info:
        SPHRunout(grid, source_mask=source, source_thickness=2.0, particle_spacing=1.0,
                  rheology=Bingham(yield_stress=100.0, viscosity=1e9))
    message = str(info.value)
    for words in ("effective viscosity", "coarser particle_spacing", "in_plane_stress=False"):
        assert words in message
    assert not outputs(grid)  # raised before any field was made


def test_a_clock_that_cannot_advance_stops_the_run():
    """The clock's own resolution: at 1e17 s (16 s apart) a step of ~0.05 s does not move
    it (the clock is set by hand: no run gets there in a test's time)."""
    grid, source = plane()
    sph = SPHRunout(grid, source_mask=source, source_thickness=2.0, particle_spacing=1.0,
                    rheology=Frictional(tan_phi=0.3))
    sph._sim.time = 1e17
    with pytest.raises(SimulationError, match="the clock stopped at t = 1e\\+17 s"):
        sph.run_one_step(dt=1000.0)
    assert sph.n_steps == 100  # one chunk, then the check


def test_a_mass_held_at_rest_skips_its_steps():
    """The mass comes to rest by its friction (the kinetic-energy criterion off: it may
    freeze a mass that would creep on for a while once stepped again).

    If the particles still moved in the step that froze the mass, one more step checks
    that the clamp holds them: nothing moves, but the SPH depths are summed again with the
    smoothing lengths the last step left (and the mapped depth, whose kernel follows them,
    moves by a fraction of a percent at the edges). From then on the mass is held and
    nothing changes at all."""
    grid, source = plane()
    sph = SPHRunout(grid, source_mask=source, source_thickness=2.0, particle_spacing=1.0,
                    rheology=Frictional(tan_phi=0.3), stop_kinetic_fraction=0.0)
    sph.run_one_step()
    assert sph.at_rest
    steps, clock, before = sph.n_steps, sph.elapsed_time, sph.particles
    start = time.perf_counter()
    sph.run_one_step(dt=1e7)
    assert time.perf_counter() - start < 5.0  # without the skip: ~1.4 steps a second
    assert sph.n_steps <= steps + 1  # a step where the event froze the mass, then held
    assert sph.elapsed_time == clock + 1e7
    after = sph.particles
    for name in ("x", "y", "vx", "vy"):
        np.testing.assert_array_equal(after[name].values, before[name].values)
    fields = outputs(grid)
    held_steps = sph.n_steps
    sph.run_one_step(dt=1e7)
    assert sph.n_steps == held_steps
    for name in ("x", "y", "vx", "vy", "flow_depth", "smoothing_length"):
        np.testing.assert_array_equal(sph.particles[name].values, after[name].values)
    for name, values in fields.items():
        np.testing.assert_array_equal(grid.at_node[name], values, err_msg=name)
    assert sph.volume_balance.relative_error < 1e-10


def held_layer(b_fact=0.02, hw_rel=1.0):
    """A saturated layer at rest in a closed box."""
    grid = RasterModelGrid((8, 8), xy_spacing=1.0)
    grid.add_zeros("topographic__elevation", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    return SPHRunout(grid, source_mask=grid.status_at_node == 0, source_thickness=1.0,
                     particle_spacing=0.5,
                     rheology=Frictional(tan_phi=0.5, pw_rel=0.6, hw_rel=hw_rel,
                                         b_fact=b_fact))


def test_the_pore_pressure_of_a_held_layer_keeps_dissipating_exactly():
    b_fact, hw_rel = 0.02, 1.0
    sph = held_layer(b_fact, hw_rel)
    p0 = sph.particles.basal_pore_pressure.values.copy()
    h = sph.particles.flow_depth.values
    sph.run_one_step(dt=1.0)  # stepped: the layer comes to rest
    assert sph.at_rest
    steps = sph.n_steps
    sph.run_one_step(dt=20.0)  # held: a step at most, to see it stay
    assert sph.n_steps <= steps + 1
    expected = p0 * np.exp(-b_fact * sph.elapsed_time / (hw_rel * h) ** 2)
    np.testing.assert_allclose(sph.particles.basal_pore_pressure.values, expected, rtol=1e-12)
    assert sph.elapsed_time == pytest.approx(21.0)
    assert float(sph._sim.state.row(P1).min()) > 0.0
    # the same 21 s stepped all the way (the engine's chunks without the driver's skip)
    stepped = held_layer(b_fact, hw_rel)
    while stepped.elapsed_time < 1.0:
        stepped._sim._advance(1.0, 100, False)
    while stepped.elapsed_time < sph.elapsed_time:
        stepped._sim._advance(sph.elapsed_time, 100, False)
    assert stepped.n_steps > sph.n_steps + 10
    a, b = sph.particles, stepped.particles
    for name in ("x", "y", "vx", "vy", "flow_depth"):
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    np.testing.assert_allclose(a.basal_pore_pressure.values, b.basal_pore_pressure.values,
                               rtol=1e-12)


def test_wall_clock_limit_stops_between_chunks():
    grid, source = plane()
    sph = SPHRunout(grid, source_mask=source, source_thickness=2.0, particle_spacing=1.0,
                    rheology=Frictional(tan_phi=0.3))
    with wall_clock_limit(0.0), pytest.raises(WallClockLimit, match="limit of 0 s reached"):
        sph.run_one_step()
    assert sph.n_steps == 0
    sph.run_one_step()  # the limit has gone with its block
    assert sph.at_rest


# --- spacings the engine cannot take ---------------------------------------------------


def test_a_spacing_too_fine_for_the_engine_fails_fast():
    grid = RasterModelGrid((50, 50), xy_spacing=10.0)
    grid.add_zeros("topographic__elevation", at="node")
    start = time.perf_counter()
    with pytest.raises(ValueError, match=r"particle_spacing = 0\.001 m would seed 2\.3e\+11 "
                                         r"particles, more than the"):
        SPHRunout(grid, source_mask=grid.status_at_node == 0, source_thickness=1.0,
                  particle_spacing=1e-3)
    assert time.perf_counter() - start < 2.0
    assert not outputs(grid)


def test_a_spacing_too_fine_for_the_memory_fails_fast(monkeypatch):
    monkeypatch.setattr(inputs, "available_memory", lambda: 1e9)
    grid, source = plane()
    n = source.sum() * (2.0 / 5e-3) ** 2  # 16 nodes of 2 m at 5 mm: 2.6e6, ~1.5 GB
    with pytest.raises(ValueError, match=r"particle_spacing = 0\.005 m would seed "
                                         + re.escape(f"{n:.3g}") + r" particles, about "
                                         r"[0-9.]+ GB .* more than the 1 GB of memory "
                                         r"available"):
        SPHRunout(grid, source_mask=source, source_thickness=1.0, particle_spacing=5e-3)
    assert not outputs(grid)


@pytest.mark.parametrize("spacing, cell", [(1000.0, 60.0), (4.5, 2.0)])
def test_a_particle_wider_than_two_cells_is_refused(spacing, cell):
    grid, source = plane(spacing=cell)
    with pytest.raises(ValueError, match=rf"particle_spacing \({spacing:g} m\) must be at "
                                         rf"most 2 node spacings \({2 * cell:g} m\)"):
        SPHRunout(grid, source_mask=source, source_thickness=1.0, particle_spacing=spacing)
    assert not outputs(grid)


# --- scales ----------------------------------------------------------------------------


def scaled_run(dx, thickness, shape=(10, 16)):
    """A 3 x 3 node source on a 20 degree plane, every length scaled with dx; run for 20
    times the time a wave of the source's depth takes across a cell."""
    grid = RasterModelGrid(shape, xy_spacing=dx)
    x = grid.x_of_node
    grid.add_field("topographic__elevation", (x.max() - x) * np.tan(np.radians(20.0)),
                   at="node")
    rows, cols = np.divmod(np.arange(grid.number_of_nodes), shape[1])
    source = (rows >= 3) & (rows <= 5) & (cols >= 2) & (cols <= 4)
    sph = SPHRunout(grid, source_mask=source, source_thickness=thickness,
                    rheology=Frictional(tan_phi=0.2))
    x0 = float(sph.particles.x.mean())
    sph.run_one_step(dt=20.0 * dx / math.sqrt(9.81 * thickness))
    return grid, sph, x0


@pytest.mark.parametrize("dx", [0.01, 0.1, 1.0, 10.0])
def test_the_engine_runs_from_centimetres_to_ten_metres(dx):
    for thickness in (1e-3, 0.1, 10.0, 100.0):
        grid, sph, x0 = scaled_run(dx, thickness)
        case = f"dx {dx} m, thickness {thickness} m"
        for name, values in outputs(grid).items():
            finite = values[~np.isnan(values)] if name == "runout__arrival_time" else values
            assert np.isfinite(finite).all(), (case, name)
        p = sph.particles
        for name in p.data_vars:
            assert np.isfinite(p[name].values.astype(float)).all(), (case, name)
        assert sph.volume_balance.relative_error < 1e-10, case
        assert sph.n_steps > 0, case
        moved = (float(p.x.mean()) - x0) / dx if p.sizes["particle"] else math.inf
        assert moved > 0.1, case  # down the slope, by more than a tenth of a cell


@pytest.mark.parametrize("dx, thickness", [(0.0125, 0.0125), (2.0, 1e-8)],
                         ids=["flume", "thin-source"])
def test_the_cases_of_the_issue_run(dx, thickness):
    grid, sph, _ = scaled_run(dx, thickness, shape=(12, 30))
    assert np.isfinite(grid.at_node["runout__peak_flow_depth"]).all()
    assert grid.at_node["runout__peak_flow_depth"].max() > 0.0
    assert sph.volume_balance.relative_error < 1e-10
