"""Bad input is rejected with a ValueError (or Landlab FieldError) that names the culprit,
before the component creates or touches any grid field."""
import inspect
import re

import numpy as np
import pytest
from landlab import FieldError, HexModelGrid, RasterModelGrid

from landlab_sphflow import Bingham, Frictional, SPHRunout, Voellmy

KEYWORDS = [
    name
    for name, p in inspect.signature(SPHRunout.__init__).parameters.items()
    if name not in ("self", "grid") and p.kind is not p.VAR_KEYWORD
]
SHAPE = (8, 10)
SPACING = 2.0


def make_grid(closed_edges=False):
    grid = RasterModelGrid(SHAPE, xy_spacing=SPACING)
    grid.add_field("topographic__elevation", 30.0 - 0.5 * grid.x_of_node, at="node")
    if closed_edges:
        grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    return grid


def source_of(grid):
    """A 2 x 2 block of core nodes."""
    rows, cols = np.divmod(np.arange(grid.number_of_nodes), grid.shape[1])
    return (rows >= 3) & (rows <= 4) & (cols >= 2) & (cols <= 3)


def snapshot(grid):
    return {
        at: {name: np.array(grid[at][name], copy=True) for name in grid[at].keys()}
        for at in ("node", "link", "patch", "corner", "face", "cell")
    } | {"grid": dict(grid.at_grid)}


def assert_same(before, after):
    assert before.keys() == after.keys()
    for at in before:
        assert sorted(before[at]) == sorted(after[at]), f"fields at {at} changed"
        if at == "grid":
            continue
        for name, values in before[at].items():
            assert np.array_equal(values, after[at][name], equal_nan=True), name


def assert_rejected(grid, words, *args, errors=(ValueError, FieldError), **kwargs):
    """SPHRunout(grid, *args, **kwargs) raises, naming every word, and leaves grid alone."""
    before = snapshot(grid)
    with pytest.raises(errors) as info:
        SPHRunout(grid, *args, **kwargs)
    message = str(info.value)
    for word in [words] if isinstance(words, str) else words:
        assert re.search(r"\b" + re.escape(word) + r"\b", message), (word, message)
    assert_same(before, snapshot(grid))
    return message


@pytest.fixture(scope="module")
def earlier_outputs():
    """Output fields (name, values, units) of a short run on the test grid."""
    grid = make_grid()
    sph = SPHRunout(grid, source_mask=source_of(grid), source_thickness=1.0,
                    particle_spacing=1.0)
    sph.run_one_step(dt=0.5)
    assert grid.at_node["runout__flow_depth"].max() > 0.0
    return [(name, grid.at_node[name].copy(), grid.field_units(name, at="node"))
            for name in grid.at_node if name.startswith("runout__")]


@pytest.fixture(params=["fresh", "used"])
def grid(request, earlier_outputs):
    """A grid without outputs, or one that already holds the outputs of an earlier run."""
    grid = make_grid()
    if request.param == "used":
        for name, values, units in earlier_outputs:
            grid.add_field(name, values.copy(), at="node", units=units)
    return grid


def valid(grid, **kwargs):
    """Keywords of a valid run, updated by ``kwargs``."""
    return {"source_mask": source_of(grid), "source_thickness": 1.0,
            "particle_spacing": 1.0} | kwargs


def test_valid_input_is_accepted(grid):
    sph = SPHRunout(grid, **valid(grid))
    assert sph.n_particles > 0
    assert "runout__flow_depth" in grid.at_node


# --- elevation -------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [np.nan, -9999.0, np.inf])
def test_unusable_elevation_at_core_node(grid, bad):
    node = grid.core_nodes[7]
    grid.at_node["topographic__elevation"][node] = bad
    assert_rejected(grid, "topographic__elevation", **valid(grid))


@pytest.mark.parametrize("bad", [np.nan, -9999.0])
def test_unusable_elevation_at_open_boundary_node(grid, bad):
    grid.at_node["topographic__elevation"][grid.boundary_nodes[0]] = bad
    assert_rejected(grid, "topographic__elevation", **valid(grid))


@pytest.mark.parametrize("bad", [np.nan, -9999.0])
def test_unusable_elevation_at_closed_nodes_is_fine(bad):
    grid = make_grid(closed_edges=True)
    z = grid.at_node["topographic__elevation"]
    z[grid.boundary_nodes] = bad
    hole = grid.core_nodes[-1]
    z[hole] = bad
    grid.status_at_node[hole] = grid.BC_NODE_IS_CLOSED
    sph = SPHRunout(grid, **valid(grid))
    sph.run_one_step(dt=1.0)
    for name in ("runout__flow_depth", "runout__flow_speed", "runout__peak_flow_depth"):
        assert np.isfinite(grid.at_node[name]).all(), name
    assert grid.at_node["runout__peak_flow_depth"].max() > 0.0
    assert np.isfinite(sph.particles["x"].values).all()


def test_nodata_holes_closed_by_landlab_are_fine():
    grid = make_grid()
    z = grid.at_node["topographic__elevation"]
    z[grid.core_nodes[-3:]] = -9999.0
    grid.set_nodata_nodes_to_closed(z, -9999.0)
    sph = SPHRunout(grid, **valid(grid))
    sph.run_one_step(dt=0.5)
    assert sph.elapsed_time == pytest.approx(0.5)
    assert np.isfinite(grid.at_node["runout__flow_depth"]).all()
    assert grid.at_node["runout__peak_flow_depth"].max() > 0.0


def test_missing_elevation():
    grid = RasterModelGrid(SHAPE, xy_spacing=SPACING)
    grid.add_zeros("soil__depth", at="node")
    assert_rejected(grid, "topographic__elevation")


def test_elevation_of_wrong_dtype():
    grid = RasterModelGrid(SHAPE, xy_spacing=SPACING)
    grid.add_zeros("topographic__elevation", at="node", dtype=int)
    assert_rejected(grid, "topographic__elevation")


# --- source ----------------------------------------------------------------------------


def test_source_mask_wrong_shape(grid):
    assert_rejected(grid, "source_mask", **valid(grid, source_mask=source_of(grid)[:-1]))
    mask2d = source_of(grid).reshape(grid.shape)
    assert_rejected(grid, "source_mask", **valid(grid, source_mask=mask2d))


def test_source_mask_float_dtype(grid):
    mask = source_of(grid).astype(float)
    assert_rejected(grid, "source_mask", **valid(grid, source_mask=mask))


def test_source_mask_integers_other_than_0_1(grid):
    mask = source_of(grid).astype(int) * 2
    assert_rejected(grid, "source_mask", **valid(grid, source_mask=mask))


def test_source_mask_missing_field(grid):
    message = assert_rejected(grid, "source_mask", **valid(grid, source_mask="no_such_field"))
    assert "no_such_field" in message


def test_source_mask_as_field_name(grid):
    grid.add_field("landslide__source", source_of(grid), at="node")
    sph = SPHRunout(grid, **valid(grid, source_mask="landslide__source"))
    assert sph.n_particles > 0


def test_source_mask_on_closed_node(grid):
    mask = source_of(grid)
    node = np.flatnonzero(mask)[0]
    grid.status_at_node[node] = grid.BC_NODE_IS_CLOSED
    assert_rejected(grid, "source_mask", **valid(grid, source_mask=mask))


def test_source_mask_on_edge_node():
    grid = make_grid(closed_edges=True)
    mask = np.zeros(grid.number_of_nodes, dtype=bool)
    mask[grid.boundary_nodes[3]] = True
    assert_rejected(grid, "source_mask", **valid(grid, source_mask=mask))


def test_source_mask_without_thickness(grid):
    assert_rejected(grid, "source_thickness", source_mask=source_of(grid))


@pytest.mark.parametrize("bad", [-1.0, -1e-9, np.nan, np.inf])
def test_source_thickness_bad_scalar(grid, bad):
    assert_rejected(grid, "source_thickness", **valid(grid, source_thickness=bad))


@pytest.mark.parametrize("bad", [-0.5, np.nan])
def test_source_thickness_bad_on_source(grid, bad):
    thickness = np.ones(grid.number_of_nodes)
    thickness[np.flatnonzero(source_of(grid))[1]] = bad
    assert_rejected(grid, "source_thickness", **valid(grid, source_thickness=thickness))


def test_source_thickness_bad_off_source_is_ignored(grid):
    thickness = np.ones(grid.number_of_nodes)
    thickness[~source_of(grid)] = np.nan
    sph = SPHRunout(grid, **valid(grid, source_thickness=thickness))
    assert sph.volume_balance.initial == pytest.approx(4 * SPACING**2)


def test_source_thickness_wrong_shape(grid):
    thickness = np.ones(grid.number_of_nodes + 1)
    assert_rejected(grid, "source_thickness", **valid(grid, source_thickness=thickness))


def test_source_thickness_missing_field(grid):
    assert_rejected(grid, "source_thickness", **valid(grid, source_thickness="no_such_field"))


# --- parameters ------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan, np.inf, "one"])
def test_particle_spacing(grid, bad):
    assert_rejected(grid, "particle_spacing", **valid(grid, particle_spacing=bad))


@pytest.mark.parametrize("bad", [0.0, -2000.0, np.nan])
def test_density(grid, bad):
    assert_rejected(grid, "density", **valid(grid, density=bad))


def test_fluid_density_above_density(grid):
    assert_rejected(grid, "fluid_density", **valid(grid, density=1500.0, fluid_density=1600.0))


def test_fluid_density_negative(grid):
    assert_rejected(grid, "fluid_density", **valid(grid, fluid_density=-1.0))


@pytest.mark.parametrize("name", ["max_duration", "depth_threshold"])
@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan])
def test_positive_parameters(grid, name, bad):
    assert_rejected(grid, name, **valid(grid, **{name: bad}))


@pytest.mark.parametrize("bad", [-1e-3, np.nan, np.inf])
def test_rest_speed(grid, bad):
    assert_rejected(grid, "rest_speed", **valid(grid, rest_speed=bad))


@pytest.mark.parametrize("bad", [-0.1, 1.0, 2.5, np.nan, "half"])
def test_merge_area(grid, bad):
    assert_rejected(grid, "merge_area", **valid(grid, merge_area=bad))


@pytest.mark.parametrize("bad", ["frictional", {"tan_phi": 0.4}, 0.4, Frictional])
def test_rheology_of_wrong_type(grid, bad):
    assert_rejected(grid, "rheology", **valid(grid, rheology=bad))


def test_non_raster_grid():
    grid = HexModelGrid((5, 5))
    grid.add_zeros("topographic__elevation", at="node")
    assert_rejected(grid, "RasterModelGrid")


@pytest.mark.parametrize("keyword", ["foo", "particle_spacng"])
def test_unknown_keyword(grid, keyword):
    message = assert_rejected(grid, keyword, **valid(grid, **{keyword: 1}))
    assert "source_mask" in KEYWORDS
    for name in KEYWORDS:
        assert re.search(r"\b" + name + r"\b", message), name


def test_several_unknown_keywords_are_all_named(grid):
    assert_rejected(grid, ["foo", "bar"], foo=1, bar=2)


def test_unknown_keyword_is_checked_first():
    """Even with every other argument wrong, the unknown keyword is what is reported."""
    grid = HexModelGrid((5, 5))
    assert_rejected(grid, "foo", density=-1.0, foo=1)


def test_positional_arguments_still_work(grid):
    sph = SPHRunout(grid, source_of(grid), 1.0, Frictional(tan_phi=0.5))
    assert sph.rheology == Frictional(tan_phi=0.5)


# --- run_one_step ----------------------------------------------------------------------


@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan, "soon"])
def test_bad_dt_changes_nothing(grid, bad):
    sph = SPHRunout(grid, **valid(grid))
    sph.run_one_step(dt=0.2)
    before = snapshot(grid)
    time, steps = sph.elapsed_time, sph.n_steps
    with pytest.raises(ValueError, match=r"\bdt\b"):
        sph.run_one_step(dt=bad)
    assert_same(before, snapshot(grid))
    assert (sph.elapsed_time, sph.n_steps) == (time, steps)


# --- rheologies ------------------------------------------------------------------------


@pytest.mark.parametrize(
    "law, kwargs, name",
    [
        (Frictional, {"tan_phi": -0.1}, "tan_phi"),
        (Frictional, {"tan_phi": np.nan}, "tan_phi"),
        (Frictional, {"tan_phi": 0.4, "tan_delta": -0.2}, "tan_delta"),
        (Frictional, {"tan_phi": 0.4, "pw_rel": 1.5}, "pw_rel"),
        (Frictional, {"tan_phi": 0.4, "pw_rel": -0.1}, "pw_rel"),
        (Frictional, {"tan_phi": 0.4, "hw_rel": -0.1}, "hw_rel"),
        (Frictional, {"tan_phi": 0.4, "hw_rel": 1.1}, "hw_rel"),
        (Frictional, {"tan_phi": 0.4, "b_fact": -0.01}, "b_fact"),
        (Bingham, {"yield_stress": 1e3, "viscosity": -1.0}, "viscosity"),
        (Bingham, {"yield_stress": -1.0, "viscosity": 10.0}, "yield_stress"),
        (Bingham, {"yield_stress": 1e3, "viscosity": 10.0, "closure": "cubicle"}, "closure"),
        (Bingham, {"yield_stress": 0.0, "viscosity": 0.0}, "yield_stress"),
        (Voellmy, {"mu": 0.2, "xi": 0.0}, "xi"),
        (Voellmy, {"mu": 0.2, "xi": -100.0}, "xi"),
        (Voellmy, {"mu": -0.2, "xi": 500.0}, "mu"),
        (Voellmy, {"mu": 0.2, "xi": np.inf}, "xi"),
        (Frictional, {"tan_phi": "0.3"}, "tan_phi"),
        (Frictional, {"tan_phi": True}, "tan_phi"),
        (Frictional, {"tan_phi": 0.4, "tan_delta": "0.2"}, "tan_delta"),
        (Frictional, {"tan_phi": 0.4, "b_fact": None}, "b_fact"),
        (Frictional, {"tan_phi": np.array([0.4])}, "tan_phi"),
        (Bingham, {"yield_stress": "1e3", "viscosity": 10.0}, "yield_stress"),
        (Bingham, {"yield_stress": 1e3, "viscosity": 10.0, "closure": 3}, "closure"),
        (Bingham, {"yield_stress": 1e3, "viscosity": 10.0, "in_plane_stress": "false"},
         "in_plane_stress"),
        (Voellmy, {"mu": "0.2", "xi": 500.0}, "mu"),
    ],
)
def test_rheology_parameters(law, kwargs, name):
    with pytest.raises(ValueError, match=r"\b" + name + r"\b"):
        law(**kwargs)


def test_rheology_parameters_are_stored_as_floats():
    law = Frictional(tan_phi=np.float32(0.25), pw_rel=1, b_fact=np.int64(0))
    assert [type(v) for v in (law.tan_phi, law.pw_rel, law.b_fact)] == [float] * 3
    assert law == Frictional(tan_phi=0.25, pw_rel=1.0)


@pytest.mark.parametrize(
    "law",
    [
        Frictional(tan_phi=0.0),
        Frictional(tan_phi=0.6, tan_delta=0.3, pw_rel=1.0, hw_rel=1.0, b_fact=0.0),
        Bingham(yield_stress=0.0, viscosity=100.0),
        Bingham(yield_stress=100.0, viscosity=0.0, closure="quadratic"),
        Voellmy(mu=0.0, xi=1e-3),
    ],
)
def test_rheology_edge_values_are_accepted(law):
    assert law.engine_parameters()[1].shape == (4,)
