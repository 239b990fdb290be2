"""One ensemble member: its terrain, source scenario, run and result.

The terrain is built once per ensemble (and sent once to each of a cluster's workers); each
member runs ``SPHRunout`` on a copy of its grid with its own parameters and returns its
output fields and scalars, or the NaN placeholder of a member that failed.
"""
import hashlib
import math
import time
import traceback
from dataclasses import dataclass

import numpy as np
import xarray as xr
from landlab import RasterModelGrid

from ..analysis import DEPOSIT_THRESHOLD, runout_metrics
from ..component import SPHRunout
from ..interrupts import WallClockLimit, wall_clock_limit
from .sampling import (
    run_keywords,
    volume_factor,
)

MEMBER_FIELDS = (
    "runout__peak_flow_depth",
    "runout__peak_velocity",
    "runout__peak_momentum_flux",
    "runout__arrival_time",
    "runout__deposit_thickness",
)
"""Output fields kept for every member by default (the event's peaks, arrival, deposit)."""

MEMBER_SCALARS = (
    "runout_length",
    "runout_angle",
    "length_95",
    "volume_initial",
    "volume_deposited",
    "volume_outflow",
    "volume_relative_error",
    "n_particles",
    "n_steps",
    "elapsed_time",
    "at_rest",
    "wall_time",
)
"""Numbers kept for every member: runout (as ``sphflow demo`` measures it), volumes (m**3),
work and simulated time (s), ``at_rest`` (1 or 0) and the wall time of the run (s)."""

@dataclass(frozen=True)
class SourceScenario:
    """A released mass: the nodes and the vertical thickness (m) at them.

    Parameters
    ----------
    name : str
    mask : ndarray of bool
        Source nodes (one value per node).
    thickness : ndarray of float
        Thickness at nodes (zero off the source); a member's ``volume_factor`` scales it.
    """

    name: str
    mask: np.ndarray
    thickness: np.ndarray


@dataclass(frozen=True)
class EnsembleTerrain:
    """What every member shares: the raster, its elevation and node status, the sources.

    Small enough to send to each worker once; :meth:`make_grid` rebuilds a fresh
    :class:`~landlab.RasterModelGrid` for one member.
    """

    shape: tuple
    spacing: tuple
    xy_of_lower_left: tuple
    elevation: np.ndarray
    status_at_node: np.ndarray
    scenarios: dict

    @classmethod
    def from_grid(cls, grid, scenarios):
        """From a grid with ``topographic__elevation`` and :class:`SourceScenario` s."""
        if not isinstance(grid, RasterModelGrid):
            raise ValueError(f"grid must be a RasterModelGrid, got {type(grid).__name__}")
        if "topographic__elevation" not in grid.at_node:
            raise ValueError("grid needs the node field 'topographic__elevation'")
        return cls(
            shape=tuple(int(n) for n in grid.shape),
            spacing=(float(grid.dx), float(grid.dy)),
            xy_of_lower_left=tuple(float(v) for v in grid.xy_of_lower_left),
            elevation=np.array(grid.at_node["topographic__elevation"], dtype=float),
            status_at_node=np.array(grid.status_at_node),
            scenarios={s.name: s for s in scenarios},
        )

    def make_grid(self):
        """A new grid with this terrain and node status (no other fields)."""
        grid = RasterModelGrid(self.shape, xy_spacing=self.spacing,
                               xy_of_lower_left=self.xy_of_lower_left)
        grid.add_field("topographic__elevation", self.elevation.copy(), at="node")
        grid.status_at_node[:] = self.status_at_node
        return grid

    @property
    def x(self):
        return self.xy_of_lower_left[0] + self.spacing[0] * np.arange(self.shape[1])

    @property
    def y(self):
        return self.xy_of_lower_left[1] + self.spacing[1] * np.arange(self.shape[0])

    def fingerprint(self):
        """SHA-1 of the grid geometry, elevation, node status and every scenario."""
        digest = hashlib.sha1()
        digest.update(repr((self.shape, self.spacing, self.xy_of_lower_left)).encode())
        for array in (self.elevation, self.status_at_node):
            digest.update(np.ascontiguousarray(array).tobytes())
        for name in sorted(self.scenarios):
            scenario = self.scenarios[name]
            digest.update(name.encode())
            digest.update(np.ascontiguousarray(scenario.mask, dtype=bool).tobytes())
            digest.update(np.ascontiguousarray(scenario.thickness, dtype=float).tobytes())
        return digest.hexdigest()


def simulate(grid, source_mask, source_thickness, keywords):
    """Run one member's whole event with :class:`SPHRunout`; returns the finished component.

    The default ``member_function`` of :func:`run_ensemble`. A replacement takes the same
    arguments (a fresh grid, the source, the SPHRunout keywords) and returns a finished
    SPHRunout, e.g. to couple other Landlab components into each member.
    """
    sph = SPHRunout(grid, source_mask=source_mask, source_thickness=source_thickness,
                    **keywords)
    sph.run_one_step()
    return sph


def run_member(terrain, row, settings, fields=MEMBER_FIELDS, member_function=simulate,
               timeout=None):
    """One member: build its grid and keywords, run it, collect fields and numbers.

    ``timeout`` (s of wall-clock time) stops the member's SPHRunout runs between two chunks
    of steps once it has passed (:func:`~landlab_sphflow.interrupts.wall_clock_limit`);
    the member then returns ``{"error": ...}``: it failed, and a retry would only time out
    again.

    Returns
    -------
    dict
        ``fields``: name to a ``(rows, cols)`` array; ``scalars``: :data:`MEMBER_SCALARS`
        (or ``error``: the text of the timeout).
    """
    start = time.perf_counter()
    scenario = terrain.scenarios[row["scenario"]]
    grid = terrain.make_grid()
    thickness = scenario.thickness * volume_factor(row)
    keywords = {**settings, **run_keywords(row), "progress": False}
    try:
        with wall_clock_limit(timeout):
            sph = member_function(grid, scenario.mask, thickness, keywords)
    except WallClockLimit as error:
        return {"error": f"{error_text(error)} (timeout of the member)"}
    wall = time.perf_counter() - start
    metrics = runout_metrics(grid, terrain.elevation, scenario.mask,
                             threshold=DEPOSIT_THRESHOLD)
    balance = sph.volume_balance
    scalars = {
        "runout_length": metrics["runout_length"],
        "runout_angle": metrics["runout_angle"],
        "length_95": metrics["length_95"],
        "volume_initial": balance.initial,
        "volume_deposited": balance.deposited,
        "volume_outflow": balance.outflow,
        "volume_relative_error": balance.relative_error,
        "n_particles": sph.n_particles,
        "n_steps": sph.n_steps,
        "elapsed_time": sph.elapsed_time,
        "at_rest": int(sph.at_rest),
        "wall_time": wall,
    }
    return {
        "fields": {name: np.array(grid.at_node[name]).reshape(terrain.shape)
                   for name in fields},
        "scalars": {name: float(value) for name, value in scalars.items()},
    }


def as_scenarios(sources):
    """Source scenarios from ``(mask, thickness)``, a dict of them, or SourceScenario s.

    Examples
    --------
    >>> mask = np.array([True, False]); thickness = np.array([2.0, 0.0])
    >>> [s.name for s in as_scenarios((mask, thickness))]
    ['source']
    >>> [s.name for s in as_scenarios({"a": (mask, thickness), "b": (mask, thickness)})]
    ['a', 'b']
    """
    if isinstance(sources, SourceScenario):
        sources = [sources]
    elif isinstance(sources, tuple) and len(sources) == 2 and not isinstance(
            sources[0], SourceScenario):
        sources = [SourceScenario("source", *sources)]
    elif isinstance(sources, dict):
        sources = [SourceScenario(str(name), *value) for name, value in sources.items()]
    scenarios = []
    for scenario in sources:
        if not isinstance(scenario, SourceScenario):
            raise ValueError(
                "sources must be (mask, thickness), a dict of name to (mask, thickness) or "
                f"SourceScenario objects, got an item of type {type(scenario).__name__}"
            )
        scenarios.append(SourceScenario(
            scenario.name,
            np.asarray(scenario.mask).astype(bool),
            np.where(np.asarray(scenario.mask).astype(bool),
                     np.asarray(scenario.thickness, dtype=float), 0.0),
        ))
    if not scenarios:
        raise ValueError("sources must hold at least one source scenario")
    names = [s.name for s in scenarios]
    if len(set(names)) != len(names):
        raise ValueError(f"source scenario names must be unique, got {names}")
    return scenarios


def member_dataset(terrain, result, key):
    data_vars = {name: (("y", "x"), values) for name, values in result["fields"].items()}
    data_vars.update({name: ((), value) for name, value in result["scalars"].items()})
    return xr.Dataset(data_vars, coords={"x": terrain.x, "y": terrain.y},
                      attrs={"member_key": key})


def failed_dataset(terrain, fields):
    nan = np.full(terrain.shape, np.nan)
    data_vars = {name: (("y", "x"), nan) for name in fields}
    data_vars.update({name: ((), math.nan) for name in MEMBER_SCALARS})
    return xr.Dataset(data_vars, coords={"x": terrain.x, "y": terrain.y})


def error_text(error):
    return "".join(traceback.format_exception_only(type(error), error)).strip()
