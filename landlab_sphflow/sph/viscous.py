"""The Bingham in-plane stress (eq. 22) over a whole step, by explicit super-time-stepping.

The depth-averaged deviatoric stress diffuses momentum: stepped with the other rates, its
forward-Euler bound dt <= rho l**2 / (8 mu_eff) would set the step (10-20 times below the
CFL step in the paper's dam break). Instead the rate evaluation ends with
:func:`stress_update`: with the positions of the step fixed, the velocities take the
stress's change over the whole step in s stages of the first-order Runge-Kutta-Legendre
scheme (RKL1; Meyer, Balsara and Aslam, 2014, J. Comput. Phys. 257), which is stable for
steps up to (s**2 + s) / 2 times the forward-Euler bound; s follows from the step. Each
stage is one velocity-gradient pass and one stress-divergence pass; the stress is
recomputed from each stage's velocities (the law is nonlinear), its effective viscosity
bounded by the regularisation (``BINGHAM_RATE_FLOOR_FACTOR``), which the bound uses.

The gradient, grad v_I = (1/h_I) sum_J V_J (v_J - v_I) (x) grad W_IJ, is the adjoint of the
divergence, (V_J / rho) (sigma_I / h_I + sigma_J / h_J) . grad W_IJ: the stress's power,
sum_I V_I v_I . a_I = -(1/rho) sum_I V_I sigma_I : grad v_I, is then never positive, and
every stage conserves momentum (pairwise antisymmetric terms; the stage weights sum to 1).
"""
import math

import numpy as np
from numba import njit, prange

from ..layout import CELL_COLUMNS, VISCOSITY, YIELD_STRESS
from ..particles import (
    AX_STRESS,
    AY_STRESS,
    CGNORM,
    CH,
    CINVS,
    CSXX,
    CSXY,
    CSYY,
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
    ENERGY,
    MUEFF,
    PAIR_WORK,
    REMOVED,
    SXX,
    SXY,
    SYY,
    VOL,
    VX,
    VX_STAGE,
    VY,
    VY_STAGE,
    ZX,
    ZY,
    H,
    X,
    Y,
)
from .boundaries import sync_ghosts
from .kernels import SUPPORT, kernel_constants
from .neighbours import copy_rows_by_cell, search_window
from .rates import (
    bingham_depth_averaged_stress,
    kinetic_energy,
    separation,
    stress_pair,
    symmetric_gradient_factor,
)
from .simd import DEPTH_BLOCK, PAIR_ERROR_MODEL, PAIR_FASTMATH, whole_blocks

BINGHAM_RATE_FLOOR_FACTOR = 1.0
"""F: sqrt(I_2D) is floored at tau_y / (2 F mu), so the in-plane viscosity is at most
(1 + F) mu."""
VISCOUS_SAFETY = 0.125
"""C of the forward-Euler bound dt <= C rho l**2 / mu_max of the stress's diffusion."""
VELOCITY_ROWS = np.array([VX, VY])
VELOCITY_ROWS_BY_CELL = np.array([CVX, CVY])
STRESS_ROWS = np.array([SXX, SXY, SYY])
STRESS_ROWS_BY_CELL = np.array([CSXX, CSXY, CSYY])


@njit(cache=True, inline="always")
def largest_viscosity(stress):
    """The bound on the effective viscosity mu_eff of eq. (22) as regularised, (1 + F) mu
    (mu alone without a yield stress)."""
    if stress[YIELD_STRESS] > 0.0:
        return (1.0 + BINGHAM_RATE_FLOOR_FACTOR) * max(stress[VISCOSITY], 1e-12)
    return stress[VISCOSITY]


@njit(cache=True, inline="always")
def stage_count(ratio):
    """Fewest RKL1 stages s with (s**2 + s) / 2 >= ``ratio`` (step / forward-Euler bound)."""
    if not ratio > 1.0:
        return 1
    s = int(math.ceil(0.5 * (math.sqrt(1.0 + 8.0 * ratio) - 1.0)))
    while 0.5 * (s * s + s) < ratio:  # guard the rounding of the root
        s += 1
    return s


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
def velocity_gradient(n, fields, by_cell, status, cell_start, grid, reverse_start, reverse):
    """grad v_I = (1/h_I) sum_J V_J (v_J - v_I) (x) grad W_IJ into rows DUDX .. DVDY: the
    own support over the cell-ordered copy, then the reverse list."""
    grid_cols = int(grid[CELL_COLUMNS])
    cx, cy, cvx, cvy, cvol = by_cell[CX], by_cell[CY], by_cell[CVX], by_cell[CVY], by_cell[CVOL]
    cinvs, cgnorm = by_cell[CINVS], by_cell[CGNORM]
    for i in prange(n):
        if status[i] == REMOVED:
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


@njit(cache=True, parallel=True)
def bingham_stresses(fields, status, n, stress):
    """Depth-averaged Bingham stress of each real particle from its velocity gradient
    (eq. 22, regularised by ``BINGHAM_RATE_FLOOR_FACTOR``)."""
    floor = stress[YIELD_STRESS] / (2.0 * BINGHAM_RATE_FLOOR_FACTOR * max(stress[VISCOSITY], 1e-12))
    for i in prange(n):
        if status[i] == REMOVED:
            continue
        sxx, sxy, syy, mu_eff = bingham_depth_averaged_stress(
            fields[DUDX, i], fields[DUDY, i], fields[DVDX, i], fields[DVDY, i],
            stress[YIELD_STRESS], stress[VISCOSITY], max(floor, 1e-12),
        )
        fields[SXX, i] = sxx
        fields[SXY, i] = sxy
        fields[SYY, i] = syy
        fields[MUEFF, i] = mu_eff


@njit(cache=True, inline="always")
def own_divergence_run(run, particle_i, kernel_i, reach2, rho):
    """The stress divergence of I summed over one run of cell-ordered candidates: ``run`` =
    their (x, y, V, h, 1/support, gradient factor, sigma_xx, sigma_xy, sigma_yy),
    ``particle_i`` = I's (x, y, h, sigma_xx, sigma_xy, sigma_yy), ``kernel_i`` its
    (1/support, gradient factor)."""
    x, y, volume, h, inv_support, gradient_norm, sxx, sxy, syy = run
    x_i, y_i, h_i, sxx_i, sxy_i, syy_i = particle_i
    s_i = (sxx_i, sxy_i, syy_i)
    inv_support_i, gradient_norm_i = kernel_i
    ax = 0.0
    ay = 0.0
    for k in range(len(x)):
        dx, dy, r2 = separation(x_i, y_i, x[k], y[k])
        g = symmetric_gradient_factor(math.sqrt(r2), inv_support_i, gradient_norm_i,
                                      inv_support[k], gradient_norm[k])
        sx, sy = stress_pair(s_i, (sxx[k], sxy[k], syy[k]), h_i, h[k], volume[k], rho, g * dx,
                             g * dy)
        inside = r2 < reach2
        ax += sx if inside else 0.0
        ay += sy if inside else 0.0
    return ax, ay


@njit(cache=True, parallel=True, fastmath=PAIR_FASTMATH, error_model=PAIR_ERROR_MODEL)
def stress_divergence(n, fields, by_cell, status, cell_start, grid, reverse_start, reverse,
                      rho):
    """(1/(rho h)) div(h sigma*) of each real particle (eq. 11, SPH form after eq. 50) into
    rows AX_STRESS, AY_STRESS: the own support, then the reverse list."""
    grid_cols = int(grid[CELL_COLUMNS])
    cx, cy, cvol, ch = by_cell[CX], by_cell[CY], by_cell[CVOL], by_cell[CH]
    cinvs, cgnorm = by_cell[CINVS], by_cell[CGNORM]
    csxx, csxy, csyy = by_cell[CSXX], by_cell[CSXY], by_cell[CSYY]
    for i in prange(n):
        if status[i] == REMOVED:
            continue
        x_i = fields[X, i]
        y_i = fields[Y, i]
        h_i = fields[H, i]
        s_i = (fields[SXX, i], fields[SXY, i], fields[SYY, i])
        inv_support_i, _, gradient_norm_i = kernel_constants(fields[ELL, i])
        reach = SUPPORT * fields[ELL, i]
        row_lo, row_hi, col_lo, col_hi = search_window(x_i, y_i, reach, grid)
        ax = 0.0
        ay = 0.0
        for row in range(row_lo, row_hi + 1):
            first = row * grid_cols
            lo, hi = whole_blocks(cell_start[first + col_lo], cell_start[first + col_hi + 1],
                                  cell_start[first], cell_start[first + grid_cols],
                                  DEPTH_BLOCK)
            px, py = own_divergence_run(
                (cx[lo:hi], cy[lo:hi], cvol[lo:hi], ch[lo:hi], cinvs[lo:hi], cgnorm[lo:hi],
                 csxx[lo:hi], csxy[lo:hi], csyy[lo:hi]), (x_i, y_i, h_i) + s_i,
                (inv_support_i, gradient_norm_i), reach * reach, rho)
            ax += px
            ay += py
        for k in range(reverse_start[i], reverse_start[i + 1]):
            j = reverse[k]
            dx, dy, r2 = separation(x_i, y_i, fields[X, j], fields[Y, j])
            inv_support_j, _, gradient_norm_j = kernel_constants(fields[ELL, j])
            g = symmetric_gradient_factor(math.sqrt(r2), inv_support_i, gradient_norm_i,
                                          inv_support_j, gradient_norm_j)
            px, py = stress_pair(s_i, (fields[SXX, j], fields[SXY, j], fields[SYY, j]), h_i,
                                 fields[H, j], fields[VOL, j], rho, g * dx, g * dy)
            ax += px
            ay += py
        fields[AX_STRESS, i] = ax
        fields[AY_STRESS, i] = ay


@njit(cache=True, parallel=True)
def book_kinetic_energy(fields, status, n, sign):
    """Add ``sign`` times each particle's kinetic energy along the surface to its energy
    budget and pair work: -1 before the stages, +1 after, so the stress's work is booked
    as the change it made (see :func:`~landlab_sphflow.sph.integrator.clamped_kick`)."""
    for i in prange(n):
        if status[i] != REMOVED:
            ke = sign * kinetic_energy(fields[VX, i], fields[VY, i], fields[ZX, i],
                                       fields[ZY, i])
            fields[ENERGY, i] += ke
            fields[PAIR_WORK, i] += ke


@njit(cache=True, parallel=True)
def rkl1_stage(fields, status, n, j, step):
    """Stage j of RKL1: Y_j = mu_j Y_(j-1) + nu_j Y_(j-2) + mu_j w_1 dt L(Y_(j-1)), with
    mu_j = (2j - 1)/j, nu_j = (1 - j)/j (Y_1 = Y_0 + w_1 dt L(Y_0)); ``step`` = w_1 dt.
    Y_(j-1) is in rows VX, VY, Y_(j-2) in VX_STAGE, VY_STAGE, L in AX_STRESS, AY_STRESS."""
    mu = (2.0 * j - 1.0) / j
    nu = (1.0 - j) / j
    for i in prange(n):
        if status[i] == REMOVED:
            continue
        vx = fields[VX, i]
        vy = fields[VY, i]
        if j == 1:
            new_vx = vx + step * fields[AX_STRESS, i]
            new_vy = vy + step * fields[AY_STRESS, i]
        else:
            new_vx = mu * vx + nu * fields[VX_STAGE, i] + mu * step * fields[AX_STRESS, i]
            new_vy = mu * vy + nu * fields[VY_STAGE, i] + mu * step * fields[AY_STRESS, i]
        fields[VX_STAGE, i] = vx
        fields[VY_STAGE, i] = vy
        fields[VX, i] = new_vx
        fields[VY, i] = new_vy


@njit(cache=True)
def explicit_viscous_bound(fields, status, n, stress, rho):
    """The forward-Euler bound of the stress's diffusion, C rho l_min**2 / mu_max."""
    ell_min = np.inf
    for i in range(n):
        if status[i] != REMOVED:
            ell_min = min(ell_min, fields[ELL, i])
    mu_max = largest_viscosity(stress)
    if mu_max <= 0.0:
        return np.inf
    return VISCOUS_SAFETY * rho * ell_min * ell_min / mu_max


@njit(cache=True)
def stress_update(particles, n, n_total, cells, lists, stress, rho, dt):
    """Change the velocities by the in-plane stress over ``dt`` (RKL1, positions fixed).

    ``particles`` and ``lists``: see :mod:`~landlab_sphflow.layout` (mirror ghosts in
    columns ``[n, n_total)``); ``cells`` = ``(cell_start, grid)`` of the step's binning.
    Books the change of kinetic energy as pair work. Returns the stages taken: none with
    ``stress`` None (the law has no in-plane stress: the branch is pruned at compile
    time, so no stress pass is compiled) or ``dt = 0``.
    """
    if stress is None:
        return 0
    if dt <= 0.0:
        return 0
    fields, status, by_cell = particles.fields, particles.status, particles.by_cell
    source, mirror, order = particles.ghost_source, particles.ghost_mirror, particles.order
    cell_start, grid = cells
    reverse_start, reverse = lists.reverse_start, lists.reverse
    stages = stage_count(dt / explicit_viscous_bound(fields, status, n, stress, rho))
    step = 2.0 * dt / (stages * stages + stages)
    binned = cell_start[-1]
    book_kinetic_energy(fields, status, n, -1.0)
    for j in range(1, stages + 1):
        sync_ghosts(fields, n, n_total, source, mirror, VELOCITY_ROWS)
        copy_rows_by_cell(fields, order, binned, by_cell, VELOCITY_ROWS, VELOCITY_ROWS_BY_CELL)
        velocity_gradient(n, fields, by_cell, status, cell_start, grid, reverse_start, reverse)
        bingham_stresses(fields, status, n, stress)
        sync_ghosts(fields, n, n_total, source, mirror, STRESS_ROWS)
        copy_rows_by_cell(fields, order, binned, by_cell, STRESS_ROWS, STRESS_ROWS_BY_CELL)
        stress_divergence(n, fields, by_cell, status, cell_start, grid, reverse_start,
                          reverse, rho)
        rkl1_stage(fields, status, n, j, step)
    book_kinetic_energy(fields, status, n, 1.0)
    return stages
