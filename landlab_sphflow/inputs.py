"""Reading and checking the component's inputs from the grid and its keywords.

Each function raises a ``ValueError`` that names the keyword or field and what was expected,
before anything is written to the grid.
"""
import numbers
import os

import numpy as np
from landlab.grid.nodestatus import NodeStatus

from .coupling import (
    SOIL_DEPTH_FIELDS,
    saturation_from_relative_wetness,
    saturation_from_water_table,
    soil_depth_field,
)
from .particles import GHOST_FACTOR, N_CELL_ROWS, N_FIELDS
from .rheology import Frictional
from .seeding import lattice_size, seed_lattice
from .sph.kernels import SMOOTHING_RATIO, smoothing_ratio
from .terrain import ACTIVE, OPEN, WALL

NODATA = -9999.0
RELATIVE_WETNESS = "soil__mean_relative_wetness"
WATER_TABLE = "water_table__elevation"
MAX_SPACING_RATIO = 2.0
"""particle_spacing may be at most this many node spacings. Beyond one node spacing the
lattice holds one particle per cell whatever the spacing, so a wider one only widens every
kernel (1.3 particle spacings) over more cells and smears the source's depth: at twice the
node spacing a support spans over five cells."""
PAIR_LIST_BYTES = 256
"""Memory of a particle's index rows and pair lists at the default spacing, about (with its
fields and its row of the cell-ordered copy, 480 bytes measured with ~20 neighbours)."""
BYTES_PER_PARTICLE = (N_FIELDS + N_CELL_ROWS) * 8 + PAIR_LIST_BYTES
"""Resident memory of one particle while a run steps at the default spacing, about: its
fields and its row of the cell-ordered copy (doubles), index rows and pair lists."""


def bytes_per_particle(spacing, cell):
    """:data:`BYTES_PER_PARTICLE` with the pair lists grown with the neighbour count, which
    spacings below the default raise (:func:`~landlab_sphflow.sph.kernels.smoothing_ratio`)."""
    neighbours = (smoothing_ratio(spacing, cell) / SMOOTHING_RATIO) ** 2
    return BYTES_PER_PARTICLE + int(PAIR_LIST_BYTES * (neighbours - 1.0))


MAX_PARTICLES = (2**31 - 1) // GHOST_FACTOR
"""The engine's int32 indices address the particles and their ghosts (four columns each)."""


def read_source_mask(grid, source_mask):
    n = grid.number_of_nodes
    if source_mask is None:
        return np.zeros(n, dtype=bool)
    if isinstance(source_mask, str):
        if source_mask not in grid.at_node:
            raise ValueError(f"source_mask: no node field named {source_mask!r}")
        source_mask = grid.at_node[source_mask]
    mask = np.asarray(source_mask)
    if mask.shape != (n,):
        raise ValueError(
            f"source_mask must have one value per node, shape ({n},); got shape {mask.shape}"
        )
    if mask.dtype == bool:
        return mask.copy()
    if np.issubdtype(mask.dtype, np.integer) and np.isin(mask, (0, 1)).all():
        return mask.astype(bool)
    raise ValueError(
        f"source_mask must be boolean (or integers 0/1), got dtype {mask.dtype}"
    )

def read_source_thickness(grid, source_thickness, mask):
    n = grid.number_of_nodes
    if source_thickness is None:
        return np.zeros(n)
    if isinstance(source_thickness, str):
        if source_thickness not in grid.at_node:
            raise ValueError(f"source_thickness: no node field named {source_thickness!r}")
        source_thickness = grid.at_node[source_thickness]
    if isinstance(source_thickness, numbers.Real):
        thickness = np.full(n, float(source_thickness))
    else:
        thickness = np.asarray(source_thickness, dtype=float)
        if thickness.shape != (n,):
            raise ValueError(
                "source_thickness must be a scalar or one value per node, shape "
                f"({n},); got shape {thickness.shape}"
            )
    bad = mask & ~(np.isfinite(thickness) & (thickness >= 0.0))
    if bad.any():
        raise ValueError(
            f"source_thickness must be finite and >= 0 on the source; it is not at "
            f"{bad.sum()} node(s) (first: node {np.flatnonzero(bad)[0]}, value "
            f"{thickness[np.flatnonzero(bad)[0]]})"
        )
    return np.where(mask, thickness, 0.0)

def read_soil_field(grid, erodible_depth, required):
    """Name of the soil depth field (the erodible depth); None where there is none."""
    if erodible_depth is None:
        name = soil_depth_field(grid)
        if name is None and required:
            raise ValueError(
                "erodible_depth: entrainment needs the soil depth over bedrock, but the "
                f"grid has no node field {' or '.join(SOIL_DEPTH_FIELDS)}; add one or "
                "name the field with erodible_depth"
            )
        return name
    if not isinstance(erodible_depth, str):
        raise ValueError(
            f"erodible_depth must be the name of a node field, got {erodible_depth!r}"
        )
    if erodible_depth not in grid.at_node:
        raise ValueError(f"erodible_depth: no node field named {erodible_depth!r}")
    if not np.issubdtype(grid.at_node[erodible_depth].dtype, np.floating):
        raise ValueError(
            f"erodible_depth: field {erodible_depth!r} must hold floats, got dtype "
            f"{grid.at_node[erodible_depth].dtype}"
        )
    return erodible_depth

def read_erodible_volume(grid, soil_field, coefficient, thickness, kind, update):
    """Bed volume (m**3) entrainment may take at each node; None without entrainment.

    The soil depth must be finite and >= 0 at core nodes, and with ``update`` the
    source no thicker than the soil. Source nodes keep only the soil below the source.
    """
    if soil_field is None or (coefficient == 0.0 and not update):
        return None
    depth = np.asarray(grid.at_node[soil_field], dtype=float)
    bad = (kind == ACTIVE) & ~(np.isfinite(depth) & (depth >= 0.0))
    if bad.any():
        raise ValueError(
            f"erodible_depth: {soil_field} must be finite and >= 0 at core nodes; it is "
            f"not at {bad.sum()} node(s) (first: node {np.flatnonzero(bad)[0]})"
        )
    if update:
        thicker = thickness > depth
        if thicker.any():
            raise ValueError(
                f"source_thickness exceeds {soil_field} at {thicker.sum()} node(s) "
                f"(first: node {np.flatnonzero(thicker)[0]}); update_topography keeps "
                "the bedrock, so a source cannot be thicker than the soil"
            )
    if coefficient == 0.0:
        return None
    erodible = np.where(kind == ACTIVE, np.maximum(depth - thickness, 0.0), 0.0)
    return erodible * (grid.dx * grid.dy)

def read_saturation(grid, saturation, rheology, mask, elevation):
    """Saturated fraction hw_rel per node from ``saturation``; None to keep the scalar."""
    if saturation is None:
        return None
    if not isinstance(rheology, Frictional):
        raise ValueError(
            "saturation sets the pore pressure of a Frictional rheology, got "
            f"{type(rheology).__name__}"
        )
    at = grid.at_node
    if isinstance(saturation, str):
        needed = (WATER_TABLE, "aquifer_base__elevation") if saturation == WATER_TABLE \
            else (saturation,)
        for name in needed:
            if name not in at:
                raise ValueError(f"saturation: no node field named {name!r}")
        if saturation == WATER_TABLE:
            values = saturation_from_water_table(at[WATER_TABLE],
                                                 at["aquifer_base__elevation"], elevation)
        elif saturation == RELATIVE_WETNESS:
            values = saturation_from_relative_wetness(at[RELATIVE_WETNESS])
        else:
            values = np.asarray(at[saturation], dtype=float)
    else:
        values = np.asarray(saturation, dtype=float)
        n = grid.number_of_nodes
        if values.shape != (n,):
            raise ValueError(
                f"saturation must have one value per node, shape ({n},); got shape "
                f"{values.shape}"
            )
    bad = mask & ~(np.isfinite(values) & (values >= 0.0) & (values <= 1.0))
    if bad.any():
        raise ValueError(
            f"saturation must be finite and in [0, 1] on the source; it is not at "
            f"{bad.sum()} node(s) (first: node {np.flatnonzero(bad)[0]})"
        )
    return values


def read_particle_spacing(grid, particle_spacing):
    """The lattice spacing (m): half the node spacing by default, at most
    :data:`MAX_SPACING_RATIO` node spacings."""
    cell = min(grid.dx, grid.dy)
    if particle_spacing is None:
        return 0.5 * cell
    spacing = positive("particle_spacing", particle_spacing)
    if spacing > MAX_SPACING_RATIO * cell:
        raise ValueError(
            f"particle_spacing ({spacing:g} m) must be at most {MAX_SPACING_RATIO:g} node "
            f"spacings ({MAX_SPACING_RATIO * cell:g} m): a coarser lattice still holds one "
            "particle per cell, and its wider kernels would smear the source over cells it "
            f"does not cover (default: half the node spacing, {0.5 * cell:g} m)"
        )
    return spacing


def check_particle_count(count, spacing, cell):
    """Refuse a lattice of ``count`` particles that the memory or the engine cannot hold,
    before anything is allocated."""
    each = bytes_per_particle(spacing, cell)
    needed = count * each
    available = available_memory()
    advice = (f"use a coarser particle_spacing (default: half the node spacing, "
              f"{0.5 * cell:g} m)")
    if count > MAX_PARTICLES:
        raise ValueError(
            f"particle_spacing = {spacing:g} m would seed {count:.3g} particles, more than "
            f"the {MAX_PARTICLES:.3g} the engine can index; {advice}"
        )
    if available is not None and needed > available:
        raise ValueError(
            f"particle_spacing = {spacing:g} m would seed {count:.3g} particles, about "
            f"{needed / 1e9:.3g} GB at {each} bytes each, more than the "
            f"{available / 1e9:.3g} GB of memory available; {advice}"
        )


def available_memory():
    """Bytes of memory available now (Linux: MemAvailable), else the physical memory, else
    None where neither is known."""
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None


def positive(name, value, allow_zero=False):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(value) or value < 0.0 or (value == 0.0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {bound}, got {value!r}")
    return value


def node_kinds(grid):
    """ACTIVE for core nodes, WALL for closed nodes, OPEN for the other boundary nodes."""
    status = grid.status_at_node
    kind = np.full(grid.number_of_nodes, OPEN, dtype=np.int8)
    kind[status == NodeStatus.CORE] = ACTIVE
    kind[status == NodeStatus.CLOSED] = WALL
    return kind


def check_switch(name, value):
    """A keyword that must be True or False, as a bool."""
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def check_output_interval(value):
    """``output_interval``: None, or a positive number of seconds (as a float)."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"output_interval must be a number of seconds or None, "
                         f"got {value!r}")
    return positive("output_interval", value)


def check_run_keywords(grid, source_mask, source_thickness, density, fluid_density,
                       particle_spacing, max_duration, depth_threshold, rest_speed,
                       stop_kinetic_fraction, max_particle_growth, merge_area):
    """Check a source and the scalar keywords of :class:`~landlab_sphflow.SPHRunout` as
    the component does, with its messages, and build nothing (no terrain, no particles,
    no engine call).

    Returns
    -------
    dict
        The checked scalar keywords, by name (``particle_spacing`` resolved).

    Examples
    --------
    >>> from landlab import RasterModelGrid
    >>> grid = RasterModelGrid((4, 5), xy_spacing=2.0)
    >>> _ = grid.add_zeros("topographic__elevation", at="node")
    >>> keywords = dict(density=2000.0, fluid_density=1000.0, particle_spacing=None,
    ...                 max_duration=600.0, depth_threshold=0.05, rest_speed=1e-3,
    ...                 stop_kinetic_fraction=0.01, max_particle_growth=1.0,
    ...                 merge_area=0.4)
    >>> check_run_keywords(grid, grid.core_nodes[:2], 1.0, **keywords)
    Traceback (most recent call last):
    ...
    ValueError: source_mask must have one value per node, shape (20,); got shape (2,)
    >>> mask = np.isin(np.arange(20), grid.core_nodes)
    >>> check_run_keywords(grid, mask, 1.0, **keywords)["particle_spacing"]
    1.0
    """
    checked = check_scalar_keywords(grid, density, fluid_density, particle_spacing,
                                    max_duration, depth_threshold, rest_speed,
                                    stop_kinetic_fraction, max_particle_growth, merge_area)
    _, _, mask, thickness = check_source(grid, source_mask, source_thickness)
    check_lattice(grid, mask, thickness, checked["particle_spacing"])
    return checked


def check_lattice(grid, mask, thickness, spacing):
    """Refuse a seeding lattice over the source the memory cannot hold; returns the source
    nodes."""
    nodes = np.flatnonzero(mask)
    check_particle_count(lattice_size(nodes, thickness[nodes], grid.dx, grid.dy,
                                      grid.shape[1], spacing), spacing, min(grid.dx, grid.dy))
    return nodes


def seed_source(grid, mask, thickness, spacing):
    """The source's particles on the seeding lattice (checked first, see
    :func:`check_lattice`): ``(x, y, volume, seeded_at)``, ``seeded_at`` each one's node."""
    nodes = check_lattice(grid, mask, thickness, spacing)
    return seed_lattice(nodes, thickness[nodes], float(grid.x_of_node[0]),
                        float(grid.y_of_node[0]), grid.dx, grid.dy, grid.shape[0],
                        grid.shape[1], spacing, return_nodes=True)


def check_scalar_keywords(grid, density, fluid_density, particle_spacing, max_duration,
                          depth_threshold, rest_speed, stop_kinetic_fraction,
                          max_particle_growth, merge_area):
    """The scalar keywords of :class:`~landlab_sphflow.SPHRunout`, checked; returns them
    as floats by name (``particle_spacing`` resolved against the grid)."""
    density = positive("density", density)
    fluid_density = positive("fluid_density", fluid_density, allow_zero=True)
    if fluid_density > density:
        raise ValueError(
            f"fluid_density ({fluid_density}) must not exceed density ({density})"
        )
    checked = {
        "density": density,
        "fluid_density": fluid_density,
        "particle_spacing": read_particle_spacing(grid, particle_spacing),
        "max_duration": positive("max_duration", max_duration),
        "depth_threshold": positive("depth_threshold", depth_threshold),
        "rest_speed": positive("rest_speed", rest_speed, allow_zero=True),
        "stop_kinetic_fraction": (None if stop_kinetic_fraction is None else
                                  positive("stop_kinetic_fraction", stop_kinetic_fraction,
                                           allow_zero=True)),
        "max_particle_growth": positive("max_particle_growth", max_particle_growth),
        "merge_area": positive("merge_area", merge_area, allow_zero=True),
    }
    if checked["stop_kinetic_fraction"] is not None and checked["stop_kinetic_fraction"] >= 1.0:
        raise ValueError(
            f"stop_kinetic_fraction must be < 1, got {stop_kinetic_fraction!r}"
        )
    if checked["max_particle_growth"] < 1.0:
        raise ValueError(
            f"max_particle_growth must be >= 1 (1: no splitting), got "
            f"{max_particle_growth!r}"
        )
    if checked["merge_area"] >= 1.0:  # a merge would make a column that splits again
        raise ValueError(
            f"merge_area must be in [0, 1) seeding cells (0: no merging), got {merge_area!r}"
        )
    return checked


def check_source(grid, source_mask, source_thickness):
    """The terrain and the source, checked: returns ``(kind, elevation, mask,
    thickness)``, the node kinds, the elevation, the source mask and its thickness (flat)."""
    kind = node_kinds(grid)
    elevation = np.asarray(grid.at_node["topographic__elevation"], dtype=float)
    bad = (kind != WALL) & ~(np.isfinite(elevation) & (elevation != NODATA))
    if bad.any():
        raise ValueError(
            f"topographic__elevation is NaN or NODATA ({NODATA:g}) at {bad.sum()} "
            f"node(s) that are not closed (first: node {np.flatnonzero(bad)[0]}); "
            "close them, e.g. with grid.set_nodata_nodes_to_closed"
        )
    mask = read_source_mask(grid, source_mask)
    if mask.any() and source_thickness is None:
        raise ValueError("source_thickness is required when a source_mask is given")
    thickness = read_source_thickness(grid, source_thickness, mask)
    off_domain = mask & (kind != ACTIVE)
    if off_domain.any():
        raise ValueError(
            f"source_mask selects {off_domain.sum()} node(s) that are not core nodes "
            f"(first: node {np.flatnonzero(off_domain)[0]})"
        )
    return kind, elevation, mask, thickness
