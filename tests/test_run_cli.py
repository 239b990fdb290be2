"""``sphflow run CONFIG``: a GeoTIFF DEM with a CRS and NODATA, release polygons, every
output read back (rasterio, xarray), and a clean one-line error for each bad input."""
import contextlib
import inspect
import io
import json
import re

import numpy as np
import pytest
import xarray as xr
from landlab import RasterModelGrid

from landlab_sphflow import SPHRunout, cli
from landlab_sphflow.config_inputs import ConfigError
from landlab_sphflow.io import read_esri_ascii, write_esri_ascii, write_geotiff
from landlab_sphflow.runconfig import EXAMPLE_RUN_CONFIG, LAWS, SECTIONS, load_run_config

rasterio = pytest.importorskip("rasterio")
pyogrio = pytest.importorskip("pyogrio")
shapely = pytest.importorskip("shapely")

CRS = "EPSG:32610"
X0, Y0 = 500000.0, 4100000.0  # lower-left node
DX = 2.0
SHAPE = (12, 30)


def plane_grid():
    """A 25 degree plane onto a flat floor, x downslope; a NODATA strip at the top."""
    grid = RasterModelGrid(SHAPE, xy_spacing=DX, xy_of_lower_left=(X0, Y0))
    x = grid.x_of_node - X0
    z = np.maximum(40.0 - x, 0.0) * np.tan(np.radians(25.0)) + 100.0
    grid.add_field("topographic__elevation", z, at="node")
    grid.grid_mapping = {"name": "spatial_ref",
                         "crs_wkt": rasterio.crs.CRS.from_user_input(CRS).to_wkt()}
    return grid


def write_dem(path, nodata_value=-9999.0, strip=True):
    grid = plane_grid()
    if strip:  # the DEM's NODATA: the uppermost row
        grid.status_at_node[grid.nodes[-1]] = grid.BC_NODE_IS_CLOSED
    return write_geotiff(grid, path, names=["topographic__elevation"], nodata=nodata_value), grid


def write_release(path, crs=CRS):
    box = shapely.box(X0 + 5.0, Y0 + 5.0, X0 + 15.0, Y0 + 15.0)  # 5 x 5 node centres
    pyogrio.raw.write(str(path), shapely.to_wkb(np.array([box])), driver="GPKG", crs=crs,
                      geometry_type="Polygon", fields=["depth"],
                      field_data=[np.array([1.5])])
    return path


def config_text(dem, release, output, extra=""):
    return f"""
[terrain]
dem = "{dem}"
[source]
polygons = "{release}"
thickness_attribute = "depth"
[rheology]
law = "Frictional"
tan_phi = 0.3
[run]
particle_spacing = 1.0
output_interval = 1.0
max_duration = 60.0
[output]
directory = "{output}"
name = "plane"
ascii = true
{extra}
"""


def sphflow(*argv):
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        try:
            status = cli.main([str(a) for a in argv])
        except SystemExit as exit_:  # argparse: --help, --version, bad options
            status = exit_.code
    return status, stdout.getvalue(), stderr.getvalue()


@pytest.fixture(scope="module")
def plane_run(tmp_path_factory):
    """One run shared by the output tests: (output folder, grid of the DEM, stdout)."""
    tmp = tmp_path_factory.mktemp("run")
    dem, grid = write_dem(tmp / "dem.tif")
    release = write_release(tmp / "release.gpkg")
    config = tmp / "run.toml"
    config.write_text(config_text(dem, release, tmp / "out"))
    status, text, err = sphflow("run", config, "--no-progress")
    assert status == 0, err
    return tmp / "out", grid, text


def test_outputs_are_georeferenced_rasters_matching_the_dem(plane_run):
    output, grid, _ = plane_run
    closed = np.flipud((grid.status_at_node == grid.BC_NODE_IS_CLOSED).reshape(grid.shape))
    assert closed[0].all() and closed.sum() == SHAPE[1]
    with rasterio.open(output.parent / "dem.tif") as dem:
        dem_transform, dem_crs = dem.transform, dem.crs
    with xr.open_dataset(output / "plane.nc") as ds:
        deposit_nc = np.flipud(ds["runout__deposit_thickness"].values)
        deposited = ds.attrs["volume_deposited"]
    for field in ("deposit_thickness", "peak_flow_depth", "peak_velocity", "arrival_time",
                  "peak_momentum_flux", "flow_depth", "flow_speed", "erosion_depth",
                  "source_thickness"):
        with rasterio.open(output / f"plane_{field}.tif") as src:
            assert src.crs == dem_crs and src.crs.to_epsg() == 32610
            assert src.transform == dem_transform
            assert np.isnan(src.nodata)
            values = src.read(1)
        assert np.isnan(values[closed]).all()  # NaN, not -9999, at the DEM's NODATA
        if field != "arrival_time":
            assert np.isfinite(values[~closed]).all()
        if field == "deposit_thickness":
            np.testing.assert_array_equal(values[~closed], deposit_nc[~closed])
            assert np.nansum(values) * DX * DX == pytest.approx(deposited, rel=1e-9)
        if field == "source_thickness":
            assert np.nansum(values > 0) == 25
    with rasterio.open(output / "plane_deposit_thickness.asc") as src:  # ESRI ASCII + .prj
        assert src.crs == dem_crs and src.nodata == -9999.0
        values = src.read(1)
        assert (values[closed] == -9999.0).all()
        # GDAL reads an ESRI ASCII grid as float32; ours keeps the 10 digits written
        np.testing.assert_allclose(values[~closed], deposit_nc[~closed], rtol=1e-6, atol=1e-9)
    back = read_esri_ascii(output / "plane_deposit_thickness.asc", name="d")
    np.testing.assert_allclose(np.flipud(back.at_node["d"].reshape(SHAPE))[~closed],
                               deposit_nc[~closed], rtol=1e-9, atol=1e-15)
    assert (back.status_at_node == back.BC_NODE_IS_CLOSED).sum() == SHAPE[1]


def test_netcdf_is_cf_with_units_crs_and_history(plane_run):
    output, grid, _ = plane_run
    with xr.open_dataset(output / "plane.nc") as ds:
        assert ds.attrs["Conventions"].startswith("CF-")
        assert ds.attrs["source"].startswith("landlab_sphflow ")
        assert "sphflow run" in ds.attrs["history"]
        assert rasterio.crs.CRS.from_wkt(ds["spatial_ref"].attrs["crs_wkt"]).to_epsg() == 32610
        for name, var in ds.data_vars.items():
            if name != "spatial_ref":
                assert var.attrs.get("units"), name
                assert var.attrs["grid_mapping"] == "spatial_ref"
        z = ds["topographic__elevation"].values
        assert np.isnan(z[-1]).all() and np.isfinite(z[:-1]).all()  # row -1 is north
        assert ds.attrs["volume_relative_error"] < 1e-10
    with xr.open_dataset(output / "plane_snapshots.nc") as snaps:
        assert snaps.attrs["Conventions"].startswith("CF-")
        assert snaps["time"].attrs["units"] == "s" and snaps.sizes["time"] > 3
        volume = snaps["volume"].values  # in the domain: what leaves the open edges goes
        assert volume[0] == pytest.approx(ds.attrs["volume_initial"], rel=1e-12)
        assert volume[-1] == pytest.approx(ds.attrs["volume_deposited"], rel=1e-12)
        assert np.all(np.diff(volume) <= 0.0)


def test_path_summary_log_animation_and_particles(plane_run):
    output, _, text = plane_run
    summary = json.loads((output / "summary.json").read_text())
    assert summary["at_rest"] and summary["volume_relative_error"] < 1e-10
    assert 0.0 < summary["travel_angle"] <= summary["runout_angle"] + 1e-9
    assert summary["runout_x"] > X0 + 40.0  # the runout point is on the floor
    for name in summary["files"]:
        assert (output / name.split("/")[-1]).exists(), name
    log = (output / "plane.log").read_text()
    assert "volume balance" in log and "runout length" in text
    path = np.genfromtxt(output / "plane_path.csv", delimiter=",", names=True, skip_header=1)
    assert path["s"][0] == 0.0 and np.all(np.diff(path["s"]) > 0)
    assert path["x"][-1] == pytest.approx(summary["runout_x"])
    meta, _, geometry, _ = pyogrio.raw.read(output / "plane_path.gpkg", layer="runout_point")
    assert shapely.from_wkb(geometry[0]).x == pytest.approx(summary["runout_x"])
    assert "32610" in meta["crs"]
    from PIL import Image

    with Image.open(output / "plane_flow_depth.gif") as gif:
        assert gif.n_frames > 3
    rows = np.genfromtxt(output / "plane_particles.csv", delimiter=",", names=True,
                         skip_header=1)
    assert rows["volume"].sum() == pytest.approx(summary["volume_deposited"], rel=1e-12)
    vtk = (output / "plane_particles.vtk").read_text().splitlines()
    assert vtk[0].startswith("# vtk DataFile") and f"POINTS {rows.size} double" in vtk


def test_example_config_covers_every_keyword_and_rheology():
    status, text, _ = sphflow("run", "--example")
    assert status == 0 and text == EXAMPLE_RUN_CONFIG
    config = load_run_config(text)
    assert config.source_mask.sum() > 0
    keywords = set(inspect.signature(SPHRunout.__init__).parameters) - {"self", "grid",
                                                                         "kwargs"}
    # every SPHRunout keyword is set by a config key under its own name or from a section
    from_sections = {"source_mask", "source_thickness", "rheology", "progress",
                     "erodible_depth", "saturation"}
    assert keywords - from_sections == SECTIONS["run"]
    for law, values in (("Bingham", "yield_stress = 1e4\nviscosity = 300.0\n"
                                    'closure = "quadratic"\nin_plane_stress = false'),
                        ("Voellmy", "mu = 0.2\nxi = 500.0")):
        text_ = re.sub(r'law = "Frictional".*\ntan_phi = 0.4', f'law = "{law}"\n{values}',
                       EXAMPLE_RUN_CONFIG)
        rheology = load_run_config(text_).rheology
        assert type(rheology) is LAWS[law][0]


def test_voellmy_from_the_options_and_a_soil_depth(tmp_path):
    dem, grid = write_dem(tmp_path / "dem.tif")
    soil = plane_grid()
    soil.add_field("soil", np.full(soil.number_of_nodes, 3.0), at="node")
    write_geotiff(soil, tmp_path / "soil.tif", names=["soil"])
    release = write_release(tmp_path / "release.gpkg")
    status, text, err = sphflow(
        "run", "--dem", dem, "--polygons", release, "--thickness", 1.0, "--rheology",
        "Voellmy", "--mu", 0.3, "--xi", 400.0, "--spacing", 1.0, "--soil-depth",
        tmp_path / "soil.tif", "--entrainment-coefficient", 0.01, "--no-maps", "--no-progress",
        "--output", tmp_path / "out")
    assert status == 0, err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["rheology"] == "Voellmy" and summary["rheology_xi"] == 400.0
    assert summary["volume_entrained"] > 0.0 and summary["volume_relative_error"] < 1e-10
    assert not (tmp_path / "out" / "run_deposit_thickness.png").exists()


@pytest.fixture
def files(tmp_path):
    dem, _ = write_dem(tmp_path / "dem.tif")
    return tmp_path, dem, write_release(tmp_path / "release.gpkg")


@pytest.mark.parametrize(("edit", "message"), [
    (("tan_phi = 0.3", 'tan_phi = "0.3"'), r"\[rheology\] tan_phi must be a number, got '0.3'"),
    (("ascii = true", 'ascii = "false"'), r"\[output\] ascii must be true or false"),
    (("max_duration = 60.0", "duration = 60.0"), r"\[run\]: unknown key\(s\) duration"),
    (("tan_phi = 0.3", "tan_phi = 0.3\nmu = 0.2"), "mu not a parameter of Frictional"),
    (("tan_phi = 0.3", "tan_phi = -0.3"), r"\[rheology\] Frictional: tan_phi must be >= 0"),
    (('law = "Frictional"', 'law = "Coulomb"'), "law must be one of"),
    (("particle_spacing = 1.0", "particle_spacing = 0"), "particle_spacing must be > 0"),
    (('thickness_attribute = "depth"', 'thickness_attribute = "h"'), "no attribute 'h'"),
    (("release.gpkg", "nowhere.gpkg"), r"\[source\] polygons: no such file"),
    (("output_interval = 1.0", "output_interval = true"), "output_interval must be a number"),
    (("max_duration = 60.0", "max_duration = 60.0\nentrainment_coefficient = 0.01"),
     "SPHRunout: erodible_depth: entrainment needs the soil depth"),
])
def test_bad_config_is_one_line_and_exit_2(files, edit, message):
    tmp, dem, release = files
    text = config_text(dem, release, tmp / "out")
    assert edit[0] in text
    (tmp / "bad.toml").write_text(text.replace(*edit, 1))
    status, out, err = sphflow("run", tmp / "bad.toml", "--no-progress")
    assert status == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("sphflow run: error: ")
    assert re.search(message, err), err
    assert not (tmp / "out").exists()  # nothing written


def test_a_run_that_cannot_go_on_is_one_line_and_exit_2(files):
    """A SimulationError (here a viscosity too high for the particle spacing at the
    release) is a fault of the inputs for the command: one line, status 2, nothing written."""
    tmp, dem, release = files
    text = config_text(dem, release, tmp / "out").replace(
        'law = "Frictional"\ntan_phi = 0.3', 'law = "Bingham"\nyield_stress = 100.0\n'
                                               "viscosity = 1e9")
    assert "Bingham" in text
    (tmp / "viscous.toml").write_text(text)
    status, _, err = sphflow("run", tmp / "viscous.toml", "--no-progress")
    assert status == 2, err
    assert err.count("\n") == 1 and err.startswith("sphflow run: error: SPHRunout: the "
                                                    "Bingham in-plane stress would need"), err
    assert "stages per step at the release" in err and "coarser particle_spacing" in err
    assert not (tmp / "out").exists()


def test_a_run_past_its_timeout_is_one_line_and_exit_2(files):
    tmp, dem, release = files
    (tmp / "run.toml").write_text(config_text(dem, release, tmp / "out"))
    status, _, err = sphflow("run", tmp / "run.toml", "--no-progress", "--timeout", 1e-9)
    assert status == 2, err
    assert err == ("sphflow run: error: SPHRunout: wall-clock limit of 1e-09 s reached at "
                   "t = 0 s (step 0)\n")
    log = (tmp / "out" / "plane.log").read_text().splitlines()
    assert log[-1] == err.strip().replace("sphflow run: ", "")  # the log says why it ended
    for bad in (0, -1, "nan"):
        status, _, err = sphflow("run", tmp / "run.toml", "--timeout", bad)
        assert status == 2 and err.count("\n") == 1 and "--timeout must be" in err, err
    import landlab_sphflow

    assert landlab_sphflow.SimulationError is cli.SimulationError
    assert landlab_sphflow.WallClockLimit is cli.WallClockLimit


def test_missing_files_and_no_inputs(tmp_path):
    for argv in (("run", tmp_path / "none.toml"), ("run", "--dem", tmp_path / "none.asc",
                                                   "--source", tmp_path / "src.asc"),
                 ("run",), ("hazard", tmp_path / "none.toml")):
        status, _, err = sphflow(*argv)
        assert status == 2 and err.count("\n") == 1, (argv, err)
        assert "none" in err or "give a CONFIG" in err


def test_version_and_help_of_every_option():
    from landlab_sphflow import __version__

    status, text, _ = sphflow("--version")
    assert status == 0 and text.strip() == f"sphflow {__version__}"
    for command in ("run", "demo", "hazard"):
        sub = cli.build_parser()._subparsers._group_actions[0].choices[command]
        for action in sub._actions:
            assert action.help, (command, action.option_strings)


def _ascii_dem(path, header_extra="", nodata="-9999", values=None, cellsize="2.0"):
    grid = plane_grid()
    z = np.flipud(grid.at_node["topographic__elevation"].reshape(SHAPE))
    if values is not None:
        z = values(z)
    rows = "\n".join(" ".join(f"{v:.9g}" for v in row) for row in z)
    path.write_text(f"ncols {SHAPE[1]}\nnrows {SHAPE[0]}\nxllcorner {X0 - 1.0}\n"
                    f"yllcorner {Y0 - 1.0}\ncellsize {cellsize}\nNODATA_value {nodata}\n"
                    f"{header_extra}{rows}\n")
    return path


def _ascii_source(path, grid=None, x0=X0, spacing=DX):
    grid = grid or RasterModelGrid(SHAPE, xy_spacing=spacing, xy_of_lower_left=(x0, Y0))
    x = grid.x_of_node - x0
    y = grid.y_of_node - Y0
    grid.add_field("h", np.where((x > 5) & (x < 15) & (y > 5) & (y < 15), 1.5, 0.0), at="node")
    return write_esri_ascii(grid, path, "h")


def test_float32_nodata_dem_is_closed_and_runs(tmp_path):
    """GDAL's float32 nodata across the flow path: closed (a wall), so the run ends."""
    def holes(z):
        z = z.copy()
        z[:, 24] = -3.4028235e38  # a column on the floor, in the way of the flow
        return z

    dem = _ascii_dem(tmp_path / "dem.asc", nodata="-3.4028235e+38", values=holes)
    src = _ascii_source(tmp_path / "src.asc")
    status, _, err = sphflow("run", "--dem", dem, "--source", src, "--tan-phi", 0.3,
                             "--spacing", 1.0, "--no-maps", "--no-geotiff", "--no-progress",
                             "--output", tmp_path / "out")
    assert status == 0, err
    with xr.open_dataset(tmp_path / "out" / "run.nc") as ds:
        assert np.isnan(ds["topographic__elevation"].values[:, 24]).all()
        assert ds.attrs["at_rest"] == 1


@pytest.mark.parametrize(("make", "message"), [
    (lambda p: _ascii_dem(p, cellsize="nan"), "cell size must be a finite number > 0"),
    (lambda p: _ascii_dem(p, cellsize="abc"), "not a valid ESRI ASCII grid"),
    (lambda p: _ascii_dem(p, nodata="-9999", values=lambda z: np.where(
        np.arange(SHAPE[1]) == 24, -3.4028235e38, z)), "not marked as its NODATA"),
    (lambda p: p.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00binary"), "not a"),
])
def test_bad_dem_is_one_line_and_exit_2(tmp_path, make, message):
    dem = tmp_path / "dem.asc"
    make(dem)
    src = _ascii_source(tmp_path / "src.asc")
    status, _, err = sphflow("run", "--dem", dem, "--source", src, "--no-progress",
                             "--output", tmp_path / "out")
    assert status == 2 and err.count("\n") == 1 and message in err, err


@pytest.mark.parametrize(("layer", "kwargs", "message"), [
    ("source", {"x0": X0 + 1000.0}, "lower-left"),
    ("source", {"spacing": 4.0}, "spacing"),
    ("soil", {"x0": X0 + 1000.0}, "lower-left"),
    ("wetness", {"spacing": 1.0}, "spacing"),
])
def test_rasters_off_the_dem_are_rejected(tmp_path, layer, kwargs, message):
    dem = _ascii_dem(tmp_path / "dem.asc")
    good = _ascii_source(tmp_path / "src.asc")
    bad = _ascii_source(tmp_path / "bad.asc", **kwargs)
    argv = ["run", "--dem", dem, "--source", bad if layer == "source" else good]
    if layer == "soil":
        argv += ["--soil-depth", bad]
    if layer == "wetness":
        argv += ["--wetness", bad]
    status, _, err = sphflow(*argv, "--no-progress", "--output", tmp_path / "out")
    assert status == 2 and message in err and err.count("\n") == 1, err


def test_rasters_in_another_crs_are_rejected(tmp_path):
    dem, _ = write_dem(tmp_path / "dem.tif")
    other = plane_grid()
    other.grid_mapping = {"name": "spatial_ref",
                          "crs_wkt": rasterio.crs.CRS.from_epsg(32611).to_wkt()}
    write_geotiff(other, tmp_path / "soil.tif", names=["topographic__elevation"])
    release = write_release(tmp_path / "release.gpkg")
    with pytest.raises(ConfigError, match="another CRS"):
        load_run_config(None, {"terrain": {"dem": str(dem)},
                               "source": {"polygons": str(release), "thickness": 1.0},
                               "soil": {"depth": str(tmp_path / "soil.tif")}})
    release = write_release(tmp_path / "release_11.gpkg", crs="EPSG:32611")
    with pytest.raises(ConfigError, match="another CRS"):
        load_run_config(None, {"terrain": {"dem": str(dem)},
                               "source": {"polygons": str(release), "thickness": 1.0}})


@pytest.mark.parametrize("nodata", [float(np.float32(-3.4028235e38)), 9999.0],
                         ids=["float32-lowest", "positive"])
@pytest.mark.parametrize("suffix", [".asc", ".tif"])
def test_every_layer_reader_honours_the_files_nodata(tmp_path, suffix, nodata):
    """Issue 18 item 1: each raster a run config reads besides the DEM (source mask and
    thickness, soil depth, wetness) takes a cell holding its file's NODATA (GDAL's float32
    one; a positive one, which would be a source if read as a value) as no data: off the
    source, no soil, no wetness; never the sentinel's value."""
    dem, _ = write_dem(tmp_path / "dem.tif")
    grid = plane_grid()
    n = grid.number_of_nodes
    x, y = grid.x_of_node - X0, grid.y_of_node - Y0
    box = (x > 5) & (x < 15) & (y > 5) & (y < 15)
    hole = int(np.flatnonzero(box)[0])

    def layer(name, values):
        grid.add_field(name, np.where(np.arange(n) == hole, np.nan, values), at="node",
                       clobber=True)
        path = tmp_path / f"{name}{suffix}"
        if suffix == ".asc":
            write_esri_ascii(grid, path, name, nodata=nodata)
            assert f"NODATA_value {nodata:.5g}"[:18] in path.read_text()
        else:
            write_geotiff(grid, path, names=[name], nodata=nodata)
            with rasterio.open(path) as src:
                assert src.nodata == pytest.approx(nodata, rel=1e-7)
        return str(path)

    soil = {"depth": layer("soil", np.full(n, 3.0)), "wetness": layer("wet", np.full(n, 0.5))}
    for source in ({"thickness": layer("thickness", np.where(box, 1.5, 0.0))},
                   {"mask": layer("mask", np.where(box, 1.0, 0.0)), "thickness": 1.5}):
        config = load_run_config(None, {"terrain": {"dem": str(dem)}, "source": source,
                                        "soil": soil})
        assert not config.source_mask[hole] and config.source_thickness[hole] == 0.0
        assert config.source_mask.sum() == box.sum() - 1, source
        assert (config.source_thickness[config.source_mask] == 1.5).all()
        depth = config.grid.at_node[config.keywords["erodible_depth"]]
        assert depth[hole] == 0.0 and (np.delete(depth, hole) == 3.0).all()
        wetness = config.grid.at_node[config.keywords["saturation"]]
        assert np.isnan(wetness[hole]) and (np.delete(wetness, hole) == 0.5).all()


def test_worked_example_config_of_the_readme_loads():
    """tutorials/mt_st_helens_run.toml: the mapped source, 22 480 m3 (the README's)."""
    from pathlib import Path

    path = Path(__file__).parents[1] / "tutorials" / "mt_st_helens_run.toml"
    config = load_run_config(path)
    grid = config.grid
    volume = config.source_thickness.sum() * grid.dx * grid.dy
    assert volume == pytest.approx(22480.7, abs=0.1)
    assert (grid.status_at_node == grid.BC_NODE_IS_CLOSED).any()  # its NODATA -9999
    assert config.keywords["source_in_topography"] is True
    readme = (Path(__file__).parents[1] / "README.md").read_text()
    assert "tutorials/mt_st_helens_run.toml" in readme
