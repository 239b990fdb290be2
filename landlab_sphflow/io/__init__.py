"""Real terrain in, georeferenced results out: ESRI ASCII, GeoTIFF and NetCDF rasters.

Readers put a raster onto a :class:`~landlab.RasterModelGrid` as a node field, one node
per pixel centre, and close the nodes where the raster holds NODATA (or NaN), so the grid
is ready for :class:`~landlab_sphflow.SPHRunout` (closed nodes are walls). Raster row 0 is
the north edge; grid row 0 is the south edge: the readers and writers flip the rows.

A coordinate reference system, where one is known (a ``.prj`` file beside an ASCII grid,
the GeoTIFF's own, a NetCDF ``spatial_ref`` variable), is kept on the grid the way
Landlab's NetCDF writer expects it: ``grid.grid_mapping = {"name": "spatial_ref",
"crs_wkt": ...}``. The writers store it again (GeoTIFF CRS; NetCDF CF ``grid_mapping``).

GeoTIFF goes through rasterio and release polygons through pyogrio and shapely
(:mod:`landlab_sphflow.io.vectors`), dependencies of the package.
"""
from .common import DEFAULT_NODATA, GRID_MAPPING_NAME, grid_crs
from .netcdf import georeference, read_netcdf, write_netcdf
from .rasters import (
    read_esri_ascii,
    read_geotiff,
    read_raster,
    write_esri_ascii,
    write_geotiff,
)

__all__ = [
    "DEFAULT_NODATA", "GRID_MAPPING_NAME", "georeference", "grid_crs", "read_esri_ascii",
    "read_geotiff", "read_netcdf", "read_raster", "write_esri_ascii", "write_geotiff",
    "write_netcdf",
]
