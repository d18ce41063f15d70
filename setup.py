"""Packages of the wheel; everything else is in pyproject.toml.

pyproject.toml cannot combine automatic package discovery with packages
mapped from other folders, so the list is built here: every ``workbench*``
and ``controllers*`` package found in the checkout, plus two packages that
``[tool.setuptools.package-dir]`` maps onto top-level folders, so that each
file lives once: ``workbench.data`` (``data/``: tables, parameter files, rig
descriptions) and ``workbench.studies`` (``studies/``: the shipped study
files).  ``studies/`` also holds scripts (``fit_default_parameters.py``, ...)
that are run from a checkout; they are not modules of the wheel.
"""

from setuptools import find_packages, setup
from setuptools.command.build_py import build_py as _build_py

MAPPED = ["workbench.data", "workbench.studies"]


class build_py(_build_py):
    """Ship ``workbench.studies`` as study files only (its ``__init__`` and the TOML)."""

    def find_package_modules(self, package, package_dir):
        modules = super().find_package_modules(package, package_dir)
        if package == "workbench.studies":
            return [m for m in modules if m[1] == "__init__"]
        return modules


setup(packages=find_packages(include=["workbench*", "controllers*"]) + MAPPED,
      cmdclass={"build_py": build_py})
