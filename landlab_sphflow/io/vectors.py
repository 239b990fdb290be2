"""Release polygons (shapefile, GeoPackage, any OGR vector) rasterised onto a grid's nodes.

Read with pyogrio (GDAL/OGR), the geometries decoded with shapely and burnt into the raster
with :func:`rasterio.features.rasterize`: a node belongs to a polygon when its cell centre
lies inside it (GDAL's rule), so a polygon maps to the same nodes as it would to the pixels
of the DEM in a GIS.
"""
import math
import os

import numpy as np

from .common import existing_file, grid_crs, import_rasterio, same_crs, west_north_edges


def _import_vector_libraries():
    try:
        import pyogrio
        import shapely
    except ImportError:
        raise ImportError(
            "release polygons need pyogrio and shapely (dependencies of landlab_sphflow): "
            "pip install pyogrio shapely"
        ) from None
    return pyogrio, shapely


def read_polygons(path, grid, attribute=None, default=None, layer=None):
    """Rasterise release polygons onto the nodes of ``grid``: (mask, thickness).

    Parameters
    ----------
    path : str or path
        A vector file OGR reads (``.shp``, ``.gpkg``, ``.geojson``, ...) of polygons or
        multipolygons.
    grid : RasterModelGrid
        The DEM's grid. If both it and the layer have a CRS they must be the same (the
        polygons are not reprojected).
    attribute : str, optional
        Field holding each polygon's vertical thickness (m); features whose value is
        empty take ``default``.
    default : float, optional
        Thickness (m) of the polygons without an ``attribute`` value (all of them if no
        ``attribute`` is named).
    layer : str or int, optional
        Layer of a multi-layer file (a GeoPackage); default the first.

    Returns
    -------
    mask : ndarray of bool
        Core nodes whose cell centre lies inside a polygon.
    thickness : ndarray of float
        Thickness at those nodes, 0 elsewhere; where polygons overlap the thickest counts.

    Raises
    ------
    FileNotFoundError
        If ``path`` is not a file.
    ValueError
        If the file holds no polygons, the attribute is missing or not a positive number,
        no thickness is given, the CRS differs from the grid's, or no node lies inside.
    """
    pyogrio, shapely = _import_vector_libraries()
    import_rasterio()
    from rasterio import features
    path = existing_file(path)
    if default is not None:
        default = float(default)
        if not (math.isfinite(default) and default > 0.0):
            raise ValueError(f"default thickness must be a finite number > 0, got {default}")
    if attribute is None and default is None:
        raise ValueError("release polygons: give a thickness attribute or a default "
                         "thickness")
    try:
        fields = list(pyogrio.read_info(path, layer=layer)["fields"])
        if attribute is not None and attribute not in fields:
            raise ValueError(f"{path!r} has no attribute {attribute!r}; its attributes: "
                             f"{', '.join(map(str, fields)) or 'none'}")
        meta, _, wkb, field_data = pyogrio.raw.read(
            path, layer=layer, columns=[] if attribute is None else [attribute])
    except (pyogrio.errors.DataSourceError, pyogrio.errors.DataLayerError) as error:
        raise ValueError(f"{path!r} is not a vector file OGR can read: {error}") from None
    if not same_crs(grid_crs(grid), meta.get("crs")):
        raise ValueError(f"{path!r} has another CRS ({meta.get('crs')}) than the DEM; "
                         "reproject the polygons to the DEM's CRS first")
    geometries = shapely.from_wkb(wkb)
    kinds = set(shapely.get_type_id(geometries[~shapely.is_missing(geometries)]).tolist())
    if not geometries.size or not kinds or not kinds <= {3, 6}:  # Polygon, MultiPolygon
        raise ValueError(f"{path!r} must hold polygons, got geometry type "
                         f"{meta.get('geometry_type')!r} ({geometries.size} features)")
    values = np.full(geometries.size, np.nan if default is None else default)
    if attribute is not None:
        column = field_data[0]
        given = np.array([v is not None and not (isinstance(v, float) and math.isnan(v))
                          for v in column])
        try:
            values[given] = np.asarray(column[given], dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{path!r}: attribute {attribute!r} must hold numbers (m), got "
                             f"{column[given][:3].tolist()}") from None
        bad = ~(np.isfinite(values) & (values > 0.0))
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"{path!r}: thickness must be a number > 0 for every polygon; feature {k} "
                f"has {attribute} = {column[k]}" + ("" if default is not None else
                                                     " (give a default for empty values)"))
    order = np.argsort(values, kind="stable")  # burnt in turn: the thickest is last
    shapes = [(geometries[k], float(values[k])) for k in order
              if not shapely.is_missing(geometries[k])]
    west, north = west_north_edges(grid)
    transform = features.Affine(grid.dx, 0.0, west, 0.0, -grid.dy, north)
    burnt = features.rasterize(shapes, out_shape=grid.shape, transform=transform, fill=0.0,
                               dtype="float64")
    thickness = np.flipud(burnt).ravel()
    mask = (thickness > 0.0) & (grid.status_at_node == grid.BC_NODE_IS_CORE)
    if not mask.any():
        bounds = shapely.total_bounds(geometries)
        raise ValueError(
            f"{os.path.basename(path)!r}: no core node of the DEM lies inside the polygons "
            f"(their bounds {bounds.round(1).tolist()}; the grid's nodes span "
            f"x {grid.x_of_node.min():.1f}-{grid.x_of_node.max():.1f}, "
            f"y {grid.y_of_node.min():.1f}-{grid.y_of_node.max():.1f})")
    return mask, np.where(mask, thickness, 0.0)
