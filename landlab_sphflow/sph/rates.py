"""The rates of the depth-integrated model, one physical term per function.

Notation follows Pastor et al. (2009) and ``DESIGN.md``: particle I carries a volume V_I
(the paper's fictitious mass m_I, eq. 50), a vertical thickness h_I and a horizontal
depth-averaged velocity v_I. c_I**2 = 1 / (1 + |grad Z|**2) is the squared cosine of the
terrain slope and g_n = c**2 (g + v^T H(Z) v) the normal stress per unit vertical thickness
and density, the curvature part being the centripetal V**2/R term of section 2.

All pair terms use the symmetrised kernel W_IJ = (W(r, l_I) + W(r, l_J)) / 2, so the sums
are gathers over neighbours that conserve momentum pairwise. The depth pass finds the pairs
(and lists them, see :mod:`.neighbours`); the later passes run over the lists.
"""
import math

from numba import njit, prange

from .kernels import SUPPORT, kernel_gradient_factor, kernel_w_reciprocal
from ..particles import REMOVED
from .neighbours import partner_index, search_window

PAIR_FASTMATH = {"arcp", "contract"}
"""LLVM may use reciprocals and fused multiply-adds in the pair loops (same code on every
thread, so results stay independent of the thread count)."""
ARTIFICIAL_VISCOSITY = 0.5
"""Monaghan's alpha for the artificial viscosity (dimensionless)."""


@njit(cache=True, inline="always")
def normal_gravity(g, zx, zy, zxx, zxy, zyy, vx, vy):
    """Return ``(c**2, g_n)`` with g_n = c**2 max(g + v^T H v, 0) (eq. 13 and section 2)."""
    c2 = 1.0 / (1.0 + zx * zx + zy * zy)
    centripetal = zxx * vx * vx + 2.0 * zxy * vx * vy + zyy * vy * vy
    return c2, c2 * max(g + centripetal, 0.0)


@njit(cache=True, inline="always")
def slope_gravity(g_n, zx, zy):
    """Horizontal acceleration of gravity along the basal surface, -g_n grad Z (eq. 11, b_i)."""
    return -g_n * zx, -g_n * zy


@njit(cache=True, inline="always")
def pressure_coefficient(c2, g_n):
    """p / h**2 per unit density, with p = c**2 g_n h**2 / 2 (the paper's p = b_3 h**2 / 2)."""
    return 0.5 * c2 * g_n


@njit(cache=True, inline="always")
def wave_speed(c2, g_n, h):
    """Horizontal long-wave speed sqrt(c**2 g_n h), the speed used by the CFL limit."""
    return math.sqrt(c2 * g_n * h)


@njit(cache=True, inline="always")
def pressure_pair(p_i, p_j, v_j, dwx, dwy):
    """Pressure-gradient term of the SPH momentum equation (form after eq. 50).

    Contribution of J to -grad(p)/h at I: -V_J (p_I/h_I**2 + p_J/h_J**2) grad W_IJ.
    """
    s = -v_j * (p_i + p_j)
    return s * dwx, s * dwy


@njit(cache=True, inline="always")
def artificial_viscosity_pair(vr, r2, ell, c_mean, h_mean, v_j, dwx, dwy):
    """Monaghan's artificial viscosity for shocks, written for depth as density.

    Acts only on approaching pairs (``vr`` = v_IJ . x_IJ < 0): Pi_IJ = -alpha c_IJ mu_IJ /
    h_IJ with mu_IJ = l vr / (r**2 + 0.01 l**2); contribution -V_J Pi_IJ grad W_IJ.
    """
    if vr >= 0.0:
        return 0.0, 0.0
    s = v_j * ARTIFICIAL_VISCOSITY * c_mean * ell * vr / ((r2 + 0.01 * ell * ell) * h_mean)
    return s * dwx, s * dwy


@njit(cache=True, inline="always")
def signal_speed(c_i, c_j, vr, r):
    """Signal speed of a pair, c_I + c_J - 3 min(v_IJ . x_IJ / r, 0) (Monaghan, 1997).

    The speed at which information travels between two particles: both wave speeds plus
    three times their approach speed. Sets the CFL step; a flow moving as a whole at any
    speed keeps the step it has at rest (Lagrangian particles carry no advection limit).
    """
    if vr >= 0.0:
        return c_i + c_j
    return c_i + c_j - 3.0 * vr / r


@njit(cache=True, inline="always")
def stress_pair(sxx_i, sxy_i, syy_i, sxx_j, sxy_j, syy_j, h_i, h_j, v_j, rho, dwx, dwy):
    """Depth-averaged deviatoric stress term (1/(rho h)) div(h sigma*) (eq. 11, SPH form after 50).

    Contribution of J: (V_J / rho) (sigma_I/h_I + sigma_J/h_J) . grad W_IJ.
    """
    axx = sxx_i / h_i + sxx_j / h_j
    axy = sxy_i / h_i + sxy_j / h_j
    ayy = syy_i / h_i + syy_j / h_j
    s = v_j / rho
    return s * (axx * dwx + axy * dwy), s * (axy * dwx + ayy * dwy)


@njit(cache=True, inline="always")
def symmetric_w(r, ell_i, ell_j, inv_ell_i):
    """W_IJ = (W(r, l_I) + W(r, l_J)) / 2; one evaluation when the lengths are equal (most
    pairs: smoothing lengths sit at their floor). ``inv_ell_i`` is 1 / l_I."""
    if ell_i == ell_j:
        return kernel_w_reciprocal(r, inv_ell_i)
    return 0.5 * (kernel_w_reciprocal(r, inv_ell_i) + kernel_w_reciprocal(r, 1.0 / ell_j))


@njit(cache=True, inline="always")
def pair_kernel(x_i, y_i, x_j, y_j, ell_i, ell_j, inv_ell_i):
    """Return ``(x_IJ, y_IJ, r, g)`` for a listed pair, grad W_IJ = g (x_IJ, y_IJ) of the
    symmetrised kernel (g = (1/r) dW_IJ/dr); ``inv_ell_i`` is 1 / l_I."""
    dx = x_i - x_j
    dy = y_i - y_j
    r = math.sqrt(dx * dx + dy * dy)
    if ell_i == ell_j:
        return dx, dy, r, kernel_gradient_factor(r, inv_ell_i)
    return dx, dy, r, 0.5 * (kernel_gradient_factor(r, inv_ell_i)
                             + kernel_gradient_factor(r, 1.0 / ell_j))


@njit(cache=True, parallel=True, fastmath=PAIR_FASTMATH)
def depth_and_partners(n_total, n_real, x, y, volume, ell, h, status, order, cell_start,
                       grid, start, count, partners, one_sided):
    """Depth by SPH summation over the own support, and the partner lists, in one pass.

    h_I = sum_J V_J W_IJ (the paper's form after eq. 50) over the particles within the
    support of I (itself included); the partners whose support alone covers I are added by
    :func:`depth_from_reverse`. Each particle, ghosts included, lists its partners (not
    itself) in the slots from ``start[i]``, one-sided ones (beyond the partner's support)
    as ``-1 - j``, and ``count[i]`` is set to their number, ``one_sided[i]`` to the number of
    its one-sided entries on real particles (the first ``n_real``). Returns the number of
    lists that did not fit their slots (then only their first slots are written).
    """
    grid_cols = int(grid[3])
    overflow = 0
    for i in prange(n_total):
        if status[i] == REMOVED:
            count[i] = 0
            one_sided[i] = 0
            continue
        x_i = x[i]
        y_i = y[i]
        ell_i = ell[i]
        inv_ell_i = 1.0 / ell_i
        reach = SUPPORT * ell_i
        row_lo, row_hi, col_lo, col_hi = search_window(x_i, y_i, reach, grid)
        first_slot = start[i]
        room = start[i + 1] - first_slot
        found = 0
        reaching = 0
        acc = 0.0
        for row in range(row_lo, row_hi + 1):
            first = row * grid_cols  # a row of cells is one run of ``order``
            for k in range(cell_start[first + col_lo], cell_start[first + col_hi + 1]):
                j = order[k]
                dx = x_i - x[j]
                dy = y_i - y[j]
                r2 = dx * dx + dy * dy
                if r2 >= reach * reach:
                    continue
                ell_j = ell[j]
                acc += volume[j] * symmetric_w(math.sqrt(r2), ell_i, ell_j, inv_ell_i)
                if j != i:
                    if found < room:
                        reach_j = SUPPORT * ell_j
                        if r2 < reach_j * reach_j:
                            partners[first_slot + found] = j
                        else:
                            partners[first_slot + found] = -1 - j
                            if j < n_real:
                                reaching += 1
                    found += 1
        h[i] = acc
        count[i] = found
        one_sided[i] = reaching
        if found > room:
            overflow += 1
    return overflow


@njit(cache=True, parallel=True, fastmath=PAIR_FASTMATH)
def depth_from_reverse(n_real, x, y, volume, ell, h, reverse_start, reverse):
    """Add to h_I the partners whose support alone covers I (see :func:`depth_and_partners`)."""
    for i in prange(n_real):
        acc = 0.0
        inv_ell_i = 1.0 / ell[i]
        for k in range(reverse_start[i], reverse_start[i + 1]):
            j = reverse[k]
            dx = x[i] - x[j]
            dy = y[i] - y[j]
            acc += volume[j] * symmetric_w(math.sqrt(dx * dx + dy * dy), ell[i], ell[j],
                                           inv_ell_i)
        h[i] += acc


@njit(cache=True, inline="always")
def velocity_gradient_pair(x, y, vx, vy, volume, h, ell, i, j, inv_ell_i):
    """Contribution of J to grad v_I: (V_J/h_J)(v_J - v_I) (x) grad W_IJ, as (du/dx, du/dy,
    dv/dx, dv/dy)."""
    dx, dy, _, g = pair_kernel(x[i], y[i], x[j], y[j], ell[i], ell[j], inv_ell_i)
    s = volume[j] / h[j] * g
    gx = s * dx
    gy = s * dy
    du = vx[j] - vx[i]
    dv = vy[j] - vy[i]
    return du * gx, du * gy, dv * gx, dv * gy


@njit(cache=True, parallel=True)
def velocity_gradient(n_real, x, y, vx, vy, volume, h, ell, status, start, count, partners,
                      reverse_start, reverse, dudx, dudy, dvdx, dvdy):
    """SPH velocity gradient, grad v_I = sum_J (V_J/h_J)(v_J - v_I) (x) grad W_IJ (eq. 24)."""
    for i in prange(n_real):
        if status[i] == REMOVED:
            continue
        a = 0.0
        b = 0.0
        e = 0.0
        f = 0.0
        inv_ell_i = 1.0 / ell[i]
        for k in range(start[i], start[i] + count[i]):
            ga, gb, ge, gf = velocity_gradient_pair(x, y, vx, vy, volume, h, ell, i,
                                                    partner_index(partners[k]), inv_ell_i)
            a += ga
            b += gb
            e += ge
            f += gf
        for k in range(reverse_start[i], reverse_start[i + 1]):
            ga, gb, ge, gf = velocity_gradient_pair(x, y, vx, vy, volume, h, ell, i,
                                                    reverse[k], inv_ell_i)
            a += ga
            b += gb
            e += ge
            f += gf
        dudx[i] = a
        dudy[i] = b
        dvdx[i] = e
        dvdy[i] = f


@njit(cache=True, inline="always")
def bingham_depth_averaged_stress(dudx, dudy, dvdx, dvdy, yield_stress, viscosity, rate_floor):
    """Depth-averaged deviatoric stress of a Bingham fluid (eq. 22), and its viscosity.

    sigma* = (tau_y / sqrt(I_2D) + 2 mu) d with d the in-plane rate of deformation (eq. 24)
    and d_33 = -(d_11 + d_22) (incompressible column). sqrt(I_2D) is floored at
    ``rate_floor`` so the yield part stays a bounded (regularised) viscosity.
    Returns ``(sxx, sxy, syy, mu_eff)`` with sigma* = 2 mu_eff d.
    """
    dxx = dudx
    dyy = dvdy
    dxy = 0.5 * (dudy + dvdx)
    dzz = -(dxx + dyy)
    i2 = 0.5 * (dxx * dxx + dyy * dyy + dzz * dzz) + dxy * dxy
    mu_eff = viscosity + 0.5 * yield_stress / max(math.sqrt(i2), rate_floor)
    return 2.0 * mu_eff * dxx, 2.0 * mu_eff * dxy, 2.0 * mu_eff * dyy, mu_eff


@njit(cache=True, inline="always")
def pore_pressure_decay(p1, b_fact, hw, dt):
    """Basal excess pore pressure after dt of dissipation, dP1/dt = -(B_fact/h_w**2) P1.

    Eqs. (19) and (51) with B_fact = pi**2 c_v / 4, integrated exactly over the step.
    B_fact = 0 is undrained; a dry layer (h_w = 0) carries no pore pressure.
    """
    if b_fact <= 0.0:
        return p1
    if hw * hw <= 0.0:
        return 0.0
    return p1 * math.exp(-b_fact * dt / (hw * hw))


@njit(cache=True, inline="always")
def pore_pressure_limit(p1, g_n, h, rho, rho_w, hw_rel):
    """P1 capped at liquefaction, P1 <= rho g_n h - rho_w g_n h_w (sigma'_b >= 0, eq. 34).

    P1 is carried by each particle as a pressure; when its column thins the overburden
    drops, and an excess pore pressure above the total stress cannot be sustained.
    """
    return min(p1, max(g_n * h * (rho - rho_w * hw_rel), 0.0))
