"""The ``sphflow`` console script.

``sphflow demo``
    The synthetic Tuostolo basin (:func:`landlab_sphflow.examples.tuostolo_basin`) run
    with two rheologies of Pastor et al. (2009), Table I: Case 2 (dry frictional,
    tan phi = 0.4) and Case 9 (saturated: tan phi = 0.4, B_fact = 1.1e-2 m**2/s,
    h_w^rel = 0.25, p_w^rel = 1.0, the table's row; the paper's text quotes
    h_w^rel = 1.0, p_w^rel = 0.25 for the same case). Writes a NetCDF file and three PNG
    maps per case and a ``summary.json``, and prints the runout of each case.
``sphflow run CONFIG``
    One event from a TOML file (``sphflow run --example`` prints a commented one): a DEM
    (ESRI ASCII or GeoTIFF), a source (polygons, a thickness raster or a mask), optional
    soil depth and wetness rasters, any rheology and every SPHRunout keyword (see
    :mod:`landlab_sphflow.runconfig`); options such as ``--dem``, ``--source`` and
    ``--tan-phi`` set or override single keys. Writes a CF NetCDF file, one GeoTIFF per
    output field on the DEM's grid (ESRI ASCII on request), maps, the thalweg profile,
    the snapshots and their animation, the particles, ``summary.json`` and a log.
``sphflow hazard CONFIG``
    An ensemble (uncertain rheology, volume, sources) from a TOML file, run on a local
    Dask cluster, a scheduler's or serially, reduced to hazard maps: see
    :mod:`landlab_sphflow.hazard.config`; ``sphflow hazard --example`` prints a
    commented example file.

Runout length and angle: see :mod:`landlab_sphflow.analysis`. A fault in a config or an
option, and a run that cannot go on (a :class:`~landlab_sphflow.guards.SimulationError`:
a runaway speed, a time step below its floor, a stalled clock) or that passed its
wall-clock limit (``sphflow run --timeout``: a
:class:`~landlab_sphflow.interrupts.WallClockLimit`), end the command with one line on
stderr and exit status 2.
"""
import argparse
import json
import math
import os
import sys
import time

from .analysis import DEPOSIT_THRESHOLD, runout_metrics  # noqa: F401 (importable from cli)
from .config_inputs import ConfigError
from .demo import DEMO_GRID_SPACING, DEMO_SPACING, QUICK_GRID_SPACING, QUICK_SPACING, demo
from .guards import SimulationError
from .interrupts import WallClockLimit, wall_clock_limit

RUN_OPTIONS = {
    # option: (section, key, argparse keywords)
    "--dem": ("terrain", "dem", {"metavar": "FILE", "help": "terrain elevation (m), ESRI "
              "ASCII (.asc) or GeoTIFF; its NODATA nodes are closed, its CRS kept"}),
    "--nodata": ("terrain", "nodata", {"type": float, "metavar": "Z", "help": "a further "
                 "DEM value to close (the file's own NODATA always is)"}),
    "--crs": ("terrain", "crs", {"metavar": "CRS", "help": "CRS of a DEM that has none, "
              'e.g. "EPSG:32610"'}),
    "--boundary": ("terrain", "boundary", {"choices": ("open", "closed"), "help": "grid "
                   "edges: open (mass leaving is outflow, the default) or closed (walls)"}),
    "--source": ("source", "thickness", {"metavar": "FILE", "help": "released vertical "
                 "thickness (m), a raster on the DEM's grid, > 0 on the source"}),
    "--source-mask": ("source", "mask", {"metavar": "FILE", "help": "a raster on the DEM's "
                      "grid, > 0 on the source (with --source or --thickness)"}),
    "--polygons": ("source", "polygons", {"metavar": "FILE", "help": "release polygons "
                   "(shapefile, GeoPackage, ...) in the DEM's CRS"}),
    "--thickness-attribute": ("source", "thickness_attribute", {"metavar": "NAME", "help":
                              "attribute of the polygons holding their thickness (m)"}),
    "--thickness": ("source", "thickness", {"type": float, "metavar": "M", "help":
                    "one thickness (m) for the polygons or the mask"}),
    "--thickness-factor": ("source", "thickness_factor", {"type": float, "metavar": "F",
                           "help": "multiply the thickness by F (-1 for a depth stored "
                                   "as a negative elevation change)"}),
    "--soil-depth": ("soil", "depth", {"metavar": "FILE", "help": "soil depth raster (m): "
                     "entrainment's erodible depth"}),
    "--wetness": ("soil", "wetness", {"metavar": "FILE", "help": "relative wetness raster "
                  "in [0, 1]: the saturated fraction of the released soil (Frictional)"}),
    "--rheology": ("rheology", "law", {"choices": ("Frictional", "Bingham", "Voellmy"),
                   "help": "the basal law (default Frictional)"}),
    "--tan-phi": ("rheology", "tan_phi", {"type": float, "help": "Frictional: tangent of "
                  "the friction angle (default 0.4)"}),
    "--tan-delta": ("rheology", "tan_delta", {"type": float, "help": "Frictional: tangent "
                    "of the basal friction angle (default tan_phi)"}),
    "--pw-rel": ("rheology", "pw_rel", {"type": float, "help": "Frictional: initial basal "
                 "pore pressure over the effective overburden, 0-1 (default 0)"}),
    "--hw-rel": ("rheology", "hw_rel", {"type": float, "help": "Frictional: saturated "
                 "basal layer over the flow depth, 0-1 (default 0)"}),
    "--b-fact": ("rheology", "b_fact", {"type": float, "help": "Frictional: consolidation "
                 "factor B_fact, m2/s (default 0: undrained)"}),
    "--yield-stress": ("rheology", "yield_stress", {"type": float, "help": "Bingham: yield "
                       "stress, Pa"}),
    "--viscosity": ("rheology", "viscosity", {"type": float, "help": "Bingham: viscosity, "
                    "Pa s"}),
    "--mu": ("rheology", "mu", {"type": float, "help": "Voellmy: friction coefficient"}),
    "--xi": ("rheology", "xi", {"type": float, "help": "Voellmy: turbulence coefficient, "
             "m/s2"}),
    "--spacing": ("run", "particle_spacing", {"type": float, "metavar": "M", "help":
                  "particle spacing, m (default half the node spacing)"}),
    "--max-duration": ("run", "max_duration", {"type": float, "metavar": "S", "help":
                       "stop at this simulated time, s (default 600)"}),
    "--density": ("run", "density", {"type": float, "help": "mixture density, kg/m3 "
                  "(default 2000)"}),
    "--fluid-density": ("run", "fluid_density", {"type": float, "help": "pore fluid "
                        "density, kg/m3 (default 1000)"}),
    "--depth-threshold": ("run", "depth_threshold", {"type": float, "metavar": "M", "help":
                          "flow depth that reaches a node, m (default 0.05)"}),
    "--rest-speed": ("run", "rest_speed", {"type": float, "metavar": "V", "help": "the "
                     "event ends once no particle is faster, m/s (default 0.001)"}),
    "--stop-kinetic-fraction": ("run", "stop_kinetic_fraction", {
        "type": float, "metavar": "F", "help": "the event also ends once the kinetic energy "
                                               "has fallen to F times its peak (default "
                                               "0.01, Bingham 0; 0: off)"}),
    "--max-particle-growth": ("run", "max_particle_growth", {
        "type": float, "metavar": "G", "help": "particles split where the flow thins, up "
                                               "to G times those seeded (default 1: "
                                               "off)"}),
    "--merge-area": ("run", "merge_area", {
        "type": float, "metavar": "A", "help": "crowded particles, whose columns cover "
                                               "less than A seeding cells, merge (default "
                                               "0.4; 0: off)"}),
    "--entrainment-coefficient": ("run", "entrainment_coefficient", {
        "type": float, "metavar": "E", "help": "erosion coefficient E_s, 1/m (default 0: "
                                               "none; needs --soil-depth)"}),
    "--update-topography": ("run", "update_topography", {
        "action": "store_const", "const": True, "help": "write source, erosion and deposit "
                                                        "into the terrain afterwards"}),
    "--source-in-topography": ("run", "source_in_topography", {
        "action": "store_const", "const": True, "help": "the DEM includes the released "
                                                        "mass (a pre-failure DEM)"}),
    "--output-interval": ("run", "output_interval", {"type": float, "metavar": "S", "help":
                          "seconds between snapshots (time series and animation)"}),
    "--output": ("output", "directory", {"metavar": "DIR", "help": "output folder "
                 "(default sphflow_run)"}),
    "--name": ("output", "name", {"help": "start of the output file names (default run)"}),
    "--deposit-threshold": ("output", "deposit_threshold", {"type": float, "metavar": "M",
                            "help": "deposit counted in the runout, m (default 0.1)"}),
    "--ascii": ("output", "ascii", {"action": "store_const", "const": True, "help": "also "
                "write one ESRI ASCII grid per field"}),
    "--no-geotiff": ("output", "geotiff", {"action": "store_const", "const": False, "help":
                     "no GeoTIFFs"}),
    "--no-maps": ("output", "maps", {"action": "store_const", "const": False, "help":
                  "no PNG maps"}),
}
"""The options of ``sphflow run``, each the key of the config it sets."""

_PATH_KEYS = {("terrain", "dem"), ("source", "mask"), ("source", "polygons"),
              ("soil", "depth"), ("soil", "wetness"), ("output", "directory")}


def _run_overrides(args):
    overrides = {}
    for option, (section, key, _) in RUN_OPTIONS.items():
        value = getattr(args, option[2:].replace("-", "_"))
        if value is None:
            continue
        if (section, key) in _PATH_KEYS or (option == "--source"):
            value = os.path.abspath(value)
        if option in ("--source", "--thickness") and key in overrides.get(section, {}):
            raise ConfigError("give --source (a raster) or --thickness (a number), not both")
        overrides.setdefault(section, {})[key] = value
    if args.config is None and "source" in overrides and "polygons" not in overrides["source"] \
            and "mask" not in overrides["source"] and not isinstance(
                overrides["source"].get("thickness"), str):
        raise ConfigError("--thickness needs --polygons or --source-mask")
    return overrides


def run(args, out=None):
    """The ``run`` subcommand; returns the exit status (prints to ``out``, default stdout)."""
    out = sys.stdout if out is None else out
    from .event import Report, run_event
    from .runconfig import EXAMPLE_RUN_CONFIG, load_run_config

    if args.example:
        print(EXAMPLE_RUN_CONFIG, end="", file=out)
        return 0
    timeout = getattr(args, "timeout", None)
    if timeout is not None and not (math.isfinite(timeout) and timeout > 0.0):
        raise ConfigError(f"--timeout must be a number of seconds > 0, got {timeout!r}")
    overrides = _run_overrides(args)
    if args.config is None and "terrain" not in overrides:
        raise ConfigError("give a CONFIG file, or --dem and a source (sphflow run --example "
                          "prints a commented config)")
    if args.config is None:
        overrides.setdefault("output", {}).setdefault("directory",
                                                      os.path.abspath("sphflow_run"))
    config = load_run_config(args.config, overrides)
    report = Report(out)
    try:
        with wall_clock_limit(timeout):
            summary = run_event(config, report, progress=not args.no_progress,
                                command=" ".join(["sphflow", "run"] + (args.argv or [])))
    except (SimulationError, WallClockLimit) as error:  # main prints it; the log keeps it
        if report.stream is not None:
            report.stream.write(f"error: {_one_line(error)}\n")
        raise
    finally:
        report.close()
    return 0 if math.isfinite(summary["volume_relative_error"]) else 1


def hazard(args, out=None):
    """The ``hazard`` subcommand; returns the exit status (prints to ``out``, default stdout)."""
    out = sys.stdout if out is None else out
    from .hazard.config import (
        EXAMPLE_CONFIG,
        complete_units,
        load_config,
        run_config,
        summary_lines,
    )

    if args.example:
        print(EXAMPLE_CONFIG, end="", file=out)
        return 0
    if args.config is None:
        raise ConfigError("give a CONFIG file (sphflow hazard --example prints one)")
    try:
        config = load_config(args.config)
    except (ValueError, FileNotFoundError) as error:
        raise ConfigError(str(error)) from None
    if args.serial:
        config.scheduler = "serial"
    if config.scheduler == "serial":  # workers elsewhere compile (and say nothing) on their own
        from .engine_cache import compile_notice

        notice = compile_notice()
        if notice:
            print(notice, file=out, flush=True)
    start = time.perf_counter()
    try:
        ensemble = run_config(config, progress=not args.no_progress)
    except ValueError as error:  # the checks before any member runs
        raise ConfigError(str(error)) from None
    wall = time.perf_counter() - start
    from .hazard.plots import save_hazard_maps
    from .io import georeference
    from .outputs import dataset_maps, write_rasters
    from .results import dataset_to_netcdf, netcdf_safe

    command = " ".join(["sphflow", "hazard"] + (args.argv or []))
    ensemble.attrs = netcdf_safe(ensemble.attrs)
    complete_units(ensemble)
    georeference(ensemble, config.grid, history=command)
    os.makedirs(config.output, exist_ok=True)
    files = [dataset_to_netcdf(ensemble, os.path.join(config.output, "ensemble.nc"))]
    if config.rasters:
        files += write_rasters(config.grid, dataset_maps(ensemble), config.output,
                               prefix="hazard_", geotiff=True, ascii=config.ascii)
    if config.maps:
        files += save_hazard_maps(ensemble, config.output)
    lines = summary_lines(ensemble)
    lines.append(f"wall time {wall:.1f} s; wrote {len(files) + 2} files to {config.output}")
    for line in lines:
        print(line, file=out)
    summary = {"command": command, "wall_time": wall, "lines": lines,
               "files": files + [os.path.join(config.output, n)
                                 for n in ("summary.json", "hazard.log")],
               **{k: (v.tolist() if hasattr(v, "tolist") else v)
                  for k, v in ensemble.attrs.items() if k not in ("history",)}}
    with open(os.path.join(config.output, "summary.json"), "w") as stream:
        json.dump(summary, stream, indent=2, default=str)
    with open(os.path.join(config.output, "hazard.log"), "w") as stream:
        stream.write("\n".join([command] + lines) + "\n")
    return 1 if ensemble.attrs["n_failed"] else 0


def build_parser():
    from . import __version__

    parser = argparse.ArgumentParser(
        prog="sphflow",
        description="Depth-integrated SPH runout of flow-like landslides (Pastor et al. 2009).",
    )
    parser.add_argument("--version", action="version", version=f"sphflow {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--no-progress", action="store_true", help="no progress bars")
    demo_common = argparse.ArgumentParser(add_help=False)
    demo_common.add_argument("--max-duration", type=float, default=300.0,
                             help="stop a run at this simulated time, s (default 300)")
    demo_common.add_argument("--deposit-threshold", type=float, default=DEPOSIT_THRESHOLD,
                             help="deposit thickness counted in the runout length, m "
                                  "(default 0.1)")

    p = sub.add_parser("demo", parents=[common, demo_common],
                       help="synthetic Tuostolo basin, dry (Case 2) and saturated (Case 9)",
                       description=__doc__.split("``sphflow run CONFIG``")[0]
                       .split("``sphflow demo``")[1],
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--output", default="sphflow_demo",
                   help="output directory (default sphflow_demo)")
    p.add_argument("--spacing", type=float, default=None,
                   help=f"particle spacing, m (default {DEMO_SPACING}; {QUICK_SPACING} with "
                        "--quick)")
    p.add_argument("--grid-spacing", type=float, default=None,
                   help=f"node spacing of the terrain, m (default {DEMO_GRID_SPACING}; "
                        f"{QUICK_GRID_SPACING} with --quick)")
    p.add_argument("--quick", action="store_true",
                   help="coarse, fast variant (for tests and a first look)")
    p.set_defaults(func=demo)

    p = sub.add_parser(
        "run", help="one event from a TOML config or options (DEM, source, rheology)",
        description="One event: a DEM (ESRI ASCII or GeoTIFF), a source (polygons, a "
                    "thickness raster or a mask), any rheology and every SPHRunout keyword, "
                    "from a TOML CONFIG (sphflow run --example prints one) and/or the "
                    "options below, which set or override single keys. Writes NetCDF, one "
                    "GeoTIFF per output field, maps, the thalweg profile, snapshots, "
                    "particles, summary.json and a log. Exit status 2 on a bad input.")
    p.add_argument("config", nargs="?", help="the TOML config file")
    p.add_argument("--example", action="store_true",
                   help="print a commented example config and exit")
    for option, (_, _, keywords) in RUN_OPTIONS.items():
        p.add_argument(option, default=None, **keywords)
    p.add_argument("--timeout", type=float, default=None, metavar="S",
                   help="stop the run once it has taken S seconds of wall-clock time "
                        "(between two chunks of steps; exit status 2)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)

    p = sub.add_parser("hazard", help="hazard maps from an ensemble (TOML config)",
                       description="Run the ensemble of a TOML config and write ensemble.nc "
                                   "and hazard maps; exit status 1 if a member failed.")
    p.add_argument("config", nargs="?", help="the TOML config file")
    p.add_argument("--example", action="store_true", help="print an example config and exit")
    p.add_argument("--serial", action="store_true",
                   help="run the members in this process (overrides [execution] scheduler)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=hazard)
    return parser


def _one_line(error):
    return " ".join(str(error).splitlines())


def main(argv=None):
    """Entry point of the ``sphflow`` console script; returns the exit status.

    A fault in the inputs (a missing file, an unknown key, a bad value), a run that cannot
    go on (:class:`~landlab_sphflow.guards.SimulationError`) and one past its wall-clock
    limit (:class:`~landlab_sphflow.interrupts.WallClockLimit`) end it with one line on
    stderr and status 2, as argparse does for a bad option. (A member of ``sphflow hazard``
    that stops so is recorded as failed instead, and the command ends with status 1.)
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    args.argv = argv[1:]
    try:
        return args.func(args)
    except (ConfigError, FileNotFoundError, SimulationError, WallClockLimit) as error:
        print(f"sphflow {args.command}: error: {_one_line(error)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
