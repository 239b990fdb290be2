"""The rates of the depth-integrated model, one physical term per function.

Notation follows Pastor et al. (2009) and ``docs/physics.md``: particle I carries a volume V_I
(the paper's fictitious mass m_I, eq. 50), a vertical thickness h_I and a horizontal
depth-averaged velocity v_I. c_I**2 = 1 / (1 + |grad Z|**2) is the squared cosine of the
terrain slope and g_n = c**2 (g + v^T H(Z) v) the normal stress per unit vertical thickness
and density, the curvature part being the centripetal V**2/R term of section 2 (it loads
the basal friction; the pressure takes the tangent plane's c**2 g, see docs/physics.md).

All pair terms use the symmetrised kernel W_IJ = (W(r, l_I) + W(r, l_J)) / 2, so the sums
are gathers over neighbours that conserve momentum pairwise. Each pass sums over the
particle's own support, row by row of cells, in branch-free loops over contiguous runs of
a cell-ordered copy of the fields (SIMD, see :mod:`.simd`), then over its reverse list:
the partners whose support alone reaches it (see :mod:`.neighbours`). The passes are in
:mod:`.depth` (the depth, which also lists those partners), :mod:`.forces` (the pair
forces) and :mod:`.viscous` (the in-plane stress).
"""
import math

from numba import njit

from .kernels import kernel_gradient_from, kernel_w_from

ARTIFICIAL_VISCOSITY = 0.5
"""Monaghan's alpha for the artificial viscosity, its linear term (dimensionless)."""
QUADRATIC_VISCOSITY = 2.0
"""Monaghan's beta, the quadratic term on the pair's approach speed (dimensionless): the
term that keeps flows meeting at many times the wave speed from passing through each
other (``tests/test_collision.py``: 1 lets them, 2 does not)."""


@njit(cache=True, inline="always")
def normal_gravity(g, zx, zy, zxx, zxy, zyy, vx, vy):
    """Return ``(c**2, g_n)`` with g_n = c**2 max(g + v^T H v, 0) (eq. 13 and section 2)."""
    c2 = 1.0 / (1.0 + zx * zx + zy * zy)
    centripetal = zxx * vx * vx + 2.0 * zxy * vx * vy + zyy * vy * vy
    return c2, c2 * max(g + centripetal, 0.0)


@njit(cache=True, inline="always")
def vertical_velocity(vx, vy, zx, zy):
    """Vertical velocity of a point moving with horizontal velocity v along the surface,
    grad Z . v."""
    return zx * vx + zy * vy


@njit(cache=True, inline="always")
def surface_speed(vx, vy, zx, zy):
    """Speed along the basal surface, sqrt(|v|**2 + (grad Z . v)**2): the speed of the
    infinite-landslide laws (section 3) and of the hazard fields."""
    w = vertical_velocity(vx, vy, zx, zy)
    return math.sqrt(vx * vx + vy * vy + w * w)


@njit(cache=True, inline="always")
def kinetic_energy(vx, vy, zx, zy):
    """Specific kinetic energy of the motion along the surface, (|v|**2 + (grad Z . v)**2) / 2,
    i.e. v^T M v / 2 with the surface metric M = I + grad Z grad Z^T."""
    w = vertical_velocity(vx, vy, zx, zy)
    return 0.5 * (vx * vx + vy * vy + w * w)


@njit(cache=True, inline="always")
def kick_power(ax, ay, vx, vy, zx, zy):
    """Rate of change of the kinetic energy that a horizontal acceleration a gives a particle
    moving at v, a^T M v (exact over a kick when v is the kick's mean velocity)."""
    return ax * vx + ay * vy + vertical_velocity(ax, ay, zx, zy) * vertical_velocity(
        vx, vy, zx, zy)


@njit(cache=True, inline="always")
def slope_normal_depth(h, zx, zy):
    """Slope-normal thickness h cos(theta) of a vertical thickness h, cos(theta) =
    1 / sqrt(1 + |grad Z|**2) (eq. 13: |N^B| = 1 / cos(theta))."""
    return h / math.sqrt(1.0 + zx * zx + zy * zy)


@njit(cache=True, inline="always")
def slope_gravity(g_n, zx, zy):
    """Horizontal acceleration of gravity along the basal surface, -g_n grad Z (eq. 11, b_i)."""
    return -g_n * zx, -g_n * zy


@njit(cache=True, inline="always")
def held_on_surface(fx, fy, zx, zy):
    """Horizontal acceleration M^-1 f that a horizontal force per unit mass f gives a
    particle held on the basal surface, M = I + grad Z grad Z^T (its kinetic energy is
    v^T M v / 2): f less its part along grad Z that the surface's reaction takes up,
    f - grad Z (grad Z . f) / (1 + |grad Z|**2). The work it does is then f . v, whatever
    the slope."""
    along = (zx * fx + zy * fy) / (1.0 + zx * zx + zy * zy)
    return fx - along * zx, fy - along * zy


@njit(cache=True, inline="always")
def without_slope_gravity(ax, ay, g_n, zx, zy):
    """A stored acceleration (``ax``, ``ay``) less the slope gravity (:func:`slope_gravity`):
    the part from the particles' forces on each other (pressure, stresses, viscosity)."""
    return ax + g_n * zx, ay + g_n * zy


@njit(cache=True, inline="always")
def pressure_coefficient(c2, g_n):
    """p / h**2 per unit density, with p = c**2 g_n h**2 / 2 (the paper's p = b_3 h**2 / 2)."""
    return 0.5 * c2 * g_n


@njit(cache=True, inline="always")
def wave_speed(c2, g_n, h):
    """Horizontal long-wave speed sqrt(c**2 g_n h), the speed used by the CFL limit."""
    return math.sqrt(c2 * g_n * h)


@njit(cache=True, inline="always")
def pressure_pair(p_i, p_j, v_j):
    """Pressure-gradient term of the SPH momentum equation (form after eq. 50).

    Contribution of J to -grad(p)/h at I: -V_J (p_I/h_I**2 + p_J/h_J**2) grad W_IJ; returns
    the factor of grad W_IJ (the pair loop adds the terms along it before multiplying).
    """
    return -v_j * (p_i + p_j)


@njit(cache=True, inline="always")
def softened_square(r2, ell):
    """r**2 + 0.01 l**2: the squared separation in the artificial viscosity's mu_IJ, kept
    away from zero for close pairs."""
    return r2 + 0.01 * ell * ell


@njit(cache=True, inline="always")
def artificial_viscosity_pair(vr, ell, c_mean, inv_h_mean, inv_denominator, inv_r, v_j):
    """Monaghan's artificial viscosity for shocks, written for depth as density.

    Acts only on approaching pairs (``vr`` = v_IJ . x_IJ < 0): Pi_IJ = (-alpha c_IJ mu_IJ
    + beta w_IJ**2) / h_IJ with mu_IJ = l min(vr, 0) / (r**2 + 0.01 l**2) and w_IJ =
    min(vr, 0) / r the approach speed (Monaghan, 1992; the quadratic term on w as in his
    signal-velocity form of 1997, so that it stays bounded for close pairs, where mu_IJ
    grows to 5 w_IJ); contribution -V_J Pi_IJ grad W_IJ, returned as the factor of grad
    W_IJ. ``inv_h_mean`` is 1/h_IJ, ``inv_denominator`` 1 / (:func:`softened_square` h_IJ),
    ``inv_r`` 1/r (the pair loop has them from one division). The
    linear term spreads a bore over a few smoothing lengths; the quadratic one stops two
    flows that meet head-on at many times their wave speed, which the linear term alone
    lets pass through each other. Branch-free (zero for receding pairs through the min).
    """
    approach = min(vr, 0.0)
    w = approach * inv_r
    return v_j * (ARTIFICIAL_VISCOSITY * c_mean * ell * approach * inv_denominator
                  - QUADRATIC_VISCOSITY * w * w * inv_h_mean)


@njit(cache=True, inline="always")
def signal_speed(c_i, c_j, vr, inv_r, ell):
    """Signal speed of a pair, c_I + c_J - min(v_IJ . x_IJ / r, 0) min(1, l / r) (after
    Monaghan, 1997).

    The speed at which information travels between two particles: both wave speeds plus
    their approach speed. Sets the CFL step; a flow moving as a whole at any speed keeps
    the step it has at rest (Lagrangian particles carry no advection limit). The approach
    speed counts once, not Monaghan's three times: a bore overruns the water ahead of it
    at about the speed it comes in with. Within the pair's mean smoothing length ``ell``
    it counts whole, so an approaching pair closes at most 0.6 l in a CFL step (C = 0.3);
    beyond, it counts l / r of itself, so a pair there closes at most 0.6 of its
    separation and never comes nearer than 0.4 l in one step: a fast particle at the edge
    of a resting one's support, where the kernel and the pair's forces are near zero,
    does not set the step of a pair at l. Within l the quadratic viscosity
    (:func:`artificial_viscosity_pair`) stops it.
    ``inv_r`` is 1/r (finite for coincident particles, whose vr = 0 adds no approach speed).
    """
    return c_i + c_j - min(vr, 0.0) * inv_r * min(1.0, ell * inv_r)


@njit(cache=True, inline="always")
def stress_pair(s_i, s_j, h_i, h_j, v_j, rho, dwx, dwy):
    """Depth-averaged deviatoric stress term (1/(rho h)) div(h sigma*) (eq. 11, SPH form after 50).

    Contribution of J: (V_J / rho) (sigma_I/h_I + sigma_J/h_J) . grad W_IJ; ``s_i``,
    ``s_j`` = each one's (sigma_xx, sigma_xy, sigma_yy), (``dwx``, ``dwy``) = grad W_IJ.
    """
    sxx_i, sxy_i, syy_i = s_i
    sxx_j, sxy_j, syy_j = s_j
    axx = sxx_i / h_i + sxx_j / h_j
    axy = sxy_i / h_i + sxy_j / h_j
    ayy = syy_i / h_i + syy_j / h_j
    s = v_j / rho
    return s * (axx * dwx + axy * dwy), s * (axy * dwx + ayy * dwy)


@njit(cache=True, inline="always")
def separation(x_i, y_i, x_j, y_j):
    """``(x_IJ, y_IJ, r**2)``: the separation of I from J and its squared length."""
    dx = x_i - x_j
    dy = y_i - y_j
    return dx, dy, dx * dx + dy * dy


@njit(cache=True, inline="always")
def symmetric_w(r, inv_support_i, w_norm_i, inv_support_j, w_norm_j):
    """W_IJ = (W(r, l_I) + W(r, l_J)) / 2 from both particles' kernel constants
    (:func:`~landlab_sphflow.sph.kernels.kernel_constants`; exactly W(r, l_I) when the
    lengths are equal)."""
    return 0.5 * (kernel_w_from(r, inv_support_i, w_norm_i)
                  + kernel_w_from(r, inv_support_j, w_norm_j))


@njit(cache=True, inline="always")
def symmetric_gradient_factor(r, inv_support_i, gradient_norm_i, inv_support_j,
                              gradient_norm_j):
    """g with grad W_IJ = g x_IJ for the symmetrised kernel (g = (1/r) dW_IJ/dr), from both
    particles' kernel constants."""
    return 0.5 * (kernel_gradient_from(r, inv_support_i, gradient_norm_i)
                  + kernel_gradient_from(r, inv_support_j, gradient_norm_j))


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
