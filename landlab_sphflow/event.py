"""One configured event end to end (what ``sphflow run`` does): run it, measure it along
its path, and write everything a GIS or a viewer needs.

Files, all starting with the configured name, in the output folder:

``{name}.nc``
    Every output field, the source and the terrain, CF conventions, the DEM's CRS,
    NaN at closed nodes, the run's parameters and volume balance as attributes.
``{name}_{field}.tif`` (``.asc``)
    One raster per output field on the DEM's grid (nodata NaN; -9999 in ESRI ASCII).
``{name}_{field}.png``
    Deposit, peak speed and arrival time over the hillshade, with thalweg and runout point.
``{name}_path.csv``, ``{name}_path.png``, ``{name}_path.gpkg``
    The thalweg profile (:func:`landlab_sphflow.analysis.path_profile`).
``{name}_snapshots.nc``, ``{name}_flow_depth.gif``
    The snapshots of ``output_interval`` and their animation.
``{name}_particles.csv``, ``{name}_particles.vtk``
    The particles at the end (ParaView opens the VTK file).
``summary.json``, ``{name}.log``
    The numbers of the run, the inputs and the files; everything printed.
"""
import json
import math
import os
import time

import numpy as np

from .analysis import path_profile, run_summary, runout_metrics
from .component import SPHRunout
from .config_inputs import ConfigError
from .results import OUTPUT_FIELDS

MAP_FIELDS = ("runout__deposit_thickness", "runout__peak_velocity", "runout__arrival_time")


class Report:
    """Lines to the terminal and, once its folder exists, to a log file as well."""

    def __init__(self, out):
        self.out = out
        self.lines = []
        self.stream = None

    def __call__(self, line=""):
        print(line, file=self.out, flush=True)
        self.lines.append(line)
        if self.stream is not None:
            self.stream.write(line + "\n")
            self.stream.flush()

    def open(self, path):
        self.stream = open(path, "w")  # noqa: SIM115 - closed by close()
        self.stream.write("\n".join(self.lines) + ("\n" if self.lines else ""))
        return path

    def close(self):
        if self.stream is not None:
            self.stream.close()
            self.stream = None


def run_event(config, report, progress=True, command="sphflow run"):
    """Run a :class:`~landlab_sphflow.runconfig.RunConfig` and write its files.

    Parameters
    ----------
    config : RunConfig
    report : callable
        Takes each line to print (e.g. :class:`Report`; its log file is opened in the
        output folder).
    progress : bool
        Progress bar during the run.
    command : str
        The command line, for the NetCDF ``history`` and the summary.

    Returns
    -------
    dict
        The summary (also written to ``summary.json``).

    Raises
    ------
    ConfigError
        If SPHRunout refuses the inputs (before any file is written).
    """
    from .engine_cache import compile_notice

    grid = config.grid
    out = config.output
    elevation = np.array(grid.at_node["topographic__elevation"], dtype=float)
    # the surface the flow starts on: a pre-failure DEM less the released mass
    basal = (elevation - config.source_thickness
             if config.keywords.get("source_in_topography") else elevation)
    for note in config.notes:
        report(f"note: {note}")
    notice = compile_notice()
    if notice:
        report(notice)
    try:
        sph = SPHRunout(grid, **config.sph_keywords(progress=progress))
    except ValueError as error:
        raise ConfigError(f"SPHRunout: {error}") from None
    os.makedirs(out.directory, exist_ok=True)
    name = out.name
    files = []
    if isinstance(report, Report):
        files.append(report.open(os.path.join(out.directory, f"{name}.log")))
    report(f"{command}")
    report(f"run {name!r}: {sph.n_particles} particles, grid {grid.shape[0]} x {grid.shape[1]} "
           f"at {grid.dx:g} m, rheology {type(sph.rheology).__name__}")
    start = time.perf_counter()
    sph.run_one_step()
    wall = time.perf_counter() - start
    metrics = runout_metrics(grid, basal, config.source_mask,
                             threshold=out.deposit_threshold)
    balance = sph.volume_balance
    summary = {"command": command, "inputs": config.inputs,
               "keywords": dict(config.keywords), **run_summary(sph, metrics, wall),
               "notes": list(config.notes)}
    rest = "at rest" if sph.at_rest else "still moving at max_duration"
    report(f"  steps {sph.n_steps}, simulated {sph.elapsed_time:.1f} s ({rest}), wall time "
           f"{wall:.1f} s")
    report(f"  runout length {metrics['runout_length']:.0f} m (95 % of the deposit within "
           f"{metrics['length_95']:.0f} m), drop {metrics['drop']:.0f} m, runout angle "
           f"{metrics['runout_angle']:.1f} deg (deposit > {out.deposit_threshold:g} m)")
    report(f"  peak speed {summary['peak_velocity_max']:.1f} m/s (largest at any node)")
    report(f"  volume balance: {balance}")
    if balance.outflow > 0.05 * balance.initial:
        report(f"WARNING: {balance.outflow / balance.initial:.0%} of the volume left the "
               "grid; the runout length is truncated")
    profile = None
    if out.path or out.maps:
        try:
            profile = path_profile(grid, basal, config.source_mask,
                                   threshold=out.deposit_threshold)
        except ValueError as error:
            report(f"note: no path profile: {error}")
    if profile is not None:
        summary.update(travel_angle=profile.attrs["travel_angle"],
                       path_length=profile.attrs["path_length"],
                       runout_x=profile.attrs["runout_x"], runout_y=profile.attrs["runout_y"])
        report(f"  thalweg {profile.attrs['path_length']:.0f} m long, travel angle "
               f"{profile.attrs['travel_angle']:.1f} deg; runout point "
               f"({profile.attrs['runout_x']:.1f}, {profile.attrs['runout_y']:.1f})")
    files += write_event_files(sph, config, elevation, profile, summary, command)
    summary["files"] = files + [os.path.join(out.directory, "summary.json")]
    with open(summary["files"][-1], "w") as stream:
        json.dump(_json_safe(summary), stream, indent=2)
    report(f"wrote {len(summary['files'])} files to {out.directory}")
    return summary


def write_event_files(sph, config, elevation, profile, summary, command):
    """Write the NetCDF, rasters, maps, path, snapshots and particles of a run; returns
    the paths."""
    from .io import georeference, grid_crs, write_netcdf
    from .io.particles import write_particles_csv, write_particles_vtk
    from .outputs import write_path_csv, write_path_vector, write_rasters
    from .plotting import plot_path_profile, save_animation, save_maps
    from .results import dataset_to_netcdf, fields_to_dataset, netcdf_safe

    grid = config.grid
    out = config.output
    base = os.path.join(out.directory, out.name)
    extra = {
        "source_mask": (config.source_mask, {"units": "1",
                                             "long_name": "Nodes of the released mass"}),
        "source_thickness": (config.source_thickness, {
            "units": "m", "long_name": "Released vertical thickness"}),
    }
    if sph.topography_updated:
        extra["initial_elevation"] = (elevation, {"units": "m",
                                                  "long_name": "Terrain before the event"})
    attrs = {k: v for k, v in summary.items() if isinstance(v, int | float | str | bool)}
    attrs.update({f"input_{k}": v for k, v in config.inputs.items()})
    files = [write_netcdf(grid, base + ".nc", attrs=netcdf_safe(attrs), extra=extra,
                          history=command)]
    if out.geotiff or out.ascii:
        arrays = {name.removeprefix("runout__"): grid.at_node[name] for name in OUTPUT_FIELDS}
        arrays["source_thickness"] = config.source_thickness
        if sph.topography_updated:
            arrays["topographic__elevation"] = grid.at_node["topographic__elevation"]
        files += write_rasters(grid, arrays, out.directory, prefix=f"{out.name}_",
                               geotiff=out.geotiff, ascii=out.ascii)
    if out.maps:
        ds = fields_to_dataset(grid, extra={"source_mask": config.source_mask})
        ds["topographic__elevation"].values = elevation.reshape(grid.shape)
        georeference(ds, grid)
        files += list(save_maps(ds, out.directory, prefix=f"{out.name}_",
                                title=out.name, names=MAP_FIELDS, profile=profile).values())
    if out.path and profile is not None:
        files.append(write_path_csv(profile, base + "_path.csv"))
        ax = plot_path_profile(profile)
        ax.figure.savefig(base + "_path.png", dpi=150)
        files.append(base + "_path.png")
        files.append(write_path_vector(profile, base + "_path.gpkg", crs=grid_crs(grid)))
    if config.keywords.get("output_interval") is not None:
        snapshots = georeference(sph.snapshots, grid, history=command)
        files.append(dataset_to_netcdf(snapshots, base + "_snapshots.nc"))
        if out.animation:
            files.append(save_animation(snapshots, grid, base + "_flow_depth.gif",
                                        title=f"{out.name}: flow depth"))
    if out.particles:
        particles = sph.particles
        if "csv" in out.particles:
            files.append(write_particles_csv(particles, base + "_particles.csv", grid=grid))
        if "vtk" in out.particles:
            files.append(write_particles_vtk(particles, base + "_particles.vtk", grid=grid))
    return files


def _json_safe(value):
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return _json_safe(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
