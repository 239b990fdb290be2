"""What ends a run that cannot go on, and what lets a mass at rest skip its steps.

Three limits, all scale-free, end a run with a :class:`SimulationError` that names the
cause, the time and the node (the engine stops its chunk at the first step past one):

* **speed**: no particle may be faster than ``SPEED_BOUND_FACTOR`` sqrt(2 g H), H the
  relief of the terrain the flow can reach (every node but the closed ones) plus the
  deepest column at the release. Friction, viscosity and entrainment only take energy
  out and the pressure only moves it between particles, so a free fall over H bounds the
  mean speed; a dam-break front reaches 2 sqrt(g h0) = 1.4 sqrt(2 g h0), and the factor 10
  (100 times that energy) leaves room for any front. Faster means a terrain the model
  cannot take (an unclosed NODATA spike or pit: the curvature term then accelerates
  without bound);
* **time step**: the step may not fall below ``TIME_STEP_FLOOR`` ell0 / v_max (the time
  the fastest possible particle takes to cross a thousandth of a smoothing length): the
  CFL, force and drift limits stay above ~0.1 ell0 / v_max for any particle below the
  speed bound, so only a runaway gets there, and the run would need millions of steps
  per simulated second;
* **in-plane viscosity** (checked at the release): the Bingham stress may not need more
  than ``MAX_STRESS_STAGES`` stages a step (:mod:`~landlab_sphflow.sph.viscous`; their
  count grows as sqrt(mu / (rho ell**2)) times the step's square root);
* **clock**: a chunk of steps that leaves the clock where it was (steps below its
  resolution) stops the run.
"""
import math

import numpy as np
from numba import njit

from .layout import B_FACT, DX, DY, ELL0, RHO, RHO_W
from .particles import AX, AY, GN, HWREL, P1, REMOVED, VX, VY, XOLD, YOLD, H, X, Y
from .rheology import FRICTIONAL, static_resistance
from .sph.integrator import particle_time_step
from .sph.rates import pore_pressure_decay
from .sph.simd import magnitude
from .sph.viscous import explicit_viscous_bound, largest_viscosity, stage_count
from .terrain import WALL

MAX_STRESS_STAGES = 64
"""Most stages a step the in-plane stress may need at the release (see the module)."""
SPEED_BOUND_FACTOR = 10.0
"""The speed bound over sqrt(2 g H) (see the module)."""
TIME_STEP_FLOOR = 1e-3
"""The time-step floor over ell0 / v_max (see the module)."""
HOLD_MARGIN = 1e-9
"""A particle at rest counts as held when its driving acceleration is below the basal
resistance by this fraction at least (the clamp's own test, ``speed <= loss``, rounds)."""


class SimulationError(RuntimeError):
    """A run that cannot go on: a runaway speed, a time step below its floor, a stalled
    clock (see :mod:`landlab_sphflow.guards`)."""


def speed_bound(terrain, depth, g):
    """``(v_max, H)``: the speed bound (m/s) and the height H (m) it is worked out from."""
    z = terrain.surfaces[0][terrain.kind != WALL]
    relief = float(z.max() - z.min()) if z.size else 0.0
    height = relief + (float(depth.max()) if depth.size else 0.0)
    return SPEED_BOUND_FACTOR * math.sqrt(2.0 * g * height), height


def time_step_floor(ell0, v_max):
    """The smallest time step (s) a run may take (see the module)."""
    return TIME_STEP_FLOOR * ell0 / v_max if v_max > 0.0 else 0.0


MOVING, SETTLING, HELD = range(3)
"""What :func:`rest_state` finds: a particle moves or its resistance does not hold it;
every particle stands still and is held, but some moved during the last step (whose rates
were then worked out with the velocities of its first half kick: one more step at rest
makes them exact); every particle stands still where it stood, held."""


@njit(cache=True)
def rest_state(fields, status, n, physics, rheo_kind, rheo):
    """MOVING, SETTLING or HELD (see above). HELD is a fixed point of the step: from rest
    the kick is a dt / 2 and the clamp stops it again whenever |a| <= the resistance at
    speed 0, for any dt, and nothing else changes but the frictional pore pressure, whose
    dissipation only raises the resistance."""
    settled = True
    for i in range(n):
        if status[i] == REMOVED:
            continue
        if fields[VX, i] != 0.0 or fields[VY, i] != 0.0:
            return MOVING
        resistance = static_resistance(rheo_kind, rheo, fields[H, i], fields[GN, i],
                                       fields[P1, i], fields[HWREL, i], physics[RHO],
                                       physics[RHO_W])
        if not magnitude(fields[AX, i], fields[AY, i]) <= (1.0 - HOLD_MARGIN) * resistance:
            return MOVING
        if fields[X, i] != fields[XOLD, i] or fields[Y, i] != fields[YOLD, i]:
            settled = False
    return HELD if settled else SETTLING


@njit(cache=True)
def rest_for(fields, status, n, rheo_kind, rheo, dt):
    """A held mass over ``dt``: only its basal pore pressure dissipates (exactly, as in a
    step's drift, the columns being unchanged)."""
    if rheo_kind != FRICTIONAL:
        return
    for i in range(n):
        if status[i] != REMOVED:
            fields[P1, i] = pore_pressure_decay(fields[P1, i], rheo[B_FACT],
                                                fields[HWREL, i] * fields[H, i], dt)


@njit(cache=True)
def smallest_step(fields, status, n, physics, cell):
    """Index of the particle whose stable step is the smallest (-1 if none is left)."""
    best = -1
    smallest = np.inf
    for i in range(n):
        if status[i] != REMOVED:
            dt = particle_time_step(fields, i, physics, cell)
            if not dt >= smallest:
                best = i
                smallest = dt
    return best


def _place(sim, i):
    """Where particle i is: 'node N (x = .., y = .., elevation ..)'."""
    f = sim.state.fields
    x, y = f[X, i], f[Y, i]
    if not (math.isfinite(x) and math.isfinite(y)):
        x, y = f[XOLD, i], f[YOLD, i]
    x0, y0, dx, dy = sim.terrain.geometry[:4]
    n_rows, n_cols = sim.terrain.kind.shape
    col = int(min(max(round((x - x0) / dx), 0), n_cols - 1)) if math.isfinite(x) else 0
    row = int(min(max(round((y - y0) / dy), 0), n_rows - 1)) if math.isfinite(y) else 0
    elevation = sim.terrain.surfaces[0, row, col]
    return f"node {row * n_cols + col} (x = {x:.6g} m, y = {y:.6g} m; elevation {elevation:.6g} m)"


def _relief(terrain):
    """'lowest node N at z, highest node M at z' over the nodes that are not closed."""
    z = np.where(terrain.kind != WALL, terrain.surfaces[0], np.nan).ravel()
    low, high = int(np.nanargmin(z)), int(np.nanargmax(z))
    return f"lowest node {low} at {z[low]:.6g} m, highest node {high} at {z[high]:.6g} m"


def check_chunk(sim, t_before, steps):
    """Raise if the chunk that took ``steps`` steps from ``t_before`` ended at a limit."""
    s = sim.state
    f = s.fields
    live = np.flatnonzero(s.status[: s.n] != REMOVED)
    when = f"at t = {sim.time:.6g} s (step {sim.n_steps})"
    if live.size:
        speed2 = f[VX, live] ** 2 + f[VY, live] ** 2
        fastest = int(np.argmax(np.where(np.isnan(speed2), np.inf, speed2)))
        if not speed2[fastest] <= sim.speed_limit ** 2:
            raise SimulationError(
                f"SPHRunout: a particle reached {math.sqrt(speed2[fastest]):.3g} m/s {when} "
                f"at {_place(sim, live[fastest])}, above the bound of "
                f"{sim.speed_limit:.3g} m/s = {SPEED_BOUND_FACTOR:g} sqrt(2 g H) with H = "
                f"{sim.speed_height:.6g} m, the relief of the open and core nodes "
                f"({_relief(sim.terrain)}) plus the deepest column: no force of the model "
                "gets there; look for a spike or a pit in topographic__elevation near that "
                "node or those (an unclosed NODATA value?)"
            )
    if math.isnan(sim._dt):
        raise FloatingPointError(
            f"SPHRunout: particle positions became non-finite {when}; please report this "
            "with the inputs"
        )
    if sim._dt < sim.time_step_floor:
        raise SimulationError(time_step_message(sim, when))
    if steps > 0 and sim.time == t_before:
        raise SimulationError(
            f"SPHRunout: the clock stopped {when}: {steps} steps of {sim._dt:.3g} s did "
            f"not advance it (steps below the resolution of a clock at {sim.time:.6g} s)"
        )


def time_step_message(sim, when):
    """The error of a time step below its floor, naming the particle that sets it."""
    s = sim.state
    t = sim.terrain
    i = smallest_step(s.fields, s.status, s.n, sim.physics, min(t.geometry[DX], t.geometry[DY]))
    f = s.fields
    return (
        f"SPHRunout: the time step fell to {sim._dt:.3g} s {when}, below its floor of "
        f"{sim.time_step_floor:.3g} s = {TIME_STEP_FLOOR:g} ell0 / v_max (ell0 = "
        f"{sim.law[ELL0]:.3g} m, v_max = {sim.speed_limit:.3g} m/s): the run would take "
        f"over {1.0 / max(sim._dt, 1e-300):.3g} steps per simulated second. The smallest "
        f"step is that of the particle at {_place(sim, i)}: speed "
        f"{math.hypot(f[VX, i], f[VY, i]):.3g} m/s, acceleration "
        f"{math.hypot(f[AX, i], f[AY, i]):.3g} m/s**2, depth {f[H, i]:.3g} m; look at "
        f"topographic__elevation near that node ({_relief(t)}: an unclosed NODATA value?)"
    )


def stress_stage_message(sim):
    """The error of an in-plane viscosity too high for the particle spacing, or None.

    At the release, the stages a step of the Bingham stress needs (see
    :mod:`~landlab_sphflow.sph.viscous`) against ``MAX_STRESS_STAGES``.
    """
    if sim.stress is None or sim.state.n == 0:
        return None
    s = sim.state
    rho = sim.physics[RHO]
    bound = explicit_viscous_bound(s.fields, s.status, s.n, sim.stress, rho)
    stages = stage_count(sim._dt / bound)
    if stages <= MAX_STRESS_STAGES:
        return None
    return (
        f"SPHRunout: the Bingham in-plane stress would need {stages} stages per step at the "
        f"release (at most {MAX_STRESS_STAGES}): effective viscosity up to "
        f"{largest_viscosity(sim.stress):.3g} Pa s diffuses across a smoothing length in "
        f"{bound:.3g} s against a step of {sim._dt:.3g} s; a viscosity this high needs a "
        "coarser particle_spacing (or Bingham(..., in_plane_stress=False))"
    )
