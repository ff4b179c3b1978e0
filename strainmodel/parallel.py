"""Dask clients for the project's parallel work (sheet images, design searches)."""

from __future__ import annotations

from ._errors import ParameterError

__all__ = ["client", "local_client"]


def client(scheduler: str | None, workers: int, timeout: str = "5s"):
    """A Dask client: ``scheduler``'s cluster, else a new local one (:func:`local_client`).

    Parameters
    ----------
    scheduler : str or None
        A scheduler's address; None for a local cluster of ``workers`` processes.
    workers : int
        Processes, >= 1.
    timeout : str
        How long to wait for ``scheduler`` to answer (Dask's notation: "5s").

    Returns
    -------
    distributed.Client

    Raises
    ------
    ParameterError
        Where no scheduler answers at ``scheduler`` (its message names the address; the
        connection's own error is its ``__cause__``).
    """
    if scheduler is None:
        return local_client(workers)
    from distributed import Client

    try:
        return Client(scheduler, timeout=timeout)
    except (OSError, ValueError, TypeError, TimeoutError) as err:
        raise ParameterError(
            f"scheduler={scheduler!r}: no Dask scheduler answers there ({err})"
        ) from err


def local_client(workers: int):
    """A Dask client of a new local cluster of ``workers`` single-threaded processes.

    The workers are spawned, never forked (a fork of a process that has loaded OCCT,
    build123d's kernel, can deadlock in the child); their profiler, which samples the
    task's thread every 10 ms, is off (measured on sheet images: a task took a quarter
    to a half longer with it); no dashboard, and the scheduler's HTTP server (always
    started) on a free port, not 8787, where another process's would make Dask warn;
    the workers' logs only where critical (a heartbeat that meets the scheduler closing
    at the end logs an ERROR, a race of Dask's shutdown, not a failure: what fails
    reaches the caller as the task's exception).

    Parameters
    ----------
    workers : int
        Processes, >= 1.

    Returns
    -------
    distributed.Client
        Its ``cluster`` is the LocalCluster; close both when done.
    """
    import dask
    from distributed import Client, LocalCluster

    config = {
        "distributed.worker.multiprocessing-method": "spawn",
        "distributed.worker.profile.enabled": False,
    }
    with dask.config.set(config):
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
            silence_logs=50,
        )
    return Client(cluster)
