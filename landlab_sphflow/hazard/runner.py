"""Run every member of an ensemble, in this process or on a ``dask.distributed`` cluster.

Members are independent tasks. On a cluster the terrain and the source scenarios go to
the workers once, as the result of a task of their own that each worker fetches when it
first needs it (the scheduler keeps that task, so a worker that dies with the terrain does
not take it with it: it is made again); each member's task carries only its parameters. A
member that raises, or whose worker dies, is retried (``retries``); one that fails every
try is kept in the result with its error (``member_status`` ``"failed"``, NaN fields)
instead of being dropped, and the other members finish. With a ``store`` directory each
finished member is written at once to its own NetCDF file (a temporary file renamed into
place, so a file is either complete or absent); a later call with the same store skips the
members whose file holds the same key (parameters, settings, terrain, member function:
:func:`~.store.member_key`), which resumes an interrupted ensemble without rerunning what
had finished.
"""
import inspect
import numbers
import os
import time
import uuid
import warnings

import numpy as np
import pandas as pd
import xarray as xr

from ..component import SPHRunout
from ..inputs import check_run_keywords, positive
from .members import (
    MEMBER_FIELDS,
    MEMBER_SCALARS,
    EnsembleTerrain,
    as_scenarios,
    error_text,
    failed_dataset,
    member_dataset,
    run_member,
    simulate,
)
from .reductions import HazardReductions, hazard_reductions
from .sampling import (
    RUN_PARAMETERS,
    TEXT_COLUMNS,
    check_table,
    member_rows,
    parameter_table,
)
from .store import MemberStore, member_key

RUN_SETTINGS = ("particle_spacing", "max_duration", "depth_threshold", "rest_speed",
                "stop_kinetic_fraction", "max_particle_growth", "density", "fluid_density")
"""SPHRunout keywords that ``run_settings`` may set for every member."""

COMPONENT_DEFAULTS = {
    name: parameter.default
    for name, parameter in inspect.signature(SPHRunout.__init__).parameters.items()
    if name in RUN_SETTINGS
}
"""SPHRunout's defaults of :data:`RUN_SETTINGS` (what a member runs with unless set)."""

NO_WORKERS_PATIENCE = 120.0
"""Seconds an ensemble waits on a cluster without workers before it records the members
left as failed (a LocalCluster's nannies can give up on workers that keep dying)."""

DEFAULT_REDUCTIONS = HazardReductions()
"""The maps :func:`run_ensemble` adds unless told otherwise."""


def _member_table(parameters, scenarios):
    table = check_table(parameters)
    names = [s.name for s in scenarios]
    if "scenario" not in table.columns:
        return parameter_table(member_rows(table), scenarios=names)
    unknown = sorted(set(table["scenario"].dropna().astype(str)) - set(names))
    if unknown or table["scenario"].isna().any():
        raise ValueError(
            f"parameter table: column 'scenario' must name one of the sources "
            f"({', '.join(names)}) in every row; got {unknown or 'missing values'}"
        )
    return table


def _check_settings(settings, terrain):
    settings = dict(settings or {})
    unknown = sorted(set(settings) - set(RUN_SETTINGS))
    if unknown:
        raise ValueError(
            f"run_settings: unknown keyword(s) {', '.join(unknown)}; valid keywords are: "
            f"{', '.join(RUN_SETTINGS)}"
        )
    keywords = {**COMPONENT_DEFAULTS, **settings}
    grid = terrain.make_grid()
    for scenario in terrain.scenarios.values():  # SPHRunout's checks; nothing is built
        try:
            check_run_keywords(grid, scenario.mask, scenario.thickness, **keywords)
        except ValueError as error:
            raise ValueError(f"source scenario {scenario.name!r}: {error}") from None
    return settings


def _check_densities(rows, settings):
    for member, row in enumerate(rows):
        keywords = {**settings, **{k: row[k] for k in ("density", "fluid_density") if k in row}}
        density = keywords.get("density", COMPONENT_DEFAULTS["density"])
        fluid = keywords.get("fluid_density", COMPONENT_DEFAULTS["fluid_density"])
        if fluid > density:
            raise ValueError(
                f"parameter table, member {member}: fluid_density ({fluid}) must not exceed "
                f"density ({density})"
            )


def _run_serial(terrain, todo, settings, fields, member_function, retries, timeout,
                finish):
    for member, row in todo:
        for _ in range(retries + 1):
            try:
                result = run_member(terrain, row, settings, fields, member_function, timeout)
            except Exception as caught:  # noqa: BLE001 - any error is the member's result
                result, error = None, caught
            else:
                error = None
                break
        finish(member, result, error)


def _share(terrain):
    """The task whose result is the terrain on the workers (see the module)."""
    return terrain


def _outcome(future):
    """``(result, None)`` of a finished member, ``(None, error)`` of one that failed: its
    own error after its retries, a ``KilledWorker`` once its workers died too often, a
    ``CancelledError``."""
    try:
        return future.result(), None
    except Exception as error:  # noqa: BLE001 - whatever ended it is the member's result
        return None, error


def _completed(client, futures):
    """The futures as they finish (polled); RuntimeError once the cluster has had no
    worker for :data:`NO_WORKERS_PATIENCE` seconds (its workers died and were not
    replaced: waiting would never end)."""
    pending = list(futures)
    checked = time.monotonic()
    without_workers = None
    while pending:
        done = [future for future in pending if future.done()]
        if done:
            pending = [future for future in pending if future not in done]
            yield from done
            continue
        now = time.monotonic()
        if now - checked > min(5.0, NO_WORKERS_PATIENCE / 2):
            checked = now
            if client.scheduler_info()["workers"]:
                without_workers = None
            elif without_workers is None:
                without_workers = now
            elif now - without_workers > NO_WORKERS_PATIENCE:
                raise RuntimeError(f"the cluster has had no worker for over "
                                   f"{NO_WORKERS_PATIENCE:g} s")
        time.sleep(0.05)


def _run_distributed(client, terrain, todo, settings, fields, member_function, retries,
                     timeout, finish):
    """Run the members on ``client``; then each one whose workers died too often, alone.

    dask blames a worker's death on every member the worker held, running or waiting
    (``KilledWorker`` once a member has been blamed more often than the scheduler's
    ``allowed-failures``), so a member queued behind one that kills its worker can fail
    with it. Those run again one at a time, where a death is their own, up to ``retries``
    + 1 tries.
    """
    rows = dict(todo)
    run_id = uuid.uuid4().hex[:8]
    with warnings.catch_warnings():  # one graph holds the terrain, once: that is the point
        warnings.filterwarnings("ignore", message="Sending large graph")
        shared = client.submit(_share, terrain, key=f"sphflow-terrain-{run_id}", pure=False)

    def submit(member, attempt):
        return client.submit(run_member, shared, rows[member], settings, fields,
                             member_function, timeout,
                             key=f"sphflow-member-{member}-{run_id}-{attempt}",
                             retries=retries, pure=False)

    unfinished = set(rows)
    killed = []

    def settle(member, future, last):
        """Book the member, or return True if its worker died and it may try again."""
        result, error = _outcome(future)
        future.release()
        if type(error).__name__ == "KilledWorker" and not last:
            return True
        finish(member, result, error)
        unfinished.discard(member)
        return False

    try:
        futures = {submit(member, 0): member for member in rows}
        for future in _completed(client, futures):
            if settle(futures[future], future, last=False):
                killed.append(futures[future])
        for member in sorted(killed):
            for attempt in range(1, retries + 2):
                future = next(_completed(client, [submit(member, attempt)]))
                if not settle(member, future, last=attempt == retries + 1):
                    break
    except Exception as error:  # noqa: BLE001 - the cluster failed: keep what finished
        failure = RuntimeError(f"not finished, the cluster failed: {error_text(error)}")
        for member in sorted(unfinished):
            finish(member, None, failure)
    finally:
        shared.release()


def _local_cluster_class():
    """LocalCluster whose nannies stay, however often their workers die.

    A ``SpecCluster`` closes for good the nanny of a worker that died and has not come back
    ``distributed.deploy.lost-worker-timeout`` (15 s) later: meant for a batch job that is
    gone, it also hits a LocalCluster's nanny that is restarting its worker at that moment
    (a restart takes seconds on a loaded machine). Members that kill their workers again
    and again then shrink the cluster a nanny at a time, down to no worker at all, and
    whatever waits on it waits forever. Here a worker's removal is only recorded; its
    nanny restarts it (or logs why it could not) and is closed with the cluster.
    """
    from distributed import LocalCluster
    from distributed.deploy.cluster import Cluster

    class KeepingNannies(LocalCluster):
        def _update_worker_status(self, op, msg):
            if op == "remove":  # skip SpecCluster's delayed close of the lost nanny
                Cluster._update_worker_status(self, op, msg)
            else:
                super()._update_worker_status(op, msg)

    return KeepingNannies


def _open_client(client, n_workers, retries):
    """(client, things to close): a given Client, one at an address, or a LocalCluster.

    The LocalCluster listens on this machine only (its dashboard too), blames a member for
    at most ``retries`` + 1 deaths of its workers and keeps its nannies, which restart the
    workers that die (:func:`_local_cluster_class`).
    """
    import dask
    from distributed import Client

    if client is None:
        with dask.config.set({"distributed.scheduler.allowed-failures": retries}):
            cluster = _local_cluster_class()(
                n_workers=n_workers or os.cpu_count() or 1, threads_per_worker=1,
                processes=True, env={"NUMBA_NUM_THREADS": "1"}, host="127.0.0.1",
                dashboard_address="127.0.0.1:0",
            )
        client = Client(cluster)
        return client, (client, cluster)
    if isinstance(client, str):
        client = Client(client)
        return client, (client,)
    if not hasattr(client, "submit"):
        raise ValueError(
            "client must be None (a LocalCluster), a distributed.Client or a scheduler "
            f"address, got {type(client).__name__}"
        )
    return client, ()


def run_ensemble(grid, sources, parameters, run_settings=None, client=None, serial=False,
                 store=None, retries=2, fields=MEMBER_FIELDS, reductions=DEFAULT_REDUCTIONS,
                 progress=True, member_function=simulate, n_workers=None, timeout=None):
    """Run every member of an ensemble and reduce it to hazard maps.

    Parameters
    ----------
    grid : RasterModelGrid
        The terrain (``topographic__elevation`` and node status); not modified.
    sources : (mask, thickness), dict or sequence of SourceScenario
        One or more source scenarios (see :func:`as_scenarios`).
    parameters : pandas.DataFrame
        The parameter table, one row per member (:func:`~.sampling.parameter_table`,
        :func:`~.sampling.sample_parameters`). Without a ``scenario`` column every row runs
        with every scenario.
    run_settings : dict, optional
        SPHRunout keywords shared by all members (:data:`RUN_SETTINGS`), e.g.
        ``particle_spacing`` and ``max_duration``; the table's ``density`` and
        ``fluid_density`` override these per member.
    client : distributed.Client, str or None
        Where members run unless ``serial``: a Client (e.g. on a dask-jobqueue cluster), a
        scheduler address, or None for a ``LocalCluster`` of ``n_workers`` processes
        (default one per CPU), one thread each, with ``NUMBA_NUM_THREADS=1`` in the workers
        so that they do not oversubscribe the cores; it and its dashboard listen on
        127.0.0.1 only (pass a Client of your own ``LocalCluster`` for other addresses).
        On your own cluster set ``NUMBA_NUM_THREADS`` to the cores each worker thread may
        use, and dask's ``distributed.scheduler.allowed-failures`` to the deaths of its
        workers a member may be blamed for (``retries`` on the LocalCluster). A scheduler
        address is
        trusted like code: the client sends it the terrain and the member function and
        unpickles what comes back, so a scheduler can run anything in this process
        (dask's security model); only connect to schedulers you control, e.g. from a
        ``sphflow hazard`` config of your own.
    serial : bool
        Run the members one after the other in this process (no dask).
    store : str or path, optional
        Directory of one NetCDF file per finished member; resumes from it (see the module).
    retries : int
        Further tries of a member that raised (or whose worker died) before it is recorded
        as failed. A member whose workers died too often (``KilledWorker``) then runs
        alone, up to ``retries`` + 1 times, as dask also blames the members a dying worker
        held but was not running; dying alone each time, it is recorded as failed, and the
        others go on.
    fields : sequence of str
        Output fields kept per member.
    reductions : HazardReductions or None
        The maps to add (see :func:`~.reductions.hazard_reductions`); None for none.
    progress : bool
        Show a progress bar over the members.
    member_function : callable
        Runs one member (see :func:`simulate`).
    n_workers : int, optional
        Size of the LocalCluster started when ``client`` is None.
    timeout : float, optional
        Wall-clock seconds a try of a member may take: its SPHRunout runs stop between two
        chunks of steps once it has passed, and the member is recorded as failed (not
        retried). None: no limit. Code of a ``member_function`` outside SPHRunout's runs is
        not stopped.

    Examples
    --------
    A script that starts a LocalCluster (``client=None``) must run it under
    ``if __name__ == "__main__":``: the workers are new processes that import the script.
    Here the members run in this process:

    >>> from landlab import RasterModelGrid
    >>> from landlab_sphflow.hazard import Uniform, run_ensemble, sample_parameters
    >>> grid = RasterModelGrid((10, 24), xy_spacing=2.0)
    >>> x = grid.x_of_node
    >>> _ = grid.add_field("topographic__elevation", np.maximum(30.0 - x, 0.0) * 0.4,
    ...                    at="node")
    >>> mask = (x > 4.0) & (x < 10.0) & (grid.y_of_node > 6.0) & (grid.y_of_node < 12.0)
    >>> table = sample_parameters(2, {"tan_phi": Uniform(0.3, 0.4)}, seed=1)
    >>> ens = run_ensemble(grid, (mask, np.where(mask, 1.0, 0.0)), table, serial=True,
    ...                    run_settings={"particle_spacing": 1.0}, progress=False)
    >>> list(ens["member_status"].values)
    ['ok', 'ok']

    Returns
    -------
    xarray.Dataset
        Dims ``(member, y, x)``: the fields of each member (NaN for a failed one); on
        ``member``: the parameter table's columns, :data:`MEMBER_SCALARS`,
        ``member_status`` (``"ok"``, ``"failed"``) and ``member_error``; the terrain
        ``topographic__elevation`` and ``source_mask`` (every scenario's nodes); and the
        reductions. Attributes ``n_members``, ``n_failed``, ``failed_members``,
        ``n_reused`` (members read back from the store).
    """
    scenarios = as_scenarios(sources)
    terrain = EnsembleTerrain.from_grid(grid, scenarios)
    for scenario in scenarios:
        for label, array in (("mask", scenario.mask), ("thickness", scenario.thickness)):
            if array.shape != (grid.number_of_nodes,):
                raise ValueError(
                    f"source scenario {scenario.name!r}: {label} must have one value per "
                    f"node, shape ({grid.number_of_nodes},); got shape {array.shape}"
                )
    table = _member_table(parameters, scenarios)
    rows = member_rows(table)
    settings = _check_settings(run_settings, terrain)
    _check_densities(rows, settings)
    fields = tuple(fields)
    unknown = sorted(set(fields) - set(SPHRunout._info) - {"topographic__elevation"})
    if unknown or not fields:
        raise ValueError(
            f"fields must name SPHRunout output fields, got {list(fields)}; valid: "
            f"{', '.join(n for n in SPHRunout._info if n.startswith('runout__'))}"
        )
    if isinstance(retries, bool) or not isinstance(retries, numbers.Integral) or retries < 0:
        raise ValueError(f"retries must be an integer >= 0, got {retries!r}")
    if reductions is not None and not isinstance(reductions, HazardReductions):
        raise ValueError(
            f"reductions must be a HazardReductions or None, got {type(reductions).__name__}"
        )
    if not callable(member_function):
        raise ValueError("member_function must be callable")
    if serial and client is not None:
        raise ValueError("serial=True runs in this process: leave client as None")
    if timeout is not None:
        timeout = positive("timeout", timeout)

    fingerprint = terrain.fingerprint()
    keys = [member_key(row, settings, fields, fingerprint, member_function) for row in rows]
    member_store = None if store is None else MemberStore(store)
    datasets, errors = {}, {}
    if member_store is not None:
        for member, key in enumerate(keys):
            stored = member_store.load(member, key)
            if stored is not None:
                datasets[member] = stored
    n_reused = len(datasets)
    todo = [(member, row) for member, row in enumerate(rows) if member not in datasets]

    from tqdm import tqdm

    bar = tqdm(total=len(rows), initial=n_reused, desc="ensemble", unit="member",
               disable=not progress)

    def finish(member, result, error):
        if error is None and "error" not in result:
            ds = member_dataset(terrain, result, keys[member])
            if member_store is not None:
                member_store.save(member, ds)
            datasets[member] = ds
        else:
            errors[member] = result["error"] if error is None else error_text(error)
            if member_store is not None:
                member_store.save_failure(member, keys[member], errors[member])
        bar.update(1)
        bar.set_postfix(failed=len(errors))

    try:
        if not todo:
            pass
        elif serial:
            _run_serial(terrain, todo, settings, fields, member_function, retries, timeout,
                        finish)
        else:
            active, to_close = _open_client(client, n_workers, retries)
            try:
                _run_distributed(active, terrain, todo, settings, fields, member_function,
                                 retries, timeout, finish)
            finally:
                for item in to_close:
                    item.close()
    finally:
        bar.close()
    ensemble = _combine(terrain, table, datasets, errors, fields)
    ensemble.attrs["n_reused"] = n_reused
    if reductions is not None:
        maps = hazard_reductions(ensemble, reductions)
        ensemble = ensemble.merge(maps)
        ensemble.attrs["n_members_used"] = maps.attrs["n_members_used"]
    return ensemble


def _combine(terrain, table, datasets, errors, fields):
    n = len(table)
    failed_template = failed_dataset(terrain, fields)
    members = []
    for member in range(n):
        ds = datasets.get(member, failed_template)
        ds = ds[list(fields) + list(MEMBER_SCALARS)].copy()
        ds.attrs = {}
        members.append(ds)
    ensemble = xr.concat(members, dim="member", join="exact")
    ensemble = ensemble.assign_coords(member=np.arange(n))
    status = np.array(["ok" if m in datasets else "failed" for m in range(n)])
    error = np.array([errors.get(m, "" if m in datasets else "not run") for m in range(n)])
    ensemble["member_status"] = ("member", status.astype(str))
    ensemble["member_error"] = ("member", error.astype(str))
    for column in table.columns:
        values = table[column].to_numpy()
        if column in TEXT_COLUMNS:
            values = np.array(["" if pd.isna(v) else str(v) for v in values])
        elif column in RUN_PARAMETERS or values.dtype.kind in "biuf":
            values = values.astype(float)
        else:
            values = np.array([str(v) for v in values])
        ensemble[f"parameter__{column}"] = ("member", values)
    ensemble["topographic__elevation"] = (("y", "x"), terrain.elevation.reshape(terrain.shape))
    union = np.zeros(terrain.shape, dtype=np.int8)
    for scenario in terrain.scenarios.values():
        union |= scenario.mask.reshape(terrain.shape).astype(np.int8)
    ensemble["source_mask"] = (("y", "x"), union)
    for name in fields:
        info = SPHRunout._info.get(name, {})
        ensemble[name].attrs.update(units=info.get("units", ""), long_name=info.get("doc", ""))
    failed = [m for m in range(n) if m not in datasets]
    ensemble.attrs.update(
        n_members=n, n_failed=len(failed), failed_members=np.array(failed, dtype=int),
        dx=terrain.spacing[0], dy=terrain.spacing[1],
    )
    return ensemble
