"""A script of the checkout (``benchmarks/``, ``studies/``) imported as a module: those folders are not packages."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

#: The checkout.
ROOT = Path(__file__).resolve().parents[1]


def script_module(relative_path: str, name: str | None = None, *, register: bool = False):
    """The module of ``ROOT / relative_path``, executed, under ``name`` (the file's stem by default); ``register``
    puts it in ``sys.modules`` first (a dataclass of the script looks its module up there)."""
    path = ROOT / relative_path
    spec = importlib.util.spec_from_file_location(name or path.stem, path)
    module = importlib.util.module_from_spec(spec)
    if register:
        sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module
