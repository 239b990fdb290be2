"""Property tests: on random small terrains, sources and rheologies every run stays finite,
ends, and accounts for every cubic metre."""
import math
from contextlib import contextmanager

import numba
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, note, settings
from hypothesis import strategies as st
from landlab import RasterModelGrid

from landlab_sphflow import Bingham, Frictional, SPHRunout, Voellmy
from landlab_sphflow.particles import P1, VOL, VX, VY, H, X, Y

from .energy import merged_ids

OUTPUTS = [name for name, meta in SPHRunout._info.items() if meta["intent"] == "out"]
VOLUME_TOLERANCE = 1e-10

unit = st.floats(0.0, 1.0)


def elevation(x, y, lx, ly, dx, slope_deg, aspect, features):
    """A plane of slope ``slope_deg`` facing ``aspect`` with bumps, pits, valleys, ridges and
    scarps; feature positions and widths are fractions of the domain size (lx, ly)."""
    slope = math.tan(math.radians(slope_deg))
    z = slope * (x * math.cos(aspect) + y * math.sin(aspect))
    for kind, fx, fy, fwidth, famp, fangle in features:
        cx, cy = fx * lx, fy * ly
        width = max(fwidth * max(lx, ly), dx)
        amp = famp * max(slope * max(lx, ly), 2.0) * 0.5
        if kind in ("bump", "pit"):
            g = np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2.0 * width**2))
            z = z + (amp if kind == "bump" else -amp) * g
        elif kind in ("valley", "ridge"):
            angle = math.pi * fangle
            across = -(x - cx) * math.sin(angle) + (y - cy) * math.cos(angle)
            g = np.exp(-(across**2) / (2.0 * width**2))
            z = z + (amp if kind == "ridge" else -amp) * g
        else:  # a smoothed step (a scarp) across the slope
            along = (x - cx) * math.cos(aspect) + (y - cy) * math.sin(aspect)
            z = z + amp * np.tanh(along / width)
    return z


def build(case):
    """Grid and SPHRunout keywords of a case (a dict of plain values, see ``cases``)."""
    n_rows, n_cols = case["shape"]
    dx = case["dx"]
    grid = RasterModelGrid((n_rows, n_cols), xy_spacing=dx)
    z = elevation(grid.x_of_node, grid.y_of_node, (n_cols - 1) * dx, (n_rows - 1) * dx, dx,
                  case["slope_deg"], case["aspect"], case["features"])
    grid.add_field("topographic__elevation", z, at="node")
    grid.set_closed_boundaries_at_grid_edges(*case["closed"])
    r0, r1, c0, c1 = case["source"]
    rows, cols = np.divmod(np.arange(grid.number_of_nodes), n_cols)
    mask = (rows >= r0) & (rows <= r1) & (cols >= c0) & (cols <= c1)
    base, variation, phase = case["thickness"]
    if variation == 0.0:
        thickness = base
    else:
        thickness = base * (1.0 + variation * np.sin(phase + 1.7 * rows + 2.3 * cols))
        thickness = np.where(mask, thickness, 0.0)
    kwargs = {
        "source_mask": mask,
        "source_thickness": thickness,
        "particle_spacing": case["spacing_ratio"] * dx,
    } | {key: case[key] for key in
         ("rheology", "density", "fluid_density", "max_duration", "depth_threshold",
          "rest_speed")}
    return grid, kwargs


rheologies = st.one_of(
    st.builds(
        Frictional,
        tan_phi=st.floats(0.0, 1.0),
        tan_delta=st.none() | st.floats(0.0, 1.0),
        pw_rel=st.sampled_from([0.0, 1.0]) | st.floats(0.0, 1.0),
        hw_rel=st.sampled_from([0.0, 1.0]) | st.floats(0.0, 1.0),
        b_fact=st.sampled_from([0.0]) | st.floats(1e-4, 0.1),
    ),
    st.builds(
        lambda mode, tau_y, mu, closure: Bingham(
            yield_stress=0.0 if mode == "viscous" else tau_y,
            viscosity=0.0 if mode == "plastic" else mu,
            closure=closure,
        ),
        st.sampled_from(["bingham", "viscous", "plastic"]),
        st.floats(10.0, 2.0e4),
        st.floats(1.0, 300.0),
        st.sampled_from(["cubic", "quadratic"]),
    ),
    st.builds(Voellmy, mu=st.floats(0.0, 0.6), xi=st.floats(10.0, 3000.0)),
)


@st.composite
def cases(draw):
    n_rows = draw(st.integers(8, 20))
    n_cols = draw(st.integers(8, 30))
    # a rectangle of core nodes, 1 to 6 nodes a side (drawn uniformly, not small-first)
    height = draw(st.sampled_from(range(1, 7)))
    width = draw(st.sampled_from(range(1, 7)))
    r0 = draw(st.integers(1, n_rows - 2))
    c0 = draw(st.integers(1, n_cols - 2))
    r1 = min(r0 + height - 1, n_rows - 2)
    c1 = min(c0 + width - 1, n_cols - 2)
    density = draw(st.floats(1200.0, 2600.0))
    feature = st.tuples(
        st.sampled_from(["bump", "pit", "valley", "ridge", "scarp"]),
        unit, unit, st.floats(0.05, 0.5), st.floats(0.2, 1.0), unit,
    )
    return {
        "shape": (n_rows, n_cols),
        "dx": draw(st.sampled_from([1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0])),
        "slope_deg": draw(st.floats(0.0, 40.0)),
        "aspect": draw(st.floats(0.0, 2.0 * math.pi)),
        "features": draw(st.lists(feature, max_size=3)),
        # closed right, top, left, bottom; walled boxes often: no particle may leave them
        "closed": draw(st.just((True, True, True, True))
                       | st.tuples(st.booleans(), st.booleans(), st.booleans(), st.booleans())),
        "source": (r0, r1, c0, c1),
        "thickness": (draw(st.floats(0.05, 5.0)), draw(st.floats(0.0, 1.0)),
                      draw(st.floats(0.0, 2.0 * math.pi))),
        "spacing_ratio": draw(st.sampled_from([0.35, 0.5, 0.5, 0.7, 1.0, 1.3])),
        "rheology": draw(rheologies),
        "density": density,
        "fluid_density": draw(st.floats(0.0, 1.0)) * min(1000.0, density),
        "max_duration": draw(st.floats(20.0, 40.0)),
        "depth_threshold": draw(st.sampled_from([0.01, 0.05, 0.2])),
        "rest_speed": draw(st.sampled_from([1e-3, 0.0, 0.05])),
        "first_dt": draw(st.none() | st.floats(0.5, 10.0)),
    }


def check_engine_state(sph):
    """Every particle, removed ones included, has a finite state.

    ``sph.particles`` lists only the particles still in the domain; a particle whose
    position turned NaN would be removed as outflow and leave the ledger closed, so this
    looks at the engine's own arrays.
    """
    state = sph._sim.state
    rows = [X, Y, VX, VY, VOL, H, P1]
    assert np.isfinite(state.fields[rows, : state.n]).all(), "non-finite particle state"


def check_state(grid, sph, expected_volume):
    """Finite particles and fields, a closed ledger, no particle unaccounted for."""
    check_engine_state(sph)
    particles = sph.particles
    for name in particles.data_vars:
        values = particles[name].values
        assert np.isfinite(values).all(), f"non-finite particle {name}"
    assert (particles["flow_depth"].values > 0.0).all(), "particle of zero depth"
    assert (particles["volume"].values > 0.0).all(), "particle of zero volume"

    at = grid.at_node
    for name in OUTPUTS:
        values = at[name]
        if name == "runout__arrival_time":
            reached = ~np.isnan(values)
            assert np.isfinite(values[reached]).all(), "infinite arrival time"
            assert (values[reached] >= 0.0).all()
            assert (values[reached] <= sph.elapsed_time * (1 + 1e-12)).all()
        else:
            assert np.isfinite(values).all(), f"non-finite {name}"
            assert (values >= 0.0).all(), f"negative {name}"

    balance = sph.volume_balance
    assert balance.initial == pytest.approx(expected_volume, rel=1e-12)
    assert balance.entrained == 0.0
    assert balance.relative_error < VOLUME_TOLERANCE, str(balance)
    scale = balance.initial
    in_domain = balance.flowing + balance.deposited
    assert abs(balance.initial - in_domain - balance.outflow) <= VOLUME_TOLERANCE * scale
    assert abs(float(particles["volume"].sum()) - in_domain) <= VOLUME_TOLERANCE * scale
    resting = particles["volume"].values[particles["at_rest"].values].sum()
    assert balance.deposited >= resting * (1 - 1e-12)
    assert balance.outflow >= 0.0
    status = grid.status_at_node
    if np.all((status == grid.BC_NODE_IS_CORE) | (status == grid.BC_NODE_IS_CLOSED)):
        # a walled domain keeps every particle, or the volume of those merged into others
        assert balance.outflow == 0.0, f"outflow from a walled domain: {balance}"
        assert len(particles["x"]) + merged_ids(sph).size == sph.n_particles

    # the mapped fields carry the particles' volume (sph/mapping.py conserves it)
    area = grid.dx * grid.dy
    assert abs(at["runout__flow_depth"].sum() * area - in_domain) <= 1e-9 * scale
    assert abs(at["runout__deposit_thickness"].sum() * area - balance.deposited) <= 1e-9 * scale


@contextmanager
def one_numba_thread():
    """Run the engine on one thread, then restore the thread count.

    Results do not depend on the thread count (``test_threads.py`` checks that bit for bit),
    but on a busy 2-core machine the many short parallel regions of a small run are up to
    7 times slower with 2 threads than with 1; one thread keeps this test's time bounded.
    """
    previous = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(previous)


def source_volume(grid, kwargs):
    mask = kwargs["source_mask"]
    thickness = np.broadcast_to(kwargs["source_thickness"], mask.shape)
    return float(thickness[mask].sum() * grid.dx * grid.dy)


def run_and_check(case, log=note):
    grid, kwargs = build(case)
    expected_volume = source_volume(grid, kwargs)
    sph = SPHRunout(grid, **kwargs)
    log(f"{sph.n_particles} particles")
    assert sph.n_particles > 0
    check_state(grid, sph, expected_volume)
    if case["first_dt"] is not None:
        sph.run_one_step(dt=case["first_dt"])
        assert sph.elapsed_time == pytest.approx(case["first_dt"])
        check_state(grid, sph, expected_volume)
    sph.run_one_step()
    log(f"{sph.n_steps} steps, t = {sph.elapsed_time} s, at rest: {sph.at_rest}")
    assert sph.at_rest or sph.elapsed_time >= kwargs["max_duration"] * (1 - 1e-12)
    check_state(grid, sph, expected_volume)
    if sph.at_rest:
        assert sph.volume_balance.flowing == 0.0


@settings(max_examples=60, deadline=None, print_blob=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(cases())
def test_random_runs_stay_finite_end_and_conserve_volume(case):
    assume(source_volume(*build(case)) > 0.0)
    with one_numba_thread():
        run_and_check(case)


# Shrunk failures of the property test, kept as fixed cases.


def test_lone_particle_next_to_a_wall_has_a_depth():
    """One particle within reach of a wall: its depth by summation must not be 0."""
    grid = RasterModelGrid((5, 5), xy_spacing=1.0)
    grid.add_zeros("topographic__elevation", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    mask = np.zeros(grid.number_of_nodes, dtype=bool)
    mask[12] = True  # the centre node: one particle, 1.5 m from the walls
    sph = SPHRunout(grid, source_mask=mask, source_thickness=1.0, particle_spacing=1.0)
    assert sph.n_particles == 1
    assert sph.particles["flow_depth"].values[0] > 0.0


@pytest.mark.parametrize(
    "slope_deg, spacing, side",
    [(30.0, 1.0, 3), (35.0, 2.0, 2)],
    ids=["36-particles-30-degrees", "4-particles-35-degrees"],
)
def test_walled_box_keeps_its_mass(slope_deg, spacing, side):
    """A mass sliding down a slope in a walled box must stay in the box."""
    grid = RasterModelGrid((10, 10), xy_spacing=2.0)
    z = np.tan(np.radians(slope_deg)) * (20.0 - grid.x_of_node)
    grid.add_field("topographic__elevation", z, at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    rows, cols = np.divmod(np.arange(grid.number_of_nodes), grid.shape[1])
    mask = (rows >= 4) & (rows < 4 + side) & (cols >= 2) & (cols < 2 + side)
    sph = SPHRunout(grid, source_mask=mask, source_thickness=1.0, particle_spacing=spacing,
                    rheology=Frictional(tan_phi=0.1), max_duration=30.0)
    volume = float(sph.particles["volume"].sum())
    sph.run_one_step()
    balance = sph.volume_balance
    assert balance.outflow == 0.0, str(balance)
    # particles may split as the mass spreads; none leaves, and their volume is all there
    p = sph.particles
    assert float(p["volume"].sum()) == pytest.approx(volume, rel=1e-12)
    # the active cells of the box cover [1, 17] m x [1, 17] m
    assert bool((p["x"] > 1.0).all() and (p["x"] < 17.0).all())
    assert bool((p["y"] > 1.0).all() and (p["y"] < 17.0).all())


def test_thin_saturated_layer_keeps_pore_pressure_finite():
    """hw_rel is valid down to 0; a tiny one must not turn P1 (and then the flow) into NaN."""
    grid = RasterModelGrid((8, 8), xy_spacing=1.0)
    grid.add_zeros("topographic__elevation", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    mask = np.zeros(grid.number_of_nodes, dtype=bool)
    mask[27] = True
    sph = SPHRunout(grid, source_mask=mask, source_thickness=1.0, particle_spacing=0.5,
                    rheology=Frictional(tan_phi=0.4, hw_rel=1e-200))
    sph.run_one_step(dt=1.0)
    check_engine_state(sph)
    assert len(sph.particles["x"]) == sph.n_particles, str(sph.volume_balance)
    assert np.isfinite(sph.particles["basal_pore_pressure"].values).all()


@pytest.mark.parametrize(
    "case",
    [
        {"shape": (8, 8), "dx": 1.0, "slope_deg": 0.0, "aspect": 0.0, "features": [],
         "closed": (True, True, True, True), "source": (1, 1, 1, 1),
         "thickness": (1.0, 0.0, 0.0), "spacing_ratio": 0.35,
         "rheology": Frictional(tan_phi=0.0), "density": 1200.0, "fluid_density": 0.0,
         "max_duration": 20.0, "depth_threshold": 0.01, "rest_speed": 1e-3,
         "first_dt": None},
    ],
    ids=["frictionless-column-in-walled-box"],
)
def test_shrunk_cases(case):
    with one_numba_thread():
        run_and_check(case, log=print)
