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
    "runout__flow_depth": {"label": "Flow depth", "cmap": "YlGnBu", "above": 0.05},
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
               above=None, vmax=None, title=None, label=None, profile=None):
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
    profile : xarray.Dataset, optional
        A path profile (:func:`landlab_sphflow.analysis.path_profile`) to draw: the
        thalweg and the runout point.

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
    legend = False
    if source_mask is not None:
        mask = np.asarray(source_mask, dtype=float).reshape(z.shape)
        if mask.any():
            ax.contour(x, y, mask, levels=[0.5], colors="tab:cyan", linewidths=1.2)
            ax.plot([], [], color="tab:cyan", label="source")
            legend = True
    if profile is not None:
        draw_path(ax, profile)
        legend = True
    if legend:
        ax.legend(loc="upper right", fontsize="small", framealpha=0.7)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title is not None:
        ax.set_title(title)
    return ax


def draw_path(ax, profile):
    """Draw a path profile's thalweg (dashed) and its runout point (a cross) on a map."""
    ax.plot(profile["x"].values, profile["y"].values, color="w", lw=1.6, ls="--",
            label="thalweg")
    ax.plot([profile.attrs["runout_x"]], [profile.attrs["runout_y"]], marker="X", ms=10,
            color="tab:red", mec="w", ls="none",
            label=f"runout point (alpha {profile.attrs['travel_angle']:.1f} deg)")


def plot_path_profile(profile, ax=None, title=None):
    """The long profile of a run along its thalweg (see
    :func:`landlab_sphflow.analysis.path_profile`).

    Terrain, the peak flow surface (terrain + peak depth), the deposit, the energy line of
    the travel angle from the release's top to the runout point, and the velocity head
    (terrain + v_peak**2 / 2g); peak speed on a second axis.

    Returns
    -------
    matplotlib.axes.Axes
        The elevation axes (the speed axes is ``ax.right_ax``).
    """
    if ax is None:
        fig = Figure(figsize=(10.0, 4.5), layout="constrained")
        ax = fig.add_subplot()
    s = profile["s"].values
    z = profile["elevation"].values
    alpha = profile.attrs["travel_angle"]
    ax.plot(s, z, color="k", lw=1.2, label="terrain (initial)")
    ax.fill_between(s, z, z + profile["peak_flow_depth"].values, color="tab:blue",
                    alpha=0.35, lw=0, label="peak flow depth")
    ax.fill_between(s, z, z + profile["deposit_thickness"].values, color="tab:orange",
                    alpha=0.8, lw=0, label="deposit")
    ax.plot(s, profile["energy_line"].values, color="tab:red", lw=1.2,
            label=f"energy line, alpha = {alpha:.1f} deg")
    ax.plot(s, profile["velocity_head"].values, color="tab:purple", lw=0.9, ls=":",
            label="terrain + peak v^2 / 2g")
    ax.plot([s[-1]], [z[-1]], marker="X", ms=10, color="tab:red", mec="w", ls="none",
            label=f"runout point, s = {s[-1]:.0f} m")
    ax.set_xlabel("distance along the thalweg, s (m)")
    ax.set_ylabel("elevation (m)")
    right = ax.twinx()
    right.plot(s, profile["peak_velocity"].values, color="tab:green", lw=1.0)
    right.set_ylabel("peak speed (m/s)", color="tab:green")
    right.tick_params(axis="y", colors="tab:green")
    ax.right_ax = right
    ax.legend(loc="upper right", fontsize="small", framealpha=0.8)
    ax.set_title(title or f"Path profile: travel angle {alpha:.1f} deg over "
                          f"{s[-1]:.0f} m, drop {profile.attrs['drop']:.0f} m")
    return ax


def save_animation(snapshots, grid, path, field="flow_depth", fps=8, dpi=80, vmax=None,
                   title=None):
    """Write an animation of the snapshots (:attr:`SPHRunout.snapshots`) over the terrain.

    A GIF (frames blitted with matplotlib, written with Pillow) for a ``.gif`` path; any
    other extension (``.mp4``) goes to matplotlib's FFMpegWriter, which needs ffmpeg.

    Parameters
    ----------
    snapshots : xarray.Dataset
        On ``(time, y, x)``.
    grid : RasterModelGrid
        The run's grid (its ``topographic__elevation`` is the backdrop).
    path : str or path
    field : {"flow_depth", "flow_speed"}
    fps, dpi : optional
        Frames per second and resolution.
    vmax : float, optional
        Top of the colour scale; default the field's largest value over all frames.

    Returns
    -------
    str
        The path written.
    """
    from matplotlib import animation
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    style = FIELD_STYLES[f"runout__{field}"]
    x, y = snapshots["x"].values, snapshots["y"].values
    xs = np.asarray(grid.x_of_node).reshape(grid.shape)[0]
    ys = np.asarray(grid.y_of_node).reshape(grid.shape)[:, 0]
    cols = np.searchsorted(xs, x[[0, -1]] - 1e-6 * grid.dx)
    rows = np.searchsorted(ys, y[[0, -1]] - 1e-6 * grid.dy)
    z = np.asarray(grid.at_node["topographic__elevation"], dtype=float).reshape(grid.shape)
    z = z[rows[0]:rows[1] + 1, cols[0]:cols[1] + 1]
    values = snapshots[field].values
    top = float(np.nanmax(values)) if vmax is None else float(vmax)
    extent = (x[0] - 0.5 * grid.dx, x[-1] + 0.5 * grid.dx,
              y[0] - 0.5 * grid.dy, y[-1] + 0.5 * grid.dy)
    aspect = (extent[3] - extent[2]) / max(extent[1] - extent[0], 1e-9)
    map_width = 6.5 if aspect <= 1.0 else max(6.5 / aspect, 2.5)
    fig = Figure(figsize=(map_width + 1.6, max(map_width * aspect, 1.5) + 1.0),
                 layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.imshow(hillshade(np.where(np.isfinite(z), z, np.nanmin(z)), grid.dx, grid.dy),
              cmap="gray", vmin=-0.6, vmax=1.1, origin="lower", extent=extent,
              interpolation="nearest")
    image = ax.imshow(np.ma.masked_less_equal(values[0], style["above"] or 0.0),
                      cmap=style["cmap"], norm=colors.Normalize(0.0, top if top > 0 else 1.0),
                      origin="lower", extent=extent, interpolation="nearest", alpha=0.9)
    units = snapshots[field].attrs.get("units", "")
    fig.colorbar(image, ax=ax, label=f"{style['label']} ({units})", shrink=0.9, pad=0.01)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")
    times = snapshots["time"].values
    heading = title or style["label"]

    def frame(k):
        image.set_data(np.ma.masked_less_equal(values[k], style["above"] or 0.0))
        ax.set_title(f"{heading}, t = {times[k]:.1f} s")
        return (image,)

    frame(len(times) - 1)
    fig.canvas.draw()  # lay the figure out once: frames change only the image and title
    fig.set_layout_engine("none")
    path = os.fspath(path)
    directory = os.path.dirname(path)
    if directory:
        os.makedirs(directory, exist_ok=True)
    if not path.lower().endswith(".gif"):
        movie = animation.FuncAnimation(fig, frame, frames=len(times), blit=False)
        movie.save(path, writer=animation.FFMpegWriter(fps=fps), dpi=dpi)
        return path
    from PIL import Image

    # a GIF: blit each frame's image and title over the rest, drawn once (a full redraw
    # a frame, as matplotlib's writers do, costs seconds a frame in text layout)
    fig.set_dpi(dpi)
    canvas = fig.canvas
    image.set_visible(False)
    ax.title.set_visible(False)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    image.set_visible(True)
    ax.title.set_visible(True)
    frames = []
    for k in range(len(times)):
        canvas.restore_region(background)
        frame(k)
        ax.draw_artist(image)
        ax.draw_artist(ax.title)
        frames.append(Image.fromarray(np.asarray(canvas.buffer_rgba())).convert("RGB"))
    frames[0].save(path, save_all=True, append_images=frames[1:], loop=0,
                   duration=int(round(1000.0 / fps)))
    return path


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
              dpi=150, profile=None):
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
    profile : xarray.Dataset, optional
        A path profile to draw on each map (see :func:`plot_field`).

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
                               source_mask=source_mask, title=full_title, dpi=dpi,
                               profile=profile)
    return paths
