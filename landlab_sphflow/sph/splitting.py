"""Particle splitting: resolution that follows a thinning flow.

A particle's column covers the horizontal area A_I = V_I / h_I. Where the flow thins, A_I
grows, and with it the smoothing length (ell ~ sqrt(A), see
:func:`~landlab_sphflow.sph.integrator.smoothing_length`): a dam-break tip would be
resolved by ever wider particles. A flow seldom thins evenly: a rarefaction stretches its
columns along the flow only, and a column twice as long as wide has a kernel that spans
four particles across but two along. Each particle therefore carries the shape of its
column, its deformation gradient F since it was seeded, split or merged (advanced by the
SPH velocity gradient every step, :mod:`.deformation`). Once
the square of the column's longest side, lambda^2 A_I (lambda the largest principal
stretch of F at unit determinant), exceeds ``law[SPLIT_AREA]`` seeding cells, the particle
splits in two across that side: the daughters sit at the middles of its halves, at +-1/4
of its length along the axis, each with half the volume and the halved axis in its F
(after Vacondio, Rogers, Stansby and Mignosa 2013, SPH shallow water with particle
splitting, with a refinement pattern that follows the stretch). A square column splits
along the surface's contour, and the next split of its daughters across it. A split is
skipped where a daughter would land in a wall cell or off the grid, or gain too much
(below). Each daughter takes the parent's velocity and intensive state, so volume and
horizontal momentum are conserved exactly and the centre of mass to rounding. The two
share the parent's energy budget E: each takes E + g (Z_d - Z_mean), Z_mean the mean of
their surface elevations, so the pair's total energy is the parent's exactly and both have
the kinetic energy E - g Z_mean (their speed follows at the next kick, along their own
surfaces: on a rough DEM, where the two can stand on slopes and heights that differ from
the parent's, no split gains energy). A split is made only if that kinetic energy is not
negative and the daughter that gains ends with no more specific energy than g times the
top of the released mass (``physics[HEAD]``), so the free-fall bound from the release top
holds. A particle's line splits at most ``law[SPLIT_GENERATIONS]`` times, and a run holds
at most ``law[MAX_PARTICLES]`` particles: when more want to split than fit, the most
stretched go first.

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
from .deformation import halve_along, longest_axis, tracks_shape

MAX_SPLIT_ASPECT = 4.0
"""A column's shape counts up to this aspect, its longest side squared over its area: one
sheared into a longer ribbon is cut as if twice as long as wide (its daughters stay within
half a side of it)."""


@njit(cache=True, inline="always")
def cut_aspect(fields, i):
    """``(e_x, e_y, aspect)``: the axis particle i's column is cut across and its aspect,
    lambda^2 of :func:`longest_axis` up to ``MAX_SPLIT_ASPECT``."""
    ex, ey, stretch2 = longest_axis(fields, i)
    return ex, ey, min(stretch2, MAX_SPLIT_ASPECT)


@njit(cache=True, inline="always")
def stretch(fields, status, i, law):
    """The square of the longest side of a flowing particle's column that may still split
    over the split area, else 0 (it splits when this exceeds 1). The column covers A_I =
    V_I / h_I, its longest side is sqrt(aspect A_I) (:func:`cut_aspect`); a column that
    covers no more than one seeding cell never splits, however sheared."""
    if status[i] != FLOWING or not tracks_shape(fields, i, law):
        return 0.0
    cells = fields[VOL, i] / (law[AREA] * fields[H, i])
    if cells <= 1.0:
        return 0.0
    return cut_aspect(fields, i)[2] * cells / law[SPLIT_AREA]


@njit(cache=True, inline="always")
def lands_in_flow(kind, geometry, x, y):
    """True if (x, y) lies in the cell of a node that is on the grid and not a wall."""
    row, col = node_of(geometry, kind.shape[0], kind.shape[1], x, y)
    return row >= 0 and kind[row, col] != WALL


@njit(cache=True, inline="always")
def daughter_elevations(fields, i, kind, surfaces, geometry, offset):
    """Surface elevations at x_I - ``offset`` and x_I + ``offset`` (x, y), where the
    daughters would sit; NaN if either lands off the grid or in a wall cell."""
    x_lo, y_lo = fields[X, i] - offset[0], fields[Y, i] - offset[1]
    x_hi, y_hi = fields[X, i] + offset[0], fields[Y, i] + offset[1]
    if not (lands_in_flow(kind, geometry, x_lo, y_lo)
            and lands_in_flow(kind, geometry, x_hi, y_hi)):
        return np.nan, np.nan
    return (sample_terrain(surfaces, geometry, x_lo, y_lo)[0],
            sample_terrain(surfaces, geometry, x_hi, y_hi)[0])


@njit(cache=True, inline="always")
def fits(fields, i, elevations, g, head):
    """True if the daughters at ``elevations`` both lie in flow cells, their mean
    elevation leaves them kinetic energy (the pair shares the parent's budget, see
    :func:`place_daughter`) and the upper one, which gains, gets no more specific energy
    than ``head``."""
    z_lo, z_hi = min(elevations), max(elevations)
    if not z_lo <= z_hi:  # NaN: off the grid or in a wall
        return False
    mean = 0.5 * (z_lo + z_hi)
    budget = fields[ENERGY, i]
    rise = g * (z_hi - mean)  # what the upper daughter gains
    return budget - g * mean >= 0.0 and (rise <= 0.0 or budget + rise <= head)


@njit(cache=True, inline="always")
def place_daughter(fields, parent, d, x, y, fraction, ell_scale, surfaces, geometry, budget):
    """Column d becomes a daughter of ``parent`` (whose state it already holds) at (x, y),
    with ``fraction`` of its volume, its velocity and the energy budget ``budget``."""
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
    fields[ENERGY, d] = budget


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
        if room < 1:
            break
        ex, ey, aspect = cut_aspect(fields, i)
        if ex == 0.0 and ey == 0.0:  # a square column: along the contour
            slope = math.hypot(fields[ZX, i], fields[ZY, i])
            ex, ey = ((-fields[ZY, i] / slope, fields[ZX, i] / slope) if slope > 0.0
                      else (1.0, 0.0))
        # the column's longest side, sqrt(aspect A), is cut in two: the daughters sit at
        # the middles of its halves
        quarter = 0.25 * math.sqrt(aspect * fields[VOL, i] / fields[H, i])
        offset = (quarter * ex, quarter * ey)
        elevations = daughter_elevations(fields, i, kind, surfaces, geometry, offset)
        if not fits(fields, i, elevations, g, head):
            continue
        mean = 0.5 * (elevations[0] + elevations[1])
        ell_scale = max(math.sqrt(0.5), law[ELL_MIN] / fields[ELL, i])
        fields[GENERATION, i] += 1.0
        d = n
        for r in range(N_FIELDS):
            fields[r, d] = fields[r, i]
        status[d] = status[i]
        fields[PID, d] = next_id
        next_id += 1
        x = fields[X, i]
        y = fields[Y, i]
        # the appended daughter first: it reads the parent's state, which the second
        # placement (the parent's own column) overwrites
        budget = fields[ENERGY, i]
        for k, side, z in ((d, 1.0, elevations[1]), (i, -1.0, elevations[0])):
            place_daughter(fields, i, k, x + side * offset[0], y + side * offset[1], 0.5,
                           ell_scale, surfaces, geometry, budget + g * (z - mean))
            halve_along(fields, k, ex, ey)
        n += 1
        room -= 1
    return n, next_id
