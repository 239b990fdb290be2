"""What the raster readers and writers share: CRS, NODATA, node fields, paths."""
import os

import numpy as np
from landlab import RasterModelGrid

from ..results import DEFAULT_FIELDS

GRID_MAPPING_NAME = "spatial_ref"
"""Name of the NetCDF variable holding the CRS, and of ``grid.grid_mapping["name"]``."""

DEFAULT_NODATA = -9999.0

_WKT_KEYWORDS = ("PROJCS", "GEOGCS", "COMPD_CS", "GEOCCS", "PROJCRS", "GEOGCRS", "BOUNDCRS",
                 "COMPOUNDCRS", "GEODCRS", "ENGCRS", "VERTCRS", "LOCAL_CS")


def import_rasterio():
    try:
        import rasterio
    except ImportError:
        raise ImportError(
            "GeoTIFF input/output needs rasterio, a dependency of landlab_sphflow: "
            "pip install rasterio (or reinstall landlab_sphflow)"
        ) from None
    return rasterio


def existing_file(path, argument="path"):
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"{argument}: no such file: {path!r}")
    return path


def check_geometry(shape, spacing, xy_of_lower_left, source):
    """Raise unless a raster's shape is positive and its spacing and origin finite (> 0)."""
    if len(shape) != 2 or min(shape) < 1:
        raise ValueError(f"{source}: the raster must have at least one row and column, got "
                         f"shape {tuple(shape)}")
    if not all(np.isfinite(d) and d > 0.0 for d in spacing):
        raise ValueError(f"{source}: cell size must be a finite number > 0, got "
                         f"{tuple(float(d) for d in spacing)}")
    if not all(np.isfinite(v) for v in xy_of_lower_left):
        raise ValueError(f"{source}: the lower-left corner must be finite, got "
                         f"{tuple(float(v) for v in xy_of_lower_left)}")


def same_crs(a, b):
    """True unless both CRSs are known and differ (compared by rasterio where it can parse
    them, else as text)."""
    if not a or not b or a == b:
        return True
    try:
        rasterio = import_rasterio()
        return rasterio.crs.CRS.from_user_input(a) == rasterio.crs.CRS.from_user_input(b)
    except Exception:  # noqa: BLE001 - unparsable WKT: fall back to the text
        return " ".join(a.split()) == " ".join(b.split())


def check_same_raster(grid, shape, spacing, xy_of_lower_left, source, crs_wkt=None):
    """Raise unless ``grid`` has this raster's shape, spacing, origin and (if both have
    one) CRS."""
    if not isinstance(grid, RasterModelGrid):
        raise TypeError(f"grid must be a RasterModelGrid, got {type(grid).__name__}")
    if tuple(grid.shape) != tuple(shape):
        raise ValueError(
            f"{source} has shape (rows, cols) {tuple(shape)} but grid has {tuple(grid.shape)}"
        )
    tolerance = 1e-6 * min(spacing)
    if not np.allclose((grid.dx, grid.dy), spacing, rtol=0.0, atol=tolerance):
        raise ValueError(
            f"{source} has spacing (dx, dy) {tuple(spacing)} but grid has {(grid.dx, grid.dy)}"
        )
    if not np.allclose(grid.xy_of_lower_left, xy_of_lower_left, rtol=0.0, atol=tolerance):
        raise ValueError(
            f"{source} has its lower-left node at {tuple(xy_of_lower_left)} but grid has "
            f"it at {tuple(grid.xy_of_lower_left)}"
        )
    if not same_crs(grid_crs(grid), crs_wkt):
        raise ValueError(
            f"{source} has another CRS than the grid; reproject it onto the DEM's grid first "
            f"(file: {_short_crs(crs_wkt)}; grid: {_short_crs(grid_crs(grid))})"
        )


def _short_crs(wkt):
    """The name in a WKT string (its first quoted text), for messages."""
    start = wkt.find('"')
    end = wkt.find('"', start + 1)
    return wkt[start + 1:end] if 0 <= start < end else wkt[:60]


def nodata_mask(values, nodata):
    """Where ``values`` are NaN, infinite or the nodata value.

    A huge nodata (|nodata| >= 1e30, e.g. GDAL's float32 -3.4028235e38) also matches the
    values within 1e-5 of it (relative), so a nodata written with fewer digits than its
    header's, or stored as float32, still counts.

    Examples
    --------
    >>> nodata_mask(np.array([1.0, np.nan, -9999.0, -3.40282e38]), -3.4028235e38).tolist()
    [False, True, False, True]
    """
    values = np.asarray(values, dtype=float)
    missing = ~np.isfinite(values)
    if nodata is None or not np.isfinite(nodata):
        return missing
    missing |= values == nodata
    if abs(nodata) >= 1e30:
        missing |= np.isclose(values, nodata, rtol=1e-5, atol=0.0)
    return missing


def add_node_field(grid, name, values, nodata, close_nodata, nodata_fill):
    """Put ``values`` (grid order) on ``grid`` as ``name``; close or fill the NODATA nodes."""
    values = np.asarray(values, dtype=float)
    missing = nodata_mask(values, nodata)
    if nodata_fill is not None:
        values = np.where(missing, float(nodata_fill), values)
    grid.add_field(name, values, at="node", clobber=True)
    if close_nodata and missing.any():
        grid.status_at_node[missing] = grid.BC_NODE_IS_CLOSED
    return grid


def set_crs(grid, crs_wkt):
    if crs_wkt:
        grid.grid_mapping = {"name": GRID_MAPPING_NAME, "crs_wkt": crs_wkt}


def grid_crs(grid):
    """The grid's CRS as WKT (from ``grid.grid_mapping``), or None if it has none.

    Examples
    --------
    >>> from landlab import RasterModelGrid
    >>> grid = RasterModelGrid((2, 2))
    >>> grid_crs(grid) is None
    True
    >>> grid.grid_mapping = {"name": "spatial_ref", "crs_wkt": 'GEOGCS["WGS 84"]'}
    >>> grid_crs(grid)
    'GEOGCS["WGS 84"]'
    """
    mapping = getattr(grid, "grid_mapping", None) or {}
    return mapping.get("crs_wkt") or mapping.get("spatial_ref")


def crs_to_wkt(crs):
    """WKT of ``crs`` (WKT is passed through; anything else, e.g. "EPSG:32610", via rasterio)."""
    if crs is None:
        return None
    if isinstance(crs, str) and crs.lstrip().upper().startswith(_WKT_KEYWORDS):
        return crs.strip()
    rasterio = import_rasterio()
    return rasterio.crs.CRS.from_user_input(crs).to_wkt()


def field_names(grid, names):
    if names is None:
        names = [name for name in DEFAULT_FIELDS if name in grid.at_node]
    elif isinstance(names, str):
        names = [names]
    names = list(names)
    if not names:
        raise ValueError("names: no fields to write")
    missing = [name for name in names if name not in grid.at_node]
    if missing:
        raise ValueError(f"names: grid has no node field named {', '.join(map(repr, missing))}")
    return names


def node_values(grid, name, closed_as, closed):
    values = np.asarray(grid.at_node[name], dtype=float)
    if closed is not None:
        values = np.where(closed, closed_as, values)
    return values.reshape(grid.shape)


def west_north_edges(grid):
    """West and north edges of the raster whose pixel centres are the grid's nodes."""
    x0, y0 = grid.xy_of_lower_left
    return x0 - 0.5 * grid.dx, y0 + (grid.shape[0] - 0.5) * grid.dy


def output_path(path):
    path = os.fspath(path)
    directory = os.path.dirname(path)
    if directory:
        os.makedirs(directory, exist_ok=True)
    return path
