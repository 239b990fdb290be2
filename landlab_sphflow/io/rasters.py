"""ESRI ASCII and GeoTIFF rasters to and from node fields (rows flipped: raster row 0 is
north)."""
import os

import numpy as np
from landlab import RasterModelGrid
from landlab.io import esri_ascii

from .common import (
    DEFAULT_NODATA,
    add_node_field,
    check_geometry,
    check_same_raster,
    crs_to_wkt,
    existing_file,
    field_names,
    grid_crs,
    import_rasterio,
    node_values,
    output_path,
    set_crs,
    west_north_edges,
)


def read_esri_ascii(path, name="topographic__elevation", grid=None, close_nodata=True,
                    nodata_fill=None):
    """Read an ESRI ASCII grid as a node field of a :class:`~landlab.RasterModelGrid`.

    Each pixel centre becomes a node (``XLLCORNER`` files are shifted by half a cell, as
    Landlab's :mod:`landlab.io.esri_ascii` does). A ``.prj`` file next to ``path`` gives
    the grid's CRS (see :func:`grid_crs`).

    Parameters
    ----------
    path : str or path
        The ``.asc`` file.
    name : str, optional
        Name of the node field to create (replaced if the grid has it).
    grid : RasterModelGrid, optional
        Add the field to this grid, which must match the file's shape, spacing and
        origin; default a new grid.
    close_nodata : bool, optional
        Close the nodes where the file holds its ``NODATA_value`` (or NaN).
    nodata_fill : float, optional
        Put this value at those nodes instead of the NODATA value (e.g. ``0.0`` for a
        thickness map); by default the NODATA value stays in the field.

    Returns
    -------
    RasterModelGrid
        The grid with the field.

    Raises
    ------
    FileNotFoundError
        If ``path`` is not a file.
    ValueError
        If the file is not a valid ESRI ASCII grid (its data do not fill the header's
        shape) or ``grid`` does not match the file's raster.

    Examples
    --------
    >>> import os, tempfile
    >>> text = '''NCOLS 3
    ... NROWS 2
    ... XLLCORNER 100.0
    ... YLLCORNER 200.0
    ... CELLSIZE 10.0
    ... NODATA_VALUE -9999
    ... 1 2 -9999
    ... 4 5 6
    ... '''
    >>> path = os.path.join(tempfile.mkdtemp(), "dem.asc")
    >>> with open(path, "w") as stream:
    ...     _ = stream.write(text)
    >>> grid = read_esri_ascii(path)
    >>> grid.shape, grid.xy_of_lower_left
    ((2, 3), (105.0, 205.0))
    >>> grid.at_node["topographic__elevation"].reshape(grid.shape)[:, :2]  # row 0 is south
    array([[4., 5.],
           [1., 2.]])
    >>> int(grid.status_at_node[5]) == grid.BC_NODE_IS_CLOSED
    True
    """
    path = existing_file(path)
    try:
        with open(path) as stream:
            text = stream.read()
    except UnicodeDecodeError:
        raise ValueError(f"{path!r} is not a valid ESRI ASCII grid: not a text file") from None
    try:
        header = esri_ascii.parse(text)
    except esri_ascii.EsriAsciiError as error:
        raise ValueError(f"{path!r} is not a valid ESRI ASCII grid: {error}") from None
    n_rows, n_cols = int(header["nrows"]), int(header["ncols"])
    cell = float(header["cellsize"])
    corner = "xllcorner" in header
    x0 = float(header["xllcorner" if corner else "xllcenter"])
    y0 = float(header["yllcorner" if corner else "yllcenter"])
    check_geometry((n_rows, n_cols), (cell, cell), (x0, y0), repr(path))
    try:
        args, values = esri_ascii.lazy_loads(text, at="node", name=name)
    except esri_ascii.EsriAsciiError as error:
        raise ValueError(f"{path!r} is not a valid ESRI ASCII grid: {error}") from None
    except ValueError as error:
        counted = len(text.split()) - 2 * len(header)
        if counted == n_rows * n_cols:
            raise ValueError(f"{path!r}: a data value is not a number ({error})") from None
        raise ValueError(
            f"{path!r}: the header gives {n_rows} rows x {n_cols} columns, "
            f"but the data do not fill that shape ({counted} values)"
        ) from None
    prj = os.path.splitext(path)[0] + ".prj"
    crs_wkt = None
    if os.path.isfile(prj):
        with open(prj) as stream:
            crs_wkt = stream.read().strip() or None
    if grid is None:
        grid = RasterModelGrid(args.shape, xy_spacing=args.xy_spacing,
                               xy_of_lower_left=args.xy_of_lower_left)
    else:
        check_same_raster(grid, args.shape, args.xy_spacing, args.xy_of_lower_left,
                          repr(path), crs_wkt)
    if grid_crs(grid) is None:
        set_crs(grid, crs_wkt)
    return add_node_field(grid, name, values, header.get("nodata_value", DEFAULT_NODATA),
                           close_nodata, nodata_fill)


def read_geotiff(path, name="topographic__elevation", grid=None, band=1, close_nodata=True,
                 nodata_fill=None):
    """Read one band of a GeoTIFF as a node field of a :class:`~landlab.RasterModelGrid`.

    Reads with rasterio (GDAL). The raster must be north-up (no
    rotation); pixel centres become nodes and the file's CRS becomes the grid's.

    Parameters
    ----------
    path : str or path
        The GeoTIFF (or any raster rasterio reads).
    name : str, optional
        Name of the node field to create (replaced if the grid has it).
    grid : RasterModelGrid, optional
        Add the field to this grid, which must match the raster; default a new grid.
    band : int, optional
        Band to read (1-based, as in GDAL).
    close_nodata : bool, optional
        Close the nodes where the band holds the file's nodata value (or NaN).
    nodata_fill : float, optional
        Put this value at those nodes instead; by default the nodata value stays.

    Returns
    -------
    RasterModelGrid

    Raises
    ------
    FileNotFoundError
        If ``path`` is not a file.
    ValueError
        If ``band`` is not in the file, the raster is rotated, or ``grid`` does not match.
    ImportError
        If rasterio is not installed.
    """
    rasterio = import_rasterio()
    path = existing_file(path)
    try:
        src = rasterio.open(path)
    except rasterio.errors.RasterioIOError as error:
        raise ValueError(f"{path!r} is not a raster GDAL can read: {error}") from None
    with src:
        if not 1 <= band <= src.count:
            raise ValueError(f"band must be between 1 and {src.count} for {path!r}, got {band}")
        transform = src.transform
        if transform.b != 0.0 or transform.d != 0.0:
            raise ValueError(f"{path!r} is rotated or sheared ({transform}); warp it north-up")
        values = src.read(band).astype(float)
        nodata = src.nodata
        crs_wkt = src.crs.to_wkt() if src.crs else None
    n_rows, n_cols = values.shape
    dx, dy = abs(transform.a), abs(transform.e)
    west = transform.c if transform.a > 0 else transform.c + transform.a * n_cols
    south = min(transform.f, transform.f + transform.e * n_rows)
    check_geometry((n_rows, n_cols), (dx, dy), (west, south), repr(path))
    if transform.e < 0:  # north-up: the first row is the northern one
        values = np.flipud(values)
    if transform.a < 0:
        values = np.fliplr(values)
    xy_of_lower_left = (west + 0.5 * dx, south + 0.5 * dy)
    if grid is None:
        grid = RasterModelGrid((n_rows, n_cols), xy_spacing=(dx, dy),
                               xy_of_lower_left=xy_of_lower_left)
    else:
        check_same_raster(grid, (n_rows, n_cols), (dx, dy), xy_of_lower_left, repr(path),
                          crs_wkt)
    if grid_crs(grid) is None:
        set_crs(grid, crs_wkt)
    return add_node_field(grid, name, values.ravel(), nodata, close_nodata, nodata_fill)


def write_geotiff(grid, path, names=None, crs=None, nodata=DEFAULT_NODATA,
                  closed_as_nodata=True):
    """Write node fields as the bands of a GeoTIFF (float64), georeferenced.

    Writes with rasterio (GDAL). Band ``k`` holds ``names[k - 1]`` and
    carries that name as its description; rows are written north first.

    Parameters
    ----------
    grid : RasterModelGrid
    path : str or path
        The file to write (its folder is created).
    names : str or list of str, optional
        Node fields to write; default ``topographic__elevation`` and every ``runout__*``
        field the grid has.
    crs : str or int, optional
        CRS (WKT, ``"EPSG:32610"``, ...); default the grid's (:func:`grid_crs`), none if
        it has none.
    nodata : float, optional
        Nodata value of the file.
    closed_as_nodata : bool, optional
        Write closed nodes as ``nodata``, so that :func:`read_geotiff` closes them again.

    Returns
    -------
    str
        The path written.
    """
    rasterio = import_rasterio()
    names = field_names(grid, names)
    crs_wkt = crs_to_wkt(crs) if crs is not None else grid_crs(grid)
    closed = grid.status_at_node == grid.BC_NODE_IS_CLOSED if closed_as_nodata else None
    bands = np.stack([np.flipud(node_values(grid, name, nodata, closed)) for name in names])
    west, north = west_north_edges(grid)
    transform = rasterio.transform.Affine(grid.dx, 0.0, west, 0.0, -grid.dy, north)
    path = output_path(path)
    with rasterio.open(path, "w", driver="GTiff", height=grid.shape[0], width=grid.shape[1],
                       count=len(names), dtype="float64", crs=crs_wkt, transform=transform,
                       nodata=nodata, compress="deflate") as dst:
        dst.write(bands)
        for band, name in enumerate(names, start=1):
            dst.set_band_description(band, name)
    return path


def write_esri_ascii(grid, path, name, crs=None, nodata=DEFAULT_NODATA,
                     closed_as_nodata=True):
    """Write one node field as an ESRI ASCII grid (and its CRS as a ``.prj`` beside it).

    NaN values (and closed nodes, with ``closed_as_nodata``) are written as ``nodata``.

    Parameters
    ----------
    grid : RasterModelGrid
        With square cells (``dx == dy``), as the format has one cell size.
    path : str or path
        The ``.asc`` file (its folder is created).
    name : str
        The node field.
    crs : str or int, optional
        CRS; default the grid's (:func:`grid_crs`); a ``.prj`` is written only with one.
    nodata : float, optional
    closed_as_nodata : bool, optional

    Returns
    -------
    str
        The path written.

    Examples
    --------
    >>> import os, tempfile
    >>> from landlab import RasterModelGrid
    >>> grid = RasterModelGrid((2, 3), xy_spacing=10.0, xy_of_lower_left=(105.0, 205.0))
    >>> _ = grid.add_field("runout__arrival_time", [0.0, 1.5, np.nan, 3, 4, 5], at="node")
    >>> path = write_esri_ascii(grid, os.path.join(tempfile.mkdtemp(), "t.asc"),
    ...                         "runout__arrival_time", closed_as_nodata=False)
    >>> print(open(path).read())
    ncols 3
    nrows 2
    xllcorner 100.0
    yllcorner 200.0
    cellsize 10.0
    NODATA_value -9999
    3 4 5
    0 1.5 -9999
    <BLANKLINE>
    >>> back = read_esri_ascii(path, name="t", close_nodata=False)
    >>> back.at_node["t"].tolist()
    [0.0, 1.5, -9999.0, 3.0, 4.0, 5.0]
    """
    if not np.isclose(grid.dx, grid.dy, rtol=1e-9, atol=0.0):
        raise ValueError(f"ESRI ASCII needs square cells; the grid has dx {grid.dx}, dy "
                         f"{grid.dy} (write a GeoTIFF instead)")
    names = field_names(grid, name)
    crs_wkt = crs_to_wkt(crs) if crs is not None else grid_crs(grid)
    closed = grid.status_at_node == grid.BC_NODE_IS_CLOSED if closed_as_nodata else None
    values = np.flipud(node_values(grid, names[0], nodata, closed))
    values = np.where(np.isfinite(values), values, nodata)
    west, north = west_north_edges(grid)
    south = north - grid.shape[0] * grid.dy
    lines = [f"ncols {grid.shape[1]}", f"nrows {grid.shape[0]}",
             f"xllcorner {float(west)!r}", f"yllcorner {float(south)!r}",
             f"cellsize {float(grid.dx)!r}", f"NODATA_value {nodata:g}"]
    lines += [" ".join(f"{v:.10g}" for v in row) for row in values]
    path = output_path(path)
    with open(path, "w") as stream:
        stream.write("\n".join(lines) + "\n")
    if crs_wkt:
        with open(os.path.splitext(path)[0] + ".prj", "w") as stream:
            stream.write(crs_wkt)
    return path


RASTER_READERS = {".asc": read_esri_ascii, ".txt": read_esri_ascii}
"""Readers by file extension; any other extension goes to :func:`read_geotiff` (GDAL)."""


def read_raster(path, name="topographic__elevation", grid=None, close_nodata=True,
                nodata_fill=None):
    """Read an ESRI ASCII (``.asc``, ``.txt``) or a GeoTIFF (any other extension) raster.

    See :func:`read_esri_ascii` and :func:`read_geotiff` (band 1) for the parameters.
    """
    reader = RASTER_READERS.get(os.path.splitext(os.fspath(path))[1].lower(), read_geotiff)
    return reader(path, name=name, grid=grid, close_nodata=close_nodata,
                  nodata_fill=nodata_fill)
