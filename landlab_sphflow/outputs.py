"""The files of a run or an ensemble, for a GIS: one georeferenced raster per field on the
DEM's grid, the thalweg as a GeoPackage, the profile as CSV.

Closed nodes (the DEM's NODATA) are NaN in every GeoTIFF (whose nodata value is NaN) and
the nodata value in every ESRI ASCII grid, so that the rasters overlay the DEM in QGIS or
ArcGIS with no stripes where the DEM has none.
"""
import os

import numpy as np
from landlab import RasterModelGrid

from .io import grid_crs, write_esri_ascii, write_geotiff
from .io.common import DEFAULT_NODATA, GRID_MAPPING_NAME


def grid_like(grid):
    """A new grid with the raster, node status and CRS of ``grid`` and no fields."""
    copy = RasterModelGrid(grid.shape, xy_spacing=(grid.dx, grid.dy),
                           xy_of_lower_left=grid.xy_of_lower_left)
    copy.status_at_node[:] = grid.status_at_node
    crs = grid_crs(grid)
    if crs:
        copy.grid_mapping = {"name": GRID_MAPPING_NAME, "crs_wkt": crs}
    return copy


def write_rasters(grid, arrays, directory, prefix="", geotiff=True, ascii=False):
    """One GeoTIFF (and/or ESRI ASCII grid) per array, on the raster of ``grid``.

    Parameters
    ----------
    grid : RasterModelGrid
        Its raster, CRS and closed nodes (written as nodata).
    arrays : dict
        File stem (after ``prefix``) to a node array (or a ``grid.shape`` array, row 0
        south).
    directory : str or path
    prefix : str, optional
    geotiff, ascii : bool, optional
        The formats: GeoTIFF (nodata NaN) and ESRI ASCII (nodata -9999, CRS in a ``.prj``).

    Returns
    -------
    list of str
        The paths written.
    """
    carrier = grid_like(grid)
    paths = []
    for stem, values in arrays.items():
        carrier.add_field(stem, np.asarray(values, dtype=float).ravel(), at="node",
                          clobber=True)
        base = os.path.join(os.fspath(directory), f"{prefix}{stem}")
        if geotiff:
            paths.append(write_geotiff(carrier, base + ".tif", names=[stem], nodata=np.nan))
        if ascii:
            paths.append(write_esri_ascii(carrier, base + ".asc", stem,
                                          nodata=DEFAULT_NODATA))
    return paths


def dataset_maps(ds, skip_dims=("member",)):
    """The ``(y, x)`` maps of a dataset, one per value of any leading dims: stem to array.

    A variable on ``(threshold, y, x)`` gives one map per threshold, its stem
    ``{name}_{dim}{value}``; variables on a dim of ``skip_dims`` are left out.

    Examples
    --------
    >>> import numpy as np, xarray as xr
    >>> ds = xr.Dataset({"p": (("q", "y", "x"), np.zeros((2, 3, 4)))}, coords={"q": [0.5, 0.9]})
    >>> sorted(dataset_maps(ds))
    ['p_q0.5', 'p_q0.9']
    """
    maps = {}
    for name, var in ds.data_vars.items():
        if var.dims[-2:] != ("y", "x") or set(var.dims) & set(skip_dims):
            continue
        if var.dtype.kind not in "biuf":
            continue
        leading = var.dims[:-2]
        if not leading:
            maps[name] = var.values
            continue
        stacked = var.stack(_map=leading)
        for k in range(stacked.sizes["_map"]):
            labels = [f"{dim}{_label(ds[dim].values[i] if dim in ds.coords else i)}"
                      for dim, i in zip(leading, np.unravel_index(k, var.shape[:-2]),
                                        strict=True)]
            maps[f"{name}_{'_'.join(labels)}"] = var.isel(
                dict(zip(leading, np.unravel_index(k, var.shape[:-2]), strict=True))).values
    return maps


def _label(value):
    return f"{float(value):g}" if np.asarray(value).dtype.kind in "iuf" else str(value)


def write_path_vector(profile, path, crs=None):
    """The thalweg (a LineString, layer ``thalweg``) and the runout point (a Point, layer
    ``runout_point``) of a path profile as a GeoPackage (pyogrio). Returns the path."""
    import warnings

    import shapely

    path = os.fspath(path)
    if os.path.exists(path):
        os.remove(path)
    line = shapely.LineString(np.column_stack([profile["x"].values, profile["y"].values]))
    point = shapely.Point(profile.attrs["runout_x"], profile.attrs["runout_y"])
    attrs = profile.attrs
    with warnings.catch_warnings():  # a grid without a CRS gives a path without one
        warnings.filterwarnings("ignore", message="'crs' was not provided")
        _write_path_layers(path, line, point, attrs, profile, crs)
    return path


def _write_path_layers(path, line, point, attrs, profile, crs):
    import pyogrio
    import shapely

    pyogrio.raw.write(
        path, shapely.to_wkb(np.array([line])), layer="thalweg", driver="GPKG", crs=crs,
        geometry_type="LineString",
        fields=["path_length", "drop", "travel_angle"],
        field_data=[np.array([attrs["path_length"]]), np.array([attrs["drop"]]),
                    np.array([attrs["travel_angle"]])])
    pyogrio.raw.write(
        path, shapely.to_wkb(np.array([point])), layer="runout_point", driver="GPKG",
        crs=crs, geometry_type="Point", append=True,
        fields=["s", "elevation", "travel_angle"],
        field_data=[np.array([attrs["path_length"]]),
                    np.array([float(profile["elevation"].values[-1])]),
                    np.array([attrs["travel_angle"]])])


def write_path_csv(profile, path):
    """The path profile as CSV, one row per node along the thalweg. Returns the path."""
    names = [name for name in profile.data_vars if profile[name].dims == ("point",)]
    table = np.column_stack([np.asarray(profile[name].values, dtype=float) for name in names])
    units = [profile[name].attrs.get("units", "") for name in names]
    path = os.fspath(path)
    np.savetxt(path, table, delimiter=",", comments="", fmt="%.10g",
               header="# units: " + ",".join(units) + "\n" + ",".join(names))
    return path
