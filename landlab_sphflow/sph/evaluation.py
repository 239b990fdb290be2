"""Rate evaluation: everything the model's equations give at the current positions.

Mirror ghosts at walls, the pair search with the SPH depth (form after eq. 50), the terrain
terms (normal gravity, slope gravity, the pore-pressure cap) and the pair forces (pressure,
artificial viscosity; forms after eq. 50) with the shapes of the columns that may split
(:mod:`.deformation`), then the Bingham in-plane stress (eq. 22) over the step
(:mod:`.viscous`). :func:`evaluate_rates` runs them in order; the integrator calls it once
a step.
"""
import math

import numpy as np
from numba import njit, prange

from ..layout import CELL_COLUMNS, RHO, RHO_W, SELF_DEPTH, G, PairLists
from ..particles import (
    AX,
    AY,
    CCHANGES,
    CCS,
    CELL,
    CGNORM,
    CH,
    CINVS,
    CPF,
    CS,
    CVOL,
    CVX,
    CVY,
    CX,
    CY,
    ELL,
    GN,
    HWREL,
    P1,
    PF,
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
from ..rheology import FRICTIONAL
from ..terrain import sample_terrain
from .boundaries import make_ghosts, sync_ghosts
from .deformation import deform, tracks_shape
from .depth import depth_and_partners, relist_outgrown, reverse_depth
from .kernels import SUPPORT, kernel_constants, kernel_w
from .neighbours import (
    bin_particles,
    copy_rows_by_cell,
    count_length_changes,
    partner_capacity,
    reverse_partners,
    search_window,
    shares_smoothing_length,
)
from .rates import (
    artificial_viscosity_pair,
    held_on_surface,
    normal_gravity,
    pore_pressure_limit,
    pressure_coefficient,
    pressure_pair,
    separation,
    signal_speed,
    slope_gravity,
    softened_square,
    symmetric_gradient_factor,
    wave_speed,
)
from .simd import (
    FORCE_BLOCK,
    PAIR_ERROR_MODEL,
    PAIR_FASTMATH,
    SIGNAL_TICK,
    signal_ticks,
    whole_blocks,
)
from .viscous import stress_update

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
def pair_acceleration(offset, dv, side_i, side_j, v_j):
    """Acceleration of I from its pair with J, the pressure's and the artificial
    viscosity's (before :func:`~landlab_sphflow.sph.rates.held_on_surface`), and their
    signal speed. ``offset`` = (x_IJ, y_IJ, r**2), ``dv`` = v_IJ; ``side_i``, ``side_j`` =
    (1/support, gradient factor, ell, c, p/h**2, h) of each particle (the kernel
    constants: :func:`~landlab_sphflow.sph.kernels.kernel_constants`); ``v_j`` = V_J.
    Returns ``(pressure_x, pressure_y, viscosity_x, viscosity_y, signal, g)``, g the
    gradient factor of the pair's kernel (grad W_IJ = g x_IJ). Branch-free."""
    dx, dy, r2 = offset
    dvx, dvy = dv
    inv_support_i, gradient_norm_i, ell_i, c_i, p_i, h_i = side_i
    inv_support_j, gradient_norm_j, ell_j, c_j, p_j, h_j = side_j
    ell = 0.5 * (ell_i + ell_j)
    # a coincident pair (the self pair) adds exactly nothing (vr = 0, x_IJ = 0), but the
    # products with 1/r below must stay finite: r is floored at a fraction of the kernel
    # (1e-30 ell, so 1/(denominator r) cannot overflow at any scale), far below any real
    # separation, which therefore keeps its last bit
    r = max(math.sqrt(r2), 1e-30 * ell)
    g = symmetric_gradient_factor(r, inv_support_i, gradient_norm_i, inv_support_j,
                                  gradient_norm_j)
    vr = dvx * dx + dvy * dy
    h_mean = 0.5 * (h_i + h_j)
    softened = softened_square(r2, ell)
    # the pair's one division: 1/r, 1/h_IJ and the viscosity's 1/(softened h_IJ) from it
    inv_all = 1.0 / (softened * h_mean * r)
    inv_r = softened * h_mean * inv_all
    pressure = pressure_pair(p_i, p_j, v_j) * g
    viscosity = artificial_viscosity_pair(vr, ell, 0.5 * (c_i + c_j), softened * r * inv_all,
                                          r * inv_all, inv_r, v_j) * g
    return (pressure * dx, pressure * dy, viscosity * dx, viscosity * dy,
            signal_speed(c_i, c_j, vr, inv_r, ell), g)


@njit(cache=True, inline="always")
def particle_side(fields, i):
    """(1/support, gradient factor, ell, c, p/h**2, h) of particle i (see
    :func:`pair_acceleration`)."""
    inv_support, _, gradient_norm = kernel_constants(fields[ELL, i])
    return (inv_support, gradient_norm, fields[ELL, i], fields[CS, i], fields[PF, i],
            fields[H, i])


@njit(cache=True, inline="always")
def own_forces_run(run, lengths, fields, i, reach2, gradient):
    """Pair accelerations of particle i (pressure, then viscosity) and its largest signal
    speed (in ticks, see :func:`~landlab_sphflow.sph.simd.signal_ticks`) over one run of
    cell-ordered candidates within its support (branch-free, so in SIMD lanes), and with
    ``gradient`` True its sum of V_J (v_I - v_J) (x) (x_IJ g) (the velocity gradient, see
    :func:`~landlab_sphflow.sph.deformation.deform`; zeros with ``gradient`` None).
    ``run`` = their (x, y, v_x, v_y, c, p/h**2, h, V), ``lengths`` = their (ell,
    1/support, gradient factor).

    ``lengths`` None: every candidate of the run shares the smoothing length of I (see
    :func:`~landlab_sphflow.sph.neighbours.shares_smoothing_length`), so each pair's kernel
    is I's own: its constants are not read, and the symmetrised gradient needs one kernel
    (the same values, bit for bit). Both branches on None are pruned at compile time: four
    loops, the sums of the velocity gradient only in those of the particles that track
    their shape (a few, with splitting off).
    """
    x, y, vx, vy, c, p, h, vol = run
    x_i = fields[X, i]
    y_i = fields[Y, i]
    vx_i = fields[VX, i]
    vy_i = fields[VY, i]
    side_i = particle_side(fields, i)
    inv_support_i, gradient_norm_i, ell_i = side_i[0], side_i[1], side_i[2]
    ax = 0.0
    ay = 0.0
    bx = 0.0
    by = 0.0
    signal = np.int32(0)
    gxx = 0.0
    gxy = 0.0
    gyx = 0.0
    gyy = 0.0
    for k in range(len(x)):
        if lengths is None:
            side_k = (inv_support_i, gradient_norm_i, ell_i, c[k], p[k], h[k])
        else:
            side_k = (lengths[1][k], lengths[2][k], lengths[0][k], c[k], p[k], h[k])
        offset = separation(x_i, y_i, x[k], y[k])
        dvx = vx_i - vx[k]
        dvy = vy_i - vy[k]
        px, py, qx, qy, pair_signal, g = pair_acceleration(offset, (dvx, dvy), side_i,
                                                           side_k, vol[k])
        inside = 1.0 if offset[2] < reach2 else 0.0  # a factor: a select would need nsz
        ax += inside * px
        ay += inside * py
        bx += inside * qx
        by += inside * qy
        ticks = signal_ticks(inside * pair_signal)
        signal = ticks if ticks > signal else signal
        if gradient is not None:
            weight = inside * vol[k] * g
            gxx += weight * dvx * offset[0]
            gxy += weight * dvx * offset[1]
            gyx += weight * dvy * offset[0]
            gyy += weight * dvy * offset[1]
    return ax, ay, bx, by, signal, (gxx, gxy, gyx, gyy)


@njit(cache=True, parallel=True, fastmath=PAIR_FASTMATH, error_model=PAIR_ERROR_MODEL)
def pair_forces(fields, by_cell, status, n, cells, reverse_lists, shapes):
    """Add the pair terms (pressure, artificial viscosity) to the accelerations, and
    advance the shapes of the columns that may split over the step just taken.

    The viscosity is a horizontal force on a particle held on the surface, so it moves the
    particle by M^-1 of it (:func:`~landlab_sphflow.sph.rates.held_on_surface`) and its
    work, f . v, is a pair's loss whatever the slopes under the two. The pressure is
    already scaled by c**2 (:func:`~landlab_sphflow.sph.rates.pressure_coefficient`).

    ``cells`` = ``(cell_start, grid)`` of the step's binning; partners: the own support,
    row by row of cells over the cell-ordered copy, then the reverse list
    (``reverse_lists`` = ``(reverse_start, reverse)``, see
    :mod:`~landlab_sphflow.sph.neighbours`). Also records each particle's largest pair
    signal speed (row ``SIGNAL``, rounded up to a whole ``SIGNAL_TICK``) for the CFL step.
    ``shapes`` = ``(law, dt)``: the particles that track their shape
    (:func:`~landlab_sphflow.sph.deformation.tracks_shape` with ``law``) have their
    deformation gradient advanced over ``dt`` by their velocity gradient, summed on the
    way (none at ``dt`` = 0).
    """
    cell_start, grid = cells
    reverse_start, reverse = reverse_lists
    law, dt = shapes
    grid_cols = int(grid[CELL_COLUMNS])
    cx, cy, cvx, cvy, cell = (by_cell[CX], by_cell[CY], by_cell[CVX], by_cell[CVY],
                              by_cell[CELL])
    cinvs, cgnorm, changes = by_cell[CINVS], by_cell[CGNORM], by_cell[CCHANGES]
    ccs, cpf, ch, cvol = by_cell[CCS], by_cell[CPF], by_cell[CH], by_cell[CVOL]
    for i in prange(n):
        if status[i] == REMOVED:
            continue
        tracked = dt > 0.0 and tracks_shape(fields, i, law)
        ax = 0.0
        ay = 0.0
        bx = 0.0
        by = 0.0
        signal = np.int32(0)
        sxx = 0.0
        sxy = 0.0
        syx = 0.0
        syy = 0.0
        reach = SUPPORT * fields[ELL, i]
        reach2 = reach * reach
        row_lo, row_hi, col_lo, col_hi = search_window(fields[X, i], fields[Y, i], reach,
                                                       grid)
        for row in range(row_lo, row_hi + 1):
            first = row * grid_cols
            a = cell_start[first + col_lo]
            b = cell_start[first + col_hi + 1]
            lo, hi = whole_blocks(a, b, cell_start[first], cell_start[first + grid_cols],
                                  FORCE_BLOCK)
            run = (cx[lo:hi], cy[lo:hi], cvx[lo:hi], cvy[lo:hi], ccs[lo:hi], cpf[lo:hi],
                   ch[lo:hi], cvol[lo:hi])
            lengths = (cell[lo:hi], cinvs[lo:hi], cgnorm[lo:hi])
            shared = shares_smoothing_length(cell, changes, a, b, fields[ELL, i])
            if shared and tracked:
                sums = own_forces_run(run, None, fields, i, reach2, True)
            elif shared:
                sums = own_forces_run(run, None, fields, i, reach2, None)
            elif tracked:
                sums = own_forces_run(run, lengths, fields, i, reach2, True)
            else:
                sums = own_forces_run(run, lengths, fields, i, reach2, None)
            ax += sums[0]
            ay += sums[1]
            bx += sums[2]
            by += sums[3]
            signal = max(signal, sums[4])
            sxx += sums[5][0]
            sxy += sums[5][1]
            syx += sums[5][2]
            syy += sums[5][3]
        side_i = particle_side(fields, i)
        for k in range(reverse_start[i], reverse_start[i + 1]):
            j = reverse[k]
            offset = separation(fields[X, i], fields[Y, i], fields[X, j], fields[Y, j])
            dvx = fields[VX, i] - fields[VX, j]
            dvy = fields[VY, i] - fields[VY, j]
            px, py, qx, qy, pair_signal, g = pair_acceleration(
                offset, (dvx, dvy), side_i, particle_side(fields, j), fields[VOL, j])
            ax += px
            ay += py
            bx += qx
            by += qy
            signal = max(signal, signal_ticks(pair_signal))
            if tracked:
                weight = fields[VOL, j] * g
                sxx += weight * dvx * offset[0]
                sxy += weight * dvx * offset[1]
                syx += weight * dvy * offset[0]
                syy += weight * dvy * offset[1]
        bx, by = held_on_surface(bx, by, fields[ZX, i], fields[ZY, i])
        fields[PRESSURE_ACCEL, i] = math.sqrt(ax * ax + ay * ay)
        fields[AX, i] += ax + bx
        fields[AY, i] += ay + by
        fields[SIGNAL, i] = signal * SIGNAL_TICK
        if tracked:
            inv_h = -dt / fields[H, i]  # dt L = -(dt / h_I) times the sums
            deform(fields, i, (inv_h * sxx, inv_h * sxy, inv_h * syx, inv_h * syy))


@njit(cache=True)
def find_pairs_and_depth(particles, n, n_total, lists):
    """Bin the particles, copy their positions in cell order, sum the depths over the own
    supports and list every particle's one-sided partners, then turn them round (the
    reverse partners' share of the depth is added by :func:`reverse_depth_and_terrain`).

    Cells are one support of the smallest real smoothing length tall and a quarter of it
    wide (``neighbours.COLUMNS_PER_CELL_HEIGHT``); the one-sided lists that outgrow the
    room laid out for them are listed again in new room
    (:func:`~landlab_sphflow.sph.depth.relist_outgrown`). Returns ``(cells, lists)``:
    ``cells = (cell_start, grid)`` of the binning, and the
    :class:`~landlab_sphflow.layout.PairLists` (with new larger arrays when the lists
    outgrew them; rare). The binning's cell index, at most four cells a particle, is the
    only array a step allocates every time.
    """
    fields, status, by_cell = particles.fields, particles.status, particles.by_cell
    ell_min = np.inf
    for i in range(n):
        if status[i] != REMOVED:
            ell_min = min(ell_min, fields[ELL, i])
    grid, cell_start = bin_particles(fields[X], fields[Y], status, n_total, SUPPORT * ell_min,
                                     particles.cell_of, particles.order)
    copy_rows_by_cell(fields, particles.order, cell_start[-1], by_cell, POSITION_ROWS,
                      POSITION_ROWS_BY_CELL)
    count_length_changes(by_cell, cell_start[-1])
    slots = partner_capacity(lists.count, lists.start, n, n_total, particles.ghost_source)
    partners = lists.partners
    if slots > len(partners):
        partners = np.empty(slots + slots // 4, dtype=np.int32)
    lists = PairLists(lists.count, lists.start, partners, lists.reverse_start, lists.reverse)
    # cell_of, free once the particles are binned, takes each list's one-sided count
    overflow = depth_and_partners(particles, n, n_total, (cell_start, grid), lists)
    if overflow > 0:
        partners = relist_outgrown(n_total, fields, by_cell, particles.order, cell_start,
                                   grid, slots, lists.start, lists.count, partners)
    reverse = reverse_partners(n, n_total, lists.start, lists.count, partners,
                               lists.reverse_start, lists.reverse, particles.cell_of)
    return (cell_start, grid), PairLists(lists.count, lists.start, partners,
                                         lists.reverse_start, reverse)


@njit(cache=True)
def evaluate_rates(particles, n, lists, terrain, parameters, stress_dt):
    """All rates at the current positions (accelerations, depths, signal speeds), the
    change of the shapes of the columns that may split over the step ``stress_dt`` just
    drifted (:func:`pair_forces`), then the in-plane stress's change of the velocities
    over it.

    The arguments are the named structures of :mod:`~landlab_sphflow.layout`.
    ``parameters.stress`` is the rheology's parameters if it has an in-plane stress (Bingham
    with eq. 22), else None: numba then compiles no stress pass at all (branches on None
    are pruned at compile time), which keeps the first compilation of a frictional run
    short. The stress acts through :func:`~landlab_sphflow.sph.viscous.stress_update`
    (none at ``stress_dt = 0``, the set-up). Returns the
    :class:`~landlab_sphflow.layout.PairLists` (see :func:`find_pairs_and_depth`).
    """
    fields, status = particles.fields, particles.status
    source, mirror = particles.ghost_source, particles.ghost_mirror
    physics = parameters.physics
    ell_max = 0.0
    for i in range(n):
        if status[i] != REMOVED:
            ell_max = max(ell_max, fields[ELL, i])
    if ell_max == 0.0:
        return lists
    n_ghosts = make_ghosts(fields, status, n, terrain.kind, terrain.wall_distance,
                           terrain.geometry, 2.0 * ell_max, source, mirror)
    n_total = n + n_ghosts
    cells, lists = find_pairs_and_depth(particles, n, n_total, lists)
    cell_start, grid = cells
    reverse_depth_and_terrain(fields, status, n, lists.reverse_start, lists.reverse,
                              terrain.surfaces, terrain.geometry, physics,
                              parameters.rheo_kind, parameters.law[SELF_DEPTH])
    sync_ghosts(fields, n, n_total, source, mirror, GHOST_FLOW_ROWS)
    copy_rows_by_cell(fields, particles.order, cell_start[-1], particles.by_cell, FLOW_ROWS,
                      FLOW_ROWS_BY_CELL)
    pair_forces(fields, particles.by_cell, status, n, cells,
                (lists.reverse_start, lists.reverse), (parameters.law, stress_dt))
    stress_update(particles, n, n_total, cells, lists, parameters.stress, physics[RHO],
                  stress_dt)
    return lists
