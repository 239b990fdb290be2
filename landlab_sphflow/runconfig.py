"""The TOML configuration of ``sphflow run CONFIG``: one event, read and checked.

:data:`EXAMPLE_RUN_CONFIG` is a complete, commented file (``sphflow run --example`` prints
it). Paths in a file are relative to the file's own folder. Every key is checked before
anything runs: an unknown key, a missing one or a value of the wrong type raises a
:class:`~landlab_sphflow.config_inputs.ConfigError` naming it. Every :class:`SPHRunout`
keyword can be set: the source from ``[source]``, the rheology from ``[rheology]``, the
erodible depth and saturation from ``[soil]``, the rest from ``[run]`` under their own names
(``progress`` is the command line's ``--no-progress``).
"""
import os
from dataclasses import dataclass, field

import numpy as np

from .analysis import DEPOSIT_THRESHOLD
from .config_inputs import (
    ConfigError,
    boolean,
    check_keys,
    file_path,
    load_layer,
    load_thickness,
    number,
    read_terrain,
    read_toml,
    source_on_core,
    text,
)
from .rheology import Bingham, Frictional, Voellmy

EXAMPLE_RUN_CONFIG = """\
# sphflow run: one event. Paths are relative to this file's folder. This example runs the
# synthetic Tuostolo basin (no files needed); the commented lines show a real DEM.

[terrain]
example = "tuostolo_basin"   # the demo basin (landlab_sphflow.examples); or a DEM:
spacing = 10.0               # node spacing of the example basin (m)
# dem = "dem.tif"            # ESRI ASCII (.asc) or GeoTIFF of elevation (m); its NODATA
#                            # nodes are closed (walls); its CRS (.prj, GeoTIFF) is kept
# nodata = -9999.0           # a further value to close, besides the file's own NODATA
# crs = "EPSG:32610"         # the CRS of a DEM that has none
# boundary = "open"          # grid edges: "open" (mass leaving is outflow) or "closed"

[source]
example = true               # the example basin's two sources (1e5 m3); or:
# polygons = "release.shp"   # release polygons (shapefile, GeoPackage, ...), with
# thickness_attribute = "thickness"  # each one's vertical thickness (m) in an attribute,
# thickness = 2.0            # or one thickness (m) for all (and where it is empty)
# thickness = "depth.asc"    # or a raster of vertical thickness (m), > 0 on the source,
# mask = "release.asc"       # limited to where this raster is > 0 (or a mask raster with
#                            # a number for thickness)
# thickness_factor = 1.0     # multiplies the thickness (-1 for a depth stored as dz < 0)
# layer = "release"          # the layer of a multi-layer vector file

[soil]                       # optional rasters on the DEM's grid (same cells and CRS)
# depth = "soil_depth.asc"   # soil depth (m): the erodible depth of entrainment, kept in
#                            # step by update_topography (NODATA: no soil)
# wetness = "wetness.asc"    # relative wetness in [0, 1]: the saturated fraction hw_rel
#                            # of the soil released at each node (Frictional only)

[rheology]
law = "Frictional"           # "Frictional", "Bingham" or "Voellmy"
tan_phi = 0.4                # Frictional: tan_phi, tan_delta, pw_rel, hw_rel, b_fact (m2/s)
# Bingham: yield_stress (Pa), viscosity (Pa s), closure ("cubic" or "quadratic"),
#          in_plane_stress (true or false)
# Voellmy: mu, xi (m/s2)

[run]                        # SPHRunout keywords (their defaults, but particle_spacing)
particle_spacing = 5.0       # m; default half the node spacing
max_duration = 600.0         # s
density = 2000.0             # kg/m3
fluid_density = 1000.0       # kg/m3
depth_threshold = 0.05       # m: flow deeper than this reaches a node (arrival, peaks)
rest_speed = 0.001           # m/s: the event ends once no particle is faster
# stop_kinetic_fraction = 0.01  # ... or once the kinetic energy is this fraction of its
#                              # peak (default 0.01; Bingham: 0, off)
max_particle_growth = 1.0    # > 1: thinning flow splits particles, up to this many times as seeded
merge_area = 0.4             # columns under this many seeding cells merge (piled-up flow); 0: off
entrainment_coefficient = 0.0   # 1/m; > 0 needs [soil] depth
update_topography = false    # take source and erosion out of the terrain, add the deposit
source_in_topography = false # true: the DEM includes the released mass (pre-failure DEM)
output_interval = 2.0        # s between snapshots (time series, animation); omit for none

[output]
directory = "sphflow_run"    # relative to this file
name = "run"                 # start of every file name
geotiff = true               # one GeoTIFF per output field, on the DEM's grid
ascii = false                # and one ESRI ASCII grid (+ .prj) per field
maps = true                  # PNG maps over the hillshade, with thalweg and runout point
path = true                  # thalweg profile: CSV, PNG and GeoPackage
animation = true             # GIF of the flow depth snapshots (needs output_interval)
particles = ["csv", "vtk"]   # the particles at the end, for ParaView: "csv", "vtk"
deposit_threshold = 0.1      # m: deposit counted in the runout length and runout point
"""

SECTIONS = {
    "terrain": {"example", "spacing", "dem", "nodata", "crs", "boundary"},
    "source": {"example", "polygons", "thickness_attribute", "thickness", "mask",
               "thickness_factor", "layer"},
    "soil": {"depth", "wetness"},
    "rheology": {"law", "tan_phi", "tan_delta", "pw_rel", "hw_rel", "b_fact",
                 "yield_stress", "viscosity", "closure", "in_plane_stress", "mu", "xi"},
    "run": {"particle_spacing", "max_duration", "density", "fluid_density",
            "depth_threshold", "rest_speed", "stop_kinetic_fraction", "max_particle_growth",
            "merge_area", "entrainment_coefficient", "update_topography",
            "source_in_topography", "output_interval"},
    "output": {"directory", "name", "geotiff", "ascii", "maps", "path", "animation",
               "particles", "deposit_threshold"},
}
"""The keys of each section."""

LAWS = {
    "Frictional": (Frictional, {"tan_phi": "number", "tan_delta": "number",
                                "pw_rel": "number", "hw_rel": "number", "b_fact": "number"}),
    "Bingham": (Bingham, {"yield_stress": "number", "viscosity": "number",
                          "closure": "text", "in_plane_stress": "boolean"}),
    "Voellmy": (Voellmy, {"mu": "number", "xi": "number"}),
}
"""Each law and its parameters' types."""

_RUN_BOOLEANS = ("update_topography", "source_in_topography")
_RELATIVE_WETNESS = "soil__mean_relative_wetness"
_SOIL_DEPTH = "soil__depth"
PARTICLE_FORMATS = ("csv", "vtk")


@dataclass
class OutputSettings:
    """What ``sphflow run`` writes, and where."""

    directory: str
    name: str = "run"
    geotiff: bool = True
    ascii: bool = False
    maps: bool = True
    path: bool = True
    animation: bool = True
    particles: tuple = PARTICLE_FORMATS
    deposit_threshold: float = DEPOSIT_THRESHOLD


@dataclass
class RunConfig:
    """A checked configuration: the grid (with any soil fields), the source, the rheology
    and the other SPHRunout keywords, and the outputs."""

    grid: object
    source_mask: np.ndarray
    source_thickness: np.ndarray
    rheology: object
    keywords: dict
    output: OutputSettings
    inputs: dict = field(default_factory=dict)
    """What was read from where (for the summary and the log)."""
    notes: list = field(default_factory=list)
    """Things worth telling the user (e.g. source nodes dropped on the DEM's edge)."""

    def sph_keywords(self, progress=False):
        """Every keyword of :class:`SPHRunout` for this run."""
        return {"source_mask": self.source_mask, "source_thickness": self.source_thickness,
                "rheology": self.rheology, "progress": progress, **self.keywords}


def load_run_config(path_or_text, overrides=None):
    """Read and check a ``sphflow run`` configuration.

    Parameters
    ----------
    path_or_text : str or path
        A TOML file, or the TOML text itself (paths then relative to the working folder).
    overrides : dict, optional
        ``{section: {key: value}}`` put over the file's values (the command line's
        options); paths in them should be absolute.

    Returns
    -------
    RunConfig

    Raises
    ------
    ConfigError
        Naming the section and key of the first fault found.

    Examples
    --------
    >>> config = load_run_config(EXAMPLE_RUN_CONFIG)
    >>> config.grid.dx, type(config.rheology).__name__, config.keywords["output_interval"]
    (10.0, 'Frictional', 2.0)
    >>> load_run_config(EXAMPLE_RUN_CONFIG.replace("maps = true", 'maps = "false"'))
    ... # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    landlab_sphflow.config_inputs.ConfigError: config [output] maps must be true or false, ...
    """
    data, base = read_toml(path_or_text) if path_or_text is not None else ({}, os.getcwd())
    for section, values in (overrides or {}).items():
        data.setdefault(section, {})
        if not isinstance(data[section], dict):
            raise ConfigError(f"config [{section}] must be a table")
        data[section].update(values)
    check_keys("top level", data, SECTIONS)
    for section, allowed in SECTIONS.items():
        check_keys(section, data.get(section, {}), allowed)
    if "terrain" not in data:
        raise ConfigError("config: the [terrain] section is required (a dem or the example)")
    inputs = {}
    grid, example_source = _terrain(data["terrain"], base, inputs)
    notes = []
    mask, thickness = _source(data.get("source", {}), grid, example_source, base, inputs,
                              notes)
    keywords = _run(data.get("run", {}))
    keywords.update(_soil(data.get("soil", {}), grid, base, inputs))
    rheology = _rheology(data.get("rheology", {}))
    output = _output(data.get("output", {}), base)
    if output.animation and keywords.get("output_interval") is None:
        notes.append("no animation: [run] output_interval is not set")
        output.animation = False
    return RunConfig(grid=grid, source_mask=mask, source_thickness=thickness,
                     rheology=rheology, keywords=keywords, output=output, inputs=inputs,
                     notes=notes)


def _terrain(section, base, inputs):
    boundary = text("terrain", "boundary", section.get("boundary", "open"),
                    ("open", "closed"))
    grid, example, inputs["terrain"] = read_terrain(section, base, default_spacing=10.0)
    if boundary == "closed":
        grid.status_at_node[grid.perimeter_nodes] = grid.BC_NODE_IS_CLOSED
    return grid, example


def _source(section, grid, example_source, base, inputs, notes):
    if not section:
        raise ConfigError("config: the [source] section is required (polygons, a thickness "
                          "raster, a mask, or example = true)")
    where = "source"
    factor = number(where, "thickness_factor", section.get("thickness_factor", 1.0))
    if factor == 0.0:
        raise ConfigError("config [source] thickness_factor must not be 0")
    kinds = [k for k in ("example", "polygons", "mask") if k in section]
    thickness_value = section.get("thickness")
    raster = isinstance(thickness_value, str)
    if raster:
        kinds.append("thickness raster")
    if len(kinds) > 1 and kinds != ["mask", "thickness raster"]:
        raise ConfigError(f"config [source]: give one of example, polygons, mask or a "
                          f"thickness raster (a mask may go with a thickness raster); got "
                          f"{', '.join(kinds)}")
    if not kinds:
        raise ConfigError("config [source]: give polygons, a thickness raster, a mask, or "
                          "example = true")
    for key in ("thickness_attribute", "layer"):
        if key in section and "polygons" not in section:
            raise ConfigError(f"config [source] {key} goes with polygons")
    if "example" in section:
        if not boolean(where, "example", section["example"]):
            raise ConfigError("config [source] example = false: give the source instead")
        if example_source is None:
            raise ConfigError("config [source] example = true needs [terrain] example")
        if "thickness" in section:
            raise ConfigError("config [source] thickness does not go with example = true")
        mask, thickness = (np.array(a) for a in example_source)
        inputs["source"] = "example tuostolo_basin"
    elif "polygons" in section:
        from .io.vectors import read_polygons

        path = file_path(base, where, "polygons", section["polygons"])
        attribute = section.get("thickness_attribute")
        if attribute is not None:
            attribute = text(where, "thickness_attribute", attribute)
        default = None
        if thickness_value is not None:
            default = number(where, "thickness", thickness_value, low=0.0, low_open=True)
        layer = section.get("layer")
        if layer is not None and (isinstance(layer, bool) or not isinstance(layer, str | int)):
            raise ConfigError(f"config [source] layer must be a name or an index, got "
                              f"{layer!r}")
        try:
            mask, thickness = read_polygons(path, grid, attribute=attribute, default=default,
                                            layer=layer)
        except (ValueError, ImportError) as error:
            raise ConfigError(f"config [source] polygons: {error}") from None
        inputs["source"] = os.path.abspath(path)
    else:
        mask = None
        if "mask" in section:
            path = file_path(base, where, "mask", section["mask"])
            mask = load_layer(path, grid, "source__mask", where, "mask") > 0.0
            inputs["source_mask"] = os.path.abspath(path)
        if raster:
            thickness, path = load_thickness(base, where, thickness_value, grid)
            inputs["source"] = os.path.abspath(path)
        elif thickness_value is None:
            raise ConfigError("config [source]: a mask needs a thickness (a number or a "
                              "raster)")
        else:
            value = number(where, "thickness", thickness_value, low=0.0, low_open=True)
            thickness = np.full(grid.number_of_nodes, value)
    thickness = np.asarray(thickness, dtype=float) * factor
    if mask is not None and (bad := mask & ~(thickness > 0.0)).any():
        node = np.flatnonzero(bad)[0]
        raise ConfigError(
            f"config [source] thickness must be > 0 on every source node (times "
            f"thickness_factor {factor:g}); it is not at {bad.sum()} node(s), e.g. node "
            f"{node} with {thickness[node]:g}")
    mask, thickness, dropped = source_on_core(grid, thickness, mask)
    if dropped:
        notes.append(f"{dropped} source node(s) on closed or edge nodes of the DEM were left "
                     "out")
    if not mask.any():
        raise ConfigError("config [source]: the source covers no core node of the DEM "
                          "(NODATA, the grid's edge, or thickness <= 0 everywhere)")
    return mask, thickness


def _soil(section, grid, base, inputs):
    keywords = {}
    if "depth" in section:
        path = file_path(base, "soil", "depth", section["depth"])
        depth = load_layer(path, grid, "soil__depth_raster", "soil", "depth", fill=0.0)
        grid.add_field(_SOIL_DEPTH, depth, at="node", clobber=True)
        keywords["erodible_depth"] = _SOIL_DEPTH
        inputs["soil_depth"] = os.path.abspath(path)
    if "wetness" in section:
        path = file_path(base, "soil", "wetness", section["wetness"])
        wetness = load_layer(path, grid, "soil__wetness_raster", "soil", "wetness",
                             fill=np.nan)
        grid.add_field(_RELATIVE_WETNESS, wetness, at="node", clobber=True)
        keywords["saturation"] = _RELATIVE_WETNESS
        inputs["wetness"] = os.path.abspath(path)
    return keywords


def _run(section):
    keywords = {}
    for key, value in section.items():
        if key in _RUN_BOOLEANS:
            keywords[key] = boolean("run", key, value)
        else:
            keywords[key] = number("run", key, value, low=0.0,
                                   low_open=key in ("particle_spacing", "max_duration",
                                                    "density", "depth_threshold",
                                                    "output_interval"))
    return keywords


def _rheology(section):
    law = text("rheology", "law", section.get("law", "Frictional"), tuple(LAWS))
    cls, parameters = LAWS[law]
    given = {k: v for k, v in section.items() if k != "law"}
    wrong = sorted(set(given) - set(parameters))
    if wrong:
        raise ConfigError(f"config [rheology]: {', '.join(wrong)} not a parameter of {law} "
                          f"(its parameters: {', '.join(parameters)})")
    checked = {}
    for key, value in given.items():
        kind = parameters[key]
        if kind == "number":
            checked[key] = number("rheology", key, value)
        elif kind == "boolean":
            checked[key] = boolean("rheology", key, value)
        else:
            checked[key] = text("rheology", key, value)
    if law == "Frictional":
        checked.setdefault("tan_phi", 0.4)
    try:
        return cls(**checked)
    except TypeError as error:
        raise ConfigError(f"config [rheology] {law}: {error}".replace("__init__() ", "")) \
            from None
    except ValueError as error:
        raise ConfigError(f"config [rheology] {law}: {error}") from None


def _output(section, base):
    where = "output"
    directory = text(where, "directory", section.get("directory", "sphflow_run"))
    settings = OutputSettings(directory=os.path.normpath(os.path.join(base, directory)))
    if "name" in section:
        name = text(where, "name", section["name"])
        if os.sep in name or (os.altsep and os.altsep in name):
            raise ConfigError(f"config [output] name must be a file name, got {name!r}")
        settings.name = name
    for key in ("geotiff", "ascii", "maps", "path", "animation"):
        if key in section:
            setattr(settings, key, boolean(where, key, section[key]))
    if "particles" in section:
        formats = section["particles"]
        if not isinstance(formats, list) or not all(f in PARTICLE_FORMATS for f in formats):
            raise ConfigError(f'config [output] particles must be a list of "csv" and "vtk" '
                              f"([] for none), got {formats!r}")
        settings.particles = tuple(formats)
    if "deposit_threshold" in section:
        settings.deposit_threshold = number(where, "deposit_threshold",
                                            section["deposit_threshold"], low=0.0)
    return settings
