"""Particles to nodes: volume-conserving depth and speed, and the hazard accumulators.

Each particle spreads its volume over nodes with weights renormalised over the nodes that
are not walls, so the mapped depth times the cell area sums exactly to the particles'
volume. The footprint follows the area a particle covers, sqrt(V/h) (its spacing): a
particle no wider than a cell goes to the four nodes around it (bilinear weights); a wider
one, in a thin sheet whose particles lie further apart than the nodes, to the nodes within
its kernel (up to four cells), so the field stays continuous. Speed at a node is the
volume-weighted mean particle speed along the basal surface. Only the window of nodes
around the particles is visited, so the cost follows the flow, not the raster.
The kernel scatter runs in bands of node rows, each summing its particles in index order, so
the result does not depend on threads.
"""
import math

import numpy as np
from numba import njit, prange

from ..layout import COL_HI, COL_LO, DX, DY, ROW_HI, ROW_LO, X0, Y0
from ..particles import REMOVED, RESTING, VOL, VX, VY, ZX, ZY, H, X, Y
from ..terrain import WALL
from .boundaries import node_of
from .kernels import SMOOTHING_RATIO, SUPPORT, kernel_constants, kernel_w_from
from .rates import surface_speed

MIN_FOOTPRINT = 0.5
MAX_FOOTPRINT = 4.0
"""Bounds of a particle's mapping smoothing length, in node spacings."""


@njit(cache=True, inline="always")
def footprint(fields, i, geometry):
    """Window of nodes and smoothing length over which particle ``i`` is mapped."""
    cell = min(geometry[DX], geometry[DY])
    ell = SMOOTHING_RATIO * math.sqrt(fields[VOL, i] / fields[H, i])
    ell = min(max(ell, MIN_FOOTPRINT * cell), MAX_FOOTPRINT * cell)
    reach = SUPPORT * ell
    x = fields[X, i]
    y = fields[Y, i]
    col_lo = int(math.ceil((x - reach - geometry[X0]) / geometry[DX]))
    col_hi = int(math.floor((x + reach - geometry[X0]) / geometry[DX]))
    row_lo = int(math.ceil((y - reach - geometry[Y0]) / geometry[DY]))
    row_hi = int(math.floor((y + reach - geometry[Y0]) / geometry[DY]))
    return row_lo, row_hi, col_lo, col_hi, ell


@njit(cache=True, inline="always")
def covers_one_cell(fields, i, geometry):
    """True if particle i covers no more than one cell (V/h <= cell area)."""
    return fields[VOL, i] <= fields[H, i] * geometry[DX] * geometry[DY]


@njit(cache=True, inline="always")
def own_cell_node(fields, i, kind, geometry, value, volume, momentum):
    """Add all of particle i's volume to the node of its own cell (a live particle is in
    an active cell, on the grid)."""
    row, col = node_of(geometry, kind.shape[0], kind.shape[1], fields[X, i], fields[Y, i])
    node = row * kind.shape[1] + col
    volume[node] += fields[VOL, i]
    momentum[node] += fields[VOL, i] * value


@njit(cache=True, inline="always")
def spread_bilinear(fields, i, kind, geometry, value, volume, momentum):
    """Add particle i's volume (and volume x ``value``) to the four nodes around it.

    Bilinear weights, renormalised over the nodes that are not walls. A live particle lies
    in the cell of an active node, which is never on the grid's perimeter (Landlab's
    perimeter nodes are boundary nodes), so the four nodes exist; the clamp only keeps
    memory safe. Should all four be walls, the nearest node takes it all. (Written out
    node by node: a shared per-node helper with bounds tests ran 3x slower.)
    """
    n_rows, n_cols = kind.shape
    fx = (fields[X, i] - geometry[X0]) / geometry[DX]
    fy = (fields[Y, i] - geometry[Y0]) / geometry[DY]
    col = min(max(int(math.floor(fx)), 0), n_cols - 2)
    row = min(max(int(math.floor(fy)), 0), n_rows - 2)
    tx = fx - col
    ty = fy - row
    # the clamp keeps all four nodes on the grid: only walls need a test
    w0 = (1.0 - tx) * (1.0 - ty) if kind[row, col] != WALL else 0.0
    w1 = tx * (1.0 - ty) if kind[row, col + 1] != WALL else 0.0
    w2 = (1.0 - tx) * ty if kind[row + 1, col] != WALL else 0.0
    w3 = tx * ty if kind[row + 1, col + 1] != WALL else 0.0
    total = w0 + w1 + w2 + w3
    if total <= 0.0:
        own_cell_node(fields, i, kind, geometry, value, volume, momentum)
        return
    scale = fields[VOL, i] / total
    node = row * n_cols + col
    volume[node] += scale * w0
    volume[node + 1] += scale * w1
    volume[node + n_cols] += scale * w2
    volume[node + n_cols + 1] += scale * w3
    momentum[node] += scale * w0 * value
    momentum[node + 1] += scale * w1 * value
    momentum[node + n_cols] += scale * w2 * value
    momentum[node + n_cols + 1] += scale * w3 * value


ROW_NODES = 2 * int(math.ceil(SUPPORT * MAX_FOOTPRINT)) + 2
"""More than the most nodes in a row, or rows, of a kernel footprint."""
SLOT = ROW_NODES * ROW_NODES
"""Room for one particle's footprint weights."""


@njit(cache=True, inline="always")
def chord_columns(x, y, row, reach, col_lo, col_hi, geometry, n_cols):
    """Columns of row ``row`` of a footprint ``[col_lo, col_hi]`` that are on the grid and
    can lie within ``reach`` of (x, y), with a node to spare on each side (the nodes left
    out all weigh exactly zero). An empty range has lo > hi."""
    dy = geometry[Y0] + row * geometry[DY] - y
    room = reach * reach - dy * dy
    if room <= 0.0:
        return 0, -1
    half = math.sqrt(room)
    lo = max(int(math.floor((x - half - geometry[X0]) / geometry[DX])), col_lo, 0)
    hi = min(int(math.ceil((x + half - geometry[X0]) / geometry[DX])), col_hi, n_cols - 1)
    return lo, hi


@njit(cache=True, inline="always")
def row_weights(kind, geometry, x, y, row, lo, hi, inv_support, w_norm, out):
    """Kernel weights of the nodes ``lo`` .. ``hi`` (on the grid) of row ``row`` for a
    particle at (x, y) into ``out[0 : hi - lo + 1]``, 0 on walls (a loop without
    branches: SIMD lanes)."""
    dy = geometry[Y0] + row * geometry[DY] - y
    dy2 = dy * dy
    for col in range(lo, hi + 1):
        dx = geometry[X0] + col * geometry[DX] - x
        w = kernel_w_from(math.sqrt(dx * dx + dy2), inv_support, w_norm)
        out[col - lo] = w if kind[row, col] != WALL else 0.0


@njit(cache=True)
def kernel_scale(fields, i, kind, geometry, slot):
    """Particle i's volume over the sum of its kernel weights at the nodes of its
    footprint (0 if no node that is not a wall is in reach). The weights are kept in
    ``slot`` (``ROW_NODES**2``), row r of the footprint (from its first row on the grid)
    from ``r * ROW_NODES`` on, for :func:`spread_kernel_rows`."""
    n_rows, n_cols = kind.shape
    x = fields[X, i]
    y = fields[Y, i]
    row_lo, row_hi, col_lo, col_hi, ell = footprint(fields, i, geometry)
    inv_support, w_norm, _ = kernel_constants(ell)
    reach = SUPPORT * ell
    first = max(row_lo, 0)
    total = 0.0
    for row in range(first, min(row_hi, n_rows - 1) + 1):
        lo, hi = chord_columns(x, y, row, reach, col_lo, col_hi, geometry, n_cols)
        out = slot[(row - first) * ROW_NODES:]
        row_weights(kind, geometry, x, y, row, lo, hi, inv_support, w_norm, out)
        for k in range(hi - lo + 1):  # in order: the sum of a node-by-node loop, bit for bit
            total += out[k]
    return fields[VOL, i] / total if total > 0.0 else 0.0


@njit(cache=True)
def footprint_rows(fields, i, kind, geometry, scale):
    """Rows of nodes particle i adds to: its footprint's, on the grid, or its own cell's
    row if it has no node in reach (``scale`` 0)."""
    if scale == 0.0:
        row, _ = node_of(geometry, kind.shape[0], kind.shape[1], fields[X, i], fields[Y, i])
        return row, row
    row_lo, row_hi, _, _, _ = footprint(fields, i, geometry)
    return max(row_lo, 0), min(row_hi, kind.shape[0] - 1)


@njit(cache=True)
def spread_kernel_rows(fields, i, kind, geometry, scale, first, last, volume, momentum, slot):
    """Add particle i's share (volume x kernel weight x ``scale``, and that x its speed)
    to the nodes of its footprint in rows ``first`` .. ``last`` (on the grid), the weights
    read from ``slot`` (:func:`kernel_scale`); with ``scale`` 0 all its volume to its own
    cell's node if that lies in those rows."""
    speed = surface_speed(fields[VX, i], fields[VY, i], fields[ZX, i], fields[ZY, i])
    n_cols = kind.shape[1]
    if scale == 0.0:
        row, _ = node_of(geometry, kind.shape[0], n_cols, fields[X, i], fields[Y, i])
        if first <= row <= last:
            own_cell_node(fields, i, kind, geometry, speed, volume, momentum)
        return
    x = fields[X, i]
    y = fields[Y, i]
    row_lo, row_hi, col_lo, col_hi, ell = footprint(fields, i, geometry)
    reach = SUPPORT * ell
    top = max(row_lo, 0)
    for row in range(max(row_lo, first), min(row_hi, last, kind.shape[0] - 1) + 1):
        lo, hi = chord_columns(x, y, row, reach, col_lo, col_hi, geometry, n_cols)
        base = row * n_cols + lo
        offset = (row - top) * ROW_NODES
        for k in range(hi - lo + 1):  # a zero share adds nothing, bit for bit
            share = scale * slot[offset + k]
            volume[base + k] += share
            momentum[base + k] += share * speed


BAND_ROWS = 8
"""Rows of nodes per band of the parallel kernel scatter."""
SCALE_CHUNKS = 64
"""Chunks of particles the normalisations are shared out in (one scratch row each)."""


@njit(cache=True)
def scale_chunk(fields, wide, kind, geometry, first, last, scale, bands, weights):
    """For the particles ``wide[first:last]``: ``scale`` (:func:`kernel_scale`, the
    weights of particle k in ``weights[k * SLOT:]``) and the first and last band of rows
    each reaches (``bands[0]``, ``bands[1]``)."""
    for k in range(first, last):
        scale[k] = kernel_scale(fields, wide[k], kind, geometry, weights[k * SLOT:(k + 1) * SLOT])
        lo, hi = footprint_rows(fields, wide[k], kind, geometry, scale[k])
        bands[0, k] = lo // BAND_ROWS
        bands[1, k] = hi // BAND_ROWS


@njit(cache=True)
def list_by_band(bands, n_bands):
    """``(band_start, entries)``: the particles reaching band b are
    ``entries[band_start[b]:band_start[b + 1]]``, in ascending order."""
    m = bands.shape[1]
    band_start = np.zeros(n_bands + 1, dtype=np.int64)
    for k in range(m):
        for b in range(bands[0, k], bands[1, k] + 1):
            band_start[b + 1] += 1
    for b in range(n_bands):
        band_start[b + 1] += band_start[b]
    entries = np.empty(band_start[n_bands], dtype=np.int64)
    fill = band_start[:-1].copy()
    for k in range(m):
        for b in range(bands[0, k], bands[1, k] + 1):
            entries[fill[b]] = k
            fill[b] += 1
    return band_start, entries


@njit(cache=True)
def spread_band(fields, wide, kind, geometry, scale, band, band_start, entries, volume,
                momentum, weights):
    """Add the particles listed for band ``band`` to its rows, in list order."""
    first = band * BAND_ROWS
    for e in range(band_start[band], band_start[band + 1]):
        k = entries[e]
        spread_kernel_rows(fields, wide[k], kind, geometry, scale[k], first,
                           first + BAND_ROWS - 1, volume, momentum,
                           weights[k * SLOT:(k + 1) * SLOT])


@njit(cache=True, parallel=True)
def spread_wide(fields, wide, kind, geometry, volume, momentum):
    """Add the particles ``wide`` (indices, ascending) to the nodes within their kernel
    footprints, in parallel and with the sums of a serial scatter.

    Kernel weights are renormalised over the nodes that are not walls (a particle with
    none in reach gives all to its own cell's node). The normalisations come first, in
    chunks of particles, which keep each particle's weights; then the rows of nodes are
    cut into bands of ``BAND_ROWS``, each band lists the particles that reach it in index
    order and one thread adds them to its rows. Every node thus sums its particles in
    index order whatever the threads. (The loop bodies are calls: numba's parallel loops
    compile slowly in proportion to them.)
    """
    m = len(wide)
    scale = np.empty(m)
    bands = np.empty((2, m), dtype=np.int64)
    weights = np.empty(m * SLOT)  # only the part each footprint needs is ever touched
    per_chunk = (m + SCALE_CHUNKS - 1) // SCALE_CHUNKS
    for chunk in prange(SCALE_CHUNKS):
        scale_chunk(fields, wide, kind, geometry, min(chunk * per_chunk, m),
                    min((chunk + 1) * per_chunk, m), scale, bands, weights)
    n_bands = (kind.shape[0] + BAND_ROWS - 1) // BAND_ROWS
    band_start, entries = list_by_band(bands, n_bands)
    half = (n_bands + 1) // 2
    for p in prange(n_bands):
        # even bands first, then odd ones: neighbouring bands go to different threads
        spread_band(fields, wide, kind, geometry, scale, 2 * p if p < half else
                    2 * (p - half) + 1, band_start, entries, volume, momentum, weights)


@njit(cache=True)
def map_volume(fields, status, n, kind, geometry, volume, momentum):
    """Add the volume and volume x speed of the particles not removed to node arrays (flat,
    length n_nodes).

    A particle no wider than a cell goes to the four nodes around it; a wider one, in a thin
    sheet, to the nodes within its kernel footprint (:func:`spread_wide`, after all the
    narrow ones). Returns the window ``(row_lo, row_hi, col_lo, col_hi)`` of nodes that can
    have been reached (empty, lo > hi, without particles).
    """
    n_rows, n_cols = kind.shape
    x_lo = np.inf
    x_hi = -np.inf
    y_lo = np.inf
    y_hi = -np.inf
    wide = np.empty(n, dtype=np.int64)
    n_wide = 0
    for i in range(n):
        if status[i] == REMOVED:
            continue
        x_lo = min(x_lo, fields[X, i])
        x_hi = max(x_hi, fields[X, i])
        y_lo = min(y_lo, fields[Y, i])
        y_hi = max(y_hi, fields[Y, i])
        if covers_one_cell(fields, i, geometry):
            speed = surface_speed(fields[VX, i], fields[VY, i], fields[ZX, i], fields[ZY, i])
            spread_bilinear(fields, i, kind, geometry, speed, volume, momentum)
        else:
            wide[n_wide] = i
            n_wide += 1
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
    row_lo, row_hi, col_lo, col_hi = map_volume(fields, status, n, kind, geometry,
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
    grow_window(reached, *map_volume(fields, status, n, kind, geometry, volume, momentum))
    rows = slice(None) if whole else slice(int(reached[ROW_LO]), int(reached[ROW_HI]) + 1)
    cols = slice(None) if whole else slice(int(reached[COL_LO]), int(reached[COL_HI]) + 1)
    v = volume.reshape(kind.shape)[rows, cols]
    m = momentum.reshape(kind.shape)[rows, cols]
    depth = v / (geometry[DX] * geometry[DY])
    speed = np.divide(m, v, out=np.zeros_like(v), where=v > 0.0)
    v[:] = 0.0
    m[:] = 0.0
    return rows, cols, depth, speed
