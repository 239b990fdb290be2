"""Time integration: adaptive step, kick-drift-kick leapfrog, friction clamp, boundaries.

One step (second order, one rate evaluation):

1. half kick with the stored driving acceleration, then the basal resistance reduces the
   speed towards zero within that half step (the friction clamp: resistance never reverses
   the motion, so a mass below its yield state stays exactly at rest);
2. drift, walls and open boundaries, pore-pressure dissipation over the step, entrainment
   of bed material (when enabled);
3. rate evaluation at the new positions (ghosts, cells, depth, smoothing lengths, terrain
   terms, stresses, pair forces) and the next time step;
4. second clamped half kick; then the observers update the node accumulators.

The whole loop runs in numba; the driver calls :func:`advance` in chunks.
"""
import math

import numpy as np
from numba import njit, prange

from ..mapping import observe
from ..particles import (
    AX, AY, CS, DUDX, DUDY, DVDX, DVDY, ELL, FLOWING, GN, H, HWREL, MUEFF, P1, PF, REMOVED,
    RESTING, SIGNAL, SXX, SXY, SYY, VOL, VX, VY, X, XOLD, Y, YOLD,
)
from ..rheology import FRICTIONAL, basal_resistance
from ..terrain import sample_terrain
from .boundaries import MIRROR_X, MIRROR_Y, apply_boundaries, make_ghosts
from .entrainment import entrain
from .kernels import SUPPORT
from .neighbours import (
    bin_particles, partner_capacity, partner_index, reverse_partners, sort_by_cell,
)
from .rates import (
    PAIR_FASTMATH, artificial_viscosity_pair, bingham_depth_averaged_stress, depth_and_partners,
    depth_from_reverse, normal_gravity, pair_kernel, pore_pressure_decay, pore_pressure_limit,
    pressure_coefficient, pressure_pair, signal_speed, slope_gravity, stress_pair,
    velocity_gradient, wave_speed,
)

# physics: array of scalars passed to the engine
G, RHO, RHO_W, CFL, THRESHOLD, REST_SPEED = range(6)
# smoothing-length law ell = ell0 * (V / (area h))**alpha, clipped to [min, max]
ELL0, AREA, ALPHA, ELL_MIN, ELL_MAX = range(5)
MAX_CELLS_PER_STEP = 0.9
"""A particle drifts at most this many grid cells per step (below one: never skips a cell)."""
SORT_INTERVAL = 20
"""Steps between reorderings of the particles by cell (memory locality of the pair loops)."""
BINGHAM_RATE_FLOOR_FACTOR = 1.0
"""The yield part of the Bingham in-plane viscosity is capped at this many times mu."""


@njit(cache=True, inline="always")
def smoothing_length(fields, i, law):
    """ell_I = ell0 (V_I / (A0 h_I))**alpha, clipped: follows the local particle spacing."""
    ratio = fields[VOL, i] / (law[AREA] * fields[H, i])
    return min(max(law[ELL0] * ratio ** law[ALPHA], law[ELL_MIN]), law[ELL_MAX])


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


@njit(cache=True, inline="always")
def particle_time_step(fields, i, physics, stress, cell):
    """Largest stable step for particle i: CFL on its signal speed, force and drift limits.

    CFL: dt <= C ell / (v_sig / 2), v_sig the largest pair signal speed (at rest 2 c, so
    C ell / c). Force: dt <= sqrt(ell / |a|) / 4. Drift: the particle moves at most
    ``MAX_CELLS_PER_STEP`` grid cells, so it never skips a cell (walls are one cell thick)
    and it samples the terrain at every cell it crosses. Viscous (Bingham in-plane
    stress): dt <= rho ell**2 / (8 mu_eff).
    """
    ell = fields[ELL, i]
    signal = max(fields[SIGNAL, i], 2.0 * fields[CS, i]) + 1e-12
    dt = physics[CFL] * ell / (0.5 * signal)
    speed = math.hypot(fields[VX, i], fields[VY, i])
    reach = MAX_CELLS_PER_STEP * cell
    accel = math.hypot(fields[AX, i], fields[AY, i])
    if accel > 0.0:
        dt = min(dt, 0.25 * math.sqrt(ell / accel))
        # the drift uses the kicked speed, at most speed + accel dt / 2
        dt = min(dt, (math.sqrt(speed * speed + 2.0 * accel * reach) - speed) / accel)
    elif speed > 0.0:
        dt = min(dt, reach / speed)
    if stress is not None:
        dt = min(dt, 0.125 * ell * ell * physics[RHO] / fields[MUEFF, i])
    return dt


@njit(cache=True, parallel=True)
def finish_step(fields, status, n, half_dt, physics, rheo_kind, rheo, stress, law, geometry):
    """Second half kick, new smoothing lengths and the next stable step, in one pass.

    After the kick the drift limit sees the speed the next drift starts from. The step is
    a min-reduction (exact in any order, so independent of the thread count). With
    ``half_dt = 0`` (set-up) the kick changes nothing.
    """
    cell = min(geometry[2], geometry[3])
    dt = np.inf
    for i in prange(n):
        if status[i] != REMOVED:
            clamped_kick(fields, i, half_dt, physics, rheo_kind, rheo)
            fields[ELL, i] = smoothing_length(fields, i, law)
            dt = min(dt, particle_time_step(fields, i, physics, stress, cell))
    return dt


@njit(cache=True)
def find_pairs_and_depth(fields, status, n, n_total, cell_of, order, source, count, start,
                         partners, reverse_start, reverse):
    """Bin the particles, list every particle's partners and sum the depths.

    Returns the ``partners`` and ``reverse`` arrays, new larger ones when the lists
    outgrew them (rare; the binning's cell index, at most four cells a particle, is the
    only array a step allocates every time).
    """
    ell_min = np.inf
    for i in range(n):
        if status[i] != REMOVED:
            ell_min = min(ell_min, fields[ELL, i])
    grid, cell_start = bin_particles(fields[X], fields[Y], status, n_total, SUPPORT * ell_min,
                                     cell_of, order)
    fresh = False
    while True:
        slots = partner_capacity(count, start, n, n_total, source, fresh)
        if slots > len(partners):
            partners = np.empty(slots + slots // 4, dtype=np.int32)
        overflow = depth_and_partners(n_total, n, fields[X], fields[Y], fields[VOL],
                                      fields[ELL], fields[H], status, order, cell_start, grid,
                                      start, count, partners, cell_of)
        if overflow == 0:
            break
        fresh = True  # the counts are now those at these positions: the next pass fits
    # cell_of, free once the particles are binned, holds each list's one-sided count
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


@njit(cache=True, inline="always")
def clamped_kick(fields, i, half_dt, physics, rheo_kind, rheo):
    """v += a dt/2, then basal resistance reduces |v| towards zero, never past it."""
    vx = fields[VX, i] + half_dt * fields[AX, i]
    vy = fields[VY, i] + half_dt * fields[AY, i]
    speed = math.hypot(vx, vy)
    resistance = basal_resistance(rheo_kind, rheo, fields[H, i], fields[GN, i],
                                  fields[P1, i], fields[HWREL, i], speed, physics[RHO],
                                  physics[RHO_W], physics[G])
    loss = resistance * half_dt
    if speed <= loss:
        fields[VX, i] = 0.0
        fields[VY, i] = 0.0
    else:
        scale = 1.0 - loss / speed
        fields[VX, i] = vx * scale
        fields[VY, i] = vy * scale


@njit(cache=True, inline="always")
def drift(fields, i, dt, rheo_kind, rheo):
    """x += v dt, and the basal pore pressure dissipates over the step."""
    fields[XOLD, i] = fields[X, i]
    fields[YOLD, i] = fields[Y, i]
    fields[X, i] += dt * fields[VX, i]
    fields[Y, i] += dt * fields[VY, i]
    if rheo_kind == FRICTIONAL:
        fields[P1, i] = pore_pressure_decay(fields[P1, i], rheo[3],
                                            fields[HWREL, i] * fields[H, i], dt)


@njit(cache=True, parallel=True)
def kick_and_drift(fields, status, n, dt, physics, rheo_kind, rheo):
    """First half kick and the drift, in one pass."""
    for i in prange(n):
        if status[i] != REMOVED:
            clamped_kick(fields, i, 0.5 * dt, physics, rheo_kind, rheo)
            drift(fields, i, dt, rheo_kind, rheo)


@njit(cache=True, parallel=True)
def update_status(fields, status, n):
    """Mark particles with zero velocity as resting; returns the largest speed left."""
    fastest = 0.0
    for i in prange(n):
        if status[i] == REMOVED:
            continue
        speed = math.hypot(fields[VX, i], fields[VY, i])
        status[i] = RESTING if speed == 0.0 else FLOWING
        fastest = max(fastest, speed)
    return fastest


@njit(cache=True)
def freeze(fields, status, n):
    """End of an event: every particle left is put at rest."""
    for i in range(n):
        if status[i] != REMOVED:
            fields[VX, i] = 0.0
            fields[VY, i] = 0.0
            status[i] = RESTING


@njit(cache=True)
def advance(fields, status, n, cell_of, order, source, mirror, count, start, partners,
            reverse_start, reverse, kind, wall_distance, surfaces, geometry, physics, law,
            rheo_kind, rheo, stress, t, t_end, dt, max_steps, acc_volume, acc_momentum,
            acc_weights, peak_depth, peak_speed, peak_flux, arrival, touched, stop_at_rest,
            entrainment_coefficient, erodible_volume, eroded_volume):
    """Step until ``t_end``, ``max_steps`` steps or no particles are left.

    With ``stop_at_rest`` the event also ends once no particle is faster than
    ``physics[REST_SPEED]`` (the mass is then frozen at rest); otherwise a mass at rest keeps
    being stepped, held exactly by the friction clamp. Expects the rates of the current state
    to be evaluated (``dt`` is the stable step they gave). Returns
    ``(t, dt, steps, outflow, at_rest, partners, reverse)``, ``at_rest`` true when every
    particle rests, the last two the pair-list arrays (new ones if they grew); ``dt``
    is NaN if a particle position became non-finite (the state is then left as it is).
    With ``entrainment_coefficient`` > 0 the particles erode the bed after each drift
    (:func:`~landlab_sphflow.sph.entrainment.entrain`), booked per node in ``eroded_volume``.
    """
    outflow = 0.0
    steps = 0
    at_rest = False
    while steps < max_steps and t < t_end:
        step = min(dt, t_end - t)
        kick_and_drift(fields, status, n, step, physics, rheo_kind, rheo)
        removed, invalid = apply_boundaries(fields, status, n, kind, geometry)
        outflow += removed
        if invalid > 0:
            return t, np.nan, steps, outflow, False, partners, reverse
        if entrainment_coefficient > 0.0:
            entrain(fields, status, n, kind, geometry, step, entrainment_coefficient,
                    erodible_volume, eroded_volume)
        if steps % SORT_INTERVAL == 0:
            sort_by_cell(fields, status, n, SUPPORT * law[ELL0], cell_of, order, count)
        partners, reverse = evaluate_rates(
            fields, status, n, cell_of, order, source, mirror, count, start, partners,
            reverse_start, reverse, kind, wall_distance, surfaces, geometry, physics, law,
            rheo_kind, rheo, stress)
        dt = finish_step(fields, status, n, 0.5 * step, physics, rheo_kind, rheo, stress, law,
                         geometry)
        t += step
        steps += 1
        fastest = update_status(fields, status, n)
        observe(fields, status, n, kind, geometry, t, physics[THRESHOLD], acc_volume,
                acc_momentum, acc_weights, peak_depth, peak_speed, peak_flux, arrival, touched)
        if stop_at_rest and fastest <= physics[REST_SPEED]:
            freeze(fields, status, n)
            fastest = 0.0
        at_rest = fastest == 0.0
        if (stop_at_rest and at_rest) or not np.isfinite(dt):
            break
    return t, dt, steps, outflow, at_rest, partners, reverse
