"""Controllers: one module per controller family behind one interface."""

from .base import STATE
from .base import Controller
from .design_model import CostWeights
from .design_model import DesignModel
from .design_model import design_model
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
from .skyhook import Skyhook
from .skyhook import design_skyhook

__all__ = [
    "STATE",
    "Controller",
    "CostWeights",
    "DesignModel",
    "design_model",
    "front",
    "LinearController",
    "StateFeedback",
    "design_lqg",
    "design_lqr",
    "MpcController",
    "CasadiNlpMpc",
    "CasadiQpMpc",
    "design_mpc_casadi",
    "design_mpc_casadi_nlp",
    "OsqpMpc",
    "design_mpc_osqp",
    "ZeroForce",
    "design_passive",
    "Skyhook",
    "design_skyhook",
]
