"""The ensemble runner with the real engine on a tiny plane: serial vs a 2-worker cluster,
retries and failure records, a worker that dies, and resuming an interrupted store."""
import functools
import os
import signal
import threading
import time
import uuid

import dask
import numpy as np
import pytest
import xarray as xr
from landlab import RasterModelGrid

from landlab_sphflow import Frictional
from landlab_sphflow.hazard import (
    SourceScenario,
    Uniform,
    run_ensemble,
    sample_parameters,
    simulate,
)
from landlab_sphflow.hazard.cluster import _outcome, open_client
from landlab_sphflow.hazard.members import MEMBER_SCALARS

SETTINGS = {"particle_spacing": 2.0, "max_duration": 60.0}


def assert_same_results(a, b):
    """Identical data, attributes and all, but for the wall times and how many were reused."""
    a, b = a.drop_vars("wall_time"), b.drop_vars("wall_time")
    a.attrs.pop("n_reused")
    b.attrs.pop("n_reused")
    xr.testing.assert_identical(a, b)


def plane():
    """12 x 40 nodes at 2 m: a 20 degree plane onto a flat floor; two sources on it."""
    grid = RasterModelGrid((12, 40), xy_spacing=2.0)
    x, y = grid.x_of_node, grid.y_of_node
    grid.add_field("topographic__elevation",
                   np.maximum(50.0 - x, 0.0) * np.tan(np.radians(20.0)), at="node")
    upper = (x > 4.0) & (x < 14.0) & (y > 6.0) & (y < 16.0)
    lower = (x > 16.0) & (x < 24.0) & (y > 4.0) & (y < 12.0)
    return grid, [SourceScenario("upper", upper, np.where(upper, 2.0, 0.0)),
                  SourceScenario("lower", lower, np.where(lower, 1.5, 0.0))]


def table(n=3):
    return sample_parameters(n, {"tan_phi": Uniform(0.25, 0.45), "volume_factor": 1.0},
                             seed=4)


def logged_simulate(log_dir, fail_above, grid, source_mask, source_thickness, keywords):
    """:func:`simulate`, leaving one file per try in ``log_dir``; raises for tan_phi >
    fail_above."""
    tan_phi = keywords["rheology"].tan_phi
    with open(os.path.join(log_dir, f"{tan_phi:.6f}-{uuid.uuid4().hex}"), "w"):
        pass
    if tan_phi > fail_above:
        raise RuntimeError(f"deliberate failure at tan_phi {tan_phi:.6f}")
    return simulate(grid, source_mask, source_thickness, keywords)


def dying_simulate(marker_dir, grid, source_mask, source_thickness, keywords):
    """:func:`simulate`, but the worker process dies on the first try of the first member."""
    marker = os.path.join(marker_dir, "died")
    if keywords["rheology"].tan_phi < 0.3 and not os.path.exists(marker):
        with open(marker, "w"):
            pass
        os._exit(1)
    return simulate(grid, source_mask, source_thickness, keywords)


def interrupting_simulate(flag, log_dir, stop_at, grid, source_mask, source_thickness,
                          keywords):
    """:func:`logged_simulate`, interrupted (as by Ctrl-C) at the member with this tan_phi
    while the file ``flag`` exists (it is removed then: the next run goes through)."""
    if np.isclose(keywords["rheology"].tan_phi, stop_at) and os.path.exists(flag):
        os.remove(flag)
        raise KeyboardInterrupt
    return logged_simulate(log_dir, 1.0, grid, source_mask, source_thickness, keywords)


def doomed_simulate(pid_dir, grid, source_mask, source_thickness, keywords):
    """:func:`simulate`, but the member of the smallest tan_phi of :func:`table` (4) ends
    its worker process on every try, and that of the largest waits on every try, its
    process id in ``pid_dir``, for the test to kill its worker."""
    tan_phi = keywords["rheology"].tan_phi
    if tan_phi < 0.28:
        os._exit(1)
    if tan_phi > 0.42:
        with open(os.path.join(pid_dir, f"{os.getpid()}-{uuid.uuid4().hex}"), "w"):
            pass
        time.sleep(120.0)
    return simulate(grid, source_mask, source_thickness, keywords)


def slow_simulate(slow, grid, source_mask, source_thickness, keywords):
    """:func:`simulate`, but the member of tan_phi ``slow`` runs a frictionless mass in a
    closed box for a simulated day (it never comes to rest)."""
    if np.isclose(keywords["rheology"].tan_phi, slow):
        grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
        keywords = {**keywords, "rheology": Frictional(tan_phi=0.0), "max_duration": 86400.0,
                    "rest_speed": 0.0, "stop_kinetic_fraction": 0.0}
    return simulate(grid, source_mask, source_thickness, keywords)


def kill_workers_that_write(pid_dir, stop):
    """Kill (SIGKILL) every process that writes its id into ``pid_dir`` until ``stop``."""
    killed = set()
    while not stop.is_set():
        for name in os.listdir(pid_dir):
            pid = int(name.split("-")[0])
            if pid not in killed:
                killed.add(pid)
                os.kill(pid, signal.SIGKILL)
        time.sleep(0.05)


def single_threaded_simulate(grid, source_mask, source_thickness, keywords):
    """:func:`simulate`, but raises unless numba runs one thread in this process."""
    import numba

    if numba.config.NUMBA_NUM_THREADS != 1 or os.environ.get("NUMBA_NUM_THREADS") != "1":
        raise RuntimeError(f"numba has {numba.config.NUMBA_NUM_THREADS} threads here")
    return simulate(grid, source_mask, source_thickness, keywords)


def tries(log_dir):
    """tan_phi (as text) to the number of tries logged."""
    counts = {}
    for name in os.listdir(log_dir):
        key = name.split("-")[0]
        counts[key] = counts.get(key, 0) + 1
    return counts


@pytest.fixture(scope="module")
def cluster_client():
    """The LocalCluster run_ensemble starts, of 2 workers; a worker's death is blamed on the
    members it held the first time already (they then run again alone)."""
    client, to_close = open_client(None, 2, 0)
    yield client
    for item in to_close:
        item.close()


@pytest.fixture(scope="module")
def serial_run():
    grid, scenarios = plane()
    return run_ensemble(grid, scenarios, table(), run_settings=SETTINGS, serial=True,
                        progress=False)


def test_serial_ensemble_runs_every_member(serial_run):
    ens = serial_run
    assert ens.sizes["member"] == 6  # 3 samples x 2 scenarios
    assert list(ens["parameter__scenario"].values) == ["upper"] * 3 + ["lower"] * 3
    assert (ens["member_status"] == "ok").all() and ens.attrs["n_failed"] == 0
    assert ens["runout__peak_flow_depth"].dims == ("member", "y", "x")
    assert (ens["at_rest"] == 1).all()
    assert (ens["volume_relative_error"] < 1e-10).all()
    # a member's fields are those of the same run done directly with SPHRunout
    from landlab_sphflow import Frictional, SPHRunout

    grid, scenarios = plane()
    sph = SPHRunout(grid, source_mask=scenarios[1].mask, source_thickness=scenarios[1].thickness,
                    rheology=Frictional(tan_phi=float(ens["parameter__tan_phi"][4])), **SETTINGS)
    sph.run_one_step()
    np.testing.assert_array_equal(ens["runout__deposit_thickness"].values[4].ravel(),
                                  grid.at_node["runout__deposit_thickness"])
    # the probability map counts the members
    p = ens["exceedance__peak_flow_depth"].sel(peak_flow_depth_threshold=0.1).values
    np.testing.assert_array_equal(p, (ens["runout__peak_flow_depth"].values > 0.1).mean(axis=0))
    assert p.max() == 1.0


def test_two_worker_cluster_gives_the_serial_results(serial_run, cluster_client):
    grid, scenarios = plane()
    ens = run_ensemble(grid, scenarios, table(), run_settings=SETTINGS, client=cluster_client,
                       progress=False)
    assert_same_results(ens, serial_run)


def test_default_client_is_a_local_cluster_of_single_threaded_workers(serial_run):
    grid, scenarios = plane()
    ens = run_ensemble(grid, scenarios, table(), run_settings=SETTINGS, client=None,
                       n_workers=2, retries=0, progress=False,
                       member_function=single_threaded_simulate)
    assert list(ens["member_error"].values) == [""] * 6
    assert_same_results(ens, serial_run)


def test_failing_member_is_retried_then_reported(tmp_path, cluster_client):
    grid, scenarios = plane()
    params = table()
    fail_above = float(np.sort(params["tan_phi"])[1])  # the member of the largest tan_phi fails
    bad = float(params["tan_phi"].max())
    for mode, kwargs in (("serial", {"serial": True}), ("cluster", {"client": cluster_client})):
        log_dir = tmp_path / mode
        log_dir.mkdir()
        store = tmp_path / f"store-{mode}"
        ens = run_ensemble(grid, scenarios[:1], params, run_settings=SETTINGS, retries=2,
                           store=store, progress=False,
                           member_function=functools.partial(logged_simulate, str(log_dir),
                                                             fail_above), **kwargs)
        counts = tries(log_dir)
        assert counts.pop(f"{bad:.6f}") == 3, mode  # the first try and 2 retries
        assert set(counts.values()) == {1}, mode  # the others ran once
        failed = int(np.flatnonzero(params["tan_phi"].to_numpy() == bad)[0])
        assert list(ens.attrs["failed_members"]) == [failed], mode
        assert ens["member_status"].values[failed] == "failed"
        assert f"deliberate failure at tan_phi {bad:.6f}" in ens["member_error"].values[failed]
        assert np.isnan(ens["runout__peak_flow_depth"].values[failed]).all()
        assert ens.attrs["n_members_used"] == 2
        assert (store / f"member_{failed:05d}.failed.json").exists()
        assert not (store / f"member_{failed:05d}.nc").exists()


def test_a_worker_that_dies_loses_no_member(tmp_path, cluster_client, serial_run):
    """... nor the cluster its worker: a plain LocalCluster closes for good the nanny of a
    worker not back within ``lost-worker-timeout`` (15 s; 0 here, so at once), which left
    the cluster without workers, and the suite waiting on it, once members kept dying."""
    grid, scenarios = plane()
    with dask.config.set({"distributed.deploy.lost-worker-timeout": "0s"}):
        ens = run_ensemble(grid, scenarios, table(), run_settings=SETTINGS,
                           client=cluster_client, progress=False,
                           member_function=functools.partial(dying_simulate, str(tmp_path)))
        assert (tmp_path / "died").exists()  # a worker did die
        cluster_client.wait_for_workers(2, timeout=60)  # restarted by its nanny
    assert len(cluster_client.cluster.workers) == 2  # the nannies
    assert (ens["member_status"] == "ok").all()
    assert_same_results(ens, serial_run)


def test_interrupted_ensemble_resumes_without_rerunning(tmp_path, serial_run):
    grid, scenarios = plane()
    params = table()
    store = tmp_path / "store"
    flag = tmp_path / "interrupt"
    flag.touch()
    log_dir = tmp_path / "log"
    log_dir.mkdir()
    member_function = functools.partial(interrupting_simulate, str(flag), str(log_dir),
                                        float(params["tan_phi"][2]))
    with pytest.raises(KeyboardInterrupt):
        run_ensemble(grid, scenarios, params, run_settings=SETTINGS, serial=True, store=store,
                     progress=False, member_function=member_function)
    finished = sorted(os.listdir(store))
    assert finished == ["member_00000.nc", "member_00001.nc"]  # one write per finished member
    stamps = {name: os.stat(store / name).st_mtime_ns for name in finished}
    ens = run_ensemble(grid, scenarios, params, run_settings=SETTINGS, serial=True, store=store,
                       progress=False, member_function=member_function)
    assert ens.attrs["n_reused"] == 2
    assert sum(tries(log_dir).values()) == 2 + 4  # members 0, 1, then 2 to 5 only
    assert {name: os.stat(store / name).st_mtime_ns for name in finished} == stamps
    assert_same_results(ens, serial_run)
    # a changed setting or another member function invalidates the stored members
    again = run_ensemble(grid, scenarios[:1], params, serial=True, store=store, progress=False,
                         run_settings={**SETTINGS, "max_duration": 59.0})
    assert again.attrs["n_reused"] == 0
    other = run_ensemble(grid, scenarios, params, run_settings=SETTINGS, serial=True,
                         store=store, progress=False)  # simulate itself
    assert other.attrs["n_reused"] == 0
    assert_same_results(other, serial_run)


def test_a_member_past_its_timeout_fails_and_is_not_retried(tmp_path):
    grid, scenarios = plane()
    params = table()
    slow = int(np.argmax(params["tan_phi"].to_numpy()))
    start = time.perf_counter()
    ens = run_ensemble(grid, scenarios[:1], params, run_settings=SETTINGS, serial=True,
                       retries=2, timeout=3.0, progress=False,
                       member_function=functools.partial(slow_simulate,
                                                         float(params["tan_phi"][slow])))
    assert time.perf_counter() - start < 3.0 + 10.0  # the slow one once, not three times
    assert list(ens.attrs["failed_members"]) == [slow]
    assert "wall-clock limit of 3 s reached" in ens["member_error"].values[slow]
    assert "timeout of the member" in ens["member_error"].values[slow]
    assert (ens["member_status"] == "ok").sum() == 2


def test_a_cancelled_member_is_a_failure_not_a_type_error(cluster_client):
    future = cluster_client.submit(time.sleep, 30.0, pure=False)
    future.cancel()
    result, error = _outcome(future)
    assert result is None and "Cancelled" in type(error).__name__


def test_a_cluster_without_workers_fails_the_members_instead_of_waiting(monkeypatch):
    from distributed import Client, LocalCluster

    from landlab_sphflow.hazard import cluster as hazard_cluster

    monkeypatch.setattr(hazard_cluster, "NO_WORKERS_PATIENCE", 1.0)
    grid, scenarios = plane()
    with LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        start = time.perf_counter()
        ens = run_ensemble(grid, scenarios[:1], table(2), run_settings=SETTINGS,
                           client=client, progress=False)
    assert time.perf_counter() - start < 30.0
    assert list(ens["member_status"].values) == ["failed", "failed"]
    assert "the cluster has had no worker for over 1 s" in ens["member_error"].values[0]


def test_the_local_cluster_listens_on_localhost_only(cluster_client):
    import psutil

    cluster_client.wait_for_workers(2, timeout=120)  # earlier tests had workers die

    def sockets(process):
        try:
            return [c.laddr for c in process.net_connections(kind="inet")
                    if c.status == psutil.CONN_LISTEN]
        except psutil.Error:  # a process that has just gone
            return []

    processes = [psutil.Process()] + psutil.Process().children(recursive=True)
    listening = {address for process in processes for address in sockets(process)}
    dashboard = cluster_client.cluster.scheduler.http_server.port
    assert dashboard in {address.port for address in listening}
    assert len(listening) >= 6  # scheduler and dashboard, 2 workers and their nannies
    assert {address.ip for address in listening} == {"127.0.0.1"}, listening


def test_bad_input_raises_before_anything_is_written(tmp_path):
    grid, scenarios = plane()
    store = tmp_path / "store"
    cases = [
        ({"run_settings": {"particle_spacing": -1.0}}, "particle_spacing must be finite"),
        ({"run_settings": {"spacing": 2.0}}, "run_settings: unknown keyword"),
        ({"retries": -1}, "retries must be an integer >= 0"),
        ({"fields": ["runout__depth"]}, "fields must name SPHRunout output fields"),
        ({"client": "tcp://127.0.0.1:1"}, "serial=True runs in this process"),
    ]
    for kwargs, message in cases:
        with pytest.raises(ValueError, match=message):
            run_ensemble(grid, scenarios, table(), serial=True, store=store, **kwargs)
    bad_scenario = table().assign(scenario="middle")
    with pytest.raises(ValueError, match="column 'scenario' must name one of the sources"):
        run_ensemble(grid, scenarios, bad_scenario, serial=True, store=store)
    outside = SourceScenario("edge", np.arange(grid.number_of_nodes) < 3,
                             np.ones(grid.number_of_nodes))
    with pytest.raises(ValueError, match="source scenario 'edge': source_mask selects"):
        run_ensemble(grid, [outside], table(), serial=True, store=store)
    assert not store.exists()


def test_settings_are_checked_without_building_a_run(monkeypatch):
    """The checks before any member runs seed no particles and call no engine."""
    from landlab_sphflow import simulation
    from landlab_sphflow.hazard import runner

    def no_simulation(*args, **kwargs):
        raise AssertionError("a Simulation was built to check the settings")

    monkeypatch.setattr(simulation.Simulation, "__init__", no_simulation)
    grid, scenarios = plane()
    terrain = runner.EnsembleTerrain.from_grid(grid, runner.as_scenarios(scenarios))
    assert runner._check_settings({"particle_spacing": 1.0}, terrain) == {
        "particle_spacing": 1.0}
    with pytest.raises(ValueError, match=r"source scenario '\w+': max_particle_growth must "
                                         r"be >= 1"):
        runner._check_settings({"max_particle_growth": 0.5}, terrain)


def test_member_numbers_are_recorded(serial_run):
    for name in MEMBER_SCALARS:
        assert name in serial_run and serial_run[name].dims == ("member",)
    assert (serial_run["runout_length"] > 0).all()


@pytest.mark.slow  # ~30-40 s: six or so worker restarts
def test_members_whose_workers_die_on_every_try_fail_alone(tmp_path, cluster_client):
    """(Last in the module, the slowest: six or so deaths of the shared cluster's workers.)

    One member ends its worker (os._exit), one has its worker killed from outside, on
    every try (a first death of its worker, or of one it was queued on; then two alone,
    retries=1): both are recorded as failed, the other two finish, are stored and reduce.
    (A worker that dask restarts may itself be lost now and then on a loaded machine; a
    member's tries alone absorb that.)"""
    grid, scenarios = plane()
    params = table(4)
    order = np.argsort(params["tan_phi"].to_numpy())
    exits, killed = int(order[0]), int(order[-1])
    pid_dir = tmp_path / "pids"
    pid_dir.mkdir()
    stop = threading.Event()
    killer = threading.Thread(target=kill_workers_that_write, args=(str(pid_dir), stop))
    killer.start()
    try:
        ens = run_ensemble(grid, scenarios[:1], params, run_settings=SETTINGS,
                           client=cluster_client, retries=1, store=tmp_path / "store",
                           progress=False,
                           member_function=functools.partial(doomed_simulate, str(pid_dir)))
    finally:
        stop.set()
        killer.join()
    assert len(os.listdir(pid_dir)) >= 1  # a try got there, and was killed
    assert sorted(ens.attrs["failed_members"]) == sorted([exits, killed])
    for member in (exits, killed):
        assert ens["member_status"].values[member] == "failed"
        assert "KilledWorker" in ens["member_error"].values[member]
        assert np.isnan(ens["runout__peak_flow_depth"].values[member]).all()
        assert (tmp_path / "store" / f"member_{member:05d}.failed.json").exists()
    ok = [m for m in range(4) if m not in (exits, killed)]
    assert list(ens["member_status"].values[ok]) == ["ok", "ok"]
    assert ens.attrs["n_members_used"] == 2
    for member in ok:
        assert (tmp_path / "store" / f"member_{member:05d}.nc").exists()
        alone = run_ensemble(grid, scenarios[:1], params.iloc[[member]], serial=True,
                             run_settings=SETTINGS, progress=False, reductions=None)
        np.testing.assert_array_equal(ens["runout__deposit_thickness"].values[member],
                                      alone["runout__deposit_thickness"].values[0])
    cluster_client.wait_for_workers(2, timeout=120)  # the cluster got its workers back
    assert len(cluster_client.cluster.workers) == 2
