"""The time view: output_interval snapshots, the animation, particles for ParaView, and the
notice before the engine compiles."""
import numpy as np
import pytest
from landlab import RasterModelGrid

from landlab_sphflow import Frictional, SPHRunout
from landlab_sphflow.io.particles import write_particles_csv, write_particles_vtk


def plane(closed=True):
    grid = RasterModelGrid((12, 40), xy_spacing=2.0)
    x = grid.x_of_node
    grid.add_field("topographic__elevation",
                   np.maximum(50.0 - x, 0.0) * np.tan(np.radians(20.0)), at="node")
    if closed:
        grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    source = (x > 4.0) & (x < 14.0) & (grid.y_of_node > 6.0) & (grid.y_of_node < 16.0)
    return grid, source


def run(output_interval=None, dt=None):
    grid, source = plane()
    sph = SPHRunout(grid, source_mask=source, source_thickness=2.0,
                    rheology=Frictional(tan_phi=0.3), particle_spacing=1.0,
                    output_interval=output_interval)
    if dt is None:
        sph.run_one_step()
    else:
        for _ in range(4):
            sph.run_one_step(dt=dt)
    return grid, sph


@pytest.fixture(scope="module")
def runs():
    return run(), run(output_interval=1.5)


def test_snapshots_on_the_interval_without_changing_the_run(runs):
    (grid, sph), (grid_s, sph_s) = runs
    # the same steps; the engine's calls end elsewhere, so round-off differs
    assert sph_s.n_steps == sph.n_steps
    assert sph_s.elapsed_time == pytest.approx(sph.elapsed_time, rel=1e-12)
    np.testing.assert_allclose(grid_s.at_node["runout__deposit_thickness"],
                               grid.at_node["runout__deposit_thickness"], rtol=0, atol=1e-9)
    snaps = sph_s.snapshots
    t = snaps["time"].values
    assert t[0] == 0.0 and t[-1] == pytest.approx(sph_s.elapsed_time)
    nominal = 1.5 * np.arange(t.size - 1)  # the last one: the time it came to rest
    assert np.all(t[:-1] >= nominal) and np.all(t[:-1] - nominal < 0.5)
    assert snaps["flow_depth"].dims == ("time", "y", "x")
    cell = grid.dx * grid.dy
    volume = snaps["flow_depth"].sum(dim=("x", "y")).values * cell
    np.testing.assert_allclose(volume, sph_s.volume_balance.initial, rtol=1e-10)
    np.testing.assert_allclose(snaps["volume"].values, sph_s.volume_balance.initial)
    com = snaps["centre_of_mass_x"].values
    assert com[0] == pytest.approx(9.0) and com[-1] > 40.0  # the mass moved downslope
    final = snaps["flow_depth"].isel(time=-1)
    x0 = int(np.searchsorted(grid.x_of_node[:40], snaps["x"].values[0]))
    window = grid.at_node["runout__deposit_thickness"].reshape(grid.shape)[
        :, x0:x0 + snaps.sizes["x"]]
    np.testing.assert_allclose(final.values, window[:final.shape[0]], atol=1e-12)


def test_snapshots_across_dt_calls():
    _, sph = run(output_interval=1.0, dt=2.0)
    t = sph.snapshots["time"].values
    assert t.size >= 6 and np.all(np.diff(t) > 0) and t[0] == 0.0


def test_output_interval_is_checked_before_any_field():
    grid, source = plane()
    for bad in (0.0, -1.0, "1", np.nan):
        with pytest.raises(ValueError, match="output_interval"):
            SPHRunout(grid, source_mask=source, source_thickness=2.0, output_interval=bad)
        assert "runout__flow_depth" not in grid.at_node
    sph = SPHRunout(grid)
    with pytest.raises(ValueError, match="give SPHRunout an output_interval"):
        sph.snapshots  # noqa: B018


def test_animation_has_one_frame_per_snapshot(runs, tmp_path):
    from PIL import Image

    from landlab_sphflow.plotting import save_animation

    grid, sph = runs[1]
    path = save_animation(sph.snapshots, grid, tmp_path / "flow.gif", fps=5, dpi=40)
    with Image.open(path) as gif:
        durations = []
        for k in range(gif.n_frames):  # Pillow merges equal frames, adding their times
            gif.seek(k)
            durations.append(gif.info["duration"])
        assert gif.n_frames > 3
    assert sum(durations) == 200 * sph.snapshots.sizes["time"]


def test_particles_for_paraview(runs, tmp_path):
    grid, sph = runs[1]
    particles = sph.particles
    csv = write_particles_csv(particles, tmp_path / "p.csv", grid=grid)
    rows = np.genfromtxt(csv, delimiter=",", names=True, skip_header=1)
    assert rows.size == particles.sizes["particle"]
    assert rows["volume"].sum() == pytest.approx(sph.volume_balance.initial, rel=1e-12)
    np.testing.assert_allclose(rows["x"], particles["x"].values, rtol=1e-9)
    vtk = (write_particles_vtk(particles, tmp_path / "p.vtk", grid=grid)
           .__class__(tmp_path / "p.vtk"))
    lines = open(vtk).read().splitlines()
    n = rows.size
    assert lines[:5] == ["# vtk DataFile Version 3.0", "landlab_sphflow particles", "ASCII",
                         "DATASET POLYDATA", f"POINTS {n} double"]
    points = np.array([line.split() for line in lines[5:5 + n]], dtype=float)
    np.testing.assert_allclose(points[:, 0], particles["x"].values, rtol=1e-9)
    assert (points[:, 2] >= 0.0).all()  # on the terrain (the floor is at 0 m)
    start = lines.index("SCALARS volume double 1") + 2
    assert np.array(lines[start:start + n], dtype=float).sum() == pytest.approx(
        sph.volume_balance.initial, rel=1e-9)


def test_compile_notice_once_and_only_when_cold(monkeypatch):
    from landlab_sphflow import engine_cache

    assert engine_cache.engine_state() in ("loaded", "cached", "cold", "unknown")
    monkeypatch.setattr(engine_cache, "_NOTICE_GIVEN", False)
    monkeypatch.setattr(engine_cache, "engine_state", lambda: "cached")
    assert engine_cache.compile_notice() is None
    monkeypatch.setattr(engine_cache, "engine_state", lambda: "cold")
    assert "compiling the numba engine" in engine_cache.compile_notice()
    assert engine_cache.compile_notice() is None  # once per process
