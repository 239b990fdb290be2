"""Synthetic terrains and sources shared by the demo, tests, benchmarks and tutorials.

Every builder returns ``(grid, source_mask, source_thickness)``: a
:class:`~landlab.RasterModelGrid` with ``topographic__elevation`` at nodes, a boolean node
array of the released nodes and a node array of their vertical thickness (m, zero off the
source). All lengths are in metres and independent of the node spacing, so a coarser grid
gives the same landscape and the same source volume.
"""
import math

import numpy as np
from landlab import RasterModelGrid

# Geometry of the synthetic Tuostolo basin (m); x runs downslope, y across.
TUOSTOLO_LENGTH = 2000.0
TUOSTOLO_WIDTH = 700.0
TUOSTOLO_VOLUME = 1.0e5
"""Total source volume (m**3), as in the May 1998 event (Pastor et al. 2009, section 6.1)."""
_HILL_SLOPE = math.tan(math.radians(35.0))
_FAN_SLOPE = math.tan(math.radians(3.0))
_TOE_X = 500.0  # centre of the concave break of slope at the toe of the hillslope
_TOE_WIDTH = 70.0  # half-width (tanh scale) of that break
_GULLY_DEPTH = 25.0
_GULLY_HALF_WIDTH = 45.0  # Gaussian e-folding half-width of the gully cross-section
_BRANCH_OFFSET = 110.0  # distance of the two upper gullies from the axis
_BRANCH_SPLIT_X = 150.0  # the upper gullies start converging here ...
_JOIN_X = 450.0  # ... and join into the main gully here
_GULLY_FADE_X = 480.0  # the main gully fades out through the toe, around here ...
_GULLY_FADE_WIDTH = 60.0  # ... over this tanh scale, so its floor keeps falling
_BASIN_CURVATURE = 6.0e-4  # across-slope concavity of the hillslope (1/m)
_FAN_CURVATURE = 4.0e-5  # across-slope convexity of the fan (1/m)
_BASE_ELEVATION = 20.0
# (x centre, y offset from the axis, semi-axis along x, semi-axis along y, share of volume)
_SOURCES = (
    (135.0, +_BRANCH_OFFSET, 120.0, 55.0, 0.55),
    (155.0, -_BRANCH_OFFSET, 105.0, 50.0, 0.45),
)


def _log_cosh(u):
    u = np.abs(u)
    return u + np.log1p(np.exp(-2.0 * u)) - math.log(2.0)


def _hill_weight(x):
    """1 on the hillslope, 0 on the fan, a smooth tanh step across the toe."""
    return 0.5 * (1.0 - np.tanh((x - _TOE_X) / _TOE_WIDTH))


def _long_profile(x):
    """Elevation drop from the crest along the axis: slope 35 degrees easing to 3 degrees.

    The slope is tan(theta) = fan + (hill - fan) w(x), w the tanh step of
    :func:`_hill_weight`; its integral is closed-form.
    """
    u = (x - _TOE_X) / _TOE_WIDTH
    u0 = (0.0 - _TOE_X) / _TOE_WIDTH
    hill_part = 0.5 * ((x - 0.0) - _TOE_WIDTH * (_log_cosh(u) - _log_cosh(u0)))
    return _FAN_SLOPE * x + (_HILL_SLOPE - _FAN_SLOPE) * hill_part


def _branch_offset(x):
    """Distance of the upper gullies from the axis: constant, then a cosine to zero."""
    s = np.clip((x - _BRANCH_SPLIT_X) / (_JOIN_X - _BRANCH_SPLIT_X), 0.0, 1.0)
    return _BRANCH_OFFSET * 0.5 * (1.0 + np.cos(math.pi * s))


def _gully_depth(x):
    """Full depth on the hillslope, fading out through the toe (a tanh step).

    The fade is gentle enough that the gully floor keeps falling onto the fan (no lip).
    """
    return _GULLY_DEPTH * 0.5 * (1.0 - np.tanh((x - _GULLY_FADE_X) / _GULLY_FADE_WIDTH))


def tuostolo_elevation(x, y):
    """Elevation (m) of the synthetic Tuostolo basin at horizontal positions ``(x, y)``.

    ``x`` is the distance downslope from the crest, ``y`` the distance across from the
    basin's axis (the main gully), before the shift that puts the lowest node at 20 m.
    See :func:`tuostolo_basin`.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    z = -_long_profile(x)
    hill = _hill_weight(x)
    z = z + _BASIN_CURVATURE * y * y * hill - _FAN_CURVATURE * y * y * (1.0 - hill)
    offset = _branch_offset(x)
    w2 = _GULLY_HALF_WIDTH * _GULLY_HALF_WIDTH
    shape = np.maximum(np.exp(-((y - offset) ** 2) / w2), np.exp(-((y + offset) ** 2) / w2))
    z = z - _gully_depth(x) * shape
    return z


def tuostolo_basin(spacing=5.0):
    """A synthetic basin after the Tuostolo case of Pastor et al. (2009), section 6.

    x runs downslope from the crest (x = 0), y across; the basin's axis is y = 350 m. A
    35 degree hillslope, concave across like an amphitheatre (its sides rise about 70 m
    above the axis), carries two upper gullies (25 m deep, Gaussian cross-section of
    45 m half-width) 110 m either side of the axis; they converge from x = 150 m and join
    at x = 450 m into one main gully. The slope eases through a concave toe around
    x = 500 m onto a 3 degree fan, slightly convex across, where the main gully fades out
    (its floor keeps falling, there is no lip) and the flow is free to spread. The relief
    is about 500 m; the fan runs 1.5 km to the grid's lower edge.

    Two source areas, one in each upper gully (elliptical patches of 240 m x 110 m and
    210 m x 100 m, domed, up to about 4 m and on average 2.7 m thick, 55 % and 45 % of the
    volume), hold 1e5 m**3 in all, the volume of the May 1998 event. With a particle
    spacing of 2.5 m (the paper's) they give 5880 particles (the paper: 7534). The grid is
    2000 m x 700 m (56 541 nodes at 5 m); its perimeter nodes keep the default status, open
    boundaries, and the fan is long enough for a liquefied flow (Table I, Case 9) to stop
    on it.

    Parameters
    ----------
    spacing : float, optional
        Node spacing (m); the paper's terrain model is 5 m.

    Returns
    -------
    grid : RasterModelGrid
        With ``topographic__elevation`` at nodes; the basin's axis is ``y = 350`` m.
    source_mask : ndarray of bool
        The source nodes (all core nodes).
    source_thickness : ndarray of float
        Vertical thickness (m) at the source nodes, zero elsewhere; it sums (times the
        cell area) to exactly 1e5 m**3 at any spacing.

    Examples
    --------
    >>> import numpy as np
    >>> from landlab_sphflow.examples import tuostolo_basin
    >>> grid, mask, thickness = tuostolo_basin()
    >>> grid.shape
    (141, 401)
    >>> round(float(thickness[mask].sum() * grid.dx * grid.dy))
    100000
    >>> bool(thickness.max() < 8.0), bool(np.all(thickness[~mask] == 0.0))
    (True, True)
    >>> bool(np.all(grid.status_at_node[mask] == grid.BC_NODE_IS_CORE))
    True
    """
    spacing = float(spacing)
    if not (math.isfinite(spacing) and spacing > 0.0):
        raise ValueError(f"spacing must be finite and > 0, got {spacing!r}")
    n_cols = int(round(TUOSTOLO_LENGTH / spacing)) + 1
    n_rows = int(round(TUOSTOLO_WIDTH / spacing)) + 1
    grid = RasterModelGrid((n_rows, n_cols), xy_spacing=spacing)
    x = grid.x_of_node
    y_axis = 0.5 * (n_rows - 1) * spacing
    y = grid.y_of_node - y_axis
    z = tuostolo_elevation(x, y)
    z = z - z.min() + _BASE_ELEVATION
    grid.add_field("topographic__elevation", z, at="node")

    thickness = np.zeros(grid.number_of_nodes)
    mask = np.zeros(grid.number_of_nodes, dtype=bool)
    cell_area = spacing * spacing
    for x_c, y_c, a, b, share in _SOURCES:
        r2 = ((x - x_c) / a) ** 2 + ((y - y_c) / b) ** 2
        inside = (r2 < 1.0) & (grid.status_at_node == grid.BC_NODE_IS_CORE)
        if not inside.any():  # a grid coarser than the patch: its nearest node
            inside = np.zeros_like(inside)
            inside[np.argmin(r2)] = True
        profile = np.where(inside, 1.0 - r2 * r2, 0.0) + 0.1 * inside  # domed, nonzero rim
        thickness += profile * share * TUOSTOLO_VOLUME / (profile.sum() * cell_area)
        mask |= inside
    return grid, mask, thickness
