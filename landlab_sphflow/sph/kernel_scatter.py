"""The kernel scatter: particles wider than a cell spread over the nodes of their footprint.

A particle in a thin sheet, whose neighbours lie further apart than the nodes, is mapped
with the Wendland kernel of a smoothing length ``MAP_RATIO`` sqrt(V/h) (sqrt(V/h) is its
spacing; between ``MIN_FOOTPRINT`` and ``MAX_FOOTPRINT`` node spacings), its weights
renormalised over the nodes that are not walls so that its volume is kept exactly. The
scatter runs in bands of node rows, each summing its particles in index order: the sums of
a serial scatter, on any number of threads. :mod:`.mapping` maps the particles within a
cell and calls this.
"""
import math

import numpy as np
from numba import njit, prange

from ..layout import DX, DY, X0, Y0
from ..particles import VOL, VX, VY, ZX, ZY, H, X, Y
from ..terrain import WALL
from .boundaries import node_of
from .kernels import SUPPORT, kernel_constants, kernel_w_from
from .rates import surface_speed

MAP_RATIO = 1.0
"""A wide particle's mapping smoothing length over its spacing sqrt(V/h): its kernel
reaches two spacings, about 12 particles of a sheet to a node. A square lattice of spacing
1.2 to 3 cells maps to a depth uniform to 0.9-1.5 % (standard deviation; 0.3-0.4 % at the
engine's 1.3, 2.8-4.3 % at 0.8: ``python benchmarks/map_ripple.py``), and the scatter's
work goes as its square."""
MIN_FOOTPRINT = 0.5
MAX_FOOTPRINT = 4.0
"""Bounds of a particle's mapping smoothing length, in node spacings."""


@njit(cache=True, inline="always")
def footprint(fields, i, geometry):
    """Window of nodes and smoothing length over which particle ``i`` is mapped."""
    cell = min(geometry[DX], geometry[DY])
    ell = MAP_RATIO * math.sqrt(fields[VOL, i] / fields[H, i])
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
def own_cell_node(fields, i, kind, geometry, value, volume, momentum):
    """Add all of particle i's volume to the node of its own cell (a live particle is in
    an active cell, on the grid)."""
    row, col = node_of(geometry, kind.shape[0], kind.shape[1], fields[X, i], fields[Y, i])
    node = row * kind.shape[1] + col
    volume[node] += fields[VOL, i]
    momentum[node] += fields[VOL, i] * value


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


@njit(cache=True, inline="always")
def footprint_on_grid(fields, i, kind, geometry):
    """Rows and columns ``(row_lo, row_hi, col_lo, col_hi)`` of particle i's footprint
    window that are on the grid (empty if lo > hi), and its smoothing length."""
    row_lo, row_hi, col_lo, col_hi, ell = footprint(fields, i, geometry)
    return (max(row_lo, 0), min(row_hi, kind.shape[0] - 1), max(col_lo, 0),
            min(col_hi, kind.shape[1] - 1), ell)


@njit(cache=True)
def footprint_size(fields, i, kind, geometry):
    """How many nodes of particle i's footprint window on the grid :func:`kernel_weights`
    weighs."""
    row_lo, row_hi, col_lo, col_hi, _ = footprint_on_grid(fields, i, kind, geometry)
    return max(row_hi - row_lo + 1, 0) * max(col_hi - col_lo + 1, 0)


@njit(cache=True)
def kernel_weights(fields, i, kind, geometry, weights):
    """Particle i's kernel weights at the nodes of its footprint window on the grid, row
    by row, into ``weights`` (:func:`footprint_size` of them: those beyond its support
    weigh exactly 0, and so add nothing), and its volume over their sum (0 if no node that
    is not a wall is in reach): the scale of its shares."""
    x = fields[X, i]
    y = fields[Y, i]
    row_lo, row_hi, col_lo, col_hi, ell = footprint_on_grid(fields, i, kind, geometry)
    inv_support, w_norm, _ = kernel_constants(ell)
    width = col_hi - col_lo + 1
    total = 0.0
    for row in range(row_lo, row_hi + 1):
        out = weights[(row - row_lo) * width:(row - row_lo + 1) * width]
        row_weights(kind, geometry, x, y, row, col_lo, col_hi, inv_support, w_norm, out)
        for k in range(width):  # in order: the sum of a node-by-node loop, bit for bit
            total += out[k]
    return fields[VOL, i] / total if total > 0.0 else 0.0


@njit(cache=True)
def footprint_rows(fields, i, kind, geometry, scale):
    """Rows of nodes particle i adds to: its footprint's, on the grid, or its own cell's
    row if it has no node in reach (``scale`` 0)."""
    if scale == 0.0:
        row, _ = node_of(geometry, kind.shape[0], kind.shape[1], fields[X, i], fields[Y, i])
        return row, row
    row_lo, row_hi, _, _, _ = footprint_on_grid(fields, i, kind, geometry)
    return row_lo, row_hi


@njit(cache=True)
def spread_kernel_rows(fields, i, kind, geometry, scale, weights, first, last, volume,
                       momentum):
    """Add particle i's share (its kernel ``weights`` x ``scale``, and that x its speed)
    to the nodes of its footprint in rows ``first`` .. ``last`` (on the grid); with
    ``scale`` 0 all its volume to its own cell's node if that lies in those rows."""
    speed = surface_speed(fields[VX, i], fields[VY, i], fields[ZX, i], fields[ZY, i])
    n_cols = kind.shape[1]
    if scale == 0.0:
        row, _ = node_of(geometry, kind.shape[0], n_cols, fields[X, i], fields[Y, i])
        if first <= row <= last:
            own_cell_node(fields, i, kind, geometry, speed, volume, momentum)
        return
    row_lo, row_hi, col_lo, col_hi, _ = footprint_on_grid(fields, i, kind, geometry)
    width = col_hi - col_lo + 1
    for row in range(max(row_lo, first), min(row_hi, last) + 1):
        at = (row - row_lo) * width
        base = row * n_cols + col_lo
        for k in range(width):  # a zero share adds nothing, bit for bit
            volume[base + k] += scale * weights[at + k]
        if speed > 0.0:  # (at rest it adds nothing)
            for k in range(width):
                momentum[base + k] += scale * weights[at + k] * speed


BAND_ROWS = 8
"""Rows of nodes per band of the parallel kernel scatter."""
SCALE_CHUNKS = 64
"""Chunks of particles the footprint sizes and weights are shared out in."""


@njit(cache=True)
def size_chunk(fields, wide, kind, geometry, first, last, sizes):
    """:func:`footprint_size` of the particles ``wide[first:last]`` into ``sizes[first + 1:
    last + 1]``."""
    for k in range(first, last):
        sizes[k + 1] = footprint_size(fields, wide[k], kind, geometry)


@njit(cache=True)
def weigh_chunk(fields, wide, kind, geometry, first, last, offsets, weights, scale, bands):
    """For the particles ``wide[first:last]``: their kernel weights (into ``weights`` from
    ``offsets``), ``scale`` (:func:`kernel_weights`) and the first and last band of rows
    each reaches (``bands[0]``, ``bands[1]``)."""
    for k in range(first, last):
        scale[k] = kernel_weights(fields, wide[k], kind, geometry,
                                  weights[offsets[k]:offsets[k + 1]])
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


@njit(cache=True, inline="always")
def interleaved_band(p, n_bands):
    """The band a parallel loop's iteration ``p`` scatters: the even bands first, then the
    odd ones, so that neighbouring bands, which a flow fills alike, go to different
    threads (a parallel loop gives each thread a contiguous range of iterations)."""
    half = (n_bands + 1) // 2
    return 2 * p if p < half else 2 * (p - half) + 1


@njit(cache=True)
def spread_band(fields, wide, kind, geometry, shares, band, band_start, entries, volume,
                momentum):
    """Add the particles listed for band ``band`` to its rows, in list order (``shares``
    = ``(scale, offsets, weights)``)."""
    scale, offsets, weights = shares
    first = band * BAND_ROWS
    for e in range(band_start[band], band_start[band + 1]):
        k = entries[e]
        spread_kernel_rows(fields, wide[k], kind, geometry, scale[k],
                           weights[offsets[k]:offsets[k + 1]], first, first + BAND_ROWS - 1,
                           volume, momentum)


@njit(cache=True, parallel=True)
def spread_wide(fields, wide, kind, geometry, volume, momentum):
    """Add the particles ``wide`` (indices, ascending) to the nodes within their kernel
    footprints, in parallel and with the sums of a serial scatter.

    Kernel weights are renormalised over the nodes that are not walls (a particle with
    none in reach gives all to its own cell's node). The normalisations come first, in
    chunks of particles; then the rows of nodes are cut into bands of ``BAND_ROWS``, each
    band lists the particles that reach it in index order and one thread adds them to its
    rows. Every node thus sums its particles in index order whatever the threads. Each
    particle's weights are worked out once, stored by the normalisation and read by the
    bands. (The loop bodies are calls: numba's parallel loops compile slowly in proportion
    to them.)
    """
    m = len(wide)
    per_chunk = (m + SCALE_CHUNKS - 1) // SCALE_CHUNKS
    offsets = np.zeros(m + 1, dtype=np.int64)
    for chunk in prange(SCALE_CHUNKS):
        size_chunk(fields, wide, kind, geometry, min(chunk * per_chunk, m),
                   min((chunk + 1) * per_chunk, m), offsets)
    for k in range(m):
        offsets[k + 1] += offsets[k]
    weights = np.empty(offsets[m])
    scale = np.empty(m)
    bands = np.empty((2, m), dtype=np.int64)
    for chunk in prange(SCALE_CHUNKS):
        weigh_chunk(fields, wide, kind, geometry, min(chunk * per_chunk, m),
                    min((chunk + 1) * per_chunk, m), offsets, weights, scale, bands)
    n_bands = (kind.shape[0] + BAND_ROWS - 1) // BAND_ROWS
    band_start, entries = list_by_band(bands, n_bands)
    for p in prange(n_bands):
        spread_band(fields, wide, kind, geometry, (scale, offsets, weights),
                    interleaved_band(p, n_bands), band_start, entries, volume, momentum)
