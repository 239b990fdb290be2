"""Particle merging: resolution that follows a deposit piling up.

A particle's column covers the horizontal area A_I = V_I / h_I. Where a deposit thickens
(a front that stops on a runout zone, a mass that fills a gully or a pit) A_I shrinks while
the smoothing length stays at its floor, so each particle has ever more partners (in
avaHit's deposit the median column covers 0.15 seeding cells) and every step costs more
for a resolution finer than the one seeded. Every ``MERGE_INTERVAL`` steps of the run, a
resting particle whose column covers less than ``law[MERGE_AREA]`` seeding cells absorbs
its nearest crowded resting neighbours within ``MERGE_REACH`` seeding spacings, nearest
first, until the merged column covers ``MERGE_TARGET`` times that area, and never beyond
the volume ``law[MERGE_VOLUME]`` (Vacondio, Rogers, Stansby and Mignosa 2013, the merging
counterpart of their splitting). Flowing particles do not merge: a merged particle that
flowed on into thinner flow would map onto the nodes as a spike (docs/physics.md).

What a merge keeps: the volume (a sum), the centre of mass (the position is the
volume-weighted mean; a merge whose centre would lie in a wall cell is not made), and the
volume-weighted mean of every intensive field (pore pressure, saturation, stresses). The
merged particle's energy budget is its potential energy at its new place plus the parts'
mean excess of budget over mechanical energy, never more than the parts' mean budget; the
difference is booked as pair work (so the free-fall bound from the release top holds, and
no merge adds energy).

The pass is serial, in column order, so the result does not depend on threads.
"""
import math

import numpy as np
from numba import njit

from ..layout import AREA, MERGE_AREA, MERGE_VOLUME, G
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
from .rates import kinetic_energy
from .splitting import lands_in_flow

MERGE_INTERVAL = 20
"""Steps between two merging passes (the crowding grows over many steps)."""
MERGE_TARGET = 2.0
"""A merge stops absorbing neighbours once its column covers this many times
``law[MERGE_AREA]`` seeding cells."""
MERGE_REACH = 1.0
"""Neighbours absorbed lie within this many seeding spacings of the particle (nearest
first, so a merge of a much crowded flow stays far more compact)."""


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
def bin_members(fields, members, size):
    """Sort ``members`` by bins of side ``size`` (row-major keys, stable): returns the
    sorted members, their keys and the bins' column count."""
    x0 = np.inf
    y0 = np.inf
    x1 = -np.inf
    for i in members:
        x0 = min(x0, fields[X, i])
        y0 = min(y0, fields[Y, i])
        x1 = max(x1, fields[X, i])
    columns = int((x1 - x0) / size) + 3
    keys = np.empty(members.size, dtype=np.int64)
    for k in range(members.size):
        i = members[k]
        keys[k] = ((int((fields[Y, i] - y0) / size) + 1) * columns
                   + int((fields[X, i] - x0) / size) + 1)
    order = np.argsort(keys, kind="mergesort")
    return members[order], keys[order], columns


@njit(cache=True)
def nearby(fields, status, i, key, binned, keys, columns, taken, reach, found, squared):
    """Fill ``found`` with the members not yet taken, of i's status, within ``reach`` of
    particle i (the 3 x 3 bins around i's ``key``, by bisection in the sorted ``keys``),
    nearest first (ties in bin order); returns how many."""
    xi = fields[X, i]
    yi = fields[Y, i]
    m = 0
    for d_row in (-1, 0, 1):
        centre = key + d_row * columns
        lo = np.searchsorted(keys, centre - 1)
        hi = np.searchsorted(keys, centre + 1, side="right")
        for k in range(lo, hi):
            j = binned[k]
            r2 = (fields[X, j] - xi) ** 2 + (fields[Y, j] - yi) ** 2
            if j != i and not taken[j] and status[j] == status[i] and r2 <= reach * reach:
                found[m] = j
                squared[m] = r2
                m += 1
    order = np.argsort(squared[:m], kind="mergesort")
    nearest = found[:m][order]
    found[:m] = nearest
    return m


@njit(cache=True, inline="always")
def pair_acceleration(fields, i):
    """The stored acceleration less the slope gravity: the part a merge averages."""
    return (fields[AX, i] + fields[GN, i] * fields[ZX, i],
            fields[AY, i] + fields[GN, i] * fields[ZY, i])


@njit(cache=True)
def absorb(fields, i, j):
    """Column i takes column j: every field becomes the volume-weighted mean of the two,
    except the volume (the sum), the id (i's), the split generation (a merge undoes a
    split: the smaller less one, at least 0), the signal and sound speeds (the larger: the
    time step sees the faster) and the accelerations, averaged without the slope gravity
    (:func:`settle` adds the new position's)."""
    vi = fields[VOL, i]
    vj = fields[VOL, j]
    total = vi + vj
    wi = vi / total
    wj = vj / total
    pax_i, pay_i = pair_acceleration(fields, i)
    pax_j, pay_j = pair_acceleration(fields, j)
    pid = fields[PID, i]
    generation = max(min(fields[GENERATION, i], fields[GENERATION, j]) - 1.0, 0.0)
    signal = max(fields[SIGNAL, i], fields[SIGNAL, j])
    sound = max(fields[CS, i], fields[CS, j])
    for r in range(N_FIELDS):
        fields[r, i] = wi * fields[r, i] + wj * fields[r, j]
    fields[AX, i] = wi * pax_i + wj * pax_j
    fields[AY, i] = wi * pay_i + wj * pay_j
    fields[VOL, i] = total
    fields[PID, i] = pid
    fields[GENERATION, i] = generation
    fields[SIGNAL, i] = signal
    fields[CS, i] = sound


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
    """Merge the crowded resting particles (see the module's docstring). The absorbed columns are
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
    members = members[:m]
    reach = MERGE_REACH * math.sqrt(area0)
    binned, keys, columns = bin_members(fields, members, reach)
    key_of = np.empty(n, dtype=np.int64)
    for k in range(m):
        key_of[binned[k]] = keys[k]
    taken = np.zeros(n, dtype=np.bool_)
    found = np.empty(m, dtype=np.int64)
    squared = np.empty(m)
    g = physics[G]
    count = 0
    for i in members:
        if taken[i]:
            continue
        taken[i] = True
        near = nearby(fields, status, i, key_of[i], binned, keys, columns, taken, reach,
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
