"""An opt-in timing log of a study run: the parent's phases and every pool task's start, end and CPU.

Off unless the environment sets ``WORKBENCH_TIMING=1`` (then the lines go to stderr at DEBUG level on
the ``workbench.timing`` logger; a program may also attach its own handler and call :func:`enable`).
Nothing is printed in a normal run.  The pool's tasks are wrapped by :func:`timed_call`, which returns
the task's value with its process id, wall start and end (``time.time()``, one clock for every process
of the machine) and the CPU seconds it used, so the parent records where each task ran; the parent's
phases are :func:`mark`\\ ed.  ``benchmarks/study_critical_path.py`` turns the record into the critical
path (``docs/studies.md``).

This module imports only the standard library: a figure-drawing worker imports it.
"""

from __future__ import annotations

import logging
import os
import time
from dataclasses import dataclass

__all__ = ["TaskTime", "enable", "enabled", "mark", "marks", "reset", "task_times", "timed_call", "unwrap"]

LOG = logging.getLogger("workbench.timing")

_ON = [os.environ.get("WORKBENCH_TIMING", "") not in ("", "0")]
_MARKS: list = []
_TASKS: list = []


@dataclass(frozen=True)
class TaskTime:
    """Where and when one pool task ran."""

    name: str
    """What ran (the task's function and, for a case, its case id)."""
    pid: int
    """The process that ran it."""
    start_s: float
    """Wall start, ``time.time()`` s."""
    end_s: float
    """Wall end, ``time.time()`` s."""
    cpu_s: float
    """CPU seconds (user + system) of the process while it ran."""


class _Timed:
    """A task's value with its :class:`TaskTime` (what :func:`timed_call` returns)."""

    __slots__ = ("value", "time")

    def __init__(self, value, time_: TaskTime):
        self.value, self.time = value, time_

    def __getstate__(self):
        return self.value, self.time

    def __setstate__(self, state):
        self.value, self.time = state


def enabled() -> bool:
    """Whether the timing log is on (``WORKBENCH_TIMING=1`` or :func:`enable`)."""
    return _ON[0]


def enable(on: bool = True) -> None:
    """Turn the record on or off in this process (the workers always time their tasks; it costs nothing)."""
    _ON[0] = bool(on)


def reset() -> None:
    """Forget the marks and task times recorded so far."""
    _MARKS.clear()
    _TASKS.clear()


def _log(text: str) -> None:
    if not LOG.handlers and not logging.getLogger().handlers:
        handler = logging.StreamHandler()
        handler.setFormatter(logging.Formatter("timing: %(message)s"))
        LOG.addHandler(handler)
        LOG.setLevel(logging.DEBUG)
    LOG.debug(text)


def mark(label: str) -> None:
    """Record (and log) that this process reached ``label`` now, with its CPU seconds so far.

    Parameters
    ----------
    label : str
    """
    if not _ON[0]:
        return
    t = os.times()
    _MARKS.append((label, time.time(), t.user + t.system))
    _log(f"{label} at {time.time():.3f} (parent CPU {t.user + t.system:.2f} s)")


def marks() -> list:
    """``(label, wall time s, parent CPU s)`` of every :func:`mark`, in order."""
    return list(_MARKS)


def task_times() -> list:
    """Every :class:`TaskTime` the parent unwrapped (:func:`unwrap`), in the order it received them."""
    return list(_TASKS)


def timed_call(name: str, fn, *args, **kwargs) -> _Timed:
    """Run ``fn(*args, **kwargs)`` (on a worker) and return its value with its :class:`TaskTime`.

    Parameters
    ----------
    name : str
        What the task is, for the log.
    fn : callable
        The task (it and its arguments pickle).

    Returns
    -------
    object
        To be given to :func:`unwrap` in the parent.
    """
    t0, c0 = time.time(), os.times()
    value = fn(*args, **kwargs)
    c1 = os.times()
    cpu = (c1.user + c1.system) - (c0.user + c0.system)
    return _Timed(value, TaskTime(name, os.getpid(), t0, time.time(), cpu))


def unwrap(result):
    """The value of a :func:`timed_call` (its time recorded and logged when the log is on); others as they are."""
    if not isinstance(result, _Timed):
        return result
    if _ON[0]:
        tt = result.time
        _TASKS.append(tt)
        _log(f"task {tt.name} on pid {tt.pid}: {tt.start_s:.3f} to {tt.end_s:.3f} "
             f"({tt.end_s - tt.start_s:.3f} s wall, {tt.cpu_s:.3f} s CPU)")
    return result.value
