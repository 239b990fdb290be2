"""What the TOML configurations of ``sphflow run`` and ``sphflow hazard`` share: typed
values checked by name, and rasters read onto the DEM's grid.

Every check raises :class:`ConfigError` (a ``ValueError``) naming the section and key and
what was expected, so the command line can print it as one line.
"""
import math
import os
import tomllib

import numpy as np

MAX_ELEVATION = 1e6
"""A DEM value of larger magnitude (m) at a node that is not NODATA is taken for an
undeclared nodata (e.g. GDAL's float32 -3.4e38) and refused: no terrain is that high."""


class ConfigError(ValueError):
    """A configuration that cannot be run: the message names the key and the fault."""


def read_toml(path_or_text):
    """(data, folder) of a TOML file, or of TOML text (the folder then the working one)."""
    text_ = os.fspath(path_or_text)
    if "\n" in text_:
        base = os.getcwd()
    else:
        if not os.path.isfile(text_):
            raise ConfigError(f"config file not found: {text_}")
        base = os.path.dirname(os.path.abspath(text_))
        with open(text_, "rb") as stream:
            raw = stream.read()
        try:
            text_ = raw.decode()
        except UnicodeDecodeError:
            raise ConfigError(f"config {path_or_text} is not a text (UTF-8) file") from None
    try:
        return tomllib.loads(text_), base
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"config is not valid TOML: {error}") from None


def check_keys(where, given, allowed):
    """Raise unless every key of ``given`` is in ``allowed``."""
    if not isinstance(given, dict):
        raise ConfigError(f"config [{where}] must be a table, got {given!r}")
    extra = sorted(set(given) - set(allowed))
    if extra:
        raise ConfigError(f"config [{where}]: unknown key(s) {', '.join(extra)}; valid keys: "
                          f"{', '.join(sorted(allowed))}")


def number(where, key, value, low=None, high=None, low_open=False, integer=False):
    """``value`` as a float (int with ``integer``), if it is a TOML number within bounds.

    Examples
    --------
    >>> number("run", "density", 2000)
    2000.0
    >>> number("run", "density", "2000")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    landlab_sphflow.config_inputs.ConfigError: config [run] density must be a number, got ...
    """
    kind = "an integer" if integer else "a number"
    if isinstance(value, bool) or not isinstance(value, int | float) or (
            integer and not isinstance(value, int)):
        raise ConfigError(f"config [{where}] {key} must be {kind}, got {value!r} "
                          f"({_toml_type(value)})")
    if not math.isfinite(value):
        raise ConfigError(f"config [{where}] {key} must be finite, got {value!r}")
    if low is not None and (value < low or (low_open and value == low)):
        raise ConfigError(f"config [{where}] {key} must be {'>' if low_open else '>='} "
                          f"{low}, got {value!r}")
    if high is not None and value > high:
        raise ConfigError(f"config [{where}] {key} must be <= {high}, got {value!r}")
    return int(value) if integer else float(value)


def boolean(where, key, value):
    """``value`` if it is a TOML boolean (``true``/``false``, not the text "false")."""
    if not isinstance(value, bool):
        raise ConfigError(f"config [{where}] {key} must be true or false, got {value!r} "
                          f"({_toml_type(value)})")
    return value


def text(where, key, value, choices=None):
    """``value`` if it is non-empty text (one of ``choices`` if given)."""
    if not isinstance(value, str) or not value:
        raise ConfigError(f"config [{where}] {key} must be text, got {value!r}")
    if choices is not None and value not in choices:
        raise ConfigError(f"config [{where}] {key} must be one of "
                          f"{', '.join(map(repr, choices))}, got {value!r}")
    return value


def file_path(base, where, key, value):
    """An existing file named by ``value``, relative to the config's folder ``base``."""
    path = text(where, key, value)
    path = path if os.path.isabs(path) else os.path.join(base, path)
    if not os.path.isfile(path):
        raise ConfigError(f"config [{where}] {key}: no such file: {path}")
    return path


def _toml_type(value):
    return {bool: "a boolean", str: "text", int: "an integer", float: "a number",
            list: "a list", dict: "a table"}.get(type(value), type(value).__name__)


def load_dem(path, where="terrain", nodata=None, crs=None):
    """The DEM at ``path`` (ESRI ASCII or GeoTIFF) on a new grid, NODATA nodes closed.

    Parameters
    ----------
    path : str
    where : str
        Section named in errors.
    nodata : float, optional
        A further value to close (besides the file's own NODATA and NaN).
    crs : str, optional
        CRS to give a DEM that has none (WKT or ``"EPSG:..."``); a DEM with another
        CRS is an error.
    """
    from .io import read_raster
    from .io.common import crs_to_wkt, grid_crs, same_crs, set_crs

    grid = _read(read_raster, path, where, name="topographic__elevation")
    z = grid.at_node["topographic__elevation"]
    if nodata is not None:
        extra = z == nodata
        grid.status_at_node[extra] = grid.BC_NODE_IS_CLOSED
    open_nodes = grid.status_at_node != grid.BC_NODE_IS_CLOSED
    huge = open_nodes & ~(np.abs(z) <= MAX_ELEVATION)
    if huge.any():
        node = int(np.flatnonzero(huge)[0])
        raise ConfigError(
            f"config [{where}] dem: {path} holds {huge.sum()} value(s) of magnitude above "
            f"{MAX_ELEVATION:g} m not marked as its NODATA (node {node}: {z[node]:g}); "
            f"name that value with nodata = ...")
    if not open_nodes.any():
        raise ConfigError(f"config [{where}] dem: {path} holds no data (every node is NODATA)")
    if crs is not None:
        try:
            wkt = crs_to_wkt(crs)
        except Exception as error:  # noqa: BLE001 - rasterio's CRSError and kin
            raise ConfigError(f"config [{where}] crs: not a CRS rasterio knows: {crs!r} "
                              f"({error})") from None
        if not same_crs(grid_crs(grid), wkt):
            raise ConfigError(f"config [{where}] crs: the DEM already has another CRS; "
                              "leave crs out or reproject the DEM")
        if grid_crs(grid) is None:
            set_crs(grid, wkt)
    return grid


def load_layer(path, grid, name, where, key, fill=0.0):
    """Node array of the raster at ``path``, which must match ``grid`` (shape, cell size,
    origin, CRS); its NODATA becomes ``fill``."""
    from .io import read_raster

    _read(read_raster, path, where + "] " + key, name=name, grid=grid,
          close_nodata=False, nodata_fill=fill)
    values = np.array(grid.at_node[name])
    grid.delete_field("node", name)
    return values


def load_thickness(base, where, value, grid):
    """``(thickness, path)``: the node array of the source thickness raster named by
    ``value`` (relative to the config's folder ``base``) on ``grid``, NODATA as 0."""
    path = file_path(base, where, "thickness", value)
    return load_layer(path, grid, "source__thickness", where, "thickness"), path


def source_on_core(grid, thickness, mask=None):
    """``(mask, thickness, dropped)`` of a source: the nodes of ``mask`` (default: where
    ``thickness`` > 0) that are core nodes, the thickness there (0 elsewhere), and how
    many source nodes were left out as closed or edge nodes.

    Examples
    --------
    >>> from landlab import RasterModelGrid
    >>> grid = RasterModelGrid((3, 4))
    >>> mask, thickness, dropped = source_on_core(grid, np.full(12, 2.0))
    >>> int(mask.sum()), float(thickness.sum()), dropped
    (2, 4.0, 10)
    """
    thickness = np.asarray(thickness, dtype=float)
    if mask is None:
        mask = thickness > 0.0
    core = grid.status_at_node == grid.BC_NODE_IS_CORE
    dropped = int((mask & ~core).sum())
    mask = mask & core
    return mask, np.where(mask, thickness, 0.0), dropped


def _read(reader, path, where, **kwargs):
    try:
        return reader(path, **kwargs)
    except (ValueError, TypeError, FileNotFoundError, ImportError) as error:
        raise ConfigError(f"config [{where}]: {error}") from None


def read_terrain(section, base, default_spacing):
    """The ``[terrain]`` of a config: ``dem`` (with ``nodata``, ``crs``) or ``example =
    "tuostolo_basin"`` (with ``spacing``, default ``default_spacing``).

    Returns
    -------
    (grid, example_source, description)
        ``example_source`` is the example's ``(mask, thickness)``, None for a DEM.
    """
    from .examples import tuostolo_basin

    if ("example" in section) == ("dem" in section):
        raise ConfigError('config [terrain]: give either dem = "FILE" or example = '
                          '"tuostolo_basin"')
    if "example" in section:
        text("terrain", "example", section["example"], ("tuostolo_basin",))
        for key in ("nodata", "crs"):
            if key in section:
                raise ConfigError(f"config [terrain] {key} is for a dem, not the example")
        spacing = number("terrain", "spacing", section.get("spacing", default_spacing),
                         low=0.0, low_open=True)
        grid, mask, thickness = tuostolo_basin(spacing=spacing)
        return grid, (mask, thickness), f"example tuostolo_basin, spacing {spacing:g} m"
    if "spacing" in section:
        raise ConfigError("config [terrain] spacing is for the example basin; a dem has its "
                          "own")
    path = file_path(base, "terrain", "dem", section["dem"])
    nodata = section.get("nodata")
    crs = section.get("crs")
    grid = load_dem(path, "terrain",
                    nodata=None if nodata is None else number("terrain", "nodata", nodata),
                    crs=None if crs is None else text("terrain", "crs", crs))
    return grid, None, os.path.abspath(path)
