"""Rheologies: parameter dataclasses that validate themselves, and their basal stresses.

Each law gives the basal resistance as a deceleration magnitude ``tau_b / (rho h)`` (m/s**2)
acting against the velocity, as the infinite landslide defines it (speed along the surface,
slope-normal depth); the integrator applies it over each half kick
(:func:`resisted_speed`), so it can stop a particle but never reverse it. Units are SI
throughout.
"""
import math
import numbers
from dataclasses import dataclass

import numpy as np
from numba import njit

from .layout import QUADRATIC, TAN_BASAL, VISCOSITY, VOELLMY_MU, VOELLMY_XI, YIELD_STRESS

FRICTIONAL = 0
BINGHAM = 1
VOELLMY = 2


def _check(law, name, low=None, high=None, low_open=False):
    """Check the number ``law.name`` and store it as a float (the dataclasses are frozen)."""
    value = getattr(law, name)
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a number, got {value!r}")
    value = float(value)
    object.__setattr__(law, name, value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if low is not None and (value < low or (low_open and value == low)):
        bound = ">" if low_open else ">="
        raise ValueError(f"{name} must be {bound} {low}, got {value!r}")
    if high is not None and value > high:
        raise ValueError(f"{name} must be <= {high}, got {value!r}")
    return value


@dataclass(frozen=True)
class Frictional:
    """Frictional (Coulomb) fluid with basal pore pressure (section 3.2, eqs. 31-34).

    Parameters
    ----------
    tan_phi : float
        Tangent of the friction angle of the flowing soil (Table I's tan phi).
    tan_delta : float, optional
        Tangent of the basal friction angle; the basal friction is
        min(tan_delta, tan_phi) (eq. 33). Defaults to ``tan_phi``.
    pw_rel : float
        Initial basal excess pore pressure relative to the effective overburden, in [0, 1]
        (Table I's p_w^rel; 1 is liquefaction).
    hw_rel : float
        Thickness of the basal saturated layer relative to the flow depth, in [0, 1]
        (Table I's h_w^rel; 0 is dry material, which then carries no pore pressure).
    b_fact : float
        Consolidation factor B_fact = pi**2 c_v / 4 in m**2/s (0: undrained).

    Examples
    --------
    >>> from landlab_sphflow import Frictional
    >>> Frictional(tan_phi=0.4, pw_rel=1.0, hw_rel=0.25, b_fact=0.011).tan_basal
    0.4
    >>> Frictional(tan_phi=-0.1)
    Traceback (most recent call last):
    ...
    ValueError: tan_phi must be >= 0.0, got -0.1
    >>> Frictional(tan_phi="0.3")
    Traceback (most recent call last):
    ...
    ValueError: tan_phi must be a number, got '0.3'
    """

    kinetic_stop_fraction = 0.01
    """SPHRunout's default ``stop_kinetic_fraction`` for this law (AvaFrame's criterion)."""

    tan_phi: float
    tan_delta: float | None = None
    pw_rel: float = 0.0
    hw_rel: float = 0.0
    b_fact: float = 0.0

    def __post_init__(self):
        _check(self, "tan_phi", low=0.0)
        if self.tan_delta is not None:
            _check(self, "tan_delta", low=0.0)
        _check(self, "pw_rel", low=0.0, high=1.0)
        _check(self, "hw_rel", low=0.0, high=1.0)
        _check(self, "b_fact", low=0.0)

    @property
    def tan_basal(self):
        """Basal friction tan(phi_b) = min(tan delta, tan phi) (eq. 33)."""
        if self.tan_delta is None:
            return float(self.tan_phi)
        return float(min(self.tan_delta, self.tan_phi))

    def engine_parameters(self):
        # at layout.TAN_BASAL, HW_REL, PW_REL, B_FACT
        return FRICTIONAL, np.array(
            [self.tan_basal, self.hw_rel, self.pw_rel, self.b_fact], dtype=np.float64
        )


@dataclass(frozen=True)
class Bingham:
    """Bingham fluid (section 3.1, eqs. 20-22).

    Parameters
    ----------
    yield_stress : float
        Yield stress tau_y in Pa.
    viscosity : float
        Bingham (plastic) viscosity mu in Pa s.
    closure : {"cubic", "quadratic"}
        Basal shear from the exact root of P3 (eq. 21) or from the paper's best
        uniform quadratic approximation P2.
    in_plane_stress : bool
        Include the depth-averaged deviatoric stress of eq. (22) in the momentum
        equation (its yield part regularised); ``False`` keeps only the basal shear, the
        two forces behind the paper's deposit profile, eq. (52).

    Examples
    --------
    >>> from landlab_sphflow import Bingham
    >>> Bingham(yield_stress=1e4, viscosity=3000.0).closure
    'cubic'
    >>> Bingham(yield_stress=1e4, viscosity=-1.0)
    Traceback (most recent call last):
    ...
    ValueError: viscosity must be >= 0.0, got -1.0
    """

    kinetic_stop_fraction = 0.0
    """SPHRunout's default ``stop_kinetic_fraction`` for this law: none. A slump creeps
    towards its yield state with far less than 1 % of its peak kinetic energy (the
    paper's dam break has 1 % of it at 4.6 s, and moves 1.1 m more); it ends at
    ``rest_speed``."""

    yield_stress: float
    viscosity: float
    closure: str = "cubic"
    in_plane_stress: bool = True

    def __post_init__(self):
        _check(self, "yield_stress", low=0.0)
        _check(self, "viscosity", low=0.0)
        if not isinstance(self.in_plane_stress, bool | np.bool_):
            raise ValueError(
                f"in_plane_stress must be True or False, got {self.in_plane_stress!r}"
            )
        object.__setattr__(self, "in_plane_stress", bool(self.in_plane_stress))
        if not isinstance(self.closure, str) or self.closure not in ("cubic", "quadratic"):
            raise ValueError(f"closure must be 'cubic' or 'quadratic', got {self.closure!r}")
        if self.yield_stress == 0.0 and self.viscosity == 0.0:
            raise ValueError("yield_stress and viscosity cannot both be zero")

    def engine_parameters(self):
        # at layout.YIELD_STRESS, VISCOSITY, QUADRATIC, IN_PLANE_STRESS
        quadratic = 1.0 if self.closure == "quadratic" else 0.0
        return BINGHAM, np.array(
            [self.yield_stress, self.viscosity, quadratic, float(self.in_plane_stress)],
            dtype=np.float64,
        )


@dataclass(frozen=True)
class Voellmy:
    """Voellmy law, tau_b = mu sigma_b + rho g v**2 / xi (dry material).

    Parameters
    ----------
    mu : float
        Coulomb friction coefficient (dimensionless).
    xi : float
        Turbulence coefficient in m/s**2.

    Examples
    --------
    >>> from landlab_sphflow import Voellmy
    >>> Voellmy(mu=0.2, xi=500.0).xi
    500.0
    >>> Voellmy(mu=0.2, xi=0.0)
    Traceback (most recent call last):
    ...
    ValueError: xi must be > 0.0, got 0.0
    """

    kinetic_stop_fraction = 0.01
    """SPHRunout's default ``stop_kinetic_fraction`` for this law (AvaFrame's criterion)."""

    mu: float
    xi: float

    def __post_init__(self):
        _check(self, "mu", low=0.0)
        _check(self, "xi", low=0.0, low_open=True)

    def engine_parameters(self):
        # at layout.VOELLMY_MU, VOELLMY_XI (and two unused, as long as the others')
        return VOELLMY, np.array([self.mu, self.xi, 0.0, 0.0], dtype=np.float64)


RHEOLOGIES = (Frictional, Bingham, Voellmy)


@njit(cache=True, inline="always")
def frictional_resistance(params, h, g_n, p1, hw_rel, rho, rho_w):
    """Frictional basal resistance (eqs. 31-34) over rho h.

    tau_b = tan(phi_b) max(sigma'_b, 0) with sigma'_b = rho g_n h - rho_w g_n h_w - P1 and
    h_w = hw_rel h the particle's saturated basal layer. rho g_n h is the normal stress on
    the bed: g_n h = g cos(theta) h_n on a plane.
    """
    sigma_eff = g_n * h * (rho - rho_w * hw_rel) - p1
    return params[TAN_BASAL] * max(sigma_eff, 0.0) / (rho * h)


@njit(cache=True, inline="always")
def smallest_cubic_root(p, q):
    """The root in (0, 1] of eta**3 - p eta + q = 0 for p >= 3, 0 < q <= p - 1 (three real
    roots; trigonometric form). ``p = 3 + a, q = 2`` is P3 of eq. (21)."""
    arg = -0.5 * q * (3.0 / p) ** 1.5
    theta = math.acos(min(max(arg, -1.0), 1.0)) / 3.0
    return 2.0 * math.sqrt(p / 3.0) * math.cos(theta - 2.0 * math.pi / 3.0)


@njit(cache=True, inline="always")
def bingham_plug_ratio(a, quadratic):
    """Plug ratio eta = h_p / h in (0, 1] for a = 6 mu v / (h tau_y) >= 0 (eq. 21).

    Exact: the root in (0, 1] of P3 = eta**3 - (3 + a) eta + 2 (trigonometric form).
    Quadratic: the smaller root of P2 = 3/2 eta**2 - (57/16 + a) eta + 65/32.
    """
    if quadratic:
        b = 57.0 / 16.0 + a
        eta = (b - math.sqrt(b * b - 6.0 * 65.0 / 32.0)) / 3.0
        return min(eta, 1.0)
    return smallest_cubic_root(3.0 + a, 2.0)


@njit(cache=True, inline="always")
def bingham_resisted_speed(params, speed, along, h, h_normal, dt, rho):
    """Horizontal speed after ``dt`` of Bingham basal shear (eqs. 20-21), backward Euler.

    Solves s = s1 - dt tau_B(u) / (rho h), u = ``along`` s the speed along the surface,
    tau_B = tau_y / eta and eta the plug ratio of a = 6 mu u / (h_n tau_y). Eq. (21) gives
    a = eta**2 + 2 / eta - 3 (P2: a = (3/2 eta**2 + 65/32) / eta - 57/16), so the step is a
    cubic (quadratic) in eta, solved in closed form. tau_y = 0: Newtonian, tau_B = 3 mu u /
    h_n. Returns 0 where the yield stress holds the particle (eta = 1).
    """
    tau_y = params[YIELD_STRESS]
    mu = params[VISCOSITY]
    if tau_y <= 0.0:
        return speed / (1.0 + dt * 3.0 * mu * along / (h_normal * rho * h))
    drag = dt * tau_y / (rho * h)  # speed lost at eta = 1, the yield stress alone
    if speed <= drag:
        return 0.0
    c = h_normal * tau_y / (6.0 * mu * along) if mu > 0.0 else math.inf
    if not math.isfinite(c):  # mu = 0: tau_B = tau_y whatever the speed
        return speed - drag
    if params[QUADRATIC] > 0.5:
        # 3/2 c eta**2 - (57/16 c + s1) eta + (65/32 c + D) = 0, smaller root
        b = 57.0 / 16.0 * c + speed
        disc = b * b - 6.0 * c * (65.0 / 32.0 * c + drag)
        eta = min((b - math.sqrt(max(disc, 0.0))) / (3.0 * c), 1.0)
        a = (1.5 * eta * eta + 65.0 / 32.0) / eta - 57.0 / 16.0
    else:
        # c (eta**3 - 3 eta + 2) + D - s1 eta = 0
        eta = smallest_cubic_root(3.0 + speed / c, 2.0 + drag / c)
        a = eta * eta + 2.0 / eta - 3.0
    return max(a * c, 0.0)


@njit(cache=True, inline="always")
def voellmy_resisted_speed(params, speed, along, h, g_n, dt, g):
    """Horizontal speed after ``dt`` of Voellmy resistance, backward Euler.

    tau_b / (rho h) = mu g_n + g u**2 / (xi h) with u = ``along`` s the speed along the
    surface (the law as RAMMS and AvaFrame define it; g_n h = g cos(theta) h_n): s =
    s1 - dt (mu g_n + beta s**2), beta = g along**2 / (xi h), the positive root.
    """
    c = speed - dt * params[VOELLMY_MU] * g_n
    if c <= 0.0:
        return 0.0
    b = dt * g * along * along / (params[VOELLMY_XI] * h)
    return 2.0 * c / (1.0 + math.sqrt(1.0 + 4.0 * b * c))


@njit(cache=True, inline="always")
def resisted_speed(kind, params, speed, along, column, dt, material):
    """Horizontal speed after ``dt`` of the law ``kind``'s basal resistance from ``speed``.

    The resistance tau_b / (rho h) decelerates the horizontal velocity; ``along`` = u / |v|
    is the ratio of the speed along the surface to the horizontal one, ``column`` = (h,
    h_normal, g_n, P1, hw_rel) the particle's column (vertical and slope-normal depth,
    normal gravity, basal pore pressure, saturated fraction), ``material`` = (rho, rho_w,
    g). Speed-dependent laws are integrated backward (implicit) over
    the step, so the terminal speed of a uniform flow does not depend on the time step;
    the speed never changes sign: a law can stop a particle, never reverse it.
    """
    h, h_normal, g_n, p1, hw_rel = column
    rho, rho_w, g = material
    if kind == FRICTIONAL:
        loss = dt * frictional_resistance(params, h, g_n, p1, hw_rel, rho, rho_w)
        return max(speed - loss, 0.0)
    if kind == BINGHAM:
        return bingham_resisted_speed(params, speed, along, h, h_normal, dt, rho)
    return voellmy_resisted_speed(params, speed, along, h, g_n, dt, g)


@njit(cache=True, inline="always")
def static_resistance(kind, params, h, g_n, p1, hw_rel, rho, rho_w):
    """The resistance tau_b / (rho h) of the law ``kind`` at rest: a particle whose driving
    acceleration is no larger stays at rest (:func:`resisted_speed` returns 0 from a kick
    of any length)."""
    if kind == FRICTIONAL:
        return frictional_resistance(params, h, g_n, p1, hw_rel, rho, rho_w)
    if kind == BINGHAM:
        return params[YIELD_STRESS] / (rho * h)
    return params[VOELLMY_MU] * g_n
