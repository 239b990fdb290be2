"""Names for what the engine is passed: the offsets into its packed parameter vectors, and
its named structures of arrays.

The engine's functions take a few named structures (namedtuples, which numba compiles as
records of their fields) and small float vectors read at these offsets (compile-time
constants in numba code). The rows of the particle state are named in :mod:`.particles`.
Adding a parameter: give it the next offset here, set it where the vector is packed
(``simulation.Simulation``, ``terrain.Terrain`` or the rheology's
``engine_parameters``), read it by name.
"""
from collections import namedtuple

# Simulation.physics: gravity, densities, the CFL number, the depth a node counts as
# reached at, the stopping criteria, the driver's limits (see guards) and HEAD, g times
# the top of the released mass (the most specific energy a split may give a daughter)
G, RHO, RHO_W, CFL, THRESHOLD, REST_SPEED, STOP_KINETIC, SPEED_LIMIT, DT_FLOOR, HEAD = range(10)

# Simulation.law: smoothing length ell = ell0 * (V / (area h))**alpha clipped to [min, max];
# the fraction of its own kernel weight each particle's depth leaves out
# (sph.kernels.lattice_self_correction); the area (in seeding cells) past which a particle
# splits, how many times it may, and the most particles a run may hold (sph.splitting);
# the area (in seeding cells) below which a particle merges with its neighbours, 0 for
# never, and the largest volume a merge may make (m**3) (sph.merging); the least volume a
# particle must have to split (m**3: 0 when splitting is on, else only merged particles
# split back)
(ELL0, AREA, ALPHA, ELL_MIN, ELL_MAX, SELF_DEPTH, SPLIT_AREA, SPLIT_GENERATIONS, MAX_PARTICLES,
 MERGE_AREA, MERGE_VOLUME, SPLIT_VOLUME) = range(12)

# Terrain.geometry: the lower-left node, the node spacings, 1.0 if any node is a wall
X0, Y0, DX, DY, HAS_WALLS = range(5)

# the cells of sph.neighbours.bin_particles: lower-left corner, cell height, columns, rows,
# cell width
CELLS_X0, CELLS_Y0, CELL_HEIGHT, CELL_COLUMNS, CELL_ROWS, CELL_WIDTH = range(6)

# the rheology's parameters (engine_parameters()), by law
TAN_BASAL, HW_REL, PW_REL, B_FACT = range(4)  # Frictional
YIELD_STRESS, VISCOSITY, QUADRATIC, IN_PLANE_STRESS = range(4)  # Bingham
VOELLMY_MU, VOELLMY_XI = range(2)  # Voellmy

# a window of nodes [row_lo, row_hi, col_lo, col_hi] (empty if lo > hi)
ROW_LO, ROW_HI, COL_LO, COL_HI = range(4)

# Simulation.kinetic: the kinetic energy of the mass, its peak over the event and now
KINETIC_PEAK, KINETIC_NOW = range(2)

Particles = namedtuple("Particles", ["fields", "status", "by_cell", "cell_of", "order",
                                     "ghost_source", "ghost_mirror"])
"""The particle state (see :class:`~landlab_sphflow.particles.ParticleState`): the fields,
their status, the cell-ordered copy, each one's cell and the cell order, and each mirror
ghost's source particle and mirror axes."""

PairLists = namedtuple("PairLists", ["count", "start", "partners", "reverse_start",
                                     "reverse"])
"""The one-sided partner lists (their counts, first slots and entries) and the reverse
lists (see :mod:`~landlab_sphflow.sph.neighbours`); ``partners`` and ``reverse`` are
replaced by larger arrays when they grow."""

TerrainArrays = namedtuple("TerrainArrays", ["kind", "wall_distance", "surfaces",
                                             "geometry"])
"""The terrain as the engine reads it (see :class:`~landlab_sphflow.terrain.Terrain`): node
kinds, chessboard distance to the nearest wall, the surfaces sampled, the geometry vector."""

Parameters = namedtuple("Parameters", ["physics", "law", "rheo_kind", "rheo", "stress"])
"""The physics and law vectors, the rheology's code and parameters, and ``stress``: the
parameters again if the law has an in-plane stress, else None (numba then compiles no
stress pass)."""

Accumulators = namedtuple("Accumulators", ["volume", "momentum", "peak_depth", "peak_speed",
                                           "peak_flux", "arrival", "touched", "kinetic"])
"""What the observers keep at nodes: scratch volume and momentum (zero between calls), the
peaks, the arrival time, the window of nodes reached, and the kinetic energy of the mass
(``[peak, now]``)."""

Erosion = namedtuple("Erosion", ["coefficient", "erodible_volume", "eroded_volume"])
"""Entrainment: the coefficient (1/m; 0 is none), the volume each node may still lose and
the volume it lost."""

Clock = namedtuple("Clock", ["t", "t_end", "dt", "max_steps", "stop_at_rest", "step"])
"""One call of the step loop: the time, where to stop, the next step, the most steps,
whether the event ends once the mass is at rest, and the steps taken before the call (the
passes that run every so many steps count from the start of the run)."""
