"""Where the data files shipped with the project live.

One home for the folder of tables, parameter sets and rig descriptions, so the
human models (parameter files) and the fit (target tables) both take it from
here instead of one stage importing the other for a path.

The files live once, in the checkout's top-level ``data/`` folder, which the
packaging (setup.py, ``[tool.setuptools.package-dir]``) installs as the package
``workbench.data``: a wheel carries them inside ``workbench/data/`` and an
editable install maps the name onto the checkout's folder.  Both are found
with :mod:`importlib.resources`.  The shipped study files (``studies/``,
installed as ``workbench.studies``) are found the same way.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = [
    "DATA_DIR",
    "STUDIES_DIR",
]


def _package_dir(package: str, checkout_folder: str) -> Path:
    try:
        folder = resources.files(package)
    except ModuleNotFoundError:
        # A bare checkout on sys.path (no install): the folder beside the package.
        return Path(__file__).resolve().parent.parent / checkout_folder
    # Installed from a wheel or editable, the package is a real folder on disk
    # (the wheel is unpacked by pip), so its Traversable is a pathlib.Path.
    return Path(str(folder))


#: Folder of the data files shipped with the project.
DATA_DIR = _package_dir("workbench.data", "data")

#: Folder of the study files shipped with the project (``studies/*.toml``).
STUDIES_DIR = _package_dir("workbench.studies", "studies")
