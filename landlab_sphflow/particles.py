"""Particle state as a struct of arrays: one contiguous row per field of a 2D array.

Rows are addressed by the module constants below (compile-time constants in numba code).
Columns ``[0, n)`` are real particles; the columns after them hold the mirror ghosts that
the engine rebuilds every step. The engine reorders the real particles by cell now and
then, for memory locality; row ``PID`` keeps each particle's original index. ``status``
says whether a particle flows, rests or has left the domain (its volume is then in the
outflow ledger).
"""
import numpy as np
import xarray as xr

X, Y, VX, VY, VOL, H, ELL, P1, AX, AY, GN, SIGNAL, PF, CS, SXX, SXY, SYY, XOLD, YOLD = range(19)
DUDX, DUDY, DVDX, DVDY, MUEFF = range(19, 24)
HWREL = 24
"""Row of each particle's saturated fraction h_w / h (the rheology's hw_rel, or sampled from
hydrology fields at its source node)."""
PID = 25
"""Row holding each particle's index at seeding: the engine reorders columns by cell."""
N_FIELDS = 26

FLOWING = 0
RESTING = 1
REMOVED = 2

GHOST_FACTOR = 4
"""Columns reserved per real particle: itself and its up to three mirror ghosts."""
PARTNERS_PER_PARTICLE = 28
"""Partner-list slots first allocated per real particle (the engine grows them if needed)."""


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
    """

    def __init__(self, x, y, volume, smoothing_length, saturation=0.0):
        n = len(x)
        self.n = n
        self.fields = np.zeros((N_FIELDS, max(GHOST_FACTOR * n, 1)), dtype=np.float64)
        self.fields[X, :n] = x
        self.fields[Y, :n] = y
        self.fields[VOL, :n] = volume
        self.fields[ELL, :n] = smoothing_length
        self.fields[HWREL, :n] = saturation
        self.fields[PID, :n] = np.arange(n)
        self.status = np.full(self.fields.shape[1], FLOWING, dtype=np.int8)
        columns = self.fields.shape[1]
        self.cell_of = np.zeros(columns, dtype=np.int32)
        self.order = np.zeros(columns, dtype=np.int32)
        self.ghost_source = np.zeros(columns, dtype=np.int32)
        self.ghost_mirror = np.zeros(columns, dtype=np.int8)
        # partner lists (see sph.neighbours): counts, first slots, entries; reverse lists
        self.pair_count = np.zeros(columns, dtype=np.int32)
        self.pair_start = np.zeros(columns + 1, dtype=np.int64)
        self.partners = np.zeros(PARTNERS_PER_PARTICLE * columns // GHOST_FACTOR,
                                 dtype=np.int32)
        self.reverse_start = np.zeros(n + 1, dtype=np.int64)
        self.reverse = np.zeros(max(n // 8, 16), dtype=np.int32)

    def row(self, index):
        """View of one field for the real particles (in the engine's current order)."""
        return self.fields[index, : self.n]

    @property
    def live(self):
        return self.status[: self.n] != REMOVED

    def to_dataset(self):
        """Real particles still in the domain as an ``xarray.Dataset`` (one row each).

        Rows are in seeding order; the ``particle`` coordinate is the index at seeding.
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
            "volume": (f[VOL], "m**3", "particle volume"),
            "basal_pore_pressure": (f[P1], "Pa", "basal excess pore pressure P1"),
            "saturated_fraction": (f[HWREL], "1", "saturated basal layer over depth, h_w / h"),
            "smoothing_length": (f[ELL], "m", "SPH smoothing length"),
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
