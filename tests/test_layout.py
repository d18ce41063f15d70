"""The package layout: every module imports, and dependencies run one way."""

from __future__ import annotations

import importlib
import pkgutil
from pathlib import Path

import pytest

import workbench
from import_direction import ALLOWED, import_violations

WORKBENCH_DIR = Path(workbench.__file__).parent
FIXTURE = Path(__file__).parent / "fixtures" / "reversed_layout" / "pkg"


def _all_modules():
    return [m.name for m in pkgutil.walk_packages(workbench.__path__, prefix="workbench.")]


@pytest.mark.parametrize("name", _all_modules())
def test_every_module_imports(name):
    module = importlib.import_module(name)
    for exported in getattr(module, "__all__", ()):
        assert hasattr(module, exported), f"{name}.__all__ names '{exported}', which it does not define"


def test_every_stage_is_a_subpackage_with_a_docstring():
    stages = sorted(p.name for p in WORKBENCH_DIR.iterdir() if (p / "__init__.py").exists())
    assert set(stages) <= set(ALLOWED), f"stages without a layout rule: {set(stages) - set(ALLOWED)}"
    for stage in stages:
        module = importlib.import_module(f"workbench.{stage}")
        assert module.__doc__ and len(module.__doc__.strip().splitlines()) >= 2, f"workbench.{stage} needs a docstring"


def test_workbench_imports_run_one_way():
    assert import_violations(WORKBENCH_DIR) == []


def test_checker_catches_a_reversed_import_and_a_controllers_import():
    problems = import_violations(FIXTURE)
    assert len(problems) == 2, problems
    reversed_, controllers = sorted(problems)
    assert "fitting/uses_controllers.py:4: fitting imports controllers.linear" in reversed_ + controllers
    assert "human/files.py:2: human imports pkg.fitting.targets (a stage above it)" in reversed_ + controllers


def test_no_module_repeats_its_folder_name():
    for path in WORKBENCH_DIR.rglob("*.py"):
        folder = path.parent.name
        if folder != "workbench":
            assert not path.stem.startswith(folder + "_"), f"{path} repeats its folder's name"
