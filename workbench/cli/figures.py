"""Figure outputs of the CLI: the file suffix chooses the format, through matplotlib.

``--out bode.pdf`` writes a PDF, ``--out bode.jpg`` a JPEG (matplotlib writes
JPEG through Pillow, one of its own dependencies); a suffix matplotlib cannot
write is refused before any work is done, naming the path and the formats it
can write.
"""

from __future__ import annotations

import os
from pathlib import Path

from workbench.errors import InputError
from workbench.fileio import OutputSet

__all__ = [
    "FIGURE_DPI",
    "figure_format",
    "stage_figure",
]

#: Resolution of raster figures (png, jpg, tif, webp ...), dots per inch.
FIGURE_DPI = 110


def _supported_formats() -> dict[str, str]:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.backend_bases import FigureCanvasBase

    return FigureCanvasBase.get_supported_filetypes()


def figure_format(path: str | os.PathLike) -> str:
    """The matplotlib format named by ``path``'s suffix.

    Parameters
    ----------
    path : path-like
        Where the figure goes.

    Returns
    -------
    str
        The format, e.g. ``"png"``, ``"pdf"``, ``"jpg"``.

    Raises
    ------
    InputError
        If the suffix is missing or names a format matplotlib cannot write.
    """
    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    formats = _supported_formats()
    if fmt not in formats:
        what = f"suffix '.{fmt}'" if fmt else "no suffix"
        raise InputError(f"{path}: cannot write a figure with {what}; "
                         f"use one of {', '.join('.' + f for f in sorted(formats))}")
    return fmt


def stage_figure(out: OutputSet, path: str | os.PathLike, fig) -> Path:
    """Stage ``fig`` for ``path`` in ``out`` in the format of its suffix, then close it.

    Parameters
    ----------
    out : OutputSet
        The command's outputs.
    path : path-like
        Destination; its suffix chooses the format (:func:`figure_format`).
    fig : matplotlib.figure.Figure
        The figure; closed whether or not the write succeeds.

    Returns
    -------
    pathlib.Path
        The destination.
    """
    import matplotlib.pyplot as plt

    try:
        fmt = figure_format(path)
        return out.write_with(path, lambda tmp: fig.savefig(tmp, format=fmt, dpi=FIGURE_DPI))
    finally:
        plt.close(fig)
