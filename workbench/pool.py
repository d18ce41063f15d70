"""Local worker processes for a study and its report: one pool, started before the parent's own imports.

Worker processes each run one case (or draw one figure) at a time on small matrices: a BLAS thread pool
per process only oversubscribes the cores (measured: 4x slower on 2 cores), so the children start with
one BLAS thread.  Spawned workers start (and import NumPy, SciPy, python-control, Numba and matplotlib:
about 2 s CPU each) only when tasks are submitted; :func:`warm_up` is the task that makes them start and
import while the parent does its own work.  This module imports only the standard library, so that
``workbench study run`` can start its pool first (``docs/studies.md``, "Executors").
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os

__all__ = ["SINGLE_THREAD_ENV", "process_pool", "warm_up", "start_workers"]

SINGLE_THREAD_ENV = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}


def process_pool(workers: int, start_method: str = "spawn"):
    """A process pool whose children start with one BLAS thread; the parent's environment is restored on close.

    Parameters
    ----------
    workers : int
        Processes.
    start_method : {'spawn', 'forkserver', 'fork'}

    Returns
    -------
    pool : concurrent.futures.ProcessPoolExecutor
    close : callable
        ``close()`` shuts the pool down (waiting for its tasks) and restores the BLAS variables;
        ``close(abort=True)`` cancels what has not started and ends the workers at once (a command that
        fails on bad input before its cases run).
    """
    ctx = multiprocessing.get_context(start_method)
    saved = {k: os.environ.get(k) for k in SINGLE_THREAD_ENV}
    for k, v in SINGLE_THREAD_ENV.items():
        os.environ.setdefault(k, v)  # a user's own setting wins
    pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx)

    def close(abort: bool = False):
        if abort:
            processes = list((getattr(pool, "_processes", None) or {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for proc in processes:
                proc.terminate()
            for proc in processes:
                proc.join()
        else:
            pool.shutdown(wait=True)
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v

    return pool, close


#: What a worker of a study and its report imports (:func:`warm_up`).
WARM_MODULES = ("workbench.study.runner", "workbench.report.render", "matplotlib.backends.backend_agg",
                "matplotlib.figure")


def warm_up(modules=WARM_MODULES) -> None:
    """Import what a study's cases and the report's drawing need (a pool's first task on each worker).

    Parameters
    ----------
    modules : sequence of str
    """
    import importlib

    for name in modules:
        importlib.import_module(name)


def start_workers(pool, workers: int, modules=WARM_MODULES) -> list:
    """Submit one :func:`warm_up` per worker, so that each starts and imports now; returns the futures."""
    return [pool.submit(warm_up, tuple(modules)) for _ in range(int(workers))]
