"""Particles to nodes: volume-conserving depth and speed, and the hazard accumulators.

Each particle's volume goes to the four nodes around it with bilinear (cloud-in-cell)
weights, renormalised over the nodes that are not walls, so the mapped depth times the
cell area sums exactly to the particles' volume. Speed at a node is the volume-weighted
mean particle speed. Only the nodes next to particles are touched, so the cost follows the
flow, not the raster. The scatter is serial: the result does not depend on threads.
"""
import math

import numpy as np
from numba import njit

from .particles import REMOVED, RESTING, VOL, VX, VY, X, Y
from .terrain import WALL


@njit(cache=True, inline="always")
def cic_nodes(kind, geometry, x, y):
    """Flat indices of the 4 nodes around (x, y) and their renormalised weights."""
    n_rows, n_cols = kind.shape
    fx = (x - geometry[0]) / geometry[2]
    fy = (y - geometry[1]) / geometry[3]
    col = int(math.floor(fx))
    row = int(math.floor(fy))
    tx = fx - col
    ty = fy - row
    nodes = (row * n_cols + col, row * n_cols + col + 1,
             (row + 1) * n_cols + col, (row + 1) * n_cols + col + 1)
    w = [(1.0 - tx) * (1.0 - ty), tx * (1.0 - ty), (1.0 - tx) * ty, tx * ty]
    rows = (row, row, row + 1, row + 1)
    cols = (col, col + 1, col, col + 1)
    total = 0.0
    for k in range(4):
        r = rows[k]
        c = cols[k]
        if r < 0 or r >= n_rows or c < 0 or c >= n_cols or kind[r, c] == WALL:
            w[k] = 0.0
        total += w[k]
    if total > 0.0:
        for k in range(4):
            w[k] /= total
    return nodes, (w[0], w[1], w[2], w[3])


@njit(cache=True)
def map_volume(fields, status, n, kind, geometry, resting_only, volume, momentum):
    """Add particle volume and volume x speed to node arrays (flat, length n_nodes)."""
    for i in range(n):
        if status[i] == REMOVED or (resting_only and status[i] != RESTING):
            continue
        speed = math.hypot(fields[VX, i], fields[VY, i])
        nodes, weights = cic_nodes(kind, geometry, fields[X, i], fields[Y, i])
        for k in range(4):
            if weights[k] > 0.0:
                volume[nodes[k]] += weights[k] * fields[VOL, i]
                momentum[nodes[k]] += weights[k] * fields[VOL, i] * speed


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
    for i in range(n):
        if status[i] == REMOVED:
            continue
        nodes, weights = cic_nodes(kind, geometry, fields[X, i], fields[Y, i])
        for k in range(4):
            node = nodes[k]
            if weights[k] <= 0.0 or volume[node] <= 0.0:
                continue
            depth = volume[node] / area
            speed = momentum[node] / volume[node]
            peak_depth[node] = max(peak_depth[node], depth)
            if depth > threshold:
                peak_speed[node] = max(peak_speed[node], speed)
                peak_flux[node] = max(peak_flux[node], depth * speed * speed)
                if math.isnan(arrival[node]):
                    arrival[node] = t
    for i in range(n):
        if status[i] == REMOVED:
            continue
        nodes, weights = cic_nodes(kind, geometry, fields[X, i], fields[Y, i])
        for k in range(4):
            if weights[k] > 0.0:
                volume[nodes[k]] = 0.0
                momentum[nodes[k]] = 0.0


def node_depth_and_speed(fields, status, n, kind, geometry, resting_only=False):
    """Mapped flow depth (m) and speed (m/s) at every node, as flat arrays."""
    n_nodes = kind.size
    volume = np.zeros(n_nodes)
    momentum = np.zeros(n_nodes)
    map_volume(fields, status, n, kind, geometry, resting_only, volume, momentum)
    depth = volume / (geometry[2] * geometry[3])
    speed = np.divide(momentum, volume, out=np.zeros(n_nodes), where=volume > 0.0)
    return depth, speed
