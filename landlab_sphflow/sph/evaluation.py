"""Rate evaluation: everything the model's equations give at the current positions.

Mirror ghosts at walls, the pair search with the SPH depth (form after eq. 50), the terrain
terms (normal gravity, slope gravity, the pore-pressure cap), the Bingham in-plane stresses
(eq. 22) and the pair forces (pressure, artificial viscosity, stress; forms after eq. 50).
:func:`evaluate_rates` runs them in order; the integrator calls it once a step. Also defines
the layout of the ``physics`` and ``law`` parameter arrays the engine passes around.
"""
import numpy as np
from numba import njit, prange

from ..particles import (
    AX, AY, CS, DUDX, DUDY, DVDX, DVDY, ELL, GN, H, HWREL, MUEFF, P1, PF, REMOVED, SIGNAL,
    SXX, SXY, SYY, VOL, VX, VY, X, Y,
)
from ..rheology import FRICTIONAL
from ..terrain import sample_terrain
from .boundaries import MIRROR_X, MIRROR_Y, make_ghosts
from .kernels import SUPPORT
from .neighbours import bin_particles, partner_capacity, partner_index, reverse_partners
from .rates import (
    PAIR_FASTMATH, artificial_viscosity_pair, bingham_depth_averaged_stress, depth_and_partners,
    depth_from_reverse, normal_gravity, pair_kernel, pore_pressure_limit, pressure_coefficient,
    pressure_pair, signal_speed, slope_gravity, stress_pair, velocity_gradient, wave_speed,
)

# physics: array of scalars passed to the engine
G, RHO, RHO_W, CFL, THRESHOLD, REST_SPEED = range(6)
# smoothing-length law ell = ell0 * (V / (area h))**alpha, clipped to [min, max]
ELL0, AREA, ALPHA, ELL_MIN, ELL_MAX = range(5)
BINGHAM_RATE_FLOOR_FACTOR = 1.0
"""The yield part of the Bingham in-plane viscosity is capped at this many times mu."""


@njit(cache=True, parallel=True)
def terrain_terms(fields, status, n, surfaces, geometry, physics, rheo_kind):
    """Per particle: g_n, pressure coefficient, wave speed and slope gravity.

    With the frictional rheology each basal pore pressure is also capped at liquefaction
    of the particle's current column (it needs the new g_n and depth; one pass for both).
    """
    for i in prange(n):
        if status[i] == REMOVED:
            continue
        _, zx, zy, zxx, zxy, zyy = sample_terrain(surfaces, geometry, fields[X, i], fields[Y, i])
        c2, g_n = normal_gravity(physics[G], zx, zy, zxx, zxy, zyy, fields[VX, i], fields[VY, i])
        fields[GN, i] = g_n
        fields[PF, i] = pressure_coefficient(c2, g_n)
        fields[CS, i] = wave_speed(c2, g_n, fields[H, i])
        fields[AX, i], fields[AY, i] = slope_gravity(g_n, zx, zy)
        if rheo_kind == FRICTIONAL:
            fields[P1, i] = pore_pressure_limit(fields[P1, i], g_n, fields[H, i], physics[RHO],
                                                physics[RHO_W], fields[HWREL, i])


@njit(cache=True, parallel=True)
def bingham_stresses(fields, status, n, rheo):
    """Depth-averaged Bingham stress of each real particle from its velocity gradient."""
    floor = rheo[0] / (2.0 * BINGHAM_RATE_FLOOR_FACTOR * max(rheo[1], 1e-12))
    for i in prange(n):
        if status[i] == REMOVED:
            continue
        sxx, sxy, syy, mu_eff = bingham_depth_averaged_stress(
            fields[DUDX, i], fields[DUDY, i], fields[DVDX, i], fields[DVDY, i],
            rheo[0], rheo[1], max(floor, 1e-12),
        )
        fields[SXX, i] = sxx
        fields[SXY, i] = sxy
        fields[SYY, i] = syy
        fields[MUEFF, i] = mu_eff


@njit(cache=True)
def sync_ghosts(fields, n, n_total, source, mirror, rows):
    """Copy the listed rows from each ghost's source; shear stress flips per mirror axis."""
    for g in range(n, n_total):
        i = source[g]
        for r in rows:
            value = fields[r, i]
            if r == SXY and (mirror[g] == MIRROR_X or mirror[g] == MIRROR_Y):
                value = -value
            fields[r, g] = value


@njit(cache=True, inline="always")
def pair_terms(fields, i, j, stress, rho, inv_ell_i):
    """Acceleration of i from its pair with j (pressure, viscosity, stress) and their signal
    speed. The stress term only if ``stress`` is not None; ``inv_ell_i`` is 1 / l_i."""
    xij, yij, r, g = pair_kernel(fields[X, i], fields[Y, i], fields[X, j], fields[Y, j],
                                 fields[ELL, i], fields[ELL, j], inv_ell_i)
    if r <= 0.0 or g == 0.0:
        return 0.0, 0.0, 0.0
    vxij = fields[VX, i] - fields[VX, j]
    vyij = fields[VY, i] - fields[VY, j]
    vr = vxij * xij + vyij * yij
    signal = signal_speed(fields[CS, i], fields[CS, j], vr, r)
    dwx = g * xij
    dwy = g * yij
    v_j = fields[VOL, j]
    ax, ay = pressure_pair(fields[PF, i], fields[PF, j], v_j, dwx, dwy)
    qx, qy = artificial_viscosity_pair(
        vr, r * r, 0.5 * (fields[ELL, i] + fields[ELL, j]),
        0.5 * (fields[CS, i] + fields[CS, j]), 0.5 * (fields[H, i] + fields[H, j]), v_j,
        dwx, dwy,
    )
    ax += qx
    ay += qy
    if stress is not None:
        sx, sy = stress_pair(
            fields[SXX, i], fields[SXY, i], fields[SYY, i],
            fields[SXX, j], fields[SXY, j], fields[SYY, j],
            fields[H, i], fields[H, j], v_j, rho, dwx, dwy,
        )
        ax += sx
        ay += sy
    return ax, ay, signal


@njit(cache=True, parallel=True, fastmath=PAIR_FASTMATH)
def pair_forces(fields, status, n, start, count, partners, reverse_start, reverse, stress, rho):
    """Add the pair terms (pressure, artificial viscosity, stress) to the accelerations.

    Partners come from each particle's list and its reverse list (see
    :mod:`~landlab_sphflow.sph.neighbours`). Also records each particle's largest pair
    signal speed (row ``SIGNAL``) for the CFL step.
    """
    for i in prange(n):
        if status[i] == REMOVED:
            continue
        ax = 0.0
        ay = 0.0
        signal = 0.0
        inv_ell_i = 1.0 / fields[ELL, i]
        for k in range(start[i], start[i] + count[i]):
            px, py, pair_signal = pair_terms(fields, i, partner_index(partners[k]), stress, rho,
                                             inv_ell_i)
            ax += px
            ay += py
            signal = max(signal, pair_signal)
        for k in range(reverse_start[i], reverse_start[i + 1]):
            px, py, pair_signal = pair_terms(fields, i, reverse[k], stress, rho, inv_ell_i)
            ax += px
            ay += py
            signal = max(signal, pair_signal)
        fields[AX, i] += ax
        fields[AY, i] += ay
        fields[SIGNAL, i] = signal


@njit(cache=True)
def bin_by_smallest_support(fields, status, n, n_total, cell_of, order):
    """Bin the particles (ghosts included) into cells one support of the smallest real
    smoothing length wide; returns ``(grid, cell_start)`` (see :func:`bin_particles`)."""
    ell_min = np.inf
    for i in range(n):
        if status[i] != REMOVED:
            ell_min = min(ell_min, fields[ELL, i])
    return bin_particles(fields[X], fields[Y], status, n_total, SUPPORT * ell_min, cell_of,
                         order)


@njit(cache=True)
def list_partners(fields, status, n, n_total, order, cell_start, grid, source, count, start,
                  partners, one_sided):
    """Partner lists and own-support depths (:func:`depth_and_partners`), with room made.

    A list that outgrew its room makes the pass run again with the counts just found.
    Returns the ``partners`` array, a new larger one when the lists outgrew it.
    """
    fresh = False
    while True:
        slots = partner_capacity(count, start, n, n_total, source, fresh)
        if slots > len(partners):
            partners = np.empty(slots + slots // 4, dtype=np.int32)
        overflow = depth_and_partners(n_total, n, fields[X], fields[Y], fields[VOL],
                                      fields[ELL], fields[H], status, order, cell_start, grid,
                                      start, count, partners, one_sided)
        if overflow == 0:
            return partners
        fresh = True  # the counts are now those at these positions: the next pass fits


@njit(cache=True)
def find_pairs_and_depth(fields, status, n, n_total, cell_of, order, source, count, start,
                         partners, reverse_start, reverse):
    """Bin the particles, list every particle's partners and sum the depths.

    Returns the ``partners`` and ``reverse`` arrays, new larger ones when the lists
    outgrew them (rare; the binning's cell index, at most four cells a particle, is the
    only array a step allocates every time).
    """
    grid, cell_start = bin_by_smallest_support(fields, status, n, n_total, cell_of, order)
    # cell_of, free once the particles are binned, takes each list's one-sided count
    partners = list_partners(fields, status, n, n_total, order, cell_start, grid, source,
                             count, start, partners, cell_of)
    reverse = reverse_partners(n, n_total, start, count, partners, reverse_start, reverse,
                               cell_of)
    depth_from_reverse(n, fields[X], fields[Y], fields[VOL], fields[ELL], fields[H],
                       reverse_start, reverse)
    return partners, reverse


@njit(cache=True)
def evaluate_rates(fields, status, n, cell_of, order, source, mirror, count, start, partners,
                   reverse_start, reverse, kind, wall_distance, surfaces, geometry, physics,
                   law, rheo_kind, rheo, stress):
    """All rates at the current positions (accelerations, depths, stresses, signal speeds).

    ``stress`` is the rheology's parameters if it has an in-plane stress (Bingham with eq.
    22), else None: numba then compiles no stress pass at all (branches on None are pruned
    at compile time), which keeps the first compilation of a frictional run short.
    Returns the ``partners`` and ``reverse`` arrays (see :func:`find_pairs_and_depth`).
    """
    ell_max = 0.0
    for i in range(n):
        if status[i] != REMOVED:
            ell_max = max(ell_max, fields[ELL, i])
    if ell_max == 0.0:
        return partners, reverse
    n_ghosts = make_ghosts(fields, status, n, kind, wall_distance, geometry, 2.0 * ell_max,
                           source, mirror)
    n_total = n + n_ghosts
    partners, reverse = find_pairs_and_depth(fields, status, n, n_total, cell_of, order,
                                             source, count, start, partners, reverse_start,
                                             reverse)
    terrain_terms(fields, status, n, surfaces, geometry, physics, rheo_kind)
    sync_ghosts(fields, n, n_total, source, mirror, (H, PF, CS))
    if stress is not None:
        velocity_gradient(n, fields[X], fields[Y], fields[VX], fields[VY], fields[VOL],
                          fields[H], fields[ELL], status, start, count, partners,
                          reverse_start, reverse, fields[DUDX], fields[DUDY], fields[DVDX],
                          fields[DVDY])
        bingham_stresses(fields, status, n, stress)
        sync_ghosts(fields, n, n_total, source, mirror, (SXX, SXY, SYY))
    pair_forces(fields, status, n, start, count, partners, reverse_start, reverse, stress,
                physics[RHO])
    return partners, reverse
