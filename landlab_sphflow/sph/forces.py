"""The pair forces: pressure and artificial viscosity (forms after eq. 50), summed per
particle over its own support and its reverse list, with the velocity gradient of the
columns that may split on the way (:mod:`.deformation`).

Each particle sums over the cells within its support, row by row, in branch-free loops
over contiguous runs of the cell-ordered copy (SIMD, see :mod:`.simd`), then over the
partners whose support alone reaches it (see :mod:`.neighbours`).
"""
import math

import numpy as np
from numba import njit, prange

from ..layout import CELL_COLUMNS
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
    PF,
    PRESSURE_ACCEL,
    REMOVED,
    SIGNAL,
    VOL,
    VX,
    VY,
    ZX,
    ZY,
    H,
    X,
    Y,
)
from .deformation import deform, tracks_shape
from .kernels import SUPPORT, kernel_constants
from .neighbours import search_window, shares_smoothing_length
from .rates import (
    artificial_viscosity_pair,
    held_on_surface,
    pressure_pair,
    separation,
    signal_speed,
    softened_square,
    symmetric_gradient_factor,
)
from .simd import (
    FORCE_BLOCK,
    PAIR_ERROR_MODEL,
    PAIR_FASTMATH,
    SIGNAL_TICK,
    signal_ticks,
    whole_blocks,
)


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
