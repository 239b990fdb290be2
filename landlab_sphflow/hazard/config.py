"""The TOML configuration of ``sphflow hazard CONFIG``: read, check, run.

:data:`EXAMPLE_CONFIG` is a complete, commented file (``sphflow hazard --example`` prints
it). Paths in a file are relative to the file's own directory. Every key is checked before
anything runs: an unknown key, a missing one or a value of the wrong type raises a
:class:`~landlab_sphflow.config_inputs.ConfigError` (a ValueError) naming it.

A config is trusted like code: its ``[execution] scheduler`` address gets the terrain and
the member function and sends back what the client unpickles, so whoever runs that
scheduler can run anything in this process (dask's security model; see
:func:`~.runner.run_ensemble`). Run configs you trust, with schedulers you control.
"""
import math
import os
from dataclasses import dataclass

import numpy as np

from ..config_inputs import (
    ConfigError,
    boolean,
    check_keys,
    load_thickness,
    number,
    read_terrain,
    read_toml,
    source_on_core,
    text,
)
from .members import SourceScenario
from .reductions import HazardReductions, IntensityThresholds
from .runner import RUN_SETTINGS
from .sampling import (
    TABLE_I,
    TEXT_COLUMNS,
    Choice,
    LogUniform,
    Normal,
    Uniform,
    parameter_table,
    sample_parameters,
)

EXAMPLE_CONFIG = """\
# sphflow hazard: an ensemble on the synthetic Tuostolo basin (landlab_sphflow.examples)

[terrain]
example = "tuostolo_basin"   # the demo basin; or dem = "dem.asc" (ESRI ASCII or GeoTIFF, m)
spacing = 20.0               # node spacing of the example basin (m)
# dem = "dem.asc"            # its NODATA nodes are closed, its CRS kept
# nodata = -9999.0           # a further DEM value to close
# crs = "EPSG:32610"         # the CRS of a DEM that has none

[[sources]]                  # one table per source scenario
name = "both gullies"
example = true               # the example basin's source; or thickness = "source.asc"
# thickness = "source.asc"   # thickness raster (m), > 0 on the source, on the DEM's grid

[run]                        # SPHRunout keywords shared by every member
particle_spacing = 10.0      # m
max_duration = 300.0         # s

[parameters]
method = "lhs"               # "lhs" (Latin hypercube), "random", or "table"
n_members = 16               # samples (per source scenario)
seed = 1

[parameters.distributions]   # {uniform = [low, high]}, {loguniform = [low, high]},
tan_phi = {uniform = [0.3, 0.5]}            # {normal = [mean, std]} or
b_fact = {loguniform = [1e-3, 1e-1]}        # {normal = [mean, std, low, high]},
pw_rel = {choice = [0.5, 1.0]}              # {choice = [values]}, or a fixed value
hw_rel = 0.25
volume_factor = {uniform = [0.8, 1.2]}      # factor on the source thickness

# With method = "table", rows = "TABLE_I" (the paper's experiment) or explicit rows:
# [[parameters.rows]]
# label = "Case 2, dry"
# tan_phi = 0.4

[hazard]                     # the maps (see landlab_sphflow.hazard.HazardReductions)
depth_thresholds = [0.1, 0.5, 1.0]          # m
velocity_thresholds = [1.0, 5.0]            # m/s
flux_thresholds = [1.0, 10.0]               # h v**2, m**3/s**2
deposit_thresholds = [0.1, 1.0]             # m
quantiles = [0.5, 0.9]
arrival_quantiles = [0.1, 0.5, 0.9]
# intensity_quantile = 0.5                  # classify this quantile (default: the maximum)

[hazard.intensity]           # class bounds (IntensityThresholds; these are its defaults)
high_depth = 1.0
high_flux = 1.0
medium_depth = 0.5
medium_flux = 0.5
low_depth = 0.05

[execution]
scheduler = "local"          # "local" (a LocalCluster), "serial", or an address tcp://...
                             # (an address is trusted like code: that scheduler can run
                             # anything in this process; use only schedulers you control)
# workers = 2                # LocalCluster processes (default: one per CPU)
retries = 2                  # further tries of a failing member
# timeout = 600.0            # wall-clock seconds a try of a member may take; past it the
                             # member is recorded as failed (not retried). Default: none
store = "hazard_store"       # one file per finished member; run again to resume
output = "hazard_output"     # ensemble.nc, the maps, summary.json and a log go here
maps = true                  # PNG maps
rasters = true               # one GeoTIFF per map, on the DEM's grid
ascii = false                # and one ESRI ASCII grid per map
"""

_SECTIONS = {
    "terrain": {"example", "spacing", "dem", "nodata", "crs"},
    "run": set(RUN_SETTINGS),
    "parameters": {"method", "n_members", "seed", "distributions", "rows"},
    "hazard": {"depth_thresholds", "velocity_thresholds", "flux_thresholds",
               "deposit_thresholds", "quantiles", "arrival_quantiles", "intensity",
               "intensity_quantile"},
    "execution": {"scheduler", "workers", "retries", "timeout", "store", "output", "maps",
                  "rasters", "ascii"},
}
_SOURCE_KEYS = {"name", "example", "thickness"}
_DISTRIBUTIONS = {"uniform": Uniform, "loguniform": LogUniform, "normal": Normal,
                  "choice": Choice}


@dataclass
class HazardConfig:
    """A checked configuration: what :func:`run_config` needs."""

    grid: object
    scenarios: list
    parameters: object
    run_settings: dict
    reductions: HazardReductions
    scheduler: str
    workers: int | None
    retries: int
    store: str | None
    output: str
    maps: bool
    rasters: bool = True
    ascii: bool = False
    timeout: float | None = None


_unknown = check_keys


def _path(base, value, key):
    if not isinstance(value, str) or not value:
        raise ConfigError(f"config {key} must be a file path (text), got {value!r}")
    return value if os.path.isabs(value) else os.path.join(base, value)


def _distribution(name, spec):
    where = "parameters.distributions"
    numeric = name not in TEXT_COLUMNS
    if isinstance(spec, (int, float, str)) and not isinstance(spec, bool):
        return number(where, name, spec) if numeric else text(where, name, spec)
    if not (isinstance(spec, dict) and len(spec) == 1 and next(iter(spec)) in _DISTRIBUTIONS):
        raise ConfigError(
            f"config [parameters.distributions] {name}: expected a fixed value or one of "
            f"{{{', '.join(f'{k} = [...]' for k in _DISTRIBUTIONS)}}}, got {spec!r}"
        )
    kind, values = next(iter(spec.items()))
    if not isinstance(values, list):
        raise ConfigError(f"config [parameters.distributions] {name}: {kind} takes a list, "
                          f"got {values!r}")
    if numeric or kind != "choice":
        values = [number(where, f"{name} {kind}", v) for v in values]
    try:
        if kind == "choice":
            return Choice(tuple(values))
        return _DISTRIBUTIONS[kind](*values)
    except (TypeError, ValueError) as error:
        raise ConfigError(f"config [parameters.distributions] {name}: {error}") from None


def _terrain(section, base):
    _unknown("terrain", section, _SECTIONS["terrain"])
    grid, example, _ = read_terrain(section, base, default_spacing=5.0)
    return grid, example


def _sources(items, grid, example_source, base):
    if not isinstance(items, list) or not items:
        raise ConfigError("config: needs at least one [[sources]] table")
    scenarios = []
    for k, item in enumerate(items):
        _unknown(f"sources {k}", item, _SOURCE_KEYS)
        name = text(f"sources {k}", "name", item.get("name", f"source {k}"))
        where = f"[sources] {name!r}"
        example = boolean(where, "example", item.get("example", False))
        if example == ("thickness" in item):
            raise ConfigError(f"config [[sources]] {name!r}: give either example = true or "
                              "thickness")
        if example:
            if example_source is None:
                raise ConfigError(f"config [[sources]] {name!r}: example = true needs the "
                                  "example terrain")
            scenarios.append(SourceScenario(name, *example_source))
            continue
        values, _ = load_thickness(base, where, item["thickness"], grid)
        mask, thickness, _ = source_on_core(grid, values)
        if not mask.any():
            raise ConfigError(f"config [[sources]] {name!r}: no positive thickness on core "
                              "nodes")
        scenarios.append(SourceScenario(name, mask, thickness))
    return scenarios


def _parameters(section):
    _unknown("parameters", section, _SECTIONS["parameters"])
    method = section.get("method", "lhs")
    if method == "table":
        rows = section.get("rows")
        if rows == "TABLE_I":
            rows = TABLE_I
        if not isinstance(rows, (list, tuple)) or not rows:
            raise ConfigError("config [parameters]: method = \"table\" needs rows = \"TABLE_I\" "
                             "or [[parameters.rows]] tables")
        return parameter_table(rows)
    if method not in ("lhs", "random"):
        raise ConfigError(f"config [parameters] method must be \"lhs\", \"random\" or "
                         f"\"table\", got {method!r}")
    distributions = section.get("distributions")
    if not isinstance(distributions, dict) or not distributions:
        raise ConfigError("config [parameters.distributions] must name at least one parameter")
    if "n_members" not in section:
        raise ConfigError("config [parameters]: n_members is required with a sampled table")
    n_members = number("parameters", "n_members", section["n_members"], low=1, integer=True)
    seed = section.get("seed")
    if seed is not None:
        seed = number("parameters", "seed", seed, low=0, integer=True)
    return sample_parameters(
        n_members,
        {name: _distribution(name, spec) for name, spec in distributions.items()},
        method=method, seed=seed,
    )


def _reductions(section):
    _unknown("hazard", section, _SECTIONS["hazard"])
    kwargs = {}
    for key, value in section.items():
        if key == "intensity":
            continue
        if key == "intensity_quantile":
            kwargs[key] = number("hazard", key, value, low=0.0, high=1.0)
        elif not isinstance(value, list):
            raise ConfigError(f"config [hazard] {key} must be a list of numbers, got {value!r}")
        else:
            kwargs[key] = tuple(number("hazard", key, v) for v in value)
    intensity = section.get("intensity", {})
    _unknown("hazard.intensity", intensity, {
        "high_depth", "high_flux", "medium_depth", "medium_flux", "low_depth"})
    intensity = {k: number("hazard.intensity", k, v) for k, v in intensity.items()}
    try:
        return HazardReductions(intensity=IntensityThresholds(**intensity), **kwargs)
    except (TypeError, ValueError) as error:
        raise ConfigError(f"config [hazard]: {error}") from None


def load_config(path_or_text):
    """Read and check a configuration from a TOML file path (or the TOML text itself).

    Returns
    -------
    HazardConfig

    Examples
    --------
    >>> config = load_config(EXAMPLE_CONFIG)
    >>> len(config.parameters), config.scheduler, config.grid.dx
    (16, 'local', 20.0)
    >>> load_config(EXAMPLE_CONFIG.replace("retries = 2", "retry = 2"))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    landlab_sphflow.config_inputs.ConfigError: config [execution]: unknown key(s) retry; ...
    """
    data, base = read_toml(path_or_text)
    _unknown("top level", data, set(_SECTIONS) | {"sources"})
    for name in ("terrain", "parameters"):
        if name not in data:
            raise ConfigError(f"config: the [{name}] section is required")
    grid, example_source = _terrain(data["terrain"], base)
    scenarios = _sources(data.get("sources"), grid, example_source, base)
    run = data.get("run", {})
    _unknown("run", run, _SECTIONS["run"])
    run = {key: number("run", key, value) for key, value in run.items()}
    execution = data.get("execution", {})
    _unknown("execution", execution, _SECTIONS["execution"])
    scheduler = text("execution", "scheduler", execution.get("scheduler", "local"))
    workers = execution.get("workers")
    if workers is not None:
        workers = number("execution", "workers", workers, low=1, integer=True)
    retries = number("execution", "retries", execution.get("retries", 2), low=0, integer=True)
    timeout = execution.get("timeout")
    if timeout is not None:
        timeout = number("execution", "timeout", timeout, low=0.0, low_open=True)
    flags = {key: boolean("execution", key, execution.get(key, default))
             for key, default in (("maps", True), ("rasters", True), ("ascii", False))}
    store = execution.get("store")
    return HazardConfig(
        grid=grid, scenarios=scenarios, parameters=_parameters(data["parameters"]),
        run_settings=run, reductions=_reductions(data.get("hazard", {})),
        scheduler=scheduler, workers=workers, retries=retries, timeout=timeout,
        store=None if store is None else _path(base, store, "[execution] store"),
        output=_path(base, execution.get("output", "hazard_output"), "[execution] output"),
        **flags,
    )


def run_config(config, progress=True):
    """Run a :class:`HazardConfig`; returns the ensemble dataset (also written out)."""
    from .runner import run_ensemble

    serial = config.scheduler == "serial"
    client = None if config.scheduler in ("local", "serial") else config.scheduler
    return run_ensemble(config.grid, config.scenarios, config.parameters,
                        run_settings=config.run_settings, client=client, serial=serial,
                        store=config.store, retries=config.retries,
                        reductions=config.reductions, progress=progress,
                        n_workers=config.workers, timeout=config.timeout)


def summary_lines(ensemble):
    """Lines describing a finished ensemble: members, failures, runout spread."""
    ok = ensemble["member_status"].values == "ok"
    lengths = ensemble["runout_length"].values[ok]
    lines = [(f"members: {ensemble.sizes['member']} ({int(ok.sum())} finished, "
              f"{int((~ok).sum())} failed, {ensemble.attrs.get('n_reused', 0)} read back "
              "from the store)")]
    finite = lengths[np.isfinite(lengths)]
    if finite.size:
        q10, q50, q90 = np.quantile(finite, [0.1, 0.5, 0.9])
        lines.append(f"runout length (m): min {finite.min():.0f}, 10 % {q10:.0f}, median "
                     f"{q50:.0f}, 90 % {q90:.0f}, max {finite.max():.0f}")
    for member in np.flatnonzero(~ok):
        lines.append(f"FAILED member {member}: {ensemble['member_error'].values[member]}")
    wall = ensemble["wall_time"].values[ok]
    if wall.size and not math.isnan(float(np.nansum(wall))):
        lines.append(f"compute time of the members run now or before: {np.nansum(wall):.1f} s")
    return lines


UNITS = {
    "runout_length": "m", "runout_angle": "degree", "length_95": "m",
    "volume_initial": "m**3", "volume_deposited": "m**3", "volume_outflow": "m**3",
    "volume_relative_error": "1", "n_particles": "1", "n_steps": "1", "elapsed_time": "s",
    "at_rest": "1", "wall_time": "s", "member": "1", "quantile": "1",
    "arrival_quantile": "1", "source_mask": "1", "topographic__elevation": "m",
    "intensity__class": "1",
    "parameter__tan_phi": "1", "parameter__tan_delta": "1", "parameter__pw_rel": "1",
    "parameter__hw_rel": "1", "parameter__b_fact": "m**2/s", "parameter__density": "kg/m**3",
    "parameter__fluid_density": "kg/m**3", "parameter__volume_factor": "1",
    "parameter__yield_stress": "Pa", "parameter__viscosity": "Pa s", "parameter__mu": "1",
    "parameter__xi": "m/s**2",
}
"""Units of the ensemble's variables that the runner leaves without (CF: "1" for a
fraction, a count or a ratio)."""


def complete_units(ensemble):
    """Give every numeric variable and coordinate of an ensemble its units (in place):
    probabilities (``exceedance__*``, ``probability__*``) "1", the rest from
    :data:`UNITS`; variables that already have units keep them."""
    for name, var in ensemble.variables.items():
        if var.dtype.kind not in "biuf" or "units" in var.attrs:
            continue
        if name.startswith(("exceedance__", "probability__")):
            var.attrs["units"] = "1"
        elif name in UNITS:
            var.attrs["units"] = UNITS[name]
    return ensemble
