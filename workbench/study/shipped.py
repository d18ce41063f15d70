"""Where the shipped study files live, and how a study is named on the command line.

The folder of shipped studies (``studies/*.toml``) comes from
:mod:`workbench.data_files`, which finds it as package data in a wheel and in
an editable install alike.
"""

from __future__ import annotations

from pathlib import Path

from workbench.data_files import STUDIES_DIR
from workbench.errors import InputError

__all__ = [
    "SHIPPED_STUDIES_DIR",
    "resolve_study_path",
    "shipped_studies",
]

#: Folder of the study files shipped with the project.
SHIPPED_STUDIES_DIR = STUDIES_DIR


def shipped_studies() -> dict[str, Path]:
    """Shipped study name -> file, sorted by name.

    Returns
    -------
    dict of str to Path
    """
    if not SHIPPED_STUDIES_DIR.is_dir():
        return {}
    return {p.stem: p for p in sorted(SHIPPED_STUDIES_DIR.glob("*.toml"))}


def resolve_study_path(name_or_path: str) -> Path:
    """A study file from a path, or from a shipped study's name (``passive_vs_active``).

    Parameters
    ----------
    name_or_path : str

    Returns
    -------
    Path

    Raises
    ------
    InputError
        Neither a file nor a shipped study's name.
    """
    path = Path(name_or_path)
    if path.is_file():
        return path
    shipped = shipped_studies()
    stem = path.stem if path.suffix == ".toml" and len(path.parts) == 1 else str(name_or_path)
    if stem in shipped:
        return shipped[stem]
    if path.suffix == ".toml" or len(path.parts) > 1:
        raise InputError(f"{path}: file not found")
    raise InputError(f"unknown study '{name_or_path}': no such file, and not a shipped study "
                     f"({', '.join(shipped) or 'none shipped'})")
