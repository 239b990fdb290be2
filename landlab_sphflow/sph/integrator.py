"""Time integration: adaptive step, kick-drift-kick leapfrog, friction clamp, boundaries.

One step (second order, one rate evaluation):

1. half kick with the stored driving acceleration, then the basal resistance reduces the
   speed towards zero within that half step (the friction clamp: resistance never reverses
   the motion, so a mass below its yield state stays exactly at rest);
2. drift, walls and open boundaries, pore-pressure dissipation over the step, entrainment
   of bed material (when enabled);
3. rate evaluation at the new positions (:mod:`.evaluation`: ghosts, cells, depth, terrain
   terms, stresses, pair forces), the smoothing lengths and the next time step;
4. second clamped half kick; then the observers update the node accumulators.

The whole loop runs in numba; the driver calls :func:`advance` in chunks.
"""
import math

import numpy as np
from numba import njit, prange

from ..layout import (
    ALPHA,
    AREA,
    B_FACT,
    CFL,
    DT_FLOOR,
    DX,
    DY,
    ELL0,
    ELL_MAX,
    ELL_MIN,
    KINETIC_NOW,
    KINETIC_PEAK,
    MERGE_AREA,
    REST_SPEED,
    RHO,
    RHO_W,
    SPEED_LIMIT,
    STOP_KINETIC,
    THRESHOLD,
    G,
)
from ..particles import (
    AX,
    AY,
    BASAL_WORK,
    CS,
    ELL,
    ENERGY,
    FLOWING,
    GN,
    HWREL,
    P1,
    PAIR_WORK,
    PRESSURE_ACCEL,
    REMOVED,
    RESTING,
    SIGNAL,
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
from ..rheology import FRICTIONAL, resisted_speed
from .boundaries import apply_boundaries
from .entrainment import entrain
from .evaluation import evaluate_rates
from .kernels import SUPPORT
from .mapping import observe
from .merging import MERGE_INTERVAL, merge_particles
from .neighbours import sort_by_cell
from .rates import (
    kick_power,
    kinetic_energy,
    pore_pressure_decay,
    slope_normal_depth,
    without_slope_gravity,
)
from .simd import magnitude
from .splitting import split_particles

MAX_CELLS_PER_STEP = 0.9
"""A particle drifts at most this many grid cells per step (below one: never skips a cell)."""
SORT_INTERVAL = 20
"""Steps between reorderings of the particles by cell (memory locality of the pair loops)."""


@njit(cache=True, inline="always")
def smoothing_length(fields, i, law):
    """ell_I = ell0 (V_I / (A0 h_I))**alpha, clipped: follows the local particle spacing."""
    ratio = fields[VOL, i] / (law[AREA] * fields[H, i])
    if law[ALPHA] == 0.5:  # the default exponent: a square root, not a power function
        ratio = math.sqrt(ratio)
    elif law[ALPHA] != 1.0:
        ratio = ratio ** law[ALPHA]
    return min(max(law[ELL0] * ratio, law[ELL_MIN]), law[ELL_MAX])


@njit(cache=True, inline="always")
def particle_time_step(fields, i, physics, cell):
    """Largest stable step for particle i: CFL on its signal speed, force and drift limits.

    CFL: dt <= C ell / (v_sig / 2), v_sig the largest pair signal speed (at rest 2 c, so
    C ell / c). Force: dt <= sqrt(ell / |a_p|) / 4, a_p the pressure acceleration from
    the particle's pairs (row ``PRESSURE_ACCEL``). The artificial viscosity is a drag on
    the approach speed, whose stability the CFL limit holds through the approach term of
    the signal speed (:func:`~landlab_sphflow.sph.rates.signal_speed`); the slope gravity,
    up to several g where a fast flow turns through a gully, is the terrain's and is
    followed by the drift limit.
    Drift: the particle moves at most ``MAX_CELLS_PER_STEP`` grid cells, so it never skips
    a cell (walls are one cell thick) and it samples the terrain at every cell it crosses.
    The Bingham in-plane stress sets no limit: it takes its own stages over the step
    (:mod:`.viscous`).
    """
    ell = fields[ELL, i]
    signal = max(fields[SIGNAL, i], 2.0 * fields[CS, i]) + 1e-12
    dt = physics[CFL] * ell / (0.5 * signal)
    speed = magnitude(fields[VX, i], fields[VY, i])
    reach = MAX_CELLS_PER_STEP * cell
    pressure_accel = fields[PRESSURE_ACCEL, i]
    if pressure_accel > 0.0:
        dt = min(dt, 0.25 * math.sqrt(ell / pressure_accel))
    accel = magnitude(fields[AX, i], fields[AY, i])
    if accel > 0.0:
        # the drift uses the kicked speed, at most speed + accel dt / 2: the root of
        # speed dt + accel dt**2 / 2 = reach, written without cancellation (a fast particle
        # with a tiny acceleration would otherwise get dt = 0)
        dt = min(dt, 2.0 * reach / (math.sqrt(speed * speed + 2.0 * accel * reach) + speed))
    elif speed > 0.0:
        dt = min(dt, reach / speed)
    return dt


@njit(cache=True, parallel=True)
def finish_step(fields, status, n, half_dt, physics, rheo_kind, rheo, law, geometry):
    """Second half kick, the energy-consistent speed, new smoothing lengths, the next stable
    step and the particles' status, in one pass.

    After the kick the drift limit sees the speed the next drift starts from, and a
    particle the clamp stopped is marked resting (:func:`particle_status`). Returns ``(dt,
    fastest)``: the step, a min-reduction, and the largest speed, a max-reduction (both
    exact in any order, so independent of the thread count). With ``half_dt = 0``
    (set-up) the kick changes nothing, the energy budget is set from the state and the
    status is left as it is.
    """
    cell = min(geometry[DX], geometry[DY])
    dt = np.inf
    fastest = 0.0
    for i in prange(n):
        if status[i] != REMOVED:
            if half_dt > 0.0:
                clamped_kick(fields, i, half_dt, physics, rheo_kind, rheo)
                energy_consistent_speed(fields, i, physics[G])
            else:
                fields[ENERGY, i] = (physics[G] * fields[ZS, i]
                                     + kinetic_energy(fields[VX, i], fields[VY, i],
                                                      fields[ZX, i], fields[ZY, i]))
            fields[ELL, i] = smoothing_length(fields, i, law)
            dt = min(dt, particle_time_step(fields, i, physics, cell))
            speed = magnitude(fields[VX, i], fields[VY, i])
            if half_dt > 0.0:
                status[i] = particle_status(speed)
            fastest = max(fastest, speed)
    return dt, fastest


@njit(cache=True, inline="always")
def energy_consistent_speed(fields, i, g):
    """Set the speed so that the kinetic energy along the surface is the particle's budget
    less its potential energy at its new position, keeping the direction of motion.

    The budget E = g Z + v^T M v / 2 changes only by the work of the pair forces and of the
    basal resistance (:func:`clamped_kick`); the terrain's own terms (slope gravity and the
    curvature in g_n) only steer. The work of gravity is then exactly -g dZ with Z the
    surface the particle stands on, so no particle gains energy from the sampling of a
    rough DEM (its gradient and Hessian are not those of the bilinear surface between
    nodes) or at a slope break. A particle at rest takes its potential energy as budget;
    one whose budget lies below it stops until it has slid down to it.
    """
    kinetic = kinetic_energy(fields[VX, i], fields[VY, i], fields[ZX, i], fields[ZY, i])
    if kinetic == 0.0:
        fields[ENERGY, i] = g * fields[ZS, i]
        return
    available = fields[ENERGY, i] - g * fields[ZS, i]
    if available <= 0.0:
        fields[VX, i] = 0.0
        fields[VY, i] = 0.0
        return
    scale = math.sqrt(available / kinetic)
    fields[VX, i] *= scale
    fields[VY, i] *= scale


@njit(cache=True, inline="always")
def particle_status(speed):
    """RESTING if the particle stands still (the friction clamp stopped it), else FLOWING."""
    return RESTING if speed == 0.0 else FLOWING


@njit(cache=True, inline="always")
def clamped_kick(fields, i, half_dt, physics, rheo_kind, rheo):
    """v += a dt/2, then basal resistance reduces |v| towards zero, never past it
    (:func:`~landlab_sphflow.rheology.resisted_speed`).

    Books in the particle's energy budget the work of the pair forces (a less the terrain's
    slope gravity) and of the resistance, each as its velocity change times M at the kick's
    mean velocity: the three parts then add up to the kick's change of kinetic energy
    exactly, and the terrain's part is the one the potential energy pays for.
    """
    zx = fields[ZX, i]
    zy = fields[ZY, i]
    vx0 = fields[VX, i]
    vy0 = fields[VY, i]
    vx = vx0 + half_dt * fields[AX, i]
    vy = vy0 + half_dt * fields[AY, i]
    speed = magnitude(vx, vy)
    scale = 0.0
    if speed > 0.0:
        h = fields[H, i]
        along = math.sqrt(2.0 * kinetic_energy(vx, vy, zx, zy)) / speed
        column = (h, slope_normal_depth(h, zx, zy), fields[GN, i], fields[P1, i],
                  fields[HWREL, i])
        scale = resisted_speed(rheo_kind, rheo, speed, along, column, half_dt,
                               (physics[RHO], physics[RHO_W], physics[G])) / speed
    mean_vx = 0.5 * (vx0 + scale * vx)
    mean_vy = 0.5 * (vy0 + scale * vy)
    pair_ax, pair_ay = without_slope_gravity(fields[AX, i], fields[AY, i], fields[GN, i],
                                             zx, zy)
    pair_work = half_dt * kick_power(pair_ax, pair_ay, mean_vx, mean_vy, zx, zy)
    basal_work = kick_power((scale - 1.0) * vx, (scale - 1.0) * vy, mean_vx, mean_vy, zx, zy)
    fields[ENERGY, i] += pair_work + basal_work
    fields[PAIR_WORK, i] += pair_work
    fields[BASAL_WORK, i] += basal_work
    fields[VX, i] = scale * vx
    fields[VY, i] = scale * vy


@njit(cache=True, inline="always")
def drift(fields, i, dt, rheo_kind, rheo):
    """x += v dt, and the basal pore pressure dissipates over the step."""
    fields[XOLD, i] = fields[X, i]
    fields[YOLD, i] = fields[Y, i]
    fields[X, i] += dt * fields[VX, i]
    fields[Y, i] += dt * fields[VY, i]
    if rheo_kind == FRICTIONAL:
        fields[P1, i] = pore_pressure_decay(fields[P1, i], rheo[B_FACT],
                                            fields[HWREL, i] * fields[H, i], dt)


@njit(cache=True, parallel=True)
def kick_and_drift(fields, status, n, dt, physics, rheo_kind, rheo):
    """First half kick and the drift, in one pass."""
    for i in prange(n):
        if status[i] != REMOVED:
            clamped_kick(fields, i, 0.5 * dt, physics, rheo_kind, rheo)
            drift(fields, i, dt, rheo_kind, rheo)


@njit(cache=True)
def freeze(fields, status, n, g):
    """End of an event: every particle left is put at rest."""
    for i in range(n):
        if status[i] != REMOVED:
            fields[VX, i] = 0.0
            fields[VY, i] = 0.0
            fields[ENERGY, i] = g * fields[ZS, i]
            status[i] = RESTING


@njit(cache=True)
def kinetic_energy_total(fields, status, n):
    """Sum of V |v_3D|**2 / 2 over the particles in the domain (serial: the same sum on any
    thread count)."""
    total = 0.0
    for i in range(n):
        if status[i] != REMOVED:
            total += fields[VOL, i] * kinetic_energy(fields[VX, i], fields[VY, i],
                                                     fields[ZX, i], fields[ZY, i])
    return total


@njit(cache=True)
def advance(particles, n, next_id, lists, terrain, parameters, accumulators, erosion, clock):
    """Step from ``clock.t`` until ``clock.t_end``, ``clock.max_steps`` steps or no
    particles are left.

    The arguments are the named structures of :mod:`~landlab_sphflow.layout`. With
    ``clock.stop_at_rest`` the event also ends once no particle is faster than
    ``physics[REST_SPEED]``, or once the kinetic energy of the mass has fallen to
    ``physics[STOP_KINETIC]`` times its peak over the event (the mass is then frozen at
    rest); otherwise a mass at rest keeps being stepped, held exactly by the friction
    clamp. ``accumulators.kinetic`` holds ``[peak, now]`` of that energy (m**5/s**2)
    across calls. Expects the rates of the current state to be evaluated (``clock.dt`` is
    the stable step they gave). Returns ``(t, dt, steps, outflow, at_rest, lists, n,
    next_id)``: ``at_rest`` true when every particle rests, ``lists`` the pair lists (new
    arrays if they grew), ``n`` and ``next_id`` the particle count and next free id after
    the splits of :mod:`.splitting` (the arrays have room for ``law[MAX_PARTICLES]``);
    ``dt`` is NaN if a particle position became non-finite (the state is then left as it
    is). A step faster than ``physics[SPEED_LIMIT]`` or that leaves a step below
    ``physics[DT_FLOOR]`` ends the call too. With ``erosion.coefficient`` > 0 the particles
    erode the bed after each drift (:func:`~landlab_sphflow.sph.entrainment.entrain`).
    """
    fields, status = particles.fields, particles.status
    physics, law = parameters.physics, parameters.law
    rheo_kind, rheo = parameters.rheo_kind, parameters.rheo
    kind, geometry = terrain.kind, terrain.geometry
    kinetic = accumulators.kinetic
    t, dt = clock.t, clock.dt
    outflow = 0.0
    steps = 0
    at_rest = False
    cell = min(geometry[DX], geometry[DY])
    while steps < clock.max_steps and t < clock.t_end:
        step = min(dt, clock.t_end - t)
        kick_and_drift(fields, status, n, step, physics, rheo_kind, rheo)
        removed, invalid = apply_boundaries(fields, status, n, kind, geometry)
        outflow += removed
        if invalid > 0:
            return t, np.nan, steps, outflow, False, lists, n, next_id
        if erosion.coefficient > 0.0:
            entrain(fields, status, n, kind, geometry, step, erosion.coefficient,
                    erosion.erodible_volume, erosion.eroded_volume)
        if steps % SORT_INTERVAL == 0:
            sort_by_cell(fields, status, n, SUPPORT * law[ELL0], particles.cell_of,
                         particles.order, lists.count)
        lists = evaluate_rates(particles, n, lists, terrain, parameters, step)
        dt, fastest = finish_step(fields, status, n, 0.5 * step, physics, rheo_kind, rheo,
                                  law, geometry)
        t += step
        steps += 1
        observe(fields, status, n, terrain, t, physics[THRESHOLD], accumulators)
        kinetic[KINETIC_NOW] = kinetic_energy_total(fields, status, n)
        kinetic[KINETIC_PEAK] = max(kinetic[KINETIC_PEAK], kinetic[KINETIC_NOW])
        if clock.stop_at_rest and (
                fastest <= physics[REST_SPEED]
                or kinetic[KINETIC_NOW] <= physics[STOP_KINETIC] * kinetic[KINETIC_PEAK]):
            freeze(fields, status, n, physics[G])
            fastest = 0.0
        at_rest = fastest == 0.0
        if (clock.stop_at_rest and at_rest) or not np.isfinite(dt):
            break
        if fastest > physics[SPEED_LIMIT] or dt < physics[DT_FLOOR]:
            break  # a limit of the driver (landlab_sphflow.guards), which tells the cause
        n_before = n
        n, next_id = split_particles(fields, status, n, kind, terrain.surfaces, geometry, law,
                                     physics, next_id)
        for d in range(n_before, n):  # a family shares its step: the daughters' is smaller
            dt = min(dt, particle_time_step(fields, d, physics, cell))
        if law[MERGE_AREA] > 0.0 and (clock.step + steps) % MERGE_INTERVAL == 0:
            for i in merge_particles(fields, status, n, kind, terrain.surfaces, geometry, law,
                                     physics):
                dt = min(dt, particle_time_step(fields, i, physics, cell))
    return t, dt, steps, outflow, at_rest, lists, n, next_id
