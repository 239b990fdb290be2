"""Particles to nodes: volume-conserving depth and speed, and the hazard accumulators.

Each particle spreads its volume over the nodes within its footprint with kernel weights,
renormalised over the nodes that are not walls, so the mapped depth times the cell area sums
exactly to the particles' volume. The footprint follows the area a particle covers,
sqrt(V/h) (its spacing), kept between half a cell and four cells: a dense flow maps to the
few nodes around each particle, a thin sheet whose particles are further apart than the
nodes still maps to a continuous field. Speed at a node is the volume-weighted mean particle
speed. Only nodes near particles are touched, so the cost follows the flow, not the raster.
The scatter is serial: the result does not depend on threads.
"""
import math

import numpy as np
from numba import njit

from .particles import H, REMOVED, RESTING, VOL, VX, VY, X, Y
from .seeding import SMOOTHING_RATIO
from .sph.kernels import SUPPORT, kernel_w
from .terrain import WALL

MIN_FOOTPRINT = 0.5
MAX_FOOTPRINT = 4.0
"""Bounds of a particle's mapping smoothing length, in node spacings."""


@njit(cache=True, inline="always")
def footprint(fields, i, geometry):
    """Window of nodes and smoothing length over which particle ``i`` is mapped."""
    cell = min(geometry[2], geometry[3])
    ell = SMOOTHING_RATIO * math.sqrt(fields[VOL, i] / fields[H, i])
    ell = min(max(ell, MIN_FOOTPRINT * cell), MAX_FOOTPRINT * cell)
    reach = SUPPORT * ell
    x = fields[X, i]
    y = fields[Y, i]
    col_lo = int(math.ceil((x - reach - geometry[0]) / geometry[2]))
    col_hi = int(math.floor((x + reach - geometry[0]) / geometry[2]))
    row_lo = int(math.ceil((y - reach - geometry[1]) / geometry[3]))
    row_hi = int(math.floor((y + reach - geometry[1]) / geometry[3]))
    return row_lo, row_hi, col_lo, col_hi, ell


@njit(cache=True, inline="always")
def node_weight(kind, geometry, x, y, row, col, ell):
    """Kernel weight of node (row, col) for a particle at (x, y); 0 off the grid or on walls."""
    n_rows, n_cols = kind.shape
    if row < 0 or row >= n_rows or col < 0 or col >= n_cols or kind[row, col] == WALL:
        return 0.0
    r = math.hypot(geometry[0] + col * geometry[2] - x, geometry[1] + row * geometry[3] - y)
    return kernel_w(r, ell)


@njit(cache=True)
def spread(fields, i, kind, geometry, value, volume, momentum):
    """Add particle i's volume (and volume x ``value``) to the nodes of its footprint."""
    n_cols = kind.shape[1]
    row_lo, row_hi, col_lo, col_hi, ell = footprint(fields, i, geometry)
    x = fields[X, i]
    y = fields[Y, i]
    total = 0.0
    for row in range(row_lo, row_hi + 1):
        for col in range(col_lo, col_hi + 1):
            total += node_weight(kind, geometry, x, y, row, col, ell)
    if total <= 0.0:  # no active node in reach: the node of its own cell takes it all
        col = int(math.floor((x - geometry[0]) / geometry[2] + 0.5))
        row = int(math.floor((y - geometry[1]) / geometry[3] + 0.5))
        volume[row * n_cols + col] += fields[VOL, i]
        momentum[row * n_cols + col] += fields[VOL, i] * value
        return
    for row in range(row_lo, row_hi + 1):
        for col in range(col_lo, col_hi + 1):
            w = node_weight(kind, geometry, x, y, row, col, ell)
            if w > 0.0:
                share = fields[VOL, i] * w / total
                volume[row * n_cols + col] += share
                momentum[row * n_cols + col] += share * value


@njit(cache=True)
def map_volume(fields, status, n, kind, geometry, resting_only, volume, momentum):
    """Add particle volume and volume x speed to node arrays (flat, length n_nodes)."""
    for i in range(n):
        if status[i] == REMOVED or (resting_only and status[i] != RESTING):
            continue
        speed = math.hypot(fields[VX, i], fields[VY, i])
        spread(fields, i, kind, geometry, speed, volume, momentum)


@njit(cache=True)
def observe(fields, status, n, kind, geometry, t, threshold, volume, momentum,
            peak_depth, peak_speed, peak_flux, arrival):
    """Update peak depth, peak speed, peak momentum flux and arrival time at the flow's nodes.

    A node is reached when its depth exceeds ``threshold``; peak speed and momentum flux
    h v**2 are recorded only while it is. ``volume`` and ``momentum`` are scratch arrays
    that are zero on entry and left zero on exit.
    """
    map_volume(fields, status, n, kind, geometry, False, volume, momentum)
    area = geometry[2] * geometry[3]
    n_rows, n_cols = kind.shape
    for clear in (False, True):
        for i in range(n):
            if status[i] == REMOVED:
                continue
            row_lo, row_hi, col_lo, col_hi, _ = footprint(fields, i, geometry)
            # the fallback node of spread() lies inside this window too
            for row in range(max(row_lo - 1, 0), min(row_hi + 2, n_rows)):
                for col in range(max(col_lo - 1, 0), min(col_hi + 2, n_cols)):
                    node = row * n_cols + col
                    if clear:
                        volume[node] = 0.0
                        momentum[node] = 0.0
                        continue
                    if volume[node] <= 0.0:
                        continue
                    depth = volume[node] / area
                    speed = momentum[node] / volume[node]
                    peak_depth[node] = max(peak_depth[node], depth)
                    if depth > threshold:
                        peak_speed[node] = max(peak_speed[node], speed)
                        peak_flux[node] = max(peak_flux[node], depth * speed * speed)
                        if math.isnan(arrival[node]):
                            arrival[node] = t


def node_depth_and_speed(fields, status, n, kind, geometry, resting_only=False):
    """Mapped flow depth (m) and speed (m/s) at every node, as flat arrays."""
    n_nodes = kind.size
    volume = np.zeros(n_nodes)
    momentum = np.zeros(n_nodes)
    map_volume(fields, status, n, kind, geometry, resting_only, volume, momentum)
    depth = volume / (geometry[2] * geometry[3])
    speed = np.divide(momentum, volume, out=np.zeros(n_nodes), where=volume > 0.0)
    return depth, speed
