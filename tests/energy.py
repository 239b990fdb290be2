"""Mechanical energy of an SPHRunout run, audited in short chunks (issue 14, item 1).

:func:`run_audited` steps a component in chunks (as ``run_one_step(dt=chunk)`` does, with a
cap on the steps per chunk: :func:`advance`) and after each chunk takes the particles
(``sph.particles``) and the terrain the engine steps on, and books, per particle and in
total (volume-weighted, so per unit density: m**5/s**2):

* potential g Z(x, y), Z sampled exactly as the engine samples it
  (:func:`landlab_sphflow.terrain.sample_terrain` on the engine's own surfaces);
* kinetic 0.5 (vx**2 + vy**2 + (Z_x vx + Z_y vy)**2): the vertical motion along the surface
  included, Z_x and Z_y the engine's sampled gradient;
* depth (pressure) energy 0.5 c**4 g h, with c**2 = 1 / (1 + |grad Z|**2) and h the
  particle's vertical SPH depth: the internal energy of the engine's hydrostatic pressure
  p = c**2 g_n h**2 / 2 (``rates.pressure_coefficient``) with g_n = c**2 g (its static
  part). It is small against the others (about 0.5 g h0 against g times the drop);
* outflow: a particle that has left the domain since the last chunk is booked with the
  energy it had at the end of the previous chunk (a lower estimate of what it carried out
  when it is accelerating; short chunks keep the difference small). A particle merged into
  another is not outflow: its energy is in the one that absorbed it.

Normalisation: a gain is expressed as a fraction of the **available energy**, E_0 - E_floor,
E_0 the initial total and E_floor the least total the mass could ever have: all of it at
rest (no kinetic or depth energy) at the lowest elevation of the engine's active nodes.
``gain_vs_released`` also gives it against the potential energy released so far, P_0 - P(t)
(outflow included), from the time that exceeds 1 % of the available energy.

The engine books no dissipation (basal friction, artificial viscosity): ``total`` is what
the particles hold plus the outflow, so any dissipation shows as a loss, never as a gain.

Free-fall bound, per particle and chunk: speed along the surface over sqrt(2 g (z_top - Z)),
z_top the top of the released mass: the larger of the given top (the highest elevation +
thickness over the release nodes) and the highest Z(x_i) + h_i of the particles at the
start (particles seeded up a steep cell can start above the nodes' top). A particle with no
drop below z_top and a nonzero speed has an infinite ratio.
"""
import math
import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from landlab_sphflow import Frictional, SPHRunout
from landlab_sphflow.inputs import node_kinds
from landlab_sphflow.terrain import ACTIVE, Terrain, sample_terrain

GRAVITY = 9.81
"""Must match the engine's (``landlab_sphflow.simulation.GRAVITY``)."""
DENSITY = 200.0
FLUID_DENSITY = 100.0
"""Dry material (no pore pressure); the component wants a fluid density below the density."""
RELEASED_FLOOR = 0.01
"""``gain_vs_released`` counts from the time the released energy exceeds this fraction of
the available energy (before that the ratio is noise over nearly nothing)."""


def engine_terrain(sph):
    """The :class:`~landlab_sphflow.terrain.Terrain` the component steps on.

    The component's own (a private attribute: the audit must see exactly the surfaces the
    engine samples); if it has none, one built from the grid as the component builds it
    (``source_in_topography=False``).
    """
    terrain = getattr(getattr(sph, "_sim", None), "terrain", None)
    if terrain is not None:
        return terrain
    grid = sph.grid
    z = np.asarray(grid.at_node["topographic__elevation"], dtype=float).reshape(grid.shape)
    return Terrain(z, node_kinds(grid).reshape(grid.shape), float(grid.x_of_node[0]),
                   float(grid.y_of_node[0]), grid.dx, grid.dy)


def merged_ids(sph):
    """Ids of the component's particles merged into others so far
    (:mod:`landlab_sphflow.sph.merging`)."""
    return sph._sim.state.merged_ids


@njit(cache=True)
def _sample(surfaces, geometry, x, y):
    out = np.empty((3, x.size))
    for i in range(x.size):
        z, zx, zy, _, _, _ = sample_terrain(surfaces, geometry, x[i], y[i])
        out[0, i] = z
        out[1, i] = zx
        out[2, i] = zy
    return out


def sample_surface(terrain, x, y):
    """(Z, Z_x, Z_y) at the points (x, y), sampled as the engine samples them."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    y = np.ascontiguousarray(y, dtype=np.float64)
    z, zx, zy = _sample(terrain.surfaces, terrain.geometry, x, y)
    return z, zx, zy


def particle_energies(particles, terrain, gravity=GRAVITY):
    """Specific energies (J/kg) and speeds of each particle of ``sph.particles``.

    Returns a dict of arrays: ``z``, ``potential`` (g Z), ``kinetic`` (with the vertical
    motion along the surface), ``depth`` (0.5 c**4 g h), ``speed`` (along the surface),
    ``horizontal_speed`` and ``volume``.
    """
    x = particles["x"].values
    y = particles["y"].values
    vx = particles["vx"].values
    vy = particles["vy"].values
    z, zx, zy = sample_surface(terrain, x, y)
    vz = zx * vx + zy * vy
    c2 = 1.0 / (1.0 + zx * zx + zy * zy)
    speed2 = vx * vx + vy * vy + vz * vz
    return {
        "z": z,
        "potential": gravity * z,
        "kinetic": 0.5 * speed2,
        "depth": 0.5 * c2 * c2 * gravity * particles["flow_depth"].values,
        "speed": np.sqrt(speed2),
        "horizontal_speed": np.hypot(vx, vy),
        "volume": particles["volume"].values,
    }


def free_fall_ratio(speed, z, z_top, gravity=GRAVITY):
    """speed / sqrt(2 g (z_top - z)) per particle (inf where it has no drop but moves).

    Examples
    --------
    >>> free_fall_ratio(np.array([0.0, 10.0, 1.0]), np.array([5.0, 0.0, 5.0]), 5.0)
    array([0.        , 1.00963755,        inf])
    """
    bound = np.sqrt(2.0 * gravity * np.maximum(z_top - z, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(speed > 0.0, speed / bound, 0.0)
    return ratio


@dataclass
class EnergyAudit:
    """Time series and worst cases of one audited run (energies per unit density)."""

    n_particles: int
    release_top: float
    e_floor: float
    times: list = field(default_factory=list, repr=False)
    total: list = field(default_factory=list, repr=False)
    potential: list = field(default_factory=list, repr=False)
    kinetic: list = field(default_factory=list, repr=False)
    depth: list = field(default_factory=list, repr=False)
    outflow: list = field(default_factory=list, repr=False)
    outflow_potential: list = field(default_factory=list, repr=False)
    fastest: list = field(default_factory=list, repr=False)
    worst_ratio: float = 0.0
    worst: dict = field(default_factory=dict)
    head_gain: float = -math.inf
    """Largest specific energy of any particle above g z_top, in metres of head."""
    steps: int = 0
    simulated_time: float = 0.0
    wall_time: float = 0.0
    """Wall time of the stepping alone (s), the audits excluded."""
    audit_time: float = 0.0
    """Wall time of the bookkeeping between chunks (s)."""
    ended: bool = False
    """True if the event ended by itself (no particle left, or none faster than the rest
    speed at the end of a chunk)."""
    stop: str = ""
    """Why the run stopped: "ended: at rest", "ended: no particle left", "max_time",
    "wall budget" or the engine's error ("error: ...")."""

    @property
    def e0(self):
        return self.total[0]

    @property
    def available(self):
        """E_0 - E_floor: the energy the mass can release at most."""
        return self.e0 - self.e_floor

    def _relative(self):
        return (np.asarray(self.total) - self.e0) / self.available

    @property
    def max_gain(self):
        """max over chunks of (E(t) - E_0) / (E_0 - E_floor); >= 0 (t = 0 counts)."""
        return float(np.max(self._relative()))

    @property
    def max_deviation(self):
        """max over chunks of |E(t) - E_0| / (E_0 - E_floor)."""
        return float(np.max(np.abs(self._relative())))

    @property
    def released(self):
        """P_0 - P(t): the potential energy released so far (outflow included)."""
        p = np.asarray(self.potential) + np.asarray(self.outflow_potential)
        return p[0] - p

    @property
    def gain_vs_released(self):
        """max of (E(t) - E_0) / (P_0 - P(t)) once P_0 - P(t) > 1 % of the available
        energy; NaN if it never is."""
        released = self.released
        use = released > RELEASED_FLOOR * self.available
        if not use.any():
            return math.nan
        return float(np.max((np.asarray(self.total)[use] - self.e0) / released[use]))


def _chunk_length(chunk, remaining_time, remaining_wall, wall_per_second, max_chunk_wall):
    """Next chunk (simulated s): ``chunk``, shortened so it ends within the wall budget
    (at the last chunk's pace) and before ``max_time``."""
    dt = min(chunk, remaining_time)
    if wall_per_second > 0.0:
        dt = min(dt, max(min(remaining_wall, max_chunk_wall), 0.05) / wall_per_second)
    return max(dt, 1e-6)


def advance(sph, dt, max_steps):
    """Advance ``sph`` by ``dt`` s as a whole-event ``run_one_step()`` does (the engine's own
    event end applies: rest speed, kinetic-energy fraction), in at most ``max_steps`` steps
    (so it may stop short of ``dt``).

    ``run_one_step`` has no step cap, and where the time step collapses one call can run
    for many minutes; so this steps the component's driver (private ``_sim.run``) and
    rewrites the grid fields with the component's own writer. Without those, or with
    ``max_steps=None``, it calls ``run_one_step(dt=dt)``.
    """
    sim = getattr(sph, "_sim", None)
    if max_steps is None or sim is None or not hasattr(sph, "_write_fields"):
        sph.run_one_step(dt=dt)
        return
    sim.run(sim.time + dt, max_steps=max_steps, stop_at_rest=True)
    sph._write_fields()


def run_audited(sph, release_top, chunk=0.25, max_time=600.0, wall_budget=300.0,
                rest_speed=1e-3, max_chunk_wall=10.0, max_chunk_steps=100, on_chunk=None):
    """Run ``sph`` in chunks of ``chunk`` simulated seconds, auditing after each.

    Stops when the event ends by itself (no particle left, the engine's event end — all at
    rest, none faster than the component's rest speed, or the kinetic energy down to its
    stopping fraction of the peak — or none faster horizontally than ``rest_speed``,
    checked at the end of each chunk), at ``max_time`` simulated seconds, or once the
    ``run_one_step`` calls have taken ``wall_budget`` seconds. A chunk is at most
    ``max_chunk_steps`` steps (see :func:`advance`) and shrinks when the steps get slow, so
    the budget is not overrun by more than about ``max_chunk_wall`` seconds. An engine error
    (non-finite positions) stops the run and is reported in ``stop``.

    Parameters
    ----------
    sph : SPHRunout
        A component that has not run yet.
    release_top : float
        z_top of the free-fall bound (m), e.g. ``RoughTerrain.release_top``; raised to the
        particles' highest initial Z + h if that is higher (``audit.release_top``).
    on_chunk : callable, optional
        Called as ``on_chunk(sph, audit)`` after each chunk (progress output).

    Returns
    -------
    EnergyAudit
    """
    terrain = engine_terrain(sph)
    active = terrain.kind == ACTIVE
    n = sph.n_particles
    audit = EnergyAudit(n_particles=n, release_top=float(release_top), e_floor=math.nan)
    # each particle's V e and V g Z at the previous chunk, and whether it was in the domain,
    # by particle id (splits add ids: the arrays grow)
    tracked = {"last": np.zeros(n), "last_potential": np.zeros(n),
               "alive": np.zeros(n, dtype=bool)}
    booked = [0.0, 0.0]  # outflow: total, potential

    def record():
        start = time.perf_counter()
        ds = sph.particles
        ids = ds["particle"].values
        merged = merged_ids(sph)
        size = max(int(ids.max()) + 1 if ids.size else 0, tracked["alive"].size,
                   int(merged.max()) + 1 if merged.size else 0)
        for key, values in tracked.items():
            if values.size < size:
                tracked[key] = np.concatenate([values, np.zeros(size - values.size,
                                                                values.dtype)])
        last, last_potential, alive = (tracked["last"], tracked["last_potential"],
                                       tracked["alive"])
        e = particle_energies(ds, terrain)
        volume = e["volume"]
        now = np.zeros(size, dtype=bool)
        now[ids] = True
        # a merged particle's energy went to the one that absorbed it: not outflow
        now[merged] = True
        gone = alive & ~now
        booked[0] += float(last[gone].sum())
        booked[1] += float(last_potential[gone].sum())
        alive[:] = now
        alive[merged] = False
        specific = e["potential"] + e["kinetic"] + e["depth"]
        last[ids] = volume * specific
        last_potential[ids] = volume * e["potential"]
        if not audit.times:
            floor = float(terrain.surfaces[0][active].min())
            audit.e_floor = GRAVITY * floor * float(volume.sum())
            if ids.size:  # particles seeded up a steep cell may start above the nodes' top
                top = float(np.max(e["z"] + ds["flow_depth"].values))
                audit.release_top = max(audit.release_top, top)
        audit.times.append(sph.elapsed_time)
        # sums of products, not np.dot: a BLAS dot this long runs on OpenBLAS's threads,
        # which then spin for about 0.1 s and take the cores from the next chunk's engine
        audit.potential.append(float(np.sum(volume * e["potential"])))
        audit.kinetic.append(float(np.sum(volume * e["kinetic"])))
        audit.depth.append(float(np.sum(volume * e["depth"])))
        audit.outflow.append(booked[0])
        audit.outflow_potential.append(booked[1])
        audit.total.append(audit.potential[-1] + audit.kinetic[-1] + audit.depth[-1]
                           + booked[0])
        audit.fastest.append(float(e["speed"].max()) if ids.size else 0.0)
        if ids.size:
            audit.head_gain = max(audit.head_gain,
                                  float((specific.max() / GRAVITY) - audit.release_top))
            ratio = free_fall_ratio(e["speed"], e["z"], audit.release_top)
            worst = int(np.argmax(ratio))
            if ratio[worst] > audit.worst_ratio:
                audit.worst_ratio = float(ratio[worst])
                audit.worst = {"time": sph.elapsed_time, "speed": float(e["speed"][worst]),
                               "drop": float(audit.release_top - e["z"][worst]),
                               "x": float(ds["x"].values[worst]),
                               "y": float(ds["y"].values[worst])}
        audit.audit_time += time.perf_counter() - start
        if ids.size == 0:
            return "ended: no particle left"
        if sph.at_rest or float(e["horizontal_speed"].max()) <= rest_speed:
            return "ended: at rest"
        return None

    record()
    wall_per_second = 0.0
    wall_per_step = 0.0
    while True:
        remaining_wall = wall_budget - audit.wall_time
        if sph.elapsed_time >= max_time - 1e-9:
            audit.stop = "max_time"
            break
        if remaining_wall <= 0.0:
            audit.stop = "wall budget"
            break
        dt = _chunk_length(chunk, max_time - sph.elapsed_time, remaining_wall,
                           wall_per_second, max_chunk_wall)
        steps = max_chunk_steps
        if steps is not None and wall_per_step > 0.0:  # slow steps: fewer, to end near the budget
            steps = max(1, min(steps, int(min(remaining_wall, max_chunk_wall) / wall_per_step)))
        start = time.perf_counter()
        t_before, steps_before = sph.elapsed_time, sph.n_steps
        try:
            advance(sph, dt, steps)
        except FloatingPointError as error:
            audit.wall_time += time.perf_counter() - start
            audit.stop = f"error: {error}"
            break
        spent = time.perf_counter() - start
        audit.wall_time += spent
        wall_per_second = spent / max(sph.elapsed_time - t_before, 1e-12)
        wall_per_step = spent / max(sph.n_steps - steps_before, 1)
        ended = record()
        if on_chunk is not None:
            on_chunk(sph, audit)
        if ended:
            audit.ended = True
            audit.stop = ended
            break
    audit.steps = sph.n_steps
    audit.simulated_time = sph.elapsed_time
    return audit


def frictional_component(grid, source_mask, source_thickness, tan_phi, max_duration=600.0,
                         **keywords):
    """``SPHRunout`` with ``Frictional(tan_phi)`` (dry), density 200, default particle
    spacing, and any other ``keywords``."""
    return SPHRunout(grid, source_mask=source_mask, source_thickness=source_thickness,
                     rheology=Frictional(tan_phi=tan_phi), density=DENSITY,
                     fluid_density=FLUID_DENSITY, max_duration=max_duration, **keywords)


def run_frictional(grid, source_mask, source_thickness, release_top, tan_phi,
                   merge_area=None, max_particle_growth=None, **limits):
    """``Frictional(tan_phi)`` (dry), density 200, default particle spacing (and merging
    and splitting, unless ``merge_area`` or ``max_particle_growth`` is given), audited by
    :func:`run_audited` with ``limits`` (``chunk``, ``max_time``, ``wall_budget``, ...);
    returns ``(sph, audit)``."""
    given = {name: value for name, value in (("merge_area", merge_area),
                                             ("max_particle_growth", max_particle_growth))
             if value is not None}
    sph = frictional_component(grid, source_mask, source_thickness, tan_phi,
                               max_duration=limits.get("max_time", 600.0), **given)
    return sph, run_audited(sph, release_top, **limits)
