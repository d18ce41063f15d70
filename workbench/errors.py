"""The one exception type for bad user input.

Every loader and validator raises :class:`InputError` with a one-line message
that names the file (or object), the row or field, and what is wrong.  The CLI
turns it into ``error: <message>`` on stderr and exit status 2, without a
traceback.  Library users can catch it like any ``ValueError``.
"""

from __future__ import annotations

import sys

__all__ = ["InputError", "exit_status"]


class InputError(ValueError):
    """Bad input: a file, field or argument that cannot be used as given.

    Parameters
    ----------
    message : str
        One line: where (file, row, key) and what is wrong.
    """

    def __init__(self, message: str):
        # Keep it on one line whatever the caller passed.
        super().__init__(" ".join(str(message).split()))


def exit_status(run, *args) -> int:
    """``run(*args)``'s exit status, or 2 with ``error: <message>`` on stderr when it raises :class:`InputError`.

    The CLI's rule for bad input, for the scripts under ``benchmarks/`` that have a ``main`` of their own.

    Parameters
    ----------
    run : callable
        Returns an exit status.
    *args
        Passed to ``run``.

    Returns
    -------
    int
    """
    try:
        return run(*args)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
