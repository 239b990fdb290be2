"""Entrainment of bed material along the path (the growth of the paper's Sarno flows, section 6).

Erosion law (Hungr type): the bed is eroded at the rate e = E_s h |v| (m/s, vertical depth
per unit time) under a particle of depth h, speed |v| and horizontal area V / h, E_s the
entrainment coefficient (1/m). Its volume then grows as

    dV/dt = e V / h = E_s |v| V,   hence   V(s) = V_0 exp(E_s s)

along the path length s it travels (the integrated law). Each step a particle that drifted
a distance ds = |v| dt takes up V (exp(E_s ds) - 1), the exact integral of the law over the
step, limited by the erodible volume left at the node whose cell it is in (erodible depth
times cell area, less what was already eroded there). The entrained material enters at
rest: the particle's momentum V v is kept, so its velocity is scaled by V_old / V_new.

The node bookkeeping is a serial loop over particles in index order, so the result does not
depend on the number of threads.
"""
import math

from numba import njit

from ..particles import ENERGY, REMOVED, VOL, VX, VY, ZX, ZY, X, Y
from .boundaries import node_of
from .rates import kinetic_energy
from .simd import magnitude


@njit(cache=True, inline="always")
def entrained_volume(volume, coefficient, distance, available):
    """Volume taken up over a drift of ``distance``: V (exp(E_s ds) - 1), at most ``available``."""
    return min(volume * math.expm1(coefficient * distance), available)


@njit(cache=True)
def entrain(fields, status, n, kind, geometry, dt, coefficient, erodible_volume,
            eroded_volume):
    """Grow the particles by the bed volume they erode over a drift of ``dt``.

    Parameters
    ----------
    fields, status, n
        Particle state (after the drift; the velocities are those of the drift).
    kind : ndarray of int8, shape (n_rows, n_cols)
        Node kinds (only their shape is used: particles are in active cells after the
        boundaries were applied).
    geometry : ndarray
        ``x0, y0, dx, dy`` of the grid.
    dt : float
        Duration of the drift (s).
    coefficient : float
        Entrainment coefficient E_s (1/m).
    erodible_volume : ndarray, shape (n_nodes,)
        Bed volume that can be eroded at each node over the event (m**3).
    eroded_volume : ndarray, shape (n_nodes,)
        Bed volume eroded so far at each node (m**3); updated in place.
    """
    n_rows, n_cols = kind.shape
    for i in range(n):
        if status[i] == REMOVED:
            continue
        speed = magnitude(fields[VX, i], fields[VY, i])
        if speed == 0.0:
            continue
        row, col = node_of(geometry, n_rows, n_cols, fields[X, i], fields[Y, i])
        if row < 0:
            continue
        node = row * n_cols + col
        available = erodible_volume[node] - eroded_volume[node]
        if available <= 0.0:
            continue
        gain = entrained_volume(fields[VOL, i], coefficient, speed * dt, available)
        volume = fields[VOL, i] + gain
        scale = fields[VOL, i] / volume
        # the entrained bed starts at rest: momentum is kept, the kinetic energy lost
        fields[ENERGY, i] -= (1.0 - scale * scale) * kinetic_energy(
            fields[VX, i], fields[VY, i], fields[ZX, i], fields[ZY, i])
        fields[VX, i] *= scale
        fields[VY, i] *= scale
        fields[VOL, i] = volume
        eroded_volume[node] += gain
