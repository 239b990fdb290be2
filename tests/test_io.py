"""Reading rasters onto grids and writing georeferenced fields (landlab_sphflow.io)."""
import sys

import numpy as np
import pytest
import xarray as xr
from landlab import RasterModelGrid

from landlab_sphflow.io import (
    grid_crs,
    read_esri_ascii,
    read_geotiff,
    read_netcdf,
    write_geotiff,
    write_netcdf,
)

NODATA = -9999.0
# Raster order, row 0 north; no symmetry, so any flip or transpose shows.
RASTER = np.array([
    [1.0, 2.0, 3.0, 4.0],
    [5.0, NODATA, 7.0, 8.0],
    [9.0, 10.0, 11.0, 12.5],
])
CELL = 10.0
XLLCORNER, YLLCORNER = 361015.5, 70223.25
UTM_10N = (
    'PROJCS["WGS 84 / UTM zone 10N",GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",'
    '6378137,298.257223563]],PRIMEM["Greenwich",0],UNIT["degree",0.0174532925199433]],'
    'PROJECTION["Transverse_Mercator"],PARAMETER["latitude_of_origin",0],'
    'PARAMETER["central_meridian",-123],PARAMETER["scale_factor",0.9996],'
    'PARAMETER["false_easting",500000],PARAMETER["false_northing",0],UNIT["metre",1]]'
)


def _write_ascii(path, raster=RASTER, prj=None):
    rows = "\n".join(" ".join(f"{v:g}" for v in row) for row in raster)
    path.write_text(
        f"ncols {raster.shape[1]}\nnrows {raster.shape[0]}\nxllcorner {XLLCORNER}\n"
        f"yllcorner {YLLCORNER}\ncellsize {CELL}\nNODATA_value {NODATA:g}\n{rows}\n"
    )
    if prj is not None:
        path.with_suffix(".prj").write_text(prj)
    return path


@pytest.fixture
def dem_path(tmp_path):
    return _write_ascii(tmp_path / "dem.asc", prj=UTM_10N)


def _assert_same_grid(back, grid, name="topographic__elevation"):
    assert back.shape == grid.shape
    assert (back.dx, back.dy) == (grid.dx, grid.dy)
    assert back.xy_of_lower_left == pytest.approx(grid.xy_of_lower_left, abs=1e-9)
    open_nodes = grid.status_at_node != grid.BC_NODE_IS_CLOSED
    np.testing.assert_array_equal(back.at_node[name][open_nodes], grid.at_node[name][open_nodes])
    np.testing.assert_array_equal(back.status_at_node == back.BC_NODE_IS_CLOSED, ~open_nodes)


def test_ascii_rows_origin_and_nodata(dem_path):
    grid = read_esri_ascii(dem_path)
    assert grid.shape == (3, 4)
    assert (grid.dx, grid.dy) == (CELL, CELL)
    # nodes sit at pixel centres: half a cell in from the lower-left corner
    assert grid.xy_of_lower_left == pytest.approx((XLLCORNER + 5.0, YLLCORNER + 5.0))
    z = grid.at_node["topographic__elevation"].reshape(grid.shape)
    np.testing.assert_array_equal(z, np.flipud(RASTER))  # grid row 0 = the raster's last
    assert z[0, 3] == 12.5 and grid.y_of_node[3] < grid.y_of_node[8]
    closed = grid.status_at_node == grid.BC_NODE_IS_CLOSED
    assert np.flatnonzero(closed).tolist() == [5]  # raster (1, 1) -> grid row 1, column 1
    assert grid_crs(grid) == UTM_10N


def test_ascii_onto_an_existing_grid_fills_nodata_without_closing(dem_path, tmp_path):
    grid = read_esri_ascii(dem_path)
    depth = np.where(RASTER == NODATA, NODATA, 2.0)
    depth[0, 0] = NODATA
    read_esri_ascii(_write_ascii(tmp_path / "depth.asc", depth), name="soil__depth",
                    grid=grid, close_nodata=False, nodata_fill=0.0)
    values = grid.at_node["soil__depth"].reshape(grid.shape)
    assert values[2, 0] == 0.0 and values[1, 1] == 0.0 and values[0, 0] == 2.0
    assert (grid.status_at_node == grid.BC_NODE_IS_CLOSED).sum() == 1


def test_sphrunout_accepts_a_grid_with_nodata_holes(dem_path):
    from landlab_sphflow import SPHRunout

    grid = read_esri_ascii(dem_path)
    SPHRunout(grid)  # NODATA at a closed node is allowed: no ValueError


@pytest.mark.parametrize("reader", [read_esri_ascii, read_geotiff, read_netcdf])
def test_missing_file_names_the_path(reader, tmp_path):
    if reader is read_geotiff:
        pytest.importorskip("rasterio")
    missing = tmp_path / "nowhere.tif"
    with pytest.raises(FileNotFoundError, match="nowhere.tif"):
        reader(missing)


def test_ascii_whose_data_do_not_fill_the_header_raises(tmp_path):
    path = _write_ascii(tmp_path / "short.asc", RASTER[:, :3])
    text = path.read_text().replace("ncols 3", "ncols 4")
    path.write_text(text)
    with pytest.raises(ValueError, match=r"3 rows x 4 columns"):
        read_esri_ascii(path)
    path.write_text("ncols 4\nnrows 3\ncellsize 10\n1 2 3 4\n")
    with pytest.raises(ValueError, match="not a valid ESRI ASCII grid"):
        read_esri_ascii(path)


@pytest.mark.parametrize("shape, origin, match", [
    ((4, 4), (XLLCORNER + 5.0, YLLCORNER + 5.0), "shape"),
    ((3, 4), (XLLCORNER, YLLCORNER), "lower-left"),
])
def test_ascii_onto_a_mismatched_grid_raises(dem_path, shape, origin, match):
    grid = RasterModelGrid(shape, xy_spacing=CELL, xy_of_lower_left=origin)
    with pytest.raises(ValueError, match=match):
        read_esri_ascii(dem_path, grid=grid)


def test_netcdf_round_trip_keeps_values_origin_and_crs(dem_path, tmp_path):
    grid = read_esri_ascii(dem_path)
    grid.add_field("runout__deposit_thickness", np.linspace(0.0, 1.1, 12), at="node")
    path = write_netcdf(grid, tmp_path / "out" / "fields.nc", attrs={"case": "test"})
    with xr.open_dataset(path) as ds:
        assert ds["topographic__elevation"].attrs["grid_mapping"] == "spatial_ref"
        assert ds["spatial_ref"].attrs["crs_wkt"] == UTM_10N
        assert ds.attrs["case"] == "test"
        assert float(ds.y[0]) < float(ds.y[-1])  # rows south to north, as on the grid
        assert float(ds["topographic__elevation"].sel(x=ds.x[3], y=ds.y[0])) == 12.5
    back = read_netcdf(path)
    _assert_same_grid(back, grid)
    _assert_same_grid(back, grid, "runout__deposit_thickness")
    assert grid_crs(back) == UTM_10N


def test_netcdf_needs_the_terrain_variable_to_close_nodes(dem_path, tmp_path):
    grid = read_esri_ascii(dem_path, name="other")
    path = write_netcdf(grid, tmp_path / "other.nc", names="other")
    with pytest.raises(ValueError, match="topographic__elevation"):
        read_netcdf(path)
    assert read_netcdf(path, name="other").status_at_node[5] == grid.BC_NODE_IS_CLOSED


def test_writers_reject_unknown_fields(dem_path, tmp_path):
    grid = read_esri_ascii(dem_path)
    with pytest.raises(ValueError, match="no_such_field"):
        write_netcdf(grid, tmp_path / "x.nc", names=["no_such_field"])


def test_geotiff_round_trip_keeps_values_origin_and_crs(dem_path, tmp_path):
    rasterio = pytest.importorskip("rasterio")
    grid = read_esri_ascii(dem_path)
    grid.add_field("runout__arrival_time", np.full(12, np.nan), at="node")
    path = write_geotiff(grid, tmp_path / "fields.tif",
                         names=["topographic__elevation", "runout__arrival_time"])
    with rasterio.open(path) as src:
        assert src.count == 2 and src.descriptions == ("topographic__elevation",
                                                      "runout__arrival_time")
        # raster row 0 is north: the file holds the original raster again
        np.testing.assert_array_equal(src.read(1), RASTER)
        assert (src.bounds.left, src.bounds.bottom) == pytest.approx((XLLCORNER, YLLCORNER))
        assert src.crs == rasterio.crs.CRS.from_wkt(UTM_10N)
    back = read_geotiff(path)
    _assert_same_grid(back, grid)
    assert rasterio.crs.CRS.from_wkt(grid_crs(back)) == rasterio.crs.CRS.from_wkt(UTM_10N)
    arrival = read_geotiff(path, name="runout__arrival_time", grid=back, band=2,
                           close_nodata=False)
    arrival_time = arrival.at_node["runout__arrival_time"]
    assert np.isnan(np.delete(arrival_time, 5)).all()  # never reached stays NaN
    assert arrival_time[5] == NODATA  # the closed node was written as nodata
    with pytest.raises(ValueError, match="band"):
        read_geotiff(path, band=3)


def test_geotiff_crs_from_epsg_code(tmp_path):
    rasterio = pytest.importorskip("rasterio")
    grid = RasterModelGrid((2, 3), xy_spacing=5.0)
    grid.add_zeros("topographic__elevation", at="node")
    path = write_geotiff(grid, tmp_path / "flat.tif", crs="EPSG:32610")
    assert read_geotiff(path).grid_mapping["name"] == "spatial_ref"
    with rasterio.open(path) as src:
        assert src.crs.to_epsg() == 32610


def test_geotiff_without_rasterio_says_what_to_install(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "rasterio", None)
    grid = RasterModelGrid((2, 2))
    grid.add_zeros("topographic__elevation", at="node")
    with pytest.raises(ImportError, match=r"pip install rasterio"):
        write_geotiff(grid, tmp_path / "x.tif")
    with pytest.raises(ImportError, match="rasterio"):
        read_geotiff(tmp_path / "x.tif")


def test_nodata_of_the_header_is_honoured_float32_included(tmp_path):
    raster = RASTER.copy()
    raster[1, 1] = -3.40282e38  # GDAL's float32 nodata, written with fewer digits
    path = tmp_path / "f32.asc"
    rows = "\n".join(" ".join(f"{v:g}" for v in row) for row in raster)
    path.write_text(f"ncols 4\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 10\n"
                    f"NODATA_value -3.4028235e+38\n{rows}\n")
    grid = read_esri_ascii(path)
    assert np.flatnonzero(grid.status_at_node == grid.BC_NODE_IS_CLOSED).tolist() == [5]


@pytest.mark.parametrize(("header", "message"), [
    ("cellsize nan", "cell size must be a finite number > 0"),
    ("cellsize -10", "not a valid ESRI ASCII grid"),
    ("cellsize ten", "not a valid ESRI ASCII grid"),
])
def test_bad_ascii_header_is_a_clear_value_error(tmp_path, header, message):
    path = _write_ascii(tmp_path / "bad.asc")
    path.write_text(path.read_text().replace(f"cellsize {CELL}", header))
    with pytest.raises(ValueError, match=message):
        read_esri_ascii(path)


def test_a_value_that_is_not_a_number_is_named(tmp_path):
    path = _write_ascii(tmp_path / "bad.asc")
    path.write_text(path.read_text().replace("12.5", "x"))
    with pytest.raises(ValueError, match="a data value is not a number"):
        read_esri_ascii(path)


def test_a_layer_in_another_crs_is_rejected(dem_path, tmp_path):
    pytest.importorskip("rasterio")
    grid = read_esri_ascii(dem_path)
    other = _write_ascii(tmp_path / "other.asc", prj=UTM_10N.replace("zone 10N", "zone 11N")
                         .replace('"central_meridian",-123', '"central_meridian",-117'))
    with pytest.raises(ValueError, match="another CRS"):
        read_esri_ascii(other, name="soil__depth", grid=grid)
    same = _write_ascii(tmp_path / "same.asc", prj=UTM_10N)
    read_esri_ascii(same, name="soil__depth", grid=grid)  # the same CRS: accepted


def test_esri_ascii_writer_round_trip(dem_path, tmp_path):
    from landlab_sphflow.io import write_esri_ascii

    grid = read_esri_ascii(dem_path)
    grid.add_field("runout__arrival_time", np.linspace(0.0, 5.5, 12), at="node")
    grid.at_node["runout__arrival_time"][3] = np.nan
    path = write_esri_ascii(grid, tmp_path / "t.asc", "runout__arrival_time")
    assert (tmp_path / "t.prj").read_text() == UTM_10N
    back = read_esri_ascii(path, name="t")
    assert back.xy_of_lower_left == pytest.approx(grid.xy_of_lower_left)
    closed = back.status_at_node == back.BC_NODE_IS_CLOSED
    assert np.flatnonzero(closed).tolist() == [3, 5]  # NaN and the closed node: nodata
    np.testing.assert_allclose(back.at_node["t"][~closed],
                               grid.at_node["runout__arrival_time"][~closed], rtol=1e-9)
    rect = RasterModelGrid((2, 2), xy_spacing=(1.0, 2.0))
    rect.add_zeros("z", at="node")
    with pytest.raises(ValueError, match="square cells"):
        write_esri_ascii(rect, tmp_path / "r.asc", "z")


def test_netcdf_is_cf_with_version_and_history(dem_path, tmp_path):
    grid = read_esri_ascii(dem_path)
    path = write_netcdf(grid, tmp_path / "f.nc", history="a test")
    with xr.open_dataset(path) as ds:
        assert ds.attrs["Conventions"] == "CF-1.8"
        assert ds.attrs["source"].startswith("landlab_sphflow ")
        assert ds.attrs["history"].endswith("Z: a test")
        assert np.isnan(ds["topographic__elevation"].values[1, 1])  # the closed node


@pytest.fixture
def polygons(tmp_path):
    pyogrio = pytest.importorskip("pyogrio")
    shapely = pytest.importorskip("shapely")
    pytest.importorskip("rasterio")

    def write(name, geometries, values, crs="EPSG:32610", kind="Polygon"):
        path = tmp_path / name
        pyogrio.raw.write(str(path), shapely.to_wkb(np.array(geometries)), driver="GPKG",
                          crs=crs, geometry_type=kind, fields=["h"],
                          field_data=[np.array(values, dtype=float)])
        return path

    return write, shapely


def _utm_grid():
    import rasterio

    grid = RasterModelGrid((10, 10), xy_spacing=10.0, xy_of_lower_left=(5.0, 5.0))
    grid.grid_mapping = {"name": "spatial_ref",
                         "crs_wkt": rasterio.crs.CRS.from_epsg(32610).to_wkt()}
    return grid


def test_polygons_are_burnt_at_cell_centres_thickest_on_top(polygons):
    from landlab_sphflow.io.vectors import read_polygons

    write, shapely = polygons
    path = write("release.gpkg", [shapely.box(10, 10, 50, 50), shapely.box(40, 40, 80, 90)],
                 [2.0, np.nan])
    grid = _utm_grid()
    mask, thickness = read_polygons(path, grid, attribute="h", default=1.0)
    t = thickness.reshape(grid.shape)  # row 0 south; node (row, col) at (10 col + 5, ...)
    assert t[1:4, 1:4].tolist() == [[2.0] * 3] * 3  # centres 15..45 inside the first box
    assert t[4, 4] == 2.0  # (45, 45) is in both: the thicker counts
    assert t[8, 5] == 1.0 and t[8, 4] == 1.0  # the empty attribute takes the default
    assert t[0].sum() == 0.0 and not mask[grid.perimeter_nodes].any()  # core nodes only
    assert mask.sum() == (thickness > 0).sum() == 16 + 20 - 1  # 4 x 4 and 4 x 5, one shared
    with pytest.raises(ValueError, match=r"feature 1 has h = nan \(give a default"):
        read_polygons(path, grid, attribute="h")
    with pytest.raises(ValueError, match="no attribute 'depth'; its attributes: h"):
        read_polygons(path, grid, attribute="depth")
    with pytest.raises(ValueError, match="thickness attribute or a default"):
        read_polygons(path, grid)


def test_polygons_checked_for_crs_kind_and_coverage(polygons):
    from landlab_sphflow.io.vectors import read_polygons

    write, shapely = polygons
    grid = _utm_grid()
    other = write("other.gpkg", [shapely.box(10, 10, 50, 50)], [1.0], crs="EPSG:32611")
    with pytest.raises(ValueError, match="another CRS"):
        read_polygons(other, grid, default=1.0)
    far = write("far.gpkg", [shapely.box(1e4, 1e4, 2e4, 2e4)], [1.0])
    with pytest.raises(ValueError, match="no core node of the DEM lies inside"):
        read_polygons(far, grid, default=1.0)
    lines = write("lines.gpkg", [shapely.LineString([(0, 0), (50, 50)])], [1.0],
                  kind="LineString")
    with pytest.raises(ValueError, match="must hold polygons"):
        read_polygons(lines, grid, default=1.0)
