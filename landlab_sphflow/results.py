"""Results of a run as an ``xarray.Dataset`` on the raster, and NetCDF output.

The node fields of a :class:`~landlab.RasterModelGrid` become variables on dims ``(y, x)``
with the node coordinates, the units and descriptions of the component's ``_info`` as
attributes, and whatever describes the run (case name, rheology, volume balance) as global
attributes. :func:`dataset_to_netcdf` writes such a dataset and :func:`netcdf_to_dataset`
reads it back (fully loaded, file closed). A grid's fields go to and from a georeferenced
NetCDF file through :func:`landlab_sphflow.io.write_netcdf` and
:func:`landlab_sphflow.io.read_netcdf`, which build on these.
"""
import dataclasses
import numbers
import os

import numpy as np
import xarray as xr

from .component import SPHRunout

OUTPUT_FIELDS = tuple(
    name for name, info in SPHRunout._info.items() if info["intent"] == "out"
)
"""The component's output fields (``runout__*``), in the order of its ``_info``."""

DEFAULT_FIELDS = ("topographic__elevation",) + OUTPUT_FIELDS
"""Fields written by default: the terrain and every ``runout__*`` field present."""


def _field_attrs(name):
    info = SPHRunout._info.get(name)
    if info is None:
        return {}
    return {"units": info["units"], "long_name": info["doc"]}


def netcdf_safe(attrs):
    """Copy of ``attrs`` with values NetCDF can store: numbers, strings, numeric arrays.

    ``None`` becomes ``"none"``, booleans become 0/1, other objects their ``str``.

    Examples
    --------
    >>> netcdf_safe({"a": None, "b": True, "c": 2.5, "d": "x"})
    {'a': 'none', 'b': 1, 'c': 2.5, 'd': 'x'}
    """
    safe = {}
    for key, value in attrs.items():
        if value is None:
            value = "none"
        elif isinstance(value, (bool, np.bool_)):
            value = int(value)
        elif isinstance(value, numbers.Integral):
            value = int(value)
        elif isinstance(value, numbers.Real):
            value = float(value)
        elif isinstance(value, str):
            pass
        elif isinstance(value, (list, tuple, np.ndarray)) and np.asarray(value).dtype.kind in "iuf":
            value = np.asarray(value)
        else:
            value = str(value)
        safe[str(key)] = value
    return safe


def rheology_attrs(rheology, prefix="rheology"):
    """Flat attributes of a rheology dataclass: its law and each parameter.

    Examples
    --------
    >>> from landlab_sphflow import Frictional
    >>> for key, value in rheology_attrs(Frictional(tan_phi=0.4)).items():
    ...     print(key, value)
    rheology Frictional
    rheology_tan_phi 0.4
    rheology_tan_delta none
    rheology_pw_rel 0.0
    rheology_hw_rel 0.0
    rheology_b_fact 0.0
    """
    attrs = {prefix: type(rheology).__name__}
    for field in dataclasses.fields(rheology):
        attrs[f"{prefix}_{field.name}"] = getattr(rheology, field.name)
    return netcdf_safe(attrs)


def run_attrs(sph, **extra):
    """Attributes describing a finished :class:`SPHRunout` run.

    The rheology, the volume balance (m**3), the work done and the simulated time, plus any
    keyword given (e.g. ``case="dry"``, ``particle_spacing=2.5``).
    """
    balance = sph.volume_balance
    attrs = dict(extra)
    attrs.update(rheology_attrs(sph.rheology))
    attrs.update(
        {
            "volume_initial": balance.initial,
            "volume_entrained": balance.entrained,
            "volume_flowing": balance.flowing,
            "volume_deposited": balance.deposited,
            "volume_outflow": balance.outflow,
            "volume_relative_error": balance.relative_error,
            "n_steps": sph.n_steps,
            "n_particles": sph.n_particles,
            "elapsed_time": sph.elapsed_time,
            "at_rest": sph.at_rest,
        }
    )
    return netcdf_safe(attrs)


def fields_to_dataset(grid, names=None, attrs=None, extra=None):
    """Node fields of a raster grid as an ``xarray.Dataset`` on dims ``(y, x)``.

    Parameters
    ----------
    grid : RasterModelGrid
        The grid holding the fields.
    names : iterable of str, optional
        Node fields to write; default ``topographic__elevation`` and every ``runout__*``
        output field of :class:`SPHRunout` that the grid has.
    attrs : dict, optional
        Global attributes (e.g. from :func:`run_attrs`); made NetCDF-safe.
    extra : dict, optional
        More variables, ``name: node_array`` or ``name: (node_array, attrs)``, e.g. a
        source mask (booleans are stored as int8).

    Returns
    -------
    xarray.Dataset
        Variables of shape ``grid.shape``; coordinates ``x`` and ``y`` (m) are the node
        columns and rows.

    Examples
    --------
    >>> import numpy as np
    >>> from landlab import RasterModelGrid
    >>> grid = RasterModelGrid((3, 4), xy_spacing=5.0)
    >>> _ = grid.add_field("topographic__elevation", np.arange(12.0), at="node")
    >>> ds = fields_to_dataset(grid, attrs={"case": "test"})
    >>> ds["topographic__elevation"].dims, ds.sizes["x"], float(ds.x[1]), ds.attrs["case"]
    (('y', 'x'), 4, 5.0, 'test')
    >>> float(ds["topographic__elevation"].sel(x=10.0, y=5.0))
    6.0
    """
    shape = grid.shape
    if names is None:
        names = [name for name in DEFAULT_FIELDS if name in grid.at_node]
    x = np.asarray(grid.x_of_node).reshape(shape)[0, :]
    y = np.asarray(grid.y_of_node).reshape(shape)[:, 0]
    data_vars = {}
    for name in names:
        if name not in grid.at_node:
            raise ValueError(f"grid has no node field named {name!r}")
        values = np.asarray(grid.at_node[name]).reshape(shape).copy()
        field_attrs = _field_attrs(name)
        if not field_attrs and name == "topographic__elevation":
            field_attrs = {"units": "m", "long_name": "Land surface topographic elevation"}
        data_vars[name] = (("y", "x"), values, field_attrs)
    for name, value in (extra or {}).items():
        if isinstance(value, tuple):
            value, var_attrs = value
        else:
            var_attrs = {}
        value = np.asarray(value)
        if value.dtype == bool:
            value = value.astype(np.int8)
        data_vars[name] = (("y", "x"), value.reshape(shape).copy(), netcdf_safe(var_attrs))
    ds = xr.Dataset(
        data_vars,
        coords={
            "x": ("x", x, {"units": "m", "long_name": "x of node columns"}),
            "y": ("y", y, {"units": "m", "long_name": "y of node rows"}),
        },
        attrs=netcdf_safe(attrs or {}),
    )
    ds.attrs.setdefault("dx", float(grid.dx))
    ds.attrs.setdefault("dy", float(grid.dy))
    return ds


def dataset_to_netcdf(ds, path):
    """Write a results dataset to NetCDF (float variables compressed); returns the path."""
    path = os.fspath(path)
    directory = os.path.dirname(path)
    if directory:
        os.makedirs(directory, exist_ok=True)
    encoding = {
        name: {"zlib": True, "complevel": 4}
        for name, var in ds.data_vars.items()
        if var.dtype.kind in "f"
    }
    ds.to_netcdf(path, encoding=encoding)
    return path


def netcdf_to_dataset(path):
    """A NetCDF file as an ``xarray.Dataset``, loaded into memory and closed (the inverse of
    :func:`dataset_to_netcdf`)."""
    with xr.open_dataset(path) as ds:
        return ds.load()


def dataset_to_grid(ds, names=None):
    """A :class:`~landlab.RasterModelGrid` with the dataset's ``(y, x)`` variables as fields.

    The inverse of :func:`fields_to_dataset` for a regular raster.

    Examples
    --------
    >>> import numpy as np
    >>> from landlab import RasterModelGrid
    >>> grid = RasterModelGrid((3, 4), xy_spacing=(2.0, 5.0), xy_of_lower_left=(10.0, 20.0))
    >>> _ = grid.add_field("topographic__elevation", np.arange(12.0), at="node")
    >>> back = dataset_to_grid(fields_to_dataset(grid))
    >>> back.shape, back.dx, back.dy, back.xy_of_lower_left
    ((3, 4), 2.0, 5.0, (10.0, 20.0))
    >>> bool(np.array_equal(back.at_node["topographic__elevation"],
    ...                     grid.at_node["topographic__elevation"]))
    True
    """
    from landlab import RasterModelGrid

    x = np.asarray(ds["x"].values, dtype=float)
    y = np.asarray(ds["y"].values, dtype=float)
    dx = float(x[1] - x[0]) if x.size > 1 else float(ds.attrs.get("dx", 1.0))
    dy = float(y[1] - y[0]) if y.size > 1 else float(ds.attrs.get("dy", 1.0))
    grid = RasterModelGrid((y.size, x.size), xy_spacing=(dx, dy),
                           xy_of_lower_left=(float(x[0]), float(y[0])))
    if names is None:
        names = [name for name, var in ds.data_vars.items() if var.dims == ("y", "x")]
    for name in names:
        grid.add_field(name, np.asarray(ds[name].values, dtype=float).ravel(), at="node")
    return grid
