"""Landlab coupling: sources from LandslideProbability, pore pressure from hydrology fields,
and the terrain update after an event.

Plain functions of node arrays (and, for the source helper, of a grid), so a Landlab
script can go LandslideProbability -> SPHRunout -> an erosion or diffusion component on one
grid without renaming fields.

Hydrology -> pore pressure (Pastor et al. 2009, eqs. 31-34; see docs/physics.md). The
frictional law needs, per particle, the saturated fraction hw_rel = h_w / h of its column
and the initial basal excess pore pressure P1(0). With ``SPHRunout(saturation=...)``
hw_rel is taken per node and each particle gets the value of the source node it is seeded in:

- relative wetness (``soil__mean_relative_wetness`` of LandslideProbability, the height of
  the perched water table over the soil thickness): hw_rel = wetness clipped to [0, 1]
  (:func:`saturation_from_relative_wetness`);
- a water table (``water_table__elevation`` over ``aquifer_base__elevation``, e.g. from
  GroundwaterDupuitPercolator): hw_rel = (water table - base) / (surface - base) clipped to
  [0, 1], the saturated part of the soil column (:func:`saturation_from_water_table`).

The source is the failing soil column, so h_w = hw_rel h is its saturated basal layer. The
rheology's ``pw_rel`` then sets P1(0) = pw_rel (rho g_n h - rho_w g_n h_w) particle by
particle: pw_rel = 1 is a liquefied column, 0 one with hydrostatic pore pressure only. A dry
node (hw_rel = 0) carries no excess pore pressure, and B_fact dissipates P1 over the
particle's own h_w (eqs. 19, 51).
"""
import numpy as np

SOIL_DEPTH_FIELDS = ("soil__depth", "soil__thickness")
"""Names Landlab components use for the soil column over bedrock, in order of preference."""


def soil_depth_field(grid):
    """Name of the grid's soil depth node field, ``soil__depth`` or else ``soil__thickness``.

    Returns ``None`` when the grid has neither.

    Examples
    --------
    >>> from landlab import RasterModelGrid
    >>> grid = RasterModelGrid((3, 3))
    >>> soil_depth_field(grid) is None
    True
    >>> _ = grid.add_ones("soil__thickness", at="node")
    >>> soil_depth_field(grid)
    'soil__thickness'
    """
    for name in SOIL_DEPTH_FIELDS:
        if name in grid.at_node:
            return name
    return None


def landslide_source(grid, threshold=0.5, soil_depth=None,
                     probability="landslide__probability_of_failure"):
    """Source mask and thickness from LandslideProbability's probability of failure.

    A core node is a source node where its probability of failure is at least ``threshold``
    and it has soil; the released thickness there is the whole soil column (the failure
    surface of the infinite-slope model of LandslideProbability is the base of the soil).

    Parameters
    ----------
    grid : RasterModelGrid
        Grid holding the probability and soil depth node fields.
    threshold : float, optional
        Probability of failure, in (0, 1], from which a node fails.
    soil_depth : str, optional
        Name of the soil depth field; default ``soil__depth``, or ``soil__thickness`` (the
        name LandslideProbability reads) where only that exists.
    probability : str, optional
        Name of the probability of failure field.

    Returns
    -------
    mask : ndarray of bool
        Source nodes, for ``SPHRunout(source_mask=...)``.
    thickness : ndarray of float
        Released vertical thickness (m), zero off the source, for
        ``SPHRunout(source_thickness=...)``.

    Examples
    --------
    >>> import numpy as np
    >>> from landlab import RasterModelGrid
    >>> grid = RasterModelGrid((3, 4))
    >>> _ = grid.add_field("landslide__probability_of_failure",
    ...                    np.array([0, 0, 0, 0, 0, 0.8, 0.2, 0, 0, 0, 0, 0.0]), at="node")
    >>> _ = grid.add_full("soil__thickness", 1.5, at="node")
    >>> mask, thickness = landslide_source(grid, threshold=0.5)
    >>> np.flatnonzero(mask), float(thickness.sum())
    (array([5]), 1.5)
    """
    threshold = float(threshold)
    if not (0.0 < threshold <= 1.0):
        raise ValueError(f"threshold must be in (0, 1], got {threshold!r}")
    if probability not in grid.at_node:
        raise ValueError(f"probability: no node field named {probability!r}")
    soil_depth = soil_depth_field(grid) if soil_depth is None else soil_depth
    if soil_depth is None or soil_depth not in grid.at_node:
        raise ValueError(
            f"soil_depth: no node field named {soil_depth or ' or '.join(SOIL_DEPTH_FIELDS)!r}"
        )
    p_fail = np.asarray(grid.at_node[probability], dtype=float)
    depth = np.asarray(grid.at_node[soil_depth], dtype=float)
    core = np.zeros(grid.number_of_nodes, dtype=bool)
    core[grid.core_nodes] = True
    with np.errstate(invalid="ignore"):
        mask = core & (p_fail >= threshold) & (depth > 0.0) & np.isfinite(depth)
    return mask, np.where(mask, depth, 0.0)


def saturation_from_relative_wetness(wetness):
    """hw_rel = h_w / h from a relative wetness (h_w over the soil thickness), clipped to [0, 1].

    Examples
    --------
    >>> import numpy as np
    >>> saturation_from_relative_wetness(np.array([-0.1, 0.4, 1.3]))
    array([0. , 0.4, 1. ])
    """
    return np.clip(np.asarray(wetness, dtype=float), 0.0, 1.0)


def saturation_from_water_table(water_table, aquifer_base, surface):
    """hw_rel = (water table - base) / (surface - base), clipped to [0, 1].

    The saturated fraction of the soil column between the aquifer base and the land
    surface; 0 where the column has no thickness.

    Examples
    --------
    >>> import numpy as np
    >>> saturation_from_water_table(np.array([9.0, 12.0, 5.0]), np.array([8.0, 8.0, 8.0]),
    ...                             np.array([10.0, 10.0, 8.0]))
    array([0.5, 1. , 0. ])
    """
    water_table = np.asarray(water_table, dtype=float)
    base = np.asarray(aquifer_base, dtype=float)
    column = np.asarray(surface, dtype=float) - base
    fraction = np.divide(water_table - base, column, out=np.zeros_like(column),
                         where=column > 0.0)
    return np.clip(fraction, 0.0, 1.0)


def terrain_change(source_thickness, erosion_depth, deposit_thickness):
    """Change of the land surface over an event, dz = deposit - source - erosion (m).

    The source leaves its nodes, the entrained bed leaves the path and the deposit is laid
    on top; summed times the cell area it is minus the volume that left the grid.

    Examples
    --------
    >>> import numpy as np
    >>> terrain_change(np.array([2.0, 0.0]), np.array([0.0, 0.5]), np.array([0.0, 1.5]))
    array([-2.,  1.])
    """
    return (np.asarray(deposit_thickness, dtype=float) - np.asarray(source_thickness, dtype=float)
            - np.asarray(erosion_depth, dtype=float))


def apply_terrain_change(grid, change, soil_depth=None):
    """Add ``change`` to ``topographic__elevation`` (and to the soil depth field) in place.

    The bedrock is left alone, so ``bedrock__elevation + soil depth ==
    topographic__elevation`` keeps holding where those fields exist. Only nodes with a
    non-zero change are written (NODATA and NaN elsewhere stay as they are).

    Parameters
    ----------
    grid : ModelGrid
    change : ndarray
        dz per node (m), finite.
    soil_depth : str, optional
        Name of the soil depth field to update as well (none if ``None``).
    """
    changed = np.flatnonzero(change != 0.0)
    grid.at_node["topographic__elevation"][changed] += change[changed]
    if soil_depth is not None:
        grid.at_node[soil_depth][changed] += change[changed]
