"""Seat suspensions, actuators and their coupling to the human model into one plant,
its frequency responses and the passive seat design.  Builds on
:mod:`workbench.human` and :mod:`workbench.iso`.
"""
# Each whole module's names are the package's: its own __all__ lists them, once.
# (the modules first: a star import below rebinds a name such as ``fit`` to the function)
from workbench.seat import (
    suspension as _suspension,
    actuator as _actuator,
    coupling as _coupling,
    response as _response,
    passive_design as _passive_design,
)
from workbench.seat.suspension import *  # noqa: F401,F403
from workbench.seat.actuator import *  # noqa: F401,F403
from workbench.seat.coupling import *  # noqa: F401,F403
from workbench.seat.response import *  # noqa: F401,F403
from workbench.seat.design_context import DesignContext
from workbench.seat.semi_active import SemiActiveDamper
from workbench.seat.passive_design import *  # noqa: F401,F403

__all__ = [
    *_suspension.__all__,
    *_actuator.__all__,
    *_coupling.__all__,
    *_response.__all__,
    "DesignContext",
    "SemiActiveDamper",
    *_passive_design.__all__,
]
