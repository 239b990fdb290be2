"""Particle merging: resolution that follows a flow piling up.

A particle's column covers the horizontal area A_I = V_I / h_I. Where the flow thickens
(a front that stops on a runout zone, a mass that fills a gully or a pit) A_I shrinks while
the smoothing length stays at its floor, so each particle has ever more partners (on
avaHit the median column covers 0.33 seeding cells at t = 20 s and 0.15 in the deposit)
and every step costs more for a resolution finer than the one seeded. Every
``MERGE_INTERVAL`` steps of the run, a particle whose column covers less than
``law[MERGE_AREA]`` seeding cells absorbs its nearest crowded neighbours of the same
status (flowing or resting) within ``MERGE_REACH`` seeding spacings, nearest first, until
the merged column covers ``MERGE_TARGET`` times that area, and never beyond the volume
``law[MERGE_VOLUME]`` (Vacondio, Rogers, Stansby and Mignosa 2013, the merging counterpart
of their splitting). A merged particle that flows on into thinner flow splits back
(:mod:`.splitting`, into the room the driver frees: ``ParticleState.drop_removed``), so
it does not map onto the nodes there as a spike (docs/physics.md).

What a merge keeps: the volume (a sum), the horizontal momentum V v (the velocity is the
volume-weighted mean), the centre of mass (the position is the volume-weighted mean; a
merge whose centre would lie in a wall cell is not made), and the volume-weighted mean of
every intensive field (pore pressure, saturation, stresses). The relative motion of the
parts is lost, as in an inelastic collision: the merged particle's energy budget is its
potential and kinetic energy at its new place plus the parts' mean excess of budget over
mechanical energy, never more than the parts' mean budget, and the difference is booked
as pair work (so the free-fall bound from the release top holds, and no merge adds
energy).

The pass is serial, in column order, so the result does not depend on threads.
"""
import math

import numpy as np
from numba import njit

from ..layout import AREA, CELL_COLUMNS, MERGE_AREA, MERGE_VOLUME, G
from ..particles import (
    AX,
    AY,
    CS,
    ENERGY,
    GENERATION,
    GN,
    N_FIELDS,
    PAIR_WORK,
    PID,
    PRESSURE_ACCEL,
    REMOVED,
    SIGNAL,
    VOL,
    VX,
    VY,
    ZS,
    ZX,
    ZY,
    H,
    X,
    Y,
)
from ..terrain import sample_terrain
from .deformation import square_shape
from .neighbours import bin_particles, search_window
from .rates import kinetic_energy, without_slope_gravity
from .splitting import lands_in_flow

MERGE_INTERVAL = 20
"""Steps between two merging passes (the crowding grows over many steps)."""
MERGE_TARGET = 2.0
"""A merge stops absorbing neighbours once its column covers this many times
``law[MERGE_AREA]`` seeding cells."""
MERGE_REACH = 1.0
"""Neighbours absorbed lie within this many seeding spacings of the particle (nearest
first, so a merge of a much crowded flow stays far more compact)."""
TIME_STEP_ROWS = (SIGNAL, CS, PRESSURE_ACCEL)
"""Rows a merged column takes the larger of, not the mean: the signal and sound speeds and
the pressure acceleration, which the time step reads (it sees the faster of the two)."""


@njit(cache=True, inline="always")
def column_area(fields, i):
    """A_I = V_I / h_I (m**2); infinite for a particle with no depth."""
    h = fields[H, i]
    return fields[VOL, i] / h if h > 0.0 else np.inf


@njit(cache=True, inline="always")
def mechanical_energy(fields, i, g):
    """g Z + v^T M v / 2 of particle i at its sampled surface (m**2/s**2)."""
    return g * fields[ZS, i] + kinetic_energy(fields[VX, i], fields[VY, i], fields[ZX, i],
                                              fields[ZY, i])


@njit(cache=True)
def nearby(fields, status, i, grid, cell_start, order, taken, crowded, reach, found,
           squared):
    """Fill ``found`` with the crowded particles not yet taken, of i's status, within
    ``reach`` of particle i (cells of :func:`~.neighbours.bin_particles`), nearest first
    (ties in cell order: an insertion sort); returns how many."""
    xi = fields[X, i]
    yi = fields[Y, i]
    row_lo, row_hi, col_lo, col_hi = search_window(xi, yi, reach, grid)
    n_cols = int(grid[CELL_COLUMNS])
    m = 0
    for row in range(row_lo, row_hi + 1):
        for k in range(cell_start[row * n_cols + col_lo], cell_start[row * n_cols + col_hi + 1]):
            j = order[k]
            if j == i or taken[j] or status[j] != status[i]:
                continue
            r2 = (fields[X, j] - xi) ** 2 + (fields[Y, j] - yi) ** 2
            if r2 > reach * reach or column_area(fields, j) >= crowded:
                continue
            slot = m
            while slot > 0 and squared[slot - 1] > r2:
                found[slot] = found[slot - 1]
                squared[slot] = squared[slot - 1]
                slot -= 1
            found[slot] = j
            squared[slot] = r2
            m += 1
    return m


@njit(cache=True)
def absorb(fields, i, j):
    """Column i takes column j: every field becomes the volume-weighted mean of the two,
    except the volume (the sum), the id (i's), the split generation (a merge undoes a
    split: the smaller less one, at least 0), the rows of ``TIME_STEP_ROWS`` (the larger),
    the accelerations, averaged without the slope gravity (:func:`settle` adds the new
    position's), and the deformation gradient: the merged column is a new one, square
    (F = I)."""
    vi = fields[VOL, i]
    vj = fields[VOL, j]
    total = vi + vj
    wi = vi / total
    wj = vj / total
    pax_i, pay_i = without_slope_gravity(fields[AX, i], fields[AY, i], fields[GN, i],
                                         fields[ZX, i], fields[ZY, i])
    pax_j, pay_j = without_slope_gravity(fields[AX, j], fields[AY, j], fields[GN, j],
                                         fields[ZX, j], fields[ZY, j])
    pid = fields[PID, i]
    generation = max(min(fields[GENERATION, i], fields[GENERATION, j]) - 1.0, 0.0)
    for r in range(N_FIELDS):
        if r in TIME_STEP_ROWS:
            fields[r, i] = max(fields[r, i], fields[r, j])
        else:
            fields[r, i] = wi * fields[r, i] + wj * fields[r, j]
    fields[AX, i] = wi * pax_i + wj * pax_j
    fields[AY, i] = wi * pay_i + wj * pay_j
    fields[VOL, i] = total
    fields[PID, i] = pid
    fields[GENERATION, i] = generation
    square_shape(fields, i)


@njit(cache=True)
def settle(fields, i, mean_mechanical, surfaces, geometry, g):
    """Sample the surface at the merged particle's place and set its energy budget: its
    potential and kinetic energy there plus the parts' mean excess of budget over
    mechanical energy, at most the parts' mean budget; the loss is booked as pair work."""
    excess = fields[ENERGY, i] - mean_mechanical
    z, zx, zy, _, _, _ = sample_terrain(surfaces, geometry, fields[X, i], fields[Y, i])
    fields[AX, i] -= fields[GN, i] * zx
    fields[AY, i] -= fields[GN, i] * zy
    fields[ZS, i] = z
    fields[ZX, i] = zx
    fields[ZY, i] = zy
    budget = min(mechanical_energy(fields, i, g) + excess, fields[ENERGY, i])
    fields[PAIR_WORK, i] += budget - fields[ENERGY, i]
    fields[ENERGY, i] = budget


@njit(cache=True)
def merge_particles(fields, status, n, kind, surfaces, geometry, law, physics):
    """Merge the crowded particles (see the module's docstring). The absorbed columns are
    left with no volume and status ``REMOVED``. Returns the merged particles' columns."""
    area0 = law[AREA]
    crowded = law[MERGE_AREA] * area0
    members = np.empty(n, dtype=np.int64)
    m = 0
    for i in range(n):
        if status[i] != REMOVED and column_area(fields, i) < crowded:
            members[m] = i
            m += 1
    merged = np.empty(m // 2, dtype=np.int64)
    if m < 2:
        return merged[:0]
    reach = MERGE_REACH * math.sqrt(area0)
    cell_of = np.empty(n, dtype=np.int32)
    order = np.empty(n, dtype=np.int32)
    grid, cell_start = bin_particles(fields[X], fields[Y], status, n, reach, cell_of, order)
    taken = np.zeros(n, dtype=np.bool_)
    found = np.empty(n, dtype=np.int64)
    squared = np.empty(n)
    g = physics[G]
    count = 0
    for i in members[:m]:
        if taken[i]:
            continue
        taken[i] = True
        near = nearby(fields, status, i, grid, cell_start, order, taken, crowded, reach,
                      found, squared)
        area = column_area(fields, i)
        mechanical = fields[VOL, i] * mechanical_energy(fields, i, g)
        absorbed = 0
        for k in range(near):
            if area >= MERGE_TARGET * crowded:
                break
            j = found[k]
            total = fields[VOL, i] + fields[VOL, j]
            if total > law[MERGE_VOLUME]:
                continue
            x = (fields[VOL, i] * fields[X, i] + fields[VOL, j] * fields[X, j]) / total
            y = (fields[VOL, i] * fields[Y, i] + fields[VOL, j] * fields[Y, j]) / total
            if not lands_in_flow(kind, geometry, x, y):
                continue
            area += column_area(fields, j)
            mechanical += fields[VOL, j] * mechanical_energy(fields, j, g)
            absorb(fields, i, j)
            fields[VOL, j] = 0.0
            status[j] = REMOVED
            taken[j] = True
            absorbed += 1
        if absorbed:
            settle(fields, i, mechanical / fields[VOL, i], surfaces, geometry, g)
            merged[count] = i
            count += 1
    return merged[:count]
