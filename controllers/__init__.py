"""Controllers: one module per controller family behind one interface.

The layers, each importing only those below it (tests/test_controllers_imports.py):
``riccati`` (Riccati solves and their checks) and ``filters`` (shaping and
weighting filters) at the bottom; ``design_model``, ``options``, ``base``,
``linear``; ``observer`` (Kalman filter, compensator, ``ObserverDesign``);
the families ``passive``, ``skyhook``, ``lqr``, ``lqg``, ``mpc`` (with
``mpc_casadi``, ``mpc_osqp``) and the semi-active ``semi_*`` on top.

The package exports its public API only (``__all__``, docs/controllers.md
"Modules"): the controller contract (:class:`Controller` and its capability
Protocols), the controller classes a user builds or checks for, the family
factories ``design_*`` (the ``seat_workbench.controllers`` entry points), the
design context, model and cost weights, the shaping filters a user passes to
:func:`design_model`, and the front.  Everything else (Riccati solves, the
Kalman filter, the condensed QP, filter synthesis) is imported from its
module, e.g. ``from controllers.observer import kalman_gain``.
"""

from workbench.seat.design_context import DesignContext
from workbench.simulation.interface import LinearLaw

from .base import STATE
from .base import CommandDeclarer
from .base import Controller
from .base import FallbackCounter
from .base import Guarded
from .base import LinearLawProvider
from .base import Named
from .base import SampledController
from .base import SmallSignalProvider
from .base import declare_options
from .design_model import CostWeights
from .design_model import DesignModel
from .design_model import design_model
from .filters import fit_shaping_filter
from .filters import iso7096_shaping_filter
from .filters import shaping_filter_from_record
from .front import front
from .linear import LinearController
from .linear import StateFeedback
from .lqg import design_lqg
from .lqr import design_lqr
from .mpc import MpcController
from .mpc_casadi import CasadiNlpMpc
from .mpc_casadi import CasadiQpMpc
from .mpc_casadi import design_mpc_casadi
from .mpc_casadi import design_mpc_casadi_nlp
from .mpc_osqp import OsqpMpc
from .mpc_osqp import design_mpc_osqp
from .passive import ZeroForce
from .passive import design_passive
from .semi_add import design_semi_add
from .semi_base import SemiActiveController
from .semi_clipped_lqg import design_semi_clipped_lqg
from .semi_mpc import design_semi_mpc
from .semi_skyhook import design_semi_skyhook
from .skyhook import Skyhook
from .skyhook import design_skyhook

__all__ = [
    # the contract
    "STATE",
    "LinearLaw",
    "Controller",
    "SampledController",
    "LinearLawProvider",
    "SmallSignalProvider",
    "FallbackCounter",
    "CommandDeclarer",
    "Named",
    "Guarded",
    "declare_options",
    # controller classes
    "LinearController",
    "StateFeedback",
    "ZeroForce",
    "Skyhook",
    "MpcController",
    "CasadiQpMpc",
    "CasadiNlpMpc",
    "OsqpMpc",
    "SemiActiveController",
    # the families' factories (the seat_workbench.controllers entry points)
    "design_passive",
    "design_skyhook",
    "design_lqr",
    "design_lqg",
    "design_mpc_casadi",
    "design_mpc_casadi_nlp",
    "design_mpc_osqp",
    "design_semi_skyhook",
    "design_semi_add",
    "design_semi_clipped_lqg",
    "design_semi_mpc",
    # what a design is built from
    "DesignContext",
    "DesignModel",
    "CostWeights",
    "design_model",
    "fit_shaping_filter",
    "iso7096_shaping_filter",
    "shaping_filter_from_record",
    "front",
]
