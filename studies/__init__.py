"""The study files shipped with the workbench (``*.toml``), and scripts run from a checkout.

This folder is installed as the package ``workbench.studies`` (see setup.py),
study files only, so that :mod:`workbench.data_files` finds them with
importlib.resources in a wheel and in an editable install alike.
"""
