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

import numpy as np
import pandas as pd
import xarray as xr

from ..component import SPHRunout
from ..inputs import check_run_keywords, positive
from .cluster import open_client, run_distributed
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
                "stop_kinetic_fraction", "max_particle_growth", "merge_area", "density",
                "fluid_density")
"""SPHRunout keywords that ``run_settings`` may set for every member."""

COMPONENT_DEFAULTS = {
    name: parameter.default
    for name, parameter in inspect.signature(SPHRunout.__init__).parameters.items()
    if name in RUN_SETTINGS
}
"""SPHRunout's defaults of :data:`RUN_SETTINGS` (what a member runs with unless set)."""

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
            active, to_close = open_client(client, n_workers, retries)
            try:
                run_distributed(active, terrain, todo, settings, fields, member_function,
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
