"""Maps of a run: a field draped over the hillshaded terrain, with colour bar and source.

Uses matplotlib's object interface only (``matplotlib.figure.Figure``, no ``pyplot``), so
it works under any backend, headless included, and never opens a window. Every function
takes a results dataset (:func:`landlab_sphflow.results.fields_to_dataset`) or a grid.
"""
import os

import numpy as np
from matplotlib import colors
from matplotlib.figure import Figure

from .results import fields_to_dataset

MAP_FIELDS = ("runout__deposit_thickness", "runout__peak_velocity", "runout__arrival_time")
"""The three maps :func:`save_maps` draws."""

FIELD_STYLES = {
    "runout__deposit_thickness": {"label": "Deposit thickness", "cmap": "YlOrBr", "above": 0.05},
    "runout__peak_velocity": {"label": "Peak velocity", "cmap": "plasma", "above": 0.0},
    "runout__arrival_time": {"label": "Arrival time", "cmap": "viridis_r", "above": None},
    "runout__peak_flow_depth": {"label": "Peak flow depth", "cmap": "YlGnBu", "above": 0.05},
    "runout__peak_momentum_flux": {"label": "Peak momentum flux", "cmap": "inferno",
                                   "above": 0.0},
    "runout__flow_depth": {"label": "Flow depth", "cmap": "YlGnBu", "above": 0.0},
    "runout__flow_speed": {"label": "Flow speed", "cmap": "plasma", "above": 0.0},
    "topographic__elevation": {"label": "Elevation", "cmap": "terrain", "above": None},
}
"""Label, colour map and display threshold (values at or below it are left clear) per field."""


def _as_dataset(data):
    if hasattr(data, "data_vars"):
        return data
    return fields_to_dataset(data)


def hillshade(elevation, dx=1.0, dy=1.0, azimuth=315.0, altitude=45.0):
    """Lambertian hillshade in [0, 1] of a ``(rows, cols)`` elevation array (row 0 south).

    Parameters
    ----------
    elevation : ndarray of shape (rows, cols)
    dx, dy : float
        Node spacing (m).
    azimuth, altitude : float
        Direction (degrees clockwise from north) and height (degrees) of the light.

    Examples
    --------
    >>> import numpy as np
    >>> z = np.add.outer(np.zeros(3), np.arange(4.0))  # rising to the east: faces west
    >>> shade = hillshade(z)
    >>> shade.shape, bool(np.allclose(shade, shade[0, 0]))
    ((3, 4), True)
    >>> bool(hillshade(-z)[1, 1] < shade[1, 1])  # faces east, away from the light: darker
    True
    """
    z = np.asarray(elevation, dtype=float)
    zy, zx = np.gradient(z, dy, dx)
    az = np.radians(azimuth)
    alt = np.radians(altitude)
    # unit vector towards the light (x east, y north, z up)
    light = np.array([np.sin(az) * np.cos(alt), np.cos(az) * np.cos(alt), np.sin(alt)])
    norm = np.sqrt(1.0 + zx * zx + zy * zy)
    shade = (-zx * light[0] - zy * light[1] + light[2]) / norm
    return np.clip(shade, 0.0, 1.0)


def _extent(ds):
    x = ds["x"].values
    y = ds["y"].values
    dx = float(x[1] - x[0]) if x.size > 1 else float(ds.attrs.get("dx", 1.0))
    dy = float(y[1] - y[0]) if y.size > 1 else float(ds.attrs.get("dy", 1.0))
    return (x[0] - 0.5 * dx, x[-1] + 0.5 * dx, y[0] - 0.5 * dy, y[-1] + 0.5 * dy), dx, dy


def plot_field(data, name, ax=None, source_mask=None, contour_interval=50.0, cmap=None,
               above=None, vmax=None, title=None, label=None):
    """Draw ``name`` over the hillshaded terrain on ``ax`` (a new figure if None).

    Parameters
    ----------
    data : xarray.Dataset or RasterModelGrid
        Needs ``topographic__elevation`` and the field ``name`` at nodes.
    name : str
        The field to drape; NaN and values at or below ``above`` are left clear.
    ax : matplotlib Axes, optional
    source_mask : array or str, optional
        Source nodes (node array or the name of a dataset variable) to outline; default the
        dataset's ``source_mask`` variable if it has one.
    contour_interval : float or None
        Elevation contours (m) drawn thinly over the hillshade; None for none.
    cmap, above, vmax, label, title : optional
        Override the colour map, display threshold, colour scale top, colour bar label
        (units are appended from the variable's attributes) and title.

    Returns
    -------
    matplotlib.axes.Axes
    """
    ds = _as_dataset(data)
    style = FIELD_STYLES.get(name, {"label": name, "cmap": "viridis", "above": None})
    cmap = style["cmap"] if cmap is None else cmap
    above = style["above"] if above is None else above
    label = style["label"] if label is None else label
    units = ds[name].attrs.get("units")
    if units:
        label = f"{label} ({units.replace('**', '^')})"
    if ax is None:
        fig = Figure(figsize=(10.0, 4.5), layout="constrained")
        ax = fig.add_subplot()
    extent, dx, dy = _extent(ds)
    z = ds["topographic__elevation"].values
    # a soft grey scale (no black) keeps the draped colours readable on shaded slopes
    ax.imshow(hillshade(z, dx, dy), cmap="gray", vmin=-0.6, vmax=1.1, origin="lower",
              extent=extent, interpolation="nearest")
    x = ds["x"].values
    y = ds["y"].values
    if contour_interval:
        levels = np.arange(np.floor(np.nanmin(z) / contour_interval) * contour_interval,
                           np.nanmax(z) + contour_interval, contour_interval)
        if levels.size > 1:
            ax.contour(x, y, z, levels=levels, colors="k", linewidths=0.3, alpha=0.35)
    values = np.asarray(ds[name].values, dtype=float)
    hidden = ~np.isfinite(values)
    if above is not None:
        hidden |= values <= above
    shown = np.ma.masked_array(values, mask=hidden)
    if shown.count():
        top = float(shown.max()) if vmax is None else vmax
        norm = colors.Normalize(vmin=max(float(shown.min()), 0.0) if name.endswith("time")
                                else 0.0, vmax=top if top > 0 else 1.0)
        image = ax.imshow(shown, cmap=cmap, norm=norm, origin="lower", extent=extent,
                          interpolation="nearest", alpha=0.9)
        ax.figure.colorbar(image, ax=ax, label=label, shrink=0.9, pad=0.01)
    else:
        ax.text(0.5, 0.5, f"{label}: nothing above {above}", transform=ax.transAxes,
                ha="center", va="center", color="w")
    if source_mask is None and "source_mask" in ds:
        source_mask = "source_mask"
    if isinstance(source_mask, str):
        source_mask = ds[source_mask].values
    if source_mask is not None:
        mask = np.asarray(source_mask, dtype=float).reshape(z.shape)
        if mask.any():
            ax.contour(x, y, mask, levels=[0.5], colors="tab:cyan", linewidths=1.2)
            ax.plot([], [], color="tab:cyan", label="source")
            ax.legend(loc="upper right", fontsize="small", framealpha=0.7)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title is not None:
        ax.set_title(title)
    return ax


def save_map(data, name, path, source_mask=None, title=None, dpi=150, **kwargs):
    """Draw one field (see :func:`plot_field`) and save it as an image; returns the path."""
    ds = _as_dataset(data)
    x_extent = float(ds["x"].values[-1] - ds["x"].values[0])
    y_extent = float(ds["y"].values[-1] - ds["y"].values[0])
    aspect = y_extent / x_extent if x_extent > 0 else 1.0
    width = 10.0
    # the map takes the width less the colour bar; title and axis labels add about 1 inch
    height = max(2.5, min((width - 1.6) * aspect + 1.1, 9.0))
    fig = Figure(figsize=(width, height), layout="constrained")
    ax = fig.add_subplot()
    plot_field(ds, name, ax=ax, source_mask=source_mask, title=title, **kwargs)
    path = os.fspath(path)
    directory = os.path.dirname(path)
    if directory:
        os.makedirs(directory, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


def save_maps(data, output_dir, prefix="", source_mask=None, title=None, names=MAP_FIELDS,
              dpi=150):
    """Save the deposit thickness, peak velocity and arrival time maps as PNGs.

    Parameters
    ----------
    data : xarray.Dataset or RasterModelGrid
    output_dir : str or path
    prefix : str
        Start of each file name: ``{prefix}deposit_thickness.png`` etc.
    source_mask : array or str, optional
        Source nodes to outline (see :func:`plot_field`).
    title : str, optional
        Start of each map's title (the field's name follows).

    Returns
    -------
    dict
        Field name to the path of its PNG.
    """
    ds = _as_dataset(data)
    paths = {}
    for name in names:
        short = name.replace("runout__", "")
        label = FIELD_STYLES.get(name, {"label": short})["label"]
        full_title = label if title is None else f"{title}: {label.lower()}"
        paths[name] = save_map(ds, name, os.path.join(os.fspath(output_dir),
                                                      f"{prefix}{short}.png"),
                               source_mask=source_mask, title=full_title, dpi=dpi)
    return paths
