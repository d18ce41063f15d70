"""Where the data files shipped with the project live.

One home for the folder of tables, parameter sets and rig descriptions, so the
human models (parameter files) and the fit (target tables) both take it from
here instead of one stage importing the other for a path.
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "DATA_DIR",
]

#: Folder of the data files shipped with the project.
DATA_DIR = Path(__file__).resolve().parent.parent / "data"
