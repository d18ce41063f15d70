"""Packages of the wheel; everything else is in pyproject.toml.

pyproject.toml cannot combine automatic package discovery with a package
mapped from another folder, so the list is built here: every ``workbench*``
and ``controllers*`` package found in the checkout, plus ``workbench.data``,
which ``[tool.setuptools.package-dir]`` maps onto the top-level ``data/``
folder (the one copy of the tables and parameter files).
"""

from setuptools import find_packages, setup

setup(packages=find_packages(include=["workbench*", "controllers*"]) + ["workbench.data"])
