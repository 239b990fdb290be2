"""Particle splitting: resolution that follows a thinning flow.

A particle's column covers the horizontal area A_I = V_I / h_I. Where the flow thins, A_I
grows, and with it the smoothing length (ell ~ sqrt(A), see
:func:`~landlab_sphflow.sph.integrator.smoothing_length`): a dam-break tip would be
resolved by ever wider particles. Once A_I exceeds ``law[SPLIT_AREA]`` seeding cells a
flowing particle splits into daughters on a square of side sqrt(A_I) / 2 centred on it,
one side along the surface's contour and one down its fall line (Vacondio, Rogers,
Stansby and Mignosa 2013, SPH shallow water with particle splitting, with a fixed
refinement pattern): four daughters, or the two along the contour where one of the
others would land in a wall cell, off the grid, or gain too much (below), or none. Each
daughter takes an equal share of the volume (exact: a division by 2 or 4) and the
parent's velocity and intensive state, so volume and horizontal momentum are conserved
exactly and the centre of mass to rounding. Its energy budget keeps the parent's kinetic
energy at its own surface elevation and gradient, so no speed changes: a daughter placed
higher up the slope gains the rise g dZ, its partner lower down loses as much, and a split
is made only if no daughter ends with more specific energy than g times the top of the
released mass (``physics[HEAD]``), so the free-fall bound from the release top holds. A
particle's line splits at most ``law[SPLIT_GENERATIONS]`` times, and a run holds at most
``law[MAX_PARTICLES]`` particles: when more want to split than fit, the most stretched go
first.

The pass is serial and runs between steps, so the result does not depend on threads.
"""
import math

import numpy as np
from numba import njit

from ..layout import (
    AREA,
    ELL_MIN,
    HEAD,
    MAX_PARTICLES,
    SPLIT_AREA,
    SPLIT_GENERATIONS,
    SPLIT_VOLUME,
    G,
)
from ..particles import (
    AX,
    AY,
    ELL,
    ENERGY,
    FLOWING,
    GENERATION,
    GN,
    N_FIELDS,
    PID,
    VOL,
    VX,
    VY,
    XOLD,
    YOLD,
    ZS,
    ZX,
    ZY,
    H,
    X,
    Y,
)
from ..terrain import WALL, sample_terrain
from .boundaries import node_of
from .rates import kinetic_energy


@njit(cache=True, inline="always")
def stretch(fields, status, i, law):
    """A_I / (split area) for a flowing particle that may still split, else 0 (it splits
    when this exceeds 1)."""
    if (status[i] != FLOWING or fields[GENERATION, i] >= law[SPLIT_GENERATIONS]
            or fields[VOL, i] < law[SPLIT_VOLUME]):
        return 0.0
    return fields[VOL, i] / (law[SPLIT_AREA] * law[AREA] * fields[H, i])


@njit(cache=True, inline="always")
def lands_in_flow(kind, geometry, x, y):
    """True if (x, y) lies in the cell of a node that is on the grid and not a wall."""
    row, col = node_of(geometry, kind.shape[0], kind.shape[1], x, y)
    return row >= 0 and kind[row, col] != WALL


@njit(cache=True, inline="always")
def fits(fields, i, kind, surfaces, geometry, g, head, a, b, across):
    """True if the daughters at x_I + s ``a`` + t ``b`` (offsets (x, y); s = +-1; t = +-1,
    or only 0 unless ``across``) all lie in flow cells and none would get more specific
    energy than ``head`` (:func:`place_daughter` keeps the parent's speed, so one placed
    higher up gains the rise)."""
    x = fields[X, i]
    y = fields[Y, i]
    ax, ay = a
    bx, by = b
    budget = head - fields[ENERGY, i]
    for s in (-1.0, 1.0):
        for t in (-1.0, 1.0):
            if not across:
                t = 0.0
            xd = x + s * ax + t * bx
            yd = y + s * ay + t * by
            if not lands_in_flow(kind, geometry, xd, yd):
                return False
            rise = sample_terrain(surfaces, geometry, xd, yd)[0] - fields[ZS, i]
            if rise > 0.0 and g * rise > budget:
                return False
    return True


@njit(cache=True, inline="always")
def place_daughter(fields, parent, d, x, y, fraction, ell_scale, surfaces, geometry, g):
    """Column d becomes a daughter of ``parent`` (whose state it already holds) at (x, y),
    with ``fraction`` of its volume, keeping its velocity and kinetic energy."""
    vx = fields[VX, parent]
    vy = fields[VY, parent]
    excess = (fields[ENERGY, parent] - g * fields[ZS, parent]
              - kinetic_energy(vx, vy, fields[ZX, parent], fields[ZY, parent]))
    z, zx, zy, _, _, _ = sample_terrain(surfaces, geometry, x, y)
    fields[X, d] = x
    fields[Y, d] = y
    fields[XOLD, d] = x
    fields[YOLD, d] = y
    fields[VOL, d] = fraction * fields[VOL, parent]
    fields[ELL, d] = ell_scale * fields[ELL, parent]
    # the stored acceleration keeps the pair part; the slope gravity is the daughter's own
    fields[AX, d] = fields[AX, parent] + fields[GN, parent] * (fields[ZX, parent] - zx)
    fields[AY, d] = fields[AY, parent] + fields[GN, parent] * (fields[ZY, parent] - zy)
    fields[ZS, d] = z
    fields[ZX, d] = zx
    fields[ZY, d] = zy
    fields[ENERGY, d] = g * z + kinetic_energy(vx, vy, zx, zy) + excess


@njit(cache=True)
def split_particles(fields, status, n, kind, surfaces, geometry, law, physics, next_id):
    """Split the particles stretched past the split area, appending daughters after column
    n (see the module's docstring). Returns ``(n, next_id)``: the new count and the next
    free particle id."""
    room = int(law[MAX_PARTICLES]) - n
    if room <= 0:
        return n, next_id
    ratio = np.empty(n)
    for i in range(n):
        ratio[i] = stretch(fields, status, i, law)
    candidates = np.flatnonzero(ratio > 1.0)
    if candidates.size == 0:
        return n, next_id
    candidates = candidates[np.argsort(-ratio[candidates], kind="mergesort")]
    g = physics[G]
    head = physics[HEAD]
    for i in candidates:
        q = 0.25 * math.sqrt(fields[VOL, i] / fields[H, i])
        slope = math.hypot(fields[ZX, i], fields[ZY, i])
        if slope > 0.0:  # a along the contour, b down the fall line
            ax, ay = -q * fields[ZY, i] / slope, q * fields[ZX, i] / slope
        else:
            ax, ay = q, 0.0
        bx, by = ay, -ax
        if fits(fields, i, kind, surfaces, geometry, g, head, (ax, ay), (bx, by), True):
            parts = 4
        elif fits(fields, i, kind, surfaces, geometry, g, head, (ax, ay), (bx, by),
                  False):
            parts = 2
        else:
            continue
        if parts - 1 > room:
            break
        fraction = 1.0 / parts
        ell_scale = max(math.sqrt(fraction), law[ELL_MIN] / fields[ELL, i])
        fields[GENERATION, i] += 1.0
        for k in range(parts - 1):
            d = n + k
            for r in range(N_FIELDS):
                fields[r, d] = fields[r, i]
            status[d] = status[i]
            fields[PID, d] = next_id
            next_id += 1
        x = fields[X, i]
        y = fields[Y, i]
        # the appended daughters first: they read the parent's state, which the last
        # placement (the parent's own column) overwrites
        if parts == 4:
            offsets = ((1.0, -1.0), (-1.0, 1.0), (1.0, 1.0), (-1.0, -1.0))
        else:
            offsets = ((1.0, 0.0), (-1.0, 0.0), (0.0, 0.0), (0.0, 0.0))
        for k in range(parts):
            d = n + k if k < parts - 1 else i
            s, t = offsets[k]
            place_daughter(fields, i, d, x + s * ax + t * bx, y + s * ay + t * by, fraction,
                           ell_scale, surfaces, geometry, g)
        n += parts - 1
        room -= parts - 1
    return n, next_id
