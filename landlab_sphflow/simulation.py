"""The driver: particles, terrain and accumulators of one run, stepped by the engine.

Plain numpy in, plain numpy out: the component gathers its inputs from the grid and
reads the results from here.
"""
import math
import time

import numpy as np

from .guards import (
    HELD,
    MOVING,
    SETTLING,
    SimulationError,
    check_chunk,
    rest_for,
    rest_state,
    speed_bound,
    stress_stage_message,
    time_step_floor,
    time_step_message,
)
from .interrupts import check_wall_clock, deferred_signals
from .layout import (
    DT_FLOOR,
    DX,
    DY,
    HEAD,
    SPEED_LIMIT,
    Accumulators,
    Clock,
    Erosion,
    Parameters,
)
from .ledger import VolumeBalance
from .particles import GN, HWREL, P1, REMOVED, RESTING, VOL, ZS, H, ParticleState
from .rheology import Frictional
from .seeding import initial_pore_pressure
from .sph.evaluation import evaluate_rates
from .sph.integrator import advance, finish_step
from .sph.kernels import lattice_self_correction, smoothing_ratio
from .sph.mapping import window_depth_and_speed

GRAVITY = 9.81
CFL_NUMBER = 0.3
MAX_SMOOTHING_GROWTH = 20.0
"""Smoothing lengths may grow to this many times their initial value in thinning flow."""
SMOOTHING_EXPONENT = 0.5
"""ell ~ (V/h)**exponent: the smoothing length follows the spacing sqrt(V/h) of the
particles, so a particle keeps its number of neighbours as the flow thins or thickens
(where it thins, particles may also split, :mod:`~landlab_sphflow.sph.splitting`)."""
SPLIT_AREA = 3.0
"""A flowing particle splits in two once the square of its column's longest side exceeds
this many seeding cells: a column stretched one way splits at sqrt(3) = 1.73 times its
seeded length into two of 0.87, one spread evenly into four of 0.75 cells (see
``docs/physics.md`` for the dam-break fronts against this threshold)."""
SPLIT_GENERATIONS = 6
"""Times a particle's line may split in two: a seeded particle ends as at most 2**6 = 64."""
MERGE_AREA = 0.4
"""A particle merges with its neighbours once its column covers less than this many seeding
cells (:mod:`~landlab_sphflow.sph.merging`)."""
MERGE_GROWTH = 4.0
"""A merge makes no particle larger than this many times the mean seeded volume."""
SPLIT_BACK = 1.5
"""With splitting off (``max_particle_growth`` 1), a particle splits only if it holds this
many times the mean seeded volume: merged particles split back where the flow thins
again, into the room the merges left."""
STEPS_PER_CALL = 100
"""Steps of one call of the engine: between two, the driver books the chunk, delivers
signals that came during it and checks the limits and the wall clock."""


class Simulation:
    """One SPH run on a terrain.

    Parameters
    ----------
    terrain : Terrain
        Basal surface and node kinds.
    x, y, volume : ndarray
        Seeded particles.
    spacing : float
        Lattice spacing the particles were seeded at (m).
    rheology : Frictional, Bingham or Voellmy
    density, fluid_density : float
        Mixture and pore-fluid densities (kg/m**3).
    depth_threshold : float
        Depth above which a node counts as reached (m).
    rest_speed : float
        An event ends once no particle is faster than this (m/s).
    stop_kinetic_fraction : float
        ... or once the mass's kinetic energy has fallen to this fraction of its peak.
    max_particle_growth : float
        Splits stop once the run holds this many times the particles it seeded (1: none).
    saturation : float or ndarray, optional
        Saturated fraction h_w / h of each particle (default: the rheology's ``hw_rel``).
    entrainment_coefficient : float, optional
        E_s (1/m) of the erosion law e = E_s h |v| (:mod:`~landlab_sphflow.sph.entrainment`).
    erodible_volume : ndarray, optional
        Bed volume (m**3) that can be eroded at each node (flat); none without it.
    merge_area : float, optional
        Particles merge where their columns cover less than this many seeding cells
        (:mod:`~landlab_sphflow.sph.merging`); 0: never.

    Raises
    ------
    SimulationError
        If the stable time step at the release is already below its floor (see
        :mod:`~landlab_sphflow.guards`).
    """

    def __init__(self, terrain, x, y, volume, spacing, rheology, density, fluid_density,
                 depth_threshold, rest_speed=1e-3, stop_kinetic_fraction=0.0,
                 max_particle_growth=1.0, saturation=None, entrainment_coefficient=0.0,
                 erodible_volume=None, merge_area=MERGE_AREA):
        self.terrain = terrain
        self.rheology = rheology
        ratio = smoothing_ratio(spacing, min(terrain.geometry[DX], terrain.geometry[DY]))
        ell0 = ratio * spacing
        if saturation is None:
            saturation = getattr(rheology, "hw_rel", 0.0)
        max_particles = max(int(max_particle_growth * len(x)), len(x))
        mean_volume = float(np.mean(volume)) if len(x) else 0.0
        self.state = ParticleState(x, y, volume, np.full(len(x), ell0), saturation,
                                   capacity=max_particles)
        self.physics = np.array(  # at layout.G .. HEAD
            [GRAVITY, density, fluid_density, CFL_NUMBER, depth_threshold, rest_speed,
             stop_kinetic_fraction, math.inf, 0.0, math.inf],
            dtype=np.float64,
        )
        self.law = np.array(  # at layout.ELL0 .. SPLIT_VOLUME
            [ell0, spacing * spacing, SMOOTHING_EXPONENT, ell0, MAX_SMOOTHING_GROWTH * ell0,
             lattice_self_correction(ratio), SPLIT_AREA, SPLIT_GENERATIONS, max_particles,
             merge_area, MERGE_GROWTH * mean_volume,
             0.0 if max_particle_growth > 1.0 else SPLIT_BACK * mean_volume]
        )
        self.rheo_kind, self.rheo = rheology.engine_parameters()
        # the in-plane stress passes are compiled and run only for a rheology that has one
        self.stress = self.rheo if getattr(rheology, "in_plane_stress", False) else None
        n_nodes = terrain.kind.size
        self.entrainment_coefficient = float(entrainment_coefficient)
        self.erodible_volume = (np.zeros(n_nodes) if erodible_volume is None
                                else np.array(erodible_volume, dtype=np.float64))
        self.eroded_volume = np.zeros(n_nodes)
        self._scratch_volume = np.zeros(n_nodes)
        self._scratch_momentum = np.zeros(n_nodes)
        self.peak_depth = np.zeros(n_nodes)
        self.peak_speed = np.zeros(n_nodes)
        self.peak_flux = np.zeros(n_nodes)
        self.arrival = np.full(n_nodes, np.nan)
        self.kinetic = np.zeros(2)
        """Kinetic energy of the mass, ``[peak over the event, now]`` (m**5/s**2)."""
        self.touched = np.array([0, -1, 0, -1], dtype=np.int64)
        """Window of nodes ``[row_lo, row_hi, col_lo, col_hi]`` reached so far (empty)."""
        self.time = 0.0
        self.n_steps = 0
        self.outflow = 0.0
        self.initial_volume = float(np.sum(volume))
        self.at_rest = len(x) == 0
        self.wall_time = 0.0
        with deferred_signals():  # the first call compiles (or loads) the engine
            self._dt = self._evaluate()
            if isinstance(rheology, Frictional):
                s = self.state
                s.row(P1)[:] = initial_pore_pressure(
                    rheology, s.row(H), s.row(GN), density, fluid_density, s.row(HWREL)
                )
                self._dt = self._evaluate()
        s = self.state
        if s.n:
            self.physics[HEAD] = GRAVITY * float(np.max(s.row(ZS) + s.row(H)))
        self.speed_limit, self.speed_height = speed_bound(terrain, self.state.row(H), GRAVITY)
        self.time_step_floor = time_step_floor(ell0, self.speed_limit)
        self.physics[SPEED_LIMIT] = self.speed_limit
        self.physics[DT_FLOOR] = self.time_step_floor
        if self._dt < self.time_step_floor:
            raise SimulationError(time_step_message(self, "at the release"))
        message = stress_stage_message(self)
        if message is not None:
            raise SimulationError(message)

    def _evaluate(self):
        s = self.state
        if s.n == 0:
            return math.inf
        s.pair_lists = evaluate_rates(s.arrays, s.n, s.pair_lists, self.terrain.arrays,
                                      self.parameters, 0.0)
        dt, _ = finish_step(s.fields, s.status, s.n, 0.0, self.physics, self.rheo_kind,
                            self.rheo, self.law, self.terrain.geometry)
        return dt

    @property
    def parameters(self):
        """The engine's :class:`~landlab_sphflow.layout.Parameters`."""
        return Parameters(self.physics, self.law, self.rheo_kind, self.rheo, self.stress)

    @property
    def accumulators(self):
        """The engine's :class:`~landlab_sphflow.layout.Accumulators`."""
        return Accumulators(self._scratch_volume, self._scratch_momentum, self.peak_depth,
                            self.peak_speed, self.peak_flux, self.arrival, self.touched,
                            self.kinetic)

    @property
    def erosion(self):
        """The engine's :class:`~landlab_sphflow.layout.Erosion`."""
        return Erosion(self.entrainment_coefficient, self.erodible_volume, self.eroded_volume)

    def run(self, t_end, progress=None, max_steps=None, stop_at_rest=True):
        """Advance to ``t_end`` (s); returns the steps taken.

        With ``stop_at_rest`` (a whole event) it stops earlier once the mass is at rest.
        Otherwise the clock always reaches ``t_end``: a mass at rest is stepped on, so its
        pore pressure keeps dissipating and the friction clamp keeps it in place; once
        the clamp holds every particle where it stood a step before
        (:func:`~landlab_sphflow.guards.rest_state`) no step can move one, and the clock
        goes straight to ``t_end`` with the pore pressure dissipated over the interval.

        The engine runs in chunks of :data:`STEPS_PER_CALL` steps; a signal (Ctrl-C) that
        comes during one is delivered once the chunk is booked, so an interrupted run is
        left as the last chunk ended, and can go on. Raises
        :class:`~landlab_sphflow.guards.SimulationError` at a limit of
        :mod:`~landlab_sphflow.guards`, ``WallClockLimit`` past a
        :func:`~landlab_sphflow.interrupts.wall_clock_limit`.
        """
        s = self.state
        start = time.perf_counter()
        taken = 0
        try:
            while self.time < t_end and s.n > 0 and math.isfinite(self._dt):
                if stop_at_rest and self.at_rest and self.n_steps > 0:
                    break
                chunk = (STEPS_PER_CALL if max_steps is None
                         else min(STEPS_PER_CALL, max_steps - taken))
                if chunk <= 0:
                    break
                check_wall_clock(f"at t = {self.time:.6g} s (step {self.n_steps})")
                t_before = self.time
                # the state changes only in here, and the compiled calls that a process's
                # first rest may still load or compile run here too
                with deferred_signals():
                    rest = MOVING
                    if not stop_at_rest and self.at_rest:
                        rest = rest_state(s.fields, s.status, s.n, self.physics,
                                          self.rheo_kind, self.rheo)
                        if rest == SETTLING:
                            chunk = 1  # then look again
                    if rest == HELD:
                        rest_for(s.fields, s.status, s.n, self.rheo_kind, self.rheo,
                                 t_end - self.time)
                        self.time = t_end
                    else:
                        steps = self._advance(t_end, chunk, stop_at_rest)
                        taken += steps
                        check_chunk(self, t_before, steps)
                    if progress is not None:
                        progress(self.time - t_before)
        finally:
            self.wall_time += time.perf_counter() - start
        if not stop_at_rest and (s.n == 0 or not math.isfinite(self._dt)):
            self.time = max(self.time, t_end)  # nothing left to step: the clock still runs
        return taken

    def _advance(self, t_end, chunk, stop_at_rest):
        """One call of the engine, booked; returns the steps it took."""
        s = self.state
        clock = Clock(float(self.time), float(t_end), float(self._dt), int(chunk),
                      bool(stop_at_rest), int(self.n_steps))
        (self.time, self._dt, steps, outflow, self.at_rest, s.pair_lists, s.n,
         s.next_id) = advance(s.arrays, s.n, s.next_id, s.pair_lists, self.terrain.arrays,
                              self.parameters, self.accumulators, self.erosion, clock)
        self.n_steps += steps
        self.outflow += outflow
        s.drop_removed()
        return steps

    def volume_balance(self, finished=False):
        """The ledger now; with ``finished`` every particle left counts as deposited."""
        s = self.state
        live = s.status[: s.n] != REMOVED
        volume = s.row(VOL)
        resting = live & ((s.status[: s.n] == RESTING) | finished)
        return VolumeBalance(
            initial=self.initial_volume,
            entrained=float(self.eroded_volume.sum()),
            flowing=float(volume[live & ~resting].sum()),
            deposited=float(volume[resting].sum()),
            outflow=self.outflow,
        )

    def node_fields(self, finished=False, whole=False):
        """Mapped depth, speed and deposit thickness over the nodes the flow has reached.

        Returns ``(rows, cols, depth, speed, deposit)``: the 2D arrays cover the window of
        nodes ``[rows, cols]`` of the grid (slices) that holds every node the particles'
        volume has been mapped to since the start, so the nodes outside it hold zero;
        ``whole`` makes the window the whole grid.
        """
        s = self.state
        t = self.terrain.arrays
        accumulators = self.accumulators
        with deferred_signals():  # compiled code, compiled on the first call
            rows, cols, depth, speed = window_depth_and_speed(
                s.fields, s.status, s.n, t, accumulators, whole=whole)
            if finished:
                deposit = depth.copy()
            else:
                # the resting particles lie within the window already: it does not grow
                _, _, deposit, _ = window_depth_and_speed(
                    s.fields, s.status, s.n, t, accumulators, resting_only=True, whole=whole)
        return rows, cols, depth, speed, deposit
