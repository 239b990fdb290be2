"""Particles to nodes: volume-conserving depth and speed, and the hazard accumulators.

Each particle spreads its volume over nodes with weights renormalised over the nodes that
are not walls, so the mapped depth times the cell area sums exactly to the particles'
volume. The footprint follows the area a particle covers, sqrt(V/h) (its spacing): a
particle no wider than a cell goes to the nine nodes around its own (quadratic B-spline
weights); a wider one, in a thin sheet whose particles lie further apart than the nodes,
to the nodes within its kernel (up to four cells), so the field stays continuous (the two
spread alike where they meet: a standard deviation of 0.5 and 0.53 cells). Speed at a node is the
volume-weighted mean particle speed along the basal surface. Only the window of nodes
around the particles is visited, so the cost follows the flow, not the raster. Both
scatters run in parallel over bands of node rows, each node summing its particles in
index order (the narrow ones here, :func:`spread_narrow`, then the wider ones,
:mod:`.kernel_scatter`), so the result does not depend on the threads.
"""
import math

import numpy as np
from numba import njit, prange

from ..layout import COL_HI, COL_LO, DX, DY, ROW_HI, ROW_LO, X0, Y0
from ..particles import REMOVED, RESTING, VOL, VX, VY, ZX, ZY, H, X, Y
from ..terrain import WALL
from .kernel_scatter import (
    BAND_ROWS,
    MAX_FOOTPRINT,
    interleaved_band,
    list_by_band,
    own_cell_node,
    spread_wide,
)
from .kernels import SUPPORT
from .rates import surface_speed


@njit(cache=True, inline="always")
def covers_one_cell(fields, i, geometry):
    """True if particle i covers no more than one cell (V/h <= cell area)."""
    return fields[VOL, i] <= fields[H, i] * geometry[DX] * geometry[DY]


@njit(cache=True, inline="always")
def quadratic_weights(f):
    """Quadratic B-spline weights of the nodes c - 1, c, c + 1 for a point at fractional
    node coordinate ``f``, c its nearest node: ``(c, (w_-1, w_0, w_+1))``, summing to 1."""
    c = int(math.floor(f + 0.5))
    d = f - c
    return c, (0.5 * (0.5 - d) * (0.5 - d), 0.75 - d * d, 0.5 * (0.5 + d) * (0.5 + d))


@njit(cache=True, inline="always")
def quadratic_node(fields, i, kind, geometry):
    """Particle i's nearest node ``(row, col)`` and the quadratic B-spline weights of the
    rows and columns around it (:func:`quadratic_weights`). A live particle lies in the
    cell of an active node, never on the grid's perimeter, so the nine nodes exist; the
    clamp only keeps memory safe."""
    n_rows, n_cols = kind.shape
    col, wx = quadratic_weights((fields[X, i] - geometry[X0]) / geometry[DX])
    row, wy = quadratic_weights((fields[Y, i] - geometry[Y0]) / geometry[DY])
    return min(max(row, 1), n_rows - 2), min(max(col, 1), n_cols - 2), wy, wx


@njit(cache=True, inline="always")
def spread_quadratic(fields, i, terrain, rows, volume, momentum):
    """Add particle i's volume (and volume x its speed along the surface) to those of the
    nine nodes around its own that lie in rows ``rows`` = ``(first, last)``.

    Weights are the products of quadratic B-splines in x and y (a continuous first
    derivative, so a flow whose particles lie on a lattice that does not fit the nodes'
    maps smooth: the bilinear weights' kink left a ripple of several per cent),
    renormalised over the nodes that are not walls (over all nine, whichever rows are
    added; the node kinds are read only if a wall lies within one node of the particle's,
    by ``terrain.wall_distance``). Should all nine be walls, the nearest node takes it
    all.
    """
    kind, geometry = terrain.kind, terrain.geometry
    n_cols = kind.shape[1]
    row, col, wy, wx = quadratic_node(fields, i, kind, geometry)
    clear = terrain.wall_distance[row, col] >= 2  # no wall among the nine nodes
    value = surface_speed(fields[VX, i], fields[VY, i], fields[ZX, i], fields[ZY, i])
    total = 0.0
    for a in range(3):
        for b in range(3):
            total += (wy[a] * wx[b] if clear or kind[row - 1 + a, col - 1 + b] != WALL
                      else 0.0)
    if total <= 0.0:
        if rows[0] <= row <= rows[1]:
            own_cell_node(fields, i, kind, geometry, value, volume, momentum)
        return
    scale = fields[VOL, i] / total
    for a in range(max(rows[0] - row + 1, 0), min(rows[1] - row + 1, 2) + 1):
        node = (row - 1 + a) * n_cols + col - 1
        for b in range(3):
            share = (scale * wy[a] * wx[b] if clear or kind[row - 1 + a, col - 1 + b] != WALL
                     else 0.0)
            volume[node + b] += share
            momentum[node + b] += share * value


@njit(cache=True)
def spread_narrow_band(fields, narrow, terrain, band, band_start, entries, volume, momentum):
    """Add the particles listed for band ``band`` to its rows, in list order."""
    rows = (band * BAND_ROWS, band * BAND_ROWS + BAND_ROWS - 1)
    for e in range(band_start[band], band_start[band + 1]):
        spread_quadratic(fields, narrow[entries[e]], terrain, rows, volume, momentum)


@njit(cache=True)
def narrow_bands(fields, narrow, kind, geometry):
    """``[first, last]`` band (of ``kernel_scatter.BAND_ROWS`` rows of nodes) each particle
    of ``narrow`` adds to, as the two rows of an array."""
    bands = np.empty((2, len(narrow)), dtype=np.int64)
    for k in range(len(narrow)):
        row = quadratic_node(fields, narrow[k], kind, geometry)[0]
        bands[0, k] = (row - 1) // BAND_ROWS
        bands[1, k] = (row + 1) // BAND_ROWS
    return bands


@njit(cache=True, parallel=True)
def spread_narrow(fields, narrow, terrain, volume, momentum):
    """Add the particles ``narrow`` (indices, ascending) to the nine nodes around their own
    (:func:`spread_quadratic`), in parallel and with the sums of a serial scatter: the
    rows of nodes are cut into bands of ``kernel_scatter.BAND_ROWS``, each band lists the
    particles that reach it in index order and one thread adds them to its rows."""
    kind = terrain.kind
    n_bands = (kind.shape[0] + BAND_ROWS - 1) // BAND_ROWS
    band_start, entries = list_by_band(narrow_bands(fields, narrow, kind, terrain.geometry),
                                       n_bands)
    for p in prange(n_bands):
        spread_narrow_band(fields, narrow, terrain, interleaved_band(p, n_bands), band_start,
                           entries, volume, momentum)


@njit(cache=True)
def map_volume(fields, status, n, terrain, volume, momentum):
    """Add the volume and volume x speed of the particles not removed to node arrays (flat,
    length n_nodes) of ``terrain`` (:class:`~landlab_sphflow.layout.TerrainArrays`).

    A particle no wider than a cell goes to the nine nodes around its own
    (:func:`spread_narrow`); a wider one, in a thin sheet, to the nodes within its kernel
    footprint (:func:`spread_wide`, after all the narrow ones: each node sums the narrow
    ones in index order, then the wide ones). Returns the window ``(row_lo, row_hi,
    col_lo, col_hi)`` of nodes that can have been reached (empty, lo > hi, without
    particles).
    """
    kind, geometry = terrain.kind, terrain.geometry
    n_rows, n_cols = kind.shape
    x_lo = np.inf
    x_hi = -np.inf
    y_lo = np.inf
    y_hi = -np.inf
    narrow = np.empty(n, dtype=np.int64)
    wide = np.empty(n, dtype=np.int64)
    n_narrow = 0
    n_wide = 0
    for i in range(n):
        if status[i] == REMOVED:
            continue
        x_lo = min(x_lo, fields[X, i])
        x_hi = max(x_hi, fields[X, i])
        y_lo = min(y_lo, fields[Y, i])
        y_hi = max(y_hi, fields[Y, i])
        if covers_one_cell(fields, i, geometry):
            narrow[n_narrow] = i
            n_narrow += 1
        else:
            wide[n_wide] = i
            n_wide += 1
    if n_narrow > 0:
        spread_narrow(fields, narrow[:n_narrow], terrain, volume, momentum)
    if n_wide > 0:
        spread_wide(fields, wide[:n_wide], kind, geometry, volume, momentum)
    if x_lo > x_hi:
        return 0, -1, 0, -1
    margin = int(math.ceil(SUPPORT * MAX_FOOTPRINT)) + 1
    col_lo = max(int(math.floor((x_lo - geometry[X0]) / geometry[DX])) - margin, 0)
    col_hi = min(int(math.floor((x_hi - geometry[X0]) / geometry[DX])) + margin, n_cols - 1)
    row_lo = max(int(math.floor((y_lo - geometry[Y0]) / geometry[DY])) - margin, 0)
    row_hi = min(int(math.floor((y_hi - geometry[Y0]) / geometry[DY])) + margin, n_rows - 1)
    return row_lo, row_hi, col_lo, col_hi


@njit(cache=True)
def observe(fields, status, n, terrain, t, threshold, accumulators):
    """Update peak depth, peak speed, peak momentum flux and arrival time at the flow's nodes.

    A node is reached when its depth exceeds ``threshold``; peak speed and momentum flux
    h v**2 are recorded only while it is (``terrain``, ``accumulators``: see
    :mod:`~landlab_sphflow.layout`; their scratch volume and momentum are zero on entry and
    left zero on exit). Only the window of nodes around the particles is visited, so the
    work follows the flow, not the raster; ``accumulators.touched`` grows to cover every
    window visited.
    """
    kind, geometry = terrain.kind, terrain.geometry
    row_lo, row_hi, col_lo, col_hi = map_volume(fields, status, n, terrain,
                                                accumulators.volume, accumulators.momentum)
    grow_window(accumulators.touched, row_lo, row_hi, col_lo, col_hi)
    record_peaks(kind.shape[1], geometry[DX] * geometry[DY], row_lo, row_hi, col_lo, col_hi,
                 t, threshold, accumulators)


@njit(cache=True, parallel=True)
def record_peaks(n_cols, area, row_lo, row_hi, col_lo, col_hi, t, threshold, accumulators):
    """The peaks and arrival times of the nodes in the window from the mapped volume and
    momentum, which are then zeroed (rows in parallel: each node is its own)."""
    volume, momentum = accumulators.volume, accumulators.momentum
    peak_depth, peak_speed = accumulators.peak_depth, accumulators.peak_speed
    peak_flux, arrival = accumulators.peak_flux, accumulators.arrival
    for row in prange(row_lo, row_hi + 1):
        for node in range(row * n_cols + col_lo, row * n_cols + col_hi + 1):
            if volume[node] == 0.0:
                continue
            depth = volume[node] / area
            speed = momentum[node] / volume[node]
            peak_depth[node] = max(peak_depth[node], depth)
            if depth > threshold:
                peak_speed[node] = max(peak_speed[node], speed)
                peak_flux[node] = max(peak_flux[node], depth * speed * speed)
                if math.isnan(arrival[node]):
                    arrival[node] = t
            volume[node] = 0.0
            momentum[node] = 0.0


@njit(cache=True)
def grow_window(window, row_lo, row_hi, col_lo, col_hi):
    """Grow ``window`` (``[row_lo, row_hi, col_lo, col_hi]``, empty if lo > hi) to cover
    the given one (ignored if empty)."""
    if row_lo > row_hi or col_lo > col_hi:
        return
    if window[ROW_LO] > window[ROW_HI]:
        window[ROW_LO], window[ROW_HI], window[COL_LO], window[COL_HI] = (row_lo, row_hi,
                                                                          col_lo, col_hi)
        return
    window[ROW_LO] = min(window[ROW_LO], row_lo)
    window[ROW_HI] = max(window[ROW_HI], row_hi)
    window[COL_LO] = min(window[COL_LO], col_lo)
    window[COL_HI] = max(window[COL_HI], col_hi)


def window_depth_and_speed(fields, status, n, terrain, accumulators, resting_only=False,
                           whole=False):
    """Mapped flow depth (m) and speed (m/s) over the window of nodes reached, as 2D arrays.

    ``accumulators.touched``, the window reached, is grown first to cover the nodes the
    particles reach now; ``whole`` maps over the whole grid instead (its scratch volume
    and momentum are zero on entry and left zero). ``resting_only`` maps the resting
    particles alone (the others are marked removed in a copy of ``status``: one compiled
    mapping serves both). Returns ``(rows, cols, depth, speed)`` with ``rows`` and
    ``cols`` the window's slices.
    """
    kind, geometry, reached = terrain.kind, terrain.geometry, accumulators.touched
    volume, momentum = accumulators.volume, accumulators.momentum
    if resting_only:
        resting = status[:n] == RESTING
        status = np.full(n, REMOVED, dtype=status.dtype)
        status[resting] = RESTING
    grow_window(reached, *map_volume(fields, status, n, terrain, volume, momentum))
    rows = slice(None) if whole else slice(int(reached[ROW_LO]), int(reached[ROW_HI]) + 1)
    cols = slice(None) if whole else slice(int(reached[COL_LO]), int(reached[COL_HI]) + 1)
    v = volume.reshape(kind.shape)[rows, cols]
    m = momentum.reshape(kind.shape)[rows, cols]
    depth = v / (geometry[DX] * geometry[DY])
    speed = np.divide(m, v, out=np.zeros_like(v), where=v > 0.0)
    v[:] = 0.0
    m[:] = 0.0
    return rows, cols, depth, speed
