"""Rate evaluation: everything the model's equations give at the current positions.

Mirror ghosts at walls, the pair search with the SPH depth (form after eq. 50), the terrain
terms (normal gravity, slope gravity, the pore-pressure cap) and the pair forces (pressure,
artificial viscosity; forms after eq. 50), then the Bingham in-plane stress (eq. 22) over
the step (:mod:`.viscous`). :func:`evaluate_rates` runs them in order; the integrator
calls it once a step. Also defines
the layout of the ``physics`` and ``law`` parameter arrays the engine passes around.
"""
import math

import numpy as np
from numba import njit, prange

from ..particles import (
    AX, AY, CCHANGES, CCS, CELL, CGNORM, CH, CINVS, CPF, CS, CVOL, CVX, CVY, CX, CY, ELL, GN,
    H, HWREL, P1, PF, REMOVED, SIGNAL, VOL, VX, VY, X, Y, ZS, ZX, ZY,
)
from ..rheology import FRICTIONAL
from ..terrain import sample_terrain
from .boundaries import make_ghosts, sync_ghosts
from .kernels import SUPPORT, kernel_constants, kernel_w
from .neighbours import (
    bin_particles, copy_rows_by_cell, count_length_changes, partner_capacity,
    reverse_partners, search_window, shares_smoothing_length,
)
from .depth import depth_and_partners, relist_outgrown, reverse_depth
from .rates import (
    artificial_viscosity_pair, normal_gravity, pore_pressure_limit, pressure_coefficient,
    pressure_pair, separation, signal_speed, slope_gravity, symmetric_gradient_factor,
    viscosity_denominator, wave_speed,
)
from .simd import (
    FORCE_BLOCK, PAIR_ERROR_MODEL, PAIR_FASTMATH, SIGNAL_TICK, signal_ticks, whole_blocks,
)
from .viscous import stress_update

# physics: array of scalars passed to the engine (SPEED_LIMIT, DT_FLOOR: the driver's
# limits, see landlab_sphflow.guards; HEAD: g times the top of the released mass, the
# most specific energy a split may give a daughter, see .splitting)
G, RHO, RHO_W, CFL, THRESHOLD, REST_SPEED, STOP_KINETIC, SPEED_LIMIT, DT_FLOOR, HEAD = range(10)
# smoothing-length law ell = ell0 * (V / (area h))**alpha, clipped to [min, max]; and the
# fraction of its own kernel weight each particle's depth leaves out
# (:func:`~landlab_sphflow.sph.kernels.lattice_self_correction`); the area (in seeding
# cells) past which a particle splits, how many times it may and the most particles a run
# may hold (see .splitting)
ELL0, AREA, ALPHA, ELL_MIN, ELL_MAX, SELF_DEPTH, SPLIT_AREA, SPLIT_GENERATIONS, MAX_PARTICLES = (
    range(9))
# fields the pair loops read from the cell-ordered copy, and their rows there
POSITION_ROWS = np.array([X, Y, VOL, ELL])
POSITION_ROWS_BY_CELL = np.array([CX, CY, CVOL, CELL])
FLOW_ROWS = np.array([VX, VY, CS, PF, H])
FLOW_ROWS_BY_CELL = np.array([CVX, CVY, CCS, CPF, CH])
GHOST_FLOW_ROWS = np.array([H, PF, CS])
"""Rows a ghost copies from its source once the depths and terrain terms are known."""


@njit(cache=True, inline="always")
def terrain_terms(fields, i, surfaces, geometry, physics, rheo_kind):
    """Particle i's g_n, pressure coefficient, wave speed and slope gravity.

    With the frictional rheology its basal pore pressure is also capped at liquefaction of
    its current column (it needs the new g_n and depth).
    """
    z, zx, zy, zxx, zxy, zyy = sample_terrain(surfaces, geometry, fields[X, i], fields[Y, i])
    fields[ZS, i] = z
    fields[ZX, i] = zx
    fields[ZY, i] = zy
    c2, g_n = normal_gravity(physics[G], zx, zy, zxx, zxy, zyy, fields[VX, i], fields[VY, i])
    fields[GN, i] = g_n
    # the pressure takes the normal gravity of the plane tangent to the surface: the
    # curvature term of g_n acts on the basal friction, but in the pressure gradient its
    # cell-to-cell changes (the DEM's third derivative) would push the flow
    g_plane = c2 * physics[G]
    fields[PF, i] = pressure_coefficient(c2, g_plane)
    fields[CS, i] = wave_speed(c2, g_plane, fields[H, i])
    fields[AX, i], fields[AY, i] = slope_gravity(g_n, zx, zy)
    if rheo_kind == FRICTIONAL:
        fields[P1, i] = pore_pressure_limit(fields[P1, i], g_n, fields[H, i], physics[RHO],
                                            physics[RHO_W], fields[HWREL, i])


@njit(cache=True, parallel=True, fastmath=PAIR_FASTMATH, error_model=PAIR_ERROR_MODEL)
def reverse_depth_and_terrain(fields, status, n, reverse_start, reverse, surfaces, geometry,
                              physics, rheo_kind, self_depth):
    """Per real particle: the reverse partners' share of its depth and the self-contribution
    correction (``self_depth`` times V_I W(0, l_I)), which complete it, then the terrain
    terms that need it (one pass: one parallel region, the particle's fields read once)."""
    for i in prange(n):
        if status[i] == REMOVED:
            continue
        fields[H, i] += reverse_depth(i, fields[X], fields[Y], fields[VOL], fields[ELL],
                                      reverse_start, reverse)
        fields[H, i] -= self_depth * fields[VOL, i] * kernel_w(0.0, fields[ELL, i])
        terrain_terms(fields, i, surfaces, geometry, physics, rheo_kind)


@njit(cache=True, inline="always")
def pair_acceleration(dx, dy, r2, kernel_i, kernel_j, ell_i, ell_j, dvx, dvy, c_i, c_j,
                      p_i, p_j, h_i, h_j, v_j):
    """Acceleration of I from its pair with J (pressure, artificial viscosity) and their
    signal speed. ``dx, dy, dvx, dvy``: x_IJ and v_IJ; ``kernel_i, kernel_j``: each
    particle's reciprocal support and gradient factor (see
    :func:`~landlab_sphflow.sph.kernels.kernel_constants`); ``p``: p/h**2. Branch-free."""
    ell = 0.5 * (ell_i + ell_j)
    # a coincident pair (the self pair) adds exactly nothing (vr = 0, x_IJ = 0), but the
    # products with 1/r below must stay finite: r is floored at a fraction of the kernel
    # (1e-30 ell, so 1/(denominator r) cannot overflow at any scale), far below any real
    # separation, which therefore keeps its last bit
    r = max(math.sqrt(r2), 1e-30 * ell)
    g = symmetric_gradient_factor(r, kernel_i[0], kernel_i[1], kernel_j[0], kernel_j[1])
    vr = dvx * dx + dvy * dy
    denominator = viscosity_denominator(r2, ell, 0.5 * (h_i + h_j))
    inv_both = 1.0 / (denominator * r)  # one division for the viscosity and the signal speed
    along_gradient = (pressure_pair(p_i, p_j, v_j)
                      + artificial_viscosity_pair(vr, ell, 0.5 * (c_i + c_j), r * inv_both, v_j))
    return (along_gradient * g * dx, along_gradient * g * dy,
            signal_speed(c_i, c_j, vr, denominator * inv_both))


@njit(cache=True, inline="always")
def own_forces_run(x, y, vx, vy, ell, inv_support, gradient_norm, c, p, h, vol, fields, i,
                   reach2):
    """Pair accelerations of particle i and its largest signal speed (in ticks, see
    :func:`~landlab_sphflow.sph.simd.signal_ticks`) over one run of cell-ordered candidates
    within its support (branch-free, so in SIMD lanes).

    ``ell, inv_support, gradient_norm`` None: every candidate of the run shares the
    smoothing length of I (see :func:`~landlab_sphflow.sph.neighbours.shares_smoothing_length`),
    so each pair's kernel is I's own: its constants are not read, and the symmetrised
    gradient needs one kernel (the same values, bit for bit; the branch is pruned at compile
    time, so this is a second loop).
    """
    x_i = fields[X, i]
    y_i = fields[Y, i]
    vx_i = fields[VX, i]
    vy_i = fields[VY, i]
    ell_i = fields[ELL, i]
    inv_support_i, _, gradient_norm_i = kernel_constants(ell_i)
    c_i = fields[CS, i]
    p_i = fields[PF, i]
    h_i = fields[H, i]
    ax = 0.0
    ay = 0.0
    signal = 0
    for k in range(len(x)):
        if ell is None:
            ell_k = ell_i
            kernel_k = (inv_support_i, gradient_norm_i)
        else:
            ell_k = ell[k]
            kernel_k = (inv_support[k], gradient_norm[k])
        dx, dy, r2 = separation(x_i, y_i, x[k], y[k])
        px, py, pair_signal = pair_acceleration(
            dx, dy, r2, (inv_support_i, gradient_norm_i), kernel_k, ell_i, ell_k,
            vx_i - vx[k], vy_i - vy[k], c_i, c[k], p_i, p[k], h_i, h[k], vol[k])
        inside = 1.0 if r2 < reach2 else 0.0  # a factor: a select would need nsz to vectorise
        ax += inside * px
        ay += inside * py
        ticks = signal_ticks(inside * pair_signal)
        signal = ticks if ticks > signal else signal
    return ax, ay, signal


@njit(cache=True, parallel=True, fastmath=PAIR_FASTMATH, error_model=PAIR_ERROR_MODEL)
def pair_forces(fields, by_cell, status, n, cell_start, grid, reverse_start, reverse):
    """Add the pair terms (pressure, artificial viscosity) to the accelerations.

    Partners: the own support, row by row of cells over the cell-ordered copy, then the
    reverse list (see :mod:`~landlab_sphflow.sph.neighbours`). Also records each
    particle's largest pair signal speed (row ``SIGNAL``, rounded up to a whole
    ``SIGNAL_TICK``) for the CFL step.
    """
    grid_cols = int(grid[3])
    cx, cy, cvx, cvy, cell = (by_cell[CX], by_cell[CY], by_cell[CVX], by_cell[CVY],
                              by_cell[CELL])
    cinvs, cgnorm, changes = by_cell[CINVS], by_cell[CGNORM], by_cell[CCHANGES]
    ccs, cpf, ch, cvol = by_cell[CCS], by_cell[CPF], by_cell[CH], by_cell[CVOL]
    for i in prange(n):
        if status[i] == REMOVED:
            continue
        ax = 0.0
        ay = 0.0
        signal = 0
        reach = SUPPORT * fields[ELL, i]
        row_lo, row_hi, col_lo, col_hi = search_window(fields[X, i], fields[Y, i], reach,
                                                       grid)
        for row in range(row_lo, row_hi + 1):
            first = row * grid_cols
            a = cell_start[first + col_lo]
            b = cell_start[first + col_hi + 1]
            lo, hi = whole_blocks(a, b, cell_start[first], cell_start[first + grid_cols],
                                  FORCE_BLOCK)
            if shares_smoothing_length(cell, changes, a, b, fields[ELL, i]):
                px, py, run_signal = own_forces_run(
                    cx[lo:hi], cy[lo:hi], cvx[lo:hi], cvy[lo:hi], None, None, None,
                    ccs[lo:hi], cpf[lo:hi], ch[lo:hi], cvol[lo:hi], fields, i, reach * reach)
            else:
                px, py, run_signal = own_forces_run(
                    cx[lo:hi], cy[lo:hi], cvx[lo:hi], cvy[lo:hi], cell[lo:hi], cinvs[lo:hi],
                    cgnorm[lo:hi], ccs[lo:hi], cpf[lo:hi], ch[lo:hi], cvol[lo:hi], fields, i,
                    reach * reach)
            ax += px
            ay += py
            signal = max(signal, run_signal)
        inv_support_i, _, gradient_norm_i = kernel_constants(fields[ELL, i])
        for k in range(reverse_start[i], reverse_start[i + 1]):
            j = reverse[k]
            dx, dy, r2 = separation(fields[X, i], fields[Y, i], fields[X, j], fields[Y, j])
            inv_support_j, _, gradient_norm_j = kernel_constants(fields[ELL, j])
            px, py, pair_signal = pair_acceleration(
                dx, dy, r2, (inv_support_i, gradient_norm_i), (inv_support_j, gradient_norm_j),
                fields[ELL, i], fields[ELL, j],
                fields[VX, i] - fields[VX, j], fields[VY, i] - fields[VY, j],
                fields[CS, i], fields[CS, j], fields[PF, i], fields[PF, j], fields[H, i],
                fields[H, j], fields[VOL, j])
            ax += px
            ay += py
            signal = max(signal, signal_ticks(pair_signal))
        fields[AX, i] += ax
        fields[AY, i] += ay
        fields[SIGNAL, i] = signal * SIGNAL_TICK


@njit(cache=True)
def find_pairs_and_depth(fields, by_cell, status, n, n_total, cell_of, order, source, count,
                         start, partners, reverse_start, reverse):
    """Bin the particles, copy their positions in cell order, sum the depths over the own
    supports and list every particle's one-sided partners, then turn them round (the
    reverse partners' share of the depth is added by :func:`reverse_depth_and_terrain`).

    Cells are one support of the smallest real smoothing length tall and a quarter of it
    wide (``neighbours.COLUMNS_PER_CELL_HEIGHT``); the one-sided lists that outgrow the
    room laid out for them are listed again in new room
    (:func:`~landlab_sphflow.sph.depth.relist_outgrown`). Returns ``(grid, cell_start,
    partners, reverse)``: the cells, and the list arrays (new larger ones when the lists
    outgrew them; rare). The binning's cell index, at most four cells a particle, is the
    only array a step allocates every time.
    """
    ell_min = np.inf
    for i in range(n):
        if status[i] != REMOVED:
            ell_min = min(ell_min, fields[ELL, i])
    grid, cell_start = bin_particles(fields[X], fields[Y], status, n_total, SUPPORT * ell_min,
                                     cell_of, order)
    copy_rows_by_cell(fields, order, cell_start[-1], by_cell, POSITION_ROWS,
                      POSITION_ROWS_BY_CELL)
    count_length_changes(by_cell, cell_start[-1])
    slots = partner_capacity(count, start, n, n_total, source)
    if slots > len(partners):
        partners = np.empty(slots + slots // 4, dtype=np.int32)
    # cell_of, free once the particles are binned, takes each list's one-sided count
    overflow = depth_and_partners(n_total, n, by_cell, fields[H], status, order, cell_start,
                                  grid, start, count, partners, cell_of)
    if overflow > 0:
        partners = relist_outgrown(n_total, fields, by_cell, order, cell_start, grid, slots,
                                   start, count, partners)
    reverse = reverse_partners(n, n_total, start, count, partners, reverse_start, reverse,
                               cell_of)
    return grid, cell_start, partners, reverse


@njit(cache=True)
def evaluate_rates(fields, by_cell, status, n, cell_of, order, source, mirror, count, start,
                   partners, reverse_start, reverse, kind, wall_distance, surfaces, geometry,
                   physics, law, rheo_kind, rheo, stress, stress_dt):
    """All rates at the current positions (accelerations, depths, signal speeds), then the
    in-plane stress's change of the velocities over ``stress_dt``.

    ``stress`` is the rheology's parameters if it has an in-plane stress (Bingham with eq.
    22), else None: numba then compiles no stress pass at all (branches on None are pruned
    at compile time), which keeps the first compilation of a frictional run short. The
    stress acts through :func:`~landlab_sphflow.sph.viscous.stress_update` (none at
    ``stress_dt = 0``, the set-up). Returns the ``partners`` and ``reverse`` arrays (see
    :func:`find_pairs_and_depth`).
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
    grid, cell_start, partners, reverse = find_pairs_and_depth(
        fields, by_cell, status, n, n_total, cell_of, order, source, count, start, partners,
        reverse_start, reverse)
    reverse_depth_and_terrain(fields, status, n, reverse_start, reverse, surfaces, geometry,
                              physics, rheo_kind, law[SELF_DEPTH])
    sync_ghosts(fields, n, n_total, source, mirror, GHOST_FLOW_ROWS)
    binned = cell_start[-1]
    copy_rows_by_cell(fields, order, binned, by_cell, FLOW_ROWS, FLOW_ROWS_BY_CELL)
    pair_forces(fields, by_cell, status, n, cell_start, grid, reverse_start, reverse)
    if stress is not None and stress_dt > 0.0:
        stress_update(fields, by_cell, status, n, n_total, (source, mirror),
                      (order, cell_start, grid), (reverse_start, reverse), stress,
                      physics[RHO], stress_dt)
    return partners, reverse
