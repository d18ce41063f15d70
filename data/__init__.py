"""The data files shipped with the workbench: the paper's tables, parameter sets, rig descriptions.

This folder is installed as the package ``workbench.data`` (see setup.py) so that
:mod:`workbench.data_files` finds it with importlib.resources in a wheel and in
an editable install alike.  It holds no code.
"""
