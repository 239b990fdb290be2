"""``sphflow hazard CONFIG``: the TOML config end to end (coarse demo basin, serial) and its
checks."""
import contextlib
import io

import numpy as np
import pytest

from landlab_sphflow import cli
from landlab_sphflow.hazard.config import EXAMPLE_CONFIG, load_config
from landlab_sphflow.results import netcdf_to_dataset

COARSE = {  # the example at 40 m nodes and 20 m particles: about a second a member
    "spacing = 20.0": "spacing = 40.0",
    "particle_spacing = 10.0": "particle_spacing = 20.0",
    "n_members = 16": "n_members = 3",
}


def coarse_config(tmp_path, **replace):
    text = EXAMPLE_CONFIG
    for old, new in {**COARSE, **replace}.items():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "hazard.toml"
    path.write_text(text)
    return path


def sphflow(*argv):
    stream = io.StringIO()
    with contextlib.redirect_stdout(stream):
        status = cli.main(list(argv))
    return status, stream.getvalue()


def test_example_config_is_printed_and_valid():
    status, text = sphflow("hazard", "--example")
    assert status == 0 and text == EXAMPLE_CONFIG
    config = load_config(text)
    assert len(config.parameters) == 16 and config.scheduler == "local"
    assert config.reductions.depth_thresholds == (0.1, 0.5, 1.0)
    assert config.scenarios[0].name == "both gullies"
    assert "an address is trusted like code" in text  # issue 18 item 6, where it is set


def test_hazard_command_writes_the_ensemble_and_maps(tmp_path):
    path = coarse_config(tmp_path)
    status, text = sphflow("hazard", str(path), "--serial", "--no-progress")
    assert status == 0, text
    assert "members: 3 (3 finished, 0 failed, 0 read back from the store)" in text
    output = tmp_path / "hazard_output"
    ens = netcdf_to_dataset(output / "ensemble.nc")
    assert ens["runout__peak_flow_depth"].dims == ("member", "y", "x")
    assert list(ens["member_status"].values) == ["ok"] * 3
    p = ens["exceedance__peak_flow_depth"].sel(peak_flow_depth_threshold=0.5).values
    np.testing.assert_array_equal(p, (ens["runout__peak_flow_depth"].values > 0.5).mean(axis=0))
    for name in ("hazard_intensity.png", "hazard_probability_peak_flow_depth_0.5.png"):
        assert (output / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # run again: every member is read back from the store
    status, text = sphflow("hazard", str(path), "--serial", "--no-progress")
    assert status == 0 and "3 read back from the store" in text


def test_table_i_config(tmp_path):
    path = coarse_config(tmp_path, **{'method = "lhs"': 'method = "table"\nrows = "TABLE_I"'})
    config = load_config(path)
    assert list(config.parameters["label"])[:2] == ["Case 1, dry", "Case 2, dry"]


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("retries = 2", "retry = 2", r"\[execution\]: unknown key\(s\) retry"),
        ("tan_phi = {uniform = [0.3, 0.5]}", "tan_phi = {uniform = [0.5, 0.3]}",
         r"tan_phi: Uniform: low \(0.5\) must be below high \(0.3\)"),
        ("tan_phi = {uniform = [0.3, 0.5]}", "tan_phi = {beta = [2, 3]}",
         "tan_phi: expected a fixed value or one of"),
        ("max_duration = 300.0", "duration = 300.0", r"\[run\]: unknown key\(s\) duration"),
        ("high_depth = 1.0", "high_depth = 0.1", "need low_depth <= medium_depth <= high_depth"),
        ('method = "lhs"', 'method = "sobol"', "method must be"),
        ("example = true ", 'thickness = "s.asc"\nexample = true ', "give either example"),
    ],
)
def test_bad_config_raises_naming_the_key(tmp_path, old, new, message):
    path = coarse_config(tmp_path, **{old: new})
    with pytest.raises(ValueError, match=message):
        load_config(path)
    assert not (tmp_path / "hazard_store").exists()


def _dem_config(tmp_path, source_grid=None):
    """The coarse example basin as a GeoTIFF DEM (EPSG:32610, a NODATA corner) and an ESRI
    ASCII source raster."""
    rasterio = pytest.importorskip("rasterio")
    from landlab_sphflow.examples import tuostolo_basin
    from landlab_sphflow.io import write_esri_ascii, write_geotiff

    grid, mask, thickness = tuostolo_basin(spacing=40.0)
    grid.grid_mapping = {"name": "spatial_ref",
                         "crs_wkt": rasterio.crs.CRS.from_epsg(32610).to_wkt()}
    corner = (grid.x_of_node < 100.0) & (grid.y_of_node < 100.0)
    assert not (corner & mask).any()
    grid.status_at_node[corner] = grid.BC_NODE_IS_CLOSED
    write_geotiff(grid, tmp_path / "dem.tif", names=["topographic__elevation"],
                  nodata=-3.4028234663852886e38)
    source = source_grid if source_grid is not None else grid
    source.add_field("h", np.where(mask, thickness, 0.0), at="node", clobber=True)
    write_esri_ascii(source, tmp_path / "source.asc", "h")
    text = coarse_config(tmp_path).read_text()
    text = text.replace('example = "tuostolo_basin"', 'dem = "dem.tif"')
    text = text.replace("spacing = 40.0 ", "# ")
    text = text.replace("example = true ", 'thickness = "source.asc" ')
    path = tmp_path / "dem_hazard.toml"
    path.write_text(text)
    return path, corner.reshape(grid.shape)


def test_hazard_outputs_are_georeferenced_with_units(tmp_path):
    rasterio = pytest.importorskip("rasterio")
    import xarray as xr

    path, corner = _dem_config(tmp_path)
    status, text = sphflow("hazard", str(path), "--serial", "--no-progress")
    assert status == 0, text
    output = tmp_path / "hazard_output"
    with xr.open_dataset(output / "ensemble.nc") as ens:
        assert ens.attrs["Conventions"].startswith("CF-") and "sphflow hazard" in ens.attrs[
            "history"]
        assert rasterio.crs.CRS.from_wkt(ens["spatial_ref"].attrs["crs_wkt"]).to_epsg() == 32610
        for name, var in ens.variables.items():
            if var.dtype.kind in "biuf" and name != "spatial_ref":
                assert var.attrs.get("units"), name
        assert ens["exceedance__peak_flow_depth"].attrs["units"] == "1"
        assert ens["probability__reached"].attrs["units"] == "1"
        p = ens["probability__reached"].values
        assert np.isnan(p[corner]).all() and np.isfinite(p[~corner]).all()
        assert np.isnan(ens["topographic__elevation"].values[corner]).all()
        assert np.isnan(ens["runout__peak_flow_depth"].values[:, corner]).all()
    with rasterio.open(output / "hazard_probability__reached.tif") as src:
        assert src.crs.to_epsg() == 32610 and np.isnan(src.nodata)
        np.testing.assert_array_equal(np.flipud(src.read(1)), p)
    tif = output / "hazard_exceedance__peak_flow_depth_peak_flow_depth_threshold0.5.tif"
    assert tif.exists()
    summary = __import__("json").loads((output / "summary.json").read_text())
    assert summary["n_members"] == 3 and (output / "hazard.log").exists()


def test_hazard_source_off_the_dem_is_rejected(tmp_path):
    from landlab import RasterModelGrid

    from landlab_sphflow.examples import tuostolo_basin

    grid = tuostolo_basin(spacing=40.0)[0]
    shifted = RasterModelGrid(grid.shape, xy_spacing=40.0,
                              xy_of_lower_left=(grid.xy_of_lower_left[0] + 5000.0,
                                                grid.xy_of_lower_left[1]))
    path, _ = _dem_config(tmp_path, source_grid=shifted)
    with pytest.raises(ValueError, match="lower-left"):
        load_config(path)
    status, err = sphflow_err("hazard", str(path), "--serial")
    assert status == 2 and err.count("\n") == 1 and "lower-left" in err


def sphflow_err(*argv):
    stream = io.StringIO()
    with contextlib.redirect_stderr(stream), contextlib.redirect_stdout(io.StringIO()):
        status = cli.main(list(argv))
    return status, stream.getvalue()


@pytest.mark.parametrize(("old", "new", "message"), [
    ("maps = true", 'maps = "false"', r"\[execution\] maps must be true or false"),
    ("retries = 2", 'retries = "2"', r"\[execution\] retries must be an integer"),
    ("n_members = 16", "n_members = 2.5", r"\[parameters\] n_members must be an integer"),
    ("particle_spacing = 10.0", 'particle_spacing = "10"', "particle_spacing must be a number"),
    ("tan_phi = {uniform = [0.3, 0.5]}", 'tan_phi = {uniform = ["0.3", 0.5]}',
     "tan_phi uniform must be a number"),
    ("hw_rel = 0.25", 'hw_rel = "0.25"', "hw_rel must be a number"),
    ("depth_thresholds = [0.1, 0.5, 1.0]", "depth_thresholds = 0.1", "must be a list"),
    ("high_depth = 1.0", "high_depth = true", "high_depth must be a number"),
    ("# timeout = 600.0 ", 'timeout = "600" ', r"\[execution\] timeout must be a number"),
    ("# timeout = 600.0 ", "timeout = 0.0 ", r"\[execution\] timeout must be > 0"),
])
def test_typed_values_are_checked(tmp_path, old, new, message):
    path = coarse_config(tmp_path, **{old: new})
    with pytest.raises(ValueError, match=message):
        load_config(path)
    status, err = sphflow_err("hazard", str(path), "--serial")
    assert status == 2 and err.count("\n") == 1 and err.startswith("sphflow hazard: error:")


def test_float32_nodata_dem_closes_its_nodes(tmp_path):
    path, corner = _dem_config(tmp_path)
    config = load_config(path)
    closed = config.grid.status_at_node == config.grid.BC_NODE_IS_CLOSED
    np.testing.assert_array_equal(closed.reshape(corner.shape), corner)
    assert config.grid.grid_mapping["crs_wkt"]


def test_member_timeout_from_the_config(tmp_path):
    """[execution] timeout is run_ensemble's timeout=: a member past it is recorded as failed
    (not retried), the command ends with status 1."""
    path = coarse_config(tmp_path, **{"# timeout = 600.0 ": "timeout = 1e-9 ",
                                      'store = "hazard_store"': "# no store",
                                      "maps = true": "maps = false",
                                      "rasters = true": "rasters = false"})
    assert load_config(path).timeout == 1e-9
    assert load_config(EXAMPLE_CONFIG).timeout is None
    status, text = sphflow("hazard", str(path), "--serial", "--no-progress")
    assert status == 1, text
    assert "members: 3 (0 finished, 3 failed" in text
    failed = [line for line in text.splitlines() if line.startswith("FAILED member")]
    assert len(failed) == 3, text
    for line in failed:
        assert line.endswith("WallClockLimit: SPHRunout: wall-clock limit of 1e-09 s reached "
                             "at t = 0 s (step 0) (timeout of the member)"), line


@pytest.mark.parametrize("error", ["SimulationError", "WallClockLimit"])
def test_a_run_that_cannot_go_on_outside_the_members_is_one_line_and_exit_2(
        tmp_path, monkeypatch, error):
    """(A member's own error makes it fail instead; this is what escapes the members.)"""
    import landlab_sphflow
    import landlab_sphflow.hazard.config as config_module

    def stop(config, progress=True):
        raise getattr(landlab_sphflow, error)("SPHRunout: stopped\nwith a second line")

    monkeypatch.setattr(config_module, "run_config", stop)
    status, err = sphflow_err("hazard", str(coarse_config(tmp_path)), "--serial")
    assert status == 2
    assert err == "sphflow hazard: error: SPHRunout: stopped with a second line\n"


@pytest.mark.parametrize("nodata", [float(np.float32(-3.4028235e38)), 9999.0])
def test_a_source_raster_honours_its_nodata(tmp_path, nodata):
    """A [[sources]] thickness cell holding its file's NODATA is off the source (a positive
    NODATA read as a value would be a 9999 m source)."""
    rasterio = pytest.importorskip("rasterio")
    from landlab_sphflow.examples import tuostolo_basin
    from landlab_sphflow.io import write_esri_ascii

    path, _ = _dem_config(tmp_path)
    grid, mask, thickness = tuostolo_basin(spacing=40.0)
    grid.grid_mapping = {"name": "spatial_ref",
                         "crs_wkt": rasterio.crs.CRS.from_epsg(32610).to_wkt()}
    hole = int(np.flatnonzero(mask)[0])
    grid.add_field("h", np.where(mask, thickness, 0.0), at="node")
    grid.at_node["h"][hole] = np.nan
    write_esri_ascii(grid, tmp_path / "source.asc", "h", nodata=nodata)  # over _dem_config's
    scenario = load_config(path).scenarios[0]
    assert not scenario.mask[hole] and scenario.thickness[hole] == 0.0
    assert scenario.mask.sum() == mask.sum() - 1
    np.testing.assert_allclose(scenario.thickness[scenario.mask], thickness[scenario.mask],
                               rtol=1e-9)  # the ASCII file's 10 digits
