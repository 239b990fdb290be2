"""The SPH velocity gradient, grad v_I = (1/h_I) sum_J V_J (v_J - v_I) (x) grad W_IJ.

The rate of deformation of the Bingham in-plane stress (eq. 24, :mod:`.viscous`) and the
stretch that advances a column's shape (:mod:`.deformation`) both come from it. The sum
runs over the particle's own support, row by row of cells over the cell-ordered copy, then
over its reverse list (see :mod:`.neighbours`).
"""
import math

from numba import njit, prange

from ..layout import CELL_COLUMNS
from ..particles import (
    CGNORM,
    CINVS,
    CVOL,
    CVX,
    CVY,
    CX,
    CY,
    DUDX,
    DUDY,
    DVDX,
    DVDY,
    ELL,
    GENERATION,
    REMOVED,
    VOL,
    VX,
    VY,
    H,
    X,
    Y,
)
from .kernels import SUPPORT, kernel_constants
from .neighbours import search_window
from .rates import separation, symmetric_gradient_factor
from .simd import DEPTH_BLOCK, PAIR_ERROR_MODEL, PAIR_FASTMATH, whole_blocks


@njit(cache=True, inline="always")
def selected(fields, i, selection):
    """True if particle i is in ``selection`` = ``(least volume, generation cap)``: V_I at
    least the volume, its generation (splits of its line) below the cap."""
    least_volume, generation_cap = selection
    return fields[VOL, i] >= least_volume and fields[GENERATION, i] < generation_cap


@njit(cache=True, inline="always")
def gradient_pair(dx, dy, r, kernel_i, kernel_j, du, dv, volume_j):
    """Contribution of J to h_I grad v_I: V_J (v_J - v_I) (x) grad W_IJ, as (du/dx, du/dy,
    dv/dx, dv/dy); ``du, dv`` = v_J - v_I (eq. 24's rate of deformation from it), ``kernel_i``
    and ``kernel_j`` each one's (1/support, gradient factor)."""
    s = volume_j * symmetric_gradient_factor(r, kernel_i[0], kernel_i[1], kernel_j[0],
                                             kernel_j[1])
    return du * s * dx, du * s * dy, dv * s * dx, dv * s * dy


@njit(cache=True, inline="always")
def own_gradient_run(run, particle_i, kernel_i, reach2):
    """h_I grad v_I summed over one run of cell-ordered candidates within the support of I:
    ``run`` = their (x, y, v_x, v_y, V, 1/support, gradient factor), ``particle_i`` = I's
    (x, y, v_x, v_y), ``kernel_i`` its (1/support, gradient factor)."""
    x, y, vx, vy, volume, inv_support, gradient_norm = run
    x_i, y_i, vx_i, vy_i = particle_i
    a = 0.0
    b = 0.0
    e = 0.0
    f = 0.0
    for k in range(len(x)):
        dx, dy, r2 = separation(x_i, y_i, x[k], y[k])
        ga, gb, ge, gf = gradient_pair(dx, dy, math.sqrt(r2), kernel_i,
                                       (inv_support[k], gradient_norm[k]), vx[k] - vx_i,
                                       vy[k] - vy_i, volume[k])
        inside = r2 < reach2
        a += ga if inside else 0.0
        b += gb if inside else 0.0
        e += ge if inside else 0.0
        f += gf if inside else 0.0
    return a, b, e, f


@njit(cache=True, parallel=True, fastmath=PAIR_FASTMATH, error_model=PAIR_ERROR_MODEL)
def velocity_gradient(n, fields, by_cell, status, cells, reverse_lists, selection):
    """grad v_I = (1/h_I) sum_J V_J (v_J - v_I) (x) grad W_IJ into rows DUDX .. DVDY: the
    own support over the cell-ordered copy, then the reverse list.

    ``cells`` = ``(cell_start, grid)`` of the step's binning, ``reverse_lists`` =
    ``(reverse_start, reverse)``. Only the particles that ``selection`` = ``(least volume,
    generation cap)`` takes are summed (V_I >= the least volume, a generation below the
    cap; ``(0, inf)``: all), the others' rows are left as they are: the columns' shapes
    need the gradient of the few particles that may split
    (:func:`~landlab_sphflow.sph.deformation.tracks_shape`), the Bingham stress that of
    every particle.
    """
    cell_start, grid = cells
    reverse_start, reverse = reverse_lists
    grid_cols = int(grid[CELL_COLUMNS])
    cx, cy, cvx, cvy, cvol = by_cell[CX], by_cell[CY], by_cell[CVX], by_cell[CVY], by_cell[CVOL]
    cinvs, cgnorm = by_cell[CINVS], by_cell[CGNORM]
    for i in prange(n):
        if status[i] == REMOVED or not selected(fields, i, selection):
            continue
        x_i = fields[X, i]
        y_i = fields[Y, i]
        vx_i = fields[VX, i]
        vy_i = fields[VY, i]
        inv_support_i, _, gradient_norm_i = kernel_constants(fields[ELL, i])
        reach = SUPPORT * fields[ELL, i]
        row_lo, row_hi, col_lo, col_hi = search_window(x_i, y_i, reach, grid)
        a = 0.0
        b = 0.0
        e = 0.0
        f = 0.0
        for row in range(row_lo, row_hi + 1):
            first = row * grid_cols
            lo, hi = whole_blocks(cell_start[first + col_lo], cell_start[first + col_hi + 1],
                                  cell_start[first], cell_start[first + grid_cols],
                                  DEPTH_BLOCK)
            ga, gb, ge, gf = own_gradient_run(
                (cx[lo:hi], cy[lo:hi], cvx[lo:hi], cvy[lo:hi], cvol[lo:hi], cinvs[lo:hi],
                 cgnorm[lo:hi]), (x_i, y_i, vx_i, vy_i), (inv_support_i, gradient_norm_i),
                reach * reach)
            a += ga
            b += gb
            e += ge
            f += gf
        for k in range(reverse_start[i], reverse_start[i + 1]):
            j = reverse[k]
            dx, dy, r2 = separation(x_i, y_i, fields[X, j], fields[Y, j])
            inv_support_j, _, gradient_norm_j = kernel_constants(fields[ELL, j])
            ga, gb, ge, gf = gradient_pair(
                dx, dy, math.sqrt(r2), (inv_support_i, gradient_norm_i),
                (inv_support_j, gradient_norm_j), fields[VX, j] - vx_i, fields[VY, j] - vy_i,
                fields[VOL, j])
            a += ga
            b += gb
            e += ge
            f += gf
        inv_h = 1.0 / fields[H, i]
        fields[DUDX, i] = a * inv_h
        fields[DUDY, i] = b * inv_h
        fields[DVDX, i] = e * inv_h
        fields[DVDY, i] = f * inv_h
