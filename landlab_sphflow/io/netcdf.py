"""NetCDF (CF conventions) to and from node fields, with the grid's CRS kept."""
import numpy as np

from ..results import (
    dataset_to_grid,
    dataset_to_netcdf,
    fields_to_dataset,
    netcdf_to_dataset,
)
from .common import (
    GRID_MAPPING_NAME,
    crs_to_wkt,
    existing_file,
    field_names,
    grid_crs,
    output_path,
    set_crs,
)

CONVENTIONS = "CF-1.8"


def package_version():
    """The installed version of landlab_sphflow (the package's own when not installed)."""
    from importlib import metadata

    try:
        return metadata.version("landlab_sphflow")
    except metadata.PackageNotFoundError:
        from .. import __version__

        return __version__


def georeference(ds, grid, crs=None, closed_as_nodata=True, history=None):
    """Make a results dataset on the grid's raster a CF, georeferenced one (in place).

    Every float variable whose last dims are ``(y, x)`` gets NaN at the grid's closed nodes
    (``closed_as_nodata``) and, where a CRS is known, ``grid_mapping = "spatial_ref"``; the
    scalar ``spatial_ref`` variable holds the CRS (``crs_wkt``, GDAL's ``spatial_ref`` and
    ``GeoTransform``); ``x`` and ``y`` get their CF standard names; the global attributes
    ``Conventions``, ``source`` (the package and its version) and ``history`` (one line
    added, if given) are set.

    Parameters
    ----------
    ds : xarray.Dataset
        On dims ``(..., y, x)``: the grid's nodes, or a window of them (the ``x`` and
        ``y`` coordinates say which, e.g. :attr:`SPHRunout.snapshots`).
    grid : RasterModelGrid
        Its closed nodes and CRS (:func:`grid_crs`).
    crs : str or int, optional
        CRS instead of the grid's.
    closed_as_nodata : bool, optional
    history : str, optional
        A line for the ``history`` attribute (e.g. the command run); it is prefixed with
        the UTC time.

    Returns
    -------
    xarray.Dataset
        ``ds``.
    """
    import datetime

    crs_wkt = crs_to_wkt(crs) if crs is not None else grid_crs(grid)
    closed = (grid.status_at_node == grid.BC_NODE_IS_CLOSED).reshape(grid.shape)
    col = int(round((float(ds["x"].values[0]) - grid.xy_of_lower_left[0]) / grid.dx))
    row = int(round((float(ds["y"].values[0]) - grid.xy_of_lower_left[1]) / grid.dy))
    closed = closed[row:row + ds.sizes["y"], col:col + ds.sizes["x"]]
    if closed.shape != (ds.sizes["y"], ds.sizes["x"]):
        raise ValueError(f"the dataset's x and y ({ds.sizes['y']} x {ds.sizes['x']} from "
                         f"({float(ds['x'][0])}, {float(ds['y'][0])})) are not nodes of the "
                         "grid")
    gridded = [name for name, var in ds.data_vars.items() if var.dims[-2:] == ("y", "x")]
    for name in gridded:
        if closed_as_nodata and ds[name].dtype.kind == "f" and closed.any():
            attrs = ds[name].attrs
            ds[name] = ds[name].where(~closed)
            ds[name].attrs = attrs
    for axis in ("x", "y"):
        ds[axis].attrs["standard_name"] = f"projection_{axis}_coordinate"
        ds[axis].attrs.setdefault("units", "m")
    if crs_wkt:
        west = float(ds["x"].values[0]) - 0.5 * grid.dx
        north = float(ds["y"].values[-1]) + 0.5 * grid.dy
        geotransform = f"{west} {grid.dx} 0 {north} 0 {-grid.dy}"
        ds[GRID_MAPPING_NAME] = ((), np.int32(0), {"crs_wkt": crs_wkt, "spatial_ref": crs_wkt,
                                                   "GeoTransform": geotransform})
        for name in gridded:
            ds[name].attrs["grid_mapping"] = GRID_MAPPING_NAME
    ds.attrs["Conventions"] = CONVENTIONS
    ds.attrs["source"] = f"landlab_sphflow {package_version()}"
    if history:
        stamp = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
        line = f"{stamp}: {history}"
        ds.attrs["history"] = (f"{ds.attrs['history']}\n{line}" if ds.attrs.get("history")
                               else line)
    return ds


def write_netcdf(grid, path, names=None, crs=None, attrs=None, closed_as_nodata=True,
                 extra=None, history=None):
    """Write node fields to NetCDF with the georeferencing kept (CF conventions).

    The variables of :func:`landlab_sphflow.results.fields_to_dataset` (dims ``(y, x)``,
    node coordinates ``x`` and ``y`` in m), plus, where a CRS is known, a scalar
    ``spatial_ref`` variable with ``crs_wkt`` (and GDAL's ``spatial_ref`` and
    ``GeoTransform``) that every field names as its ``grid_mapping``
    (see :func:`georeference`).

    Parameters
    ----------
    grid : RasterModelGrid
    path : str or path
    names : str or list of str, optional
        Node fields; default ``topographic__elevation`` and every ``runout__*`` field.
    crs : str or int, optional
        CRS; default the grid's (:func:`grid_crs`). WKT is stored as given; other forms
        (``"EPSG:32610"``) are converted with rasterio.
    attrs : dict, optional
        Global attributes (e.g. :func:`landlab_sphflow.results.run_attrs`).
    closed_as_nodata : bool, optional
        Write closed nodes as NaN, so that :func:`read_netcdf` closes them again.
    extra : dict, optional
        More variables, ``name: node_array`` or ``name: (node_array, attrs)``
        (see :func:`~landlab_sphflow.results.fields_to_dataset`).
    history : str, optional
        A line for the ``history`` attribute.

    Returns
    -------
    str
        The path written.

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from landlab import RasterModelGrid
    >>> grid = RasterModelGrid((3, 4), xy_spacing=10.0, xy_of_lower_left=(500.0, 100.0))
    >>> _ = grid.add_field("topographic__elevation", np.arange(12.0), at="node")
    >>> grid.status_at_node[0] = grid.BC_NODE_IS_CLOSED
    >>> path = write_netcdf(grid, os.path.join(tempfile.mkdtemp(), "dem.nc"),
    ...                     crs='PROJCS["UTM 10N"]')
    >>> back = read_netcdf(path)
    >>> back.xy_of_lower_left, grid_crs(back)
    ((500.0, 100.0), 'PROJCS["UTM 10N"]')
    >>> int(back.status_at_node[0]) == grid.BC_NODE_IS_CLOSED
    True
    """
    names = field_names(grid, names)
    ds = fields_to_dataset(grid, names=names, attrs=attrs, extra=extra)
    georeference(ds, grid, crs=crs, closed_as_nodata=closed_as_nodata, history=history)
    return dataset_to_netcdf(ds, output_path(path))


def read_netcdf(path, name="topographic__elevation", close_nodata=True):
    """Read a NetCDF raster (as :func:`write_netcdf` writes) into a RasterModelGrid.

    Every ``(y, x)`` variable becomes a node field; the CRS of a ``grid_mapping``
    variable becomes the grid's (:func:`grid_crs`).

    Parameters
    ----------
    path : str or path
    name : str, optional
        The variable whose NaN nodes are closed (the terrain).
    close_nodata : bool, optional
        Close the nodes where ``name`` is NaN.

    Returns
    -------
    RasterModelGrid

    Raises
    ------
    FileNotFoundError
        If ``path`` is not a file.
    ValueError
        If ``close_nodata`` and the file has no variable ``name``.
    """
    path = existing_file(path)
    ds = netcdf_to_dataset(path)
    if close_nodata and name not in ds:
        raise ValueError(f"name: {path!r} has no variable {name!r} (has: {', '.join(ds)})")
    grid = dataset_to_grid(ds)
    mapping_names = {var.attrs["grid_mapping"] for var in ds.data_vars.values()
                     if "grid_mapping" in var.attrs}
    for mapping in sorted(mapping_names & set(ds.variables)):
        attrs = ds[mapping].attrs
        set_crs(grid, attrs.get("crs_wkt") or attrs.get("spatial_ref"))
    if close_nodata:
        missing = ~np.isfinite(grid.at_node[name])
        grid.status_at_node[missing] = grid.BC_NODE_IS_CLOSED
    return grid
