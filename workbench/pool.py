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
import sys

__all__ = ["PRELOAD_MODULES", "SINGLE_THREAD_ENV", "WARM_MODULES", "process_pool", "start_workers", "study_pool", "warm_up"]

SINGLE_THREAD_ENV = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}


def process_pool(workers: int, start_method: str = "spawn", preload=()):
    """A process pool whose children start with one BLAS thread; the parent's environment is restored on close.

    Parameters
    ----------
    workers : int
        Processes.
    start_method : {'spawn', 'forkserver', 'fork'}
    preload : sequence of str
        With ``"forkserver"``: modules the fork server imports once before it forks the workers, which
        then start with them imported (:data:`WARM_MODULES`: about 3 s of CPU a worker saved).  The fork
        server is this process's one (``multiprocessing.set_forkserver_preload``), started on the first
        worker; a module that does not import is left out.

    Returns
    -------
    pool : concurrent.futures.ProcessPoolExecutor
    close : callable
        ``close()`` shuts the pool down (waiting for its tasks) and restores the BLAS variables;
        ``close(abort=True)`` cancels what has not started and ends the workers at once (a command that
        fails on bad input before its cases run).
    """
    ctx = multiprocessing.get_context(start_method)
    forced = {}
    if start_method == "forkserver":
        if preload:
            ctx.set_forkserver_preload(list(preload))
        # The fork server starts as `python -c ...`, which puts the current folder first on its path and
        # (Python 3.11, 3.12) ignores this process's: a `workbench` folder there would be imported by the
        # workers instead of this one.  Its path is this process's, and nothing is put before it.
        forced = {"PYTHONSAFEPATH": "1",
                  "PYTHONPATH": os.pathsep.join(p or os.getcwd() for p in sys.path)}
    saved = {k: os.environ.get(k) for k in (*SINGLE_THREAD_ENV, *forced)}
    for k, v in SINGLE_THREAD_ENV.items():
        os.environ.setdefault(k, v)  # a user's own setting wins
    os.environ.update(forced)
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


#: What a worker of a study and its report imports (:func:`warm_up`; the fork server's preload).
WARM_MODULES = ("workbench.study.runner", "workbench.report.render", "matplotlib.backends.backend_agg",
                "matplotlib.figure", "controllers")
#: The fork server's preload (:func:`study_pool`): :data:`WARM_MODULES`, then a tiny study that compiles or
#: loads the stepper's machine code once for every worker (:mod:`workbench.study.warm`).
PRELOAD_MODULES = WARM_MODULES + ("workbench.study.warm_preload",)


def _end_fork_server() -> None:
    """Terminate this process's fork server, if it runs (it is started again when next needed)."""
    import signal
    from multiprocessing import forkserver

    pid = getattr(getattr(forkserver, "_forkserver", None), "_forkserver_pid", None)
    if pid:
        try:
            os.kill(pid, signal.SIGTERM)
        except OSError:
            pass


def study_pool(workers: int):
    """The pool of ``workbench study run``: ``workers`` processes forked from a server that imported
    :data:`PRELOAD_MODULES` once (``"forkserver"``; ``"spawn"`` where there is none), started now.

    Parameters
    ----------
    workers : int

    Returns
    -------
    pool, close
        As :func:`process_pool`.
    """
    import threading

    method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
    pool, close = process_pool(workers, method, preload=PRELOAD_MODULES)
    # A worker's start waits for the fork server's preload (about 4 s of CPU, 17 s with a cold Numba
    # cache): started from a thread, so that this process imports and loads the study meanwhile.
    def start():
        try:
            start_workers(pool, workers)
        except Exception:  # the fork server ended (close(abort=True)): nothing to start
            pass

    starter = threading.Thread(target=start, name="workbench-pool-start", daemon=True)
    starter.start()

    def close_started(abort: bool = False):
        if abort and starter.is_alive() and method == "forkserver":
            # Still waiting for the fork server's preload (a command that failed on bad input): end the
            # server, which ends the wait, rather than wait for it.
            _end_fork_server()
        starter.join()
        close(abort)

    return pool, close_started


def warm_up(modules=WARM_MODULES) -> None:
    """Import what a study's cases and the report's drawing need (a pool's first task on each worker).

    Parameters
    ----------
    modules : sequence of str
    """
    import importlib

    for name in modules:
        try:
            importlib.import_module(name)
        except ImportError:  # e.g. no controllers package: the task that needs it says so
            pass


def start_workers(pool, workers: int, modules=WARM_MODULES) -> list:
    """Submit one :func:`warm_up` per worker, so that each starts and imports now; returns the futures."""
    return [pool.submit(warm_up, tuple(modules)) for _ in range(int(workers))]
