"""Dam breaks in walled channels scored on the grid fields: shared by the tests and
``benchmarks/fronts.py``.

Each case runs :class:`~landlab_sphflow.SPHRunout` at the default particle spacing (or a
given fraction of the node spacing), with particle splitting on (:data:`SPLITTING`), and
compares ``runout__flow_depth``, averaged across
the channel's active rows, with the exact solution at the nodes.
"""
import math

import numpy as np

from landlab_sphflow import Frictional, SPHRunout
from landlab_sphflow.analytic import (
    mangeney_depth,
    mangeney_front,
    ritter_depth,
    stoker_state,
)

from .helpers import channel_grid

NODE_SPACING = 0.25
FRONT_FRACTION = 0.01
"""Fronts are taken where the depth falls below this fraction of the reservoir depth."""
SPLITTING = 2.0
"""``max_particle_growth`` of the dam breaks: thinning flow splits its particles (the
fronts need it; see :mod:`landlab_sphflow.sph.splitting`)."""


def channel_profile(sph):
    """``runout__flow_depth`` along the channel: node x and the mean over the active rows."""
    grid = sph.grid
    depth = grid.at_node["runout__flow_depth"].reshape(grid.shape)
    core = (grid.status_at_node == 0).reshape(grid.shape)
    rows = core.any(axis=1)
    cols = core.any(axis=0)
    x = grid.x_of_node.reshape(grid.shape)[0, cols]
    return x, depth[np.ix_(rows, cols)].mean(axis=0)


def front_of(x, depth, threshold):
    """The farthest x where ``depth`` falls through ``threshold``, interpolated linearly."""
    above = np.flatnonzero(depth > threshold)
    if above.size == 0:
        return float("nan")
    k = above[-1]
    if k + 1 >= x.size:
        return float(x[k])
    d0, d1 = depth[k], depth[k + 1]
    return float(x[k] + (x[k + 1] - x[k]) * (d0 - threshold) / (d0 - d1))


def leading_particle(sph):
    """x of the particle farthest downstream."""
    return float(sph.particles["x"].values.max())


def l1_error(depth, exact, region):
    """L1(h): the summed absolute error over ``region``, relative to the exact volume."""
    return float(np.abs(depth - exact)[region].sum() / exact[region].sum())


def _score(sph, x, depth, exact, region, exact_front, origin, h_reservoir):
    threshold = FRONT_FRACTION * h_reservoir
    travel = exact_front - origin
    front = front_of(x, depth, threshold)
    lead = leading_particle(sph)
    return {
        "L1": l1_error(depth, exact, region),
        "front": front,
        "exact front": exact_front,
        "front error": (front - exact_front) / travel,
        "leading particle error": (lead - exact_front) / travel,
        "volume error": sph.volume_balance.relative_error,
        "steps": sph.n_steps,
    }


def ritter_run(width=2.0, t=0.5, h_left=10.0, spacing_ratio=None, growth=SPLITTING):
    """Dry-bed dam break run to ``t``; ``spacing_ratio`` x node spacing (default: the
    component's), ``growth`` its ``max_particle_growth``.
    Returns ``(sph, x, depth, exact)``: the channel profile and Ritter's."""
    grid = channel_grid(-6.0, 12.0, width, NODE_SPACING)
    source = (grid.x_of_node < 0.0) & (grid.status_at_node == 0)
    spacing = None if spacing_ratio is None else spacing_ratio * NODE_SPACING
    sph = SPHRunout(grid, source_mask=source, source_thickness=h_left,
                    rheology=Frictional(tan_phi=0.0), particle_spacing=spacing,
                    max_particle_growth=growth)
    sph.run_one_step(dt=t)
    x, depth = channel_profile(sph)
    return sph, x, depth, ritter_depth(x, t, h_left)


def ritter_case(width=2.0, t=0.5, h_left=10.0, spacing_ratio=None, growth=SPLITTING):
    """Dry-bed dam break scored (see :func:`ritter_run`)."""
    sph, x, depth, exact = ritter_run(width, t, h_left, spacing_ratio, growth)
    c0 = math.sqrt(9.81 * h_left)
    region = (x >= -c0 * t - NODE_SPACING) & (x <= 2 * c0 * t + NODE_SPACING)
    # the exact front at 1 % of h_left, from the similarity solution
    exact_front = 2 * c0 * t - 3 * math.sqrt(9.81 * FRONT_FRACTION * h_left) * t
    return _score(sph, x, depth, exact, region, exact_front, 0.0, h_left)


def stoker_case(width=2.0, t=0.4, h_left=10.0, h_right=1.0, growth=SPLITTING):
    """Wet-bed dam break: middle depth and bore position on the grid field."""
    grid = channel_grid(-6.0, 8.0, width, NODE_SPACING, right="wall")
    core = grid.status_at_node == 0
    thickness = np.where(grid.x_of_node < 0.0, h_left, h_right)
    sph = SPHRunout(grid, source_mask=core, source_thickness=thickness,
                    rheology=Frictional(tan_phi=0.0), max_particle_growth=growth)
    sph.run_one_step(dt=t)
    x, depth = channel_profile(sph)
    h_m, speed = stoker_state(h_left, h_right)
    c_m = math.sqrt(9.81 * h_m)
    u_m = 2.0 * (math.sqrt(9.81 * h_left) - c_m)
    bore = speed * t
    tail = (u_m - c_m) * t
    plateau = (x > tail + 0.25 * (bore - tail)) & (x < bore - 0.25 * (bore - tail))
    middle = float(depth[plateau].mean())
    bore_sph = front_of(x, depth, 0.5 * (h_m + h_right))
    return {
        "middle depth": middle,
        "exact middle": h_m,
        "middle error": (middle - h_m) / h_m,
        "bore": bore_sph,
        "exact bore": bore,
        "bore error": (bore_sph - bore) / bore,
        "volume error": sph.volume_balance.relative_error,
        "steps": sph.n_steps,
    }


def mangeney_time(h0, travel, slope, friction):
    """Time at which Mangeney's front has run ``travel`` (m, along the slope) from the dam."""
    c0 = math.sqrt(9.81 * math.cos(slope) * h0)
    m = 9.81 * (math.sin(slope) - math.cos(slope) * math.tan(friction))
    return (-2 * c0 + math.sqrt(4 * c0 * c0 + 2 * m * travel)) / m


def mangeney_case(h0=5.0, width=2.0, travel=5.0, slope_deg=30.0, friction_deg=20.0,
                  growth=SPLITTING):
    """Dam break on an incline with Coulomb friction, run until the exact front has
    travelled ``travel`` x h0 along the slope."""
    slope, friction = math.radians(slope_deg), math.radians(friction_deg)
    cos = math.cos(slope)
    t = mangeney_time(h0, travel * h0, slope, friction)
    c0 = math.sqrt(9.81 * cos * h0)
    m = 9.81 * (math.sin(slope) - cos * math.tan(friction))
    rear = -c0 * t + 0.5 * m * t * t
    # the reservoir is unbounded in the exact solution: the wall's own rarefaction (it
    # holds the material back) must not have reached the rear of the dam's by time t
    x_wall = (-2.0 * c0 * t) * cos - 2.0 * NODE_SPACING
    x_end = mangeney_front(t, h0, slope, friction) * cos + 4.0
    x_wall = NODE_SPACING * math.floor(x_wall / NODE_SPACING)
    x_end = NODE_SPACING * math.ceil(x_end / NODE_SPACING)
    grid = channel_grid(x_wall, x_end, width, NODE_SPACING,
                        elevation=lambda x: -x * math.tan(slope))
    source = (grid.x_of_node < 0.0) & (grid.status_at_node == 0)
    sph = SPHRunout(grid, source_mask=source, source_thickness=h0 / cos,
                    rheology=Frictional(tan_phi=math.tan(friction)),
                    max_particle_growth=growth)
    sph.run_one_step(dt=t)
    x, depth = channel_profile(sph)
    # Mangeney's solution is in slope coordinates: s = x / cos, normal thickness h cos
    exact = mangeney_depth(x / cos, t, h0, slope, friction) / cos
    front = mangeney_front(t, h0, slope, friction)
    region = (x / cos >= rear - NODE_SPACING) & (x / cos <= front + NODE_SPACING)
    # the exact front at 1 % of h0 (vertical thickness), from the similarity solution
    h_front = FRONT_FRACTION * h0 / cos
    s_front = (2 * c0 + 0.5 * m * t - 3 * math.sqrt(9.81 * cos * h_front * cos)) * t
    return _score(sph, x, depth, exact, region, s_front * cos, 0.0, h0 / cos)


def bingham_deposit_case(max_duration=120.0, stop_kinetic_fraction=None, spacing_ratio=None):
    """The paper's Bingham dam break (section 5): rho 1000, tau_y 10 kPa, mu 3000 Pa s, a
    10 m deep reservoir 20 m long against a wall, run as a whole event (until it ends by
    itself or at ``max_duration``). Returns the component and a report: steps per
    simulated second, when it ended, and the distal deposit's h**2 = C (x0 - x) fitted on
    ``runout__deposit_thickness`` against eq. (52)'s C = 2 tau_y / (rho g)."""
    import time

    from landlab_sphflow import Bingham
    from landlab_sphflow.analytic import bingham_front_coefficient

    rho, tau_y, mu = 1000.0, 1.0e4, 3000.0
    grid = channel_grid(0.0, 60.0, 2.0, NODE_SPACING, left="wall", right="wall")
    source = (grid.x_of_node < 20.0) & (grid.status_at_node == 0)
    spacing = None if spacing_ratio is None else spacing_ratio * NODE_SPACING
    sph = SPHRunout(grid, source_mask=source, source_thickness=10.0, density=rho,
                    rheology=Bingham(yield_stress=tau_y, viscosity=mu),
                    particle_spacing=spacing, max_duration=max_duration,
                    stop_kinetic_fraction=stop_kinetic_fraction)
    start = time.perf_counter()
    sph.run_one_step()
    wall = time.perf_counter() - start
    ended_at = sph.elapsed_time
    resting = sph.particles
    sph.run_one_step(dt=10.0)  # stays at rest?
    moved = float(np.hypot(sph.particles.x - resting.x, sph.particles.y - resting.y).max())
    x, deposit = channel_profile(sph)
    covered = np.flatnonzero(deposit > 0.01)
    x_end = float(x[covered[-1]]) if covered.size else float("nan")
    # the outer 30 % of the deposit, less its last two nodes (a node there is partly
    # covered: its cell holds the tip)
    distal = (x > 0.7 * x_end) & (x < x_end - 2 * NODE_SPACING) & (deposit > 0.0)
    slope, _ = np.polyfit(x[distal], deposit[distal] ** 2, 1)
    expected = bingham_front_coefficient(tau_y, rho)
    return sph, {
        "ended by itself": ended_at < max_duration,
        "ended at (s)": ended_at,
        "steps": sph.n_steps,
        "steps per simulated second": sph.n_steps / max(sph.elapsed_time, 1e-12),
        "wall time of the event (s)": wall,
        "largest move in 10 s more (m)": moved,
        "deposit end (m)": x_end,
        "h^2 coefficient": -slope,
        "eq. 52": expected,
        "coefficient error": (-slope - expected) / expected,
        "volume error": sph.volume_balance.relative_error,
    }
