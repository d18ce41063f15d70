"""PNG rendering of the report's figures, in this process or on worker processes.

Drawing is most of a report's cost (mostly tick labels, with the fixed margins of
:mod:`workbench.report.layout`: about 5.6 s CPU for the default study's 21 figures, 12.8 s under constrained
layout), and each figure draws alone: :func:`render_pngs` sends the built
:class:`~matplotlib.figure.Figure` objects (they pickle) to a process pool and draws them there, while the
caller writes the rest of the report.  This module imports only matplotlib (and :mod:`workbench.timing`, the
standard library's), so a worker starts quickly.
"""

from __future__ import annotations

import io

from workbench import timing

__all__ = ["PNG_DPI", "png_bytes", "render_pngs", "warm_up"]

#: Resolution of the report's figures.
PNG_DPI = 90


def png_bytes(fig) -> bytes:
    """The figure as PNG bytes at :data:`PNG_DPI`.

    Parameters
    ----------
    fig : matplotlib.figure.Figure

    Returns
    -------
    bytes
    """
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=PNG_DPI)
    return buf.getvalue()


def warm_up() -> None:
    """Import what drawing needs (submitted to a fresh pool while the caller still builds the figures)."""
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401


#: Figure stems drawn first on a pool (the slowest: log axes with many ticks, many panels).
_SLOW_FIRST = ("bode_", "shock_", "psd_", "robustness_map", "time_", "usage", "distribution")


class _Inline:
    """A finished value with a future's ``result()``."""

    def __init__(self, fig):
        self._fig = fig

    def result(self) -> bytes:
        return png_bytes(self._fig)


class _Unwrapped:
    """A pool's future of a :func:`workbench.timing.timed_call`, its ``result()`` the task's value."""

    def __init__(self, future):
        self._future = future

    def result(self):
        return timing.unwrap(self._future.result())


def render_pngs(figures: dict, pool=None) -> dict:
    """Start drawing every figure; ``stem -> object with result() -> PNG bytes``.

    Parameters
    ----------
    figures : dict
        ``stem -> Figure``.
    pool : concurrent.futures.Executor, optional
        Where to draw (the figures are pickled to it); without one each figure is drawn in this process
        when its ``result()`` is asked for.

    Returns
    -------
    dict
        ``stem -> future``, in the order of ``figures``.
    """
    if pool is None:
        return {stem: _Inline(fig) for stem, fig in figures.items()}

    def rank(stem: str) -> int:
        return next((i for i, p in enumerate(_SLOW_FIRST) if stem.startswith(p)), len(_SLOW_FIRST))

    futures = {stem: _Unwrapped(pool.submit(timing.timed_call, f"png {stem}", png_bytes, figures[stem]))
               for stem in sorted(figures, key=rank)}
    return {stem: futures[stem] for stem in figures}
