"""Seated-human biodynamic models: the paper's 5-DOF vertical and 2-DOF fore-and-aft
models, our 3-DOF fore-and-aft extension and the Wan & Schimmels comparison model,
with their validated parameter sets and files.  Builds on the shared modules only.
"""
# Each whole module's names are the package's: its own __all__ lists them, once.
# (the modules first: a star import below rebinds a name such as ``fit`` to the function)
from workbench.human import (
    parameters as _parameters,
    biodynamics as _biodynamics,
    mechanical as _mechanical,
    vertical as _vertical,
    fore_aft as _fore_aft,
    fore_aft_extended as _fore_aft_extended,
    wan_schimmels as _wan_schimmels,
    parameter_files as _parameter_files,
)
from workbench.human.parameters import *  # noqa: F401,F403
from workbench.human.biodynamics import *  # noqa: F401,F403
from workbench.human.mechanical import *  # noqa: F401,F403
from workbench.human.vertical import *  # noqa: F401,F403
from workbench.human.fore_aft import *  # noqa: F401,F403
from workbench.human.fore_aft_extended import *  # noqa: F401,F403
from workbench.human.wan_schimmels import *  # noqa: F401,F403
from workbench.human.parameter_files import *  # noqa: F401,F403

__all__ = [
    *_parameters.__all__,
    *_biodynamics.__all__,
    *_mechanical.__all__,
    *_vertical.__all__,
    *_fore_aft.__all__,
    *_fore_aft_extended.__all__,
    *_wan_schimmels.__all__,
    *_parameter_files.__all__,
]
