"""SPHRunout: the Landlab component (Landlab glue only)."""

import inspect

from landlab import Component, RasterModelGrid

from .coupling import (
    apply_terrain_change,
    terrain_change,
)
from .fields import component_info, write_outputs
from .inputs import (
    check_output_interval,
    check_scalar_keywords,
    check_source,
    check_switch,
    positive,
    read_erodible_volume,
    read_saturation,
    read_soil_field,
    seed_source,
)
from .interrupts import deferred_signals
from .progress import simulated_time_bar
from .rheology import RHEOLOGIES, Frictional
from .simulation import MERGE_AREA, Simulation
from .snapshots import SnapshotRecorder
from .terrain import Terrain


class SPHRunout(Component):
    """Runout of a flow-like landslide by depth-integrated, coupled SPH.

    The model of Pastor et al. (2009): particles are columns of material moving with the
    depth-averaged velocity over the terrain ``topographic__elevation`` (thickness vertical,
    coordinates horizontal), with depth by SPH summation, the pressure term, gravity along
    the basal surface with its curvature (centripetal) term, a basal rheology and, for
    frictional material, a basal excess pore pressure that dissipates. Closed nodes are
    frictionless walls on the faces of their cells; particles that reach an open boundary
    node or leave the grid are removed and booked as outflow.

    Parameters
    ----------
    grid : RasterModelGrid
        The grid; needs ``topographic__elevation`` at nodes.
    source_mask : array of bool or str, optional
        Nodes of the released mass, as a boolean node array or the name of a node field.
        Without a source the component holds no particles and running it only advances
        its clock (the output fields stay zero, arrival times NaN).
    source_thickness : float, array or str, optional
        Vertical thickness (m) of the released mass at the source nodes: a scalar, a node
        array or the name of a node field. Required with a source.
    rheology : Frictional, Bingham or Voellmy, optional
        Basal and internal stress law; default ``Frictional(tan_phi=0.4)``.
    density : float, optional
        Density of the mixture (kg/m**3).
    fluid_density : float, optional
        Density of the pore fluid (kg/m**3).
    particle_spacing : float, optional
        Spacing of the seeding lattice (m); default half the node spacing, at most twice
        it. The smoothing length starts at 1.3 times this (more at finer spacings, whose
        kernels take more neighbours so that the results converge:
        :func:`~landlab_sphflow.sph.kernels.smoothing_ratio`) and grows where the flow thins.
        A spacing that would seed more particles than the memory available holds is
        refused before anything is allocated.
    max_duration : float, optional
        A whole-event run stops at this simulated time (s) if the mass is still moving.
    depth_threshold : float, optional
        Flow depth (m) above which a node counts as reached (arrival, peaks).
    rest_speed : float, optional
        A whole-event run ends once no particle is faster than this (m/s); the mass is
        then put at rest. Masses below their yield state stop exactly (speed 0) without
        it; it ends the slow creep of deposits near their critical state (a Bingham slump
        approaches eq. 52's profile only asymptotically).
    stop_kinetic_fraction : float or None, optional
        A whole-event run also ends once the kinetic energy of the mass (along the surface)
        has fallen to this fraction of its peak over the event (AvaFrame's kinetic-energy
        stopping criterion; 0 turns it off). It ends events whose last stragglers keep
        sliding on slopes steeper than their friction angle; the mass is then put at rest
        where it is. ``None``: the rheology's ``kinetic_stop_fraction``, 0.01 for
        Frictional and Voellmy, 0 for Bingham (a slump creeps towards its yield state
        with far less than 1 % of its peak kinetic energy, and ends at ``rest_speed``).
    max_particle_growth : float, optional
        Where the flow thins, particles split to keep its resolution (a dam-break tip, a
        spreading sheet; :mod:`~landlab_sphflow.sph.splitting`), until the run holds this
        many times the particles it seeded; 1 (the default) turns splitting off. 2 sharpens
        dam-break fronts on the grid fields (``benchmarks/fronts.py`` against ``fronts.py
        --growth 1``: the Ritter front at 1 % of the reservoir depth -1.7 % instead of
        -24.7 %, Stoker's middle depth -0.5 % instead of +5.7 %) at the cost of the
        particles it adds; on the real avalanche DEMs of ``benchmarks/real_terrain.py``
        (``--max-particle-growth 2``) it made the runs 1.7-2.1 times as long and left the
        hazard metrics as they were (see ``docs/physics.md``).
    merge_area : float, optional
        Where the flow piles up, a particle whose column (volume over depth) covers less
        than this many seeding cells merges with its nearest crowded neighbours; merged
        particles split back where the flow thins (:mod:`~landlab_sphflow.sph.merging`).
        It keeps thick flows and deposits cheap: avaHit 66 -> 48 s, avaGar 12.7 -> 7.0 s
        (``benchmarks/real_terrain.py [--merge-area 0]``, ``docs/physics.md``). 0: off.
    progress : bool, optional
        Show a progress bar (simulated time) during whole-event runs, and say so (once
        per process) where the numba engine is about to compile (about a minute with an
        empty numba cache).
    entrainment_coefficient : float, optional
        E_s (1/m) of the erosion law e = E_s h |v| along the path, so a particle's volume
        grows as V_0 exp(E_s s) over a path length s; 0 (default) turns entrainment off.
        The bed erodes down to the erodible depth at most; entrained material enters at
        rest (momentum is kept) and is booked as ``volume_balance.entrained``. Output:
        ``runout__erosion_depth``.
    erodible_depth : str, optional
        Name of the node field with the soil depth over bedrock (m), the erodible depth;
        default ``soil__depth``, or ``soil__thickness`` where only that exists. Required
        with entrainment. Source nodes erode only the soil below their released thickness.
    source_in_topography : bool, optional
        False (default): the source is a mass placed on ``topographic__elevation`` (a tank,
        a dam break, a rock-fall deposit to remobilise). True: ``topographic__elevation``
        already includes the source (a pre-failure DEM, soil that fails): the flow then
        runs on the failure surface, the topography less the source thickness, so a mass
        that fills its own scar starts from the real slopes. Use True with
        ``update_topography`` for a landslide: the source is then taken out of a surface
        it was part of.
    update_topography : bool, optional
        Once the event has ended (a whole-event run, or a ``dt`` run after which the mass
        is at rest or gone), take the source and the erosion out of
        ``topographic__elevation`` and add the deposit; the soil depth field (if the grid
        has one) changes by the same amount and the bedrock not at all, so
        ``bedrock__elevation + soil__depth == topographic__elevation`` keeps holding. The
        source must then not be thicker than the soil. Applied once per component.
    saturation : str or array, optional
        Saturated fraction hw_rel = h_w / h per node, replacing the Frictional rheology's
        scalar ``hw_rel`` (each particle takes the value at its source node; P1(0) follows
        from ``pw_rel``, see :mod:`landlab_sphflow.coupling`): ``"soil__mean_relative_wetness"``
        (LandslideProbability's wetness, clipped to [0, 1]), ``"water_table__elevation"``
        (with ``aquifer_base__elevation``: the saturated fraction of the column between
        them and the surface), or any node field name or node array of values in [0, 1].
    output_interval : float, optional
        Keep a snapshot of flow depth and speed every this many simulated seconds (and at
        t = 0), read back as the time series :attr:`snapshots`; None (default) keeps
        none. Each is taken after the first time step that reaches its time; the steps
        are those of a run without snapshots.

    Examples
    --------
    A mass released on a 20 degree plane runs out onto a flat floor and stops there:

    >>> import numpy as np
    >>> from landlab import RasterModelGrid
    >>> from landlab_sphflow import SPHRunout, Frictional
    >>> grid = RasterModelGrid((12, 40), xy_spacing=2.0)
    >>> x = grid.x_of_node
    >>> slope = np.tan(np.radians(20.0))
    >>> z = grid.add_field("topographic__elevation", np.maximum(50.0 - x, 0.0) * slope, at="node")
    >>> source = (x > 4.0) & (x < 14.0) & (grid.y_of_node > 6.0) & (grid.y_of_node < 16.0)
    >>> sph = SPHRunout(grid, source_mask=source, source_thickness=2.0,
    ...                 rheology=Frictional(tan_phi=0.3), particle_spacing=1.0)
    >>> sph.run_one_step()
    >>> sph.at_rest
    True
    >>> bool(sph.volume_balance.relative_error < 1e-10)
    True
    >>> reached = ~np.isnan(grid.at_node["runout__arrival_time"])
    >>> bool(x[reached].max() > 50.0)
    True
    """

    _name = "SPHRunout"

    _unit_agnostic = False

    _cite_as = """@article{pastor2009depth,
  author = {Pastor, M. and Haddad, B. and Sorbino, G. and Cuomo, S. and Drempetic, V.},
  title = {A depth-integrated, coupled SPH model for flow-like landslides and related phenomena},
  journal = {International Journal for Numerical and Analytical Methods in Geomechanics},
  volume = {33},
  number = {2},
  pages = {143--172},
  year = {2009},
  doi = {10.1002/nag.705}
}"""

    _info = component_info()

    def __init__(
        self,
        grid,
        source_mask=None,
        source_thickness=None,
        rheology=None,
        density=2000.0,
        fluid_density=1000.0,
        particle_spacing=None,
        max_duration=600.0,
        depth_threshold=0.05,
        rest_speed=1e-3,
        stop_kinetic_fraction=None,
        max_particle_growth=1.0,
        merge_area=MERGE_AREA,
        progress=False,
        entrainment_coefficient=0.0,
        erodible_depth=None,
        update_topography=False,
        saturation=None,
        source_in_topography=False,
        output_interval=None,
        **kwargs,
    ):
        if kwargs:
            raise ValueError(
                f"SPHRunout got unknown keyword argument(s): {', '.join(sorted(kwargs))}; "
                f"valid keywords are: {', '.join(_keywords())}"
            )
        if not isinstance(grid, RasterModelGrid):
            raise ValueError(
                f"SPHRunout needs a RasterModelGrid, got {type(grid).__name__}"
            )
        super().__init__(grid)
        rheology = Frictional(tan_phi=0.4) if rheology is None else rheology
        if not isinstance(rheology, RHEOLOGIES):
            raise ValueError(
                "rheology must be a Frictional, Bingham or Voellmy instance, "
                f"got {type(rheology).__name__}"
            )
        checked = check_scalar_keywords(grid, density, fluid_density, particle_spacing,
                                        max_duration, depth_threshold, rest_speed,
                                        stop_kinetic_fraction, max_particle_growth,
                                        merge_area)
        density, fluid_density = checked["density"], checked["fluid_density"]
        spacing = checked["particle_spacing"]
        self._max_duration = checked["max_duration"]
        depth_threshold, rest_speed = checked["depth_threshold"], checked["rest_speed"]
        stop_kinetic_fraction = checked["stop_kinetic_fraction"]
        if stop_kinetic_fraction is None:
            stop_kinetic_fraction = rheology.kinetic_stop_fraction
        max_particle_growth = checked["max_particle_growth"]
        self._progress = bool(progress)
        coefficient = positive("entrainment_coefficient", entrainment_coefficient,
                                allow_zero=True)
        update_topography = check_switch("update_topography", update_topography)
        source_in_topography = check_switch("source_in_topography", source_in_topography)
        soil_field = read_soil_field(grid, erodible_depth, coefficient > 0.0)
        output_interval = check_output_interval(output_interval)

        kind, elevation, mask, thickness = check_source(grid, source_mask, source_thickness)

        erodible = read_erodible_volume(grid, soil_field, coefficient, thickness, kind,
                                         update_topography)
        node_saturation = read_saturation(grid, saturation, rheology, mask, elevation)

        shape = grid.shape
        x0, y0 = float(grid.x_of_node[0]), float(grid.y_of_node[0])
        basal = elevation - thickness if source_in_topography else elevation
        terrain = Terrain(basal.reshape(shape), kind.reshape(shape), x0, y0, grid.dx, grid.dy)
        x, y, volume, seeded_at = seed_source(grid, mask, thickness, spacing)
        particle_saturation = None if node_saturation is None else node_saturation[seeded_at]
        if self._progress and len(x):
            from .engine_cache import announce_compilation

            announce_compilation()
        self._sim = Simulation(terrain, x, y, volume, spacing, rheology, density,
                               fluid_density, depth_threshold, rest_speed,
                               stop_kinetic_fraction=stop_kinetic_fraction,
                               max_particle_growth=max_particle_growth,
                               merge_area=checked["merge_area"],
                               saturation=particle_saturation,
                               entrainment_coefficient=coefficient,
                               erodible_volume=erodible)
        self._rheology = rheology
        self._finished = False
        self._source = thickness
        self._soil_field = soil_field
        self._update_topography = update_topography
        self._topography_updated = False
        self.initialize_output_fields()
        self._write_fields(whole=True)
        self._snapshots = None
        if output_interval is not None:
            self._snapshots = SnapshotRecorder(output_interval)
            self._snapshots.start(self._sim)

    def run_one_step(self, dt=None):
        """Run the whole event (``dt=None``) or advance by ``dt`` seconds.

        A whole-event run stops when every particle is at rest (or slower than
        ``rest_speed``) or at ``max_duration``; the event then counts as ended and all
        remaining mass as deposit. With ``dt`` the mass is stepped to the end of the
        interval even when at rest (its pore pressure keeps dissipating). Peaks and
        arrival times keep accumulating over successive calls. With
        ``update_topography`` the terrain is updated once, after the call that ends the
        event (a whole-event run, or a ``dt`` run after which the mass is at rest or gone).
        The output fields are rewritten over the window of nodes the flow has reached since
        the start; the other nodes keep the values the set-up wrote (zero, NaN arrival).
        A mass at rest that the basal resistance holds stays so: a ``dt`` run then only
        advances the clock and dissipates the pore pressure, without steps.

        Ctrl-C (``KeyboardInterrupt``) stops a call once the chunk of steps it lands in is
        done: the component and its output fields are left as that chunk ended, and a later
        call goes on from there. A run that cannot go on raises
        :class:`~landlab_sphflow.guards.SimulationError` (see :mod:`~landlab_sphflow.guards`).
        """
        sim = self._sim
        if dt is not None:
            dt = positive("dt", dt)
        try:
            if dt is None:
                with simulated_time_bar(self._progress, self._max_duration - sim.time,
                                        sim) as update:
                    self._advance(self._max_duration, progress=update)
            else:
                self._advance(sim.time + dt, stop_at_rest=False)
        except KeyboardInterrupt:
            with deferred_signals():  # the grid shows where the run was stopped
                self._write_fields()
            raise
        with deferred_signals():
            self._finished = dt is None
            self._write_fields()
            ended = self._finished or self.at_rest
            if self._update_topography and ended and not self._topography_updated:
                self._apply_terrain_update()

    def _advance(self, t_end, progress=None, stop_at_rest=True):
        if self._snapshots is None:
            self._sim.run(t_end, progress=progress, stop_at_rest=stop_at_rest)
        else:
            self._snapshots.run(self._sim, t_end, progress=progress, stop_at_rest=stop_at_rest)

    def _apply_terrain_update(self):
        """dz = deposit - source - erosion into the topography and the soil depth, once."""
        at = self.grid.at_node
        change = terrain_change(self._source, at["runout__erosion_depth"],
                                at["runout__deposit_thickness"])
        apply_terrain_change(self.grid, change, self._soil_field)
        self._topography_updated = True

    def _write_fields(self, whole=False):
        write_outputs(self.grid, self._sim, self._finished or self.at_rest, whole)

    @property
    def particles(self):
        """The particles in the domain as an ``xarray.Dataset`` (one row per particle)."""
        return self._sim.state.to_dataset()

    @property
    def snapshots(self):
        """The snapshots of ``output_interval`` as an ``xarray.Dataset`` on ``(time, y, x)``.

        Over the window of nodes the flow has reached (coordinates ``x``, ``y`` of the
        grid's nodes): ``flow_depth`` (m) and ``flow_speed`` (m/s), and the centre of mass
        and volume in the domain on ``time`` (see :mod:`landlab_sphflow.snapshots`).
        """
        if self._snapshots is None:
            raise ValueError("no snapshots: give SPHRunout an output_interval (s)")
        return self._snapshots.to_dataset(self.grid)

    @property
    def volume_balance(self):
        """:class:`~landlab_sphflow.ledger.VolumeBalance` of the run so far."""
        return self._sim.volume_balance(finished=self._finished or self.at_rest)

    @property
    def n_steps(self):
        """Number of time steps taken."""
        return self._sim.n_steps

    @property
    def n_particles(self):
        """Number of particles the run has had: those seeded and the daughters of splits
        (those since merged or gone through an open boundary included; ``particles``
        holds the ones left)."""
        return self._sim.state.next_id

    @property
    def elapsed_time(self):
        """Simulated time since release (s)."""
        return self._sim.time

    @property
    def at_rest(self):
        """True once every particle left in the domain is at rest."""
        return bool(self._sim.at_rest)

    @property
    def topography_updated(self):
        """True once ``update_topography`` has written the event into the terrain."""
        return self._topography_updated

    @property
    def rheology(self):
        """The rheology in use."""
        return self._rheology


def _keywords():
    """SPHRunout's keyword arguments, in the order of its signature."""
    return [name for name, parameter in inspect.signature(SPHRunout.__init__).parameters.items()
            if parameter.kind is inspect.Parameter.POSITIONAL_OR_KEYWORD
            and name not in ("self", "grid")]
