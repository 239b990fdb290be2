"""Particle state as a struct of arrays: one contiguous row per field of a 2D array.

Rows are addressed by the module constants below (compile-time constants in numba code).
Columns ``[0, n)`` are real particles; the columns after them hold the mirror ghosts that
the engine rebuilds every step. The engine reorders the real particles by cell now and
then, for memory locality; row ``PID`` keeps each particle's original index. ``status``
says whether a particle flows, rests or is gone: it left the domain (its volume is then in
the outflow ledger) or was merged into another (its volume is then zero,
:mod:`~landlab_sphflow.sph.merging`).
"""
import mmap

import numpy as np
import xarray as xr

from .layout import PairLists, Particles

X, Y, VX, VY, VOL, H, ELL, P1, AX, AY, GN, SIGNAL, PF, CS, SXX, SXY, SYY, XOLD, YOLD = range(19)
DUDX, DUDY, DVDX, DVDY, MUEFF = range(19, 24)
HWREL = 24
"""Row of each particle's saturated fraction h_w / h (the rheology's hw_rel, or sampled from
hydrology fields at its source node)."""
PID = 25
"""Row holding each particle's id: its index at seeding, or for a daughter of a split the
next free number (the engine reorders columns by cell)."""
ZS, ZX, ZY = 26, 27, 28
"""Rows of the basal surface's elevation Z and gradient (Z_x, Z_y) at each particle, sampled
at the last rate evaluation: the particle's vertical velocity along the surface is
Z_x v_x + Z_y v_y."""
ENERGY = 29
"""Row of each particle's specific mechanical energy budget g Z + |v_3D|**2 / 2 (m**2/s**2),
changed only by the work of the pair forces and of the basal resistance
(see :func:`~landlab_sphflow.sph.integrator.energy_consistent_speed`)."""
PAIR_WORK, BASAL_WORK = 30, 31
"""Rows of the work per unit mass (m**2/s**2) done on each particle since its release by the
pair forces (pressure, artificial viscosity, Bingham stresses) and by the basal resistance
(never positive): the two terms that change ``ENERGY``."""
GENERATION = 32
"""Row of the number of times each particle's line was split (see
:mod:`~landlab_sphflow.sph.splitting`) less the merges that undid a split
(:mod:`~landlab_sphflow.sph.merging`), at least 0: 0 for a seeded particle."""
VX_STAGE, VY_STAGE, AX_STRESS, AY_STRESS = 33, 34, 35, 36
"""Scratch rows of the in-plane stress's sub-steps (:mod:`~landlab_sphflow.sph.viscous`):
the velocity of the stage before last and the stress divergence."""
FXX, FXY, FYX, FYY = 37, 38, 39, 40
"""Rows of each particle's deformation gradient F since it was seeded, split or merged,
scaled to a unit determinant: the shape its column has taken (the area is V / h), whose
longest axis a split divides (see :mod:`~landlab_sphflow.sph.splitting`)."""
PRESSURE_ACCEL = 41
"""Row of the magnitude of each particle's pressure acceleration from its pairs (m/s**2) at
the last rate evaluation, for the time step's force limit
(:func:`~landlab_sphflow.sph.integrator.particle_time_step`)."""
N_FIELDS = 42

(CX, CY, CVOL, CELL, CINVS, CWNORM, CGNORM, CVX, CVY, CCS, CPF, CH, CSXX, CSXY,
 CSYY, CCHANGES) = range(16)
"""Rows of ``ParticleState.by_cell``: the fields the pair loops read (and the kernel
constants of each smoothing length, see :func:`~landlab_sphflow.sph.kernels.kernel_constants`),
copied in cell order every step, so that a row of cells is one contiguous run of memory
the loops can walk in SIMD lanes (see :mod:`~landlab_sphflow.sph.neighbours`). Row
``CCHANGES`` counts the changes of smoothing length along that order (see
:func:`~landlab_sphflow.sph.neighbours.count_length_changes`)."""
N_CELL_ROWS = 16

FLOWING = 0
RESTING = 1
REMOVED = 2

GHOST_FACTOR = 4
"""Columns reserved per real particle: itself and its up to three mirror ghosts."""
ONE_SIDED_PER_PARTICLE = 4
"""One-sided list slots first allocated per real particle (the engine grows them if needed)."""


def lazy_zeros(shape, dtype):
    """A zeroed array whose pages cost memory only once written.

    numpy asks the kernel for 2 MiB pages on large arrays, so a few written columns of a
    row would make megabytes of the untouched ghost columns around them resident. An
    anonymous mapping with normal pages keeps resident only what the engine writes.
    """
    dtype = np.dtype(dtype)
    count = int(np.prod(shape))
    buffer = mmap.mmap(-1, max(count * dtype.itemsize, 1))
    if hasattr(mmap, "MADV_NOHUGEPAGE"):  # Linux; elsewhere there are no such pages
        buffer.madvise(mmap.MADV_NOHUGEPAGE)
    return np.frombuffer(buffer, dtype=dtype, count=count).reshape(shape)


class ParticleState:
    """The particles of one run.

    Parameters
    ----------
    x, y : array_like
        Horizontal positions (m).
    volume : array_like
        Particle volumes V_I (m**3): vertical thickness times horizontal area.
    smoothing_length : array_like
        Initial smoothing lengths (m).
    saturation : float or array_like, optional
        Saturated fraction h_w / h of each particle's column (hw_rel), in [0, 1].
    capacity : int, optional
        Most real particles the run may hold (default: those given).
    """

    def __init__(self, x, y, volume, smoothing_length, saturation=0.0, capacity=None):
        n = len(x)
        self.n = n
        self.next_id = n
        """Id the next particle made by a split takes (the seeded ones are 0 .. n - 1)."""
        # room for the particles splits add (sph.splitting); a page costs memory only once
        # the engine writes it
        capacity = max(n if capacity is None else int(capacity), n)
        columns = max(GHOST_FACTOR * capacity, 1)
        self.fields = lazy_zeros((N_FIELDS, columns), np.float64)
        self.status = lazy_zeros(columns, np.int8)  # zero is FLOWING
        self.cell_of = lazy_zeros(columns, np.int32)
        self.order = lazy_zeros(columns, np.int32)
        self.ghost_source = lazy_zeros(columns, np.int32)
        self.ghost_mirror = lazy_zeros(columns, np.int8)
        self.by_cell = lazy_zeros((N_CELL_ROWS, columns), np.float64)
        # one-sided lists (see sph.neighbours): counts, first slots, entries; reverse lists
        self.pair_count = lazy_zeros(columns, np.int32)
        self.pair_start = lazy_zeros(columns + 1, np.int64)
        self.partners = lazy_zeros(ONE_SIDED_PER_PARTICLE * capacity, np.int32)
        self.reverse_start = np.zeros(capacity + 1, dtype=np.int64)
        self.reverse = np.zeros(max(capacity // 8, 16), dtype=np.int32)
        self.fields[X, :n] = x
        self.fields[Y, :n] = y
        self.fields[VOL, :n] = volume
        self.fields[ELL, :n] = smoothing_length
        self.fields[HWREL, :n] = saturation
        self.fields[PID, :n] = np.arange(n)
        self.fields[FXX, :n] = 1.0
        self.fields[FYY, :n] = 1.0
        self._merged = []  # ids of merged particles whose columns were dropped

    @property
    def arrays(self):
        """The state as the engine takes it, a :class:`~landlab_sphflow.layout.Particles`."""
        return Particles(self.fields, self.status, self.by_cell, self.cell_of, self.order,
                         self.ghost_source, self.ghost_mirror)

    @property
    def pair_lists(self):
        """The partner lists, a :class:`~landlab_sphflow.layout.PairLists`; set it to keep
        the arrays the engine returns (they grow)."""
        return PairLists(self.pair_count, self.pair_start, self.partners, self.reverse_start,
                         self.reverse)

    @pair_lists.setter
    def pair_lists(self, lists):
        self.partners = lists.partners
        self.reverse = lists.reverse

    def row(self, index):
        """View of one field for the real particles (in the engine's current order)."""
        return self.fields[index, : self.n]

    @property
    def live(self):
        return self.status[: self.n] != REMOVED

    @property
    def merged_ids(self):
        """Ids of the particles merged into others so far (gone with no volume: one that
        left the domain keeps the volume it carried out)."""
        gone = (self.status[: self.n] == REMOVED) & (self.fields[VOL, : self.n] == 0.0)
        return np.concatenate(self._merged + [self.fields[PID, : self.n][gone]]).astype(
            np.int64)

    def drop_removed(self):
        """Take the columns of the particles gone (merged, or out of the domain: the ledger
        holds their volume) out of ``[0, n)``, the others keeping their order, so that the
        room they leave can take the daughters of splits. Returns how many went."""
        n = self.n
        gone = self.status[:n] == REMOVED
        count = int(gone.sum())
        if count == 0:
            return 0
        merged = gone & (self.fields[VOL, :n] == 0.0)
        self._merged.append(self.fields[PID, :n][merged].copy())
        keep = np.flatnonzero(~gone)
        m = keep.size
        self.fields[:, :m] = self.fields[:, keep]
        self.status[:m] = self.status[keep]
        self.pair_count[:m] = self.pair_count[keep]
        self.n = m
        return count

    def to_dataset(self):
        """Real particles still in the domain as an ``xarray.Dataset`` (one row each).

        Rows are in order of ``particle``: the index at seeding (0 .. n - 1), then the
        daughters of splits numbered on from there as they were made.
        """
        live = np.flatnonzero(self.live)
        keep = live[np.argsort(self.fields[PID, live], kind="stable")]
        f = self.fields[:, keep]
        data = {
            "x": (f[X], "m", "horizontal position, x"),
            "y": (f[Y], "m", "horizontal position, y"),
            "flow_depth": (f[H], "m", "vertical flow thickness by SPH summation"),
            "vx": (f[VX], "m/s", "depth-averaged velocity, x"),
            "vy": (f[VY], "m/s", "depth-averaged velocity, y"),
            "vz": (f[ZX] * f[VX] + f[ZY] * f[VY], "m/s",
                   "vertical velocity along the basal surface"),
            "speed": (np.sqrt(f[VX] ** 2 + f[VY] ** 2 + (f[ZX] * f[VX] + f[ZY] * f[VY]) ** 2),
                      "m/s", "depth-averaged speed along the basal surface"),
            "elevation": (f[ZS], "m", "elevation of the basal surface under the particle"),
            "energy": (f[ENERGY], "m**2/s**2",
                       "specific mechanical energy budget g Z + speed**2 / 2"),
            "pair_work": (f[PAIR_WORK], "m**2/s**2",
                          "work per unit mass of the pair forces since release"),
            "basal_work": (f[BASAL_WORK], "m**2/s**2",
                           "work per unit mass of the basal resistance since release"),
            "volume": (f[VOL], "m**3", "particle volume"),
            "basal_pore_pressure": (f[P1], "Pa", "basal excess pore pressure P1"),
            "saturated_fraction": (f[HWREL], "1", "saturated basal layer over depth, h_w / h"),
            "smoothing_length": (f[ELL], "m", "SPH smoothing length"),
            "split_generation": (f[GENERATION], "1", "splits of the particle's line less merges"),
        }
        ds = xr.Dataset(
            {
                name: ("particle", values, {"units": units, "long_name": long_name})
                for name, (values, units, long_name) in data.items()
            },
            coords={"particle": f[PID].astype(np.int64)},
        )
        ds["at_rest"] = ("particle", self.status[keep] == RESTING)
        return ds
