"""Coupling with Landlab: sources from LandslideProbability, pore pressure from hydrology
fields, a LandslideProbability -> SPHRunout -> LinearDiffuser script on one grid, and the
validation of the coupling keywords."""
import numpy as np
import pytest
from landlab import RasterModelGrid
from landlab.components import FlowAccumulator, LandslideProbability, LinearDiffuser

from landlab_sphflow import Bingham, Frictional, SPHRunout
from landlab_sphflow.coupling import (
    landslide_source,
    saturation_from_relative_wetness,
    saturation_from_water_table,
)

from .test_input_validation import assert_rejected

DENSITY = 2000.0
FLUID_DENSITY = 1000.0


def flat_grid_with_two_sources():
    """A flat 12 x 16 raster; two 2 x 2 source blocks, at columns 3-4 and 9-10."""
    grid = RasterModelGrid((12, 16), xy_spacing=2.0)
    grid.add_zeros("topographic__elevation", at="node")
    rows, cols = np.divmod(np.arange(grid.number_of_nodes), grid.shape[1])
    block = (rows >= 5) & (rows <= 6)
    west = block & (cols >= 3) & (cols <= 4)
    east = block & (cols >= 9) & (cols <= 10)
    return grid, west, east


def node_of_particles(grid, particles):
    col = np.floor((particles["x"].values - grid.x_of_node[0]) / grid.dx + 0.5).astype(int)
    row = np.floor((particles["y"].values - grid.y_of_node[0]) / grid.dy + 0.5).astype(int)
    return row * grid.shape[1] + col


# --- sources from LandslideProbability -------------------------------------------------


def test_landslide_source_thresholds_the_probability_on_core_nodes():
    grid = RasterModelGrid((4, 5))
    p_fail = grid.add_zeros("landslide__probability_of_failure", at="node")
    depth = grid.add_full("soil__thickness", 1.2, at="node")
    p_fail[[6, 7, 8, 12, 0]] = [0.5, 0.9, 0.49, np.nan, 1.0]  # node 0 is a boundary node
    depth[8] = 0.0
    mask, thickness = landslide_source(grid, threshold=0.5)
    assert np.flatnonzero(mask).tolist() == [6, 7]
    assert thickness[6] == 1.2 and thickness[7] == 1.2 and thickness[~mask].sum() == 0.0
    grid.add_full("soil__depth", 0.7, at="node")  # soil__depth is preferred
    _, thickness = landslide_source(grid, threshold=0.5)
    assert thickness.max() == 0.7
    _, thickness = landslide_source(grid, threshold=0.5, soil_depth="soil__thickness")
    assert thickness.max() == 1.2


@pytest.mark.parametrize("threshold", [0.0, 1.5, np.nan])
def test_landslide_source_bad_threshold(threshold):
    grid = RasterModelGrid((4, 5))
    grid.add_zeros("landslide__probability_of_failure", at="node")
    grid.add_ones("soil__depth", at="node")
    with pytest.raises(ValueError, match=r"\bthreshold\b"):
        landslide_source(grid, threshold=threshold)


def test_landslide_source_missing_fields():
    grid = RasterModelGrid((4, 5))
    with pytest.raises(ValueError, match=r"\bprobability\b"):
        landslide_source(grid)
    grid.add_zeros("landslide__probability_of_failure", at="node")
    with pytest.raises(ValueError, match=r"\bsoil_depth\b"):
        landslide_source(grid)


# --- pore pressure from hydrology -------------------------------------------------------


def test_relative_wetness_sets_each_particles_saturation_and_initial_pore_pressure():
    """hw_rel = wetness at the source node; P1(0) = pw_rel g_n h (rho - rho_w hw_rel).

    The two blocks are alike and far apart, so particles at the same place in each block
    have the same depth: their pore pressures differ only by (rho - rho_w hw_rel), and each
    block matches a run with the scalar hw_rel of its wetness.
    """
    grid, west, east = flat_grid_with_two_sources()
    wetness = grid.add_zeros("soil__mean_relative_wetness", at="node")
    wetness[west] = 0.3
    wetness[east] = 1.4  # clipped to 1
    law = {"tan_phi": 0.5, "pw_rel": 0.8}
    sph = SPHRunout(grid, source_mask=west | east, source_thickness=1.5,
                    rheology=Frictional(**law), particle_spacing=1.0,
                    saturation="soil__mean_relative_wetness")
    particles = sph.particles
    nodes = node_of_particles(grid, particles)
    saturation = particles["saturated_fraction"].values
    in_west, in_east = west[nodes], east[nodes]
    assert np.all(saturation[in_west] == 0.3) and np.all(saturation[in_east] == 1.0)
    pressure = particles["basal_pore_pressure"].values
    ratio = pressure[in_east] / pressure[in_west]
    expected = (DENSITY - FLUID_DENSITY * 1.0) / (DENSITY - FLUID_DENSITY * 0.3)
    assert np.allclose(ratio, expected, rtol=1e-12, atol=0.0)
    for block, hw_rel in ((in_west, 0.3), (in_east, 1.0)):
        scalar = SPHRunout(grid, source_mask=west | east, source_thickness=1.5,
                           rheology=Frictional(hw_rel=hw_rel, **law), particle_spacing=1.0)
        assert np.array_equal(scalar.particles["basal_pore_pressure"].values[block],
                              pressure[block])


def test_water_table_sets_the_saturated_fraction_of_the_soil_column():
    grid, west, east = flat_grid_with_two_sources()
    grid.add_full("aquifer_base__elevation", -2.0, at="node")
    table = grid.add_full("water_table__elevation", -2.0, at="node")
    table[west] = -1.5  # a quarter of the 2 m column
    table[east] = 0.5   # above the surface: saturated
    sph = SPHRunout(grid, source_mask=west | east, source_thickness=2.0,
                    rheology=Frictional(tan_phi=0.5, pw_rel=1.0), particle_spacing=1.0,
                    saturation="water_table__elevation")
    particles = sph.particles
    nodes = node_of_particles(grid, particles)
    saturation = particles["saturated_fraction"].values
    assert np.all(saturation[west[nodes]] == 0.25) and np.all(saturation[east[nodes]] == 1.0)


def test_mappings():
    assert np.array_equal(saturation_from_relative_wetness([-1.0, 0.5, 2.0]), [0.0, 0.5, 1.0])
    fraction = saturation_from_water_table([1.0, 3.0, 0.0, 5.0], [0.0, 0.0, 1.0, 5.0],
                                           [4.0, 2.0, 3.0, 5.0])
    assert np.array_equal(fraction, [0.25, 1.0, 0.0, 0.0])


def test_uniform_saturation_field_matches_the_scalar_hw_rel():
    """Per-node saturation equal everywhere reproduces the rheology's scalar hw_rel exactly."""
    runs = []
    for scalar, field in ((0.4, None), (0.0, np.full(8 * 12, 0.4))):
        grid = RasterModelGrid((8, 12), xy_spacing=2.0)
        grid.add_field("topographic__elevation", 12.0 - 0.5 * grid.x_of_node, at="node")
        source = np.zeros(grid.number_of_nodes, dtype=bool)
        source[[26, 27, 38, 39]] = True
        sph = SPHRunout(grid, source_mask=source, source_thickness=1.0,
                        rheology=Frictional(tan_phi=0.45, pw_rel=0.9, hw_rel=scalar,
                                            b_fact=0.005),
                        particle_spacing=1.0, saturation=field)
        sph.run_one_step(dt=2.0)
        runs.append(sph.particles)
    for name in ("x", "y", "vx", "basal_pore_pressure", "saturated_fraction"):
        assert np.array_equal(runs[0][name].values, runs[1][name].values), name


# --- a coupled Landlab script -----------------------------------------------------------


def test_landslide_probability_then_runout_then_diffusion_on_one_grid():
    """LandslideProbability -> SPHRunout -> LinearDiffuser, with no field renamed by hand."""
    grid = RasterModelGrid((16, 30), xy_spacing=5.0)
    x, y = grid.x_of_node, grid.y_of_node
    z = grid.add_field("topographic__elevation",
                       np.where(x > 60.0, 0.7 * (x - 60.0), 0.0) + 0.05 * x
                       + 0.1 * np.abs(y - 37.5), at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, False, True)
    FlowAccumulator(grid).run_one_step()
    grid.at_node["topographic__slope"] = np.tan(grid.calc_slope_at_node(z))
    grid.at_node["topographic__specific_contributing_area"] = (
        grid.at_node["drainage_area"] / grid.dx
    )
    for name, value in {
        "soil__transmissivity": 1.0, "soil__saturated_hydraulic_conductivity": 1.0,
        "soil__mode_total_cohesion": 4000.0, "soil__minimum_total_cohesion": 2000.0,
        "soil__maximum_total_cohesion": 8000.0, "soil__internal_friction_angle": 32.0,
        "soil__thickness": 2.0, "soil__density": 2000.0,
    }.items():
        grid.add_full(name, value, at="node")
    grid.add_field("bedrock__elevation", z - grid.at_node["soil__thickness"], at="node")

    LandslideProbability(grid, number_of_iterations=50, seed=0).calculate_landslide_probability()
    mask, thickness = landslide_source(grid, threshold=0.5)
    sph = SPHRunout(grid, source_mask=mask, source_thickness=thickness,
                    rheology=Frictional(tan_phi=0.5, pw_rel=1.0, b_fact=0.01),
                    saturation="soil__mean_relative_wetness", entrainment_coefficient=0.01,
                    update_topography=True, particle_spacing=2.5)
    sph.run_one_step()
    after_runout = z.copy()
    LinearDiffuser(grid, linear_diffusivity=0.01).run_one_step(1000.0)

    balance = sph.volume_balance
    print(f"\ncoupled script: {mask.sum()} source nodes, {sph.n_particles} particles; {balance}")
    assert mask.sum() > 0 and balance.entrained > 0.0 and balance.deposited > 0.0
    assert balance.relative_error < 1e-10
    assert sph.topography_updated
    soil = grid.at_node["soil__thickness"]
    assert np.abs(grid.at_node["bedrock__elevation"] + soil - after_runout).max() < 1e-12
    assert np.all(np.isfinite(z)) and np.abs(z - after_runout).max() > 0.0


# --- validation of the coupling keywords ------------------------------------------------


def coupling_grid():
    grid = RasterModelGrid((8, 10), xy_spacing=2.0)
    grid.add_field("topographic__elevation", 30.0 - 0.5 * grid.x_of_node, at="node")
    grid.add_full("soil__depth", 1.0, at="node")
    return grid


def coupling_valid(grid, **kwargs):
    rows, cols = np.divmod(np.arange(grid.number_of_nodes), grid.shape[1])
    source = (rows >= 3) & (rows <= 4) & (cols >= 2) & (cols <= 3)
    return {"source_mask": source, "source_thickness": 1.0, "particle_spacing": 1.0} | kwargs


@pytest.mark.parametrize("bad", [-0.01, np.nan, np.inf, "fast"])
def test_entrainment_coefficient(bad):
    grid = coupling_grid()
    assert_rejected(grid, "entrainment_coefficient",
                    **coupling_valid(grid, entrainment_coefficient=bad))


def test_entrainment_without_a_soil_depth_field():
    grid = coupling_grid()
    grid.at_node.pop("soil__depth")
    assert_rejected(grid, ["erodible_depth", "soil__depth", "soil__thickness"],
                    **coupling_valid(grid, entrainment_coefficient=0.01))


@pytest.mark.parametrize("bad", ["no_such_field", 1.0, np.ones(80)])
def test_erodible_depth_must_name_a_field(bad):
    grid = coupling_grid()
    assert_rejected(grid, "erodible_depth",
                    **coupling_valid(grid, entrainment_coefficient=0.01, erodible_depth=bad))


def test_erodible_depth_field_of_integers():
    grid = coupling_grid()
    grid.add_ones("regolith", at="node", dtype=int)
    assert_rejected(grid, "erodible_depth",
                    **coupling_valid(grid, entrainment_coefficient=0.01,
                                     erodible_depth="regolith"))


@pytest.mark.parametrize("bad", [-0.5, np.nan])
def test_erodible_depth_bad_at_a_core_node(bad):
    grid = coupling_grid()
    grid.at_node["soil__depth"][grid.core_nodes[-1]] = bad
    assert_rejected(grid, ["erodible_depth", "soil__depth"],
                    **coupling_valid(grid, entrainment_coefficient=0.01))


@pytest.mark.parametrize("bad", ["yes", 1, None])
def test_update_topography_must_be_a_bool(bad):
    grid = coupling_grid()
    assert_rejected(grid, "update_topography", **coupling_valid(grid, update_topography=bad))


@pytest.mark.parametrize("bad", ["yes", 1, None])
def test_source_in_topography_must_be_a_bool(bad):
    grid = coupling_grid()
    assert_rejected(grid, "source_in_topography",
                    **coupling_valid(grid, source_in_topography=bad))


def test_a_source_filling_its_own_scar_starts_from_the_failure_surface():
    """With ``source_in_topography`` the flow runs on the topography less the source.

    A 1 m source block in a flat DEM: taken as part of the topography it fills its own scar,
    its free surface is flat and friction (tan 0.4) holds it; put on top of the DEM it is a
    1 m column on a flat bed that slumps outwards. Balance closed in both.
    """
    moved = {}
    for in_topography in (True, False):
        grid = RasterModelGrid((14, 14), xy_spacing=1.0)
        grid.add_full("topographic__elevation", 10.0, at="node")
        rows, cols = np.divmod(np.arange(grid.number_of_nodes), grid.shape[1])
        block = (rows >= 4) & (rows <= 9) & (cols >= 4) & (cols <= 9)
        sph = SPHRunout(grid, source_mask=block, source_thickness=1.0,
                        rheology=Frictional(tan_phi=0.4), source_in_topography=in_topography)
        start = sph.particles
        sph.run_one_step(dt=3.0)
        end = sph.particles
        assert sph.volume_balance.relative_error < 1e-10
        moved[in_topography] = float(np.hypot(end.x - start.x, end.y - start.y).max())
    print(f"largest displacement in 3 s: in its scar {moved[True]:.3f} m, "
          f"on the surface {moved[False]:.3f} m")
    assert moved[True] < 0.1 * moved[False]


def test_source_thicker_than_the_soil_with_update_topography():
    grid = coupling_grid()
    assert_rejected(grid, ["source_thickness", "soil__depth"],
                    **coupling_valid(grid, source_thickness=1.5, update_topography=True))


def test_saturation_with_a_rheology_without_pore_pressure():
    grid = coupling_grid()
    assert_rejected(grid, ["saturation", "Bingham"],
                    **coupling_valid(grid, saturation=np.full(80, 0.5),
                                     rheology=Bingham(yield_stress=1e3, viscosity=10.0)))


@pytest.mark.parametrize("field", ["soil__mean_relative_wetness", "water_table__elevation"])
def test_saturation_field_missing(field):
    grid = coupling_grid()
    assert_rejected(grid, ["saturation", field], **coupling_valid(grid, saturation=field))


def test_water_table_without_aquifer_base():
    grid = coupling_grid()
    grid.add_zeros("water_table__elevation", at="node")
    assert_rejected(grid, ["saturation", "aquifer_base__elevation"],
                    **coupling_valid(grid, saturation="water_table__elevation"))


@pytest.mark.parametrize("bad", [1.5, -0.2, np.nan])
def test_saturation_values_out_of_range_on_the_source(bad):
    grid = coupling_grid()
    values = np.full(grid.number_of_nodes, 0.5)
    values[np.flatnonzero(coupling_valid(grid)["source_mask"])[0]] = bad
    assert_rejected(grid, "saturation", **coupling_valid(grid, saturation=values))


def test_saturation_wrong_shape():
    grid = coupling_grid()
    assert_rejected(grid, "saturation", **coupling_valid(grid, saturation=np.full(79, 0.5)))
