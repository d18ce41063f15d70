"""Measured (target) biodynamic data: loading and validating the paper's Tables 1-2.

A target table is a CSV whose header names the columns with their units::

    frequency_hz, stht_mag, stht_phase_deg, dpmi_mag_ns_per_m, dpmi_phase_deg,
    apm_mag_kg, apm_phase_deg

``#`` lines are comments (the shipped tables cite their source there).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench.human.biodynamics import FUNCTIONS
from workbench.errors import InputError
from workbench.data_files import DATA_DIR
from workbench.fileio import read_numeric_csv

__all__ = [
    "TARGET_COLUMNS",
    "BiodynamicTargets",
    "load_targets",
    "paper_targets",
]

#: Magnitude and phase column of each function.
TARGET_COLUMNS: dict[str, tuple[str, str]] = {
    "stht": ("stht_mag", "stht_phase_deg"),
    "dpmi": ("dpmi_mag_ns_per_m", "dpmi_phase_deg"),
    "apm": ("apm_mag_kg", "apm_phase_deg"),
}

_PAPER_FILES = {
    "vertical": "gan2013_vertical_targets.csv",
    "fore-aft": "gan2013_fore_aft_targets.csv",
}


@dataclass(frozen=True)
class BiodynamicTargets:
    """Measured magnitude and phase of STHT, DPMI and APM on one frequency grid."""

    frequency_hz: np.ndarray
    """Strictly increasing positive frequencies, Hz."""
    magnitude: dict[str, np.ndarray]
    """Function name -> magnitude (1, N*s/m, kg)."""
    phase_deg: dict[str, np.ndarray]
    """Function name -> phase, degrees."""
    source: str = ""
    """File the data came from."""

    def curve(self, function: str, part: str) -> np.ndarray:
        """``part`` is ``'mag'`` or ``'phase'``."""
        return self.magnitude[function] if part == "mag" else self.phase_deg[function]


def load_targets(path: str | os.PathLike) -> BiodynamicTargets:
    """Load and validate a target table.

    Raises
    ------
    InputError
        Missing column, non-numeric or non-finite cell, a non-positive or
        non-increasing frequency, or a negative magnitude; the message names the
        file, row and column.
    """
    path = Path(path)
    columns = ["frequency_hz"] + [c for pair in TARGET_COLUMNS.values() for c in pair]
    table = read_numeric_csv(path, columns)
    f = table["frequency_hz"]
    rows = _data_row_numbers(path)
    if f[0] <= 0:
        raise InputError(f"{path}: row {rows[0]}, column 'frequency_hz': frequency must be positive, got {f[0]:g}")
    bad = np.nonzero(np.diff(f) <= 0)[0]
    if bad.size:
        i = bad[0] + 1
        raise InputError(
            f"{path}: row {rows[i]}, column 'frequency_hz': frequencies must increase "
            f"({f[i]:g} Hz follows {f[i - 1]:g} Hz)")
    for name, (mag_col, _) in TARGET_COLUMNS.items():
        neg = np.nonzero(table[mag_col] < 0)[0]
        if neg.size:
            i = neg[0]
            raise InputError(f"{path}: row {rows[i]}, column '{mag_col}': magnitude must not be negative, "
                             f"got {table[mag_col][i]:g}")
    return BiodynamicTargets(
        frequency_hz=f,
        magnitude={n: table[c[0]] for n, c in TARGET_COLUMNS.items()},
        phase_deg={n: table[c[1]] for n, c in TARGET_COLUMNS.items()},
        source=str(path),
    )


def _data_row_numbers(path: Path) -> list[int]:
    """1-based line numbers of the data rows (after comments and the header)."""
    lines = path.read_text(encoding="utf-8").splitlines()
    numbered = [n for n, line in enumerate(lines, start=1) if line.strip() and not line.lstrip().startswith("#")]
    return numbered[1:]


def paper_targets(axis: str) -> BiodynamicTargets:
    """Table 1 (``'vertical'``) or Table 2 (``'fore-aft'``) of the paper."""
    try:
        return load_targets(DATA_DIR / _PAPER_FILES[axis])
    except KeyError:
        raise InputError(f"unknown axis '{axis}' (expected one of {', '.join(_PAPER_FILES)})") from None


assert set(TARGET_COLUMNS) == set(FUNCTIONS)
