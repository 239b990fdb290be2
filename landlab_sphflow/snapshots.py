"""Snapshots of a run: flow depth and speed every ``output_interval`` seconds, as a time
series (``xarray.Dataset``, NetCDF-ready) over the window of nodes the flow reached.

:class:`SnapshotRecorder` steps a :class:`~landlab_sphflow.simulation.Simulation` to each
step by step and keeps the mapped fields of the window the flow has reached so far after
the first step that reaches each snapshot time (so a snapshot's time is that step's, at
most one time step after the nominal one, and the run takes the same steps as without
snapshots). A whole-event run that comes to rest between two snapshot times adds
one last snapshot then; once the mass is at rest (or gone) nothing changes any more and no
further snapshot is taken.
"""
import math

import numpy as np
import xarray as xr

from .particles import VOL, X, Y


class SnapshotRecorder:
    """Record flow depth and speed at t = 0, interval, 2 interval, ...

    Parameters
    ----------
    interval : float
        Time between snapshots (s), > 0.
    """

    def __init__(self, interval):
        self.interval = float(interval)
        self._frames = []
        self._taken = 0  # snapshots on the interval's times so far
        self._ended = False  # the frame of the mass at rest (or gone) is taken

    @property
    def next_time(self):
        return self._taken * self.interval

    def start(self, sim):
        """Record the snapshot at t = 0 (the state as set up)."""
        self.record(sim)
        self._taken = 1

    def record(self, sim):
        """Keep the fields of ``sim`` now (window of reached nodes) and its centre of mass."""
        rows, cols, depth, speed, _ = sim.node_fields(finished=False)
        s = sim.state
        live = s.live
        volume = s.row(VOL)[live]
        total = float(volume.sum())
        # sums of products, not np.dot: a long BLAS dot runs on OpenBLAS's threads, which
        # then spin and take the cores from the engine's next chunk
        centre = ((float(np.sum(volume * s.row(X)[live])) / total,
                   float(np.sum(volume * s.row(Y)[live])) / total) if total > 0
                  else (math.nan, math.nan))
        self._frames.append((sim.time, rows, cols, depth.copy(), speed.copy(), centre, total))

    def run(self, sim, t_end, progress=None, stop_at_rest=True):
        """Advance ``sim`` to ``t_end`` as :meth:`Simulation.run` does, recording on the way.

        Records after the first step that reaches each snapshot time, so the run takes
        the steps it takes without snapshots (its results differ at round-off level only,
        from where the engine's calls begin and end).
        """
        while sim.time < t_end:
            if sim.at_rest and sim.n_steps > 0 or not sim.state.live.any():
                if not self._ended:  # the last frame: the deposit (or nothing left)
                    if self._frames[-1][0] < sim.time:
                        self.record(sim)
                    self._ended = True
                sim.run(t_end, progress=progress, stop_at_rest=stop_at_rest)
                return
            # whole chunks while the snapshot is many steps away (the step size changes
            # slowly), single steps near it
            ahead = (self.next_time - sim.time) / sim._dt if sim._dt > 0 else 0.0
            chunk = max(1, int(0.8 * ahead)) if math.isfinite(ahead) else 1
            taken = sim.run(t_end, progress=progress, max_steps=chunk,
                            stop_at_rest=stop_at_rest)
            if sim.time >= self.next_time:
                self.record(sim)
                self._taken = math.floor(sim.time / self.interval) + 1
            elif taken == 0:
                return

    def to_dataset(self, grid):
        """The snapshots as a dataset on ``(time, y, x)`` over the window reached in all.

        Variables ``flow_depth`` (m) and ``flow_speed`` (m/s), as the component's
        ``runout__flow_depth`` and ``runout__flow_speed``; ``centre_of_mass_x``,
        ``centre_of_mass_y`` (m) and ``volume`` (m**3, in the domain) on ``time``.
        """
        if not self._frames:
            raise ValueError("no snapshot was recorded")
        row_lo = min(f[1].start for f in self._frames)
        row_hi = max(f[1].stop for f in self._frames)
        col_lo = min(f[2].start for f in self._frames)
        col_hi = max(f[2].stop for f in self._frames)
        if row_hi <= row_lo or col_hi <= col_lo:  # nothing mapped: keep one node
            row_lo, row_hi, col_lo, col_hi = 0, 1, 0, 1
        shape = (len(self._frames), row_hi - row_lo, col_hi - col_lo)
        depth = np.zeros(shape)
        speed = np.zeros(shape)
        for k, (_, rows, cols, h, v, _, _) in enumerate(self._frames):
            window = (k, slice(rows.start - row_lo, rows.stop - row_lo),
                      slice(cols.start - col_lo, cols.stop - col_lo))
            depth[window] = h
            speed[window] = v
        x = np.asarray(grid.x_of_node).reshape(grid.shape)[0, col_lo:col_hi]
        y = np.asarray(grid.y_of_node).reshape(grid.shape)[row_lo:row_hi, 0]
        time = np.array([f[0] for f in self._frames])
        centres = np.array([f[5] for f in self._frames]).reshape(-1, 2)
        return xr.Dataset(
            {
                "flow_depth": (("time", "y", "x"), depth,
                               {"units": "m", "long_name": "vertical thickness of the flow"}),
                "flow_speed": (("time", "y", "x"), speed,
                               {"units": "m/s", "long_name": "depth-averaged flow speed"}),
                "centre_of_mass_x": ("time", centres[:, 0], {
                    "units": "m", "long_name": "x of the centre of mass in the domain"}),
                "centre_of_mass_y": ("time", centres[:, 1], {
                    "units": "m", "long_name": "y of the centre of mass in the domain"}),
                "volume": ("time", np.array([f[6] for f in self._frames]), {
                    "units": "m**3", "long_name": "volume of the mass in the domain"}),
            },
            coords={
                "time": ("time", time, {"units": "s", "long_name": "time since release"}),
                "x": ("x", x, {"units": "m", "long_name": "x of node columns"}),
                "y": ("y", y, {"units": "m", "long_name": "y of node rows"}),
            },
            attrs={"output_interval": self.interval, "dx": float(grid.dx),
                   "dy": float(grid.dy)},
        )
