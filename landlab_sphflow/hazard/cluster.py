"""Ensemble members on a ``dask.distributed`` cluster: the terrain shared once as a task's
result, members submitted and settled as they finish, reruns of members blamed for worker
deaths, and the LocalCluster that :func:`~.runner.run_ensemble` starts when given none.
"""
import os
import time
import uuid
import warnings

from .members import error_text, run_member

NO_WORKERS_PATIENCE = 120.0
"""Seconds an ensemble waits on a cluster without workers before it records the members
left as failed (a LocalCluster's nannies can give up on workers that keep dying)."""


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


def run_distributed(client, terrain, todo, settings, fields, member_function, retries,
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


def open_client(client, n_workers, retries):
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
