"""The ``sphflow`` console script: the quick demo end to end, and its outputs."""
import json
import math
import re

import numpy as np
import pytest

from landlab_sphflow import SPHRunout, cli, demo
from landlab_sphflow.examples import tuostolo_basin
from landlab_sphflow.results import dataset_to_grid, netcdf_to_dataset

CASES = ("case2_dry", "case9_saturated")
MAPS = ("deposit_thickness", "peak_velocity", "arrival_time")


@pytest.fixture(scope="module")
def quick_demo(tmp_path_factory):
    """One quick demo run shared by the tests of this module: (output dir, stdout)."""
    import contextlib
    import io

    output = tmp_path_factory.mktemp("demo")
    stream = io.StringIO()
    with contextlib.redirect_stdout(stream):
        status = cli.main(["demo", "--quick", "--no-progress", "--output", str(output)])
    assert status == 0
    return output, stream.getvalue()


def test_quick_demo_writes_netcdf_and_maps(quick_demo):
    output, _ = quick_demo
    for case in CASES:
        assert (output / f"{case}.nc").stat().st_size > 0
        for name in MAPS:
            png = output / f"{case}_{name}.png"
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (output / "summary.json").exists()


def test_quick_demo_prints_both_runouts(quick_demo):
    _, text = quick_demo
    lengths = [float(v) for v in re.findall(r"runout length (\d+) m \(", text)]
    assert len(lengths) == 2
    dry, wet = lengths
    assert wet > dry > 0.0
    assert "saturated / dry runout length" in text
    assert "WARNING" not in text
    assert text.count("volume balance: initial") == 2


def test_saturated_runs_further_and_volume_closes(quick_demo):
    output, _ = quick_demo
    summary = json.loads((output / "summary.json").read_text())
    dry, wet = summary["case2_dry"], summary["case9_saturated"]
    assert wet["runout_length"] > 1.3 * dry["runout_length"]
    for case in (dry, wet):
        assert case["at_rest"]
        assert case["volume_relative_error"] < 1e-10
        assert case["volume_initial"] == pytest.approx(1e5)
        assert case["volume_outflow"] < 0.05 * case["volume_initial"]
        assert 0.0 < case["runout_angle"] < 45.0


def test_netcdf_round_trip(quick_demo):
    output, _ = quick_demo
    ds = netcdf_to_dataset(output / "case9_saturated.nc")
    grid, mask, thickness = tuostolo_basin(spacing=demo.QUICK_GRID_SPACING)
    assert ds["topographic__elevation"].dims == ("y", "x")
    assert ds["topographic__elevation"].shape == grid.shape
    np.testing.assert_array_equal(ds["topographic__elevation"].values.ravel(),
                                  grid.at_node["topographic__elevation"])
    np.testing.assert_array_equal(ds["source_mask"].values.ravel().astype(bool), mask)
    np.testing.assert_allclose(ds["x"].values, grid.x_of_node[: grid.shape[1]])
    for name in SPHRunout._info:
        if name.startswith("runout__"):
            assert name in ds
            assert ds[name].attrs["units"]
    assert ds["runout__deposit_thickness"].attrs["units"] == "m"
    assert ds["runout__peak_velocity"].attrs["units"] == "m/s"
    assert ds.attrs["case"] == "case9_saturated"
    assert ds.attrs["rheology"] == "Frictional"
    assert ds.attrs["rheology_hw_rel"] == 0.25
    assert ds.attrs["rheology_pw_rel"] == 1.0
    assert ds.attrs["rheology_b_fact"] == pytest.approx(1.1e-2)
    # the deposit integrates to the deposited volume
    deposited = float(ds["runout__deposit_thickness"].sum()) * ds.attrs["dx"] * ds.attrs["dy"]
    assert deposited == pytest.approx(ds.attrs["volume_deposited"], rel=1e-10)
    # NaN arrival times survive the file, and back on a grid too
    arrival = ds["runout__arrival_time"].values
    assert np.isnan(arrival).any() and np.isfinite(arrival).any()
    back = dataset_to_grid(ds)
    assert back.shape == grid.shape and back.dx == grid.dx
    np.testing.assert_array_equal(back.at_node["runout__arrival_time"], arrival.ravel())
    assert math.isfinite(ds.attrs["runout_length"])


def test_run_subcommand_on_ascii(tmp_path):
    from landlab import RasterModelGrid
    from landlab.io import esri_ascii

    grid = RasterModelGrid((12, 30), xy_spacing=2.0)
    x = grid.x_of_node
    z = grid.add_field("topographic__elevation",
                       np.maximum(40.0 - x, 0.0) * np.tan(np.radians(25.0)), at="node")
    source = ((x > 6.0) & (x < 14.0) & (grid.y_of_node > 7.0) & (grid.y_of_node < 15.0))
    grid.add_field("thickness", np.where(source, 1.5, 0.0), at="node")
    dem, src = tmp_path / "dem.asc", tmp_path / "src.asc"
    with open(dem, "w") as stream:
        esri_ascii.dump(grid, stream, name="topographic__elevation")
    with open(src, "w") as stream:
        esri_ascii.dump(grid, stream, name="thickness")
    assert z.max() > 0
    status = cli.main(["run", "--dem", str(dem), "--source", str(src), "--tan-phi", "0.3",
                       "--spacing", "1.0", "--no-progress", "--output", str(tmp_path / "out"),
                       "--name", "plane"])
    assert status == 0
    ds = netcdf_to_dataset(tmp_path / "out" / "plane.nc")
    assert ds.attrs["volume_relative_error"] < 1e-10
    assert float(ds["runout__deposit_thickness"].max()) > 0.0
    assert (tmp_path / "out" / "plane_deposit_thickness.png").exists()
