"""Atomic writes and validated CSV reading shared by every module.

Results are written to a temporary file in the destination folder and moved
into place with :func:`os.replace`, so a failure never leaves a half-written
file behind.
"""

from __future__ import annotations

import csv
import io
import math
import os
import tempfile
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np

from workbench.errors import InputError

__all__ = [
    "atomic_write_text",
    "atomic_write_bytes",
    "atomic_write_with",
    "read_numeric_csv",
    "read_text",
]


def atomic_write_with(path: str | os.PathLike, writer: Callable[[Path], None]) -> Path:
    """Call ``writer(tmp_path)`` then move the temporary file onto ``path``.

    Parameters
    ----------
    path : path-like
        Final destination.  Its folder is created if missing.
    writer : callable
        Receives a temporary path in the same folder and writes the content.

    Returns
    -------
    pathlib.Path
        The destination path.
    """
    dest = Path(path)
    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        writer(tmp_path)
        os.replace(tmp_path, dest)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    return dest


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write_with(path, lambda p: p.write_text(text, encoding="utf-8"))


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    return atomic_write_with(path, lambda p: p.write_bytes(data))


def read_text(path: str | os.PathLike) -> str:
    """The UTF-8 text of ``path``; a missing or unreadable file is an InputError naming it."""
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read file ({exc.__class__.__name__})") from None


def read_numeric_csv(
    path: str | os.PathLike,
    required: Sequence[str],
    *,
    optional: Iterable[str] = (),
) -> dict[str, np.ndarray]:
    """Read a CSV of numbers with a header row; ``#`` lines are comments.

    Parameters
    ----------
    path : path-like
        The CSV file.
    required : sequence of str
        Columns that must be present.
    optional : iterable of str
        Columns that are read when present.

    Returns
    -------
    dict of str to ndarray
        One float array per column read, in file order.

    Raises
    ------
    InputError
        If the file is missing or unreadable, a required column is missing, or
        a cell is empty, non-numeric or not finite.  The message names the file,
        the row (1-based line number in the file) and the column.
    """
    path = Path(path)
    raw = read_text(path)

    lines = [(n, line) for n, line in enumerate(raw.splitlines(), start=1)
             if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise InputError(f"{path}: no header row")
    header_line, header_text = lines[0]
    header = [h.strip() for h in next(csv.reader(io.StringIO(header_text)))]
    wanted = list(required) + [c for c in optional if c in header]
    missing = [c for c in required if c not in header]
    if missing:
        raise InputError(f"{path}: missing column '{missing[0]}' (header has: {', '.join(header)})")
    index = {c: header.index(c) for c in wanted}
    values: dict[str, list[float]] = {c: [] for c in wanted}
    for line_no, text in lines[1:]:
        cells = [c.strip() for c in next(csv.reader(io.StringIO(text)))]
        if len(cells) != len(header):
            raise InputError(f"{path}: row {line_no}: expected {len(header)} cells, found {len(cells)}")
        for col in wanted:
            cell = cells[index[col]]
            try:
                value = float(cell)
            except ValueError:
                raise InputError(f"{path}: row {line_no}, column '{col}': '{cell}' is not a number") from None
            if not math.isfinite(value):
                raise InputError(f"{path}: row {line_no}, column '{col}': value '{cell}' is not finite")
            values[col].append(value)
    if not values[wanted[0]]:
        raise InputError(f"{path}: no data rows")
    return {c: np.asarray(v, dtype=float) for c, v in values.items()}
